//! The sweep file (TOML): a base configuration, fixed settings, the axes, the design, the
//! scenarios to fly, the runs per point and the outputs to keep (docs/sweep.md).
//!
//! ```toml
//! base = "../configs/small.toml"     # relative to this file; absent: the tool's defaults
//! runs = 20                          # runs per scenario and point (simulation.runs)
//! seeds = "common"                   # or "per_point"
//! outputs = ["mean_exit", "ci95", "predicted", "soc_at_exit", "exit_causes", "solve_seconds", "grid_states"]
//!
//! [set]                              # the same for every point, by dotted key
//! "solver.delta" = 1.0
//!
//! [design]
//! kind = "factorial"                 # or "latin_hypercube" / "sobol", with points and seed
//!
//! [[axis]]
//! key = "sizing.battery_capacity_ah"
//! values = [2.0, 3.0, 4.0]           # or linear = { from, to, steps }, log = { from, to, steps }
//!
//! [[scenario]]
//! name = "I"
//! soc0 = 0.8                         # m_fr0_g, p_fc0_w: default the point's [simulation]
//! ```

use super::SweepError;
use super::design;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base configuration file, relative to the sweep file (absent: the tool's defaults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<String>,
    /// Settings given to every point, by dotted key (applied before the axes).
    #[serde(default)]
    pub set: toml::Table,
    /// Closed-loop runs per scenario and point (sets `simulation.runs`; absent: the base's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs: Option<usize>,
    /// Random streams: `common` (every point flies the base's `simulation.seed`: common random
    /// numbers, the fairest comparison of designs) or `per_point` (a seed of its own per point,
    /// derived from the base seed and the point's index).
    #[serde(default)]
    pub seeds: Seeds,
    /// Which output groups the table keeps (default all, see [`OUTPUTS`]).
    #[serde(default = "all_outputs")]
    pub outputs: Vec<String>,
    /// The design.
    #[serde(default)]
    pub design: Design,
    /// The axes.
    #[serde(default, rename = "axis")]
    pub axes: Vec<AxisSpec>,
    /// The starts flown at every point (default: the paper's flyable scenarios I, II+, III).
    #[serde(default = "default_scenarios", rename = "scenario")]
    pub scenarios: Vec<ScenarioSpec>,
}

/// The output groups of the table: mean exit time, its 95% interval, the predicted value, the
/// SOC left at exit, the exit causes, the solve's seconds and iterations, the grid's states.
pub const OUTPUTS: [&str; 7] = [
    "mean_exit",
    "ci95",
    "predicted",
    "soc_at_exit",
    "exit_causes",
    "solve_seconds",
    "grid_states",
];

fn all_outputs() -> Vec<String> {
    OUTPUTS.iter().map(|s| s.to_string()).collect()
}

/// How the points' random streams are seeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Seeds {
    /// Every point flies the base's seed.
    #[default]
    Common,
    /// A seed of its own per point.
    PerPoint,
}

/// The design of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Design {
    /// The kind.
    #[serde(default)]
    pub kind: DesignKind,
    /// Points of a space-filling design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
    /// Seed of a space-filling design (default 0).
    #[serde(default)]
    pub seed: u64,
}

/// The kinds of design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesignKind {
    /// Every combination of the axes' values.
    #[default]
    Factorial,
    /// A Latin hypercube of `points` points.
    LatinHypercube,
    /// The first `points` points of a shifted Sobol sequence.
    Sobol,
}

/// A range of values: `steps` values from `from` to `to` (both included).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: toml::Value,
    /// Last value.
    pub to: toml::Value,
    /// Number of values (factorial designs; space-filling designs sample the whole range).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<usize>,
}

/// One axis: a configuration key and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// The dotted configuration key (`sizing.hydrogen_load_g`, `solver.delta`, ...).
    pub key: String,
    /// A list of values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<toml::Value>>,
    /// A linear range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear: Option<Range>,
    /// A logarithmic range (both ends positive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<Range>,
}

/// A start flown at every point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Its name (a column prefix of the table).
    pub name: String,
    /// `SOC_0`.
    pub soc0: f64,
    /// `M_FR,0` \[g\] (default: the point's `simulation.m_fr0_g`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_fr0_g: Option<f64>,
    /// `P_FC,0` \[W\] (default: the point's `simulation.p_fc0_w`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_fc0_w: Option<f64>,
}

fn default_scenarios() -> Vec<ScenarioSpec> {
    crate::protocol::SCENARIOS
        .iter()
        .filter(|s| s.flyable)
        .map(|s| ScenarioSpec {
            name: s.name.to_string(),
            soc0: s.soc0,
            m_fr0_g: None,
            p_fc0_w: None,
        })
        .collect()
}

/// The most points a sweep may have.
pub const MAX_POINTS: usize = 10_000_000;

fn spec_err(file: &str, message: String) -> SweepError {
    SweepError::Spec {
        file: file.to_string(),
        message,
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

impl AxisSpec {
    /// The range of a range axis and whether it is logarithmic.
    fn range(&self) -> Option<(&Range, bool)> {
        self.linear
            .as_ref()
            .map(|r| (r, false))
            .or(self.log.as_ref().map(|r| (r, true)))
    }

    /// Checks the axis (`file` names the sweep file in messages).
    fn check(&self, file: &str, kind: DesignKind) -> Result<(), SweepError> {
        let given = [
            self.values.is_some(),
            self.linear.is_some(),
            self.log.is_some(),
        ];
        if given.iter().filter(|&&g| g).count() != 1 {
            return Err(spec_err(
                file,
                format!(
                    "axis `{}`: give exactly one of `values`, `linear` or `log`",
                    self.key
                ),
            ));
        }
        if let Some(v) = &self.values
            && v.is_empty()
        {
            return Err(spec_err(
                file,
                format!("axis `{}`: `values` is empty", self.key),
            ));
        }
        if let Some((r, log)) = self.range() {
            let (Some(a), Some(b)) = (number(&r.from), number(&r.to)) else {
                return Err(spec_err(
                    file,
                    format!("axis `{}`: `from` and `to` must be numbers", self.key),
                ));
            };
            if !(a.is_finite() && b.is_finite()) || (log && !(a > 0.0 && b > 0.0)) {
                return Err(spec_err(
                    file,
                    format!(
                        "axis `{}`: from = {a}, to = {b}: expected finite numbers{}",
                        self.key,
                        if log { ", both positive (log)" } else { "" }
                    ),
                ));
            }
            if kind == DesignKind::Factorial && r.steps.is_none_or(|s| s < 1) {
                return Err(spec_err(
                    file,
                    format!(
                        "axis `{}`: a factorial design needs `steps` (at least 1) on a range",
                        self.key
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The value at `u` in `[0, 1]` of a range (rounded when both ends are integers).
    fn at(&self, u: f64) -> toml::Value {
        let Some((r, log)) = self.range() else {
            let v = self.values.as_deref().unwrap_or_default();
            let k = ((u * v.len() as f64) as usize).min(v.len().saturating_sub(1));
            return v.get(k).cloned().unwrap_or(toml::Value::Boolean(false));
        };
        let (a, b) = (number(&r.from).unwrap_or(0.0), number(&r.to).unwrap_or(0.0));
        let x = if log {
            (a.ln() + u * (b.ln() - a.ln())).exp()
        } else {
            a + u * (b - a)
        };
        if r.from.is_integer() && r.to.is_integer() {
            toml::Value::Integer(x.round() as i64)
        } else {
            toml::Value::Float(x)
        }
    }

    /// The values of the axis in a factorial design.
    pub fn levels(&self) -> Vec<toml::Value> {
        if let Some(v) = &self.values {
            return v.clone();
        }
        let Some((r, _)) = self.range() else {
            return Vec::new();
        };
        let n = r.steps.unwrap_or(1).max(1);
        (0..n)
            .map(|k| {
                if k + 1 == n && n > 1 {
                    // The end exactly as written.
                    self.at(1.0)
                } else {
                    self.at(if n == 1 {
                        0.0
                    } else {
                        k as f64 / (n - 1) as f64
                    })
                }
            })
            .collect()
    }
}

impl SweepSpec {
    /// Parses and checks a sweep file's text (`file` names it in messages).
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, SweepError> {
        let spec: SweepSpec = toml::from_str(text).map_err(|e| {
            spec_err(
                file,
                crate::error::truncate_lines(&e.to_string(), crate::config::MAX_EXCERPT_CHARS),
            )
        })?;
        spec.check(file)?;
        Ok(spec)
    }

    /// Reads a sweep file.
    pub fn from_file(path: &Path) -> Result<Self, SweepError> {
        let text = crate::config::read_config_text(path)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Checks everything that does not need the configuration.
    pub fn check(&self, file: &str) -> Result<(), SweepError> {
        if self.axes.is_empty() {
            return Err(spec_err(
                file,
                "no [[axis]]: a sweep needs at least one".into(),
            ));
        }
        let mut keys: Vec<&str> = self.axes.iter().map(|a| a.key.as_str()).collect();
        keys.sort_unstable();
        if let Some(w) = keys.windows(2).find(|w| w[0] == w[1]) {
            return Err(spec_err(file, format!("axis `{}` given twice", w[0])));
        }
        for a in &self.axes {
            a.check(file, self.design.kind)?;
            if self.set.contains_key(&a.key) {
                return Err(spec_err(
                    file,
                    format!("`{}` is both an axis and in [set]", a.key),
                ));
            }
        }
        for o in &self.outputs {
            if !OUTPUTS.contains(&o.as_str()) {
                return Err(spec_err(
                    file,
                    format!(
                        "unknown output `{o}`: expected one of {}",
                        OUTPUTS.join(", ")
                    ),
                ));
            }
        }
        if self.scenarios.is_empty() {
            return Err(spec_err(file, "no [[scenario]] to fly".into()));
        }
        let mut names: Vec<&str> = self.scenarios.iter().map(|s| s.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(spec_err(file, format!("scenario `{}` given twice", w[0])));
        }
        if self.runs == Some(0) {
            return Err(spec_err(file, "runs = 0: expected at least 1".into()));
        }
        match self.design.kind {
            DesignKind::Factorial => {
                if self.design.points.is_some() {
                    return Err(spec_err(
                        file,
                        "design.points applies to latin_hypercube and sobol only (a factorial \
                         design has every combination)"
                            .into(),
                    ));
                }
                let n = self
                    .axes
                    .iter()
                    .try_fold(1usize, |n, a| n.checked_mul(a.levels().len()));
                if n.is_none_or(|n| n > MAX_POINTS) {
                    return Err(spec_err(
                        file,
                        format!("the factorial design has more than {MAX_POINTS} points"),
                    ));
                }
            }
            kind => {
                let n = self.design.points.unwrap_or(0);
                if n == 0 || n > MAX_POINTS {
                    return Err(spec_err(
                        file,
                        format!(
                            "design.points = {n}: a {kind:?} design needs 1 to {MAX_POINTS} points"
                        ),
                    ));
                }
                if kind == DesignKind::Sobol && self.axes.len() > design::SOBOL_MAX_DIMS {
                    return Err(spec_err(
                        file,
                        format!(
                            "{} axes: a Sobol design has at most {}",
                            self.axes.len(),
                            design::SOBOL_MAX_DIMS
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The axis values of every point, in point order.
    pub fn points(&self) -> Vec<Vec<toml::Value>> {
        match self.design.kind {
            DesignKind::Factorial => {
                let levels: Vec<_> = self.axes.iter().map(AxisSpec::levels).collect();
                let sizes: Vec<_> = levels.iter().map(Vec::len).collect();
                design::factorial(&sizes)
                    .into_iter()
                    .map(|idx| {
                        idx.iter()
                            .zip(&levels)
                            .map(|(&k, l)| l[k].clone())
                            .collect()
                    })
                    .collect()
            }
            kind => {
                let n = self.design.points.unwrap_or(0);
                let d = self.axes.len();
                let u = if kind == DesignKind::Sobol {
                    design::sobol(n, d, Some(self.design.seed))
                } else {
                    design::latin_hypercube(n, d, self.design.seed)
                };
                u.iter()
                    .map(|p| p.iter().zip(&self.axes).map(|(&x, a)| a.at(x)).collect())
                    .collect()
            }
        }
    }

    /// Whether the table keeps the output group `name`.
    pub fn keeps(&self, name: &str) -> bool {
        self.outputs.iter().any(|o| o == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO: &str = "[[axis]]\nkey = \"sizing.battery_capacity_ah\"\nvalues = [2.0, 4.0]\n\
                       [[axis]]\nkey = \"sizing.hydrogen_load_g\"\nlinear = { from = 4.0, to = 10.0, steps = 3 }\n";

    #[test]
    fn a_factorial_sweep_has_every_combination() {
        let s = SweepSpec::from_toml_str(TWO, "x").unwrap();
        let p = s.points();
        assert_eq!(p.len(), 6);
        assert_eq!(p[1][1], toml::Value::Float(7.0));
        assert_eq!(p[5][0], toml::Value::Float(4.0));
        assert_eq!(s.scenarios.len(), 3);
    }

    #[test]
    fn log_and_integer_ranges() {
        let s = SweepSpec::from_toml_str(
            "[[axis]]\nkey = \"a\"\nlog = { from = 1.0, to = 100.0, steps = 3 }\n\
             [[axis]]\nkey = \"b\"\nlinear = { from = 3, to = 9, steps = 4 }\n",
            "x",
        )
        .unwrap();
        let a = s.axes[0].levels();
        assert!((a[1].as_float().unwrap() - 10.0).abs() < 1e-12);
        assert_eq!(s.axes[1].levels()[1], toml::Value::Integer(5));
    }

    #[test]
    fn space_filling_designs_stay_in_their_ranges() {
        for kind in ["latin_hypercube", "sobol"] {
            let text = format!(
                "[design]\nkind = \"{kind}\"\npoints = 16\nseed = 3\n[[axis]]\nkey = \"a\"\n\
                 linear = {{ from = 2.0, to = 6.0 }}\n[[axis]]\nkey = \"b\"\nvalues = [1, 2]\n"
            );
            let s = SweepSpec::from_toml_str(&text, "x").unwrap();
            let p = s.points();
            assert_eq!(p.len(), 16);
            for x in &p {
                let a = x[0].as_float().unwrap();
                assert!((2.0..=6.0).contains(&a));
                assert!(x[1].as_integer().is_some());
            }
        }
    }

    #[test]
    fn bad_sweep_files_are_named() {
        for (text, want) in [
            ("", "no [[axis]]"),
            ("[[axis]]\nkey = \"a\"\n", "exactly one"),
            (
                "[[axis]]\nkey = \"a\"\nlinear = { from = 1.0, to = 2.0 }\n",
                "steps",
            ),
            (
                "[[axis]]\nkey = \"a\"\nvalues = [1]\n[[axis]]\nkey = \"a\"\nvalues = [2]\n",
                "twice",
            ),
            (
                "outputs = [\"x\"]\n[[axis]]\nkey = \"a\"\nvalues = [1]\n",
                "unknown output",
            ),
            (
                "[design]\nkind = \"sobol\"\n[[axis]]\nkey = \"a\"\nvalues = [1]\n",
                "points",
            ),
            ("bogus = 1\n", "bogus"),
        ] {
            let err = SweepSpec::from_toml_str(text, "s.toml")
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(want) && err.contains("s.toml"),
                "{text}: {err}"
            );
        }
    }
}
