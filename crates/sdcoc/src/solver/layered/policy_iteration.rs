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
//!    those records instead of the plan of every control. States whose successor has
//!    more than four stencil nodes inside the layer (no monotone axis to block on, or more
//!    than three dimensions) or only some admissible `w_j` are evaluated from the plan
//!    instead (see `layered/evaluation.rs`).
//!
//! An evaluation pass evaluates one control instead of every control, so it costs about a
//! third to a half of a Gauss-Seidel pass, and the policy settles after a few improvements
//! per layer. At `delta = 1` no discount is needed: the infinite-value check and the certified
//! bounds of [`crate::solver::bounds`] are the same as for Gauss-Seidel (the solver runs both).
//!
//! **When it wins:** whenever Gauss-Seidel does (slow drift, `delta` near or equal to 1), by
//! the ratio of pass costs; the policy changes rarely once the values are close, so most
//! passes are cheap evaluations. It does not help where the number of passes, not their cost,
//! dominates and the policy keeps changing (then it degrades to Gauss-Seidel plus a small
//! overhead). Its passes, and the vector work of the Anderson mixing, use the two fixed parts
//! per layer of Gauss-Seidel (two threads); results do not depend on the number of threads.

pub use super::anderson::ANDERSON_DEPTH;
use super::anderson::Anderson;
use super::driver::{Checkpoints, GaussSeidelOutcome, Improvement, LayerSettings};
use super::plan::GaussSeidelPlan;
use crate::Result;

/// `theta`: an evaluation runs until a pass changes no value by more than `theta` times the
/// change of the improvement pass before it (and at least to `epsilon / 2`).
pub const EVALUATION_FRACTION: f64 = 0.05;

/// What a policy-iteration solve returns besides the value.
#[derive(Debug, Clone)]
pub struct PolicyIterationOutcome {
    /// Value (node-major inside the solver, see [`GaussSeidelPlan::solve_policy_iteration`]
    /// for the public layout), residuals of every pass, sweeps, whether it converged.
    pub passes: GaussSeidelOutcome,
    /// Improvement passes (the others evaluate a fixed policy).
    pub improvements: usize,
}

/// Runs modified policy iteration on the node-major value `v` and policy `policy` (both
/// updated in place; the policy all zeros at the start, a checkpoint's when resuming);
/// `guess`: start each layer from the layers below. The outcome's `passes.value` is empty.
pub(crate) fn solve(
    plan: &GaussSeidelPlan,
    settings: LayerSettings,
    v: &mut [f64],
    policy: &mut [u32],
    on_pass: impl FnMut(usize, f64),
    ckpt: Checkpoints<'_>,
) -> Result<PolicyIterationOutcome> {
    let tolerance = |change: f64, eps: f64| (EVALUATION_FRACTION * change).max(0.5 * eps);
    let mut imp = Improvement {
        policy,
        tolerance: &tolerance,
        improvements: 0,
        anderson: Anderson::default(),
        fixed: false,
    };
    let passes = plan.solve_layers(settings, v, Some(&mut imp), on_pass, ckpt)?;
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
        let mut policy = vec![0u32; v.len()];
        let mut out = solve(
            self,
            settings,
            &mut v,
            &mut policy,
            on_pass,
            Checkpoints::none(),
        )?;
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
        let mut out = self.solve_layers(
            settings,
            &mut v,
            Some(&mut imp),
            |_, _| {},
            Checkpoints::none(),
        )?;
        out.value = self.to_w_major(&v);
        Ok(out)
    }
}
