//! Checkpoints and resume for every method: a run stopped after some iterations (the cap) and
//! resumed from its last checkpoint gives the uninterrupted run's result bit for bit (value,
//! policy, residual history, iteration count, work and bounds), on one thread and with the
//! helper thread of the layered methods; a checkpoint of another method or settings is
//! refused with a typed error; stale temporaries of the checkpoint are removed.

#![allow(clippy::unwrap_used)]

use sdcoc::grid::Grid;
use sdcoc::problem::Problem;
use sdcoc::solver::{
    CheckedConfig, Config, IterationRecord, Method, NoObserver, Precision, Report, Start,
    ValueIteration,
};
use sdcoc::test_problems::{RandomWalk, Synthetic};
use sdcoc::{Error, Termination, TransitionMatrix};
use std::path::{Path, PathBuf};

/// The settings of one run.
#[derive(Clone)]
struct Run {
    method: Method,
    delta: f64,
    precision: Precision,
    threads: Option<usize>,
}

impl Run {
    fn config(&self, cap: usize, every: usize, path: Option<PathBuf>) -> CheckedConfig {
        Config {
            delta: self.delta,
            epsilon: 1e-11,
            method: self.method,
            precision: self.precision,
            threads: self.threads,
            max_iterations: cap,
            checkpoint_every: every,
            checkpoint_path: path,
            ..Config::default()
        }
        .check()
        .unwrap()
    }
}

fn bits(a: &[f64]) -> Vec<u64> {
    a.iter().map(|x| x.to_bits()).collect()
}

fn solve<P: Problem>(
    p: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    cfg: CheckedConfig,
    start: Start<'_>,
) -> (Report, Vec<usize>) {
    let mut seen = Vec::new();
    let mut observer = |r: &IterationRecord| seen.push(r.iteration);
    let report = ValueIteration::new(cfg)
        .solve(p, grid, chain, start, &mut observer)
        .unwrap();
    (report, seen)
}

/// Both reports hold the same result, to the bit.
fn assert_identical(a: &Report, b: &Report, what: &str) {
    let (x, y) = (&a.solution, &b.solution);
    assert_eq!(bits(&x.value), bits(&y.value), "{what}: value");
    assert_eq!(x.policy, y.policy, "{what}: policy");
    assert_eq!(x.iterations, y.iterations, "{what}: iterations");
    assert_eq!(bits(&x.residuals), bits(&y.residuals), "{what}: residuals");
    assert_eq!(
        x.iteration_seconds.len(),
        y.iteration_seconds.len(),
        "{what}: seconds"
    );
    assert_eq!(x.termination, y.termination, "{what}: termination");
    assert_eq!(a.sweeps.to_bits(), b.sweeps.to_bits(), "{what}: sweeps");
    assert_eq!(
        a.stop_tolerance.to_bits(),
        b.stop_tolerance.to_bits(),
        "{what}: stop tolerance"
    );
    match (&a.bounds, &b.bounds) {
        // (Debug prints each float exactly: the shortest text that reads back to its bits.)
        (Some(p), Some(q)) => assert_eq!(format!("{p:?}"), format!("{q:?}"), "{what}: bounds"),
        (None, None) => {}
        _ => panic!("{what}: bounds on one side only"),
    }
}

/// Runs uninterrupted; then, for stops at about a third and two thirds of its iterations,
/// runs with checkpoints to the stop and resumes from the last checkpoint: the resumed run
/// must equal the uninterrupted one to the bit, and must have started after iteration 1.
fn resume_is_bit_identical<P: Problem>(p: &P, grid: &Grid, chain: &TransitionMatrix, run: &Run) {
    let what = format!(
        "{:?} delta {} {:?} threads {:?}",
        run.method, run.delta, run.precision, run.threads
    );
    let (full, _) = solve(p, grid, chain, run.config(1_000_000, 0, None), Start::Zero);
    assert_eq!(full.solution.termination, Termination::Converged, "{what}");
    let n = full.solution.iterations;
    assert!(n >= 12, "{what}: only {n} iterations, too few to interrupt");
    for stop in [n / 3, 2 * n / 3] {
        let dir = tempfile::tempdir().unwrap();
        let ck = dir.path().join("checkpoint.sdcoc");
        let every = (stop / 4).max(1);
        let (partial, _) = solve(
            p,
            grid,
            chain,
            run.config(stop, every, Some(ck.clone())),
            Start::Zero,
        );
        assert_eq!(partial.solution.termination, Termination::MaxIterations);
        assert!(ck.exists(), "{what}: no checkpoint after {stop} iterations");
        let (resumed, seen) = solve(
            p,
            grid,
            chain,
            run.config(1_000_000, every, Some(ck.clone())),
            Start::Checkpoint(&ck),
        );
        let first = seen.first().copied().unwrap_or(n + 1);
        assert!(
            first > 1 && first <= stop + 1,
            "{what}: the resumed run began at iteration {first} (stop {stop})"
        );
        assert_identical(&full, &resumed, &format!("{what}, stopped at {stop}"));
        // Only the checkpoint is left in the folder (no temporaries).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "{what}");
    }
}

fn synthetic() -> (Synthetic, Grid, TransitionMatrix) {
    let p = Synthetic::new([4, 5, 6], 3, 2, 3, 11).unwrap();
    let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
    (p, g, c)
}

fn run(method: Method, delta: f64, threads: Option<usize>) -> Run {
    Run {
        method,
        delta,
        precision: Precision::F64,
        threads,
    }
}

#[test]
fn plain_value_iteration_resumes_bit_identically() {
    let (p, g, c) = synthetic();
    for delta in [0.9, 1.0] {
        resume_is_bit_identical(&p, &g, &c, &run(Method::Fast, delta, None));
    }
    resume_is_bit_identical(&p, &g, &c, &run(Method::Reference, 0.9, None));
    let f32_run = Run {
        precision: Precision::F32,
        ..run(Method::Fast, 0.9, None)
    };
    resume_is_bit_identical(&p, &g, &c, &f32_run);
}

#[test]
fn gauss_seidel_resumes_bit_identically() {
    let (p, g, c) = synthetic();
    for delta in [0.98, 1.0] {
        for threads in [Some(1), Some(2)] {
            resume_is_bit_identical(&p, &g, &c, &run(Method::GaussSeidel, delta, threads));
        }
    }
}

#[test]
fn policy_iteration_resumes_bit_identically() {
    let (p, g, c) = synthetic();
    for delta in [0.98, 1.0] {
        for threads in [Some(1), Some(2)] {
            resume_is_bit_identical(&p, &g, &c, &run(Method::PolicyIteration, delta, threads));
        }
    }
}

/// A problem without a monotone axis is one block: its checkpoints are all inside it.
#[test]
fn one_block_problem_resumes_bit_identically() {
    let rw = RandomWalk::new(30).unwrap();
    let (g, c) = (rw.grid(), rw.chain());
    for method in [Method::GaussSeidel, Method::PolicyIteration] {
        for delta in [0.999, 1.0] {
            resume_is_bit_identical(&rw, &g, &c, &run(method, delta, None));
        }
    }
}

/// A checkpoint written by `run` after `stop` iterations.
fn checkpoint_of<P: Problem>(
    p: &P,
    g: &Grid,
    c: &TransitionMatrix,
    run: &Run,
    dir: &Path,
    stop: usize,
) -> PathBuf {
    let ck = dir.join("run.ckpt");
    solve(p, g, c, run.config(stop, 2, Some(ck.clone())), Start::Zero);
    assert!(ck.exists());
    ck
}

fn mismatch<P: Problem>(
    p: &P,
    g: &Grid,
    c: &TransitionMatrix,
    cfg: CheckedConfig,
    ck: &Path,
) -> (String, String) {
    let e = ValueIteration::new(cfg)
        .solve(p, g, c, Start::Checkpoint(ck), &mut NoObserver)
        .unwrap_err();
    match &e {
        Error::CheckpointMismatch { what, path, .. } => {
            assert_eq!(path, ck);
            (what.clone(), e.to_string())
        }
        other => panic!("expected a checkpoint mismatch, got {other}"),
    }
}

#[test]
fn a_checkpoint_of_other_settings_is_refused_saying_what_differs() {
    let (p, g, c) = synthetic();
    let dir = tempfile::tempdir().unwrap();
    let gs = run(Method::GaussSeidel, 1.0, None);
    let ck = checkpoint_of(&p, &g, &c, &gs, dir.path(), 10);
    // another method, layered or plain
    for method in [Method::PolicyIteration, Method::Fast, Method::Reference] {
        let (what, text) = mismatch(&p, &g, &c, run(method, 1.0, None).config(100, 0, None), &ck);
        assert_eq!(what, "method", "{text}");
        assert!(text.contains("gauss_seidel"), "{text}");
    }
    // another delta
    let (what, text) = mismatch(
        &p,
        &g,
        &c,
        run(Method::GaussSeidel, 0.99, None).config(100, 0, None),
        &ck,
    );
    assert_eq!(what, "delta", "{text}");
    assert!(text.contains("0.99"), "{text}");
    // another epsilon (the layers stop by it)
    let cfg = Config {
        epsilon: 1e-6,
        method: Method::GaussSeidel,
        ..Config::default()
    }
    .check()
    .unwrap();
    assert_eq!(mismatch(&p, &g, &c, cfg, &ck).0, "epsilon");
    // another grid size, and the same size with other nodes
    let other = Synthetic::new([4, 5, 7], 3, 2, 3, 11).unwrap();
    let (what, _) = mismatch(
        &other,
        &other.grid().unwrap(),
        &other.chain().unwrap(),
        gs.config(100, 0, None),
        &ck,
    );
    assert!(what.starts_with("size"), "{what}");
    let mut axes: Vec<Vec<f64>> = g.axes().iter().map(|a| a.points().to_vec()).collect();
    axes[0][1] += 1e-3;
    let moved = Grid::from_points(axes).unwrap();
    let (what, _) = mismatch(&p, &moved, &c, gs.config(100, 0, None), &ck);
    assert!(what.starts_with("grid axis 0"), "{what}");
    // a plain value iteration checkpoint is refused by a layered method, and f64 by f32
    let fast = run(Method::Fast, 1.0, None);
    let ck = checkpoint_of(&p, &g, &c, &fast, dir.path(), 10);
    assert_eq!(
        mismatch(&p, &g, &c, gs.config(100, 0, None), &ck).0,
        "method"
    );
    let f32_cfg = Run {
        precision: Precision::F32,
        ..fast.clone()
    };
    assert_eq!(
        mismatch(&p, &g, &c, f32_cfg.config(100, 0, None), &ck).0,
        "precision"
    );
}

#[test]
fn stale_temporaries_of_the_checkpoint_are_removed() {
    let (p, g, c) = synthetic();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // What a killed run leaves (an empty temporary of another process), and look-alikes that
    // are not temporaries of this checkpoint.
    let stale = ["checkpoint.sdcoc.tmp4242424", "checkpoint.sdcoc.tmp1"];
    let kept = [
        "checkpoint.sdcoc.tmp",
        "checkpoint.sdcoc.tmpx1",
        "other.sdcoc.tmp77",
        "checkpoint.sdcoc.tmp12.bak",
    ];
    for name in stale.iter().chain(&kept) {
        std::fs::write(d.join(name), b"").unwrap();
    }
    for method in [Method::Fast, Method::PolicyIteration] {
        let ck = d.join("checkpoint.sdcoc");
        solve(
            &p,
            &g,
            &c,
            run(method, 1.0, None).config(8, 2, Some(ck)),
            Start::Zero,
        );
        for name in stale {
            assert!(!d.join(name).exists(), "{name} left");
        }
        for name in kept {
            assert!(d.join(name).exists(), "{name} removed");
        }
        for name in stale {
            std::fs::write(d.join(name), b"").unwrap();
        }
    }
}
