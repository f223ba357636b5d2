//! The fast Bellman operator (paper Section 4, the value iteration
//! `V_n(x_k, w_i) = max_u {r + delta sum_j p_ij F_{n-1}(f(x_k, u, w_i), w_j)}`), factored.
//!
//! The successor `x' = f(x_k, u, w_i)` does not depend on `w_j`, so:
//!
//! 1. once, for every `(w_i, x_k, u)`: the successor's position in the grid (per axis the cell
//!    and local coordinate, from which the stencil follows) and which *admissibility groups*
//!    accept it (see [`Problem::admissibility_key`]); an exit admits none;
//! 2. per sweep and row `i`, for each group `g` reachable from `i`:
//!    `EV_g = sum_{j in g} p_ij V_{n-1}(., w_j)` on the grid, and, for combinations of groups
//!    used often enough, their sum;
//! 3. `Q(x_k, w_i, u) = r + delta * sum_{g admits x'} interp(EV_g, x')`.
//!
//! This equals the literal nested loops up to rounding (the sums are reordered). Rows `i` are
//! processed in parallel, each output computed by one task in a fixed order, so results do not
//! depend on the number of threads.
//!
//! Memory of the precomputed plan: `4` bytes per `(w_i, x_k, u)` and, with stored stencils,
//! `12 d` more for each whose successor can count (not an exit, admissible for some group).
//!
//! **Stored or 1-D stencils.** When the problem declares which state coordinates each
//! successor coordinate depends on ([`Problem::step_dependencies`]), the plan is built from a
//! [`SuccessorTable`] (`step` called once per table entry instead of once per triple; the plan
//! is the same to the bit), and the sweep can form each triple's stencil from the table's
//! small per-axis lists of cells and local coordinates instead of reading a stored one
//! ([`Stencils::Separable`]): the same numbers, so the same sweep to the bit, with a plan of
//! 4 bytes per triple. The default is [`Stencils::Stored`] (built from the table when there is
//! one): on the sUAV problem a sweep with stored stencils is 1.2 to 1.3 times faster on the
//! paper grid and 1.1 times at `--refine 2`, the separable plan 4.5 to 5 times smaller (see
//! `docs/performance.md`, "1-D stencils"). [`FastBellman::new`] goes one step further where
//! it can ([`Stencils::Compact`], 3-D grids with linear interpolation whose first two
//! successor coordinates do not depend on the control, as the sUAV's): the control-free part
//! of each stencil once per node, 12 bytes per triple, the same sweep to the bit.

use super::check::validate;
use super::separable::{RowAxis, SuccessorTable};
use crate::grid::{Grid, Interpolation, MAX_DIM, eval_linear, eval_positions};
use crate::policy::choice::choose;
use crate::problem::Problem;
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod compact;
mod row;
use compact::{Compact, CompactRow};
use row::build_row;

/// Where the sweep finds each triple's successor stencil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stencils {
    /// Cells and local coordinates stored per triple (`12 d` bytes each; the default of
    /// [`FastBellman::with_stencils`] callers that read the plan's stencils).
    #[default]
    Stored,
    /// Formed per triple from the [`SuccessorTable`]'s per-axis lists; requires the problem
    /// to declare [`Problem::step_dependencies`].
    Separable,
    /// Three-dimensional grids with linear interpolation whose successors' first two
    /// coordinates do not depend on the control (declared by
    /// [`Problem::step_dependencies`] and checked to the bit): those two local coordinates
    /// stored once per node, per triple only the stencil's offset and last coordinate (12
    /// bytes instead of 36). The same sweep to the bit as [`Stencils::Stored`], faster; what
    /// [`FastBellman::new`] picks where it applies.
    Compact,
}

/// Per-row plan: groups, masks and successor positions for one `w_i`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RowPlan {
    /// Local groups: the `(j, p_ij)` of each group, in increasing `j`.
    pub(crate) groups: Vec<Vec<(usize, f64)>>,
    /// Per mask id: the groups it admits (sorted; mask 0 admits none).
    pub(crate) masks: Vec<Vec<u32>>,
    /// For each mask, the slots of the expected-value buffer to interpolate and add: its
    /// materialized sum (slot `n_groups + s`) or its groups one by one.
    sources: Vec<Vec<u32>>,
    /// Number of materialized combinations.
    n_combos: usize,
    /// For each materialized combination (by slot): its mask id, the slot of the largest
    /// materialized subset it starts from (if any), and the groups to add to it.
    combo_build: Vec<(usize, Option<usize>, Vec<u32>)>,
    /// `admissible(x_k, w_i)` per node.
    pub(crate) node_ok: Vec<bool>,
    /// Per `(k, u)`: the mask id.
    pub(crate) mask_id: Vec<u32>,
    /// Cell index on each axis, `d` per `(k, u)` with a non-empty mask, in `(k, u)` order
    /// (triples whose successor counts for nothing store no position). Empty with separable
    /// stencils.
    pub(crate) cells: Vec<u32>,
    /// Local coordinate on each axis, laid out like `cells`.
    pub(crate) ts: Vec<f64>,
}

/// The factored, parallel Bellman operator with its plan computed once.
pub struct FastBellman<'a, P: Problem> {
    pub(crate) problem: &'a P,
    pub(crate) grid: &'a Grid,
    pub(crate) kind: Interpolation,
    delta: f64,
    pub(crate) plans: Vec<RowPlan>,
    /// The successor table the sweep reads stencils from (separable stencils), else `None`.
    table: Option<Box<SuccessorTable>>,
    /// Per row, the compact stencils ([`Stencils::Compact`]), else `None`.
    compact: Option<Vec<CompactRow>>,
}

impl<'a, P: Problem> FastBellman<'a, P> {
    /// Builds the plan with the fastest stencils that apply: [`Stencils::Compact`] where it
    /// does (a declared problem on a 3-D grid, linear interpolation, the first two successor
    /// coordinates independent of the control), else [`Stencils::Stored`]. Calls `step` once
    /// per `(w_i, x_k, u)` (or, if the problem declares its step dependencies, once per entry
    /// of a [`SuccessorTable`]) and `admissible` once per successor and group (in parallel).
    pub fn new(
        problem: &'a P,
        grid: &'a Grid,
        chain: &TransitionMatrix,
        kind: Interpolation,
        delta: f64,
    ) -> Result<Self> {
        let mut op = Self::with_stencils(problem, grid, chain, kind, delta, Stencils::Stored)?;
        if kind == Interpolation::Linear && problem.step_dependencies().is_some() {
            op.make_compact();
        }
        Ok(op)
    }

    /// Replaces the stored stencils by compact ones if every row has them
    /// ([`CompactRow::from_stored`]); returns whether it did.
    fn make_compact(&mut self) -> bool {
        if self.kind != Interpolation::Linear || self.table.is_some() {
            return false;
        }
        let m = self.problem.n_controls();
        let rows: Option<Vec<CompactRow>> = self
            .plans
            .par_iter()
            .map(|p| CompactRow::from_stored(p, self.grid, m))
            .collect();
        let Some(rows) = rows else {
            return false;
        };
        for p in &mut self.plans {
            p.cells = Vec::new();
            p.ts = Vec::new();
        }
        self.compact = Some(rows);
        true
    }

    /// Builds the plan with the given choice of stencils ([`Stencils::Separable`] is an error
    /// if the problem declares no step dependencies, [`Stencils::Compact`] where it does not
    /// apply, see there).
    pub fn with_stencils(
        problem: &'a P,
        grid: &'a Grid,
        chain: &TransitionMatrix,
        kind: Interpolation,
        delta: f64,
        stencils: Stencils,
    ) -> Result<Self> {
        validate(problem, grid, chain)?;
        if stencils == Stencils::Compact {
            let mut op = Self::with_stencils(problem, grid, chain, kind, delta, Stencils::Stored)?;
            if problem.step_dependencies().is_none() || !op.make_compact() {
                return Err(Error::InvalidParameter {
                    name: "stencils".into(),
                    value: "compact".into(),
                    reason: "needs a declared problem on a 3-D grid, linear interpolation \
                             and successors whose first two coordinates do not depend on the \
                             control"
                        .into(),
                });
            }
            return Ok(op);
        }
        let table = SuccessorTable::for_plan(problem, grid)?;
        let separable = match (stencils, &table) {
            (Stencils::Stored | Stencils::Compact, _) => false,
            (Stencils::Separable, Some(_)) => true,
            (Stencils::Separable, None) => {
                return Err(Error::InvalidParameter {
                    name: "stencils".into(),
                    value: "separable".into(),
                    reason: "the problem declares no step dependencies (or they do not \
                             separate)"
                        .into(),
                });
            }
        };
        let plans = (0..problem.n_disturbances())
            .into_par_iter()
            .map(|i| build_row(problem, grid, chain, kind, i, table.as_ref(), !separable))
            .collect();
        Ok(Self {
            problem,
            grid,
            kind,
            delta,
            plans,
            table: if separable { table.map(Box::new) } else { None },
            compact: None,
        })
    }

    /// Which stencils the sweep uses.
    pub fn stencils(&self) -> Stencils {
        if self.table.is_some() {
            Stencils::Separable
        } else if self.compact.is_some() {
            Stencils::Compact
        } else {
            Stencils::Stored
        }
    }

    /// The discount factor.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Bytes held by the plan (approximate).
    pub fn plan_bytes(&self) -> usize {
        self.plans
            .iter()
            .map(|p| p.cells.len() * 4 + p.ts.len() * 8 + p.mask_id.len() * 4 + p.node_ok.len())
            .sum::<usize>()
            + self.table.as_ref().map_or(0, |t| t.bytes())
            + self
                .compact
                .as_ref()
                .map_or(0, |c| c.iter().map(CompactRow::bytes).sum())
    }

    /// One sweep: `v_new = T(v_old)`, both laid out `[w][node]`; returns
    /// `max |v_new - v_old|` (NaN if a value is not finite). Values may be stored as `f64` or
    /// `f32` ([`Storage`]); the arithmetic is in `f64` either way, each new value rounded once
    /// when stored.
    pub fn apply<T: Storage>(&self, v_old: &[T], v_new: &mut [T]) -> Result<f64> {
        self.check_len(v_old.len(), v_new.len(), None)?;
        Ok(self.sweep(v_old, v_new, None, false).0)
    }

    /// Like [`FastBellman::apply`], returning `(max |v_new - v_old|, max |v_new|)`.
    pub fn apply_stats<T: Storage>(&self, v_old: &[T], v_new: &mut [T]) -> Result<(f64, f64)> {
        self.check_len(v_old.len(), v_new.len(), None)?;
        Ok(self.sweep(v_old, v_new, None, true))
    }

    pub(crate) fn check_len(&self, a: usize, b: usize, c: Option<usize>) -> Result<()> {
        let size = self.grid.n_nodes() * self.plans.len();
        if a != size || b != size || c.is_some_and(|c| c != size) {
            return Err(Error::Mismatch(format!(
                "value arrays have {a}, {b}{} entries, expected {size} ([w][node])",
                c.map(|c| format!(", {c}")).unwrap_or_default()
            )));
        }
        Ok(())
    }

    /// One sweep that also writes the greedy policy table (`[w][node]`, tie-break of
    /// [`crate::policy`] with tolerance `policy_epsilon`; [`crate::policy::NO_CONTROL`] at
    /// inadmissible nodes). Returns `max |v_new - v_old|`.
    pub fn apply_with_policy(
        &self,
        v_old: &[f64],
        v_new: &mut [f64],
        policy: &mut [u32],
        policy_epsilon: f64,
    ) -> Result<f64> {
        self.check_len(v_old.len(), v_new.len(), Some(policy.len()))?;
        Ok(self
            .sweep(v_old, v_new, Some((policy, policy_epsilon)), false)
            .0)
    }

    /// `(max |v_new - v_old|, max |v_new|)`, both NaN if a value is not finite; the second
    /// is 0 unless `want_max` (it costs a pass over the values).
    fn sweep<T: Storage>(
        &self,
        v_old: &[T],
        v_new: &mut [T],
        policy: Option<(&mut [u32], f64)>,
        want_max: bool,
    ) -> (f64, f64) {
        let both = |a: (f64, f64), b: (f64, f64)| (nan_max(a.0, b.0), nan_max(a.1, b.1));
        let n = self.grid.n_nodes();
        debug_assert_eq!(v_old.len(), n * self.plans.len());
        debug_assert_eq!(v_new.len(), v_old.len());
        match policy {
            None => v_new
                .par_chunks_mut(n)
                .zip(self.plans.par_iter())
                .enumerate()
                .map_init(Vec::new, |buf, (i, (out, plan))| {
                    self.row(i, plan, v_old, out, None, buf, want_max)
                })
                .reduce(|| (0.0, 0.0), both),
            Some((pol, eps)) => v_new
                .par_chunks_mut(n)
                .zip(pol.par_chunks_mut(n))
                .zip(self.plans.par_iter())
                .enumerate()
                .map_init(Vec::new, |buf, (i, ((out, p), plan))| {
                    self.row(i, plan, v_old, out, Some((p, eps)), buf, want_max)
                })
                .reduce(|| (0.0, 0.0), both),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn row<T: Storage>(
        &self,
        i: usize,
        plan: &RowPlan,
        v_old: &[T],
        out: &mut [T],
        policy: Option<(&mut [u32], f64)>,
        ev: &mut Vec<f64>,
        want_max: bool,
    ) -> (f64, f64) {
        let n = self.grid.n_nodes();
        let d = self.grid.dim();
        // Expected next values per group, then materialized combinations.
        let ng = plan.groups.len();
        // The buffer is reused across rows: every slot is fully overwritten below.
        ev.resize((ng + plan.n_combos) * n, 0.0);
        for (g, group) in plan.groups.iter().enumerate() {
            let dst = &mut ev[g * n..(g + 1) * n];
            // Two chain entries per pass over the grid; the sums are in the order of `j`.
            for (c, pair) in group.chunks(2).enumerate() {
                let (j1, p1) = pair[0];
                let s1 = &v_old[j1 * n..(j1 + 1) * n];
                match (c, pair.get(1)) {
                    (0, None) => {
                        for (a, &b) in dst.iter_mut().zip(s1) {
                            *a = p1 * b.get();
                        }
                    }
                    (0, Some(&(j2, p2))) => {
                        let s2 = &v_old[j2 * n..(j2 + 1) * n];
                        for ((a, &b1), &b2) in dst.iter_mut().zip(s1).zip(s2) {
                            *a = p1 * b1.get() + p2 * b2.get();
                        }
                    }
                    (_, None) => {
                        for (a, &b) in dst.iter_mut().zip(s1) {
                            *a += p1 * b.get();
                        }
                    }
                    (_, Some(&(j2, p2))) => {
                        let s2 = &v_old[j2 * n..(j2 + 1) * n];
                        for ((a, &b1), &b2) in dst.iter_mut().zip(s1).zip(s2) {
                            *a = *a + p1 * b1.get() + p2 * b2.get();
                        }
                    }
                }
            }
        }
        for (s, (_, base, add)) in plan.combo_build.iter().enumerate() {
            let (head, tail) = ev.split_at_mut((ng + s) * n);
            let dst = &mut tail[..n];
            match base {
                Some(b) => dst.copy_from_slice(&head[(ng + b) * n..(ng + b + 1) * n]),
                None => dst.fill(0.0),
            }
            for &g in add {
                let src = &head[g as usize * n..(g as usize + 1) * n];
                for (a, &b) in dst.iter_mut().zip(src) {
                    *a += b;
                }
            }
        }
        if let Some(compact) = &self.compact {
            let positions = Compact::new(&compact[i], self.grid);
            return self.triples(i, plan, v_old, out, policy, ev, positions, want_max);
        }
        match &self.table {
            None => self.triples(
                i,
                plan,
                v_old,
                out,
                policy,
                ev,
                Stored {
                    cells: &plan.cells,
                    ts: &plan.ts,
                    d,
                    at: 0,
                },
                want_max,
            ),
            Some(table) => self.triples(
                i,
                plan,
                v_old,
                out,
                policy,
                ev,
                Tabled {
                    table,
                    axes: (0..d).map(|a| table.row_axis(a, i)).collect(),
                    cells: [0; MAX_DIM],
                    ts: [0.0; MAX_DIM],
                    off: [0; MAX_DIM],
                    d,
                },
                want_max,
            ),
        }
    }

    /// The backups of row `i` from its expected values `ev`, the stencils from `positions`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn triples<S: Positions, T: Storage>(
        &self,
        i: usize,
        plan: &RowPlan,
        v_old: &[T],
        out: &mut [T],
        mut policy: Option<(&mut [u32], f64)>,
        ev: &[f64],
        mut positions: S,
        want_max: bool,
    ) -> (f64, f64) {
        let n = self.grid.n_nodes();
        let d = self.grid.dim();
        let m = self.problem.n_controls();
        let neutral = self.problem.neutral_control();
        let linear = self.kind == Interpolation::Linear;
        let strides = self.grid.strides();
        let interp = |cells: &[u32], ts: &[f64], vals: &[f64]| {
            if linear {
                eval_linear(strides, cells, ts, vals)
            } else {
                eval_positions(self.grid, self.kind, cells, ts, vals)
            }
        };
        let axes = self.grid.axes();
        let shape = self.grid.shape();
        // Node coordinates by an odometer over the multi-index (no divisions).
        let mut idx = vec![0usize; d];
        let mut x: Vec<f64> = axes.iter().map(|a| a.points()[0]).collect();
        let mut q = vec![0.0; m];
        let mut residual: f64 = 0.0;
        let mut pos = 0usize;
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
            if !plan.node_ok[k] {
                out[k] = T::put(0.0);
                if let Some((p, _)) = policy.as_mut() {
                    p[k] = crate::policy::NO_CONTROL;
                }
                residual = residual.max(v_old[i * n + k].get().abs());
                continue;
            }
            positions.node(k);
            let mask = &plan.mask_id[k * m..(k + 1) * m];
            positions.expect(mask, &plan.sources, &mut pos, ev, n, &interp, &mut q);
            for (u, qu) in q.iter_mut().enumerate() {
                *qu = self.problem.reward(&x, u, i) + self.delta * *qu;
            }
            let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if let Some((p, eps)) = policy.as_mut() {
                p[k] = choose(&q, neutral, *eps) as u32;
            }
            let stored = T::put(best);
            out[k] = stored;
            residual = residual.max((stored.get() - v_old[i * n + k].get()).abs());
        }
        // NaN-propagating: a NaN value makes the residual NaN.
        if out.iter().any(|v| !v.get().is_finite()) {
            return (f64::NAN, f64::NAN);
        }
        let vmax = if want_max {
            out.iter().fold(0.0, |a: f64, v| a.max(v.get().abs()))
        } else {
            0.0
        };
        (residual, vmax)
    }
}

/// Where [`FastBellman::triples`] reads a triple's stencil and how it interpolates there.
trait Positions {
    /// Called once per admissible node `k`, before its controls.
    fn node(&mut self, k: usize);
    /// Selects the stencil of control `u` at the last node, the `pos`-th triple of the row
    /// with a non-empty mask.
    fn select(&mut self, u: usize, pos: usize);
    /// The interpolation of `values` at the selected stencil; `general` interpolates from
    /// per-axis cells and local coordinates (what the stored and separable stencils use).
    fn eval<F: Fn(&[u32], &[f64], &[f64]) -> f64>(&self, general: &F, values: &[f64]) -> f64;
    /// Writes to `acc[u]`, for each control `u` of the current node (mask ids `mask`), the
    /// sum over its sources of the expected values `ev` (`n` per slot) interpolated at its
    /// successor (0 where the mask is empty); `pos` counts the row's triples with a non-empty
    /// mask and is advanced past the node's.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn expect<F: Fn(&[u32], &[f64], &[f64]) -> f64>(
        &mut self,
        mask: &[u32],
        sources: &[Vec<u32>],
        pos: &mut usize,
        ev: &[f64],
        n: usize,
        general: &F,
        acc: &mut [f64],
    ) {
        for (u, (&mid, a)) in mask.iter().zip(acc.iter_mut()).enumerate() {
            *a = 0.0;
            if mid != 0 {
                self.select(u, *pos);
                *pos += 1;
                for &s in &sources[mid as usize] {
                    let s = s as usize;
                    *a += self.eval(general, &ev[s * n..(s + 1) * n]);
                }
            }
        }
    }
}

/// Stencils stored per triple.
struct Stored<'p> {
    cells: &'p [u32],
    ts: &'p [f64],
    d: usize,
    /// Where the selected stencil starts in `cells` and `ts`.
    at: usize,
}

impl Positions for Stored<'_> {
    #[inline(always)]
    fn node(&mut self, _k: usize) {}
    #[inline(always)]
    fn select(&mut self, _u: usize, pos: usize) {
        self.at = pos * self.d;
    }
    #[inline(always)]
    fn eval<F: Fn(&[u32], &[f64], &[f64]) -> f64>(&self, general: &F, values: &[f64]) -> f64 {
        let r = self.at..self.at + self.d;
        general(&self.cells[r.clone()], &self.ts[r], values)
    }
}

/// Stencils formed from the successor table's per-axis lists of the row: the axes that do
/// not depend on the control once per node, the others per control.
struct Tabled<'p> {
    table: &'p SuccessorTable,
    axes: Vec<RowAxis<'p>>,
    cells: [u32; MAX_DIM],
    ts: [f64; MAX_DIM],
    off: [usize; MAX_DIM],
    d: usize,
}

impl Positions for Tabled<'_> {
    #[inline(always)]
    fn node(&mut self, k: usize) {
        let off = self.table.node_offsets(k);
        for (a, ax) in self.axes.iter().enumerate() {
            let e = off[a] as usize;
            self.off[a] = e;
            if !ax.control {
                let p = ax.pos[e];
                self.cells[a] = p.cell;
                self.ts[a] = p.t;
            }
        }
    }
    #[inline(always)]
    fn select(&mut self, u: usize, _pos: usize) {
        for (a, ax) in self.axes.iter().enumerate() {
            if ax.control {
                let p = ax.pos[u * ax.len + self.off[a]];
                self.cells[a] = p.cell;
                self.ts[a] = p.t;
            }
        }
    }
    #[inline(always)]
    fn eval<F: Fn(&[u32], &[f64], &[f64]) -> f64>(&self, general: &F, values: &[f64]) -> f64 {
        general(&self.cells[..self.d], &self.ts[..self.d], values)
    }
}

/// How values are stored between sweeps: `f64` (the default everywhere) or `f32` (half the
/// memory; see [`crate::solver::Precision`]). Sealed: implemented for `f64` and `f32` only.
pub trait Storage: Copy + Send + Sync + sealed::Sealed + 'static {
    /// The stored value as `f64` (exact).
    fn get(self) -> f64;
    /// `x` rounded to the storage type (to nearest).
    fn put(x: f64) -> Self;
    /// The spacing of stored values at magnitude `x` (0 for `f64`, whose rounding the
    /// stopping rule ignores): the distance from `|x|` rounded to the next larger value.
    fn spacing(x: f64) -> f64;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f64 {}
    impl Sealed for f32 {}
}

impl Storage for f64 {
    #[inline(always)]
    fn get(self) -> f64 {
        self
    }
    #[inline(always)]
    fn put(x: f64) -> Self {
        x
    }
    fn spacing(_x: f64) -> f64 {
        0.0
    }
}

impl Storage for f32 {
    #[inline(always)]
    fn get(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn put(x: f64) -> Self {
        x as f32
    }
    fn spacing(x: f64) -> f64 {
        let r = (x.abs() as f32).min(f32::MAX);
        f64::from(r.next_up()) - f64::from(r)
    }
}

/// `max` that propagates NaN (`f64::max` drops it).
pub(crate) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

impl<P: Problem> super::bounds::Operator for FastBellman<'_, P> {
    fn delta(&self) -> f64 {
        self.delta
    }
    fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<f64> {
        FastBellman::apply(self, v, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::separable::Redeclared;
    use crate::test_problems::Synthetic;

    fn synthetic() -> (Synthetic, Grid, TransitionMatrix) {
        let p = Synthetic::new([7, 6, 21], 4, 3, 4, 3).unwrap();
        let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
        (p, g, c)
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// A value without structure: any differing position or weight shows in the sweep.
    fn rough(size: usize) -> Vec<f64> {
        (0..size)
            .map(|s| ((s * 7919) % 1009) as f64 * 0.37)
            .collect()
    }

    #[test]
    fn stored_plan_is_the_same_from_tables() {
        let (p, g, c) = synthetic();
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            let a = FastBellman::with_stencils(&p, &g, &c, kind, 0.9, Stencils::Stored).unwrap();
            let u = Redeclared::undeclared(&p);
            let b = FastBellman::with_stencils(&u, &g, &c, kind, 0.9, Stencils::Stored).unwrap();
            for (x, y) in a.plans.iter().zip(&b.plans) {
                assert_eq!(x.mask_id, y.mask_id);
                assert_eq!(x.node_ok, y.node_ok);
                assert_eq!(x.cells, y.cells);
                assert!(same_bits(&x.ts, &y.ts));
                assert_eq!(x.sources, y.sources);
                assert_eq!(x.combo_build, y.combo_build);
            }
            assert_eq!(a.stencils(), Stencils::Stored);
        }
    }

    #[test]
    fn separable_sweep_is_the_stored_sweep() {
        let (p, g, c) = synthetic();
        let size = g.n_nodes() * c.n_states();
        let v = rough(size);
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            let s = FastBellman::with_stencils(&p, &g, &c, kind, 0.9, Stencils::Stored).unwrap();
            let t = FastBellman::with_stencils(&p, &g, &c, kind, 0.9, Stencils::Separable).unwrap();
            assert_eq!(t.stencils(), Stencils::Separable);
            assert!(
                t.plans
                    .iter()
                    .all(|r| r.cells.is_empty() && r.ts.is_empty())
            );
            assert!(t.plan_bytes() < s.plan_bytes());
            let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
            let (mut pa, mut pb) = (vec![0u32; size], vec![0u32; size]);
            let ra = s.apply_with_policy(&v, &mut a, &mut pa, 1e-9).unwrap();
            let rb = t.apply_with_policy(&v, &mut b, &mut pb, 1e-9).unwrap();
            assert_eq!(ra.to_bits(), rb.to_bits());
            assert!(same_bits(&a, &b));
            assert_eq!(pa, pb);
        }
    }

    #[test]
    fn separable_needs_a_declaration() {
        let (p, g, c) = synthetic();
        let u = Redeclared::undeclared(&p);
        let kind = Interpolation::Linear;
        assert!(FastBellman::with_stencils(&u, &g, &c, kind, 0.9, Stencils::Separable).is_err());
        let default = FastBellman::new(&u, &g, &c, kind, 0.9).unwrap();
        assert_eq!(default.stencils(), Stencils::Stored);
        assert!(FastBellman::with_stencils(&u, &g, &c, kind, 0.9, Stencils::Compact).is_err());
        let cubic = Interpolation::Cubic;
        assert!(FastBellman::with_stencils(&p, &g, &c, cubic, 0.9, Stencils::Compact).is_err());
        assert_eq!(
            FastBellman::new(&p, &g, &c, cubic, 0.9).unwrap().stencils(),
            Stencils::Stored
        );
    }

    /// The compact stencils give the stored sweep to the bit (values, policy, residual, and
    /// with f32 storage), from a smaller plan; `new` picks them for a declared problem.
    #[test]
    fn compact_sweep_is_the_stored_sweep() {
        let (p, g, c) = synthetic();
        let size = g.n_nodes() * c.n_states();
        let v = rough(size);
        let kind = Interpolation::Linear;
        let s = FastBellman::with_stencils(&p, &g, &c, kind, 0.9, Stencils::Stored).unwrap();
        let t = FastBellman::new(&p, &g, &c, kind, 0.9).unwrap();
        assert_eq!(t.stencils(), Stencils::Compact);
        assert!(t.plans.iter().all(|r| r.cells.is_empty()));
        assert!(t.plan_bytes() < s.plan_bytes());
        let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
        let (mut pa, mut pb) = (vec![0u32; size], vec![0u32; size]);
        let ra = s.apply_with_policy(&v, &mut a, &mut pa, 1e-9).unwrap();
        let rb = t.apply_with_policy(&v, &mut b, &mut pb, 1e-9).unwrap();
        assert_eq!(ra.to_bits(), rb.to_bits());
        assert!(same_bits(&a, &b));
        assert_eq!(pa, pb);
        let v32: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        let (mut a32, mut b32) = (vec![0f32; size], vec![0f32; size]);
        let ra = s.apply_stats(&v32, &mut a32).unwrap();
        let rb = t.apply_stats(&v32, &mut b32).unwrap();
        assert_eq!(ra, rb);
        assert_eq!(a32, b32);
        let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // And the literal nested loops, up to the rounding of the reordered sums.
        let mut r = vec![0.0; size];
        crate::solver::reference::bellman(&p, &g, &c, kind, 0.9, &v, &mut r).unwrap();
        for (x, y) in b.iter().zip(&r) {
            assert!((x - y).abs() <= 1e-12 * scale, "{x} vs {y}");
        }
    }
}
