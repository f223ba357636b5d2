//! # sdcoc-onboard: an exported drift counteraction policy, evaluated onboard
//!
//! `no_std`, no allocation, no panic on any input: the evaluator of the *table* export of an
//! SDCOC policy (the control `u_*(x, w_i)` of the paper's Section 4 tabulated at every grid node
//! and every occupied disturbance cell, computed off-line by the one-step lookahead on the
//! converged value). It is generic over the problem: a [`Table`] is a set of state axes, the
//! cell edges of the measured disturbance (operating) variables, the admissible box of each
//! cell, and the packed controls. `suav export --format rust` writes one as a `static`;
//! `suav export --format c` writes the same tables and this evaluator in C99.
//!
//! A decision takes two steps:
//! 1. **the cell**: the measured operating variables (for the sUAV, motor power `P_M` \[W\] and
//!    climb angle \[deg\]) are binned by the chain's edges (clamped to the outer edges, the last
//!    bin closed on the right), and the cell mapped to a disturbance state (an unoccupied cell
//!    to the nearest occupied one, as the off-line tool does). [`CellFilter`] adds a hysteresis:
//!    the previous bin of an axis is kept while the measurement stays within `margin` of it.
//! 2. **the control**: the state `x` is checked against the cell's admissible box (the set `G`
//!    of the problem, which for the sUAV is a box per cell), then the control read at the
//!    nearest grid node ([`Rule::Nearest`]) or voted by the corners of the grid cell holding `x`,
//!    weighted by their multilinear weights ([`Rule::Vote`]). A state outside the grid's range
//!    but inside `G` is clamped to the grid, as the off-line interpolation does.
//!
//! ```
//! use sdcoc_onboard::{Error, Packing, Rule, Table};
//! // One state axis with nodes 0, 1, 2; one measured axis with two bins; controls packed
//! // 2 bits each: cell 0 -> (0, 1, 2), cell 1 -> (2, 2, 1).
//! static T: Table<'static> = Table {
//!     n_controls: 3,
//!     neutral: 1,
//!     packing: Packing::TwoBit,
//!     rule: Rule::Nearest,
//!     axes: &[&[0.0, 1.0, 2.0]],
//!     edges: &[&[0.0, 10.0, 20.0]],
//!     cell_to_w: &[0, 1],
//!     g_lo: &[0.0, 0.0],
//!     g_hi: &[2.0, 2.0],
//!     controls: &[0b10_10_01_00, 0b01_10],
//! };
//! assert_eq!(T.check(), Ok(()));
//! assert_eq!(T.decide(&[0.9], &[5.0]), Ok(1));
//! assert_eq!(T.decide(&[0.2], &[15.0]), Ok(2));
//! assert_eq!(T.decide(&[2.5], &[5.0]), Err(Error::OutsideG));
//! assert_eq!(T.decide(&[f32::NAN], &[5.0]), Err(Error::NotANumber));
//! ```

#![no_std]

pub mod lookahead;
pub mod uav;

pub use lookahead::{ChainRows, Lookahead, OneStep, QuantizedValue};

/// What maps measured operating variables to a disturbance state: the chain's bin edges per
/// measured axis and the disturbance state of each cell (see [`Table::edges`] and
/// [`Table::cell_to_w`]). Both export modes implement it, so [`CellFilter`] serves both.
pub trait CellMap {
    /// The bin edges per measured axis, strictly increasing.
    fn edges(&self) -> &[&[f32]];
    /// The disturbance state of each cell, row-major.
    fn cell_to_w(&self) -> &[u16];

    /// The disturbance state of the measurement `meas` (one per edge axis, each clamped to
    /// its axis' outer edges), without hysteresis.
    fn cell(&self, meas: &[f32]) -> Result<usize, Error> {
        let edges = self.edges();
        if meas.len() != edges.len() || meas.len() > MAX_MEAS {
            return Err(Error::BadArgument);
        }
        if meas.iter().any(|v| !v.is_finite()) {
            return Err(Error::NotANumber);
        }
        let mut bins = [0u16; MAX_MEAS];
        for (a, (e, &m)) in edges.iter().zip(meas).enumerate() {
            let k = bin_clamped(e, m).ok_or(Error::BadTable)?;
            bins[a] = u16::try_from(k).map_err(|_| Error::BadTable)?;
        }
        self.w_of_bins(&bins[..meas.len()])
    }

    /// The disturbance state of the cell with these bins (one per edge axis).
    fn w_of_bins(&self, bins: &[u16]) -> Result<usize, Error> {
        let mut flat = 0usize;
        for (e, &b) in self.edges().iter().zip(bins) {
            let n = e.len().saturating_sub(1);
            if usize::from(b) >= n {
                return Err(Error::BadArgument);
            }
            flat = flat
                .checked_mul(n)
                .and_then(|f| f.checked_add(usize::from(b)))
                .ok_or(Error::BadTable)?;
        }
        self.cell_to_w()
            .get(flat)
            .map(|&w| usize::from(w))
            .ok_or(Error::BadTable)
    }
}

impl CellMap for Table<'_> {
    fn edges(&self) -> &[&[f32]] {
        self.edges
    }
    fn cell_to_w(&self) -> &[u16] {
        self.cell_to_w
    }
}

/// The most state coordinates a table may have.
pub const MAX_DIM: usize = 6;
/// The most measured (disturbance) axes a table may have.
pub const MAX_MEAS: usize = 4;
/// The most controls a table may have (2-bit packing).
pub const MAX_CONTROLS: usize = 4;

/// How the controls are packed in [`Table::controls`]. Entry `k = w * n_nodes + node`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Packing {
    /// 2 bits per control, four per byte, entry `k` in bits `2 (k mod 4)..` of byte `k / 4`
    /// (up to 4 controls).
    TwoBit,
    /// Base 3, five controls per byte (`3^5 = 243 <= 256`, 1.6 bits per control): entry `k` is
    /// digit `k mod 5` (least significant first) of byte `k / 5` (up to 3 controls).
    Base3,
}

/// The rule for a state between grid nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// The control of the nearest node (per axis; a tie goes to the lower node).
    Nearest,
    /// A vote of the `2^dim` corners of the grid cell holding the state, each weighted by its
    /// multilinear interpolation weight; ties between controls go to the one closest to the
    /// neutral control, then to the smaller index (the solver's tie-break).
    Vote,
}

/// Why no control was returned. The C export returns the same codes (negative `int`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// A state or measured coordinate is NaN or infinite.
    NotANumber = -1,
    /// The state is outside the admissible set `G` of its cell: the drift was not counteracted
    /// (the flight is over in the model's sense; the flight controller falls back).
    OutsideG = -2,
    /// An argument has the wrong length, or the disturbance index is out of range.
    BadArgument = -3,
    /// The table is inconsistent (see [`Table::check`]).
    BadTable = -4,
}

impl Error {
    /// The error's code (the C export's return value).
    pub fn code(self) -> i8 {
        self as i8
    }
}

/// An exported policy table (all fields borrowed, so a table can be a `static`).
#[derive(Debug, Clone, Copy)]
pub struct Table<'a> {
    /// Number of controls (at most 4 with [`Packing::TwoBit`], 3 with [`Packing::Base3`]).
    pub n_controls: u8,
    /// The neutral control (the tie-break of [`Rule::Vote`]).
    pub neutral: u8,
    /// How [`Table::controls`] is packed.
    pub packing: Packing,
    /// The rule between nodes.
    pub rule: Rule,
    /// The state grid's axes: strictly increasing nodes (at least two) per coordinate; nodes
    /// are numbered row-major (the last axis varies fastest).
    pub axes: &'a [&'a [f32]],
    /// The measured variables' bin edges per axis, strictly increasing (at least two); cells
    /// are numbered row-major (the last axis varies fastest).
    pub edges: &'a [&'a [f32]],
    /// The disturbance state of each cell (`n_cells` entries, each `< n_w`).
    pub cell_to_w: &'a [u16],
    /// The lower corner of the admissible box of each disturbance state, `[w][coordinate]`
    /// (`n_w * dim` entries).
    pub g_lo: &'a [f32],
    /// The upper corner of the admissible box, laid out as `g_lo`.
    pub g_hi: &'a [f32],
    /// The packed controls, `n_w * n_nodes` entries.
    pub controls: &'a [u8],
}

/// Packs `codes` (each `< 4` for [`Packing::TwoBit`], `< 3` for [`Packing::Base3`]) into
/// `out`, which must have [`Table::packed_len`] bytes; unused trailing digits are 0.
pub fn pack_into(packing: Packing, codes: &[u8], out: &mut [u8]) -> Result<(), Error> {
    if out.len() != Table::packed_len(packing, codes.len()) {
        return Err(Error::BadArgument);
    }
    out.iter_mut().for_each(|b| *b = 0);
    for (k, &c) in codes.iter().enumerate() {
        match packing {
            Packing::TwoBit if c < 4 => out[k / 4] |= c << (2 * (k % 4)),
            Packing::Base3 if c < 3 => out[k / 5] += c * POW3[k % 5],
            _ => return Err(Error::BadArgument),
        }
    }
    Ok(())
}

/// Powers of three (the base-3 digits).
const POW3: [u8; 5] = [1, 3, 9, 27, 81];

/// The bin of `x` among `edges` after clamping to the outer edges (the last bin closed on the
/// right); `None` for NaN or fewer than two edges.
fn bin_clamped(edges: &[f32], x: f32) -> Option<usize> {
    if x.is_nan() || edges.len() < 2 {
        return None;
    }
    let n = edges.len() - 1;
    let k = edges.partition_point(|&e| e <= x);
    Some(k.saturating_sub(1).min(n - 1))
}

impl<'a> Table<'a> {
    /// Number of state coordinates.
    pub fn dim(&self) -> usize {
        self.axes.len()
    }

    /// Number of grid nodes (0 if the product overflows).
    pub fn n_nodes(&self) -> usize {
        self.axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.len()))
            .unwrap_or(0)
    }

    /// Number of disturbance states.
    pub fn n_w(&self) -> usize {
        match self.dim() {
            0 => 0,
            d => self.g_lo.len() / d,
        }
    }

    /// Number of measured cells (0 if the product overflows).
    pub fn n_cells(&self) -> usize {
        self.edges
            .iter()
            .try_fold(1usize, |n, e| n.checked_mul(e.len().saturating_sub(1)))
            .unwrap_or(0)
    }

    /// The bytes `controls` must have for `entries` controls.
    pub fn packed_len(packing: Packing, entries: usize) -> usize {
        match packing {
            Packing::TwoBit => entries.div_ceil(4),
            Packing::Base3 => entries.div_ceil(5),
        }
    }

    /// Checks the table's consistency: dimensions within [`MAX_DIM`] and [`MAX_MEAS`], axes
    /// and edges finite and strictly increasing, every length as documented, every cell mapped
    /// to a disturbance state, every packed control `< n_controls`, `g_lo <= g_hi`. The
    /// evaluator never panics on a table that fails this, it returns [`Error::BadTable`] or a
    /// meaningless control.
    pub fn check(&self) -> Result<(), Error> {
        let d = self.dim();
        let max_c = match self.packing {
            Packing::TwoBit => 4,
            Packing::Base3 => 3,
        };
        let increasing = |a: &[f32]| {
            a.len() >= 2 && a.iter().all(|v| v.is_finite()) && a.windows(2).all(|w| w[0] < w[1])
        };
        if d == 0
            || d > MAX_DIM
            || self.edges.is_empty()
            || self.edges.len() > MAX_MEAS
            || self.n_controls == 0
            || self.n_controls > max_c
            || self.neutral >= self.n_controls
            || !self.axes.iter().all(|a| increasing(a))
            || !self.edges.iter().all(|e| increasing(e))
            || !self.g_lo.len().is_multiple_of(d)
            || self.g_lo.len() != self.g_hi.len()
        {
            return Err(Error::BadTable);
        }
        let (nn, nw, nc) = (self.n_nodes(), self.n_w(), self.n_cells());
        let entries = nn.checked_mul(nw).ok_or(Error::BadTable)?;
        if nn == 0
            || nw == 0
            || nw > usize::from(u16::MAX)
            || nc == 0
            || self.cell_to_w.len() != nc
            || self.cell_to_w.iter().any(|&w| usize::from(w) >= nw)
            || self.controls.len() != Self::packed_len(self.packing, entries)
            || self
                .g_lo
                .iter()
                .zip(self.g_hi)
                .any(|(l, h)| l.is_nan() || h.is_nan() || l > h)
        {
            return Err(Error::BadTable);
        }
        for k in 0..entries {
            if self.entry(k)? >= self.n_controls {
                return Err(Error::BadTable);
            }
        }
        Ok(())
    }

    /// The packed entry `k = w * n_nodes + node`.
    pub fn entry(&self, k: usize) -> Result<u8, Error> {
        match self.packing {
            Packing::TwoBit => {
                let b = *self.controls.get(k / 4).ok_or(Error::BadTable)?;
                Ok((b >> (2 * (k % 4))) & 3)
            }
            Packing::Base3 => {
                let b = *self.controls.get(k / 5).ok_or(Error::BadTable)?;
                Ok((b / POW3[k % 5]) % 3)
            }
        }
    }

    /// The control stored at grid node `node` (flat index) for disturbance state `w`.
    pub fn control_at(&self, w: usize, node: usize) -> Result<u8, Error> {
        let nn = self.n_nodes();
        if w >= self.n_w() || node >= nn {
            return Err(Error::BadArgument);
        }
        self.entry(w * nn + node)
    }

    /// The disturbance state of measured operating variables `meas` (one per edge axis),
    /// each clamped to its axis' outer edges ([`CellMap::cell`]).
    pub fn cell(&self, meas: &[f32]) -> Result<usize, Error> {
        CellMap::cell(self, meas)
    }

    /// The disturbance state of the cell with these bins (one per edge axis).
    pub fn w_of_bins(&self, bins: &[u16]) -> Result<usize, Error> {
        CellMap::w_of_bins(self, bins)
    }

    /// Whether `x` is in the admissible box of disturbance state `w`: `Ok` if so,
    /// [`Error::NotANumber`] for a non-finite coordinate, [`Error::OutsideG`] otherwise.
    pub fn admissible(&self, x: &[f32], w: usize) -> Result<(), Error> {
        let d = self.dim();
        if x.len() != d || d == 0 || w >= self.n_w() {
            return Err(Error::BadArgument);
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::NotANumber);
        }
        let lo = self.g_lo.get(w * d..(w + 1) * d).ok_or(Error::BadTable)?;
        let hi = self.g_hi.get(w * d..(w + 1) * d).ok_or(Error::BadTable)?;
        for ((&v, &l), &h) in x.iter().zip(lo).zip(hi) {
            if !(l <= v && v <= h) {
                return Err(Error::OutsideG);
            }
        }
        Ok(())
    }

    /// The control at state `x` in disturbance state `w` (by [`Table::rule`]).
    pub fn control(&self, x: &[f32], w: usize) -> Result<u8, Error> {
        self.admissible(x, w)?;
        match self.rule {
            Rule::Nearest => self.nearest(x, w),
            Rule::Vote => self.vote(x, w),
        }
    }

    /// The control at `x` for the cell of the measured variables `meas` (no hysteresis).
    pub fn decide(&self, x: &[f32], meas: &[f32]) -> Result<u8, Error> {
        let w = self.cell(meas)?;
        self.control(x, w)
    }

    /// The control of the nearest node of `x` (clamped to the grid), whatever the rule.
    pub fn nearest(&self, x: &[f32], w: usize) -> Result<u8, Error> {
        let mut node = 0usize;
        for (a, &v) in self.axes.iter().zip(x) {
            let (c, lo, hi) = locate(a, v).ok_or(Error::BadTable)?;
            // Nearer to the upper node only if strictly nearer.
            let k = if hi - v < v - lo { c + 1 } else { c };
            node = node * a.len() + k;
        }
        self.control_at(w, node)
    }

    /// The weighted vote of the corners of the grid cell holding `x` (clamped to the grid),
    /// whatever the rule.
    pub fn vote(&self, x: &[f32], w: usize) -> Result<u8, Error> {
        let d = self.dim();
        if d > MAX_DIM || x.len() != d {
            return Err(Error::BadArgument);
        }
        let mut cell = [0usize; MAX_DIM];
        let mut t = [0f32; MAX_DIM];
        let mut len = [0usize; MAX_DIM];
        for (a, (ax, &v)) in self.axes.iter().zip(x).enumerate() {
            let (c, lo, hi) = locate(ax, v).ok_or(Error::BadTable)?;
            cell[a] = c;
            let f = (v - lo) / (hi - lo);
            t[a] = f.clamp(0.0, 1.0);
            len[a] = ax.len();
        }
        let mut score = [0f32; MAX_CONTROLS];
        for corner in 0..(1usize << d) {
            let mut wt = 1.0f32;
            let mut node = 0usize;
            for a in 0..d {
                let up = (corner >> (d - 1 - a)) & 1 == 1;
                wt *= if up { t[a] } else { 1.0 - t[a] };
                node = node * len[a] + cell[a] + usize::from(up);
            }
            if wt > 0.0 {
                let u = usize::from(self.control_at(w, node)?);
                *score.get_mut(u).ok_or(Error::BadTable)? += wt;
            }
        }
        let n = usize::from(self.n_controls).min(MAX_CONTROLS);
        let neutral = usize::from(self.neutral);
        let best = score[..n].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut pick = neutral;
        let mut pick_dist = usize::MAX;
        for (u, &s) in score[..n].iter().enumerate() {
            let dist = u.abs_diff(neutral);
            if s == best && dist < pick_dist {
                pick = u;
                pick_dist = dist;
            }
        }
        u8::try_from(pick).map_err(|_| Error::BadTable)
    }
}

/// The grid cell `c` of `x` on an axis (`x` below the first node gives cell 0, above the last
/// node the last cell) and its two nodes' values; `None` for fewer than two nodes.
fn locate(a: &[f32], x: f32) -> Option<(usize, f32, f32)> {
    let n = a.len();
    if n < 2 {
        return None;
    }
    let c = a.partition_point(|&q| q <= x).saturating_sub(1).min(n - 2);
    Some((c, *a.get(c)?, *a.get(c + 1)?))
}

/// A hysteresis on the cell mapping: per measured axis, the bin of the previous call is kept
/// while the new measurement lies within `margin` (in the axis' unit) of that bin's edges,
/// `[e_k - margin, e_{k+1} + margin]`; outside, the measurement's own bin is taken. A margin of
/// 0 is the plain mapping. A non-finite measurement returns [`Error::NotANumber`] and leaves
/// the filter as it was. The state is the caller's (one filter per controller instance; no
/// global state).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CellFilter {
    bins: [u16; MAX_MEAS],
    valid: bool,
}

impl CellFilter {
    /// A filter with no previous cell.
    pub const fn new() -> Self {
        Self {
            bins: [0; MAX_MEAS],
            valid: false,
        }
    }

    /// Forgets the previous cell.
    pub fn reset(&mut self) {
        self.valid = false;
    }

    /// The disturbance state of the measurement `meas`, with the hysteresis `margin` (one per
    /// measured axis, each `>= 0`; a negative or NaN margin counts as 0).
    pub fn update<T: CellMap + ?Sized>(
        &mut self,
        table: &T,
        meas: &[f32],
        margin: &[f32],
    ) -> Result<usize, Error> {
        let edges = table.edges();
        let n = edges.len();
        if meas.len() != n || margin.len() != n || n > MAX_MEAS {
            return Err(Error::BadArgument);
        }
        if meas.iter().any(|v| !v.is_finite()) {
            return Err(Error::NotANumber);
        }
        let mut bins = [0u16; MAX_MEAS];
        for a in 0..n {
            let e = edges[a];
            let m = meas[a];
            let h = if margin[a] > 0.0 { margin[a] } else { 0.0 };
            let prev = usize::from(self.bins[a]);
            let keep = self.valid && prev + 1 < e.len() && e[prev] - h <= m && m <= e[prev + 1] + h;
            let k = if keep {
                prev
            } else {
                bin_clamped(e, m).ok_or(Error::BadTable)?
            };
            bins[a] = u16::try_from(k).map_err(|_| Error::BadTable)?;
        }
        let w = table.w_of_bins(&bins[..n])?;
        self.bins = bins;
        self.valid = true;
        Ok(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static AXES: [&[f32]; 2] = [&[0.0, 1.0, 3.0], &[10.0, 20.0]];
    static EDGES: [&[f32]; 1] = [&[0.0, 5.0, 10.0]];

    fn table(packing: Packing, rule: Rule, controls: &'static [u8]) -> Table<'static> {
        Table {
            n_controls: 3,
            neutral: 1,
            packing,
            rule,
            axes: &AXES,
            edges: &EDGES,
            cell_to_w: &[0, 0],
            g_lo: &[0.0, 10.0],
            g_hi: &[3.0, 20.0],
            controls,
        }
    }

    // Six codes 0 1 2 0 1 2, packed 2 bits each and in base 3.
    static TWO: [u8; 2] = [0b00_10_01_00, 0b10_01];
    static THREE: [u8; 2] = [3 + 2 * 9 + 81, 2];

    #[test]
    fn packings_agree() {
        let codes = [0u8, 1, 2, 0, 1, 2];
        for t in [
            table(Packing::TwoBit, Rule::Nearest, &TWO),
            table(Packing::Base3, Rule::Nearest, &THREE),
        ] {
            assert_eq!(t.check(), Ok(()));
            for (k, &c) in codes.iter().enumerate() {
                assert_eq!(t.control_at(0, k), Ok(c), "{:?} {k}", t.packing);
            }
        }
    }

    // Node (i, j) -> control i: codes 0 0 1 1 2 2.
    static BY_FIRST: [u8; 2] = [0b01_01_00_00, 0b10_10];

    #[test]
    fn nearest_vote_and_errors() {
        let bytes: &'static [u8] = &BY_FIRST;
        let near = table(Packing::TwoBit, Rule::Nearest, bytes);
        let vote = table(Packing::TwoBit, Rule::Vote, bytes);
        assert_eq!(near.check(), Ok(()));
        assert_eq!(near.control(&[0.4, 12.0], 0), Ok(0));
        assert_eq!(near.control(&[0.6, 12.0], 0), Ok(1));
        assert_eq!(near.control(&[0.5, 12.0], 0), Ok(0)); // tie to the lower node
        assert_eq!(near.control(&[2.1, 19.0], 0), Ok(2));
        assert_eq!(vote.control(&[0.5, 12.0], 0), Ok(1)); // tie of 0 and 1: the neutral
        assert_eq!(vote.control(&[0.3, 12.0], 0), Ok(0));
        assert_eq!(near.control(&[3.5, 12.0], 0), Err(Error::OutsideG));
        assert_eq!(
            near.control(&[f32::INFINITY, 12.0], 0),
            Err(Error::NotANumber)
        );
        assert_eq!(near.control(&[1.0], 0), Err(Error::BadArgument));
        assert_eq!(near.control(&[1.0, 12.0], 1), Err(Error::BadArgument));
        assert_eq!(near.cell(&[-3.0]), Ok(0));
        assert_eq!(near.cell(&[f32::NAN]), Err(Error::NotANumber));
    }

    #[test]
    fn hysteresis_keeps_the_bin_within_the_margin() {
        let mut t = table(Packing::TwoBit, Rule::Nearest, &[0, 0]);
        t.cell_to_w = &[0, 1];
        t.g_lo = &[0.0, 10.0, 0.0, 10.0];
        t.g_hi = &[3.0, 20.0, 3.0, 20.0];
        t.controls = &[0, 0, 0];
        assert_eq!(t.check(), Ok(()));
        let mut f = CellFilter::new();
        assert_eq!(f.update(&t, &[4.0], &[1.0]), Ok(0));
        assert_eq!(f.update(&t, &[5.9], &[1.0]), Ok(0)); // within 1 of the edge 5
        assert_eq!(f.update(&t, &[6.1], &[1.0]), Ok(1));
        assert_eq!(f.update(&t, &[4.2], &[1.0]), Ok(1));
        assert_eq!(f.update(&t, &[f32::NAN], &[1.0]), Err(Error::NotANumber));
        assert_eq!(f.update(&t, &[3.9], &[1.0]), Ok(0));
        assert_eq!(f.update(&t, &[5.5], &[0.0]), Ok(1));
    }
}
