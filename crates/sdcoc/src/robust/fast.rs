//! The robust Bellman operator on the fast operator's plan, and the robust solve.
//!
//! The factored expectation of [`crate::solver::FastBellman`] sums `EV_g = sum_j p_ij V_j`
//! once per sweep and interpolates the sum; the worst case over a row's set depends on the
//! order of the successors' values at each successor state, so it cannot be factored that
//! way. This operator keeps everything else of the fast plan (the successor stencils and the
//! masks of admissible groups, computed once, built over each row's *candidates* instead of
//! its observed support) and, per `(x_k, w_i, u)`, interpolates each candidate's value at the
//! successor (about 5 to 10 per row on the sUAV chains), then takes the greedy worst case of
//! [`super::worst_expectation`] over them (a sort of a handful of numbers).
//!
//! **The robust solve** ([`solve`]) iterates this operator with the rows in parallel (Jacobi
//! between rows, so results do not depend on the number of threads) and each row updated in
//! place in node order (Gauss-Seidel within a row), the row's weight on the state itself
//! removed by one Newton step per backup, `Q = (r + delta (E - s V)) / (1 - delta s)` with
//! `s` the worst row's mass on the state itself (linear interpolation): the fixed point is
//! the robust one, reached in far fewer sweeps at `delta = 1` than by plain Jacobi sweeps.
//! The policy table and the certified bounds ([`crate::solver::bounds`], which hold for the
//! robust operator as for the nominal one: it is monotone, and `T(c L) >= c T L + (1 - c)
//! r_min` for `c <= 1`) use the plain (Jacobi) operator.

use super::{UncertainChain, worst_in};
use crate::grid::{Grid, Interpolation, eval_linear, eval_positions};
use crate::policy::choice::{NO_CONTROL, choose};
use crate::problem::Problem;
use crate::solution::Solution;
use crate::solver::bounds::{self, Bounds};
use crate::solver::fast::{FastBellman, Stencils, nan_max};
use crate::solver::{CheckedConfig, IterationRecord, Observer, Termination};
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;
use std::time::Instant;

/// One row's set on the plan: the candidates with their nominal masses, in the order of the
/// plan's groups, and per mask the candidates it admits.
struct RobustRow {
    /// `(j, p_ij)` of every candidate (`p_ij = 0` for a candidate outside the support).
    cand: Vec<(usize, f64)>,
    /// The index in `cand` of `j = i` (`u32::MAX` if the row cannot stay).
    own: u32,
    radius: f64,
    /// `(lo, hi)` per entry of `cand` where the row's set is a box (empty: the ball).
    bounds: Vec<(f64, f64)>,
    /// Per mask id: the indices into `cand` it admits, increasing.
    admitted: Vec<Vec<u32>>,
}

/// The robust Bellman operator `max_u {r + delta min_{q in P_i} sum_j q_j F(x', w_j)}` on the
/// fast operator's plan (see the module documentation).
pub struct RobustBellman<'a, P: Problem> {
    fast: FastBellman<'a, P>,
    rows: Vec<RobustRow>,
    delta: f64,
}

impl<'a, P: Problem> RobustBellman<'a, P> {
    /// Builds the plan over each row's candidates (one `step` per triple, as the fast
    /// operator's plan).
    pub fn new(
        problem: &'a P,
        grid: &'a Grid,
        chain: &UncertainChain,
        kind: Interpolation,
        delta: f64,
    ) -> Result<Self> {
        let support = support_chain(chain)?;
        let fast =
            FastBellman::with_stencils(problem, grid, &support, kind, delta, Stencils::Stored)?;
        let rows = fast
            .plans
            .iter()
            .enumerate()
            .map(|(i, plan)| {
                let nominal = chain.nominal().row(i);
                let mut cand = Vec::new();
                let mut start = Vec::with_capacity(plan.groups.len());
                for g in &plan.groups {
                    start.push(cand.len() as u32);
                    for &(j, _) in g {
                        let p: f64 = nominal.iter().filter(|e| e.0 == j).map(|e| e.1).sum();
                        cand.push((j, p));
                    }
                }
                let admitted = plan
                    .masks
                    .iter()
                    .map(|mask| {
                        let mut a: Vec<u32> = mask
                            .iter()
                            .flat_map(|&g| {
                                let s = start[g as usize];
                                s..s + plan.groups[g as usize].len() as u32
                            })
                            .collect();
                        a.sort_unstable();
                        a
                    })
                    .collect();
                let own = cand
                    .iter()
                    .position(|e| e.0 == i)
                    .map_or(u32::MAX, |c| c as u32);
                RobustRow {
                    bounds: chain.intervals_in(i, cand.iter().map(|e| e.0)),
                    cand,
                    own,
                    radius: chain.radius(i),
                    admitted,
                }
            })
            .collect();
        Ok(Self { fast, rows, delta })
    }

    /// One plain (Jacobi) robust sweep, `v_new = T_rob(v_old)`, both `[w][node]`; returns
    /// `max |v_new - v_old|` (NaN if a value is not finite).
    pub fn apply(&self, v_old: &[f64], v_new: &mut [f64]) -> Result<f64> {
        self.fast.check_len(v_old.len(), v_new.len(), None)?;
        Ok(self.sweep(v_old, v_new, None, false))
    }

    /// A plain sweep that also writes the greedy (robust) policy table, `[w][node]`, with the
    /// tie-break of [`crate::policy`] at tolerance `policy_epsilon`.
    pub fn apply_with_policy(
        &self,
        v_old: &[f64],
        v_new: &mut [f64],
        policy: &mut [u32],
        policy_epsilon: f64,
    ) -> Result<f64> {
        self.fast
            .check_len(v_old.len(), v_new.len(), Some(policy.len()))?;
        Ok(self.sweep(v_old, v_new, Some((policy, policy_epsilon)), false))
    }

    /// One sweep of the solve: each row updated in place in node order, its self-weight
    /// removed (see the module documentation), reading the other rows from `v_old`; the new
    /// values in `v_new`. Returns `max |v_new - v_old|`.
    pub fn apply_in_place(&self, v_old: &[f64], v_new: &mut [f64]) -> Result<f64> {
        self.fast.check_len(v_old.len(), v_new.len(), None)?;
        Ok(self.sweep(v_old, v_new, None, true))
    }

    fn sweep(
        &self,
        v_old: &[f64],
        v_new: &mut [f64],
        policy: Option<(&mut [u32], f64)>,
        in_place: bool,
    ) -> f64 {
        let n = self.fast.grid.n_nodes();
        match policy {
            None => v_new
                .par_chunks_mut(n)
                .enumerate()
                .map_init(Vec::new, |buf, (i, out)| {
                    self.row(i, v_old, out, None, in_place, buf)
                })
                .reduce(|| 0.0, nan_max),
            Some((pol, eps)) => v_new
                .par_chunks_mut(n)
                .zip(pol.par_chunks_mut(n))
                .enumerate()
                .map_init(Vec::new, |buf, (i, (out, p))| {
                    self.row(i, v_old, out, Some((p, eps)), in_place, buf)
                })
                .reduce(|| 0.0, nan_max),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn row(
        &self,
        i: usize,
        v_old: &[f64],
        out: &mut [f64],
        mut policy: Option<(&mut [u32], f64)>,
        in_place: bool,
        buf: &mut Vec<(f64, f64, u32)>,
    ) -> f64 {
        let grid = self.fast.grid;
        let problem = self.fast.problem;
        let plan = &self.fast.plans[i];
        let rr = &self.rows[i];
        let (n, d, m) = (grid.n_nodes(), grid.dim(), problem.n_controls());
        let neutral = problem.neutral_control();
        let linear = self.fast.kind == Interpolation::Linear;
        let strides = grid.strides();
        let interp = |cells: &[u32], ts: &[f64], vals: &[f64]| {
            if linear {
                eval_linear(strides, cells, ts, vals)
            } else {
                eval_positions(grid, self.fast.kind, cells, ts, vals)
            }
        };
        if in_place {
            out.copy_from_slice(&v_old[i * n..(i + 1) * n]);
        }
        let axes = grid.axes();
        let shape = grid.shape();
        let mut idx = vec![0usize; d];
        let mut x: Vec<f64> = axes.iter().map(|a| a.points()[0]).collect();
        let mut q = vec![0.0; m];
        let mut residual: f64 = 0.0;
        let mut pos = 0usize;
        let delta = self.delta;
        for k in 0..n {
            if k > 0 {
                let mut a = d - 1;
                loop {
                    idx[a] += 1;
                    if idx[a] < shape[a] {
                        x[a] = axes[a].points()[idx[a]];
                        break;
                    }
                    idx[a] = 0;
                    x[a] = axes[a].points()[0];
                    if a == 0 {
                        break;
                    }
                    a -= 1;
                }
            }
            let old = v_old[i * n + k];
            if !plan.node_ok[k] {
                out[k] = 0.0;
                if let Some((p, _)) = policy.as_mut() {
                    p[k] = NO_CONTROL;
                }
                residual = residual.max(old.abs());
                continue;
            }
            for (u, qu) in q.iter_mut().enumerate() {
                let r = problem.reward(&x, u, i);
                let mid = plan.mask_id[k * m + u] as usize;
                if mid == 0 {
                    *qu = r;
                    continue;
                }
                let cells = &plan.cells[pos * d..(pos + 1) * d];
                let ts = &plan.ts[pos * d..(pos + 1) * d];
                pos += 1;
                let adm = &rr.admitted[mid];
                let mut a = 0;
                let mut own_counts = false;
                buf.clear();
                for (c, &(j, p)) in rr.cand.iter().enumerate() {
                    let v = if adm.get(a) == Some(&(c as u32)) {
                        a += 1;
                        if in_place && j == i {
                            own_counts = true;
                            interp(cells, ts, out)
                        } else {
                            interp(cells, ts, &v_old[j * n..(j + 1) * n])
                        }
                    } else {
                        0.0
                    };
                    buf.push((v, p, c as u32));
                }
                let (e, q_own) = worst_in(buf, rr.radius, &rr.bounds, rr.own);
                let mut val = r + delta * e;
                if own_counts && linear && q_own > 0.0 {
                    let s = q_own * self_weight(&idx, cells, ts);
                    if s > 0.0 && delta * s < 1.0 {
                        val = (r + delta * (e - s * out[k])) / (1.0 - delta * s);
                    }
                }
                *qu = val;
            }
            let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if let Some((p, eps)) = policy.as_mut() {
                p[k] = choose(&q, neutral, *eps) as u32;
            }
            out[k] = best;
            residual = residual.max((best - old).abs());
        }
        if out.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        residual
    }
}

/// A chain whose row `i` spreads its mass uniformly over row `i`'s candidates (the support a
/// plan is built over).
pub(super) fn support_chain(chain: &UncertainChain) -> Result<TransitionMatrix> {
    let nw = chain.nominal().n_states();
    TransitionMatrix::from_rows(
        (0..nw)
            .map(|i| {
                let c = chain.candidates(i);
                c.iter().map(|&j| (j, 1.0 / c.len() as f64)).collect()
            })
            .collect(),
    )
}

/// The weight of the node with multi-index `idx` in the linear stencil of cells `cells` and
/// local coordinates `ts` (0 if it is not a corner).
fn self_weight(idx: &[usize], cells: &[u32], ts: &[f64]) -> f64 {
    let mut w = 1.0;
    for ((&i, &c), &t) in idx.iter().zip(cells).zip(ts) {
        w *= match i.wrapping_sub(c as usize) {
            0 => 1.0 - t,
            1 => t,
            _ => return 0.0,
        };
    }
    w
}

impl<P: Problem> bounds::Operator for RobustBellman<'_, P> {
    fn delta(&self) -> f64 {
        self.delta
    }
    fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<f64> {
        RobustBellman::apply(self, v, out)
    }
}

/// A robust solution with what the solver certifies about it.
#[derive(Debug, Clone)]
pub struct RobustReport {
    /// The robust value and its greedy policy (`[w][node]`); `chain` is the estimate.
    pub solution: Solution,
    /// Certified bounds `lower <= V_rob <= upper` on the robust value of the grid problem
    /// ([`crate::solver::bounds`]); `None` with cubic interpolation. When every true row lies
    /// in its set, `lower` is also a lower bound on the value of the robust policy in the
    /// true chain.
    pub bounds: Option<Bounds>,
    /// Sweeps done (for [`super::solve_policy_iteration`]: passes over a layer, improvement
    /// and evaluation).
    pub sweeps: usize,
    /// The work in full-grid sweep equivalents of the max backup (a pass over a layer counts
    /// its share of the grid, an evaluation pass one control's share of that).
    pub sweep_equivalents: f64,
    /// Seconds of the solve proper (plan and sweeps), without the policy table and bounds.
    pub solve_seconds: f64,
}

/// Solves the robust problem: sweeps of [`RobustBellman::apply_in_place`] from `start`
/// (`[w][node]`; zero if `None`; the nominal value is a good start: the robust value lies
/// below it) until the change is at most `cfg.epsilon` or `cfg.max_iterations` sweeps, then the
/// policy table and the bounds. Uses `cfg`'s `delta`, `epsilon`, `max_iterations`,
/// interpolation, `policy_epsilon` and `threads` (not its method, precision or checkpoints).
/// Fails if a value becomes infinite or NaN.
pub fn solve<P: Problem, O: Observer>(
    problem: &P,
    grid: &Grid,
    chain: &UncertainChain,
    cfg: &CheckedConfig,
    start: Option<&[f64]>,
    observer: &mut O,
) -> Result<RobustReport> {
    use crate::solver::{build_pool, in_pool};
    let t0 = Instant::now();
    let c = cfg.config();
    let pool = build_pool(c.threads)?;
    let op = in_pool(&pool, || {
        RobustBellman::new(problem, grid, chain, c.interpolation, c.delta)
    })?;
    let size = grid.n_nodes() * problem.n_disturbances();
    let mut v = match start {
        Some(s) if s.len() != size => {
            return Err(Error::Mismatch(format!(
                "start value has {} entries, expected {size}",
                s.len()
            )));
        }
        Some(s) => s.to_vec(),
        None => vec![0.0; size],
    };
    let mut w = vec![0.0; size];
    let mut residuals = Vec::new();
    let mut seconds = Vec::new();
    let mut termination = Termination::MaxIterations;
    while residuals.len() < c.max_iterations {
        let ti = Instant::now();
        let r = in_pool(&pool, || op.apply_in_place(&v, &mut w))?;
        std::mem::swap(&mut v, &mut w);
        let s = ti.elapsed().as_secs_f64();
        residuals.push(r);
        seconds.push(s);
        observer.observe(&IterationRecord {
            iteration: residuals.len(),
            residual: r,
            seconds: s,
        });
        if !r.is_finite() {
            return Err(Error::Numerical {
                iteration: residuals.len(),
                reason: "a robust value is not finite".into(),
            });
        }
        if r <= c.epsilon {
            termination = Termination::Converged;
            break;
        }
    }
    let sweeps = residuals.len();
    finish(
        &pool,
        &op,
        (problem, grid, chain, c),
        v,
        History {
            residuals,
            seconds,
            termination,
            sweeps,
            sweep_equivalents: sweeps as f64,
        },
        t0,
    )
}

/// What a robust solve did, for [`finish`].
pub(super) struct History {
    pub(super) residuals: Vec<f64>,
    pub(super) seconds: Vec<f64>,
    pub(super) termination: Termination,
    pub(super) sweeps: usize,
    pub(super) sweep_equivalents: f64,
}

/// The report of a robust solve that reached `v` (`[w][node]`): the greedy policy table and
/// the certified bounds from one plain sweep of `op`.
pub(super) fn finish<P: Problem>(
    pool: &Option<rayon::ThreadPool>,
    op: &RobustBellman<'_, P>,
    (problem, grid, chain, c): (&P, &Grid, &UncertainChain, &crate::solver::Config),
    v: Vec<f64>,
    h: History,
    t0: Instant,
) -> Result<RobustReport> {
    use crate::solver::{in_pool, min_reward};
    let solve_seconds = t0.elapsed().as_secs_f64();
    let size = v.len();
    let mut w = vec![0.0; size];
    let mut policy = vec![NO_CONTROL; size];
    in_pool(pool, || {
        op.apply_with_policy(&v, &mut w, &mut policy, c.policy_epsilon)
    })?;
    let bounds = if c.interpolation == Interpolation::Linear {
        let r_min = in_pool(pool, || min_reward(problem, grid));
        Some(in_pool(pool, || bounds::certify(op, &v, &w, r_min))?)
    } else {
        None
    };
    let solution = Solution {
        grid: grid.clone(),
        chain: chain.nominal().clone(),
        config: c.clone(),
        value: v,
        policy,
        iterations: h.sweeps,
        residuals: h.residuals,
        iteration_seconds: h.seconds,
        seconds: t0.elapsed().as_secs_f64(),
        termination: h.termination,
        crate_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    Ok(RobustReport {
        solution,
        bounds,
        sweeps: h.sweeps,
        sweep_equivalents: h.sweep_equivalents,
        solve_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::super::tests::sets;
    use super::*;
    use crate::solver::Config;
    use crate::test_problems::{Synthetic, TwoStateStorm};

    #[test]
    fn plain_sweep_is_the_reference_robust_sweep() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 11).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let size = grid.n_nodes() * chain.n_states();
        let v: Vec<f64> = (0..size)
            .map(|s| ((s * 7919) % 1009) as f64 * 0.37)
            .collect();
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            for (radius, all) in [(0.0, false), (0.3, false), (0.3, true), (1.5, true)] {
                let set = sets(&chain, radius, all);
                let op = RobustBellman::new(&p, &grid, &set, kind, 0.97).unwrap();
                let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
                let mut pol = vec![0u32; size];
                let ra = op.apply_with_policy(&v, &mut a, &mut pol, 1e-9).unwrap();
                let rb = super::super::bellman(&p, &grid, &set, kind, 0.97, &v, &mut b).unwrap();
                assert!((ra - rb).abs() <= 1e-9 * rb.abs().max(1.0));
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{x} vs {y}");
                }
                assert!(op.apply(&v, &mut a).unwrap() == ra);
            }
        }
    }

    #[test]
    fn radius_zero_is_the_fast_operator() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 5).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let size = grid.n_nodes() * chain.n_states();
        let v: Vec<f64> = (0..size).map(|s| (s % 23) as f64).collect();
        let op = RobustBellman::new(
            &p,
            &grid,
            &sets(&chain, 0.0, true),
            Interpolation::Linear,
            0.9,
        )
        .unwrap();
        let fast = FastBellman::new(&p, &grid, &chain, Interpolation::Linear, 0.9).unwrap();
        let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
        op.apply(&v, &mut a).unwrap();
        fast.apply(&v, &mut b).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0));
        }
    }

    /// Both solves ([`solve`] and [`super::super::solve_policy_iteration`]) reach the
    /// closed-form robust value of the two-state storm at `delta = 1`, from zero and from the
    /// nominal value, and their certified bounds hold it.
    #[test]
    fn solve_reaches_the_worst_storm() {
        let (a, b, h, r) = (0.2, 0.5, 12, 0.2);
        let storm = TwoStateStorm::new(a, b, h).unwrap();
        let grid = storm.grid();
        let set = sets(&storm.chain(), r, true);
        let cfg = Config {
            delta: 1.0,
            epsilon: 1e-11,
            max_iterations: 100_000,
            ..Config::default()
        }
        .check()
        .unwrap();
        let worst = TwoStateStorm::new(a + r / 2.0, b - r / 2.0, h).unwrap();
        let n = grid.n_nodes();
        let nominal: Vec<f64> = (0..2)
            .flat_map(|w| (0..n).map(move |x| (w, x)))
            .map(|(w, x)| storm.exit_time(x, w))
            .collect();
        let layered = super::super::solve_policy_iteration;
        for (start, solver) in [None, Some(&nominal[..])]
            .into_iter()
            .flat_map(|s| [(s, solve as Solver), (s, layered as Solver)])
        {
            let rep = solver(
                &storm,
                &grid,
                &set,
                &cfg,
                start,
                &mut crate::solver::NoObserver,
            )
            .unwrap();
            assert_eq!(rep.solution.termination, Termination::Converged);
            let bounds = rep.bounds.unwrap();
            assert!(bounds.verified);
            for x in 0..=h {
                for w in 0..2 {
                    let want = worst.exit_time(x, w);
                    let got = rep.solution.value[w * n + x];
                    assert!((got - want).abs() < 1e-6 * want.max(1.0), "{got} vs {want}");
                    assert!(bounds.lower(got) <= want + 1e-9);
                    assert!(bounds.upper(got) >= want - 1e-9);
                }
            }
        }
    }

    type Solver = fn(
        &TwoStateStorm,
        &Grid,
        &UncertainChain,
        &CheckedConfig,
        Option<&[f64]>,
        &mut crate::solver::NoObserver,
    ) -> Result<RobustReport>;

    /// In-place sweeps and plain ones reach the same fixed point on a synthetic problem.
    #[test]
    fn in_place_sweeps_reach_the_plain_fixed_point() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 9).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let set = sets(&chain, 0.4, true);
        let cfg = Config {
            delta: 0.9,
            epsilon: 1e-12,
            ..Config::default()
        }
        .check()
        .unwrap();
        let rep = solve(&p, &grid, &set, &cfg, None, &mut crate::solver::NoObserver).unwrap();
        let (v, _) = super::super::value_iteration(
            &p,
            &grid,
            &set,
            Interpolation::Linear,
            0.9,
            1e-12,
            100_000,
        )
        .unwrap();
        for (x, y) in rep.solution.value.iter().zip(&v) {
            assert!((x - y).abs() <= 1e-8 * y.abs().max(1.0), "{x} vs {y}");
        }
        assert!(rep.bounds.unwrap().verified);
    }
}
