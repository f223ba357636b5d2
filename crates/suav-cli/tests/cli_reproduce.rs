//! `suav reproduce --quick` end to end, and the behaviour Section 5 of the paper describes
//! that the implementation must show (issue 5's "what must hold").

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use serde_json::Value;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Runs `suav reproduce --quick` once for all tests of this file.
fn reproduced() -> &'static (tempfile::TempDir, Value) {
    static RUN: OnceLock<(tempfile::TempDir, Value)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        Command::cargo_bin("suav")
            .unwrap()
            .args(["reproduce", "--quick", "--quiet", "--out"])
            .arg(dir.path())
            .assert()
            .success();
        let text = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        (dir, v)
    })
}

fn out() -> PathBuf {
    reproduced().0.path().to_path_buf()
}

fn summary() -> &'static Value {
    &reproduced().1
}

fn scenario(name: &str, delta: f64) -> &'static Value {
    summary()["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == name && e["delta"].as_f64() == Some(delta))
        .unwrap_or_else(|| panic!("no scenario {name} at delta {delta}"))
}

fn mean(name: &str, delta: f64) -> f64 {
    scenario(name, delta)["mean_exit_s"].as_f64().unwrap()
}

/// SOC median at time `t` (one of the 250 s marks).
fn median_soc_at(name: &str, delta: f64, t: f64) -> f64 {
    scenario(name, delta)["soc_median_by_time"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p[0].as_f64() == Some(t))
        .unwrap()[1]
        .as_f64()
        .unwrap()
}

#[test]
fn writes_the_documented_files() {
    let o = out();
    for f in [
        "summary.json",
        "summary.md",
        "polarization.csv",
        "mission/mission.csv",
        "mission/chain.json",
        "solve_delta_0.95/solution.sdcoc",
        "solve_delta_1/convergence.csv",
        "solve_delta_1/solve.json",
        "scenarios/delta_0.95/I/trajectory.csv",
        "scenarios/delta_1/II+/runs.csv",
        "scenarios/delta_1/III/soc_bands.csv",
        "table2/delta_0.99/convergence.csv",
        "table2/delta_1/solve.json",
    ] {
        assert!(o.join(f).is_file(), "missing {f}");
    }
    let s = summary();
    assert!(s["mission"]["mean_motor_power_w"].as_f64().unwrap() > 0.0);
    assert_eq!(s["mission"]["duration_s"].as_f64(), Some(6885.0));
    assert_eq!(s["scenarios"].as_array().unwrap().len(), 8);
    assert_eq!(s["table2"].as_array().unwrap().len(), 6);
    assert!(s["paper"]["table2"].is_array());
    let md = std::fs::read_to_string(o.join("summary.md")).unwrap();
    assert!(md.contains("| I |") && md.contains("9890"));
}

#[test]
fn scenario_two_as_printed_cannot_be_flown_and_says_so() {
    for delta in [0.95, 1.0] {
        let e = scenario("II", delta);
        assert_eq!(e["mean_exit_s"].as_f64(), Some(1.0));
        assert!(e["note"].as_str().unwrap().contains("t = 1 s"));
        assert_eq!(e["exit_causes"]["soc_low"], e["runs"]);
    }
}

#[test]
fn exit_times_are_ordered_i_iii_ii_plus() {
    for delta in [0.95, 1.0] {
        let (i, iii, iip) = (mean("I", delta), mean("III", delta), mean("II+", delta));
        assert!(
            i > iii && iii > iip,
            "delta {delta}: I {i}, III {iii}, II+ {iip}"
        );
    }
}

#[test]
fn low_soc_charges_early_high_soc_discharges() {
    // Section 5.3: from a low SOC the policy charges the battery early in the flight, from a
    // high SOC it discharges.
    for delta in [0.95, 1.0] {
        assert!(
            median_soc_at("II+", delta, 500.0) > 0.25,
            "II+ at delta {delta}"
        );
        assert!(
            median_soc_at("I", delta, 500.0) < 0.75,
            "I at delta {delta}"
        );
    }
}

#[test]
fn table2_iterations_fall_with_delta() {
    let rows = summary()["table2"].as_array().unwrap();
    let discounted: Vec<&Value> = rows
        .iter()
        .filter(|r| r["delta"].as_f64().unwrap() < 1.0)
        .collect();
    for w in discounted.windows(2) {
        assert!(w[0]["delta"].as_f64() > w[1]["delta"].as_f64());
        assert!(
            w[0]["iterations"].as_u64() > w[1]["iterations"].as_u64(),
            "{} vs {}",
            w[0],
            w[1]
        );
    }
    // The contraction's count: ln(epsilon) / ln(delta) within 10%.
    for r in &discounted {
        let d = r["delta"].as_f64().unwrap();
        let eps = summary()["settings"]["solver"]["epsilon"].as_f64().unwrap();
        let expected = eps.ln() / d.ln();
        let it = r["iterations"].as_f64().unwrap();
        assert!(
            (it / expected - 1.0).abs() < 0.1,
            "delta {d}: {it} vs {expected}"
        );
    }
}

#[test]
fn undiscounted_policy_flies_at_least_as_long_as_its_prediction_says() {
    // For delta = 1 the Monte Carlo mean agrees with V(x0) within its 95% interval, where the
    // start is away from the SOC bound (near it, the interpolation of V between the node at
    // SOC_min and the next one under-predicts: docs/discrepancies.md).
    for name in ["I", "III"] {
        let e = scenario(name, 1.0);
        let p = e["predicted_exit_s"].as_f64().unwrap();
        let (lo, hi) = (
            e["ci95_s"][0].as_f64().unwrap(),
            e["ci95_s"][1].as_f64().unwrap(),
        );
        assert!(
            (lo..=hi).contains(&p),
            "{name}: predicted {p}, 95% CI [{lo}, {hi}]"
        );
    }
    assert!(scenario("I", 0.95)["predicted_exit_s"].is_null());
}

/// `summary.json`, `compare.json`, `solve.json` and `simulation.json` read back as the
/// library's types, and those write them again to the same values: the files hold exactly
/// what the types hold.
#[test]
fn the_documents_read_back_as_their_types() {
    fn round_trip<T: serde::de::DeserializeOwned + serde::Serialize>(path: PathBuf) {
        let text = std::fs::read_to_string(&path).unwrap();
        let typed: T = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{} does not read as its type: {e}", path.display()));
        let file: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            serde_json::to_value(&typed).unwrap(),
            file,
            "{}",
            path.display()
        );
    }
    let out = out();
    round_trip::<suav::protocol::Summary>(out.join("summary.json"));
    round_trip::<suav::compare::CompareDocument>(out.join("compare").join("compare.json"));
    round_trip::<suav::compare::CompareDocument>(
        out.join("default_grid")
            .join("compare")
            .join("compare.json"),
    );
    for dir in ["solve_delta_1", "solve_delta_0.95", "table2/delta_0.99"] {
        round_trip::<suav::solution_dir::SolveDocument>(out.join(dir).join("solve.json"));
    }
    round_trip::<suav::experiment::SimulationRecord>(
        out.join("scenarios/delta_1/I/simulation.json"),
    );
}
