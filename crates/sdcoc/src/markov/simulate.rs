//! Sampling paths of a chain with a seeded, portable random stream (ChaCha8 from
//! `rand_chacha`, the same on every platform and rand version that keeps the algorithm).
//!
//! Used to test the estimator of eq. (35) against a known chain, and to draw operating
//! variables `w(t_n)` for Monte Carlo runs.

use super::transition::TransitionMatrix;
use crate::montecarlo::sample_next;
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A path of `len` states (the first is `start`) of the chain `p`, from the stream seeded by
/// `seed`.
///
/// ```
/// use sdcoc::TransitionMatrix;
/// use sdcoc::markov::simulate_path;
/// let p = TransitionMatrix::from_dense(&[vec![0.0, 1.0], vec![1.0, 0.0]]).unwrap();
/// assert_eq!(simulate_path(&p, 0, 4, 7).unwrap(), vec![0, 1, 0, 1]);
/// ```
pub fn simulate_path(
    p: &TransitionMatrix,
    start: usize,
    len: usize,
    seed: u64,
) -> Result<Vec<usize>> {
    if start >= p.n_states() {
        return Err(Error::InvalidParameter {
            name: "start".into(),
            value: start.to_string(),
            reason: format!("a state index below {} is needed", p.n_states()),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut path = Vec::with_capacity(len);
    let mut s = start;
    for _ in 0..len {
        path.push(s);
        s = sample_next(p.row(s), &mut rng);
    }
    Ok(path)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_path() {
        let p = TransitionMatrix::from_dense(&[vec![0.5, 0.5], vec![0.3, 0.7]]).unwrap();
        let a = simulate_path(&p, 0, 200, 42).unwrap();
        assert_eq!(a, simulate_path(&p, 0, 200, 42).unwrap());
        assert_ne!(a, simulate_path(&p, 0, 200, 43).unwrap());
        assert!(simulate_path(&p, 2, 5, 1).is_err());
    }
}
