//! The *lookahead* export: the one-step lookahead of the paper's Section 4 done onboard,
//! `Q(x, w_i, u) = r + delta sum_j p_ij F(f(x, u, w_i), w_j)` with `F` the multilinear
//! interpolation of the converged value `V(., w_j)` where `(f(x, u, w_i), w_j)` is admissible
//! and 0 elsewhere (and 0 after a step that exits), the control picked by the solver's
//! tie-break ([`choose`]). What is onboard:
//!
//! * the one-step model `f` and the admissible set, behind the trait [`OneStep`] (for the
//!   sUAV, [`crate::uav::HybridUav`]), in `f64`;
//! * the value, quantized to 16 bits ([`QuantizedValue`]: `V = offset + scale * code`, the
//!   code rounded to nearest, so each stored value is within `scale / 2` of the solver's),
//!   stored per disturbance state only on the box of nodes that an admissible successor's
//!   stencil can reach;
//! * the chain's rows ([`ChainRows`]): the expectation over the next cell is taken onboard,
//!   because the admissibility of the successor depends on the next cell (the sUAV's `P_FC`
//!   bound depends on its climb angle), which a folded table would have to split by bound.
//!
//! **Error bound.** Each `F` is a convex combination of stored values, so it is within
//! `scale / 2` of the solver's; `sum_j p_ij <= 1`, so each `Q` is within `delta scale / 2` and a
//! difference of two `Q`s within `delta scale` ([`QuantizedValue::q_difference_bound`]). The
//! arithmetic is the solver's, in the same order, in `f64`; a difference of decision from the
//! in-memory policy is possible only where two `Q`s are within that bound of the tie-break's
//! threshold.

use crate::{CellMap, Error, MAX_CONTROLS, MAX_DIM};

/// A one-step model: the successor `f(x, u, w)` and the admissible set `G`.
pub trait OneStep {
    /// Number of state coordinates (at most [`MAX_DIM`]).
    fn dim(&self) -> usize;
    /// Number of controls (at most [`MAX_CONTROLS`]).
    fn n_controls(&self) -> usize;
    /// Number of disturbance states.
    fn n_w(&self) -> usize;
    /// Writes `f(x, u, w)` to `next` (`dim` entries) and returns `true`, or returns `false`
    /// when the step is an exit (the flight ends in it). Never panics on any input.
    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> bool;
    /// Whether `(x, w)` is in `G` (`false` for a bad index or a non-finite `x`).
    fn admissible(&self, x: &[f64], w: usize) -> bool;
    /// Coordinate `k` of a single-precision measurement `v` in disturbance state `w`, as the
    /// model takes it. The default widens it exactly; a model whose `G` is a box should map
    /// the `f32` rounding of each bound to the bound itself, so that a state on the boundary
    /// of `G` (a full battery, `SOC = SOC_max = 0.8`, which reads `0.800000012` in `f32`) is
    /// not refused as outside `G`.
    fn widen(&self, k: usize, v: f32, w: usize) -> f64 {
        let _ = (k, w);
        f64::from(v)
    }
}

/// The solver's tie-break (`sdcoc::policy::choose`): among `{u : max q - q[u] <= epsilon}`,
/// the closest index to `neutral`, ties toward the smaller index.
pub fn choose(q: &[f64], neutral: usize, epsilon: f64) -> usize {
    let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut pick = usize::MAX;
    let mut pick_dist = usize::MAX;
    for (u, &qu) in q.iter().enumerate() {
        if best - qu <= epsilon {
            let dist = u.abs_diff(neutral);
            if dist < pick_dist {
                pick = u;
                pick_dist = dist;
            }
        }
    }
    if pick == usize::MAX { neutral } else { pick }
}

/// The value table, quantized to 16 bits, per disturbance state on a box of nodes.
#[derive(Debug, Clone, Copy)]
pub struct QuantizedValue<'a> {
    /// The state grid's axes (strictly increasing, at least two nodes each).
    pub axes: &'a [&'a [f64]],
    /// `V = offset + scale * code`.
    pub offset: f64,
    /// The quantization step.
    pub scale: f64,
    /// Per disturbance state and axis, the first stored node index and the number of stored
    /// nodes (`2 dim` entries per state): the nodes of the grid cells that meet `G(w)`.
    pub boxes: &'a [u16],
    /// Where each disturbance state's codes begin in `codes` (`n_w + 1` entries).
    pub starts: &'a [u32],
    /// The codes, per disturbance state row-major over its box (the last axis fastest).
    pub codes: &'a [u16],
}

impl QuantizedValue<'_> {
    /// The bound on the difference of two dequantized `Q`-values' error, `delta * scale`.
    pub fn q_difference_bound(&self, delta: f64) -> f64 {
        delta.abs() * self.scale
    }

    /// The value stored at node `idx` (one index per axis) of disturbance state `w`;
    /// [`Error::BadTable`] outside its box.
    pub fn value(&self, w: usize, idx: &[usize]) -> Result<f64, Error> {
        let d = self.axes.len();
        let b = self
            .boxes
            .get(2 * d * w..2 * d * (w + 1))
            .ok_or(Error::BadTable)?;
        let mut flat = 0usize;
        for (a, &i) in idx.iter().enumerate().take(d) {
            let (lo, n) = (usize::from(b[2 * a]), usize::from(b[2 * a + 1]));
            let k = i
                .checked_sub(lo)
                .filter(|&k| k < n)
                .ok_or(Error::BadTable)?;
            flat = flat * n + k;
        }
        let start = *self.starts.get(w).ok_or(Error::BadTable)? as usize;
        let code = *self.codes.get(start + flat).ok_or(Error::BadTable)?;
        Ok(self.offset + self.scale * f64::from(code))
    }

    /// The multilinear interpolation of `V(., w)` at `x` (clamped to the grid), with the
    /// solver's weights and order of summation.
    pub fn interpolate(&self, w: usize, x: &[f64]) -> Result<f64, Error> {
        let d = self.axes.len();
        if d == 0 || d > MAX_DIM || x.len() != d {
            return Err(Error::BadArgument);
        }
        let mut cell = [0usize; MAX_DIM];
        let mut wt = [[0f64; 2]; MAX_DIM];
        for (a, (ax, &v)) in self.axes.iter().zip(x).enumerate() {
            let (c, t) = locate(ax, v).ok_or(Error::BadTable)?;
            cell[a] = c;
            wt[a] = [1.0 - t, t];
        }
        let mut sum = 0.0;
        let mut idx = [0usize; MAX_DIM];
        for corner in 0..(1usize << d) {
            let mut weight = 1.0;
            for a in 0..d {
                let up = (corner >> (d - 1 - a)) & 1;
                weight *= wt[a][up];
                idx[a] = cell[a] + up;
            }
            sum += weight * self.value(w, &idx[..d])?;
        }
        Ok(sum)
    }
}

/// The solver's `Axis::locate`: the cell and the fraction `t` of `x` on the axis `p` (NaN or
/// below the first node: cell 0, `t = 0`; at or above the last: the last cell, `t = 1`).
fn locate(p: &[f64], x: f64) -> Option<(usize, f64)> {
    let n = p.len();
    if n < 2 {
        return None;
    }
    if x.is_nan() || x <= p[0] {
        return Some((0, 0.0));
    }
    if x >= p[n - 1] {
        return Some((n - 2, 1.0));
    }
    let c = p.partition_point(|&q| q <= x).saturating_sub(1).min(n - 2);
    let t = (x - p[c]) / (p[c + 1] - p[c]);
    Some((c, t))
}

/// The chain's transition rows, sparse: row `w` is `next[starts[w]..starts[w + 1]]` with
/// probabilities `p[..]` alike, in the solver's order.
#[derive(Debug, Clone, Copy)]
pub struct ChainRows<'a> {
    /// Row starts (`n_w + 1` entries).
    pub starts: &'a [u32],
    /// The successor disturbance states.
    pub next: &'a [u16],
    /// Their probabilities.
    pub p: &'a [f64],
}

/// A lookahead-mode controller (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct Lookahead<'a, M> {
    /// The one-step model.
    pub model: M,
    /// The quantized value.
    pub value: QuantizedValue<'a>,
    /// The chain's rows.
    pub chain: ChainRows<'a>,
    /// The discount `delta`.
    pub delta: f64,
    /// The tie-break's epsilon (the solver's `policy_epsilon`).
    pub epsilon: f64,
    /// The reward of a step (1: the objective is the exit time).
    pub reward: f64,
    /// The neutral control.
    pub neutral: u8,
    /// The measured variables' bin edges (as [`crate::Table::edges`]).
    pub edges: &'a [&'a [f32]],
    /// The disturbance state of each cell (as [`crate::Table::cell_to_w`]).
    pub cell_to_w: &'a [u16],
}

impl<M> CellMap for Lookahead<'_, M> {
    fn edges(&self) -> &[&[f32]] {
        self.edges
    }
    fn cell_to_w(&self) -> &[u16] {
        self.cell_to_w
    }
}

impl<M: OneStep> Lookahead<'_, M> {
    /// `Q(x, w, u)` for every control, written to `q[..n_controls]`.
    pub fn q_values(&self, x: &[f64], w: usize, q: &mut [f64]) -> Result<(), Error> {
        let (d, nc) = (self.model.dim(), self.model.n_controls());
        if d == 0 || d > MAX_DIM || x.len() != d || nc > MAX_CONTROLS || q.len() < nc {
            return Err(Error::BadArgument);
        }
        if w >= self.model.n_w() {
            return Err(Error::BadArgument);
        }
        let lo = *self.chain.starts.get(w).ok_or(Error::BadTable)? as usize;
        let hi = *self.chain.starts.get(w + 1).ok_or(Error::BadTable)? as usize;
        let next_w = self.chain.next.get(lo..hi).ok_or(Error::BadTable)?;
        let probs = self.chain.p.get(lo..hi).ok_or(Error::BadTable)?;
        let mut next = [0f64; MAX_DIM];
        for (u, qu) in q.iter_mut().enumerate().take(nc) {
            let mut sum = 0.0;
            if self.model.step(x, u, w, &mut next[..d]) {
                for (&j, &p) in next_w.iter().zip(probs) {
                    let j = usize::from(j);
                    if self.model.admissible(&next[..d], j) {
                        sum += p * self.value.interpolate(j, &next[..d])?;
                    }
                }
            }
            *qu = self.reward + self.delta * sum;
        }
        Ok(())
    }

    /// The model's state of the single-precision measurement `x` in disturbance state `w`
    /// ([`OneStep::widen`] per coordinate; the entries past `x.len()` are zero): what
    /// [`Lookahead::control`] evaluates.
    pub fn state_of(&self, x: &[f32], w: usize) -> [f64; MAX_DIM] {
        let mut x64 = [0f64; MAX_DIM];
        for (k, (a, &v)) in x64.iter_mut().zip(x).enumerate() {
            *a = self.model.widen(k, v, w);
        }
        x64
    }

    /// The control index at the state `x` in disturbance state `w`: [`Error::NotANumber`] for
    /// a non-finite coordinate, [`Error::OutsideG`] outside `G`.
    pub fn control(&self, x: &[f32], w: usize) -> Result<u8, Error> {
        let d = self.model.dim();
        if d == 0 || d > MAX_DIM || x.len() != d || w >= self.model.n_w() {
            return Err(Error::BadArgument);
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::NotANumber);
        }
        let x64 = self.state_of(x, w);
        if !self.model.admissible(&x64[..d], w) {
            return Err(Error::OutsideG);
        }
        let nc = self.model.n_controls();
        let mut q = [0f64; MAX_CONTROLS];
        self.q_values(&x64[..d], w, &mut q)?;
        let u = choose(
            &q[..nc.min(MAX_CONTROLS)],
            usize::from(self.neutral),
            self.epsilon,
        );
        u8::try_from(u).map_err(|_| Error::BadTable)
    }

    /// The control at `x` for the cell of the measured variables `meas` (no hysteresis).
    pub fn decide(&self, x: &[f32], meas: &[f32]) -> Result<u8, Error> {
        let w = CellMap::cell(self, meas)?;
        self.control(x, w)
    }
}
