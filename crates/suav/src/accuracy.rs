//! How right is the predicted flight time? The solver's value at `delta = 1` is the expected
//! exit time (paper Section 4, eq. 37 with `delta = 1`); this module sets it beside the
//! closed-loop Monte Carlo mean of the policy flown on the continuous model (Section 5.3),
//! from a list of start SOCs and from random starts over G, for one solved grid.
//!
//! A prediction is *inside* when it lies in the Monte Carlo 95% interval of the mean widened
//! by a fraction (1% by default) on each side: `lo (1 - f) <= V <= hi (1 + f)`. The widening
//! allows for the interpolation error a grid must have somewhere, and for the closed loop's
//! continuous state against the grid's nodes; the relative error `|V - mean| / mean` is
//! reported beside it.
//!
//! **Runs that cannot start.** A start is inadmissible for some `w_0` (`P_FC,0` above
//! `P_FC,max(gamma)` of a climb): a run drawing such a `w_0` ends at `t = 0` with certainty.
//! Their share `1 - q` is known exactly from the initial distribution, so the study flies the
//! runs from the admissible `w_0` only (drawn from the initial distribution conditioned on
//! admissibility) and reports `q` times their mean and interval: the same expectation
//! `E[T] = q E[T | admissible w_0]`, without the binomial noise of drawing the `t = 0` exits
//! (from `(0.226, 2.39 g, 707 W)`, `q = 0.35`, that noise alone was +-19% of the mean with
//! 200 runs). Starts with every `w_0` admissible (all the listed ones) are flown as before.
//!
//! **The estimator of the closed-loop mean.** By default each start's mean and interval are
//! the control-variate estimate of [`sdcoc::montecarlo::control_variate`]: every run's exit
//! time minus a martingale built from the solver's interpolated value along the run. It has
//! the mean of the plain exit time whatever that value is (so it can test the prediction
//! without taking it on trust), and a much smaller variance where the value is close to the
//! policy's: from `(0.468, 3.89 g, 784 W)` the plain 200-run mean was 5% below its own
//! 2000-run mean, which is Monte Carlo noise (docs/accuracy.md). The plain sample mean and
//! its interval are reported beside it ([`StartAccuracy::plain_mean_s`]), and
//! [`Estimator::Plain`] makes them the ones tested.
//!
//! Why: on the paper's uniform SOC grid the prediction from SOC 0.21 is 468 s against a
//! closed loop of 2238 s (docs/discrepancies.md, section 3): the value is steep over a few
//! thousandths of SOC next to `SOC_min`, and interpolation smears it. docs/accuracy.md has the
//! study of the grids.

use crate::experiment::{Setup, closed_loop, predicted_value_s};
use crate::settings::SimulationConfig;
use crate::{Config, Error, Result};
use rand::{RngExt, SeedableRng};
use sdcoc::montecarlo::{InitialDisturbance, control_variate};
use serde::{Deserialize, Serialize};

/// What an accuracy study flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracySettings {
    /// Start SOCs, each flown from the configuration's `M_FR,0` and `P_FC,0`.
    pub soc0: Vec<f64>,
    /// Number of random starts drawn over G (0: none).
    pub random_starts: usize,
    /// Seed of the random starts (a ChaCha stream of its own).
    pub random_seed: u64,
    /// The SOC range the random starts are drawn from (M_FR and P_FC over their whole grid
    /// ranges: `[M_FR,min, M_FR,max]`, `[0, P_FC,max(0)]`).
    pub random_soc: (f64, f64),
    /// The fraction the Monte Carlo 95% interval is widened by on each side.
    pub widen: f64,
    /// The estimator of the closed-loop mean that the prediction is tested against (studies
    /// written before it was recorded used the plain mean).
    #[serde(default = "plain")]
    pub estimator: Estimator,
}

/// The estimator of each start's closed-loop mean exit time and its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// The sample mean of the runs' exit times.
    Plain,
    /// The exit times corrected by the martingale of the solver's value along each run
    /// ([`sdcoc::montecarlo::control_variate`]): the same expectation, less variance.
    ControlVariate,
}

fn plain() -> Estimator {
    Estimator::Plain
}

impl Default for AccuracySettings {
    /// The starts of the accuracy report: SOC 0.205, 0.21, 0.25, ..., 0.8 and 20 random
    /// starts with SOC in `[0.205, 0.8]`, interval widened by 1%.
    fn default() -> Self {
        Self {
            soc0: vec![0.205, 0.21, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
            random_starts: 20,
            random_seed: 13,
            random_soc: (0.205, 0.8),
            widen: 0.01,
            estimator: Estimator::ControlVariate,
        }
    }
}

impl AccuracySettings {
    /// Checks the settings (the messages name the field).
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, value: String, expected: &str| Error::InvalidParameter {
            name: format!("accuracy.{name}"),
            value,
            expected: expected.into(),
        };
        if let Some(s) = self.soc0.iter().find(|s| !s.is_finite()) {
            return Err(bad("soc0", s.to_string(), "finite start SOCs"));
        }
        let (lo, hi) = self.random_soc;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(bad(
                "random_soc",
                format!("({lo}, {hi})"),
                "a finite range lo <= hi",
            ));
        }
        if !(self.widen.is_finite() && self.widen >= 0.0) {
            return Err(bad("widen", self.widen.to_string(), "a fraction >= 0"));
        }
        Ok(())
    }
}

/// The prediction and the closed loop from one start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartAccuracy {
    /// The start `(SOC, M_FR [g], P_FC [W])`.
    pub x0: [f64; 3],
    /// Whether it is one of the random starts.
    pub random: bool,
    /// The solver's value at the start, averaged over the `w_0` distribution \[s\].
    pub predicted_s: f64,
    /// The Monte Carlo mean exit time, by the study's [`AccuracySettings::estimator`] \[s\].
    pub mean_s: f64,
    /// Its 95% interval \[s\].
    pub ci95_s: [f64; 2],
    /// The plain sample mean of the exit times \[s\] (`None` in studies written before it
    /// was recorded; equal to `mean_s` with [`Estimator::Plain`]).
    #[serde(default)]
    pub plain_mean_s: Option<f64>,
    /// Its 95% interval \[s\].
    #[serde(default)]
    pub plain_ci95_s: Option<[f64; 2]>,
    /// The plain exit time's variance over the control-variate estimate's (how many times
    /// fewer runs the latter needs for the same interval); `None` when not computed.
    #[serde(default)]
    pub variance_ratio: Option<f64>,
    /// `|predicted - mean| / mean` (0 when both are 0).
    pub rel_error: f64,
    /// Whether the prediction is inside the interval widened by [`AccuracySettings::widen`].
    pub inside: bool,
    /// The mean SOC when the runs end (of the runs flown: those from an admissible `w_0`).
    pub mean_soc_at_exit: f64,
    /// `q`, the initial distribution's share of the `w_0` for which the start is admissible
    /// (the runs are flown from those; `mean_s` and `ci95_s` are `q` times theirs).
    #[serde(default = "one")]
    pub admissible_share: f64,
}

fn one() -> f64 {
    1.0
}

/// The accuracy of one solved grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridAccuracy {
    /// A short name (`paper`, `default`, `adaptive`, ...).
    pub name: String,
    /// The axes in words ([`crate::grid::GridConfig::describe`]).
    pub description: String,
    /// Points per axis `[SOC, M_FR, P_FC]`.
    pub shape: Vec<usize>,
    /// Grid nodes.
    pub nodes: usize,
    /// The SOC nodes.
    pub soc_nodes: Vec<f64>,
    /// Seconds of the solve (plan, iterations, policy table and bounds).
    pub solve_seconds: f64,
    /// The certified relative gap of the solve, where available.
    pub certified_rel_gap: Option<f64>,
    /// Monte Carlo runs per start.
    pub runs: usize,
    /// Every start: the listed SOCs first, then the random ones.
    pub starts: Vec<StartAccuracy>,
    /// Listed starts inside the widened interval.
    pub listed_inside: usize,
    /// Random starts inside the widened interval.
    pub random_inside: usize,
    /// The largest relative error over the random starts.
    pub random_max_rel_error: f64,
}

/// An accuracy study: its settings and one entry per grid (what `accuracy.json` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracyReport {
    /// The starts flown.
    pub settings: AccuracySettings,
    /// The Monte Carlo settings (runs per start, seed).
    pub simulation: SimulationConfig,
    /// One entry per grid.
    pub grids: Vec<GridAccuracy>,
}

/// `n` starts drawn uniformly over `SOC in soc`, `M_FR in [M_FR,min, M_FR,max]` and
/// `P_FC in [0, P_FC,max(0)]` from a ChaCha stream seeded with `seed` (the same starts on
/// every machine and thread count).
pub fn random_starts(cfg: &Config, n: usize, soc: (f64, f64), seed: u64) -> Vec<[f64; 3]> {
    let l = &cfg.params.limits;
    let pmax = crate::components::fuel_cell::max_load_power_w(&cfg.params.fuel_cell, 0.0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let u: [f64; 3] = [rng.random(), rng.random(), rng.random()];
            [
                soc.0 + u[0] * (soc.1 - soc.0),
                l.fuel_min_g + u[1] * (l.fuel_max_g - l.fuel_min_g),
                u[2] * pmax,
            ]
        })
        .collect()
}

/// Flies the policy of `report` (solved for `setup` with `cfg` at `delta = 1`) from every
/// start of `settings`, `sim.runs` runs each with the seed of `sim`, and sets the predictions
/// beside the Monte Carlo means.
pub fn grid_accuracy(
    name: &str,
    cfg: &Config,
    setup: &Setup,
    report: &sdcoc::solver::Report,
    settings: &AccuracySettings,
    sim: &SimulationConfig,
) -> Result<GridAccuracy> {
    settings.check()?;
    sim.check()?;
    let sol = &report.solution;
    if sol.config.delta != 1.0 {
        return Err(Error::InvalidParameter {
            name: "solver.delta".into(),
            value: sol.config.delta.to_string(),
            expected: "1 (the value is an expected exit time only at delta = 1)".into(),
        });
    }
    let init = setup.initial_distribution();
    let dt = setup.problem.model().params.limits.time_step_s;
    let listed = settings
        .soc0
        .iter()
        .map(|&s| ([s, sim.m_fr0_g, sim.p_fc0_w], false));
    let random = random_starts(
        cfg,
        settings.random_starts,
        settings.random_soc,
        settings.random_seed,
    )
    .into_iter()
    .map(|x| (x, true));
    let mut starts = Vec::new();
    for (x0, is_random) in listed.chain(random) {
        let predicted = predicted_value_s(&setup.problem, sol, x0, &init);
        let (q, conditioned) = conditioned_initial(&setup.problem, x0, &init);
        let mut plain = (0.0, [0.0, 0.0]);
        let mut variance_ratio = None;
        let (mean, (lo, hi), soc_at_exit) = if q > 0.0 {
            let r = closed_loop(&setup.problem, sol, x0, &conditioned, sim, true)?;
            plain = (q * r.mean_exit_s, [q * r.ci95_s.0, q * r.ci95_s.1]);
            let soc = mean_soc_at_exit(&r);
            match settings.estimator {
                Estimator::Plain => (plain.0, (plain.1[0], plain.1[1]), soc),
                Estimator::ControlVariate => {
                    let init = InitialDisturbance::Distribution(conditioned.clone());
                    let cv =
                        control_variate(&setup.problem, &sol.chain, &init, &x0, &r.mc, |x, w| {
                            sol.interpolate_admissible(x, w)
                        })?;
                    variance_ratio = Some(cv.variance_ratio);
                    (
                        q * dt * cv.mean,
                        (q * dt * cv.ci95.0, q * dt * cv.ci95.1),
                        soc,
                    )
                }
            }
        } else {
            (0.0, (0.0, 0.0), x0[0])
        };
        let rel_error = if mean > 0.0 {
            (predicted - mean).abs() / mean
        } else if predicted == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        starts.push(StartAccuracy {
            x0,
            random: is_random,
            predicted_s: predicted,
            mean_s: mean,
            ci95_s: [lo, hi],
            plain_mean_s: Some(plain.0),
            plain_ci95_s: Some(plain.1),
            variance_ratio,
            rel_error,
            inside: predicted >= lo * (1.0 - settings.widen)
                && predicted <= hi * (1.0 + settings.widen),
            mean_soc_at_exit: soc_at_exit,
            admissible_share: q,
        });
    }
    let count = |random: bool| {
        starts
            .iter()
            .filter(|s| s.random == random && s.inside)
            .count()
    };
    let random_max_rel_error = starts
        .iter()
        .filter(|s| s.random)
        .map(|s| s.rel_error)
        .fold(0.0, f64::max);
    Ok(GridAccuracy {
        name: name.to_string(),
        description: cfg.grid.describe(&cfg.params)?,
        shape: sol.grid.shape(),
        nodes: sol.grid.n_nodes(),
        soc_nodes: sol.grid.axes()[0].points().to_vec(),
        solve_seconds: sol.seconds,
        certified_rel_gap: report.bounds.map(|b| b.rel_gap),
        runs: sim.runs,
        listed_inside: count(false),
        random_inside: count(true),
        random_max_rel_error,
        starts,
    })
}

/// `q`, the share of `initial` on the `w_0` for which `x0` is admissible, and `initial`
/// conditioned on them (renormalised; all zero when `q = 0`).
pub fn conditioned_initial(
    problem: &crate::problem::SuavProblem,
    x0: [f64; 3],
    initial: &[f64],
) -> (f64, Vec<f64>) {
    use sdcoc::Problem;
    let kept: Vec<f64> = initial
        .iter()
        .enumerate()
        .map(|(i, &p)| if problem.admissible(&x0, i) { p } else { 0.0 })
        .collect();
    let q: f64 = kept.iter().sum();
    if q <= 0.0 {
        return (0.0, vec![0.0; initial.len()]);
    }
    if kept == initial {
        return (1.0, kept);
    }
    (q, kept.iter().map(|p| p / q).collect())
}

/// The mean over the runs of the SOC at the last recorded state (needs trajectories; NaN
/// without).
pub fn mean_soc_at_exit(r: &crate::experiment::ClosedLoop) -> f64 {
    let Some(trajs) = &r.mc.trajectories else {
        return f64::NAN;
    };
    let socs: Vec<f64> = trajs
        .iter()
        .filter_map(|t| t.x.len().checked_sub(3).map(|k| t.x[k]))
        .collect();
    if socs.is_empty() {
        return f64::NAN;
    }
    socs.iter().sum::<f64>() / socs.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_starts_are_seeded_and_in_range() {
        let cfg = Config::default();
        let a = random_starts(&cfg, 50, (0.205, 0.8), 7);
        assert_eq!(a, random_starts(&cfg, 50, (0.205, 0.8), 7));
        assert_ne!(a, random_starts(&cfg, 50, (0.205, 0.8), 8));
        for x in &a {
            assert!((0.205..=0.8).contains(&x[0]));
            assert!((2.0..=9.0).contains(&x[1]));
            assert!((0.0..=796.0).contains(&x[2]));
        }
    }

    /// The conditioned initial distribution: the share of the admissible `w_0` and the
    /// renormalised rest; unchanged when every `w_0` is admissible, empty when none is.
    #[test]
    fn initial_distribution_conditioned_on_admissibility() {
        use crate::hybrid::{HybridModel, Operating};
        use crate::params::SuavParams;
        use crate::problem::SuavProblem;
        let model = HybridModel::new(SuavParams::default()).unwrap();
        let op = |g| Operating {
            p_m_w: 90.0,
            gamma_deg: g,
        };
        // P_FC,max: 795 W level, 588 W at 5 degrees, less at 10
        let p = SuavProblem::new(model, vec![op(0.0), op(5.0), op(10.0)]);
        let init = [0.5, 0.3, 0.2];
        let (q, c) = conditioned_initial(&p, [0.5, 5.0, 100.0], &init);
        assert_eq!((q, c.as_slice()), (1.0, &init[..]));
        let (q, c) = conditioned_initial(&p, [0.5, 5.0, 700.0], &init);
        assert!((q - 0.5).abs() < 1e-15);
        assert_eq!(c, vec![1.0, 0.0, 0.0]);
        let (q, c) = conditioned_initial(&p, [0.1, 5.0, 100.0], &init);
        assert_eq!((q, c), (0.0, vec![0.0; 3]));
    }

    #[test]
    fn bad_settings_are_named() {
        let s = AccuracySettings {
            widen: -1.0,
            ..AccuracySettings::default()
        };
        assert!(
            s.check()
                .unwrap_err()
                .to_string()
                .contains("accuracy.widen")
        );
        let s = AccuracySettings {
            random_soc: (0.8, 0.2),
            ..AccuracySettings::default()
        };
        assert!(
            s.check()
                .unwrap_err()
                .to_string()
                .contains("accuracy.random_soc")
        );
    }
}
