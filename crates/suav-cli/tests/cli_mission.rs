//! CLI tests of `suav mission`: the default mission, the gamma = 0 variant, user data, and bad
//! input leaving the output folder untouched.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::suav;

use predicates::prelude::*;
use std::path::Path;

fn chain_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("chain.json")).unwrap()).unwrap()
}

fn check_rows(v: &serde_json::Value) {
    let n = v["cells"].as_array().unwrap().len();
    let rows = v["transitions"].as_array().unwrap();
    assert_eq!(rows.len(), n);
    for row in rows {
        let sum: f64 = row
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e[1].as_f64().unwrap())
            .sum();
        assert!((sum - 1.0).abs() < 1e-9, "row sums to {sum}");
    }
}

#[test]
fn default_mission_writes_table_and_chain() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    suav()
        .args(["mission", "--out"])
        .arg(&out)
        .current_dir(dir.path())
        .assert()
        .success()
        .stdout(
            predicate::str::contains("duration            6885 s")
                .and(predicate::str::contains("motor power"))
                .and(predicate::str::contains("occupied")),
        );
    let csv = std::fs::read_to_string(out.join("mission.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,speed_mps,accel_mps2,gamma_deg,gamma_rate_degps,altitude_m,rho_kgpm3,thrust_n,motor_power_w"
    );
    assert_eq!(lines.count(), 6886);
    let v = chain_json(&out);
    assert_eq!(v["axes"][0]["name"], "motor_power_w");
    assert_eq!(v["axes"][1]["name"], "gamma_deg");
    assert_eq!(v["axes"][0]["edges"].as_array().unwrap().len(), 21);
    assert_eq!(v["axes"][1]["edges"].as_array().unwrap().len(), 10);
    assert_eq!(v["cells"].as_array().unwrap().len(), 180);
    assert_eq!(v["cells"][0]["representative"].as_array().unwrap().len(), 2);
    check_rows(&v);
    assert!(v["warnings"].is_array());
}

#[test]
fn gamma_zero_has_one_axis() {
    let dir = tempfile::tempdir().unwrap();
    suav()
        .args(["mission", "--gamma-zero", "--out"])
        .arg(dir.path())
        .assert()
        .success()
        .stdout(predicate::str::contains("gamma = 0"));
    let v = chain_json(dir.path());
    assert_eq!(v["axes"].as_array().unwrap().len(), 1);
    assert_eq!(v["cells"].as_array().unwrap().len(), 20);
    check_rows(&v);
}

#[test]
fn user_data_and_config() {
    let dir = tempfile::tempdir().unwrap();
    let speed = dir.path().join("s.csv");
    std::fs::write(&speed, "time_s,speed_mph\n0,30\n100,40\n200,30\n").unwrap();
    let elev = dir.path().join("e.csv");
    std::fs::write(&elev, "distance_m,elevation_m\n0,100\n1000,150\n2000,120\n").unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[mission]\nrepetitions = 2\nterrain_smoothing_window_m = 200.0\n[mission.chain]\npower_bins = 4\ngamma_edges_deg = [-10.0, 0.0, 10.0]\n",
    )
    .unwrap();
    let out = dir.path().join("o");
    suav()
        .args(["mission", "--config"])
        .arg(&cfg)
        .arg("--speed")
        .arg(&speed)
        .arg("--elevation")
        .arg(&elev)
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("duration            400 s")
                .and(predicate::str::contains("flown back and forth")),
        );
    let v = chain_json(&out);
    assert_eq!(v["cells"].as_array().unwrap().len(), 8);
    assert!(
        v["warnings"][0]
            .as_str()
            .unwrap()
            .contains("back and forth")
    );
    check_rows(&v);
}

#[test]
fn bad_input_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let speed = dir.path().join("bad.csv");
    std::fs::write(&speed, "time_s,speed_mps\n0,1.0\n1,-2.0\n").unwrap();
    let out = dir.path().join("o");
    suav()
        .args(["mission", "--speed"])
        .arg(&speed)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("bad.csv:3").and(predicate::str::contains("negative speed")),
        );
    assert!(!out.exists());
    // An existing output folder is left as it was.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("chain.json"), "old").unwrap();
    suav()
        .args(["mission", "--elevation"])
        .arg(dir.path().join("missing.gpx"))
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("missing.gpx").and(predicate::str::contains("cannot read")),
        );
    assert_eq!(
        std::fs::read_to_string(out.join("chain.json")).unwrap(),
        "old"
    );
    assert!(!out.join("mission.csv").exists());
}

#[test]
fn bad_config_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "[mission]\nstall_floor_mps = -3.0\n").unwrap();
    suav()
        .args(["mission", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path().join("o"))
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("mission.stall_floor_mps").and(predicate::str::contains("-3")),
        );
    assert!(!dir.path().join("o").exists());
}
