//! `suav.Config`: the configuration file ([`suav::Config`]), read from TOML or a dict, get
//! and set by dotted key, written back as TOML. Every change is checked as the CLI checks a
//! file ([`suav::Config::from_toml_str`]: unknown keys, wrong types, values out of range),
//! and refused with its message as a `ValueError`.

use crate::convert::{KeyPart, parse_key, py_to_toml, toml_to_py};
use crate::errors::IntoPy;
use pyo3::exceptions::{PyIndexError, PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The configuration of the tool (the file `suav config init` writes).
///
/// `Config()` is the tool's default (the paper's setup with the SOC grid graded toward both
/// bounds, the fuel grid toward M_FR,min and 46 P_FC points); `Config.paper()` is the paper's
/// exact one.
#[pyclass(name = "Config", module = "suav")]
#[derive(Debug, Clone)]
pub struct PyConfig {
    /// The configuration.
    pub inner: suav::Config,
}

fn table_of(cfg: &suav::Config) -> PyResult<toml::Value> {
    toml::Value::try_from(cfg)
        .map_err(|e| PyValueError::new_err(format!("serialising the configuration: {e}")))
}

fn from_value(v: &toml::Value, origin: &str) -> PyResult<suav::Config> {
    let text = toml::to_string(v)
        .map_err(|e| PyValueError::new_err(format!("{origin}: not a TOML table: {e}")))?;
    suav::Config::from_toml_str(&text, origin).py()
}

fn missing(key: &str, at: &str) -> PyErr {
    PyKeyError::new_err(format!("`{key}`: no key `{at}` in the configuration"))
}

fn lookup<'v>(v: &'v toml::Value, key: &str, parts: &[KeyPart]) -> PyResult<&'v toml::Value> {
    let mut cur = v;
    for p in parts {
        cur = match (p, cur) {
            (KeyPart::Name(n), toml::Value::Table(t)) => t.get(n).ok_or_else(|| missing(key, n))?,
            (KeyPart::Index(i), toml::Value::Array(a)) => a.get(*i).ok_or_else(|| {
                PyIndexError::new_err(format!("`{key}`: index {i} of a list of {}", a.len()))
            })?,
            (KeyPart::Name(n), _) => return Err(missing(key, n)),
            (KeyPart::Index(i), _) => {
                return Err(PyKeyError::new_err(format!(
                    "`{key}`: [{i}] of a value that is not a list"
                )));
            }
        };
    }
    Ok(cur)
}

fn assign(v: &mut toml::Value, key: &str, parts: &[KeyPart], new: toml::Value) -> PyResult<()> {
    let Some((last, path)) = parts.split_last() else {
        return Err(PyValueError::new_err("an empty key"));
    };
    let mut cur = v;
    for p in path {
        cur = match (p, cur) {
            (KeyPart::Name(n), toml::Value::Table(t)) => t
                .entry(n.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            (KeyPart::Index(i), toml::Value::Array(a)) => {
                let len = a.len();
                a.get_mut(*i).ok_or_else(|| {
                    PyIndexError::new_err(format!("`{key}`: index {i} of a list of {len}"))
                })?
            }
            (KeyPart::Name(n), _) => return Err(missing(key, n)),
            (KeyPart::Index(i), _) => {
                return Err(PyKeyError::new_err(format!(
                    "`{key}`: [{i}] of a value that is not a list"
                )));
            }
        };
    }
    match (last, cur) {
        (KeyPart::Name(n), toml::Value::Table(t)) => {
            t.insert(n.clone(), new);
        }
        (KeyPart::Index(i), toml::Value::Array(a)) => {
            if *i < a.len() {
                a[*i] = new;
            } else if *i == a.len() {
                a.push(new);
            } else {
                return Err(PyIndexError::new_err(format!(
                    "`{key}`: index {i} of a list of {} (append at {})",
                    a.len(),
                    a.len()
                )));
            }
        }
        (KeyPart::Name(n), _) => return Err(missing(key, n)),
        (KeyPart::Index(i), _) => {
            return Err(PyKeyError::new_err(format!(
                "`{key}`: [{i}] of a value that is not a list"
            )));
        }
    }
    Ok(())
}

#[pymethods]
impl PyConfig {
    /// The tool's default configuration.
    #[new]
    fn new() -> Self {
        Self {
            inner: suav::Config::default(),
        }
    }

    /// The paper's exact setup (`configs/paper.toml`: its uniform state grid).
    #[staticmethod]
    fn paper() -> Self {
        Self {
            inner: suav::Config::paper(),
        }
    }

    /// Reads a TOML configuration file (as `suav --config PATH`); relative mission paths are
    /// taken relative to the file's folder.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            inner: suav::Config::from_file(&path).py()?,
        })
    }

    /// Parses a TOML document given as text.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml_str(text: &str, origin: &str) -> PyResult<Self> {
        Ok(Self {
            inner: suav::Config::from_toml_str(text, origin).py()?,
        })
    }

    /// A configuration from a dict laid out like the file (`{"solver": {"delta": 1.0}}`);
    /// what it leaves out is the default.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let v = py_to_toml(d.as_any())?;
        Ok(Self {
            inner: from_value(&v, "<dict>")?,
        })
    }

    /// The configuration as a dict laid out like the file.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        toml_to_py(py, &table_of(&self.inner)?)
    }

    /// The configuration as a TOML document (readable by `suav --config`).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.inner)
            .map_err(|e| PyValueError::new_err(format!("serialising the configuration: {e}")))
    }

    /// Writes the configuration as a TOML file (atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let text = self.to_toml()?;
        suav::output::write_file_atomic(&path, text.as_bytes())
            .map_err(suav::Error::from)
            .py()
    }

    /// The value at a dotted key (`solver.delta`, `mission.sources[0].path`); `KeyError`
    /// where there is none.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let v = table_of(&self.inner)?;
        toml_to_py(py, lookup(&v, key, &parse_key(key)?)?)
    }

    /// Sets the value at a dotted key; the result is checked as a configuration file is
    /// (`ValueError` with the CLI's message, and the configuration left as it was).
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut v = table_of(&self.inner)?;
        assign(&mut v, key, &parse_key(key)?, py_to_toml(value)?)?;
        self.inner = from_value(&v, &format!("<set {key}>"))?;
        Ok(())
    }

    /// Sets several dotted keys at once (`{"params.limits.time_step_s": 2, ...}`), checked
    /// together.
    fn update(&mut self, values: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut v = table_of(&self.inner)?;
        for (k, x) in values.iter() {
            let key: String = k.extract()?;
            assign(&mut v, &key, &parse_key(&key)?, py_to_toml(&x)?)?;
        }
        self.inner = from_value(&v, "<update>")?;
        Ok(())
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, key)
    }

    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set(key, value)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        let g = &self.inner.grid;
        format!(
            "Config(delta={}, method={:?}, grid={:?}, runs={}, seed={})",
            self.inner.solver.delta,
            self.inner.solver.method,
            g.axis_nodes(&self.inner.params)
                .map(|a| a.map(|x| x.len()))
                .unwrap_or_default(),
            self.inner.simulation.runs,
            self.inner.simulation.seed
        )
    }
}

/// The documented default configuration file (what `suav config init` writes).
#[pyfunction]
pub fn default_toml() -> String {
    suav::config::default_toml()
}
