//! Strategies compared on the same missions, the same random streams and the same model
//! (the systematic comparison that the paper's Section 6 leaves to future work).
//!
//! Run `r` of a scenario draws its disturbance sequence once, exactly as run `r` of
//! [`crate::experiment::closed_loop`] would (seed `simulation.seed`, ChaCha stream `r`; see
//! [`sdcoc::montecarlo::disturbance_sequence`]), and every strategy flies that sequence from
//! the scenario's `x_0`. So the SDCOC rows reproduce the scenario runs of `suav reproduce`
//! exactly, and differences between strategies are not sampling noise of the disturbance.
//! Beside the strategies, [`crate::clairvoyant::ClairvoyantBound`] bounds from above what any
//! control sequence could fly on each sequence.

use crate::clairvoyant::ClairvoyantBound;
use crate::problem::SuavProblem;
use crate::settings::SimulationConfig;
use crate::strategies::{Baseline, SocTrackingConfig, ThermostatConfig, ceiling_w};
use crate::{Error, Result};
use rayon::prelude::*;
use sdcoc::TransitionMatrix;
use sdcoc::montecarlo::{InitialDisturbance, RunOutcome, disturbance_sequence, run_sequence};
use sdcoc::policy::Policy;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Settings of the comparison (`[compare]` in the configuration file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct CompareConfig {
    /// The thermostat strategy.
    pub thermostat: ThermostatConfig,
    /// The SOC-tracking strategy.
    pub soc_tracking: SocTrackingConfig,
}

impl CompareConfig {
    /// Checks the settings.
    pub fn check(&self) -> Result<()> {
        use crate::settings::bad;
        let t = &self.thermostat;
        if !(t.soc_low.is_finite() && (0.0..1.0).contains(&t.soc_low)) {
            return Err(bad(
                "compare.thermostat.soc_low",
                t.soc_low,
                "a number in [0, 1)",
            ));
        }
        if !(t.soc_high.is_finite() && t.soc_high > t.soc_low && t.soc_high <= 1.0) {
            return Err(bad(
                "compare.thermostat.soc_high",
                t.soc_high,
                &format!("a number in (soc_low = {}, 1]", t.soc_low),
            ));
        }
        for (name, v) in [
            (
                "compare.thermostat.high_power_fraction",
                t.high_power_fraction,
            ),
            (
                "compare.thermostat.low_power_fraction",
                t.low_power_fraction,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v, "a number >= 0"));
            }
        }
        if t.low_power_fraction > t.high_power_fraction {
            return Err(bad(
                "compare.thermostat.low_power_fraction",
                t.low_power_fraction,
                &format!("at most high_power_fraction = {}", t.high_power_fraction),
            ));
        }
        let s = &self.soc_tracking;
        if !(s.target_soc.is_finite() && (0.0..=1.0).contains(&s.target_soc)) {
            return Err(bad(
                "compare.soc_tracking.target_soc",
                s.target_soc,
                "a number in [0, 1]",
            ));
        }
        if !(s.gain_w.is_finite() && s.gain_w >= 0.0) {
            return Err(bad(
                "compare.soc_tracking.gain_w",
                s.gain_w,
                "a number >= 0 [W]",
            ));
        }
        Ok(())
    }
}

/// The optional grid dynamic programme of [`compare`]: the solver's grid, and the number of
/// runs (the first ones) to compute it for (each costs about one second on the paper's grid).
#[derive(Debug, Clone, Copy)]
pub struct GridDp<'a> {
    /// The state grid.
    pub grid: &'a sdcoc::Grid,
    /// Runs to compute it for.
    pub runs: usize,
}

/// One contender's run: the outcome, the number of sign changes of `u`, and the SOC of the
/// last state flown.
type Flight = (RunOutcome, usize, f64);

/// One run's results: per scenario, each contender's flight, the clairvoyant bound \[steps\]
/// and, if computed, the grid estimate and the exit time of the grid programme's clairvoyant
/// control flown on the model \[steps\].
type RunResult = Vec<(Vec<Flight>, usize, Option<(f64, usize)>)>;

/// What a contender is.
pub enum Driver<'a> {
    /// The lookahead policy of a solution (causal; knows the chain).
    Policy(Policy<'a, SuavProblem>),
    /// A rule-based strategy.
    Baseline(Baseline),
}

/// One strategy of the comparison.
pub struct Contender<'a> {
    /// Its identifier (`sdcoc_delta_1`, `load_following`, ...).
    pub name: String,
    /// How it chooses the control.
    pub driver: Driver<'a>,
}

/// A scenario: a name and the initial state `(SOC, M_FR, P_FC)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// I, II+, III, ...
    pub name: String,
    /// The initial state.
    pub x0: [f64; 3],
}

/// One strategy's row of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrategySummary {
    /// The strategy.
    pub name: String,
    /// Whether it uses only the past and present (all strategies here do; the clairvoyant
    /// bound, which is not a strategy, does not).
    pub causal: bool,
    /// Mean exit time \[s\].
    pub mean_exit_s: f64,
    /// 95% interval of the mean, `mean -+ 1.96 s / sqrt(N)` \[s\].
    pub ci95_s: [f64; 2],
    /// Share of the runs in which it flew longest of all strategies (ties shared).
    pub win_share: f64,
    /// Mean of `clairvoyant bound - exit time` over the runs \[s\].
    pub mean_gap_to_clairvoyant_s: f64,
    /// Changes of sign of `u` (ignoring `u = 0`) per hour of flight.
    pub chatter_per_h: f64,
    /// Mean SOC of the last state flown (the battery energy a strategy leaves unused when the
    /// hydrogen runs out) \[-\].
    pub mean_soc_at_exit: f64,
    /// Runs per exit cause (`soc_low`, ..., `censored`).
    pub exit_causes: BTreeMap<String, usize>,
}

/// One run (one disturbance sequence) of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The seed of the run's ChaCha stream (`simulation.seed`).
    pub seed: u64,
    /// The run's stream number (its index).
    pub stream: u64,
    /// Each strategy's exit time \[s\].
    pub exit_s: BTreeMap<String, f64>,
    /// The clairvoyant bound on this sequence \[s\].
    pub clairvoyant_s: f64,
    /// The finite-horizon dynamic programme on the solver's grid for this sequence
    /// ([`sdcoc::clairvoyant`]), interpolated at `x_0` \[s\]: an estimate, not a bound; only
    /// for the runs it was asked for.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub clairvoyant_grid_dp_s: Option<f64>,
    /// The exit time of the grid programme's clairvoyant control flown on the continuous
    /// model ([`sdcoc::clairvoyant::ClairvoyantDp::control`]) \[s\]: achievable by a
    /// controller that knows the sequence, so at most the clairvoyant optimum; only for the
    /// runs the programme was asked for.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub clairvoyant_flown_s: Option<f64>,
}

/// How the grid dynamic programme compares with the strategies and the bound, over the runs
/// it was computed for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridDpSummary {
    /// Runs with a grid estimate.
    pub runs: usize,
    /// Mean of the estimate \[s\].
    pub mean_s: f64,
    /// Runs on which the estimate is below the exit time of the best strategy (where it
    /// fails as a bound).
    pub runs_below_best_strategy: usize,
    /// Runs on which it is above the clairvoyant bound.
    pub runs_above_bound: usize,
    /// Mean of `estimate - best strategy's exit time` \[s\].
    pub mean_minus_best_strategy_s: f64,
    /// Mean exit time of the grid programme's clairvoyant control flown on the model \[s\].
    pub flown_mean_s: f64,
    /// Runs on which the flown clairvoyant control outlasts every causal strategy.
    pub flown_runs_above_best_strategy: usize,
    /// Mean over these runs of the best achievable exit time known with foresight,
    /// `max(flown, best strategy)` \[s\]: a lower estimate of the clairvoyant optimum, which
    /// lies between it and the bound.
    pub clairvoyant_lower_mean_s: f64,
    /// Mean over these runs of the clairvoyant bound \[s\] (the bound's mean over the same
    /// runs as the other fields).
    pub bound_mean_s: f64,
    /// Per strategy, in the order given: its mean exit time over these runs \[s\]. With
    /// [`GridDpSummary::clairvoyant_lower_mean_s`] and [`GridDpSummary::bound_mean_s`] it
    /// splits the strategy's gap to the bound into at most `bound - lower` of the bound's own
    /// slack and at least `lower - strategy` of the cost of not knowing the future.
    pub strategy_mean_s: Vec<f64>,
}

/// A scenario's comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioComparison {
    /// The scenario.
    pub name: String,
    /// Its initial SOC.
    pub soc0: f64,
    /// Mean of the clairvoyant bound over the runs \[s\].
    pub mean_clairvoyant_s: f64,
    /// The grid dynamic programme's estimate against the strategies and the bound, when it
    /// was computed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub grid_dp: Option<GridDpSummary>,
    /// One row per strategy, in the order given.
    pub strategies: Vec<StrategySummary>,
    /// Every run.
    pub runs: Vec<RunRecord>,
}

/// The settings a comparison ran with (the `settings` of `compare.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareSettings {
    /// Runs (disturbance sequences) per scenario.
    pub runs: usize,
    /// Seed of the runs' ChaCha streams.
    pub seed: u64,
    /// Step cap of a run.
    pub max_steps: usize,
    /// The mission's mean motor power, which sizes the constant-power and SOC-tracking
    /// baselines \[W\].
    pub mean_motor_power_w: f64,
    /// The baselines' load cap: the lowest `P_FC,max` of the chain's climb angles
    /// ([`ceiling_w`]) \[W\].
    pub fc_ceiling_w: f64,
    /// The `[compare]` settings.
    pub compare: CompareConfig,
    /// The state grid of the SDCOC policies.
    pub grid: crate::grid::GridConfig,
    /// Wall-clock time of the comparison \[s\].
    pub seconds: f64,
}

/// A whole comparison: one entry per scenario and its settings (what `compare.json` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareDocument {
    /// One comparison per scenario.
    pub scenarios: Vec<ScenarioComparison>,
    /// The settings it ran with.
    pub settings: CompareSettings,
}

/// Every contender on the same `sim.runs` sequences per scenario, and the clairvoyant bound
/// on each. `chain` and `initial` are the solver's transition matrix and `w_0` distribution
/// over the problem's disturbance states; `grid_dp` optionally adds the grid estimate.
pub fn compare(
    problem: &SuavProblem,
    chain: &TransitionMatrix,
    initial: &[f64],
    contenders: &[Contender<'_>],
    scenarios: &[Scenario],
    sim: &SimulationConfig,
    grid_dp: Option<GridDp<'_>>,
) -> Result<Vec<ScenarioComparison>> {
    sim.check()?;
    if contenders.is_empty() {
        return Err(Error::InvalidParameter {
            name: "contenders".into(),
            value: "[]".into(),
            expected: "at least one strategy".into(),
        });
    }
    let nw = sdcoc::Problem::n_disturbances(problem);
    let sum: f64 = initial.iter().sum();
    if chain.n_states() != nw
        || initial.len() != nw
        || initial.iter().any(|p| !(p.is_finite() && *p >= 0.0))
        || (sum - 1.0).abs() > 1e-9
    {
        return Err(Error::InvalidParameter {
            name: "chain and w0 distribution".into(),
            value: format!(
                "{} states, {} probabilities summing to {sum}",
                chain.n_states(),
                initial.len()
            ),
            expected: format!("{nw} states and {nw} non-negative probabilities summing to 1"),
        });
    }
    let model = problem.model();
    let ops = problem.operating_points();
    let ceiling = ceiling_w(model, ops);
    let bound = ClairvoyantBound::new(model, ops)?;
    let init = InitialDisturbance::Distribution(initial.to_vec());
    let dt = model.params.limits.time_step_s;
    let dp = match grid_dp {
        Some(g) if g.runs > 0 => Some((
            sdcoc::clairvoyant::ClairvoyantDp::new(problem, g.grid)?,
            g.runs,
        )),
        _ => None,
    };
    let per_run: Vec<Result<RunResult>> = (0..sim.runs)
        .into_par_iter()
        .map(|r| {
            let seq = disturbance_sequence(chain, &init, sim.seed, r as u64, sim.max_steps + 1);
            let mut res: RunResult = scenarios
                .iter()
                .map(|sc| {
                    let outcomes = contenders
                        .iter()
                        .map(|c| fly(c, problem, ops, ceiling, &seq, &sc.x0, sim.max_steps))
                        .collect();
                    let x0 = SuavProblem::state(&sc.x0);
                    let b = bound.exit_bound_steps(&x0, &seq, sim.max_steps)?;
                    Ok((outcomes, b, None))
                })
                .collect::<Result<_>>()?;
            if let Some((dp, n)) = &dp
                && r < *n
            {
                // Nothing flies past the bound, so V = 0 beyond it loses nothing.
                let horizon = res.iter().map(|x| x.1).max().unwrap_or(0).min(seq.len());
                let plan = dp.plan(&seq[..horizon])?;
                for (x, sc) in res.iter_mut().zip(scenarios) {
                    let estimate = dp.value_at(plan.v0(), &sc.x0, seq[0]);
                    let ctl = |x: &[f64], _w: usize, t: usize| dp.control(&plan, t, x);
                    let flown = run_sequence(problem, ctl, &seq, &sc.x0, sim.max_steps, false).0;
                    x.2 = Some((estimate, flown.exit_time));
                }
            }
            Ok(res)
        })
        .collect();
    let per_run: Vec<RunResult> = per_run.into_iter().collect::<Result<_>>()?;
    Ok(scenarios
        .iter()
        .enumerate()
        .map(|(si, sc)| summarize(si, sc, contenders, &per_run, sim.seed, dt))
        .collect())
}

/// Flies one contender on one sequence.
fn fly(
    c: &Contender<'_>,
    problem: &SuavProblem,
    ops: &[crate::hybrid::Operating],
    ceiling: f64,
    seq: &[usize],
    x0: &[f64; 3],
    max_steps: usize,
) -> Flight {
    let mut changes = 0usize;
    let mut last = 0i8;
    let mut soc = x0[0];
    let mut count = |x: &[f64], u: usize| {
        soc = x[0];
        let s = crate::problem::CONTROLS[u];
        if s != 0 {
            changes += usize::from(last != 0 && s != last);
            last = s;
        }
        u
    };
    let outcome = match &c.driver {
        Driver::Policy(p) => {
            let ctl = |x: &[f64], w: usize, _t: usize| count(x, p.control(x, w));
            run_sequence(problem, ctl, seq, x0, max_steps, false).0
        }
        Driver::Baseline(b) => {
            let mut inner = b.controller(problem.model(), ops, ceiling);
            let ctl = |x: &[f64], w: usize, t: usize| count(x, inner(x, w, t));
            run_sequence(problem, ctl, seq, x0, max_steps, false).0
        }
    };
    (outcome, changes, soc)
}

/// The grid programme's summary over the runs it was computed for (`runs` non-empty, each
/// with both grid fields).
fn grid_dp_summary(runs: &[&RunRecord], contenders: &[Contender<'_>]) -> GridDpSummary {
    let m = runs.len() as f64;
    let best = |r: &RunRecord| r.exit_s.values().copied().fold(0.0, f64::max);
    let estimate = |r: &RunRecord| r.clairvoyant_grid_dp_s.unwrap_or(0.0);
    let flown = |r: &RunRecord| r.clairvoyant_flown_s.unwrap_or(0.0);
    let mean = |f: &dyn Fn(&RunRecord) -> f64| runs.iter().map(|r| f(r)).sum::<f64>() / m;
    GridDpSummary {
        runs: runs.len(),
        mean_s: mean(&estimate),
        runs_below_best_strategy: runs.iter().filter(|r| estimate(r) < best(r)).count(),
        runs_above_bound: runs
            .iter()
            .filter(|r| estimate(r) > r.clairvoyant_s)
            .count(),
        mean_minus_best_strategy_s: mean(&|r| estimate(r) - best(r)),
        flown_mean_s: mean(&flown),
        flown_runs_above_best_strategy: runs.iter().filter(|r| flown(r) > best(r)).count(),
        clairvoyant_lower_mean_s: mean(&|r| flown(r).max(best(r))),
        bound_mean_s: mean(&|r| r.clairvoyant_s),
        strategy_mean_s: contenders
            .iter()
            .map(|c| mean(&|r| r.exit_s.get(&c.name).copied().unwrap_or(0.0)))
            .collect(),
    }
}

fn summarize(
    si: usize,
    sc: &Scenario,
    contenders: &[Contender<'_>],
    per_run: &[RunResult],
    seed: u64,
    dt: f64,
) -> ScenarioComparison {
    let n = per_run.len() as f64;
    let runs: Vec<RunRecord> = per_run
        .iter()
        .enumerate()
        .map(|(r, res)| {
            let (outcomes, b, g) = &res[si];
            RunRecord {
                seed,
                stream: r as u64,
                exit_s: contenders
                    .iter()
                    .zip(outcomes)
                    .map(|(c, (o, _, _))| (c.name.clone(), o.exit_time as f64 * dt))
                    .collect(),
                clairvoyant_s: *b as f64 * dt,
                clairvoyant_grid_dp_s: g.map(|(v, _)| v * dt),
                clairvoyant_flown_s: g.map(|(_, f)| f as f64 * dt),
            }
        })
        .collect();
    let mut wins = vec![0.0; contenders.len()];
    for res in per_run {
        let outcomes = &res[si].0;
        let best = outcomes.iter().map(|f| f.0.exit_time).max().unwrap_or(0);
        let k = outcomes.iter().filter(|f| f.0.exit_time == best).count() as f64;
        for (w, (o, _, _)) in wins.iter_mut().zip(outcomes) {
            if o.exit_time == best {
                *w += 1.0 / k;
            }
        }
    }
    let strategies = contenders
        .iter()
        .enumerate()
        .map(|(ci, c)| {
            let exits: Vec<f64> = per_run
                .iter()
                .map(|res| res[si].0[ci].0.exit_time as f64 * dt)
                .collect();
            let mean = exits.iter().sum::<f64>() / n;
            let sd = if exits.len() > 1 {
                (exits.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            let half = 1.96 * sd / n.sqrt();
            let gap = per_run
                .iter()
                .map(|res| (res[si].1 as f64 - res[si].0[ci].0.exit_time as f64) * dt)
                .sum::<f64>()
                / n;
            let changes: usize = per_run.iter().map(|res| res[si].0[ci].1).sum();
            let hours = exits.iter().sum::<f64>() / 3600.0;
            let mut causes = BTreeMap::new();
            for res in per_run {
                let label = crate::experiment::end_label(&res[si].0[ci].0.end);
                *causes.entry(label.to_string()).or_insert(0) += 1;
            }
            StrategySummary {
                name: c.name.clone(),
                causal: true,
                mean_exit_s: mean,
                ci95_s: [mean - half, mean + half],
                win_share: wins[ci] / n,
                mean_gap_to_clairvoyant_s: gap,
                mean_soc_at_exit: per_run.iter().map(|res| res[si].0[ci].2).sum::<f64>() / n,
                chatter_per_h: if hours > 0.0 {
                    changes as f64 / hours
                } else {
                    0.0
                },
                exit_causes: causes,
            }
        })
        .collect();
    let dp_runs: Vec<&RunRecord> = runs
        .iter()
        .filter(|r| r.clairvoyant_grid_dp_s.is_some())
        .collect();
    let grid_dp = (!dp_runs.is_empty()).then(|| grid_dp_summary(&dp_runs, contenders));
    ScenarioComparison {
        name: sc.name.clone(),
        soc0: sc.x0[0],
        grid_dp,
        mean_clairvoyant_s: runs.iter().map(|r| r.clairvoyant_s).sum::<f64>() / n,
        strategies,
        runs,
    }
}

/// The identifier of the SDCOC policy at `delta` (`sdcoc_delta_1`, `sdcoc_delta_0_95`).
pub fn sdcoc_name(delta: f64) -> String {
    format!("sdcoc_delta_{}", delta.to_string().replace('.', "_"))
}

/// The contenders of `suav compare`: the lookahead policy of each solution (with its discount
/// factor, in the order given), then the four baselines ([`Baseline::all`], sized by the
/// mission's mean motor power `mean_pm_w` and the `[compare]` settings).
pub fn contenders<'a>(
    problem: &'a SuavProblem,
    solutions: &[(f64, &'a sdcoc::Solution)],
    mean_pm_w: f64,
    settings: &CompareConfig,
) -> Result<Vec<Contender<'a>>> {
    let mut out = Vec::new();
    for &(delta, sol) in solutions {
        out.push(Contender {
            name: sdcoc_name(delta),
            driver: Driver::Policy(Policy::from_solution(problem, sol)?),
        });
    }
    for b in Baseline::all(mean_pm_w, &settings.thermostat, &settings.soc_tracking) {
        out.push(Contender {
            name: b.name().to_string(),
            driver: Driver::Baseline(b),
        });
    }
    Ok(out)
}
