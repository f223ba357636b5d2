//! The prior of an estimated chain ([`Prior`]): pseudo-counts that smooth each counted row over
//! the neighbouring cells and top up thin rows, and the rows it gives when the estimator
//! finishes ([`crate::markov::ChainEstimator::finish_with`]). Paper Section 3.3 counts rows
//! from the data alone (eq. 35); the prior is this crate's addition for limited flight data.

use super::axis::CellGrid;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Pseudo-counts added to a row's counted transitions before normalising (a Dirichlet prior
/// smoothed over neighbouring cells): row `i` of a cell with `M_i > 0` transitions becomes
/// `p_ij = (M_ij + a_i / |N_i|) / (M_i + a_i)` over the cells `N_i` within `reach` bins of
/// cell `i` along every axis (itself included), with `a_i = max(pseudo_count, min_count -
/// M_i)`: every row gets at least `pseudo_count` of prior mass, and a row counted from fewer
/// than `min_count` transitions is topped up to `min_count`. A cell with no transition that
/// the prior reaches (a cell of the envelope the data never held, next to one it did) gets
/// the row that leads back, uniformly, to the cells within `reach` that hold transitions: the
/// chain may visit what it has not seen, for a step, and returns to what it has. The default
/// adds nothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Prior {
    /// The least pseudo-count per row \[transitions\]. Default 0.
    pub pseudo_count: f64,
    /// The least total count per row, prior included \[transitions\]. Default 0.
    pub min_count: f64,
    /// How far, in bins along each axis, the prior spreads \[-\]. Default 1.
    pub reach: usize,
}

impl Default for Prior {
    fn default() -> Self {
        Self {
            pseudo_count: 0.0,
            min_count: 0.0,
            reach: 1,
        }
    }
}

impl Prior {
    /// Whether the prior adds nothing.
    pub fn is_none(&self) -> bool {
        self.pseudo_count <= 0.0 && self.min_count <= 0.0
    }

    /// The prior mass `a_i` of a row counted from `m` transitions.
    pub fn weight(&self, m: u64) -> f64 {
        self.pseudo_count.max(self.min_count - m as f64)
    }

    /// Checks the values (finite, `>= 0`), naming the field.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("pseudo_count", self.pseudo_count),
            ("min_count", self.min_count),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter {
                    name: format!("prior.{name}"),
                    value: v.to_string(),
                    reason: "expected a finite number >= 0".into(),
                });
            }
        }
        Ok(())
    }
}

/// The cells within `reach` bins of `cell` of `grid` along every axis, itself included,
/// increasing.
fn neighbours(grid: &CellGrid, cell: usize, reach: usize) -> Vec<usize> {
    let centre = grid.multi_index(cell);
    let sizes: Vec<usize> = grid.axes().iter().map(|a| a.n_bins()).collect();
    let mut out = Vec::new();
    let mut idx: Vec<usize> = centre.iter().map(|&c| c.saturating_sub(reach)).collect();
    loop {
        out.push(grid.flat_index(&idx));
        let mut a = idx.len();
        loop {
            if a == 0 {
                out.sort_unstable();
                return out;
            }
            a -= 1;
            if idx[a] < (centre[a] + reach).min(sizes[a] - 1) {
                idx[a] += 1;
                break;
            }
            idx[a] = centre[a].saturating_sub(reach);
        }
    }
}

/// The rows a [`Prior`] gives a chain of counted rows: the smoothed row of a cell with
/// transitions, and the row that leads back of a cell without transitions that the prior
/// reaches.
pub(super) struct PriorRows<'a> {
    prior: &'a Prior,
    grid: &'a CellGrid,
    /// Counted transitions out of each cell.
    totals: &'a [u64],
    /// Cells that hold no transition but that some prior row reaches.
    reached: Vec<bool>,
}

impl<'a> PriorRows<'a> {
    /// The prior's rows over the cells of `grid`, `totals` the counted transitions out of each.
    pub(super) fn new(prior: &'a Prior, grid: &'a CellGrid, totals: &'a [u64]) -> Self {
        let mut reached = vec![false; totals.len()];
        if !prior.is_none() {
            for i in (0..totals.len()).filter(|&i| totals[i] > 0 && prior.weight(totals[i]) > 0.0) {
                for j in neighbours(grid, i, prior.reach) {
                    if totals[j] == 0 {
                        reached[j] = true;
                    }
                }
            }
        }
        Self {
            prior,
            grid,
            totals,
            reached,
        }
    }

    /// Which cells without transitions the prior reaches.
    pub(super) fn reached(&self) -> &[bool] {
        &self.reached
    }

    /// The row of cell `i`, counted as `counts`, when the prior changes it; `None` when the
    /// row is the data's own (or a self-loop).
    pub(super) fn row(&self, i: usize, counts: &BTreeMap<usize, u64>) -> Option<Vec<(usize, f64)>> {
        let m_i = self.totals[i];
        let a_i = self.prior.weight(m_i);
        if m_i > 0 && !self.prior.is_none() && a_i > 0.0 {
            let near = neighbours(self.grid, i, self.prior.reach);
            let each = a_i / near.len() as f64;
            let total = m_i as f64 + a_i;
            let mut row: BTreeMap<usize, f64> = near.iter().map(|&j| (j, each / total)).collect();
            for (&j, &m) in counts {
                *row.entry(j).or_insert(0.0) += m as f64 / total;
            }
            Some(row.into_iter().collect())
        } else if m_i == 0 && self.reached[i] {
            let back: Vec<usize> = neighbours(self.grid, i, self.prior.reach)
                .into_iter()
                .filter(|&j| self.totals[j] > 0)
                .collect();
            let each = 1.0 / back.len() as f64;
            Some(back.into_iter().map(|j| (j, each)).collect())
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::markov::Axis;

    #[test]
    fn neighbours_stay_within_reach_and_the_grid() {
        let grid = CellGrid::new(vec![
            Axis::uniform("a", 0.0, 4.0, 4).unwrap(),
            Axis::uniform("b", 0.0, 3.0, 3).unwrap(),
        ])
        .unwrap();
        let corner = neighbours(&grid, grid.flat_index(&[0, 0]), 1);
        assert_eq!(corner.len(), 4);
        let inner = neighbours(&grid, grid.flat_index(&[1, 1]), 1);
        assert_eq!(inner.len(), 9);
        assert!(inner.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(neighbours(&grid, 5, 0), vec![5]);
    }

    #[test]
    fn no_prior_changes_no_row() {
        let grid = CellGrid::new(vec![Axis::uniform("a", 0.0, 3.0, 3).unwrap()]).unwrap();
        let totals = [2, 0, 1];
        let none = Prior::default();
        let rows = PriorRows::new(&none, &grid, &totals);
        assert!(rows.reached().iter().all(|r| !r));
        let counts: BTreeMap<usize, u64> = [(0, 1), (2, 1)].into_iter().collect();
        assert!(rows.row(0, &counts).is_none());
        let some = Prior {
            pseudo_count: 1.0,
            ..Prior::default()
        };
        let rows = PriorRows::new(&some, &grid, &totals);
        assert_eq!(rows.reached(), &[false, true, false]);
        let row = rows.row(0, &counts).unwrap();
        let sum: f64 = row.iter().map(|(_, p)| p).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        assert_eq!(
            rows.row(1, &BTreeMap::new()).unwrap(),
            vec![(0, 0.5), (2, 0.5)]
        );
    }
}
