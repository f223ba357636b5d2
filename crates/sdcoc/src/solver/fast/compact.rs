//! Compact stencils of the fast operator ([`super::Stencils::Compact`]): three-dimensional
//! grids, linear interpolation, and successors whose first two coordinates do not depend on
//! the control (the sUAV's `SOC'` and `M_FR'`; [`crate::problem::Problem::step_dependencies`]).
//!
//! Per admissible node of a row the local coordinates on the first two axes are stored once
//! (16 bytes), per triple whose successor counts only the offset of its stencil's first
//! corner in the grid (4 bytes) and its local coordinate on the last axis (8 bytes): 12 bytes
//! instead of the 36 of [`super::Stencils::Stored`]. The interpolation is
//! [`crate::grid::eval_linear`]'s for `d = 3`, the same operations in the same order, so the
//! sweep is the stored sweep to the bit (tested).

use super::RowPlan;
use crate::grid::Grid;

/// The compact stencils of one row `w_i`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CompactRow {
    /// Per admissible node (in node order): the local coordinates on axes 0 and 1.
    node_t: Vec<[f64; 2]>,
    /// Per triple with a non-empty mask (in `(k, u)` order): the flat index of the stencil's
    /// lowest corner.
    offset: Vec<u32>,
    /// Per triple with a non-empty mask: the local coordinate on axis 2.
    t2: Vec<f64>,
}

impl CompactRow {
    /// The compact form of `plan`'s stored stencils on `grid`, or `None` where it does not
    /// apply: the grid is not three-dimensional, or two controls of one node reach different
    /// cells or local coordinates (to the bit) on axis 0 or 1.
    pub(crate) fn from_stored(plan: &RowPlan, grid: &Grid, m: usize) -> Option<Self> {
        if grid.dim() != 3 {
            return None;
        }
        let (s0, s1) = (grid.strides()[0], grid.strides()[1]);
        let (cells, ts) = (&plan.cells, &plan.ts);
        let n_ok = plan.node_ok.iter().filter(|&&ok| ok).count();
        let counted = cells.len() / 3;
        let mut row = CompactRow {
            node_t: Vec::with_capacity(n_ok),
            offset: Vec::with_capacity(counted),
            t2: Vec::with_capacity(counted),
        };
        let mut pos = 0usize;
        for (k, _) in plan.node_ok.iter().enumerate().filter(|(_, ok)| **ok) {
            let mut first: Option<([u32; 2], [u64; 2])> = None;
            for u in 0..m {
                if plan.mask_id[k * m + u] == 0 {
                    continue;
                }
                let (c, t) = (&cells[3 * pos..3 * pos + 3], &ts[3 * pos..3 * pos + 3]);
                pos += 1;
                let key = ([c[0], c[1]], [t[0].to_bits(), t[1].to_bits()]);
                match first {
                    None => first = Some(key),
                    Some(f) if f != key => return None,
                    Some(_) => {}
                }
                let offset = c[0] as usize * s0 + c[1] as usize * s1 + c[2] as usize;
                row.offset.push(u32::try_from(offset).ok()?);
                row.t2.push(t[2]);
            }
            row.node_t
                .push(first.map_or([0.0; 2], |(_, t)| t.map(f64::from_bits)));
        }
        Some(row)
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.node_t.len() * 16 + self.offset.len() * 4 + self.t2.len() * 8
    }
}

/// [`super::Positions`] of a [`CompactRow`]: the node's coordinates on axes 0 and 1 when the
/// node is entered, the triple's offset and last coordinate when a control is selected.
pub(super) struct Compact<'p> {
    row: &'p CompactRow,
    s0: usize,
    s1: usize,
    /// Index of the current node among the row's admissible nodes (`usize::MAX` before the
    /// first).
    node: usize,
    t0: f64,
    t1: f64,
    t2: f64,
    k: usize,
}

impl<'p> Compact<'p> {
    pub(super) fn new(row: &'p CompactRow, grid: &Grid) -> Self {
        Self {
            row,
            s0: grid.strides()[0],
            s1: grid.strides()[1],
            node: usize::MAX,
            t0: 0.0,
            t1: 0.0,
            t2: 0.0,
            k: 0,
        }
    }
}

impl super::Positions for Compact<'_> {
    #[inline(always)]
    fn node(&mut self, _k: usize) {
        self.node = self.node.wrapping_add(1);
        [self.t0, self.t1] = self.row.node_t[self.node];
    }
    #[inline(always)]
    fn select(&mut self, _u: usize, pos: usize) {
        self.k = self.row.offset[pos] as usize;
        self.t2 = self.row.t2[pos];
    }
    #[inline(always)]
    fn eval<F: Fn(&[u32], &[f64], &[f64]) -> f64>(&self, _general: &F, values: &[f64]) -> f64 {
        // `eval_linear` for d = 3, operation for operation.
        let (s0, s1, k) = (self.s0, self.s1, self.k);
        let (t0, t1, t2) = (self.t0, self.t1, self.t2);
        let v = &values[k..k + s0 + s1 + 2];
        let l = |k: usize| (1.0 - t2) * v[k] + t2 * v[k + 1];
        let a = (1.0 - t1) * l(0) + t1 * l(s1);
        let b = (1.0 - t1) * l(s0) + t1 * l(s0 + s1);
        (1.0 - t0) * a + t0 * b
    }
}
