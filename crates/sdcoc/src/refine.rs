//! Automatic (a-posteriori) grid refinement: solve, estimate the interpolation error per cell,
//! split the cells where it is large, warm-start the solve on the finer grid, repeat.
//!
//! **Why.** On exit-time problems the value can be steep over a thin layer next to a bound of
//! the admissible set `G` (the value climbs from one step at the bound to a plateau a short
//! distance inside). Linear interpolation between coarse nodes smears such a layer over a whole
//! cell, so both the predicted value and the greedy policy are wrong there; a grid graded
//! toward the bound fixes it. This module finds such a grid for any [`Problem`], knowing
//! nothing about what the axes measure.
//!
//! **How.** [`refine`] solves on the initial grid from `V_0 = 0`, then in each round computes
//! an error [`Indicator`] per axis and cell ([`indicators`]), marks the cells whose indicator
//! is at least `max(tolerance, fraction * largest)` (the "maximum" marking strategy with
//! parameter `theta = fraction`), inserts the midpoint of each marked cell into its axis (the
//! grid stays a tensor product: one point on axis `a` adds `prod_{b != a} n_b` nodes) and
//! solves again, warm-started from the previous value interpolated onto the new nodes
//! ([`transfer_value`]). It stops when no cell is marked, or at the node budget or the round
//! cap, and says which ([`RefineStop`]).
//!
//! Two indicators are offered:
//!
//! * [`Indicator::Surplus`] (default, `O(nodes)`): along each axis, the change of the linear
//!   interpolant at a cell's midpoint if the cell were split, estimated from the quadratic
//!   through three consecutive admissible nodes: `|f[p_i, p_{i+1}, p_{i+2}]| h_c^2 / 4`.
//! * [`Indicator::Residual`] (Grüne's a-posteriori estimator): the Bellman residual
//!   `|T F(m, w) - F(m, w)|` of the interpolated value `F` at the cell's midpoint `m`. At a
//!   grid solution it vanishes at the nodes (up to the solver's `epsilon`), so between them it
//!   measures how far `F` is from being a fixed point of the exact operator; for `delta < 1`,
//!   `sup |F - V*| <= sup |T F - F| / (1 - delta)` (suprema over all states; the midpoints
//!   sample the right-hand side).
//!
//! Indicators are computed per axis on the lines of nodes along it (the other coordinates at
//! nodes), in parallel over lines; a cell's indicator is the largest over its lines and all
//! disturbances.
//!
//! Two options change where nodes go: [`Split::Graded`] puts two nodes toward a marked cell's
//! steep end instead of one at its midpoint (a layer at a bound of `G` is reached in half the
//! rounds), and [`RefineConfig::goal`] weights every indicator by the share of closed-loop time
//! (and of the starts) in its cell, for runs from given starts under the current policy, so
//! that the nodes go where the answer asked for is decided rather than to every steep or
//! discontinuous place of the value (a value that jumps across a boundary of `G` keeps a large
//! indicator however often its cell is split).

use crate::grid::{Axis, Grid, Interpolation, Stencil};
use crate::problem::{Problem, Transition};
use crate::solver::{Observer, Report, Start, ValueIteration, validate, with_threads};
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Interpolates a value laid out `[w][node]` on `from` (`n_w * from.n_nodes()` entries) onto
/// the nodes of `to`, with the given interpolation (points of `to` outside `from` take the
/// clamped boundary value, see [`crate::grid`]). Used to warm-start a solve on a refined grid.
///
/// On the same grid it returns the value unchanged; linear interpolation reproduces a
/// function affine in each coordinate exactly.
///
/// ```
/// use sdcoc::grid::{Grid, Interpolation};
/// use sdcoc::refine::transfer_value;
/// let coarse = Grid::from_points(vec![vec![0.0, 1.0]]).unwrap();
/// let fine = Grid::from_points(vec![vec![0.0, 0.25, 1.0]]).unwrap();
/// let v = transfer_value(&coarse, &[2.0, 6.0], &fine, 1, Interpolation::Linear).unwrap();
/// assert_eq!(v, vec![2.0, 3.0, 6.0]);
/// ```
pub fn transfer_value(
    from: &Grid,
    value: &[f64],
    to: &Grid,
    n_w: usize,
    kind: Interpolation,
) -> Result<Vec<f64>> {
    if from.dim() != to.dim() {
        return Err(Error::Mismatch(format!(
            "source grid has dimension {}, target grid has {}",
            from.dim(),
            to.dim()
        )));
    }
    let (n_from, n_to) = (from.n_nodes(), to.n_nodes());
    if n_from.checked_mul(n_w) != Some(value.len()) {
        return Err(Error::Mismatch(format!(
            "value has {} entries, expected {n_w} disturbances x {n_from} nodes ([w][node])",
            value.len()
        )));
    }
    if n_w == 0 {
        return Ok(Vec::new());
    }
    if from == to {
        return Ok(value.to_vec());
    }
    let d = to.dim();
    let mut node_major = vec![0.0; n_to * n_w];
    node_major.par_chunks_mut(n_w).enumerate().for_each_init(
        || (vec![0.0; d], Stencil::new()),
        |(x, stencil), (k, out)| {
            to.node_into(k, x);
            from.stencil_into(x, kind, stencil);
            for (w, o) in out.iter_mut().enumerate() {
                *o = stencil.apply(&value[w * n_from..(w + 1) * n_from]);
            }
        },
    );
    let mut out = vec![0.0; n_to * n_w];
    out.par_chunks_mut(n_to).enumerate().for_each(|(w, row)| {
        for (k, o) in row.iter_mut().enumerate() {
            *o = node_major[k * n_w + w];
        }
    });
    Ok(out)
}

/// Which a-posteriori error indicator drives the refinement (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Indicator {
    /// Hierarchical surplus of linear interpolation, from second divided differences of the
    /// node values (cheap: `O(nodes)` per axis). Default.
    #[default]
    Surplus,
    /// Bellman residual `|T F - F|` at cell midpoints (one backup per midpoint and
    /// disturbance: about as costly as one sweep per axis).
    Residual,
}

/// Scratch buffers of one thread.
struct Scratch {
    x: Vec<f64>,
    next: Vec<f64>,
    stencil: Stencil,
    admissible: Vec<bool>,
}

impl Scratch {
    fn new(d: usize) -> Self {
        Self {
            x: vec![0.0; d],
            next: vec![0.0; d],
            stencil: Stencil::new(),
            admissible: Vec::new(),
        }
    }
}

/// What a backup needs besides the point.
struct Backup<'a, P> {
    problem: &'a P,
    grid: &'a Grid,
    chain: &'a TransitionMatrix,
    value: &'a [f64],
    kind: Interpolation,
    delta: f64,
}

impl<P: Problem> Backup<'_, P> {
    /// `T F(x, w)` exactly as the reference operator computes it at a node.
    fn at(&self, x: &[f64], w: usize, next: &mut [f64], stencil: &mut Stencil) -> f64 {
        if !self.problem.admissible(x, w) {
            return 0.0;
        }
        let n = self.grid.n_nodes();
        let mut best = f64::NEG_INFINITY;
        for u in 0..self.problem.n_controls() {
            let mut sum = 0.0;
            if let Transition::Next = self.problem.step(x, u, w, next) {
                for &(j, p) in self.chain.row(w) {
                    if self.problem.admissible(next, j) {
                        self.grid.stencil_into(next, self.kind, stencil);
                        sum += p * stencil.apply(&self.value[j * n..(j + 1) * n]);
                    }
                }
            }
            best = best.max(self.problem.reward(x, u, w) + self.delta * sum);
        }
        best
    }
}

/// One Bellman backup of the interpolated value at an arbitrary point `x` and disturbance `w`,
/// exactly as [`crate::solver::reference::bellman`] computes it at a node:
/// `max_u [r(x, u, w) + delta * sum_j p_wj F(x', w_j)]` over the admissible successors
/// `(x', w_j)` (a [`Transition::Exit`] earns the reward only), `F` interpolating `value`
/// (laid out `[w][node]` on `grid`) with `kind`. 0 where `(x, w)` is not admissible.
///
/// Returns NaN instead of panicking when the arguments do not fit together (`x.len()`, `w`,
/// `value.len()`, the chain's size or the problem's dimension; no controls).
#[allow(clippy::too_many_arguments)]
pub fn backup_at<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    value: &[f64],
    kind: Interpolation,
    delta: f64,
    x: &[f64],
    w: usize,
) -> f64 {
    let n_w = chain.n_states();
    if validate(problem, grid, chain).is_err()
        || x.len() != grid.dim()
        || w >= n_w
        || grid.n_nodes().checked_mul(n_w) != Some(value.len())
    {
        return f64::NAN;
    }
    let op = Backup {
        problem,
        grid,
        chain,
        value,
        kind,
        delta,
    };
    op.at(x, w, &mut vec![0.0; grid.dim()], &mut Stencil::new())
}

/// The error indicators of `value` (laid out `[w][node]` on `grid`, e.g. a solution's
/// value): for each axis `a`, one number per cell (`n_a - 1` of them), the largest over the
/// lines of nodes along `a` and over the disturbances.
///
/// * [`Indicator::Surplus`]: for each triple of consecutive nodes `p_i, p_{i+1}, p_{i+2}` on a
///   line that are admissible for `w` (a triple with an inadmissible node is skipped, so that
///   the solver's 0 outside `G` does not count), `|f[p_i, p_{i+1}, p_{i+2}]| h_c^2 / 4` for
///   its two cells `c`, `h_c` the cell's width: the distance at the midpoint between the
///   quadratic through the triple and the linear interpolant of the cell. An axis with fewer
///   than 3 points has no triple: its indicators are 0 (not estimated). This measures the
///   error of **linear** interpolation whatever `kind`; it does not see a cell that straddles
///   the boundary of `G` (use [`Indicator::Residual`] for that).
/// * [`Indicator::Residual`]: at the midpoint `m` of each cell (the other coordinates at
///   nodes), for every `w` with `(m, w)` admissible, `|T F(m, w) - F(m, w)|` with `T` one
///   backup ([`backup_at`], using `kind` and `delta`).
///
/// Errors: the problem, grid and chain do not fit together, `value` has the wrong length or a
/// non-finite entry, or (for the residual) `delta` is not in `(0, 1]`.
pub fn indicators<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    value: &[f64],
    kind: Interpolation,
    delta: f64,
    indicator: Indicator,
) -> Result<Vec<Vec<f64>>> {
    validate(problem, grid, chain)?;
    let n_w = problem.n_disturbances();
    if grid.n_nodes().checked_mul(n_w) != Some(value.len()) {
        return Err(Error::Mismatch(format!(
            "value has {} entries, expected {n_w} disturbances x {} nodes ([w][node])",
            value.len(),
            grid.n_nodes()
        )));
    }
    if let Some(k) = value.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "value entry {k} is {}, not finite",
            value[k]
        )));
    }
    if indicator == Indicator::Residual && !(delta > 0.0 && delta <= 1.0) {
        return Err(Error::InvalidParameter {
            name: "delta".into(),
            value: delta.to_string(),
            reason: "must be in (0, 1]".into(),
        });
    }
    let op = Backup {
        problem,
        grid,
        chain,
        value,
        kind,
        delta,
    };
    Ok((0..grid.dim())
        .map(|a| op.axis_indicators(a, indicator))
        .collect())
}

impl<P: Problem> Backup<'_, P> {
    /// The indicators of the cells of axis `a`, in parallel over the lines along it.
    fn axis_indicators(&self, a: usize, indicator: Indicator) -> Vec<f64> {
        let n_a = self.grid.axes()[a].len();
        let cells = n_a - 1;
        if indicator == Indicator::Surplus && n_a < 3 {
            return vec![0.0; cells];
        }
        let stride = self.grid.strides()[a];
        let n_lines = self.grid.n_nodes() / n_a;
        let d = self.grid.dim();
        (0..n_lines)
            .into_par_iter()
            .fold(
                || (vec![0.0; cells], Scratch::new(d)),
                |(mut acc, mut s), l| {
                    // The line's first node: axis a at index 0, the others from `l`.
                    let base = (l / stride) * stride * n_a + l % stride;
                    self.grid.node_into(base, &mut s.x);
                    match indicator {
                        Indicator::Surplus => self.surplus_line(a, base, &mut acc, &mut s),
                        Indicator::Residual => self.residual_line(a, &mut acc, &mut s),
                    }
                    (acc, s)
                },
            )
            .map(|(acc, _)| acc)
            .reduce(
                || vec![0.0; cells],
                |mut x, y| {
                    x.iter_mut().zip(y).for_each(|(p, q)| *p = p.max(q));
                    x
                },
            )
    }

    /// Surplus along the line of axis `a` starting at node `base` (`s.x` holds its point).
    fn surplus_line(&self, a: usize, base: usize, acc: &mut [f64], s: &mut Scratch) {
        let p = self.grid.axes()[a].points();
        let stride = self.grid.strides()[a];
        let n = self.grid.n_nodes();
        for w in 0..self.problem.n_disturbances() {
            let v = &self.value[w * n..(w + 1) * n];
            s.admissible.clear();
            for &pi in p {
                s.x[a] = pi;
                s.admissible.push(self.problem.admissible(&s.x, w));
            }
            for t in 0..p.len() - 2 {
                if !(s.admissible[t] && s.admissible[t + 1] && s.admissible[t + 2]) {
                    continue;
                }
                let f = |i: usize| v[base + i * stride];
                let d1 = (f(t + 1) - f(t)) / (p[t + 1] - p[t]);
                let d2 = (f(t + 2) - f(t + 1)) / (p[t + 2] - p[t + 1]);
                let dd = ((d2 - d1) / (p[t + 2] - p[t])).abs();
                for c in [t, t + 1] {
                    let h = p[c + 1] - p[c];
                    acc[c] = acc[c].max(dd * h * h / 4.0);
                }
            }
        }
    }

    /// Residual at the cell midpoints of the line of axis `a` through the point `s.x`.
    fn residual_line(&self, a: usize, acc: &mut [f64], s: &mut Scratch) {
        let p = self.grid.axes()[a].points();
        let n = self.grid.n_nodes();
        for (c, acc_c) in acc.iter_mut().enumerate() {
            s.x[a] = p[c] + 0.5 * (p[c + 1] - p[c]);
            for w in 0..self.problem.n_disturbances() {
                if !self.problem.admissible(&s.x, w) {
                    continue;
                }
                self.grid.stencil_into(&s.x, self.kind, &mut s.stencil);
                let f = s.stencil.apply(&self.value[w * n..(w + 1) * n]);
                let t = self.at(&s.x, w, &mut s.next, &mut s.stencil);
                *acc_c = acc_c.max((t - f).abs());
            }
        }
    }
}

/// Settings of [`refine`]. Every field has a default; validate with [`RefineConfig::check`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefineConfig {
    /// A cell is refined only while its indicator is at least this (in units of the value,
    /// e.g. steps; for [`Indicator::Residual`], a residual `r` bounds the error by
    /// `r / (1 - delta)`); `> 0`. Default 1.
    pub tolerance: f64,
    /// The most nodes the refined grid may have (a candidate insertion that would exceed it
    /// is skipped); `>= 2`. Default 100 000.
    pub max_nodes: usize,
    /// The most refinement rounds (each inserts nodes and solves again) after the initial
    /// solve; `>= 1`. Default 8.
    pub max_rounds: usize,
    /// Per axis, the smallest width a cell may be split into (absolute, `> 0`): a cell is
    /// split only if half its width is at least this. Empty (default): `1e-6` of each axis's
    /// span on the initial grid.
    pub min_width: Vec<f64>,
    /// Per axis, whether it may be refined. Empty (default): all axes. The indicators of an
    /// axis that may not be refined are reported but do not keep the loop going.
    pub refine_axes: Vec<bool>,
    /// The marking parameter `theta in (0, 1]`: a cell is marked when its indicator is at
    /// least `max(tolerance, theta * largest)`, the largest over the cells that may still be
    /// split (1: only the largest). Default 0.5.
    pub fraction: f64,
    /// The error indicator. Default [`Indicator::Surplus`].
    pub indicator: Indicator,
    /// How a marked cell is split. Default [`Split::Midpoint`].
    pub split: Split,
    /// Goal-oriented weighting (default `None`: none): closed-loop runs from these starts,
    /// with the current solution's policy, count the time spent in each cell of each axis,
    /// and every indicator is multiplied by its cell's share of that time, plus the share of
    /// the starts that lie in it (the value is read there by interpolation), plus
    /// `Goal::floor`; the refinement then goes where the flights from the starts of interest
    /// go and where they start, not to every steep place of the value.
    pub goal: Option<Goal>,
}

/// The starts of a goal-oriented refinement (see [`RefineConfig::goal`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    /// Start states (each of the problem's dimension).
    pub starts: Vec<Vec<f64>>,
    /// The distribution `w_0` is drawn from (one weight per disturbance, summing to 1).
    pub initial: Vec<f64>,
    /// Runs per start (default 20).
    #[serde(default = "default_goal_runs")]
    pub runs: usize,
    /// Steps per run at most (default 100 000).
    #[serde(default = "default_goal_steps")]
    pub max_steps: usize,
    /// Seed of the runs (one ChaCha stream per run, as in [`crate::montecarlo`]).
    #[serde(default)]
    pub seed: u64,
    /// Weight added to every cell's time share, so that a cell no run visits can still be
    /// refined when its indicator is large (default 0.01).
    #[serde(default = "default_goal_floor")]
    pub floor: f64,
}

fn default_goal_runs() -> usize {
    20
}

fn default_goal_steps() -> usize {
    100_000
}

fn default_goal_floor() -> f64 {
    0.01
}

/// How [`refine`] splits a marked cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// One node at the midpoint (the cell's width halves).
    #[default]
    Midpoint,
    /// Two nodes, at a quarter and at half of the width from the cell's steep end (cells of
    /// 1/4, 1/4 and 1/2 of the width): the cell next to the steep end shrinks fourfold per
    /// round, so a thin layer at a bound of G is reached in half the rounds. The steep end is
    /// the one whose outer neighbour cell has the steeper value (largest `|dV/dx|` over the
    /// lines and disturbances where both its nodes are admissible); an end at the edge of the
    /// axis counts as steepest, since a layer next to a bound of G is the case this is for.
    Graded,
}

impl Default for RefineConfig {
    fn default() -> Self {
        Self {
            tolerance: 1.0,
            max_nodes: 100_000,
            max_rounds: 8,
            min_width: Vec::new(),
            refine_axes: Vec::new(),
            fraction: 0.5,
            indicator: Indicator::Surplus,
            split: Split::Midpoint,
            goal: None,
        }
    }
}

fn invalid(name: &str, value: impl ToString, reason: &str) -> Error {
    Error::InvalidParameter {
        name: name.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl RefineConfig {
    /// Validates the settings that do not depend on the grid (the lengths of `min_width` and
    /// `refine_axes` are checked by [`refine`] against the grid's dimension).
    ///
    /// ```
    /// use sdcoc::refine::RefineConfig;
    /// assert!(RefineConfig::default().check().is_ok());
    /// let bad = RefineConfig { fraction: 0.0, ..RefineConfig::default() };
    /// assert!(bad.check().unwrap_err().to_string().contains("fraction"));
    /// ```
    pub fn check(&self) -> Result<()> {
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return Err(invalid(
                "tolerance",
                self.tolerance,
                "must be finite and > 0",
            ));
        }
        if self.max_nodes < 2 {
            return Err(invalid("max_nodes", self.max_nodes, "must be >= 2"));
        }
        if self.max_rounds == 0 {
            return Err(invalid("max_rounds", 0, "must be >= 1"));
        }
        if let Some(w) = self
            .min_width
            .iter()
            .find(|w| !(**w > 0.0 && w.is_finite()))
        {
            return Err(invalid(
                "min_width",
                w,
                "every entry must be finite and > 0",
            ));
        }
        if !(self.fraction > 0.0 && self.fraction <= 1.0) {
            return Err(invalid("fraction", self.fraction, "must be in (0, 1]"));
        }
        if let Some(g) = &self.goal {
            if g.starts.is_empty() || g.runs == 0 || g.max_steps == 0 {
                return Err(invalid(
                    "goal",
                    format!(
                        "{} starts, {} runs, {} steps",
                        g.starts.len(),
                        g.runs,
                        g.max_steps
                    ),
                    "needs at least one start, one run and one step",
                ));
            }
            if !(g.floor >= 0.0 && g.floor.is_finite()) {
                return Err(invalid("goal.floor", g.floor, "must be finite and >= 0"));
            }
        }
        if !self.refine_axes.is_empty() && !self.refine_axes.contains(&true) {
            return Err(invalid(
                "refine_axes",
                format!("{:?}", self.refine_axes),
                "at least one axis must be refinable (empty: all)",
            ));
        }
        Ok(())
    }
}

/// Why [`refine`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineStop {
    /// Converged: every indicator of a refinable axis is below the tolerance.
    Tolerance,
    /// Every cell still at or above the tolerance is too narrow to split (`min_width`).
    MinWidth,
    /// Cells are marked but no insertion fits in `max_nodes`.
    NodeBudget,
    /// Cells are still marked after `max_rounds` rounds.
    MaxRounds,
}

/// One solve of [`refine`] and what followed it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineRound {
    /// The grid's shape (points per axis) of this solve.
    pub shape: Vec<usize>,
    /// Its number of nodes.
    pub n_nodes: usize,
    /// Per axis, the largest indicator of this solve's value.
    pub max_indicator: Vec<f64>,
    /// Per axis, how many points were inserted after this solve (all 0 in the last round).
    pub inserted: Vec<usize>,
    /// Seconds of the solve ([`Report::solve_seconds`]).
    pub solve_seconds: f64,
    /// Its work in sweeps ([`Report::sweeps`]).
    pub sweeps: f64,
}

/// The outcome of [`refine`]. (The solution is saved with [`crate::Solution::save`]; the
/// rounds and the stop reason serialize.)
#[derive(Debug, Clone)]
pub struct Refinement {
    /// The last solve, on the final grid (`report.solution.grid`).
    pub report: Report,
    /// One entry per solve, the initial one first.
    pub rounds: Vec<RefineRound>,
    /// Why the loop stopped.
    pub stop: RefineStop,
}

/// Refines `grid` for `problem` (see the module documentation): solves with `vi` from
/// `V_0 = 0`, then repeatedly computes [`indicators`], inserts the midpoints of the marked
/// cells and solves again from the transferred value ([`Start::Value`]), until nothing is
/// marked, the node budget or the round cap. The interpolation and `delta` of the indicators
/// and of the transfer are `vi`'s; they run with `vi`'s thread count. `observer` sees the
/// iterations of every solve (each numbered from 1).
///
/// Errors: an invalid `cfg` (the field named), `min_width` or `refine_axes` of a length other
/// than 0 or the grid's dimension, a problem, grid and chain that do not fit, and any error of
/// a solve.
pub fn refine<P: Problem, O: Observer>(
    vi: &ValueIteration,
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    cfg: &RefineConfig,
    observer: &mut O,
) -> Result<Refinement> {
    cfg.check()?;
    validate(problem, grid, chain)?;
    let d = grid.dim();
    for (name, len) in [
        ("min_width", cfg.min_width.len()),
        ("refine_axes", cfg.refine_axes.len()),
    ] {
        if len != 0 && len != d {
            return Err(invalid(
                name,
                format!("{len} entries"),
                &format!("needs 0 or one entry per axis ({d})"),
            ));
        }
    }
    let limits = Limits {
        min_width: if cfg.min_width.is_empty() {
            grid.axes()
                .iter()
                .map(|a| 1e-6 * (a.max() - a.min()))
                .collect()
        } else {
            cfg.min_width.clone()
        },
        allowed: if cfg.refine_axes.is_empty() {
            vec![true; d]
        } else {
            cfg.refine_axes.clone()
        },
    };
    let c = vi.config();
    let (kind, delta, threads) = (c.interpolation(), c.delta(), c.config().threads);
    let n_w = problem.n_disturbances();
    let mut grid = grid.clone();
    let mut report = vi.solve(problem, &grid, chain, Start::Zero, observer)?;
    let mut rounds = Vec::new();
    loop {
        let value = &report.solution.value;
        let mut ind = with_threads(threads, || {
            indicators(problem, &grid, chain, value, kind, delta, cfg.indicator)
        })??;
        if let Some(goal) = &cfg.goal {
            let w = with_threads(threads, || {
                goal_weights(problem, &report.solution, chain, goal)
            })??;
            for (ia, wa) in ind.iter_mut().zip(&w) {
                for (x, g) in ia.iter_mut().zip(wa) {
                    *x *= g + goal.floor;
                }
            }
        }
        let mut round = RefineRound {
            shape: grid.shape(),
            n_nodes: grid.n_nodes(),
            max_indicator: ind
                .iter()
                .map(|v| v.iter().fold(0.0f64, |m, &x| m.max(x)))
                .collect(),
            inserted: vec![0; d],
            solve_seconds: report.solve_seconds,
            sweeps: report.sweeps,
        };
        let marked = match plan_insertions(&grid, &ind, cfg, &limits) {
            Ok(_) if rounds.len() >= cfg.max_rounds => Err(RefineStop::MaxRounds),
            other => other,
        };
        let cells = match marked {
            Ok(cells) => cells,
            Err(stop) => {
                rounds.push(round);
                return Ok(Refinement {
                    report,
                    rounds,
                    stop,
                });
            }
        };
        let new_grid = match cfg.split {
            Split::Midpoint => insert_midpoints(&grid, &cells)?,
            Split::Graded => insert_graded(problem, &grid, value, &cells, &limits)?,
        };
        round.inserted = (0..d)
            .map(|a| new_grid.axes()[a].len() - grid.axes()[a].len())
            .collect();
        rounds.push(round);
        let start = with_threads(threads, || {
            transfer_value(&grid, value, &new_grid, n_w, kind)
        })??;
        grid = new_grid;
        report = vi.solve(problem, &grid, chain, Start::Value(&start), observer)?;
    }
}

/// The per-axis limits of [`refine`], resolved against the initial grid.
struct Limits {
    min_width: Vec<f64>,
    allowed: Vec<bool>,
}

/// The cells to split, per axis (in decreasing indicator order), or why none is.
fn plan_insertions(
    grid: &Grid,
    ind: &[Vec<f64>],
    cfg: &RefineConfig,
    limits: &Limits,
) -> std::result::Result<Vec<Vec<usize>>, RefineStop> {
    let d = grid.dim();
    let mut candidates = Vec::new();
    let mut blocked = false;
    for a in (0..d).filter(|&a| limits.allowed[a]) {
        let p = grid.axes()[a].points();
        for (c, &e) in ind[a].iter().enumerate() {
            let (lo, hi) = (p[c], p[c + 1]);
            let m = lo + 0.5 * (hi - lo);
            if 0.5 * (hi - lo) >= limits.min_width[a] && lo < m && m < hi {
                candidates.push((e, a, c));
            } else if e >= cfg.tolerance {
                blocked = true;
            }
        }
    }
    let top = candidates.iter().fold(0.0f64, |m, x| m.max(x.0));
    let threshold = cfg.tolerance.max(cfg.fraction * top);
    candidates.retain(|x| x.0 >= threshold);
    if candidates.is_empty() {
        return Err(if blocked {
            RefineStop::MinWidth
        } else {
            RefineStop::Tolerance
        });
    }
    candidates.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut shape = grid.shape();
    let mut cells = vec![Vec::new(); d];
    // Nodes a split inserts (at most, for a graded split).
    let per = match cfg.split {
        Split::Midpoint => 1,
        Split::Graded => 2,
    };
    for (_, a, c) in candidates {
        shape[a] += per;
        let total = shape.iter().try_fold(1usize, |t, &n| t.checked_mul(n));
        if total.is_some_and(|t| t <= cfg.max_nodes) {
            cells[a].push(c);
        } else {
            shape[a] -= per;
        }
    }
    if cells.iter().all(Vec::is_empty) {
        return Err(RefineStop::NodeBudget);
    }
    Ok(cells)
}

/// `grid` with the midpoint of each listed cell inserted into its axis.
fn insert_midpoints(grid: &Grid, cells: &[Vec<usize>]) -> Result<Grid> {
    let axes = grid
        .axes()
        .iter()
        .zip(cells)
        .map(|(axis, cs)| {
            let p = axis.points();
            let mut pts = p.to_vec();
            pts.extend(cs.iter().map(|&c| p[c] + 0.5 * (p[c + 1] - p[c])));
            pts.sort_by(f64::total_cmp);
            Axis::new(pts)
        })
        .collect::<Result<_>>()?;
    Grid::new(axes)
}

/// Per axis and cell, the share of the closed-loop time spent in that cell by runs from the
/// goal's starts under the policy of `solution` (see [`RefineConfig::goal`]).
fn goal_weights<P: Problem>(
    problem: &P,
    solution: &crate::Solution,
    chain: &TransitionMatrix,
    goal: &Goal,
) -> Result<Vec<Vec<f64>>> {
    use crate::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, simulate};
    let grid = &solution.grid;
    let d = grid.dim();
    let policy = crate::policy::Policy::from_solution(problem, solution)?;
    let init = InitialDisturbance::Distribution(goal.initial.clone());
    let mut counts: Vec<Vec<f64>> = grid.axes().iter().map(|a| vec![0.0; a.len() - 1]).collect();
    let mut total = 0.0;
    for x0 in &goal.starts {
        let mc = simulate(
            problem,
            &policy,
            Disturbance::Chain {
                chain,
                initial: &init,
            },
            x0,
            &MonteCarloConfig {
                runs: goal.runs,
                seed: goal.seed,
                max_steps: goal.max_steps,
                record_trajectories: true,
            },
        )?;
        for t in mc.trajectories.iter().flatten() {
            for x in t.x.chunks_exact(d) {
                for (a, axis) in grid.axes().iter().enumerate() {
                    counts[a][axis.locate(x[a]).0] += 1.0;
                }
                total += 1.0;
            }
        }
    }
    if total > 0.0 {
        for c in counts.iter_mut().flatten() {
            *c /= total;
        }
    }
    // The value is read by interpolation at the starts themselves: each start's cell gets
    // the start's share on top of the time share.
    let share = 1.0 / goal.starts.len() as f64;
    for x0 in &goal.starts {
        for (a, axis) in grid.axes().iter().enumerate() {
            counts[a][axis.locate(x0[a]).0] += share;
        }
    }
    Ok(counts)
}

/// The largest `|dV/dx_a|` over the cell `c` of axis `a` (over the lines along `a` and the
/// disturbances where both its nodes are admissible); `+inf` outside the axis.
fn cell_slope<P: Problem>(
    problem: &P,
    grid: &Grid,
    value: &[f64],
    a: usize,
    c: Option<usize>,
) -> f64 {
    let axis = &grid.axes()[a];
    let Some(c) = c.filter(|&c| c + 1 < axis.len()) else {
        return f64::INFINITY;
    };
    let (n, n_a, stride) = (grid.n_nodes(), axis.len(), grid.strides()[a]);
    let h = axis.points()[c + 1] - axis.points()[c];
    let (mut x, mut y) = (vec![0.0; grid.dim()], vec![0.0; grid.dim()]);
    let mut slope = 0.0f64;
    for l in 0..n / n_a {
        let k0 = (l / stride) * stride * n_a + l % stride + c * stride;
        let k1 = k0 + stride;
        grid.node_into(k0, &mut x);
        grid.node_into(k1, &mut y);
        for w in 0..problem.n_disturbances() {
            if problem.admissible(&x, w) && problem.admissible(&y, w) {
                slope = slope.max((value[w * n + k1] - value[w * n + k0]).abs() / h);
            }
        }
    }
    slope
}

/// `grid` with each listed cell split by [`Split::Graded`] (nodes closer than the axis'
/// minimum width to a neighbour are left out).
fn insert_graded<P: Problem>(
    problem: &P,
    grid: &Grid,
    value: &[f64],
    cells: &[Vec<usize>],
    limits: &Limits,
) -> Result<Grid> {
    let axes = grid
        .axes()
        .iter()
        .zip(cells)
        .enumerate()
        .map(|(a, (axis, cs))| {
            let p = axis.points();
            let mut pts = p.to_vec();
            for &c in cs {
                let (lo, hi) = (p[c], p[c + 1]);
                let left = cell_slope(problem, grid, value, a, c.checked_sub(1));
                let right = cell_slope(problem, grid, value, a, Some(c + 1));
                let h = hi - lo;
                let (q, m) = if left >= right {
                    (lo + 0.25 * h, lo + 0.5 * h)
                } else {
                    (hi - 0.25 * h, lo + 0.5 * h)
                };
                pts.push(m);
                if 0.25 * h >= limits.min_width[a] && lo < q && q < hi {
                    pts.push(q);
                }
            }
            pts.sort_by(f64::total_cmp);
            pts.dedup();
            Axis::new(pts)
        })
        .collect::<Result<_>>()?;
    Grid::new(axes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everything admissible where `x[0] >= lo`; one disturbance, one control, no motion.
    struct Half {
        dim: usize,
        lo: f64,
    }

    impl Problem for Half {
        fn dim(&self) -> usize {
            self.dim
        }
        fn n_controls(&self) -> usize {
            1
        }
        fn neutral_control(&self) -> usize {
            0
        }
        fn n_disturbances(&self) -> usize {
            1
        }
        fn step(&self, x: &[f64], _u: usize, _w: usize, next: &mut [f64]) -> Transition {
            next.copy_from_slice(x);
            Transition::Next
        }
        fn admissible(&self, x: &[f64], _w: usize) -> bool {
            x[0] >= self.lo
        }
    }

    /// Dyadic points, so that divided differences of small polynomials are exact.
    fn dyadic() -> Grid {
        Grid::from_points(vec![
            vec![0.0, 0.5, 0.75, 1.0, 2.0, 4.0],
            vec![-1.0, 0.0, 0.25, 1.0],
        ])
        .unwrap()
    }

    fn surplus(p: &Half, grid: &Grid, f: impl Fn(&[f64]) -> f64) -> Vec<Vec<f64>> {
        let v: Vec<f64> = (0..grid.n_nodes()).map(|k| f(&grid.node(k))).collect();
        let chain = TransitionMatrix::identity(1).unwrap();
        let lin = Interpolation::Linear;
        indicators(p, grid, &chain, &v, lin, 1.0, Indicator::Surplus).unwrap()
    }

    #[test]
    fn surplus_of_affine_is_zero_and_of_quadratic_is_h2_over_4() {
        let g = dyadic();
        let p = Half { dim: 2, lo: -10.0 };
        let ind = surplus(&p, &g, |x| 3.0 + 2.0 * x[0] - 0.5 * x[1]);
        assert!(ind.iter().flatten().all(|&e| e == 0.0), "{ind:?}");
        // f = x0^2 + 3 x1: f[..] = 1 along axis 0 (0 along axis 1), so each cell of axis 0
        // gets h^2 / 4.
        let ind = surplus(&p, &g, |x| x[0] * x[0] + 3.0 * x[1]);
        let p0 = g.axes()[0].points();
        for (c, &e) in ind[0].iter().enumerate() {
            let h = p0[c + 1] - p0[c];
            assert_eq!(e, h * h / 4.0);
        }
        assert!(ind[1].iter().all(|&e| e == 0.0));
        // A 2-point axis cannot be estimated: 0.
        let g2 = Grid::from_points(vec![vec![0.0, 1.0], vec![0.0, 0.5, 2.0]]).unwrap();
        let ind = surplus(&p, &g2, |x| x[0] * x[0] * 7.0 + x[1] * x[1]);
        assert_eq!(ind[0], vec![0.0]);
        assert_eq!(ind[1], vec![0.5 * 0.5 / 4.0, 1.5 * 1.5 / 4.0]);
    }

    #[test]
    fn surplus_skips_inadmissible_nodes() {
        // Affine where admissible (x0 >= 0.75), 0 (as the solver stores) below.
        let g = dyadic();
        let p = Half { dim: 2, lo: 0.75 };
        let ind = surplus(&p, &g, |x| if x[0] >= 0.75 { 5.0 + x[0] } else { 0.0 });
        assert!(ind.iter().flatten().all(|&e| e == 0.0), "{ind:?}");
        let everywhere = Half { dim: 2, lo: -1.0 };
        let ind = surplus(
            &everywhere,
            &g,
            |x| if x[0] >= 0.75 { 5.0 + x[0] } else { 0.0 },
        );
        assert!(ind[0][1] > 0.5, "{ind:?}");
    }

    #[test]
    fn planning_skips_what_does_not_fit() {
        let grid = Grid::from_points(vec![vec![0.0, 1.0, 2.0], vec![0.0, 1.0]]).unwrap();
        let ind = vec![vec![5.0, 4.0], vec![3.0]];
        let limits = Limits {
            min_width: vec![0.1, 0.1],
            allowed: vec![true, true],
        };
        let cfg = |max_nodes, fraction| RefineConfig {
            max_nodes,
            fraction,
            ..Default::default()
        };
        let plan = |c: &RefineConfig, l: &Limits| plan_insertions(&grid, &ind, c, l);
        // Marked: indicators >= max(1, 0.5 * 5); all fit in 15 = 5 x 3 nodes.
        assert_eq!(plan(&cfg(15, 0.5), &limits), Ok(vec![vec![0, 1], vec![0]]));
        assert_eq!(plan(&cfg(14, 0.5), &limits), Ok(vec![vec![0, 1], vec![]]));
        assert_eq!(plan(&cfg(12, 1.0), &limits), Ok(vec![vec![0], vec![]]));
        // 8 nodes: one point on axis 0 (6 -> 8); a second (10) and the one on axis 1 skipped.
        assert_eq!(plan(&cfg(8, 0.5), &limits), Ok(vec![vec![0], vec![]]));
        assert_eq!(plan(&cfg(7, 0.5), &limits), Err(RefineStop::NodeBudget));
        let small = vec![vec![0.5, 0.2], vec![0.9]];
        let c = cfg(12, 0.5);
        let below = plan_insertions(&grid, &small, &c, &limits);
        assert_eq!(below, Err(RefineStop::Tolerance));
        let narrow = Limits {
            min_width: vec![0.6, 0.6],
            ..limits
        };
        assert_eq!(plan(&c, &narrow), Err(RefineStop::MinWidth));
        let g = insert_midpoints(&grid, &[vec![1, 0], vec![0]]).unwrap();
        assert_eq!(g.axes()[0].points(), &[0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(g.axes()[1].points(), &[0.0, 0.5, 1.0]);
    }
}
