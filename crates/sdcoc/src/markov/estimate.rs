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
//!   warning (with edges taken from the data's range no sample is outside);
//! - **the end of a sequence** ([`SequenceEnd`]): a mission flown in a loop (a patrol circuit,
//!   a drive cycle flown again) counts the transition from its last sample back to its first
//!   ([`SequenceEnd::Loop`]); otherwise ([`SequenceEnd::Stop`], the default) the last sample
//!   has no successor and contributes no transition. Under `Stop`, a cell whose only samples
//!   end sequences has no outgoing transition and gets the self-loop above: the conditions at
//!   the end of the data persist (an absorbing disturbance state, which the solvers handle;
//!   `crates/sdcoc/tests/absorbing.rs`);
//! - several sequences (missions) are pooled into one chain by counting each one's
//!   transitions within it only: no transition from the end of one to the start of the next.

use super::axis::{Axis, Binning, CellGrid};
use super::prior::{Prior, PriorRows};
use super::transition::TransitionMatrix;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What follows the last sample of a sequence (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SequenceEnd {
    /// Nothing: the last sample contributes no transition (a one-way mission; default).
    #[default]
    Stop,
    /// The sequence is flown in a loop: the last sample is followed by the first.
    Loop,
}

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
    /// `M_i`, the transitions counted out of each cell (empty for a chain read from a file
    /// that does not record them).
    row_transitions: Vec<u64>,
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
    /// The cells of the last sequence added (for its end).
    cells_of_last: Vec<usize>,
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
            cells_of_last: Vec::new(),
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
        self.cells_of_last = cells;
        Ok(())
    }

    /// [`ChainEstimator::add_sequence`], then what follows its last sample: with
    /// [`SequenceEnd::Loop`] the transition from the last sample back to the first is counted
    /// (a one-sample loop counts a self-transition).
    ///
    /// ```
    /// use sdcoc::markov::{Axis, CellGrid, ChainEstimator, SequenceEnd};
    /// let grid = CellGrid::new(vec![Axis::uniform("x", 0.0, 2.0, 2).unwrap()]).unwrap();
    /// let mut est = ChainEstimator::new(grid.clone());
    /// est.add_sequence_with_end(&[vec![0.5], vec![1.5]], SequenceEnd::Loop).unwrap();
    /// let chain = est.finish().unwrap();
    /// assert_eq!(chain.transitions().row(1), &[(0, 1.0)]); // back to the start
    /// let mut est = ChainEstimator::new(grid);
    /// est.add_sequence_with_end(&[vec![0.5], vec![1.5]], SequenceEnd::Stop).unwrap();
    /// assert_eq!(est.finish().unwrap().self_loop_rows(), &[1]); // nothing follows
    /// ```
    pub fn add_sequence_with_end(&mut self, samples: &[Vec<f64>], end: SequenceEnd) -> Result<()> {
        self.add_sequence(samples)?;
        if end == SequenceEnd::Loop
            && let (Some(&first), Some(&last)) =
                (self.cells_of_last.first(), self.cells_of_last.last())
        {
            *self.counts[last].entry(first).or_insert(0) += 1;
        }
        Ok(())
    }

    /// Normalises the counts into the chain, adding self-loops to rows with no transition.
    pub fn finish(self) -> Result<EstimatedChain> {
        self.finish_with(&Prior::default())
    }

    /// [`ChainEstimator::finish`] with pseudo-counts from `prior` (see [`Prior`]). The
    /// counted transitions [`EstimatedChain::row_transitions`] stay the data's own.
    pub fn finish_with(self, prior: &Prior) -> Result<EstimatedChain> {
        prior.check()?;
        if self.n_samples == 0 {
            return Err(Error::InvalidInput(
                "no samples to estimate a chain from".into(),
            ));
        }
        let n = self.grid.n_cells();
        let mut rows = Vec::with_capacity(n);
        let mut self_loop_rows = Vec::new();
        let mut cells = Vec::with_capacity(n);
        let mut row_transitions = Vec::with_capacity(n);
        let totals: Vec<u64> = self.counts.iter().map(|c| c.values().sum()).collect();
        let smoothed = PriorRows::new(prior, &self.grid, &totals);
        let reached = smoothed.reached();
        for (i, &m_i) in totals.iter().enumerate() {
            row_transitions.push(m_i);
            if let Some(row) = smoothed.row(i, &self.counts[i]) {
                rows.push(row);
            } else if m_i == 0 {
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
        let empty = cells
            .iter()
            .zip(reached)
            .filter(|(c, r)| c.count == 0 && !**r)
            .count();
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
        let fringe = reached.iter().filter(|&&r| r).count();
        if fringe > 0 {
            warnings.push(format!(
                "{fringe} cells that hold no transition are reached by the prior; their rows \
                 lead back to their neighbours that do"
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
            row_transitions,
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

    /// Estimates one chain from several sequences pooled (a fleet's missions): each axis cut
    /// by its [`Binning`] over the range of all the samples, each sequence's transitions
    /// counted within it only, followed by what its [`SequenceEnd`] says.
    ///
    /// ```
    /// use sdcoc::markov::{Binning, EstimatedChain, SequenceEnd};
    /// let a = vec![vec![0.0], vec![1.0]];
    /// let b = vec![vec![1.0], vec![1.0], vec![0.0]];
    /// let chain = EstimatedChain::from_sequences(
    ///     &[("x", Binning::Count(2))],
    ///     &[(&a[..], SequenceEnd::Stop), (&b[..], SequenceEnd::Stop)],
    /// )
    /// .unwrap();
    /// // 0 -> 1 (in a), 1 -> 1 and 1 -> 0 (in b); nothing from a's end to b's start
    /// assert_eq!(chain.transitions().row(0), &[(1, 1.0)]);
    /// assert_eq!(chain.transitions().row(1), &[(0, 0.5), (1, 0.5)]);
    /// ```
    pub fn from_sequences(
        axes: &[(&str, Binning)],
        sequences: &[(&[Vec<f64>], SequenceEnd)],
    ) -> Result<Self> {
        Self::from_sequences_with(axes, sequences, &Prior::default())
    }

    /// [`EstimatedChain::from_sequences`] with the pseudo-counts of `prior` (see [`Prior`]).
    pub fn from_sequences_with(
        axes: &[(&str, Binning)],
        sequences: &[(&[Vec<f64>], SequenceEnd)],
        prior: &Prior,
    ) -> Result<Self> {
        let mut built = Vec::with_capacity(axes.len());
        for (k, (name, binning)) in axes.iter().enumerate() {
            let column: Vec<f64> = sequences
                .iter()
                .flat_map(|(seq, _)| seq.iter())
                .map(|s| s.get(k).copied().unwrap_or(f64::NAN))
                .collect();
            built.push(Axis::from_data(*name, binning, &column)?);
        }
        let mut est = ChainEstimator::new(CellGrid::new(built)?);
        for (seq, end) in sequences {
            est.add_sequence_with_end(seq, *end)?;
        }
        est.finish_with(prior)
    }

    /// `M_i`, the number of transitions counted out of each cell (the evidence behind row
    /// `i`); `None` for a chain read from a file that does not record them.
    pub fn row_transitions(&self) -> Option<&[u64]> {
        (self.row_transitions.len() == self.cells.len()).then_some(&self.row_transitions[..])
    }

    /// Notes on a thin chain: cells holding samples but fewer than `min_samples` of them, and
    /// rows of occupied cells estimated from fewer than `min_transitions` transitions, each
    /// with the counts. The policy's quality rests on the chain; a row estimated from three
    /// transitions is a guess.
    pub fn thin_warnings(&self, min_samples: usize, min_transitions: u64) -> Vec<String> {
        let mut out = Vec::new();
        let few: Vec<(usize, usize)> = self
            .cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.count > 0 && c.count < min_samples)
            .map(|(i, c)| (i, c.count))
            .collect();
        let occupied = self.occupied_cells();
        if !few.is_empty() {
            out.push(format!(
                "{} of {occupied} occupied cells hold fewer than {min_samples} samples \
                 (cell: samples) {}",
                few.len(),
                list_pairs(&few)
            ));
        }
        if let Some(rows) = self.row_transitions() {
            let thin: Vec<(usize, u64)> = rows
                .iter()
                .enumerate()
                .filter(|&(i, &m)| self.cells[i].count > 0 && m < min_transitions)
                .map(|(i, &m)| (i, m))
                .collect();
            if !thin.is_empty() {
                out.push(format!(
                    "{} of {occupied} rows are estimated from fewer than {min_transitions} \
                     transitions (cell: transitions) {}",
                    thin.len(),
                    list_pairs(&thin)
                ));
            }
        }
        out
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
            row_transitions: self.row_transitions.clone(),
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
            row_transitions: file.row_transitions,
        })
    }
}

/// `a: x, b: y, ...`, the first 12 and a count of the rest.
fn list_pairs<T: std::fmt::Display>(pairs: &[(usize, T)]) -> String {
    let mut s: Vec<String> = pairs
        .iter()
        .take(12)
        .map(|(i, m)| format!("{i}: {m}"))
        .collect();
    if pairs.len() > 12 {
        s.push(format!("and {} more", pairs.len() - 12));
    }
    s.join(", ")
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
    /// `M_i`, the transitions counted out of each cell (absent in older files).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub row_transitions: Vec<u64>,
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

    /// A constructed pair of missions whose pooled chain is known: each one's transitions
    /// counted within it, none across the joint; a loop adds the wrap-around; the row counts
    /// and the thin-chain notes follow.
    #[test]
    fn pooled_missions_and_sequence_ends() {
        let a: Vec<Vec<f64>> = vec![vec![0.2, 0.5], vec![0.4, 0.5], vec![1.6, 0.5]];
        let b: Vec<Vec<f64>> = vec![vec![1.2, 0.5], vec![1.4, 0.5], vec![0.6, 0.5]];
        let mut est = ChainEstimator::new(grid2());
        est.add_sequence_with_end(&a, SequenceEnd::Stop).unwrap();
        est.add_sequence_with_end(&b, SequenceEnd::Stop).unwrap();
        let c = est.finish().unwrap();
        // a: 0->0, 0->1; b: 1->1, 1->0; not a's end (1) -> b's start (1)
        assert_eq!(c.transitions().row(0), &[(0, 0.5), (1, 0.5)]);
        assert_eq!(c.transitions().row(1), &[(0, 0.5), (1, 0.5)]);
        assert_eq!(c.row_transitions(), Some(&[2u64, 2][..]));
        let mut est = ChainEstimator::new(grid2());
        est.add_sequence_with_end(&a, SequenceEnd::Loop).unwrap();
        est.add_sequence_with_end(&b, SequenceEnd::Stop).unwrap();
        let c = est.finish().unwrap();
        // a loops: its end (cell 1) -> its start (cell 0)
        assert_eq!(c.row_transitions(), Some(&[2u64, 3][..]));
        assert_eq!(c.transitions().row(1), &[(0, 2.0 / 3.0), (1, 1.0 / 3.0)]);
        let thin = c.thin_warnings(4, 3);
        assert_eq!(thin.len(), 2, "{thin:?}");
        assert!(thin[0].contains("0: 3, 1: 3"), "{thin:?}");
        assert!(
            thin[1].contains("0: 2") && !thin[1].contains("1: 3"),
            "{thin:?}"
        );
        assert!(c.thin_warnings(1, 1).is_empty());
        // the counts survive the file form
        let back = EstimatedChain::from_file(c.to_file()).unwrap();
        assert_eq!(back.row_transitions(), c.row_transitions());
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

    #[test]
    fn prior_smooths_over_neighbours_and_tops_up_thin_rows() {
        // Cells 0..5 on one axis; the data stays in cells 1 and 2.
        let grid = CellGrid::new(vec![Axis::uniform("x", 0.0, 5.0, 5).unwrap()]).unwrap();
        let data: Vec<Vec<f64>> = [1.5, 1.5, 2.5, 1.5, 2.5, 2.5, 1.5]
            .iter()
            .map(|&x| vec![x])
            .collect();
        let mut est = ChainEstimator::new(grid.clone());
        est.add_sequence(&data).unwrap();
        let plain = est.clone().finish().unwrap();
        let prior = Prior {
            pseudo_count: 1.5,
            min_count: 0.0,
            reach: 1,
        };
        let c = est.clone().finish_with(&prior).unwrap();
        // Row 1: counts 1->1 once, 1->2 twice (M = 3), prior 1.5 over cells 0, 1, 2.
        let row = c.transitions().row(1);
        assert_eq!(row.len(), 3);
        assert!((row[0].1 - 0.5 / 4.5).abs() < 1e-12);
        assert!((row[1].1 - 1.5 / 4.5).abs() < 1e-12);
        assert!((row[2].1 - 2.5 / 4.5).abs() < 1e-12);
        // Cell 0 is reached by the prior and leads back to cell 1; cell 3 back to cell 2;
        // cell 4 is not reached and keeps its self-loop.
        assert_eq!(c.transitions().row(0), &[(1, 1.0)]);
        assert_eq!(c.transitions().row(3), &[(2, 1.0)]);
        assert_eq!(c.self_loop_rows(), &[4]);
        assert_eq!(c.row_transitions(), plain.row_transitions());
        // A minimum count tops up the thin rows only (row 2 has 3 transitions).
        let top = Prior {
            pseudo_count: 0.0,
            min_count: 5.0,
            reach: 1,
        };
        let c = est.clone().finish_with(&top).unwrap();
        let row = c.transitions().row(2);
        // 2 pseudo-counts over cells 1, 2, 3; counts 2->1 once, 2->2 once... of 3.
        let m: f64 = 3.0;
        assert!((row.iter().map(|e| e.1).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(
            row.iter()
                .any(|e| e.0 == 3 && (e.1 - (2.0 / 3.0) / (m + 2.0)).abs() < 1e-12)
        );
        // No prior: the plain chain.
        assert_eq!(est.clone().finish_with(&Prior::default()).unwrap(), plain);
        let bad = Prior {
            pseudo_count: -1.0,
            ..Prior::default()
        };
        assert!(est.finish_with(&bad).is_err());
    }
}
