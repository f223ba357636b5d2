//! Mission sources on the command line (issue 14): the same mission given as CSV + CSV,
//! CSV + GPX and a GPX track with times gives the same chain; a solve and simulate on a user
//! mission, recorded with its source; two missions pooled with no transition across their
//! joint (a constructed pair whose chain is known), and with `--loop-mission`; `suav solve
//! --mission DIR`; sources in the configuration with paths relative to it; bad sources
//! refused with the file named.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{json, suav};

use predicates::prelude::*;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Earth radius of the tool's haversine (suav::mission::EARTH_RADIUS_M).
const R: f64 = suav::mission::EARTH_RADIUS_M;
/// Constant speed of the user mission [m/s] and its duration [s].
const V: f64 = 15.0;
const N: usize = 900;

fn elevation(s: f64) -> f64 {
    300.0 + 40.0 * (2.0 * std::f64::consts::PI * s / 4000.0).sin()
}

/// The latitude of the point `s` metres north of the equator along the prime meridian.
fn lat(s: f64) -> f64 {
    (s / R).to_degrees()
}

/// Writes the same user mission four ways: `speed.csv` (15 m/s for 900 s), `elevation.csv`
/// (distance, elevation every 15 m), `route.gpx` (the same points, no times) and
/// `track.gpx` (the same points with one time per second).
fn user_mission(dir: &Path) {
    let mut speed = String::from("time_s,speed_mps\n");
    let mut elev = String::from("distance_m,elevation_m\n");
    let head = "<?xml version=\"1.0\"?><gpx version=\"1.1\" creator=\"test\" \
                xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><trkseg>";
    let (mut route, mut track) = (head.to_string(), head.to_string());
    for k in 0..N {
        let s = V * k as f64;
        let _ = writeln!(speed, "{k},{V}");
        let _ = writeln!(elev, "{s},{}", elevation(s));
        let _ = write!(
            route,
            "<trkpt lat=\"{}\" lon=\"0\"><ele>{}</ele></trkpt>",
            lat(s),
            elevation(s)
        );
        let _ = write!(
            track,
            "<trkpt lat=\"{}\" lon=\"0\"><ele>{}</ele><time>2026-06-01T{:02}:{:02}:{:02}Z</time></trkpt>",
            lat(s),
            elevation(s),
            10 + k / 3600,
            (k / 60) % 60,
            k % 60
        );
    }
    for g in [&mut route, &mut track] {
        g.push_str("</trkseg></trk></gpx>");
    }
    std::fs::write(dir.join("speed.csv"), speed).unwrap();
    std::fs::write(dir.join("elevation.csv"), elev).unwrap();
    std::fs::write(dir.join("route.gpx"), route).unwrap();
    std::fs::write(dir.join("track.gpx"), track).unwrap();
}

/// The small configuration of the CLI tests: one repetition (a GPX track is flown once).
fn config(dir: &Path, extra: &str) -> PathBuf {
    let path = dir.join("cfg.toml");
    std::fs::write(
        &path,
        format!(
            "[mission]\nrepetitions = 1\n[mission.chain]\npower_bins = 6\ngamma_bins = 3\n\
             [grid.p_fc]\npoints = 9\n[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 5\n\
             [grid.fuel_g]\nmin = 2.0\nmax = 9.0\npoints = 5\n\
             [solver]\nepsilon = 1e-8\n[simulation]\nruns = 20\nmax_steps = 20000\n{extra}"
        ),
    )
    .unwrap();
    path
}

fn mission(dir: &Path, cfg: &Path, args: &[&str], out: &str) -> Value {
    let o = dir.join(out);
    suav()
        .arg("mission")
        .arg("--config")
        .arg(cfg)
        .args(args)
        .arg("--out")
        .arg(&o)
        .current_dir(dir)
        .assert()
        .success();
    json(&o.join("chain.json"))
}

/// The chain's counts and rows, for comparison up to rounding.
fn chain_of(v: &Value) -> (Vec<u64>, Vec<Vec<(u64, f64)>>) {
    let counts = v["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["count"].as_u64().unwrap())
        .collect();
    let rows = v["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|e| (e[0].as_u64().unwrap(), e[1].as_f64().unwrap()))
                .collect()
        })
        .collect();
    (counts, rows)
}

fn same_chain(a: &Value, b: &Value) {
    let (ca, ra) = chain_of(a);
    let (cb, rb) = chain_of(b);
    assert_eq!(ca, cb, "cell counts");
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!(x.len(), y.len(), "{x:?} vs {y:?}");
        for ((i, p), (j, q)) in x.iter().zip(y) {
            assert_eq!(i, j);
            assert!((p - q).abs() < 1e-12, "{p} vs {q}");
        }
    }
}

#[test]
fn the_same_mission_three_ways_gives_the_same_chain() {
    let dir = tempfile::tempdir().unwrap();
    user_mission(dir.path());
    let cfg = config(dir.path(), "");
    let csv_csv = mission(
        dir.path(),
        &cfg,
        &["--speed", "speed.csv", "--elevation", "elevation.csv"],
        "a",
    );
    let csv_gpx = mission(
        dir.path(),
        &cfg,
        &["--speed", "speed.csv", "--elevation", "route.gpx"],
        "b",
    );
    let track = mission(dir.path(), &cfg, &["--gpx-track", "track.gpx"], "c");
    same_chain(&csv_csv, &csv_gpx);
    same_chain(&csv_csv, &track);
    // it is the user's mission, not the default one: 900 samples, and its source recorded
    let g = &track["generator"];
    assert_eq!(g["summary"]["n_samples"].as_u64(), Some(N as u64));
    let src = g["sources"][0].as_str().unwrap();
    assert!(
        src.starts_with("gpx_track: ") && src.ends_with("track.gpx (stop)"),
        "{src}"
    );
    assert_eq!(g["fingerprint"].as_str().unwrap().len(), 64);
    let default = mission(dir.path(), &cfg, &[], "d");
    assert_ne!(chain_of(&default).0.len(), 0);
    assert_ne!(
        default["generator"]["fingerprint"],
        track["generator"]["fingerprint"]
    );
}

/// Writes a power trace CSV of the given motor powers, one per second, gamma as given.
fn power_trace(path: &Path, p: &[f64], gamma: f64) {
    let mut s = String::from("time_s,motor_power_w,gamma_deg\n");
    for (k, v) in p.iter().enumerate() {
        let _ = writeln!(s, "{k},{v},{gamma}");
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn pooled_missions_count_no_transition_across_their_joint() {
    let dir = tempfile::tempdir().unwrap();
    // A: 50, 50, 150 W; B: 150, 50 W. Two power cells (50 W: 0, 150 W: 1), one climb cell.
    power_trace(&dir.path().join("a.csv"), &[50.0, 50.0, 150.0], 0.0);
    power_trace(&dir.path().join("b.csv"), &[150.0, 50.0], 1.0);
    let cfg = config(dir.path(), "");
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        "power_bins = 6\ngamma_bins = 3",
        "power_bins = 2\ngamma_bins = 1",
    );
    std::fs::write(&cfg, text).unwrap();
    let args = ["--power-trace", "a.csv", "--power-trace", "b.csv"];
    let v = mission(dir.path(), &cfg, &args, "pooled");
    let (counts, rows) = chain_of(&v);
    assert_eq!(counts, vec![3, 2]);
    // A: 0->0, 0->1; B: 1->0; the joint A's end (1) -> B's start (1) is not counted
    assert_eq!(rows[0], vec![(0, 0.5), (1, 0.5)]);
    assert_eq!(rows[1], vec![(0, 1.0)]);
    assert_eq!(v["generator"]["segments"].as_array().unwrap().len(), 2);
    // flown in loops: A's end -> A's start (1 -> 0), B's end -> B's start (0 -> 1)
    let mut looped = args.to_vec();
    looped.push("--loop-mission");
    let v = mission(dir.path(), &cfg, &looped, "looped");
    let (_, rows) = chain_of(&v);
    assert_eq!(rows[0].len(), 2);
    assert!((rows[0][0].1 - 1.0 / 3.0).abs() < 1e-12 && (rows[0][1].1 - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!(rows[1], vec![(0, 1.0)]);
    // a thin chain says so
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|x| x.as_str().unwrap().contains("fewer than 10 transitions")),
        "{w:?}"
    );
}

#[test]
fn a_user_mission_solves_simulates_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    user_mission(dir.path());
    let cfg = config(dir.path(), "");
    let solve = |args: &[&str], out: &str| {
        suav()
            .args(["solve", "--quiet", "--delta", "1", "--config"])
            .arg(&cfg)
            .args(args)
            .arg("--out")
            .arg(dir.path().join(out))
            .current_dir(dir.path())
            .assert()
            .success();
        json(&dir.path().join(out).join("solve.json"))
    };
    let user = solve(&["--gpx-track", "track.gpx"], "user");
    let m = &user["mission"];
    assert!(
        m["sources"][0].as_str().unwrap().contains("track.gpx"),
        "{m}"
    );
    assert_eq!(m["n_samples"].as_u64(), Some(N as u64));
    assert_eq!(m["fingerprint_sha256"].as_str().unwrap().len(), 64);
    assert_eq!(user["converged"], true);
    assert_eq!(user["bounds"]["verified"], true);
    let default = solve(&[], "default");
    assert_eq!(default["mission"]["n_samples"].as_u64(), Some(766));
    assert!(
        default["mission"]["sources"][0]
            .as_str()
            .unwrap()
            .starts_with("builtin")
    );
    let sim = |out: &str| {
        let o = dir.path().join(format!("{out}_sim"));
        suav()
            .args(["simulate", "--runs", "20", "--solution"])
            .arg(dir.path().join(out))
            .arg("--out")
            .arg(&o)
            .assert()
            .success();
        json(&o.join("simulation.json"))
    };
    let (su, sd) = (sim("user"), sim("default"));
    let (tu, td) = (
        su["mean_exit_s"].as_f64().unwrap(),
        sd["mean_exit_s"].as_f64().unwrap(),
    );
    assert!(tu > 0.0 && td > 0.0);
    assert!((tu - td).abs() > 1.0, "user {tu} s, default {td} s");
    // the 900 s of data are shorter than the flights they plan: said so
    assert!(
        su["warnings"][0]
            .as_str()
            .unwrap()
            .contains("shorter than the flights"),
        "{su}"
    );
    // the solution folder is self-contained: moved, it simulates the same
    let moved = dir.path().join("moved");
    std::fs::rename(dir.path().join("user"), &moved).unwrap();
    std::fs::remove_file(dir.path().join("track.gpx")).unwrap();
    let o = dir.path().join("moved_sim");
    suav()
        .args(["simulate", "--runs", "20", "--solution"])
        .arg(&moved)
        .arg("--out")
        .arg(&o)
        .assert()
        .success();
    assert_eq!(
        json(&o.join("simulation.json"))["mean_exit_s"],
        su["mean_exit_s"]
    );
}

#[test]
fn solve_takes_the_folder_suav_mission_wrote() {
    let dir = tempfile::tempdir().unwrap();
    power_trace(
        &dir.path().join("p.csv"),
        &(0..400)
            .map(|k| 80.0 + 40.0 * ((k as f64) / 30.0).sin())
            .collect::<Vec<_>>(),
        0.5,
    );
    let cfg = config(dir.path(), "");
    let built = mission(dir.path(), &cfg, &["--power-trace", "p.csv"], "m");
    let out = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--delta", "0.95", "--config"])
        .arg(&cfg)
        .arg("--mission")
        .arg(dir.path().join("m"))
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let solved = json(&out.join("chain.json"));
    assert_eq!(solved["transitions"], built["transitions"]);
    assert_eq!(
        solved["cells"].as_array().unwrap().len(),
        built["cells"].as_array().unwrap().len()
    );
    // --mission and a source flag are exclusive
    suav()
        .args(["solve", "--quiet", "--mission"])
        .arg(dir.path().join("m"))
        .args(["--power-trace", "p.csv", "--out"])
        .arg(dir.path().join("x"))
        .current_dir(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("cannot be used with"));
    // a folder that is not a mission folder is refused, named
    std::fs::create_dir_all(dir.path().join("empty")).unwrap();
    suav()
        .args(["solve", "--quiet", "--mission"])
        .arg(dir.path().join("empty"))
        .arg("--out")
        .arg(dir.path().join("y"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("has no manifest.json"));
}

#[test]
fn sources_in_the_config_are_relative_to_it() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("data");
    std::fs::create_dir_all(&sub).unwrap();
    user_mission(&sub);
    let cfg = config(
        &sub,
        "[[mission.sources]]\nkind = \"gpx_track\"\npath = \"track.gpx\"\n",
    );
    // run from elsewhere: the path is found next to the configuration
    let v = mission(dir.path(), &cfg, &[], "m");
    assert_eq!(
        v["generator"]["summary"]["n_samples"].as_u64(),
        Some(N as u64)
    );
    // an unknown kind names the key
    let bad = config(&sub, "[[mission.sources]]\nkind = \"tape\"\n");
    suav()
        .args(["mission", "--config"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("bad"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("tape"));
}

#[test]
fn bad_sources_are_refused_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    user_mission(dir.path());
    let cfg = config(dir.path(), "");
    let untimed = std::fs::read_to_string(dir.path().join("route.gpx")).unwrap();
    std::fs::write(dir.path().join("untimed.gpx"), untimed).unwrap();
    std::fs::write(dir.path().join("p.csv"), "time_s,motor_power_w\n0,1\n1,2\n").unwrap();
    for (args, needle) in [
        (["--gpx-track", "untimed.gpx"], "untimed.gpx"),
        (["--gpx-track", "missing.gpx"], "missing.gpx"),
        (["--power-trace", "p.csv"], "gamma_deg"),
    ] {
        let out = dir.path().join("out");
        suav()
            .arg("mission")
            .arg("--config")
            .arg(&cfg)
            .args(args)
            .arg("--out")
            .arg(&out)
            .current_dir(dir.path())
            .assert()
            .failure()
            .stderr(predicate::str::contains(needle));
        assert!(!out.exists(), "a failed run wrote {}", out.display());
    }
}

/// A solve stopped by its iteration cap is flown with the prediction marked as not verified,
/// on the terminal and in `simulation.json`.
#[test]
fn an_unverified_solve_says_so_when_flown() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "");
    let sol = dir.path().join("sol");
    suav()
        .args([
            "solve",
            "--quiet",
            "--delta",
            "1",
            "--max-iterations",
            "3",
            "--accept-unconverged",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(&sol)
        .assert()
        .success();
    let sim = dir.path().join("sim");
    suav()
        .args(["simulate", "--runs", "4", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(&sim)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("NOT converge")
                .and(predicate::str::contains("not a verified value")),
        );
    let w = json(&sim.join("simulation.json"))["warnings"].clone();
    assert!(w.to_string().contains("NOT converge"), "{w}");
}

/// The solution folder's layout is versioned: its manifest (and `solve.json`) say its
/// `folder_format`; a folder of a later format is refused with the versions named, one of an
/// earlier format as written by an older suav.
#[test]
fn a_folder_of_a_newer_format_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "");
    let sol = dir.path().join("sol");
    suav()
        .args(["solve", "--quiet", "--delta", "0.95", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&sol)
        .assert()
        .success();
    assert_eq!(
        json(&sol.join("solve.json"))["folder_format"].as_u64(),
        Some(u64::from(suav::SOLUTION_FOLDER_FORMAT))
    );
    let path = sol.join("manifest.json");
    let mut doc = json(&path);
    let fly = |out: &str| {
        let mut c = suav();
        c.args(["simulate", "--runs", "2", "--solution"])
            .arg(&sol)
            .arg("--out")
            .arg(dir.path().join(out));
        c
    };
    fly("ok").assert().success();
    doc["folder_format"] = serde_json::json!(suav::SOLUTION_FOLDER_FORMAT + 1);
    std::fs::write(&path, doc.to_string()).unwrap();
    fly("a").assert().failure().stderr(
        predicate::str::contains("written by a newer suav")
            .and(predicate::str::contains("manifest.json")),
    );
    doc["folder_format"] = serde_json::json!(suav::SOLUTION_FOLDER_FORMAT - 1);
    std::fs::write(&path, doc.to_string()).unwrap();
    fly("b").assert().failure().stderr(
        predicate::str::contains("written by an older suav")
            .and(predicate::str::contains("solve again")),
    );
}
