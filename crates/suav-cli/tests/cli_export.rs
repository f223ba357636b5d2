//! `suav export` and `suav policy` on a solve of configs/small.toml: the files, export.json,
//! the closed-loop comparison, one decision by hand, and errors that name the argument.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn small_config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml")
}

fn suav() -> Command {
    Command::cargo_bin("suav").unwrap()
}

fn solve(dir: &Path) {
    suav()
        .args(["solve", "--quiet", "--config"])
        .arg(small_config())
        .arg("--out")
        .arg(dir)
        .assert()
        .success();
}

#[test]
fn export_and_policy() {
    let tmp = tempfile::tempdir().unwrap();
    let sol = tmp.path().join("sol");
    solve(&sol);
    let out = tmp.path().join("export");
    suav()
        .args([
            "export",
            "--format",
            "both",
            "--fly",
            "--runs",
            "4",
            "--noise-pm-w",
            "5",
            "--solution",
        ])
        .arg(&sol)
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("exported"));
    for f in [
        "suav_policy.h",
        "suav_policy.c",
        "suav_policy.rs",
        "export.json",
        "closed_loop.json",
        "manifest.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let v: Value =
        serde_json::from_slice(&std::fs::read(out.join("export.json")).unwrap()).unwrap();
    assert_eq!(v["mode"], "table");
    assert_eq!(v["packing"], "base3");
    assert_eq!(v["nodes_differing_from_the_solution_policy"], 0);
    assert_eq!(v["sizes"]["nodes"], 5 * 5 * 9);
    let c: Value =
        serde_json::from_slice(&std::fs::read(out.join("closed_loop.json")).unwrap()).unwrap();
    let flights = c["flights"].as_array().unwrap();
    assert_eq!(flights.len(), 3 * 2);
    for f in flights {
        assert_eq!(f["exported_s"].as_array().unwrap().len(), 4);
        assert!(f["in_memory_mean_s"].as_f64().unwrap() > 0.0);
    }
    // C only, another prefix.
    let out2 = tmp.path().join("c_only");
    suav()
        .args([
            "export",
            "--format",
            "c",
            "--prefix",
            "fc_split",
            "--packing",
            "two-bit",
            "--rule",
            "vote",
            "--solution",
        ])
        .arg(&sol)
        .arg("--out")
        .arg(&out2)
        .assert()
        .success();
    assert!(out2.join("fc_split.c").is_file() && !out2.join("fc_split.rs").exists());
    // The lookahead mode, flown on the same sequences.
    let out3 = tmp.path().join("lookahead");
    suav()
        .args([
            "export",
            "--mode",
            "lookahead",
            "--format",
            "rust",
            "--fly",
            "--runs",
            "4",
        ])
        .args(["--noise-soc", "0.001", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(&out3)
        .assert()
        .success();
    let v: Value =
        serde_json::from_slice(&std::fs::read(out3.join("export.json")).unwrap()).unwrap();
    assert_eq!(v["mode"], "lookahead");
    assert!(v["q_difference_bound"].as_f64().unwrap() > 0.0);
    let c: Value =
        serde_json::from_slice(&std::fs::read(out3.join("closed_loop.json")).unwrap()).unwrap();
    assert_eq!(c["flights"].as_array().unwrap().len(), 3);
    assert!(out3.join("suav_policy.rs").is_file() && !out3.join("suav_policy.c").exists());
    // The closed loop of `simulate` flown by an export.
    suav()
        .args([
            "simulate",
            "--policy",
            "lookahead",
            "--runs",
            "2",
            "--solution",
        ])
        .arg(&sol)
        .arg("--out")
        .arg(tmp.path().join("sim_lookahead"))
        .assert()
        .success();
    // The controller flown is recorded.
    let rec =
        suav::experiment::SimulationRecord::read(&tmp.path().join("sim_lookahead/simulation.json"))
            .unwrap();
    assert_eq!(rec.policy, "lookahead");
    // Refusals name the argument.
    suav()
        .args(["export", "--prefix", "9x", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(tmp.path().join("y"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("--prefix"));
    // One decision, as JSON and as text.
    let o = suav()
        .args([
            "policy",
            "--soc",
            "0.5",
            "--mfr",
            "5",
            "--pfc",
            "300",
            "--pm",
            "250",
            "--climb-deg",
            "0",
            "--json",
            "--solution",
        ])
        .arg(&sol)
        .assert()
        .success();
    let d: Value = serde_json::from_slice(&o.get_output().stdout).unwrap();
    assert_eq!(d["q"].as_array().unwrap().len(), 3);
    assert!([-1, 0, 1].contains(&d["control"].as_i64().unwrap()));
    assert_eq!(d["admissible"], true);
    suav()
        .args([
            "policy",
            "--soc",
            "0.5",
            "--mfr",
            "5",
            "--pfc",
            "300",
            "--pm",
            "250",
            "--solution",
        ])
        .arg(&sol)
        .assert()
        .success()
        .stdout(predicate::str::contains("control u ="))
        .stdout(predicate::str::contains("Q(u = +1)"));
    suav()
        .args([
            "policy",
            "--soc",
            "NaN",
            "--mfr",
            "5",
            "--pfc",
            "300",
            "--pm",
            "250",
            "--solution",
        ])
        .arg(&sol)
        .assert()
        .failure()
        .stderr(predicate::str::contains("--soc"));
}

/// `--format mat` writes the solution as a MAT-file (v7, the MATLAB 5 header), listed in the
/// folder's manifest; scipy reads it back in the Python suite (`test_matfile.py`).
#[test]
fn export_as_mat_file() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    solve(&d.join("sol"));
    let out = d.join("mat");
    suav()
        .args(["export", "--format", "mat", "--solution"])
        .arg(d.join("sol"))
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let bytes = std::fs::read(out.join("solution.mat")).unwrap();
    assert!(
        bytes.starts_with(b"MATLAB 5.0 MAT-file"),
        "{:?}",
        &bytes[..32]
    );
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("solution.mat"), "{manifest}");
}
