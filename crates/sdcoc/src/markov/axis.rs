//! Axes and cells of the operating-variable space: the partition `W_1, ..., W_N` of the
//! feasible range of the operating conditions (paper Section 3.3, the cells of eq. 34).
//!
//! A cell is a box of a product of axes; each axis is cut into bins by strictly increasing
//! edges. The axes' names are data (for example `"motor_power_w"`): this module knows nothing
//! about what they measure.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// One axis of the cell grid: a name and strictly increasing bin edges.
///
/// Bin `k` is `[edges[k], edges[k+1])`, except the last bin, which is closed on the right, so
/// that a value equal to the largest edge falls in the last bin.
///
/// ```
/// use sdcoc::markov::Axis;
/// let a = Axis::uniform("x", 0.0, 10.0, 5).unwrap();
/// assert_eq!(a.n_bins(), 5);
/// assert_eq!(a.bin(3.0), Some(1));
/// assert_eq!(a.bin(10.0), Some(4));
/// assert_eq!(a.bin(10.5), None);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    name: String,
    edges: Vec<f64>,
}

/// How an axis is cut into bins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Binning {
    /// This many equal bins spanning the range of the data.
    Count(usize),
    /// Explicit, strictly increasing edges (at least two).
    Edges(Vec<f64>),
}

impl Axis {
    /// An axis with explicit edges: at least two, finite and strictly increasing.
    pub fn from_edges(name: impl Into<String>, edges: Vec<f64>) -> Result<Self> {
        let name = name.into();
        if edges.len() < 2 {
            return Err(Error::InvalidParameter {
                name: format!("{name}.edges"),
                value: format!("{edges:?}"),
                reason: "at least two edges (one bin) are needed".into(),
            });
        }
        if let Some(e) = edges.iter().find(|e| !e.is_finite()) {
            return Err(Error::InvalidParameter {
                name: format!("{name}.edges"),
                value: e.to_string(),
                reason: "edges must be finite".into(),
            });
        }
        if let Some(w) = edges.windows(2).find(|w| w[1] <= w[0]) {
            return Err(Error::InvalidParameter {
                name: format!("{name}.edges"),
                value: format!("{} then {}", w[0], w[1]),
                reason: "edges must be strictly increasing".into(),
            });
        }
        Ok(Self { name, edges })
    }

    /// `n_bins` equal bins over `[lo, hi]`.
    ///
    /// If `lo == hi` (constant data), or the range is too narrow to hold `n_bins` distinct
    /// edges in floating point (data equal up to rounding), the range is widened to
    /// `[lo - 0.5, hi + 0.5]` so that the axis still has positive width.
    pub fn uniform(name: impl Into<String>, lo: f64, hi: f64, n_bins: usize) -> Result<Self> {
        let name = name.into();
        if n_bins == 0 {
            return Err(Error::InvalidParameter {
                name: format!("{name}.bins"),
                value: "0".into(),
                reason: "at least one bin is needed".into(),
            });
        }
        if !lo.is_finite() || !hi.is_finite() || hi < lo {
            return Err(Error::InvalidParameter {
                name: format!("{name}.range"),
                value: format!("[{lo}, {hi}]"),
                reason: "a finite range with lo <= hi is needed".into(),
            });
        }
        // Edges a few ulps apart are not reliably distinct: treat such data as constant.
        let scale = lo.abs().max(hi.abs()).max(1.0);
        let (lo, hi) = if hi - lo > 8.0 * n_bins as f64 * f64::EPSILON * scale {
            (lo, hi)
        } else {
            (lo - 0.5, hi + 0.5)
        };
        let w = (hi - lo) / n_bins as f64;
        let mut edges: Vec<f64> = (0..=n_bins).map(|k| lo + w * k as f64).collect();
        // Exact end points, whatever the rounding of lo + w * n.
        edges[n_bins] = hi;
        Self::from_edges(name, edges)
    }

    /// An axis cut by `binning` over the range of `values` (which must be finite and non-empty
    /// when `binning` is [`Binning::Count`]).
    pub fn from_data(name: impl Into<String>, binning: &Binning, values: &[f64]) -> Result<Self> {
        let name = name.into();
        match binning {
            Binning::Edges(e) => Self::from_edges(name, e.clone()),
            Binning::Count(n) => {
                if values.is_empty() {
                    return Err(Error::InvalidInput(format!(
                        "axis `{name}`: no data to take the range from"
                    )));
                }
                let mut lo = f64::INFINITY;
                let mut hi = f64::NEG_INFINITY;
                for (k, &v) in values.iter().enumerate() {
                    if !v.is_finite() {
                        return Err(Error::InvalidInput(format!(
                            "axis `{name}`: sample {k} is {v}, not a finite number"
                        )));
                    }
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
                Self::uniform(name, lo, hi, *n)
            }
        }
    }

    /// The axis name (data: for example a variable name with its unit).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The bin edges, strictly increasing.
    pub fn edges(&self) -> &[f64] {
        &self.edges
    }

    /// Number of bins (`edges().len() - 1`).
    pub fn n_bins(&self) -> usize {
        self.edges.len() - 1
    }

    /// The bin holding `x`, or `None` if `x` is outside `[first edge, last edge]` or NaN.
    pub fn bin(&self, x: f64) -> Option<usize> {
        let n = self.n_bins();
        let (lo, hi) = (self.edges[0], self.edges[n]);
        if !(lo..=hi).contains(&x) {
            return None;
        }
        // Number of edges <= x, minus one, is the bin; the right end goes to the last bin.
        let k = self.edges.partition_point(|&e| e <= x);
        Some(k.saturating_sub(1).min(n - 1))
    }

    /// The bin holding `x` after clamping it to the axis range; `None` only for NaN.
    pub fn bin_clamped(&self, x: f64) -> Option<usize> {
        if x.is_nan() {
            return None;
        }
        let n = self.n_bins();
        self.bin(x.clamp(self.edges[0], self.edges[n]))
    }

    /// The centre of bin `k`.
    ///
    /// # Panics
    /// If `k >= n_bins()`.
    pub fn centre(&self, k: usize) -> f64 {
        0.5 * (self.edges[k] + self.edges[k + 1])
    }
}

/// The cells: the product of the bins of several axes, numbered in row-major order (the last
/// axis varies fastest).
///
/// ```
/// use sdcoc::markov::{Axis, CellGrid};
/// let g = CellGrid::new(vec![
///     Axis::uniform("a", 0.0, 2.0, 2).unwrap(),
///     Axis::uniform("b", 0.0, 3.0, 3).unwrap(),
/// ])
/// .unwrap();
/// assert_eq!(g.n_cells(), 6);
/// assert_eq!(g.cell_of(&[1.5, 0.5]), Some(3));
/// assert_eq!(g.multi_index(3), vec![1, 0]);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellGrid {
    axes: Vec<Axis>,
}

impl CellGrid {
    /// A grid over the given axes (at least one).
    pub fn new(axes: Vec<Axis>) -> Result<Self> {
        if axes.is_empty() {
            return Err(Error::InvalidInput(
                "a cell grid needs at least one axis".into(),
            ));
        }
        Ok(Self { axes })
    }

    /// The axes, in order.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// Number of axes (the dimension of a sample).
    pub fn n_axes(&self) -> usize {
        self.axes.len()
    }

    /// Number of cells (the product of the axes' bin counts).
    pub fn n_cells(&self) -> usize {
        self.axes.iter().map(Axis::n_bins).product()
    }

    /// The row-major cell index of per-axis bin indices.
    ///
    /// # Panics
    /// In debug builds, if the lengths or indices are out of range.
    pub fn flat_index(&self, bins: &[usize]) -> usize {
        debug_assert_eq!(bins.len(), self.axes.len());
        bins.iter().zip(&self.axes).fold(0, |acc, (&b, a)| {
            debug_assert!(b < a.n_bins());
            acc * a.n_bins() + b
        })
    }

    /// The per-axis bin indices of cell `cell`.
    pub fn multi_index(&self, cell: usize) -> Vec<usize> {
        let mut out = vec![0; self.axes.len()];
        let mut rest = cell;
        for (slot, a) in out.iter_mut().zip(&self.axes).rev() {
            *slot = rest % a.n_bins();
            rest /= a.n_bins();
        }
        out
    }

    /// The cell holding `x` (one value per axis), or `None` if any coordinate is outside its
    /// axis or NaN, or if `x` has the wrong length.
    pub fn cell_of(&self, x: &[f64]) -> Option<usize> {
        if x.len() != self.axes.len() {
            return None;
        }
        let mut idx = 0;
        for (a, &v) in self.axes.iter().zip(x) {
            idx = idx * a.n_bins() + a.bin(v)?;
        }
        Some(idx)
    }

    /// The cell holding `x` after clamping each coordinate to its axis; `None` for NaN or a
    /// wrong length.
    pub fn cell_of_clamped(&self, x: &[f64]) -> Option<usize> {
        if x.len() != self.axes.len() {
            return None;
        }
        let mut idx = 0;
        for (a, &v) in self.axes.iter().zip(x) {
            idx = idx * a.n_bins() + a.bin_clamped(v)?;
        }
        Some(idx)
    }

    /// The centre of cell `cell` (one value per axis).
    pub fn centre(&self, cell: usize) -> Vec<f64> {
        self.multi_index(cell)
            .iter()
            .zip(&self.axes)
            .map(|(&b, a)| a.centre(b))
            .collect()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn data_equal_up_to_rounding_is_treated_as_constant() {
        // Two samples one ulp apart (a mission with one climb angle, found by a property
        // test): twelve equal bins cannot be cut from that range.
        let lo = 6.6922095022735215_f64;
        let hi = f64::from_bits(lo.to_bits() + 1);
        let a = Axis::from_data("g", &Binning::Count(12), &[lo, hi]).unwrap();
        assert_eq!(a.edges().len(), 13);
        assert_relative_eq!(a.edges()[0], lo - 0.5);
        assert_relative_eq!(a.edges()[12], hi + 0.5);
        // A narrow but representable range keeps its own edges.
        let b = Axis::uniform("g", 1.0, 1.0 + 1e-9, 4).unwrap();
        assert_relative_eq!(b.edges()[4], 1.0 + 1e-9, epsilon = 1e-15);
    }

    #[test]
    fn rejects_bad_edges() {
        assert!(Axis::from_edges("x", vec![0.0]).is_err());
        assert!(Axis::from_edges("x", vec![0.0, 0.0]).is_err());
        assert!(Axis::from_edges("x", vec![0.0, f64::NAN]).is_err());
        assert!(Axis::uniform("x", 0.0, 1.0, 0).is_err());
        assert!(Axis::uniform("x", 1.0, 0.0, 2).is_err());
        let e = Axis::from_edges("x", vec![1.0, 0.5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.edges") && e.contains("increasing"), "{e}");
    }

    #[test]
    fn bins_and_centres() {
        let a = Axis::from_edges("x", vec![0.0, 1.0, 3.0]).unwrap();
        assert_eq!(a.bin(-0.1), None);
        assert_eq!(a.bin(0.0), Some(0));
        assert_eq!(a.bin(1.0), Some(1));
        assert_eq!(a.bin(3.0), Some(1));
        assert_eq!(a.bin(f64::NAN), None);
        assert_eq!(a.bin_clamped(7.0), Some(1));
        assert_relative_eq!(a.centre(1), 2.0);
        let c = Axis::uniform("c", 2.0, 2.0, 3).unwrap();
        assert_relative_eq!(c.edges()[0], 1.5);
        assert_eq!(c.bin(2.0), Some(1));
    }

    #[test]
    fn row_major_round_trip() {
        let g = CellGrid::new(vec![
            Axis::uniform("a", 0.0, 1.0, 3).unwrap(),
            Axis::uniform("b", 0.0, 1.0, 4).unwrap(),
            Axis::uniform("c", 0.0, 1.0, 2).unwrap(),
        ])
        .unwrap();
        for cell in 0..g.n_cells() {
            assert_eq!(g.flat_index(&g.multi_index(cell)), cell);
            assert_eq!(g.cell_of(&g.centre(cell)), Some(cell));
        }
    }
}
