//! Rectilinear state grids and their interpolation (paper Section 4: "linear or cubic
//! interpolation is employed to approximate `V_{n-1}(f(x^k, u^m, w^i), w^j)`").
//!
//! A [`Grid`] is the tensor product of [`Axis`] values, each a strictly increasing list of at
//! least two points (not necessarily uniform). Nodes are numbered row-major: the last axis
//! varies fastest, so node `(i_0, ..., i_{d-1})` has flat index
//! `sum_a i_a * stride_a` with `stride_{d-1} = 1`.
//!
//! Interpolation is expressed as a [`Stencil`]: the flat indices of the nodes that enter the
//! interpolated value and their weights, so that `F(x) = sum_c weight_c * v[node_c]`.
//! [`Interpolation::Linear`] (the default) is multilinear: `2^d` corners with non-negative
//! weights summing to 1. [`Interpolation::Cubic`] is opt-in: tensor-product 4-point Lagrange
//! interpolation on the (possibly non-uniform) nodes around `x`, `4^d` nodes whose weights may be
//! negative (an axis with 2 points stays linear, one with 3 points is quadratic).
//!
//! **Outside the grid, coordinates are clamped to the boundary**: a point beyond the last node
//! of an axis takes the value on that boundary. The grid never decides exits; the problem's
//! admissibility does.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The largest number of dimensions a [`Grid`] accepts (a cubic stencil has `4^d` nodes).
pub const MAX_DIM: usize = 12;

/// One coordinate axis: strictly increasing, finite points, at least two of them.
///
/// ```
/// use sdcoc::grid::Axis;
/// let a = Axis::new(vec![0.0, 0.5, 2.0]).unwrap();
/// assert_eq!(a.len(), 3);
/// assert!(Axis::new(vec![0.0, 0.0]).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    points: Vec<f64>,
}

impl Axis {
    /// An axis through the given points, which must be finite, strictly increasing and at
    /// least two.
    pub fn new(points: Vec<f64>) -> Result<Self> {
        if points.len() < 2 {
            return Err(Error::InvalidInput(format!(
                "an axis needs at least 2 points, got {}",
                points.len()
            )));
        }
        if let Some(p) = points.iter().find(|p| !p.is_finite()) {
            return Err(Error::InvalidInput(format!("axis point {p} is not finite")));
        }
        if let Some(k) = points.windows(2).position(|w| w[1] <= w[0]) {
            return Err(Error::InvalidInput(format!(
                "axis points must be strictly increasing: point {} = {} is followed by {}",
                k,
                points[k],
                points[k + 1]
            )));
        }
        Ok(Self { points })
    }

    /// `n` evenly spaced points from `lo` to `hi` inclusive (`n >= 2`, `lo < hi`).
    pub fn uniform(lo: f64, hi: f64, n: usize) -> Result<Self> {
        if n < 2 || lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
            return Err(Error::InvalidParameter {
                name: "uniform axis".into(),
                value: format!("lo = {lo}, hi = {hi}, n = {n}"),
                reason: "needs lo < hi and n >= 2".into(),
            });
        }
        let h = (hi - lo) / (n - 1) as f64;
        let mut pts: Vec<f64> = (0..n).map(|k| lo + h * k as f64).collect();
        pts[n - 1] = hi;
        Self::new(pts)
    }

    /// The points.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: an axis has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The first point.
    pub fn min(&self) -> f64 {
        self.points[0]
    }

    /// The last point.
    pub fn max(&self) -> f64 {
        self.points[self.points.len() - 1]
    }

    /// The cell `c` (with `0 <= c <= len - 2`) containing `x` and the local coordinate
    /// `t in [0, 1]` such that `x = p_c + t (p_{c+1} - p_c)`, clamping `x` to the axis.
    #[inline]
    pub fn locate(&self, x: f64) -> (usize, f64) {
        let p = &self.points;
        let n = p.len();
        if x.is_nan() || x <= p[0] {
            return (0, 0.0);
        }
        if x >= p[n - 1] {
            return (n - 2, 1.0);
        }
        let c = (p.partition_point(|&q| q <= x) - 1).min(n - 2);
        let t = (x - p[c]) / (p[c + 1] - p[c]);
        (c, t)
    }

    /// One-dimensional weights at position `(cell, t)` (see [`Axis::locate`]): the first node
    /// index, the number of nodes (2 to 4) and their weights.
    #[inline]
    pub fn weights(&self, cell: usize, t: f64, kind: Interpolation) -> (usize, usize, [f64; 4]) {
        let n = self.points.len();
        match kind {
            Interpolation::Linear => (cell, 2, [1.0 - t, t, 0.0, 0.0]),
            Interpolation::Cubic if n == 2 => (cell, 2, [1.0 - t, t, 0.0, 0.0]),
            Interpolation::Cubic => {
                let width = n.min(4);
                let start = cell.saturating_sub(1).min(n - width);
                let p = &self.points;
                let x = p[cell] + t * (p[cell + 1] - p[cell]);
                let mut w = [0.0; 4];
                for (a, wa) in w.iter_mut().enumerate().take(width) {
                    let mut l = 1.0;
                    for b in 0..width {
                        if b != a {
                            l *= (x - p[start + b]) / (p[start + a] - p[start + b]);
                        }
                    }
                    *wa = l;
                }
                (start, width, w)
            }
        }
    }
}

/// How values between grid nodes are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Multilinear: `2^d` corners, weights in `[0, 1]` summing to 1 (default).
    #[default]
    Linear,
    /// Tensor-product 4-point Lagrange (cubic) interpolation, `4^d` nodes; opt-in.
    Cubic,
}

/// Interpolation stencil: node indices and weights with `F(x) = sum weight * v[node]`.
///
/// Reuse one stencil across calls of [`Grid::stencil_into`] to avoid allocation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stencil {
    /// `(flat node index, weight)` pairs.
    pub corners: Vec<(usize, f64)>,
}

impl Stencil {
    /// An empty stencil.
    pub fn new() -> Self {
        Self::default()
    }

    /// Applies the stencil to node values laid out as the grid's flat index.
    #[inline]
    pub fn apply(&self, values: &[f64]) -> f64 {
        self.corners.iter().map(|&(k, w)| w * values[k]).sum()
    }
}

/// A rectilinear grid: the tensor product of its axes.
///
/// ```
/// use sdcoc::grid::{Axis, Grid, Interpolation};
/// let g = Grid::new(vec![Axis::uniform(0.0, 1.0, 3).unwrap(), Axis::new(vec![0.0, 1.0, 4.0]).unwrap()]).unwrap();
/// assert_eq!(g.n_nodes(), 9);
/// // values of the affine function 1 + 2 x + 3 y at the nodes
/// let v: Vec<f64> = (0..g.n_nodes()).map(|k| { let p = g.node(k); 1.0 + 2.0 * p[0] + 3.0 * p[1] }).collect();
/// let f = g.interpolate(&v, &[0.3, 2.5], Interpolation::Linear);
/// assert!((f - (1.0 + 0.6 + 7.5)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    axes: Vec<Axis>,
    strides: Vec<usize>,
    n_nodes: usize,
}

impl Grid {
    /// A grid over the given axes (1 to [`MAX_DIM`] of them).
    pub fn new(axes: Vec<Axis>) -> Result<Self> {
        if axes.is_empty() || axes.len() > MAX_DIM {
            return Err(Error::InvalidInput(format!(
                "a grid needs 1 to {MAX_DIM} axes, got {}",
                axes.len()
            )));
        }
        let d = axes.len();
        let mut strides = vec![1usize; d];
        let mut n: usize = 1;
        for a in (0..d).rev() {
            strides[a] = n;
            n = n
                .checked_mul(axes[a].len())
                .ok_or_else(|| Error::InvalidInput("grid has too many nodes".into()))?;
        }
        if n > u32::MAX as usize {
            return Err(Error::InvalidInput(format!(
                "grid has {n} nodes, more than the supported {}",
                u32::MAX
            )));
        }
        Ok(Self {
            axes,
            strides,
            n_nodes: n,
        })
    }

    /// Builds a grid from lists of axis points.
    pub fn from_points(points: Vec<Vec<f64>>) -> Result<Self> {
        Self::new(points.into_iter().map(Axis::new).collect::<Result<_>>()?)
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.axes.len()
    }

    /// The axes.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The number of points of each axis.
    pub fn shape(&self) -> Vec<usize> {
        self.axes.iter().map(Axis::len).collect()
    }

    /// Row-major strides of the flat node index (last axis fastest).
    pub fn strides(&self) -> &[usize] {
        &self.strides
    }

    /// Total number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// The multi-index of flat node `k`.
    pub fn multi_index(&self, mut k: usize) -> Vec<usize> {
        let mut idx = vec![0; self.dim()];
        for (a, s) in self.strides.iter().enumerate() {
            idx[a] = k / s;
            k %= s;
        }
        idx
    }

    /// Writes the coordinates of flat node `k` into `out` (length `dim`).
    #[inline]
    pub fn node_into(&self, mut k: usize, out: &mut [f64]) {
        for (a, s) in self.strides.iter().enumerate() {
            out[a] = self.axes[a].points[k / s];
            k %= s;
        }
    }

    /// The coordinates of flat node `k`.
    pub fn node(&self, k: usize) -> Vec<f64> {
        let mut out = vec![0.0; self.dim()];
        self.node_into(k, &mut out);
        out
    }

    /// Fills `stencil` with the nodes and weights interpolating at `x` (clamped to the grid).
    pub fn stencil_into(&self, x: &[f64], kind: Interpolation, stencil: &mut Stencil) {
        debug_assert_eq!(x.len(), self.dim());
        let d = self.dim();
        let mut starts = [0usize; MAX_DIM];
        let mut widths = [0usize; MAX_DIM];
        let mut weights = [[0.0f64; 4]; MAX_DIM];
        for a in 0..d {
            let (c, t) = self.axes[a].locate(x[a]);
            let (s, wd, w) = self.axes[a].weights(c, t, kind);
            starts[a] = s;
            widths[a] = wd;
            weights[a] = w;
        }
        stencil.corners.clear();
        push_corners(
            &self.strides[..d],
            &starts[..d],
            &widths[..d],
            &weights[..d],
            0,
            1.0,
            &mut stencil.corners,
        );
    }

    /// The stencil at `x` (allocates; see [`Grid::stencil_into`]).
    pub fn stencil(&self, x: &[f64], kind: Interpolation) -> Stencil {
        let mut s = Stencil::new();
        self.stencil_into(x, kind, &mut s);
        s
    }

    /// Interpolates node values `values` (length `n_nodes`) at `x`.
    pub fn interpolate(&self, values: &[f64], x: &[f64], kind: Interpolation) -> f64 {
        self.stencil(x, kind).apply(values)
    }

    /// Interpolates at `x` over the nodes `valid` accepts only: the stencil's weights on the
    /// other nodes are dropped and the rest rescaled to sum to 1. `None` when no node of the
    /// stencil is valid. With every node valid this is [`Grid::interpolate`].
    ///
    /// This is the value at an admissible point of a *cut cell*, one whose corners are not
    /// all admissible: the value stored at an inadmissible node is 0 (the exit's value), and
    /// mixing it in pulls the estimate toward 0 in proportion to the distance to that node,
    /// however close the point is to an admissible one. A cubic stencil with a rejected node
    /// falls back to the linear one (cubic weights can be negative, so rescaling them is not
    /// an interpolation).
    ///
    /// ```
    /// use sdcoc::grid::{Grid, Interpolation};
    /// let g = Grid::from_points(vec![vec![0.0, 1.0, 2.0]]).unwrap();
    /// let v = [3.0, 5.0, 0.0]; // node 2 inadmissible, stored as 0
    /// let ok = |k: usize| k != 2;
    /// assert_eq!(g.interpolate(&v, &[1.5], Interpolation::Linear), 2.5);
    /// assert_eq!(g.interpolate_valid(&v, &[1.5], Interpolation::Linear, ok), Some(5.0));
    /// assert_eq!(g.interpolate_valid(&v, &[0.5], Interpolation::Linear, ok), Some(4.0));
    /// ```
    pub fn interpolate_valid(
        &self,
        values: &[f64],
        x: &[f64],
        kind: Interpolation,
        valid: impl Fn(usize) -> bool,
    ) -> Option<f64> {
        let mut st = self.stencil(x, kind);
        if kind == Interpolation::Cubic && st.corners.iter().any(|&(k, _)| !valid(k)) {
            self.stencil_into(x, Interpolation::Linear, &mut st);
        }
        let (mut num, mut den, mut all) = (0.0, 0.0, true);
        for &(k, w) in &st.corners {
            if valid(k) {
                num += w * values[k];
                den += w;
            } else {
                all = false;
            }
        }
        if all {
            // the weights sum to 1 up to rounding: no rescaling, the plain interpolation's bits
            return Some(num);
        }
        (den > 0.0).then(|| num / den)
    }
}

fn push_corners(
    strides: &[usize],
    starts: &[usize],
    widths: &[usize],
    weights: &[[f64; 4]],
    offset: usize,
    weight: f64,
    out: &mut Vec<(usize, f64)>,
) {
    match strides.split_first() {
        None => out.push((offset, weight)),
        Some((&s, rest)) => {
            for b in 0..widths[0] {
                push_corners(
                    rest,
                    &starts[1..],
                    &widths[1..],
                    &weights[1..],
                    offset + (starts[0] + b) * s,
                    weight * weights[0][b],
                    out,
                );
            }
        }
    }
}

/// Interpolation from per-axis positions, the fast path's inner kernel: `cells[a], ts[a]` as
/// returned by [`Axis::locate`].
#[inline]
pub(crate) fn eval_positions(
    grid: &Grid,
    kind: Interpolation,
    cells: &[u32],
    ts: &[f64],
    values: &[f64],
) -> f64 {
    let d = grid.dim();
    if kind == Interpolation::Linear {
        return eval_linear(grid.strides(), cells, ts, values);
    }
    let mut starts = [0usize; MAX_DIM];
    let mut widths = [0usize; MAX_DIM];
    let mut weights = [[0.0f64; 4]; MAX_DIM];
    for a in 0..d {
        let (s, wd, w) = grid.axes[a].weights(cells[a] as usize, ts[a], kind);
        starts[a] = s;
        widths[a] = wd;
        weights[a] = w;
    }
    eval_rec(
        grid.strides(),
        &starts[..d],
        &widths[..d],
        &weights[..d],
        0,
        values,
    )
}

/// Multilinear interpolation from per-axis cells and local coordinates.
#[inline(always)]
pub(crate) fn eval_linear(strides: &[usize], cells: &[u32], ts: &[f64], values: &[f64]) -> f64 {
    match strides.len() {
        1 => {
            let k = cells[0] as usize;
            (1.0 - ts[0]) * values[k] + ts[0] * values[k + 1]
        }
        2 => {
            let (s0, k) = (
                strides[0],
                cells[0] as usize * strides[0] + cells[1] as usize,
            );
            let (t0, t1) = (ts[0], ts[1]);
            let a = (1.0 - t1) * values[k] + t1 * values[k + 1];
            let b = (1.0 - t1) * values[k + s0] + t1 * values[k + s0 + 1];
            (1.0 - t0) * a + t0 * b
        }
        3 => {
            let (s0, s1) = (strides[0], strides[1]);
            let k = cells[0] as usize * s0 + cells[1] as usize * s1 + cells[2] as usize;
            let (t0, t1, t2) = (ts[0], ts[1], ts[2]);
            let l = |k: usize| (1.0 - t2) * values[k] + t2 * values[k + 1];
            let a = (1.0 - t1) * l(k) + t1 * l(k + s1);
            let b = (1.0 - t1) * l(k + s0) + t1 * l(k + s0 + s1);
            (1.0 - t0) * a + t0 * b
        }
        _ => lin_rec(strides, cells, ts, 0, values),
    }
}

fn lin_rec(strides: &[usize], cells: &[u32], ts: &[f64], offset: usize, values: &[f64]) -> f64 {
    match strides.split_first() {
        None => values[offset],
        Some((&s, rest)) => {
            let base = offset + cells[0] as usize * s;
            let lo = lin_rec(rest, &cells[1..], &ts[1..], base, values);
            let hi = lin_rec(rest, &cells[1..], &ts[1..], base + s, values);
            (1.0 - ts[0]) * lo + ts[0] * hi
        }
    }
}

fn eval_rec(
    strides: &[usize],
    starts: &[usize],
    widths: &[usize],
    weights: &[[f64; 4]],
    offset: usize,
    values: &[f64],
) -> f64 {
    match strides.split_first() {
        None => values[offset],
        Some((&s, rest)) => {
            let mut acc = 0.0;
            for b in 0..widths[0] {
                acc += weights[0][b]
                    * eval_rec(
                        rest,
                        &starts[1..],
                        &widths[1..],
                        &weights[1..],
                        offset + (starts[0] + b) * s,
                        values,
                    );
            }
            acc
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn grid3() -> Grid {
        Grid::from_points(vec![
            vec![0.0, 0.5, 2.0],
            vec![-1.0, 0.0, 1.0, 3.0],
            vec![0.0, 1.0, 1.5, 2.0, 4.0],
        ])
        .unwrap()
    }

    fn affine(p: &[f64]) -> f64 {
        1.0 + 2.0 * p[0] - 0.5 * p[1] + 3.0 * p[2]
    }

    #[test]
    fn axis_validation() {
        assert!(Axis::new(vec![1.0]).is_err());
        assert!(Axis::new(vec![0.0, 1.0, 0.5]).is_err());
        assert!(Axis::new(vec![0.0, f64::NAN]).is_err());
        assert!(Axis::uniform(1.0, 0.0, 3).is_err());
        let a = Axis::uniform(0.0, 1.0, 11).unwrap();
        assert_relative_eq!(a.max(), 1.0);
        assert!(Grid::new(vec![]).is_err());
    }

    #[test]
    fn locate_clamps() {
        let a = Axis::new(vec![0.0, 1.0, 3.0]).unwrap();
        assert_eq!(a.locate(-5.0), (0, 0.0));
        assert_eq!(a.locate(9.0), (1, 1.0));
        let (c, t) = a.locate(2.0);
        assert_eq!(c, 1);
        assert_relative_eq!(t, 0.5);
        let (c, t) = a.locate(1.0);
        assert_eq!(c, 1);
        assert_relative_eq!(t, 0.0);
    }

    #[test]
    fn flat_index_is_row_major() {
        let g = grid3();
        assert_eq!(g.strides(), &[20, 5, 1]);
        assert_eq!(g.multi_index(27), vec![1, 1, 2]);
        assert_eq!(g.node(27), vec![0.5, 0.0, 1.5]);
    }

    #[test]
    fn linear_reproduces_affine_and_nodes() {
        let g = grid3();
        let v: Vec<f64> = (0..g.n_nodes()).map(|k| affine(&g.node(k))).collect();
        for k in 0..g.n_nodes() {
            let p = g.node(k);
            assert_relative_eq!(
                g.interpolate(&v, &p, Interpolation::Linear),
                v[k],
                epsilon = 1e-12
            );
            assert_relative_eq!(
                g.interpolate(&v, &p, Interpolation::Cubic),
                v[k],
                epsilon = 1e-12
            );
        }
        for x in [[0.3, -0.7, 0.2], [1.9, 2.5, 3.9], [0.5, 0.0, 1.75]] {
            assert_relative_eq!(
                g.interpolate(&v, &x, Interpolation::Linear),
                affine(&x),
                epsilon = 1e-12
            );
            assert_relative_eq!(
                g.interpolate(&v, &x, Interpolation::Cubic),
                affine(&x),
                epsilon = 1e-12
            );
            let s = g.stencil(&x, Interpolation::Linear);
            assert_eq!(s.corners.len(), 8);
            assert_relative_eq!(
                s.corners.iter().map(|c| c.1).sum::<f64>(),
                1.0,
                epsilon = 1e-14
            );
        }
        // outside: clamped
        let out = g.interpolate(&v, &[5.0, -3.0, 1.0], Interpolation::Linear);
        assert_relative_eq!(out, affine(&[2.0, -1.0, 1.0]), epsilon = 1e-12);
    }

    #[test]
    fn cubic_reproduces_cubic_polynomial_in_1d() {
        let g = Grid::from_points(vec![vec![0.0, 0.4, 1.0, 1.7, 2.0, 3.5]]).unwrap();
        let f = |x: f64| 1.0 - x + 0.5 * x * x - 0.2 * x * x * x;
        let v: Vec<f64> = g.axes()[0].points().iter().map(|&x| f(x)).collect();
        for x in [0.1, 0.77, 1.3, 1.99, 3.0] {
            assert_relative_eq!(
                g.interpolate(&v, &[x], Interpolation::Cubic),
                f(x),
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn positions_match_stencil() {
        let g = grid3();
        let v: Vec<f64> = (0..g.n_nodes()).map(|k| (k as f64 * 0.37).sin()).collect();
        for kind in [Interpolation::Linear, Interpolation::Cubic] {
            for x in [[0.3, -0.7, 0.2], [1.9, 2.5, 3.9], [0.5, 0.0, 1.75]] {
                let mut cells = [0u32; 3];
                let mut ts = [0.0; 3];
                for a in 0..3 {
                    let (c, t) = g.axes()[a].locate(x[a]);
                    cells[a] = c as u32;
                    ts[a] = t;
                }
                assert_relative_eq!(
                    eval_positions(&g, kind, &cells, &ts, &v),
                    g.interpolate(&v, &x, kind),
                    epsilon = 1e-13
                );
            }
        }
    }
}
