//! The data-sufficiency study: how much flight data a policy needs, and what its promise is
//! worth given the data (issue 17; the method's input is a chain counted from "historical
//! data representing typical missions", paper Section 3.3, eq. 35).
//!
//! The mission's samples are cut into blocks ([`BlockKind`]): one per repetition of its cycle
//! when the mission has one source (the default mission: nine HWFET cycles of 765 samples), or
//! one per log when it pools several (each source, or each forward-flight segment of a PX4
//! log, a block of its own length). For each amount of data `k`, chains are counted
//! from the first `k` blocks and from block-bootstrap resamples (`k` blocks drawn with
//! replacement from all of them, each counted as its own sequence), on the cells of the
//! full-data chain. Each chain gives these policies at `delta = 1`:
//!
//! - **nominal**: the counts as they are (today's behaviour);
//! - **prior**: the counts with the pseudo-counts of a [`Prior`] (Dirichlet over neighbouring
//!   cells, a minimum count per row), solved nominally;
//! - **robust**: the prior's chain, solved robustly ([`sdcoc::robust::solve_policy_iteration`])
//!   over L1 balls whose radii come from each row's counts at confidence `1 - alpha` for all
//!   rows at once ([`Confidence::AllRows`]); its certified lower bound is its promise;
//! - **robust_row**: the same with the level `1 - alpha` per row ([`Confidence::PerRow`]:
//!   smaller radii, a weaker statement);
//! - **percentile**: not a solve of its own but a choice among the others, per start: the
//!   case's policy whose posterior `1 - confidence` quantile of the value is the largest
//!   (percentile optimization over a finite set of candidates, after Delage and Mannor 2010:
//!   the chain is uncertain but fixed during a flight, a set that is not rectangular over the
//!   states, unlike the robust solves' sets). Its promise is that quantile.
//!
//! Every policy is flown (the same Monte Carlo streams for all) in the full-data chain from
//! each start, beside the policy of the full data. Reported per case: the promise (the
//! policy's own predicted flight time, and for the robust policy the certified lower bound),
//! the flown mean and its 95% interval, the loss against the full-data policy with a 95%
//! interval from the paired runs, and whether the promise lies below the flown mean's lower
//! 95% limit (the promise covers).

use crate::experiment::Setup;
use crate::{Config, Error, Result};
use rand::SeedableRng;
use sdcoc::markov::Prior;
use sdcoc::robust::{Confidence, SetShape};
use serde::Serialize;

mod blocks;
mod flights;
mod prediction;
mod summary;
pub use blocks::{BlockKind, blocks_in};
use blocks::{blocks_of, cells_of, chain_coordinates, chain_of, draws};
pub use prediction::{
    DEFAULT_SAMPLES, PredictionInput, PredictionInterval, PredictionSettings,
    PredictionUncertainty, RowCounts, posterior_values, prediction_uncertainty, predictions,
    uncertain_chain_of, uncertain_chain_shaped,
};
pub use summary::markdown;
use summary::{percentile_case, summarize};
mod solve;
use flights::Reference;
use solve::solve_variant;
pub use solve::{
    RobustRecord, RobustSolve, RobustStart, solve_for_folder, solve_robust, solve_robust_with,
    uncertain_chain, uncertain_chain_with,
};

/// The settings of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyConfig {
    /// The amounts of data, in blocks (cycles of the mission, or logs). Default 1, 3 and 9.
    pub amounts: Vec<usize>,
    /// Block-bootstrap resamples per amount, beside the first blocks. Default 2.
    pub resamples: usize,
    /// The starts' SOC_0 (`M_FR,0` and `P_FC,0` from `[simulation]`). Default 0.21, 0.5, 0.8.
    pub starts: Vec<f64>,
    /// `1 - alpha` of the robust sets (all rows at once). Default 0.95.
    pub confidence: f64,
    /// The shape of the robust sets: L1 balls (Weissman's radius) or boxes of KL intervals.
    /// Default L1.
    pub shape: SetShape,
    /// The prior of the prior-smoothed and robust chains. Default 1 pseudo-count per row, at
    /// least 20 per row, over the cells one bin away.
    pub prior: Prior,
    /// Monte Carlo runs per flight. Default 300.
    pub runs: usize,
    /// Seed of the runs' streams and of the resamples. Default 17.
    pub seed: u64,
    /// Stopping tolerance of the robust solve on the change of a sweep \[steps\], also of the
    /// posterior evaluations behind [`StartResult::posterior_low_s`]. Default 1e-3.
    pub robust_epsilon: f64,
    /// The most sweeps of a robust solve. Default 20 000.
    pub robust_max_sweeps: usize,
    /// The policies solved and flown per case, in this order. Default the four solves
    /// ([`Variant::SOLVED`]; [`Variant::Percentile`], which chooses among those before it,
    /// comes last when asked for); a robust variant without [`Variant::Prior`] before it
    /// starts its solve from zero instead of the prior's value.
    pub variants: Vec<Variant>,
    /// The cells each case's chain is counted on. Default [`CaseCells::Full`].
    pub cells: CaseCells,
    /// Posterior samples behind every policy's posterior lower bound
    /// ([`StartResult::posterior_low_s`]; fewer than 2: none, and no [`Variant::Percentile`]).
    /// Default 40.
    pub posterior_samples: usize,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self {
            amounts: vec![1, 3, 9],
            resamples: 2,
            starts: vec![0.21, 0.5, 0.8],
            confidence: 0.95,
            shape: SetShape::L1,
            prior: Prior {
                pseudo_count: 1.0,
                min_count: 20.0,
                reach: 1,
            },
            runs: 300,
            seed: 17,
            robust_epsilon: 1e-3,
            robust_max_sweeps: 20_000,
            variants: Variant::SOLVED.to_vec(),
            posterior_samples: 40,
            cells: CaseCells::Full,
        }
    }
}

fn bad(name: &str, value: impl std::fmt::Debug, expected: &str) -> Error {
    Error::InvalidParameter {
        name: format!("robustness.{name}"),
        value: format!("{value:?}"),
        expected: expected.to_string(),
    }
}

impl StudyConfig {
    /// Checks the values against the number of blocks, naming the field.
    pub fn check(&self, blocks: usize) -> Result<()> {
        if self.amounts.is_empty() || self.amounts.iter().any(|&a| a == 0 || a > blocks) {
            return Err(bad(
                "amounts",
                &self.amounts,
                &format!("amounts of 1 to {blocks} blocks"),
            ));
        }
        if self.starts.is_empty() || self.starts.iter().any(|s| !(0.0..=1.0).contains(s)) {
            return Err(bad("starts", &self.starts, "SOC_0 values in [0, 1]"));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(bad("confidence", self.confidence, "a number in (0, 1)"));
        }
        if self.runs < 2 {
            return Err(bad("runs", self.runs, "at least 2 runs"));
        }
        if !(self.robust_epsilon.is_finite() && self.robust_epsilon > 0.0) {
            return Err(bad("robust_epsilon", self.robust_epsilon, "a number > 0"));
        }
        self.prior.check()?;
        let distinct = self
            .variants
            .iter()
            .enumerate()
            .all(|(k, v)| !self.variants[..k].contains(v));
        if self.variants.is_empty() || !distinct {
            return Err(bad(
                "variants",
                &self.variants,
                "one or more distinct policies (nominal, prior, robust, robust_row, percentile)",
            ));
        }
        if let Some(k) = self.variants.iter().position(|&v| v == Variant::Percentile) {
            if k == 0 || k + 1 != self.variants.len() {
                return Err(bad(
                    "variants",
                    &self.variants,
                    "percentile last, after the policies it chooses among",
                ));
            }
            if self.posterior_samples < 2 {
                return Err(bad(
                    "posterior_samples",
                    self.posterior_samples,
                    "at least 2 with the percentile policy (it chooses by the posterior quantile)",
                ));
            }
        }
        Ok(())
    }
}

/// The cells of a case's chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseCells {
    /// The cells of the full-data chain, for every case: the steeper climbs of blocks not
    /// counted are cells without counts (as with an envelope that covers the route).
    Full,
    /// Each case's own cells, as `[mission.chain]` sets them for the data it counts (equal
    /// bins over that data's range unless edges or an envelope are given): a short log has
    /// no cell beyond what it logged, as a user's chain would.
    Own,
}

/// Which policy a case flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The counts as they are.
    Nominal,
    /// The counts with the prior's pseudo-counts.
    Prior,
    /// The prior's chain solved robustly, all rows' sets at once at the confidence.
    Robust,
    /// The prior's chain solved robustly, each row's set at the confidence.
    RobustRow,
    /// Per start, the case's policy (of the variants before it) with the largest posterior
    /// `1 - confidence` quantile ([`StartResult::posterior_low_s`]); no solve of its own.
    Percentile,
}

impl Variant {
    /// All of them, in the order they are reported.
    pub const ALL: [Variant; 5] = [
        Variant::Nominal,
        Variant::Prior,
        Variant::Robust,
        Variant::RobustRow,
        Variant::Percentile,
    ];

    /// The four that are solves of their own: the study's default.
    pub const SOLVED: [Variant; 4] = [
        Variant::Nominal,
        Variant::Prior,
        Variant::Robust,
        Variant::RobustRow,
    ];

    /// The name in tables.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Nominal => "nominal",
            Variant::Prior => "prior",
            Variant::Robust => "robust",
            Variant::RobustRow => "robust_row",
            Variant::Percentile => "percentile",
        }
    }

    /// The confidence statement of a robust variant (`None` for the nominal solves).
    pub fn confidence(self) -> Option<Confidence> {
        match self {
            Variant::Nominal | Variant::Prior | Variant::Percentile => None,
            Variant::Robust => Some(Confidence::AllRows),
            Variant::RobustRow => Some(Confidence::PerRow),
        }
    }
}

/// One policy flown from one start.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartResult {
    /// SOC_0.
    pub soc0: f64,
    /// The policy's own predicted flight time \[s\] (for the robust policy its robust value).
    pub predicted_s: f64,
    /// The certified lower bound \[s\] (robust policy only).
    pub bound_s: Option<f64>,
    /// What the policy promises \[s\]: the bound where there is one, else the prediction.
    pub promise_s: f64,
    /// The mean flight time in the full-data chain \[s\].
    pub flown_mean_s: f64,
    /// Its 95% interval \[s\].
    pub flown_ci95_s: [f64; 2],
    /// The full-data policy's mean on the same runs \[s\].
    pub full_mean_s: f64,
    /// `1 - flown / full` \[-\].
    pub loss: f64,
    /// 95% interval of the loss from the paired runs \[-\].
    pub loss_ci95: [f64; 2],
    /// Whether the promise lies at or below the flown mean's lower 95% limit.
    pub covered: bool,
    /// Held-out replay (cases with blocks left out): the mean flight time \[s\] of the
    /// policy replayed on the measured sequence of each held-out block (its own samples, then
    /// the other held-out blocks in turn, repeated), one deterministic flight per held-out
    /// block.
    pub replay_mean_s: Option<f64>,
    /// The full-data policy's mean on the same replays \[s\].
    pub replay_full_mean_s: Option<f64>,
    /// `1 - replay / full replay` \[-\].
    pub replay_loss: Option<f64>,
    /// The `1 - confidence` quantile of the policy's value over
    /// [`StudyConfig::posterior_samples`] chains drawn from the case's posterior \[s\] (the
    /// counts, plus the study's prior for every policy but the nominal one; a Bayesian lower
    /// bound on its promise: the chain's sampling error, not the rows the data never reached);
    /// `None` without samples.
    pub posterior_low_s: Option<f64>,
    /// Whether [`Self::posterior_low_s`] lies at or below the flown mean's lower 95% limit.
    pub posterior_covered: Option<bool>,
    /// [`Variant::Percentile`]: the policy it chose at this start.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<Variant>,
}

/// One chain's policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// Blocks of data.
    pub amount: usize,
    /// `None` for the first blocks, else the resample's number.
    pub resample: Option<usize>,
    /// The blocks counted (0-based).
    pub blocks: Vec<usize>,
    /// Samples counted: the transitions counted, plus one.
    pub samples: usize,
    /// Minutes of data counted (the transitions times the time step).
    pub minutes: f64,
    /// The policy.
    pub variant: Variant,
    /// Disturbance states of its chain ([`Variant::Percentile`]: of its first candidate's;
    /// [`StartResult::chosen`] says whose policy each start flies).
    pub states: usize,
    /// Seconds of its solve (0 for [`Variant::Percentile`], which solves nothing).
    pub solve_seconds: f64,
    /// Sweeps of its solve (sweep equivalents; 0 for [`Variant::Percentile`]).
    pub sweeps: f64,
    /// Whether the solve converged ([`Variant::Percentile`]: every candidate's).
    pub converged: bool,
    /// Per start.
    pub starts: Vec<StartResult>,
}

/// Per amount, variant and start: the cases summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryRow {
    /// Blocks of data.
    pub amount: usize,
    /// Minutes of data (the mean over the amount's cases: logs differ in length).
    pub minutes: f64,
    /// The policy.
    pub variant: Variant,
    /// SOC_0.
    pub soc0: f64,
    /// Cases.
    pub cases: usize,
    /// Loss of the first blocks' chain.
    pub loss_first: f64,
    /// Mean loss over the cases.
    pub loss_mean: f64,
    /// Least and largest loss over the cases.
    pub loss_range: [f64; 2],
    /// Mean of promise minus flight \[s\].
    pub overpromise_mean_s: f64,
    /// Share of cases whose promise covers.
    pub coverage: f64,
    /// Share of the cases with a posterior lower bound ([`StartResult::posterior_low_s`]:
    /// every policy, given posterior samples) whose bound covers; `None` where no case has one.
    pub posterior_coverage: Option<f64>,
    /// Mean held-out replay loss over the cases that have held-out blocks.
    pub replay_loss_mean: Option<f64>,
}

/// The study's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    /// Its settings.
    pub config: StudyConfig,
    /// What the blocks are: cycles of one mission, or logs.
    pub block_kind: BlockKind,
    /// Blocks in the mission.
    pub blocks: usize,
    /// Transitions per block (cycles); for logs, their mean, rounded down
    /// ([`Study::block_transitions`] has each).
    pub block_samples: usize,
    /// Transitions of each block.
    pub block_transitions: Vec<usize>,
    /// Time step \[s\].
    pub time_step_s: f64,
    /// Mean flight of the full-data policy per start \[s\], with its 95% interval.
    pub full: Vec<(f64, f64, [f64; 2])>,
    /// Every case.
    pub cases: Vec<Case>,
    /// The summary.
    pub summary: Vec<SummaryRow>,
}

/// Mean and 95% interval of the mean (normal approximation).
fn mean_ci(x: &[f64]) -> (f64, [f64; 2]) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let h = 1.96 * (var / n).sqrt();
    (m, [m - h, m + h])
}

/// Runs the study on the mission of `cfg`: one source flown `mission.repetitions` times (each
/// repetition a block), or several logs pooled (each a block; [`BlockKind`]). `progress` is
/// told what is being done.
pub fn run(cfg: &Config, study: &StudyConfig, progress: &mut dyn FnMut(&str)) -> Result<Study> {
    let full = Setup::build(cfg)?;
    let cut = blocks_of(&full, cfg, study)?;
    let blocks = cut.counted.len();
    let samples = chain_coordinates(&full);
    let axes = match study.cells {
        CaseCells::Full => cells_of(&full),
        CaseCells::Own => full.mission.chain_axes(&cfg.mission.chain),
    };
    let operating = full.mission_samples();
    let replayed: Vec<_> = cut.replayed.iter().map(|r| &operating[r.clone()]).collect();
    progress("full-data policy");
    let reference = Reference::fly(&full, cfg, study)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(study.seed);
    let mut cases = Vec::new();
    for &amount in &study.amounts {
        for (resample, picked) in draws(amount, study.resamples, blocks, &mut rng) {
            let held_out = reference.held_out(&replayed, &picked)?;
            let plain = chain_of(&samples, &cut, &picked, &axes, &Prior::default())?;
            let smoothed = chain_of(&samples, &cut, &picked, &axes, &study.prior)?;
            let transitions: usize = picked.iter().map(|&b| cut.transitions(b)).sum();
            let plain = Setup::from_chain(cfg, full.mission.clone(), plain)?;
            let smoothed = Setup::from_chain(cfg, full.mission.clone(), smoothed)?;
            let mut prior_value = None;
            let first_of_case = cases.len();
            for &variant in &study.variants {
                if variant == Variant::Percentile {
                    let case = percentile_case(&cases[first_of_case..]);
                    cases.push(case);
                    continue;
                }
                progress(&format!(
                    "{amount} blocks {}, {}",
                    resample.map_or("(first)".to_string(), |r| format!("(resample {r})")),
                    variant.label()
                ));
                let setup = if variant == Variant::Nominal {
                    &plain
                } else {
                    &smoothed
                };
                let solved = solve_variant(variant, setup, cfg, study, &mut prior_value)?;
                cases.push(Case {
                    amount,
                    resample,
                    blocks: picked.clone(),
                    samples: transitions + 1,
                    minutes: transitions as f64 * cfg.params.limits.time_step_s / 60.0,
                    variant,
                    states: setup.cells.len(),
                    solve_seconds: solved.seconds,
                    sweeps: solved.sweeps,
                    converged: solved.converged,
                    starts: reference.measure(setup, &solved, variant, &held_out)?,
                });
            }
        }
    }
    let dt = cfg.params.limits.time_step_s;
    let summary = summarize(&cases, study);
    let block_transitions: Vec<usize> = (0..blocks).map(|b| cut.transitions(b)).collect();
    Ok(Study {
        config: study.clone(),
        block_kind: cut.kind,
        blocks,
        block_samples: block_transitions.iter().sum::<usize>() / blocks,
        block_transitions,
        time_step_s: dt,
        full: reference.means(),
        cases,
        summary,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_checked() {
        let s = StudyConfig::default();
        assert!(s.check(9).is_ok());
        assert!(s.check(2).is_err());
        for bad in [
            StudyConfig {
                amounts: vec![0],
                ..s.clone()
            },
            StudyConfig {
                starts: vec![1.5],
                ..s.clone()
            },
            StudyConfig {
                confidence: 1.0,
                ..s.clone()
            },
            StudyConfig {
                runs: 1,
                ..s.clone()
            },
            StudyConfig {
                variants: vec![],
                ..s.clone()
            },
            StudyConfig {
                variants: vec![Variant::Prior, Variant::Nominal, Variant::Prior],
                ..s.clone()
            },
        ] {
            assert!(bad.check(9).is_err());
        }
    }

    #[test]
    fn mean_and_interval() {
        let (m, ci) = mean_ci(&[1.0, 2.0, 3.0, 4.0]);
        assert!((m - 2.5).abs() < 1e-12);
        let h = 1.96 * (5.0f64 / 3.0 / 4.0).sqrt();
        assert!((ci[0] - (2.5 - h)).abs() < 1e-12 && (ci[1] - (2.5 + h)).abs() < 1e-12);
    }

    #[test]
    fn per_row_radii_are_smaller_than_the_union_bounds() {
        let mut cfg = Config::default();
        cfg.mission.repetitions = 3;
        cfg.mission.chain.power_bins = 6;
        cfg.mission.chain.gamma_bins = 3;
        let setup = Setup::build(&cfg).unwrap();
        let radii = |c: f64, st: Confidence| {
            let set = uncertain_chain_with(&setup, c, st).unwrap();
            let mut r: Vec<f64> = (0..setup.cells.len()).map(|i| set.radius(i)).collect();
            r.sort_by(f64::total_cmp);
            r
        };
        let all = radii(0.95, Confidence::AllRows);
        let row = radii(0.95, Confidence::PerRow);
        let row90 = radii(0.9, Confidence::PerRow);
        assert!(all.iter().all(|r| r.is_finite() && *r >= 0.0));
        // Row by row, each radius at most the union bound's, and the median smaller.
        let (a, b) = (
            uncertain_chain_with(&setup, 0.95, Confidence::AllRows).unwrap(),
            uncertain_chain_with(&setup, 0.95, Confidence::PerRow).unwrap(),
        );
        for i in 0..setup.cells.len() {
            assert!(b.radius(i) <= a.radius(i) + 1e-15, "row {i}");
        }
        assert!(row[row.len() / 2] < all[all.len() / 2]);
        // A lower confidence gives smaller sets.
        assert!(row90[row90.len() / 2] <= row[row.len() / 2]);
    }
}
