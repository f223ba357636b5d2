//! `suav bench`: on the paper's grid (`configs/paper.toml`) with the default mission's chain,
//! the time of one Bellman sweep of the reference (literal nested loops) and of the fast path
//! with its default (compact), stored and separable (1-D) stencils, also per state
//! `(x_k, w_i)`; the plans' build times from `step` and from the successor tables; then a full
//! solve per method at `delta` 0.95, 0.99 and 1 (and plain value iteration with `V` stored as
//! `f32` at 0.95) with sweeps, seconds, residual, certified bound gap, difference to plain
//! value iteration and peak memory; then the policy iteration solve at `delta = 1` on the
//! tool's default grid (the SOC axis graded toward both bounds, the fuel axis toward `M_FR,min`), with its
//! ratio to the paper grid's solve of the same run (`"default_grid"` in the JSON); last, with
//! `--refine-levels`, one row per refined paper grid, each run in a child process so that its
//! peak memory is its own (`"refine_rows"`).
//!
//! `--json` prints one object:
//! `{"sweep": {"reference_s", "fast_s", "ratio", "fast_ns_per_state", "stored_s",
//! "separable_s", "separable_ratio", "fast_plan_s", "fast_plan_tables_s", "separable_plan_s",
//! "gauss_seidel_plan_s", "gauss_seidel_plan_tables_s", ...}, "solves": [{"method", "delta",
//! "precision", "sweeps", "seconds", "residual", "stop_tolerance", "bound_gap",
//! "max_abs_diff_vs_vi", "value_arrays_mib", ...}], "default_grid": {..., "ratio_to_paper_grid"},
//! "refine_rows": [{"refine", "states", "seconds", "peak_rss_mib", "fast_ns_per_state", ...}],
//! "grid": {...}, "threads"}`.

use anyhow::{Context, Result};
use clap::Args;
use sdcoc::solver::separable::{Redeclared, SuccessorTable};
use sdcoc::solver::{
    Config, FastBellman, GaussSeidelPlan, Method, NoObserver, Precision, Report, Start, Stencils,
    ValueIteration, reference,
};
// Solves run inside the bench's pool (`Config::threads` unset: the current pool).
use serde_json::{Value, json};
use std::time::Instant;
use suav::experiment::Setup;

/// Arguments of `suav bench`.
#[derive(Debug, Args)]
#[command(mut_arg("quick", |a| a.help("Fewer repetitions of the sweep timing, and plain value \
    iteration at delta = 0.95 only")))]
pub struct BenchArgs {
    /// `--json`.
    #[command(flatten)]
    pub json: crate::args::JsonArg,
    /// `--quick`: fewer repetitions of the sweep timing, and plain value iteration at
    /// delta = 0.95 only.
    #[command(flatten)]
    pub quick: crate::args::QuickArg,
    /// Also run plain value iteration at delta = 1 (slow: about 20 000 sweeps, many minutes).
    #[arg(long)]
    pub vi_delta_one: bool,
    /// Halve the SOC and P_FC grid steps this many times (0: the paper's 13 x 15 x 51).
    #[arg(long, default_value_t = 0)]
    pub refine: u32,
    /// Termination tolerance of every solve (default 1e-10, the paper's); the two `delta = 1`
    /// rows at 1e-7, which show what a looser tolerance saves, run only when it is tighter.
    #[arg(long, default_value_t = 1e-10)]
    pub epsilon: f64,
    /// Number of threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run only the solves of these methods (comma-separated: fast, gauss_seidel,
    /// policy_iteration; default all). Without `fast`, `max_abs_diff_vs_vi` is null.
    #[arg(long, value_delimiter = ',', value_parser = super::solve::parse_method)]
    pub methods: Vec<Method>,
    /// Only the sweep and plan timings, no full solves.
    #[arg(long)]
    pub sweep_only: bool,
    /// Also solve delta = 1 by policy iteration on the paper grid refined this many times
    /// (comma-separated levels, e.g. `1,2`), each in a child process, with its peak memory.
    #[arg(long, value_delimiter = ',')]
    pub refine_levels: Vec<u32>,
    /// Internal: the child process of one `--refine-levels` row.
    #[arg(long, hide = true)]
    pub refine_child: bool,
}

/// Peak resident memory of this process so far [MiB] (Linux `VmHWM`; `None` elsewhere).
fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Fast => "value_iteration",
        Method::Reference => "reference",
        Method::GaussSeidel => "gauss_seidel",
        Method::PolicyIteration => "policy_iteration",
    }
}

/// Runs `suav bench`.
pub fn run(a: BenchArgs) -> Result<()> {
    let threads = a.threads;
    sdcoc::solver::with_threads(threads, move || bench(a))?
}

/// The paper grid of the bench (refined `refine` times) and its problem.
fn paper_setup(refine: u32) -> Result<(suav::Config, Setup, f64)> {
    let mut cfg = suav::Config::paper();
    cfg.grid = cfg.grid.refined(&cfg.params, refine, [true, false, true])?;
    let t0 = Instant::now();
    let setup = Setup::build(&cfg)?;
    Ok((cfg, setup, t0.elapsed().as_secs_f64()))
}

fn bench(a: BenchArgs) -> Result<()> {
    if a.refine_child {
        return refine_child(&a);
    }
    let (cfg, setup, setup_s) = paper_setup(a.refine)?;
    let (grid, chain) = (&setup.grid, &setup.transitions);
    let (n, nw) = (grid.n_nodes(), chain.n_states());
    let say = |s: String| {
        if !a.json.json {
            eprintln!("{s}");
        }
    };
    say(format!(
        "grid {:?} ({} nodes) x {} disturbances ({} chain entries); setup {:.2} s",
        grid.shape(),
        n,
        nw,
        chain.nnz(),
        setup_s
    ));
    let sweep = sweep_timings(&a, &setup, &say)?;
    let mut solves = if a.sweep_only {
        Vec::new()
    } else {
        solve_rows(&a, &setup, &say)?
    };
    if !a.sweep_only && !a.quick.quick {
        solves.push(robust_row(&setup, &cfg, &say)?);
    }
    let default_grid_row =
        !a.sweep_only && (a.methods.is_empty() || a.methods.contains(&Method::PolicyIteration));
    let default_grid = if default_grid_row {
        let mut d = default_grid_solve(&a, &say)?;
        // The same solve on the paper grid in this run, for the ratio.
        let paper = solves.iter().find(|s| {
            s["method"] == "policy_iteration" && s["delta"] == 1.0 && s["epsilon"] == a.epsilon
        });
        if let (Some(p), Some(sec)) = (paper, d["seconds"].as_f64()) {
            let ps = p["seconds"].as_f64().unwrap_or(f64::NAN);
            d["paper_grid_seconds"] = json!(ps);
            d["ratio_to_paper_grid"] = finite_or_null(sec / ps);
            say(format!(
                "default grid / paper grid (policy iteration, delta 1): {sec:.2} s / {ps:.2} s = {:.2}",
                sec / ps
            ));
        }
        Some(d)
    } else {
        None
    };
    let refine = refine_rows(&a, &say)?;
    if a.json.json {
        let obj = json!({
            "sweep": sweep,
            "solves": solves,
            "default_grid": default_grid,
            "refine_rows": refine,
            "grid": {
                "shape": grid.shape(),
                "nodes": n,
                "disturbances": nw,
                "chain_nnz": chain.nnz(),
                "states": n * nw,
                "refine": a.refine,
            },
            "epsilon": a.epsilon,
            "threads": sdcoc::solver::current_threads(),
            "setup_s": setup_s,
            "peak_rss_mib": peak_rss_mib(),
        });
        println!("{}", serde_json::to_string_pretty(&obj)?);
    }
    Ok(())
}

/// Times `f` (seconds).
fn time(f: &mut dyn FnMut() -> Result<()>) -> Result<f64> {
    let t = Instant::now();
    f()?;
    Ok(t.elapsed().as_secs_f64())
}

/// The plans' build times, best of a few alternated runs: the fast operator's stored plan
/// from one `step` per triple (the problem's declaration hidden) and from the successor
/// tables, its separable plan, the Gauss-Seidel plan both ways, and the tables alone.
fn plan_timings(a: &BenchArgs, setup: &Setup) -> Result<Value> {
    let (problem, grid, chain) = (&setup.problem, &setup.grid, &setup.transitions);
    let kind = sdcoc::Interpolation::Linear;
    let undeclared = Redeclared::undeclared(problem);
    let mut t_plan = [(); 7].map(|_| Vec::new());
    let st = Stencils::Stored;
    for _ in 0..if a.quick.quick { 2 } else { 3 } {
        t_plan[0].push(time(&mut || {
            FastBellman::with_stencils(&undeclared, grid, chain, kind, 0.95, st).map(drop)?;
            Ok(())
        })?);
        t_plan[1].push(time(&mut || {
            FastBellman::with_stencils(problem, grid, chain, kind, 0.95, st).map(drop)?;
            Ok(())
        })?);
        t_plan[2].push(time(&mut || {
            FastBellman::with_stencils(problem, grid, chain, kind, 0.95, Stencils::Separable)
                .map(drop)?;
            Ok(())
        })?);
        t_plan[3].push(time(&mut || {
            GaussSeidelPlan::new(&undeclared, grid, chain, kind).map(drop)?;
            Ok(())
        })?);
        t_plan[4].push(time(&mut || {
            GaussSeidelPlan::new(problem, grid, chain, kind).map(drop)?;
            Ok(())
        })?);
        t_plan[5].push(time(&mut || {
            SuccessorTable::for_plan(problem, grid).map(drop)?;
            Ok(())
        })?);
        t_plan[6].push(time(&mut || {
            FastBellman::new(problem, grid, chain, kind, 0.95).map(drop)?;
            Ok(())
        })?);
    }
    let [plan, tables_plan, sep, gs, gs_tables, tables, default] =
        t_plan.map(|t| t.into_iter().fold(f64::INFINITY, f64::min));
    let calls = SuccessorTable::for_plan(problem, grid)?.map_or(0, |t| t.step_calls());
    Ok(json!({
        "fast_plan_s": plan,
        "fast_plan_tables_s": tables_plan,
        "default_plan_s": default,
        "separable_plan_s": sep,
        "tables_s": tables,
        "tables_step_calls": calls,
        "gauss_seidel_plan_s": gs,
        "gauss_seidel_plan_tables_s": gs_tables,
    }))
}

/// One Bellman sweep of the reference and of the fast operator with each kind of stencils
/// (the default, [`FastBellman::new`]'s, then stored and separable), alternately, median;
/// the per-state time is the sweep's over the states `(x_k, w_i)`, nodes x occupied cells.
fn sweep_timings(a: &BenchArgs, setup: &Setup, say: &dyn Fn(String)) -> Result<Value> {
    let (problem, grid, chain) = (&setup.problem, &setup.grid, &setup.transitions);
    let size = grid.n_nodes() * chain.n_states();
    let kind = sdcoc::Interpolation::Linear;
    // From a non-trivial value.
    let v: Vec<f64> = (0..size).map(|s| 1.0 + (s % 97) as f64).collect();
    let mut out = vec![vec![0.0; size]; 3];
    let reps_ref = if a.quick.quick { 1 } else { 3 };
    let mut t_ref = Vec::new();
    for _ in 0..reps_ref {
        let t = Instant::now();
        reference::bellman(problem, grid, chain, kind, 0.95, &v, &mut out[0])?;
        t_ref.push(t.elapsed().as_secs_f64());
    }
    let reference_s = median(t_ref);
    let mut plans = plan_timings(a, setup)?;
    let ops = [
        FastBellman::new(problem, grid, chain, kind, 0.95)?,
        FastBellman::with_stencils(problem, grid, chain, kind, 0.95, Stencils::Stored)?,
        FastBellman::with_stencils(problem, grid, chain, kind, 0.95, Stencils::Separable)?,
    ];
    let mut t = [(); 3].map(|_| Vec::new());
    for _ in 0..if a.quick.quick { 7 } else { 21 } {
        for (k, op) in ops.iter().enumerate() {
            t[k].push(time(&mut || {
                op.apply(&v, &mut out[k])?;
                Ok(())
            })?);
        }
    }
    let same = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
    let [fast_s, stored_s, separable_s] = t.map(median);
    let mib = |b: usize| b as f64 / (1024.0 * 1024.0);
    let ns = |s: f64| s * 1e9 / size as f64;
    say(format!(
        "one sweep: reference {reference_s:.3} s, fast ({:?} stencils) {:.2} ms = {:.1} ns per \
         state (plan {:.1} MiB): ratio {:.0}; stored {:.2} ms ({:.1} ns per state, {:.1} MiB, \
         stored / fast {:.2}); separable {:.2} ms ({:.1} MiB); same bits: {}, {}",
        ops[0].stencils(),
        fast_s * 1e3,
        ns(fast_s),
        mib(ops[0].plan_bytes()),
        reference_s / fast_s,
        stored_s * 1e3,
        ns(stored_s),
        mib(ops[1].plan_bytes()),
        stored_s / fast_s,
        separable_s * 1e3,
        mib(ops[2].plan_bytes()),
        same(&out[0], &out[1]),
        same(&out[1], &out[2]),
    ));
    let extra = json!({
        "reference_s": reference_s,
        "fast_s": fast_s,
        "fast_stencils": ops[0].stencils(),
        "fast_ns_per_state": ns(fast_s),
        "ratio": reference_s / fast_s,
        "fast_plan_mib": mib(ops[0].plan_bytes()),
        "stored_s": stored_s,
        "stored_ns_per_state": ns(stored_s),
        "stored_plan_mib": mib(ops[1].plan_bytes()),
        "stored_over_fast": stored_s / fast_s,
        "fast_same_bits_as_stored": same(&out[0], &out[1]),
        "separable_s": separable_s,
        "separable_ratio": stored_s / separable_s,
        "separable_same_bits": same(&out[1], &out[2]),
        "separable_plan_mib": mib(ops[2].plan_bytes()),
        "states": size,
        "occupied_cells": chain.n_states(),
    });
    if let (Some(p), Some(e)) = (plans.as_object_mut(), extra.as_object()) {
        p.extend(e.clone());
    }
    Ok(plans)
}

/// The solves of the paper grid's rows: each method at `delta` 0.95, 0.99 and 1 (see
/// [`BenchArgs`]), plain value iteration first at each delta so that the others can be
/// compared to it.
fn solve_rows(a: &BenchArgs, setup: &Setup, say: &dyn Fn(String)) -> Result<Vec<Value>> {
    let eps = a.epsilon;
    let f64s = Precision::F64;
    let mut runs: Vec<(Method, Precision, f64, f64)> = vec![
        (Method::Fast, f64s, 0.95, eps),
        // V stored as f32 (arithmetic in f64), against the f64 run above.
        (Method::Fast, Precision::F32, 0.95, eps),
        (Method::GaussSeidel, f64s, 0.95, eps),
        (Method::GaussSeidel, f64s, 0.99, eps),
        (Method::GaussSeidel, f64s, 1.0, eps),
        (Method::PolicyIteration, f64s, 0.95, eps),
        (Method::PolicyIteration, f64s, 0.99, eps),
        (Method::PolicyIteration, f64s, 1.0, eps),
    ];
    if eps < 1e-7 {
        // Enough for a certified relative gap of about 1e-6 at delta = 1: what a looser
        // tolerance than the bench's saves.
        let after_gs = runs
            .iter()
            .position(|r| r.0 == Method::GaussSeidel && r.2 == 1.0)
            .map_or(runs.len(), |i| i + 1);
        runs.insert(after_gs, (Method::GaussSeidel, f64s, 1.0, 1e-7));
        runs.push((Method::PolicyIteration, f64s, 1.0, 1e-7));
    }
    if !a.quick.quick {
        runs.insert(3, (Method::Fast, f64s, 0.99, eps));
    }
    if a.vi_delta_one {
        runs.push((Method::Fast, f64s, 1.0, eps));
    }
    if !a.methods.is_empty() {
        runs.retain(|r| a.methods.contains(&r.0));
    }
    let plain = |r: &(Method, Precision, f64, f64)| r.0 == Method::Fast && r.1 == f64s;
    runs.sort_by(|x, y| x.2.total_cmp(&y.2).then(plain(y).cmp(&plain(x))));
    let mut known = Known::default();
    let mut solves = Vec::new();
    for (method, precision, delta, epsilon) in runs {
        let c = Config {
            delta,
            epsilon,
            method,
            precision,
            max_iterations: 1_000_000,
            ..Config::default()
        }
        .check()?;
        solves.push(solve_row(setup, c, eps, &mut known, say)?);
    }
    Ok(solves)
}

/// The values of earlier solves of this run: plain value iteration's per delta (at the
/// bench's epsilon), Gauss-Seidel's per (delta, epsilon).
#[derive(Default)]
struct Known {
    vi: Vec<(f64, Vec<f64>)>,
    gs: Vec<((f64, f64), Vec<f64>)>,
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// One solve of the paper grid and its row, compared to the earlier solves in `known`.
fn solve_row(
    setup: &Setup,
    c: sdcoc::solver::CheckedConfig,
    bench_eps: f64,
    known: &mut Known,
    say: &dyn Fn(String),
) -> Result<Value> {
    let (problem, grid, chain) = (&setup.problem, &setup.grid, &setup.transitions);
    let size = grid.n_nodes() * chain.n_states();
    let cc = c.config();
    let (method, precision, delta, epsilon) = (cc.method, cc.precision, cc.delta, cc.epsilon);
    let (name, value_bytes) = match precision {
        Precision::F32 => ("value_iteration_f32", 4),
        _ => (method_name(method), 8),
    };
    let t = Instant::now();
    let rep: Report =
        ValueIteration::new(c).solve(problem, grid, chain, Start::Zero, &mut NoObserver)?;
    let seconds = t.elapsed().as_secs_f64();
    let sol = &rep.solution;
    let diff = known
        .vi
        .iter()
        .find(|(d, _)| *d == delta)
        .map(|(_, vi)| max_abs_diff(vi, &sol.value));
    let diff_gs = (method == Method::PolicyIteration)
        .then(|| {
            known
                .gs
                .iter()
                .find(|(k, _)| *k == (delta, epsilon))
                .map(|(_, gs)| max_abs_diff(gs, &sol.value))
        })
        .flatten();
    if method == Method::Fast && precision == Precision::F64 && epsilon == bench_eps {
        known.vi.push((delta, sol.value.clone()));
    }
    if method == Method::GaussSeidel {
        known.gs.push(((delta, epsilon), sol.value.clone()));
    }
    let vmax = sol.value.iter().copied().fold(0.0, f64::max);
    let (gap, jres) = rep
        .bounds
        .map_or((f64::NAN, f64::NAN), |b| (b.rel_gap, b.jacobi_residual));
    say(format!(
        "{:>16} delta {delta:<5} eps {epsilon:.0e} sweeps {:>9.1} ({} iterations/passes) {seconds:>8.2} s \
         residual {:.2e} jacobi {:.2e} gap {:.2e} max V {vmax:.2} diff vs VI {} peak {:.0} MiB",
        name,
        rep.sweeps,
        sol.iterations,
        sol.final_residual(),
        jres,
        gap,
        diff.map_or("-".to_string(), |d| format!("{d:.2e}")),
        peak_rss_mib().unwrap_or(f64::NAN),
    ));
    Ok(json!({
        "grid": "paper",
        "method": name,
        "precision": precision,
        "stop_tolerance": rep.stop_tolerance,
        "value_arrays_mib": (2 * size * value_bytes) as f64 / (1024.0 * 1024.0),
        "delta": delta,
        "epsilon": epsilon,
        "sweeps": rep.sweeps,
        "iterations": sol.iterations,
        "seconds": seconds,
        "solve_seconds": rep.solve_seconds,
        "converged": sol.termination == sdcoc::Termination::Converged,
        "residual": finite_or_null(sol.final_residual()),
        "jacobi_residual": finite_or_null(jres),
        "bound_gap": finite_or_null(gap),
        "bounds_verified": rep.bounds.is_some_and(|b| b.verified),
        "max_value": vmax,
        "max_abs_diff_vs_vi": diff,
        "max_abs_diff_vs_gauss_seidel": diff_gs,
        "peak_rss_mib": peak_rss_mib(),
    }))
}

/// The robust solve at delta = 1 (L1 balls from the counts at 95% for all rows at once),
/// started from the nominal value, beside the nominal solves (not with --quick: it is minutes
/// on the paper grid).
fn robust_row(setup: &Setup, cfg: &suav::Config, say: &dyn Fn(String)) -> Result<Value> {
    let (problem, grid, chain) = (&setup.problem, &setup.grid, &setup.transitions);
    let nominal = ValueIteration::new(
        Config {
            delta: 1.0,
            epsilon: 1e-7,
            method: Method::PolicyIteration,
            ..Config::default()
        }
        .check()?,
    )
    .solve(problem, grid, chain, Start::Zero, &mut NoObserver)?;
    let t = Instant::now();
    let rep = suav::robustness::solve_robust(
        setup,
        cfg,
        0.95,
        1e-3,
        20_000,
        Some(&nominal.solution.value),
    )?;
    let seconds = t.elapsed().as_secs_f64();
    let gap = rep.bounds.map_or(f64::NAN, |b| b.rel_gap);
    say(format!(
        "{:>16} delta 1     eps 1e-3  sweeps {:>9} {seconds:>8.2} s gap {gap:.2e} (from the nominal value, {:.2} s)",
        "robust", rep.sweeps, nominal.solve_seconds
    ));
    Ok(json!({
        "grid": "paper",
        "method": "robust",
        "delta": 1.0,
        "epsilon": 1e-3,
        "confidence": 0.95,
        "sweeps": rep.sweeps,
        "seconds": seconds,
        "solve_seconds": rep.solve_seconds,
        "nominal_start_seconds": nominal.solve_seconds,
        "converged": rep.solution.termination == sdcoc::Termination::Converged,
        "bound_gap": finite_or_null(gap),
        "bounds_verified": rep.bounds.is_some_and(|b| b.verified),
        "peak_rss_mib": peak_rss_mib(),
    }))
}

/// The `--refine-levels` rows: each level in a child process of this binary (`suav bench
/// --refine-child`), so that its peak resident memory (`VmHWM` read by the child at its end)
/// is that level's alone.
fn refine_rows(a: &BenchArgs, say: &dyn Fn(String)) -> Result<Vec<Value>> {
    let exe = std::env::current_exe().context("locating the suav binary for --refine-levels")?;
    let mut rows = Vec::new();
    for &level in &a.refine_levels {
        let mut cmd = std::process::Command::new(&exe);
        cmd.args(["bench", "--json", "--refine-child", "--refine"])
            .arg(level.to_string())
            .arg("--epsilon")
            .arg(a.epsilon.to_string());
        if let Some(t) = a.threads {
            cmd.arg("--threads").arg(t.to_string());
        }
        let out = cmd
            .stderr(std::process::Stdio::inherit())
            .output()
            .with_context(|| format!("running {} for --refine {level}", exe.display()))?;
        if !out.status.success() {
            anyhow::bail!(
                "the child bench for --refine {level} failed: {}",
                out.status
            );
        }
        let row: Value = serde_json::from_slice(&out.stdout)
            .with_context(|| format!("reading the child bench's JSON for --refine {level}"))?;
        say(format!(
            "--refine {level}: {} states, policy iteration delta 1 {:.2} s, gap {:.2e}, peak \
             {:.0} MiB (solve), fast sweep {:.1} ns per state, peak {:.0} MiB (with the sweep)",
            row["states"],
            row["seconds"].as_f64().unwrap_or(f64::NAN),
            row["bound_gap"].as_f64().unwrap_or(f64::NAN),
            row["peak_rss_mib"].as_f64().unwrap_or(f64::NAN),
            row["fast_ns_per_state"].as_f64().unwrap_or(f64::NAN),
            row["peak_rss_with_sweep_mib"].as_f64().unwrap_or(f64::NAN),
        ));
        rows.push(row);
    }
    Ok(rows)
}

/// `--refine-child`: the paper grid refined `--refine` times, policy iteration at
/// `delta = 1` from a fresh process (the peak is read right after it), then the default fast
/// operator's sweep (median of 3); one JSON object on stdout.
fn refine_child(a: &BenchArgs) -> Result<()> {
    let (_, setup, setup_s) = paper_setup(a.refine)?;
    let (problem, grid, chain) = (&setup.problem, &setup.grid, &setup.transitions);
    let size = grid.n_nodes() * chain.n_states();
    let c = Config {
        delta: 1.0,
        epsilon: a.epsilon,
        method: Method::PolicyIteration,
        max_iterations: 1_000_000,
        ..Config::default()
    }
    .check()?;
    let t = Instant::now();
    let rep = ValueIteration::new(c).solve(problem, grid, chain, Start::Zero, &mut NoObserver)?;
    let seconds = t.elapsed().as_secs_f64();
    let peak = peak_rss_mib();
    let sol = &rep.solution;
    let gap = rep.bounds.map_or(f64::NAN, |b| b.rel_gap);
    let (sweeps, iterations, converged) = (
        rep.sweeps,
        sol.iterations,
        sol.termination == sdcoc::Termination::Converged,
    );
    drop(rep);
    let op = FastBellman::new(problem, grid, chain, sdcoc::Interpolation::Linear, 0.95)?;
    let v: Vec<f64> = (0..size).map(|s| 1.0 + (s % 97) as f64).collect();
    let mut out = vec![0.0; size];
    let mut ts = Vec::new();
    for _ in 0..3 {
        ts.push(time(&mut || {
            op.apply(&v, &mut out)?;
            Ok(())
        })?);
    }
    let sweep_s = median(ts);
    let row = json!({
        "refine": a.refine,
        "shape": grid.shape(),
        "nodes": grid.n_nodes(),
        "states": size,
        "setup_s": setup_s,
        "method": method_name(Method::PolicyIteration),
        "delta": 1.0,
        "epsilon": a.epsilon,
        "sweeps": sweeps,
        "iterations": iterations,
        "seconds": seconds,
        "converged": converged,
        "bound_gap": finite_or_null(gap),
        "peak_rss_mib": peak,
        "fast_sweep_s": sweep_s,
        "fast_ns_per_state": sweep_s * 1e9 / size as f64,
        "fast_plan_mib": op.plan_bytes() as f64 / (1024.0 * 1024.0),
        "peak_rss_with_sweep_mib": peak_rss_mib(),
        "threads": sdcoc::solver::current_threads(),
    });
    println!("{}", serde_json::to_string_pretty(&row)?);
    Ok(())
}

/// Policy iteration at `delta = 1` on the tool's default grid (refined like the paper grid by
/// `--refine`), for the row `"grid": "default"`.
fn default_grid_solve(a: &BenchArgs, say: &dyn Fn(String)) -> Result<Value> {
    let mut cfg = suav::Config::default();
    cfg.grid = cfg
        .grid
        .refined(&cfg.params, a.refine, [true, false, true])?;
    let setup = Setup::build(&cfg)?;
    let (problem, grid, chain) = (&setup.problem, &setup.grid, &setup.transitions);
    let c = Config {
        delta: 1.0,
        epsilon: a.epsilon,
        method: Method::PolicyIteration,
        max_iterations: 1_000_000,
        ..Config::default()
    }
    .check()?;
    let t = Instant::now();
    let rep = ValueIteration::new(c).solve(problem, grid, chain, Start::Zero, &mut NoObserver)?;
    let seconds = t.elapsed().as_secs_f64();
    let sol = &rep.solution;
    let gap = rep.bounds.map_or(f64::NAN, |b| b.rel_gap);
    say(format!(
        "default grid {:?} ({} nodes): policy_iteration delta 1 eps {:.0e} sweeps {:.1} \
         {seconds:.2} s gap {gap:.2e} peak {:.0} MiB",
        grid.shape(),
        grid.n_nodes(),
        a.epsilon,
        rep.sweeps,
        peak_rss_mib().unwrap_or(f64::NAN),
    ));
    Ok(json!({
        "grid": "default",
        "shape": grid.shape(),
        "nodes": grid.n_nodes(),
        "method": method_name(Method::PolicyIteration),
        "precision": Precision::F64,
        "delta": 1.0,
        "epsilon": a.epsilon,
        "sweeps": rep.sweeps,
        "iterations": sol.iterations,
        "seconds": seconds,
        "solve_seconds": rep.solve_seconds,
        "converged": sol.termination == sdcoc::Termination::Converged,
        "residual": finite_or_null(sol.final_residual()),
        "bound_gap": finite_or_null(gap),
        "bounds_verified": rep.bounds.is_some_and(|b| b.verified),
        "peak_rss_mib": peak_rss_mib(),
    }))
}
