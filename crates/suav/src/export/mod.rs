//! The policy exported for a flight controller (issue 18): the *table* export of the lookahead
//! policy `u_*(x, w_i)` of the paper's Section 4 (the control "determined off-line through
//! value iterations; this control policy is then deployed onboard"), in the packed format of
//! [`sdcoc_onboard`], written as C99 ([`c`]) or as a `no_std` Rust `static` ([`rust`]).
//!
//! **What is exported and why.** At every grid node `x_k` and every disturbance state `w_i`
//! (the occupied cells of the operating-variable chain, Section 3.3) the control the in-memory
//! policy ([`sdcoc::policy::Policy::control`]: the one-step lookahead on the converged value,
//! the expectation over the next cell taken with the chain) chooses there; so the chain itself
//! is not needed onboard, only the current cell. Beside the controls: the state grid's axes
//! (`SOC`, `M_FR` \[g\], `P_FC` \[W\]), the chain's cell edges (`P_M` \[W\], climb angle \[deg\])
//! with each cell's disturbance state (an unoccupied cell maps to the nearest occupied one, as
//! [`crate::experiment::states_of_samples`] does), and the admissible box of `G` (eq. 33) per
//! disturbance state, whose `P_FC` bound is `P_FC,max(gamma)` of eq. (26). Nodes where
//! `(x_k, w_i)` is inadmissible get the lookahead's control too (the lookahead is defined
//! there), so that a state inside `G` whose nearest node is outside still has one.
//!
//! **Between nodes** the export carries one rule, [`Rule::Nearest`] or [`Rule::Vote`]
//! (measured in closed loop by [`flight`]). **The cell** is chosen from the measured `P_M` and
//! climb angle through a hysteresis ([`sdcoc_onboard::CellFilter`]): the previous cell's bin
//! of an axis is kept while the measurement stays within `margin` of it. The tables are
//! single precision (the Cortex-M4's FPU): nodes, edges and bounds are the `f64` values
//! rounded to `f32`.

pub mod c;
pub mod decision;
pub mod flight;
pub mod lookahead;
pub mod rust;

use crate::Result;
use crate::problem::SuavProblem;
use crate::settings::bad;
use rayon::prelude::*;
use sdcoc::markov::EstimatedChain;
use sdcoc::policy::{NO_CONTROL, Policy, choose};
use sdcoc::{Problem, Solution};
pub use sdcoc_onboard::{Packing, Rule};
use sdcoc_onboard::{Table, pack_into};
use serde::Serialize;

/// The formats `suav export` writes. New formats are new variants (the enum is
/// `non_exhaustive`), each with its own writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Format {
    /// A C99 header and source ([`c`]).
    C,
    /// A Rust source holding a `static` [`sdcoc_onboard::Table`] ([`rust`]).
    Rust,
    /// A MATLAB MAT-file (v7) of the whole solution: value, policy, axes, chain
    /// ([`crate::matfile`]).
    Mat,
}

/// Settings of a table export.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// How the controls are packed (default base 3, 1.6 bits per control).
    pub packing: Packing,
    /// The rule between nodes (default [`Rule::Nearest`]).
    pub rule: Rule,
    /// The hysteresis margins of the cell mapping, one per chain axis, in the axis' unit
    /// (`P_M` \[W\], climb angle \[deg\]); default a quarter of each axis' narrowest bin.
    pub margin: Option<Vec<f32>>,
    /// At nodes where all controls tie (see [`PolicyExport::tied`]) store the control of the
    /// nearest node (fewest grid steps, same disturbance state) where they do not, instead of
    /// the tie-break's neutral control (default true). Between nodes, a state next to such a
    /// node (just above `SOC_min`) then gets the control of the states that can still be
    /// saved; at the node itself every control is optimal.
    pub fill_tied: bool,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            packing: Packing::Base3,
            rule: Rule::Nearest,
            margin: None,
            fill_tied: true,
        }
    }
}

/// The table export of a policy, owned (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyExport {
    /// The state axes' names, with units.
    pub axis_names: Vec<String>,
    /// The state axes' nodes.
    pub axes: Vec<Vec<f32>>,
    /// The chain axes' names, with units.
    pub edge_names: Vec<String>,
    /// The chain axes' bin edges.
    pub edges: Vec<Vec<f32>>,
    /// The disturbance state of each chain cell.
    pub cell_to_w: Vec<u16>,
    /// The chain cell of each disturbance state.
    pub w_cell: Vec<usize>,
    /// The lower corner of `G` per disturbance state, `[w][coordinate]`.
    pub g_lo: Vec<f32>,
    /// The upper corner of `G` per disturbance state.
    pub g_hi: Vec<f32>,
    /// The control index at each `(w, node)`, `w * n_nodes + node`, unpacked.
    pub codes: Vec<u8>,
    /// Whether all controls tie at `(w, node)` (`max Q - min Q <= policy_epsilon`: the
    /// choice there does not matter to the value, typically a node where every control leaves
    /// `G` in one step), laid out as `codes`.
    pub tied: Vec<bool>,
    /// The same, packed by `packing`.
    pub packed: Vec<u8>,
    /// The packing.
    pub packing: Packing,
    /// The rule between nodes.
    pub rule: Rule,
    /// The number of controls.
    pub n_controls: u8,
    /// The neutral control.
    pub neutral: u8,
    /// The value `u` of each control index (`-1, 0, +1`).
    pub control_values: Vec<i8>,
    /// The hysteresis margins, one per chain axis.
    pub margin: Vec<f32>,
}

/// The borrowed slices a [`Table`] needs, held while it is used.
pub struct TableView<'a> {
    export: &'a PolicyExport,
    axes: Vec<&'a [f32]>,
    edges: Vec<&'a [f32]>,
}

impl TableView<'_> {
    /// The table.
    pub fn table(&self) -> Table<'_> {
        let e = self.export;
        Table {
            n_controls: e.n_controls,
            neutral: e.neutral,
            packing: e.packing,
            rule: e.rule,
            axes: &self.axes,
            edges: &self.edges,
            cell_to_w: &e.cell_to_w,
            g_lo: &e.g_lo,
            g_hi: &e.g_hi,
            controls: &e.packed,
        }
    }
}

/// Sizes of an export \[bytes\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sizes {
    /// Grid nodes.
    pub nodes: usize,
    /// Disturbance states.
    pub disturbances: usize,
    /// Chain cells.
    pub cells: usize,
    /// The packed controls.
    pub controls_bytes: usize,
    /// Axes, edges, the cell map and the boxes of `G`.
    pub other_bytes: usize,
    /// All tables, per 10,000 grid nodes.
    pub bytes_per_10k_nodes: f64,
}

impl PolicyExport {
    /// The export of the lookahead policy of `solution` for `problem`, whose disturbance state
    /// `i` is the chain cell `cells[i]` of `chain` (as in a solution folder).
    pub fn build(
        problem: &SuavProblem,
        solution: &Solution,
        chain: &EstimatedChain,
        cells: &[usize],
        opts: &ExportOptions,
    ) -> Result<Self> {
        let n_controls = problem.n_controls();
        let max_c = match opts.packing {
            Packing::TwoBit => 4,
            Packing::Base3 => 3,
        };
        if n_controls > max_c {
            return Err(bad(
                "export packing",
                format!("{:?}", opts.packing),
                &format!("a packing that holds {n_controls} controls"),
            ));
        }
        check_states(problem, solution, cells)?;
        let (codes, tied) = controls(problem, solution, opts.fill_tied)?;
        let mut packed = vec![0u8; Table::packed_len(opts.packing, codes.len())];
        pack_into(opts.packing, &codes, &mut packed)
            .map_err(|e| bad("export packing", format!("{e:?}"), "controls that fit"))?;
        let cm = CellMap::build(problem, chain, cells, opts.margin.as_deref())?;
        let out = Self {
            axis_names: vec!["soc".into(), "m_fr_g".into(), "p_fc_w".into()],
            axes: solution
                .grid
                .axes()
                .iter()
                .map(|a| a.points().iter().map(|&p| p as f32).collect())
                .collect(),
            edge_names: cm.edge_names,
            edges: cm.edges,
            cell_to_w: cm.cell_to_w,
            w_cell: cells.to_vec(),
            g_lo: cm.g_lo,
            g_hi: cm.g_hi,
            codes,
            tied,
            packed,
            packing: opts.packing,
            rule: opts.rule,
            n_controls: n_controls as u8,
            neutral: problem.neutral_control() as u8,
            control_values: crate::problem::CONTROLS.to_vec(),
            margin: cm.margin,
        };
        out.view()
            .table()
            .check()
            .map_err(|e| bad("export table", format!("{e:?}"), "a consistent table"))?;
        Ok(out)
    }

    /// The borrowed view whose [`TableView::table`] evaluates this export.
    pub fn view(&self) -> TableView<'_> {
        TableView {
            export: self,
            axes: self.axes.iter().map(Vec::as_slice).collect(),
            edges: self.edges.iter().map(Vec::as_slice).collect(),
        }
    }

    /// The same export with another rule between nodes.
    pub fn with_rule(&self, rule: Rule) -> Self {
        Self {
            rule,
            ..self.clone()
        }
    }

    /// The number of admissible nodes without a tie whose exported control differs from the
    /// solution's own policy table ([`Solution::policy`], the greedy control computed by the
    /// solver), and the number of such nodes compared.
    pub fn differences_from_solution(&self, solution: &Solution) -> (usize, usize) {
        let mut diff = 0;
        let mut n = 0;
        for (k, &p) in solution.policy.iter().enumerate() {
            if p != NO_CONTROL && !self.tied.get(k).copied().unwrap_or(true) {
                n += 1;
                if self.codes.get(k).map(|&c| u32::from(c)) != Some(p) {
                    diff += 1;
                }
            }
        }
        (diff, n)
    }

    /// The export's sizes.
    pub fn sizes(&self) -> Sizes {
        let nodes: usize = self.axes.iter().map(Vec::len).product();
        let floats: usize = self.axes.iter().map(Vec::len).sum::<usize>()
            + self.edges.iter().map(Vec::len).sum::<usize>()
            + self.g_lo.len()
            + self.g_hi.len()
            + self.margin.len();
        let other = 4 * floats + 2 * self.cell_to_w.len();
        Sizes {
            nodes,
            disturbances: self.w_cell.len(),
            cells: self.cell_to_w.len(),
            controls_bytes: self.packed.len(),
            other_bytes: other,
            bytes_per_10k_nodes: (self.packed.len() + other) as f64 * 1e4 / nodes.max(1) as f64,
        }
    }
}

/// Refuses a `cells` list that is not one chain cell per disturbance state of `problem` and of
/// the solution's chain (at most `u16::MAX` of them, the exported index type).
pub(crate) fn check_states(
    problem: &SuavProblem,
    solution: &Solution,
    cells: &[usize],
) -> Result<()> {
    let nw = problem.n_disturbances();
    if cells.len() != nw || nw > usize::from(u16::MAX) || solution.chain.n_states() != nw {
        return Err(bad(
            "export disturbance states",
            cells.len(),
            &format!(
                "one chain cell per disturbance state of the problem ({nw}, the solution's chain {})",
                solution.chain.n_states()
            ),
        ));
    }
    Ok(())
}

/// The lookahead's control at every `(w, node)` (`w * n_nodes + node`) and whether all
/// controls tie there; tied nodes filled by [`fill_tied`] if `fill`.
fn controls(
    problem: &SuavProblem,
    solution: &Solution,
    fill: bool,
) -> Result<(Vec<u8>, Vec<bool>)> {
    let grid = &solution.grid;
    let policy = Policy::from_solution(problem, solution)?;
    let (nn, n_controls) = (grid.n_nodes(), problem.n_controls());
    let eps = solution.config.policy_epsilon;
    let per_w: Vec<(Vec<u8>, Vec<bool>)> = (0..problem.n_disturbances())
        .into_par_iter()
        .map(|w| {
            let mut x = vec![0.0; grid.dim()];
            let mut q = vec![0.0; n_controls];
            let mut codes = Vec::with_capacity(nn);
            let mut tied = Vec::with_capacity(nn);
            for k in 0..nn {
                grid.node_into(k, &mut x);
                policy.q_values(&x, w, &mut q);
                codes.push(choose(&q, problem.neutral_control(), eps) as u8);
                let hi = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let lo = q.iter().copied().fold(f64::INFINITY, f64::min);
                tied.push(hi - lo <= eps);
            }
            if fill {
                fill_tied(grid, &mut codes, &tied);
            }
            (codes, tied)
        })
        .collect();
    let codes = per_w.iter().flat_map(|(c, _)| c.iter().copied()).collect();
    let tied = per_w.iter().flat_map(|(_, t)| t.iter().copied()).collect();
    Ok((codes, tied))
}

/// What both export modes carry to map measurements to a disturbance state and to check `G`:
/// the chain's bin edges, each cell's disturbance state, the hysteresis margins and the box of
/// `G` per disturbance state (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct CellMap {
    /// The chain axes' names, with units.
    pub edge_names: Vec<String>,
    /// The chain axes' bin edges.
    pub edges: Vec<Vec<f32>>,
    /// The disturbance state of each chain cell.
    pub cell_to_w: Vec<u16>,
    /// The hysteresis margins, one per chain axis.
    pub margin: Vec<f32>,
    /// The lower corner of `G` per disturbance state, `[w][coordinate]`.
    pub g_lo: Vec<f32>,
    /// The upper corner of `G` per disturbance state.
    pub g_hi: Vec<f32>,
}

impl CellMap {
    /// The cell map of `chain` whose disturbance state `i` is cell `cells[i]`, with the
    /// hysteresis `margin` (default a quarter of each axis' narrowest bin).
    pub fn build(
        problem: &SuavProblem,
        chain: &EstimatedChain,
        cells: &[usize],
        margin: Option<&[f32]>,
    ) -> Result<Self> {
        let cg = chain.grid();
        let edges: Vec<Vec<f32>> = cg
            .axes()
            .iter()
            .map(|a| a.edges().iter().map(|&e| e as f32).collect())
            .collect();
        let centres: Vec<crate::hybrid::Operating> = (0..cg.n_cells())
            .map(|c| {
                let m = cg.centre(c);
                crate::hybrid::Operating {
                    p_m_w: m[0],
                    gamma_deg: m.get(1).copied().unwrap_or(0.0),
                }
            })
            .collect();
        let cell_to_w = crate::experiment::states_of_samples(chain, cells, &centres)
            .into_iter()
            .map(|w| w as u16)
            .collect();
        let l = &problem.model().params.limits;
        let nw = problem.n_disturbances();
        let mut g_lo = Vec::with_capacity(3 * nw);
        let mut g_hi = Vec::with_capacity(3 * nw);
        for w in 0..nw {
            let fc_max = problem.model().fc_max_w(problem.operating(w).gamma_deg);
            g_lo.extend([l.soc_min as f32, l.fuel_min_g as f32, 0.0]);
            g_hi.extend([l.soc_max as f32, l.fuel_max_g as f32, fc_max as f32]);
        }
        let margin = match margin {
            Some(m) if m.len() == edges.len() && m.iter().all(|v| v.is_finite() && *v >= 0.0) => {
                m.to_vec()
            }
            Some(m) => {
                return Err(bad(
                    "export margin",
                    format!("{m:?}"),
                    &format!("{} finite numbers >= 0 (one per chain axis)", edges.len()),
                ));
            }
            None => edges
                .iter()
                .map(|e| {
                    0.25 * e
                        .windows(2)
                        .map(|w| w[1] - w[0])
                        .fold(f32::INFINITY, f32::min)
                })
                .collect(),
        };
        Ok(Self {
            edge_names: cg.axes().iter().map(|a| a.name().to_string()).collect(),
            edges,
            cell_to_w,
            margin,
            g_lo,
            g_hi,
        })
    }
}

/// Gives each tied node the control of the nearest untied node (a breadth-first search over
/// the grid's neighbours, one step along one axis; the first reached wins, so the result is
/// deterministic). Leaves `codes` alone if every node is tied.
fn fill_tied(grid: &sdcoc::Grid, codes: &mut [u8], tied: &[bool]) {
    let shape = grid.shape();
    let strides = grid.strides().to_vec();
    let mut done: Vec<bool> = tied.iter().map(|t| !t).collect();
    let mut queue: std::collections::VecDeque<usize> =
        (0..codes.len()).filter(|&k| done[k]).collect();
    while let Some(k) = queue.pop_front() {
        for (a, &n) in shape.iter().enumerate() {
            let i = (k / strides[a]) % n;
            for j in [i.wrapping_sub(1), i + 1] {
                if j < n {
                    let m = k - i * strides[a] + j * strides[a];
                    if !done[m] {
                        done[m] = true;
                        codes[m] = codes[k];
                        queue.push_back(m);
                    }
                }
            }
        }
    }
}

/// A state for checking an exported controller against another evaluator: the state `x`, a
/// measurement `meas` of the operating variables (the unused trailing entries 0 for a chain of
/// one axis) and a disturbance state `w`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckState {
    /// `(SOC, M_FR [g], P_FC [W])`.
    pub x: [f32; 3],
    /// The measured operating variables, one per chain axis.
    pub meas: [f32; 2],
    /// A disturbance state (`k mod n_w` for the `k`-th state: every state is visited).
    pub w: usize,
}

/// `n` random states in and near `G` (boxes `g_lo`, `g_hi`, `[w][coordinate]`), seeded: per
/// coordinate the bound itself with probability 1/20 each, otherwise uniform on the box widened
/// by 3% of its width on both sides; 1 in 500 states gets a NaN or an infinite coordinate. The
/// measurements are uniform over the chain's range (`edges`) widened by 5% on both sides.
pub fn random_states(
    g_lo: &[f32],
    g_hi: &[f32],
    edges: &[Vec<f32>],
    n: usize,
    seed: u64,
) -> Vec<CheckState> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let nw = g_lo.len() / 3;
    (0..n)
        .map(|k| {
            let w = k % nw.max(1);
            let mut x = [0f32; 3];
            for (a, xa) in x.iter_mut().enumerate() {
                let (lo, hi) = (g_lo[3 * w + a], g_hi[3 * w + a]);
                let pad = 0.03 * (hi - lo);
                *xa = match rng.random_range(0..20) {
                    0 => lo,
                    1 => hi,
                    _ => rng.random_range(lo - pad..hi + pad),
                };
            }
            if rng.random_range(0..500) == 0 {
                x[rng.random_range(0..3)] = if rng.random() {
                    f32::NAN
                } else {
                    f32::INFINITY
                };
            }
            let mut meas = [0f32; 2];
            for (m, ed) in meas.iter_mut().zip(edges) {
                let (lo, hi) = (ed[0], ed[ed.len() - 1]);
                let pad = 0.05 * (hi - lo);
                *m = rng.random_range(lo - pad..hi + pad);
            }
            CheckState { x, meas, w }
        })
        .collect()
}

/// The mean wall-clock time of one call of `decide` \[ns\] over `states` (each called once,
/// in order, `rounds` times): a measurement for reports, never asserted.
pub fn time_per_decision_ns(
    states: &[CheckState],
    rounds: usize,
    mut decide: impl FnMut(&CheckState) -> std::result::Result<u8, sdcoc_onboard::Error>,
) -> f64 {
    let t = std::time::Instant::now();
    for _ in 0..rounds {
        for s in states {
            std::hint::black_box(decide(std::hint::black_box(s))).ok();
        }
    }
    t.elapsed().as_nanos() as f64 / (rounds * states.len()).max(1) as f64
}

/// How the C and the Rust outputs write the same numbers: one formatter for both, differing
/// only in the literals' suffixes. A float is the shortest decimal that round-trips, in
/// scientific notation, which C and Rust parse to the same value.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Literals {
    /// The suffix of an `f32` literal.
    f32_suffix: &'static str,
    /// The suffix of an `f64` literal.
    f64_suffix: &'static str,
    /// The suffix of an unsigned integer literal.
    uint_suffix: &'static str,
}

impl Literals {
    /// C99.
    pub(crate) const C: Self = Self {
        f32_suffix: "f",
        f64_suffix: "",
        uint_suffix: "u",
    };
    /// Rust.
    pub(crate) const RUST: Self = Self {
        f32_suffix: "f32",
        f64_suffix: "f64",
        uint_suffix: "",
    };

    /// One `f32`.
    pub(crate) fn float(&self, v: f32) -> String {
        format!("{v:e}{}", self.f32_suffix)
    }

    /// One `f64`.
    pub(crate) fn double(&self, v: f64) -> String {
        format!("{v:e}{}", self.f64_suffix)
    }

    /// `f32`s, six per line.
    pub(crate) fn floats(&self, v: &[f32]) -> String {
        lines(v, 6, |x| self.float(*x))
    }

    /// `f64`s, four per line.
    pub(crate) fn doubles(&self, v: &[f64]) -> String {
        lines(v, 4, |x| self.double(*x))
    }

    /// Unsigned integers, sixteen per line.
    pub(crate) fn ints<T: std::fmt::Display>(&self, v: &[T]) -> String {
        lines(v, 16, |x| format!("{x}{}", self.uint_suffix))
    }

    /// Items on one line, comma-separated (integers without suffix, floats with).
    pub(crate) fn list<T: Literal>(&self, v: &[T]) -> String {
        v.iter()
            .map(|x| x.literal(self))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A number [`Literals::list`] writes.
pub(crate) trait Literal {
    /// The literal.
    fn literal(&self, l: &Literals) -> String;
}

impl Literal for f32 {
    fn literal(&self, l: &Literals) -> String {
        l.float(*self)
    }
}

impl Literal for f64 {
    fn literal(&self, l: &Literals) -> String {
        l.double(*self)
    }
}

macro_rules! int_literal {
    ($($t:ty),*) => {$(
        impl Literal for $t {
            fn literal(&self, _: &Literals) -> String {
                self.to_string()
            }
        }
    )*};
}
int_literal!(i8, u8, u16, u32, usize);

/// Comma-separated items, `per_line` per line, each line indented by four spaces.
fn lines<T>(items: &[T], per_line: usize, f: impl Fn(&T) -> String) -> String {
    items
        .chunks(per_line.max(1))
        .map(|c| {
            let row: Vec<String> = c.iter().map(&f).collect();
            format!("    {},", row.join(", "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::experiment::Setup;

    /// A tiny solved setup (the grid of the experiment tests).
    pub(crate) fn solved() -> (Setup, Solution) {
        let mut cfg = crate::Config::default();
        cfg.mission.repetitions = 1;
        cfg.mission.chain.power_bins = 4;
        cfg.mission.chain.gamma_bins = 2;
        cfg.grid = crate::grid::GridConfig {
            soc: crate::grid::AxisSpec::uniform(0.2, 0.8, 4),
            fuel_g: crate::grid::AxisSpec::uniform(2.0, 9.0, 3),
            p_fc: crate::grid::AxisSpec {
                points: Some(5),
                ..Default::default()
            },
            ..crate::grid::GridConfig::paper()
        };
        let setup = Setup::build(&cfg).unwrap();
        let sc = sdcoc::Config {
            delta: 0.95,
            epsilon: 1e-8,
            ..Default::default()
        };
        let sol = sdcoc::ValueIteration::new(sc.check().unwrap())
            .run(
                &setup.problem,
                &setup.grid,
                &setup.transitions,
                &mut sdcoc::solver::NoObserver,
            )
            .unwrap();
        (setup, sol)
    }

    #[test]
    fn tied_nodes_take_the_nearest_untied_control() {
        let grid = sdcoc::Grid::from_points(vec![vec![0.0, 1.0, 2.0, 3.0, 4.0]]).unwrap();
        let mut codes = [1, 2, 1, 1, 0];
        fill_tied(&grid, &mut codes, &[true, false, true, true, false]);
        assert_eq!(codes, [2, 2, 2, 0, 0]);
        let mut all = [1, 1];
        let g2 = sdcoc::Grid::from_points(vec![vec![0.0, 1.0]]).unwrap();
        fill_tied(&g2, &mut all, &[true, true]);
        assert_eq!(all, [1, 1]);
    }

    #[test]
    fn export_decides_as_the_policy_at_every_node() {
        let (s, sol) = solved();
        for packing in [Packing::TwoBit, Packing::Base3] {
            let opts = ExportOptions {
                packing,
                ..Default::default()
            };
            let e = PolicyExport::build(&s.problem, &sol, &s.chain, &s.cells, &opts).unwrap();
            assert_eq!(e.differences_from_solution(&sol).0, 0);
            let view = e.view();
            let t = view.table();
            let policy = Policy::from_solution(&s.problem, &sol).unwrap();
            let mut x = vec![0.0; 3];
            for w in 0..s.cells.len() {
                for k in 0..s.grid.n_nodes() {
                    s.grid.node_into(k, &mut x);
                    let xf = [x[0] as f32, x[1] as f32, x[2] as f32];
                    let stored = t.control_at(w, k).unwrap();
                    let want = if e.tied[w * s.grid.n_nodes() + k] {
                        // Every control is optimal here; the stored one is filled.
                        assert!(
                            policy
                                .epsilon_optimal(&x, w, sol.config.policy_epsilon)
                                .contains(&usize::from(stored))
                        );
                        stored
                    } else {
                        policy.control(&x, w) as u8
                    };
                    assert_eq!(stored, want);
                    if s.problem.admissible(&x, w) {
                        assert_eq!(t.control(&xf, w), Ok(want), "w {w} node {k}");
                    }
                }
            }
            // Every chain cell's centre maps to the cell's own state where it is occupied.
            for (w, &c) in s.cells.iter().enumerate() {
                let m: Vec<f32> = s.chain.grid().centre(c).iter().map(|&v| v as f32).collect();
                assert_eq!(t.cell(&m), Ok(w));
            }
            let z = e.sizes();
            assert_eq!(z.controls_bytes, e.packed.len());
        }
    }
}
