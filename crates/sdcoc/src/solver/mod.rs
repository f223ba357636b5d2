//! Value iteration (paper Section 4): `V_0 = 0`;
//! `V_n(x_k, w_i) = max_u {r + delta * sum_j p_ij F_{n-1}(f(x_k, u, w_i), w_j)}` where
//! `F_{n-1}(x, w_j)` interpolates `V_{n-1}(., w_j)` at `x` if `(x, w_j)` is admissible and is 0
//! otherwise; `V_n = 0` at inadmissible grid points; stop when `max |V_n - V_{n-1}| <= epsilon`.
//! (The paper prints `delta^t` in the recursion; it is the constant `delta` of eq. 37.)
//!
//! Values are laid out `[w][node]`: `value[i * n_nodes + k]` is `V(x_k, w_i)`, `k` the grid's
//! row-major flat index.
//!
//! ```
//! use sdcoc::solver::{Config, ValueIteration, NoObserver, Termination};
//! use sdcoc::test_problems::RandomWalk;
//! let rw = RandomWalk::new(6).unwrap();
//! let sol = ValueIteration::new(Config::default().check().unwrap())
//!     .run(&rw, &rw.grid(), &rw.chain(), &mut NoObserver)
//!     .unwrap();
//! assert_eq!(sol.termination, Termination::Converged);
//! // averaged over the first step's direction, V(k) = k (N - k)
//! let v2 = 0.5 * (sol.value_at(0, 2) + sol.value_at(1, 2));
//! assert!((v2 - 8.0).abs() < 1e-8);
//! ```

pub mod bounds;
pub(crate) mod check;
pub(crate) mod config;
pub mod fast;
pub(crate) mod layered;
pub mod reference;
pub mod separable;

pub use bounds::Bounds;
use check::validate;
pub use config::{CheckedConfig, Config, Method, Precision, Termination};
pub use fast::{FastBellman, Stencils, Storage};
pub use layered::{GaussSeidelPlan, gauss_seidel, policy_iteration};

use crate::grid::Grid;
use crate::io::{read_container, write_container};
use crate::policy::choice::NO_CONTROL;
use crate::problem::Problem;
use crate::solution::Solution;
use crate::{Error, Result, TransitionMatrix};
use std::path::Path;
use std::time::Instant;

/// What an observer receives after each iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationRecord {
    /// The iteration number `n` (1-based, counting iterations of a resumed run too).
    pub iteration: usize,
    /// `max |V_n - V_{n-1}|`.
    pub residual: f64,
    /// Seconds this iteration took.
    pub seconds: f64,
}

/// Receives per-iteration records (the library itself prints nothing).
pub trait Observer {
    /// Called after each iteration.
    fn observe(&mut self, record: &IterationRecord);
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _record: &IterationRecord) {}
}

impl<F: FnMut(&IterationRecord)> Observer for F {
    fn observe(&mut self, record: &IterationRecord) {
        self(record)
    }
}

/// Where value iteration starts.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// `V_0 = 0` (the paper).
    Zero,
    /// A given value, laid out `[w][node]` (warm start, e.g. for sweeps over `delta`).
    Value(&'a [f64]),
    /// Resume from a checkpoint file written by an earlier run.
    Checkpoint(&'a Path),
}

/// Magic bytes of checkpoint files.
pub const CHECKPOINT_MAGIC: [u8; 8] = *b"SDCOCCKP";

/// A solution with what the solver certifies about it.
#[derive(Debug, Clone)]
pub struct Report {
    /// The solution (value, policy, residuals).
    pub solution: Solution,
    /// Certified bounds `lower <= V* <= upper` around the value (see [`bounds`]); `None`
    /// where not available (cubic interpolation, negative rewards).
    pub bounds: Option<Bounds>,
    /// Work in full-grid sweep equivalents (Gauss-Seidel passes over one layer count as a
    /// fraction of a sweep; plain value iteration: its iterations).
    pub sweeps: f64,
    /// Seconds of the solve proper (plan, iterations), without the policy table and bounds.
    pub solve_seconds: f64,
    /// The tolerance on `max |V_n - V_{n-1}|` that the stopping rule applied at the end:
    /// `epsilon`, or with [`Precision::F32`] `max(epsilon, 2 ulp)` of `f32` at `max |V|`
    /// (the floor an `f32` iterate can reach).
    pub stop_tolerance: f64,
}

/// The Jacobi iteration of plain value iteration, its history and checkpoints.
struct Iteration<'c> {
    cfg: &'c Config,
    grid: &'c Grid,
    n_w: usize,
    residuals: &'c mut Vec<f64>,
    seconds: &'c mut Vec<f64>,
}

impl Iteration<'_> {
    /// Iterates `v <- sweep(v)` on values stored as `T` from `v0` until
    /// `max |V_n - V_{n-1}| <= max(epsilon, 2 T::spacing(max |V_n|))` or the cap; `sweep`
    /// returns `(max change, max |V_n|)`. Returns the value (as `f64`), why it stopped, the
    /// iteration count and the tolerance applied last.
    fn iterate<T: Storage, O: Observer>(
        &mut self,
        v0: Vec<f64>,
        observer: &mut O,
        mut sweep: impl FnMut(&[T], &mut [T]) -> Result<(f64, f64)>,
    ) -> Result<(Vec<f64>, Termination, usize, f64)> {
        let cfg = self.cfg;
        let mut v: Vec<T> = v0.iter().map(|&x| T::put(x)).collect();
        drop(v0);
        let mut v_new = vec![T::put(0.0); v.len()];
        let mut termination = Termination::MaxIterations;
        let mut iteration = self.residuals.len();
        let mut tolerance = cfg.epsilon;
        if self
            .residuals
            .last()
            .is_some_and(|&last| last <= cfg.epsilon)
        {
            termination = Termination::Converged;
        }
        while termination != Termination::Converged && iteration < cfg.max_iterations {
            let ti = Instant::now();
            let (residual, vmax) = sweep(&v, &mut v_new)?;
            iteration += 1;
            if !residual.is_finite() {
                return Err(Error::Numerical {
                    iteration,
                    reason: "a value is not finite (check the problem's step and reward)".into(),
                });
            }
            std::mem::swap(&mut v, &mut v_new);
            let seconds = ti.elapsed().as_secs_f64();
            self.residuals.push(residual);
            self.seconds.push(seconds);
            observer.observe(&IterationRecord {
                iteration,
                residual,
                seconds,
            });
            tolerance = cfg.epsilon.max(2.0 * T::spacing(vmax));
            if residual <= tolerance {
                termination = Termination::Converged;
            }
            if let Some(path) = &cfg.checkpoint_path
                && cfg.checkpoint_every > 0
                && iteration.is_multiple_of(cfg.checkpoint_every)
            {
                let v64: Vec<f64> = v.iter().map(|x| x.get()).collect();
                save_checkpoint(
                    path,
                    cfg,
                    self.grid,
                    self.n_w,
                    &v64,
                    self.residuals,
                    self.seconds,
                )?;
            }
        }
        Ok((
            v.iter().map(|x| x.get()).collect(),
            termination,
            iteration,
            tolerance,
        ))
    }
}

/// The states with infinite value at `delta = 1`: some control keeps the state admissible
/// forever with probability one (see [`GaussSeidelPlan::closed_states`]).
#[derive(Debug, Clone, PartialEq)]
pub struct InfiniteValue {
    /// How many `(x_k, w_i)` grid points.
    pub count: usize,
    /// An example: `(w_i, node k)`.
    pub example: (usize, usize),
    /// The example's coordinates.
    pub example_x: Vec<f64>,
}

/// Checks, before solving at `delta = 1`, whether some states have infinite value (the
/// problem must have linear interpolation and rewards `> 0` for the check to be exact;
/// otherwise `None` is returned). `Ok(None)`: every value is finite.
pub fn find_infinite_value<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    interpolation: crate::grid::Interpolation,
) -> Result<Option<InfiniteValue>> {
    let plan = GaussSeidelPlan::new(problem, grid, chain, interpolation)?;
    Ok(infinite_from_plan(&plan, grid))
}

fn infinite_from_plan(plan: &GaussSeidelPlan, grid: &Grid) -> Option<InfiniteValue> {
    if plan.r_min() <= 0.0 || plan.interpolation() != crate::grid::Interpolation::Linear {
        return None;
    }
    let closed = plan.closed_states();
    let first = *closed.first()?;
    let nw = plan.n_disturbances();
    let (k, i) = (first / nw, first % nw);
    Some(InfiniteValue {
        count: closed.len(),
        example: (i, k),
        example_x: grid.node(k),
    })
}

fn infinite_error(inf: &InfiniteValue) -> Error {
    Error::InfiniteValue {
        count: inf.count,
        example_w: inf.example.0,
        example_node: inf.example.1,
        example_x: inf.example_x.clone(),
    }
}

/// Smallest reward over admissible state-control pairs (`+inf` if none).
fn min_reward<P: Problem>(problem: &P, grid: &Grid) -> f64 {
    use rayon::prelude::*;
    (0..grid.n_nodes())
        .into_par_iter()
        .map(|k| {
            let x = grid.node(k);
            let mut r = f64::INFINITY;
            for i in 0..problem.n_disturbances() {
                if problem.admissible(&x, i) {
                    for u in 0..problem.n_controls() {
                        r = r.min(problem.reward(&x, u, i));
                    }
                }
            }
            r
        })
        .reduce(|| f64::INFINITY, f64::min)
}

/// Value iteration with validated settings.
#[derive(Debug, Clone)]
pub struct ValueIteration {
    cfg: CheckedConfig,
}

enum Op<'a, P: Problem> {
    Fast(FastBellman<'a, P>),
    Reference {
        problem: &'a P,
        grid: &'a Grid,
        chain: &'a TransitionMatrix,
    },
}

impl ValueIteration {
    /// Value iteration with the given settings.
    pub fn new(cfg: CheckedConfig) -> Self {
        Self { cfg }
    }

    /// The settings.
    pub fn config(&self) -> &CheckedConfig {
        &self.cfg
    }

    /// Runs from `V_0 = 0`.
    pub fn run<P: Problem, O: Observer>(
        &self,
        problem: &P,
        grid: &Grid,
        chain: &TransitionMatrix,
        observer: &mut O,
    ) -> Result<Solution> {
        self.run_from(problem, grid, chain, Start::Zero, observer)
    }

    /// Runs from the given start (zero, a warm-start value, or a checkpoint).
    pub fn run_from<P: Problem, O: Observer>(
        &self,
        problem: &P,
        grid: &Grid,
        chain: &TransitionMatrix,
        start: Start<'_>,
        observer: &mut O,
    ) -> Result<Solution> {
        self.run_inner(problem, grid, chain, start, observer, false)
            .map(|r| r.solution)
    }

    /// Like [`ValueIteration::run_from`], and also certifies bounds on the value (one or two
    /// more sweeps; see [`bounds`]).
    pub fn solve<P: Problem, O: Observer>(
        &self,
        problem: &P,
        grid: &Grid,
        chain: &TransitionMatrix,
        start: Start<'_>,
        observer: &mut O,
    ) -> Result<Report> {
        self.run_inner(problem, grid, chain, start, observer, true)
    }

    fn run_inner<P: Problem, O: Observer>(
        &self,
        problem: &P,
        grid: &Grid,
        chain: &TransitionMatrix,
        start: Start<'_>,
        observer: &mut O,
        want_bounds: bool,
    ) -> Result<Report> {
        let t0 = Instant::now();
        let pool = match self.cfg.config().threads {
            None => None,
            Some(t) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| Error::InvalidParameter {
                        name: "threads".into(),
                        value: t.to_string(),
                        reason: format!("cannot build a thread pool: {e}"),
                    })?,
            ),
        };
        validate(problem, grid, chain)?;
        let cfg = self.cfg.config();
        let size = grid.n_nodes() * problem.n_disturbances();
        let mut residuals = Vec::new();
        let mut iteration_seconds = Vec::new();
        let v = match start {
            Start::Zero => vec![0.0; size],
            Start::Value(v0) => {
                if v0.len() != size {
                    return Err(Error::Mismatch(format!(
                        "warm-start value has {} entries, expected {size}",
                        v0.len()
                    )));
                }
                v0.to_vec()
            }
            Start::Checkpoint(path) => {
                let (v0, res, secs) = load_checkpoint(path, cfg, grid, problem.n_disturbances())?;
                residuals = res;
                iteration_seconds = secs;
                v0
            }
        };
        let from_zero = matches!(start, Start::Zero);
        if matches!(cfg.method, Method::GaussSeidel | Method::PolicyIteration) {
            if matches!(start, Start::Checkpoint(_)) {
                return Err(Error::InvalidParameter {
                    name: "method".into(),
                    value: format!("{:?}", cfg.method),
                    reason: "does not resume from checkpoints (use Start::Value)".into(),
                });
            }
            return self.run_layered(
                problem,
                grid,
                chain,
                &pool,
                (!from_zero).then_some(v.as_slice()),
                observer,
                want_bounds,
                t0,
            );
        }
        let op = match cfg.method {
            Method::Fast | Method::GaussSeidel | Method::PolicyIteration => {
                Op::Fast(in_pool(&pool, || {
                    FastBellman::new(problem, grid, chain, cfg.interpolation, cfg.delta)
                })?)
            }
            Method::Reference => Op::Reference {
                problem,
                grid,
                chain,
            },
        };
        let n_w = problem.n_disturbances();
        let mut run = Iteration {
            cfg,
            grid,
            n_w,
            residuals: &mut residuals,
            seconds: &mut iteration_seconds,
        };
        let (v, termination, iteration, stop_tolerance) = match (&op, cfg.precision) {
            (Op::Fast(f), Precision::F32) => {
                run.iterate::<f32, _>(v, observer, |a, b| in_pool(&pool, || f.apply_stats(a, b)))?
            }
            // The f64 stopping rule does not use max |V|: the sweep need not compute it.
            (Op::Fast(f), Precision::F64) => run.iterate::<f64, _>(v, observer, |a, b| {
                in_pool(&pool, || f.apply(a, b)).map(|r| (r, 0.0))
            })?,
            (
                Op::Reference {
                    problem,
                    grid,
                    chain,
                },
                _,
            ) => run.iterate::<f64, _>(v, observer, |a, b| {
                reference::bellman(*problem, grid, chain, cfg.interpolation, cfg.delta, a, b)
                    .map(|r| (r, 0.0))
            })?,
        };
        let mut v_new = vec![0.0; size];
        let solve_seconds = t0.elapsed().as_secs_f64();
        // Policy table: greedy on the final value.
        let mut policy = vec![NO_CONTROL; size];
        let fast = match op {
            Op::Fast(f) => f,
            Op::Reference { .. } => in_pool(&pool, || {
                FastBellman::new(problem, grid, chain, cfg.interpolation, cfg.delta)
            })?,
        };
        in_pool(&pool, || {
            fast.apply_with_policy(&v, &mut v_new, &mut policy, cfg.policy_epsilon)
        })?;
        let bounds = if want_bounds && cfg.interpolation == crate::grid::Interpolation::Linear {
            let r_min = in_pool(&pool, || min_reward(problem, grid));
            Some(in_pool(&pool, || {
                bounds::certify(&fast, &v, &v_new, r_min)
            })?)
        } else {
            None
        };
        let sweeps = residuals.len() as f64;
        let solution = Solution {
            grid: grid.clone(),
            chain: chain.clone(),
            config: cfg.clone(),
            value: v,
            policy,
            iterations: iteration,
            residuals,
            iteration_seconds,
            seconds: t0.elapsed().as_secs_f64(),
            termination,
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        Ok(Report {
            solution,
            bounds,
            sweeps,
            solve_seconds,
            stop_tolerance,
        })
    }

    /// Gauss-Seidel or modified policy iteration on the layered plan; the policy table and
    /// the bounds use the plan's own (parallel) Bellman operator.
    #[allow(clippy::too_many_arguments)]
    fn run_layered<P: Problem, O: Observer>(
        &self,
        problem: &P,
        grid: &Grid,
        chain: &TransitionMatrix,
        pool: &Option<rayon::ThreadPool>,
        v0: Option<&[f64]>,
        observer: &mut O,
        want_bounds: bool,
        t0: Instant,
    ) -> Result<Report> {
        let cfg = self.cfg.config();
        let plan = in_pool(pool, || {
            GaussSeidelPlan::new(problem, grid, chain, cfg.interpolation)
        })?;
        if cfg.delta == 1.0
            && let Some(inf) = infinite_from_plan(&plan, grid)
        {
            return Err(infinite_error(&inf));
        }
        let mut last = Instant::now();
        let mut pass_seconds = Vec::new();
        let on_pass = |it, res| {
            let now = Instant::now();
            let seconds = (now - last).as_secs_f64();
            pass_seconds.push(seconds);
            observer.observe(&IterationRecord {
                iteration: it,
                residual: res,
                seconds,
            });
            last = now;
        };
        let mut v = plan.start_node_major(v0)?;
        let (delta, eps, cap) = (cfg.delta, cfg.epsilon, cfg.max_iterations);
        let settings = layered::LayerSettings {
            threads: pool
                .as_ref()
                .map_or_else(rayon::current_num_threads, |p| p.current_num_threads()),
            ..layered::LayerSettings::new(delta, eps, cap, v0.is_none())
        };
        let out = if cfg.method == Method::PolicyIteration {
            layered::policy_iteration::solve(&plan, settings, &mut v, on_pass)?.passes
        } else {
            plan.solve_layers(settings, &mut v, None, on_pass)?
        };
        let solve_seconds = t0.elapsed().as_secs_f64();
        let size = v.len();
        let mut policy = vec![NO_CONTROL; size];
        let mut tv = vec![0.0; size];
        in_pool(pool, || {
            plan.jacobi(delta, &v, &mut tv, Some((&mut policy, cfg.policy_epsilon)))
        });
        let bounds = if want_bounds && cfg.interpolation == crate::grid::Interpolation::Linear {
            let op = layered::PlanOperator { plan: &plan, delta };
            let b = in_pool(pool, || bounds::certify(&op, &v, &tv, plan.r_min()))?;
            (v0.is_none() || b.lower_violation == 0.0).then_some(b)
        } else {
            None
        };
        let n_pass = out.residuals.len();
        let solution = Solution {
            grid: grid.clone(),
            chain: chain.clone(),
            config: cfg.clone(),
            value: plan.to_w_major(&v),
            policy: plan.to_w_major(&policy),
            iterations: n_pass,
            iteration_seconds: pass_seconds,
            residuals: out.residuals,
            seconds: t0.elapsed().as_secs_f64(),
            termination: if out.converged {
                Termination::Converged
            } else {
                Termination::MaxIterations
            },
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        Ok(Report {
            solution,
            bounds,
            sweeps: out.sweeps,
            solve_seconds,
            stop_tolerance: cfg.epsilon,
        })
    }
}

/// Runs `f` in a pool of `threads` threads (`None`: rayon's global pool), as the solver does
/// for [`Config::threads`]; for benchmarks of the operators outside a solve.
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> Result<R> {
    match threads {
        None => Ok(f()),
        Some(t) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| Error::InvalidParameter {
                name: "threads".into(),
                value: t.to_string(),
                reason: format!("cannot build a thread pool: {e}"),
            })?
            .install(f)),
    }
}

/// The number of threads of the current pool (rayon's global pool outside one).
pub fn current_threads() -> usize {
    rayon::current_num_threads()
}

fn in_pool<R: Send>(pool: &Option<rayon::ThreadPool>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// Writes a checkpoint: the value, the residual history and the grid's axes (so that a
/// resume on another grid of the same shape is refused).
fn save_checkpoint(
    path: &Path,
    cfg: &Config,
    grid: &Grid,
    n_w: usize,
    v: &[f64],
    residuals: &[f64],
    seconds: &[f64],
) -> Result<()> {
    let n_nodes = grid.n_nodes();
    let axis_names: Vec<String> = (0..grid.dim()).map(|a| format!("axis_{a}")).collect();
    let mut arrays: Vec<(&str, &[f64])> = vec![
        ("value", v),
        ("residuals", residuals),
        ("iteration_seconds", seconds),
    ];
    for (name, axis) in axis_names.iter().zip(grid.axes()) {
        arrays.push((name.as_str(), axis.points()));
    }
    let meta = serde_json::json!({
        "kind": "checkpoint",
        "crate_version": env!("CARGO_PKG_VERSION"),
        "n_nodes": n_nodes,
        "n_disturbances": n_w,
        "iterations": residuals.len(),
        "delta": cfg.delta,
        "interpolation": cfg.interpolation,
        "dim": grid.dim(),
    });
    write_container(path, &CHECKPOINT_MAGIC, meta, &arrays)
}

fn load_checkpoint(
    path: &Path,
    cfg: &Config,
    grid: &Grid,
    n_w: usize,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n_nodes = grid.n_nodes();
    let mut c = read_container(path, &CHECKPOINT_MAGIC)?;
    let got = (
        c.meta.get("n_nodes").and_then(|v| v.as_u64()),
        c.meta.get("n_disturbances").and_then(|v| v.as_u64()),
    );
    if got != (Some(n_nodes as u64), Some(n_w as u64)) {
        return Err(Error::Format {
            path: path.to_path_buf(),
            reason: format!(
                "checkpoint is for {:?} nodes x {:?} disturbances, the problem has {n_nodes} x {n_w}",
                got.0, got.1
            ),
        });
    }
    // The residual history only continues the same iteration: same delta and interpolation
    // (to warm-start under other settings, load the value and use `Start::Value`).
    let delta = c.meta.get("delta").and_then(|v| v.as_f64());
    let interp: Option<crate::grid::Interpolation> = c
        .meta
        .get("interpolation")
        .and_then(|v| serde_json::from_value(v.clone()).ok());
    if delta != Some(cfg.delta) || interp != Some(cfg.interpolation) {
        return Err(Error::Format {
            path: path.to_path_buf(),
            reason: format!(
                "checkpoint was written with delta = {delta:?}, interpolation = {interp:?}; \
                 this run has delta = {}, interpolation = {:?}",
                cfg.delta, cfg.interpolation
            ),
        });
    }
    // The same grid, node for node (bitwise): a checkpoint of another grid of the same shape
    // would otherwise be returned as this grid's solution.
    for (a, axis) in grid.axes().iter().enumerate() {
        let name = format!("axis_{a}");
        let Ok(points) = c.take(path, &name) else {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "checkpoint holds no {name} (written by an older build, without its grid): \
                     start afresh"
                ),
            });
        };
        let same = points.len() == axis.len()
            && points
                .iter()
                .zip(axis.points())
                .all(|(x, y)| x.to_bits() == y.to_bits());
        if !same {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "checkpoint was written on another grid: its axis {a} has {} points from {} to \
                     {}, this run's {} from {} to {} (or the same ends, other nodes)",
                    points.len(),
                    points.first().copied().unwrap_or(f64::NAN),
                    points.last().copied().unwrap_or(f64::NAN),
                    axis.len(),
                    axis.min(),
                    axis.max()
                ),
            });
        }
    }
    let v = c.take(path, "value")?;
    let r = c.take(path, "residuals")?;
    let s = c.take(path, "iteration_seconds")?;
    if v.len() != n_nodes * n_w || r.len() != s.len() {
        return Err(Error::Format {
            path: path.to_path_buf(),
            reason: "checkpoint arrays have inconsistent lengths".into(),
        });
    }
    Ok((v, r, s))
}
