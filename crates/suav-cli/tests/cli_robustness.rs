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

/// A pooled mission of two logs: each log is a block (`block_kind` "logs"), of its own length,
/// counted with its own end (the second is flown in a loop: one transition more); all the logs
/// together give the full-data chain itself, so the nominal policy of both loses nothing, and
/// each log alone is replayed on the other.
#[test]
fn study_of_a_pooled_mission_takes_each_log_as_a_block() {
    let dir = tempfile::tempdir().unwrap();
    let trace = |name: &str, n: usize, speed: &dyn Fn(f64) -> f64| {
        let mut text = String::from("time_s,speed_mps\n");
        for t in 0..n {
            text.push_str(&format!("{t},{:.3}\n", speed(t as f64)));
        }
        std::fs::write(dir.path().join(name), text).unwrap();
    };
    trace("a.csv", 400, &|t| 15.0 + 5.0 * (t / 30.0).sin());
    trace("b.csv", 300, &|t| 12.0 + 8.0 * (t % 100.0) / 100.0);
    let cfg = dir.path().join("logs.toml");
    std::fs::write(
        &cfg,
        "[mission]\nrepetitions = 1\n\
         [[mission.sources]]\nkind = \"speed_elevation\"\nspeed = \"a.csv\"\n\
         [[mission.sources]]\nkind = \"speed_elevation\"\nspeed = \"b.csv\"\nend = \"loop\"\n\
         [mission.chain]\npower_bins = 6\ngamma_bins = 3\n\
         [grid.p_fc]\npoints = 9\n[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\n\
         [grid.fuel_g]\nmin = 2.0\nmax = 9.0\npoints = 5\n\
         [solver]\nepsilon = 1e-8\n[simulation]\nruns = 8\nmax_steps = 20000\n",
    )
    .unwrap();
    let v = small_study(
        &cfg,
        &dir.path().join("rob"),
        &[
            "--cycles",
            "1,2",
            "--resamples",
            "1",
            "--variants",
            "nominal,prior",
            "--posterior-samples",
            "0",
            "--starts",
            "0.5",
        ],
    );
    assert_eq!(v["block_kind"], "logs");
    assert_eq!(v["blocks"], 2);
    assert_eq!(v["block_transitions"], serde_json::json!([399, 300]));
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2 * 2 * 2);
    let case = |amount: u64, variant: &str| {
        cases
            .iter()
            .find(|c| c["amount"] == amount && c["resample"].is_null() && c["variant"] == variant)
            .unwrap()
    };
    // The first log alone: its 400 samples, 399 s of data, replayed on the other log.
    let one = case(1, "nominal");
    assert_eq!(one["samples"], 400);
    assert!((one["minutes"].as_f64().unwrap() - 399.0 / 60.0).abs() < 1e-12);
    let replay_full = |c: &Value| c["starts"][0]["replay_full_mean_s"].as_f64().unwrap();
    assert!(one["starts"][0]["replay_mean_s"].as_f64().unwrap() > 0.0);
    // The resample (seed 17) draws the second log alone, and is replayed on the first: the
    // full-data policy's replay there differs from the one on the second log.
    let resampled = cases
        .iter()
        .find(|c| c["amount"] == 1 && c["resample"] == 0 && c["variant"] == "nominal")
        .unwrap();
    assert_eq!(resampled["blocks"], serde_json::json!([1]));
    assert!(replay_full(resampled) != replay_full(one));
    // Both logs: the full-data chain, the full-data policy, the same flights.
    let both = case(2, "nominal");
    assert_eq!(both["samples"], 399 + 300 + 1);
    assert!(both["starts"][0]["replay_mean_s"].is_null());
    let loss = both["starts"][0]["loss"].as_f64().unwrap();
    assert!(loss.abs() < 1e-9, "{loss}");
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

/// `--variants nominal,prior,percentile`: only those policies are solved, each with its
/// posterior lower bound (the 5% quantile of its value over chains drawn from the case's
/// posterior), which lies below the policy's own prediction; the table has the bound's
/// coverage column; the percentile policy is, per start, the other with the larger bound, and
/// promises that bound. `--cells own`: each case's chain on its own cells.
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
            "nominal,prior,percentile",
            "--posterior-samples",
            "6",
            "--prior-reach",
            "2",
        ],
    );
    assert_eq!(
        v["config"]["variants"],
        serde_json::json!(["nominal", "prior", "percentile"])
    );
    assert_eq!(v["config"]["prior"]["reach"], 2);
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    for amount in [1, 3] {
        let of = |variant: &str| {
            cases
                .iter()
                .find(|c| c["amount"] == amount && c["variant"] == variant)
                .unwrap()
        };
        let (n, p, best) = (of("nominal"), of("prior"), of("percentile"));
        for s in 0..2 {
            let low = |c: &Value| c["starts"][s]["posterior_low_s"].as_f64().unwrap();
            let r = &best["starts"][s];
            let chosen = if low(n) >= low(p) { n } else { p };
            assert_eq!(r["chosen"], chosen["variant"]);
            assert_eq!(r["posterior_low_s"], chosen["starts"][s]["posterior_low_s"]);
            assert_eq!(r["promise_s"].as_f64().unwrap(), low(best));
            assert_eq!(r["loss"], chosen["starts"][s]["loss"]);
            assert_eq!(r["flown_mean_s"], chosen["starts"][s]["flown_mean_s"]);
            let below = low(best) <= r["flown_ci95_s"][0].as_f64().unwrap();
            assert_eq!(r["covered"].as_bool(), Some(below));
            assert_eq!(r["covered"], r["posterior_covered"]);
            assert!(n["starts"][s]["chosen"].is_null());
        }
    }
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
    assert!(md.contains("The percentile policy's choice"), "{md}");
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
    // The percentile policy chooses among those before it, by their posterior bounds.
    for (variants, samples, field) in [
        ("percentile,nominal", "6", "robustness.variants"),
        ("percentile", "6", "robustness.variants"),
        ("nominal,percentile", "0", "robustness.posterior_samples"),
    ] {
        suav()
            .args(["robustness", "--cycles", "1", "--variants", variants])
            .args(["--posterior-samples", samples])
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(dir.path().join("rob_bad"))
            .assert()
            .failure()
            .stderr(predicate::str::contains(field));
    }
    assert!(!dir.path().join("rob_bad").exists());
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
