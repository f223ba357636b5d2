//! `suav robustness` on a small configuration: the study's files, its cases and the checks of
//! its settings.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;

fn suav() -> Command {
    Command::cargo_bin("suav").unwrap()
}

/// The small configuration of the other CLI tests, flown three times (three blocks).
fn config(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("cfg.toml");
    std::fs::write(
        &path,
        "[mission]\nrepetitions = 3\n[mission.chain]\npower_bins = 6\ngamma_bins = 3\n\
         [grid.p_fc]\npoints = 9\n[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\n\
         [grid.fuel_g]\nmin = 2.0\nmax = 9.0\npoints = 5\n\
         [solver]\nepsilon = 1e-8\n[simulation]\nruns = 8\nmax_steps = 20000\n",
    )
    .unwrap();
    path
}

#[test]
fn study_writes_its_cases_table_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let out = dir.path().join("rob");
    suav()
        .args([
            "robustness",
            "--quiet",
            "--cycles",
            "1,3",
            "--resamples",
            "1",
            "--runs",
            "6",
            "--starts",
            "0.5,0.8",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap())
            .unwrap();
    let cases = v["cases"].as_array().unwrap();
    // 2 amounts x (first + 1 resample) x 4 policies.
    assert_eq!(cases.len(), 16);
    for c in cases {
        assert_eq!(c["starts"].as_array().unwrap().len(), 2);
        for s in c["starts"].as_array().unwrap() {
            assert!(s["flown_mean_s"].as_f64().unwrap() > 0.0);
        }
        if c["variant"] == "robust" || c["variant"] == "robust_row" {
            let s = &c["starts"][0];
            // The robust promise is its certified lower bound, below its own prediction.
            assert!(s["bound_s"].as_f64().unwrap() <= s["predicted_s"].as_f64().unwrap() + 1e-9);
        }
        // The first cycle's chain is replayed on the two held-out cycles; all three have none.
        let held_out = c["amount"] == 1 && c["resample"].is_null();
        for s in c["starts"].as_array().unwrap() {
            if held_out {
                assert!(s["replay_mean_s"].as_f64().unwrap() > 0.0);
                assert!(s["replay_loss"].as_f64().is_some());
            }
            if c["amount"] == 3 {
                assert!(s["replay_mean_s"].is_null());
            }
        }
    }
    // All the data, no prior: the full-data chain's transitions (the cells' representatives
    // differ slightly: a block's last sample is also the next one's first), so about no loss.
    let all = cases
        .iter()
        .find(|c| c["amount"] == 3 && c["resample"].is_null() && c["variant"] == "nominal")
        .unwrap();
    let loss = all["starts"][0]["loss"].as_f64().unwrap();
    assert!(loss.abs() < 0.05, "{loss}");
    assert_eq!(v["summary"].as_array().unwrap().len(), 2 * 4 * 2);
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains("| robust |") && md.contains("| robust_row |"));
    assert!(out.join("figures/robustness_learning_curve.svg").exists());
}

#[test]
fn study_refuses_more_cycles_than_the_mission_has() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    suav()
        .args(["robustness", "--quiet", "--cycles", "4", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path().join("rob"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("robustness.amounts"));
}

/// `suav solve --robust` at delta = 1: the robust value lies below the nominal prediction,
/// its certified lower bound below it, and the per-row level gives smaller radii.
#[test]
fn robust_solve_records_its_lower_bound() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let record = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        suav()
            .args([
                "solve",
                "--quiet",
                "--delta",
                "1",
                "--epsilon",
                "1e-3",
                "--robust",
            ])
            .args(extra)
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("solve.json")).unwrap())
                .unwrap();
        assert_eq!(s["converged"], true);
        s["robust"].clone()
    };
    let all = record(&[], "all");
    assert_eq!(all["confidence"].as_f64(), Some(0.95));
    assert_eq!(all["statement"], "all_rows");
    // Per start: 0 < certified bound <= robust value <= nominal prediction.
    let ordered = |record: &Value| {
        let starts = record["starts"].as_array().unwrap();
        assert_eq!(starts.len(), 3);
        for s in starts {
            let (lb, v, nom) = (
                s["lower_bound_s"].as_f64().unwrap(),
                s["robust_value_s"].as_f64().unwrap(),
                s["nominal_prediction_s"].as_f64().unwrap(),
            );
            assert!(
                0.0 < lb && lb <= v + 1e-9 && v <= nom + 1e-2,
                "{lb} {v} {nom}"
            );
        }
    };
    ordered(&all);
    // The Dirichlet credible balls: the same statement, smaller radii, and the bound still
    // below the robust value below the nominal prediction.
    let dir = record(&["--robust-set", "dirichlet"], "dirichlet");
    assert_eq!(dir["shape"], "dirichlet");
    assert_eq!(all["shape"], "l1");
    let median = |r: &Value| r["radius_range"][1].as_f64().unwrap();
    assert!(
        median(&dir) < median(&all),
        "{} {}",
        median(&dir),
        median(&all)
    );
    ordered(&dir);
    // The per-row statement's radii against the union bound's: the library's
    // `robustness::tests::per_row_radii_are_smaller_than_the_union_bounds` (its robust solve
    // on this configuration at 0.9 reached the iteration cap, and is not run here).
}

/// `suav robustness --quiet --runs 4 ARGS --config CFG --out OUT` on the small
/// configuration: its `robustness.json`.
fn small_study(cfg: &std::path::Path, out: &std::path::Path, args: &[&str]) -> Value {
    suav()
        .args(["robustness", "--quiet", "--runs", "4"])
        .args(args)
        .arg("--config")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .assert()
        .success();
    serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap()).unwrap()
}

/// `--variants nominal,prior`: only those policies are solved, each with its posterior lower
/// bound (the 5% quantile of its value over chains drawn from the case's posterior), which
/// lies below the policy's own prediction; the table has the bound's coverage column.
/// `--cells own`: each case's chain on its own cells.
#[test]
fn study_of_chosen_variants_with_posterior_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let out = dir.path().join("rob_np");
    let v = small_study(
        &cfg,
        &out,
        &[
            "--cycles",
            "1,3",
            "--resamples",
            "0",
            "--starts",
            "0.5,0.8",
            "--variants",
            "nominal,prior",
            "--posterior-samples",
            "6",
            "--prior-reach",
            "2",
        ],
    );
    assert_eq!(
        v["config"]["variants"],
        serde_json::json!(["nominal", "prior"])
    );
    assert_eq!(v["config"]["prior"]["reach"], 2);
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    for c in cases {
        for s in c["starts"].as_array().unwrap() {
            let low = s["posterior_low_s"].as_f64().unwrap();
            let predicted = s["predicted_s"].as_f64().unwrap();
            assert!(0.0 < low && low <= predicted, "{low} {predicted}");
            let below = low <= s["flown_ci95_s"][0].as_f64().unwrap();
            assert_eq!(s["posterior_covered"].as_bool(), Some(below));
        }
    }
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains("posterior 5% bound covers"), "{md}");
    assert!(!md.contains("robust"), "{md}");
    // Each case on its own cells: the first cycle's chain binned over its own range.
    let o = small_study(
        &cfg,
        &dir.path().join("rob_own"),
        &[
            "--cycles",
            "1",
            "--resamples",
            "0",
            "--starts",
            "0.5",
            "--variants",
            "nominal",
            "--posterior-samples",
            "0",
            "--cells",
            "own",
        ],
    );
    assert_eq!(o["config"]["cells"], "own");
    assert_eq!(v["config"]["cells"], "full");
    let case = &o["cases"][0];
    assert!(case["states"].as_u64().unwrap() > 0);
    assert!(case["starts"][0]["posterior_low_s"].is_null());
    assert!(case["starts"][0]["flown_mean_s"].as_f64().unwrap() > 0.0);
    // An unknown policy is refused by name.
    suav()
        .args(["robustness", "--variants", "nominal,best", "--out"])
        .arg(dir.path().join("x"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("best"));
}

#[test]
fn robust_flags_need_robust() {
    let dir = tempfile::tempdir().unwrap();
    suav()
        .args(["solve", "--robust-confidence", "0.9", "--out"])
        .arg(dir.path().join("x"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("--robust"));
}

#[test]
fn study_with_kl_boxes_records_the_shape_and_bounds_below_its_predictions() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let out = dir.path().join("rob_kl");
    suav()
        .args([
            "robustness",
            "--quiet",
            "--cycles",
            "1",
            "--resamples",
            "0",
            "--runs",
            "4",
            "--starts",
            "0.5",
            "--robust-set",
            "kl",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap())
            .unwrap();
    assert_eq!(v["config"]["shape"], "kl");
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    let nominal = &cases.iter().find(|c| c["variant"] == "prior").unwrap()["starts"][0];
    for c in cases
        .iter()
        .filter(|c| c["variant"] == "robust" || c["variant"] == "robust_row")
    {
        let s = &c["starts"][0];
        assert!(s["bound_s"].as_f64().unwrap() <= s["predicted_s"].as_f64().unwrap() + 1e-9);
        // The worst case over the boxes lies below the prior chain's own prediction.
        assert!(
            s["predicted_s"].as_f64().unwrap() <= nominal["predicted_s"].as_f64().unwrap() + 1e-6
        );
    }
}
