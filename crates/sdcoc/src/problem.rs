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

/// What one output of [`Problem::step`] depends on, besides the disturbance `w` (on which
/// everything may depend): a set of state coordinates and, optionally, the control.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Dependence {
    /// The state coordinates (indices into `x`, each `< dim()`, no repeats).
    pub state: Vec<usize>,
    /// Whether it depends on the control `u`.
    pub control: bool,
}

impl Dependence {
    /// Depends on the given state coordinates and, if `control`, on `u`.
    pub fn new(state: &[usize], control: bool) -> Self {
        Self {
            state: state.to_vec(),
            control,
        }
    }
}

/// Which inputs of [`Problem::step`] each of its outputs depends on (the declaration of
/// [`Problem::step_dependencies`]), so that a solver can tabulate the successors on 1-D (or
/// low-dimensional) tables instead of calling `step` once per `(x_k, u, w_i)`.
///
/// **Contract**, for every disturbance `w` and every two grid nodes `x`, `y` (and controls
/// `u`, `v`), where "agree on a [`Dependence`]" means `x[b] == y[b]` for every `b` in its
/// `state`, and `u == v` if its `control` is set:
///
/// * if `x, u` and `y, v` agree on `exit`, then `step(x, u, w)` and `step(y, v, w)` both return
///   [`Transition::Next`] or both return [`Transition::Exit`] with the same reason;
/// * if both return `Next` and `x, u` and `y, v` agree on `successor[a]`, the two successors'
///   coordinate `a` are the same **bit for bit**.
///
/// A declaration that is not true makes the solver's plans wrong; check one with
/// [`crate::solver::separable::check_step_dependencies`] (every grid node, control and
/// disturbance against `step`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StepDependencies {
    /// Per successor coordinate `a` (`dim()` entries): what `next[a]` depends on.
    pub successor: Vec<Dependence>,
    /// What the outcome (`Next`, or `Exit` and its reason) depends on.
    pub exit: Dependence,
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

    /// Which state coordinates and whether the control each coordinate of the successor, and
    /// the outcome of the step, depend on (see [`StepDependencies`] for the exact contract).
    /// Default `None`: unknown, and the solvers call `step` once per `(x_k, u, w_i)`. With a
    /// declaration they call it once per entry of small tables
    /// ([`crate::solver::separable::SuccessorTable`]) and get the same plans to the bit.
    fn step_dependencies(&self) -> Option<StepDependencies> {
        None
    }
}
