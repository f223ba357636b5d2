//! A solution's predicted flight time with its uncertainty from the chain's counts (issue 17,
//! "promises with error bars"): the policy of a solution folder evaluated, for that fixed
//! policy ([`sdcoc::robust::PolicyEvaluator`]), in the estimated chain (the nominal
//! prediction), over the rows' L1 balls at a confidence (the robust lower bound) and in
//! chains drawn from the rows' Dirichlet posterior (the spread).
//!
//! The chain is the one counted from the mission (paper Section 3.3, eq. 35); each row's
//! posterior is `Dirichlet(M_ij + prior pseudo-count)` ([`sdcoc::markov::Prior`]), whose mean
//! is the estimated row. A chain without counts (read from a file that does not record them)
//! has no posterior and no sets: the uncertainty is then unavailable, never zero.

use super::bad;
use crate::experiment;
use crate::problem::SuavProblem;
use crate::solution_dir::LoadedSolution;
use crate::{Config, Result};
use sdcoc::markov::{EstimatedChain, Prior};
use sdcoc::robust::{Confidence, PolicyEvaluator, Posterior, SetShape, UncertainChain};
use sdcoc::{Solution, TransitionMatrix};
use serde::{Deserialize, Serialize};

/// Posterior samples of the chain by default: each is one evaluation of the fixed policy;
/// chosen from the measured cost of one evaluation (docs/robustness.md, "Error bars").
pub const DEFAULT_SAMPLES: usize = 20;

/// How the prediction's uncertainty is computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PredictionSettings {
    /// `1 - alpha` of the robust sets (all rows at once). Default 0.95.
    pub confidence: f64,
    /// Posterior samples of the chain. Default [`DEFAULT_SAMPLES`].
    pub samples: usize,
    /// Seed of the samples' streams (sample `k` draws from stream `k`).
    pub seed: u64,
    /// Stopping tolerance of every evaluation: a layer ends when a pass changes no value by
    /// more than this \[steps\]. Default 1e-3 (as the study's robust solve). The robust
    /// evaluation rises from zero, so a looser tolerance only lowers its bound.
    pub epsilon: f64,
}

impl Default for PredictionSettings {
    fn default() -> Self {
        Self {
            confidence: 0.95,
            samples: DEFAULT_SAMPLES,
            seed: 0,
            epsilon: 1e-3,
        }
    }
}

/// The counts the prediction rests on, over the solver's disturbance states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowCounts {
    /// Rows (disturbance states).
    pub rows: usize,
    /// Rows with at least one counted transition.
    pub counted_rows: usize,
    /// Rows drawn from their posterior (counted or given prior mass, and more than one
    /// successor); the others keep their estimate in every sample.
    pub drawn_rows: usize,
    /// Transitions counted, in all.
    pub transitions: u64,
    /// Transitions of a counted row: least, median and most.
    pub per_row: [u64; 3],
    /// Rows counted from fewer than 20 transitions.
    pub thin_rows: usize,
}

/// The predicted flight time with its uncertainty, from one start (`x0` of the record it is
/// part of), for the solution's policy at its `delta`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionInterval {
    /// The solution's value `V(x0)` over the `w0` distribution \[s\] (what `simulate`
    /// reports as the prediction).
    pub value_s: f64,
    /// The fixed policy's value in the estimated chain \[s\] (its evaluation; equal to
    /// `value_s` up to the solve's tolerance for the solution's own greedy policy).
    pub nominal_s: f64,
    /// The policy's robust value \[s\]: its value when every row takes the worst case in its
    /// L1 ball at every step; with probability at least `confidence` (every row's true
    /// probabilities in their ball, all rows at once), a lower bound on the policy's
    /// expected flight time in the true chain (of the grid problem; iterated from below, so
    /// also below the robust fixed point where the passes stopped early).
    pub robust_lower_s: f64,
    /// `1 - alpha` of the robust sets.
    pub confidence: f64,
    /// What the level promises.
    pub statement: Confidence,
    /// The rows' L1 radii: least, median and largest.
    pub radius_range: [f64; 3],
    /// Mean of the policy's value over the posterior samples \[s\].
    pub posterior_mean_s: f64,
    /// 2.5% quantile over the samples \[s\] (linear interpolation between order statistics).
    pub posterior_q025_s: f64,
    /// 97.5% quantile over the samples \[s\].
    pub posterior_q975_s: f64,
    /// Posterior samples.
    pub samples: usize,
    /// Seed of the samples' streams.
    pub seed: u64,
    /// Whether every evaluation met its stopping rule within the cap.
    pub converged: bool,
    /// The counts it rests on.
    pub counts: RowCounts,
    /// Seconds of one evaluation of the policy (the nominal one, its plan included).
    pub evaluation_seconds: f64,
    /// Seconds of the robust evaluation (its plan over the candidates included).
    pub robust_seconds: f64,
    /// Seconds of the whole computation (plan, nominal, robust and the samples).
    pub seconds: f64,
}

/// A prediction's uncertainty, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum PredictionUncertainty {
    /// Computed.
    Available(PredictionInterval),
    /// Not computable (the chain has no counts): unknown, not zero.
    Unavailable {
        /// Why.
        reason: String,
    },
}

/// The robust sets of a chain over the solver's disturbance states `cells` (transitions
/// `transitions`): each row's L1 ball over its support, radius from its counted transitions
/// at `1 - alpha` as `statement` says. Refused for a chain without counts (one read from a
/// file that does not record them).
pub fn uncertain_chain_of(
    chain: &EstimatedChain,
    cells: &[usize],
    transitions: &TransitionMatrix,
    confidence: f64,
    statement: Confidence,
) -> Result<UncertainChain> {
    uncertain_chain_shaped(
        chain,
        cells,
        transitions,
        confidence,
        (statement, SetShape::L1),
    )
}

/// [`uncertain_chain_of`] with the sets' shape: L1 balls or the boxes of the candidates' KL
/// intervals ([`SetShape`], [`UncertainChain::from_counts_shaped`]).
pub fn uncertain_chain_shaped(
    chain: &EstimatedChain,
    cells: &[usize],
    transitions: &TransitionMatrix,
    confidence: f64,
    (statement, shape): (Confidence, SetShape),
) -> Result<UncertainChain> {
    let counts = state_counts(chain, cells)?;
    Ok(UncertainChain::from_counts_shaped(
        transitions.clone(),
        &counts,
        1.0 - confidence,
        (statement, shape),
        |_| Vec::new(),
    )?)
}

/// Counted transitions out of each disturbance state.
fn state_counts(chain: &EstimatedChain, cells: &[usize]) -> Result<Vec<u64>> {
    let counts = chain.row_transitions().ok_or_else(|| {
        bad(
            "chain",
            "no counts",
            "a chain counted from data (one read from a file without counts has no sets)",
        )
    })?;
    Ok(cells.iter().map(|&c| counts[c]).collect())
}

/// The posterior of the rows: concentration `M_i + a_i` for a counted row (`a_i` the prior's
/// mass, [`sdcoc::markov::Prior::weight`], where the prior changed the row), 0 (not drawn)
/// for a row without counts (a prior-only row keeps its estimate).
fn posterior_of(
    prior: &Prior,
    counts: &[u64],
    transitions: &TransitionMatrix,
) -> Result<Posterior> {
    let concentration = counts
        .iter()
        .map(|&m| {
            let a = if m > 0 && !prior.is_none() {
                prior.weight(m).max(0.0)
            } else {
                0.0
            };
            m as f64 + a
        })
        .collect();
    Ok(Posterior::new(transitions.clone(), concentration)?)
}

/// The `q` quantile of sorted `xs` (linear between order statistics; NaN if empty).
pub(super) fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let h = q * (xs.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    xs[lo] + (h - lo as f64) * (xs[hi] - xs[lo])
}

/// What a prediction is computed from: the folder's configuration, its chain, the solver's
/// disturbance states, the problem and the solution (its policy, value, grid and `delta`).
#[derive(Debug, Clone, Copy)]
pub struct PredictionInput<'a> {
    /// The configuration solved with (its `[mission.chain.prior]` and solver settings).
    pub cfg: &'a Config,
    /// The chain counted from the mission.
    pub chain: &'a EstimatedChain,
    /// The chain's cells that are the solver's disturbance states.
    pub cells: &'a [usize],
    /// The problem.
    pub problem: &'a SuavProblem,
    /// The solution whose policy is evaluated.
    pub solution: &'a Solution,
}

impl<'a> PredictionInput<'a> {
    /// The input of a solution of `setup` (its chain, disturbance states and problem),
    /// solved with `cfg`.
    pub fn of_setup(cfg: &'a Config, setup: &'a experiment::Setup, solution: &'a Solution) -> Self {
        Self {
            cfg,
            chain: &setup.chain,
            cells: &setup.cells,
            problem: &setup.problem,
            solution,
        }
    }
}

impl<'a> From<&'a LoadedSolution> for PredictionInput<'a> {
    fn from(l: &'a LoadedSolution) -> Self {
        Self {
            cfg: &l.cfg,
            chain: &l.chain,
            cells: &l.cells,
            problem: &l.problem,
            solution: &l.solution,
        }
    }
}

/// Refuses fewer than 2 posterior samples.
fn check_samples(settings: &PredictionSettings) -> Result<()> {
    if settings.samples < 2 {
        return Err(bad(
            "samples",
            settings.samples,
            "expected at least 2 posterior samples",
        ));
    }
    Ok(())
}

/// The solver settings of a policy's evaluations: the solution's `delta` and interpolation,
/// the configuration's solver otherwise, stopping at `epsilon`.
fn evaluation_config(
    cfg: &Config,
    sol: &Solution,
    epsilon: f64,
) -> Result<sdcoc::solver::CheckedConfig> {
    let mut c = cfg.solver.to_sdcoc();
    c.delta = sol.config.delta;
    c.interpolation = sol.config.interpolation;
    c.epsilon = epsilon;
    Ok(c.check()?)
}

/// Reads a value of the input's grid at the starts, over the `w0` distribution of
/// `simulate` (the mission's occupancy).
struct StartValues<'a> {
    problem: &'a SuavProblem,
    shell: Solution,
    init: Vec<f64>,
    starts: &'a [[f64; 3]],
}

impl<'a> StartValues<'a> {
    fn new(input: PredictionInput<'a>, starts: &'a [[f64; 3]]) -> Self {
        Self {
            problem: input.problem,
            shell: Solution {
                value: Vec::new(),
                ..input.solution.clone()
            },
            init: experiment::initial_distribution(input.chain, input.cells),
            starts,
        }
    }

    /// The value `value` (`[w][node]` on the input's grid) at every start \[s\].
    fn of(&self, value: &[f64]) -> Vec<f64> {
        let s = Solution {
            value: value.to_vec(),
            ..self.shell.clone()
        };
        self.starts
            .iter()
            .map(|&x0| experiment::predicted_value_s(self.problem, &s, x0, &self.init))
            .collect()
    }
}

/// The input's policy (fixed) evaluated in `settings.samples` chains drawn from the rows'
/// posterior (`Dirichlet(M_i + prior mass)`, [`PredictionInterval::posterior_q025_s`] without
/// the robust evaluation): per start, the sorted values \[s\] over the draws (the `w0`
/// distribution of `simulate`). `prior` is the one the chain was counted with (its mass
/// joins the counts of a counted row). `None` when the chain has no counts. Sample `k` draws
/// from ChaCha stream `k` of `settings.seed`: the same numbers on any number of threads.
pub fn posterior_values(
    input: PredictionInput<'_>,
    prior: &Prior,
    starts: &[[f64; 3]],
    settings: &PredictionSettings,
) -> Result<Option<Vec<Vec<f64>>>> {
    check_samples(settings)?;
    let sol = input.solution;
    let Ok(counts) = state_counts(input.chain, input.cells) else {
        return Ok(None);
    };
    // The evaluator's plan is built over the rows' candidates; the balls themselves are not
    // used here.
    let set = uncertain_chain_of(
        input.chain,
        input.cells,
        &sol.chain,
        0.95,
        Confidence::AllRows,
    )?;
    let posterior = posterior_of(prior, &counts, &sol.chain)?;
    let checked = evaluation_config(input.cfg, sol, settings.epsilon)?;
    let ev = PolicyEvaluator::new(input.problem, &sol.grid, &set, &sol.policy, &checked)?;
    let at = StartValues::new(input, starts);
    let draws = ev.posterior(
        &posterior,
        settings.samples,
        settings.seed,
        Some(&sol.value),
        |v| at.of(&v.value),
    )?;
    Ok(Some(
        (0..starts.len())
            .map(|k| {
                let mut xs: Vec<f64> = draws.iter().map(|d| d[k]).collect();
                xs.sort_by(f64::total_cmp);
                xs
            })
            .collect(),
    ))
}

/// The prediction of `l`'s policy from `x0` with its uncertainty; see [`predictions`].
pub fn prediction_uncertainty(
    l: &LoadedSolution,
    x0: [f64; 3],
    settings: &PredictionSettings,
) -> Result<PredictionUncertainty> {
    let mut all = predictions(l.into(), &[x0], settings)?;
    Ok(all.remove(0))
}

/// The prediction of the input's policy from each start of `starts` (the `w0` distribution of
/// `simulate`: the mission's occupancy) with its uncertainty ([`PredictionInterval`]), from
/// one set of evaluations; unavailable when the chain has no counts. Uses the solution's
/// `delta` and interpolation, the settings' `epsilon` and the configuration's solver
/// iteration cap (in sweep equivalents, or passes) for each evaluation.
pub fn predictions(
    input: PredictionInput<'_>,
    starts: &[[f64; 3]],
    settings: &PredictionSettings,
) -> Result<Vec<PredictionUncertainty>> {
    if !(settings.confidence > 0.0 && settings.confidence < 1.0) {
        return Err(bad(
            "confidence",
            settings.confidence,
            "expected a level in (0, 1)",
        ));
    }
    if !(settings.epsilon > 0.0 && settings.epsilon.is_finite()) {
        return Err(bad(
            "epsilon",
            settings.epsilon,
            "expected a finite tolerance > 0 [steps]",
        ));
    }
    check_samples(settings)?;
    let PredictionInput {
        cfg,
        chain,
        cells,
        problem,
        solution: sol,
    } = input;
    let Ok(counts) = state_counts(chain, cells) else {
        let reason = "the chain has no counts (read from a file that does not record them): \
                      no posterior and no robust sets"
            .to_string();
        return Ok(starts
            .iter()
            .map(|_| PredictionUncertainty::Unavailable {
                reason: reason.clone(),
            })
            .collect());
    };
    let t0 = std::time::Instant::now();
    let set = uncertain_chain_of(
        chain,
        cells,
        &sol.chain,
        settings.confidence,
        Confidence::AllRows,
    )?;
    let posterior = posterior_of(&cfg.mission.chain.prior, &counts, &sol.chain)?;
    let checked = evaluation_config(cfg, sol, settings.epsilon)?;
    let ev = PolicyEvaluator::new(problem, &sol.grid, &set, &sol.policy, &checked)?;
    let values = StartValues::new(input, starts);
    let at = |value: &[f64]| values.of(value);
    let t1 = std::time::Instant::now();
    let nominal = ev.nominal(Some(&sol.value))?;
    let evaluation_seconds = t1.elapsed().as_secs_f64();
    let robust = ev.robust(None)?;
    let robust_seconds = t0.elapsed().as_secs_f64() - evaluation_seconds;
    let draws = ev.posterior(
        &posterior,
        settings.samples,
        settings.seed,
        Some(&sol.value),
        |v| (at(&v.value), v.converged),
    )?;
    let converged = nominal.converged && robust.converged && draws.iter().all(|d| d.1);
    let mut radii: Vec<f64> = (0..cells.len()).map(|i| set.radius(i)).collect();
    radii.sort_by(f64::total_cmp);
    let mut counted: Vec<u64> = counts.iter().copied().filter(|&m| m > 0).collect();
    counted.sort_unstable();
    let pick = |k: usize| counted.get(k).copied().unwrap_or(0);
    let row_counts = RowCounts {
        rows: counts.len(),
        counted_rows: counted.len(),
        drawn_rows: posterior.drawn_rows(),
        transitions: counts.iter().sum(),
        per_row: [
            pick(0),
            pick(counted.len() / 2),
            pick(counted.len().saturating_sub(1)),
        ],
        thin_rows: counted.iter().filter(|&&m| m < 20).count(),
    };
    let (value, nominal, robust) = (at(&sol.value), at(&nominal.value), at(&robust.value));
    let seconds = t0.elapsed().as_secs_f64();
    Ok((0..starts.len())
        .map(|s| {
            let mut xs: Vec<f64> = draws.iter().map(|d| d.0[s]).collect();
            xs.sort_by(f64::total_cmp);
            PredictionUncertainty::Available(PredictionInterval {
                value_s: value[s],
                nominal_s: nominal[s],
                robust_lower_s: robust[s],
                confidence: settings.confidence,
                statement: Confidence::AllRows,
                radius_range: [radii[0], radii[radii.len() / 2], radii[radii.len() - 1]],
                posterior_mean_s: xs.iter().sum::<f64>() / xs.len() as f64,
                posterior_q025_s: quantile(&xs, 0.025),
                posterior_q975_s: quantile(&xs, 0.975),
                samples: settings.samples,
                seed: settings.seed,
                converged,
                counts: row_counts.clone(),
                evaluation_seconds,
                robust_seconds,
                seconds,
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&xs, 0.0), 1.0);
        assert_eq!(quantile(&xs, 1.0), 5.0);
        assert_eq!(quantile(&xs, 0.5), 3.0);
        assert!((quantile(&xs, 0.025) - 1.1).abs() < 1e-12);
        assert!(quantile(&[], 0.5).is_nan());
    }

    /// A chain read from a file without counts (a user's own transition matrix) has no
    /// uncertainty: unavailable, with the reason, never zero; bad settings are refused.
    #[test]
    fn a_chain_without_counts_says_unavailable() {
        let cfg = Config::default();
        let setup = crate::experiment::Setup::build(&cfg).unwrap();
        let mut file = setup.chain.to_file();
        file.row_transitions.clear();
        let chain = EstimatedChain::from_file(file).unwrap();
        assert!(chain.row_transitions().is_none());
        let size = setup.grid.n_nodes() * setup.transitions.n_states();
        let solution = Solution {
            grid: setup.grid.clone(),
            chain: setup.transitions.clone(),
            config: cfg.solver.to_sdcoc(),
            value: vec![0.0; size],
            policy: vec![0; size],
            iterations: 0,
            residuals: Vec::new(),
            iteration_seconds: Vec::new(),
            seconds: 0.0,
            termination: sdcoc::Termination::Converged,
            crate_version: String::new(),
        };
        let input = PredictionInput {
            cfg: &cfg,
            chain: &chain,
            cells: &setup.cells,
            problem: &setup.problem,
            solution: &solution,
        };
        let starts = [[0.5, 6.0, 0.0], [0.8, 6.0, 0.0]];
        let got = predictions(input, &starts, &PredictionSettings::default()).unwrap();
        assert_eq!(got.len(), 2);
        for u in &got {
            match u {
                PredictionUncertainty::Unavailable { reason } => {
                    assert!(reason.contains("no counts"), "{reason}")
                }
                other => panic!("expected unavailable, got {other:?}"),
            }
        }
        let bad_level = PredictionSettings {
            confidence: 1.0,
            ..PredictionSettings::default()
        };
        assert!(predictions(input, &starts, &bad_level).is_err());
        let one = PredictionSettings {
            samples: 1,
            ..PredictionSettings::default()
        };
        assert!(predictions(input, &starts, &one).is_err());
        // The robust sets refuse the same chain.
        assert!(
            uncertain_chain_of(
                &chain,
                &setup.cells,
                &setup.transitions,
                0.95,
                Confidence::AllRows
            )
            .is_err()
        );
    }

    #[test]
    fn the_record_round_trips_and_says_unavailable() {
        let u = PredictionUncertainty::Unavailable {
            reason: "no counts".into(),
        };
        let text = serde_json::to_string(&u).unwrap();
        assert!(text.contains("\"status\":\"unavailable\""), "{text}");
        let back: PredictionUncertainty = serde_json::from_str(&text).unwrap();
        assert_eq!(back, u);
    }
}
