//! Collecting a sweep: its status (done, failed, missing), one table of every point (CSV and
//! JSON; units in the column names), the main effect of each axis on the objective and a
//! markdown summary (the best point, the sensitivities).
//!
//! The objective is the first scenario's mean exit time. Columns ending in `_wall_s` are
//! wall-clock seconds: they differ between two runs of the same sweep; every other column is
//! the same to the bit wherever and however the points were run.

use super::SweepError;
use super::plan::{Plan, value_text};
use super::run::{PointResult, PointStatus, read_point};
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::Path;

/// Where the points of a sweep stand.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Status {
    /// Points in the sweep.
    pub total: usize,
    /// Points done.
    pub done: usize,
    /// Failed points: index and error.
    pub failed: Vec<(usize, String)>,
    /// Points without a result.
    pub missing: Vec<usize>,
}

/// The results of every point of a sweep (`None`: no result with the planned fingerprint).
pub fn results(dir: &Path, plan: &Plan) -> Vec<Option<PointResult>> {
    plan.points
        .iter()
        .map(|p| read_point(dir, p.index).filter(|r| r.fingerprint == p.fingerprint))
        .collect()
}

/// The status of the sweep in `dir`.
pub fn status(dir: &Path) -> Result<Status, SweepError> {
    let plan = Plan::read(dir)?;
    let mut s = Status {
        total: plan.points.len(),
        ..Status::default()
    };
    for (i, r) in results(dir, &plan).into_iter().enumerate() {
        match r {
            Some(r) if r.status == PointStatus::Done => s.done += 1,
            Some(r) => s.failed.push((i, r.error.unwrap_or_default())),
            None => s.missing.push(i),
        }
    }
    Ok(s)
}

/// One cell of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Cell {
    /// A number.
    Num(f64),
    /// An integer.
    Int(i64),
    /// A flag.
    Bool(bool),
    /// Text.
    Text(String),
    /// Nothing (a failed or missing point's figures).
    Empty,
}

impl Cell {
    fn of(v: &toml::Value) -> Cell {
        match v {
            toml::Value::Float(f) => Cell::Num(*f),
            toml::Value::Integer(i) => Cell::Int(*i),
            toml::Value::Boolean(b) => Cell::Bool(*b),
            other => Cell::Text(value_text(other)),
        }
    }

    /// The cell as CSV text (numbers in Rust's shortest round-trip form).
    pub fn text(&self) -> String {
        match self {
            Cell::Num(f) => f.to_string(),
            Cell::Int(i) => i.to_string(),
            Cell::Bool(b) => b.to_string(),
            Cell::Text(s) => s.clone(),
            Cell::Empty => String::new(),
        }
    }

    /// The cell as a number, if it is one.
    pub fn number(&self) -> Option<f64> {
        match self {
            Cell::Num(f) => Some(*f),
            Cell::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
}

/// The table of a sweep: one row per point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, in point order.
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// The column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<&Cell>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| &r[k]).collect())
    }

    /// The table as CSV.
    pub fn csv(&self) -> Result<Vec<u8>, SweepError> {
        let err = |e: csv::Error| SweepError::Spec {
            file: "table.csv".into(),
            message: e.to_string(),
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.columns).map_err(err)?;
        for r in &self.rows {
            w.write_record(r.iter().map(Cell::text)).map_err(err)?;
        }
        w.into_inner().map_err(|e| SweepError::Spec {
            file: "table.csv".into(),
            message: e.to_string(),
        })
    }

    /// The table as JSON: an array of objects keyed by column.
    pub fn json(&self) -> serde_json::Value {
        serde_json::Value::Array(
            self.rows
                .iter()
                .map(|r| {
                    let m: serde_json::Map<String, serde_json::Value> = self
                        .columns
                        .iter()
                        .zip(r)
                        .map(|(c, v)| {
                            (
                                c.clone(),
                                serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
                            )
                        })
                        .collect();
                    serde_json::Value::Object(m)
                })
                .collect(),
        )
    }
}

/// The name of the objective column: the first scenario's mean exit time.
pub fn objective_column(plan: &Plan) -> String {
    format!(
        "{}.mean_exit_s",
        plan.spec.scenarios.first().map_or("I", |s| s.name.as_str())
    )
}

/// The table of the sweep `plan` from its points' results (in point order).
pub fn table(plan: &Plan, results: &[Option<PointResult>]) -> Table {
    let spec = &plan.spec;
    let keep = |g: &str| spec.keeps(g);
    let causes: BTreeSet<String> = results
        .iter()
        .flatten()
        .flat_map(|r| {
            r.scenarios
                .iter()
                .flat_map(|s| s.exit_causes.keys().cloned())
        })
        .collect();
    let mut columns: Vec<String> = vec!["index".into(), "status".into(), "error".into()];
    columns.extend(spec.axes.iter().map(|a| a.key.clone()));
    columns.extend(["seed".into(), "mass_kg".into()]);
    if keep("grid_states") {
        columns.extend(["grid_states".into(), "disturbance_states".into()]);
    }
    if keep("solve_seconds") {
        columns.extend(["iterations".into(), "converged".into(), "verified".into()]);
    }
    for s in &spec.scenarios {
        let n = &s.name;
        if keep("mean_exit") {
            columns.push(format!("{n}.mean_exit_s"));
            columns.push(format!("{n}.std_exit_s"));
        }
        if keep("ci95") {
            columns.push(format!("{n}.ci95_lo_s"));
            columns.push(format!("{n}.ci95_hi_s"));
        }
        if keep("predicted") {
            columns.push(format!("{n}.predicted_s"));
        }
        if keep("soc_at_exit") {
            columns.push(format!("{n}.soc_at_exit"));
        }
        if keep("exit_causes") {
            columns.extend(causes.iter().map(|c| format!("{n}.exits_{c}")));
        }
    }
    if keep("solve_seconds") {
        columns.extend(["solve_wall_s".into(), "point_wall_s".into()]);
    }
    columns.push("fingerprint".into());
    let mut rows = Vec::new();
    for (p, r) in plan.points.iter().zip(results) {
        let mut row = vec![Cell::Int(p.index as i64)];
        let status = match r.as_ref().map(|r| r.status) {
            Some(PointStatus::Done) => "done",
            Some(PointStatus::Failed) => "failed",
            None => "missing",
        };
        row.push(Cell::Text(status.into()));
        row.push(Cell::Text(
            r.as_ref().and_then(|r| r.error.clone()).unwrap_or_default(),
        ));
        row.extend(p.values.iter().map(Cell::of));
        row.push(Cell::Text(p.seed.to_string()));
        let num = |x: Option<f64>| x.map_or(Cell::Empty, Cell::Num);
        row.push(num(r.as_ref().and_then(|r| r.mass_kg)));
        let solve = r.as_ref().and_then(|r| r.solve.as_ref());
        if keep("grid_states") {
            row.push(solve.map_or(Cell::Empty, |s| Cell::Int(s.grid_states as i64)));
            row.push(solve.map_or(Cell::Empty, |s| Cell::Int(s.disturbance_states as i64)));
        }
        if keep("solve_seconds") {
            row.push(solve.map_or(Cell::Empty, |s| Cell::Int(s.iterations as i64)));
            row.push(solve.map_or(Cell::Empty, |s| Cell::Bool(s.converged)));
            row.push(solve.map_or(Cell::Empty, |s| Cell::Bool(s.verified)));
        }
        for (k, _) in spec.scenarios.iter().enumerate() {
            let sc = r.as_ref().and_then(|r| r.scenarios.get(k));
            let f = |g: fn(&super::run::ScenarioFigures) -> f64| num(sc.map(g));
            if keep("mean_exit") {
                row.push(f(|s| s.mean_exit_s));
                row.push(f(|s| s.std_exit_s));
            }
            if keep("ci95") {
                row.push(f(|s| s.ci95_s[0]));
                row.push(f(|s| s.ci95_s[1]));
            }
            if keep("predicted") {
                row.push(f(|s| s.predicted_s));
            }
            if keep("soc_at_exit") {
                row.push(f(|s| s.soc_at_exit));
            }
            if keep("exit_causes") {
                for c in &causes {
                    row.push(sc.map_or(Cell::Empty, |s| {
                        Cell::Int(s.exit_causes.get(c).copied().unwrap_or(0) as i64)
                    }));
                }
            }
        }
        if keep("solve_seconds") {
            let w = r.as_ref().map(|r| &r.wall);
            row.push(num(w.map(|w| w.solve_s)));
            row.push(num(w.map(|w| w.total_s)));
        }
        row.push(Cell::Text(p.fingerprint.clone()));
        rows.push(row);
    }
    Table { columns, rows }
}

/// The main effect of one axis: the objective's mean at each of its levels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MainEffect {
    /// The axis' key.
    pub key: String,
    /// `(level, mean objective, points)`: for a numeric axis with more than
    /// [`MAX_LEVELS`] distinct values the points are binned into that many quantile bins and
    /// the level is the bin's mean value.
    pub levels: Vec<(f64, f64, usize)>,
    /// The largest less the smallest level mean.
    pub range: f64,
}

/// The most levels of a main effect.
pub const MAX_LEVELS: usize = 8;

/// The main effect of every numeric axis on `objective` over the done points of `table`.
pub fn main_effects(plan: &Plan, table: &Table, objective: &str) -> Vec<MainEffect> {
    let Some(y) = table.column(objective) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for a in &plan.spec.axes {
        let Some(x) = table.column(&a.key) else {
            continue;
        };
        let mut pairs: Vec<(f64, f64)> = x
            .iter()
            .zip(&y)
            .filter_map(|(x, y)| Some((x.number()?, y.number()?)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        if pairs.is_empty() {
            continue;
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut distinct: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        distinct.dedup();
        let groups: Vec<Vec<(f64, f64)>> = if distinct.len() <= MAX_LEVELS {
            distinct
                .iter()
                .map(|&v| pairs.iter().copied().filter(|p| p.0 == v).collect())
                .collect()
        } else {
            let n = pairs.len();
            (0..MAX_LEVELS)
                .map(|b| pairs[b * n / MAX_LEVELS..(b + 1) * n / MAX_LEVELS].to_vec())
                .filter(|g| !g.is_empty())
                .collect()
        };
        let levels: Vec<(f64, f64, usize)> = groups
            .iter()
            .map(|g| {
                let n = g.len() as f64;
                (
                    g.iter().map(|p| p.0).sum::<f64>() / n,
                    g.iter().map(|p| p.1).sum::<f64>() / n,
                    g.len(),
                )
            })
            .collect();
        let (lo, hi) = levels
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v.1), h.max(v.1))
            });
        out.push(MainEffect {
            key: a.key.clone(),
            levels,
            range: hi - lo,
        });
    }
    out
}

/// The markdown summary of a collected sweep: the counts, the best point by the objective,
/// the sensitivities (main-effect ranges) and the failed points.
pub fn summary_markdown(plan: &Plan, table: &Table, status: &Status) -> String {
    use std::fmt::Write;
    let objective = objective_column(plan);
    let mut s = String::new();
    let _ = writeln!(s, "# Sweep summary\n");
    let _ = writeln!(
        s,
        "{} points ({:?} design, axes {}): {} done, {} failed, {} missing. Objective: \
         `{objective}` (the first scenario's mean exit time over {} runs).\n",
        status.total,
        plan.spec.design.kind,
        plan.spec
            .axes
            .iter()
            .map(|a| format!("`{}`", a.key))
            .collect::<Vec<_>>()
            .join(", "),
        status.done,
        status.failed.len(),
        status.missing.len(),
        plan.spec
            .runs
            .map_or("the base's".to_string(), |r| r.to_string()),
    );
    let y = table.column(&objective).unwrap_or_default();
    let best = y
        .iter()
        .enumerate()
        .filter_map(|(i, c)| Some((i, c.number()?)))
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((i, v)) = best {
        let p = &plan.points[i];
        let lo = table
            .column(&objective.replace("mean_exit_s", "ci95_lo_s"))
            .and_then(|c| c[i].number());
        let hi = table
            .column(&objective.replace("mean_exit_s", "ci95_hi_s"))
            .and_then(|c| c[i].number());
        let mass = table
            .column("mass_kg")
            .and_then(|c| c[i].number())
            .map_or(String::new(), |m| format!(", mass {m:.3} kg"));
        let ci = match (lo, hi) {
            (Some(a), Some(b)) => format!(" [{a:.0}, {b:.0}]"),
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "**Best point**: {} ({}): {objective} = {v:.0} s{ci}{mass}.\n",
            i,
            plan.assignments(&p.values)
        );
    }
    let effects = main_effects(plan, table, &objective);
    if !effects.is_empty() {
        let _ = writeln!(s, "**Sensitivities** (main effects on `{objective}`):\n");
        let _ = writeln!(
            s,
            "| axis | levels | lowest mean [s] | highest mean [s] | range [s] |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        for e in &effects {
            let lo = e.levels.iter().map(|l| l.1).fold(f64::INFINITY, f64::min);
            let hi = e
                .levels
                .iter()
                .map(|l| l.1)
                .fold(f64::NEG_INFINITY, f64::max);
            let _ = writeln!(
                s,
                "| `{}` | {} | {lo:.0} | {hi:.0} | {:.0} |",
                e.key,
                e.levels.len(),
                e.range
            );
        }
        let _ = writeln!(s);
    }
    if !status.failed.is_empty() {
        let _ = writeln!(s, "**Failed points**:\n");
        for (i, e) in status.failed.iter().take(20) {
            let _ = writeln!(
                s,
                "- {i} ({}): {e}",
                plan.assignments(&plan.points[*i].values)
            );
        }
        if status.failed.len() > 20 {
            let _ = writeln!(s, "- ... and {} more", status.failed.len() - 20);
        }
        let _ = writeln!(s);
    }
    let walls: Vec<f64> = table
        .column("point_wall_s")
        .unwrap_or_default()
        .iter()
        .filter_map(|c| c.number())
        .collect();
    if !walls.is_empty() {
        let _ = writeln!(
            s,
            "Time per point: mean {:.2} s, total {:.1} s over {} points (wall clock of the \
             runners, threads as they were run).",
            walls.iter().sum::<f64>() / walls.len() as f64,
            walls.iter().sum::<f64>(),
            walls.len()
        );
    }
    s
}

/// Everything `collect` writes: the table, its JSON, the summary.
pub struct Collected {
    /// The plan.
    pub plan: Plan,
    /// The status.
    pub status: Status,
    /// The table.
    pub table: Table,
    /// The markdown summary.
    pub summary: String,
}

/// The files `collect` writes into the sweep folder (besides `figures/`, which its caller
/// draws into the staging folder).
pub const COLLECTED_FILES: [&str; 3] = ["table.csv", "table.json", "summary.md"];

/// Collects the sweep in `dir`: reads its plan and points, and stages `table.csv`,
/// `table.json` and `summary.md` in the folder's [`Staging`](crate::output::Staging), which
/// keeps the plan's files and is returned uncommitted: the caller adds what it draws (the
/// figures, under `figures/` of [`Staging::path`](crate::output::Staging::path)) and commits.
/// Files of the folder that no earlier run of the tool wrote (a user's `table.csv`) are
/// refused unless `force`.
pub fn collect(dir: &Path, force: bool) -> Result<(Collected, crate::output::Staging), SweepError> {
    let plan = Plan::read(dir)?;
    let status = status(dir)?;
    let results = results(dir, &plan);
    let table = table(&plan, &results);
    let summary = summary_markdown(&plan, &table, &status);
    let mut own: Vec<&str> = COLLECTED_FILES.to_vec();
    own.push("figures/");
    let st = super::update(dir, force, &own)?;
    let stage = st.path();
    crate::output::write_file_atomic(&stage.join("table.csv"), &table.csv()?)?;
    let json = serde_json::to_vec_pretty(&table.json()).map_err(|e| SweepError::Folder {
        dir: dir.to_path_buf(),
        message: format!("serialising table.json: {e}"),
    })?;
    crate::output::write_file_atomic(&stage.join("table.json"), &json)?;
    crate::output::write_file_atomic(&stage.join("summary.md"), summary.as_bytes())?;
    Ok((
        Collected {
            plan,
            status,
            table,
            summary,
        },
        st,
    ))
}
