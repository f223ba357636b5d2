//! `refinement.json`, the record of a solve on an automatically refined grid (`suav solve
//! --adapt-grid`, [`sdcoc::refine::refine`]): the refinement's settings, one entry per solve,
//! why it stopped, the grid's shape before and after, and the seconds in all. A typed document
//! like `solve.json` ([`crate::solution_dir::SolveDocument`]), written with its keys in sorted
//! order ([`crate::solution_dir::json_bytes`]) and read back through the same type.

use crate::{Error, Result};
use sdcoc::refine::{RefineConfig, RefineRound, RefineStop, Refinement};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The name of the document in a solution folder.
pub const REFINEMENT_FILE: &str = "refinement.json";

/// The `refinement.json` document (its keys, in the sorted order they are written in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefinementDocument {
    /// The final grid's shape (points per axis), the solution's.
    pub final_shape: Vec<usize>,
    /// The configuration's grid's shape, the first solve's.
    pub initial_shape: Vec<usize>,
    /// One entry per solve, the initial one first ([`Refinement::rounds`]).
    pub rounds: Vec<RefineRound>,
    /// Seconds of the whole refinement, every solve included.
    pub seconds: f64,
    /// The refinement's settings.
    pub settings: RefineConfig,
    /// Why it stopped ([`Refinement::stop`]).
    pub stop: RefineStop,
}

impl RefinementDocument {
    /// The record of `refinement` run with `settings` from a grid of shape `initial_shape`,
    /// `seconds` in all.
    pub fn of(
        settings: &RefineConfig,
        refinement: &Refinement,
        initial_shape: Vec<usize>,
        seconds: f64,
    ) -> Self {
        Self {
            final_shape: refinement.report.solution.grid.shape(),
            initial_shape,
            rounds: refinement.rounds.clone(),
            seconds,
            settings: settings.clone(),
            stop: refinement.stop,
        }
    }

    /// The document's bytes as written (pretty JSON, keys sorted, no final newline).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        crate::solution_dir::json_bytes(self).map_err(|e| Error::Input {
            file: REFINEMENT_FILE.into(),
            line: None,
            reason: format!("serialising: {e}"),
        })
    }

    /// Reads a `refinement.json`, naming the file and what is wrong with it.
    pub fn read(path: &Path) -> Result<Self> {
        crate::experiment::read_document(path, "a refinement record")
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use sdcoc::refine::RefineStop;

    fn doc() -> RefinementDocument {
        RefinementDocument {
            final_shape: vec![5, 4, 3],
            initial_shape: vec![3, 4, 3],
            rounds: vec![RefineRound {
                shape: vec![3, 4, 3],
                n_nodes: 36,
                max_indicator: vec![12.5, 0.25, 0.0],
                inserted: vec![2, 0, 0],
                solve_seconds: 0.5,
                sweeps: 17.0,
            }],
            seconds: 1.25,
            settings: RefineConfig::default(),
            stop: RefineStop::MaxRounds,
        }
    }

    #[test]
    fn written_with_sorted_keys_and_read_back() {
        let d = doc();
        let bytes = d.to_bytes().unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        let keys: Vec<usize> = [
            "\"final_shape\"",
            "\"initial_shape\"",
            "\"rounds\"",
            "\"seconds\"",
            "\"settings\"",
            "\"stop\"",
        ]
        .iter()
        .map(|k| text.find(k).unwrap())
        .collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]), "{text}");
        let t = tempfile::tempdir().unwrap();
        let path = t.path().join(REFINEMENT_FILE);
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(RefinementDocument::read(&path).unwrap(), d);
        std::fs::write(&path, b"{\"rounds\": []}").unwrap();
        let e = RefinementDocument::read(&path).unwrap_err().to_string();
        assert!(e.contains(REFINEMENT_FILE), "{e}");
    }
}
