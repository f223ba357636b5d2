//! The fingerprint of a solution, part by part ([`Fingerprint`]): see the parent module.

use super::{hex, sha256_hex};
use crate::SOLUTION_FOLDER_FORMAT;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// What a solution depends on, part by part: the SHA-256 of the parameters, of the grid's
/// nodes, of the chain the solver used, and of the solver settings that shape the result, with
/// the folder format.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// The folder format the solution was written in.
    pub folder_format: u64,
    /// SHA-256 of the parameters (`[params]`, as JSON).
    pub params: String,
    /// SHA-256 of the grid's nodes, axis by axis.
    pub grid: String,
    /// SHA-256 of the transition matrix over the solver's disturbance states.
    pub chain: String,
    /// SHA-256 of the solver settings ([`SolverPart`]).
    pub solver: String,
}

/// The solver settings that shape a solution (the iteration cap, threads and checkpoints do
/// not change the value it converges to, and are left out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverPart {
    /// Discount factor.
    pub delta: f64,
    /// Stopping tolerance.
    pub epsilon: f64,
    /// Interpolation between nodes.
    pub interpolation: sdcoc::Interpolation,
    /// Tolerance of the epsilon-optimal control set.
    pub policy_epsilon: f64,
    /// The method.
    pub method: sdcoc::solver::Method,
    /// The storage precision.
    pub precision: sdcoc::solver::Precision,
}

impl SolverPart {
    /// The part of `c` a solution depends on.
    pub fn of(c: &sdcoc::Config) -> Self {
        Self {
            delta: c.delta,
            epsilon: c.epsilon,
            interpolation: c.interpolation,
            policy_epsilon: c.policy_epsilon,
            method: c.method,
            precision: c.precision,
        }
    }
}

/// What `checkpoint.json` records beside a solve's checkpoint (`suav solve` with
/// `solver.checkpoint_every`): the fingerprint of the run that writes it, and its parameters
/// and solver settings (to name what differs when a resume is refused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointRecord {
    /// The fingerprint of the run that wrote the checkpoint.
    pub fingerprint: Fingerprint,
    /// Its parameters.
    pub params: crate::params::SuavParams,
    /// Its solver settings.
    pub solver: sdcoc::Config,
}

/// The name of each part of a [`Fingerprint`], in order.
pub const FINGERPRINT_PARTS: [&str; 5] = ["folder format", "parameters", "grid", "chain", "solver"];

impl Fingerprint {
    /// The fingerprint of a solution of the problem with these parameters, on this grid, with
    /// this chain and these solver settings.
    pub fn of(
        params: &crate::params::SuavParams,
        grid: &sdcoc::Grid,
        chain: &sdcoc::TransitionMatrix,
        solver: &sdcoc::Config,
    ) -> Self {
        let json = |v: serde_json::Result<Vec<u8>>| sha256_hex(&v.unwrap_or_default());
        let mut g = Sha256::new();
        for a in grid.axes() {
            g.update((a.len() as u64).to_le_bytes());
            for x in a.points() {
                g.update(x.to_le_bytes());
            }
        }
        let mut c = Sha256::new();
        for row in chain.rows() {
            c.update((row.len() as u64).to_le_bytes());
            for &(j, p) in row {
                c.update((j as u64).to_le_bytes());
                c.update(p.to_le_bytes());
            }
        }
        Self {
            folder_format: u64::from(SOLUTION_FOLDER_FORMAT),
            params: json(serde_json::to_vec(params)),
            grid: hex(&g.finalize()),
            chain: hex(&c.finalize()),
            solver: json(serde_json::to_vec(&SolverPart::of(solver))),
        }
    }

    /// The parts that differ between `self` and `other` ([`FINGERPRINT_PARTS`] names).
    pub fn differences(&self, other: &Self) -> Vec<&'static str> {
        let same = [
            self.folder_format == other.folder_format,
            self.params == other.params,
            self.grid == other.grid,
            self.chain == other.chain,
            self.solver == other.solver,
        ];
        FINGERPRINT_PARTS
            .iter()
            .zip(same)
            .filter(|(_, s)| !s)
            .map(|(n, _)| *n)
            .collect()
    }
}

/// The dotted keys at which two JSON documents differ, each with both values
/// (`params.battery.capacity_ah: 2.5 in the solution, 3 here`), `prefix` first; at most
/// `limit` of them.
pub fn differing_keys(
    prefix: &str,
    solution: &serde_json::Value,
    here: &serde_json::Value,
    limit: usize,
) -> Vec<String> {
    let mut out = Vec::new();
    diff_into(prefix, solution, here, &mut out, limit);
    out
}

fn diff_into(
    key: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
    out: &mut Vec<String>,
    limit: usize,
) {
    use serde_json::Value;
    if out.len() >= limit || a == b {
        return;
    }
    if let (Value::Object(x), Value::Object(y)) = (a, b) {
        let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
        for k in keys {
            let null = Value::Null;
            diff_into(
                &format!("{key}.{k}"),
                x.get(k).unwrap_or(&null),
                y.get(k).unwrap_or(&null),
                out,
                limit,
            );
        }
    } else {
        out.push(format!("{key}: {a} in the solution, {b} here"));
    }
}
