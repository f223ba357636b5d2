//! `suav sweep` on the small configuration: plan, run, status, collect; a failed point; resume
//! after SIGKILL; and a Slurm job array (a real one-node Slurm from `scripts/slurm-local.sh`)
//! whose table equals the local run's to the bit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::suav;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A sweep file on configs/small.toml (written into `dir`, the base given absolutely).
fn sweep_file(dir: &Path, axes: &str, extra: &str) -> PathBuf {
    let base = repo().join("configs/small.toml");
    let text = format!(
        "base = {:?}\nruns = 6\n{extra}\n[[scenario]]\nname = \"I\"\nsoc0 = 0.8\n\
         [[scenario]]\nname = \"III\"\nsoc0 = 0.6\n{axes}",
        base.display().to_string()
    );
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Battery capacity x hydrogen load through the sizing model: 4 x 2 = 8 points.
const SIZING_AXES: &str = "[set]\n\"sizing\" = {}\n\
    [[axis]]\nkey = \"sizing.battery_capacity_ah\"\nvalues = [2.0, 3.0, 4.0, 5.0]\n\
    [[axis]]\nkey = \"sizing.hydrogen_load_g\"\nlinear = { from = 6.0, to = 9.0, steps = 2 }\n";

fn plan(sweep: &Path, out: &Path) {
    suav()
        .args(["sweep", "plan"])
        .arg(sweep)
        .arg("--out")
        .arg(out)
        .assert()
        .success();
}

fn run(out: &Path, extra: &[&str]) -> String {
    let o = suav()
        .args(["sweep", "run"])
        .arg(out)
        .args(["--quiet", "--jobs", "1"])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn collect(out: &Path) -> String {
    suav()
        .args(["sweep", "collect"])
        .arg(out)
        .assert()
        .success();
    std::fs::read_to_string(out.join("table.csv")).unwrap()
}

/// The table without its wall-clock columns (`*_wall_s`), which differ between runs.
fn numbers_of(table: &str) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_reader(table.as_bytes());
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let keep: Vec<usize> = (0..head.len())
        .filter(|&k| !head[k].ends_with("_wall_s"))
        .collect();
    let mut rows = vec![keep.iter().map(|&k| head[k].clone()).collect()];
    for rec in r.records() {
        let rec = rec.unwrap();
        rows.push(keep.iter().map(|&k| rec[k].to_string()).collect());
    }
    rows
}

fn point_files(out: &Path) -> Vec<(PathBuf, SystemTime, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| {
            let t = std::fs::metadata(&p).unwrap().modified().unwrap();
            let b = std::fs::read(&p).unwrap();
            (p, t, b)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn plan_run_status_collect_with_a_failed_point() {
    let tmp = tempfile::tempdir().unwrap();
    // A speed scale of 5 passes validation (it is within [0, 10]) but its mission reaches
    // 100 m/s, beyond the models' envelope: no control can fly it.
    let sweep = sweep_file(
        tmp.path(),
        "[[axis]]\nkey = \"mission.speed_scale\"\nvalues = [1.0, 5.0, 0.9]\n",
        "",
    );
    let out = tmp.path().join("s");
    plan(&sweep, &out);
    let manifest = std::fs::read_to_string(out.join("manifest.csv")).unwrap();
    assert!(manifest.starts_with("index,mission.speed_scale,seed,fingerprint\n"));
    assert_eq!(manifest.lines().count(), 4);
    run(&out, &[]);
    let o = suav().args(["sweep", "status"]).arg(&out).output().unwrap();
    let status = String::from_utf8_lossy(&o.stdout);
    assert!(
        status.contains("3 points: 2 done, 1 failed, 0 missing"),
        "{status}"
    );
    assert!(status.contains("failed 1: mission sample"), "{status}");
    let table = collect(&out);
    let rows = numbers_of(&table);
    let col = |name: &str| rows[0].iter().position(|c| c == name).unwrap();
    assert_eq!(rows[1][col("status")], "done");
    assert_eq!(rows[2][col("status")], "failed");
    assert!(rows[2][col("error")].contains("envelope"), "{table}");
    assert_eq!(rows[3][col("status")], "done");
    assert!(rows[2][col("I.mean_exit_s")].is_empty());
    for r in [1, 3] {
        assert!(
            rows[r][col("I.mean_exit_s")].parse::<f64>().unwrap() > 1000.0,
            "{table}"
        );
    }
    assert!(table.lines().next().unwrap().contains("I.ci95_lo_s"));
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("**Best point**: "), "{summary}");
    assert!(summary.contains("Failed points"), "{summary}");
    assert!(out.join("figures/sweep_line.png").is_file());
    assert!(out.join("table.json").is_file());
}

#[test]
fn a_bad_point_is_refused_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(
        tmp.path(),
        "[[axis]]\nkey = \"sizing.hydrogen_load_g\"\nvalues = [6.0, -3.0]\n",
        "[set]\n\"sizing\" = {}\n",
    );
    let out = tmp.path().join("s");
    let o = suav()
        .args(["sweep", "plan"])
        .arg(&sweep)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("point 1") && err.contains("sizing.hydrogen_load_g") && err.contains("-3"),
        "{err}"
    );
    assert!(!out.join("plan.json").exists());
}

#[test]
fn a_killed_sweep_resumes_without_recomputing() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), SIZING_AXES, "");
    let (whole, cut) = (tmp.path().join("whole"), tmp.path().join("cut"));
    plan(&sweep, &whole);
    plan(&sweep, &cut);
    run(&whole, &[]);
    // The runner stalls after 3 points (a test hook), and is killed there with SIGKILL.
    let exe = assert_cmd::cargo::cargo_bin("suav");
    let mut child = std::process::Command::new(exe)
        .args(["sweep", "run"])
        .arg(&cut)
        .args(["--quiet", "--jobs", "1"])
        .env("SUAV_TEST_SWEEP_STALL_AFTER", "3")
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while point_files(&cut).len() < 3 {
        assert!(t0.elapsed() < Duration::from_secs(600), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = point_files(&cut);
    assert_eq!(before.len(), 3);
    let o = suav().args(["sweep", "status"]).arg(&cut).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("3 done, 0 failed, 5 missing"));
    let log = suav()
        .args(["sweep", "run"])
        .arg(&cut)
        .args(["--jobs", "1"])
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&log.stderr);
    assert!(log.contains("3 points already finished: skipped"), "{log}");
    assert!(log.contains("5 done, 0 failed, 3 skipped"), "{log}");
    let after = point_files(&cut);
    assert_eq!(after.len(), 8);
    for b in &before {
        let a = after.iter().find(|a| a.0 == b.0).unwrap();
        assert_eq!((a.1, &a.2), (b.1, &b.2), "{} was rewritten", b.0.display());
    }
    assert_eq!(numbers_of(&collect(&cut)), numbers_of(&collect(&whole)));
}

/// Stops the daemons of `scripts/slurm-local.sh start` when the test ends, however it ends.
struct SlurmGuard(PathBuf);

impl Drop for SlurmGuard {
    fn drop(&mut self) {
        let _ = std::process::Command::new(&self.0).arg("stop").status();
    }
}

#[test]
fn a_slurm_job_array_gives_the_local_table_to_the_bit() {
    let script = repo().join("scripts/slurm-local.sh");
    let dir = std::env::var("SUAV_SLURM_DIR").unwrap_or_else(|_| "/tmp/suav-slurm".into());
    let started = std::process::Command::new(&script)
        .arg("start")
        .env("SUAV_SLURM_DIR", &dir)
        .status()
        .unwrap();
    if started.code() == Some(2) {
        eprintln!(
            "SKIPPED: Slurm cannot be installed or started here (scripts/slurm-local.sh start exit 2)"
        );
        return;
    }
    let _guard = SlurmGuard(script.clone());
    assert!(started.success(), "scripts/slurm-local.sh start failed");
    let conf = Path::new(&dir).join("slurm.conf");
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), SIZING_AXES, "");
    let (local, array) = (tmp.path().join("local"), tmp.path().join("array"));
    plan(&sweep, &local);
    plan(&sweep, &array);
    run(&local, &[]);
    let o = suav()
        .args(["sweep", "slurm"])
        .arg(&array)
        .args(["--tasks", "4", "--time", "00:30:00", "--submit", "--wait"])
        .env("SLURM_CONF", &conf)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let script_text = std::fs::read_to_string(array.join("sweep.sbatch")).unwrap();
    assert!(script_text.contains("#SBATCH --array=0-3"));
    for k in 0..4 {
        assert!(
            array.join(format!("logs/task_{k}.out")).is_file(),
            "task {k} left no log"
        );
    }
    let o = suav()
        .args(["sweep", "status"])
        .arg(&array)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("8 points: 8 done"));
    let (a, b) = (collect(&array), collect(&local));
    assert_eq!(numbers_of(&a), numbers_of(&b));
    assert_eq!(numbers_of(&a).len(), 9);
}

/// `suav sweep` with `args`, expected to fail with every one of `needles` in its stderr.
fn refused(args: &[&std::ffi::OsStr], needles: &[&str]) {
    let o = suav().arg("sweep").args(args).output().unwrap();
    assert!(!o.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&o.stderr);
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
}

#[test]
fn sweep_folders_never_replace_the_users_files() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let sweep = sweep_file(d, SIZING_AXES, "");
    let os = |p: &Path| p.as_os_str().to_owned();
    // A folder holding a user's manifest.csv: refused and left as it was; --force plans.
    let mine = d.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("manifest.csv"), "my own table").unwrap();
    let plan_into = |out: &Path, force: bool| {
        let mut a = vec![
            os(Path::new("plan")),
            os(&sweep),
            os(Path::new("--out")),
            os(out),
        ];
        if force {
            a.push(os(Path::new("--force")));
        }
        a
    };
    let a = plan_into(&mine, false);
    let a: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
    refused(&a, &["manifest.csv", "--force"]);
    assert_eq!(
        std::fs::read_to_string(mine.join("manifest.csv")).unwrap(),
        "my own table"
    );
    assert!(!mine.join("plan.json").exists());
    let a = plan_into(&mine, true);
    suav().arg("sweep").args(&a).assert().success();
    assert!(mine.join("plan.json").exists() && mine.join("manifest.json").exists());
    // The root of the file system, and the folder of the sweep file itself (the plan writes a
    // sweep.toml there): refused, nothing written.
    let a = plan_into(Path::new("/"), false);
    let a: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
    refused(&a, &["root of the file system"]);
    assert!(!Path::new("/plan.json").exists());
    let before = std::fs::read_to_string(&sweep).unwrap();
    let a = plan_into(d, true);
    let a: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
    refused(&a, &["is an input of this run"]);
    assert_eq!(std::fs::read_to_string(&sweep).unwrap(), before);
    assert!(!d.join("plan.json").exists());
    // Collect over a user's table.csv: refused; with --force written, then again without it
    // (the tool's own file now); the plan's files stay listed in the manifest.
    let out = d.join("s");
    plan(&sweep, &out);
    std::fs::write(out.join("table.csv"), "my notes").unwrap();
    refused(
        &[os(Path::new("collect")).as_os_str(), out.as_os_str()],
        &["table.csv", "--force"],
    );
    assert_eq!(
        std::fs::read_to_string(out.join("table.csv")).unwrap(),
        "my notes"
    );
    suav()
        .args(["sweep", "collect", "--force"])
        .arg(&out)
        .assert()
        .success();
    let first = collect(&out);
    assert!(first.starts_with("index,"), "{first}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    for f in [
        "plan.json",
        "manifest.csv",
        "sweep.toml",
        "table.csv",
        "summary.md",
    ] {
        assert!(m["files"].get(f).is_some(), "{f} not in {m}");
    }
    // The sbatch script over a user's file of that name: refused.
    std::fs::write(out.join("sweep.sbatch"), "#!/bin/sh\n# mine\n").unwrap();
    refused(
        &[os(Path::new("slurm")).as_os_str(), out.as_os_str()],
        &["sweep.sbatch", "--force"],
    );
    assert!(
        std::fs::read_to_string(out.join("sweep.sbatch"))
            .unwrap()
            .contains("# mine")
    );
}
