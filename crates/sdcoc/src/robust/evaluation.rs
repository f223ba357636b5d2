//! A fixed policy's value with its uncertainty from the chain's counts: its robust value (the
//! worst case over the rows' sets of [`UncertainChain`]) and its values in chains drawn from
//! the rows' posterior.
//!
//! The value of a policy `pi` (paper Section 4, eq. 37, for the one control `pi(x, w)` at
//! every state) is the fixed point of `V = r_pi + delta P_pi V`, with `P_pi` the transitions
//! of the chain counted from data (Section 3.3, eq. 35). Two questions about the estimate:
//!
//! * **Robust value** ([`PolicyEvaluator::robust`]): the fixed point of `V = r_pi + delta
//!   min_{q in P_i} sum_j q_j F(x', w_j)`, the worst case over each row's L1 ball taken at
//!   every step (robust policy evaluation, Iyengar 2005, Section 3; Nilim and El Ghaoui 2005).
//!   When every true row lies in its ball (with the probability the sets' confidence states),
//!   it is a lower bound on the policy's value in the true chain. Iterated from zero with
//!   reward 1 the passes rise monotonically toward it, so a value stopped early is still
//!   below it.
//! * **Posterior spread** ([`PolicyEvaluator::posterior`]): the policy's value in chains whose
//!   rows are drawn from `Dirichlet(alpha_i p_i)` ([`Posterior`]: with `alpha_i` the row's
//!   counted transitions plus its prior pseudo-counts, the posterior of a multinomial row
//!   under the Dirichlet prior of [`crate::markov::Prior`]); each sample is evaluated for the
//!   same fixed policy (policy evaluation, not a new solve). Sample `k` draws from its own
//!   `ChaCha8Rng::seed_from_u64(seed)` stream `k`, so the samples are the same on any number of
//!   threads.
//!
//! The robust value runs the evaluation passes of the layered robust solve
//! ([`super::solve_policy_iteration`]: the same backup, [`super::sets::worst_of`] over each row's
//! candidates) on a plan built once over the rows' candidates, each state's own equation solved
//! exactly (its right side is concave and piecewise affine in the state's value: one Newton
//! step per backup, as the solve takes, can cycle between two pieces). A chain of other masses
//! on the same candidates (a posterior sample, or the estimate itself,
//! [`PolicyEvaluator::nominal`]) is evaluated by the nominal layered evaluation
//! ([`GaussSeidelPlan::evaluate_policy`]: self-loop removal and Anderson mixing) on a plan of
//! its own.

use super::UncertainChain;
use super::fast::support_chain;
use crate::grid::Grid;
use crate::problem::Problem;
use crate::solver::layered::RobustLayered;
use crate::solver::{CheckedConfig, GaussSeidelPlan, build_pool, in_pool};
use crate::{Error, Result, TransitionMatrix};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma};
use rayon::prelude::*;

/// The value of a fixed policy and what the evaluation did.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyValue {
    /// The value, `[w][node]` (0 at inadmissible states).
    pub value: Vec<f64>,
    /// Whether every layer met the stopping rule (a pass changing no value by more than
    /// `epsilon`) within the cap.
    pub converged: bool,
    /// Passes over a layer.
    pub passes: usize,
    /// The work in full-grid sweep equivalents of the max backup (a pass counts one
    /// control's share of its layer).
    pub sweep_equivalents: f64,
}

/// The posterior of a counted chain's rows: row `i` drawn from `Dirichlet(alpha_i p_i)` over
/// the row's successors, with `p_i` the estimated row and `alpha_i` its concentration (the
/// counted transitions plus the prior's pseudo-counts: then `alpha_i p_ij` is the count of
/// `i -> j` plus its pseudo-count). A row of concentration 0 (no count and no prior) or of one
/// successor is not drawn: it keeps its estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    nominal: TransitionMatrix,
    concentration: Vec<f64>,
}

impl Posterior {
    /// Binds the estimate to its rows' concentrations (one per row, finite and `>= 0`).
    pub fn new(nominal: TransitionMatrix, concentration: Vec<f64>) -> Result<Self> {
        if concentration.len() != nominal.n_states() {
            return Err(Error::Mismatch(format!(
                "{} concentrations for a chain of {} states",
                concentration.len(),
                nominal.n_states()
            )));
        }
        if let Some(i) = concentration
            .iter()
            .position(|a| !(a.is_finite() && *a >= 0.0))
        {
            return Err(Error::InvalidParameter {
                name: format!("concentration of row {i}"),
                value: concentration[i].to_string(),
                reason: "expected a finite number >= 0 (transitions counted plus pseudo-counts)"
                    .into(),
            });
        }
        Ok(Self {
            nominal,
            concentration,
        })
    }

    /// The estimated chain.
    pub fn nominal(&self) -> &TransitionMatrix {
        &self.nominal
    }

    /// The rows that are drawn (concentration above 0 and more than one successor).
    pub fn drawn_rows(&self) -> usize {
        (0..self.nominal.n_states())
            .filter(|&i| self.is_drawn(i))
            .count()
    }

    fn is_drawn(&self, i: usize) -> bool {
        self.concentration[i] > 0.0 && self.nominal.row(i).len() > 1
    }

    /// One chain drawn from the posterior with `rng`: each drawn row from its Dirichlet (a
    /// normalized draw of independent `Gamma(alpha_i p_ij, 1)`), the others as estimated. A
    /// draw whose gammas all underflow to 0 (only for concentrations far below 1) keeps the
    /// estimate of that row.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> Result<Vec<Vec<(usize, f64)>>> {
        (0..self.nominal.n_states())
            .map(|i| {
                let row = self.nominal.row(i);
                if !self.is_drawn(i) {
                    return Ok(row.to_vec());
                }
                let a = self.concentration[i];
                let mut draw = Vec::with_capacity(row.len());
                for &(j, p) in row {
                    let g = Gamma::new(a * p, 1.0).map_err(|e| Error::InvalidParameter {
                        name: format!("Dirichlet parameter of row {i}, successor {j}"),
                        value: (a * p).to_string(),
                        reason: format!("expected a positive finite shape ({e})"),
                    })?;
                    draw.push((j, g.sample(rng)));
                }
                let total: f64 = draw.iter().map(|e| e.1).sum();
                if !(total > 0.0 && total.is_finite()) {
                    return Ok(row.to_vec());
                }
                Ok(draw.into_iter().map(|(j, g)| (j, g / total)).collect())
            })
            .collect()
    }
}

/// Evaluates one fixed policy in a chain's sets and posterior (see the module
/// documentation): the plan is built once over the rows' candidates.
pub struct PolicyEvaluator<'a, P: Problem> {
    problem: &'a P,
    grid: &'a Grid,
    kind: crate::grid::Interpolation,
    chain: &'a UncertainChain,
    plan: GaussSeidelPlan,
    policy: Vec<u32>,
    policy_w: Vec<u32>,
    delta: f64,
    epsilon: f64,
    max_sweeps: f64,
    pool: Option<rayon::ThreadPool>,
}

impl<'a, P: Problem> PolicyEvaluator<'a, P> {
    /// The evaluator of `policy` (`[w][node]`, e.g. [`crate::Solution::policy`]; entries at
    /// inadmissible states are ignored) on `problem`, `grid` and the sets of `chain`, with
    /// `cfg`'s `delta`, `epsilon` (per pass, per layer), `max_iterations` (the cap in sweep
    /// equivalents of each evaluation), interpolation and `threads`. Fails on a policy of the
    /// wrong length or with a control the problem does not have.
    pub fn new(
        problem: &'a P,
        grid: &'a Grid,
        chain: &'a UncertainChain,
        policy: &[u32],
        cfg: &CheckedConfig,
    ) -> Result<Self> {
        let c = cfg.config();
        let pool = build_pool(c.threads)?;
        let support = support_chain(chain)?;
        let plan = in_pool(&pool, || {
            GaussSeidelPlan::new(problem, grid, &support, c.interpolation)
        })?;
        let policy_w = policy.to_vec();
        let policy = plan.policy_node_major(policy)?;
        Ok(Self {
            problem,
            grid,
            kind: c.interpolation,
            policy_w,
            chain,
            plan,
            policy,
            delta: c.delta,
            epsilon: c.epsilon,
            max_sweeps: c.max_iterations as f64,
            pool,
        })
    }

    /// The policy's robust value: the worst case over every row's set at every step, from
    /// `start` (`[w][node]`; zero if `None`: from zero with non-negative rewards the value
    /// stays below the robust fixed point however early the passes stop).
    pub fn robust(&self, start: Option<&[f64]>) -> Result<PolicyValue> {
        let nw = self.chain.nominal().n_states();
        let radii = (0..nw).map(|i| self.chain.radius(i)).collect();
        let layered = RobustLayered::new(
            &self.plan,
            |i| self.chain.nominal().row(i).to_vec(),
            radii,
            self.delta,
        )
        .with_boxes_of(self.chain);
        let mut v = self.plan.start_node_major(start)?;
        let out = layered.evaluate(&mut v, &self.policy, self.epsilon, self.max_sweeps)?;
        Ok(PolicyValue {
            value: self.plan.to_w_major(&v),
            converged: out.converged,
            passes: out.passes,
            sweep_equivalents: out.sweeps,
        })
    }

    /// The policy's value in the estimated chain (radius 0), from `start` (or zero).
    pub fn nominal(&self, start: Option<&[f64]>) -> Result<PolicyValue> {
        self.with_rows(self.chain.nominal().rows(), start)
    }

    /// The policy's value in the chain of `rows` (`(j, p_ij)` per row, each successor among
    /// the row's candidates), from `start` (or zero): [`GaussSeidelPlan::evaluate_policy`] on
    /// the plan of that chain, at most `max_iterations` passes.
    pub fn with_rows(
        &self,
        rows: &[Vec<(usize, f64)>],
        start: Option<&[f64]>,
    ) -> Result<PolicyValue> {
        let nw = self.chain.nominal().n_states();
        if rows.len() != nw {
            return Err(Error::Mismatch(format!(
                "{} rows for a chain of {nw} states",
                rows.len()
            )));
        }
        for (i, row) in rows.iter().enumerate() {
            if let Some(&(j, _)) = row
                .iter()
                .find(|e| !self.chain.candidates(i).contains(&e.0))
            {
                return Err(Error::InvalidParameter {
                    name: format!("row {i}"),
                    value: format!("successor {j}"),
                    reason: "expected only the row's candidates".into(),
                });
            }
        }
        let chain = TransitionMatrix::from_rows(rows.to_vec())?;
        let plan = GaussSeidelPlan::new(self.problem, self.grid, &chain, self.kind)?;
        let out = plan.evaluate_policy(
            &self.policy_w,
            self.delta,
            self.epsilon,
            self.max_sweeps as usize,
            start,
        )?;
        Ok(PolicyValue {
            value: out.value,
            converged: out.converged,
            passes: out.residuals.len(),
            sweep_equivalents: out.sweeps,
        })
    }

    /// The policy's value in each of `samples` chains drawn from `posterior` (its estimate
    /// must be this evaluator's chain), sample `k` from stream `k` of `seed`, each started
    /// from `start` (or zero) and reduced by `reduce` (the value `[w][node]` to what the
    /// caller keeps, e.g. the value at a start state). In sample order; the same numbers on
    /// any number of threads.
    pub fn posterior<R: Send>(
        &self,
        posterior: &Posterior,
        samples: usize,
        seed: u64,
        start: Option<&[f64]>,
        reduce: impl Fn(&PolicyValue) -> R + Sync,
    ) -> Result<Vec<R>> {
        if posterior.nominal() != self.chain.nominal() {
            return Err(Error::Mismatch(
                "the posterior's estimate is not the evaluator's chain".into(),
            ));
        }
        in_pool(&self.pool, || {
            (0..samples)
                .into_par_iter()
                .map(|k| {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    rng.set_stream(k as u64);
                    let rows = posterior.sample(&mut rng)?;
                    Ok(reduce(&self.with_rows(&rows, start)?))
                })
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::sets;
    use super::*;
    use crate::grid::Interpolation;
    use crate::solver::Config;
    use crate::test_problems::{Synthetic, TwoStateStorm};

    fn config(delta: f64, threads: Option<usize>) -> CheckedConfig {
        Config {
            delta,
            epsilon: 1e-11,
            max_iterations: 1_000_000,
            threads,
            ..Config::default()
        }
        .check()
        .unwrap()
    }

    /// The storm's value `[w][node]` in closed form for switching probabilities `a`, `b`.
    fn storm_value(a: f64, b: f64, h: usize) -> Vec<f64> {
        let s = TwoStateStorm::new(a, b, h).unwrap();
        (0..2)
            .flat_map(|w| (0..=h).map(move |x| (w, x)))
            .map(|(w, x)| s.exit_time(x, w))
            .collect()
    }

    fn close(a: &[f64], b: &[f64], rel: f64) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= rel * y.abs().max(1.0), "{x} vs {y}");
        }
    }

    #[test]
    fn radius_zero_is_the_nominal_evaluation() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 5).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let cfg = config(0.95, None);
        let size = grid.n_nodes() * chain.n_states();
        // A policy that is not the optimal one: control k mod 3.
        let policy: Vec<u32> = (0..size).map(|k| (k % 3) as u32).collect();
        let set = sets(&chain, 0.0, true);
        let ev = PolicyEvaluator::new(&p, &grid, &set, &policy, &cfg).unwrap();
        let robust = ev.robust(None).unwrap();
        let nominal = ev.nominal(None).unwrap();
        assert!(robust.converged && nominal.converged);
        let plan = GaussSeidelPlan::new(&p, &grid, &chain, Interpolation::Linear).unwrap();
        let want = plan
            .evaluate_policy(&policy, 0.95, 1e-12, 1_000_000, None)
            .unwrap();
        close(&robust.value, &want.value, 1e-8);
        close(&nominal.value, &want.value, 1e-8);
        // A positive radius lowers the value, never raises it.
        let wide = sets(&chain, 0.4, true);
        let ev = PolicyEvaluator::new(&p, &grid, &wide, &policy, &cfg).unwrap();
        let low = ev.robust(None).unwrap();
        let nom = ev.nominal(None).unwrap();
        close(&nom.value, &want.value, 1e-8);
        assert!(
            low.value
                .iter()
                .zip(&nom.value)
                .all(|(r, n)| *r <= n + 1e-9)
        );
        assert!(low.value.iter().zip(&nom.value).any(|(r, n)| *r < n - 1e-3));
    }

    /// On the two-state storm (one control) the robust value is the minimum of the exit time
    /// over every chain of the two balls, found by brute force over a grid of rows; and it is
    /// the storm of the worst rows, `a + r / 2`, `b - r / 2`.
    #[test]
    fn storm_robust_value_is_the_brute_force_minimum() {
        let (a, b, h, r) = (0.2, 0.5, 10, 0.3);
        let storm = TwoStateStorm::new(a, b, h).unwrap();
        let grid = storm.grid();
        let set = sets(&storm.chain(), r, true);
        let policy = vec![0u32; 2 * grid.n_nodes()];
        let ev = PolicyEvaluator::new(&storm, &grid, &set, &policy, &config(1.0, None)).unwrap();
        let got = ev.robust(None).unwrap();
        assert!(got.converged);
        // Rows (1 - a', a') and (b', 1 - b') in their balls: |a' - a| <= r / 2, |b' - b| <= r / 2.
        let m = 60;
        let mut brute = vec![f64::INFINITY; got.value.len()];
        for ka in 0..=m {
            for kb in 0..=m {
                let a2 = a - r / 2.0 + r * ka as f64 / m as f64;
                let b2 = b - r / 2.0 + r * kb as f64 / m as f64;
                for (best, v) in brute.iter_mut().zip(storm_value(a2, b2, h)) {
                    *best = best.min(v);
                }
            }
        }
        close(&got.value, &brute, 1e-7);
        close(&got.value, &storm_value(a + r / 2.0, b - r / 2.0, h), 1e-7);
        let nominal = ev.nominal(None).unwrap();
        close(&nominal.value, &storm_value(a, b, h), 1e-7);
    }

    #[test]
    fn posterior_mean_approaches_the_nominal_value_as_counts_grow() {
        let (a, b, h) = (0.2, 0.5, 8);
        let storm = TwoStateStorm::new(a, b, h).unwrap();
        let grid = storm.grid();
        let set = sets(&storm.chain(), 0.0, false);
        let policy = vec![0u32; 2 * grid.n_nodes()];
        let ev = PolicyEvaluator::new(&storm, &grid, &set, &policy, &config(1.0, None)).unwrap();
        let at = grid.n_nodes() + h; // (x = H, storm)
        let want = storm.exit_time(h, 1);
        let mut spreads = Vec::new();
        for count in [20.0, 2_000.0, 200_000.0] {
            let post = Posterior::new(storm.chain(), vec![count; 2]).unwrap();
            assert_eq!(post.drawn_rows(), 2);
            let v = ev
                .posterior(&post, 200, 7, None, |pv| pv.value[at])
                .unwrap();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 199.0).sqrt();
            // The mean within 4 standard errors plus the Dirichlet's bias (of order 1 / n).
            assert!(
                (mean - want).abs() <= 4.0 * sd / 200f64.sqrt() + 50.0 / count * want,
                "count {count}: mean {mean}, nominal {want}, sd {sd}"
            );
            spreads.push(sd);
        }
        assert!(spreads[0] > 5.0 * spreads[1] && spreads[1] > 5.0 * spreads[2]);
        assert!(spreads[2] / want < 0.01);
    }

    #[test]
    fn posterior_samples_do_not_depend_on_the_thread_count() {
        let p = Synthetic::new([5, 4, 6], 3, 3, 4, 9).unwrap();
        let grid = p.grid().unwrap();
        let chain = p.chain().unwrap();
        let set = sets(&chain, 0.0, false);
        let size = grid.n_nodes() * chain.n_states();
        let policy = vec![1u32; size];
        let post = Posterior::new(chain.clone(), vec![30.0; chain.n_states()]).unwrap();
        let mut seen = Vec::new();
        for threads in [Some(1), Some(2), None] {
            let cfg = config(0.9, threads);
            let ev = PolicyEvaluator::new(&p, &grid, &set, &policy, &cfg).unwrap();
            seen.push(
                ev.posterior(&post, 6, 42, None, |v| v.value.clone())
                    .unwrap(),
            );
        }
        assert_eq!(seen[0], seen[1]);
        assert_eq!(seen[0], seen[2]);
        // Different samples differ, and another seed gives others.
        assert_ne!(seen[0][0], seen[0][1]);
        let cfg = config(0.9, None);
        let ev = PolicyEvaluator::new(&p, &grid, &set, &policy, &cfg).unwrap();
        let other = ev
            .posterior(&post, 1, 43, None, |v| v.value.clone())
            .unwrap();
        assert_ne!(other[0], seen[0][0]);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let storm = TwoStateStorm::new(0.2, 0.5, 4).unwrap();
        let grid = storm.grid();
        let set = sets(&storm.chain(), 0.1, false);
        let cfg = config(1.0, None);
        assert!(PolicyEvaluator::new(&storm, &grid, &set, &[0; 3], &cfg).is_err());
        assert!(PolicyEvaluator::new(&storm, &grid, &set, &[1; 10], &cfg).is_err());
        assert!(Posterior::new(storm.chain(), vec![1.0]).is_err());
        assert!(Posterior::new(storm.chain(), vec![1.0, f64::NAN]).is_err());
        assert!(Posterior::new(storm.chain(), vec![1.0, -1.0]).is_err());
        let ev = PolicyEvaluator::new(&storm, &grid, &set, &[0; 10], &cfg).unwrap();
        let other = TwoStateStorm::new(0.3, 0.5, 4).unwrap().chain();
        let post = Posterior::new(other, vec![5.0, 5.0]).unwrap();
        assert!(ev.posterior(&post, 2, 0, None, |_| ()).is_err());
        // A row without count keeps its estimate.
        let post = Posterior::new(storm.chain(), vec![0.0, 5.0]).unwrap();
        assert_eq!(post.drawn_rows(), 1);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let rows = post.sample(&mut rng).unwrap();
        assert_eq!(rows[0], storm.chain().row(0).to_vec());
        assert!((rows[1].iter().map(|e| e.1).sum::<f64>() - 1.0).abs() < 1e-12);
    }
}
