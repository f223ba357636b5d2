//! Output folders, fingerprints and unverified solves (issue 16): a folder's files belong to
//! one run and a failed run leaves the earlier one readable; the tool never overwrites a file
//! it did not write (without `--force`) nor its own inputs; a solution is flown, resumed or
//! checked only with what it was computed for (the differing part named); an unconverged solve
//! exits 3 and every later use says so. Each class: the example and more.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;
use common::{json, suav};

use predicates::prelude::*;
use std::path::{Path, PathBuf};

fn small_text() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml");
    std::fs::read_to_string(p).unwrap()
}

/// `configs/small.toml` with `from` replaced by `to` (checked to be there), written to
/// `dir/name`.
fn small_with(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = small_text();
    for (from, to) in edits {
        assert!(text.contains(from), "small.toml has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Text edits of a configuration: `(from, to)`.
type Edits<'a> = &'a [(&'a str, &'a str)];

fn solve(cfg: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    suav()
        .args(["solve", "--quiet", "--config"])
        .arg(cfg)
        .args(extra)
        .arg("--out")
        .arg(out)
        .assert()
}

fn simulate(sol: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    suav()
        .args(["simulate", "--runs", "3", "--solution"])
        .arg(sol)
        .args(extra)
        .arg("--out")
        .arg(out)
        .assert()
}

/// Every file of a folder (name, bytes), sorted.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

fn speed_csv(path: &Path) {
    let mut s = String::from("time_s,speed_mps\n");
    for k in 0..400 {
        s.push_str(&format!("{k},{}\n", 12.0 + 3.0 * ((k as f64) / 40.0).sin()));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn outputs_never_replace_the_users_files_nor_the_runs_inputs() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // The example: the commented config.toml replaced by the effective one.
    let cfg = small_with(d, "config.toml", &[]);
    let before = std::fs::read(&cfg).unwrap();
    for force in [false, true] {
        let mut c = suav();
        c.args(["solve", "--quiet", "--config", "config.toml", "--out", "."])
            .current_dir(d);
        if force {
            c.arg("--force");
        }
        c.assert()
            .failure()
            .stderr(
                predicate::str::contains("config.toml").and(predicate::str::contains(
                    "is an input of this run (--config)",
                )),
            );
    }
    assert_eq!(std::fs::read(&cfg).unwrap(), before);
    assert!(!d.join("solve.json").exists() && !d.join("manifest.json").exists());

    // `suav mission --speed mission.csv --out .` overwrote its own input.
    speed_csv(&d.join("mission.csv"));
    let speed_before = std::fs::read(d.join("mission.csv")).unwrap();
    suav()
        .args(["mission", "--speed", "mission.csv", "--out", ".", "--force"])
        .current_dir(d)
        .assert()
        .failure()
        .stderr(predicate::str::contains("mission.csv").and(predicate::str::contains("--speed")));
    assert_eq!(std::fs::read(d.join("mission.csv")).unwrap(), speed_before);

    // A file of the user's in the output folder, not written by suav: refused, named, with
    // the flag; --force overwrites it.
    let f = d.join("f");
    std::fs::create_dir_all(&f).unwrap();
    std::fs::write(f.join("chain.json"), "my notes").unwrap();
    std::fs::write(f.join("keep.txt"), "untouched").unwrap();
    solve(&cfg, &f, &[]).failure().stderr(
        predicate::str::contains("chain.json")
            .and(predicate::str::contains("--force"))
            .and(predicate::str::contains("not written by an earlier run")),
    );
    assert_eq!(
        std::fs::read_to_string(f.join("chain.json")).unwrap(),
        "my notes"
    );
    assert!(!f.join("solve.json").exists());
    solve(&cfg, &f, &["--force"]).success();
    let m = json(&f.join("manifest.json"));
    assert!(m["files"]["chain.json"]["sha256"].is_string());
    assert!(m["files"].get("keep.txt").is_none());
    assert_eq!(
        std::fs::read_to_string(f.join("keep.txt")).unwrap(),
        "untouched"
    );
    // ... and a second run into the folder the tool wrote needs no --force.
    solve(&cfg, &f, &[]).success();
    // Another command's output there (this solve) is not replaced without --force.
    let sol_before = snapshot(&f);
    suav()
        .args(["mission", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&f)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("holds the output of `suav solve`")
                .and(predicate::str::contains("--force")),
        );
    assert_eq!(snapshot(&f), sol_before);

    // `--out /` wrote 12 files into `/`.
    solve(&cfg, Path::new("/"), &["--force"])
        .failure()
        .stderr(predicate::str::contains("root of the file system"));
    // The solution folder as simulate's output folder: it holds simulate's input.
    simulate(&f, &f, &["--force"])
        .failure()
        .stderr(predicate::str::contains("--solution"));
}

#[test]
fn a_failed_run_leaves_the_earlier_one_intact_and_readable() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let cfg = small_with(d, "small.toml", &[]);
    let sol = d.join("sol");
    solve(&cfg, &sol, &[]).success();
    simulate(&sol, &d.join("sim1"), &[]).success();
    let first = snapshot(&sol);

    // The example: a second solve into the folder fails part-way (an I/O error on its
    // last file, after the solution, config, mission and chain are written).
    suav()
        .env("SUAV_TEST_FAIL_WRITE", "solve.json")
        .args(["solve", "--quiet", "--delta", "0.9", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&sol)
        .assert()
        .failure()
        .stderr(predicate::str::contains("SUAV_TEST_FAIL_WRITE"));
    assert_eq!(snapshot(&sol), first, "the failed run changed the folder");
    simulate(&sol, &d.join("sim2"), &[]).success();
    let (a, b) = (
        json(&d.join("sim1/simulation.json")),
        json(&d.join("sim2/simulation.json")),
    );
    assert_eq!(a["mean_exit_s"], b["mean_exit_s"]);
    assert_eq!(b["delta"].as_f64(), Some(0.95));

    // A simulate that fails while writing leaves its earlier output as it was.
    let sim1 = snapshot(&d.join("sim1"));
    suav()
        .env("SUAV_TEST_FAIL_WRITE", "simulation.json")
        .args(["simulate", "--runs", "5", "--solution"])
        .arg(&sol)
        .arg("--out")
        .arg(d.join("sim1"))
        .assert()
        .failure();
    assert_eq!(snapshot(&d.join("sim1")), sim1);

    // What a killed run leaves (a staging folder, temporaries) is cleaned by the next run;
    // a file of the user's that merely looks like one is not.
    std::fs::create_dir_all(sol.join(".suav-stage-999999")).unwrap();
    std::fs::write(sol.join(".suav-stage-999999/solve.json"), "partial").unwrap();
    std::fs::write(sol.join(".solve.json.4242.tmp"), "").unwrap();
    std::fs::write(sol.join("checkpoint.sdcoc.tmp4242"), "").unwrap();
    std::fs::write(sol.join("notes.tmp"), "mine").unwrap();
    solve(&cfg, &sol, &[]).success();
    for gone in [
        ".suav-stage-999999",
        ".solve.json.4242.tmp",
        "checkpoint.sdcoc.tmp4242",
    ] {
        assert!(!sol.join(gone).exists(), "{gone} was left");
    }
    assert!(sol.join("notes.tmp").exists());
}

#[test]
fn a_folder_mixing_two_runs_or_without_a_manifest_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let cfg = small_with(d, "small.toml", &[]);
    let other = small_with(d, "other.toml", &[("power_bins = 6", "power_bins = 5")]);
    let (a, b) = (d.join("a"), d.join("b"));
    solve(&cfg, &a, &[]).success();
    solve(&other, &b, &[]).success();
    // The mix: another run's chain.json beside this run's solution.
    std::fs::copy(b.join("chain.json"), a.join("chain.json")).unwrap();
    simulate(&a, &d.join("s1"), &[]).failure().stderr(
        predicate::str::contains("chain.json")
            .and(predicate::str::contains("not the file manifest.json lists")),
    );
    assert!(!d.join("s1").exists());
    // One flipped byte of the configuration.
    solve(&cfg, &a, &[]).success();
    let c = a.join("config.toml");
    let mut bytes = std::fs::read(&c).unwrap();
    let last = bytes.len() - 2;
    bytes[last] ^= 1;
    std::fs::write(&c, &bytes).unwrap();
    simulate(&a, &d.join("s2"), &[])
        .failure()
        .stderr(predicate::str::contains("config.toml"));
    // A listed file removed.
    solve(&cfg, &a, &[]).success();
    std::fs::remove_file(a.join("mission.csv")).unwrap();
    simulate(&a, &d.join("s3"), &[])
        .failure()
        .stderr(predicate::str::contains("mission.csv").and(predicate::str::contains("missing")));
    // No manifest (a commit interrupted, or a folder not written by suav).
    solve(&cfg, &a, &[]).success();
    std::fs::remove_file(a.join("manifest.json")).unwrap();
    simulate(&a, &d.join("s4"), &[])
        .failure()
        .stderr(predicate::str::contains("has no manifest.json"));
    // A folder of format 2 (solve.json without a manifest): written by an older suav.
    let mut doc = json(&a.join("solve.json"));
    doc["folder_format"] = serde_json::json!(2);
    std::fs::write(a.join("solve.json"), doc.to_string()).unwrap();
    simulate(&a, &d.join("s5"), &[]).failure().stderr(
        predicate::str::contains("written by an older suav")
            .and(predicate::str::contains("solve again")),
    );
    // `suav solve --mission` requires the mission folder's manifest too.
    let m = d.join("m");
    suav()
        .args(["mission", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&m)
        .assert()
        .success();
    std::fs::write(m.join("mission.csv"), "edited").unwrap();
    suav()
        .args(["solve", "--quiet", "--mission"])
        .arg(&m)
        .arg("--out")
        .arg(d.join("from_m"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("mission.csv"));
}

#[test]
fn a_solution_is_flown_only_with_what_it_was_solved_for() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let cfg = small_with(d, "small.toml", &[]);
    let sol = d.join("sol");
    solve(&cfg, &sol, &[]).success();
    // The same configuration is accepted (its [simulation] settings are used).
    let same = small_with(d, "same.toml", &[("runs = 8", "runs = 8\nseed = 77")]);
    simulate(&sol, &d.join("ok"), &["--config", same.to_str().unwrap()]).success();
    assert_eq!(
        json(&d.join("ok/simulation.json"))["seed"].as_u64(),
        Some(77)
    );
    // The example: another battery capacity, flown silently.
    let cases: [(&str, Edits, &[&str]); 4] = [
        (
            "battery",
            &[(
                "[grid.p_fc]",
                "[params.battery]\ncapacity_c = 10000.0\n\n[grid.p_fc]",
            )],
            &["the parameters differ", "params.battery.capacity_c"],
        ),
        (
            "grid",
            &[(
                "min = 0.2\nmax = 0.8\npoints = 5",
                "min = 0.2\nmax = 0.8\npoints = 6",
            )],
            &["the grid differ"],
        ),
        (
            "solver",
            &[("delta = 0.95", "delta = 0.9")],
            &["the solver differ", "solver.delta"],
        ),
        (
            "chain",
            &[("power_bins = 6", "power_bins = 5")],
            &["the chain differ", "--other-mission"],
        ),
    ];
    for (name, edits, needles) in cases {
        let c = small_with(d, &format!("{name}.toml"), edits);
        let out = d.join(format!("sim_{name}"));
        let mut p = predicate::str::contains("--config").boxed();
        for n in needles {
            p = p.and(predicate::str::contains(*n)).boxed();
        }
        simulate(&sol, &out, &["--config", c.to_str().unwrap()])
            .failure()
            .stderr(p);
        assert!(!out.exists(), "{name}: a refused run wrote its folder");
    }
}

#[test]
fn another_mission_is_flown_only_on_purpose_and_recorded() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let cfg = small_with(d, "small.toml", &[]);
    let sol = d.join("sol");
    solve(&cfg, &sol, &[]).success();
    let mission = |c: &Path, out: &Path| {
        suav()
            .args(["mission", "--config"])
            .arg(c)
            .arg("--out")
            .arg(out)
            .assert()
            .success();
    };
    // Its own mission, built again: accepted without --other-mission.
    let own = d.join("own");
    mission(&cfg, &own);
    simulate(
        &sol,
        &d.join("s_own"),
        &["--replay", "--mission", own.to_str().unwrap()],
    )
    .success();
    let doc = json(&d.join("s_own/simulation.json"));
    assert_eq!(doc["mission"]["same_chain"], true);
    // Another mission (a speed trace of the user's): refused without the flag ...
    let speed = d.join("speed.csv");
    speed_csv(&speed);
    let other = d.join("other");
    suav()
        .args(["mission", "--config"])
        .arg(&cfg)
        .arg("--speed")
        .arg(&speed)
        .arg("--out")
        .arg(&other)
        .assert()
        .success();
    let o = other.to_str().unwrap();
    simulate(&sol, &d.join("s_other"), &["--replay", "--mission", o])
        .failure()
        .stderr(
            predicate::str::contains("the chain differs")
                .and(predicate::str::contains("--other-mission")),
        );
    assert!(!d.join("s_other").exists());
    // ... accepted with it, and recorded in simulation.json.
    simulate(
        &sol,
        &d.join("s_other"),
        &["--replay", "--mission", o, "--other-mission"],
    )
    .success()
    .stdout(predicate::str::contains("another mission"));
    let doc = json(&d.join("s_other/simulation.json"));
    assert_eq!(doc["mission"]["other_mission"], true);
    assert_eq!(doc["mission"]["same_chain"], false);
    assert!(doc["warnings"].to_string().contains("--other-mission"));
    assert!(doc["mission"]["fingerprint_sha256"].is_string());
    // Monte Carlo in the other mission's chain (no --replay): refused without the flag,
    // recorded with it, and in its own mission's folder the runs are the plain simulate's.
    simulate(&sol, &d.join("mc_other"), &["--mission", o])
        .failure()
        .stderr(predicate::str::contains("--other-mission"));
    assert!(!d.join("mc_other").exists());
    simulate(
        &sol,
        &d.join("mc_other"),
        &["--mission", o, "--other-mission"],
    )
    .success()
    .stdout(predicate::str::contains("3 run(s)").and(predicate::str::contains("another mission")));
    let doc = json(&d.join("mc_other/simulation.json"));
    assert_eq!(doc["mission"]["other_mission"], true);
    assert_eq!(doc["mission"]["same_chain"], false);
    let own_s = own.to_str().unwrap();
    simulate(&sol, &d.join("mc_own"), &["--mission", own_s]).success();
    simulate(&sol, &d.join("mc_plain"), &[]).success();
    assert_eq!(
        std::fs::read_to_string(d.join("mc_own/runs.csv")).unwrap(),
        std::fs::read_to_string(d.join("mc_plain/runs.csv")).unwrap()
    );
    assert_ne!(
        std::fs::read_to_string(d.join("mc_other/runs.csv")).unwrap(),
        std::fs::read_to_string(d.join("mc_plain/runs.csv")).unwrap()
    );
}

#[test]
fn a_resume_from_another_runs_checkpoint_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let ck = |name: &str, extra: &[(&str, &str)]| {
        let mut edits = vec![("epsilon = 1e-8", "epsilon = 1e-8\ncheckpoint_every = 5")];
        edits.extend_from_slice(extra);
        small_with(d, name, &edits)
    };
    let cfg = ck("ck.toml", &[]);
    let sol = d.join("sol");
    solve(&cfg, &sol, &[]).success();
    assert!(sol.join("checkpoint.sdcoc").exists());
    let rec = json(&sol.join("checkpoint.json"));
    assert!(rec["fingerprint"]["params"].is_string());
    // The example: other parameters, the other run's history carried on.
    let cases: [(&str, Edits, &str); 3] = [
        (
            "battery",
            &[(
                "[grid.p_fc]",
                "[params.battery]\ncapacity_c = 10000.0\n\n[grid.p_fc]",
            )],
            "params.battery.capacity_c: 14400.0 in the checkpoint, 10000.0 here",
        ),
        (
            "grid",
            &[(
                "min = 2.0\nmax = 9.0\npoints = 5",
                "min = 2.0\nmax = 9.0\npoints = 6",
            )],
            "the grid differ",
        ),
        (
            "chain",
            &[("gamma_bins = 3", "gamma_bins = 2")],
            "the chain differ",
        ),
    ];
    for (name, edits, needle) in cases {
        let c = ck(&format!("{name}.toml"), edits);
        solve(&c, &sol, &["--resume"]).failure().stderr(
            predicate::str::contains("--resume")
                .and(predicate::str::contains("checkpoint.sdcoc"))
                .and(predicate::str::contains(needle)),
        );
    }
    // The folder is still the first run's, and its own settings resume.
    simulate(&sol, &d.join("sim"), &[]).success();
    solve(&cfg, &sol, &["--resume"]).success();
    // A checkpoint without its record (an older suav) is not resumed blindly.
    std::fs::remove_file(sol.join("checkpoint.json")).unwrap();
    solve(&cfg, &sol, &["--resume"])
        .failure()
        .stderr(predicate::str::contains("checkpoint.json"));
}

#[test]
fn an_unconverged_solve_exits_3_and_every_use_says_so() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    let cfg = small_with(d, "small.toml", &[]);
    let sol = d.join("sol");
    // The example: an unconverged solve exited 0 and was flown without comment.
    solve(&cfg, &sol, &["--max-iterations", "2"])
        .code(3)
        .stderr(
            predicate::str::contains("NOT converge")
                .and(predicate::str::contains("--accept-unconverged")),
        );
    let s = json(&sol.join("solve.json"));
    assert_eq!(s["verified"], false);
    assert!(s["unverified"].to_string().contains("NOT converge"));
    let m = json(&sol.join("manifest.json"));
    assert!(m["unverified"].to_string().contains("NOT converge"));
    simulate(&sol, &d.join("sim"), &[])
        .success()
        .stderr(predicate::str::contains("is NOT verified"));
    assert_eq!(
        json(&d.join("sim/simulation.json"))["solution_verified"],
        false
    );
    // Accepted on purpose: exit 0, still marked.
    solve(
        &cfg,
        &sol,
        &["--max-iterations", "2", "--accept-unconverged"],
    )
    .success();
    assert_eq!(
        json(&sol.join("manifest.json"))["unverified"][0],
        "did NOT converge (iteration cap)"
    );
    // Another cap, other method.
    solve(
        &cfg,
        &sol,
        &["--max-iterations", "1", "--method", "gauss_seidel"],
    )
    .code(3);
    // A converged solve exits 0, is verified, and is flown without the warning.
    solve(&cfg, &sol, &[]).success();
    assert_eq!(json(&sol.join("solve.json"))["verified"], true);
    simulate(&sol, &d.join("sim2"), &[])
        .success()
        .stderr(predicate::str::contains("NOT verified").not());
    suav()
        .args(["solve", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("code 3"));
}

/// `solve --resume` with the layered methods (checkpoints every pass): a run stopped by its
/// iteration cap (exit 3, its checkpoint left) and resumed without the cap ends with the
/// value, the policy and the iteration count of an uninterrupted run, to the bit.
#[test]
fn a_layered_solve_resumed_from_its_checkpoint_equals_an_uninterrupted_one() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    for method in ["gauss_seidel", "policy_iteration"] {
        let edit = format!("epsilon = 1e-8\ncheckpoint_every = 1\nmethod = \"{method}\"");
        let cfg = small_with(d, &format!("{method}.toml"), &[("epsilon = 1e-8", &edit)]);
        let (full, part) = (
            d.join(format!("{method}_full")),
            d.join(format!("{method}_part")),
        );
        solve(&cfg, &full, &["--delta", "1"]).success();
        let iterations = json(&full.join("solve.json"))["iterations"]
            .as_u64()
            .unwrap();
        assert!(iterations >= 6, "{method}: {iterations} iterations");
        let cap = (iterations / 3).to_string();
        solve(&cfg, &part, &["--delta", "1", "--max-iterations", &cap]).code(3);
        assert!(part.join("checkpoint.sdcoc").is_file(), "{method}");
        solve(&cfg, &part, &["--delta", "1", "--resume"]).success();
        for f in ["value.npy", "policy.npy"] {
            let (a, b) = (
                std::fs::read(full.join(f)).unwrap(),
                std::fs::read(part.join(f)).unwrap(),
            );
            assert!(a == b, "{method}: {f} differs after the resume");
        }
        let s = json(&part.join("solve.json"));
        assert_eq!(s["iterations"].as_u64(), Some(iterations), "{method}");
        assert_eq!(s["verified"], true, "{method}");
    }
}

/// The "nothing tells a user who pressed Ctrl-C that the run can be resumed": SIGINT
/// during a checkpointed solve exits 130 with one line naming the checkpoint and `--resume`,
/// leaves no output but the checkpoint (and its record), and the resume continues from it.
#[test]
fn ctrl_c_during_a_checkpointed_solve_says_it_can_be_resumed() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    // Value iteration at delta = 0.9999 to 1e-12 on the small grid, a checkpoint every
    // iteration: hundreds of thousands of iterations, far longer than the test waits.
    let cfg = small_with(
        d,
        "slow.toml",
        &[
            ("delta = 0.95", "delta = 0.9999"),
            (
                "epsilon = 1e-8",
                "epsilon = 1e-12\ncheckpoint_every = 1\nmethod = \"fast\"",
            ),
        ],
    );
    let out = d.join("sol");
    let bin = assert_cmd::cargo::cargo_bin("suav");
    let mut child = std::process::Command::new(&bin)
        .args(["solve", "--quiet", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let ck = out.join("checkpoint.sdcoc");
    let t0 = std::time::Instant::now();
    while !ck.is_file() {
        assert!(t0.elapsed().as_secs() < 120, "no checkpoint after 120 s");
        assert!(child.try_wait().unwrap().is_none(), "the solve ended early");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // Some iterations more (a checkpoint each), so that the resume below starts past 3.
    std::thread::sleep(std::time::Duration::from_millis(800));
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("can be resumed from") && err.contains("--resume"),
        "{err}"
    );
    assert!(err.contains(&ck.display().to_string()), "{err}");
    assert!(ck.is_file() && !out.join("solve.json").exists());
    // The resume goes on from the checkpoint: capped at 3 iterations it stops at once with the
    // checkpoint's count (a fresh solve would stop at 3), exit 3, not converged.
    solve(&cfg, &out, &["--resume", "--max-iterations", "3"]).code(3);
    let s = json(&out.join("solve.json"));
    assert!(s["iterations"].as_u64().unwrap() > 3, "{s}");
}
