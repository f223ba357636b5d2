//! Sparse row-stochastic transition matrices `p_ij` (paper eq. 34).

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Tolerance on the sum of a row of probabilities.
pub const ROW_SUM_TOLERANCE: f64 = 1e-9;

/// A row-stochastic matrix stored as sparse rows: row `i` lists `(j, p_ij)` with `p_ij > 0`,
/// sorted by `j`, summing to 1.
///
/// ```
/// use sdcoc::TransitionMatrix;
/// let p = TransitionMatrix::from_dense(&[vec![0.5, 0.5], vec![0.0, 1.0]]).unwrap();
/// assert_eq!(p.n_states(), 2);
/// assert_eq!(p.row(1), &[(1, 1.0)]);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransitionMatrix {
    rows: Vec<Vec<(usize, f64)>>,
}

impl TransitionMatrix {
    /// Builds a matrix from sparse rows, validating indices, signs and row sums.
    ///
    /// Entries with probability 0 are dropped; duplicate column indices are summed.
    pub fn from_rows(rows: Vec<Vec<(usize, f64)>>) -> Result<Self> {
        let n = rows.len();
        if n == 0 {
            return Err(Error::InvalidInput("transition matrix has no rows".into()));
        }
        let mut clean = Vec::with_capacity(n);
        for (i, mut row) in rows.into_iter().enumerate() {
            row.sort_by_key(|&(j, _)| j);
            let mut merged: Vec<(usize, f64)> = Vec::with_capacity(row.len());
            for (j, p) in row {
                if j >= n {
                    return Err(Error::InvalidInput(format!(
                        "row {i}: column {j} out of range (matrix has {n} states)"
                    )));
                }
                if !p.is_finite() || p < 0.0 {
                    return Err(Error::InvalidInput(format!(
                        "row {i}: probability p[{i}][{j}] = {p} is not a finite non-negative number"
                    )));
                }
                if p == 0.0 {
                    continue;
                }
                match merged.last_mut() {
                    Some(last) if last.0 == j => last.1 += p,
                    _ => merged.push((j, p)),
                }
            }
            let sum: f64 = merged.iter().map(|&(_, p)| p).sum();
            if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
                return Err(Error::InvalidInput(format!(
                    "row {i} sums to {sum}, expected 1 (within {ROW_SUM_TOLERANCE})"
                )));
            }
            clean.push(merged);
        }
        Ok(Self { rows: clean })
    }

    /// Builds a matrix from a dense square array of rows.
    pub fn from_dense(dense: &[Vec<f64>]) -> Result<Self> {
        let n = dense.len();
        let mut rows = Vec::with_capacity(n);
        for (i, r) in dense.iter().enumerate() {
            if r.len() != n {
                return Err(Error::InvalidInput(format!(
                    "row {i} has {} entries, expected {n}",
                    r.len()
                )));
            }
            rows.push(r.iter().copied().enumerate().collect());
        }
        Self::from_rows(rows)
    }

    /// The identity matrix on `n` states (every state a self-loop).
    pub fn identity(n: usize) -> Result<Self> {
        Self::from_rows((0..n).map(|i| vec![(i, 1.0)]).collect())
    }

    /// Number of states of the chain.
    pub fn n_states(&self) -> usize {
        self.rows.len()
    }

    /// Row `i`: the `(j, p_ij)` with `p_ij > 0`, sorted by `j`.
    ///
    /// # Panics
    /// If `i >= n_states()`.
    pub fn row(&self, i: usize) -> &[(usize, f64)] {
        &self.rows[i]
    }

    /// All rows.
    pub fn rows(&self) -> &[Vec<(usize, f64)>] {
        &self.rows
    }

    /// The probability `p_ij` (0 when absent).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.rows
            .get(i)
            .and_then(|r| r.binary_search_by_key(&j, |&(k, _)| k).ok().map(|k| r[k].1))
            .unwrap_or(0.0)
    }

    /// Number of stored (non-zero) entries.
    pub fn nnz(&self) -> usize {
        self.rows.iter().map(Vec::len).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rejects_bad_rows() {
        assert!(TransitionMatrix::from_rows(vec![]).is_err());
        assert!(TransitionMatrix::from_rows(vec![vec![(0, 0.5)]]).is_err());
        assert!(TransitionMatrix::from_rows(vec![vec![(1, 1.0)]]).is_err());
        assert!(TransitionMatrix::from_rows(vec![vec![(0, f64::NAN)]]).is_err());
        assert!(TransitionMatrix::from_dense(&[vec![1.0, 0.0]]).is_err());
    }

    #[test]
    fn merges_and_sorts() {
        let p = TransitionMatrix::from_rows(vec![
            vec![(1, 0.25), (0, 0.5), (1, 0.25)],
            vec![(1, 1.0), (0, 0.0)],
        ])
        .unwrap();
        assert_eq!(p.row(0), &[(0, 0.5), (1, 0.5)]);
        assert_eq!(p.nnz(), 3);
        assert_relative_eq!(p.get(0, 1), 0.5);
        assert_relative_eq!(p.get(1, 0), 0.0);
    }
}
