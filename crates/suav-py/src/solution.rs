//! `suav.solve` and `suav.Solution`: value iteration of the endurance problem (paper Section
//! 4, eq. 31) on the assembled setup ([`suav::experiment::Setup`]), the value and policy as
//! arrays with their axes, the lookahead policy (eq. 33), the predicted flight time, and the
//! solution folder ([`suav::solution_dir`], the CLI's format both ways) and MAT-file
//! ([`suav::matfile`]).
//!
//! A solve runs on a worker thread with the GIL released; the calling thread waits for it,
//! passes the iteration records to the optional progress callback and checks for signals every
//! 20 ms. On Ctrl-C it raises a flag that the solver's observer reads after the iteration under
//! way, which ends the solve by unwinding it ([`interruptible`]); the call raises
//! `KeyboardInterrupt` and nothing is left half-written.

use crate::config::PyConfig;
use crate::convert::{broadcast_f64, shaped, to_py_value};
use crate::errors::IntoPy;
use crate::mission::{PyChain, PyMission};
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sdcoc::solver::{IterationRecord, Method, Observer, Precision, Report};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;
use suav::experiment::Setup;

/// The unwinding payload of a solve stopped by Ctrl-C.
struct Stopped;

/// What the worker tells the waiting thread.
enum Message {
    Record(IterationRecord),
    Done,
}

/// The observer of an interruptible solve: passes records on (when a progress callback wants
/// them) and stops the solve once the flag is raised.
pub struct Watch<'a> {
    stop: &'a AtomicBool,
    tx: Option<mpsc::Sender<Message>>,
}

impl Observer for Watch<'_> {
    fn observe(&mut self, record: &IterationRecord) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Message::Record(*record));
        }
        if self.stop.load(Ordering::Relaxed) {
            std::panic::resume_unwind(Box::new(Stopped));
        }
    }
}

/// Runs `f` (a solve, given the observer to pass to the solver) on a worker thread with the
/// GIL released, calling `progress(iteration, residual, seconds)` for each iteration, and
/// raising `KeyboardInterrupt` (the solve stopped after its current iteration) on Ctrl-C.
pub fn interruptible<R, F>(py: Python<'_>, progress: Option<&Bound<'_, PyAny>>, f: F) -> PyResult<R>
where
    R: Send,
    F: for<'w> FnOnce(&mut Watch<'w>) -> R + Send,
{
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Message>();
    let callback = progress.map(|p| p.clone().unbind());
    let wants_records = callback.is_some();
    let (outcome, failure) = py.detach(move || {
        let mut failure: Option<PyErr> = None;
        let outcome = std::thread::scope(|s| {
            let done = tx.clone();
            let stop_ref = &stop;
            let worker = s.spawn(move || {
                let mut watch = Watch {
                    stop: stop_ref,
                    tx: wants_records.then_some(tx),
                };
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(&mut watch)));
                drop(watch);
                let _ = done.send(Message::Done);
                r
            });
            loop {
                match rx.recv_timeout(Duration::from_millis(20)) {
                    Ok(Message::Done) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    Ok(Message::Record(r)) => {
                        if failure.is_none()
                            && let Some(cb) = &callback
                        {
                            Python::attach(|py| {
                                if let Err(e) = cb.call1(py, (r.iteration, r.residual, r.seconds)) {
                                    failure = Some(e);
                                    stop.store(true, Ordering::Relaxed);
                                }
                            });
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                }
                if failure.is_none() {
                    Python::attach(|py| {
                        if let Err(e) = py.check_signals() {
                            failure = Some(e);
                            stop.store(true, Ordering::Relaxed);
                        }
                    });
                }
            }
            worker.join()
        });
        (outcome, failure)
    });
    match outcome {
        Ok(Ok(r)) => match failure {
            // A signal that came after the last iteration: the result is complete, but the
            // user asked to stop.
            Some(e) => Err(e),
            None => Ok(r),
        },
        Ok(Err(payload)) | Err(payload) => {
            if payload.downcast_ref::<Stopped>().is_some()
                && let Some(e) = failure
            {
                return Err(e);
            }
            let what = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "a panic".into());
            Err(PyRuntimeError::new_err(format!("the solve failed: {what}")))
        }
    }
}

fn parse_method(s: &str) -> PyResult<Method> {
    match s {
        "fast" => Ok(Method::Fast),
        "reference" => Ok(Method::Reference),
        "gauss_seidel" | "gauss-seidel" | "gs" => Ok(Method::GaussSeidel),
        "policy_iteration" | "policy-iteration" | "pi" => Ok(Method::PolicyIteration),
        _ => Err(PyValueError::new_err(format!(
            "unknown method `{s}`: expected `fast`, `reference`, `gauss_seidel` or \
             `policy_iteration`"
        ))),
    }
}

fn parse_precision(s: &str) -> PyResult<Precision> {
    match s {
        "f64" => Ok(Precision::F64),
        "f32" => Ok(Precision::F32),
        _ => Err(PyValueError::new_err(format!(
            "unknown precision `{s}`: expected `f64` or `f32`"
        ))),
    }
}

/// Solves the endurance problem (as `suav solve`): builds the mission of `config` (or takes
/// `mission`), its chain and the grid, and runs value iteration with the configuration's
/// solver settings, overridden by the keywords given. `progress(iteration, residual,
/// seconds)` is called after each iteration. The GIL is released during the solve; Ctrl-C
/// stops it (`KeyboardInterrupt`).
#[pyfunction]
#[pyo3(signature = (config = None, *, mission = None, delta = None, method = None, epsilon = None, max_iterations = None, precision = None, gamma_zero = false, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn solve(
    py: Python<'_>,
    config: Option<PyRef<'_, PyConfig>>,
    mission: Option<PyRef<'_, PyMission>>,
    delta: Option<f64>,
    method: Option<&str>,
    epsilon: Option<f64>,
    max_iterations: Option<usize>,
    precision: Option<&str>,
    gamma_zero: bool,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PySolution> {
    let mut cfg = match (&config, &mission) {
        (Some(c), _) => c.inner.clone(),
        (None, Some(m)) => m.cfg.clone(),
        (None, None) => suav::Config::default(),
    };
    if let Some(d) = delta {
        cfg.solver.delta = d;
    }
    if let Some(e) = epsilon {
        cfg.solver.epsilon = e;
    }
    if let Some(m) = method {
        let m = parse_method(m)?;
        cfg.solver.method = m;
        cfg.solver.undiscounted_method = m;
    }
    if let Some(p) = precision {
        cfg.solver.precision = parse_precision(p)?;
    }
    if let Some(n) = max_iterations {
        cfg.solver.max_iterations = n;
    }
    if gamma_zero {
        cfg.mission.gamma_zero = true;
    }
    cfg.validate().py()?;
    let given = mission.map(|m| m.inner.clone());
    let setup = py
        .detach(|| match given {
            Some(m) => Setup::from_mission(&cfg, m),
            None => Setup::build(&cfg),
        })
        .py()?;
    let report = solve_setup(py, &cfg, &setup, progress)?;
    Ok(PySolution::new(cfg, setup, report))
}

/// Solves `setup` with the solver settings of `cfg` from `V_0 = 0`, interruptibly
/// ([`interruptible`]), through sdcoc's [`sdcoc::solver::Executor`] on [`Setup::instance`]
/// with certified bounds, as `suav solve` and the sweeps do.
pub fn solve_setup(
    py: Python<'_>,
    cfg: &suav::Config,
    setup: &Setup,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Report> {
    let scfg = cfg.solver.to_sdcoc();
    // Checked here, so a bad setting raises before the solve's thread starts.
    scfg.clone().check().py()?;
    // Refused, as by `suav solve`, when estimated beyond `solver.max_estimated_hours`.
    suav::limits::check_solve(setup, &cfg.solver).py()?;
    let instance = setup.instance().py()?;
    interruptible(py, progress, |watch| {
        sdcoc::solver::Executor::new(&instance, scfg)
            .observe(watch)
            .certified_bounds()
            .run()
    })?
    .py()
}

/// A solved endurance problem: the value and policy on the state grid, the settings and the
/// setup it was solved on, and what the solver certifies.
#[pyclass(name = "Solution", module = "suav")]
pub struct PySolution {
    /// The configuration it was solved with.
    pub cfg: suav::Config,
    /// The mission, chain, problem and grid.
    pub setup: Setup,
    /// The solver's report (the solution, bounds, work).
    pub report: Report,
    /// Why it is not verified (an unconverged solve, uncertified bounds); empty when it is.
    pub unverified: Vec<String>,
}

impl PySolution {
    /// A solution of `setup` with `cfg`.
    pub fn new(cfg: suav::Config, setup: Setup, report: Report) -> Self {
        let unverified = suav::solution_dir::unverified_reasons(&report);
        Self {
            cfg,
            setup,
            report,
            unverified,
        }
    }

    /// The solution proper.
    pub fn sol(&self) -> &sdcoc::Solution {
        &self.report.solution
    }

    /// The shape of the value: `[n_w, n_soc, n_fuel, n_p_fc]`.
    fn shape(&self) -> Vec<usize> {
        let mut s = vec![self.sol().chain.n_states()];
        s.extend(self.sol().grid.shape());
        s
    }

    fn start(&self, soc: f64, m: f64, p: f64) -> [f64; 3] {
        [soc, m, p]
    }
}

/// The names of the value's dimensions.
pub const DIMS: [&str; 4] = ["w", "soc", "m_fr_g", "p_fc_w"];

#[pymethods]
impl PySolution {
    /// `V(w, SOC, M_FR, P_FC)` on the grid, float64, shape (n_w, n_soc, n_fuel, n_p_fc)
    /// (`dims`, `coords`: `xarray.DataArray(s.value, dims=s.dims, coords=s.coords)`).
    #[getter]
    fn value<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        shaped(py, self.sol().value.clone(), &self.shape())
    }

    /// The greedy control index on the grid (into `controls`), int64, shape as `value`; -1
    /// where the state is inadmissible.
    #[getter]
    fn policy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let p = suav::matfile::policy_i64(self.sol());
        shaped(py, p, &self.shape())
    }

    /// The control of each policy index: the change of the fuel cell's power level (-1, 0,
    /// +1; paper eq. 24).
    #[getter]
    fn controls(&self) -> Vec<i8> {
        suav::problem::CONTROLS.to_vec()
    }

    /// The names of the value's dimensions: ("w", "soc", "m_fr_g", "p_fc_w").
    #[getter]
    fn dims(&self) -> (&'static str, &'static str, &'static str, &'static str) {
        (DIMS[0], DIMS[1], DIMS[2], DIMS[3])
    }

    /// The coordinates of each dimension: the disturbance state index, and the grid's nodes.
    #[getter]
    fn coords<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let n_w = self.sol().chain.n_states() as i64;
        d.set_item(DIMS[0], PyArray1::from_vec(py, (0..n_w).collect()))?;
        for (k, ax) in self.sol().grid.axes().iter().enumerate() {
            d.set_item(DIMS[k + 1], PyArray1::from_slice(py, ax.points()))?;
        }
        Ok(d)
    }

    /// The grid's axes: SOC [-], M_FR [g], P_FC [W], as three float64 arrays.
    #[getter]
    fn axes<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        self.sol()
            .grid
            .axes()
            .iter()
            .map(|a| PyArray1::from_slice(py, a.points()))
            .collect()
    }

    /// The operating point `(P_M [W], gamma [deg])` of each disturbance state, shape (n_w, 2).
    #[getter]
    fn operating_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pts = self.setup.problem.operating_points();
        let flat: Vec<f64> = pts.iter().flat_map(|o| [o.p_m_w, o.gamma_deg]).collect();
        shaped(py, flat, &[pts.len(), 2])
    }

    /// `max |V_n - V_(n-1)|` of each iteration.
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.sol().residuals)
    }

    /// The distribution simulated runs draw `w_0` from (the mission's occupancy), over the
    /// disturbance states.
    #[getter]
    fn initial_distribution<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.setup.initial_distribution())
    }

    /// What the solver reports: iterations, final residual, termination, seconds, work in
    /// sweeps, the stop tolerance, the certified bounds (None where not available), whether
    /// the solution is verified and why not, and the settings.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.sol();
        to_py_value(
            py,
            &serde_json::json!({
                "iterations": s.iterations,
                "final_residual": s.final_residual(),
                "termination": s.termination,
                "converged": s.termination == sdcoc::Termination::Converged,
                "seconds": s.seconds,
                "solve_seconds": self.report.solve_seconds,
                "sweeps": self.report.sweeps,
                "stop_tolerance": self.report.stop_tolerance,
                "bounds": self.report.bounds,
                "verified": self.unverified.is_empty(),
                "unverified": self.unverified,
                "delta": s.config.delta,
                "epsilon": s.config.epsilon,
                "method": s.config.method,
                "precision": s.config.precision,
            }),
        )
    }

    /// The configuration it was solved with.
    #[getter]
    fn config(&self) -> PyConfig {
        PyConfig {
            inner: self.cfg.clone(),
        }
    }

    /// The mission it was solved for.
    #[getter]
    fn mission(&self) -> PyMission {
        PyMission {
            inner: self.setup.mission.clone(),
            cfg: self.cfg.clone(),
        }
    }

    /// The mission's chain.
    #[getter]
    fn chain(&self) -> PyResult<PyChain> {
        PyChain::of(self.setup.chain.clone())
    }

    /// The predicted flight value from states `(soc, m_fr_g, p_fc_w)` (arrays broadcast
    /// together; default: the configuration's start), `V(x0, w0)` averaged over the `w_0`
    /// distribution, in seconds (for delta = 1, the expected exit time); as `suav simulate`
    /// prints it.
    #[pyo3(signature = (soc, m_fr_g = None, p_fc_w = None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        soc: &Bound<'py, PyAny>,
        m_fr_g: Option<&Bound<'py, PyAny>>,
        p_fc_w: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let sim = &self.cfg.simulation;
        let m = m_fr_g.map_or_else(
            || sim.m_fr0_g.into_pyobject(py).map(|x| x.into_any()),
            |x| Ok(x.clone()),
        )?;
        let p = p_fc_w.map_or_else(
            || sim.p_fc0_w.into_pyobject(py).map(|x| x.into_any()),
            |x| Ok(x.clone()),
        )?;
        let (shape, cols) = broadcast_f64(py, &[soc, &m, &p])?;
        let init = self.setup.initial_distribution();
        let out: Vec<f64> = py.detach(|| {
            (0..cols[0].len())
                .map(|k| {
                    suav::experiment::predicted_value_s(
                        &self.setup.problem,
                        self.sol(),
                        self.start(cols[0][k], cols[1][k], cols[2][k]),
                        &init,
                    )
                })
                .collect()
        });
        shaped(py, out, &shape)
    }

    /// The lookahead policy's control (-1, 0 or +1: the change of the fuel cell's power
    /// level) at states `(soc, m_fr_g, p_fc_w)` in disturbance states `w` (arrays broadcast
    /// together), int64.
    fn control<'py>(
        &self,
        py: Python<'py>,
        soc: &Bound<'py, PyAny>,
        m_fr_g: &Bound<'py, PyAny>,
        p_fc_w: &Bound<'py, PyAny>,
        w: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (shape, cols) = broadcast_f64(py, &[soc, m_fr_g, p_fc_w, w])?;
        let n_w = self.sol().chain.n_states();
        let mut ws = Vec::with_capacity(cols[3].len());
        for &x in &cols[3] {
            if !(x >= 0.0 && x.fract() == 0.0 && (x as usize) < n_w) {
                return Err(PyValueError::new_err(format!(
                    "w = {x}: expected a disturbance state index in 0..{n_w}"
                )));
            }
            ws.push(x as usize);
        }
        let policy = sdcoc::policy::Policy::from_solution(&self.setup.problem, self.sol()).py()?;
        let out: Vec<i64> = py.detach(|| {
            (0..ws.len())
                .map(|k| {
                    let u = policy.control(&[cols[0][k], cols[1][k], cols[2][k]], ws[k]);
                    i64::from(suav::problem::CONTROLS[u])
                })
                .collect()
        });
        shaped(py, out, &shape)
    }

    /// Saves the solution folder (as `suav solve --out`; read by `suav simulate --solution`
    /// and `Solution.load`). A folder holding another command's output, or files no run of
    /// suav wrote, is refused unless `force`.
    #[pyo3(signature = (path, force = false))]
    fn save(&self, py: Python<'_>, path: PathBuf, force: bool) -> PyResult<()> {
        py.detach(|| suav::solution_dir::save(&path, &self.cfg, &self.setup, &self.report, force))
            .py()
            .map(|_| ())
    }

    /// Loads a solution folder written by `suav solve` or `Solution.save` (its manifest and
    /// fingerprint checked).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let l = py.detach(|| suav::solution_dir::load_run(&path)).py()?;
        let mut s = Self::new(l.cfg, l.setup, l.report);
        s.unverified = l.manifest.unverified;
        Ok(s)
    }

    /// Writes a MATLAB MAT-file (v7): the value, policy, axes, chain and settings
    /// (`suav::matfile`; read back with `scipy.io.loadmat`).
    fn to_mat(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| suav::matfile::write_mat(&path, &self.setup, &self.report))
            .py()
    }

    fn __repr__(&self) -> String {
        let s = self.sol();
        format!(
            "Solution(delta={}, method={:?}, shape={:?}, iterations={}, residual={:.3e}, {:.2} s{})",
            s.config.delta,
            s.config.method,
            self.shape(),
            s.iterations,
            s.final_residual(),
            s.seconds,
            if self.unverified.is_empty() {
                String::new()
            } else {
                format!(", NOT verified: {}", self.unverified.join(", "))
            }
        )
    }
}
