//! Settings of value iteration (paper Section 4: the discount factor `delta` of eq. 37 and the
//! termination criterion `max |V_n - V_{n-1}| <= epsilon`).

use crate::grid::Interpolation;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Which implementation of the Bellman operator to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Factored expectation, precomputed stencils, parallel over `w_i` (default).
    #[default]
    Fast,
    /// The paper's nested loops, literally (for each `x_k, w_i, u, j`: interpolate);
    /// single-threaded, for tests and benchmarks.
    Reference,
    /// Gauss-Seidel sweeps in drift order with the self-loop removed analytically
    /// ([`super::gauss_seidel`]); same fixed point, far fewer sweeps when the drift is slow
    /// (`delta = 1`). Each pass runs two fixed parts of a layer concurrently (up to two
    /// threads; results do not depend on the count). Its iterations are passes over one layer
    /// (the solution's `residuals` are the largest change of each pass, `epsilon` applies per
    /// layer); the Jacobi residual `max |T V - V|` of the result and certified bounds are in
    /// [`super::Report::bounds`]. At `delta = 1` it first checks that no state has infinite
    /// value ([`super::find_infinite_value`]).
    GaussSeidel,
    /// Modified policy iteration on the plan of Gauss-Seidel ([`super::policy_iteration`]):
    /// per layer along the drift, an improvement pass (max backup, self-loop removed, records
    /// the policy) and then evaluation passes of that one control per state until they change
    /// the value by a fraction of the improvement's change. Same fixed point, same stopping
    /// rule (`epsilon` on the change of an improvement pass, per layer), same checks and
    /// bounds as [`Method::GaussSeidel`]; cheaper passes, on two threads like it.
    PolicyIteration,
}

/// Why value iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// `max |V_n - V_{n-1}| <= epsilon`.
    Converged,
    /// The iteration cap was reached first: **not converged**.
    MaxIterations,
}

/// How plain value iteration ([`Method::Fast`]) stores `V` between sweeps.
///
/// With [`Precision::F32`] the two value arrays are `f32` (half the memory of `V`); every
/// backup is still computed in `f64` and rounded once when stored. An `f32` iterate cannot
/// settle to an `epsilon` below its own spacing (about `6e-8 |V|`: `4.9e-4` at the sUAV's
/// 6 000 steps), so the stopping rule becomes `max |V_n - V_{n-1}| <= max(epsilon, 2 ulp)`,
/// `ulp` the `f32` spacing at `max |V_n|`; [`super::Report::stop_tolerance`] says which was
/// applied. The solution is converted to `f64` (exactly) and its policy table and bounds are
/// computed in `f64`, so the certified bounds stay valid; the value is `f32`-accurate at best.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// `f64` storage (default).
    #[default]
    F64,
    /// `f32` storage, `f64` arithmetic; only with [`Method::Fast`].
    F32,
}

/// Value iteration settings. Every field has a default (`Config::default()`); validate with
/// [`Config::check`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Discount factor `delta` in `(0, 1]` (eq. 37). Default 1 (expected exit time).
    pub delta: f64,
    /// Termination tolerance `epsilon > 0` on `max |V_n - V_{n-1}|`. Default `1e-10` (the
    /// paper's).
    pub epsilon: f64,
    /// Iteration cap; reaching it ends with [`super::Termination::MaxIterations`].
    /// Default 100 000.
    pub max_iterations: usize,
    /// Interpolation of `V_{n-1}` between nodes. Default linear.
    pub interpolation: Interpolation,
    /// Tolerance of the epsilon-optimal control set used for the policy table and its
    /// tie-break (see [`crate::policy`]). Default `1e-9`.
    pub policy_epsilon: f64,
    /// Number of threads; `None` (default) uses rayon's global pool. Results do not depend
    /// on it.
    pub threads: Option<usize>,
    /// Write a checkpoint every this many iterations (plain value iteration), or at the first
    /// point after every this many passes where the layered methods' state is small (see
    /// [`super::Start::Checkpoint`]; for policy iteration before an improvement pass, so
    /// possibly later); 0 (default) disables checkpoints. Written atomically, after removing
    /// the temporaries of `checkpoint_path` that a killed run left.
    pub checkpoint_every: usize,
    /// The checkpoint file (required when `checkpoint_every > 0`). Default none.
    pub checkpoint_path: Option<PathBuf>,
    /// Bellman operator implementation. Default [`Method::Fast`].
    pub method: Method,
    /// Storage precision of `V` in plain value iteration. Default [`Precision::F64`].
    pub precision: Precision,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            delta: 1.0,
            epsilon: 1e-10,
            max_iterations: 100_000,
            interpolation: Interpolation::Linear,
            policy_epsilon: 1e-9,
            threads: None,
            checkpoint_every: 0,
            checkpoint_path: None,
            method: Method::Fast,
            precision: Precision::F64,
        }
    }
}

fn invalid(name: &str, value: impl ToString, reason: &str) -> Error {
    Error::InvalidParameter {
        name: name.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl Config {
    /// Validates the settings.
    ///
    /// ```
    /// use sdcoc::solver::Config;
    /// assert!(Config { delta: 1.5, ..Config::default() }.check().is_err());
    /// let c = Config { delta: 0.9, ..Config::default() }.check().unwrap();
    /// assert_eq!(c.delta(), 0.9);
    /// ```
    pub fn check(self) -> Result<CheckedConfig> {
        if !(self.delta > 0.0 && self.delta <= 1.0) {
            return Err(invalid("delta", self.delta, "must be in (0, 1]"));
        }
        if !(self.epsilon > 0.0 && self.epsilon.is_finite()) {
            return Err(invalid("epsilon", self.epsilon, "must be finite and > 0"));
        }
        if self.max_iterations == 0 {
            return Err(invalid("max_iterations", 0, "must be >= 1"));
        }
        if !(self.policy_epsilon >= 0.0 && self.policy_epsilon.is_finite()) {
            return Err(invalid(
                "policy_epsilon",
                self.policy_epsilon,
                "must be finite and >= 0",
            ));
        }
        if self.threads == Some(0) {
            return Err(invalid("threads", 0, "must be >= 1 (or unset)"));
        }
        if self.checkpoint_every > 0 && self.checkpoint_path.is_none() {
            return Err(invalid(
                "checkpoint_path",
                "none",
                "is required when checkpoint_every > 0",
            ));
        }
        if self.precision == Precision::F32 && self.method != Method::Fast {
            return Err(invalid(
                "precision",
                "f32",
                "is only available with method = fast (plain value iteration)",
            ));
        }
        Ok(CheckedConfig(self))
    }
}

/// A validated [`Config`].
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedConfig(Config);

impl CheckedConfig {
    /// The settings.
    pub fn config(&self) -> &Config {
        &self.0
    }
    /// The discount factor.
    pub fn delta(&self) -> f64 {
        self.0.delta
    }
    /// The termination tolerance.
    pub fn epsilon(&self) -> f64 {
        self.0.epsilon
    }
    /// The interpolation.
    pub fn interpolation(&self) -> Interpolation {
        self.0.interpolation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_settings() {
        for c in [
            Config {
                delta: 0.0,
                ..Config::default()
            },
            Config {
                epsilon: -1.0,
                ..Config::default()
            },
            Config {
                max_iterations: 0,
                ..Config::default()
            },
            Config {
                threads: Some(0),
                ..Config::default()
            },
            Config {
                checkpoint_every: 5,
                ..Config::default()
            },
            Config {
                policy_epsilon: f64::NAN,
                ..Config::default()
            },
            Config {
                precision: Precision::F32,
                method: Method::GaussSeidel,
                ..Config::default()
            },
        ] {
            assert!(c.check().is_err());
        }
        assert!(Config::default().check().is_ok());
    }

    #[test]
    fn serde_defaults() {
        let c: Config = serde_json::from_str(r#"{"delta": 0.95}"#).unwrap();
        assert_eq!(c.max_iterations, 100_000);
        assert!(serde_json::from_str::<Config>(r#"{"delt": 0.95}"#).is_err());
    }
}
