//! The paper's control problem assembled end to end (Sections 3-5): the state grid of
//! Section 5.1, the mission and its chain, the [`SuavProblem`], the solver settings, and the
//! closed-loop simulation of the lookahead policy.

use crate::hybrid::{HybridModel, Operating};
use crate::mission::Mission;
use crate::problem::SuavProblem;
use crate::settings::bad;
use crate::{Config, Error, Result};
use sdcoc::markov::EstimatedChain;
use sdcoc::{Grid, TransitionMatrix};
use serde::Serialize;

mod record;
pub(crate) use record::read_document;
pub use record::{MissionFlown, SimulationRecord, StartRecord};

pub use crate::grid::{AxisSpec, GridConfig};
pub use crate::settings::{SimulationConfig, SolverConfig};

/// Everything a solve needs: the mission, its chain, the problem and the grid.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The mission flown.
    pub mission: Mission,
    /// Its chain of operating variables.
    pub chain: EstimatedChain,
    /// The chain's cells that the solver uses as disturbance states: the occupied ones (a cell
    /// with no sample is never entered from an occupied one), in the chain's order.
    pub cells: Vec<usize>,
    /// The transition matrix over [`Setup::cells`].
    pub transitions: TransitionMatrix,
    /// The problem (disturbance state `i` = chain cell `cells[i]`).
    pub problem: SuavProblem,
    /// The state grid.
    pub grid: Grid,
}

/// The operating variables of each cell of a chain: `(P_M, gamma)`, or `(P_M, 0)` for a
/// power-only chain.
pub fn operating_points(chain: &EstimatedChain) -> Vec<Operating> {
    chain
        .cells()
        .iter()
        .map(|c| Operating {
            p_m_w: c.representative[0],
            gamma_deg: c.representative.get(1).copied().unwrap_or(0.0),
        })
        .collect()
}

impl Setup {
    /// Builds the mission of `cfg` (its sources, or the built-in one; [`Mission::from_config`])
    /// and everything from it.
    pub fn build(cfg: &Config) -> Result<Self> {
        let mission = Mission::from_config(&cfg.params, &cfg.mission)?;
        Self::from_mission(cfg, mission)
    }

    /// Builds the chain, problem and grid of a given mission.
    pub fn from_mission(cfg: &Config, mission: Mission) -> Result<Self> {
        let chain = mission.chain(&cfg.mission.chain)?;
        Self::from_chain(cfg, mission, chain)
    }

    /// Assembles the problem of a mission and its (already estimated) chain.
    pub fn from_chain(cfg: &Config, mission: Mission, chain: EstimatedChain) -> Result<Self> {
        let (cells, transitions, problem) = problem_of(cfg, &chain)?;
        let grid = cfg.grid.grid(&cfg.params)?;
        Ok(Self {
            mission,
            chain,
            cells,
            transitions,
            problem,
            grid,
        })
    }

    /// The distribution that simulated runs draw `w_0` from: the cells' share of the
    /// mission's samples (the empirical occupancy, close to the chain's stationary law).
    /// Laid out over [`Setup::cells`].
    pub fn initial_distribution(&self) -> Vec<f64> {
        initial_distribution(&self.chain, &self.cells)
    }

    /// The solver state of each mission sample.
    pub fn sample_states(&self) -> Vec<usize> {
        states_of_samples(&self.chain, &self.cells, &self.mission_samples())
    }

    /// The problem bound to its grid and chain ([`sdcoc::solver::Instance`], checked once),
    /// for [`sdcoc::solver::Executor`]: the one way a front end (the CLI, the sweeps) runs a
    /// solve of this setup.
    pub fn instance(&self) -> Result<sdcoc::solver::Instance<SuavProblem>> {
        Ok(sdcoc::solver::Instance::new(
            self.problem.clone(),
            self.grid.clone(),
            self.transitions.clone(),
        )?)
    }

    /// The mission's operating points `(P_M, gamma)`, one per sample.
    pub fn mission_samples(&self) -> Vec<Operating> {
        self.mission
            .motor_power_w
            .iter()
            .zip(&self.mission.gamma_deg)
            .map(|(&p, &g)| Operating {
                p_m_w: p,
                gamma_deg: g,
            })
            .collect()
    }
}

/// The solver's view of a chain: its occupied cells, the transition matrix over them, and the
/// problem whose disturbance state `i` is cell `cells[i]`.
pub fn problem_of(
    cfg: &Config,
    chain: &EstimatedChain,
) -> Result<(Vec<usize>, TransitionMatrix, SuavProblem)> {
    let (cells, transitions) = occupied_subchain(chain)?;
    let model = HybridModel::new(cfg.params.clone())?;
    let all = operating_points(chain);
    let problem = SuavProblem::new(model, cells.iter().map(|&c| all[c]).collect());
    Ok((cells, transitions, problem))
}

/// The solver state of each `(P_M, gamma)` sample (`gamma` ignored for a power-only chain):
/// the cell it falls in (clamped to the chain's range), mapped through `cells`; a sample in an
/// unoccupied cell goes to the nearest occupied cell of the chain order.
pub fn states_of_samples(
    chain: &EstimatedChain,
    cells: &[usize],
    samples: &[Operating],
) -> Vec<usize> {
    let mut of_cell = vec![usize::MAX; chain.cells().len()];
    for (i, &c) in cells.iter().enumerate() {
        of_cell[c] = i;
    }
    samples
        .iter()
        .map(|o| {
            let w = if chain.grid().n_axes() == 1 {
                vec![o.p_m_w]
            } else {
                vec![o.p_m_w, o.gamma_deg]
            };
            let c = chain.grid().cell_of_clamped(&w).unwrap_or(0);
            if of_cell[c] != usize::MAX {
                of_cell[c]
            } else {
                // The nearest occupied cell, by the number of bins apart along the axes.
                let mc = chain.grid().multi_index(c);
                cells
                    .iter()
                    .enumerate()
                    .min_by_key(|&(_, &k)| {
                        chain
                            .grid()
                            .multi_index(k)
                            .iter()
                            .zip(&mc)
                            .map(|(a, b)| a.abs_diff(*b))
                            .sum::<usize>()
                    })
                    .map_or(0, |(i, _)| i)
            }
        })
        .collect()
}

/// The occupied cells of a chain and the transition matrix restricted to them. Rows of
/// occupied cells only lead to occupied cells (a transition enters a cell with a sample), so
/// nothing is lost; with a prior ([`sdcoc::markov::Prior`]) the cells its rows reach from
/// the occupied ones are kept too.
pub fn occupied_subchain(chain: &EstimatedChain) -> Result<(Vec<usize>, TransitionMatrix)> {
    let n = chain.cells().len();
    let mut keep: Vec<bool> = chain.cells().iter().map(|c| c.count > 0).collect();
    let mut stack: Vec<usize> = (0..n).filter(|&c| keep[c]).collect();
    while let Some(c) = stack.pop() {
        for &(j, _) in chain.transitions().row(c) {
            if !keep[j] {
                keep[j] = true;
                stack.push(j);
            }
        }
    }
    let cells: Vec<usize> = (0..n).filter(|&c| keep[c]).collect();
    let mut index = vec![usize::MAX; chain.cells().len()];
    for (i, &c) in cells.iter().enumerate() {
        index[c] = i;
    }
    let mut rows = Vec::with_capacity(cells.len());
    for &c in &cells {
        let mut row = Vec::new();
        for &(j, p) in chain.transitions().row(c) {
            if index[j] == usize::MAX {
                return Err(Error::Solver(sdcoc::Error::InvalidInput(format!(
                    "occupied cell {c} leads to cell {j}, which holds no sample"
                ))));
            }
            row.push((index[j], p));
        }
        rows.push(row);
    }
    Ok((cells, TransitionMatrix::from_rows(rows)?))
}

/// The distribution simulated runs draw `w_0` from, over the solver's states `cells`: each
/// cell's share of the chain's samples.
pub fn initial_distribution(chain: &EstimatedChain, cells: &[usize]) -> Vec<f64> {
    let occ = occupancy(chain);
    cells.iter().map(|&c| occ[c]).collect()
}

/// The cells' share of a chain's samples.
pub fn occupancy(chain: &EstimatedChain) -> Vec<f64> {
    let total: usize = chain.cells().iter().map(|c| c.count).sum();
    chain
        .cells()
        .iter()
        .map(|c| c.count as f64 / total.max(1) as f64)
        .collect()
}

/// One row of a closed-loop trajectory (the quantities of the paper's Figs. 7-18).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryRow {
    /// Time \[s\].
    pub t_s: f64,
    /// State of charge \[-\].
    pub soc: f64,
    /// Hydrogen remaining \[g\].
    pub m_fr_g: f64,
    /// Fuel cell load \[W\].
    pub p_fc_w: f64,
    /// Motor power \[W\].
    pub p_m_w: f64,
    /// Climb angle \[deg\].
    pub gamma_deg: f64,
    /// Battery power `P_M - P_FC` \[W\].
    pub p_b_w: f64,
    /// Split fraction `P_B / P_M` \[-\].
    pub split_fraction: f64,
    /// Control applied at this time (-1, 0, +1); 0 on the final row.
    pub u: i8,
}

/// The outcome of a closed-loop Monte Carlo study from one initial state.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    /// The generic result (exit times in steps, how each run ended, trajectories).
    pub mc: sdcoc::montecarlo::MonteCarloResult,
    /// Each run's exit time \[s\].
    pub exit_s: Vec<f64>,
    /// Each run's exit cause label (`soc_low`, ..., or `censored`).
    pub exit_cause: Vec<&'static str>,
    /// Mean exit time \[s\].
    pub mean_exit_s: f64,
    /// 95% confidence interval of the mean \[s\].
    pub ci95_s: (f64, f64),
    /// Sample standard deviation of the exit time \[s\].
    pub std_exit_s: f64,
    /// The first run's trajectory (when trajectories were recorded).
    pub first_run: Vec<TrajectoryRow>,
}

/// The label of how a run ended.
pub fn end_label(end: &sdcoc::montecarlo::RunEnd) -> &'static str {
    use sdcoc::montecarlo::RunEnd;
    match end {
        RunEnd::Inadmissible(r) | RunEnd::Exit(r) => r.label,
        RunEnd::Censored => "censored",
    }
}

/// Runs the lookahead policy of `solution` in closed loop from `x0 = (SOC, M_FR, P_FC)`,
/// drawing `w_0` from `initial` and `w_{t+1}` from the chain, `sim.runs` runs with one ChaCha
/// stream each (seed `sim.seed`).
pub fn closed_loop(
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    x0: [f64; 3],
    initial: &[f64],
    sim: &SimulationConfig,
    record_trajectories: bool,
) -> Result<ClosedLoop> {
    let policy = sdcoc::policy::Policy::from_solution(problem, solution)?;
    closed_loop_with(
        problem,
        solution,
        &policy,
        x0,
        initial,
        sim,
        record_trajectories,
    )
}

/// [`closed_loop`] flown by another controller (for example an exported one,
/// [`crate::export::flight::ExportedController`]) on the same sequences.
pub fn closed_loop_with(
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    controller: &impl sdcoc::montecarlo::Controller,
    x0: [f64; 3],
    initial: &[f64],
    sim: &SimulationConfig,
    record_trajectories: bool,
) -> Result<ClosedLoop> {
    sim.check()?;
    fly_chain(
        problem,
        controller,
        &solution.chain,
        initial,
        x0,
        sim,
        record_trajectories,
    )
}

/// `sim.runs` runs of `controller` on `physics` with `w` drawn from `chain` (`w_0` from
/// `initial`), one ChaCha stream each.
fn fly_chain<C: sdcoc::montecarlo::Controller + ?Sized>(
    physics: &SuavProblem,
    controller: &C,
    chain: &TransitionMatrix,
    initial: &[f64],
    x0: [f64; 3],
    sim: &SimulationConfig,
    record_trajectories: bool,
) -> Result<ClosedLoop> {
    use sdcoc::montecarlo::{Disturbance, InitialDisturbance, MonteCarloConfig, simulate};
    let init = InitialDisturbance::Distribution(initial.to_vec());
    let mc = simulate(
        physics,
        controller,
        Disturbance::Chain {
            chain,
            initial: &init,
        },
        &x0,
        &MonteCarloConfig {
            runs: sim.runs,
            seed: sim.seed,
            max_steps: sim.max_steps,
            record_trajectories,
        },
    )?;
    Ok(summarize(physics, mc))
}

/// Another chain than the solution's, to fly its policy in on purpose (a robustness study:
/// `suav simulate --mission DIR --other-mission`): the physics over its occupied cells, their
/// transitions and occupancy, and for each of its disturbance states the solution's state the
/// policy sees (the cell of the solution's chain its representative falls in, as for a replayed
/// sample: [`states_of_samples`]).
#[derive(Debug, Clone)]
pub struct FlownChain {
    /// The flown chain's occupied cells.
    pub cells: Vec<usize>,
    /// Its transitions over them.
    pub transitions: TransitionMatrix,
    /// The physics: the solution's model over the flown chain's representatives.
    pub physics: SuavProblem,
    /// Its `w_0` distribution (the occupancy of its cells).
    pub initial: Vec<f64>,
    /// For each flown disturbance state, the solution's disturbance state.
    pub states: Vec<usize>,
}

impl FlownChain {
    /// The chain `flown` as seen by the policy of a solution computed on `chain` (whose
    /// occupied cells are `cells`), with the model of `cfg`.
    pub fn new(
        cfg: &Config,
        chain: &EstimatedChain,
        cells: &[usize],
        flown: &EstimatedChain,
    ) -> Result<Self> {
        let (flown_cells, transitions, physics) = problem_of(cfg, flown)?;
        let initial = initial_distribution(flown, &flown_cells);
        let states = states_of_samples(chain, cells, physics.operating_points());
        Ok(Self {
            cells: flown_cells,
            transitions,
            physics,
            initial,
            states,
        })
    }
}

/// [`closed_loop`] with the disturbance drawn from another chain than the solution's
/// ([`FlownChain`]): the physics use the flown cell's representative, the policy the
/// solution's state it maps to. Same streams as [`closed_loop`] for the same seed.
pub fn closed_loop_in(
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    flown: &FlownChain,
    x0: [f64; 3],
    sim: &SimulationConfig,
    record_trajectories: bool,
) -> Result<ClosedLoop> {
    sim.check()?;
    let policy = sdcoc::policy::Policy::from_solution(problem, solution)?;
    let controller = |x: &[f64], w: usize, _t: usize| {
        measured_lookahead(&policy, &flown.physics, x, w, flown.states[w])
    };
    fly_chain(
        &flown.physics,
        &controller,
        &flown.transitions,
        &flown.initial,
        x0,
        sim,
        record_trajectories,
    )
}

/// The control of `policy` (a policy of the chain state `state`) at `x` when the flown
/// disturbance is `physics`' state `w` (a measured sample, or another chain's cell): the
/// one-step lookahead steps `x` with the flown operating point, the expectation after it is
/// the policy's chain row `state` ([`sdcoc::policy::Policy::q_values_with`]).
///
/// The controller measures the operating point it flies in (motor power and climb angle);
/// stepping with the representative of the cell it falls in instead would misjudge the
/// fuel-cell ramp `Delta P_FC = 0.05 P_FC,max(gamma)` (eq. 25) whenever the measured `gamma`
/// differs from the cell's, and a decrease that the representative keeps at `P_FC >= 0`
/// can take the measured step below zero: an exit of `G` the lookahead did not see
/// (docs/robustness.md, "The lookahead with the measured operating point"). Where the flown
/// disturbance is the policy's own chain state this is [`sdcoc::policy::Policy::control`].
pub fn measured_lookahead(
    policy: &sdcoc::policy::Policy<'_, SuavProblem>,
    physics: &SuavProblem,
    x: &[f64],
    w: usize,
    state: usize,
) -> usize {
    use sdcoc::Problem;
    policy.control_with(x, state, |u, next| physics.step(x, u, w, next))
}

/// The mission's samples repeated whole until they cover `max_steps` steps (at least once):
/// the sequence `suav simulate --replay` flies.
pub fn repeated_samples(samples: &[Operating], max_steps: usize) -> Vec<Operating> {
    let reps = max_steps.div_ceil(samples.len().max(1)).max(1);
    samples
        .iter()
        .copied()
        .cycle()
        .take(reps * samples.len())
        .collect()
}

/// `suav simulate --replay`: the policy flown once on a mission's own `samples`, from their
/// start and repeated whole to cover `max_steps` ([`repeated_samples`]), each sample's chain
/// state found among the solver's `cells` of `chain` ([`states_of_samples`]; [`replay`]).
pub fn replay_mission(
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    chain: &EstimatedChain,
    cells: &[usize],
    x0: [f64; 3],
    samples: &[Operating],
    max_steps: usize,
) -> Result<ClosedLoop> {
    let seq = repeated_samples(samples, max_steps);
    let states = states_of_samples(chain, cells, &seq);
    replay(problem, solution, x0, &seq, &states)
}

/// The warning that flights of mean `mean_exit_s` outlast the mission's `n_samples` samples
/// (at step `dt`) they were planned from: the chain is then used beyond what it has seen.
pub fn beyond_data_warning(n_samples: usize, dt: f64, mean_exit_s: f64) -> Option<String> {
    let data_s = n_samples.saturating_sub(1) as f64 * dt;
    (mean_exit_s > data_s).then(|| {
        format!(
            "the mission ({data_s:.0} s of data) is shorter than the flights it plans (mean \
             {mean_exit_s:.0} s): the chain is used beyond the conditions it has seen"
        )
    })
}

/// Replays a fixed sequence of operating points (e.g. the mission, repeated) in closed loop:
/// the physics use the actual `(P_M, gamma)` of each sample, the policy the chain state
/// `states[t]` the sample falls in, with its one-step lookahead flown on the actual sample
/// ([`measured_lookahead`]). One deterministic run; censored if it outlives the sequence.
pub fn replay(
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    x0: [f64; 3],
    samples: &[Operating],
    states: &[usize],
) -> Result<ClosedLoop> {
    use sdcoc::montecarlo::{Disturbance, MonteCarloConfig, simulate};
    if samples.len() != states.len() || samples.is_empty() {
        return Err(bad(
            "replay",
            samples.len(),
            &format!(
                "a non-empty sequence with one state per sample ({})",
                states.len()
            ),
        ));
    }
    let policy = sdcoc::policy::Policy::from_solution(problem, solution)?;
    let physics = SuavProblem::new(problem.model().clone(), samples.to_vec());
    let controller =
        |x: &[f64], w: usize, _t: usize| measured_lookahead(&policy, &physics, x, w, states[w]);
    let sequence: Vec<usize> = (0..samples.len()).collect();
    let mc = simulate(
        &physics,
        &controller,
        Disturbance::Replay(&sequence),
        &x0,
        &MonteCarloConfig {
            runs: 1,
            seed: 0,
            max_steps: samples.len(),
            record_trajectories: true,
        },
    )?;
    Ok(summarize(&physics, mc))
}

fn summarize(problem: &SuavProblem, mc: sdcoc::montecarlo::MonteCarloResult) -> ClosedLoop {
    let dt = problem.model().params.limits.time_step_s;
    let first_run = mc
        .trajectories
        .as_ref()
        .and_then(|t| t.first())
        .map(|t| trajectory_rows(problem, t))
        .unwrap_or_default();
    ClosedLoop {
        first_run,
        exit_s: mc.runs.iter().map(|r| r.exit_time as f64 * dt).collect(),
        exit_cause: mc.runs.iter().map(|r| end_label(&r.end)).collect(),
        mean_exit_s: mc.mean * dt,
        ci95_s: (mc.ci95.0 * dt, mc.ci95.1 * dt),
        std_exit_s: mc.std_dev * dt,
        mc,
    }
}

/// The rows of one recorded trajectory of `problem`.
pub fn trajectory_rows(
    problem: &SuavProblem,
    traj: &sdcoc::montecarlo::Trajectory,
) -> Vec<TrajectoryRow> {
    let dt = problem.model().params.limits.time_step_s;
    (0..traj.w.len())
        .map(|t| {
            let w = problem.operating(traj.w[t]);
            let p_fc = traj.x[3 * t + 2];
            let p_b = w.p_m_w - p_fc;
            TrajectoryRow {
                t_s: t as f64 * dt,
                soc: traj.x[3 * t],
                m_fr_g: traj.x[3 * t + 1],
                p_fc_w: p_fc,
                p_m_w: w.p_m_w,
                gamma_deg: w.gamma_deg,
                p_b_w: p_b,
                split_fraction: if w.p_m_w != 0.0 { p_b / w.p_m_w } else { 0.0 },
                u: traj.u.get(t).map_or(0, |&u| crate::problem::CONTROLS[u]),
            }
        })
        .collect()
}

/// The value the solver predicts for runs from `x0` whose `w_0` is drawn from `initial`:
/// `sum_i initial_i F(x0, w_i)` \[s\], with `F` the value interpolated over the admissible
/// corners of `x0`'s cell ([`sdcoc::Solution::interpolate_admissible`]) where `(x0, w_i)` is
/// admissible and 0 elsewhere. For `delta = 1` it is the expected exit time.
///
/// Over the admissible corners only: a start just below `P_FC,max(gamma_i)` lies in a cell
/// whose upper `P_FC` corner is inadmissible for `w_i` and stores 0; plain interpolation
/// mixes that 0 in and predicted 194 s where the closed loop flies 277 s (from
/// `(0.468, 3.885 g, 784 W)` on the default grid, `docs/accuracy.md`); over the admissible
/// corners it predicts 282 s.
pub fn predicted_value_s(
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    x0: [f64; 3],
    initial: &[f64],
) -> f64 {
    use sdcoc::Problem;
    let dt = problem.model().params.limits.time_step_s;
    initial
        .iter()
        .enumerate()
        .filter(|&(i, &p)| p > 0.0 && problem.admissible(&x0, i))
        .map(|(i, &p)| p * solution.interpolate_admissible(&x0, i))
        .sum::<f64>()
        * dt
}

/// Every `every_s` seconds, the median SOC over the runs still flying at that time; needs
/// recorded trajectories (empty otherwise).
pub fn soc_median_by_time(result: &ClosedLoop, dt: f64, every_s: f64) -> Vec<(f64, f64)> {
    soc_quantiles_by_time(result, dt, every_s)
        .into_iter()
        .map(|(t, q)| (t, q[1]))
        .collect()
}

/// Every `every_s` seconds, the quartiles `[q25, median, q75]` of SOC over the runs still
/// flying (a run counts while `t` is before its exit time); stops when no run is left.
pub fn soc_quantiles_by_time(result: &ClosedLoop, dt: f64, every_s: f64) -> Vec<(f64, [f64; 3])> {
    let Some(trajs) = &result.mc.trajectories else {
        return Vec::new();
    };
    let step = ((every_s / dt).round() as usize).max(1);
    let mut out = Vec::new();
    let mut t = 0;
    loop {
        let mut socs: Vec<f64> = result
            .mc
            .runs
            .iter()
            .zip(trajs)
            .filter(|(r, tr)| t < r.exit_time && 3 * t < tr.x.len())
            .map(|(_, tr)| tr.x[3 * t])
            .collect();
        if socs.is_empty() {
            break;
        }
        socs.sort_by(f64::total_cmp);
        let q = |f: f64| {
            let pos = f * (socs.len() - 1) as f64;
            let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
            socs[lo] + (socs[hi] - socs[lo]) * (pos - lo as f64)
        };
        out.push((t as f64 * dt, [q(0.25), q(0.5), q(0.75)]));
        t += step;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn small() -> Config {
        let mut cfg = Config::default();
        cfg.mission.repetitions = 1;
        cfg.grid = GridConfig {
            soc: AxisSpec::uniform(0.2, 0.8, 4),
            fuel_g: AxisSpec::uniform(2.0, 9.0, 3),
            p_fc: AxisSpec {
                points: Some(5),
                ..AxisSpec::default()
            },
            ..GridConfig::paper()
        };
        cfg
    }

    #[test]
    fn setup_uses_the_occupied_cells_only() {
        let s = Setup::build(&small()).unwrap();
        assert_eq!(s.cells.len(), s.chain.occupied_cells());
        assert_eq!(s.transitions.n_states(), s.cells.len());
        for &c in &s.cells {
            assert!(s.chain.cells()[c].count > 0);
        }
        let init = s.initial_distribution();
        assert_relative_eq!(init.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
        // Every mission sample falls in one of the solver's states, and the state's cell
        // contains the sample.
        let states = s.sample_states();
        assert_eq!(states.len(), s.mission.len());
        for (k, &i) in states.iter().enumerate() {
            let w = [s.mission.motor_power_w[k], s.mission.gamma_deg[k]];
            assert_eq!(s.chain.grid().cell_of_clamped(&w), Some(s.cells[i]));
        }
        assert_eq!(s.grid.n_nodes(), 4 * 3 * 5);
        assert_relative_eq!(s.grid.axes()[2].max(), 795.0, epsilon = 1e-9);
    }

    #[test]
    fn a_policy_flown_in_its_own_chain_as_another_is_the_closed_loop() {
        let (s, sol) = crate::export::tests::solved();
        let sim = SimulationConfig {
            runs: 8,
            max_steps: 3000,
            ..Default::default()
        };
        let x0 = [0.8, 6.0, 0.0];
        let own = closed_loop(&s.problem, &sol, x0, &s.initial_distribution(), &sim, true).unwrap();
        let flown = FlownChain::new(&Config::default(), &s.chain, &s.cells, &s.chain).unwrap();
        assert_eq!(flown.states, (0..s.cells.len()).collect::<Vec<_>>());
        let same = closed_loop_in(&s.problem, &sol, &flown, x0, &sim, true).unwrap();
        assert_eq!(same.exit_s, own.exit_s);
        assert_eq!(same.first_run, own.first_run);
    }

    #[test]
    fn a_policy_flown_in_another_chain_sees_the_cells_its_samples_fall_in() {
        let (s, sol) = crate::export::tests::solved();
        // The same mission counted on other cells (3 x 3 instead of 4 x 2), and a steeper
        // mission: the flown chain's states map to the solution's.
        for (power_bins, gamma_bins, scale) in [(3, 3, 1.0), (6, 2, 1.3)] {
            let mut cfg = Config::default();
            cfg.mission.repetitions = 1;
            cfg.mission.chain.power_bins = power_bins;
            cfg.mission.chain.gamma_bins = gamma_bins;
            let mut mission = s.mission.clone();
            for p in &mut mission.motor_power_w {
                *p *= scale;
            }
            let other = Setup::from_mission(&cfg, mission).unwrap();
            let flown = FlownChain::new(&cfg, &s.chain, &s.cells, &other.chain).unwrap();
            assert_eq!(flown.states.len(), other.cells.len());
            let expected = states_of_samples(&s.chain, &s.cells, flown.physics.operating_points());
            assert_eq!(flown.states, expected);
            assert!(flown.states.iter().all(|&i| i < s.cells.len()));
            let sim = SimulationConfig {
                runs: 5,
                max_steps: 3000,
                seed: 9,
                ..Default::default()
            };
            let a = closed_loop_in(&s.problem, &sol, &flown, [0.8, 6.0, 0.0], &sim, false).unwrap();
            let b = closed_loop_in(&s.problem, &sol, &flown, [0.8, 6.0, 0.0], &sim, false).unwrap();
            assert_eq!(a.exit_s, b.exit_s);
            assert_eq!(a.exit_s.len(), 5);
            assert!(a.exit_s.iter().all(|&t| t > 0.0));
        }
    }
}
