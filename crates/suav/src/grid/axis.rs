//! One axis of the state grid (paper Section 5.1) in the configuration: the uniform, explicit
//! and graded forms of the module docs of [`super`], their validation (every message names the
//! key), and the grading rule.

use crate::{Error, Result};
use sdcoc::Axis;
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

/// The error of key `name` with `value`, and what was expected.
pub(super) fn bad(name: &str, value: impl ToString, expected: impl Into<String>) -> Error {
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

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
}
