//! The study's flights: a policy flown in the full-data chain (the same Monte Carlo streams
//! for every policy) and replayed on the held-out blocks, measured against the full-data
//! policy.

use super::prediction::{PredictionInput, PredictionSettings, posterior_values, quantile};
use super::solve::{Solved, solve_nominal};
use super::{StartResult, StudyConfig, Variant, mean_ci};
use crate::experiment::{self, Setup};
use crate::hybrid::Operating;
use crate::{Config, Result};
use sdcoc::markov::Prior;
use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, simulate};

/// Exit times \[s\] of `runs` flights of `solution` (a policy of `sub`) in the chain of
/// `full`, from `x0`; the runs' streams depend on the seed only.
fn fly(
    sub: &Setup,
    solution: &sdcoc::Solution,
    full: &Setup,
    x0: [f64; 3],
    cfg: &Config,
    study: &StudyConfig,
) -> Result<Vec<f64>> {
    let policy = sdcoc::policy::Policy::from_solution(&sub.problem, solution)?;
    let points: Vec<Operating> = (0..full.cells.len())
        .map(|w| full.problem.operating(w))
        .collect();
    let map = experiment::states_of_samples(&sub.chain, &sub.cells, &points);
    let init = InitialDisturbance::Distribution(full.initial_distribution());
    let controller = |x: &[f64], w: usize, _t: usize| {
        experiment::measured_lookahead(&policy, &full.problem, x, w, map[w])
    };
    let mc = simulate(
        &full.problem,
        &controller,
        Disturbance::Chain {
            chain: &full.transitions,
            initial: &init,
        },
        &x0,
        &MonteCarloConfig {
            runs: study.runs,
            seed: study.seed,
            max_steps: cfg.simulation.max_steps,
            record_trajectories: false,
        },
    )?;
    let dt = cfg.params.limits.time_step_s;
    Ok(mc.runs.iter().map(|r| r.exit_time as f64 * dt).collect())
}

/// The measured sequences of the held-out blocks (those not in `picked`; `blocks[b]` the
/// samples block `b` flies): per held-out block, its samples and then those of the other
/// held-out blocks in turn, repeated to `max_steps`.
fn held_out_sequences(
    blocks: &[&[Operating]],
    picked: &[usize],
    max_steps: usize,
) -> Vec<Vec<Operating>> {
    let out: Vec<usize> = (0..blocks.len()).filter(|b| !picked.contains(b)).collect();
    (0..out.len())
        .map(|s| {
            let one: Vec<Operating> = (0..out.len())
                .flat_map(|t| blocks[out[(s + t) % out.len()]].iter().copied())
                .collect();
            experiment::repeated_samples(&one, max_steps)
        })
        .collect()
}

/// Mean flight time \[s\] of `solution` (a policy of `sub`) replayed on each sequence.
fn replay_mean(
    sub: &Setup,
    solution: &sdcoc::Solution,
    x0: [f64; 3],
    sequences: &[Vec<Operating>],
) -> Result<f64> {
    let mut sum = 0.0;
    for seq in sequences {
        let states = experiment::states_of_samples(&sub.chain, &sub.cells, seq);
        sum += experiment::replay(&sub.problem, solution, x0, seq, &states)?.mean_exit_s;
    }
    Ok(sum / sequences.len() as f64)
}

/// What every case is measured against: the full-data chain, its policy, and that policy's
/// flights from each start.
pub(super) struct Reference<'a> {
    full: &'a Setup,
    cfg: &'a Config,
    study: &'a StudyConfig,
    solution: sdcoc::Solution,
    /// Per start, the exit times of the full-data policy's runs \[s\].
    runs: Vec<Vec<f64>>,
}

/// The held-out blocks of one case: their measured sequences and the full-data policy's mean
/// replay on them per start (both empty when no block is left out).
pub(super) struct HeldOut {
    sequences: Vec<Vec<Operating>>,
    full_means: Vec<f64>,
}

impl<'a> Reference<'a> {
    /// Solves the full-data chain and flies its policy from every start.
    pub(super) fn fly(full: &'a Setup, cfg: &'a Config, study: &'a StudyConfig) -> Result<Self> {
        let solution = solve_nominal(full, cfg)?.solution;
        let mut runs = Vec::new();
        for &soc in &study.starts {
            runs.push(fly(full, &solution, full, x0(cfg, soc), cfg, study)?);
        }
        Ok(Self {
            full,
            cfg,
            study,
            solution,
            runs,
        })
    }

    /// The held-out blocks of a case that counts the blocks `picked` (`blocks[b]`: the
    /// samples block `b` flies).
    pub(super) fn held_out(&self, blocks: &[&[Operating]], picked: &[usize]) -> Result<HeldOut> {
        let max_steps = self.cfg.simulation.max_steps;
        let sequences = held_out_sequences(blocks, picked, max_steps);
        let mut full_means = Vec::new();
        if !sequences.is_empty() {
            for &soc in &self.study.starts {
                let x = x0(self.cfg, soc);
                full_means.push(replay_mean(self.full, &self.solution, x, &sequences)?);
            }
        }
        Ok(HeldOut {
            sequences,
            full_means,
        })
    }

    /// The policy `solved` of `setup` (a case's chain) flown in the full-data chain from each
    /// start and replayed on the held-out blocks, against the full-data policy.
    pub(super) fn measure(
        &self,
        setup: &Setup,
        solved: &Solved,
        variant: Variant,
        held_out: &HeldOut,
    ) -> Result<Vec<StartResult>> {
        let (cfg, study) = (self.cfg, self.study);
        let init = setup.initial_distribution();
        let mut starts = Vec::new();
        for (s, &soc) in study.starts.iter().enumerate() {
            let exits = fly(setup, &solved.solution, self.full, x0(cfg, soc), cfg, study)?;
            let predicted = experiment::predicted_value_s(
                &setup.problem,
                &solved.solution,
                x0(cfg, soc),
                &init,
            );
            let bound = variant
                .confidence()
                .is_some()
                .then(|| {
                    solved
                        .bounds
                        .filter(|b| b.verified)
                        .map(|b| b.lower(predicted))
                })
                .flatten();
            let (m, ci) = mean_ci(&exits);
            let (fm, _) = mean_ci(&self.runs[s]);
            let diffs: Vec<f64> = self.runs[s]
                .iter()
                .zip(&exits)
                .map(|(a, b)| (a - b) / fm)
                .collect();
            let (loss, loss_ci) = mean_ci(&diffs);
            let promise = bound.unwrap_or(predicted);
            let replay = if held_out.sequences.is_empty() {
                None
            } else {
                Some(replay_mean(
                    setup,
                    &solved.solution,
                    x0(cfg, soc),
                    &held_out.sequences,
                )?)
            };
            let replay_full = held_out.full_means.get(s).copied();
            starts.push(StartResult {
                soc0: soc,
                predicted_s: predicted,
                bound_s: bound,
                promise_s: promise,
                flown_mean_s: m,
                flown_ci95_s: ci,
                full_mean_s: fm,
                loss,
                loss_ci95: loss_ci,
                covered: promise <= ci[0],
                replay_mean_s: replay,
                replay_full_mean_s: replay_full,
                replay_loss: replay.zip(replay_full).map(|(r, f)| 1.0 - r / f),
                posterior_low_s: None,
                posterior_covered: None,
                chosen: None,
            });
        }
        self.posterior_bounds(setup, solved, variant, &mut starts)?;
        Ok(starts)
    }

    /// With [`StudyConfig::posterior_samples`] of at least 2: the `1 - confidence` quantile
    /// of the fixed policy's value over chains drawn from the case's posterior (the counts,
    /// plus the study's prior for every variant but [`Variant::Nominal`]: the same draws for
    /// the prior and robust policies), and whether it lies at or below the flown mean's lower
    /// 95% limit.
    fn posterior_bounds(
        &self,
        setup: &Setup,
        solved: &Solved,
        variant: Variant,
        starts: &mut [StartResult],
    ) -> Result<()> {
        let (cfg, study) = (self.cfg, self.study);
        if study.posterior_samples < 2 {
            return Ok(());
        }
        let prior = match variant {
            Variant::Nominal => Prior::default(),
            _ => study.prior,
        };
        let settings = PredictionSettings {
            samples: study.posterior_samples,
            seed: study.seed,
            epsilon: study.robust_epsilon,
            ..PredictionSettings::default()
        };
        let input = PredictionInput::of_setup(cfg, setup, &solved.solution);
        let x0s: Vec<[f64; 3]> = study.starts.iter().map(|&soc| x0(cfg, soc)).collect();
        let Some(draws) = posterior_values(input, &prior, &x0s, &settings)? else {
            return Ok(());
        };
        for (r, xs) in starts.iter_mut().zip(&draws) {
            let low = quantile(xs, 1.0 - study.confidence);
            r.posterior_low_s = Some(low);
            r.posterior_covered = Some(low <= r.flown_ci95_s[0]);
        }
        Ok(())
    }

    /// Per start, SOC_0 and the full-data policy's mean flight with its 95% interval.
    pub(super) fn means(&self) -> Vec<(f64, f64, [f64; 2])> {
        self.study
            .starts
            .iter()
            .zip(&self.runs)
            .map(|(&soc, r)| {
                let (m, ci) = mean_ci(r);
                (soc, m, ci)
            })
            .collect()
    }
}

/// The start of a flight from SOC_0 `soc` (`M_FR,0` and `P_FC,0` from `[simulation]`).
fn x0(cfg: &Config, soc: f64) -> [f64; 3] {
    [soc, cfg.simulation.m_fr0_g, cfg.simulation.p_fc0_w]
}
