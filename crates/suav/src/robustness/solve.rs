//! The robust solve of the study and of `suav solve --robust`: the chain's robust sets, the
//! nominal and robust solves, and what `solve.json` records about them.

use super::{StudyConfig, Variant};
use crate::experiment::{self, Setup};
use crate::{Config, Result};
use sdcoc::robust::{Confidence, SetShape, UncertainChain};
use sdcoc::solver::{NoObserver, Start, ValueIteration};
use serde::Serialize;

/// The robust sets of a setup's chain: each row's L1 ball over its support, radius from its
/// counted transitions at `1 - alpha` for all rows at once.
pub fn uncertain_chain(setup: &Setup, confidence: f64) -> Result<UncertainChain> {
    uncertain_chain_with(setup, confidence, Confidence::AllRows)
}

/// The robust sets of a setup's chain: each row's L1 ball over its support (the successors
/// its chain allows: with a prior, the cells it reaches), radius from its counted transitions
/// at `1 - alpha` as `statement` says.
pub fn uncertain_chain_with(
    setup: &Setup,
    confidence: f64,
    statement: Confidence,
) -> Result<UncertainChain> {
    super::uncertain_chain_of(
        &setup.chain,
        &setup.cells,
        &setup.transitions,
        confidence,
        statement,
    )
}

/// The robust sets of a setup's chain at `(confidence, statement, shape)`
/// ([`super::uncertain_chain_shaped`]).
fn sets_of(
    setup: &Setup,
    (confidence, statement, shape): (f64, Confidence, SetShape),
) -> Result<UncertainChain> {
    super::uncertain_chain_shaped(
        &setup.chain,
        &setup.cells,
        &setup.transitions,
        confidence,
        (statement, shape),
    )
}

/// A policy, its solve's figures, and the certified lower bound's factors (robust only).
pub(super) struct Solved {
    pub(super) solution: sdcoc::Solution,
    pub(super) bounds: Option<sdcoc::solver::Bounds>,
    pub(super) seconds: f64,
    pub(super) sweeps: f64,
    pub(super) converged: bool,
}

/// The nominal solve of `setup`'s chain with the solver settings `c`, from zero.
fn nominal_report(setup: &Setup, c: sdcoc::solver::CheckedConfig) -> Result<sdcoc::solver::Report> {
    Ok(ValueIteration::new(c).solve(
        &setup.problem,
        &setup.grid,
        &setup.transitions,
        Start::Zero,
        &mut NoObserver,
    )?)
}

pub(super) fn solve_nominal(setup: &Setup, cfg: &Config) -> Result<Solved> {
    let mut s = cfg.solver.clone();
    s.delta = 1.0;
    let rep = nominal_report(setup, s.to_sdcoc().check()?)?;
    Ok(Solved {
        converged: rep.solution.termination == sdcoc::Termination::Converged,
        seconds: rep.solve_seconds,
        sweeps: rep.sweeps,
        bounds: rep.bounds,
        solution: rep.solution,
    })
}

/// The robust solve at `delta = 1` of `setup`'s chain with the sets of [`uncertain_chain`],
/// started from `start` (the nominal value of the same chain: the robust value lies below).
pub fn solve_robust(
    setup: &Setup,
    cfg: &Config,
    confidence: f64,
    epsilon: f64,
    max_sweeps: usize,
    start: Option<&[f64]>,
) -> Result<sdcoc::robust::RobustReport> {
    solve_robust_with(
        setup,
        cfg,
        (confidence, Confidence::AllRows),
        epsilon,
        max_sweeps,
        start,
    )
}

/// [`solve_robust`] with the sets of [`uncertain_chain_with`] at `(confidence, statement)`:
/// robust modified policy iteration on the layered plan
/// ([`sdcoc::robust::solve_policy_iteration`]), at most `max_sweeps` sweep equivalents.
pub fn solve_robust_with(
    setup: &Setup,
    cfg: &Config,
    (confidence, statement): (f64, Confidence),
    epsilon: f64,
    max_sweeps: usize,
    start: Option<&[f64]>,
) -> Result<sdcoc::robust::RobustReport> {
    solve_robust_shaped(
        setup,
        cfg,
        (confidence, statement, SetShape::L1),
        epsilon,
        max_sweeps,
        start,
    )
}

/// [`solve_robust_with`] with the sets' shape ([`SetShape`]: L1 balls or boxes of KL
/// intervals).
pub fn solve_robust_shaped(
    setup: &Setup,
    cfg: &Config,
    (confidence, statement, shape): (f64, Confidence, SetShape),
    epsilon: f64,
    max_sweeps: usize,
    start: Option<&[f64]>,
) -> Result<sdcoc::robust::RobustReport> {
    let set = sets_of(setup, (confidence, statement, shape))?;
    let mut s = cfg.solver.clone();
    s.delta = 1.0;
    let mut c = s.to_sdcoc();
    c.epsilon = epsilon;
    c.max_iterations = max_sweeps;
    Ok(sdcoc::robust::solve_policy_iteration(
        &setup.problem,
        &setup.grid,
        &set,
        &c.check()?,
        start,
        &mut NoObserver,
    )?)
}

/// The study's solve of one variant on `setup` (the case's plain chain for
/// [`Variant::Nominal`], its prior-smoothed chain otherwise) at `delta = 1`. The prior's value
/// is kept in `prior_value` and starts the robust solves that follow it.
pub(super) fn solve_variant(
    variant: Variant,
    setup: &Setup,
    cfg: &Config,
    study: &StudyConfig,
    prior_value: &mut Option<Vec<f64>>,
) -> Result<Solved> {
    match variant.confidence() {
        None => {
            let s = solve_nominal(setup, cfg)?;
            if variant == Variant::Prior {
                *prior_value = Some(s.solution.value.clone());
            }
            Ok(s)
        }
        Some(statement) => {
            let rep = solve_robust_shaped(
                setup,
                cfg,
                (study.confidence, statement, study.shape),
                study.robust_epsilon,
                study.robust_max_sweeps,
                prior_value.as_deref(),
            )?;
            Ok(Solved {
                converged: rep.solution.termination == sdcoc::Termination::Converged,
                seconds: rep.solve_seconds,
                sweeps: rep.sweep_equivalents,
                bounds: rep.bounds,
                solution: rep.solution,
            })
        }
    }
}

/// What `suav solve --robust` records in `solve.json` (key `robust`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustRecord {
    /// `1 - alpha` of the sets.
    pub confidence: f64,
    /// What the level promises (all rows at once, or each row).
    pub statement: Confidence,
    /// The sets' shape (L1 balls by Weissman's bound, KL boxes, or Dirichlet credible balls).
    pub shape: SetShape,
    /// The rows' L1 radii: least, median and largest (for boxes, an upper bound on the L1
    /// distance within each).
    pub radius_range: [f64; 3],
    /// Per start of the study ([`StudyConfig::starts`], at `M_FR,0` and `P_FC,0` of
    /// `[simulation]`): the predictions and the certified lower bound.
    pub starts: Vec<RobustStart>,
    /// Seconds of the nominal solve (the robust solve's start).
    pub nominal_seconds: f64,
    /// Seconds of the robust solve (plan, passes, policy table and bounds).
    pub robust_seconds: f64,
}

/// One start of a [`RobustRecord`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustStart {
    /// SOC_0.
    pub soc0: f64,
    /// The nominal solve's predicted flight time \[s\].
    pub nominal_prediction_s: f64,
    /// The robust value \[s\].
    pub robust_value_s: f64,
    /// Its certified lower bound \[s\] (`None` where the bounds are not certified): with the
    /// confidence of the record's statement, a lower bound on the robust policy's expected
    /// flight time in the true chain (the initial disturbance drawn from the chain's
    /// occupancy, as the predictions of `simulate`).
    pub lower_bound_s: Option<f64>,
}

/// A robust solve of a setup for its solution folder.
#[derive(Debug, Clone)]
pub struct RobustSolve {
    /// The robust value and policy, with its certified bounds, as a solver report.
    pub report: sdcoc::solver::Report,
    /// What `solve.json` records of it.
    pub record: RobustRecord,
}

/// `suav solve --robust`: the nominal solve of `setup` with `cfg`'s solver settings, then
/// the robust solve at `cfg`'s `delta`, `epsilon` and iteration cap from the nominal value,
/// over the sets of [`super::uncertain_chain_shaped`] at `(confidence, statement, shape)`.
pub fn solve_for_folder(
    cfg: &Config,
    setup: &Setup,
    (confidence, statement, shape): (f64, Confidence, SetShape),
) -> Result<RobustSolve> {
    let set = sets_of(setup, (confidence, statement, shape))?;
    let c = cfg.solver.to_sdcoc().check()?;
    let nominal = nominal_report(setup, c.clone())?;
    let t = std::time::Instant::now();
    let rep = sdcoc::robust::solve_policy_iteration(
        &setup.problem,
        &setup.grid,
        &set,
        &c,
        Some(&nominal.solution.value),
        &mut NoObserver,
    )?;
    let robust_seconds = t.elapsed().as_secs_f64();
    let sim = &cfg.simulation;
    let init = setup.initial_distribution();
    let starts = StudyConfig::default()
        .starts
        .iter()
        .map(|&soc0| {
            let x0 = [soc0, sim.m_fr0_g, sim.p_fc0_w];
            let value = experiment::predicted_value_s(&setup.problem, &rep.solution, x0, &init);
            RobustStart {
                soc0,
                nominal_prediction_s: experiment::predicted_value_s(
                    &setup.problem,
                    &nominal.solution,
                    x0,
                    &init,
                ),
                robust_value_s: value,
                lower_bound_s: rep.bounds.filter(|b| b.verified).map(|b| b.lower(value)),
            }
        })
        .collect();
    let mut radii: Vec<f64> = (0..setup.cells.len()).map(|i| set.radius(i)).collect();
    radii.sort_by(f64::total_cmp);
    let record = RobustRecord {
        confidence,
        statement,
        shape,
        radius_range: [radii[0], radii[radii.len() / 2], radii[radii.len() - 1]],
        starts,
        nominal_seconds: nominal.solve_seconds,
        robust_seconds,
    };
    let stop_tolerance = c.config().epsilon;
    Ok(RobustSolve {
        report: sdcoc::solver::Report {
            solution: rep.solution,
            bounds: rep.bounds,
            sweeps: rep.sweep_equivalents,
            solve_seconds: rep.solve_seconds,
            stop_tolerance,
        },
        record,
    })
}
