//! Stencil geometry of the plan: the per-axis interpolation weights at a successor and the
//! enumeration of the stencil nodes with nonzero weight (specialized for linear interpolation
//! in three dimensions, the common case).

use super::plan::GaussSeidelPlan;
use crate::grid::{Interpolation, MAX_DIM};

/// Per-axis interpolation weights at a successor.
#[derive(Clone, Copy)]
pub(super) struct AxisWeights {
    pub(super) start: [usize; MAX_DIM],
    pub(super) width: [usize; MAX_DIM],
    pub(super) w: [[f64; 4]; MAX_DIM],
}

impl GaussSeidelPlan {
    #[inline]
    pub(super) fn axis_weights(&self, e: usize) -> AxisWeights {
        let d = self.d;
        let mut aw = AxisWeights {
            start: [0; MAX_DIM],
            width: [0; MAX_DIM],
            w: [[0.0; 4]; MAX_DIM],
        };
        let cells = &self.cells[e * d..(e + 1) * d];
        let ts = &self.ts[e * d..(e + 1) * d];
        for a in 0..d {
            match self.kind {
                Interpolation::Linear => {
                    aw.start[a] = cells[a] as usize;
                    aw.width[a] = 2;
                    aw.w[a] = [1.0 - ts[a], ts[a], 0.0, 0.0];
                }
                Interpolation::Cubic => {
                    let (s, wd, w) =
                        self.grid.axes()[a].weights(cells[a] as usize, ts[a], self.kind);
                    aw.start[a] = s;
                    aw.width[a] = wd;
                    aw.w[a] = w;
                }
            }
        }
        aw
    }

    /// [`Self::for_corners`] of the successor of triple `e` (the same weights, computed
    /// directly for linear interpolation in three dimensions).
    #[inline(always)]
    pub(super) fn for_corners_at(&self, e: usize, f: impl FnMut(usize, f64)) {
        if !self.lin3 {
            return self.for_corners(&self.axis_weights(e), f);
        }
        let (s0, s1) = (self.strides[0], self.strides[1]);
        let c = &self.cells[e * 3..e * 3 + 3];
        let t = &self.ts[e * 3..e * 3 + 3];
        let base = c[0] as usize * s0 + c[1] as usize * s1 + c[2] as usize;
        self.lin3_corners(base, [0, 1, 2].map(|a| [1.0 - t[a], t[a]]), f);
    }

    /// Calls `f(node, weight)` for the nonzero products of the axis weights `w` of linear
    /// interpolation in three dimensions at the cell whose first node is `base`.
    #[inline(always)]
    pub(super) fn lin3_corners(
        &self,
        base: usize,
        w: [[f64; 2]; 3],
        mut f: impl FnMut(usize, f64),
    ) {
        let (s0, s1) = (self.strides[0], self.strides[1]);
        for b0 in 0..2 {
            let w0 = w[0][b0];
            if w0 == 0.0 {
                continue;
            }
            for b1 in 0..2 {
                let w01 = w0 * w[1][b1];
                if w01 == 0.0 {
                    continue;
                }
                let o = base + b0 * s0 + b1 * s1;
                for b2 in 0..2 {
                    let w = w01 * w[2][b2];
                    if w != 0.0 {
                        f(o + b2, w);
                    }
                }
            }
        }
    }

    /// Calls `f(node, weight)` for every stencil node with a nonzero weight.
    #[inline]
    pub(super) fn for_corners(&self, aw: &AxisWeights, mut f: impl FnMut(usize, f64)) {
        let d = self.d;
        if self.kind == Interpolation::Linear && d == 3 {
            let (s0, s1) = (self.strides[0], self.strides[1]);
            let base = aw.start[0] * s0 + aw.start[1] * s1 + aw.start[2];
            return self.lin3_corners(base, [0, 1, 2].map(|a| [aw.w[a][0], aw.w[a][1]]), f);
        }
        let mut idx = [0usize; MAX_DIM];
        loop {
            let mut w = 1.0;
            let mut node = 0;
            for a in 0..d {
                w *= aw.w[a][idx[a]];
                node += (aw.start[a] + idx[a]) * self.strides[a];
            }
            if w != 0.0 {
                f(node, w);
            }
            let mut a = d;
            loop {
                if a == 0 {
                    return;
                }
                a -= 1;
                idx[a] += 1;
                if idx[a] < aw.width[a] {
                    break;
                }
                idx[a] = 0;
            }
        }
    }
}
