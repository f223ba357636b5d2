//! The reference Bellman operator: the paper's value iteration (Section 4) as literal nested
//! loops. For each `x_k`, `w_i`, `u`: step to `x' = f(x_k, u, w_i)`; for each `j` with
//! `p_ij > 0`: `F = interp(V_{n-1}(., w_j), x')` if `(x', w_j)` is admissible, else 0.
//! Single-threaded and slow; kept for tests and benchmarks.

use super::check::validate;
use crate::grid::{Grid, Interpolation, Stencil};
use crate::problem::{Problem, Transition};
use crate::{Result, TransitionMatrix};

/// One literal sweep: `v_new = T(v_old)`, both laid out `[w][node]`; returns
/// `max |v_new - v_old|`.
pub fn bellman<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    kind: Interpolation,
    delta: f64,
    v_old: &[f64],
    v_new: &mut [f64],
) -> Result<f64> {
    validate(problem, grid, chain)?;
    sweep(problem, grid, kind, delta, v_old, v_new, |i, f| {
        let mut sum = 0.0;
        for &(j, p) in chain.row(i) {
            if let Some(v) = f(j) {
                sum += p * v;
            }
        }
        sum
    })
}

/// The loops of one literal sweep, with the expectation over the next disturbance left to
/// `expect(i, F)`, where `F(j)` is the interpolated value of the successor under `w_j`, or
/// `None` where `(x', w_j)` is not admissible (it counts 0). Shared by [`bellman`] and the
/// robust sweep ([`crate::robust::bellman`]); the caller has validated the chain.
pub(crate) fn sweep<P: Problem>(
    problem: &P,
    grid: &Grid,
    kind: Interpolation,
    delta: f64,
    v_old: &[f64],
    v_new: &mut [f64],
    mut expect: impl FnMut(usize, &dyn Fn(usize) -> Option<f64>) -> f64,
) -> Result<f64> {
    let n = grid.n_nodes();
    let size = n * problem.n_disturbances();
    if v_old.len() != size || v_new.len() != size {
        return Err(crate::Error::Mismatch(format!(
            "value arrays have {} and {} entries, expected {size} ([w][node])",
            v_old.len(),
            v_new.len()
        )));
    }
    let d = grid.dim();
    let mut x = vec![0.0; d];
    let mut next = vec![0.0; d];
    let mut stencil = Stencil::new();
    let mut residual: f64 = 0.0;
    for k in 0..n {
        grid.node_into(k, &mut x);
        for i in 0..problem.n_disturbances() {
            let value = if problem.admissible(&x, i) {
                let mut best = f64::NEG_INFINITY;
                for u in 0..problem.n_controls() {
                    let mut sum = 0.0;
                    if let Transition::Next = problem.step(&x, u, i, &mut next) {
                        grid.stencil_into(&next, kind, &mut stencil);
                        let f = |j: usize| {
                            problem
                                .admissible(&next, j)
                                .then(|| stencil.apply(&v_old[j * n..(j + 1) * n]))
                        };
                        sum = expect(i, &f);
                    }
                    best = best.max(problem.reward(&x, u, i) + delta * sum);
                }
                best
            } else {
                0.0
            };
            residual = residual.max((value - v_old[i * n + k]).abs());
            v_new[i * n + k] = value;
        }
    }
    if v_new.iter().any(|v| !v.is_finite()) {
        return Ok(f64::NAN);
    }
    Ok(residual)
}
