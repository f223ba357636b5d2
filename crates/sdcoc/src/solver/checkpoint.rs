//! Checkpoint files of a solve, for every [`Method`]: what a resumed run needs to continue the
//! interrupted one to the same result, bit for bit, and the settings it was written with, so
//! that a resume under other settings is refused ([`Error::CheckpointMismatch`]) instead of
//! continuing another solve.
//!
//! Plain value iteration ([`Method::Fast`], [`Method::Reference`]) saves its iterate
//! (`[w][node]`) after every `checkpoint_every`-th iteration. The layered methods
//! ([`Method::GaussSeidel`], [`Method::PolicyIteration`]) save their node-major values, the
//! policy (policy iteration) and the layer driver's state (the block, the passes, the
//! extrapolation and stopping state of the block) at the first point after every
//! `checkpoint_every` passes where nothing else is needed (see
//! [`super::layered::Checkpoints`]). Both record the method, `delta`, the interpolation, the
//! precision, `epsilon`, whether the run started from zero, and the grid's axes; the layered
//! methods also require the same `epsilon` (their blocks stop by it), plain value iteration
//! accepts another `epsilon` or cap (it stops after any iteration).
//!
//! The container is the crate's checksummed binary format ([`crate::io`]), written atomically;
//! before every write, temporary files that a killed run left beside the checkpoint
//! (`<name>.tmp<pid>`) are removed.

use super::config::{Config, Method, Precision};
use super::layered::{BlockState, LayerState};
use crate::grid::{Grid, Interpolation};
use crate::io::{read_container, remove_stale_temporaries, write_container};
use crate::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// Magic bytes of checkpoint files.
pub const CHECKPOINT_MAGIC: [u8; 8] = *b"SDCOCCKP";

/// What a checkpoint holds besides its settings.
#[derive(Debug, Clone)]
pub(crate) struct Saved {
    /// The iterate: `[w][node]` for plain value iteration, node-major for the layered methods.
    pub value: Vec<f64>,
    /// The residual of every iteration or pass so far.
    pub residuals: Vec<f64>,
    /// The seconds of every iteration or pass so far.
    pub seconds: Vec<f64>,
    /// Whether the interrupted run started from `V_0 = 0` (the layered methods then start
    /// each layer from the layers below, and certify their lower bound by the start).
    pub from_zero: bool,
    /// The layered methods: the driver's state, the node-major expectations and the
    /// node-major policy (policy iteration).
    pub layered: Option<LayeredSaved>,
}

/// The layered part of a checkpoint read back: the driver's state, the node-major
/// expectations and (policy iteration) the node-major policy.
pub(crate) type LayeredSaved = (LayerState, Vec<f64>, Option<Vec<u32>>);

/// The layered part of a checkpoint to write (as [`LayeredSaved`]).
pub(crate) type Layered<'a> = (&'a LayerState, &'a [f64], Option<&'a [u32]>);

/// The run a checkpoint belongs to: its settings and grid.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Run<'a> {
    pub cfg: &'a Config,
    pub grid: &'a Grid,
    pub n_w: usize,
}

fn is_layered(method: Method) -> bool {
    matches!(method, Method::GaussSeidel | Method::PolicyIteration)
}

fn name<T: serde::Serialize>(x: &T) -> String {
    serde_json::to_value(x)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

impl Run<'_> {
    /// Writes a checkpoint of this run (removing stale temporaries of `path` first).
    pub(crate) fn save(
        &self,
        path: &Path,
        saved: &Saved,
        layered: Option<Layered<'_>>,
    ) -> Result<()> {
        let (cfg, grid) = (self.cfg, self.grid);
        let axis_names: Vec<String> = (0..grid.dim()).map(|a| format!("axis_{a}")).collect();
        let mut arrays: Vec<(&str, &[f64])> = vec![
            ("value", &saved.value),
            ("residuals", &saved.residuals),
            ("iteration_seconds", &saved.seconds),
        ];
        for (name, axis) in axis_names.iter().zip(grid.axes()) {
            arrays.push((name.as_str(), axis.points()));
        }
        let mut meta = serde_json::json!({
            "kind": "checkpoint",
            "crate_version": env!("CARGO_PKG_VERSION"),
            "n_nodes": grid.n_nodes(),
            "n_disturbances": self.n_w,
            "iterations": saved.residuals.len(),
            "method": cfg.method,
            "delta": cfg.delta,
            "epsilon": cfg.epsilon,
            "interpolation": cfg.interpolation,
            "precision": cfg.precision,
            "from_zero": saved.from_zero,
            "dim": grid.dim(),
        });
        let scalars;
        let policy: Vec<f64>;
        if let Some((state, ev, pol)) = layered {
            let at = &state.at;
            meta["layout"] = "node_major".into();
            meta["layered"] = serde_json::json!({
                "block": state.block,
                "dir": state.dir,
                "dirty": state.dirty,
                "work": state.work,
                "improvements": state.improvements,
                "since_best": at.since_best,
                "since_least": at.since_least,
                "extrapolate": at.extrapolate,
                "has_prev_change": at.prev_change.is_some(),
                "has_prev_ratio": at.prev_ratio.is_some(),
            });
            // The floats of the block's state go in an array: exact, and infinity allowed.
            scalars = [
                at.prev_change.unwrap_or(0.0),
                at.prev_ratio.unwrap_or(0.0),
                at.best_change,
                at.floor,
                at.least_res,
            ];
            arrays.push(("block_state", &scalars));
            arrays.push(("expectations", ev));
            if let Some(p) = pol {
                policy = p.iter().map(|&u| f64::from(u)).collect();
                arrays.push(("policy", &policy));
            }
        }
        remove_stale_temporaries(path);
        write_container(path, &CHECKPOINT_MAGIC, meta, &arrays)
    }

    /// Reads a checkpoint for this run, refusing one written by another method, with other
    /// settings, or on another grid.
    pub(crate) fn load(&self, path: &Path) -> Result<Saved> {
        let (cfg, grid, n_w) = (self.cfg, self.grid, self.n_w);
        let n_nodes = grid.n_nodes();
        let mut c = read_container(path, &CHECKPOINT_MAGIC)?;
        let differs = |what: &str, checkpoint: String, run: String| Error::CheckpointMismatch {
            path: path.to_path_buf(),
            what: what.into(),
            checkpoint,
            run,
        };
        let meta = &c.meta;
        let got = (
            meta.get("n_nodes").and_then(Value::as_u64),
            meta.get("n_disturbances").and_then(Value::as_u64),
        );
        if got != (Some(n_nodes as u64), Some(n_w as u64)) {
            let show = |x: Option<u64>| x.map_or("?".into(), |x| x.to_string());
            return Err(differs(
                "size (grid nodes x disturbances)",
                format!("{} x {}", show(got.0), show(got.1)),
                format!("{n_nodes} x {n_w}"),
            ));
        }
        // A checkpoint written before the method was recorded is one of plain value iteration.
        let method: Option<Method> = meta
            .get("method")
            .and_then(|v| serde_json::from_value(v.clone()).ok());
        let same_method = match method {
            Some(m) => m == cfg.method,
            None => !is_layered(cfg.method),
        };
        if !same_method {
            return Err(differs(
                "method",
                method.map_or("plain value iteration (fast or reference)".into(), |m| {
                    name(&m)
                }),
                name(&cfg.method),
            ));
        }
        let delta = meta.get("delta").and_then(Value::as_f64);
        if delta.map(f64::to_bits) != Some(cfg.delta.to_bits()) {
            return Err(differs(
                "delta",
                delta.map_or("?".into(), |d| d.to_string()),
                cfg.delta.to_string(),
            ));
        }
        let interp: Option<Interpolation> = meta
            .get("interpolation")
            .and_then(|v| serde_json::from_value(v.clone()).ok());
        if interp != Some(cfg.interpolation) {
            return Err(differs(
                "interpolation",
                interp.map_or("?".into(), |i| name(&i)),
                name(&cfg.interpolation),
            ));
        }
        let precision: Precision = meta
            .get("precision")
            .and_then(|v| serde_json::from_value(v.clone()).ok())
            .unwrap_or_default();
        if precision != cfg.precision {
            return Err(differs("precision", name(&precision), name(&cfg.precision)));
        }
        let epsilon = meta.get("epsilon").and_then(Value::as_f64);
        if is_layered(cfg.method) && epsilon.map(f64::to_bits) != Some(cfg.epsilon.to_bits()) {
            return Err(differs(
                "epsilon",
                epsilon.map_or("?".into(), |e| e.to_string()),
                cfg.epsilon.to_string(),
            ));
        }
        let from_zero = meta
            .get("from_zero")
            .and_then(Value::as_bool)
            .unwrap_or(true);
        let layered_meta = meta.get("layered").cloned();
        check_axes(&mut c, path, grid, &differs)?;
        let value = c.take(path, "value")?;
        let residuals = c.take(path, "residuals")?;
        let seconds = c.take(path, "iteration_seconds")?;
        if value.len() != n_nodes * n_w || residuals.len() != seconds.len() {
            return Err(inconsistent(path));
        }
        let layered = match (is_layered(cfg.method), layered_meta) {
            (false, _) => None,
            (true, Some(m)) => {
                let policy = (cfg.method == Method::PolicyIteration)
                    .then(|| c.take(path, "policy"))
                    .transpose()?;
                let scalars = c.take(path, "block_state")?;
                let ev = c.take(path, "expectations")?;
                let (state, policy) = layer_state(path, &m, &scalars, residuals.clone(), policy)?;
                Some((state, ev, policy))
            }
            (true, None) => return Err(inconsistent(path)),
        };
        if let Some((_, ev, policy)) = &layered
            && (ev.len() != value.len() || policy.as_ref().is_some_and(|p| p.len() != value.len()))
        {
            return Err(inconsistent(path));
        }
        Ok(Saved {
            value,
            residuals,
            seconds,
            from_zero,
            layered,
        })
    }
}

fn inconsistent(path: &Path) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        reason: "checkpoint arrays have inconsistent lengths".into(),
    }
}

/// The same grid, node for node (bitwise): a checkpoint of another grid of the same shape
/// would otherwise be continued as this grid's solve.
fn check_axes(
    c: &mut crate::io::Container,
    path: &Path,
    grid: &Grid,
    differs: &dyn Fn(&str, String, String) -> Error,
) -> Result<()> {
    for (a, axis) in grid.axes().iter().enumerate() {
        let name = format!("axis_{a}");
        let Ok(points) = c.take(path, &name) else {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "checkpoint holds no {name} (written by an older build, without its grid): \
                     start afresh"
                ),
            });
        };
        let same = points.len() == axis.len()
            && points
                .iter()
                .zip(axis.points())
                .all(|(x, y)| x.to_bits() == y.to_bits());
        if !same {
            let show = |n: usize, lo: f64, hi: f64| format!("{n} points from {lo} to {hi}");
            return Err(differs(
                &format!(
                    "grid axis {a} (written on another grid, or the same ends with other nodes)"
                ),
                show(
                    points.len(),
                    points.first().copied().unwrap_or(f64::NAN),
                    points.last().copied().unwrap_or(f64::NAN),
                ),
                show(axis.len(), axis.min(), axis.max()),
            ));
        }
    }
    Ok(())
}

/// The layer driver's state from a checkpoint's `layered` metadata and `block_state` array.
fn layer_state(
    path: &Path,
    m: &Value,
    scalars: &[f64],
    residuals: Vec<f64>,
    policy: Option<Vec<f64>>,
) -> Result<(LayerState, Option<Vec<u32>>)> {
    let bad = |what: &str| Error::Format {
        path: path.to_path_buf(),
        reason: format!("checkpoint's layered state lacks a valid `{what}`"),
    };
    let int = |key: &str| {
        m.get(key)
            .and_then(Value::as_u64)
            .and_then(|x| usize::try_from(x).ok())
            .ok_or_else(|| bad(key))
    };
    let flag = |key: &str| m.get(key).and_then(Value::as_bool).ok_or_else(|| bad(key));
    let &[prev_change, prev_ratio, best_change, floor, least_res] = scalars else {
        return Err(bad("block_state"));
    };
    let at = BlockState {
        prev_change: flag("has_prev_change")?.then_some(prev_change),
        prev_ratio: flag("has_prev_ratio")?.then_some(prev_ratio),
        best_change,
        since_best: int("since_best")?,
        extrapolate: flag("extrapolate")?,
        floor,
        least_res,
        since_least: int("since_least")?,
    };
    let policy = match policy {
        None => None,
        Some(p) => Some(
            p.iter()
                .map(|&u| {
                    (u >= 0.0 && u <= f64::from(u32::MAX) && u.fract() == 0.0)
                        .then_some(u as u32)
                        .ok_or_else(|| bad("policy"))
                })
                .collect::<Result<Vec<u32>>>()?,
        ),
    };
    let state = LayerState {
        block: int("block")?,
        residuals,
        work: int("work")?,
        improvements: int("improvements")?,
        at,
        dir: int("dir")?.min(1),
        dirty: flag("dirty")?,
    };
    Ok((state, policy))
}
