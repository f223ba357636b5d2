//! The plan of a sweep: every point's configuration built from the base, the fixed settings
//! and its axis values, validated before anything runs, and fingerprinted.
//!
//! A sweep folder holds `plan.json` (the format, the sweep file parsed, the base
//! configuration's text and folder, and one entry per point: index, axis values, seed,
//! fingerprint), `manifest.csv` (the same points as a table), `sweep.toml` (the sweep file as
//! given) and `points/` (one result file per point, [`super::run`]).

use super::SweepError;
use super::spec::{Seeds, SweepSpec};
use crate::Config;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the sweep folder's layout (`plan.json` `format`).
pub const SWEEP_FORMAT: u32 = 1;

/// The plan file of a sweep folder.
pub const PLAN_FILE: &str = "plan.json";

/// The manifest of a sweep folder (one row per point).
pub const MANIFEST_FILE: &str = "manifest.csv";

/// The folder of the points' result files.
pub const POINTS_DIR: &str = "points";

/// The command recorded in a sweep folder's `manifest.json` by `plan` and `collect` (the
/// points under `points/` are each written atomically by `run` and are not listed in it).
pub const SWEEP_COMMAND: &str = "sweep";

/// The most invalid points a planning error lists.
const LISTED: usize = 10;

/// One planned point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPoint {
    /// Its index, from 0.
    pub index: usize,
    /// The values of the axes, in the order of the sweep file's axes.
    pub values: Vec<toml::Value>,
    /// The seed of its random streams (`simulation.seed`).
    pub seed: u64,
    /// SHA-256 of its full configuration (as JSON), lower-case hex.
    pub fingerprint: String,
}

/// A planned sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// [`SWEEP_FORMAT`].
    pub format: u32,
    /// The tool that planned it.
    pub tool: String,
    /// The sweep file, parsed.
    pub spec: SweepSpec,
    /// The base configuration as TOML text (the tool's defaults when the sweep names none).
    pub base_toml: String,
    /// The base's name in messages (its path, or `defaults`).
    pub base_name: String,
    /// The folder that the base's relative mission paths are taken from.
    pub base_dir: PathBuf,
    /// The points.
    pub points: Vec<PlannedPoint>,
}

/// Sets `value` at the dotted `key` of `table`, creating tables on the way; a table value is
/// merged into a table already there.
pub fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut parts = key.split('.').peekable();
    let mut t = table;
    while let Some(p) = parts.next() {
        if p.is_empty() {
            return Err(format!("`{key}`: an empty part in the dotted key"));
        }
        if parts.peek().is_none() {
            match (t.get_mut(p), value) {
                (Some(toml::Value::Table(old)), toml::Value::Table(new)) => {
                    for (k, v) in new {
                        set_dotted(old, &k, v)?;
                    }
                }
                (_, v) => {
                    t.insert(p.to_string(), v);
                }
            }
            return Ok(());
        }
        let next = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match next {
            toml::Value::Table(inner) => inner,
            other => {
                return Err(format!(
                    "`{key}`: `{p}` is a {} in the configuration, not a table",
                    other.type_str()
                ));
            }
        };
    }
    Ok(())
}

/// The seed of point `index` under [`Seeds::PerPoint`]: SplitMix64 of the base seed and the
/// index (distinct streams for distinct points, the same on any machine).
pub fn point_seed(base: u64, index: usize) -> u64 {
    let mut z = base ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The fingerprint of a configuration: SHA-256 of its JSON.
pub fn fingerprint(cfg: &Config) -> String {
    crate::output::sha256_hex(&serde_json::to_vec(cfg).unwrap_or_default())
}

/// The text of a TOML value as the messages and the manifest show it.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => f.to_string(),
        other => other.to_string(),
    }
}

impl Plan {
    /// Plans the sweep `spec` (read from `spec_path`, whose folder the base's path is taken
    /// from): builds and validates every point's configuration. Every invalid point is
    /// counted, and the first ones are listed with their index, axis values and error.
    pub fn new(spec: SweepSpec, spec_path: &Path) -> Result<Self, SweepError> {
        let spec_dir = spec_path.parent().unwrap_or(Path::new("."));
        let (base_toml, base_name, base_dir) = match &spec.base {
            Some(b) => {
                let p = spec_dir.join(b);
                // Bounded like `--config` (a base of /dev/zero is refused, not read forever).
                let text = crate::config::read_config_text(&p)?;
                let dir = p.parent().unwrap_or(Path::new(".")).to_path_buf();
                let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
                (text, p.display().to_string(), dir)
            }
            None => (
                crate::config::default_toml(),
                "defaults".to_string(),
                std::fs::canonicalize(spec_dir).unwrap_or(spec_dir.to_path_buf()),
            ),
        };
        let mut plan = Plan {
            format: SWEEP_FORMAT,
            tool: format!("suav {}", env!("CARGO_PKG_VERSION")),
            spec,
            base_toml,
            base_name,
            base_dir,
            points: Vec::new(),
        };
        let values = plan.spec.points();
        let total = values.len();
        let mut bad = Vec::new();
        let mut count = 0;
        for (index, v) in values.into_iter().enumerate() {
            match plan.config_of(index, &v) {
                Ok(cfg) => plan.points.push(PlannedPoint {
                    index,
                    values: v,
                    seed: cfg.simulation.seed,
                    fingerprint: fingerprint(&cfg),
                }),
                Err(e) => {
                    count += 1;
                    if bad.len() < LISTED {
                        bad.push(super::chain_text(&e));
                    }
                }
            }
        }
        if count > 0 {
            return Err(SweepError::BadPoints {
                count,
                total,
                first: bad,
            });
        }
        Ok(plan)
    }

    /// The axis assignments of a point, as text (`key = value, ...`).
    pub fn assignments(&self, values: &[toml::Value]) -> String {
        self.spec
            .axes
            .iter()
            .zip(values)
            .map(|(a, v)| format!("{} = {}", a.key, value_text(v)))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The configuration of the point `index` with the axis values `values`.
    fn config_of(&self, index: usize, values: &[toml::Value]) -> Result<Config, SweepError> {
        let point = |message: String| SweepError::Spec {
            file: format!("point {index} ({})", self.assignments(values)),
            message,
        };
        let mut table: toml::Table = toml::from_str(&self.base_toml).map_err(|e| {
            point(format!(
                "the base {}: {}",
                self.base_name,
                crate::error::truncate_lines(&e.to_string(), crate::config::MAX_EXCERPT_CHARS)
            ))
        })?;
        for (k, v) in &self.spec.set {
            set_dotted(&mut table, k, v.clone()).map_err(&point)?;
        }
        for (a, v) in self.spec.axes.iter().zip(values) {
            set_dotted(&mut table, &a.key, v.clone()).map_err(&point)?;
        }
        if let Some(r) = self.spec.runs {
            set_dotted(
                &mut table,
                "simulation.runs",
                toml::Value::Integer(r.min(i64::MAX as usize) as i64),
            )
            .map_err(&point)?;
        }
        let text = toml::to_string(&table).map_err(|e| point(e.to_string()))?;
        let mut cfg = Config::from_toml_str(&text, &self.base_name)
            .map_err(|e| point(super::chain_text(&e)))?;
        cfg.mission.resolve_paths(&self.base_dir);
        if self.spec.seeds == Seeds::PerPoint {
            cfg.simulation.seed = point_seed(cfg.simulation.seed, index);
        }
        Ok(cfg)
    }

    /// The configuration of planned point `index`, checked against its fingerprint (a base
    /// file or a tool that changed since planning gives another configuration: refused).
    pub fn config(&self, index: usize) -> Result<Config, SweepError> {
        let p = self.points.get(index).ok_or_else(|| SweepError::Spec {
            file: "plan".into(),
            message: format!(
                "no point {index}: the sweep has {} (0 to {})",
                self.points.len(),
                self.points.len().saturating_sub(1)
            ),
        })?;
        let cfg = self.config_of(index, &p.values)?;
        let f = fingerprint(&cfg);
        if f != p.fingerprint {
            return Err(SweepError::Spec {
                file: format!("point {index}"),
                message: format!(
                    "its configuration's fingerprint {f} is not the planned {} (the tool \
                     changed since the sweep was planned): plan the sweep again in a new folder",
                    p.fingerprint
                ),
            });
        }
        Ok(cfg)
    }

    /// The manifest: index, the axes' values, seed and fingerprint, one row per point.
    pub fn manifest_csv(&self) -> Result<Vec<u8>, SweepError> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head = vec!["index".to_string()];
        head.extend(self.spec.axes.iter().map(|a| a.key.clone()));
        head.extend(["seed".to_string(), "fingerprint".to_string()]);
        let e = |e: csv::Error| SweepError::Spec {
            file: MANIFEST_FILE.into(),
            message: e.to_string(),
        };
        w.write_record(&head).map_err(e)?;
        for p in &self.points {
            let mut row = vec![p.index.to_string()];
            row.extend(p.values.iter().map(value_text));
            row.extend([p.seed.to_string(), p.fingerprint.clone()]);
            w.write_record(&row).map_err(e)?;
        }
        w.into_inner().map_err(|e| SweepError::Spec {
            file: MANIFEST_FILE.into(),
            message: e.to_string(),
        })
    }

    /// Writes the plan into `dir` (created): `plan.json`, `manifest.csv`, `sweep.toml` (the
    /// file's text) and an empty `points/`, staged and committed with the folder's
    /// `manifest.json` ([`crate::output::Staging`], command [`SWEEP_COMMAND`]): the file
    /// system's root, a folder holding one of `inputs` (the sweep file) among the files the plan
    /// writes, and files no earlier run of the tool wrote are refused (the last unless
    /// `force`). A folder that already holds another plan is refused (its results would be
    /// mixed); the same plan again is accepted as it is.
    pub fn write(
        &self,
        dir: &Path,
        spec_text: &str,
        force: bool,
        inputs: Vec<(PathBuf, String)>,
    ) -> Result<(), SweepError> {
        if dir.join(PLAN_FILE).exists() {
            let old = Self::read(dir)?;
            if old.points == self.points && old.spec == self.spec {
                return Ok(());
            }
            return Err(SweepError::Folder {
                dir: dir.to_path_buf(),
                message: "holds another sweep's plan: plan into a new folder (or remove this \
                          one), so that its results are not mixed with the new sweep's"
                    .into(),
            });
        }
        let st = crate::output::Staging::begin(
            dir,
            crate::output::StageOptions {
                command: SWEEP_COMMAND.into(),
                force,
                inputs,
            },
        )?;
        st.check(&["sweep.toml", MANIFEST_FILE, PLAN_FILE])?;
        let stage = st.path();
        crate::output::write_file_atomic(&stage.join("sweep.toml"), spec_text.as_bytes())?;
        crate::output::write_file_atomic(&stage.join(MANIFEST_FILE), &self.manifest_csv()?)?;
        let json = serde_json::to_vec_pretty(self).map_err(|e| SweepError::Folder {
            dir: dir.to_path_buf(),
            message: format!("serialising the plan: {e}"),
        })?;
        crate::output::write_file_atomic(&stage.join(PLAN_FILE), &json)?;
        st.commit(None, Vec::new())?;
        std::fs::create_dir_all(dir.join(POINTS_DIR)).map_err(|source| SweepError::Io {
            path: dir.join(POINTS_DIR),
            source,
        })?;
        Ok(())
    }

    /// Reads the plan of a sweep folder.
    pub fn read(dir: &Path) -> Result<Self, SweepError> {
        let path = dir.join(PLAN_FILE);
        let text = std::fs::read_to_string(&path).map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                SweepError::Folder {
                    dir: dir.to_path_buf(),
                    message: format!(
                        "no {PLAN_FILE}: not a sweep folder (write one with `suav sweep plan \
                         SWEEP.toml --out DIR`)"
                    ),
                }
            } else {
                SweepError::Io {
                    path: path.clone(),
                    source,
                }
            }
        })?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| SweepError::Folder {
            dir: dir.to_path_buf(),
            message: format!("{PLAN_FILE} is not valid JSON ({e})"),
        })?;
        let format = v.get("format").and_then(|f| f.as_u64()).unwrap_or(0);
        if format != u64::from(SWEEP_FORMAT) {
            return Err(SweepError::Folder {
                dir: dir.to_path_buf(),
                message: format!(
                    "{PLAN_FILE} has format {format}, this suav reads format {SWEEP_FORMAT}: \
                     plan the sweep again with this suav"
                ),
            });
        }
        serde_json::from_value(v).map_err(|e| SweepError::Folder {
            dir: dir.to_path_buf(),
            message: format!("{PLAN_FILE}: {e}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, SweepError> {
        let spec = SweepSpec::from_toml_str(text, "s.toml")?;
        Plan::new(spec, Path::new("s.toml"))
    }

    #[test]
    fn points_get_their_values_and_distinct_fingerprints() {
        let p = plan(
            "[set]\n\"solver.delta\" = 1.0\n[[axis]]\nkey = \"sizing.hydrogen_load_g\"\n\
             values = [6.0, 9.0]\n",
        )
        .unwrap();
        assert_eq!(p.points.len(), 2);
        assert_ne!(p.points[0].fingerprint, p.points[1].fingerprint);
        let c = p.config(0).unwrap();
        assert_eq!(c.solver.delta, 1.0);
        assert_eq!(c.params.limits.fuel_max_g, 6.0);
        assert_eq!(c.simulation.m_fr0_g, 6.0);
        assert!(c.params.airframe.mass_kg < 1.5);
        let csv = String::from_utf8(p.manifest_csv().unwrap()).unwrap();
        assert!(csv.starts_with("index,sizing.hydrogen_load_g,seed,fingerprint\n0,6,"));
    }

    #[test]
    fn a_bad_point_is_named_by_index_key_and_value() {
        let err = plan("[[axis]]\nkey = \"params.airframe.mass_kg\"\nvalues = [1.5, -2.0]\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("1 of 2") && err.contains("point 1") && err.contains("-2"),
            "{err}"
        );
        let err = plan("[[axis]]\nkey = \"params.airframe.bogus\"\nvalues = [1.0]\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("bogus"), "{err}");
    }

    #[test]
    fn per_point_seeds_differ_and_common_seeds_do_not() {
        let axis = "[[axis]]\nkey = \"solver.delta\"\nvalues = [0.9, 0.95]\n";
        let p = plan(&format!("seeds = \"per_point\"\n{axis}")).unwrap();
        assert_ne!(p.points[0].seed, p.points[1].seed);
        let p = plan(axis).unwrap();
        assert_eq!(p.points[0].seed, p.points[1].seed);
    }

    #[test]
    fn a_base_configuration_is_read_with_the_bound_of_a_config_file() {
        // Read to the end, /dev/zero never ends; it is refused after 16 MiB as binary data.
        let err = plan("base = \"/dev/zero\"\n[[axis]]\nkey = \"solver.delta\"\nvalues = [0.9]\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/dev/zero") && err.contains("binary data"),
            "{err}"
        );
        let err = plan(
            "base = \"no_such_base.toml\"\n[[axis]]\nkey = \"solver.delta\"\nvalues = [0.9]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("no_such_base.toml"), "{err}");
    }
}
