//! Analytic problems with known answers, shared by tests, examples and benchmarks, and a
//! synthetic problem the size of the paper's (Section 5.1: 13 x 15 x 51 states, a Markov chain
//! of operating variables, 3 controls).

use crate::grid::{Axis, Grid};
use crate::problem::{Dependence, ExitReason, Problem, StepDependencies, Transition};
use crate::{Error, Result, TransitionMatrix};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Symmetric random walk on `{0, ..., N}`, exiting at 0 and `N`.
///
/// One control; the disturbance is the step: `w = 0` moves down, `w = 1` up, each with
/// probability 1/2 whatever the previous one. `x' = x - 1` or `x + 1`; `(x, w)` is admissible
/// for `0 < x < N`. Averaged over the first step, `V(k) = (V(k, 0) + V(k, 1)) / 2` is
/// `E[tau] = k (N - k)` at `delta = 1` and [`RandomWalk::discounted_value`] for `delta < 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RandomWalk {
    n: usize,
}

impl RandomWalk {
    /// The walk on `{0, ..., n}` (`n >= 2`).
    pub fn new(n: usize) -> Result<Self> {
        if n < 2 {
            return Err(Error::InvalidParameter {
                name: "n".into(),
                value: n.to_string(),
                reason: "must be >= 2".into(),
            });
        }
        Ok(Self { n })
    }

    /// `N`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Grid nodes on the integers `0..=N` (so interpolation is exact).
    pub fn grid(&self) -> Grid {
        let pts = (0..=self.n).map(|k| k as f64).collect();
        // n >= 2: strictly increasing integers always form a valid axis.
        Grid::new(vec![Axis::new(pts).unwrap_or_else(|_| unreachable!())])
            .unwrap_or_else(|_| unreachable!())
    }

    /// The i.i.d. fair coin as a 2-state chain.
    pub fn chain(&self) -> TransitionMatrix {
        TransitionMatrix::from_dense(&[vec![0.5, 0.5], vec![0.5, 0.5]])
            .unwrap_or_else(|_| unreachable!())
    }

    /// `E[tau]` from `k`: `k (N - k)`.
    pub fn expected_exit_time(&self, k: usize) -> f64 {
        (k * (self.n - k)) as f64
    }

    /// `E[sum_{t < tau} delta^t]` from `k` for `delta in (0, 1)`:
    /// `(1 - (l^k + l^(N-k)) / (1 + l^N)) / (1 - delta)` with
    /// `l = (1 - sqrt(1 - delta^2)) / delta`, solving
    /// `V(k) = 1 + delta (V(k-1) + V(k+1)) / 2`, `V(0) = V(N) = 0`.
    pub fn discounted_value(&self, k: usize, delta: f64) -> f64 {
        if delta >= 1.0 {
            return self.expected_exit_time(k);
        }
        let l = (1.0 - (1.0 - delta * delta).sqrt()) / delta;
        let n = self.n as i32;
        let k = k as i32;
        (1.0 - (l.powi(k) + l.powi(n - k)) / (1.0 + l.powi(n))) / (1.0 - delta)
    }
}

impl Problem for RandomWalk {
    fn dim(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn neutral_control(&self) -> usize {
        0
    }
    fn n_disturbances(&self) -> usize {
        2
    }
    fn step(&self, x: &[f64], _u: usize, w: usize, next: &mut [f64]) -> Transition {
        next[0] = if w == 0 { x[0] - 1.0 } else { x[0] + 1.0 };
        Transition::Next
    }
    fn admissible(&self, x: &[f64], _w: usize) -> bool {
        x[0] > 0.5 && x[0] < self.n as f64 - 0.5
    }
    fn admissibility_key(&self, _w: usize) -> usize {
        0
    }
}

/// Deterministic drift on `[0, 1)`: `x' = x + d` (control 0, neutral) or `x + 2 d`
/// (control 1); one disturbance state. `(x, w)` is admissible for `0 <= x < 1`, so the
/// optimal control is 0 and the exit time is `ceil((1 - x) / d)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeterministicDrift {
    d: f64,
    steps: usize,
}

/// Tolerance on `x < 1` for rounding of `x + d`.
const DRIFT_TOL: f64 = 1e-9;

impl DeterministicDrift {
    /// Drift `d = 1 / steps` per step (`steps >= 1`), so the grid nodes `k d` are reached
    /// exactly.
    pub fn new(steps: usize) -> Result<Self> {
        if steps == 0 {
            return Err(Error::InvalidParameter {
                name: "steps".into(),
                value: "0".into(),
                reason: "must be >= 1".into(),
            });
        }
        Ok(Self {
            d: 1.0 / steps as f64,
            steps,
        })
    }

    /// The drift per step.
    pub fn drift(&self) -> f64 {
        self.d
    }

    /// Grid nodes `0, d, ..., 1`.
    pub fn grid(&self) -> Grid {
        Grid::new(vec![
            Axis::uniform(0.0, 1.0, self.steps + 1).unwrap_or_else(|_| unreachable!()),
        ])
        .unwrap_or_else(|_| unreachable!())
    }

    /// The one-state chain.
    pub fn chain(&self) -> TransitionMatrix {
        TransitionMatrix::identity(1).unwrap_or_else(|_| unreachable!())
    }

    /// `ceil((1 - x) / d)` for `0 <= x < 1` (0 otherwise).
    pub fn exit_time(&self, x: f64) -> f64 {
        if !(0.0..1.0 - DRIFT_TOL).contains(&x) {
            return 0.0;
        }
        ((1.0 - x) / self.d - DRIFT_TOL).ceil()
    }
}

impl Problem for DeterministicDrift {
    fn dim(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        2
    }
    fn neutral_control(&self) -> usize {
        0
    }
    fn n_disturbances(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], u: usize, _w: usize, next: &mut [f64]) -> Transition {
        next[0] = x[0] + self.d * (u as f64 + 1.0);
        Transition::Next
    }
    fn admissible(&self, x: &[f64], _w: usize) -> bool {
        x[0] >= 0.0 && x[0] < 1.0 - DRIFT_TOL
    }
}

/// A two-state Markov disturbance: calm (`w = 0`) and storm (`w = 1`). A health counter
/// `x in {0, ..., H}` loses 1 per storm step and keeps its value in calm; `(x, w)` is
/// admissible for `x >= 1`. Calm turns to storm with probability `a`, storm to calm with `b`.
///
/// By hand, at `delta = 1`: `V(0, .) = 0`,
/// `V(x, storm) = 1 + (1 - b) V(x - 1, storm) + b V(x - 1, calm)` and
/// `V(x, calm) = 1 / a + V(x, storm)` (see [`TwoStateStorm::exit_time`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoStateStorm {
    a: f64,
    b: f64,
    h: usize,
}

impl TwoStateStorm {
    /// Health `h >= 1`, switching probabilities `a, b in (0, 1]`.
    pub fn new(a: f64, b: f64, h: usize) -> Result<Self> {
        for (name, v) in [("a", a), ("b", b)] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v.to_string(),
                    reason: "must be in (0, 1]".into(),
                });
            }
        }
        if h == 0 {
            return Err(Error::InvalidParameter {
                name: "h".into(),
                value: "0".into(),
                reason: "must be >= 1".into(),
            });
        }
        Ok(Self { a, b, h })
    }

    /// Grid nodes `0..=H`.
    pub fn grid(&self) -> Grid {
        let pts = (0..=self.h).map(|k| k as f64).collect();
        Grid::new(vec![Axis::new(pts).unwrap_or_else(|_| unreachable!())])
            .unwrap_or_else(|_| unreachable!())
    }

    /// The chain `[[1 - a, a], [b, 1 - b]]`.
    pub fn chain(&self) -> TransitionMatrix {
        TransitionMatrix::from_dense(&[vec![1.0 - self.a, self.a], vec![self.b, 1.0 - self.b]])
            .unwrap_or_else(|_| unreachable!())
    }

    /// `E[tau]` from health `x` and disturbance `w`, by the recursion above.
    pub fn exit_time(&self, x: usize, w: usize) -> f64 {
        let (mut calm, mut storm) = (0.0, 0.0);
        for _ in 0..x {
            storm = 1.0 + (1.0 - self.b) * storm + self.b * calm;
            calm = 1.0 / self.a + storm;
        }
        if w == 0 { calm } else { storm }
    }
}

impl Problem for TwoStateStorm {
    fn dim(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn neutral_control(&self) -> usize {
        0
    }
    fn n_disturbances(&self) -> usize {
        2
    }
    fn step(&self, x: &[f64], _u: usize, w: usize, next: &mut [f64]) -> Transition {
        next[0] = if w == 1 { x[0] - 1.0 } else { x[0] };
        Transition::Next
    }
    fn admissible(&self, x: &[f64], _w: usize) -> bool {
        x[0] > 0.5
    }
    fn admissibility_key(&self, _w: usize) -> usize {
        0
    }
}

/// A synthetic problem with drift-like dynamics in three dimensions, shaped like the paper's
/// (by default 13 x 15 x 51 states, 180 disturbance cells, 3 controls).
///
/// Disturbance `w = b * n_loads + l` has a load `L_l` and a bound `B_b` of the third coordinate.
/// `x = (s, m, p)`: `s' = s - c_s (L - p)`, `m' = m - c_m p`, `p' = p + (u - 1) r B`;
/// `p' < 0` is an exit ("negative_power"). Admissible: `s in [0.2, 0.8]`, `m in [2, 9]`,
/// `0 <= p <= B_b`, so the admissibility key is `b`. The chain is random and sparse
/// (`nnz` entries per row, the diagonal included), seeded.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthetic {
    shape: [usize; 3],
    n_loads: usize,
    n_bounds: usize,
    nnz: usize,
    seed: u64,
}

/// Exit reason of [`Synthetic`] when the third coordinate would go negative.
pub const NEGATIVE_POWER: ExitReason = ExitReason::new(1, "negative_power");

impl Synthetic {
    /// A synthetic problem of the given grid shape, `n_loads * n_bounds` disturbances and
    /// `nnz` non-zeros per chain row (clamped to the number of states).
    pub fn new(
        shape: [usize; 3],
        n_loads: usize,
        n_bounds: usize,
        nnz: usize,
        seed: u64,
    ) -> Result<Self> {
        if shape.iter().any(|&n| n < 2) || n_loads == 0 || n_bounds == 0 || nnz == 0 {
            return Err(Error::InvalidParameter {
                name: "synthetic problem".into(),
                value: format!("shape {shape:?}, {n_loads} loads, {n_bounds} bounds, nnz {nnz}"),
                reason: "axes need >= 2 points; counts must be >= 1".into(),
            });
        }
        Ok(Self {
            shape,
            n_loads,
            n_bounds,
            nnz: nnz.min(n_loads * n_bounds),
            seed,
        })
    }

    /// The paper-sized problem: 13 x 15 x 51 states, 18 x 10 = 180 disturbances, 15
    /// non-zeros per row.
    pub fn paper_size(seed: u64) -> Self {
        Self {
            shape: [13, 15, 51],
            n_loads: 18,
            n_bounds: 10,
            nnz: 15,
            seed,
        }
    }

    fn load(&self, w: usize) -> f64 {
        let l = w % self.n_loads;
        20.0 + 180.0 * l as f64 / (self.n_loads.max(2) - 1) as f64
    }

    fn bound(&self, w: usize) -> f64 {
        let b = w / self.n_loads;
        795.0 * (0.55 + 0.45 * b as f64 / (self.n_bounds.max(2) - 1) as f64)
    }

    /// The grid: `[0.2, 0.8] x [2, 9] x [0, 795]`, uniform.
    pub fn grid(&self) -> Result<Grid> {
        Grid::new(vec![
            Axis::uniform(0.2, 0.8, self.shape[0])?,
            Axis::uniform(2.0, 9.0, self.shape[1])?,
            Axis::uniform(0.0, 795.0, self.shape[2])?,
        ])
    }

    /// The random sparse chain (seeded).
    pub fn chain(&self) -> Result<TransitionMatrix> {
        let n = self.n_disturbances();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut rows = Vec::with_capacity(n);
        for i in 0..n {
            let mut cols = vec![i];
            while cols.len() < self.nnz {
                let j = rng.random_range(0..n);
                if !cols.contains(&j) {
                    cols.push(j);
                }
            }
            let weights: Vec<f64> = cols.iter().map(|_| rng.random_range(0.05..1.0)).collect();
            let total: f64 = weights.iter().sum();
            rows.push(
                cols.into_iter()
                    .zip(weights.into_iter().map(|w| w / total))
                    .collect(),
            );
        }
        TransitionMatrix::from_rows(rows)
    }
}

impl Problem for Synthetic {
    fn dim(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        3
    }
    fn neutral_control(&self) -> usize {
        1
    }
    fn n_disturbances(&self) -> usize {
        self.n_loads * self.n_bounds
    }
    fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> Transition {
        let p = x[2] + (u as f64 - 1.0) * 0.05 * self.bound(w);
        if p < 0.0 {
            return Transition::Exit(NEGATIVE_POWER);
        }
        next[0] = x[0] - 1e-4 * (self.load(w) - 0.3 * x[2]);
        next[1] = x[1] - 1e-5 * x[2];
        next[2] = p;
        Transition::Next
    }
    fn admissible(&self, x: &[f64], w: usize) -> bool {
        (0.2..=0.8).contains(&x[0])
            && (2.0..=9.0).contains(&x[1])
            && x[2] >= 0.0
            && x[2] <= self.bound(w)
    }
    fn admissibility_key(&self, w: usize) -> usize {
        w / self.n_loads
    }
    /// `s'` on `(s, p)`, `m'` on `(m, p)`, `p'` and the exit on `(p, u)`.
    fn step_dependencies(&self) -> Option<StepDependencies> {
        Some(StepDependencies {
            successor: vec![
                Dependence::new(&[0, 2], false),
                Dependence::new(&[1, 2], false),
                Dependence::new(&[2], true),
            ],
            exit: Dependence::new(&[2], true),
        })
    }
}

/// A thin boundary layer next to the lower bound of `G`, with a closed-form value: the test
/// problem of automatic grid refinement ([`crate::refine`]).
///
/// `x in [0, 1]`, one control, one disturbance state; the state drains deterministically,
/// `x' = x - v` (`0 < v < 1`), and `(x, w)` is admissible for `x >= 0`. From `x >= 0` the
/// trajectory stays admissible for `t = 0, ..., floor(x / v)` and leaves at
/// `n(x) = floor(x / v) + 1` (the exit time, [`BoundaryLayer::exit_time`]), so with reward 1
/// and discount `delta`
///
/// `V(x) = sum_{t < n(x)} delta^t = (1 - delta^n(x)) / (1 - delta)` (`n(x)` at `delta = 1`),
///
/// a staircase with a step of `delta^n` at every multiple of `v`
/// ([`BoundaryLayer::value`]). For `delta < 1` it climbs from `V(0) = 1` to the plateau
/// `1 / (1 - delta)` over a layer of width about `v / ln(1 / delta)`: with `v = 1e-4` and
/// `delta = 0.99`, from 1 to 100 within about `0.01` of the bound. The staircase lies between
/// its continuous envelope `E(x) = (1 - delta^(x / v + 1)) / (1 - delta)`
/// ([`BoundaryLayer::envelope`]) and one step above: `V(x) <= E(x) <= V(x + v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryLayer {
    v: f64,
}

impl BoundaryLayer {
    /// The layer with drain `v` per step, `0 < v < 1`.
    pub fn new(v: f64) -> Result<Self> {
        if !(v > 0.0 && v < 1.0) {
            return Err(Error::InvalidParameter {
                name: "v".into(),
                value: v.to_string(),
                reason: "must be in (0, 1)".into(),
            });
        }
        Ok(Self { v })
    }

    /// The drain per step.
    pub fn drain(&self) -> f64 {
        self.v
    }

    /// A uniform grid of `n >= 2` nodes on `[0, 1]`.
    pub fn grid(&self, n: usize) -> Result<Grid> {
        Grid::new(vec![Axis::uniform(0.0, 1.0, n)?])
    }

    /// The one-state chain.
    pub fn chain(&self) -> TransitionMatrix {
        TransitionMatrix::identity(1).unwrap_or_else(|_| unreachable!())
    }

    /// `n(x) = floor(x / v) + 1` for `x >= 0`, 0 below (up to the rounding of `x - t v` when
    /// `x` is a multiple of `v`).
    pub fn exit_time(&self, x: f64) -> f64 {
        if x >= 0.0 {
            (x / self.v).floor() + 1.0
        } else {
            0.0
        }
    }

    /// The exact value `(1 - delta^n(x)) / (1 - delta)` (`n(x)` for `delta >= 1`).
    pub fn value(&self, x: f64, delta: f64) -> f64 {
        let n = self.exit_time(x);
        if delta >= 1.0 {
            n
        } else {
            (1.0 - delta.powf(n)) / (1.0 - delta)
        }
    }

    /// The continuous envelope `(1 - delta^(x / v + 1)) / (1 - delta)` for `x >= 0`
    /// (`x / v + 1` for `delta >= 1`), 0 below; `value(x) <= envelope(x) <= value(x + v)`.
    pub fn envelope(&self, x: f64, delta: f64) -> f64 {
        if x < 0.0 {
            return 0.0;
        }
        let n = x / self.v + 1.0;
        if delta >= 1.0 {
            n
        } else {
            (1.0 - delta.powf(n)) / (1.0 - delta)
        }
    }
}

impl Problem for BoundaryLayer {
    fn dim(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn neutral_control(&self) -> usize {
        0
    }
    fn n_disturbances(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], _u: usize, _w: usize, next: &mut [f64]) -> Transition {
        next[0] = x[0] - self.v;
        Transition::Next
    }
    fn admissible(&self, x: &[f64], _w: usize) -> bool {
        x[0] >= 0.0
    }
}
