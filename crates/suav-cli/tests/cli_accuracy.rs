//! Non-uniform grids on the command line: the axis forms of `[grid.*]`, a solve and simulate
//! on a graded grid, and `suav accuracy` on a small configuration.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{json, suav};

use predicates::prelude::*;
use std::path::Path;

/// The small configuration of the other CLI tests, with the given grid block.
fn config(dir: &Path, grid: &str) -> std::path::PathBuf {
    let path = dir.join("cfg.toml");
    std::fs::write(
        &path,
        format!(
            "[mission]\nrepetitions = 1\n[mission.chain]\npower_bins = 6\ngamma_bins = 3\n\
             [solver]\nepsilon = 1e-8\n[simulation]\nruns = 8\nmax_steps = 20000\n{grid}"
        ),
    )
    .unwrap();
    path
}

const GRADED: &str = "[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\n\
    grade = { toward = \"min\", first_step = 0.002, growth = 2.0 }\n\
    [grid.fuel_g]\nnodes = [2.0, 3.0, 5.0, 9.0]\n[grid.p_fc]\npoints = 9\n";

#[test]
fn graded_and_explicit_axes_solve_and_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), GRADED);
    let out = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--delta", "1", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let s = json(&out.join("solve.json"));
    // SOC: 0.2 + 0.002, 0.006, 0.014, 0.03, 0.062 inside the first cell (width 0.15), then
    // uniform.
    let soc: Vec<f64> = s["grid"]["soc_nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(soc.len(), 5 + 5, "{soc:?}");
    assert!((soc[1] - 0.202).abs() < 1e-12 && (soc[4] - 0.23).abs() < 1e-12);
    assert_eq!(s["grid"]["fuel_points"].as_u64(), Some(4));
    assert_eq!(s["converged"], true);
    // The effective configuration written beside the solution parses back to the same grid.
    let eff = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(eff.contains("first_step"), "{eff}");
    suav()
        .args(["simulate", "--soc0", "0.205", "--runs", "8", "--solution"])
        .arg(&out)
        .arg("--out")
        .arg(dir.path().join("sim"))
        .assert()
        .success()
        .stdout(predicate::str::contains("predicted by the solver"));
    let sim = json(&dir.path().join("sim").join("simulation.json"));
    assert!(sim["mean_exit_s"].as_f64().unwrap() > 100.0, "{sim}");
}

#[test]
fn bad_axes_are_refused_with_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (grid, key) in [
        (
            "[grid.soc]\nnodes = [0.2, 0.5, 0.5, 0.8]\n",
            "grid.soc.nodes[2]",
        ),
        ("[grid.soc]\nnodes = [0.3, 0.5, 0.8]\n", "grid.soc"),
        (
            "[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\ngrade = { toward = \"min\", first_step = -1.0 }\n",
            "grid.soc.grade.first_step",
        ),
        (
            "[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\ngrade = { toward = \"min\", first_step = 0.01, growth = 0.9 }\n",
            "grid.soc.grade.growth",
        ),
        ("[grid.p_fc]\npoints = 1\n", "grid.p_fc.points"),
        (
            "[grid.fuel_g]\nnodes = [2.0, 9.0]\npoints = 3\n",
            "grid.fuel_g.points",
        ),
    ] {
        let cfg = config(dir.path(), grid);
        suav()
            .args(["solve", "--quiet", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(dir.path().join("never"))
            .assert()
            .failure()
            .stderr(predicate::str::contains(key));
    }
}

#[test]
fn old_p_fc_keys_still_work() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(
        dir.path(),
        "[grid]\np_fc_points = 7\n[grid.soc]\npoints = 4\n[grid.fuel_g]\npoints = 3\n",
    );
    let out = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--delta", "0.9", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let s = json(&out.join("solve.json"));
    assert_eq!(s["grid"]["p_fc_points"].as_u64(), Some(7));
    // The effective configuration has the new form only.
    let eff = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(!eff.contains("p_fc_points"), "{eff}");
    assert!(eff.contains("[grid.p_fc]"), "{eff}");
}

/// `suav accuracy --quick --runs 6` on the graded small configuration with `args`: the output
/// folder and its `accuracy.json`.
fn accuracy(dir: &Path, args: &[&str]) -> (std::path::PathBuf, serde_json::Value) {
    let cfg = config(dir, GRADED);
    let out = dir.join("acc");
    suav()
        .args(["accuracy", "--quick", "--quiet", "--runs", "6"])
        .args(args)
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let r = json(&out.join("accuracy.json"));
    (out, r)
}

#[test]
fn accuracy_report_on_the_small_config() {
    let dir = tempfile::tempdir().unwrap();
    let (out, r) = accuracy(dir.path(), &["--random-starts", "3"]);
    let grids = r["grids"].as_array().unwrap();
    assert_eq!(grids.len(), 2);
    assert_eq!(grids[0]["name"], "paper");
    assert_eq!(grids[1]["name"], "configured");
    for g in grids {
        let starts = g["starts"].as_array().unwrap();
        assert_eq!(starts.len(), 9 + 3);
        assert_eq!(starts[0]["x0"][0].as_f64(), Some(0.205));
        assert!(g["nodes"].as_u64().unwrap() > 0 && g["solve_seconds"].as_f64().unwrap() > 0.0);
        for s in starts {
            let (lo, hi) = (
                s["ci95_s"][0].as_f64().unwrap(),
                s["ci95_s"][1].as_f64().unwrap(),
            );
            let m = s["mean_s"].as_f64().unwrap();
            assert!(lo <= m && m <= hi, "{s}");
            let p = s["predicted_s"].as_f64().unwrap();
            let inside = p >= lo * 0.99 && p <= hi * 1.01;
            assert_eq!(s["inside"].as_bool(), Some(inside), "{s}");
            // the share of admissible w_0: 1 from the listed starts (P_FC,0 = 0)
            let q = s["admissible_share"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&q), "{s}");
            if s["random"] == false {
                assert_eq!(q, 1.0, "{s}");
            }
            // the control-variate estimate by default, the plain mean beside it
            let plain = s["plain_mean_s"].as_f64().unwrap();
            let (plo, phi) = (
                s["plain_ci95_s"][0].as_f64().unwrap(),
                s["plain_ci95_s"][1].as_f64().unwrap(),
            );
            assert!(plo <= plain && plain <= phi, "{s}");
            if q > 0.0 {
                assert!(s["variance_ratio"].as_f64().unwrap() > 0.0, "{s}");
            }
        }
        assert!(
            out.join(format!("solve_{}", g["name"].as_str().unwrap()))
                .join("solution.sdcoc")
                .is_file()
        );
    }
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    assert!(md.contains("| 0.205 |") && md.contains("| paper |"), "{md}");
    assert!(md.contains("Random starts over G (seed 13)"), "{md}");
    assert!(md.contains("control-variate estimate"), "{md}");
    assert_eq!(
        md.lines()
            .filter(|l| l.starts_with("| 0.") && l.matches('|').count() == 13)
            .count(),
        3,
        "one row per random start, 4 + 4 x 2 columns: {md}"
    );
    assert_eq!(r["settings"]["estimator"], "control_variate");
    for ext in ["png", "svg", "csv"] {
        assert!(
            out.join("figures")
                .join(format!("accuracy_exit_time.{ext}"))
                .is_file()
        );
    }
}

/// `--estimator plain` tests the prediction against the plain sample mean, as before the
/// control variate: the two columns are then the same numbers.
#[test]
fn accuracy_with_the_plain_estimator() {
    let dir = tempfile::tempdir().unwrap();
    let (out, r) = accuracy(
        dir.path(),
        &["--random-starts", "1", "--estimator", "plain"],
    );
    assert_eq!(r["settings"]["estimator"], "plain");
    for g in r["grids"].as_array().unwrap() {
        for s in g["starts"].as_array().unwrap() {
            assert_eq!(s["mean_s"], s["plain_mean_s"], "{s}");
            assert!(s["variance_ratio"].is_null(), "{s}");
        }
    }
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    assert!(md.contains("the sample mean of the runs"), "{md}");
}

/// Everything that reads a solution works on a graded grid: `reproduce --quick` with the
/// graded small configuration draws the policy cross-sections, the scenario figures and the
/// accuracy figure, and `report --from` redraws them.
#[test]
fn reproduce_and_report_on_a_graded_grid() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), GRADED);
    let out = dir.path().join("run");
    suav()
        .args(["reproduce", "--quick", "--quiet", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let figs = out.join("figures");
    let has = |prefix: &str| {
        std::fs::read_dir(&figs).unwrap().any(|e| {
            let n = e.unwrap().file_name().to_string_lossy().to_string();
            n.starts_with(prefix) && n.ends_with(".png")
        })
    };
    for prefix in [
        "fig06_policy",
        "accuracy_exit_time",
        "compare_exit_times",
        "fig07",
    ] {
        assert!(has(prefix), "no {prefix}*.png in {}", figs.display());
    }
    let s = json(&out.join("summary.json"));
    assert!(s["default_grid"].is_object());
    let solve = json(&out.join("solve_delta_1").join("solve.json"));
    // --quick keeps the grading: more than its 7 uniform SOC points.
    assert!(solve["grid"]["soc_points"].as_u64().unwrap() > 7, "{solve}");
    std::fs::remove_dir_all(&figs).unwrap();
    suav()
        .args(["report", "--from"])
        .arg(&out)
        .assert()
        .success();
    assert!(has("fig06_policy") && has("accuracy_exit_time"));
}
