//! The *lookahead* export (issue 18's second mode): the onboard controller does the one-step
//! lookahead of the paper's Section 4 itself, as the simulator does, with
//! [`sdcoc_onboard::Lookahead`] over the sUAV's one-step model
//! [`sdcoc_onboard::uav::HybridUav`].
//!
//! **What is exported and why.** (1) The model's constants: the battery's and the fuel cell's
//! parameters that `HybridModel::step` uses, and per disturbance state its motor power, its
//! fuel cell resistance `R'_FC(gamma)`, `P_FC,max(gamma)` and ramp step, computed here by the
//! `suav` model so that nothing transcendental is evaluated onboard; the onboard arithmetic is
//! the model's, operation for operation, in `f64` (a test compares it bit for bit on random
//! states). (2) The converged value, quantized to 16 bits, per disturbance state `w_j` only on
//! the nodes that the stencil of an admissible successor can reach (the grid cells that meet
//! the box `G(w_j)`; a state that is no row's successor stores nothing). (3) The chain's rows:
//! the expectation over the next cell is taken onboard, because whether `(x', w_j)` counts
//! depends on `w_j` (`P_FC <= P_FC,max(gamma_j)`); folding it into the table would need one
//! folded table per `P_FC` bound reached from each state, larger than the rows. (4) The cell
//! map and hysteresis of the table mode ([`super::CellMap`]).
//!
//! **The bound.** With `scale` the quantization step, each `Q` is within `delta scale / 2` of
//! the in-memory policy's, a difference of two within `delta scale`
//! ([`LookaheadExport::bound`]). The arithmetic being the solver's in the same order, a control
//! can differ from the in-memory policy's only where `max Q - Q_u` is within the bound of the
//! tie-break's `epsilon` for some `u` ([`near_tie`]).

use super::{CellMap, Literals, check_states};
use crate::Result;
use crate::components::fuel_cell;
use crate::problem::SuavProblem;
use crate::settings::bad;
use sdcoc::markov::EstimatedChain;
use sdcoc::{Interpolation, Problem, Solution};
use sdcoc_onboard::uav::HybridUav;
use sdcoc_onboard::{ChainRows, Lookahead, QuantizedValue};
use serde::Serialize;

mod c_source;
pub use c_source::c_sources;

/// The model's per-disturbance-state tables (the scalars are in [`LookaheadExport::model`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PerState {
    /// Motor power \[W\].
    pub p_m_w: Vec<f64>,
    /// Fuel cell resistance `R'_FC(gamma)` \[Ohm\].
    pub r_fc_ohm: Vec<f64>,
    /// `P_FC,max(gamma)` \[W\].
    pub fc_max_w: Vec<f64>,
    /// The ramp step \[W\].
    pub fc_step_w: Vec<f64>,
}

/// The lookahead export, owned (see the module docs).
#[derive(Debug, Clone)]
pub struct LookaheadExport {
    /// The state axes' names.
    pub axis_names: Vec<String>,
    /// The state grid's axes.
    pub axes: Vec<Vec<f64>>,
    /// The cell map, hysteresis margins and boxes of `G` (single precision, as the table's).
    pub cells: CellMap,
    /// The chain cell of each disturbance state.
    pub w_cell: Vec<usize>,
    /// The model's scalars (its slices empty; see [`LookaheadExport::per_state`]).
    pub model: HybridUav<'static>,
    /// The model's per-state tables.
    pub per_state: PerState,
    /// `V = offset + scale * code`.
    pub offset: f64,
    /// The quantization step.
    pub scale: f64,
    /// Per state and axis, the first stored node and the count.
    pub boxes: Vec<u16>,
    /// Where each state's codes start (`n_w + 1`).
    pub starts: Vec<u32>,
    /// The value codes.
    pub codes: Vec<u16>,
    /// The chain's row starts (`n_w + 1`).
    pub row_starts: Vec<u32>,
    /// The chain's successors.
    pub row_next: Vec<u16>,
    /// Their probabilities.
    pub row_p: Vec<f64>,
    /// The discount.
    pub delta: f64,
    /// The tie-break's epsilon.
    pub epsilon: f64,
    /// The neutral control.
    pub neutral: u8,
    /// The value `u` of each control index.
    pub control_values: Vec<i8>,
}

/// Sizes of a lookahead export \[bytes\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LookaheadSizes {
    /// Grid nodes.
    pub nodes: usize,
    /// Disturbance states.
    pub disturbances: usize,
    /// Value codes stored (of `nodes * disturbances`).
    pub values_stored: usize,
    /// The value codes.
    pub value_bytes: usize,
    /// The chain's rows.
    pub chain_bytes: usize,
    /// Axes, boxes, the model, the cell map and margins.
    pub other_bytes: usize,
    /// All tables.
    pub total_bytes: usize,
}

/// Holds the borrowed slices the evaluator needs.
pub struct LookaheadView<'a> {
    e: &'a LookaheadExport,
    axes: Vec<&'a [f64]>,
    edges: Vec<&'a [f32]>,
}

impl LookaheadView<'_> {
    /// The evaluator.
    pub fn lookahead(&self) -> Lookahead<'_, HybridUav<'_>> {
        let e = self.e;
        Lookahead {
            model: HybridUav {
                p_m_w: &e.per_state.p_m_w,
                r_fc_ohm: &e.per_state.r_fc_ohm,
                fc_max_w: &e.per_state.fc_max_w,
                fc_step_w: &e.per_state.fc_step_w,
                ..e.model
            },
            value: QuantizedValue {
                axes: &self.axes,
                offset: e.offset,
                scale: e.scale,
                boxes: &e.boxes,
                starts: &e.starts,
                codes: &e.codes,
            },
            chain: ChainRows {
                starts: &e.row_starts,
                next: &e.row_next,
                p: &e.row_p,
            },
            delta: e.delta,
            epsilon: e.epsilon,
            reward: 1.0,
            neutral: e.neutral,
            edges: &self.edges,
            cell_to_w: &e.cells.cell_to_w,
        }
    }
}

/// The sUAV model's scalars for [`HybridUav`] (slices empty).
pub fn model_scalars(problem: &SuavProblem) -> HybridUav<'static> {
    let p = &problem.model().params;
    let (b, fc, l) = (&p.battery, &p.fuel_cell, &p.limits);
    HybridUav {
        n_b: f64::from(b.n_cells),
        ocv_min_v: b.ocv_min_v,
        ocv_max_v: b.ocv_max_v,
        r_b_ohm: b.internal_resistance_ohm,
        i_b_max_a: b.max_current_a,
        capacity_c: b.capacity_c,
        n_fc: f64::from(fc.n_cells),
        b_fc_v: f64::from(fc.n_cells) * (fc.u_oc_v - fc.kappa_aux_v),
        p0_w: fc.bias_power_w,
        m_h_g_per_mol: fc.hydrogen_molar_mass_g_per_mol,
        ne_f: f64::from(fc.n_electrons) * fc.faraday_c_per_mol,
        dt_s: l.time_step_s,
        soc_bounds: [l.soc_min, l.soc_max],
        fuel_bounds_g: [l.fuel_min_g, l.fuel_max_g],
        p_m_w: &[],
        r_fc_ohm: &[],
        fc_max_w: &[],
        fc_step_w: &[],
    }
}

/// The model's per-state tables of `problem`.
pub fn per_state(problem: &SuavProblem) -> PerState {
    let m = problem.model();
    let ops = problem.operating_points();
    PerState {
        p_m_w: ops.iter().map(|o| o.p_m_w).collect(),
        r_fc_ohm: ops
            .iter()
            .map(|o| fuel_cell::cell_resistance_ohm(&m.params.fuel_cell, o.gamma_deg))
            .collect(),
        fc_max_w: ops.iter().map(|o| m.fc_max_w(o.gamma_deg)).collect(),
        fc_step_w: ops.iter().map(|o| m.fc_step_w(o.gamma_deg)).collect(),
    }
}

impl LookaheadExport {
    /// The lookahead export of `solution` (linear interpolation only) for `problem`, whose
    /// disturbance state `i` is chain cell `cells[i]` of `chain`, with the hysteresis `margin`
    /// (default as the table's).
    pub fn build(
        problem: &SuavProblem,
        solution: &Solution,
        chain: &EstimatedChain,
        cells: &[usize],
        margin: Option<&[f32]>,
    ) -> Result<Self> {
        check_states(problem, solution, cells)?;
        if solution.config.interpolation != Interpolation::Linear {
            return Err(bad(
                "export mode lookahead: solver interpolation",
                format!("{:?}", solution.config.interpolation),
                "linear (the onboard evaluator interpolates multilinearly)",
            ));
        }
        let cm = CellMap::build(problem, chain, cells, margin)?;
        let (row_starts, row_next, row_p, reached) = chain_rows(&solution.chain);
        let per = per_state(problem);
        let (boxes, starts, values) = needed_values(problem, solution, &per.fc_max_w, &reached)?;
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (offset, scale) =
            if values.is_empty() || hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
                (if lo.is_finite() { lo } else { 0.0 }, 0.0)
            } else {
                (lo, (hi - lo) / f64::from(u16::MAX))
            };
        let codes = values
            .iter()
            .map(|&v| match scale {
                0.0 => 0,
                s => ((v - offset) / s).round().clamp(0.0, f64::from(u16::MAX)) as u16,
            })
            .collect();
        Ok(Self {
            axis_names: vec!["soc".into(), "m_fr_g".into(), "p_fc_w".into()],
            axes: solution
                .grid
                .axes()
                .iter()
                .map(|a| a.points().to_vec())
                .collect(),
            cells: cm,
            w_cell: cells.to_vec(),
            model: model_scalars(problem),
            per_state: per,
            offset,
            scale,
            boxes,
            starts,
            codes,
            row_starts,
            row_next,
            row_p,
            delta: solution.config.delta,
            epsilon: solution.config.policy_epsilon,
            neutral: problem.neutral_control() as u8,
            control_values: crate::problem::CONTROLS.to_vec(),
        })
    }

    /// The borrowed view whose [`LookaheadView::lookahead`] evaluates this export.
    pub fn view(&self) -> LookaheadView<'_> {
        LookaheadView {
            e: self,
            axes: self.axes.iter().map(Vec::as_slice).collect(),
            edges: self.cells.edges.iter().map(Vec::as_slice).collect(),
        }
    }

    /// The bound on the error of a difference of two `Q`-values (see the module docs): the
    /// quantization's `delta * scale`.
    pub fn bound(&self) -> f64 {
        self.delta.abs() * self.scale
    }

    /// The export's sizes.
    pub fn sizes(&self) -> LookaheadSizes {
        let nodes: usize = self.axes.iter().map(Vec::len).product();
        let value_bytes = 2 * self.codes.len();
        let chain_bytes =
            4 * self.row_starts.len() + 2 * self.row_next.len() + 8 * self.row_p.len();
        let c = &self.cells;
        let other_bytes = 8 * self.axes.iter().map(Vec::len).sum::<usize>()
            + 2 * self.boxes.len()
            + 4 * self.starts.len()
            + 8 * (4 * self.per_state.p_m_w.len() + 16)
            + 4 * (c.edges.iter().map(Vec::len).sum::<usize>() + c.margin.len())
            + 2 * c.cell_to_w.len();
        LookaheadSizes {
            nodes,
            disturbances: self.w_cell.len(),
            values_stored: self.codes.len(),
            value_bytes,
            chain_bytes,
            other_bytes,
            total_bytes: value_bytes + chain_bytes + other_bytes,
        }
    }
}

/// The Rust source of `export`: a `static LOOKAHEAD: sdcoc_onboard::Lookahead` over
/// [`HybridUav`], for a `no_std` crate depending on `sdcoc-onboard`.
pub fn rust_source(export: &LookaheadExport, provenance: &str) -> String {
    let r = Literals::RUST;
    let c = &export.cells;
    let axes: Vec<String> = export
        .axes
        .iter()
        .zip(&export.axis_names)
        .map(|(a, n)| format!("    // {n}\n    &[\n{}\n    ],", r.doubles(a)))
        .collect();
    format!(
        r#"// The exported SDCOC power-split policy (lookahead mode), generated by `suav export`.
// {provenance}
//
// `LOOKAHEAD.decide(&[soc, m_fr_g, p_fc_w], &[{meas}])` returns the control index
// (`CONTROL_VALUE` gives `u`), or an `sdcoc_onboard::Error`;
// `sdcoc_onboard::CellFilter::update(&LOOKAHEAD, meas, &MARGIN)` adds the hysteresis.
// Quantization bound on a difference of two Q-values: {bound:e}. See docs/onboard.md.

use sdcoc_onboard::uav::HybridUav;
use sdcoc_onboard::{{ChainRows, Lookahead, QuantizedValue}};

/// The value `u` of each control index.
pub const CONTROL_VALUE: [i8; {nc}] = [{values}];

/// The hysteresis margin of each measured axis, in its unit.
pub const MARGIN: [f32; {nm}] = [{margin}];

/// The lookahead controller.
pub static LOOKAHEAD: Lookahead<'static, HybridUav<'static>> = Lookahead {{
    model: {model},
    value: QuantizedValue {{
        axes: &[
{axes}
        ],
        offset: {offset},
        scale: {scale},
        boxes: &[
{boxes}
        ],
        starts: &[
{starts}
        ],
        codes: &[
{codes}
        ],
    }},
    chain: ChainRows {{
        starts: &[
{row_starts}
        ],
        next: &[
{row_next}
        ],
        p: &[
{row_p}
        ],
    }},
    delta: {delta},
    epsilon: {epsilon},
    reward: 1.0,
    neutral: {neutral},
    edges: &[
{edges}
    ],
    cell_to_w: &[
{cell_to_w}
    ],
}};
"#,
        meas = c.edge_names.join(", "),
        model = rust_model(&export.model, &export.per_state),
        bound = export.bound(),
        nc = export.control_values.len(),
        values = r.list(&export.control_values),
        nm = c.margin.len(),
        margin = r.list(&c.margin),
        axes = axes.join("\n"),
        offset = r.double(export.offset),
        scale = r.double(export.scale),
        boxes = r.ints(&export.boxes),
        starts = r.ints(&export.starts),
        codes = r.ints(&export.codes),
        row_starts = r.ints(&export.row_starts),
        row_next = r.ints(&export.row_next),
        row_p = r.doubles(&export.row_p),
        delta = r.double(export.delta),
        epsilon = r.double(export.epsilon),
        neutral = export.neutral,
        edges = super::rust::axes_items(&c.edges, &c.edge_names),
        cell_to_w = r.ints(&c.cell_to_w),
    )
}

/// The model's constants as a Rust `HybridUav` expression.
fn rust_model(m: &HybridUav<'_>, ps: &PerState) -> String {
    let r = Literals::RUST;
    format!(
        r#"HybridUav {{
        n_b: {n_b}, ocv_min_v: {ocv_min}, ocv_max_v: {ocv_max}, r_b_ohm: {r_b},
        i_b_max_a: {i_max}, capacity_c: {cap}, n_fc: {n_fc}, b_fc_v: {b_fc}, p0_w: {p0},
        m_h_g_per_mol: {mh}, ne_f: {ne_f}, dt_s: {dt},
        soc_bounds: [{soc_lo}, {soc_hi}], fuel_bounds_g: [{m_lo}, {m_hi}],
        p_m_w: &[
{p_m}
        ],
        r_fc_ohm: &[
{r_fc}
        ],
        fc_max_w: &[
{fc_max}
        ],
        fc_step_w: &[
{fc_step}
        ],
    }}"#,
        n_b = r.double(m.n_b),
        ocv_min = r.double(m.ocv_min_v),
        ocv_max = r.double(m.ocv_max_v),
        r_b = r.double(m.r_b_ohm),
        i_max = r.double(m.i_b_max_a),
        cap = r.double(m.capacity_c),
        n_fc = r.double(m.n_fc),
        b_fc = r.double(m.b_fc_v),
        p0 = r.double(m.p0_w),
        mh = r.double(m.m_h_g_per_mol),
        ne_f = r.double(m.ne_f),
        dt = r.double(m.dt_s),
        soc_lo = r.double(m.soc_bounds[0]),
        soc_hi = r.double(m.soc_bounds[1]),
        m_lo = r.double(m.fuel_bounds_g[0]),
        m_hi = r.double(m.fuel_bounds_g[1]),
        p_m = r.doubles(&ps.p_m_w),
        r_fc = r.doubles(&ps.r_fc_ohm),
        fc_max = r.doubles(&ps.fc_max_w),
        fc_step = r.doubles(&ps.fc_step_w),
    )
}

/// The chain's rows, sparse, and which states are some row's successor.
fn chain_rows(chain: &sdcoc::TransitionMatrix) -> (Vec<u32>, Vec<u16>, Vec<f64>, Vec<bool>) {
    let nw = chain.n_states();
    let mut starts = vec![0u32];
    let (mut next, mut p) = (Vec::new(), Vec::new());
    let mut reached = vec![false; nw];
    for w in 0..nw {
        for &(j, pj) in chain.row(w) {
            next.push(j as u16);
            p.push(pj);
            reached[j] = true;
        }
        starts.push(next.len() as u32);
    }
    (starts, next, p, reached)
}

/// Per state `w` (reached by the chain), the box of nodes of the grid cells meeting `G(w)` and
/// the value there; an unreached state stores an empty box.
fn needed_values(
    problem: &SuavProblem,
    solution: &Solution,
    fc_max: &[f64],
    reached: &[bool],
) -> Result<(Vec<u16>, Vec<u32>, Vec<f64>)> {
    let grid = &solution.grid;
    let l = &problem.model().params.limits;
    let nn = grid.n_nodes();
    let (mut boxes, mut starts, mut values) = (Vec::new(), vec![0u32], Vec::new());
    for (w, &r) in reached.iter().enumerate() {
        let bounds = [
            (l.soc_min, l.soc_max),
            (l.fuel_min_g, l.fuel_max_g),
            (0.0, fc_max[w]),
        ];
        let mut b = Vec::with_capacity(6);
        for (a, &(lo, hi)) in grid.axes().iter().zip(&bounds) {
            let (c_lo, c_hi) = (a.locate(lo).0, a.locate(hi).0);
            let n = if r { c_hi + 2 - c_lo } else { 0 };
            b.push((c_lo, n));
        }
        let v = &solution.value[w * nn..(w + 1) * nn];
        let strides = grid.strides();
        for i in 0..b[0].1 {
            for j in 0..b[1].1 {
                for k in 0..b[2].1 {
                    let node = (b[0].0 + i) * strides[0] + (b[1].0 + j) * strides[1] + b[2].0 + k;
                    values.push(v[node]);
                }
            }
        }
        for (lo, n) in b {
            let (lo, n) = (u16::try_from(lo), u16::try_from(n));
            let (Ok(lo), Ok(n)) = (lo, n) else {
                return Err(bad("export grid", "an axis", "at most 65,535 nodes"));
            };
            boxes.extend([lo, n]);
        }
        let s = u32::try_from(values.len())
            .map_err(|_| bad("export value table", values.len(), "at most 2^32 entries"))?;
        starts.push(s);
    }
    Ok((boxes, starts, values))
}

/// Whether the control chosen from `q` could change under an error of `bound` on each
/// difference of two `Q`-values: some `u` other than the (first) maximiser with
/// `|max q - q[u] - epsilon| <= bound`.
pub fn near_tie(q: &[f64], epsilon: f64, bound: f64) -> bool {
    let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let arg = q.iter().position(|&v| v == best);
    q.iter()
        .enumerate()
        .any(|(u, &qu)| Some(u) != arg && (best - qu - epsilon).abs() <= bound)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::solved;
    use rand::{RngExt, SeedableRng};
    use sdcoc_onboard::OneStep;

    /// The onboard model is the suav model, bit for bit, on random states in and near `G`.
    #[test]
    fn onboard_model_is_the_suav_model() {
        let (s, _) = solved();
        let base = model_scalars(&s.problem);
        let per = per_state(&s.problem);
        let m = HybridUav {
            p_m_w: &per.p_m_w,
            r_fc_ohm: &per.r_fc_ohm,
            fc_max_w: &per.fc_max_w,
            fc_step_w: &per.fc_step_w,
            ..base
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let nw = s.problem.n_disturbances();
        let (mut steps, mut exits) = (0, 0);
        for _ in 0..20_000 {
            let w = rng.random_range(0..nw);
            let x = [
                rng.random_range(0.1..0.9),
                rng.random_range(0.0..12.0),
                rng.random_range(-50.0..900.0),
            ];
            for u in 0..3 {
                let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
                let want = s.problem.step(&x, u, w, &mut a);
                let got = m.step(&x, u, w, &mut b);
                assert_eq!(
                    got,
                    matches!(want, sdcoc::Transition::Next),
                    "{x:?} {u} {w}"
                );
                if got {
                    steps += 1;
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{x:?} {u} {w}");
                    for j in 0..nw {
                        assert_eq!(m.admissible(&a, j), s.problem.admissible(&a, j));
                    }
                } else {
                    exits += 1;
                }
            }
            assert_eq!(m.admissible(&x, w), s.problem.admissible(&x, w));
        }
        assert!(steps > 10_000 && exits > 100, "{steps} {exits}");
    }

    /// The onboard tie-break (no_std, so it cannot use the solver's) is the solver's.
    #[test]
    fn onboard_tie_break_is_the_solvers() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..5000 {
            let n = rng.random_range(1..5);
            let q: Vec<f64> = (0..n)
                .map(|_| f64::from(rng.random_range(0..4u8)))
                .collect();
            let (neutral, eps) = (rng.random_range(0..n), rng.random_range(0.0..1.5));
            assert_eq!(
                sdcoc_onboard::lookahead::choose(&q, neutral, eps),
                sdcoc::policy::choose(&q, neutral, eps)
            );
        }
    }

    #[test]
    fn near_tie_and_bound() {
        assert!(near_tie(&[1.0, 1.0 + 1e-3, 0.0], 0.0, 1e-2));
        assert!(!near_tie(&[1.0, 2.0, 0.0], 0.0, 1e-2));
        assert!(near_tie(&[2.0, 2.0, 0.0], 1e-9, 1e-2));
        let (s, sol) = solved();
        let e = LookaheadExport::build(&s.problem, &sol, &s.chain, &s.cells, None).unwrap();
        assert!(
            e.bound() > 0.0 && e.bound() < 1e-3 * sol.value.iter().fold(0.0, |a: f64, &b| a.max(b))
        );
        assert_eq!(e.starts.len(), s.problem.n_disturbances() + 1);
        assert!(e.sizes().values_stored <= e.sizes().nodes * e.sizes().disturbances);
    }
}
