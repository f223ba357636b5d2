//! The settings of the solve and of the closed-loop simulation (`[solver]` and `[simulation]`
//! of the configuration file), with their checks.

use crate::params::SuavParams;
use crate::{Error, Result};
use sdcoc::Interpolation;
use sdcoc::solver::{Method, Precision};
use serde::{Deserialize, Serialize};
/// Settings of the value iteration (Section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverConfig {
    /// Discount factor `delta` in (0, 1]. Default 0.95 (the paper's choice, Section 5.2).
    pub delta: f64,
    /// Stop at `max |V_n - V_{n-1}| <= epsilon`. Default 1e-10 (Section 5.2).
    pub epsilon: f64,
    /// Iteration cap; reaching it is reported as not converged. Default 200000.
    pub max_iterations: usize,
    /// Method for `delta < 1`: `policy_iteration` (default; modified policy iteration along
    /// the drift, the fastest exact method measured, docs/performance.md), `fast` (plain value
    /// iteration with the factored expectation: the paper's iteration, whose iteration counts
    /// are Table 2's; [`crate::protocol::table2`] asks for it explicitly), `reference` (the
    /// paper's nested loops, literally) or `gauss_seidel`. All reach the same fixed point to
    /// their tolerance.
    pub method: Method,
    /// Method for `delta = 1`: `policy_iteration` (default; modified policy iteration along
    /// the drift, the fastest measured), `gauss_seidel` (sweeps along the drift with the
    /// self-loop removed), `fast` or `reference`.
    pub undiscounted_method: Method,
    /// Tolerance of the epsilon-optimal control set of the policy (Section 4). Default 1e-9.
    pub policy_epsilon: f64,
    /// Write a checkpoint every this many iterations (0: never). Default 0.
    pub checkpoint_every: usize,
    /// Storage of `V` between sweeps of plain value iteration: `f64` (default) or `f32`
    /// (half the memory of the value arrays; stops at `max(epsilon, 2 f32 ulp of max |V|)`,
    /// see [`sdcoc::solver::Precision`]). `f32` needs the method `fast` for the delta solved
    /// (set it explicitly: the default method is `policy_iteration`).
    pub precision: Precision,
    /// The longest a solve may be estimated to take, in hours (default
    /// [`crate::limits::DEFAULT_MAX_ESTIMATED_HOURS`]): a solve whose estimate
    /// ([`crate::limits::estimate_solve`]) is longer is refused before it starts, with the
    /// estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_estimated_hours: Option<f64>,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            delta: 0.95,
            epsilon: 1e-10,
            max_iterations: 200_000,
            method: Method::PolicyIteration,
            undiscounted_method: Method::PolicyIteration,
            policy_epsilon: 1e-9,
            checkpoint_every: 0,
            precision: Precision::F64,
            max_estimated_hours: None,
        }
    }
}

impl SolverConfig {
    /// The generic solver's settings.
    pub fn to_sdcoc(&self) -> sdcoc::solver::Config {
        sdcoc::solver::Config {
            delta: self.delta,
            epsilon: self.epsilon,
            max_iterations: self.max_iterations,
            interpolation: Interpolation::Linear,
            policy_epsilon: self.policy_epsilon,
            method: if self.delta == 1.0 {
                self.undiscounted_method
            } else {
                self.method
            },
            precision: self.precision,
            ..sdcoc::solver::Config::default()
        }
    }
}

/// Settings of the closed-loop Monte Carlo (Section 5.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationConfig {
    /// Runs per scenario. Default 100 (Section 5.2: "100 random simulations").
    pub runs: usize,
    /// Seed of the random streams (one ChaCha stream per run). Default 2021.
    pub seed: u64,
    /// Initial hydrogen `M_FR,0` \[g\]. Default 6 (Section 5.3).
    pub m_fr0_g: f64,
    /// Initial fuel cell power `P_FC,0` \[W\]. Default 0 (Section 5.3).
    pub p_fc0_w: f64,
    /// Runs still flying after this many steps are stopped and reported as censored.
    /// Default 100000.
    pub max_steps: usize,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            runs: 100,
            seed: 2021,
            m_fr0_g: 6.0,
            p_fc0_w: 0.0,
            max_steps: 100_000,
        }
    }
}

/// The most runs of a closed-loop Monte Carlo (`simulation.runs`).
pub const MAX_RUNS: usize = 1_000_000;
/// The most steps of one run (`simulation.max_steps`): 115 days at 1 s.
pub const MAX_STEPS: usize = 10_000_000;
/// The most steps over all runs, `runs x max_steps` (the default is 1e7): beyond it the
/// recorded trajectories of runs that all reach the cap would not fit in memory.
pub const MAX_RUN_STEPS: u64 = 1_000_000_000;
/// Bytes of a recorded trajectory per step (state, disturbance and control).
const TRAJECTORY_BYTES_PER_STEP: usize = 48;

/// An [`Error::InvalidParameter`] naming the dotted key, the value and what was expected.
pub(crate) fn bad(name: &str, value: impl ToString, expected: &str) -> Error {
    Error::InvalidParameter {
        name: name.to_string(),
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

impl SolverConfig {
    /// Checks the settings.
    pub fn check(&self) -> Result<()> {
        self.to_sdcoc().check().map_err(|e| match e {
            sdcoc::Error::InvalidParameter {
                name,
                value,
                reason,
            } => bad(&format!("solver.{name}"), value, &reason),
            other => Error::Solver(other),
        })?;
        if let Some(h) = self.max_estimated_hours
            && !(h.is_finite() && h > 0.0)
        {
            return Err(bad(
                "solver.max_estimated_hours",
                h,
                "a finite number of hours > 0",
            ));
        }
        Ok(())
    }
}

impl SimulationConfig {
    /// Checks the settings.
    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_RUNS).contains(&self.runs) {
            return Err(bad(
                "simulation.runs",
                self.runs,
                &format!("an integer in 1..={MAX_RUNS}"),
            ));
        }
        if !(1..=MAX_STEPS).contains(&self.max_steps) {
            return Err(bad(
                "simulation.max_steps",
                self.max_steps,
                &format!(
                    "an integer in 1..={MAX_STEPS} (each run's disturbance sequence of \
                     `suav compare` is drawn up front, 8 bytes a step)"
                ),
            ));
        }
        let steps = self.runs as f64 * self.max_steps as f64;
        if steps > MAX_RUN_STEPS as f64 {
            return Err(bad(
                "simulation.max_steps",
                self.max_steps,
                &format!(
                    "at most {MAX_RUN_STEPS} steps over all runs (simulation.runs = {} x \
                     simulation.max_steps = {steps:.3e}): a recorded trajectory takes about \
                     {TRAJECTORY_BYTES_PER_STEP} bytes a step, {:.0} GiB for runs that all reach \
                     the cap",
                    self.runs,
                    steps * TRAJECTORY_BYTES_PER_STEP as f64 / f64::from(1u32 << 30)
                ),
            ));
        }
        if !self.m_fr0_g.is_finite() {
            return Err(bad("simulation.m_fr0_g", self.m_fr0_g, "a finite number"));
        }
        if !self.p_fc0_w.is_finite() {
            return Err(bad("simulation.p_fc0_w", self.p_fc0_w, "a finite number"));
        }
        Ok(())
    }
}

/// The names [`check_start_state`] gives the start state's coordinates (the paper's
/// symbols).
pub const START_NAMES: [&str; 3] = ["SOC_0", "M_FR,0 [g]", "P_FC,0 [W]"];

/// Refuses a start state `x0 = [SOC, M_FR (g), P_FC (W)]` outside the admissible set `G`
/// (eq. 33): SOC in `[SOC_min, SOC_max]`, hydrogen in `[M_FR,min, M_FR,max]`, fuel cell load
/// in `[0, P_FC,max(0)]` (eq. 26; the largest bound over the climb angles). A flight from
/// outside G has left it before its first step: its exit time is 0 whatever the policy, so a
/// mean exit of 0 s would be reported as if it were an answer.
pub fn check_start_state(params: &SuavParams, x0: [f64; 3]) -> Result<()> {
    check_start_named(params, x0, START_NAMES)
}

/// [`check_start_state`] with the coordinates named `names` in the error (configuration keys
/// where they come from the file).
pub(crate) fn check_start_named(params: &SuavParams, x0: [f64; 3], names: [&str; 3]) -> Result<()> {
    let l = &params.limits;
    let p_max = crate::components::fuel_cell::max_load_power_w(&params.fuel_cell, 0.0);
    let bounds = [
        (l.soc_min, l.soc_max, "SOC in [SOC_min, SOC_max]", ""),
        (
            l.fuel_min_g,
            l.fuel_max_g,
            "hydrogen in [M_FR,min, M_FR,max]",
            " g",
        ),
        (0.0, p_max, "fuel cell load in [0, P_FC,max(0)]", " W"),
    ];
    for ((value, (lo, hi, what, unit)), name) in x0.into_iter().zip(bounds).zip(names) {
        if !(value.is_finite() && value >= lo && value <= hi) {
            return Err(bad(
                name,
                crate::error::show(value),
                &format!(
                    "a start inside the admissible set G, {what} = [{}, {}]{unit}: a flight \
                     from outside G has left it before its first step",
                    crate::error::show(lo),
                    crate::error::show(hi)
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undiscounted_solves_use_their_own_method() {
        let c = SolverConfig {
            delta: 1.0,
            ..SolverConfig::default()
        };
        assert_eq!(c.to_sdcoc().method, Method::PolicyIteration);
        let c = SolverConfig {
            method: Method::Fast,
            ..SolverConfig::default()
        };
        assert_eq!(c.to_sdcoc().method, Method::Fast);
    }

    /// The default is the fastest exact method at every delta (policy iteration,
    /// docs/performance.md), not plain value iteration.
    #[test]
    fn the_default_method_is_policy_iteration_for_every_delta() {
        for delta in [0.5, 0.9, 0.95, 0.99, 1.0] {
            let c = SolverConfig {
                delta,
                ..SolverConfig::default()
            };
            assert_eq!(
                c.to_sdcoc().method,
                Method::PolicyIteration,
                "delta {delta}"
            );
        }
    }

    #[test]
    fn f32_storage_is_passed_on_and_needs_plain_value_iteration() {
        let c = SolverConfig {
            precision: Precision::F32,
            ..SolverConfig::default()
        };
        // The default method (policy iteration) stores V in f64 only.
        let e = c.check().unwrap_err().to_string();
        assert!(e.contains("solver.precision"), "{e}");
        let c = SolverConfig {
            method: Method::Fast,
            ..c
        };
        assert_eq!(c.to_sdcoc().precision, Precision::F32);
        c.check().unwrap();
        // At delta = 1 the default method is policy iteration, which stores V in f64 only.
        let c = SolverConfig { delta: 1.0, ..c };
        let e = c.check().unwrap_err().to_string();
        assert!(e.contains("solver.precision"), "{e}");
    }
}
