//! The backups of one state: the expectation sums `EV_i = sum_j p_ij V(., w_j)`, the parts of
//! an expectation (reward, sum over the stencil, weight on the state itself) and the backup
//! with the self-loop removed analytically, `Q = (r + delta R) / (1 - delta s)`.

use super::evaluation::EvalRecord;
use super::plan::{FULL, GaussSeidelPlan, NONE};
use super::view::View;

/// What one in-place pass does at each state.
pub(crate) enum Backup<'p> {
    /// The Bellman backup `max_u Q` (Gauss-Seidel value iteration).
    Max,
    /// `max_u Q`, recording the maximizing control per state (node-major) in the slice
    /// (policy improvement of [`super::policy_iteration`]) and its compiled evaluation
    /// backup in the records (`[slot][w]`, slot: the node's position in the forward order).
    Improve(&'p mut [u32], &'p mut [EvalRecord]),
    /// `Q` of the given control per state (node-major): policy evaluation, by the compiled
    /// records where they are compiled.
    Evaluate(&'p [u32], &'p [EvalRecord]),
}

impl GaussSeidelPlan {
    /// `EV_i(k) = sum_j p_ij V(k, w_j)` for the given nodes, on node-major slices `v`, `ev`
    /// that start at node `lo`.
    pub(super) fn resum_at(&self, nodes: &[u32], v: &[f64], ev: &mut [f64], lo: usize) {
        let nw = self.n_w;
        for &k in nodes {
            let k = k as usize - lo;
            let vk = &v[k * nw..(k + 1) * nw];
            for (i, row) in self.rows.iter().enumerate() {
                let mut s = 0.0;
                for &(j, p) in row {
                    s += p * vk[j as usize];
                }
                ev[k * nw + i] = s;
            }
        }
    }

    /// The backup of `(x_k, w_i)` under control `u` with the self-loop removed, from the
    /// current node-major values `v` and expectations `ev`.
    #[inline]
    pub(super) fn q(&self, k: usize, i: usize, u: usize, delta: f64, view: &View<'_>) -> f64 {
        let (r, sum, self_w) = self.parts(k, i, u, view);
        let a = delta * self_w;
        if self_w > 0.0 && a < 1.0 {
            (r + delta * (sum - self_w * view.own(k, i))) / (1.0 - a)
        } else {
            r + delta * sum
        }
    }

    /// The plain backup `r + delta * sum_j p_ij F(x', w_j)` of `(x_k, w_i)` under `u` (no
    /// self-loop removal: one application of the Bellman operator's term).
    #[inline]
    pub(super) fn q_plain(&self, k: usize, i: usize, u: usize, delta: f64, view: &View<'_>) -> f64 {
        let (r, sum, _) = self.parts(k, i, u, view);
        r + delta * sum
    }

    /// `(r, sum, s)` of `(x_k, w_i, u)`: the reward, the expected next value
    /// `sum_j p_ij F(x', w_j)` over the admissible `w_j` (from the values and expectations of
    /// `view`), and the weight `s` that this expectation puts on the state itself.
    #[inline(always)]
    pub(super) fn parts(&self, k: usize, i: usize, u: usize, view: &View<'_>) -> (f64, f64, f64) {
        let nw = self.n_w;
        let e = (k * nw + i) * self.m + u;
        let r = self.reward[e];
        let mk = self.mask[e];
        if mk == NONE {
            return (r, 0.0, 0.0);
        }
        if mk == FULL && self.lin3 {
            let (sum, self_w) = self.parts_lin3(k, i, e, view);
            return (r, sum, self_w);
        }
        let mut sum = 0.0;
        let mut self_w = 0.0;
        if mk == FULL {
            self.for_corners_at(e, |c, w| {
                sum += w * view.ev(c, i);
                if c == k {
                    self_w = w;
                }
            });
            self_w *= self.p_self[i];
        } else {
            let list = &self.partial[(mk - 2) as usize];
            self.for_corners_at(e, |c, w| {
                let vc = view.v_row(c);
                let mut s = 0.0;
                for &(j, p) in list {
                    s += p * vc[j as usize];
                }
                sum += w * s;
                if c == k {
                    self_w = w;
                }
            });
            self_w *= self.partial_self[(mk - 2) as usize];
        }
        (r, sum, self_w)
    }

    /// [`Self::parts`] for a full mask, linear interpolation in three dimensions (the common
    /// case, without the generic per-axis weights): `(sum, s)`.
    /// The four corners of each axis-0 plane lie in one part of the split (it cuts between
    /// planes), so each plane's expectations come from one slice.
    #[inline(always)]
    pub(super) fn parts_lin3(&self, k: usize, i: usize, e: usize, view: &View<'_>) -> (f64, f64) {
        let nw = self.n_w;
        let (s0, s1) = (self.strides[0], self.strides[1]);
        let c = &self.cells[e * 3..e * 3 + 3];
        let t = &self.ts[e * 3..e * 3 + 3];
        let base = c[0] as usize * s0 + c[1] as usize * s1 + c[2] as usize;
        let (t0, t1, t2) = (t[0], t[1], t[2]);
        let (p0, o0) = view.ev_plane(base);
        let (p1, o1) = view.ev_plane(base + s0);
        let f0 = |node: usize| p0[(node - o0) * nw + i];
        let f1 = |node: usize| p1[(node - o1) * nw + i];
        let l0 = |node: usize| (1.0 - t2) * f0(node) + t2 * f0(node + 1);
        let l1 = |node: usize| (1.0 - t2) * f1(node) + t2 * f1(node + 1);
        let a = (1.0 - t1) * l0(base) + t1 * l0(base + s1);
        let b = (1.0 - t1) * l1(base + s0) + t1 * l1(base + s0 + s1);
        let sum = (1.0 - t0) * a + t0 * b;
        // Weight of node k among the corners (0 if it is not one).
        let mut self_w = 0.0;
        if k >= base {
            let off = k - base;
            let (b0, rem) = if off >= s0 { (1, off - s0) } else { (0, off) };
            let (b1, b2) = if rem >= s1 { (1, rem - s1) } else { (0, rem) };
            if b2 <= 1 && b0 * s0 + b1 * s1 + b2 == off {
                let w0 = if b0 == 1 { t0 } else { 1.0 - t0 };
                let w1 = if b1 == 1 { t1 } else { 1.0 - t1 };
                let w2 = if b2 == 1 { t2 } else { 1.0 - t2 };
                self_w = w0 * w1 * w2 * self.p_self[i];
            }
        }
        (sum, self_w)
    }
}
