//! Estimation of a chain's transition probabilities by counting consecutive samples,
//! `p_ij = M_ij / M_i` (paper Section 3.3, eq. 35), with each cell's representative value.
//!
//! Choices the paper leaves open, made here and documented:
//! - a cell with no outgoing transition (never visited, or visited only by the last sample of
//!   a sequence) gets a self-loop `p_ii = 1`, so that every row is a probability distribution;
//!   such rows are listed in [`EstimatedChain::self_loop_rows`] and in the warnings;
//! - a cell's representative value is the mean of the samples that fell in it (the centre of
//!   the cell when it holds none);
//! - samples outside explicit edges are clamped into the nearest end cell and counted in a
//!   warning (with edges taken from the data's range no sample is outside).

use super::axis::{Axis, Binning, CellGrid};
use super::transition::TransitionMatrix;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One cell of an estimated chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// The mean of the samples in the cell, one value per axis (the centre if it holds none).
    pub representative: Vec<f64>,
    /// The geometric centre of the cell, one value per axis.
    pub centre: Vec<f64>,
    /// Number of samples that fell in the cell.
    pub count: usize,
}

/// A Markov chain estimated from sample sequences: the cells, their representative values and
/// the transition matrix of eq. (35).
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatedChain {
    grid: CellGrid,
    cells: Vec<Cell>,
    transitions: TransitionMatrix,
    self_loop_rows: Vec<usize>,
    warnings: Vec<String>,
}

/// Accumulates transition counts `M_ij` from one or more sample sequences over a fixed grid.
///
/// ```
/// use sdcoc::markov::{Axis, CellGrid, ChainEstimator};
/// let grid = CellGrid::new(vec![Axis::uniform("x", 0.0, 2.0, 2).unwrap()]).unwrap();
/// let mut est = ChainEstimator::new(grid);
/// est.add_sequence(&[vec![0.5], vec![1.5], vec![0.5], vec![0.5]]).unwrap();
/// let chain = est.finish().unwrap();
/// assert_eq!(chain.transitions().row(0), &[(0, 0.5), (1, 0.5)]);
/// assert_eq!(chain.transitions().row(1), &[(0, 1.0)]);
/// assert!(chain.self_loop_rows().is_empty());
/// ```
#[derive(Debug, Clone)]
pub struct ChainEstimator {
    grid: CellGrid,
    counts: Vec<BTreeMap<usize, u64>>,
    sums: Vec<Vec<f64>>,
    occupancy: Vec<usize>,
    clamped: usize,
    n_samples: usize,
}

impl ChainEstimator {
    /// An estimator with no counts over `grid`.
    pub fn new(grid: CellGrid) -> Self {
        let n = grid.n_cells();
        let d = grid.n_axes();
        Self {
            grid,
            counts: vec![BTreeMap::new(); n],
            sums: vec![vec![0.0; d]; n],
            occupancy: vec![0; n],
            clamped: 0,
            n_samples: 0,
        }
    }

    /// Adds one sequence of samples taken at a constant time step; each sample has one value
    /// per axis. Transitions are counted between consecutive samples of the same sequence only.
    ///
    /// Nothing is counted if the sequence is rejected (a wrong length or a NaN/infinite value).
    pub fn add_sequence(&mut self, samples: &[Vec<f64>]) -> Result<()> {
        let d = self.grid.n_axes();
        let mut cells = Vec::with_capacity(samples.len());
        let mut clamped = 0;
        for (k, s) in samples.iter().enumerate() {
            if s.len() != d {
                return Err(Error::InvalidInput(format!(
                    "sample {k} has {} values, the grid has {d} axes",
                    s.len()
                )));
            }
            if let Some(v) = s.iter().find(|v| !v.is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "sample {k} holds {v}, not a finite number"
                )));
            }
            let c = match self.grid.cell_of(s) {
                Some(c) => c,
                None => {
                    clamped += 1;
                    self.grid.cell_of_clamped(s).ok_or_else(|| {
                        Error::InvalidInput(format!("sample {k} cannot be placed in a cell"))
                    })?
                }
            };
            cells.push(c);
        }
        for (s, &c) in samples.iter().zip(&cells) {
            self.occupancy[c] += 1;
            for (acc, v) in self.sums[c].iter_mut().zip(s) {
                *acc += v;
            }
        }
        for w in cells.windows(2) {
            *self.counts[w[0]].entry(w[1]).or_insert(0) += 1;
        }
        self.clamped += clamped;
        self.n_samples += samples.len();
        Ok(())
    }

    /// Normalises the counts into the chain, adding self-loops to rows with no transition.
    pub fn finish(self) -> Result<EstimatedChain> {
        if self.n_samples == 0 {
            return Err(Error::InvalidInput(
                "no samples to estimate a chain from".into(),
            ));
        }
        let n = self.grid.n_cells();
        let mut rows = Vec::with_capacity(n);
        let mut self_loop_rows = Vec::new();
        let mut cells = Vec::with_capacity(n);
        for i in 0..n {
            let m_i: u64 = self.counts[i].values().sum();
            if m_i == 0 {
                self_loop_rows.push(i);
                rows.push(vec![(i, 1.0)]);
            } else {
                rows.push(
                    self.counts[i]
                        .iter()
                        .map(|(&j, &m)| (j, m as f64 / m_i as f64))
                        .collect(),
                );
            }
            let centre = self.grid.centre(i);
            let count = self.occupancy[i];
            let representative = if count == 0 {
                centre.clone()
            } else {
                self.sums[i].iter().map(|s| s / count as f64).collect()
            };
            cells.push(Cell {
                representative,
                centre,
                count,
            });
        }
        let transitions = TransitionMatrix::from_rows(rows)?;
        let mut warnings = Vec::new();
        let occupied_loops: Vec<usize> = self_loop_rows
            .iter()
            .copied()
            .filter(|&i| cells[i].count > 0)
            .collect();
        let empty = cells.iter().filter(|c| c.count == 0).count();
        if empty > 0 {
            warnings.push(format!(
                "{empty} of {n} cells hold no sample; their rows are self-loops"
            ));
        }
        if !occupied_loops.is_empty() {
            warnings.push(format!(
                "cells {occupied_loops:?} hold samples but no outgoing transition (a sequence \
                 ends there); their rows are self-loops"
            ));
        }
        if self.clamped > 0 {
            warnings.push(format!(
                "{} of {} samples were outside the axes' edges and were clamped into the end cells",
                self.clamped, self.n_samples
            ));
        }
        Ok(EstimatedChain {
            grid: self.grid,
            cells,
            transitions,
            self_loop_rows,
            warnings,
        })
    }
}

impl EstimatedChain {
    /// Estimates a chain from one sequence, with each axis cut by its [`Binning`] over the
    /// range of the data: `axes` gives `(name, binning)` per axis, and `samples[k]` one value
    /// per axis.
    ///
    /// ```
    /// use sdcoc::markov::{Binning, EstimatedChain};
    /// let xs: Vec<Vec<f64>> = (0..100).map(|k| vec![(k % 7) as f64, (k % 3) as f64]).collect();
    /// let chain = EstimatedChain::from_sequence(
    ///     &[("a", Binning::Count(7)), ("b", Binning::Edges(vec![0.0, 1.5, 2.0]))],
    ///     &xs,
    /// )
    /// .unwrap();
    /// assert_eq!(chain.cells().len(), 14);
    /// ```
    pub fn from_sequence(axes: &[(&str, Binning)], samples: &[Vec<f64>]) -> Result<Self> {
        let mut built = Vec::with_capacity(axes.len());
        for (k, (name, binning)) in axes.iter().enumerate() {
            let column: Vec<f64> = samples
                .iter()
                .map(|s| s.get(k).copied().unwrap_or(f64::NAN))
                .collect();
            built.push(Axis::from_data(*name, binning, &column)?);
        }
        let mut est = ChainEstimator::new(CellGrid::new(built)?);
        est.add_sequence(samples)?;
        est.finish()
    }

    /// The cell grid.
    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// The cells in row-major order of the axes.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The row-stochastic transition matrix `p_ij`.
    pub fn transitions(&self) -> &TransitionMatrix {
        &self.transitions
    }

    /// Rows that had no outgoing transition and were given a self-loop, sorted.
    pub fn self_loop_rows(&self) -> &[usize] {
        &self.self_loop_rows
    }

    /// Number of cells that hold at least one sample.
    pub fn occupied_cells(&self) -> usize {
        self.cells.iter().filter(|c| c.count > 0).count()
    }

    /// Rows given a self-loop although their cell holds samples (a sequence ended there).
    pub fn occupied_self_loop_rows(&self) -> Vec<usize> {
        self.self_loop_rows
            .iter()
            .copied()
            .filter(|&i| self.cells[i].count > 0)
            .collect()
    }

    /// Human-readable notes on the estimation (self-loops, clamped samples).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The representative values, one vector per cell: the chain's states `w^i`.
    pub fn representatives(&self) -> Vec<Vec<f64>> {
        self.cells
            .iter()
            .map(|c| c.representative.clone())
            .collect()
    }

    /// The serialisable form (see [`ChainFile`]).
    pub fn to_file(&self) -> ChainFile {
        ChainFile {
            axes: self
                .grid
                .axes()
                .iter()
                .map(|a| AxisFile {
                    name: a.name().to_owned(),
                    edges: a.edges().to_vec(),
                })
                .collect(),
            cells: self.cells.clone(),
            transitions: self.transitions.rows().to_vec(),
            self_loop_rows: self.self_loop_rows.clone(),
            warnings: self.warnings.clone(),
        }
    }

    /// Rebuilds a chain from its serialisable form, validating it.
    pub fn from_file(file: ChainFile) -> Result<Self> {
        let axes = file
            .axes
            .into_iter()
            .map(|a| Axis::from_edges(a.name, a.edges))
            .collect::<Result<Vec<_>>>()?;
        let grid = CellGrid::new(axes)?;
        if file.cells.len() != grid.n_cells() {
            return Err(Error::InvalidInput(format!(
                "{} cells given, the axes define {}",
                file.cells.len(),
                grid.n_cells()
            )));
        }
        if file.transitions.len() != grid.n_cells() {
            return Err(Error::InvalidInput(format!(
                "{} transition rows given, the axes define {} cells",
                file.transitions.len(),
                grid.n_cells()
            )));
        }
        Ok(Self {
            grid,
            cells: file.cells,
            transitions: TransitionMatrix::from_rows(file.transitions)?,
            self_loop_rows: file.self_loop_rows,
            warnings: file.warnings,
        })
    }
}

/// One axis as written to a chain file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisFile {
    /// The axis name.
    pub name: String,
    /// The bin edges.
    pub edges: Vec<f64>,
}

/// The file form of an [`EstimatedChain`] (for example `chain.json`):
/// `{"axes": [{"name", "edges"}], "cells": [{"representative", "centre", "count"}],
/// "transitions": [[[j, p_ij], ...], ...], "self_loop_rows": [...], "warnings": [...]}`,
/// cells in row-major order of the axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainFile {
    /// The axes, in order.
    pub axes: Vec<AxisFile>,
    /// The cells, row-major.
    pub cells: Vec<Cell>,
    /// Sparse rows `(j, p_ij)`.
    pub transitions: Vec<Vec<(usize, f64)>>,
    /// Rows given a self-loop for want of any outgoing transition.
    #[serde(default)]
    pub self_loop_rows: Vec<usize>,
    /// Notes on the estimation.
    #[serde(default)]
    pub warnings: Vec<String>,
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn grid2() -> CellGrid {
        CellGrid::new(vec![
            Axis::uniform("p", 0.0, 2.0, 2).unwrap(),
            Axis::uniform("g", 0.0, 1.0, 1).unwrap(),
        ])
        .unwrap()
    }

    #[test]
    fn counts_eq_35_and_self_loops() {
        let mut est = ChainEstimator::new(grid2());
        est.add_sequence(&[vec![0.2, 0.5], vec![0.4, 0.5], vec![1.6, 0.5]])
            .unwrap();
        let c = est.finish().unwrap();
        assert_eq!(c.transitions().row(0), &[(0, 0.5), (1, 0.5)]);
        // Cell 1 only holds the last sample: self-loop, reported.
        assert_eq!(c.self_loop_rows(), &[1]);
        assert_eq!(c.occupied_self_loop_rows(), vec![1]);
        assert_relative_eq!(c.cells()[0].representative[0], 0.3);
        assert_relative_eq!(c.cells()[0].centre[0], 0.5);
        assert_eq!(c.cells()[1].count, 1);
        assert_eq!(c.warnings().len(), 1);
    }

    #[test]
    fn sequences_are_not_joined() {
        let mut est = ChainEstimator::new(grid2());
        est.add_sequence(&[vec![0.2, 0.5]]).unwrap();
        est.add_sequence(&[vec![1.5, 0.5], vec![1.5, 0.5]]).unwrap();
        let c = est.finish().unwrap();
        assert_eq!(c.transitions().row(0), &[(0, 1.0)]);
        assert_eq!(c.transitions().row(1), &[(1, 1.0)]);
        assert_eq!(c.self_loop_rows(), &[0]);
    }

    #[test]
    fn rejects_bad_samples_and_clamps() {
        let mut est = ChainEstimator::new(grid2());
        assert!(est.add_sequence(&[vec![0.2]]).is_err());
        assert!(est.add_sequence(&[vec![f64::NAN, 0.1]]).is_err());
        est.add_sequence(&[vec![5.0, 0.5], vec![-1.0, 0.5]])
            .unwrap();
        let c = est.finish().unwrap();
        assert_eq!(c.transitions().row(1), &[(0, 1.0)]);
        assert!(c.warnings().iter().any(|w| w.contains("clamped")));
        assert!(ChainEstimator::new(grid2()).finish().is_err());
    }

    #[test]
    fn file_round_trip() {
        let xs: Vec<Vec<f64>> = (0..50).map(|k| vec![(k % 5) as f64, 1.0]).collect();
        let c = EstimatedChain::from_sequence(
            &[("a", Binning::Count(5)), ("b", Binning::Count(2))],
            &xs,
        )
        .unwrap();
        let json = serde_json::to_string(&c.to_file()).unwrap();
        let back: ChainFile = serde_json::from_str(&json).unwrap();
        assert_eq!(EstimatedChain::from_file(back).unwrap(), c);
    }
}
