//! The state grid of the value iteration (paper Section 5.1): its three axes `SOC`, `M_FR`
//! and `P_FC`, each given in the configuration in one of three forms.
//!
//! * **Uniform**, as the paper: `min`, `max`, `points` (`points` equally spaced values).
//! * **Explicit**: `nodes = [..]`, any strictly increasing list of at least two values.
//! * **Graded**: the uniform form plus `grade = { toward = "min" | "max" | "both",
//!   first_step = h0, growth = r }`: inside the end cell(s) of the uniform axis, nodes are
//!   inserted at distances `h0`, `h0 (1 + r)`, `h0 (1 + r + r^2)`, ... from the graded end, as
//!   long as the gap left to the cell's far node is at least the next step `h0 r^(k+1)`. So the
//!   uniform nodes stay where they are (results on the uniform part are comparable node for
//!   node), and the steps grow geometrically from `h0` to about the uniform step. `grade` may
//!   also be an array of such tables, each end graded at most once, to grade the two ends with
//!   different steps ([`Grading`]).
//!
//! Why grading: the value of the endurance problem is steep over a few thousandths of SOC next
//! to `SOC_min` (a state at the bound with `P_FC < P_M` leaves G in one step; one slightly above
//! it survives by ramping the fuel cell), and linear interpolation between nodes 0.05 apart
//! smears that layer over the whole first cell (docs/discrepancies.md, section 3). The paper's
//! uniform grid is kept in `configs/paper.toml`; the tool's default grid is graded toward
//! `SOC_min` and, less finely, toward `SOC_max`, where a charging state leaves G in one step
//! (see [`GridConfig::default`] and docs/accuracy.md for the study that chose it).
//!
//! The `P_FC` axis used to be given by the flat keys `grid.p_fc_points` and `grid.p_fc_max_w`;
//! files with those keys still parse ([`GridConfig::normalize`] folds them into `[grid.p_fc]`).

use crate::params::SuavParams;
use crate::{Error, Result};
use sdcoc::{Axis, Grid};
use serde::{Deserialize, Serialize};

/// The most nodes one axis may have (a guard against a grading rule that would generate
/// millions of nodes; the solver's memory grows with the product of the axes).
pub const MAX_AXIS_NODES: usize = 10_000;

/// Which end(s) of an axis a [`Grade`] refines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GradeEnd {
    /// Toward the axis' lowest value.
    Min,
    /// Toward the axis' highest value.
    Max,
    /// Toward both ends.
    Both,
}

/// Geometric grading of the end cell(s) of a uniform axis (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grade {
    /// The end(s) graded.
    pub toward: GradeEnd,
    /// The first step `h0` from the graded end (in the axis' unit), smaller than the uniform
    /// step.
    pub first_step: f64,
    /// The ratio `r > 1` of successive steps. Default 1.5.
    #[serde(default = "default_growth")]
    pub growth: f64,
}

fn default_growth() -> f64 {
    1.5
}

/// The `grade` key of an axis: one [`Grade`] table, or an array of them with each end graded
/// at most once (`[{ toward = "min", ... }, { toward = "max", ... }]`: a different first step
/// and growth at each end).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Grading {
    /// One grade (toward one end, or both alike).
    One(Grade),
    /// One grade per end.
    PerEnd(Vec<Grade>),
}

impl From<Grade> for Grading {
    fn from(g: Grade) -> Self {
        Self::One(g)
    }
}

impl Grading {
    /// The grades, in the order given.
    pub fn grades(&self) -> &[Grade] {
        match self {
            Self::One(g) => std::slice::from_ref(g),
            Self::PerEnd(v) => v,
        }
    }

    /// Whether the lower and the upper end are graded.
    pub fn ends(&self) -> (bool, bool) {
        self.grades().iter().fold((false, false), |(lo, hi), g| {
            (
                lo || matches!(g.toward, GradeEnd::Min | GradeEnd::Both),
                hi || matches!(g.toward, GradeEnd::Max | GradeEnd::Both),
            )
        })
    }
}

// By hand rather than `untagged`, so that a mistake inside a grade table is reported by the
// table's own error (the key that is unknown or missing), not as "no variant matched".
impl<'de> Deserialize<'de> for Grading {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Grading;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "a grade table { toward, first_step, growth } or an array of them, one per end",
                )
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                m: A,
            ) -> std::result::Result<Grading, A::Error> {
                Grade::deserialize(serde::de::value::MapAccessDeserializer::new(m))
                    .map(Grading::One)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                s: A,
            ) -> std::result::Result<Grading, A::Error> {
                Vec::<Grade>::deserialize(serde::de::value::SeqAccessDeserializer::new(s))
                    .map(Grading::PerEnd)
            }
        }
        d.deserialize_any(V)
    }
}

/// One axis of the state grid, in one of the forms of the module docs. A missing `min` or
/// `max` is the admissible set's bound on that axis (`P_FC`: 0 and `P_FC,max(0)` of eq. 26).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Lowest grid value (uniform and graded forms).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Highest grid value (uniform and graded forms).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Number of equally spaced points, `>= 2` (uniform and graded forms).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
    /// The grading of the end cell(s) (graded form).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grade: Option<Grading>,
    /// The nodes themselves, strictly increasing (explicit form; excludes the other keys).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<Vec<f64>>,
}

fn bad(name: &str, value: impl ToString, expected: impl Into<String>) -> Error {
    Error::InvalidParameter {
        name: name.to_string(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(", "))
}

impl AxisSpec {
    /// A uniform axis: `points` values over `[min, max]`.
    pub fn uniform(min: f64, max: f64, points: usize) -> Self {
        Self {
            min: Some(min),
            max: Some(max),
            points: Some(points),
            ..Self::default()
        }
    }

    /// An explicit list of nodes.
    pub fn explicit(nodes: Vec<f64>) -> Self {
        Self {
            nodes: Some(nodes),
            ..Self::default()
        }
    }

    /// The nodes of this axis; `name` is its dotted key (`grid.soc`) for messages, `lo` and
    /// `hi` the values of a missing `min` and `max`.
    pub fn nodes(&self, name: &str, lo: f64, hi: f64) -> Result<Vec<f64>> {
        if let Some(nodes) = &self.nodes {
            return self.explicit_nodes(name, nodes);
        }
        let min = self.min.unwrap_or(lo);
        let max = self.max.unwrap_or(hi);
        if !min.is_finite() {
            return Err(bad(&format!("{name}.min"), min, "a finite number"));
        }
        if !(max.is_finite() && max > min) {
            return Err(bad(
                &format!("{name}.max"),
                max,
                format!("a finite number > {name}.min = {min}"),
            ));
        }
        let points = self.points.ok_or_else(|| {
            bad(
                &format!("{name}.points"),
                "(missing)",
                format!("an integer >= 2 (or the explicit form {name}.nodes = [..])"),
            )
        })?;
        if !(2..=MAX_AXIS_NODES).contains(&points) {
            return Err(bad(
                &format!("{name}.points"),
                points,
                format!("an integer from 2 to {MAX_AXIS_NODES}"),
            ));
        }
        let base = Axis::uniform(min, max, points)
            .map_err(|e| bad(&format!("{name}.points"), points, e.to_string()))?;
        let base = base.points().to_vec();
        match &self.grade {
            None => Ok(base),
            Some(g) => graded(&format!("{name}.grade"), &base, g),
        }
    }

    fn explicit_nodes(&self, name: &str, nodes: &[f64]) -> Result<Vec<f64>> {
        for (key, set) in [
            ("min", self.min.is_some()),
            ("max", self.max.is_some()),
            ("points", self.points.is_some()),
            ("grade", self.grade.is_some()),
        ] {
            if set {
                return Err(bad(
                    &format!("{name}.{key}"),
                    "(set)",
                    format!("unset when {name}.nodes is given (the nodes are the whole axis)"),
                ));
            }
        }
        let key = format!("{name}.nodes");
        if nodes.len() < 2 || nodes.len() > MAX_AXIS_NODES {
            return Err(bad(
                &key,
                list(nodes),
                format!("from 2 to {MAX_AXIS_NODES} values"),
            ));
        }
        if let Some(k) = nodes.iter().position(|x| !x.is_finite()) {
            return Err(bad(&format!("{key}[{k}]"), nodes[k], "a finite number"));
        }
        if let Some(k) = nodes.windows(2).position(|w| w[1] <= w[0]) {
            return Err(bad(
                &format!("{key}[{}]", k + 1),
                nodes[k + 1],
                format!(
                    "a value > {key}[{k}] = {} (the nodes must be strictly increasing)",
                    nodes[k]
                ),
            ));
        }
        Ok(nodes.to_vec())
    }
}

/// The offsets from the graded end of grade `g` (key `name`) inside a cell of width `width`.
fn grade_offsets(name: &str, width: f64, g: &Grade) -> Result<Vec<f64>> {
    if !(g.growth.is_finite() && g.growth > 1.0 && g.growth <= 10.0) {
        return Err(bad(
            &format!("{name}.growth"),
            g.growth,
            "a ratio of successive steps in (1, 10]",
        ));
    }
    if !(g.first_step.is_finite() && g.first_step > 0.0 && g.first_step < width / 2.0) {
        return Err(bad(
            &format!("{name}.first_step"),
            g.first_step,
            format!("a step > 0 and below half the uniform step {width} (the graded cell's width)"),
        ));
    }
    let mut offsets = Vec::new();
    let (mut q, mut h) = (g.first_step, g.first_step);
    // Bounded: a first step of 1e-300 with a growth of 1.0000001 would push billions of offsets
    // before the node count below is checked.
    while width - q >= h * g.growth && offsets.len() <= MAX_AXIS_NODES {
        offsets.push(q);
        h *= g.growth;
        q += h;
    }
    if offsets.len() > MAX_AXIS_NODES {
        return Err(bad(
            &format!("{name}.first_step"),
            g.first_step,
            format!("a step that gives at most {MAX_AXIS_NODES} nodes"),
        ));
    }
    Ok(offsets)
}

/// The uniform nodes `base` with the end cell(s) graded by `grading`; `name` is the grade's key.
fn graded(name: &str, base: &[f64], grading: &Grading) -> Result<Vec<f64>> {
    let n = base.len();
    let per_end = matches!(grading, Grading::PerEnd(_));
    if grading.grades().is_empty() {
        return Err(bad(
            name,
            "[]",
            "a grade table, or an array of one or two of them",
        ));
    }
    let (mut lower, mut upper): (Option<Vec<f64>>, Option<Vec<f64>>) = (None, None);
    for (k, g) in grading.grades().iter().enumerate() {
        let key = if per_end {
            format!("{name}[{k}]")
        } else {
            name.to_string()
        };
        // The cell graded: the first (toward min) or the last (toward max).
        let lo = matches!(g.toward, GradeEnd::Min | GradeEnd::Both);
        let hi = matches!(g.toward, GradeEnd::Max | GradeEnd::Both);
        if (lo && lower.is_some()) || (hi && upper.is_some()) {
            return Err(bad(
                &format!("{key}.toward"),
                format!("{:?}", g.toward).to_lowercase(),
                "an end that no other grade of this axis grades (each end at most once)",
            ));
        }
        if lo && hi && n == 2 {
            return Err(bad(
                &format!("{key}.toward"),
                "both",
                "min or max on an axis of 2 points (both ends grade the same cell)",
            ));
        }
        let width = if hi && !lo {
            base[n - 1] - base[n - 2]
        } else {
            base[1] - base[0]
        };
        let offsets = grade_offsets(&key, width, g)?;
        if lo {
            lower = Some(offsets.clone());
        }
        if hi {
            upper = Some(offsets);
        }
    }
    if n == 2 && lower.is_some() && upper.is_some() {
        return Err(bad(
            &format!("{name}[1].toward"),
            "max",
            "min or max on an axis of 2 points (both ends grade the same cell)",
        ));
    }
    let (lower, upper) = (lower.unwrap_or_default(), upper.unwrap_or_default());
    let mut nodes = Vec::with_capacity(n + lower.len() + upper.len());
    nodes.push(base[0]);
    nodes.extend(lower.iter().map(|o| base[0] + o));
    nodes.extend_from_slice(&base[1..n - 1]);
    nodes.extend(upper.iter().rev().map(|o| base[n - 1] - o));
    nodes.push(base[n - 1]);
    if nodes.len() > MAX_AXIS_NODES {
        return Err(bad(
            name,
            nodes.len(),
            format!("a grading that gives at most {MAX_AXIS_NODES} nodes"),
        ));
    }
    Ok(nodes)
}

/// `nodes` with the midpoint of every cell inserted, `levels` times.
pub fn split_cells(nodes: &[f64], levels: u32) -> Vec<f64> {
    let mut nodes = nodes.to_vec();
    for _ in 0..levels {
        let mut fine = Vec::with_capacity(2 * nodes.len());
        for w in nodes.windows(2) {
            fine.push(w[0]);
            fine.push(0.5 * (w[0] + w[1]));
        }
        fine.push(nodes[nodes.len() - 1]);
        nodes = fine;
    }
    nodes
}

/// The state grid (Section 5.1): `(SOC, M_FR, P_FC)`.
///
/// The default ([`GridConfig::default`]) is the tool's own grid: the paper's steps, with the
/// SOC axis graded toward `SOC_min` (first step 0.0005, growth 1.5: eight nodes in the first
/// cell) and toward `SOC_max` (first step 0.002, growth 1.5: five nodes from 0.798 to 0.774),
/// 26 SOC nodes instead of 13, the fuel axis toward `M_FR,min` (first step 0.005 g, growth
/// 1.5: 23 nodes instead of 15), and 46 `P_FC` nodes (step 17.7 W) instead of 51:
/// 26 x 23 x 46 = 27 508 nodes; chosen by the axis study of docs/accuracy.md (measured with
/// the control-variate estimator of the closed-loop mean, on 40 random starts).
/// [`GridConfig::paper`] is the paper's uniform grid (`configs/paper.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// SOC axis \[-\].
    pub soc: AxisSpec,
    /// Hydrogen axis \[g\].
    pub fuel_g: AxisSpec,
    /// Fuel cell load axis \[W\]; a missing `max` is `P_FC,max(0)` of eq. (26), 795 W.
    pub p_fc: AxisSpec,
    /// Old form of `grid.p_fc.points` (still read; folded into `[grid.p_fc]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_fc_points: Option<usize>,
    /// Old form of `grid.p_fc.max` \[W\] (still read; folded into `[grid.p_fc]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_fc_max_w: Option<f64>,
    /// The most nodes a grid may have (default [`DEFAULT_MAX_NODES`]): a larger grid is
    /// refused before anything is allocated, with its memory estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_nodes: Option<usize>,
}

/// The default of `grid.max_nodes`: 1 000 000 nodes, about 18 GiB of solver memory at
/// [`BYTES_PER_NODE`] (the machine this was measured on has 24 GB).
pub const DEFAULT_MAX_NODES: usize = 1_000_000;

/// Solver memory per grid node on the default mission (69 disturbance states, 3 controls),
/// measured: 439 MiB peak for the 24 633-node default grid, 2.9 GiB for 147 741 nodes
/// (`suav bench`, docs/performance.md): about 18 KiB.
pub const BYTES_PER_NODE: usize = 18 * 1024;

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            soc: AxisSpec {
                grade: Some(Grading::PerEnd(vec![
                    Grade {
                        toward: GradeEnd::Min,
                        first_step: 0.0005,
                        growth: 1.5,
                    },
                    Grade {
                        toward: GradeEnd::Max,
                        first_step: 0.002,
                        growth: 1.5,
                    },
                ])),
                ..AxisSpec::uniform(0.2, 0.8, 13)
            },
            fuel_g: AxisSpec {
                grade: Some(Grading::One(Grade {
                    toward: GradeEnd::Min,
                    first_step: 0.005,
                    growth: 1.5,
                })),
                ..AxisSpec::uniform(2.0, 9.0, 15)
            },
            p_fc: AxisSpec {
                min: Some(0.0),
                points: Some(46),
                ..AxisSpec::default()
            },
            ..Self::paper()
        }
    }
}

impl GridConfig {
    /// The paper's uniform grid: SOC 0.2:0.05:0.8 (13 points), M_FR 2:0.5:9 g (15 points),
    /// P_FC 51 points over `[0, P_FC,max(0)]` (paper-notes: the figures suggest 51).
    pub fn paper() -> Self {
        Self {
            soc: AxisSpec::uniform(0.2, 0.8, 13),
            fuel_g: AxisSpec::uniform(2.0, 9.0, 15),
            p_fc: AxisSpec {
                min: Some(0.0),
                points: Some(51),
                ..AxisSpec::default()
            },
            p_fc_points: None,
            p_fc_max_w: None,
            max_nodes: None,
        }
    }

    /// Folds the old keys `grid.p_fc_points` and `grid.p_fc_max_w` into `[grid.p_fc]`
    /// (`points` and `max`), so that the effective configuration has one form. An explicit
    /// `grid.p_fc.nodes` beside an old key is an error.
    pub fn normalize(&mut self) -> Result<()> {
        if self.p_fc.nodes.is_some() {
            if let Some(p) = self.p_fc_points {
                return Err(bad(
                    "grid.p_fc_points",
                    p,
                    "unset when grid.p_fc.nodes is given",
                ));
            }
            if let Some(m) = self.p_fc_max_w {
                return Err(bad(
                    "grid.p_fc_max_w",
                    m,
                    "unset when grid.p_fc.nodes is given",
                ));
            }
        }
        if let Some(p) = self.p_fc_points.take() {
            self.p_fc.points = Some(p);
        }
        if let Some(m) = self.p_fc_max_w.take() {
            self.p_fc.max = Some(m);
        }
        Ok(())
    }

    /// The P_FC axis with the old keys applied (see [`GridConfig::normalize`]).
    fn p_fc_spec(&self) -> Result<AxisSpec> {
        let mut g = self.clone();
        g.normalize()?;
        Ok(g.p_fc)
    }

    /// The nodes of the three axes `[SOC, M_FR, P_FC]`; missing bounds are the admissible
    /// set's (`params.limits`, and `[0, P_FC,max(0)]`).
    pub fn axis_nodes(&self, params: &SuavParams) -> Result<[Vec<f64>; 3]> {
        let l = &params.limits;
        let pmax = crate::components::fuel_cell::max_load_power_w(&params.fuel_cell, 0.0);
        let p_fc = self.p_fc_spec()?;
        let key = if self.p_fc_max_w.is_some() || self.p_fc_points.is_some() {
            "grid.p_fc (grid.p_fc_points, grid.p_fc_max_w)"
        } else {
            "grid.p_fc"
        };
        let axes = [
            self.soc.nodes("grid.soc", l.soc_min, l.soc_max)?,
            self.fuel_g
                .nodes("grid.fuel_g", l.fuel_min_g, l.fuel_max_g)?,
            p_fc.nodes(key, 0.0, pmax)?,
        ];
        let limit = self.max_nodes.unwrap_or(DEFAULT_MAX_NODES);
        let n: usize = axes.iter().map(Vec::len).product();
        if n > limit {
            return Err(bad(
                "grid.max_nodes",
                limit,
                format!(
                    "at least the grid's {} x {} x {} = {n} nodes, which need about {:.1} GiB \
                     (about {} KiB per node on the default mission); a coarser grid, or a \
                     larger grid.max_nodes on a machine with that memory",
                    axes[0].len(),
                    axes[1].len(),
                    axes[2].len(),
                    (n as f64 * BYTES_PER_NODE as f64) / f64::from(1u32 << 30),
                    BYTES_PER_NODE / 1024
                ),
            ));
        }
        Ok(axes)
    }

    /// Checks the axes (each form's rules; see [`AxisSpec::nodes`]).
    pub fn check(&self, params: &SuavParams) -> Result<()> {
        self.axis_nodes(params).map(|_| ())
    }

    /// The state grid `(SOC, M_FR, P_FC)`.
    pub fn grid(&self, params: &SuavParams) -> Result<Grid> {
        let [s, f, p] = self.axis_nodes(params)?;
        Ok(Grid::new(vec![
            Axis::new(s)?,
            Axis::new(f)?,
            Axis::new(p)?,
        ])?)
    }

    /// The grid with every cell of the axes selected by `which` (`[SOC, M_FR, P_FC]`) split
    /// `levels` times (the midpoints inserted: `suav bench --refine N` halves the SOC and P_FC
    /// steps `N` times), as explicit nodes.
    pub fn refined(&self, params: &SuavParams, levels: u32, which: [bool; 3]) -> Result<Self> {
        let mut axes = self.axis_nodes(params)?;
        for (nodes, split) in axes.iter_mut().zip(which) {
            if split {
                *nodes = split_cells(nodes, levels);
            }
        }
        let [s, f, p] = axes;
        Ok(Self {
            soc: AxisSpec::explicit(s),
            fuel_g: AxisSpec::explicit(f),
            p_fc: AxisSpec::explicit(p),
            p_fc_points: None,
            p_fc_max_w: None,
            max_nodes: self.max_nodes,
        })
    }

    /// The same grid with every axis given as explicit nodes (how a refined or resolved grid
    /// is written back into a configuration).
    pub fn explicit(&self, params: &SuavParams) -> Result<Self> {
        self.refined(params, 0, [false; 3])
    }

    /// A grid of the given nodes.
    pub fn from_nodes(soc: Vec<f64>, fuel_g: Vec<f64>, p_fc: Vec<f64>) -> Self {
        Self {
            soc: AxisSpec::explicit(soc),
            fuel_g: AxisSpec::explicit(fuel_g),
            p_fc: AxisSpec::explicit(p_fc),
            p_fc_points: None,
            p_fc_max_w: None,
            max_nodes: None,
        }
    }

    /// A short description of the axes (`20 x 15 x 51 = 15300 nodes, SOC graded toward min`).
    pub fn describe(&self, params: &SuavParams) -> Result<String> {
        let [s, f, p] = self.axis_nodes(params)?;
        let form = |a: &AxisSpec| match (&a.nodes, &a.grade) {
            (Some(_), _) => "explicit",
            (None, Some(g)) => match g.ends() {
                (true, false) => "graded toward min",
                (false, true) => "graded toward max",
                _ => "graded toward both ends",
            },
            (None, None) => "uniform",
        };
        Ok(format!(
            "{} x {} x {} = {} nodes (SOC {}, M_FR {}, P_FC {})",
            s.len(),
            f.len(),
            p.len(),
            s.len() * f.len() * p.len(),
            form(&self.soc),
            form(&self.fuel_g),
            form(&self.p_fc)
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn p() -> SuavParams {
        SuavParams::default()
    }

    #[test]
    fn paper_grid_is_uniform() {
        let [s, f, pf] = GridConfig::paper().axis_nodes(&p()).unwrap();
        assert_eq!(s.len(), 13);
        assert_eq!(f.len(), 15);
        assert_eq!(pf.len(), 51);
        assert_relative_eq!(s[1], 0.25, epsilon = 1e-15);
        assert_relative_eq!(pf[50], 795.0, epsilon = 1e-3);
    }

    /// A hand-graded axis (0.2, 0.201, 0.203, ..., 0.25, then every 0.05) as the rule
    /// generates it from a first step of 0.001; the default starts at 0.0005.
    #[test]
    fn graded_soc_axis() {
        let g = GridConfig {
            soc: AxisSpec {
                grade: Some(
                    Grade {
                        toward: GradeEnd::Min,
                        first_step: 0.001,
                        growth: 1.5,
                    }
                    .into(),
                ),
                ..AxisSpec::uniform(0.2, 0.8, 13)
            },
            ..GridConfig::paper()
        };
        let [s, _, _] = g.axis_nodes(&p()).unwrap();
        let expect = [
            0.2,
            0.201,
            0.2025,
            0.20475,
            0.208125,
            0.2131875,
            0.22078125,
            0.232171875,
            0.25,
        ];
        assert_eq!(s.len(), 20);
        for (a, b) in s.iter().zip(expect) {
            assert_relative_eq!(*a, b, epsilon = 1e-12);
        }
        // The uniform nodes above the graded cell are the paper's, to the bit.
        let [u, _, _] = GridConfig::paper().axis_nodes(&p()).unwrap();
        assert_eq!(&s[8..], &u[1..]);
        let [d, _, _] = GridConfig::default().axis_nodes(&p()).unwrap();
        assert_eq!(d.len(), 26);
        assert_relative_eq!(d[1], 0.2005, epsilon = 1e-15);
        // toward SOC_max: offsets 0.002, 0.005, 0.0095, 0.01625, 0.026375 (the next, 0.04156,
        // would leave 0.0084 < the next step 0.0228)
        for (k, o) in [0.002, 0.005, 0.0095, 0.01625, 0.026375].iter().enumerate() {
            assert_relative_eq!(d[24 - k], 0.8 - o, epsilon = 1e-12);
        }
        assert_relative_eq!(d[19], 0.75, epsilon = 1e-12);
    }

    /// One grade per end: each end as its own grade alone would make it, the uniform nodes
    /// between them kept; the array form parses from TOML; two grades of one end, an empty
    /// array, and a mistake inside a table are refused with the key.
    #[test]
    fn one_grade_per_end() {
        let lo = Grade {
            toward: GradeEnd::Min,
            first_step: 0.1,
            growth: 2.0,
        };
        let hi = Grade {
            toward: GradeEnd::Max,
            first_step: 0.05,
            growth: 3.0,
        };
        let axis = |g: Grading| {
            AxisSpec {
                grade: Some(g),
                ..AxisSpec::uniform(0.0, 4.0, 5)
            }
            .nodes("x", 0.0, 1.0)
        };
        let both = axis(Grading::PerEnd(vec![lo.clone(), hi.clone()])).unwrap();
        let only_lo = axis(lo.clone().into()).unwrap();
        let only_hi = axis(hi.clone().into()).unwrap();
        // lower: 0.1, 0.3; upper: 0.05, 0.2 from 4 (0.65 would leave 0.35 < 1.35)
        assert_eq!(&both[..4], &only_lo[..4]);
        assert_eq!(&both[both.len() - 4..], &only_hi[only_hi.len() - 4..]);
        assert_eq!(both.len(), 5 + 2 + 2);
        assert_relative_eq!(both[both.len() - 2], 3.95, epsilon = 1e-12);
        assert_relative_eq!(both[both.len() - 3], 3.8, epsilon = 1e-12);
        let e = axis(Grading::PerEnd(vec![lo.clone(), lo.clone()]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.grade[1].toward") && e.contains("at most once"),
            "{e}"
        );
        let e = axis(Grading::PerEnd(vec![])).unwrap_err().to_string();
        assert!(e.contains("x.grade") && e.contains("[]"), "{e}");
        let bad_step = Grade {
            first_step: 0.9,
            ..hi
        };
        let e = axis(Grading::PerEnd(vec![lo, bad_step]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.grade[1].first_step"), "{e}");
        let parsed: AxisSpec = toml::from_str(
            "min = 0.0\nmax = 4.0\npoints = 5\n\
             grade = [{ toward = \"min\", first_step = 0.1, growth = 2.0 }, \
             { toward = \"max\", first_step = 0.05, growth = 3.0 }]\n",
        )
        .unwrap();
        assert_eq!(parsed.nodes("x", 0.0, 1.0).unwrap(), both);
        let typo = toml::from_str::<AxisSpec>(
            "min = 0.0\nmax = 4.0\npoints = 5\ngrade = [{ toward = \"min\", first_stp = 0.1 }]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(typo.contains("first_stp"), "{typo}");
    }

    #[test]
    fn grading_both_ends_is_symmetric() {
        let a = AxisSpec {
            grade: Some(
                Grade {
                    toward: GradeEnd::Both,
                    first_step: 0.1,
                    growth: 2.0,
                }
                .into(),
            ),
            ..AxisSpec::uniform(0.0, 4.0, 5)
        };
        let n = a.nodes("x", 0.0, 1.0).unwrap();
        // cell width 1: offsets 0.1, 0.3 (0.7 would leave 0.3 < 0.8)
        assert_eq!(n.len(), 5 + 4);
        assert_relative_eq!(n[1], 0.1, epsilon = 1e-12);
        assert_relative_eq!(n[2], 0.3, epsilon = 1e-12);
        assert_relative_eq!(n[n.len() - 2], 3.9, epsilon = 1e-12);
        assert_relative_eq!(n[n.len() - 3], 3.7, epsilon = 1e-12);
        assert!(n.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn explicit_nodes_and_their_rejections() {
        let a = AxisSpec::explicit(vec![0.2, 0.21, 0.5, 0.8]);
        assert_eq!(a.nodes("grid.soc", 0.0, 1.0).unwrap().len(), 4);
        let e = AxisSpec::explicit(vec![0.2, 0.5, 0.5])
            .nodes("grid.soc", 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("grid.soc.nodes[2]") && e.contains("strictly increasing"),
            "{e}"
        );
        let e = AxisSpec::explicit(vec![0.2])
            .nodes("grid.soc", 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.soc.nodes") && e.contains("from 2"), "{e}");
        let e = AxisSpec::explicit(vec![0.2, f64::NAN])
            .nodes("grid.soc", 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.soc.nodes[1]"), "{e}");
        let e = AxisSpec {
            points: Some(5),
            ..AxisSpec::explicit(vec![0.2, 0.8])
        }
        .nodes("grid.soc", 0.0, 1.0)
        .unwrap_err()
        .to_string();
        assert!(e.contains("grid.soc.points") && e.contains("unset"), "{e}");
    }

    #[test]
    fn uniform_and_graded_rejections_name_the_key() {
        let e = AxisSpec::uniform(0.2, 0.8, 1)
            .nodes("grid.soc", 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.soc.points"), "{e}");
        let e = AxisSpec::uniform(0.8, 0.2, 5)
            .nodes("grid.soc", 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("grid.soc.max") && e.contains("0.2"), "{e}");
        let e = AxisSpec {
            points: None,
            ..AxisSpec::uniform(0.2, 0.8, 5)
        }
        .nodes("grid.soc", 0.0, 1.0)
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("grid.soc.points") && e.contains("missing"),
            "{e}"
        );
        for (first, growth, key) in [
            (0.0, 1.5, "first_step"),
            (0.2, 1.5, "first_step"),
            (f64::NAN, 1.5, "first_step"),
            (0.01, 1.0, "growth"),
            (0.01, 0.5, "growth"),
        ] {
            let e = AxisSpec {
                grade: Some(
                    Grade {
                        toward: GradeEnd::Min,
                        first_step: first,
                        growth,
                    }
                    .into(),
                ),
                ..AxisSpec::uniform(0.2, 0.8, 4)
            }
            .nodes("grid.soc", 0.0, 1.0)
            .unwrap_err()
            .to_string();
            assert!(e.contains(&format!("grid.soc.grade.{key}")), "{e}");
        }
    }

    #[test]
    fn missing_bounds_are_the_admissible_sets() {
        let a = AxisSpec {
            points: Some(3),
            ..AxisSpec::default()
        };
        assert_eq!(a.nodes("x", 1.0, 3.0).unwrap(), vec![1.0, 2.0, 3.0]);
    }

    #[test]
    fn old_p_fc_keys_fold_into_the_table() {
        let mut g = GridConfig {
            p_fc_points: Some(21),
            p_fc_max_w: Some(800.0),
            ..GridConfig::paper()
        };
        let [_, _, pf] = g.axis_nodes(&p()).unwrap();
        assert_eq!(pf.len(), 21);
        assert_relative_eq!(pf[20], 800.0);
        g.normalize().unwrap();
        assert_eq!(g.p_fc.points, Some(21));
        assert_eq!(g.p_fc.max, Some(800.0));
        assert!(g.p_fc_points.is_none() && g.p_fc_max_w.is_none());
        let mut g = GridConfig {
            p_fc: AxisSpec::explicit(vec![0.0, 800.0]),
            p_fc_points: Some(21),
            ..GridConfig::paper()
        };
        let e = g.normalize().unwrap_err().to_string();
        assert!(e.contains("grid.p_fc_points"), "{e}");
    }

    #[test]
    fn refined_halves_every_step() {
        let g = GridConfig::paper().refined(&p(), 1, [true; 3]).unwrap();
        let [s, f, pf] = g.axis_nodes(&p()).unwrap();
        assert_eq!((s.len(), f.len(), pf.len()), (25, 29, 101));
        assert_relative_eq!(s[1], 0.225, epsilon = 1e-15);
        let same = GridConfig::default().explicit(&p()).unwrap();
        assert_eq!(
            same.grid(&p()).unwrap(),
            GridConfig::default().grid(&p()).unwrap()
        );
    }
}
