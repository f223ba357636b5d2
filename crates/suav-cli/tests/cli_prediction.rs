//! The prediction with its error bars (issue 17): `suav simulate` of a delta = 1 solution on
//! the small configuration records and prints the policy's robust lower bound and its spread
//! over posterior samples of the chain beside the Monte Carlo mean.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{json, suav};

use predicates::prelude::*;
use std::path::Path;

fn small() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml")
}

#[test]
fn simulate_records_the_prediction_with_its_interval() {
    let dir = tempfile::tempdir().unwrap();
    let sol = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--delta", "1", "--config"])
        .arg(small())
        .arg("--out")
        .arg(&sol)
        .assert()
        .success();
    let sim = dir.path().join("sim");
    suav()
        .args(["simulate", "--uncertainty", "--runs", "20", "--soc0", "0.5"])
        .arg("--solution")
        .arg(&sol)
        .arg("--out")
        .arg(&sim)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("robust lower bound")
                .and(predicate::str::contains("95% interval"))
                .and(predicate::str::contains("Monte Carlo mean")),
        );
    let v = json(&sim.join("simulation.json"));
    let u = &v["prediction_uncertainty"];
    assert_eq!(u["status"], "available", "{u}");
    let f = |k: &str| u[k].as_f64().unwrap_or_else(|| panic!("{k} in {u}"));
    let (value, nominal, robust) = (f("value_s"), f("nominal_s"), f("robust_lower_s"));
    let (mean, q025, q975) = (
        f("posterior_mean_s"),
        f("posterior_q025_s"),
        f("posterior_q975_s"),
    );
    // The policy evaluated in the estimated chain is the solver's prediction (its own greedy
    // policy), the robust value lies below it, and the interval is ordered around the mean.
    assert!(
        (nominal - value).abs() <= 1e-3 * value,
        "{nominal} vs {value}"
    );
    assert!(
        (value - v["predicted_value_s"].as_f64().unwrap()).abs() <= 1e-9 * value,
        "{u}"
    );
    assert!(robust > 0.0 && robust <= nominal, "{robust} vs {nominal}");
    assert!(
        q025 <= mean && mean <= q975 && q025 < q975,
        "{q025} {mean} {q975}"
    );
    // The spread is the chain's: one HWFET cycle, a wide interval but not the whole axis.
    assert!(
        q975 - q025 > 0.01 * nominal && q975 - q025 < nominal,
        "{q025} {q975}"
    );
    assert_eq!(u["samples"], 20);
    assert_eq!(u["converged"], true);
    assert_eq!(u["confidence"], 0.95);
    let counts = &u["counts"];
    assert_eq!(counts["transitions"], 765, "one HWFET cycle: {counts}");
    assert!(counts["counted_rows"].as_u64().unwrap() >= 2);
    let flown = v["mean_exit_s"].as_f64().unwrap();
    assert!(flown > 0.0);

    // The same seed gives the same numbers; without --uncertainty they are left out.
    let again = dir.path().join("again");
    suav()
        .args(["simulate", "--uncertainty", "--runs", "20", "--soc0", "0.5"])
        .arg("--solution")
        .arg(&sol)
        .arg("--out")
        .arg(&again)
        .assert()
        .success();
    let w = json(&again.join("simulation.json"));
    for k in ["robust_lower_s", "posterior_q025_s", "posterior_q975_s"] {
        assert_eq!(w["prediction_uncertainty"][k], u[k]);
    }
    let none = dir.path().join("none");
    suav()
        .args(["simulate", "--runs", "3", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(&none)
        .assert()
        .success()
        .stdout(predicate::str::contains("robust lower bound").not());
    assert!(json(&none.join("simulation.json"))["prediction_uncertainty"].is_null());
}
