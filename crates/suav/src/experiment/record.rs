//! What `simulation.json` records of a closed-loop run: the start, the mission flown and
//! the flights' summary ([`SimulationRecord`]), written by `suav simulate` and `suav
//! reproduce` and read back by the report.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The start of a flight as `simulation.json` records it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StartRecord {
    /// SOC_0.
    pub soc: f64,
    /// M_FR,0 \[g\].
    pub m_fr_g: f64,
    /// P_FC,0 \[W\].
    pub p_fc_w: f64,
}

impl From<[f64; 3]> for StartRecord {
    fn from(x0: [f64; 3]) -> Self {
        Self {
            soc: x0[0],
            m_fr_g: x0[1],
            p_fc_w: x0[2],
        }
    }
}

/// A mission flown instead of the solution's own (`suav simulate --mission`), as
/// `simulation.json` records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionFlown {
    /// Its folder.
    pub folder: String,
    /// SHA-256 of its samples.
    pub fingerprint_sha256: String,
    /// Whether its chain is the one the solution was computed for.
    pub same_chain: bool,
    /// Whether flying it in another chain was asked for (`--other-mission`).
    pub other_mission: bool,
}

/// `simulation.json`: the flights of one start, how they were flown and what the solution
/// predicted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationRecord {
    /// The tool that wrote it.
    pub tool: String,
    /// The start.
    pub x0: StartRecord,
    /// Whether the mission's samples were replayed (not drawn from the chain).
    pub replay: bool,
    /// Runs.
    pub runs: usize,
    /// Seed of the runs' streams.
    pub seed: u64,
    /// The policy's discount factor.
    pub delta: f64,
    /// Mean exit time \[s\].
    pub mean_exit_s: f64,
    /// Sample standard deviation \[s\].
    pub std_exit_s: f64,
    /// 95% interval of the mean \[s\].
    pub ci95_s: [f64; 2],
    /// Censored runs.
    pub censored: usize,
    /// Runs per exit cause.
    pub exit_causes: std::collections::BTreeMap<String, usize>,
    /// V(x0) over the w0 distribution \[s\] (none for a replay).
    pub predicted_value_s: Option<f64>,
    /// Whether the prediction is the expected exit time (delta = 1).
    pub predicted_is_exit_time: bool,
    /// The warnings said on the terminal.
    pub warnings: Vec<String>,
    /// Whether the solution flown is verified.
    pub solution_verified: bool,
    /// The solution's fingerprint.
    pub solution_fingerprint: Option<crate::output::Fingerprint>,
    /// The mission flown instead of the solution's own, if any.
    pub mission: Option<MissionFlown>,
    /// The controller flown: `in-memory` (the lookahead on the solver's value), or an
    /// exported evaluator (`table`, `table-vote`, `lookahead`; `suav simulate --policy`).
    #[serde(default = "in_memory")]
    pub policy: String,
    /// The prediction with its uncertainty from the chain's counts (robust lower bound and
    /// posterior spread, [`crate::robustness::prediction_uncertainty`]); `None` where it was
    /// not computed (a replay, `simulate` without `--uncertainty`, or a record written before
    /// it existed; then the key is left out, so such a file is as before), `unavailable` with
    /// the reason where the chain has no counts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prediction_uncertainty: Option<crate::robustness::PredictionUncertainty>,
}

/// The controller of a [`SimulationRecord`] written before it recorded one.
fn in_memory() -> String {
    "in-memory".into()
}

impl SimulationRecord {
    /// Reads a `simulation.json`.
    pub fn read(path: &std::path::Path) -> Result<Self> {
        read_document(path, "a simulation.json")
    }
}

/// Reads the JSON document at `path` as a `T`; an error names the file and, where it does not
/// read as one, says it is not `what` (`a simulation.json`).
pub(crate) fn read_document<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    what: &str,
) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| Error::Input {
        file: path.to_path_buf(),
        line: None,
        reason: format!("not {what}: {e}"),
    })
}
