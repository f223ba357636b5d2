//! `suav.simulate`, `suav.compare` and `suav.reproduce`: the lookahead policy flown in closed
//! loop on the continuous model (paper Section 5.3; [`suav::experiment::closed_loop`]), the
//! strategies on common disturbance sequences with the clairvoyant bound
//! ([`suav::compare::compare`]), and the paper's scenarios ([`suav::protocol::scenarios`]).
//! Each runs with the GIL released and returns typed results that convert to dicts and
//! numpy arrays.

use crate::config::PyConfig;
use crate::convert::to_py_value;
use crate::errors::IntoPy;
use crate::solution::{PySolution, solve_setup};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use suav::experiment::{self, ClosedLoop};

/// The closed-loop flights from one start: each run's exit time and cause, their summary, the
/// solver's prediction and the first run's trajectory.
#[pyclass(name = "Simulation", module = "suav")]
pub struct PySimulation {
    result: ClosedLoop,
    x0: [f64; 3],
    seed: u64,
    replay: bool,
    predicted: Option<f64>,
}

#[pymethods]
impl PySimulation {
    /// Each run's exit time [s], float64.
    #[getter]
    fn exit_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.result.exit_s)
    }

    /// Each run's exit cause (`soc_low`, `fuel_low`, ..., or `censored`).
    #[getter]
    fn exit_cause(&self) -> Vec<&'static str> {
        self.result.exit_cause.clone()
    }

    /// Mean exit time [s].
    #[getter]
    fn mean_exit_s(&self) -> f64 {
        self.result.mean_exit_s
    }

    /// Sample standard deviation of the exit time [s].
    #[getter]
    fn std_exit_s(&self) -> f64 {
        self.result.std_exit_s
    }

    /// The 95% confidence interval of the mean [s].
    #[getter]
    fn ci95_s(&self) -> (f64, f64) {
        self.result.ci95_s
    }

    /// Runs stopped at `simulation.max_steps`.
    #[getter]
    fn censored(&self) -> usize {
        self.result.mc.n_censored
    }

    /// The start (SOC, M_FR [g], P_FC [W]).
    #[getter]
    fn x0(&self) -> (f64, f64, f64) {
        (self.x0[0], self.x0[1], self.x0[2])
    }

    /// The solver's prediction from the start, V(x0, w0) over the w0 distribution [s] (None
    /// for a replay).
    #[getter]
    fn predicted_value_s(&self) -> Option<f64> {
        self.predicted
    }

    /// The first run's trajectory as a dict of 1-D arrays (t_s, soc, m_fr_g, p_fc_w, p_m_w,
    /// gamma_deg, p_b_w, split_fraction, u): `pandas.DataFrame(sim.trajectory)`.
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let rows = &self.result.first_run;
        let d = PyDict::new(py);
        let col =
            |f: fn(&experiment::TrajectoryRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
        for (name, f) in [
            ("t_s", (|r| r.t_s) as fn(&experiment::TrajectoryRow) -> f64),
            ("soc", |r| r.soc),
            ("m_fr_g", |r| r.m_fr_g),
            ("p_fc_w", |r| r.p_fc_w),
            ("p_m_w", |r| r.p_m_w),
            ("gamma_deg", |r| r.gamma_deg),
            ("p_b_w", |r| r.p_b_w),
            ("split_fraction", |r| r.split_fraction),
        ] {
            d.set_item(name, PyArray1::from_vec(py, col(f)))?;
        }
        let u: Vec<i64> = rows.iter().map(|r| i64::from(r.u)).collect();
        d.set_item("u", PyArray1::from_vec(py, u))?;
        Ok(d)
    }

    /// One record per run (`run`, `exit_s`, `cause`): `pandas.DataFrame(sim.records())`.
    fn records<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for (k, (t, c)) in self
            .result
            .exit_s
            .iter()
            .zip(&self.result.exit_cause)
            .enumerate()
        {
            let d = PyDict::new(py);
            d.set_item("run", k)?;
            d.set_item("exit_s", *t)?;
            d.set_item("cause", *c)?;
            l.append(d)?;
        }
        Ok(l)
    }

    /// The summary as `simulation.json` holds it (x0, runs, seed, mean, std, interval,
    /// censored, causes, prediction).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let r = &self.result;
        let mut causes = std::collections::BTreeMap::new();
        for c in &r.exit_cause {
            *causes.entry(*c).or_insert(0usize) += 1;
        }
        to_py_value(
            py,
            &serde_json::json!({
                "x0": {"soc": self.x0[0], "m_fr_g": self.x0[1], "p_fc_w": self.x0[2]},
                "replay": self.replay,
                "runs": r.exit_s.len(),
                "seed": self.seed,
                "mean_exit_s": r.mean_exit_s,
                "std_exit_s": r.std_exit_s,
                "ci95_s": [r.ci95_s.0, r.ci95_s.1],
                "censored": r.mc.n_censored,
                "exit_causes": causes,
                "predicted_value_s": self.predicted,
            }),
        )
    }

    fn __len__(&self) -> usize {
        self.result.exit_s.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation({} runs from {:?}: mean exit {:.1} s, 95% CI [{:.1}, {:.1}] s)",
            self.result.exit_s.len(),
            self.x0,
            self.result.mean_exit_s,
            self.result.ci95_s.0,
            self.result.ci95_s.1
        )
    }
}

/// Flies the lookahead policy of `solution` in closed loop (as `suav simulate`): `runs` runs
/// from `(soc0, m_fr0_g, p_fc0_w)` (defaults: the configuration's `[simulation]`), `w` drawn
/// from the chain with one ChaCha stream per run (seed `seed`), or with `replay` the mission's
/// own samples replayed (one deterministic run). The GIL is released while it flies.
#[pyfunction]
#[pyo3(signature = (solution, soc0 = 0.8, *, runs = None, seed = None, m_fr0_g = None, p_fc0_w = None, replay = false))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    solution: PyRef<'_, PySolution>,
    soc0: f64,
    runs: Option<usize>,
    seed: Option<u64>,
    m_fr0_g: Option<f64>,
    p_fc0_w: Option<f64>,
    replay: bool,
) -> PyResult<PySimulation> {
    let s = &*solution;
    let mut sim = s.cfg.simulation.clone();
    if let Some(r) = runs {
        sim.runs = r;
    }
    if let Some(v) = seed {
        sim.seed = v;
    }
    if let Some(m) = m_fr0_g {
        sim.m_fr0_g = m;
    }
    if let Some(p) = p_fc0_w {
        sim.p_fc0_w = p;
    }
    if !soc0.is_finite() {
        return Err(PyValueError::new_err(format!(
            "soc0 {soc0}: expected a finite number"
        )));
    }
    sim.check().py()?;
    let x0 = [soc0, sim.m_fr0_g, sim.p_fc0_w];
    suav::settings::check_start_state(&s.cfg.params, x0).py()?;
    let setup = &s.setup;
    let init = experiment::initial_distribution(&setup.chain, &setup.cells);
    let result = py
        .detach(|| {
            if replay {
                let seq = experiment::repeated_samples(&setup.mission_samples(), sim.max_steps);
                let states = experiment::states_of_samples(&setup.chain, &setup.cells, &seq);
                experiment::replay(&setup.problem, s.sol(), x0, &seq, &states)
            } else {
                experiment::closed_loop(&setup.problem, s.sol(), x0, &init, &sim, true)
            }
        })
        .py()?;
    let predicted =
        (!replay).then(|| experiment::predicted_value_s(&setup.problem, s.sol(), x0, &init));
    Ok(PySimulation {
        result,
        x0,
        seed: sim.seed,
        replay,
        predicted,
    })
}

/// Every strategy on the same disturbance sequences (as `suav compare`): the lookahead policy
/// of each solution (they must share one setup: solved from the same configuration's mission
/// and grid), the four baselines, and the clairvoyant bound, from the scenarios that can be
/// flown (I, II+, III). Returns one dict per scenario (the `scenarios` of `compare.json`).
#[pyfunction]
#[pyo3(signature = (solutions, *, runs = None, seed = None, grid_dp = 0))]
pub fn compare<'py>(
    py: Python<'py>,
    solutions: Vec<PyRef<'py, PySolution>>,
    runs: Option<usize>,
    seed: Option<u64>,
    grid_dp: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let Some(first) = solutions.first() else {
        return Err(PyValueError::new_err(
            "solutions: expected at least one Solution",
        ));
    };
    let base = &first.setup;
    for s in &solutions[1..] {
        if s.setup.transitions != base.transitions || s.setup.grid != base.grid {
            return Err(PyValueError::new_err(
                "solutions: every solution must be solved on the same mission, chain and grid",
            ));
        }
    }
    let mut cfg = first.cfg.clone();
    if let Some(r) = runs {
        cfg.simulation.runs = r;
    }
    if let Some(v) = seed {
        cfg.simulation.seed = v;
    }
    let sols: Vec<(f64, &sdcoc::Solution)> = solutions
        .iter()
        .map(|s| (s.sol().config.delta, s.sol()))
        .collect();
    let mean_pm = base.mission.summary().mean_motor_power_w;
    let result = py
        .detach(|| {
            let contenders =
                suav::compare::contenders(&base.problem, &sols, mean_pm, &cfg.compare)?;
            suav::compare::compare(
                &base.problem,
                &base.transitions,
                &base.initial_distribution(),
                &contenders,
                &suav::protocol::flyable_scenarios(&cfg),
                &cfg.simulation,
                Some(suav::compare::GridDp {
                    grid: &base.grid,
                    runs: grid_dp,
                }),
            )
        })
        .py()?;
    to_py_value(py, &result)
}

/// The paper's protocol (the scenario part of `suav reproduce`): for each discount factor of
/// `deltas`, solves the configuration's problem and flies the policy from scenarios I, II,
/// II+ and III. `quick` uses the coarse grid and 20 runs of `suav reproduce --quick`. With
/// `table2`, also the paper's Table 2 (level flight, the discount factors of
/// `suav::protocol::TABLE2_DELTAS`, each solve from V_0 = 0, flown from SOC_0 = 0.21, 0.2 and
/// 0.8), as `suav reproduce` computes it. Returns a dict with `scenarios` (the entries of
/// `summary.json`), `solutions` (the solves, by delta) and, with `table2`, `table2` (its rows).
/// Ctrl-C stops a solve (`KeyboardInterrupt`).
#[pyfunction]
#[pyo3(signature = (config = None, *, deltas = vec![0.95, 1.0], quick = false, table2 = false))]
pub fn reproduce<'py>(
    py: Python<'py>,
    config: Option<PyRef<'py, PyConfig>>,
    deltas: Vec<f64>,
    quick: bool,
    table2: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut cfg = config
        .map(|c| c.inner.clone())
        .unwrap_or_else(suav::Config::paper);
    if quick {
        suav::protocol::quick(&mut cfg);
    }
    cfg.validate().py()?;
    let setup = py.detach(|| experiment::Setup::build(&cfg)).py()?;
    let init = setup.initial_distribution();
    let entries = PyList::empty(py);
    let solutions = PyDict::new(py);
    for delta in deltas {
        let mut c = cfg.clone();
        c.solver.delta = delta;
        c.validate().py()?;
        let report = solve_setup(py, &c, &setup, None)?;
        let runs = py
            .detach(|| {
                suav::protocol::scenarios(
                    &c,
                    &setup.problem,
                    &report.solution,
                    &init,
                    delta,
                    &mut suav::protocol::Silent,
                )
            })
            .py()?;
        for r in &runs {
            entries.append(to_py_value(py, &r.entry)?)?;
        }
        solutions.set_item(delta, PySolution::new(c, setup.clone(), report))?;
    }
    let out = PyDict::new(py);
    out.set_item("scenarios", entries)?;
    out.set_item("solutions", solutions)?;
    if table2 {
        let c0 = suav::protocol::table2_config(&cfg);
        let setup0 = py.detach(|| experiment::Setup::build(&c0)).py()?;
        let rows = suav::protocol::table2(
            &c0,
            &setup0,
            |c| {
                solve_setup(py, c, &setup0, None)
                    .map(|r| r.solution)
                    .map_err(crate::errors::LibOrPy::Py)
            },
            &mut suav::protocol::Silent,
        )
        .map_err(PyErr::from)?;
        out.set_item("table2", to_py_value(py, &rows)?)?;
    }
    Ok(out)
}
