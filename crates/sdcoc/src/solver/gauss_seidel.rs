//! Gauss-Seidel value iteration ordered along the drift, with the self-loop removed
//! analytically in each backup.
//!
//! The fixed point is the one of plain value iteration (paper Section 4):
//! `V(x_k, w_i) = max_u {r + delta sum_j p_ij F(f(x_k, u, w_i), w_j)}`. Two changes make it
//! reach that fixed point in far fewer sweeps when each step moves the state by a small
//! fraction of a grid cell:
//!
//! 1. **Self-loop removal.** The successor of `(x_k, w_i, u)` puts the weight
//!    `s = p_ii * c_k` back on the state itself (`c_k` the interpolation weight of node `k` in
//!    the stencil at `x'`, when `(x', w_i)` is admissible). Writing the backup as
//!    `Q = r + delta (R + s Q)`, with `R` the rest of the expectation, and solving for `Q`:
//!    `Q = (r + delta R) / (1 - delta s)`. At a fixed point this is the same equation, so the
//!    fixed point is unchanged; but a state that would need `1 / (1 - s)` sweeps to absorb its
//!    own contribution gets it in one.
//! 2. **In-place updates in drift order.** Values are updated in place, state by state. When an
//!    axis is monotone under the dynamics (every successor's coordinate is `<=`, or every one
//!    is `>=`, the current one: e.g. the fuel mass never increases), the nodes are visited from
//!    the end the drift goes toward, so successors are updated before the states that lead to
//!    them. With linear interpolation the successors of a layer of that axis then lie in that
//!    layer and the ones already visited, so each layer is iterated to convergence before the
//!    next (block triangular solve): converged layers are never swept again. The other axes
//!    alternate direction from pass to pass (symmetric Gauss-Seidel).
//! 3. **Layer start and extrapolation.** A layer starts from the linear extrapolation of the
//!    two layers before it (instead of 0), and after each forward + backward pair whose change
//!    shrinks by a steady ratio `rho` the remaining error `change * rho / (1 - rho)` of the
//!    dominant slow mode is added (Lyusternik). Neither changes the fixed point; both make the
//!    iterate no longer monotone, so the lower bound is certified by
//!    [`super::bounds`] (scaling), not by monotonicity. Both can be turned off.
//!
//! Optionally ([`GaussSeidelPlan::set_node_blocks`]) all `w` of a node are solved together
//! (node-block elimination by a local policy iteration): fewer passes, dearer passes; on the
//! sUAV problem it is slower overall.
//!
//! Internally values are stored node-major (`[node][w]`); per `(node, w_i)` the
//! expectation `EV_i = sum_j p_ij V(., w_j)` is kept up to date incrementally (re-summed at the
//! start of each pass, so rounding does not accumulate), so the usual backup interpolates one
//! field. Successors for which only some `w_j` are admissible sum over those `w_j` directly.
//!
//! Single-threaded by design (the order of updates is the method): results do not depend on
//! the number of threads.
//!
//! **When it wins:** slow drift (exit times of many steps), especially `delta = 1`, where plain
//! value iteration needs a number of sweeps of the order of the exit time. It does not win
//! when the chain or the dynamics mix fast, where a parallel Jacobi sweep
//! ([`super::Method::Fast`]) converges in a few sweeps anyway.

// Index loops address several parallel arrays (values, plan, policy) by the same index.
#![allow(clippy::needless_range_loop)]

use super::fast::nan_max;
use super::validate;
use crate::grid::{Grid, Interpolation, MAX_DIM};
use crate::problem::{Problem, Transition};
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;
use std::collections::HashMap;

/// Mask code: the successor counts for nothing (an exit, or no `w_j` admissible).
const NONE: u32 = 0;
/// Mask code: every `w_j` of the row is admissible at the successor.
const FULL: u32 = 1;

/// The precomputed plan of the Gauss-Seidel method, laid out by `(node, w_i, u)`.
pub struct GaussSeidelPlan {
    n: usize,
    n_w: usize,
    m: usize,
    d: usize,
    kind: Interpolation,
    strides: Vec<usize>,
    /// Per-axis points (for the cubic weights).
    grid: Grid,
    /// `admissible(x_k, w_i)`, node-major.
    state_ok: Vec<bool>,
    /// Per `(k, i, u)`: reward.
    reward: Vec<f64>,
    /// Per `(k, i, u)`: [`NONE`], [`FULL`] or `2 + index` into `partial`.
    mask: Vec<u32>,
    /// Per `(k, i, u)`, `d` entries each: the successor's cell on each axis.
    cells: Vec<u32>,
    /// Like `cells`: the local coordinate on each axis.
    ts: Vec<f64>,
    /// Partial masks: the admissible `(j, p_ij)` of a row.
    partial: Vec<Vec<(u32, f64)>>,
    /// Per partial mask: `p_ii` if `w_i` is among them, else 0.
    partial_self: Vec<f64>,
    /// Chain rows `(j, p_ij)` and columns `(i, p_ij)`.
    rows: Vec<Vec<(u32, f64)>>,
    cols: Vec<Vec<(u32, f64)>>,
    /// `p_ii` per row.
    p_self: Vec<f64>,
    /// Smallest reward over admissible `(x_k, w_i, u)` (`+inf` if none).
    r_min: f64,
    /// Per axis: +1 if no successor coordinate exceeds the current one (the drift goes
    /// down: visit ascending), -1 if none is below (visit descending), 0 otherwise.
    monotone: Vec<i8>,
    /// Node-block elimination rather than state-by-state updates (default off).
    block: bool,
    /// Lyusternik extrapolation of the slow mode (default on).
    extrapolate: bool,
    /// Initial guess of each layer from the layers below (default on).
    guess: bool,
    /// Linear interpolation in three dimensions (specialized backup).
    lin3: bool,
    /// The problem's neutral control (tie-break target of the policy table).
    neutral: usize,
}

/// What one in-place pass does at each state.
pub(super) enum Backup<'p> {
    /// The Bellman backup `max_u Q` (Gauss-Seidel value iteration).
    Max,
    /// `max_u Q`, recording the maximizing control per state (node-major) in the slice
    /// (policy improvement of [`super::policy_iteration`]).
    Improve(&'p mut [u32]),
    /// `Q` of the given control per state (node-major): policy evaluation.
    Evaluate(&'p [u32]),
}

/// Per-axis interpolation weights at a successor.
#[derive(Clone, Copy)]
struct AxisWeights {
    start: [usize; MAX_DIM],
    width: [usize; MAX_DIM],
    w: [[f64; 4]; MAX_DIM],
}

impl GaussSeidelPlan {
    /// Builds the plan: calls `step` once per `(x_k, w_i, u)` and `admissible` once per
    /// successor and `w_j` of the row (in parallel over nodes).
    pub fn new<P: Problem>(
        problem: &P,
        grid: &Grid,
        chain: &TransitionMatrix,
        kind: Interpolation,
    ) -> Result<Self> {
        validate(problem, grid, chain)?;
        let n = grid.n_nodes();
        let n_w = chain.n_states();
        let m = problem.n_controls();
        let d = grid.dim();
        let rows: Vec<Vec<(u32, f64)>> = (0..n_w)
            .map(|i| chain.row(i).iter().map(|&(j, p)| (j as u32, p)).collect())
            .collect();
        let mut cols: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n_w];
        for (i, row) in rows.iter().enumerate() {
            for &(j, p) in row {
                cols[j as usize].push((i as u32, p));
            }
        }
        let p_self: Vec<f64> = rows
            .iter()
            .enumerate()
            .map(|(i, row)| row.iter().find(|e| e.0 as usize == i).map_or(0.0, |e| e.1))
            .collect();
        // Per node (in parallel): everything about its (i, u) triples.
        struct NodePart {
            ok: Vec<bool>,
            reward: Vec<f64>,
            mask: Vec<Result<u32, Vec<u32>>>,
            cells: Vec<u32>,
            ts: Vec<f64>,
            up: Vec<bool>,
            down: Vec<bool>,
            r_min: f64,
        }
        let parts: Vec<NodePart> = (0..n)
            .into_par_iter()
            .map(|k| {
                let mut x = vec![0.0; d];
                let mut next = vec![0.0; d];
                grid.node_into(k, &mut x);
                let mut part = NodePart {
                    ok: vec![false; n_w],
                    reward: vec![0.0; n_w * m],
                    mask: Vec::with_capacity(n_w * m),
                    cells: vec![0; n_w * m * d],
                    ts: vec![0.0; n_w * m * d],
                    up: vec![false; d],
                    down: vec![false; d],
                    r_min: f64::INFINITY,
                };
                let mut admitted: Vec<u32> = Vec::new();
                for i in 0..n_w {
                    let ok = problem.admissible(&x, i);
                    part.ok[i] = ok;
                    for u in 0..m {
                        let e = i * m + u;
                        if !ok {
                            part.mask.push(Ok(NONE));
                            continue;
                        }
                        let r = problem.reward(&x, u, i);
                        part.reward[e] = r;
                        part.r_min = part.r_min.min(r);
                        admitted.clear();
                        let mut all = true;
                        if let Transition::Next = problem.step(&x, u, i, &mut next) {
                            for &(j, _) in &rows[i] {
                                if problem.admissible(&next, j as usize) {
                                    admitted.push(j);
                                } else {
                                    all = false;
                                }
                            }
                            for a in 0..d {
                                let (c, t) = grid.axes()[a].locate(next[a]);
                                part.cells[e * d + a] = c as u32;
                                part.ts[e * d + a] = t;
                                if next[a] > x[a] {
                                    part.up[a] = true;
                                }
                                if next[a] < x[a] {
                                    part.down[a] = true;
                                }
                            }
                        }
                        part.mask.push(if admitted.is_empty() {
                            Ok(NONE)
                        } else if all {
                            Ok(FULL)
                        } else {
                            Err(admitted.clone())
                        });
                    }
                }
                part
            })
            .collect();
        let mut state_ok = Vec::with_capacity(n * n_w);
        let mut reward = Vec::with_capacity(n * n_w * m);
        let mut mask = Vec::with_capacity(n * n_w * m);
        let mut cells = Vec::with_capacity(n * n_w * m * d);
        let mut ts = Vec::with_capacity(n * n_w * m * d);
        let mut partial: Vec<Vec<(u32, f64)>> = Vec::new();
        let mut partial_self = Vec::new();
        let mut partial_index: HashMap<(usize, Vec<u32>), u32> = HashMap::new();
        let mut up = vec![false; d];
        let mut down = vec![false; d];
        let mut r_min = f64::INFINITY;
        for part in parts {
            state_ok.extend_from_slice(&part.ok);
            reward.extend_from_slice(&part.reward);
            cells.extend_from_slice(&part.cells);
            ts.extend_from_slice(&part.ts);
            r_min = r_min.min(part.r_min);
            for a in 0..d {
                up[a] |= part.up[a];
                down[a] |= part.down[a];
            }
            for (e, mk) in part.mask.into_iter().enumerate() {
                let i = e / m;
                mask.push(match mk {
                    Ok(c) => c,
                    Err(js) => {
                        let key = (i, js);
                        match partial_index.get(&key) {
                            Some(&id) => id,
                            None => {
                                let id = 2 + partial.len() as u32;
                                let list: Vec<(u32, f64)> = key
                                    .1
                                    .iter()
                                    .map(|&j| {
                                        let p =
                                            rows[i].iter().find(|e| e.0 == j).map_or(0.0, |e| e.1);
                                        (j, p)
                                    })
                                    .collect();
                                partial_self.push(
                                    list.iter().find(|e| e.0 as usize == i).map_or(0.0, |e| e.1),
                                );
                                partial.push(list);
                                partial_index.insert(key, id);
                                id
                            }
                        }
                    }
                });
            }
        }
        let monotone = (0..d)
            .map(|a| match (up[a], down[a]) {
                (false, _) => 1,
                (true, false) => -1,
                (true, true) => 0,
            })
            .collect();
        Ok(Self {
            n,
            n_w,
            m,
            d,
            kind,
            strides: grid.strides().to_vec(),
            grid: grid.clone(),
            state_ok,
            reward,
            mask,
            cells,
            ts,
            partial,
            partial_self,
            rows,
            cols,
            p_self,
            r_min,
            monotone,
            block: false,
            extrapolate: true,
            guess: true,
            lin3: kind == Interpolation::Linear && d == 3,
            neutral: problem.neutral_control(),
        })
    }

    /// Chooses node-block elimination (`true`: all `w` of a node solved together by a local
    /// policy iteration) or state-by-state updates with scalar self-loop removal (`false`,
    /// default; on the sUAV problem it is cheaper per pass and needs about as many passes).
    pub fn set_node_blocks(&mut self, on: bool) {
        self.block = on;
    }

    /// Turns the initial guess of each layer from the layers below on (default) or off.
    pub fn set_layer_guess(&mut self, on: bool) {
        self.guess = on;
    }

    /// Turns the extrapolation of the slow mode on (default) or off.
    pub fn set_extrapolation(&mut self, on: bool) {
        self.extrapolate = on;
    }

    /// The interpolation the plan was built for.
    pub fn interpolation(&self) -> Interpolation {
        self.kind
    }

    /// Number of disturbance states.
    pub fn n_disturbances(&self) -> usize {
        self.n_w
    }

    /// Smallest reward over admissible state-control pairs (`+inf` if there are none).
    pub fn r_min(&self) -> f64 {
        self.r_min
    }

    /// Per axis: `1` if the drift never increases the coordinate, `-1` if it never decreases
    /// it, `0` otherwise.
    pub fn monotone_axes(&self) -> &[i8] {
        &self.monotone
    }

    /// Bytes held by the plan (approximate).
    pub fn plan_bytes(&self) -> usize {
        self.state_ok.len()
            + self.reward.len() * 8
            + self.mask.len() * 4
            + self.cells.len() * 4
            + self.ts.len() * 8
    }

    #[inline]
    fn axis_weights(&self, e: usize) -> AxisWeights {
        let d = self.d;
        let mut aw = AxisWeights {
            start: [0; MAX_DIM],
            width: [0; MAX_DIM],
            w: [[0.0; 4]; MAX_DIM],
        };
        let cells = &self.cells[e * d..(e + 1) * d];
        let ts = &self.ts[e * d..(e + 1) * d];
        for a in 0..d {
            match self.kind {
                Interpolation::Linear => {
                    aw.start[a] = cells[a] as usize;
                    aw.width[a] = 2;
                    aw.w[a] = [1.0 - ts[a], ts[a], 0.0, 0.0];
                }
                Interpolation::Cubic => {
                    let (s, wd, w) =
                        self.grid.axes()[a].weights(cells[a] as usize, ts[a], self.kind);
                    aw.start[a] = s;
                    aw.width[a] = wd;
                    aw.w[a] = w;
                }
            }
        }
        aw
    }

    /// Calls `f(node, weight)` for every stencil node with a nonzero weight.
    #[inline]
    fn for_corners(&self, aw: &AxisWeights, mut f: impl FnMut(usize, f64)) {
        let d = self.d;
        if self.kind == Interpolation::Linear && d == 3 {
            let (s0, s1) = (self.strides[0], self.strides[1]);
            let base = aw.start[0] * s0 + aw.start[1] * s1 + aw.start[2];
            for b0 in 0..2 {
                let w0 = aw.w[0][b0];
                if w0 == 0.0 {
                    continue;
                }
                for b1 in 0..2 {
                    let w01 = w0 * aw.w[1][b1];
                    if w01 == 0.0 {
                        continue;
                    }
                    let o = base + b0 * s0 + b1 * s1;
                    for b2 in 0..2 {
                        let w = w01 * aw.w[2][b2];
                        if w != 0.0 {
                            f(o + b2, w);
                        }
                    }
                }
            }
            return;
        }
        let mut idx = [0usize; MAX_DIM];
        loop {
            let mut w = 1.0;
            let mut node = 0;
            for a in 0..d {
                w *= aw.w[a][idx[a]];
                node += (aw.start[a] + idx[a]) * self.strides[a];
            }
            if w != 0.0 {
                f(node, w);
            }
            let mut a = d;
            loop {
                if a == 0 {
                    return;
                }
                a -= 1;
                idx[a] += 1;
                if idx[a] < aw.width[a] {
                    break;
                }
                idx[a] = 0;
            }
        }
    }

    /// The axis along which layers are solved one after the other: the first monotone axis,
    /// with linear interpolation (successors then stay in visited layers).
    fn block_axis(&self) -> Option<usize> {
        if self.kind != Interpolation::Linear {
            return None;
        }
        (0..self.d).find(|&a| self.monotone[a] != 0)
    }

    /// Node visiting orders: blocks (layers of the blocking axis, or the whole grid), each
    /// with a forward and a backward order of its nodes.
    fn blocks(&self) -> Vec<[Vec<u32>; 2]> {
        let d = self.d;
        let shape = self.grid.shape();
        // Axis order: monotone axes first (outermost), then the others.
        let mut axes: Vec<usize> = (0..d).filter(|&a| self.monotone[a] != 0).collect();
        axes.extend((0..d).filter(|&a| self.monotone[a] == 0));
        let block_axis = self.block_axis();
        let order = |reverse_free: bool, fixed: Option<(usize, usize)>| -> Vec<u32> {
            let mut out = Vec::new();
            let mut idx = vec![0usize; d];
            let pos = |a: usize, i: usize| -> usize {
                let forward = match self.monotone[a] {
                    1 => true,
                    -1 => false,
                    _ => !reverse_free,
                };
                if forward { i } else { shape[a] - 1 - i }
            };
            loop {
                let mut node = 0;
                let mut skip = false;
                for &a in &axes {
                    let ia = pos(a, idx[a]);
                    if let Some((fa, fi)) = fixed
                        && fa == a
                        && ia != fi
                    {
                        skip = true;
                    }
                    node += ia * self.strides[a];
                }
                if !skip {
                    out.push(node as u32);
                }
                // Odometer, innermost = last of `axes`.
                let mut t = d;
                loop {
                    if t == 0 {
                        return out;
                    }
                    t -= 1;
                    let a = axes[t];
                    idx[a] += 1;
                    if idx[a] < shape[a] {
                        break;
                    }
                    idx[a] = 0;
                }
            }
        };
        match block_axis {
            None => vec![[order(false, None), order(true, None)]],
            Some(a) => (0..shape[a])
                .map(|l| {
                    let layer = if self.monotone[a] == 1 {
                        l
                    } else {
                        shape[a] - 1 - l
                    };
                    [
                        order(false, Some((a, layer))),
                        order(true, Some((a, layer))),
                    ]
                })
                .collect(),
        }
    }

    /// `EV_i(k) = sum_j p_ij V(k, w_j)` for the given nodes (node-major `v`, `ev`).
    fn resum(&self, nodes: &[u32], v: &[f64], ev: &mut [f64]) {
        let nw = self.n_w;
        for &k in nodes {
            let k = k as usize;
            let vk = &v[k * nw..(k + 1) * nw];
            for (i, row) in self.rows.iter().enumerate() {
                let mut s = 0.0;
                for &(j, p) in row {
                    s += p * vk[j as usize];
                }
                ev[k * nw + i] = s;
            }
        }
    }

    /// The backup of `(x_k, w_i)` under control `u` with the self-loop removed, from the
    /// current node-major values `v` and expectations `ev`.
    #[inline]
    fn q(&self, k: usize, i: usize, u: usize, delta: f64, v: &[f64], ev: &[f64]) -> f64 {
        let (r, sum, self_w) = self.parts(k, i, u, v, ev);
        let a = delta * self_w;
        if self_w > 0.0 && a < 1.0 {
            (r + delta * (sum - self_w * v[k * self.n_w + i])) / (1.0 - a)
        } else {
            r + delta * sum
        }
    }

    /// The plain backup `r + delta * sum_j p_ij F(x', w_j)` of `(x_k, w_i)` under `u` (no
    /// self-loop removal: one application of the Bellman operator's term).
    #[inline]
    pub(super) fn q_plain(
        &self,
        k: usize,
        i: usize,
        u: usize,
        delta: f64,
        v: &[f64],
        ev: &[f64],
    ) -> f64 {
        let (r, sum, _) = self.parts(k, i, u, v, ev);
        r + delta * sum
    }

    /// `(r, sum, s)` of `(x_k, w_i, u)`: the reward, the expected next value
    /// `sum_j p_ij F(x', w_j)` over the admissible `w_j` (from node-major `v` and `ev`), and
    /// the weight `s` that this expectation puts on the state itself.
    #[inline(always)]
    fn parts(&self, k: usize, i: usize, u: usize, v: &[f64], ev: &[f64]) -> (f64, f64, f64) {
        let nw = self.n_w;
        let e = (k * nw + i) * self.m + u;
        let r = self.reward[e];
        let mk = self.mask[e];
        if mk == NONE {
            return (r, 0.0, 0.0);
        }
        if mk == FULL && self.lin3 {
            let (sum, self_w) = self.parts_lin3(k, i, e, ev);
            return (r, sum, self_w);
        }
        let aw = self.axis_weights(e);
        let mut sum = 0.0;
        let mut self_w = 0.0;
        if mk == FULL {
            self.for_corners(&aw, |c, w| {
                sum += w * ev[c * nw + i];
                if c == k {
                    self_w = w;
                }
            });
            self_w *= self.p_self[i];
        } else {
            let list = &self.partial[(mk - 2) as usize];
            self.for_corners(&aw, |c, w| {
                let vc = &v[c * nw..(c + 1) * nw];
                let mut s = 0.0;
                for &(j, p) in list {
                    s += p * vc[j as usize];
                }
                sum += w * s;
                if c == k {
                    self_w = w;
                }
            });
            self_w *= self.partial_self[(mk - 2) as usize];
        }
        (r, sum, self_w)
    }

    /// One in-place pass over `nodes` that solves, at each node, the `n_w` values
    /// `V(x_k, .)` exactly given the values at all other nodes (node-block elimination of the
    /// self-loops: the weight every `(x_k, w_i, u)` puts back on node `k`, for every `w_j`).
    /// The local problem is a small Markov decision process over `w`; it is solved by policy
    /// iteration from the greedy policy of the current values, each policy evaluated by
    /// Gaussian elimination (the local matrix `I - A` is strictly diagonally dominant when
    /// every row leaks; a node where it is not falls back to scalar self-loop removal).
    /// Returns the largest change.
    fn pass_block(
        &self,
        nodes: &[u32],
        delta: f64,
        v: &mut [f64],
        ev: &mut [f64],
        scratch: &mut BlockScratch,
    ) -> f64 {
        let (nw, m) = (self.n_w, self.m);
        let mut residual: f64 = 0.0;
        let BlockScratch {
            b,
            wk,
            mat,
            rhs,
            pol,
            vloc,
        } = scratch;
        b.resize(nw * m, 0.0);
        wk.resize(nw * m, 0.0);
        mat.resize(nw * nw, 0.0);
        rhs.resize(nw, 0.0);
        pol.resize(nw, 0);
        vloc.resize(nw, 0.0);
        for &k in nodes {
            let k = k as usize;
            let base = k * nw;
            // 1. Contributions of the other nodes, and the weight on node k.
            let mut any_self = false;
            for i in 0..nw {
                if !self.state_ok[base + i] {
                    continue;
                }
                for u in 0..m {
                    let e = (base + i) * m + u;
                    let r = self.reward[e];
                    let mk = self.mask[e];
                    let iu = i * m + u;
                    if mk == NONE {
                        b[iu] = r;
                        wk[iu] = 0.0;
                        continue;
                    }
                    let aw = self.axis_weights(e);
                    let mut sum = 0.0;
                    let mut self_w = 0.0;
                    if mk == FULL {
                        self.for_corners(&aw, |c, w| {
                            if c == k {
                                self_w = w;
                            } else {
                                sum += w * ev[c * nw + i];
                            }
                        });
                    } else {
                        let list = &self.partial[(mk - 2) as usize];
                        self.for_corners(&aw, |c, w| {
                            if c == k {
                                self_w = w;
                            } else {
                                let vc = &v[c * nw..(c + 1) * nw];
                                let mut s = 0.0;
                                for &(j, p) in list {
                                    s += p * vc[j as usize];
                                }
                                sum += w * s;
                            }
                        });
                    }
                    b[iu] = r + delta * sum;
                    wk[iu] = delta * self_w;
                    any_self |= self_w > 0.0;
                }
            }
            vloc.copy_from_slice(&v[base..base + nw]);
            if any_self {
                // 2. Local policy iteration.
                let q = |vl: &[f64], i: usize, u: usize| -> f64 {
                    let iu = i * m + u;
                    let a = wk[iu];
                    if a == 0.0 {
                        return b[iu];
                    }
                    let e = (base + i) * m + u;
                    let mk = self.mask[e];
                    let mut s = 0.0;
                    if mk == FULL {
                        for &(j, p) in &self.rows[i] {
                            s += p * vl[j as usize];
                        }
                    } else {
                        for &(j, p) in &self.partial[(mk - 2) as usize] {
                            s += p * vl[j as usize];
                        }
                    }
                    b[iu] + a * s
                };
                for i in 0..nw {
                    if self.state_ok[base + i] {
                        let mut best = (f64::NEG_INFINITY, 0);
                        for u in 0..m {
                            let x = q(vloc, i, u);
                            if x > best.0 {
                                best = (x, u);
                            }
                        }
                        pol[i] = best.1;
                    }
                }
                let mut solved = false;
                for _ in 0..50 {
                    // Build I - A_pol and b_pol.
                    mat.fill(0.0);
                    for i in 0..nw {
                        mat[i * nw + i] = 1.0;
                        if !self.state_ok[base + i] {
                            rhs[i] = 0.0;
                            continue;
                        }
                        let iu = i * m + pol[i];
                        rhs[i] = b[iu];
                        let a = wk[iu];
                        if a == 0.0 {
                            continue;
                        }
                        let mk = self.mask[(base + i) * m + pol[i]];
                        let list: &[(u32, f64)] = if mk == FULL {
                            &self.rows[i]
                        } else {
                            &self.partial[(mk - 2) as usize]
                        };
                        for &(j, p) in list {
                            mat[i * nw + j as usize] -= a * p;
                        }
                    }
                    if !solve_dominant(mat, rhs, nw) {
                        break;
                    }
                    // rhs now holds the policy's local value; improve the policy.
                    let mut changed = false;
                    for i in 0..nw {
                        if !self.state_ok[base + i] {
                            continue;
                        }
                        let cur = q(rhs, i, pol[i]);
                        let tol = 1e-13 * cur.abs().max(1.0);
                        let mut best = (cur + tol, pol[i]);
                        for u in 0..m {
                            let x = q(rhs, i, u);
                            if x > best.0 {
                                best = (x, u);
                            }
                        }
                        if best.1 != pol[i] {
                            pol[i] = best.1;
                            changed = true;
                        }
                    }
                    vloc.copy_from_slice(rhs);
                    if !changed {
                        solved = true;
                        break;
                    }
                }
                if !solved {
                    // Fallback: scalar self-loop removal, state by state.
                    vloc.copy_from_slice(&v[base..base + nw]);
                    for i in 0..nw {
                        if !self.state_ok[base + i] {
                            continue;
                        }
                        let mut best = f64::NEG_INFINITY;
                        for u in 0..m {
                            best = best.max(self.q(k, i, u, delta, v, ev));
                        }
                        vloc[i] = best;
                    }
                }
            } else {
                for i in 0..nw {
                    if self.state_ok[base + i] {
                        let mut best = f64::NEG_INFINITY;
                        for u in 0..m {
                            best = best.max(b[i * m + u]);
                        }
                        vloc[i] = best;
                    }
                }
            }
            for i in 0..nw {
                let d = vloc[i] - v[base + i];
                if d.is_nan() {
                    return f64::NAN;
                }
                residual = residual.max(d.abs());
                v[base + i] = vloc[i];
            }
            self.resum(&[k as u32], v, ev);
        }
        residual
    }

    /// [`Self::parts`] for a full mask, linear interpolation in three dimensions (the common
    /// case, without the generic per-axis weights): `(sum, s)`.
    #[inline(always)]
    fn parts_lin3(&self, k: usize, i: usize, e: usize, ev: &[f64]) -> (f64, f64) {
        let nw = self.n_w;
        let (s0, s1) = (self.strides[0], self.strides[1]);
        let c = &self.cells[e * 3..e * 3 + 3];
        let t = &self.ts[e * 3..e * 3 + 3];
        let base = c[0] as usize * s0 + c[1] as usize * s1 + c[2] as usize;
        let (t0, t1, t2) = (t[0], t[1], t[2]);
        let f = |node: usize| ev[node * nw + i];
        let l = |node: usize| (1.0 - t2) * f(node) + t2 * f(node + 1);
        let a = (1.0 - t1) * l(base) + t1 * l(base + s1);
        let b = (1.0 - t1) * l(base + s0) + t1 * l(base + s0 + s1);
        let sum = (1.0 - t0) * a + t0 * b;
        // Weight of node k among the corners (0 if it is not one).
        let mut self_w = 0.0;
        if k >= base {
            let off = k - base;
            let (b0, rem) = if off >= s0 { (1, off - s0) } else { (0, off) };
            let (b1, b2) = if rem >= s1 { (1, rem - s1) } else { (0, rem) };
            if b2 <= 1 && b0 * s0 + b1 * s1 + b2 == off {
                let w0 = if b0 == 1 { t0 } else { 1.0 - t0 };
                let w1 = if b1 == 1 { t1 } else { 1.0 - t1 };
                let w2 = if b2 == 1 { t2 } else { 1.0 - t2 };
                self_w = w0 * w1 * w2 * self.p_self[i];
            }
        }
        (sum, self_w)
    }

    /// One in-place pass over `nodes` (w in the given direction at each node); returns the
    /// largest change.
    pub(super) fn pass(
        &self,
        nodes: &[u32],
        reverse_w: bool,
        delta: f64,
        v: &mut [f64],
        ev: &mut [f64],
        backup: &mut Backup<'_>,
    ) -> f64 {
        let nw = self.n_w;
        let mut residual: f64 = 0.0;
        for &k in nodes {
            let k = k as usize;
            for ii in 0..nw {
                let i = if reverse_w { nw - 1 - ii } else { ii };
                let s = k * nw + i;
                if !self.state_ok[s] {
                    continue;
                }
                let best = match backup {
                    Backup::Max => {
                        let mut best = f64::NEG_INFINITY;
                        for u in 0..self.m {
                            best = best.max(self.q(k, i, u, delta, v, ev));
                        }
                        best
                    }
                    Backup::Improve(pol) => {
                        let mut best = (f64::NEG_INFINITY, 0);
                        for u in 0..self.m {
                            let q = self.q(k, i, u, delta, v, ev);
                            if q > best.0 {
                                best = (q, u);
                            }
                        }
                        pol[s] = best.1 as u32;
                        best.0
                    }
                    Backup::Evaluate(pol) => self.q(k, i, pol[s] as usize, delta, v, ev),
                };
                let diff = best - v[s];
                if diff != 0.0 {
                    v[s] = best;
                    for &(i2, p) in &self.cols[i] {
                        ev[k * nw + i2 as usize] += p * diff;
                    }
                }
                if diff.is_nan() {
                    return f64::NAN;
                }
                residual = residual.max(diff.abs());
            }
        }
        residual
    }

    /// The states (node-major `(k, w_i)` indices) from which some control keeps the state,
    /// forever and with probability one, inside the admissible set: the largest set `C` of
    /// admissible states such that from every state in `C` some control's successor is an
    /// admissible step for every `w_j` of the row, with every stencil node of nonzero weight
    /// (paired with every such `w_j`) in `C`. With linear interpolation (weights are
    /// probabilities) and rewards `>= r_min > 0`, the value at `delta = 1` is infinite
    /// exactly on this set. Computed by in-place elimination passes in drift order.
    pub fn closed_states(&self) -> Vec<usize> {
        let nw = self.n_w;
        let mut inside = self.state_ok.clone();
        let blocks = self.blocks();
        loop {
            let mut changed = false;
            for b in &blocks {
                for (dir, nodes) in b.iter().enumerate() {
                    for &k in nodes {
                        let k = k as usize;
                        for ii in 0..nw {
                            let i = if dir == 1 { nw - 1 - ii } else { ii };
                            let s = k * nw + i;
                            if !inside[s] {
                                continue;
                            }
                            let stays = (0..self.m).any(|u| {
                                let e = s * self.m + u;
                                if self.mask[e] != FULL {
                                    return false;
                                }
                                let aw = self.axis_weights(e);
                                let mut all = true;
                                self.for_corners(&aw, |c, _| {
                                    if all {
                                        all = self.rows[i]
                                            .iter()
                                            .all(|&(j, _)| inside[c * nw + j as usize]);
                                    }
                                });
                                all
                            });
                            if !stays {
                                inside[s] = false;
                                changed = true;
                            }
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        inside
            .iter()
            .enumerate()
            .filter_map(|(s, &b)| b.then_some(s))
            .collect()
    }

    /// Solves to `max change of a pass <= epsilon` per block, starting from `v0`
    /// (`[w][node]`, or zero). Returns the value (`[w][node]`), the residual of every pass,
    /// and the work in full-grid sweep equivalents. `on_pass(pass, residual)` is called after
    /// each pass; stops after `max_passes` passes in total.
    pub fn solve(
        &self,
        delta: f64,
        epsilon: f64,
        max_passes: usize,
        v0: Option<&[f64]>,
        on_pass: impl FnMut(usize, f64),
    ) -> Result<GaussSeidelOutcome> {
        let mut v = self.start_node_major(v0)?;
        let out = self.solve_layers(
            delta,
            epsilon,
            max_passes,
            &mut v,
            v0.is_none(),
            None,
            on_pass,
        )?;
        Ok(GaussSeidelOutcome {
            value: self.to_w_major(&v),
            ..out
        })
    }

    /// Node-major start value from `v0` (`[w][node]`, zero at inadmissible states) or zero.
    pub(super) fn start_node_major(&self, v0: Option<&[f64]>) -> Result<Vec<f64>> {
        let (n, nw) = (self.n, self.n_w);
        let mut v = vec![0.0; n * nw];
        if let Some(v0) = v0 {
            if v0.len() != n * nw {
                return Err(Error::Mismatch(format!(
                    "warm-start value has {} entries, expected {}",
                    v0.len(),
                    n * nw
                )));
            }
            for i in 0..nw {
                for k in 0..n {
                    v[k * nw + i] = if self.state_ok[k * nw + i] {
                        v0[i * n + k]
                    } else {
                        0.0
                    };
                }
            }
        }
        Ok(v)
    }

    /// A policy table `[w][node]` as node-major controls, checked: every admissible state's
    /// control must be one of the problem's (entries at inadmissible states are ignored).
    pub(super) fn policy_node_major(&self, policy: &[u32]) -> Result<Vec<u32>> {
        let (n, nw) = (self.n, self.n_w);
        if policy.len() != n * nw {
            return Err(Error::Mismatch(format!(
                "policy has {} entries, expected {} ([w][node])",
                policy.len(),
                n * nw
            )));
        }
        let mut out = vec![0u32; n * nw];
        for i in 0..nw {
            for k in 0..n {
                let u = policy[i * n + k];
                if self.state_ok[k * nw + i] {
                    if u as usize >= self.m {
                        return Err(Error::InvalidInput(format!(
                            "policy gives control {u} at (w = {i}, node {k}); the problem has {} \
                             controls",
                            self.m
                        )));
                    }
                    out[k * nw + i] = u;
                }
            }
        }
        Ok(out)
    }

    /// `[node][w]` to `[w][node]`.
    pub(super) fn to_w_major<T: Copy + Default>(&self, v: &[T]) -> Vec<T> {
        let (n, nw) = (self.n, self.n_w);
        let mut value = vec![T::default(); n * nw];
        for k in 0..n {
            for i in 0..nw {
                value[i * n + k] = v[k * nw + i];
            }
        }
        value
    }

    /// The layer-by-layer solve shared by Gauss-Seidel (`pi = None`: every pass a max backup)
    /// and modified policy iteration (`pi`: improvement passes, each followed by evaluation
    /// passes of the improved policy until their change is `<= tolerance(change of the
    /// improvement)`; a block ends when an improvement pass changes no value by more than
    /// `epsilon`). `v` is node-major and updated in place; `guess`: start each layer from the
    /// layers below. The outcome's `value` is empty.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn solve_layers(
        &self,
        delta: f64,
        epsilon: f64,
        max_passes: usize,
        v: &mut [f64],
        guess: bool,
        mut pi: Option<&mut Improvement<'_>>,
        mut on_pass: impl FnMut(usize, f64),
    ) -> Result<GaussSeidelOutcome> {
        let (n, nw) = (self.n, self.n_w);
        let mut ev = vec![0.0; n * nw];
        let all: Vec<u32> = (0..n as u32).collect();
        self.resum(&all, v, &mut ev);
        let blocks = self.blocks();
        let block_axis = self.block_axis();
        let mut scratch = BlockScratch::default();
        let mut residuals = Vec::new();
        let mut work = 0usize;
        let mut converged = true;
        let mut snap: Vec<f64> = Vec::new();
        let mut delta_v: Vec<f64> = Vec::new();
        'blocks: for (bi, b) in blocks.iter().enumerate() {
            let mut dir = 0;
            // Extrapolation state: change of the previous pair of passes and its ratio.
            let mut prev_change: Option<f64> = None;
            let mut prev_ratio: Option<f64> = None;
            // Safeguard: the max over controls is not a linear iteration, and a spurious
            // "steady" ratio can make the extrapolations cycle without progress. The smallest
            // change of a pair so far in the layer, and the extrapolations since it last
            // fell; after `STALL` extrapolations without a new smallest change, extrapolation
            // stops for the rest of the layer (plain Gauss-Seidel passes then converge).
            const STALL: usize = 8;
            let mut best_change = f64::INFINITY;
            let mut since_best = 0usize;
            let mut extrapolate = self.extrapolate;
            // Policy iteration: whether the next pass improves the policy, and the tolerance
            // of the current evaluation.
            let mut improving = pi.as_ref().is_some_and(|p| !p.fixed);
            let mut tolerance = epsilon;
            let gather = |v: &[f64], out: &mut Vec<f64>| {
                out.clear();
                for &k in &b[0] {
                    out.extend_from_slice(&v[k as usize * nw..(k as usize + 1) * nw]);
                }
            };
            // Initial guess of a layer: linear extrapolation from the two layers visited
            // before it (a copy of one after the first). Soundness does not depend on it:
            // the bounds are certified afterwards.
            if let Some(a) = block_axis
                && guess
                && self.guess
                && bi >= 1
            {
                let st = self.strides[a] as isize * self.monotone[a] as isize;
                for &k in &b[0] {
                    let k = k as usize;
                    let k1 = (k as isize - st) as usize;
                    for i in 0..nw {
                        if !self.state_ok[k * nw + i] {
                            continue;
                        }
                        let v1 = v[k1 * nw + i];
                        let g = if bi >= 2 {
                            let k2 = (k as isize - 2 * st) as usize;
                            2.0 * v1 - v[k2 * nw + i]
                        } else {
                            v1
                        };
                        v[k * nw + i] = g.max(0.0);
                    }
                }
                self.resum(&b[0], v, &mut ev);
            }
            gather(v, &mut snap);
            loop {
                if residuals.len() >= max_passes {
                    converged = false;
                    break 'blocks;
                }
                let nodes = &b[dir];
                self.resum(nodes, v, &mut ev);
                let res = match pi.as_deref_mut() {
                    Some(imp) if improving => {
                        imp.improvements += 1;
                        let mut bk = Backup::Improve(&mut *imp.policy);
                        self.pass(nodes, dir == 1, delta, v, &mut ev, &mut bk)
                    }
                    Some(imp) => {
                        let mut bk = Backup::Evaluate(&*imp.policy);
                        self.pass(nodes, dir == 1, delta, v, &mut ev, &mut bk)
                    }
                    None if self.block => self.pass_block(nodes, delta, v, &mut ev, &mut scratch),
                    None => self.pass(nodes, dir == 1, delta, v, &mut ev, &mut Backup::Max),
                };
                work += nodes.len();
                residuals.push(res);
                on_pass(residuals.len(), res);
                if !res.is_finite() {
                    return Err(Error::Numerical {
                        iteration: residuals.len(),
                        reason: "a value is not finite (check the problem's step and reward)"
                            .into(),
                    });
                }
                dir = 1 - dir;
                if let Some(imp) = pi.as_deref_mut() {
                    if improving {
                        if res <= epsilon {
                            break;
                        }
                        // Evaluate the improved policy (a new linear iteration: restart the
                        // extrapolation's history).
                        improving = false;
                        tolerance = (imp.tolerance)(res, epsilon);
                        imp.anderson.reset();
                        gather(v, &mut snap);
                        continue;
                    }
                    if res <= tolerance {
                        if imp.fixed {
                            break;
                        }
                        improving = true;
                        continue;
                    }
                    if dir == 0 && self.extrapolate {
                        // After a forward + backward pair of the evaluation: Anderson mixing.
                        gather(v, &mut delta_v);
                        imp.anderson.step(&snap, &mut delta_v);
                        for (t, &k) in b[0].iter().enumerate() {
                            let k = k as usize;
                            v[k * nw..(k + 1) * nw].copy_from_slice(&delta_v[t * nw..(t + 1) * nw]);
                        }
                        self.resum(&b[0], v, &mut ev);
                        std::mem::swap(&mut snap, &mut delta_v);
                    }
                    continue;
                } else if res <= epsilon {
                    break;
                }
                if dir == 1 {
                    continue;
                }
                if !extrapolate {
                    continue;
                }
                // After a forward + backward pair: Lyusternik extrapolation when the change
                // shrinks by a steady ratio rho (one dominant slow mode): the remaining error
                // is about change * rho / (1 - rho).
                gather(v, &mut delta_v);
                let mut change: f64 = 0.0;
                for (dv, &old) in delta_v.iter_mut().zip(&snap) {
                    *dv -= old;
                    change = change.max(dv.abs());
                }
                if change < best_change {
                    best_change = change;
                    since_best = 0;
                } else if since_best >= STALL {
                    extrapolate = false;
                }
                let ratio = prev_change.map(|p| change / p);
                let steady = match (ratio, prev_ratio) {
                    (Some(r), Some(q)) => r > 0.5 && r < 0.9999 && (r - q).abs() <= 0.01 * r,
                    _ => false,
                };
                if steady {
                    let r = ratio.unwrap_or(0.0);
                    let f = r / (1.0 - r);
                    for (t, &k) in b[0].iter().enumerate() {
                        let k = k as usize;
                        for i in 0..nw {
                            if self.state_ok[k * nw + i] {
                                v[k * nw + i] += f * delta_v[t * nw + i];
                            }
                        }
                    }
                    self.resum(&b[0], v, &mut ev);
                    prev_change = None;
                    prev_ratio = None;
                    since_best += 1;
                } else {
                    prev_change = Some(change);
                    prev_ratio = ratio;
                }
                gather(v, &mut snap);
            }
            self.resum(&b[0], v, &mut ev);
        }
        Ok(GaussSeidelOutcome {
            value: Vec::new(),
            residuals,
            sweeps: work as f64 / n as f64,
            converged,
        })
    }

    /// One application of the plain Bellman operator, in parallel over nodes: `out = T v`,
    /// both node-major; with `policy`, also the greedy policy table (node-major, tie-break of
    /// [`crate::policy::choose`] with the given tolerance; [`crate::policy::NO_CONTROL`] at
    /// inadmissible states). Returns `max |out - v|` (NaN if a value is not finite).
    pub(super) fn jacobi(
        &self,
        delta: f64,
        v: &[f64],
        out: &mut [f64],
        policy: Option<(&mut [u32], f64)>,
    ) -> f64 {
        let (nw, m) = (self.n_w, self.m);
        let mut ev = vec![0.0; v.len()];
        ev.par_chunks_mut(nw).enumerate().for_each(|(k, evk)| {
            let vk = &v[k * nw..(k + 1) * nw];
            for (e, row) in evk.iter_mut().zip(&self.rows) {
                *e = row.iter().map(|&(j, p)| p * vk[j as usize]).sum();
            }
        });
        let node = |k: usize, out: &mut [f64], mut pol: Option<(&mut [u32], f64)>| -> f64 {
            let mut q = [0.0; 16];
            let mut qv = vec![];
            let q: &mut [f64] = if m <= q.len() {
                &mut q[..m]
            } else {
                qv.resize(m, 0.0);
                &mut qv
            };
            let mut residual: f64 = 0.0;
            for i in 0..nw {
                let s = k * nw + i;
                if !self.state_ok[s] {
                    out[i] = 0.0;
                    if let Some((p, _)) = pol.as_mut() {
                        p[i] = crate::policy::NO_CONTROL;
                    }
                    residual = nan_max(residual, v[s].abs());
                    continue;
                }
                for (u, qu) in q.iter_mut().enumerate() {
                    *qu = self.q_plain(k, i, u, delta, v, &ev);
                }
                let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if let Some((p, eps)) = pol.as_mut() {
                    p[i] = crate::policy::choose(q, self.neutral, *eps) as u32;
                }
                out[i] = best;
                let d = if best.is_finite() {
                    (best - v[s]).abs()
                } else {
                    f64::NAN
                };
                residual = nan_max(residual, d);
            }
            residual
        };
        match policy {
            None => out
                .par_chunks_mut(nw)
                .enumerate()
                .map(|(k, o)| node(k, o, None))
                .reduce(|| 0.0, nan_max),
            Some((pol, eps)) => out
                .par_chunks_mut(nw)
                .zip(pol.par_chunks_mut(nw))
                .enumerate()
                .map(|(k, (o, p))| node(k, o, Some((p, eps))))
                .reduce(|| 0.0, nan_max),
        }
    }
}

/// The policy-iteration side of [`GaussSeidelPlan::solve_layers`].
pub(super) struct Improvement<'p> {
    /// The current policy, node-major.
    pub policy: &'p mut [u32],
    /// Tolerance of an evaluation given the change of the improvement pass before it and
    /// `epsilon`.
    pub tolerance: &'p dyn Fn(f64, f64) -> f64,
    /// Improvement passes done.
    pub improvements: usize,
    /// Acceleration of the evaluations.
    pub anderson: super::policy_iteration::Anderson,
    /// Evaluate `policy` only (each block to `epsilon`), never improve it.
    pub fixed: bool,
}

/// The plain Bellman operator of a plan at a given `delta`, on node-major values (for the
/// certified bounds).
pub(super) struct PlanOperator<'a> {
    /// The plan.
    pub plan: &'a GaussSeidelPlan,
    /// The discount factor.
    pub delta: f64,
}

impl super::bounds::Operator for PlanOperator<'_> {
    fn delta(&self) -> f64 {
        self.delta
    }
    fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<f64> {
        let size = self.plan.n * self.plan.n_w;
        if v.len() != size || out.len() != size {
            return Err(Error::Mismatch(format!(
                "value arrays have {} and {} entries, expected {size}",
                v.len(),
                out.len()
            )));
        }
        Ok(self.plan.jacobi(self.delta, v, out, None))
    }
}

/// Work buffers of the node-block pass.
#[derive(Default)]
struct BlockScratch {
    b: Vec<f64>,
    wk: Vec<f64>,
    mat: Vec<f64>,
    rhs: Vec<f64>,
    pol: Vec<usize>,
    vloc: Vec<f64>,
}

/// Solves `mat x = rhs` in place (`rhs` becomes `x`) by Gaussian elimination without
/// pivoting, skipping zero multipliers; returns false if a pivot is not positive enough
/// (the matrix is then not strictly diagonally dominant with a positive diagonal).
fn solve_dominant(mat: &mut [f64], rhs: &mut [f64], n: usize) -> bool {
    for p in 0..n {
        let piv = mat[p * n + p];
        if piv.is_nan() || piv <= 1e-12 {
            return false;
        }
        let (top, bottom) = mat.split_at_mut((p + 1) * n);
        let prow = &top[p * n..];
        for i in p + 1..n {
            let row = &mut bottom[(i - p - 1) * n..(i - p) * n];
            let f = row[p];
            if f != 0.0 {
                let f = f / piv;
                row[p] = 0.0;
                for (a, &c) in row[p + 1..].iter_mut().zip(&prow[p + 1..]) {
                    *a -= f * c;
                }
                rhs[i] -= f * rhs[p];
            }
        }
    }
    for p in (0..n).rev() {
        let mut s = rhs[p];
        for j in p + 1..n {
            s -= mat[p * n + j] * rhs[j];
        }
        rhs[p] = s / mat[p * n + p];
    }
    true
}

/// What [`GaussSeidelPlan::solve`] returns.
#[derive(Debug, Clone)]
pub struct GaussSeidelOutcome {
    /// The value, `[w][node]`.
    pub value: Vec<f64>,
    /// Largest change of every pass.
    pub residuals: Vec<f64>,
    /// Work in full-grid sweep equivalents (nodes visited / nodes).
    pub sweeps: f64,
    /// Whether every block reached `max change <= epsilon`.
    pub converged: bool,
}
