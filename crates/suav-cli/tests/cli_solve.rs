//! `suav solve` and `suav simulate` on a small configuration.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn suav() -> Command {
    Command::cargo_bin("suav").unwrap()
}

fn small_config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml")
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn solve(dir: &Path, extra: &[&str]) {
    suav()
        .args(["solve", "--quiet", "--config"])
        .arg(small_config())
        .args(extra)
        .arg("--out")
        .arg(dir)
        .assert()
        .success();
}

#[test]
fn solve_writes_the_solution_folder() {
    let dir = tempfile::tempdir().unwrap();
    // Plain value iteration named explicitly: its iteration count is pinned below.
    solve(
        dir.path(),
        &["--delta", "0.9", "--epsilon", "1e-9", "--method", "fast"],
    );
    for f in [
        "solution.sdcoc",
        "value.npy",
        "policy.npy",
        "config.toml",
        "mission.csv",
        "chain.json",
        "convergence.csv",
        "solve.json",
    ] {
        assert!(dir.path().join(f).is_file(), "missing {f}");
    }
    let s = json(&dir.path().join("solve.json"));
    assert_eq!(s["delta"].as_f64(), Some(0.9));
    assert_eq!(s["termination"], "converged");
    assert_eq!(s["grid"]["nodes"].as_u64(), Some(5 * 5 * 9));
    assert!(s["final_residual"].as_f64().unwrap() <= 1e-9);
    // The contraction's iteration count: about ln(1e-9) / ln(0.9) = 197.
    let it = s["iterations"].as_u64().unwrap();
    assert!((180..=215).contains(&it), "{it} iterations");
    let conv = std::fs::read_to_string(dir.path().join("convergence.csv")).unwrap();
    assert!(conv.starts_with("iteration,residual,seconds"));
    assert_eq!(conv.lines().count() as u64, it + 1);
}

#[test]
fn single_precision_storage_is_reported_and_close_to_double() {
    let dir = tempfile::tempdir().unwrap();
    let (d64, d32) = (dir.path().join("f64"), dir.path().join("f32"));
    solve(&d64, &["--delta", "0.9", "--method", "fast"]);
    solve(
        &d32,
        &["--delta", "0.9", "--precision", "f32", "--method", "fast"],
    );
    let (s64, s32) = (json(&d64.join("solve.json")), json(&d32.join("solve.json")));
    assert_eq!(s64["precision"], "f64");
    assert_eq!(s64["stop_tolerance"], s64["epsilon"]);
    assert_eq!(s32["precision"], "f32");
    assert_eq!(s32["termination"], "converged");
    // V <= 1 / (1 - 0.9) = 10: the f32 floor is 2 ulp there, 2 * 2^-20 ~ 1.9e-6.
    let floor = s32["stop_tolerance"].as_f64().unwrap();
    assert!(floor > 1e-10 && floor <= 2.0 * 2f64.powi(-20), "{floor}");
    // Rounded value iteration stays within (ulp / 2 + floor) / (1 - delta) of the f64 one.
    let v = |d: &Path| {
        sdcoc::Solution::load(&d.join("solution.sdcoc"))
            .unwrap()
            .value
    };
    let (a, b) = (v(&d64), v(&d32));
    assert_eq!(a.len(), b.len());
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        diff > 0.0 && diff <= 10.0 * (2f64.powi(-21) + floor),
        "{diff}"
    );
    // The layered methods keep V in f64: asking for f32 there is an error naming the field.
    suav()
        .args(["solve", "--quiet", "--config"])
        .arg(small_config())
        .args([
            "--precision",
            "f32",
            "--method",
            "policy_iteration",
            "--out",
        ])
        .arg(dir.path().join("pi"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("solver.precision"));
}

#[test]
fn an_iteration_cap_is_reported_as_not_converged() {
    let dir = tempfile::tempdir().unwrap();
    suav()
        .args(["solve", "--config"])
        .arg(small_config())
        .args(["--max-iterations", "5", "--out"])
        .arg(dir.path())
        .assert()
        .code(3)
        .stderr(predicate::str::contains("NOT converged"));
    let s = json(&dir.path().join("solve.json"));
    assert_eq!(s["converged"], false);
    assert_eq!(s["iterations"].as_u64(), Some(5));
}

#[test]
fn simulate_from_the_chain_and_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let sol = dir.path().join("sol");
    solve(&sol, &[]);
    let sim = dir.path().join("sim");
    suav()
        .args(["simulate", "--solution"])
        .arg(&sol)
        .args(["--soc0", "0.7", "--runs", "6", "--seed", "3", "--out"])
        .arg(&sim)
        .assert()
        .success()
        .stdout(predicate::str::contains("mean exit"));
    let s = json(&sim.join("simulation.json"));
    assert_eq!(s["runs"].as_u64(), Some(6));
    let mean = s["mean_exit_s"].as_f64().unwrap();
    assert!(mean > 100.0, "mean exit {mean}");
    let runs = std::fs::read_to_string(sim.join("runs.csv")).unwrap();
    assert!(runs.starts_with("run,exit_s,cause"));
    assert_eq!(runs.lines().count(), 7);
    let traj = std::fs::read_to_string(sim.join("trajectory.csv")).unwrap();
    assert!(traj.starts_with("t_s,soc,m_fr_g,p_fc_w,p_m_w,gamma_deg,p_b_w,split_fraction,u"));
    // Same seed, same numbers.
    let sim2 = dir.path().join("sim2");
    suav()
        .args(["simulate", "--solution"])
        .arg(&sol)
        .args(["--soc0", "0.7", "--runs", "6", "--seed", "3", "--out"])
        .arg(&sim2)
        .assert()
        .success();
    assert_eq!(
        runs,
        std::fs::read_to_string(sim2.join("runs.csv")).unwrap()
    );

    let rep = dir.path().join("rep");
    suav()
        .args(["simulate", "--replay", "--solution"])
        .arg(&sol)
        .args(["--soc0", "0.7", "--out"])
        .arg(&rep)
        .assert()
        .success()
        .stdout(predicate::str::contains("mission replayed"));
    let r = json(&rep.join("simulation.json"));
    assert_eq!(r["runs"].as_u64(), Some(1));
    assert_eq!(r["replay"], true);
    // The replayed trajectory follows the mission's own motor power.
    let mission = std::fs::read_to_string(sol.join("mission.csv")).unwrap();
    let p_m0: f64 = mission
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(8)
        .unwrap()
        .parse()
        .unwrap();
    let traj = std::fs::read_to_string(rep.join("trajectory.csv")).unwrap();
    let row: Vec<&str> = traj.lines().nth(1).unwrap().split(',').collect();
    assert!((row[4].parse::<f64>().unwrap() - p_m0).abs() < 1e-3);
}

#[test]
fn scenario_two_start_is_reported_as_unflyable() {
    let dir = tempfile::tempdir().unwrap();
    let sol = dir.path().join("sol");
    solve(&sol, &[]);
    suav()
        .args(["simulate", "--solution"])
        .arg(&sol)
        .args(["--soc0", "0.2", "--out"])
        .arg(dir.path().join("sim"))
        .assert()
        .success()
        .stdout(predicate::str::contains("cannot be flown"));
}

#[test]
fn a_damaged_solution_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sol = dir.path().join("sol");
    solve(&sol, &[]);
    let f = sol.join("solution.sdcoc");
    let mut bytes = std::fs::read(&f).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0xff;
    std::fs::write(&f, &bytes).unwrap();
    suav()
        .args(["simulate", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(dir.path().join("sim"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("solution.sdcoc"));
    std::fs::write(&f, &bytes[..n / 3]).unwrap();
    suav()
        .args(["simulate", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(dir.path().join("sim"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("solution.sdcoc"));
    suav()
        .args(["simulate", "--solution"])
        .arg(dir.path().join("nothing"))
        .arg("--out")
        .arg(dir.path().join("sim"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("manifest.json"));
}

#[test]
fn bad_solver_settings_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    suav()
        .args(["solve", "--delta", "1.5", "--out"])
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("solver.delta").and(predicate::str::contains("1.5")));
    suav()
        .args(["solve", "--method", "magic", "--out"])
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("magic"));
}

#[test]
fn simulate_rejects_impossible_starts() {
    let dir = tempfile::tempdir().unwrap();
    let sol = dir.path().join("sol");
    solve(&sol, &[]);
    for (flag, value, key) in [
        ("--soc0", "nan", "--soc0"),
        ("--mfr0", "nan", "simulation.m_fr0_g"),
        ("--pfc0", "inf", "simulation.p_fc0_w"),
        ("--runs", "0", "simulation.runs"),
    ] {
        suav()
            .args(["simulate", "--solution"])
            .arg(&sol)
            .args([flag, value, "--out"])
            .arg(dir.path().join("sim"))
            .assert()
            .failure()
            .stderr(predicate::str::contains(key));
    }
}
