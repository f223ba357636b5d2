//! PX4 flight logs on the command line (issue 14): the shipped real log (a VTOL hovering in
//! multicopter mode, `data/ulog/`) read and refused with the reason; a synthetic fixed-wing
//! log (written by `suav::mission::ulog::write_synthetic_fixed_wing`, documented as
//! synthetic) through `mission` (with the model against the log), `solve` and a 20-run
//! `simulate`; broken logs refused with the topic or the fault named, leaving no output.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{json, suav};

use predicates::prelude::*;
use std::path::{Path, PathBuf};
use suav::mission::ulog::{SyntheticFlight, write_synthetic_fixed_wing};

fn shipped_log() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/ulog/yule_log_sample_log_small.ulg")
}

fn small_config(dir: &Path) -> PathBuf {
    let path = dir.join("cfg.toml");
    std::fs::write(
        &path,
        "[mission.chain]\npower_bins = 6\ngamma_bins = 3\n\
         [grid.p_fc]\npoints = 9\n[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\n\
         [grid.fuel_g]\nmin = 2.0\nmax = 9.0\npoints = 5\n\
         [solver]\nepsilon = 1e-8\n[simulation]\nruns = 20\nmax_steps = 20000\n",
    )
    .unwrap();
    path
}

#[test]
fn the_shipped_real_log_is_read_and_refused_for_want_of_forward_flight() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m");
    suav()
        .args(["mission", "--ulog"])
        .arg(shipped_log())
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("no forward-flight segment")
                .and(predicate::str::contains("stall floor 10 m/s"))
                .and(predicate::str::contains("yule_log_sample_log_small.ulg")),
        );
    assert!(!out.exists());
}

#[test]
fn a_synthetic_fixed_wing_log_goes_through_mission_solve_and_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("flight.ulg");
    std::fs::write(
        &log,
        write_synthetic_fixed_wing(&SyntheticFlight::default()),
    )
    .unwrap();
    let cfg = small_config(dir.path());
    let m = dir.path().join("m");
    suav()
        .args(["mission", "--config"])
        .arg(&cfg)
        .arg("--ulog")
        .arg(&log)
        .arg("--out")
        .arg(&m)
        .assert()
        .success()
        .stdout(predicate::str::contains("model vs log"));
    let chain = json(&m.join("chain.json"));
    let g = &chain["generator"];
    let src = g["sources"][0].as_str().unwrap();
    assert!(
        src.contains("px4_ulog") && src.contains("flight.ulg"),
        "{src}"
    );
    // the take-off roll and the landing are cut: the segment is the flight above 10 m/s
    let n = g["summary"]["n_samples"].as_u64().unwrap();
    assert!((600..900).contains(&n), "{n} samples");
    let v = g["summary"]["speed_range_mps"].as_array().unwrap();
    assert!(v[0].as_f64().unwrap() >= 10.0 - 1e-9, "{v:?}");
    let checks = json(&m.join("model_vs_log.json"));
    let c = &checks[0];
    assert!(c["mean_measured_w"].as_f64().unwrap() > 0.0);
    assert!(c["rmse_w"].as_f64().unwrap().is_finite());
    for ext in ["png", "svg", "csv"] {
        assert!(
            m.join("figures")
                .join(format!("model_vs_log.{ext}"))
                .is_file()
        );
    }
    // solve it at delta = 1 and fly it
    let sol = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--delta", "1", "--config"])
        .arg(&cfg)
        .arg("--ulog")
        .arg(&log)
        .arg("--out")
        .arg(&sol)
        .assert()
        .success();
    let s = json(&sol.join("solve.json"));
    assert_eq!(s["converged"], true);
    assert_eq!(s["bounds"]["verified"], true);
    assert!(
        s["mission"]["sources"][0]
            .as_str()
            .unwrap()
            .contains("flight.ulg")
    );
    let sim = dir.path().join("sim");
    suav()
        .args(["simulate", "--runs", "20", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(&sim)
        .assert()
        .success();
    let r = json(&sim.join("simulation.json"));
    assert_eq!(r["runs"].as_u64(), Some(20));
    assert!(r["mean_exit_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn broken_logs_are_refused_with_the_topic_named() {
    let dir = tempfile::tempdir().unwrap();
    let full = write_synthetic_fixed_wing(&SyntheticFlight::default());
    let no_speed = write_synthetic_fixed_wing(&SyntheticFlight {
        omit_topics: vec!["airspeed_validated".into(), "vehicle_local_position".into()],
        ..SyntheticFlight::default()
    });
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated.ulg",
            full[..full.len() * 2 / 3].to_vec(),
            "truncated",
        ),
        ("text.ulg", b"not a log at all".to_vec(), "not a ULog file"),
        ("no_speed.ulg", no_speed, "airspeed_validated"),
    ];
    for (name, bytes, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let out = dir.path().join(format!("out_{name}"));
        suav()
            .args(["mission", "--ulog"])
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure()
            .stderr(predicate::str::contains(needle).and(predicate::str::contains(name)));
        assert!(!out.exists(), "{name}: a refused log wrote output");
    }
}
