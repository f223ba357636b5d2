//! Successor tables for problems whose step separates (paper Section 4: the successors
//! `f(x_k, u, w_i)` of every grid node, control and disturbance, which the value iteration
//! interpolates at).
//!
//! A plan of the fast or the layered solver needs the successor of every triple
//! `(x_k, u, w_i)`: on the paper's sUAV grid 2 058 615 calls of [`Problem::step`]. When the
//! problem declares ([`Problem::step_dependencies`]) that coordinate `a` of the successor
//! depends only on some coordinates of the state (the sUAV: `SOC'` on `SOC, P_FC`; `M_FR'` on
//! `M_FR, P_FC`; `P_FC'` on `P_FC` and `u`), that coordinate is a function on a small grid:
//! the product of its dependency axes' nodes (times the controls, if it depends on them) times
//! the disturbances. [`SuccessorTable`] tabulates each coordinate, and the outcome (next or
//! exit, with its reason), on such grids, calling `step` once per table entry (about 155 000
//! calls on the sUAV grid), and answers "the successor of node `k` under `(u, w)`" by index
//! arithmetic, with the successor's cell and local coordinate on each axis already located.
//!
//! Under the contract of [`StepDependencies`] the answers are the same, bit for bit, as calling
//! `step`; [`check_step_dependencies`] verifies a declaration against `step` on every grid
//! node, control and disturbance.

use crate::grid::Grid;
use crate::problem::{Dependence, ExitReason, Problem, StepDependencies, Transition};
use crate::{Error, Result};
use rayon::prelude::*;

/// One tabulated output (a successor coordinate or the outcome): its dependency axes and the
/// layout `[(w * n_u + u) * len + offset]`, `offset` the row-major index over the dependency
/// axes' node indices and `n_u` the number of controls if it depends on them, else 1.
#[derive(Debug, Clone)]
struct Layout {
    /// Dependency axes, increasing.
    axes: Vec<usize>,
    /// Row-major strides over the dependency axes (parallel to `axes`).
    strides: Vec<usize>,
    /// Entries per `(w, u)`.
    len: usize,
    /// Whether it depends on the control.
    control: bool,
}

impl Layout {
    fn new(dep: &Dependence, grid: &Grid, what: &str) -> Result<Self> {
        let d = grid.dim();
        let mut axes = dep.state.clone();
        axes.sort_unstable();
        if let Some(&b) = axes.iter().find(|&&b| b >= d) {
            return Err(Error::InvalidInput(format!(
                "step dependencies: {what} depends on state coordinate {b}, the state has {d}"
            )));
        }
        if axes.windows(2).any(|p| p[0] == p[1]) {
            return Err(Error::InvalidInput(format!(
                "step dependencies: {what} lists a state coordinate twice ({:?})",
                dep.state
            )));
        }
        let shape = grid.shape();
        let mut strides = vec![0; axes.len()];
        let mut len = 1usize;
        for (s, &b) in strides.iter_mut().zip(&axes).rev() {
            *s = len;
            len *= shape[b];
        }
        Ok(Self {
            axes,
            strides,
            len,
            control: dep.control,
        })
    }

    /// Controls the table distinguishes.
    fn n_u(&self, m: usize) -> usize {
        if self.control { m } else { 1 }
    }

    /// Entries in all.
    fn size(&self, m: usize, n_w: usize) -> usize {
        self.len * self.n_u(m) * n_w
    }

    /// The offset of a node given by its multi-index.
    fn offset(&self, idx: &[usize]) -> usize {
        self.axes
            .iter()
            .zip(&self.strides)
            .map(|(&b, &s)| idx[b] * s)
            .sum()
    }

    /// Writes the node indices of entry `offset` into `idx` (dependency axes only).
    fn fill(&self, mut offset: usize, idx: &mut [usize], shape: &[usize]) {
        for (&b, &s) in self.axes.iter().zip(&self.strides) {
            idx[b] = offset / s;
            offset %= s;
        }
        debug_assert!(self.axes.iter().all(|&b| idx[b] < shape[b]));
    }
}

/// The tabulated successors of a problem that declares [`StepDependencies`], on one grid.
///
/// Memory: per successor axis `a`, 24 bytes per entry (coordinate, local coordinate, cell)
/// times `prod_{b in deps(a)} n_b * (m if it depends on u) * n_w`; the outcome 2 bytes per
/// entry of its own table; and `4 (d + 1)` bytes per grid node (the offsets).
#[derive(Debug, Clone)]
pub struct SuccessorTable {
    d: usize,
    m: usize,
    n_w: usize,
    n: usize,
    layouts: Vec<Layout>,
    /// Per axis: the successor coordinate per entry.
    coord: Vec<Vec<f64>>,
    /// Per axis: [`crate::grid::Axis::locate`]'s cell and local coordinate of it.
    pos: Vec<Vec<Located>>,
    /// Outcome per entry of `layouts[d]`: 0 for next, `r + 1` for `reasons[r]`.
    outcome: Vec<u16>,
    reasons: Vec<ExitReason>,
    /// Per node `k`: the offsets `[k * (d + 1) + a]` (`a = d`: the outcome).
    node_off: Vec<u32>,
    step_calls: usize,
}

impl SuccessorTable {
    /// The table of `problem` on `grid`, or `None` if the problem declares no dependencies.
    /// An ill-formed declaration (wrong length, a coordinate out of range or repeated) is an
    /// error; a false one is not detected here (see [`check_step_dependencies`]).
    pub fn new<P: Problem>(problem: &P, grid: &Grid) -> Result<Option<Self>> {
        match problem.step_dependencies() {
            None => Ok(None),
            Some(deps) => Self::from_dependencies(problem, grid, &deps).map(Some),
        }
    }

    /// Like [`SuccessorTable::new`], but `None` also when the tables would take as many
    /// `step` calls as the triples `(x_k, u, w_i)` themselves (a problem whose successor
    /// depends on every coordinate): what the plans use.
    pub fn for_plan<P: Problem>(problem: &P, grid: &Grid) -> Result<Option<Self>> {
        let Some(deps) = problem.step_dependencies() else {
            return Ok(None);
        };
        let (m, n_w) = (problem.n_controls(), problem.n_disturbances());
        let calls = Self::layouts(problem, grid, &deps)?
            .iter()
            .map(|l| l.size(m, n_w))
            .sum::<usize>();
        if calls >= grid.n_nodes() * m * n_w {
            return Ok(None);
        }
        Self::from_dependencies(problem, grid, &deps).map(Some)
    }

    fn layouts<P: Problem>(
        problem: &P,
        grid: &Grid,
        deps: &StepDependencies,
    ) -> Result<Vec<Layout>> {
        let d = grid.dim();
        if problem.dim() != d || deps.successor.len() != d {
            return Err(Error::Mismatch(format!(
                "step dependencies declare {} successor coordinates; the problem has dimension \
                 {} and the grid {d}",
                deps.successor.len(),
                problem.dim()
            )));
        }
        let mut layouts = deps
            .successor
            .iter()
            .enumerate()
            .map(|(a, dep)| Layout::new(dep, grid, &format!("successor coordinate {a}")))
            .collect::<Result<Vec<_>>>()?;
        layouts.push(Layout::new(&deps.exit, grid, "the exit")?);
        Ok(layouts)
    }

    /// Tabulates `problem`'s step on `grid` under the declaration `deps` (calls `step`
    /// [`SuccessorTable::step_calls`] times, in parallel over the disturbances).
    pub fn from_dependencies<P: Problem>(
        problem: &P,
        grid: &Grid,
        deps: &StepDependencies,
    ) -> Result<Self> {
        let layouts = Self::layouts(problem, grid, deps)?;
        let d = grid.dim();
        let (m, n_w, n) = (
            problem.n_controls(),
            problem.n_disturbances(),
            grid.n_nodes(),
        );
        if m == 0 || n_w == 0 {
            return Err(Error::Mismatch(format!(
                "the problem has {m} controls and {n_w} disturbances"
            )));
        }
        if layouts.iter().any(|l| l.len > u32::MAX as usize) {
            return Err(Error::InvalidInput(
                "step dependencies: a table has more than 2^32 entries per (u, w)".into(),
            ));
        }
        let (outcome, reasons) = Self::outcome_table(problem, grid, &layouts[d])?;
        let mut coord = Vec::with_capacity(d);
        let mut pos = Vec::with_capacity(d);
        for a in 0..d {
            let (ca, cp) = Self::successor_table(problem, grid, &layouts, a, &outcome);
            coord.push(ca);
            pos.push(cp);
        }
        let mut node_off = vec![0u32; n * (d + 1)];
        node_off
            .par_chunks_mut(d + 1)
            .enumerate()
            .for_each(|(k, off)| {
                let idx = grid.multi_index(k);
                for (o, l) in off.iter_mut().zip(&layouts) {
                    *o = l.offset(&idx) as u32;
                }
            });
        let step_calls = layouts.iter().map(|l| l.size(m, n_w)).sum();
        Ok(Self {
            d,
            m,
            n_w,
            n,
            layouts,
            coord,
            pos,
            outcome,
            reasons,
            node_off,
            step_calls,
        })
    }

    /// The outcome table (layout `lo`): per entry 0 if the step goes on, else the code
    /// (1-based) of its exit reason in the returned list. The successor tables look up in it
    /// which state to step from.
    fn outcome_table<P: Problem>(
        problem: &P,
        grid: &Grid,
        lo: &Layout,
    ) -> Result<(Vec<u16>, Vec<ExitReason>)> {
        let (d, m, n_w) = (grid.dim(), problem.n_controls(), problem.n_disturbances());
        let (shape, axes) = (grid.shape(), grid.axes());
        let per_w = lo.len * lo.n_u(m);
        let mut found: Vec<Vec<ExitReason>> = vec![Vec::new(); n_w];
        let mut raw = vec![0u16; per_w * n_w];
        raw.par_chunks_mut(per_w)
            .zip(found.par_iter_mut())
            .enumerate()
            .for_each(|(w, (out, reasons))| {
                let (mut idx, mut x, mut next) = (vec![0; d], vec![0.0; d], vec![0.0; d]);
                for (e, o) in out.iter_mut().enumerate() {
                    lo.fill(e % lo.len, &mut idx, &shape);
                    node_x(axes, &idx, &mut x);
                    *o = match problem.step(&x, e / lo.len, w, &mut next) {
                        Transition::Next => 0,
                        Transition::Exit(r) => {
                            let pos = reasons.iter().position(|&q| q == r).unwrap_or_else(|| {
                                reasons.push(r);
                                reasons.len() - 1
                            });
                            pos as u16 + 1
                        }
                    };
                }
            });
        // One list of reasons; renumber each w's local codes into it.
        let mut reasons: Vec<ExitReason> = Vec::new();
        let maps: Vec<Vec<u16>> = found
            .iter()
            .map(|local| {
                local
                    .iter()
                    .map(|r| {
                        let pos = reasons.iter().position(|q| q == r).unwrap_or_else(|| {
                            reasons.push(*r);
                            reasons.len() - 1
                        });
                        pos as u16 + 1
                    })
                    .collect()
            })
            .collect();
        if reasons.len() >= u16::MAX as usize {
            return Err(Error::InvalidInput(
                "step dependencies: more than 65 534 distinct exit reasons".into(),
            ));
        }
        let outcome: Vec<u16> = raw
            .chunks(per_w)
            .zip(&maps)
            .flat_map(|(c, map)| {
                c.iter()
                    .map(|&o| if o == 0 { 0 } else { map[o as usize - 1] })
            })
            .collect();
        Ok((outcome, reasons))
    }

    /// The table of successor coordinate `a`: per entry the coordinate and its cell, from a
    /// state with the entry's coordinates that does not exit (NaN where there is none).
    fn successor_table<P: Problem>(
        problem: &P,
        grid: &Grid,
        layouts: &[Layout],
        a: usize,
        outcome: &[u16],
    ) -> (Vec<f64>, Vec<Located>) {
        let (d, m, n_w) = (grid.dim(), problem.n_controls(), problem.n_disturbances());
        let (shape, axes) = (grid.shape(), grid.axes());
        let (la, lo) = (&layouts[a], &layouts[d]);
        let per_w = la.len * la.n_u(m);
        // Coordinates not in the successor's dependencies that the outcome depends on
        // (and the control, if only the outcome depends on it) are searched for a
        // combination that does not exit; all others are taken at node 0.
        let free: Vec<usize> = lo
            .axes
            .iter()
            .copied()
            .filter(|b| !la.axes.contains(b))
            .collect();
        let free_n: usize = free.iter().map(|&b| shape[b]).product();
        let u_free = lo.control && !la.control;
        let mut ca = vec![f64::NAN; per_w * n_w];
        let mut cp = vec![Located::default(); per_w * n_w];
        ca.par_chunks_mut(per_w)
            .zip(cp.par_chunks_mut(per_w))
            .enumerate()
            .for_each(|(w, (ca, cp))| {
                let (mut idx, mut x, mut next) = (vec![0; d], vec![0.0; d], vec![0.0; d]);
                let out_w = &outcome[w * lo.len * lo.n_u(m)..(w + 1) * lo.len * lo.n_u(m)];
                for e in 0..per_w {
                    let (off, u0) = (e % la.len, e / la.len);
                    idx.fill(0);
                    la.fill(off, &mut idx, &shape);
                    let mut rep = None;
                    'search: for f in 0..free_n {
                        let mut r = f;
                        for &b in free.iter().rev() {
                            idx[b] = r % shape[b];
                            r /= shape[b];
                        }
                        let us = if u_free { 0..m } else { u0..u0 + 1 };
                        for u in us {
                            let uo = if lo.control { u } else { 0 };
                            if out_w[uo * lo.len + lo.offset(&idx)] == 0 {
                                rep = Some(u);
                                break 'search;
                            }
                        }
                    }
                    // No state with these coordinates steps without exiting: the entry
                    // is never used.
                    let Some(u) = rep else { continue };
                    node_x(axes, &idx, &mut x);
                    if let Transition::Next = problem.step(&x, u, w, &mut next) {
                        let (c, tt) = axes[a].locate(next[a]);
                        ca[e] = next[a];
                        cp[e] = Located {
                            t: tt,
                            cell: c as u32,
                        };
                    }
                }
            });
        (ca, cp)
    }

    /// How many times building the table called `step` (at most; entries that no state can
    /// reach without exiting are skipped).
    pub fn step_calls(&self) -> usize {
        self.step_calls
    }

    /// Bytes held by the table.
    pub fn bytes(&self) -> usize {
        self.coord.iter().map(|c| c.len() * 24).sum::<usize>()
            + self.outcome.len() * 2
            + self.node_off.len() * 4
    }

    /// Index of `(k, u, w)` in the table of output `a` (`a = d`: the outcome).
    #[inline(always)]
    fn index(&self, a: usize, k: usize, u: usize, w: usize) -> usize {
        let l = &self.layouts[a];
        let u = if l.control { u } else { 0 };
        (w * l.n_u(self.m) + u) * l.len + self.node_off[k * (self.d + 1) + a] as usize
    }

    /// The outcome of `step(x_k, u, w)`, and if it is [`Transition::Next`] the successor in
    /// `next` (length `d`). Panics if `k`, `u` or `w` are out of range.
    pub fn successor(&self, k: usize, u: usize, w: usize, next: &mut [f64]) -> Transition {
        assert!(
            k < self.n && u < self.m && w < self.n_w,
            "index out of range"
        );
        match self.outcome[self.index(self.d, k, u, w)] {
            0 => {
                for (a, x) in next.iter_mut().enumerate().take(self.d) {
                    *x = self.coord[a][self.index(a, k, u, w)];
                }
                Transition::Next
            }
            r => Transition::Exit(self.reasons[r as usize - 1]),
        }
    }

    /// Like [`SuccessorTable::successor`], also writing each axis's cell and local
    /// coordinate of the successor ([`crate::grid::Axis::locate`]).
    pub(crate) fn successor_located(
        &self,
        k: usize,
        u: usize,
        w: usize,
        next: &mut [f64],
        cells: &mut [u32],
        ts: &mut [f64],
    ) -> Transition {
        let out = self.successor(k, u, w, next);
        if out == Transition::Next {
            for a in 0..self.d {
                let e = self.index(a, k, u, w);
                let p = self.pos[a][e];
                cells[a] = p.cell;
                ts[a] = p.t;
            }
        }
        out
    }

    /// Axis `a`'s part of the table for disturbance `w`.
    pub(crate) fn row_axis(&self, a: usize, w: usize) -> RowAxis<'_> {
        let l = &self.layouts[a];
        let per_w = l.len * l.n_u(self.m);
        RowAxis {
            pos: &self.pos[a][w * per_w..(w + 1) * per_w],
            len: l.len,
            control: l.control,
        }
    }

    /// The node part of the index of node `k`, per axis (`d + 1` entries; the last is the
    /// outcome's).
    #[inline(always)]
    pub(crate) fn node_offsets(&self, k: usize) -> &[u32] {
        &self.node_off[k * (self.d + 1)..(k + 1) * (self.d + 1)]
    }
}

/// A successor coordinate's cell and local coordinate on its axis (together: one load).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Located {
    pub(crate) t: f64,
    pub(crate) cell: u32,
}

/// One axis's table for one disturbance: cells and local coordinates at
/// `u * len + offset` (`u = 0` if it does not depend on the control).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowAxis<'t> {
    pub(crate) pos: &'t [Located],
    pub(crate) len: usize,
    pub(crate) control: bool,
}

/// Checks `problem`'s [`Problem::step_dependencies`] against `step` on every grid node,
/// control and disturbance: the tabulated outcome must equal `step`'s (same exit reason) and
/// every coordinate of a tabulated successor must equal `step`'s bit for bit. `Ok(())` also
/// when the problem declares nothing. The error names the first triple that disagrees.
pub fn check_step_dependencies<P: Problem>(problem: &P, grid: &Grid) -> Result<()> {
    let Some(table) = SuccessorTable::new(problem, grid)? else {
        return Ok(());
    };
    let (n, m, n_w, d) = (
        grid.n_nodes(),
        problem.n_controls(),
        problem.n_disturbances(),
        grid.dim(),
    );
    let bad = (0..n_w).into_par_iter().find_map_first(|w| {
        let (mut x, mut a, mut b) = (vec![0.0; d], vec![0.0; d], vec![0.0; d]);
        for k in 0..n {
            grid.node_into(k, &mut x);
            for u in 0..m {
                let direct = problem.step(&x, u, w, &mut a);
                let tabled = table.successor(k, u, w, &mut b);
                let what = if direct != tabled {
                    Some(format!(
                        "the outcome is {direct:?}, the table says {tabled:?}"
                    ))
                } else if direct == Transition::Next {
                    (0..d).find(|&c| a[c].to_bits() != b[c].to_bits()).map(|c| {
                        format!(
                            "successor coordinate {c} is {}, the table (from another state \
                             with the declared coordinates) says {}",
                            a[c], b[c]
                        )
                    })
                } else {
                    None
                };
                if let Some(what) = what {
                    return Some(format!("at node {k} (x = {x:?}), u = {u}, w = {w}: {what}"));
                }
            }
        }
        None
    });
    match bad {
        None => Ok(()),
        Some(s) => Err(Error::InvalidInput(format!(
            "the problem's step dependencies are not true: {s}"
        ))),
    }
}

/// `problem` with its step dependencies replaced ([`Problem::step_dependencies`] returns
/// `dependencies`), everything else passed through. With `None`
/// ([`Redeclared::undeclared`]) the solvers call `step` once per triple: for comparisons and
/// benchmarks.
#[derive(Debug, Clone)]
pub struct Redeclared<'a, P> {
    /// The problem.
    pub problem: &'a P,
    /// The declaration to report instead of the problem's.
    pub dependencies: Option<StepDependencies>,
}

impl<'a, P> Redeclared<'a, P> {
    /// `problem` with no declaration.
    pub fn undeclared(problem: &'a P) -> Self {
        Self {
            problem,
            dependencies: None,
        }
    }
}

impl<P: Problem> Problem for Redeclared<'_, P> {
    fn dim(&self) -> usize {
        self.problem.dim()
    }
    fn n_controls(&self) -> usize {
        self.problem.n_controls()
    }
    fn neutral_control(&self) -> usize {
        self.problem.neutral_control()
    }
    fn n_disturbances(&self) -> usize {
        self.problem.n_disturbances()
    }
    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> Transition {
        self.problem.step(x, u, w, next)
    }
    fn admissible(&self, x: &[f64], w: usize) -> bool {
        self.problem.admissible(x, w)
    }
    fn inadmissibility_reason(&self, x: &[f64], w: usize) -> ExitReason {
        self.problem.inadmissibility_reason(x, w)
    }
    fn reward(&self, x: &[f64], u: usize, w: usize) -> f64 {
        self.problem.reward(x, u, w)
    }
    fn admissibility_key(&self, w: usize) -> usize {
        self.problem.admissibility_key(w)
    }
    fn step_dependencies(&self) -> Option<StepDependencies> {
        self.dependencies.clone()
    }
}

/// The coordinates `x` of the grid node with multi-index `idx`.
fn node_x(axes: &[crate::grid::Axis], idx: &[usize], x: &mut [f64]) {
    for (a, xa) in x.iter_mut().enumerate() {
        *xa = axes[a].points()[idx[a]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Interpolation;
    use crate::solver::GaussSeidelPlan;
    use crate::test_problems::Synthetic;
    use proptest::prelude::*;

    fn synthetic() -> (Synthetic, Grid, crate::TransitionMatrix) {
        let p = Synthetic::new([7, 6, 21], 4, 3, 4, 3).unwrap();
        let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
        (p, g, c)
    }

    #[test]
    fn synthetic_declaration_is_true_and_small() {
        let (p, g, _) = synthetic();
        check_step_dependencies(&p, &g).unwrap();
        let t = SuccessorTable::for_plan(&p, &g).unwrap().unwrap();
        // (7 * 21 + 6 * 21 + 21 * 3 + 21 * 3) * 12 entries against 882 * 3 * 12 triples.
        assert_eq!(t.step_calls(), (7 * 21 + 6 * 21 + 21 * 3 + 21 * 3) * 12);
        assert!(t.step_calls() < g.n_nodes() * 3 * 12 / 5);
        // Undeclared: nothing to check, no table.
        check_step_dependencies(&Redeclared::undeclared(&p), &g).unwrap();
        assert!(
            SuccessorTable::new(&Redeclared::undeclared(&p), &g)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn wrong_declarations_are_caught() {
        let (p, g, _) = synthetic();
        let good = p.step_dependencies().unwrap();
        let mut wrongs = Vec::new();
        // s' does depend on p.
        let mut d = good.clone();
        d.successor[0] = Dependence::new(&[0], false);
        wrongs.push(d);
        // p' does depend on u.
        let mut d = good.clone();
        d.successor[2].control = false;
        wrongs.push(d);
        // The exit does depend on u.
        let mut d = good.clone();
        d.exit.control = false;
        wrongs.push(d);
        // The exit does depend on p.
        let mut d = good.clone();
        d.exit = Dependence::new(&[0], true);
        wrongs.push(d);
        for deps in wrongs {
            let q = Redeclared {
                problem: &p,
                dependencies: Some(deps.clone()),
            };
            let e = check_step_dependencies(&q, &g).unwrap_err().to_string();
            assert!(e.contains("not true"), "{deps:?}: {e}");
        }
        // A declaration that over-states dependencies is true.
        let mut d = good.clone();
        d.successor[1] = Dependence::new(&[0, 1, 2], true);
        let q = Redeclared {
            problem: &p,
            dependencies: Some(d),
        };
        check_step_dependencies(&q, &g).unwrap();
    }

    #[test]
    fn ill_formed_declarations_are_errors() {
        let (p, g, _) = synthetic();
        let good = p.step_dependencies().unwrap();
        let mut bad = Vec::new();
        let mut d = good.clone();
        d.successor.pop();
        bad.push(d);
        let mut d = good.clone();
        d.successor[0] = Dependence::new(&[0, 3], false);
        bad.push(d);
        let mut d = good.clone();
        d.exit = Dependence::new(&[2, 2], false);
        bad.push(d);
        for deps in bad {
            let q = Redeclared {
                problem: &p,
                dependencies: Some(deps),
            };
            assert!(SuccessorTable::new(&q, &g).is_err());
            assert!(check_step_dependencies(&q, &g).is_err());
        }
    }

    /// The Gauss-Seidel plan built from the table is the plan built from `step`: same
    /// monotone axes, sizes, closed states, and the same Jacobi sweep and policy to the bit
    /// (from a value without structure, so that any differing position would show).
    #[test]
    fn gauss_seidel_plan_is_the_same_from_tables() {
        let (p, g, c) = synthetic();
        let a = GaussSeidelPlan::new(&p, &g, &c, Interpolation::Linear).unwrap();
        let b = GaussSeidelPlan::new(&Redeclared::undeclared(&p), &g, &c, Interpolation::Linear)
            .unwrap();
        assert_eq!(a.monotone_axes(), b.monotone_axes());
        assert_eq!(a.plan_bytes(), b.plan_bytes());
        assert_eq!(a.r_min().to_bits(), b.r_min().to_bits());
        assert_eq!(a.closed_states(), b.closed_states());
        let size = g.n_nodes() * c.n_states();
        let v: Vec<f64> = (0..size)
            .map(|s| ((s * 7919) % 1009) as f64 * 0.37)
            .collect();
        let (mut oa, mut ob) = (vec![0.0; size], vec![0.0; size]);
        let (mut pa, mut pb) = (vec![0u32; size], vec![0u32; size]);
        let ra = a.jacobi(0.97, &v, &mut oa, Some((&mut pa, 1e-9)));
        let rb = b.jacobi(0.97, &v, &mut ob, Some((&mut pb, 1e-9)));
        assert_eq!(ra.to_bits(), rb.to_bits());
        assert!(oa.iter().zip(&ob).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(pa, pb);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        /// On random synthetic problems, the table answers like `step` on every triple.
        #[test]
        fn table_matches_step(s0 in 2usize..6, s1 in 2usize..5, s2 in 2usize..9,
                              loads in 1usize..4, bounds in 1usize..3, seed in 0u64..100) {
            let p = Synthetic::new([s0, s1, s2], loads, bounds, 2, seed).unwrap();
            let g = p.grid().unwrap();
            prop_assert!(check_step_dependencies(&p, &g).is_ok());
        }
    }
}
