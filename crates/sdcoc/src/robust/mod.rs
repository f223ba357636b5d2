//! Robust Bellman backups: the worst case over a set of transition rows around an estimated
//! chain (robust dynamic programming: Nilim and El Ghaoui, Operations Research 53(5), 2005;
//! Iyengar, Mathematics of Operations Research 30(2), 2005).
//!
//! The chain of Section 3.3 of the paper is counted from data, so each row `p_i` is an
//! estimate. Here each row carries a set of rows it may really be,
//! `P_i = { q : q >= 0, sum q = 1, q_j = 0 outside C_i, ||q - p_i||_1 <= r_i }`, with `C_i`
//! the successors the row may reach (its observed support and whatever else the user's
//! envelope allows) and `r_i` a radius, for example the concentration bound of
//! [`l1_radius`] from the row's number of transitions. The robust backup replaces the
//! expectation `sum_j p_ij F_j` of the reference operator ([`crate::solver::reference`]) by
//! its minimum over `P_i`, which for an L1 ball is a sort of the successors' values and a
//! greedy shift of mass ([`worst_expectation`]): `r_i / 2` moves onto the lowest-value
//! candidate, taken from the highest-value successors first. The fixed point is the value of
//! the best policy against a disturbance that picks the worst row of every set at every step;
//! when every true row lies in its set, it is a lower bound on the value of its own greedy
//! policy in the true chain, and with sets that hold with probability `1 - alpha_i` each, a
//! bound that holds with probability at least `1 - sum alpha_i`.
//!
//! This module is the plain reference: literal loops, single-threaded, for tests, small
//! problems and for checking faster operators against. At radius 0 it is the reference
//! operator to the bit.

use crate::grid::{Grid, Interpolation};
use crate::problem::Problem;
use crate::solver::check::validate;
use crate::{Error, Result, TransitionMatrix};

mod evaluation;
mod fast;
mod layered;
mod sets;
pub use evaluation::{PolicyEvaluator, PolicyValue, Posterior};
pub use fast::{RobustBellman, RobustReport, solve};
pub use layered::solve_policy_iteration;
pub use sets::{
    DIRICHLET_PRIOR_MASS, dirichlet_l1_radius, kl_interval, l1_radius, worst_expectation,
};
pub(crate) use sets::{worst_in, worst_in_box};

/// The shape of each row's set, and the bound its size comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SetShape {
    /// An L1 ball around the row, radius by Weissman's bound ([`l1_radius`]).
    #[default]
    L1,
    /// A box of one interval per candidate, intersected with the simplex: the binomial
    /// Chernoff (KL) interval of each candidate's probability ([`kl_interval`]), two sides
    /// per candidate, each at an equal share of `alpha` (over every candidate of every row
    /// that needs one for [`Confidence::AllRows`], over the row's candidates for
    /// [`Confidence::PerRow`]). Tighter than the L1 ball where a row's mass sits on few
    /// successors: a candidate the row never went to gets at most about `t / n`, where the
    /// ball lets the worst candidate take `r / 2`.
    Kl,
    /// An L1 ball around the row whose radius is the credible radius of the row's Dirichlet
    /// posterior ([`dirichlet_l1_radius`]: `Dirichlet(n p_hat + 1 / S)` over the `S`
    /// candidates, [`DIRICHLET_PRIOR_MASS`]), at `alpha / m` per row for
    /// [`Confidence::AllRows`] and `alpha` for [`Confidence::PerRow`]. A Bayesian statement
    /// (the posterior probability that the rows lie in their balls), not a frequentist
    /// one; the radii are deterministic (ChaCha8 stream `i` of [`DIRICHLET_SEED`] for row
    /// `i`, [`dirichlet_samples`] draws).
    Dirichlet,
}

/// Seed of the draws behind the Dirichlet credible radii ([`SetShape::Dirichlet`]).
pub const DIRICHLET_SEED: u64 = 0x05dc_0c17;

/// Draws per row behind a Dirichlet credible radius at level `1 - alpha`: enough for about
/// 20 draws beyond the quantile (`20 / alpha`), at least 2 000 and at most 200 000.
pub fn dirichlet_samples(alpha: f64) -> usize {
    ((20.0 / alpha).ceil() as usize).clamp(2_000, 200_000)
}

/// The mass a sparse row puts on state `j`.
fn mass(row: &[(usize, f64)], j: usize) -> f64 {
    row.iter().filter(|e| e.0 == j).map(|e| e.1).sum()
}

/// What the confidence level of a set of rows promises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Confidence {
    /// Every row's true transition probabilities lie in its set, all rows at once, with
    /// probability at least `1 - alpha` (a union bound: each row of `m` counted rows with more
    /// than one candidate at `alpha / m`). The robust value is then, with that probability, a
    /// lower bound on the value of the robust policy in the true chain.
    #[default]
    AllRows,
    /// Each row's true probabilities lie in its set with probability at least `1 - alpha`,
    /// row by row (an `(s, a)`-rectangular set at a per-row level). Smaller radii; the bound
    /// holds when every row the flight visits lies in its set, which has probability at
    /// least `1 - m alpha` for `m` rows visited, not `1 - alpha`.
    PerRow,
}

/// A chain with a set of rows around each estimated row: the candidates `C_i` and the L1
/// radius `r_i` of every row.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertainChain {
    nominal: TransitionMatrix,
    candidates: Vec<Vec<usize>>,
    radii: Vec<f64>,
    /// Per row: `(lo, hi)` per candidate (in the order of `candidates`) for a box, empty for
    /// an L1 ball.
    intervals: Vec<Vec<(f64, f64)>>,
}

impl UncertainChain {
    /// Binds the estimate to its sets. Every row's successors must be among its candidates,
    /// candidates must be states of the chain, radii finite and non-negative; one entry per
    /// row.
    pub fn new(
        nominal: TransitionMatrix,
        candidates: Vec<Vec<usize>>,
        radii: Vec<f64>,
    ) -> Result<Self> {
        let n = nominal.n_states();
        if candidates.len() != n || radii.len() != n {
            return Err(Error::Mismatch(format!(
                "{} candidate lists and {} radii for a chain of {n} states",
                candidates.len(),
                radii.len()
            )));
        }
        for (i, (c, &r)) in candidates.iter().zip(&radii).enumerate() {
            if !(r.is_finite() && r >= 0.0) {
                return Err(Error::InvalidParameter {
                    name: format!("radius of row {i}"),
                    value: r.to_string(),
                    reason: "expected a finite number >= 0".into(),
                });
            }
            if let Some(&j) = c.iter().find(|&&j| j >= n) {
                return Err(Error::InvalidParameter {
                    name: format!("candidates of row {i}"),
                    value: j.to_string(),
                    reason: format!("expected states below {n}"),
                });
            }
            if let Some(&(j, _)) = nominal.row(i).iter().find(|e| !c.contains(&e.0)) {
                return Err(Error::InvalidParameter {
                    name: format!("candidates of row {i}"),
                    value: format!("{c:?}"),
                    reason: format!("must include the row's successor {j}"),
                });
            }
        }
        Ok(Self {
            nominal,
            candidates,
            intervals: vec![Vec::new(); radii.len()],
            radii,
        })
    }

    /// Binds the estimate to boxes: row `i`'s set is `{q : q_j in intervals[i][c] for its
    /// c-th candidate j, q_j = 0 elsewhere, sum q = 1}`. Every row's successors must be among
    /// its candidates, one interval per candidate with `0 <= lo <= p_ij <= hi <= 1`. Its
    /// [`Self::radius`] is `2 min(sum (p - lo), sum (hi - p))`, an upper bound on the L1
    /// distance from the estimate within the set (for reports).
    pub fn with_intervals(
        nominal: TransitionMatrix,
        candidates: Vec<Vec<usize>>,
        intervals: Vec<Vec<(f64, f64)>>,
    ) -> Result<Self> {
        let n = nominal.n_states();
        if intervals.len() != n || candidates.len() != n {
            return Err(Error::Mismatch(format!(
                "{} interval lists and {} candidate lists for a chain of {n} states",
                intervals.len(),
                candidates.len()
            )));
        }
        let mut radii = Vec::with_capacity(n);
        for (i, (b, c)) in intervals.iter().zip(&candidates).enumerate() {
            if b.len() != c.len() {
                return Err(Error::Mismatch(format!(
                    "row {i}: {} intervals for {} candidates",
                    b.len(),
                    c.len()
                )));
            }
            let (mut down, mut up) = (0.0, 0.0);
            for (&(lo, hi), &j) in b.iter().zip(c) {
                let p = mass(nominal.row(i), j);
                if !(0.0 <= lo && lo <= p + 1e-12 && p <= hi + 1e-12 && hi <= 1.0) {
                    return Err(Error::InvalidParameter {
                        name: format!("interval of row {i}, successor {j}"),
                        value: format!("[{lo}, {hi}]"),
                        reason: format!("expected 0 <= lo <= p = {p} <= hi <= 1"),
                    });
                }
                down += (p - lo).max(0.0);
                up += (hi - p).max(0.0);
            }
            radii.push(2.0 * f64::min(down, up));
        }
        let mut chain = Self::new(nominal, candidates, radii)?;
        chain.intervals = intervals;
        Ok(chain)
    }

    /// [`Self::from_counts_with`] with the sets' shape: L1 balls ([`SetShape::L1`]), or boxes
    /// of the candidates' KL intervals around the estimate ([`SetShape::Kl`]) with `n` the
    /// row's count (a row without count gets `[0, 1]` everywhere, the whole simplex over its
    /// candidates, and a row of one candidate `[1, 1]`; neither takes a share of `alpha`).
    pub fn from_counts_shaped(
        nominal: TransitionMatrix,
        counts: &[u64],
        alpha: f64,
        (confidence, shape): (Confidence, SetShape),
        extra: impl Fn(usize) -> Vec<usize>,
    ) -> Result<Self> {
        let ball = Self::from_counts_with(nominal, counts, alpha, confidence, extra)?;
        match shape {
            SetShape::L1 => return Ok(ball),
            SetShape::Dirichlet => return ball.with_dirichlet_radii(counts, alpha, confidence),
            SetShape::Kl => {}
        }
        let n = ball.nominal.n_states();
        let entries: usize = (0..n)
            .filter(|&i| counts[i] > 0 && ball.candidates[i].len() > 1)
            .map(|i| ball.candidates[i].len())
            .sum::<usize>()
            .max(1);
        let intervals = (0..n)
            .map(|i| {
                let c = &ball.candidates[i];
                let share = match confidence {
                    Confidence::AllRows => alpha / entries as f64,
                    Confidence::PerRow => alpha / c.len() as f64,
                };
                // Two sides per candidate, each at half the candidate's share.
                let t = (2.0 / share).ln();
                c.iter()
                    .map(|&j| {
                        let p = mass(ball.nominal.row(i), j);
                        if c.len() == 1 {
                            (1.0, 1.0)
                        } else {
                            let (lo, hi) = kl_interval(p, counts[i], t);
                            (lo.min(p), hi.max(p))
                        }
                    })
                    .collect()
            })
            .collect();
        Self::with_intervals(ball.nominal, ball.candidates, intervals)
    }

    /// The same candidates with the Dirichlet credible radii of [`SetShape::Dirichlet`]
    /// (rows without count keep 2, rows of one candidate 0, as the balls of
    /// [`Self::from_counts_with`]; the rows of more than one candidate and a count share
    /// `alpha` for [`Confidence::AllRows`]). Rows are independent, drawn in parallel, each
    /// from its own stream: the radii do not depend on the thread count.
    fn with_dirichlet_radii(
        self,
        counts: &[u64],
        alpha: f64,
        confidence: Confidence,
    ) -> Result<Self> {
        use rand::SeedableRng;
        use rayon::prelude::*;
        let n = self.nominal.n_states();
        let needs = |i: usize| counts[i] > 0 && self.candidates[i].len() > 1;
        let sharing = (0..n).filter(|&i| needs(i)).count().max(1);
        let level = match confidence {
            Confidence::AllRows => alpha / sharing as f64,
            Confidence::PerRow => alpha,
        };
        let samples = dirichlet_samples(level);
        let radii = (0..n)
            .into_par_iter()
            .map(|i| {
                if !needs(i) {
                    return Ok(self.radii[i]);
                }
                let c = &self.candidates[i];
                let center: Vec<f64> = c.iter().map(|&j| mass(self.nominal.row(i), j)).collect();
                let prior = DIRICHLET_PRIOR_MASS / c.len() as f64;
                let conc: Vec<f64> = center
                    .iter()
                    .map(|&p| counts[i] as f64 * p + prior)
                    .collect();
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(DIRICHLET_SEED);
                rng.set_stream(i as u64);
                dirichlet_l1_radius(&center, &conc, level, samples, &mut rng)
            })
            .collect::<Result<Vec<f64>>>()?;
        Self::new(self.nominal, self.candidates, radii)
    }

    /// Every row's set from its count of transitions at level `1 - alpha` for all rows at
    /// once ([`Confidence::AllRows`]); see [`Self::from_counts_with`].
    pub fn from_counts(
        nominal: TransitionMatrix,
        counts: &[u64],
        alpha: f64,
        extra: impl Fn(usize) -> Vec<usize>,
    ) -> Result<Self> {
        Self::from_counts_with(nominal, counts, alpha, Confidence::AllRows, extra)
    }

    /// Every row's set from its count of transitions: candidates its observed support plus
    /// `extra(i)`, and radius [`l1_radius`] over those candidates (`S` = the number of
    /// candidates, the successors the row may have, not the number of states) at the level
    /// `confidence` says: `alpha` shared by the rows that need it ([`Confidence::AllRows`])
    /// or `alpha` per row ([`Confidence::PerRow`]). `counts[i]` is the number of transitions
    /// counted out of row `i`.
    pub fn from_counts_with(
        nominal: TransitionMatrix,
        counts: &[u64],
        alpha: f64,
        confidence: Confidence,
        extra: impl Fn(usize) -> Vec<usize>,
    ) -> Result<Self> {
        let n = nominal.n_states();
        if counts.len() != n {
            return Err(Error::Mismatch(format!(
                "{} counts for a chain of {n} states",
                counts.len()
            )));
        }
        let candidates: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut c: Vec<usize> = nominal.row(i).iter().map(|e| e.0).collect();
                for j in extra(i) {
                    if !c.contains(&j) {
                        c.push(j);
                    }
                }
                c
            })
            .collect();
        // Rows of one candidate (radius 0) or no count (radius 2, the whole simplex) hold
        // their row surely and take no share of `alpha`.
        let sharing = (0..n)
            .filter(|&i| counts[i] > 0 && candidates[i].len() > 1)
            .count()
            .max(1);
        let level = match confidence {
            Confidence::AllRows => alpha / sharing as f64,
            Confidence::PerRow => alpha,
        };
        let radii = counts
            .iter()
            .zip(&candidates)
            .map(|(&count, c)| l1_radius(count, c.len(), level))
            .collect::<Result<Vec<f64>>>()?;
        Self::new(nominal, candidates, radii)
    }

    /// The estimated chain.
    pub fn nominal(&self) -> &TransitionMatrix {
        &self.nominal
    }

    /// Row `i`'s candidates.
    pub fn candidates(&self, i: usize) -> &[usize] {
        &self.candidates[i]
    }

    /// Row `i`'s radius (for a box: an upper bound on the L1 distance from the estimate
    /// within it, see [`Self::with_intervals`]).
    pub fn radius(&self, i: usize) -> f64 {
        self.radii[i]
    }

    /// Row `i`'s intervals, one per candidate in the order of [`Self::candidates`], where its
    /// set is a box (`None` for an L1 ball).
    pub fn intervals(&self, i: usize) -> Option<&[(f64, f64)]> {
        let b = &self.intervals[i];
        (!b.is_empty()).then_some(b.as_slice())
    }

    /// Row `i`'s intervals in the order of `states` (each a candidate of the row), empty for
    /// an L1 ball: the operators' per-tag layout for [`worst_in`].
    pub(crate) fn intervals_in(
        &self,
        i: usize,
        states: impl Iterator<Item = usize>,
    ) -> Vec<(f64, f64)> {
        match self.intervals(i) {
            None => Vec::new(),
            Some(b) => states
                .map(|j| {
                    let c = self.candidates[i].iter().position(|&x| x == j);
                    c.map_or((0.0, 0.0), |c| b[c])
                })
                .collect(),
        }
    }

    /// The least expectation of `value` (by state) over row `i`'s set: [`worst_expectation`]
    /// for a ball, the greedy fill of the box for intervals.
    pub fn worst_expectation(
        &self,
        i: usize,
        value: impl Fn(usize) -> f64,
        scratch: &mut Vec<(f64, f64, u32)>,
    ) -> f64 {
        match self.intervals(i) {
            None => worst_expectation(
                self.nominal.row(i),
                &self.candidates[i],
                self.radii[i],
                value,
                scratch,
            ),
            Some(b) => {
                let row = self.nominal.row(i);
                scratch.clear();
                scratch.extend(
                    self.candidates[i]
                        .iter()
                        .enumerate()
                        .map(|(c, &j)| (value(j), mass(row, j), c as u32)),
                );
                worst_in_box(scratch, b, u32::MAX).0
            }
        }
    }
}

/// One literal robust sweep, `v_new = T_rob(v_old)`, both laid out `[w][node]`; returns
/// `max |v_new - v_old|` (NaN if a value is not finite). The reference operator's loops with
/// the expectation replaced by [`worst_expectation`] over each row's set.
pub fn bellman<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &UncertainChain,
    kind: Interpolation,
    delta: f64,
    v_old: &[f64],
    v_new: &mut [f64],
) -> Result<f64> {
    validate(problem, grid, chain.nominal())?;
    let mut scratch = Vec::new();
    crate::solver::reference::sweep(problem, grid, kind, delta, v_old, v_new, |i, f| {
        chain.worst_expectation(i, |j| f(j).unwrap_or(0.0), &mut scratch)
    })
}

/// The robust value by plain value iteration from zero: sweeps of [`bellman`] until the
/// residual is at most `epsilon` or `max_iterations` sweeps. Returns the value (`[w][node]`)
/// and the number of sweeps; fails if the residual becomes NaN (an infinite robust value)
/// or the iteration does not reach `epsilon`.
pub fn value_iteration<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &UncertainChain,
    kind: Interpolation,
    delta: f64,
    epsilon: f64,
    max_iterations: usize,
) -> Result<(Vec<f64>, usize)> {
    let size = grid.n_nodes() * chain.nominal().n_states();
    let mut v = vec![0.0; size];
    let mut w = vec![0.0; size];
    for it in 1..=max_iterations {
        let r = bellman(problem, grid, chain, kind, delta, &v, &mut w)?;
        std::mem::swap(&mut v, &mut w);
        if r.is_nan() {
            return Err(Error::Numerical {
                iteration: it,
                reason: "the robust value is not finite".into(),
            });
        }
        if r <= epsilon {
            return Ok((v, it));
        }
    }
    Err(Error::Numerical {
        iteration: max_iterations,
        reason: format!("robust value iteration did not reach epsilon = {epsilon}"),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Sets of radius `radius` over each row's support, or over every state (`all`).
    pub(super) fn sets(chain: &TransitionMatrix, radius: f64, all: bool) -> UncertainChain {
        let nw = chain.n_states();
        let cands = (0..nw)
            .map(|i| {
                if all {
                    (0..nw).collect()
                } else {
                    chain.row(i).iter().map(|e| e.0).collect()
                }
            })
            .collect();
        UncertainChain::new(chain.clone(), cands, vec![radius; nw]).unwrap()
    }

    /// Boxes `[p - width, p + width]` (clamped to [0, 1]) over each row's support, or over
    /// every state (`all`).
    pub(super) fn boxes(chain: &TransitionMatrix, width: f64, all: bool) -> UncertainChain {
        let ball = sets(chain, 0.0, all);
        let nw = chain.n_states();
        let cands: Vec<Vec<usize>> = (0..nw).map(|i| ball.candidates(i).to_vec()).collect();
        let intervals = cands
            .iter()
            .enumerate()
            .map(|(i, c)| {
                c.iter()
                    .map(|&j| {
                        let p = mass(chain.row(i), j);
                        ((p - width).max(0.0), (p + width).min(1.0))
                    })
                    .collect()
            })
            .collect();
        UncertainChain::with_intervals(chain.clone(), cands, intervals).unwrap()
    }

    #[test]
    fn kl_boxes_are_tighter_than_the_l1_ball_for_a_concentrated_row() {
        let m = TransitionMatrix::from_rows(vec![
            vec![(0, 0.9), (1, 0.06), (2, 0.04)],
            vec![(1, 1.0)],
            vec![(0, 0.5), (2, 0.5)],
        ])
        .unwrap();
        let counts = [100, 30, 0];
        let extra = |i: usize| if i == 0 { vec![3] } else { Vec::new() };
        let m4 = TransitionMatrix::from_rows(
            (0..4)
                .map(|i| {
                    if i < 3 {
                        m.row(i).to_vec()
                    } else {
                        vec![(3, 1.0)]
                    }
                })
                .collect(),
        )
        .unwrap();
        let counts4 = [100, 30, 0, 0];
        let ball = UncertainChain::from_counts(m4.clone(), &counts4, 0.05, extra).unwrap();
        let kl = UncertainChain::from_counts_shaped(
            m4,
            &counts4,
            0.05,
            (Confidence::AllRows, SetShape::Kl),
            extra,
        )
        .unwrap();
        let _ = (m, counts);
        assert!(ball.intervals(0).is_none());
        let b = kl.intervals(0).unwrap();
        assert_eq!(kl.candidates(0), &[0, 1, 2, 3]);
        // Row 0's 4 candidates are the only entries sharing alpha (row 1 has one candidate,
        // rows 2 and 3 no count): t = ln(2 / (0.05 / 4)).
        let t = (2.0 / (0.05f64 / 4.0)).ln();
        assert_eq!(b[3], kl_interval(0.0, 100, t));
        assert_eq!(kl.intervals(1).unwrap(), &[(1.0, 1.0)]);
        assert!(kl.intervals(2).unwrap().iter().all(|&x| x == (0.0, 1.0)));
        // The worst case over the box never lies below the ball's here, nor above nominal.
        let v = [100.0, 50.0, 20.0, 0.0];
        let mut sc = Vec::new();
        let wb = ball.worst_expectation(0, |j| v[j], &mut sc);
        let wk = kl.worst_expectation(0, |j| v[j], &mut sc);
        let nominal = 0.9 * 100.0 + 0.06 * 50.0 + 0.04 * 20.0;
        assert!(wb < wk && wk < nominal, "{wb} {wk} {nominal}");
    }

    #[test]
    fn intervals_are_checked() {
        let m =
            TransitionMatrix::from_rows(vec![vec![(0, 0.5), (1, 0.5)], vec![(1, 1.0)]]).unwrap();
        let c = vec![vec![0, 1], vec![1]];
        let ok = vec![vec![(0.4, 0.6), (0.4, 0.6)], vec![(1.0, 1.0)]];
        let set = UncertainChain::with_intervals(m.clone(), c.clone(), ok).unwrap();
        // 2 min(0.2 down, 0.2 up): an upper bound on the L1 distance within the box.
        assert!((set.radius(0) - 0.4).abs() < 1e-12 && set.radius(1) == 0.0);
        // p outside its interval, an interval too many, a bound above 1.
        let bad = vec![vec![(0.6, 0.7), (0.4, 0.6)], vec![(1.0, 1.0)]];
        assert!(UncertainChain::with_intervals(m.clone(), c.clone(), bad).is_err());
        let bad = vec![vec![(0.4, 0.6), (0.4, 0.6), (0.0, 1.0)], vec![(1.0, 1.0)]];
        assert!(UncertainChain::with_intervals(m.clone(), c.clone(), bad).is_err());
        let bad = vec![vec![(0.4, 1.6), (0.4, 0.6)], vec![(1.0, 1.0)]];
        assert!(UncertainChain::with_intervals(m, c, bad).is_err());
    }

    #[test]
    fn sets_are_checked() {
        let m =
            TransitionMatrix::from_rows(vec![vec![(0, 0.5), (1, 0.5)], vec![(1, 1.0)]]).unwrap();
        assert!(UncertainChain::new(m.clone(), vec![vec![0, 1], vec![1]], vec![0.1, 0.0]).is_ok());
        // Row 0's successor 1 missing from its candidates.
        assert!(UncertainChain::new(m.clone(), vec![vec![0], vec![1]], vec![0.1, 0.0]).is_err());
        assert!(
            UncertainChain::new(m.clone(), vec![vec![0, 1], vec![1, 7]], vec![0.1, 0.0]).is_err()
        );
        assert!(
            UncertainChain::new(m.clone(), vec![vec![0, 1], vec![1]], vec![-1.0, 0.0]).is_err()
        );
        assert!(UncertainChain::new(m.clone(), vec![vec![0, 1]], vec![0.1]).is_err());
        let c = UncertainChain::from_counts(m, &[40, 10], 0.05, |i| vec![1 - i]).unwrap();
        assert_eq!(c.candidates(1), &[1, 0]);
        assert!(c.radius(0) > 0.0 && c.radius(1) > c.radius(0));
    }

    #[test]
    fn per_row_radii_are_the_concentration_bound_at_alpha() {
        let m = TransitionMatrix::from_rows(vec![
            vec![(0, 0.5), (1, 0.5)],
            vec![(0, 0.2), (1, 0.8)],
            vec![(2, 1.0)],
        ])
        .unwrap();
        let counts = [40, 0, 10];
        let all = UncertainChain::from_counts(m.clone(), &counts, 0.05, |_| Vec::new()).unwrap();
        let row =
            UncertainChain::from_counts_with(m, &counts, 0.05, Confidence::PerRow, |_| Vec::new())
                .unwrap();
        // Only row 0 needs a share of alpha (row 1 has no count, row 2 one candidate).
        assert_eq!(all.radius(0), l1_radius(40, 2, 0.05).unwrap());
        assert_eq!(row.radius(0), l1_radius(40, 2, 0.05).unwrap());
        assert_eq!((all.radius(1), all.radius(2)), (2.0, 0.0));
        let three = TransitionMatrix::from_rows(vec![vec![(0, 0.5), (1, 0.5)]; 2]).unwrap();
        let all = UncertainChain::from_counts(three.clone(), &[40, 40], 0.05, |_| vec![]).unwrap();
        let row = UncertainChain::from_counts_with(
            three,
            &[40, 40],
            0.05,
            Confidence::PerRow,
            |_| vec![],
        )
        .unwrap();
        assert_eq!(all.radius(0), l1_radius(40, 2, 0.025).unwrap());
        assert!(row.radius(0) < all.radius(0));
    }

    #[test]
    fn radius_zero_is_the_reference_operator_to_the_bit() {
        let p = crate::test_problems::Synthetic::new([4, 3, 5], 3, 2, 3, 7).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let nw = chain.n_states();
        let cands: Vec<Vec<usize>> = (0..nw)
            .map(|i| chain.row(i).iter().map(|e| e.0).collect())
            .collect();
        let set = UncertainChain::new(chain.clone(), cands, vec![0.0; nw]).unwrap();
        let size = grid.n_nodes() * nw;
        let v: Vec<f64> = (0..size).map(|k| (k % 17) as f64).collect();
        let (mut a, mut b) = (vec![0.0; size], vec![0.0; size]);
        let ra = bellman(&p, &grid, &set, Interpolation::Linear, 0.97, &v, &mut a).unwrap();
        let rb = crate::solver::reference::bellman(
            &p,
            &grid,
            &chain,
            Interpolation::Linear,
            0.97,
            &v,
            &mut b,
        )
        .unwrap();
        assert_eq!(ra.to_bits(), rb.to_bits());
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        // A positive radius can only lower the backup.
        let set = UncertainChain::new(
            chain.clone(),
            (0..nw).map(|_| (0..nw).collect()).collect(),
            vec![0.3; nw],
        )
        .unwrap();
        bellman(&p, &grid, &set, Interpolation::Linear, 0.97, &v, &mut a).unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| *x <= *y + 1e-9));
        assert!(a.iter().zip(&b).any(|(x, y)| *x < *y - 1e-6));
    }

    /// On the two-state storm the worst row of each ball is known: `r / 2` more mass on
    /// "storm" from calm, `r / 2` less leaving it, so the robust value is the exit time of
    /// the storm with `a + r / 2` and `b - r / 2`, in closed form.
    #[test]
    fn robust_storm_is_the_storm_with_the_worst_rows() {
        let (a, b, h, r) = (0.2, 0.5, 12, 0.2);
        let storm = crate::test_problems::TwoStateStorm::new(a, b, h).unwrap();
        let grid = storm.grid();
        let set =
            UncertainChain::new(storm.chain(), vec![vec![0, 1], vec![0, 1]], vec![r, r]).unwrap();
        let (v, sweeps) = value_iteration(
            &storm,
            &grid,
            &set,
            Interpolation::Linear,
            1.0,
            1e-10,
            100_000,
        )
        .unwrap();
        assert!(sweeps > 10);
        let worst = crate::test_problems::TwoStateStorm::new(a + r / 2.0, b - r / 2.0, h).unwrap();
        let n = grid.n_nodes();
        for x in 0..=h {
            for w in 0..2 {
                let want = worst.exit_time(x, w);
                let got = v[w * n + x];
                assert!(
                    (got - want).abs() < 1e-6 * want.max(1.0),
                    "x {x} w {w}: {got} vs {want}"
                );
                assert!(got <= storm.exit_time(x, w) + 1e-9);
            }
        }
    }
}
