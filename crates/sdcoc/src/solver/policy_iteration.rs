//! Modified policy iteration along the drift: the fixed point of plain value iteration
//! (paper Section 4, `V = max_u {r + delta sum_j p_ij F(f(x, u, w_i), w_j)}`), reached by
//! alternating policy improvement and inexact policy evaluation, layer by layer.
//!
//! It runs on the plan of [`super::gauss_seidel`] and inherits its structure: the fuel axis is
//! monotone, so the layers of that axis are solved one after the other, from the end the drift
//! goes toward (each layer's successors lie in it and in the layers already solved). Per layer:
//!
//! 1. **Improvement**: one in-place pass of the max backup (self-loop removed), which records
//!    the maximizing control of every state. If no value changes by more than `epsilon`, the
//!    layer is done (the stopping rule of Gauss-Seidel, so both methods stop at the same
//!    accuracy).
//! 2. **Evaluation** of that policy: in-place passes of the linear backup of the one chosen
//!    control, `Q = (r + delta R) / (1 - delta s)` with the self-loop weight `s` removed
//!    analytically (`R` the rest of the expectation), alternating direction, each forward +
//!    backward pair accelerated by Anderson mixing ([`ANDERSON_DEPTH`]; for a fixed policy
//!    the pair is an affine map, and Anderson mixing is then a Krylov method), until a pass
//!    changes no value by more than `max(theta * change of the improvement, epsilon / 2)`
//!    ([`EVALUATION_FRACTION`] is `theta`). The transition matrix is never formed: each pass
//!    interpolates the expectation `EV_i = sum_j p_ij V(., w_j)`, kept up to date per node.
//!    The improvement pass compiles, per state, the chosen control's backup into one
//!    record (a constant that folds in the reward and the finished layers, the weights of
//!    the stencil nodes inside the layer, and the self-loop factor); evaluation passes read
//!    those records instead of the plan of every control.
//!
//! An evaluation pass evaluates one control instead of every control, so it costs about a
//! third to a half of a Gauss-Seidel pass, and the policy settles after a few improvements
//! per layer. At `delta = 1` no discount is needed: the infinite-value check and the certified
//! bounds of [`super::bounds`] are the same as for Gauss-Seidel (the solver runs both).
//!
//! **When it wins:** whenever Gauss-Seidel does (slow drift, `delta` near or equal to 1), by
//! the ratio of pass costs; the policy changes rarely once the values are close, so most
//! passes are cheap evaluations. It does not help where the number of passes, not their cost,
//! dominates and the policy keeps changing (then it degrades to Gauss-Seidel plus a small
//! overhead). Its passes use the two fixed parts per layer of Gauss-Seidel (two threads);
//! results do not depend on the number of threads.

use super::gauss_seidel::{GaussSeidelOutcome, GaussSeidelPlan, Improvement, LayerSettings};
use crate::Result;

/// `theta`: an evaluation runs until a pass changes no value by more than `theta` times the
/// change of the improvement pass before it (and at least to `epsilon / 2`).
pub const EVALUATION_FRACTION: f64 = 0.05;

/// What [`solve`] returns besides the value.
#[derive(Debug, Clone)]
pub struct PolicyIterationOutcome {
    /// Value (node-major inside the solver, see [`GaussSeidelPlan::solve_policy_iteration`]
    /// for the public layout), residuals of every pass, sweeps, whether it converged.
    pub passes: GaussSeidelOutcome,
    /// Improvement passes (the others evaluate a fixed policy).
    pub improvements: usize,
}

/// Runs modified policy iteration on the node-major value `v` (updated in place); `guess`:
/// start each layer from the layers below. The outcome's `passes.value` is empty.
pub(super) fn solve(
    plan: &GaussSeidelPlan,
    settings: LayerSettings,
    v: &mut [f64],
    on_pass: impl FnMut(usize, f64),
) -> Result<PolicyIterationOutcome> {
    let mut policy = vec![0u32; v.len()];
    let tolerance = |change: f64, eps: f64| (EVALUATION_FRACTION * change).max(0.5 * eps);
    let mut imp = Improvement {
        policy: &mut policy,
        tolerance: &tolerance,
        improvements: 0,
        anderson: Anderson::default(),
        fixed: false,
    };
    let passes = plan.solve_layers(settings, v, Some(&mut imp), on_pass)?;
    Ok(PolicyIterationOutcome {
        improvements: imp.improvements,
        passes,
    })
}

impl GaussSeidelPlan {
    /// Modified policy iteration (see [`self`](super::policy_iteration)) from `v0`
    /// (`[w][node]`, or zero): the value (`[w][node]`), the change of every pass, the work in
    /// full-grid sweep equivalents, and the number of improvement passes. `on_pass(pass,
    /// change)` is called after each pass; stops after `max_passes` passes in total.
    ///
    /// ```
    /// use sdcoc::grid::Interpolation;
    /// use sdcoc::solver::GaussSeidelPlan;
    /// use sdcoc::test_problems::RandomWalk;
    /// let rw = RandomWalk::new(8).unwrap();
    /// let plan =
    ///     GaussSeidelPlan::new(&rw, &rw.grid(), &rw.chain(), Interpolation::Linear).unwrap();
    /// let out = plan.solve_policy_iteration(1.0, 1e-12, 100_000, None, |_, _| {}).unwrap();
    /// assert!(out.passes.converged);
    /// // averaged over the first step's direction, V(k) = k (N - k)
    /// let n = rw.grid().n_nodes();
    /// let v3 = 0.5 * (out.passes.value[3] + out.passes.value[n + 3]);
    /// assert!((v3 - 15.0).abs() < 1e-8);
    /// ```
    pub fn solve_policy_iteration(
        &self,
        delta: f64,
        epsilon: f64,
        max_passes: usize,
        v0: Option<&[f64]>,
        on_pass: impl FnMut(usize, f64),
    ) -> Result<PolicyIterationOutcome> {
        let mut v = self.start_node_major(v0)?;
        let settings = LayerSettings::new(delta, epsilon, max_passes, v0.is_none());
        let mut out = solve(self, settings, &mut v, on_pass)?;
        out.passes.value = self.to_w_major(&v);
        Ok(out)
    }

    /// The value of a fixed policy (`[w][node]`, e.g. [`crate::Solution::policy`]; entries at
    /// inadmissible states are ignored): solves `V = r_pi + delta P_pi V` layer by layer with
    /// the evaluation passes of policy iteration (self-loop removed, Anderson mixing), each
    /// layer until a pass changes no value by more than `epsilon`, starting from `v0`
    /// (`[w][node]`, or zero). At `delta = 1` the policy must exit with probability one
    /// (else the passes do not converge and the cap `max_passes` ends them).
    ///
    /// ```
    /// use sdcoc::grid::Interpolation;
    /// use sdcoc::solver::GaussSeidelPlan;
    /// use sdcoc::test_problems::RandomWalk;
    /// let rw = RandomWalk::new(8).unwrap();
    /// let plan =
    ///     GaussSeidelPlan::new(&rw, &rw.grid(), &rw.chain(), Interpolation::Linear).unwrap();
    /// let policy = vec![0; 2 * rw.grid().n_nodes()]; // the only control
    /// let out = plan.evaluate_policy(&policy, 1.0, 1e-12, 100_000, None).unwrap();
    /// assert!(out.converged);
    /// let n = rw.grid().n_nodes();
    /// assert!((0.5 * (out.value[3] + out.value[n + 3]) - 15.0).abs() < 1e-8);
    /// ```
    pub fn evaluate_policy(
        &self,
        policy: &[u32],
        delta: f64,
        epsilon: f64,
        max_passes: usize,
        v0: Option<&[f64]>,
    ) -> Result<GaussSeidelOutcome> {
        let mut v = self.start_node_major(v0)?;
        let mut pol = self.policy_node_major(policy)?;
        let mut imp = Improvement {
            policy: &mut pol,
            tolerance: &|_, eps| eps,
            improvements: 0,
            anderson: Anderson::default(),
            fixed: true,
        };
        let settings = LayerSettings::new(delta, epsilon, max_passes, v0.is_none());
        let mut out = self.solve_layers(settings, &mut v, Some(&mut imp), |_, _| {})?;
        out.value = self.to_w_major(&v);
        Ok(out)
    }
}

/// Depth of the Anderson acceleration of an evaluation: the number of earlier differences
/// the least-squares mixing uses.
pub const ANDERSON_DEPTH: usize = 5;

/// Anderson acceleration (type II) of the fixed-point iteration `x -> G(x)` of one policy
/// evaluation on one layer, `G` being a forward and a backward evaluation pass. For an affine
/// `G` (a fixed policy) it is a Krylov method (equivalent to GMRES with full memory):
/// `x+ = G(x) - dG gamma`, `gamma = argmin |f - dF gamma|_2`, `f = G(x) - x`, `dF`, `dG` the
/// differences of the last [`ANDERSON_DEPTH`] residuals and images. The stopping rule does not
/// depend on it (it is a pass's change, and the bounds are certified afterwards).
#[derive(Debug, Default)]
pub(super) struct Anderson {
    /// Last residual `f` and image `g` (valid when `has_last`).
    last_f: Vec<f64>,
    last_g: Vec<f64>,
    has_last: bool,
    /// Differences `(dF, dG)`, oldest first.
    diffs: std::collections::VecDeque<(Vec<f64>, Vec<f64>)>,
    /// `dF_p . dF_q` for the differences held (row `p`, column `q`), kept up to date as
    /// differences come and go (each product is computed once).
    gram: std::collections::VecDeque<Vec<f64>>,
    /// Buffers of dropped differences, for reuse.
    spare: Vec<(Vec<f64>, Vec<f64>)>,
    /// Work buffer: the current residual.
    f: Vec<f64>,
    /// `|f|_2` of the last step (a growth restarts the memory).
    last_norm: f64,
}

impl Anderson {
    /// Forgets the history (a new policy or layer).
    pub(super) fn reset(&mut self) {
        self.has_last = false;
        self.spare.extend(self.diffs.drain(..));
        self.gram.clear();
    }

    /// Given the iterate `x` and its image `g = G(x)`, writes the next iterate into `g`.
    pub(super) fn step(&mut self, x: &[f64], g: &mut [f64]) {
        let mut f = std::mem::take(&mut self.f);
        f.clear();
        f.extend(g.iter().zip(x).map(|(a, b)| a - b));
        let norm = f.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm > 2.0 * self.last_norm && self.has_last {
            // Diverging mixing: restart from the plain iterate.
            self.reset();
        }
        self.last_norm = norm;
        if self.has_last {
            let (mut df, mut dg) = self.spare.pop().unwrap_or_default();
            df.clear();
            df.extend(f.iter().zip(&self.last_f).map(|(a, b)| a - b));
            dg.clear();
            dg.extend(g.iter().zip(&self.last_g).map(|(a, b)| a - b));
            if self.diffs.len() == ANDERSON_DEPTH {
                if let Some(old) = self.diffs.pop_front() {
                    self.spare.push(old);
                }
                self.gram.pop_front();
                for row in &mut self.gram {
                    row.remove(0);
                }
            }
            let mut row: Vec<f64> = self.diffs.iter().map(|(d, _)| dot(&df, d)).collect();
            row.push(dot(&df, &df));
            for (r, &x) in self.gram.iter_mut().zip(&row) {
                r.push(x);
            }
            self.gram.push_back(row);
            self.diffs.push_back((df, dg));
        }
        self.last_g.clear();
        self.last_g.extend_from_slice(g);
        self.has_last = true;
        let m = self.diffs.len();
        if m > 0 {
            self.mix(&f, g, m);
        }
        std::mem::swap(&mut self.last_f, &mut f);
        self.f = f;
    }

    /// `g -= dG gamma` with `gamma` the least-squares fit of `f` by the `m` differences `dF`.
    fn mix(&mut self, f: &[f64], g: &mut [f64], m: usize) {
        // Normal equations of the least-squares fit, scaled to unit diagonal, with a small
        // ridge; a singular fit falls back to the plain iterate.
        let mut a = vec![0.0; m * m];
        let mut b = vec![0.0; m];
        for p in 0..m {
            b[p] = dot(&self.diffs[p].0, f);
            for q in 0..m {
                a[p * m + q] = self.gram[p][q];
            }
        }
        let scale: Vec<f64> = (0..m).map(|p| a[p * m + p].sqrt()).collect();
        if scale.iter().any(|&s| !(s > 0.0 && s.is_finite())) {
            self.reset();
            return;
        }
        for p in 0..m {
            b[p] /= scale[p];
            for q in 0..m {
                a[p * m + q] /= scale[p] * scale[q];
            }
            a[p * m + p] += 1e-10;
        }
        if !cholesky_solve(&mut a, &mut b, m) {
            self.reset();
            return;
        }
        for p in 0..m {
            let gamma = b[p] / scale[p];
            for (gi, &d) in g.iter_mut().zip(&self.diffs[p].1) {
                *gi -= gamma * d;
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves `a x = b` for symmetric positive definite `a` (`m x m`, overwritten) in place;
/// false if a pivot is not positive.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * m + k] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k * m + i] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    true
}
