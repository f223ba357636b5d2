//! The fast Bellman operator (paper Section 4, the value iteration
//! `V_n(x_k, w_i) = max_u {r + delta sum_j p_ij F_{n-1}(f(x_k, u, w_i), w_j)}`), factored.
//!
//! The successor `x' = f(x_k, u, w_i)` does not depend on `w_j`, so:
//!
//! 1. once, for every `(w_i, x_k, u)`: the successor's position in the grid (per axis the cell
//!    and local coordinate, from which the stencil follows) and which *admissibility groups*
//!    accept it (see [`Problem::admissibility_key`]); an exit admits none;
//! 2. per sweep and row `i`, for each group `g` reachable from `i`:
//!    `EV_g = sum_{j in g} p_ij V_{n-1}(., w_j)` on the grid, and, for combinations of groups
//!    used often enough, their sum;
//! 3. `Q(x_k, w_i, u) = r + delta * sum_{g admits x'} interp(EV_g, x')`.
//!
//! This equals the literal nested loops up to rounding (the sums are reordered). Rows `i` are
//! processed in parallel, each output computed by one task in a fixed order, so results do not
//! depend on the number of threads.
//!
//! Memory of the precomputed plan: `4` bytes per `(w_i, x_k, u)` and `12 d` more for each
//! whose successor can count (not an exit, admissible for some group).

use super::validate;
use crate::grid::{Grid, Interpolation, eval_linear, eval_positions};
use crate::policy::choose;
use crate::problem::{Problem, Transition};
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;
use std::collections::HashMap;

/// Per-row plan: groups, masks and successor positions for one `w_i`.
struct RowPlan {
    /// Local groups: the `(j, p_ij)` of each group, in increasing `j`.
    groups: Vec<Vec<(usize, f64)>>,
    /// For each mask, the slots of the expected-value buffer to interpolate and add: its
    /// materialized sum (slot `n_groups + s`) or its groups one by one.
    sources: Vec<Vec<u32>>,
    /// Number of materialized combinations.
    n_combos: usize,
    /// For each materialized combination (by slot): its mask id, the slot of the largest
    /// materialized subset it starts from (if any), and the groups to add to it.
    combo_build: Vec<(usize, Option<usize>, Vec<u32>)>,
    /// `admissible(x_k, w_i)` per node.
    node_ok: Vec<bool>,
    /// Per `(k, u)`: the mask id.
    mask_id: Vec<u32>,
    /// Cell index on each axis, `d` per `(k, u)` with a non-empty mask, in `(k, u)` order
    /// (triples whose successor counts for nothing store no position).
    cells: Vec<u32>,
    /// Local coordinate on each axis, laid out like `cells`.
    ts: Vec<f64>,
}

/// The factored, parallel Bellman operator with its plan computed once.
pub struct FastBellman<'a, P: Problem> {
    problem: &'a P,
    grid: &'a Grid,
    kind: Interpolation,
    delta: f64,
    plans: Vec<RowPlan>,
}

impl<'a, P: Problem> FastBellman<'a, P> {
    /// Builds the plan: calls `step` once per `(w_i, x_k, u)` and `admissible` once per
    /// successor and group (in parallel).
    pub fn new(
        problem: &'a P,
        grid: &'a Grid,
        chain: &TransitionMatrix,
        kind: Interpolation,
        delta: f64,
    ) -> Result<Self> {
        validate(problem, grid, chain)?;
        let plans = (0..problem.n_disturbances())
            .into_par_iter()
            .map(|i| build_row(problem, grid, chain, kind, i))
            .collect();
        Ok(Self {
            problem,
            grid,
            kind,
            delta,
            plans,
        })
    }

    /// The discount factor.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Bytes held by the plan (approximate).
    pub fn plan_bytes(&self) -> usize {
        self.plans
            .iter()
            .map(|p| p.cells.len() * 4 + p.ts.len() * 8 + p.mask_id.len() * 4 + p.node_ok.len())
            .sum()
    }

    /// One sweep: `v_new = T(v_old)`, both laid out `[w][node]`; returns
    /// `max |v_new - v_old|` (NaN if a value is not finite).
    pub fn apply(&self, v_old: &[f64], v_new: &mut [f64]) -> Result<f64> {
        self.check_len(v_old.len(), v_new.len(), None)?;
        Ok(self.sweep(v_old, v_new, None))
    }

    fn check_len(&self, a: usize, b: usize, c: Option<usize>) -> Result<()> {
        let size = self.grid.n_nodes() * self.plans.len();
        if a != size || b != size || c.is_some_and(|c| c != size) {
            return Err(Error::Mismatch(format!(
                "value arrays have {a}, {b}{} entries, expected {size} ([w][node])",
                c.map(|c| format!(", {c}")).unwrap_or_default()
            )));
        }
        Ok(())
    }

    /// One sweep that also writes the greedy policy table (`[w][node]`, tie-break of
    /// [`crate::policy`] with tolerance `policy_epsilon`; [`crate::policy::NO_CONTROL`] at
    /// inadmissible nodes). Returns `max |v_new - v_old|`.
    pub fn apply_with_policy(
        &self,
        v_old: &[f64],
        v_new: &mut [f64],
        policy: &mut [u32],
        policy_epsilon: f64,
    ) -> Result<f64> {
        self.check_len(v_old.len(), v_new.len(), Some(policy.len()))?;
        Ok(self.sweep(v_old, v_new, Some((policy, policy_epsilon))))
    }

    fn sweep(&self, v_old: &[f64], v_new: &mut [f64], policy: Option<(&mut [u32], f64)>) -> f64 {
        let n = self.grid.n_nodes();
        debug_assert_eq!(v_old.len(), n * self.plans.len());
        debug_assert_eq!(v_new.len(), v_old.len());
        match policy {
            None => v_new
                .par_chunks_mut(n)
                .zip(self.plans.par_iter())
                .enumerate()
                .map_init(Vec::new, |buf, (i, (out, plan))| {
                    self.row(i, plan, v_old, out, None, buf)
                })
                .reduce(|| 0.0, nan_max),
            Some((pol, eps)) => v_new
                .par_chunks_mut(n)
                .zip(pol.par_chunks_mut(n))
                .zip(self.plans.par_iter())
                .enumerate()
                .map_init(Vec::new, |buf, (i, ((out, p), plan))| {
                    self.row(i, plan, v_old, out, Some((p, eps)), buf)
                })
                .reduce(|| 0.0, nan_max),
        }
    }

    fn row(
        &self,
        i: usize,
        plan: &RowPlan,
        v_old: &[f64],
        out: &mut [f64],
        mut policy: Option<(&mut [u32], f64)>,
        ev: &mut Vec<f64>,
    ) -> f64 {
        let n = self.grid.n_nodes();
        let d = self.grid.dim();
        let m = self.problem.n_controls();
        let neutral = self.problem.neutral_control();
        // Expected next values per group, then materialized combinations.
        let ng = plan.groups.len();
        // The buffer is reused across rows: every slot is fully overwritten below.
        ev.resize((ng + plan.n_combos) * n, 0.0);
        for (g, group) in plan.groups.iter().enumerate() {
            let dst = &mut ev[g * n..(g + 1) * n];
            // Two chain entries per pass over the grid; the sums are in the order of `j`.
            for (c, pair) in group.chunks(2).enumerate() {
                let (j1, p1) = pair[0];
                let s1 = &v_old[j1 * n..(j1 + 1) * n];
                match (c, pair.get(1)) {
                    (0, None) => {
                        for (a, &b) in dst.iter_mut().zip(s1) {
                            *a = p1 * b;
                        }
                    }
                    (0, Some(&(j2, p2))) => {
                        let s2 = &v_old[j2 * n..(j2 + 1) * n];
                        for ((a, &b1), &b2) in dst.iter_mut().zip(s1).zip(s2) {
                            *a = p1 * b1 + p2 * b2;
                        }
                    }
                    (_, None) => {
                        for (a, &b) in dst.iter_mut().zip(s1) {
                            *a += p1 * b;
                        }
                    }
                    (_, Some(&(j2, p2))) => {
                        let s2 = &v_old[j2 * n..(j2 + 1) * n];
                        for ((a, &b1), &b2) in dst.iter_mut().zip(s1).zip(s2) {
                            *a = *a + p1 * b1 + p2 * b2;
                        }
                    }
                }
            }
        }
        for (s, (_, base, add)) in plan.combo_build.iter().enumerate() {
            let (head, tail) = ev.split_at_mut((ng + s) * n);
            let dst = &mut tail[..n];
            match base {
                Some(b) => dst.copy_from_slice(&head[(ng + b) * n..(ng + b + 1) * n]),
                None => dst.fill(0.0),
            }
            for &g in add {
                let src = &head[g as usize * n..(g as usize + 1) * n];
                for (a, &b) in dst.iter_mut().zip(src) {
                    *a += b;
                }
            }
        }
        let linear = self.kind == Interpolation::Linear;
        let strides = self.grid.strides();
        let interp = |cells: &[u32], ts: &[f64], vals: &[f64]| {
            if linear {
                eval_linear(strides, cells, ts, vals)
            } else {
                eval_positions(self.grid, self.kind, cells, ts, vals)
            }
        };
        let axes = self.grid.axes();
        let shape = self.grid.shape();
        // Node coordinates by an odometer over the multi-index (no divisions).
        let mut idx = vec![0usize; d];
        let mut x: Vec<f64> = axes.iter().map(|a| a.points()[0]).collect();
        let mut q = vec![0.0; m];
        let mut residual: f64 = 0.0;
        let mut pos = 0usize;
        for k in 0..n {
            if k > 0 {
                let mut a = d - 1;
                loop {
                    idx[a] += 1;
                    if idx[a] < shape[a] {
                        x[a] = axes[a].points()[idx[a]];
                        break;
                    }
                    idx[a] = 0;
                    x[a] = axes[a].points()[0];
                    if a == 0 {
                        break;
                    }
                    a -= 1;
                }
            }
            if !plan.node_ok[k] {
                out[k] = 0.0;
                if let Some((p, _)) = policy.as_mut() {
                    p[k] = crate::policy::NO_CONTROL;
                }
                residual = residual.max(v_old[i * n + k].abs());
                continue;
            }
            for (u, qu) in q.iter_mut().enumerate() {
                let r = self.problem.reward(&x, u, i);
                let ku = k * m + u;
                let mid = plan.mask_id[ku] as usize;
                let mut acc = 0.0;
                if mid != 0 {
                    let cells = &plan.cells[pos * d..(pos + 1) * d];
                    let ts = &plan.ts[pos * d..(pos + 1) * d];
                    pos += 1;
                    for &s in &plan.sources[mid] {
                        let s = s as usize;
                        acc += interp(cells, ts, &ev[s * n..(s + 1) * n]);
                    }
                }
                *qu = r + self.delta * acc;
            }
            let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if let Some((p, eps)) = policy.as_mut() {
                p[k] = choose(&q, neutral, *eps) as u32;
            }
            out[k] = best;
            residual = residual.max((best - v_old[i * n + k]).abs());
        }
        // NaN-propagating: a NaN value makes the residual NaN.
        if out.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        residual
    }
}

/// `max` that propagates NaN (`f64::max` drops it).
pub(super) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

impl<P: Problem> super::bounds::Operator for FastBellman<'_, P> {
    fn delta(&self) -> f64 {
        self.delta
    }
    fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<f64> {
        FastBellman::apply(self, v, out)
    }
}

/// Whether sorted list `a` is a subset of sorted list `b`.
fn is_subset(a: &[u32], b: &[u32]) -> bool {
    a.iter().all(|g| b.binary_search(g).is_ok())
}

fn build_row<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    kind: Interpolation,
    i: usize,
) -> RowPlan {
    let n = grid.n_nodes();
    let d = grid.dim();
    let m = problem.n_controls();
    // Local groups by admissibility key, in order of first appearance along the row.
    let mut key_to_group: HashMap<usize, usize> = HashMap::new();
    let mut groups: Vec<Vec<(usize, f64)>> = Vec::new();
    for &(j, p) in chain.row(i) {
        let key = problem.admissibility_key(j);
        let g = *key_to_group.entry(key).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push((j, p));
    }
    let reps: Vec<usize> = groups.iter().map(|g| g[0].0).collect();
    let mut masks: Vec<Vec<u32>> = vec![Vec::new()];
    let mut mask_index: HashMap<Vec<u32>, u32> = HashMap::new();
    mask_index.insert(Vec::new(), 0);
    let mut mask_count: Vec<usize> = vec![0];
    let mut node_ok = vec![false; n];
    let mut mask_id = vec![0u32; n * m];
    let mut cells: Vec<u32> = Vec::new();
    let mut ts: Vec<f64> = Vec::new();
    let mut pos_cells = vec![0u32; d];
    let mut pos_ts = vec![0.0f64; d];
    let mut x = vec![0.0; d];
    let mut next = vec![0.0; d];
    let mut admits: Vec<u32> = Vec::with_capacity(groups.len());
    for (k, ok) in node_ok.iter_mut().enumerate() {
        grid.node_into(k, &mut x);
        if !problem.admissible(&x, i) {
            continue;
        }
        *ok = true;
        for u in 0..m {
            let ku = k * m + u;
            admits.clear();
            if let Transition::Next = problem.step(&x, u, i, &mut next) {
                for (g, &j) in reps.iter().enumerate() {
                    if problem.admissible(&next, j) {
                        admits.push(g as u32);
                    }
                }
                for a in 0..d {
                    let (c, t) = grid.axes()[a].locate(next[a]);
                    pos_cells[a] = c as u32;
                    pos_ts[a] = t;
                }
            }
            let id = match mask_index.get(&admits) {
                Some(&id) => id,
                None => {
                    let id = masks.len() as u32;
                    masks.push(admits.clone());
                    mask_count.push(0);
                    mask_index.insert(admits.clone(), id);
                    id
                }
            };
            mask_count[id as usize] += 1;
            mask_id[ku] = id;
            if id != 0 {
                cells.extend_from_slice(&pos_cells);
                ts.extend_from_slice(&pos_ts);
            }
        }
    }
    // Materialize a combination when interpolating its groups one by one would cost more
    // than summing them on the whole grid once per sweep.
    let corner_cost = match kind {
        Interpolation::Linear => 1usize << d,
        Interpolation::Cubic => 1usize << (2 * d),
    };
    // Build order: smaller masks first, each from its largest materialized subset.
    let mut chosen: Vec<usize> = (0..masks.len())
        .filter(|&mid| {
            let s = masks[mid].len();
            s >= 2 && mask_count[mid] * (s - 1) * corner_cost > n * s
        })
        .collect();
    chosen.sort_by_key(|&mid| (masks[mid].len(), mid));
    let mut combo_slot: Vec<Option<usize>> = vec![None; masks.len()];
    let mut combo_build: Vec<(usize, Option<usize>, Vec<u32>)> = Vec::with_capacity(chosen.len());
    for &mid in &chosen {
        let mask = &masks[mid];
        let base = combo_build
            .iter()
            .enumerate()
            .filter(|(_, (m2, _, _))| is_subset(&masks[*m2], mask))
            .max_by_key(|(slot, (m2, _, _))| (masks[*m2].len(), usize::MAX - slot))
            .map(|(slot, (m2, _, _))| (slot, *m2));
        let add = match base {
            Some((_, m2)) => mask
                .iter()
                .copied()
                .filter(|g| masks[m2].binary_search(g).is_err())
                .collect(),
            None => mask.clone(),
        };
        combo_slot[mid] = Some(combo_build.len());
        combo_build.push((mid, base.map(|b| b.0), add));
    }
    let n_combos = combo_build.len();
    let ng = groups.len() as u32;
    let sources = masks
        .iter()
        .zip(&combo_slot)
        .map(|(mask, slot)| match slot {
            Some(s) => vec![ng + *s as u32],
            None => mask.clone(),
        })
        .collect();
    cells.shrink_to_fit();
    ts.shrink_to_fit();
    RowPlan {
        groups,
        sources,
        n_combos,
        combo_build,
        node_ok,
        mask_id,
        cells,
        ts,
    }
}
