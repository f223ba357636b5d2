//! Gauss-Seidel value iteration ordered along the drift, with the self-loop removed
//! analytically in each backup.
//!
//! The fixed point is the one of plain value iteration (paper Section 4):
//! `V(x_k, w_i) = max_u {r + delta sum_j p_ij F(f(x_k, u, w_i), w_j)}`. Two changes make it
//! reach that fixed point in far fewer sweeps when each step moves the state by a small
//! fraction of a grid cell:
//!
//! 1. **Self-loop removal.** The successor of `(x_k, w_i, u)` puts the weight
//!    `s = p_ii * c_k` back on the state itself (`c_k` the interpolation weight of node `k` in
//!    the stencil at `x'`, when `(x', w_i)` is admissible). Writing the backup as
//!    `Q = r + delta (R + s Q)`, with `R` the rest of the expectation, and solving for `Q`:
//!    `Q = (r + delta R) / (1 - delta s)`. At a fixed point this is the same equation, so the
//!    fixed point is unchanged; but a state that would need `1 / (1 - s)` sweeps to absorb its
//!    own contribution gets it in one.
//! 2. **In-place updates in drift order.** Values are updated in place, state by state. When an
//!    axis is monotone under the dynamics (every successor's coordinate is `<=`, or every one
//!    is `>=`, the current one: e.g. the fuel mass never increases), the nodes are visited from
//!    the end the drift goes toward, so successors are updated before the states that lead to
//!    them. With linear interpolation the successors of a layer of that axis then lie in that
//!    layer and the ones already visited, so each layer is iterated to convergence before the
//!    next (block triangular solve): converged layers are never swept again. The other axes
//!    alternate direction from pass to pass (symmetric Gauss-Seidel).
//! 3. **Layer start and extrapolation.** A layer starts from the linear extrapolation of the
//!    two layers before it (instead of 0), and after each forward + backward pair whose change
//!    shrinks by a steady ratio `rho` the remaining error `change * rho / (1 - rho)` of the
//!    dominant slow mode is added (Lyusternik). Neither changes the fixed point; both make the
//!    iterate no longer monotone, so the lower bound is certified by
//!    [`crate::solver::bounds`] (scaling), not by monotonicity. Both can be turned off.
//!
//! Optionally ([`GaussSeidelPlan::set_node_blocks`]) all `w` of a node are solved together
//! (node-block elimination by a local policy iteration): fewer passes, dearer passes; on the
//! sUAV problem it is slower overall.
//!
//! Internally values are stored node-major (`[node][w]`); per `(node, w_i)` the
//! expectation `EV_i = sum_j p_ij V(., w_j)` is kept up to date incrementally (re-summed at the
//! start of every forward pass and after values change outside a pass, so rounding does not
//! accumulate), so the usual backup interpolates one field. Successors for which only some `w_j` are admissible sum over those `w_j` directly.
//!
//! **Two parts per layer.** The order of updates is the method, so the passes cannot simply be
//! spread over threads. Instead each block is cut, at a fixed index of axis 0 chosen from the
//! problem alone (the one that balances the admissible states; see
//! [`GaussSeidelPlan::set_layer_split`]), into two parts. In a pass each part is updated in
//! place in the usual order (Gauss-Seidel within the part) while reading the other part's
//! values as they were before the pass (block Jacobi between the parts; on the sUAV problem a
//! step moves the state of charge by under 1% of a cell, so the parts are weakly coupled and
//! the passes barely increase). With two or more threads the second part runs on a helper
//! thread that owns its part's buffers during the pass; with one, after the first part. The
//! iteration is the same either way: results do not depend on the number of threads.
//!
//! **When it wins:** slow drift (exit times of many steps), especially `delta = 1`, where plain
//! value iteration needs a number of sweeps of the order of the exit time. It does not win
//! when the chain or the dynamics mix fast, where a parallel Jacobi sweep
//! ([`crate::solver::Method::Fast`]) converges in a few sweeps anyway.
//!
//! **Files.** The plan data and its build (`plan.rs`), the visiting order and the layer
//! split (`order.rs`), stencil weights (`stencil.rs`), the views of a part (`view.rs`), the
//! backups (`backup.rs`), passes over a part (`pass.rs`), node blocks (`blocks.rs`), the parts'
//! buffers (`parts.rs`), the helper thread (`helper.rs`), the layer driver and the state its
//! checkpoints hold (`driver.rs`), Anderson mixing (`anderson.rs`), compiled evaluation
//! records (`evaluation.rs`), the rounding floor (`rounding.rs`), layout conversion and the
//! check of a resumed state (`layout.rs`), the Jacobi operator (`operators.rs`), and the two
//! solvers over the driver ([`gauss_seidel`], [`policy_iteration`]). Measured costs are in
//! docs/performance.md.

// Index loops address several parallel arrays (values, plan, policy) by the same index.
#![allow(clippy::needless_range_loop)]

mod anderson;
mod backup;
mod blocks;
mod driver;
mod evaluation;
pub mod gauss_seidel;
mod helper;
mod layout;
mod operators;
mod order;
mod parts;
mod pass;
mod plan;
pub mod policy_iteration;
mod robust;
mod rounding;
mod stencil;
mod view;

pub(crate) use driver::{BlockState, Checkpoints, LayerSettings, LayerState};
pub(crate) use operators::PlanOperator;
pub use plan::GaussSeidelPlan;
pub(crate) use robust::RobustLayered;
