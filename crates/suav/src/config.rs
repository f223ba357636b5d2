//! The configuration file: everything a run needs, in one TOML document.
//!
//! `configs/paper.toml` holds the paper's exact setup with a comment on every field; parsing it
//! gives exactly [`Config::paper`]. The tool's own defaults ([`Config::default`], what every
//! command uses without `--config` and what `suav config init` writes, [`default_toml`]) are
//! the paper's setup with the SOC axis of the state grid graded toward `SOC_min`
//! ([`crate::grid`]; docs/accuracy.md gives the study that chose it). Unknown keys are
//! rejected by the parser (it names the key and the line); impossible values by
//! [`Config::validate`] (it names the dotted key, the value and the valid range).

use crate::grid::GridConfig;
use crate::mission::MissionConfig;
use crate::params::SuavParams;
use crate::settings::{SimulationConfig, SolverConfig};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The paper's configuration file, with a comment on every field (symbol, meaning, unit,
/// source): exactly [`Config::paper`].
pub const PAPER_TOML: &str = include_str!("../../../configs/paper.toml");

/// The `[grid.soc]` block of [`PAPER_TOML`] (replaced in [`default_toml`]).
const PAPER_SOC_BLOCK: &str = "[grid.soc]\n# lowest SOC grid value [-] (Section 5.1: SOC_min)\nmin = 0.2\n# highest SOC grid value [-] (Section 5.1: SOC_max)\nmax = 0.8\n# number of SOC grid points [-] (Section 5.1: step 0.05)\npoints = 13\n";

/// The tool's default SOC block: nine equally spaced points (step 0.075, where the paper has
/// 0.05) graded toward SOC_min (nine more nodes) and SOC_max (six).
const DEFAULT_SOC_BLOCK: &str = "[grid.soc]\n# lowest SOC grid value [-] (Section 5.1: SOC_min)\nmin = 0.2\n# highest SOC grid value [-] (Section 5.1: SOC_max)\nmax = 0.8\n# number of equally spaced SOC points before grading [-] (Section 5.1: step 0.05, 13 points; 9, a step of 0.075, measured as accurate with the grading, docs/accuracy.md)\npoints = 9\n# grading of the end cells, one table per end: steps first_step, first_step*growth, ... from the bound (docs/accuracy.md; the paper grid is uniform)\ngrade = [{ toward = \"min\", first_step = 0.0005, growth = 1.5 }, { toward = \"max\", first_step = 0.002, growth = 1.5 }]\n";

/// The paper's fuel axis block in [`PAPER_TOML`].
const PAPER_FUEL_BLOCK: &str = "[grid.fuel_g]\n# lowest hydrogen grid value [g] (Section 5.1: M_FR,min)\nmin = 2.0\n# highest hydrogen grid value [g] (Section 5.1: M_FR,max)\nmax = 9.0\n# number of hydrogen grid points [-] (Section 5.1: step 0.5 g)\npoints = 15\n";

/// The tool's default fuel axis block: five equally spaced points (step 1.75 g, where the paper
/// has 0.5 g) with the first cell graded toward M_FR,min (eleven more nodes).
const DEFAULT_FUEL_BLOCK: &str = "[grid.fuel_g]\n# lowest hydrogen grid value [g] (Section 5.1: M_FR,min)\nmin = 2.0\n# highest hydrogen grid value [g] (Section 5.1: M_FR,max)\nmax = 9.0\n# number of equally spaced hydrogen points before grading [-] (Section 5.1: step 0.5 g, 15 points; 5, a step of 1.75 g, measured as accurate with the grading, docs/accuracy.md)\npoints = 5\n# grading of the end cell toward M_FR,min (docs/accuracy.md; the paper grid is uniform)\ngrade = { toward = \"min\", first_step = 0.005, growth = 1.5 }\n";

/// The paper's `P_FC` point count in [`PAPER_TOML`].
const PAPER_P_FC_POINTS: &str =
    "# number of P_FC grid points [-] (paper-notes: the figures suggest 51)\npoints = 51\n";

/// The tool's default `P_FC` point count.
const DEFAULT_P_FC_POINTS: &str = "# number of P_FC grid points [-] (paper-notes: the figures suggest 51; 46, a step of 17.7 W, measured as accurate, docs/accuracy.md)\npoints = 46\n";

/// The documented default configuration that `suav config init` writes: [`PAPER_TOML`] with
/// the SOC axis graded toward `SOC_min` and `SOC_max`, the fuel axis toward `M_FR,min` and 46
/// `P_FC` points (parsing it gives
/// exactly [`Config::default`]).
pub fn default_toml() -> String {
    let head = "# sUAV stochastic drift counteraction: the paper's setup.\n";
    PAPER_TOML
        .replacen(
            head,
            "# sUAV stochastic drift counteraction: the tool's defaults, the paper's setup with the\n\
             # SOC grid graded toward both bounds, the fuel grid toward M_FR,min and 46 P_FC\n\
             # points (configs/paper.toml is the paper's exact grid).\n",
            1,
        )
        .replacen(PAPER_SOC_BLOCK, DEFAULT_SOC_BLOCK, 1)
        .replacen(PAPER_FUEL_BLOCK, DEFAULT_FUEL_BLOCK, 1)
        .replacen(PAPER_P_FC_POINTS, DEFAULT_P_FC_POINTS, 1)
}

/// The largest configuration file read \[bytes\]: 16 MiB (`configs/paper.toml` is 11 KiB; a
/// grid of 10 000 explicit nodes per axis is under 1 MiB).
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// The longest line of a parser's message quoted whole \[characters\]; longer ones are cut.
pub const MAX_EXCERPT_CHARS: usize = 240;

/// Reads a configuration file (or a sweep file, or a sweep's base configuration) as UTF-8
/// text, at most [`MAX_CONFIG_BYTES`].
pub(crate) fn read_config_text(path: &Path) -> Result<String> {
    use crate::mission::Stop;
    let file = std::fs::File::open(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let refused = |message: String| Error::Config {
        file: path.display().to_string(),
        message,
    };
    let bytes =
        crate::mission::read_limited_text(file, MAX_CONFIG_BYTES).map_err(|stop| match stop {
            Stop::TooLarge => refused(format!(
                "larger than the {} MiB a configuration file may have (reading stopped there); is \
             it the file you meant?",
                MAX_CONFIG_BYTES >> 20
            )),
            Stop::Nul(at) => refused(format!(
                "binary data (a NUL byte at offset {at}): a configuration file is TOML text"
            )),
            Stop::Io(source) => Error::Io {
                path: path.to_path_buf(),
                source,
            },
        })?;
    String::from_utf8(bytes).map_err(|e| {
        refused(format!(
            "not UTF-8 text (invalid byte at offset {}): a configuration file is TOML",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// The number of values (leaves) in a TOML value; an empty table or array counts none.
fn count_values(v: &toml::Value) -> usize {
    match v {
        toml::Value::Table(t) => t.values().map(count_values).sum(),
        toml::Value::Array(a) if a.is_empty() => 0,
        toml::Value::Array(a) => a.iter().map(count_values).sum::<usize>().max(1),
        _ => 1,
    }
}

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
    /// The sizing model (the mass following the battery and the hydrogen storage); absent by
    /// default: the mass is `params.airframe.mass_kg` ([`crate::sizing`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sizing: Option<crate::sizing::SizingConfig>,
}

impl Config {
    /// Parses a TOML document; `origin` names it in error messages (a path or `<string>`).
    /// The result is validated.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let mut cfg: Config = toml::from_str(text).map_err(|e| Error::Config {
            file: origin.to_string(),
            message: crate::error::truncate_lines(&e.to_string(), MAX_EXCERPT_CHARS),
        })?;
        cfg.grid.normalize()?;
        if let Some(sizing) = cfg.sizing.clone() {
            sizing.apply(&mut cfg)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// The paper's exact setup ([`PAPER_TOML`]): the defaults with the paper's uniform state
    /// grid ([`GridConfig::paper`]).
    pub fn paper() -> Self {
        Self {
            grid: GridConfig::paper(),
            ..Self::default()
        }
    }

    /// Reads and parses a TOML file; the mission sources' relative paths are taken relative
    /// to the file's folder ([`MissionConfig::resolve_paths`]).
    ///
    /// A file larger than [`MAX_CONFIG_BYTES`] is refused after reading that much (so
    /// `/dev/zero` is not read until memory runs out). [`Config::from_file_noted`] also says
    /// when the file sets nothing.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_file_noted(path).map(|(cfg, _)| cfg)
    }

    /// [`Config::from_file`], with the warnings about the file that do not stop it being
    /// used: a file that sets no value (empty, or only comments and empty tables) gives the
    /// defaults, and says so, since a user who meant to configure something would otherwise
    /// never know.
    pub fn from_file_noted(path: &Path) -> Result<(Self, Vec<String>)> {
        let text = read_config_text(path)?;
        let origin = path.display().to_string();
        let mut cfg = Self::from_toml_str(&text, &origin)?;
        let base = path.parent().unwrap_or(Path::new("."));
        cfg.mission.resolve_paths(base);
        let mut warnings = Vec::new();
        if let Ok(table) = toml::from_str::<toml::Table>(&text)
            && count_values(&toml::Value::Table(table)) == 0
        {
            warnings.push(format!(
                "{origin} sets no value ({}): every setting is the tool's default",
                if text.trim().is_empty() {
                    "the file is empty"
                } else {
                    "only comments or empty tables"
                }
            ));
        }
        Ok((cfg, warnings))
    }

    /// Checks every value (see [`SuavParams::validate`] and [`MissionConfig::check`]).
    pub fn validate(&self) -> Result<()> {
        if let Some(s) = &self.sizing {
            s.check()?;
        }
        self.params.validate()?;
        crate::components::fuel_cell::check_delivers_power(&self.params.fuel_cell)?;
        self.mission.check()?;
        self.grid.check(&self.params)?;
        self.solver.check()?;
        self.simulation.check()?;
        self.compare.check()?;
        self.check_consistency()
    }

    /// Checks that the sections agree: the chain's sampling interval is the model's time step,
    /// the state grid covers the admissible set (a successor outside the grid would be given
    /// the value of the grid's edge) without reaching further beyond it than it spans inside
    /// it, and the simulation's start (`simulation.m_fr0_g`, `p_fc0_w`) lies in it.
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
        let [soc, fuel, p_fc] = self.grid.axis_nodes(&self.params)?;
        let covers = |name: &str, nodes: &[f64], min: f64, max: f64| -> Result<()> {
            let (lo, hi) = (nodes[0], nodes[nodes.len() - 1]);
            if lo > min + 1e-12 {
                return Err(Error::InvalidParameter {
                    name: format!("grid.{name}"),
                    value: format!("lowest node {lo}"),
                    expected: format!("at most the admissible set's lower bound {min}"),
                });
            }
            if hi < max - 1e-12 {
                return Err(Error::InvalidParameter {
                    name: format!("grid.{name}"),
                    value: format!("highest node {hi}"),
                    expected: format!("at least the admissible set's upper bound {max}"),
                });
            }
            Ok(())
        };
        covers("soc", &soc, l.soc_min, l.soc_max)?;
        covers("fuel_g", &fuel, l.fuel_min_g, l.fuel_max_g)?;
        let need = crate::components::fuel_cell::max_load_power_w(&self.params.fuel_cell, 0.0);
        covers("p_fc", &p_fc, 0.0, need)?;
        within_reach("soc", &soc, l.soc_min, l.soc_max, "")?;
        within_reach("fuel_g", &fuel, l.fuel_min_g, l.fuel_max_g, " g")?;
        within_reach("p_fc", &p_fc, 0.0, need, " W (P_FC,max(0), eq. 26)")?;
        let s = &self.simulation;
        crate::settings::check_start_named(
            &self.params,
            [l.soc_min, s.m_fr0_g, s.p_fc0_w],
            [
                "params.limits.soc_min",
                "simulation.m_fr0_g",
                "simulation.p_fc0_w",
            ],
        )?;
        Ok(())
    }
}

/// Refuses an axis that reaches further beyond the admissible set `[lo, hi]` than it spans
/// inside it (`unit` names the bound's unit): nodes outside G are never admissible, so their
/// values are 0 by definition, and an axis such as `grid.p_fc_max_w = 1e9` (51 nodes 2e7 W
/// apart, one of them inside the stack's 795 W) leaves no node to tell the controls apart: the
/// fuel cell would be unusable.
fn within_reach(name: &str, nodes: &[f64], lo: f64, hi: f64, unit: &str) -> Result<()> {
    let (first, last) = (nodes[0], nodes[nodes.len() - 1]);
    let outside = (lo - first).max(0.0) + (last - hi).max(0.0);
    let inside = hi - lo;
    if outside <= inside {
        return Ok(());
    }
    let beyond = nodes.iter().filter(|&&x| x < lo || x > hi).count();
    Err(Error::InvalidParameter {
        name: format!("grid.{name}"),
        value: format!(
            "nodes from {} to {} ({beyond} of {} outside the admissible set)",
            crate::error::show(first),
            crate::error::show(last),
            nodes.len()
        ),
        expected: format!(
            "an axis over the admissible set [{}, {}]{unit}, reaching at most as far beyond it \
             as it spans inside it: nodes outside it are never reached and leave the states \
             inside it too few nodes",
            crate::error::show(lo),
            crate::error::show(hi)
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// configs/paper.toml is the paper's values (Table 3, Section 5.1), not whatever the
    /// defaults are: its grid is the paper's uniform one.
    #[test]
    fn paper_toml_is_the_papers_setup() {
        let cfg = Config::from_toml_str(PAPER_TOML, "configs/paper.toml").unwrap();
        assert_eq!(cfg, Config::paper());
        let g = cfg.grid.grid(&cfg.params).unwrap();
        // Section 5.1: SOC 0.2:0.05:0.8, M_FR 2:0.5:9 g; paper-notes: 51 P_FC points.
        assert_eq!(g.shape(), vec![13, 15, 51]);
        assert!((g.axes()[0].points()[1] - 0.25).abs() < 1e-15);
        assert!((g.axes()[1].points()[1] - 2.5).abs() < 1e-15);
        assert_eq!(cfg.params.limits.soc_min, 0.2);
        assert_eq!(cfg.solver.delta, 0.95);
        assert_eq!(cfg.solver.epsilon, 1e-10);
        assert_eq!(cfg.simulation.runs, 100);
    }

    #[test]
    fn default_toml_is_exactly_the_defaults() {
        let text = default_toml();
        assert_ne!(text, PAPER_TOML, "the SOC block was not replaced");
        assert!(
            text.contains(DEFAULT_FUEL_BLOCK),
            "the fuel block was not replaced"
        );
        let cfg = Config::from_toml_str(&text, "default").unwrap();
        assert_eq!(cfg, Config::default());
        assert_ne!(Config::default().grid, Config::paper().grid);
    }

    #[test]
    fn old_p_fc_keys_still_parse() {
        let cfg =
            Config::from_toml_str("[grid]\np_fc_points = 21\np_fc_max_w = 800.0\n", "old").unwrap();
        assert_eq!(cfg.grid.p_fc.points, Some(21));
        assert_eq!(cfg.grid.p_fc.max, Some(800.0));
        assert_eq!(cfg.grid.p_fc_points, None);
        let cfg = Config::from_toml_str("[grid.p_fc]\npoints = 21\n", "new").unwrap();
        assert_eq!(cfg.grid.grid(&cfg.params).unwrap().shape()[2], 21);
    }

    #[test]
    fn axis_forms_parse_and_are_checked() {
        let cfg = Config::from_toml_str(
            "[grid.soc]\nnodes = [0.2, 0.201, 0.21, 0.25, 0.5, 0.8]\n[grid.fuel_g]\nmin = 2.0\nmax = 9.0\npoints = 8\ngrade = { toward = \"min\", first_step = 0.05 }\n",
            "x",
        )
        .unwrap();
        let g = cfg.grid.grid(&cfg.params).unwrap();
        assert_eq!(g.shape()[0], 6);
        assert!(g.shape()[1] > 8);
        for (text, key) in [
            (
                "[grid.soc]\nnodes = [0.2, 0.5, 0.4, 0.8]\n",
                "grid.soc.nodes[2]",
            ),
            ("[grid.soc]\nnodes = [0.25, 0.5, 0.8]\n", "grid.soc"),
            ("[grid.soc]\nnodes = [0.2, 0.5, 0.7]\n", "grid.soc"),
            (
                "[grid.soc]\nnodes = [0.2, 0.8]\npoints = 4\n",
                "grid.soc.points",
            ),
            (
                "[grid.soc]\nmin = 0.2\nmax = 0.8\npoints = 4\ngrade = { toward = \"min\", first_step = 0.5 }\n",
                "grid.soc.grade.first_step",
            ),
            ("[grid.p_fc]\nnodes = [0.0, 400.0]\n", "grid.p_fc"),
            (
                "[grid.p_fc]\nnodes = [0.0, 800.0]\n[grid]\np_fc_points = 3\n",
                "grid",
            ),
        ] {
            let err = Config::from_toml_str(text, "x").unwrap_err().to_string();
            assert!(err.contains(key), "{text}: {err}");
        }
        let err = Config::from_toml_str(
            "[grid.soc]\ngrade = { toward = \"middle\", first_step = 0.01 }\n",
            "x",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("toward") || err.contains("middle"), "{err}");
    }

    /// Every key of the default configuration appears in paper.toml with a comment line
    /// directly above it, so `suav config init` documents every field.
    #[test]
    fn paper_and_default_toml_comment_every_field() {
        let default_text = default_toml();
        for (cfg, text) in [
            (Config::paper(), PAPER_TOML),
            (Config::default(), default_text.as_str()),
        ] {
            let value = toml::Value::try_from(cfg).unwrap();
            let mut keys = Vec::new();
            collect_leaf_keys(&value, &mut keys);
            assert!(keys.len() > 40, "only {} keys", keys.len());
            let lines: Vec<&str> = text.lines().collect();
            for key in keys {
                let pos = lines
                    .iter()
                    .position(|l| l.trim_start().starts_with(&format!("{key} =")))
                    .unwrap_or_else(|| panic!("key `{key}` missing"));
                assert!(
                    pos > 0 && lines[pos - 1].trim_start().starts_with('#'),
                    "key `{key}` has no comment above it"
                );
            }
        }
    }

    fn collect_leaf_keys(v: &toml::Value, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = v {
            for (k, v) in t {
                // `grade` is written as an inline table on one line.
                if v.is_table() && k != "grade" {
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
        assert!(err.contains("grid.soc") && err.contains("0.3"), "{err}");
        let err = Config::from_toml_str("[mission]\ntime_step_s = 2.0\n", "x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("mission.time_step_s"), "{err}");
        let err = Config::from_toml_str("[grid]\np_fc_max_w = 500.0\n", "x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("grid.p_fc") && err.contains("500"), "{err}");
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
