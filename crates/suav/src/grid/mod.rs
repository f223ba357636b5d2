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

mod axis;

pub use axis::{AxisSpec, Grade, GradeEnd, Grading, MAX_AXIS_NODES, split_cells};

use crate::Result;
use crate::params::SuavParams;
use axis::bad;
use sdcoc::{Axis, Grid};
use serde::{Deserialize, Serialize};

/// The state grid (Section 5.1): `(SOC, M_FR, P_FC)`.
///
/// The default ([`GridConfig::default`]) is the tool's own grid: the SOC axis with nine equally
/// spaced points (step 0.075 instead of 0.05) graded toward `SOC_min` (first step 0.0005,
/// growth 1.5: nine nodes in the first cell) and toward `SOC_max` (first step 0.002, growth
/// 1.5: six nodes from 0.798 to 0.758), 24 SOC nodes instead of 13, the fuel axis with five
/// equally spaced points (step 1.75 g instead of 0.5 g) graded toward `M_FR,min` (first step
/// 0.005 g, growth 1.5: 16 nodes instead of 15), and 46 `P_FC` nodes (step 17.7 W) instead of
/// 51: 24 x 16 x 46 = 17 664 nodes; chosen by the axis study of docs/accuracy.md (measured
/// with the control-variate estimator of the closed-loop mean, on 40 random starts).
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
/// measured: 439 MiB peak for a 24 633-node grid (an earlier default), 2.9 GiB for 147 741 nodes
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
                ..AxisSpec::uniform(0.2, 0.8, 9)
            },
            fuel_g: AxisSpec {
                grade: Some(Grading::One(Grade {
                    toward: GradeEnd::Min,
                    first_step: 0.005,
                    growth: 1.5,
                })),
                ..AxisSpec::uniform(2.0, 9.0, 5)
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
        assert_eq!(d.len(), 24);
        assert_relative_eq!(d[1], 0.2005, epsilon = 1e-15);
        // toward SOC_min, in the first cell (step 0.075): offsets 0.0005 * (1 + 1.5 + ...), nine
        // nodes up to 0.23744 (the next, 0.25667, would leave 0.0183 < the next step 0.0288)
        assert_relative_eq!(
            d[9],
            0.2 + 0.0005 * (1.5f64.powi(9) - 1.0) / 0.5,
            epsilon = 1e-12
        );
        assert_relative_eq!(d[10], 0.275, epsilon = 1e-12);
        // toward SOC_max: offsets 0.002, 0.005, 0.0095, 0.01625, 0.026375, 0.0415625 (the
        // next, 0.0643, would leave 0.0107 < the next step 0.0342)
        for (k, o) in [0.002, 0.005, 0.0095, 0.01625, 0.026375, 0.0415625]
            .iter()
            .enumerate()
        {
            assert_relative_eq!(d[22 - k], 0.8 - o, epsilon = 1e-12);
        }
        assert_relative_eq!(d[16], 0.725, epsilon = 1e-12);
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
