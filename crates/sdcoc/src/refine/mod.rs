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
//! The marking is global by default; [`Marking::PerAxis`] marks each axis against its own
//! largest indicator, so an axis whose indicators are smaller than another's but above the
//! tolerance is refined too (without it, a steep layer on one axis can starve every other).
//!
//! Two options change where nodes go: [`Split::Graded`] puts two nodes toward a marked cell's
//! steep end instead of one at its midpoint (a layer at a bound of `G` is reached in half the
//! rounds; [`Split::Graded3`], three nodes, in a third), and [`RefineConfig::goal`] weights
//! every indicator by the share of closed-loop time (and of the starts) in its cell, for runs
//! from given starts under the current policy, so that the nodes go where the answer asked for
//! is decided rather than to every steep or discontinuous place of the value (a value that
//! jumps across a boundary of `G` keeps a large indicator however often its cell is split).

mod indicators;
mod marking;

pub use indicators::{Indicator, backup_at, indicators};

use crate::grid::{Grid, Interpolation, Stencil};
use crate::problem::Problem;
use crate::solver::check::validate;
use crate::solver::{Observer, Report, Start, ValueIteration, with_threads};
use crate::{Error, Result, TransitionMatrix};
use marking::{Limits, goal_weights, insert_graded, insert_midpoints, plan_insertions};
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
    /// Against which largest indicator a cell is marked. Default [`Marking::Global`].
    pub marking: Marking,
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
    /// Three nodes, at an eighth, a quarter and half of the width from the cell's steep end
    /// (cells of 1/8, 1/8, 1/4 and 1/2 of the width), the steep end chosen as for
    /// [`Split::Graded`]: the cell next to the steep end shrinks eightfold per round, so a
    /// layer a few thousandths of an axis wide is reached in a third of the rounds of
    /// [`Split::Midpoint`], for one node more per marked cell than [`Split::Graded`].
    Graded3,
}

impl Split {
    /// The nodes a split of one cell inserts at most.
    pub fn nodes_per_cell(self) -> usize {
        match self {
            Split::Midpoint => 1,
            Split::Graded => 2,
            Split::Graded3 => 3,
        }
    }
}

/// Against which largest indicator a cell is marked (see [`RefineConfig::marking`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Marking {
    /// One threshold for all axes: `max(tolerance, fraction * largest)`, the largest over
    /// every axis that may be refined. An axis whose indicators are all below `fraction`
    /// times another axis's largest is never refined, however far above the tolerance.
    #[default]
    Global,
    /// One threshold per axis: a cell of axis `a` is marked when its indicator is at least
    /// `max(tolerance, fraction * largest_a)`, the largest over axis `a`'s cells. Every axis
    /// with an indicator above the tolerance gets nodes each round. Under the node budget the
    /// marked cells are taken in decreasing order of their indicator relative to their axis's
    /// largest, so the axes share the budget by rank rather than by the size of their
    /// indicators.
    PerAxis,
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
            marking: Marking::Global,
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
            split @ (Split::Graded | Split::Graded3) => {
                let levels = split.nodes_per_cell() as u32;
                insert_graded(problem, &grid, value, &cells, &limits, levels)?
            }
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
