//! The stationary distribution `pi = pi P` of a transition matrix (paper eq. 34's chain).
//!
//! Computed by power iteration on the lazy chain `(I + P) / 2`, which has the same stationary
//! distributions as `P` and is aperiodic, so the iteration converges for periodic chains too.
//! For a reducible chain the result depends on the start, which is the uniform distribution.

use super::transition::TransitionMatrix;

/// The result of [`stationary_distribution`].
#[derive(Debug, Clone, PartialEq)]
pub struct Stationary {
    /// The distribution, one probability per state, summing to 1.
    pub pi: Vec<f64>,
    /// Iterations made.
    pub iterations: usize,
    /// Final residual `max_i |(pi P)_i - pi_i|`.
    pub residual: f64,
    /// Whether the residual fell below the tolerance within the iteration limit.
    pub converged: bool,
}

/// The stationary distribution of `p`, by power iteration of the lazy chain until
/// `max_i |(pi P)_i - pi_i| <= tol` or `max_iter` iterations.
///
/// ```
/// use sdcoc::TransitionMatrix;
/// use sdcoc::markov::stationary_distribution;
/// let p = TransitionMatrix::from_dense(&[vec![0.9, 0.1], vec![0.5, 0.5]]).unwrap();
/// let s = stationary_distribution(&p, 1e-12, 100_000);
/// assert!(s.converged);
/// assert!((s.pi[0] - 5.0 / 6.0).abs() < 1e-9);
/// ```
pub fn stationary_distribution(p: &TransitionMatrix, tol: f64, max_iter: usize) -> Stationary {
    let n = p.n_states();
    let mut pi = vec![1.0 / n as f64; n];
    let mut next = vec![0.0; n];
    let mut residual = f64::INFINITY;
    let mut iterations = 0;
    while iterations < max_iter {
        step(p, &pi, &mut next);
        residual = pi
            .iter()
            .zip(&next)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // Lazy step: the fixed points are those of P.
        for (x, y) in pi.iter_mut().zip(&next) {
            *x = 0.5 * (*x + y);
        }
        let s: f64 = pi.iter().sum();
        pi.iter_mut().for_each(|x| *x /= s);
        iterations += 1;
        if residual <= tol {
            break;
        }
    }
    Stationary {
        pi,
        iterations,
        residual,
        converged: residual <= tol,
    }
}

/// `out = pi P` for sparse rows.
pub fn left_multiply(p: &TransitionMatrix, pi: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; p.n_states()];
    step(p, pi, &mut out);
    out
}

fn step(p: &TransitionMatrix, pi: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|x| *x = 0.0);
    for (i, row) in p.rows().iter().enumerate() {
        let w = pi[i];
        for &(j, pij) in row {
            out[j] += w * pij;
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn periodic_chain_converges() {
        let p = TransitionMatrix::from_dense(&[vec![0.0, 1.0], vec![1.0, 0.0]]).unwrap();
        let s = stationary_distribution(&p, 1e-13, 10_000);
        assert!(s.converged);
        assert_relative_eq!(s.pi[0], 0.5, epsilon = 1e-12);
    }

    #[test]
    fn fixed_point() {
        let p = TransitionMatrix::from_dense(&[
            vec![0.2, 0.8, 0.0],
            vec![0.1, 0.6, 0.3],
            vec![0.5, 0.0, 0.5],
        ])
        .unwrap();
        let s = stationary_distribution(&p, 1e-14, 100_000);
        let q = left_multiply(&p, &s.pi);
        for (a, b) in s.pi.iter().zip(&q) {
            assert_relative_eq!(a, b, epsilon = 1e-12);
        }
    }
}
