//! A solved problem (the output of the value iteration of paper Section 4): grid, chain,
//! value, policy table and settings, with saving and loading in the crate's binary format (see
//! [`crate::io`]) and export to NumPy `.npy` files.

use crate::grid::Grid;
use crate::io::{read_container, write_atomic_with, write_container};
use crate::policy::choice::NO_CONTROL;
use crate::solver::config::{Config, Termination};
use crate::{Error, Result, TransitionMatrix};
use ndarray::{ArrayD, IxDyn};
use ndarray_npy::WriteNpyExt;
use serde_json::json;
use std::path::Path;

/// Magic bytes of solution files.
pub const SOLUTION_MAGIC: [u8; 8] = *b"SDCOCSOL";

/// The result of value iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The state grid.
    pub grid: Grid,
    /// The disturbance chain `p_ij`.
    pub chain: TransitionMatrix,
    /// The settings used.
    pub config: Config,
    /// `V(x_k, w_i)` at `value[i * n_nodes + k]` (`[w][node]`, `k` row-major).
    pub value: Vec<f64>,
    /// Greedy control at each grid point, laid out like `value`; [`NO_CONTROL`] where
    /// `(x_k, w_i)` is inadmissible.
    pub policy: Vec<u32>,
    /// Number of iterations done (including those before a resume).
    pub iterations: usize,
    /// `max |V_n - V_{n-1}|` of each iteration.
    pub residuals: Vec<f64>,
    /// Seconds of each iteration.
    pub iteration_seconds: Vec<f64>,
    /// Total seconds of the run (setup and policy table included).
    pub seconds: f64,
    /// Why the iteration stopped.
    pub termination: Termination,
    /// Version of the crate that computed it.
    pub crate_version: String,
}

fn bad(path: &Path, reason: impl Into<String>) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

impl Solution {
    /// `V(x_k, w)` at grid node `k`.
    pub fn value_at(&self, w: usize, k: usize) -> f64 {
        self.value[w * self.grid.n_nodes() + k]
    }

    /// The values `V(., w)` on the grid.
    pub fn value_of(&self, w: usize) -> &[f64] {
        let n = self.grid.n_nodes();
        &self.value[w * n..(w + 1) * n]
    }

    /// The interpolated value `V(x, w)` (no admissibility check).
    pub fn interpolate(&self, x: &[f64], w: usize) -> f64 {
        self.grid
            .interpolate(self.value_of(w), x, self.config.interpolation)
    }

    /// The interpolated value `V(x, w)` over the admissible corners of `x`'s cell only (those
    /// whose policy entry is not [`NO_CONTROL`]); see [`Grid::interpolate_valid`]. This is the
    /// estimate to report at an admissible `x` next to the boundary of `G` whose cell has
    /// inadmissible corners (which store 0); 0 when no corner is admissible. The caller
    /// checks that `(x, w)` itself is admissible.
    pub fn interpolate_admissible(&self, x: &[f64], w: usize) -> f64 {
        let n = self.grid.n_nodes();
        let pol = &self.policy[w * n..(w + 1) * n];
        self.grid
            .interpolate_valid(self.value_of(w), x, self.config.interpolation, |k| {
                pol[k] != NO_CONTROL
            })
            .unwrap_or(0.0)
    }

    /// The last residual (`NaN` if no iteration was done).
    pub fn final_residual(&self) -> f64 {
        self.residuals.last().copied().unwrap_or(f64::NAN)
    }

    /// Saves in the crate's binary format ([`crate::io`]), atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let n_w = self.chain.n_states();
        let mut row_ptr = Vec::with_capacity(n_w + 1);
        let mut col = Vec::with_capacity(self.chain.nnz());
        let mut prob = Vec::with_capacity(self.chain.nnz());
        row_ptr.push(0.0);
        for row in self.chain.rows() {
            for &(j, p) in row {
                col.push(j as f64);
                prob.push(p);
            }
            row_ptr.push(col.len() as f64);
        }
        let policy: Vec<f64> = self.policy.iter().map(|&u| u as f64).collect();
        let axes: Vec<(String, &[f64])> = self
            .grid
            .axes()
            .iter()
            .enumerate()
            .map(|(a, ax)| (format!("axis_{a}"), ax.points()))
            .collect();
        let mut arrays: Vec<(&str, &[f64])> = axes.iter().map(|(n, a)| (n.as_str(), *a)).collect();
        arrays.extend_from_slice(&[
            ("chain_row_ptr", &row_ptr[..]),
            ("chain_col", &col[..]),
            ("chain_p", &prob[..]),
            ("value", &self.value[..]),
            ("policy", &policy[..]),
            ("residuals", &self.residuals[..]),
            ("iteration_seconds", &self.iteration_seconds[..]),
        ]);
        let meta = json!({
            "kind": "solution",
            "crate_version": self.crate_version,
            "dim": self.grid.dim(),
            "shape": self.grid.shape(),
            "n_disturbances": n_w,
            "config": self.config,
            "iterations": self.iterations,
            "seconds": self.seconds,
            "termination": self.termination,
            "value_layout": "[w][node], node row-major (last axis fastest)",
        });
        write_container(path, &SOLUTION_MAGIC, meta, &arrays)
    }

    /// Loads a file written by [`Solution::save`], refusing truncated, altered or
    /// inconsistent files with an error naming the file.
    pub fn load(path: &Path) -> Result<Self> {
        let mut c = read_container(path, &SOLUTION_MAGIC)?;
        let dim = c.meta["dim"]
            .as_u64()
            .ok_or_else(|| bad(path, "metadata lacks `dim`"))? as usize;
        let mut axes = Vec::with_capacity(dim);
        for a in 0..dim {
            axes.push(c.take(path, &format!("axis_{a}"))?);
        }
        let grid = Grid::from_points(axes).map_err(|e| bad(path, format!("bad grid: {e}")))?;
        let row_ptr = c.take(path, "chain_row_ptr")?;
        let col = c.take(path, "chain_col")?;
        let prob = c.take(path, "chain_p")?;
        if col.len() != prob.len() || row_ptr.last().copied() != Some(col.len() as f64) {
            return Err(bad(path, "chain arrays are inconsistent"));
        }
        let mut rows = Vec::with_capacity(row_ptr.len().saturating_sub(1));
        for w in row_ptr.windows(2) {
            let (a, b) = (w[0] as usize, w[1] as usize);
            if a > b || b > col.len() {
                return Err(bad(path, "chain row pointers are inconsistent"));
            }
            rows.push((a..b).map(|k| (col[k] as usize, prob[k])).collect());
        }
        let chain =
            TransitionMatrix::from_rows(rows).map_err(|e| bad(path, format!("bad chain: {e}")))?;
        let value = c.take(path, "value")?;
        let policy: Vec<u32> = c
            .take(path, "policy")?
            .into_iter()
            .map(|u| u as u32)
            .collect();
        let size = grid.n_nodes() * chain.n_states();
        if value.len() != size || policy.len() != size {
            return Err(bad(path, "value or policy has the wrong length"));
        }
        let residuals = c.take(path, "residuals")?;
        let iteration_seconds = c.take(path, "iteration_seconds")?;
        let config: Config = serde_json::from_value(c.meta["config"].clone())
            .map_err(|e| bad(path, format!("bad config: {e}")))?;
        let termination: Termination = serde_json::from_value(c.meta["termination"].clone())
            .map_err(|e| bad(path, format!("bad termination: {e}")))?;
        Ok(Self {
            grid,
            chain,
            config,
            value,
            policy,
            iterations: c.meta["iterations"].as_u64().unwrap_or(0) as usize,
            residuals,
            iteration_seconds,
            seconds: c.meta["seconds"].as_f64().unwrap_or(f64::NAN),
            termination,
            crate_version: c.meta["crate_version"].as_str().unwrap_or("").to_string(),
        })
    }

    /// Writes NumPy arrays into directory `dir` (created if missing), each atomically:
    /// `value.npy` (`f64`, shape `[n_w, n_0, ..., n_{d-1}]`), `policy.npy` (`i64`, same shape,
    /// -1 at inadmissible points), `axis_<a>.npy` (`f64`), `residuals.npy` (`f64`).
    pub fn write_npy(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::Io {
            path: dir.to_path_buf(),
            source: e,
        })?;
        let mut shape = vec![self.chain.n_states()];
        shape.extend(self.grid.shape());
        let shape_err = |e: ndarray::ShapeError| Error::InvalidInput(format!("npy shape: {e}"));
        let value = ArrayD::from_shape_vec(IxDyn(&shape), self.value.clone()).map_err(shape_err)?;
        let policy_i: Vec<i64> = self
            .policy
            .iter()
            .map(|&u| if u == NO_CONTROL { -1 } else { i64::from(u) })
            .collect();
        let policy = ArrayD::from_shape_vec(IxDyn(&shape), policy_i).map_err(shape_err)?;
        write_npy_file(&dir.join("value.npy"), &value)?;
        write_npy_file(&dir.join("policy.npy"), &policy)?;
        for (a, ax) in self.grid.axes().iter().enumerate() {
            let arr = ndarray::Array1::from(ax.points().to_vec());
            write_npy_file(&dir.join(format!("axis_{a}.npy")), &arr)?;
        }
        let res = ndarray::Array1::from(self.residuals.clone());
        write_npy_file(&dir.join("residuals.npy"), &res)
    }
}

fn write_npy_file<T: WriteNpyExt>(path: &Path, array: &T) -> Result<()> {
    write_atomic_with(path, |f| {
        let mut b = std::io::BufWriter::new(f);
        array.write_npy(&mut b).map_err(std::io::Error::other)?;
        std::io::Write::flush(&mut b)
    })
}
