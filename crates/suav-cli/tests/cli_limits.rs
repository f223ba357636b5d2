//! Sizes checked before anything is allocated, and physically meaningless inputs refused
//! with the quantity named (issue 16: "sizes are not checked up front", "physically
//! meaningless inputs pass silently"): each class with the failing example and more.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{suav, write};

use predicates::prelude::*;
use std::path::Path;

/// `suav mission` with the given arguments fails, says `needle`, and writes no output folder.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let out = dir.join("out");
    suav()
        .arg("mission")
        .args(args)
        .arg("--out")
        .arg(&out)
        .current_dir(dir)
        .assert()
        .failure()
        .stderr(predicate::str::contains(needle));
    assert!(
        !out.exists(),
        "{args:?}: a refused run created its output folder"
    );
}

#[test]
fn long_traces_and_profiles_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    // the examples: last time 1e19 s (capacity overflow) and 1e9 s (8 GB)
    for last in ["1e19", "1e9", "3e6"] {
        write(
            dir.path(),
            "s.csv",
            &format!("time_s,speed_mps\n0,15\n{last},15\n"),
        );
        refused(dir.path(), &["--speed", "s.csv"], "mission.max_samples");
    }
    // elevation distances of 1e11 m and 1e25 m (and 1e8 m: 3.3 million points at 30 m)
    for last in ["1e11", "1e25", "1e8"] {
        write(
            dir.path(),
            "e.csv",
            &format!("distance_m,elevation_m\n0,100\n{last},100\n"),
        );
        refused(dir.path(), &["--elevation", "e.csv"], "mission.max_samples");
    }
    // the limit is a setting: a tiny one refuses even the default mission, naming itself
    write(dir.path(), "c.toml", "[mission]\nmax_samples = 1000\n");
    refused(
        dir.path(),
        &["--config", "c.toml"],
        "`mission.max_samples`: 1000",
    );
}

#[test]
fn grids_too_large_are_refused_with_their_memory() {
    let dir = tempfile::tempdir().unwrap();
    let solve = |grid: &str, needle: &str| {
        let cfg = write(dir.path(), "g.toml", grid);
        let out = dir.path().join("sol");
        suav()
            .args(["solve", "--quiet", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure()
            .stderr(predicate::str::contains(needle));
        assert!(
            !out.exists(),
            "{grid}: a refused solve created its output folder"
        );
    };
    // the example: 10 million SOC points
    solve("[grid.soc]\npoints = 10000000\n", "grid.soc.points");
    // each axis allowed, the product not: 5000 x 16 x 46 = 3.7 million nodes
    solve("[grid.soc]\npoints = 5000\n", "grid.max_nodes");
    solve(
        "[grid.soc]\npoints = 2000\n[grid.p_fc]\npoints = 2000\n",
        "GiB",
    );
    // and the limit is a setting
    solve("[grid]\nmax_nodes = 100\n", "max_nodes");
}

#[test]
fn flight_conditions_outside_the_models_envelope_are_refused() {
    for (args, needle) in [
        (
            vec!["--speed-mps", "20", "--climb-deg", "180"],
            "gamma_deg = 180",
        ),
        (
            vec!["--speed-mps", "20", "--climb-deg", "720"],
            "gamma_deg = 720",
        ),
        (
            vec!["--speed-mps", "20", "--altitude-m", "30000"],
            "altitude_m = 30000",
        ),
        (vec!["--speed-mps", "1e6"], "speed_mps = 1000000"),
        (
            vec!["--speed-mps", "20", "--altitude-m", "NaN"],
            "altitude_m",
        ),
    ] {
        suav().arg("power").args(&args).assert().failure().stderr(
            predicate::str::contains(needle)
                .and(predicate::str::contains("FlightCondition {").not()),
        );
    }
    // a speed trace at 1e6 m/s names the envelope instead of a motor power of 2e19 W
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "s.csv", "time_s,speed_mps\n0,1e6\n100,1e6\n");
    refused(
        dir.path(),
        &["--speed", "s.csv"],
        "outside the models' envelope",
    );
}

#[test]
fn samples_no_control_can_fly_are_said_so() {
    let dir = tempfile::tempdir().unwrap();
    // 3 kW of motor power: more than the fuel cell (795 W) and the battery together
    let mut s = String::from("time_s,motor_power_w,gamma_deg\n");
    for k in 0..50 {
        let p = if k % 10 == 0 { 3000.0 } else { 100.0 };
        s.push_str(&format!("{k},{p},0\n"));
    }
    write(dir.path(), "p.csv", &s);
    suav()
        .args(["mission", "--power-trace", "p.csv", "--out", "m"])
        .current_dir(dir.path())
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "5 of 50 samples need more motor power",
        ));
}

/// A solve whose estimated time (`suav::limits`) is beyond `solver.max_estimated_hours` is
/// refused before anything is written, with the estimate, the limit and the key; the same
/// request with the limit raised runs (and, here, converges in seconds: the estimate at
/// `delta = 1` is what the iteration cap allows).
#[test]
fn solves_estimated_too_long_are_refused_with_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let small = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml"),
    )
    .unwrap();
    let solve = |extra: &str| {
        // small.toml's [solver] table at delta = 1, with the extra keys
        let text = small.replace(
            "[solver]\ndelta = 0.95\n",
            &format!("[solver]\ndelta = 1.0\n{extra}"),
        );
        let cfg = write(dir.path(), "t.toml", &text);
        let out = dir.path().join("sol");
        let _ = std::fs::remove_dir_all(&out);
        let mut cmd = suav();
        cmd.args(["solve", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .arg("--accept-unconverged");
        (cmd, out)
    };
    let refused = |extra: &str, args: &[&str], needles: &[&str]| {
        let (mut cmd, out) = solve(extra);
        let o = cmd.args(args).output().unwrap();
        assert!(!o.status.success(), "{extra}: accepted");
        common::has_all(&o.stderr, needles);
        assert!(
            !out.exists(),
            "{extra}: a refused solve created its output folder"
        );
    };
    // a cap of 1e11 passes at delta = 1: the cap is the only bound, about 10^3 hours
    refused(
        "max_iterations = 100000000000\n",
        &[],
        &[
            "`solver.max_estimated_hours`: 24",
            "estimate, at most",
            " h (",
            "by the cap solver.max_iterations",
            "larger solver.max_estimated_hours",
        ],
    );
    // the same on the command line, plain value iteration
    let (mut cmd, out) = solve("");
    cmd.args(["--method", "fast", "--max-iterations", "100000000000"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("solver.max_estimated_hours"));
    assert!(!out.exists());
    // a discounted solve beyond a small limit names epsilon and delta as what to change
    refused(
        "max_estimated_hours = 1e-9\n",
        &["--delta", "0.95"],
        &[
            "`solver.max_estimated_hours`: 0.000000001",
            "by the contraction rule",
            "solver.epsilon",
        ],
    );
    // raised, the first request runs and prints its estimate
    let (mut cmd, out) = solve("max_iterations = 100000000000\nmax_estimated_hours = 1e6\n");
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::has_all(
        &o.stderr,
        &["estimated at most", "by the cap solver.max_iterations"],
    );
    assert!(out.join("manifest.json").exists());
    // a limit that is not a positive number is refused by its name
    refused(
        "max_estimated_hours = 0\n",
        &[],
        &["`solver.max_estimated_hours`: 0"],
    );
}
