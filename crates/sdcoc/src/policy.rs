//! Policies from a value function (paper Section 4, after the value iteration:
//! `u_*(x, w_i) in {u : V_*(x, w_i) - sum_j V_*(f(x, u, w_i), w_j) p_ij delta - 1 <= epsilon}`).
//!
//! The control at any continuous `x` is found by one-step lookahead on `V`:
//! `Q(x, w_i, u) = r(x, u, w_i) + delta * sum_j p_ij F(f(x, u, w_i), w_j)` with `F` as in the
//! value iteration (interpolated value where `(x', w_j)` is admissible, 0 elsewhere and after
//! an exit).
//!
//! **Tie-break.** The epsilon-optimal set is `{u : max_v Q(v) - Q(u) <= epsilon}`. Among it the
//! policy picks the problem's neutral control (the paper's `u = 0`) if present, otherwise the
//! control with the smallest index distance `|u - neutral|`, and among two at equal distance the
//! smaller index.

pub(crate) mod choice;

pub use choice::{NO_CONTROL, choose};

use crate::grid::{Grid, Interpolation, Stencil};
use crate::problem::{Problem, Transition};
use crate::solution::Solution;
use crate::{Error, Result, TransitionMatrix};

/// A closed-loop policy: one-step lookahead on a value function.
pub struct Policy<'a, P: Problem> {
    problem: &'a P,
    grid: &'a Grid,
    chain: &'a TransitionMatrix,
    value: &'a [f64],
    delta: f64,
    kind: Interpolation,
    epsilon: f64,
}

impl<'a, P: Problem> Policy<'a, P> {
    /// A policy from a value laid out `[w][node]`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        problem: &'a P,
        grid: &'a Grid,
        chain: &'a TransitionMatrix,
        value: &'a [f64],
        delta: f64,
        kind: Interpolation,
        epsilon: f64,
    ) -> Result<Self> {
        crate::solver::check::validate(problem, grid, chain)?;
        if value.len() != grid.n_nodes() * chain.n_states() {
            return Err(Error::Mismatch(format!(
                "value has {} entries, expected {}",
                value.len(),
                grid.n_nodes() * chain.n_states()
            )));
        }
        Ok(Self {
            problem,
            grid,
            chain,
            value,
            delta,
            kind,
            epsilon,
        })
    }

    /// The policy of a solution, with the solution's settings.
    pub fn from_solution(problem: &'a P, solution: &'a Solution) -> Result<Self> {
        Self::new(
            problem,
            &solution.grid,
            &solution.chain,
            &solution.value,
            solution.config.delta,
            solution.config.interpolation,
            solution.config.policy_epsilon,
        )
    }

    /// `Q(x, w, u)` for every control, written to `q` (length `n_controls`).
    pub fn q_values(&self, x: &[f64], w: usize, q: &mut [f64]) {
        self.q_values_with(x, w, |u, next| self.problem.step(x, u, w, next), q);
    }

    /// `Q(x, w, u)` with the one-step successor given by the caller: `successor(u, next)`
    /// writes `f(x, u, .)` to `next` (or says that the step exits), the rest as in
    /// [`Policy::q_values`] (reward of `(x, u, w)`, expectation over the chain's row `w`,
    /// admissibility of the successor under each `w_j`).
    ///
    /// For a controller that knows the current disturbance better than the chain's state
    /// `w` does: a flight on measured data, where the step is flown with the measured
    /// operating point, not the representative of the cell it falls in
    /// (docs/robustness.md, "The lookahead with the measured operating point"). With
    /// `successor = |u, next| problem.step(x, u, w, next)` it is [`Policy::q_values`] to the
    /// bit.
    pub fn q_values_with(
        &self,
        x: &[f64],
        w: usize,
        mut successor: impl FnMut(usize, &mut [f64]) -> Transition,
        q: &mut [f64],
    ) {
        let n = self.grid.n_nodes();
        let mut next = vec![0.0; self.grid.dim()];
        let mut stencil = Stencil::new();
        for (u, qu) in q.iter_mut().enumerate() {
            let mut sum = 0.0;
            if let Transition::Next = successor(u, &mut next) {
                self.grid.stencil_into(&next, self.kind, &mut stencil);
                for &(j, p) in self.chain.row(w) {
                    if self.problem.admissible(&next, j) {
                        sum += p * stencil.apply(&self.value[j * n..(j + 1) * n]);
                    }
                }
            }
            *qu = self.problem.reward(x, u, w) + self.delta * sum;
        }
    }

    /// The epsilon-optimal controls at `(x, w)`, in increasing index.
    pub fn epsilon_optimal(&self, x: &[f64], w: usize, epsilon: f64) -> Vec<usize> {
        let mut q = vec![0.0; self.problem.n_controls()];
        self.q_values(x, w, &mut q);
        let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (0..q.len()).filter(|&u| best - q[u] <= epsilon).collect()
    }

    /// The control `u_*(x, w)` (tie-break of the module docs, with the policy's epsilon).
    pub fn control(&self, x: &[f64], w: usize) -> usize {
        self.control_with(x, w, |u, next| self.problem.step(x, u, w, next))
    }

    /// The control of the lookahead [`Policy::q_values_with`] (the caller's one-step
    /// successor), with the same tie-break.
    pub fn control_with(
        &self,
        x: &[f64],
        w: usize,
        successor: impl FnMut(usize, &mut [f64]) -> Transition,
    ) -> usize {
        let mut q = vec![0.0; self.problem.n_controls()];
        self.q_values_with(x, w, successor, &mut q);
        choose(&q, self.problem.neutral_control(), self.epsilon)
    }
}

impl<P: Problem> crate::montecarlo::Controller for Policy<'_, P> {
    fn control(&self, x: &[f64], w: usize, _t: usize) -> usize {
        Policy::control(self, x, w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tie_break() {
        assert_eq!(choose(&[0.0, 0.0, 0.0, 0.0, 0.0], 2, 0.0), 2);
        assert_eq!(choose(&[5.0, 0.0, 0.0, 0.0, 5.0], 2, 0.0), 0);
        assert_eq!(choose(&[0.0, 0.0, 0.0, 5.0, 5.0 + 1e-12], 2, 1e-9), 3);
        assert_eq!(choose(&[0.0, 0.0, 0.0, 5.0, 6.0], 2, 1e-9), 4);
    }

    #[test]
    fn lookahead_with_a_given_successor() {
        use crate::solver::{Config, NoObserver, ValueIteration};
        use crate::test_problems::Synthetic;
        let p = Synthetic::new([4, 5, 6], 3, 2, 3, 11).unwrap();
        let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
        let sol = ValueIteration::new(Config::default().check().unwrap())
            .run(&p, &g, &c, &mut NoObserver)
            .unwrap();
        let policy = Policy::from_solution(&p, &sol).unwrap();
        let m = p.n_controls();
        let (mut q, mut qw) = (vec![0.0; m], vec![0.0; m]);
        let mut x = vec![0.0; g.dim()];
        let mut next = vec![0.0; g.dim()];
        for k in 0..g.n_nodes() {
            g.node_into(k, &mut x);
            // Off the nodes too: a quarter cell up on every axis (clamped into the grid).
            for (a, xa) in x.iter_mut().enumerate() {
                let pts = g.axes()[a].points();
                *xa = (*xa + 0.25 * (pts[1] - pts[0])).min(pts[pts.len() - 1]);
            }
            for w in 0..c.n_states() {
                // The problem's own step: Q as computed here from the solution's own
                // interpolation (`Grid::interpolate`, not the policy's stencils), and the
                // control of the largest Q.
                policy.q_values(&x, w, &mut q);
                for (u, &qu) in q.iter().enumerate() {
                    let mut sum = 0.0;
                    if let Transition::Next = p.step(&x, u, w, &mut next) {
                        for &(j, pj) in c.row(w) {
                            if p.admissible(&next, j) {
                                sum += pj * sol.interpolate(&next, j);
                            }
                        }
                    }
                    let want = p.reward(&x, u, w) + sol.config.delta * sum;
                    assert!(
                        (qu - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{qu} {want}"
                    );
                }
                let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let u = policy.control(&x, w);
                assert!(best - q[u] <= sol.config.policy_epsilon);
                // A successor that exits for every control but the neutral one: their Q is
                // the reward alone, and the neutral control is chosen wherever its Q is
                // larger.
                let neutral = p.neutral_control();
                let only = |u: usize, next: &mut [f64]| {
                    if u == neutral {
                        p.step(&x, u, w, next)
                    } else {
                        Transition::Exit(crate::test_problems::NEGATIVE_POWER)
                    }
                };
                policy.q_values_with(&x, w, only, &mut qw);
                for u in (0..m).filter(|&u| u != neutral) {
                    assert_eq!(qw[u], p.reward(&x, u, w));
                }
                assert_eq!(qw[neutral], q[neutral]);
                if qw[neutral] > p.reward(&x, neutral, w) + 1e-9 {
                    assert_eq!(policy.control_with(&x, w, only), neutral);
                }
            }
        }
    }
}
