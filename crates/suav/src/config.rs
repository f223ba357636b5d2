//! The configuration file: everything a run needs, in one TOML document.
//!
//! `configs/paper.toml` holds the paper's setup with a comment on every field; parsing it
//! gives exactly [`Config::default`]. Unknown keys are rejected by the parser (it names the
//! key and the line); impossible values by [`Config::validate`] (it names the dotted key, the
//! value and the valid range).

use crate::experiment::{GridConfig, SimulationConfig, SolverConfig};
use crate::mission::MissionConfig;
use crate::params::SuavParams;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The paper's configuration file, with a comment on every field (symbol, meaning, unit,
/// source); what `suav config init` writes.
pub const PAPER_TOML: &str = include_str!("../../../configs/paper.toml");

/// A whole configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Model parameters (Table 3) and limits (Section 5.1).
    pub params: SuavParams,
    /// The Section 5.1 mission and the binning of its Markov chain.
    #[serde(default)]
    pub mission: MissionConfig,
    /// The state grid of the value iteration (Section 5.1).
    pub grid: GridConfig,
    /// Value iteration settings (Sections 4, 5.2).
    pub solver: SolverConfig,
    /// Closed-loop Monte Carlo settings (Section 5.3).
    pub simulation: SimulationConfig,
    /// The baseline strategies of `suav compare`.
    pub compare: crate::compare::CompareConfig,
}

impl Config {
    /// Parses a TOML document; `origin` names it in error messages (a path or `<string>`).
    /// The result is validated.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let cfg: Config = toml::from_str(text).map_err(|e| Error::Config {
            file: origin.to_string(),
            message: e.to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and parses a TOML file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Checks every value (see [`SuavParams::validate`] and [`MissionConfig::check`]).
    pub fn validate(&self) -> Result<()> {
        self.params.validate()?;
        self.mission.check()?;
        self.grid.check()?;
        self.solver.check()?;
        self.simulation.check()?;
        self.compare.check()?;
        self.check_consistency()
    }

    /// Checks that the sections agree: the chain's sampling interval is the model's time step,
    /// and the state grid covers the admissible set (a successor outside the grid would be
    /// given the value of the grid's edge).
    pub fn check_consistency(&self) -> Result<()> {
        let l = &self.params.limits;
        if (self.mission.time_step_s - l.time_step_s).abs() > 1e-12 * l.time_step_s {
            return Err(Error::InvalidParameter {
                name: "mission.time_step_s".into(),
                value: self.mission.time_step_s.to_string(),
                expected: format!(
                    "params.limits.time_step_s = {} (the chain's transitions are per model step)",
                    l.time_step_s
                ),
            });
        }
        let g = &self.grid;
        let covers = |name: &str, lo: f64, hi: f64, min: f64, max: f64| -> Result<()> {
            if lo > min + 1e-12 {
                return Err(Error::InvalidParameter {
                    name: format!("grid.{name}.min"),
                    value: lo.to_string(),
                    expected: format!("at most the admissible set's lower bound {min}"),
                });
            }
            if hi < max - 1e-12 {
                return Err(Error::InvalidParameter {
                    name: format!("grid.{name}.max"),
                    value: hi.to_string(),
                    expected: format!("at least the admissible set's upper bound {max}"),
                });
            }
            Ok(())
        };
        covers("soc", g.soc.min, g.soc.max, l.soc_min, l.soc_max)?;
        covers(
            "fuel_g",
            g.fuel_g.min,
            g.fuel_g.max,
            l.fuel_min_g,
            l.fuel_max_g,
        )?;
        if let Some(p) = g.p_fc_max_w {
            let need = crate::components::fuel_cell::max_load_power_w(&self.params.fuel_cell, 0.0);
            if p < need - 1e-9 {
                return Err(Error::InvalidParameter {
                    name: "grid.p_fc_max_w".into(),
                    value: p.to_string(),
                    expected: format!("at least P_FC,max(0) = {need} W (or unset)"),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_toml_is_exactly_the_defaults() {
        let cfg = Config::from_toml_str(PAPER_TOML, "configs/paper.toml").unwrap();
        assert_eq!(cfg, Config::default());
    }

    /// Every key of the default configuration appears in paper.toml with a comment line
    /// directly above it, so `suav config init` documents every field.
    #[test]
    fn paper_toml_comments_every_field() {
        let value = toml::Value::try_from(Config::default()).unwrap();
        let mut keys = Vec::new();
        collect_leaf_keys(&value, &mut keys);
        assert!(keys.len() > 40, "only {} keys", keys.len());
        let lines: Vec<&str> = PAPER_TOML.lines().collect();
        for key in keys {
            let pos = lines
                .iter()
                .position(|l| l.trim_start().starts_with(&format!("{key} =")))
                .unwrap_or_else(|| panic!("key `{key}` missing from paper.toml"));
            assert!(
                pos > 0 && lines[pos - 1].trim_start().starts_with('#'),
                "key `{key}` has no comment above it"
            );
        }
    }

    fn collect_leaf_keys(v: &toml::Value, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = v {
            for (k, v) in t {
                if v.is_table() {
                    collect_leaf_keys(v, out);
                } else {
                    out.push(k.clone());
                }
            }
        }
    }

    #[test]
    fn sections_must_agree() {
        let err = Config::from_toml_str("[grid.soc]\nmin = 0.3\nmax = 0.8\npoints = 6\n", "x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("grid.soc.min"), "{err}");
        let err = Config::from_toml_str("[mission]\ntime_step_s = 2.0\n", "x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("mission.time_step_s"), "{err}");
        let err = Config::from_toml_str("[grid]\np_fc_max_w = 500.0\n", "x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("grid.p_fc_max_w"), "{err}");
    }

    #[test]
    fn unknown_key_and_bad_value_are_named() {
        let err = Config::from_toml_str("[params.battery]\nn_cell = 3\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("x.toml") && err.contains("n_cell"), "{err}");
        let err = Config::from_toml_str("[params.airframe]\nmass_kg = -1.5\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("params.airframe.mass_kg") && err.contains("-1.5"),
            "{err}"
        );
    }
}
