//! The control problem (paper Section 4, eq. 36): `x(t+1) = f(x(t), u(t), w(t))` with a finite
//! control set `U`, a disturbance `w` following a finite Markov chain, and an admissible set
//! `G` of pairs `(x, w)`. The objective (eq. 37) is `E[sum_{t=0}^{tau-1} delta^t r]` with
//! `tau` the first time `(x, w)` leaves `G` and `r` the reward per step (1 in the paper).

use std::fmt;

/// Why a trajectory ended: a small code and label that the problem defines, so that a
/// simulator can report which constraint ended a run (e.g. `"soc_low"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ExitReason {
    /// A problem-defined code.
    pub code: u16,
    /// A short, stable, machine-friendly label.
    pub label: &'static str,
}

impl ExitReason {
    /// The generic reason: the state left the admissible set `G`.
    pub const INADMISSIBLE: ExitReason = ExitReason {
        code: 0,
        label: "inadmissible",
    };

    /// A reason with the given code and label.
    pub const fn new(code: u16, label: &'static str) -> Self {
        Self { code, label }
    }
}

impl fmt::Display for ExitReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.label, self.code)
    }
}

/// Outcome of one step of the dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// The successor state was written to `next`.
    Next,
    /// The step itself is impossible or leaves the admissible set whatever the next
    /// disturbance (e.g. the battery cannot deliver the power). The current step still earns
    /// its reward; nothing after it counts: `Q(x, w_i, u) = r + delta * 0`.
    Exit(ExitReason),
}

/// A stochastic drift counteraction problem.
///
/// Controls are the indices `0..n_controls()`, disturbances the indices
/// `0..n_disturbances()` (the chain's states). The solver calls these methods from many threads;
/// they must be pure functions of their arguments.
///
/// **Exit convention.** A trajectory starting at an admissible `(x_0, w_0)` earns the reward
/// at `t = 0, 1, ..., tau - 1`, where `tau` is the first `t` with `(x_t, w_t)` not admissible,
/// or `t + 1` when the step at `t` returns [`Transition::Exit`]. With reward 1 and
/// `delta = 1`, `V` is the expected exit time `E[tau]` (in steps).
pub trait Problem: Sync {
    /// Dimension of the state `x`.
    fn dim(&self) -> usize;

    /// Number of controls; controls are `0..n_controls()`.
    fn n_controls(&self) -> usize;

    /// The designated neutral control (the paper's `u = 0`), the target of tie-breaks.
    fn neutral_control(&self) -> usize;

    /// Number of disturbance states (must equal the chain's number of states).
    fn n_disturbances(&self) -> usize;

    /// The step `x' = f(x, u, w)`, written to `next` (length `dim()`), or an exit.
    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> Transition;

    /// Whether `(x, w)` lies in the admissible set `G`.
    fn admissible(&self, x: &[f64], w: usize) -> bool;

    /// Why `(x, w)` is not admissible, for reporting (default [`ExitReason::INADMISSIBLE`]).
    fn inadmissibility_reason(&self, _x: &[f64], _w: usize) -> ExitReason {
        ExitReason::INADMISSIBLE
    }

    /// Reward earned by the step from `(x, w)` under `u` (default 1: the objective is the
    /// exit time).
    fn reward(&self, _x: &[f64], _u: usize, _w: usize) -> f64 {
        1.0
    }

    /// Disturbances with equal keys have identical admissibility for every `x`
    /// (`admissible(x, w1) == admissible(x, w2)`). The fast solver sums
    /// `sum_j p_ij V(., w_j)` over each key's `w_j` before interpolating, and checks
    /// admissibility once per key, so exits stay exact. Default: every `w` is its own key
    /// (always correct; slower when many `w` share admissibility).
    fn admissibility_key(&self, w: usize) -> usize {
        w
    }
}
