//! The paper's Section 5 protocol: its scenarios, discount factors and published numbers, the
//! typed results of a reproduction, and the runs that make them (the scenarios flown by a
//! policy, the rows of Table 2).
//!
//! Solving is left to the caller (a closure given a configuration), so that it can write its
//! solution folders and show progress; what the runs find is told to an [`Observer`]. Nothing
//! here prints. The summary of a reproduction ([`Summary`], `summary.json`) and of a
//! comparison ([`CompareDocument`], `compare.json`) are typed here, serialized as they are
//! and read back through the same types.

use crate::accuracy::AccuracyReport;
use crate::compare::{CompareDocument, CompareSettings, ScenarioComparison, StrategySummary};
use crate::experiment::{self, ClosedLoop, Setup};
use crate::grid::GridConfig;
use crate::problem::SuavProblem;
use crate::settings::{SimulationConfig, SolverConfig};
use crate::{Config, Error};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One of the paper's scenarios (Section 5.3): a start of the closed-loop flights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// I, II, II+ or III.
    pub name: &'static str,
    /// SOC_0.
    pub soc0: f64,
    /// A note on the scenario.
    pub note: &'static str,
    /// Whether the start can be flown at all (II as printed leaves the admissible set in its
    /// first second whatever the control, so every strategy "ties" at 1 s).
    pub flyable: bool,
}

/// The paper's scenarios, and "II+" (SOC_0 = 0.21): II as printed leaves the admissible set in
/// its first second whatever the control (paper-notes); II+ is the nearest start that can be
/// flown. All start from `M_FR,0` and `P_FC,0` of `[simulation]`.
pub const SCENARIOS: [Scenario; 4] = [
    Scenario {
        name: "I",
        soc0: 0.8,
        note: "SOC_0 = 0.8 (paper: 9890 s)",
        flyable: true,
    },
    Scenario {
        name: "II",
        soc0: 0.2,
        note: "SOC_0 = 0.2 as printed (paper: 6019 s): at SOC_min with P_FC,0 = 0 the battery \
               carries the whole motor power in the first step, so SOC falls below 0.2 at t = 1 \
               s whatever the control",
        flyable: false,
    },
    Scenario {
        name: "II+",
        soc0: 0.21,
        note: "SOC_0 = 0.21: the nearest start to scenario II that can be flown",
        flyable: true,
    },
    Scenario {
        name: "III",
        soc0: 0.6,
        note: "SOC_0 = 0.6 (paper: 8478 s)",
        flyable: true,
    },
];

/// The discount factors of the scenario policies: the paper's choice and delta = 1 (the exact
/// expected exit time).
pub const SCENARIO_DELTAS: [f64; 2] = [0.95, 1.0];

/// The discount factors of Table 2, and delta = 1.
pub const TABLE2_DELTAS: [f64; 6] = [0.99, 0.97, 0.95, 0.93, 0.91, 1.0];

/// Which column of a [`Table2Row`] a start of Table 2 fills.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table2Start {
    /// SOC_0 = 0.21, the flyable stand-in for the paper's 0.2.
    Low,
    /// SOC_0 = 0.2 as printed (it cannot be flown: every run ends at t = 1 s).
    LowAsPrinted,
    /// SOC_0 = 0.8.
    High,
}

/// The starts of Table 2, each with its SOC_0, in the order they are flown.
pub const TABLE2_STARTS: [(Table2Start, f64); 3] = [
    (Table2Start::Low, 0.21),
    (Table2Start::LowAsPrinted, 0.2),
    (Table2Start::High, 0.8),
];

/// Runs per scenario and per start of the default-grid part of a reproduction (the accuracy
/// criteria are stated for 200 runs).
pub const DEFAULT_GRID_RUNS: usize = 200;

/// The settings a quick reproduction changes: a coarser state grid (7 x 8 x 21 before any
/// grading; an axis given by its explicit nodes is kept) and 20 runs instead of 100.
pub fn quick(cfg: &mut Config) {
    cfg.grid.normalize().ok();
    let g = &mut cfg.grid;
    for (axis, points) in [(&mut g.soc, 7), (&mut g.fuel_g, 8), (&mut g.p_fc, 21)] {
        if axis.nodes.is_none() {
            axis.points = Some(points);
        }
    }
    cfg.simulation.runs = 20;
}

/// One row of the paper's Table 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperTable2Row {
    /// Discount factor.
    pub delta: f64,
    /// Value iterations.
    pub iterations: u64,
    /// Solve time [min].
    pub minutes: f64,
    /// Mean exit time from SOC_0 = 0.2 [s].
    pub exit_soc0_0_2_s: f64,
    /// Mean exit time from SOC_0 = 0.8 [s].
    pub exit_soc0_0_8_s: f64,
}

/// The paper's numbers (Sections 5.2-5.3, Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperNumbers {
    /// Mean exit time per scenario [s].
    pub scenarios_exit_s: BTreeMap<String, f64>,
    /// The discount factor of the scenarios' policy.
    pub scenario_delta: f64,
    /// The SOC the policies steer toward.
    pub turnpike_soc: f64,
    /// The mean motor power the exit times imply [W].
    pub implied_mean_motor_power_w: f64,
    /// How it is implied.
    pub implied_mean_motor_power_note: String,
    /// Table 2.
    pub table2: Vec<PaperTable2Row>,
    /// The paper's machine and implementation.
    pub machine: String,
}

/// The paper's numbers.
pub fn paper_numbers() -> PaperNumbers {
    let row = |delta, iterations, minutes, low, high| PaperTable2Row {
        delta,
        iterations,
        minutes,
        exit_soc0_0_2_s: low,
        exit_soc0_0_8_s: high,
    };
    PaperNumbers {
        scenarios_exit_s: [("I", 9890.0), ("II", 6019.0), ("III", 8478.0)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        scenario_delta: 0.95,
        turnpike_soc: 0.5,
        implied_mean_motor_power_w: 55.0,
        implied_mean_motor_power_note: "paper-notes: 0.2 of SOC (about 22 Wh) bought about \
                                        1400 s between scenarios"
            .to_string(),
        table2: vec![
            row(0.99, 2258, 830.02, 6358.44, 9742.99),
            row(0.97, 753, 100.69, 6276.18, 9716.86),
            row(0.95, 448, 58.27, 6221.37, 9640.24),
            row(0.93, 317, 39.22, 6186.50, 9610.22),
            row(0.91, 244, 30.55, 6159.65, 9602.55),
        ],
        machine: "i7-4710MQ, Cython".to_string(),
    }
}

/// One scenario's entry of a reproduction's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioEntry {
    /// I, II, II+ or III.
    pub name: String,
    /// SOC_0.
    pub soc0: f64,
    /// The policy's discount factor.
    pub delta: f64,
    /// Mean exit time [s].
    pub mean_exit_s: f64,
    /// 95% interval of the mean [s].
    pub ci95_s: [f64; 2],
    /// Sample standard deviation [s].
    pub std_exit_s: f64,
    /// For delta = 1: V(x0, w0) averaged over the w0 distribution [s]; null otherwise.
    pub predicted_exit_s: Option<f64>,
    /// Every 250 s, the median SOC over the runs still flying.
    pub soc_median_by_time: Vec<[f64; 2]>,
    /// Runs per exit cause.
    pub exit_causes: BTreeMap<String, usize>,
    /// Runs.
    pub runs: usize,
    /// Censored runs.
    pub censored: usize,
    /// A note on the scenario.
    pub note: String,
    /// Its folder, relative to the output folder.
    pub dir: String,
}

/// One row of Table 2 as reproduced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table2Row {
    /// Discount factor.
    pub delta: f64,
    /// Iterations to `epsilon`.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// Solve time [s].
    pub seconds: f64,
    /// The solution method (iterations of Gauss-Seidel and policy iteration are passes over
    /// one fuel layer, not comparable one to one with the paper's value iterations).
    pub method: sdcoc::solver::Method,
    /// Mean exit time from SOC_0 = 0.21 (the flyable stand-in for 0.2) [s].
    pub mean_exit_soc0_0_2_s: f64,
    /// Its 95% interval [s].
    pub ci95_soc0_0_2_s: [f64; 2],
    /// Mean exit time from SOC_0 = 0.2 as printed [s] (1 s: it cannot be flown).
    pub mean_exit_soc0_0_2_as_printed_s: f64,
    /// Mean exit time from SOC_0 = 0.8 [s].
    pub mean_exit_soc0_0_8_s: f64,
    /// Its 95% interval [s].
    pub ci95_soc0_0_8_s: [f64; 2],
}

/// One scenario flown by one policy: the start, the flights and the summary entry.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The scenario.
    pub scenario: Scenario,
    /// The start `(SOC_0, M_FR,0, P_FC,0)`.
    pub x0: [f64; 3],
    /// The closed-loop flights (with trajectories).
    pub result: ClosedLoop,
    /// V(x0, w0) averaged over the w0 distribution [s].
    pub predicted_s: f64,
    /// The summary entry.
    pub entry: ScenarioEntry,
}

/// What a reproduction's runs tell as they go (every method does nothing by default).
pub trait Observer {
    /// A scenario was flown.
    fn scenario(&mut self, _run: &ScenarioRun) {}
    /// A row of Table 2 is complete.
    fn table2_row(&mut self, _row: &Table2Row) {}
}

/// An [`Observer`] that ignores everything.
pub struct Silent;

impl Observer for Silent {}

/// The folder tag of a discount factor (`delta_0.95`).
pub fn tag(delta: f64) -> String {
    format!("delta_{delta}")
}

/// Flies every scenario of [`SCENARIOS`] with the policy `solution` (solved at `delta` with
/// the settings `cfg`) on `problem`, `w_0` drawn from `init`. Each entry's folder is
/// `scenarios/delta_<d>/<name>`.
pub fn scenarios(
    cfg: &Config,
    problem: &SuavProblem,
    solution: &sdcoc::Solution,
    init: &[f64],
    delta: f64,
    observer: &mut dyn Observer,
) -> crate::Result<Vec<ScenarioRun>> {
    let mut runs = Vec::new();
    for scenario in SCENARIOS {
        let x0 = [
            scenario.soc0,
            cfg.simulation.m_fr0_g,
            cfg.simulation.p_fc0_w,
        ];
        let result = experiment::closed_loop(problem, solution, x0, init, &cfg.simulation, true)?;
        let predicted_s = experiment::predicted_value_s(problem, solution, x0, init);
        let dir = format!("scenarios/{}/{}", tag(delta), scenario.name);
        let entry = scenario_entry(cfg, &scenario, delta, &result, predicted_s, dir);
        let run = ScenarioRun {
            scenario,
            x0,
            result,
            predicted_s,
            entry,
        };
        observer.scenario(&run);
        runs.push(run);
    }
    Ok(runs)
}

fn scenario_entry(
    cfg: &Config,
    scenario: &Scenario,
    delta: f64,
    r: &ClosedLoop,
    predicted: f64,
    dir: String,
) -> ScenarioEntry {
    let dt = cfg.params.limits.time_step_s;
    let mut causes = BTreeMap::new();
    for c in &r.exit_cause {
        *causes.entry(c.to_string()).or_insert(0) += 1;
    }
    ScenarioEntry {
        name: scenario.name.to_string(),
        soc0: scenario.soc0,
        delta,
        mean_exit_s: r.mean_exit_s,
        ci95_s: [r.ci95_s.0, r.ci95_s.1],
        std_exit_s: r.std_exit_s,
        predicted_exit_s: (delta == 1.0).then_some(predicted),
        soc_median_by_time: experiment::soc_median_by_time(r, dt, 250.0)
            .into_iter()
            .map(|(t, m)| [t, m])
            .collect(),
        exit_causes: causes,
        runs: r.exit_s.len(),
        censored: r.mc.n_censored,
        note: scenario.note.to_string(),
        dir,
    }
}

/// The level-flight configuration of Table 2 (`gamma = 0`): `cfg` with `mission.gamma_zero`.
pub fn table2_config(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    c.mission.gamma_zero = true;
    c
}

/// The configuration of Table 2's solve at `delta`: `cfg0` with that delta and, for
/// `delta < 1`, plain value iteration ([`sdcoc::solver::Method::Fast`]) whatever the
/// configuration's method, since the table's iteration counts are the paper's value
/// iterations (the default method, policy iteration, counts passes over a fuel layer). At
/// `delta = 1` (not in the paper's table) the configuration's undiscounted method is kept.
pub fn table2_delta_config(cfg0: &Config, delta: f64) -> Config {
    let mut c = cfg0.clone();
    c.solver.delta = delta;
    if delta < 1.0 {
        c.solver.method = sdcoc::solver::Method::Fast;
    }
    c
}

/// Table 2: for each delta of [`TABLE2_DELTAS`], `solve` is given the configuration of
/// [`table2_delta_config`] (`cfg0`, the level-flight one of [`table2_config`], with that delta
/// and plain value iteration below 1) and returns its solution on `setup0`; the policy is then
/// flown from the starts of [`TABLE2_STARTS`].
pub fn table2<E: From<Error>>(
    cfg0: &Config,
    setup0: &Setup,
    mut solve: impl FnMut(&Config) -> Result<sdcoc::Solution, E>,
    observer: &mut dyn Observer,
) -> Result<Vec<Table2Row>, E> {
    let init0 = setup0.initial_distribution();
    let mut rows = Vec::new();
    for delta in TABLE2_DELTAS {
        let c = table2_delta_config(cfg0, delta);
        let sol = solve(&c)?;
        let row = table2_row(&c, setup0, &sol, &init0)?;
        observer.table2_row(&row);
        rows.push(row);
    }
    Ok(rows)
}

/// One row of Table 2: the solve's figures and the flights of `sol` (solved with `cfg`) from
/// the starts of [`TABLE2_STARTS`].
pub fn table2_row(
    cfg: &Config,
    setup0: &Setup,
    sol: &sdcoc::Solution,
    init0: &[f64],
) -> crate::Result<Table2Row> {
    let mut row = Table2Row {
        delta: cfg.solver.delta,
        iterations: sol.iterations,
        converged: sol.termination == sdcoc::Termination::Converged,
        seconds: sol.seconds,
        method: sol.config.method,
        mean_exit_soc0_0_2_s: 0.0,
        ci95_soc0_0_2_s: [0.0; 2],
        mean_exit_soc0_0_2_as_printed_s: 0.0,
        mean_exit_soc0_0_8_s: 0.0,
        ci95_soc0_0_8_s: [0.0; 2],
    };
    for (start, soc0) in TABLE2_STARTS {
        let x0 = [soc0, cfg.simulation.m_fr0_g, cfg.simulation.p_fc0_w];
        let r = experiment::closed_loop(&setup0.problem, sol, x0, init0, &cfg.simulation, false)?;
        match start {
            Table2Start::Low => {
                row.mean_exit_soc0_0_2_s = r.mean_exit_s;
                row.ci95_soc0_0_2_s = [r.ci95_s.0, r.ci95_s.1];
            }
            Table2Start::LowAsPrinted => row.mean_exit_soc0_0_2_as_printed_s = r.mean_exit_s,
            Table2Start::High => {
                row.mean_exit_soc0_0_8_s = r.mean_exit_s;
                row.ci95_soc0_0_8_s = [r.ci95_s.0, r.ci95_s.1];
            }
        }
    }
    Ok(row)
}

/// The scenarios of `suav compare`: those of [`SCENARIOS`] that can be flown (II as printed
/// leaves `G` in its first second whatever the control, so every strategy "ties" at 1 s), from
/// `M_FR,0` and `P_FC,0` of `[simulation]`.
pub fn flyable_scenarios(cfg: &Config) -> Vec<crate::compare::Scenario> {
    SCENARIOS
        .iter()
        .filter(|s| s.flyable)
        .map(|s| crate::compare::Scenario {
            name: s.name.to_string(),
            x0: [s.soc0, cfg.simulation.m_fr0_g, cfg.simulation.p_fc0_w],
        })
        .collect()
}

/// Every strategy of `suav compare` on the same sequences of the flyable scenarios
/// ([`flyable_scenarios`]), with the clairvoyant bound: the SDCOC policies of `solutions`
/// (with their discount factors, in the order of the table), then the four baselines sized by
/// the mission's mean motor power; `grid_dp_runs` sequences also get the grid dynamic
/// programme.
pub fn comparison(
    cfg: &Config,
    setup: &Setup,
    solutions: &[(f64, &sdcoc::Solution)],
    grid_dp_runs: usize,
) -> crate::Result<CompareDocument> {
    let t0 = std::time::Instant::now();
    let mean_pm = setup.mission.summary().mean_motor_power_w;
    let contenders = crate::compare::contenders(&setup.problem, solutions, mean_pm, &cfg.compare)?;
    let scenarios = crate::compare::compare(
        &setup.problem,
        &setup.transitions,
        &setup.initial_distribution(),
        &contenders,
        &flyable_scenarios(cfg),
        &cfg.simulation,
        Some(crate::compare::GridDp {
            grid: &setup.grid,
            runs: grid_dp_runs,
        }),
    )?;
    let settings = CompareSettings {
        runs: cfg.simulation.runs,
        seed: cfg.simulation.seed,
        max_steps: cfg.simulation.max_steps,
        mean_motor_power_w: mean_pm,
        fc_ceiling_w: crate::strategies::ceiling_w(
            setup.problem.model(),
            setup.problem.operating_points(),
        ),
        compare: cfg.compare.clone(),
        grid: cfg.grid.clone(),
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok(CompareDocument {
        scenarios,
        settings,
    })
}

/// One solve of a reproduction's summary (`solves` of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveEntry {
    /// Discount factor.
    pub delta: f64,
    /// Iterations (passes over one fuel layer for Gauss-Seidel and policy iteration).
    pub iterations: usize,
    /// Solve time \[s\].
    pub seconds: f64,
    /// The last residual (the paper grid's solves).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_residual: Option<f64>,
    /// Whether it converged.
    pub converged: bool,
    /// The solution method.
    pub method: sdcoc::solver::Method,
    /// The certified relative gap of the bounds, when there are bounds.
    pub certified_rel_gap: Option<f64>,
    /// Grid nodes (the default grid's solves).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<usize>,
    /// Grid shape (the default grid's solves).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<Vec<usize>>,
    /// Its solution folder, relative to the output folder.
    pub dir: String,
}

impl SolveEntry {
    /// The entry of a solve at `delta` of the paper part (with its last residual), in `dir`.
    pub fn of(delta: f64, report: &sdcoc::solver::Report, dir: String) -> Self {
        let sol = &report.solution;
        Self {
            delta,
            iterations: sol.iterations,
            seconds: sol.seconds,
            final_residual: Some(sol.final_residual()),
            converged: sol.termination == sdcoc::Termination::Converged,
            method: sol.config.method,
            certified_rel_gap: report.bounds.map(|b| b.rel_gap),
            nodes: None,
            shape: None,
            dir,
        }
    }

    /// The entry of a solve at `delta` on another grid than the paper's (with the grid's
    /// nodes and shape instead of the last residual), in `dir`.
    pub fn on_grid(delta: f64, report: &sdcoc::solver::Report, dir: String) -> Self {
        let grid = &report.solution.grid;
        Self {
            final_residual: None,
            nodes: Some(grid.n_nodes()),
            shape: Some(grid.shape()),
            ..Self::of(delta, report, dir)
        }
    }
}

/// The mission of a reproduction (`mission` of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionEntry {
    /// Mean motor power \[W\].
    pub mean_motor_power_w: f64,
    /// Highest motor power \[W\].
    pub max_motor_power_w: f64,
    /// Duration \[s\].
    pub duration_s: f64,
    /// Distance flown \[m\].
    pub distance_m: f64,
    /// Lowest and highest climb angle \[deg\].
    pub gamma_range_deg: [f64; 2],
    /// Cells of the chain.
    pub chain_cells: usize,
    /// Cells the mission visits.
    pub occupied_cells: usize,
    /// Mean motor power of the level-flight mission of Table 2 \[W\].
    pub level_flight_mean_motor_power_w: f64,
    /// The chain's warnings.
    pub warnings: Vec<String>,
    /// The mission's sources.
    pub sources: Vec<String>,
    /// SHA-256 of the mission's samples.
    pub fingerprint_sha256: String,
}

impl MissionEntry {
    /// The entry of `setup`'s mission, with the level-flight mission of `setup0` and the
    /// chain's `warnings`.
    pub fn of(setup: &Setup, setup0: &Setup, warnings: Vec<String>) -> Self {
        let m = setup.mission.summary();
        Self {
            mean_motor_power_w: m.mean_motor_power_w,
            max_motor_power_w: m.max_motor_power_w,
            duration_s: m.duration_s,
            distance_m: m.distance_m,
            gamma_range_deg: [m.gamma_range_deg.0, m.gamma_range_deg.1],
            chain_cells: setup.chain.cells().len(),
            occupied_cells: setup.chain.occupied_cells(),
            level_flight_mean_motor_power_w: setup0.mission.summary().mean_motor_power_w,
            warnings,
            sources: setup.mission.sources(),
            fingerprint_sha256: setup.mission.fingerprint(),
        }
    }
}

/// One scenario of a comparison as a reproduction's summary holds it (without the runs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareScenarioEntry {
    /// The scenario.
    pub name: String,
    /// Its initial SOC.
    pub soc0: f64,
    /// Mean of the clairvoyant bound over the runs \[s\].
    pub mean_clairvoyant_s: f64,
    /// One row per strategy.
    pub strategies: Vec<StrategySummary>,
}

impl From<&ScenarioComparison> for CompareScenarioEntry {
    fn from(sc: &ScenarioComparison) -> Self {
        Self {
            name: sc.name.clone(),
            soc0: sc.soc0,
            mean_clairvoyant_s: sc.mean_clairvoyant_s,
            strategies: sc.strategies.clone(),
        }
    }
}

/// A comparison as a reproduction's summary holds it (`compare` of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareEntry {
    /// Its settings.
    pub settings: CompareSettings,
    /// Per scenario, the bound and the strategies' summaries.
    pub scenarios: Vec<CompareScenarioEntry>,
    /// Its folder, relative to the output folder.
    pub dir: String,
}

impl CompareEntry {
    /// The entry of `doc`, written into `dir`.
    pub fn of(doc: &CompareDocument, dir: &str) -> Self {
        Self {
            settings: doc.settings.clone(),
            scenarios: doc.scenarios.iter().map(Into::into).collect(),
            dir: dir.to_string(),
        }
    }
}

/// The default-grid part of a reproduction (`default_grid` of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DefaultGridSummary {
    /// The default grid.
    pub grid: GridConfig,
    /// Its description.
    pub description: String,
    /// Its policies.
    pub solves: Vec<SolveEntry>,
    /// The comparison on it.
    pub compare: CompareEntry,
    /// The accuracy of the predicted flight time on both grids.
    pub accuracy: AccuracyReport,
    /// The accuracy study's folder, relative to the output folder.
    pub accuracy_dir: String,
}

/// The settings of a reproduction (`settings` of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummarySettings {
    /// Whether it was a quick run ([`quick`]).
    pub quick: bool,
    /// The state grid of the paper part.
    pub grid: GridConfig,
    /// The solver settings.
    pub solver: SolverConfig,
    /// The simulation settings.
    pub simulation: SimulationConfig,
    /// How `w_0` is drawn.
    pub w0_distribution: String,
}

/// Where a reproduction came from (`provenance` of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The tool and its version.
    pub tool: String,
    /// The configuration file, or the paper's setup.
    pub config: String,
    /// The seed of the runs.
    pub seed: u64,
    /// The speed trace.
    pub speed_source: String,
    /// The elevation profile.
    pub elevation_source: String,
    /// Wall-clock time of the run \[s\].
    pub seconds: f64,
}

/// A reproduction's summary (`summary.json`): this run's numbers beside the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The tool's default grid, when the run's grid is not it.
    pub default_grid: Option<DefaultGridSummary>,
    /// The mission.
    pub mission: MissionEntry,
    /// The scenario policies.
    pub solves: Vec<SolveEntry>,
    /// The scenarios flown by each.
    pub scenarios: Vec<ScenarioEntry>,
    /// Table 2.
    pub table2: Vec<Table2Row>,
    /// The comparison of strategies.
    pub compare: CompareEntry,
    /// The paper's numbers.
    pub paper: PaperNumbers,
    /// The run's settings.
    pub settings: SummarySettings,
    /// Where it came from.
    pub provenance: Provenance,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_coarsens_the_grid_and_the_runs() {
        let mut cfg = Config::paper();
        quick(&mut cfg);
        assert_eq!(cfg.simulation.runs, 20);
        assert_eq!(cfg.grid.soc.points, Some(7));
    }

    /// Table 2's iteration counts are the paper's value iterations: below delta = 1 its solves
    /// run plain value iteration whatever the configuration's (default) method.
    #[test]
    fn table2_solves_by_plain_value_iteration() {
        use sdcoc::solver::Method;
        for base in [Config::paper(), Config::default()] {
            assert_eq!(base.solver.method, Method::PolicyIteration);
            let cfg0 = table2_config(&base);
            for delta in TABLE2_DELTAS {
                let c = table2_delta_config(&cfg0, delta);
                assert_eq!(c.solver.delta, delta);
                assert!(c.mission.gamma_zero);
                let want = if delta < 1.0 {
                    Method::Fast
                } else {
                    Method::PolicyIteration
                };
                assert_eq!(c.solver.to_sdcoc().method, want, "delta {delta}");
            }
        }
    }

    #[test]
    fn a_solve_entry_keeps_the_residual_on_the_paper_grid_and_the_shape_on_another() {
        use sdcoc::prelude::*;
        let walk = sdcoc::test_problems::RandomWalk::new(6).unwrap();
        let instance = Instance::new(walk, walk.grid(), walk.chain()).unwrap();
        let report = Executor::new(&instance, Config::default())
            .certified_bounds()
            .run()
            .unwrap();
        let paper = serde_json::to_value(SolveEntry::of(0.95, &report, "d".into())).unwrap();
        let other = serde_json::to_value(SolveEntry::on_grid(0.95, &report, "d".into())).unwrap();
        assert!(paper.get("final_residual").is_some() && paper.get("nodes").is_none());
        assert!(other.get("final_residual").is_none());
        assert_eq!(
            other["shape"],
            serde_json::json!(report.solution.grid.shape())
        );
        let back: SolveEntry = serde_json::from_value(other.clone()).unwrap();
        assert_eq!(serde_json::to_value(back).unwrap(), other);
    }

    #[test]
    fn the_paper_numbers_have_every_scenario_but_the_flyable_stand_in() {
        let p = paper_numbers();
        for s in SCENARIOS {
            assert_eq!(p.scenarios_exit_s.contains_key(s.name), s.name != "II+");
        }
        assert_eq!(p.table2.len(), TABLE2_DELTAS.len() - 1);
        let v = serde_json::to_value(&p).unwrap();
        assert_eq!(v["table2"][0]["iterations"], 2258);
    }
}
