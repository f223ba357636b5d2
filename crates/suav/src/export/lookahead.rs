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

use super::c::{CSources, CellTables};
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

/// The C output of `export` (names beginning with `prefix`): the cell map and hysteresis of
/// the table mode ([`super::c`]), the model, the quantized value, the chain's rows and the
/// lookahead, in `double` (the same operations in the same order as [`Lookahead`], checked by
/// a test).
pub fn c_sources(export: &LookaheadExport, prefix: &str, provenance: &str) -> CSources {
    let p = prefix;
    let up = p.to_uppercase();
    let c = &export.cells;
    let cells = CellTables {
        edge_names: &c.edge_names,
        edges: &c.edges,
        cell_to_w: &c.cell_to_w,
        margin: &c.margin,
        n_w: export.w_cell.len(),
    };
    let decls = format!(
        "/* The Q-values of the one-step lookahead at state x in disturbance state w. */\n\
         int {p}_q_values(const float x[{up}_DIM], uint16_t w, double q[{up}_N_CONTROLS]);\n\
         /* The control index at state x in disturbance state w. */\n\
         int {p}_control(const float x[{up}_DIM], uint16_t w, uint8_t *u);\n\
         /* Both: the control u in {{-1, 0, +1}} at x for the measurement meas. */\n\
         int {p}_decide({p}_filter_t *filter, const float x[{up}_DIM],\n    \
         const float meas[{up}_N_MEAS], int8_t *u);\n"
    );
    let header = super::c::header(
        p,
        "lookahead",
        provenance,
        &cells,
        export.axes.len(),
        &export.control_values,
        &decls,
    );
    let source = format!(
        "/* {p}.c: the exported SDCOC power-split policy (lookahead mode), generated by `suav \
         export`.\n * {provenance}\n * Quantization bound on a difference of two Q-values: \
         {bound:e}.\n */\n#include \"{p}.h\"\n\n#include <float.h>\n#include <math.h>\n\
         #include <stddef.h>\n\nconst int8_t {p}_control_value[{up}_N_CONTROLS] = {{ {values} }};\n",
        bound = export.bound(),
        values = Literals::C.list(&export.control_values),
    ) + &cells.tables(p)
        + &c_tables(export)
        + &cells.code(p)
        + &c_model(p, &up)
        + &c_lookahead(p, &up);
    CSources {
        header_name: format!("{p}.h"),
        header,
        source_name: format!("{p}.c"),
        source,
    }
}

/// The lookahead's tables in C.
fn c_tables(e: &LookaheadExport) -> String {
    let c = Literals::C;
    let m = &e.model;
    let ps = &e.per_state;
    let (axes, axis_off) = super::c::concat(&e.axes);
    let scalars = [
        ("N_B", m.n_b),
        ("OCV_MIN", m.ocv_min_v),
        ("OCV_MAX", m.ocv_max_v),
        ("R_B", m.r_b_ohm),
        ("I_B_MAX", m.i_b_max_a),
        ("CAPACITY", m.capacity_c),
        ("N_FC", m.n_fc),
        ("B_FC", m.b_fc_v),
        ("P0", m.p0_w),
        ("M_H", m.m_h_g_per_mol),
        ("NE_F", m.ne_f),
        ("DT", m.dt_s),
        ("SOC_MIN", m.soc_bounds[0]),
        ("SOC_MAX", m.soc_bounds[1]),
        ("M_MIN", m.fuel_bounds_g[0]),
        ("M_MAX", m.fuel_bounds_g[1]),
        ("V_OFFSET", e.offset),
        ("V_SCALE", e.scale),
        ("DELTA", e.delta),
        ("EPSILON", e.epsilon),
        ("REWARD", 1.0),
    ];
    let mut out =
        String::from("\n/* The model's constants (see sdcoc_onboard::uav::HybridUav). */\n");
    for (name, v) in scalars {
        out += &format!("static const double {name} = {};\n", c.double(v));
    }
    out += &format!("#define NEUTRAL {}u\n", e.neutral);
    let arrays_d: [(&str, &[f64]); 6] = [
        ("axes_d", &axes),
        ("p_m_w", &ps.p_m_w),
        ("r_fc_ohm", &ps.r_fc_ohm),
        ("fc_max_w", &ps.fc_max_w),
        ("fc_step_w", &ps.fc_step_w),
        ("row_p", &e.row_p),
    ];
    for (name, v) in arrays_d {
        out += &format!(
            "static const double {name}[{}] = {{\n{}\n}};\n",
            v.len().max(1),
            c.doubles(v)
        );
    }
    let arrays_u: [(&str, &str, String, usize); 6] = [
        ("uint16_t", "axis_off", c.ints(&axis_off), axis_off.len()),
        ("uint16_t", "boxes", c.ints(&e.boxes), e.boxes.len()),
        ("uint32_t", "starts", c.ints(&e.starts), e.starts.len()),
        ("uint16_t", "codes", c.ints(&e.codes), e.codes.len()),
        (
            "uint32_t",
            "row_starts",
            c.ints(&e.row_starts),
            e.row_starts.len(),
        ),
        (
            "uint16_t",
            "row_next",
            c.ints(&e.row_next),
            e.row_next.len(),
        ),
    ];
    for (ty, name, body, n) in arrays_u {
        out += &format!("static const {ty} {name}[{}] = {{\n{body}\n}};\n", n.max(1));
    }
    out
}

/// The sUAV's one-step model in C (as [`HybridUav`]).
fn c_model(p: &str, up: &str) -> String {
    format!(
        r#"
static int finite_d(double v) {{ return v >= -DBL_MAX && v <= DBL_MAX; }}

/* The stack current at a load (eq. 20); 0 when the stack cannot carry it. */
static int stack_current(double load, uint16_t w, double *i) {{
    double disc;
    if (!finite_d(load) || load < 0.0) {{ return 0; }}
    disc = B_FC * B_FC - 4.0 * N_FC * r_fc_ohm[w] * (load + P0);
    if (disc < 0.0 && disc > -1e-12 * B_FC * B_FC) {{ disc = 0.0; }}
    if (disc < 0.0) {{ return 0; }}
    *i = 2.0 * (load + P0) / (B_FC + sqrt(disc));
    return 1;
}}

/* The battery current for a power (eq. 23); 0 when the battery cannot meet it. */
static int battery_current(double soc, double p, double *i) {{
    double u, disc;
    if (!finite_d(p) || !finite_d(soc)) {{ return 0; }}
    u = soc * (OCV_MAX - OCV_MIN) + OCV_MIN;
    disc = u * u - 4.0 * R_B * p / N_B;
    if (disc < 0.0) {{ return 0; }}
    *i = 2.0 * (p / N_B) / (u + sqrt(disc));
    if (*i > I_B_MAX) {{ return 0; }}
    return 1;
}}

/* One step of the model; 0 for an exit. */
static int step(const double x[{up}_DIM], uint32_t u, uint16_t w, double next[{up}_DIM]) {{
    double stack, ib;
    if (!stack_current(x[2], w, &stack)) {{ return 0; }}
    if (!battery_current(x[0], p_m_w[w] - x[2], &ib)) {{ return 0; }}
    next[0] = x[0] + (-ib / CAPACITY) * DT;
    next[1] = x[1] + (-N_FC * stack * M_H / NE_F) * DT;
    next[2] = x[2] + (double){p}_control_value[u] * fc_step_w[w];
    return 1;
}}

/* Coordinate a of a float measurement v in w: the float rounding of a bound of G is that bound
   (SOC = SOC_MAX = 0.8 reads 0.800000012 as a float), any other value widened exactly. */
static double widen(uint32_t a, float v, uint16_t w) {{
    double lo = a == 0u ? SOC_MIN : (a == 1u ? M_MIN : 0.0);
    double hi = a == 0u ? SOC_MAX : (a == 1u ? M_MAX : fc_max_w[w]);
    if (v == (float)lo) {{ return lo; }}
    if (v == (float)hi) {{ return hi; }}
    return (double)v;
}}

/* Whether (x, w) is in G. */
static int admissible(const double x[{up}_DIM], uint16_t w) {{
    if (!finite_d(x[0]) || !finite_d(x[1]) || !finite_d(x[2])) {{ return 0; }}
    return SOC_MIN <= x[0] && x[0] <= SOC_MAX && M_MIN <= x[1] && x[1] <= M_MAX
        && 0.0 <= x[2] && x[2] <= fc_max_w[w];
}}
"#
    )
}

/// The lookahead in C (as [`Lookahead`]).
fn c_lookahead(p: &str, up: &str) -> String {
    format!(
        r#"
/* The cell and fraction of x on an axis (the solver's Axis::locate). */
static void locate_d(uint32_t axis, double x, uint32_t *c, double *t) {{
    const double *a = axes_d + axis_off[axis];
    uint32_t n = (uint32_t)(axis_off[axis + 1u] - axis_off[axis]), lo = 0u, hi = n;
    if (x != x || x <= a[0]) {{ *c = 0u; *t = 0.0; return; }}
    if (x >= a[n - 1u]) {{ *c = n - 2u; *t = 1.0; return; }}
    while (lo < hi) {{
        uint32_t mid = lo + (hi - lo) / 2u;
        if (a[mid] <= x) {{ lo = mid + 1u; }} else {{ hi = mid; }}
    }}
    lo = lo > 0u ? lo - 1u : 0u;
    *c = lo < n - 2u ? lo : n - 2u;
    *t = (x - a[*c]) / (a[*c + 1u] - a[*c]);
}}

/* The value stored at node idx of state w; nonzero outside its box. */
static int value(uint16_t w, const uint32_t idx[{up}_DIM], double *v) {{
    const uint16_t *b = boxes + (uint32_t)w * 2u * {up}_DIM;
    uint32_t a, flat = 0u;
    for (a = 0u; a < {up}_DIM; ++a) {{
        if (idx[a] < b[2u * a] || idx[a] - b[2u * a] >= b[2u * a + 1u]) {{ return 1; }}
        flat = flat * b[2u * a + 1u] + (idx[a] - b[2u * a]);
    }}
    *v = V_OFFSET + V_SCALE * (double)codes[starts[w] + flat];
    return 0;
}}

/* The multilinear interpolation of V(., w) at x, the solver's weights and order. */
static int interpolate(uint16_t w, const double x[{up}_DIM], double *out) {{
    uint32_t cell[{up}_DIM], idx[{up}_DIM], a, corner;
    double wt[{up}_DIM][2], sum = 0.0;
    for (a = 0u; a < {up}_DIM; ++a) {{
        double t;
        locate_d(a, x[a], &cell[a], &t);
        wt[a][0] = 1.0 - t;
        wt[a][1] = t;
    }}
    for (corner = 0u; corner < (1u << {up}_DIM); ++corner) {{
        double weight = 1.0, v;
        for (a = 0u; a < {up}_DIM; ++a) {{
            uint32_t upper = (corner >> ({up}_DIM - 1u - a)) & 1u;
            weight *= wt[a][upper];
            idx[a] = cell[a] + upper;
        }}
        if (value(w, idx, &v) != 0) {{ return 1; }}
        sum += weight * v;
    }}
    *out = sum;
    return 0;
}}

static int q_values_d(const double x[{up}_DIM], uint16_t w, double q[{up}_N_CONTROLS]) {{
    uint32_t u, k, lo = row_starts[w], hi = row_starts[w + 1u];
    double next[{up}_DIM];
    for (u = 0u; u < {up}_N_CONTROLS; ++u) {{
        double sum = 0.0;
        if (step(x, u, w, next)) {{
            for (k = lo; k < hi; ++k) {{
                uint16_t j = row_next[k];
                if (admissible(next, j)) {{
                    double v;
                    if (interpolate(j, next, &v) != 0) {{ return {up}_ERR_ARGUMENT; }}
                    sum += row_p[k] * v;
                }}
            }}
        }}
        q[u] = REWARD + DELTA * sum;
    }}
    return {up}_OK;
}}

int {p}_q_values(const float x[{up}_DIM], uint16_t w, double q[{up}_N_CONTROLS]) {{
    double xd[{up}_DIM];
    uint32_t a;
    if (x == NULL || q == NULL || w >= {up}_N_W) {{ return {up}_ERR_ARGUMENT; }}
    for (a = 0u; a < {up}_DIM; ++a) {{ if (!finite_f(x[a])) {{ return {up}_ERR_NAN; }} }}
    for (a = 0u; a < {up}_DIM; ++a) {{ xd[a] = widen(a, x[a], w); }}
    if (!admissible(xd, w)) {{ return {up}_ERR_OUTSIDE_G; }}
    return q_values_d(xd, w, q);
}}

int {p}_control(const float x[{up}_DIM], uint16_t w, uint8_t *u) {{
    double q[{up}_N_CONTROLS], best;
    uint32_t v, pick = NEUTRAL, pick_dist = 0xFFFFFFFFu;
    int r;
    if (u == NULL) {{ return {up}_ERR_ARGUMENT; }}
    r = {p}_q_values(x, w, q);
    if (r != {up}_OK) {{ return r; }}
    best = q[0];
    for (v = 1u; v < {up}_N_CONTROLS; ++v) {{ if (q[v] > best) {{ best = q[v]; }} }}
    for (v = 0u; v < {up}_N_CONTROLS; ++v) {{
        uint32_t dist = v > NEUTRAL ? v - NEUTRAL : NEUTRAL - v;
        if (best - q[v] <= EPSILON && dist < pick_dist) {{ pick = v; pick_dist = dist; }}
    }}
    *u = (uint8_t)pick;
    return {up}_OK;
}}

int {p}_decide({p}_filter_t *filter, const float x[{up}_DIM],
    const float meas[{up}_N_MEAS], int8_t *u) {{
    uint16_t w;
    uint8_t c;
    int r;
    if (u == NULL) {{ return {up}_ERR_ARGUMENT; }}
    r = {p}_cell(filter, meas, &w);
    if (r != {up}_OK) {{ return r; }}
    r = {p}_control(x, w, &c);
    if (r != {up}_OK) {{ return r; }}
    *u = {p}_control_value[c];
    return {up}_OK;
}}
"#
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
