//! Node-block elimination: one pass that solves, at each node, all `n_w` values `V(x_k, .)`
//! together given the other nodes (a local policy iteration, each policy evaluated by
//! [`solve_dominant`]). Optional ([`GaussSeidelPlan::set_node_blocks`]); fewer passes but
//! dearer ones.

use super::plan::{FULL, GaussSeidelPlan, NONE};
use super::view::{Part, View};

/// Work buffers of the node-block pass.
#[derive(Default)]
pub(super) struct BlockScratch {
    pub(super) b: Vec<f64>,
    pub(super) wk: Vec<f64>,
    pub(super) mat: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) pol: Vec<usize>,
    pub(super) vloc: Vec<f64>,
}

impl GaussSeidelPlan {
    /// One in-place pass over `nodes` that solves, at each node, the `n_w` values
    /// `V(x_k, .)` exactly given the values at all other nodes (node-block elimination of the
    /// self-loops: the weight every `(x_k, w_i, u)` puts back on node `k`, for every `w_j`).
    /// The local problem is a small Markov decision process over `w`; it is solved by policy
    /// iteration from the greedy policy of the current values, each policy evaluated by
    /// Gaussian elimination (the local matrix `I - A` is strictly diagonally dominant when
    /// every row leaks; a node where it is not falls back to scalar self-loop removal).
    /// Returns the largest change.
    pub(super) fn pass_block(
        &self,
        nodes: &[u32],
        delta: f64,
        part: &mut Part<'_>,
        scratch: &mut BlockScratch,
    ) -> f64 {
        let (nw, m) = (self.n_w, self.m);
        let mut residual: f64 = 0.0;
        scratch.b.resize(nw * m, 0.0);
        scratch.wk.resize(nw * m, 0.0);
        scratch.mat.resize(nw * nw, 0.0);
        scratch.rhs.resize(nw, 0.0);
        scratch.pol.resize(nw, 0);
        scratch.vloc.resize(nw, 0.0);
        for &k in nodes {
            let k = k as usize;
            let base = k * nw;
            let local = (k - part.lo) * nw;
            let view = part.view();
            let any_self = self.node_terms(k, delta, &view, scratch);
            let BlockScratch { b, vloc, .. } = &mut *scratch;
            vloc.copy_from_slice(view.v_row(k));
            if any_self {
                self.solve_node(k, delta, &view, scratch);
            } else {
                for i in 0..nw {
                    if self.state_ok[base + i] {
                        let mut best = f64::NEG_INFINITY;
                        for u in 0..m {
                            best = best.max(b[i * m + u]);
                        }
                        vloc[i] = best;
                    }
                }
            }
            let vloc = &scratch.vloc;
            for i in 0..nw {
                let d = vloc[i] - part.v[local + i];
                if d.is_nan() {
                    return f64::NAN;
                }
                residual = residual.max(d.abs());
                part.v[local + i] = vloc[i];
            }
            self.resum_at(&[k as u32], part.v, part.ev, part.lo);
        }
        residual
    }

    /// Step 1 of a node block: for every `(w_i, u)` at node `k`, the backup's terms from the
    /// other nodes (`b`) and the weight it puts back on node `k` (`wk`, times `delta`).
    /// Returns whether any weight is on node `k`.
    fn node_terms(&self, k: usize, delta: f64, view: &View<'_>, s: &mut BlockScratch) -> bool {
        let (nw, m) = (self.n_w, self.m);
        let base = k * nw;
        let (b, wk) = (&mut s.b, &mut s.wk);
        let mut any_self = false;
        for i in 0..nw {
            if !self.state_ok[base + i] {
                continue;
            }
            for u in 0..m {
                let e = (base + i) * m + u;
                let r = self.reward[e];
                let mk = self.mask[e];
                let iu = i * m + u;
                if mk == NONE {
                    b[iu] = r;
                    wk[iu] = 0.0;
                    continue;
                }
                let aw = self.axis_weights(e);
                let mut sum = 0.0;
                let mut self_w = 0.0;
                if mk == FULL {
                    self.for_corners(&aw, |c, w| {
                        if c == k {
                            self_w = w;
                        } else {
                            sum += w * view.ev(c, i);
                        }
                    });
                } else {
                    let list = &self.partial[(mk - 2) as usize];
                    self.for_corners(&aw, |c, w| {
                        if c == k {
                            self_w = w;
                        } else {
                            let vc = view.v_row(c);
                            let mut s = 0.0;
                            for &(j, p) in list {
                                s += p * vc[j as usize];
                            }
                            sum += w * s;
                        }
                    });
                }
                b[iu] = r + delta * sum;
                wk[iu] = delta * self_w;
                any_self |= self_w > 0.0;
            }
        }
        any_self
    }

    /// The local backup of `(w_i, u)` at the node with flat base `base` from the local
    /// values `vl`, given the terms of [`Self::node_terms`].
    fn local_q(&self, base: usize, b: &[f64], wk: &[f64], vl: &[f64], i: usize, u: usize) -> f64 {
        let m = self.m;
        let iu = i * m + u;
        let a = wk[iu];
        if a == 0.0 {
            return b[iu];
        }
        let e = (base + i) * m + u;
        let mk = self.mask[e];
        let mut s = 0.0;
        if mk == FULL {
            for &(j, p) in &self.rows[i] {
                s += p * vl[j as usize];
            }
        } else {
            for &(j, p) in &self.partial[(mk - 2) as usize] {
                s += p * vl[j as usize];
            }
        }
        b[iu] + a * s
    }

    /// Step 2 of a node block: the local policy iteration from the greedy policy of the
    /// current values `vloc`, leaving the node's new values in `vloc` (with the scalar
    /// self-loop removal where the local matrix is not dominant or 50 steps do not settle).
    fn solve_node(&self, k: usize, delta: f64, view: &View<'_>, s: &mut BlockScratch) {
        let (nw, m) = (self.n_w, self.m);
        let base = k * nw;
        let BlockScratch {
            b,
            wk,
            mat,
            rhs,
            pol,
            vloc,
        } = s;
        let q = |vl: &[f64], i: usize, u: usize| self.local_q(base, b, wk, vl, i, u);
        for i in 0..nw {
            if self.state_ok[base + i] {
                let mut best = (f64::NEG_INFINITY, 0);
                for u in 0..m {
                    let x = q(vloc, i, u);
                    if x > best.0 {
                        best = (x, u);
                    }
                }
                pol[i] = best.1;
            }
        }
        for _ in 0..50 {
            self.local_system(base, b, wk, pol, mat, rhs);
            if !solve_dominant(mat, rhs, nw) {
                break;
            }
            // rhs now holds the policy's local value; improve the policy.
            let mut changed = false;
            for i in 0..nw {
                if !self.state_ok[base + i] {
                    continue;
                }
                let cur = q(rhs, i, pol[i]);
                let tol = 1e-13 * cur.abs().max(1.0);
                let mut best = (cur + tol, pol[i]);
                for u in 0..m {
                    let x = q(rhs, i, u);
                    if x > best.0 {
                        best = (x, u);
                    }
                }
                if best.1 != pol[i] {
                    pol[i] = best.1;
                    changed = true;
                }
            }
            vloc.copy_from_slice(rhs);
            if !changed {
                return;
            }
        }
        // Fallback: scalar self-loop removal, state by state.
        vloc.copy_from_slice(view.v_row(k));
        for i in 0..nw {
            if !self.state_ok[base + i] {
                continue;
            }
            let mut best = f64::NEG_INFINITY;
            for u in 0..m {
                best = best.max(self.q(k, i, u, delta, view));
            }
            vloc[i] = best;
        }
    }

    /// The local system `(I - A_pol) x = b_pol` of policy `pol` at the node with flat base
    /// `base`, into `mat` and `rhs`.
    fn local_system(
        &self,
        base: usize,
        b: &[f64],
        wk: &[f64],
        pol: &[usize],
        mat: &mut [f64],
        rhs: &mut [f64],
    ) {
        let (nw, m) = (self.n_w, self.m);
        mat.fill(0.0);
        for i in 0..nw {
            mat[i * nw + i] = 1.0;
            if !self.state_ok[base + i] {
                rhs[i] = 0.0;
                continue;
            }
            let iu = i * m + pol[i];
            rhs[i] = b[iu];
            let a = wk[iu];
            if a == 0.0 {
                continue;
            }
            let mk = self.mask[(base + i) * m + pol[i]];
            let list: &[(u32, f64)] = if mk == FULL {
                &self.rows[i]
            } else {
                &self.partial[(mk - 2) as usize]
            };
            for &(j, p) in list {
                mat[i * nw + j as usize] -= a * p;
            }
        }
    }
}

/// Solves `mat x = rhs` in place (`rhs` becomes `x`) by Gaussian elimination without
/// pivoting, skipping zero multipliers; returns false if a pivot is not positive enough
/// (the matrix is then not strictly diagonally dominant with a positive diagonal).
pub(super) fn solve_dominant(mat: &mut [f64], rhs: &mut [f64], n: usize) -> bool {
    for p in 0..n {
        let piv = mat[p * n + p];
        if piv.is_nan() || piv <= 1e-12 {
            return false;
        }
        let (top, bottom) = mat.split_at_mut((p + 1) * n);
        let prow = &top[p * n..];
        for i in p + 1..n {
            let row = &mut bottom[(i - p - 1) * n..(i - p) * n];
            let f = row[p];
            if f != 0.0 {
                let f = f / piv;
                row[p] = 0.0;
                for (a, &c) in row[p + 1..].iter_mut().zip(&prow[p + 1..]) {
                    *a -= f * c;
                }
                rhs[i] -= f * rhs[p];
            }
        }
    }
    for p in (0..n).rev() {
        let mut s = rhs[p];
        for j in p + 1..n {
            s -= mat[p * n + j] * rhs[j];
        }
        rhs[p] = s / mat[p * n + p];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_dominant_system() {
        // x = (1, 2, 3).
        let mut mat = vec![4.0, -1.0, 0.0, -1.0, 4.0, -1.0, 0.0, -1.0, 4.0];
        let mut rhs = vec![2.0, 4.0, 10.0];
        assert!(solve_dominant(&mut mat, &mut rhs, 3));
        for (x, want) in rhs.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - want).abs() < 1e-14, "{rhs:?}");
        }
        // Not symmetric, zero multipliers skipped: x = (0.5, -1, 2).
        let mut mat = vec![2.0, 0.0, 0.5, -0.5, 3.0, 0.0, 0.0, 1.0, 5.0];
        let mut rhs = vec![2.0, -3.25, 9.0];
        assert!(solve_dominant(&mut mat, &mut rhs, 3));
        for (x, want) in rhs.iter().zip([0.5, -1.0, 2.0]) {
            assert!((x - want).abs() < 1e-14, "{rhs:?}");
        }
    }

    #[test]
    fn refuses_singular_and_non_dominant_systems() {
        let mut mat = vec![1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let mut rhs = vec![1.0; 3];
        assert!(!solve_dominant(&mut mat, &mut rhs, 3));
        let mut mat = vec![-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert!(!solve_dominant(&mut mat, &mut [1.0; 3], 3));
        let mut mat = vec![1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert!(!solve_dominant(&mut mat, &mut [1.0; 3], 3));
        let mut mat = vec![f64::NAN, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert!(!solve_dominant(&mut mat, &mut [1.0; 3], 3));
    }
}
