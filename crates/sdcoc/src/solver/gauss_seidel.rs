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
//! start of every forward pass and after values change outside a pass, so rounding does not
//! accumulate), so the usual backup interpolates one field. Successors for which only some `w_j` are admissible sum over those `w_j` directly.
//!
//! **Two parts per layer.** The order of updates is the method, so the passes cannot simply be
//! spread over threads. Instead each block is cut, at a fixed index of axis 0 chosen from the
//! problem alone (the one that balances the admissible states; see
//! [`GaussSeidelPlan::set_layer_split`]), into two parts. In a pass each part is updated in
//! place in the usual order (Gauss-Seidel within the part) while reading the other part's
//! values as they were before the pass (block Jacobi between the parts; on the sUAV problem a
//! step moves the state of charge by under 1% of a cell, so the parts are weakly coupled and
//! the passes barely increase). With two or more threads the second part runs on a helper
//! thread that owns its part's buffers during the pass; with one, after the first part. The
//! iteration is the same either way: results do not depend on the number of threads.
//!
//! **When it wins:** slow drift (exit times of many steps), especially `delta = 1`, where plain
//! value iteration needs a number of sweeps of the order of the exit time. It does not win
//! when the chain or the dynamics mix fast, where a parallel Jacobi sweep
//! ([`super::Method::Fast`]) converges in a few sweeps anyway.

// Index loops address several parallel arrays (values, plan, policy) by the same index.
#![allow(clippy::needless_range_loop)]

mod evaluation;
mod rounding;

use super::check::validate;
use super::fast::nan_max;
use crate::grid::{Grid, Interpolation, MAX_DIM};
use crate::problem::{Problem, Transition};
use crate::{Error, Result, TransitionMatrix};
use evaluation::EvalRecord;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// First node of the second part of every block: the fixed split along axis 0 (see
    /// [`GaussSeidelPlan::set_layer_split`]); `None` where axis 0 cannot be split.
    split_node: Option<usize>,
    /// Whether passes use the split (default on).
    split: bool,
    /// Visiting orders, parts and ghost nodes of each block.
    blocks: Vec<Block>,
}

/// One block (a layer of the blocking axis, or the whole grid) of the visiting order.
struct Block {
    /// All its nodes, in forward and backward order.
    order: [Vec<u32>; 2],
    /// With the split: per part (0: nodes before the split node, 1: the others) the part's
    /// nodes in forward and backward order; empty without a split.
    parts: Vec<[Vec<u32>; 2]>,
    /// Per part: the other part's nodes in this block that the part's backups read (copied
    /// to the ghost arrays before each pass).
    here: Vec<Vec<u32>>,
    /// Per part: the other part's nodes in earlier blocks that the part's backups read
    /// (final when the block starts; copied once).
    below: Vec<Vec<u32>>,
    /// For `order` and then per part of `parts`: the position in the forward order of each
    /// node of the backward order (where its evaluation records lie).
    back_slots: Vec<Vec<u32>>,
}

/// What one in-place pass does at each state.
pub(super) enum Backup<'p> {
    /// The Bellman backup `max_u Q` (Gauss-Seidel value iteration).
    Max,
    /// `max_u Q`, recording the maximizing control per state (node-major) in the slice
    /// (policy improvement of [`super::policy_iteration`]) and its compiled evaluation
    /// backup in the records (`[slot][w]`, slot: the node's position in the forward order).
    Improve(&'p mut [u32], &'p mut [EvalRecord]),
    /// `Q` of the given control per state (node-major): policy evaluation, by the compiled
    /// records where they are compiled.
    Evaluate(&'p [u32], &'p [EvalRecord]),
}

/// One part of a block during a pass: its own nodes `lo..lo + len` (node-major values and
/// expectations of that range, updated in place) and the ghost copies of the other nodes
/// it reads (node-major, starting at node `glo`: values copied, expectations re-summed, before
/// the pass).
struct Part<'a> {
    nw: usize,
    lo: usize,
    len: usize,
    v: &'a mut [f64],
    ev: &'a mut [f64],
    glo: usize,
    gv: &'a [f64],
    gev: &'a mut [f64],
}

impl Part<'_> {
    /// Read access to the part's current values.
    #[inline(always)]
    fn view(&self) -> View<'_> {
        View {
            nw: self.nw,
            lo: self.lo,
            len: self.len,
            v: self.v,
            ev: self.ev,
            glo: self.glo,
            gv: self.gv,
            gev: self.gev,
        }
    }
}

/// Read access to node-major values `v` and expectations `ev`: nodes `lo..lo + len` from the
/// own slices, the others from the ghost slices (which start at node `glo`).
#[derive(Clone, Copy)]
struct View<'a> {
    nw: usize,
    lo: usize,
    len: usize,
    v: &'a [f64],
    ev: &'a [f64],
    glo: usize,
    gv: &'a [f64],
    gev: &'a [f64],
}

impl<'a> View<'a> {
    /// All of `v` and `ev` (no ghost).
    fn whole(nw: usize, v: &'a [f64], ev: &'a [f64]) -> Self {
        View {
            nw,
            lo: 0,
            len: v.len() / nw,
            v,
            ev,
            glo: 0,
            gv: &[],
            gev: &[],
        }
    }

    /// `V(node, w_i)` of an own node.
    #[inline(always)]
    fn own(&self, node: usize, i: usize) -> f64 {
        self.v[(node - self.lo) * self.nw + i]
    }

    /// `EV_i(node)`.
    #[inline(always)]
    fn ev(&self, node: usize, i: usize) -> f64 {
        let (slice, first) = self.ev_plane(node);
        slice[(node - first) * self.nw + i]
    }

    /// The expectations slice holding `node` and the node it starts at.
    #[inline(always)]
    fn ev_plane(&self, node: usize) -> (&'a [f64], usize) {
        if node.wrapping_sub(self.lo) < self.len {
            (self.ev, self.lo)
        } else {
            (self.gev, self.glo)
        }
    }

    /// `V(node, .)`.
    #[inline(always)]
    fn v_row(&self, node: usize) -> &'a [f64] {
        let nw = self.nw;
        if node.wrapping_sub(self.lo) < self.len {
            &self.v[(node - self.lo) * nw..(node - self.lo + 1) * nw]
        } else {
            &self.gv[(node - self.glo) * nw..(node - self.glo + 1) * nw]
        }
    }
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
        // Per node (in parallel, written in place): everything about its (i, u) triples;
        // the rows with only some admissible `w_j` are collected per node and numbered after.
        struct NodePart {
            partial: Vec<(usize, Vec<u32>)>,
            up: Vec<bool>,
            down: Vec<bool>,
            r_min: f64,
        }
        let mut state_ok = vec![false; n * n_w];
        let mut reward = vec![0.0; n * n_w * m];
        let mut mask = vec![NONE; n * n_w * m];
        let mut cells = vec![0u32; n * n_w * m * d];
        let mut ts = vec![0.0; n * n_w * m * d];
        // Successors from 1-D tables when the problem declares its step dependencies (the
        // same to the bit as `step`; see `super::separable`).
        let table = super::separable::SuccessorTable::for_plan(problem, grid)?;
        let parts: Vec<NodePart> = state_ok
            .par_chunks_mut(n_w)
            .zip(reward.par_chunks_mut(n_w * m))
            .zip(mask.par_chunks_mut(n_w * m))
            .zip(cells.par_chunks_mut(n_w * m * d))
            .zip(ts.par_chunks_mut(n_w * m * d))
            .enumerate()
            .map(|(k, ((((ok_k, reward_k), mask_k), cells_k), ts_k))| {
                let mut x = vec![0.0; d];
                let mut next = vec![0.0; d];
                grid.node_into(k, &mut x);
                let mut part = NodePart {
                    partial: Vec::new(),
                    up: vec![false; d],
                    down: vec![false; d],
                    r_min: f64::INFINITY,
                };
                let mut admitted: Vec<u32> = Vec::new();
                for i in 0..n_w {
                    let ok = problem.admissible(&x, i);
                    ok_k[i] = ok;
                    if !ok {
                        continue;
                    }
                    for u in 0..m {
                        let e = i * m + u;
                        let r = problem.reward(&x, u, i);
                        reward_k[e] = r;
                        part.r_min = part.r_min.min(r);
                        admitted.clear();
                        let mut all = true;
                        let outcome = match &table {
                            Some(t) => t.successor(k, u, i, &mut next),
                            None => problem.step(&x, u, i, &mut next),
                        };
                        if let Transition::Next = outcome {
                            for &(j, _) in &rows[i] {
                                if problem.admissible(&next, j as usize) {
                                    admitted.push(j);
                                } else {
                                    all = false;
                                }
                            }
                            for a in 0..d {
                                let (c, t) = grid.axes()[a].locate(next[a]);
                                cells_k[e * d + a] = c as u32;
                                ts_k[e * d + a] = t;
                                if next[a] > x[a] {
                                    part.up[a] = true;
                                }
                                if next[a] < x[a] {
                                    part.down[a] = true;
                                }
                            }
                        }
                        if admitted.is_empty() {
                            mask_k[e] = NONE;
                        } else if all {
                            mask_k[e] = FULL;
                        } else {
                            part.partial.push((e, admitted.clone()));
                        }
                    }
                }
                part
            })
            .collect();
        let mut partial: Vec<Vec<(u32, f64)>> = Vec::new();
        let mut partial_self = Vec::new();
        let mut partial_index: HashMap<(usize, Vec<u32>), u32> = HashMap::new();
        let mut up = vec![false; d];
        let mut down = vec![false; d];
        let mut r_min = f64::INFINITY;
        for (k, part) in parts.into_iter().enumerate() {
            r_min = r_min.min(part.r_min);
            for a in 0..d {
                up[a] |= part.up[a];
                down[a] |= part.down[a];
            }
            for (e, js) in part.partial {
                let i = e / m;
                let key = (i, js);
                mask[k * n_w * m + e] = match partial_index.get(&key) {
                    Some(&id) => id,
                    None => {
                        let id = 2 + partial.len() as u32;
                        let list: Vec<(u32, f64)> = key
                            .1
                            .iter()
                            .map(|&j| {
                                let p = rows[i].iter().find(|e| e.0 == j).map_or(0.0, |e| e.1);
                                (j, p)
                            })
                            .collect();
                        partial_self
                            .push(list.iter().find(|e| e.0 as usize == i).map_or(0.0, |e| e.1));
                        partial.push(list);
                        partial_index.insert(key, id);
                        id
                    }
                };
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
            split_node: None,
            split: true,
            blocks: Vec::new(),
        }
        .with_blocks())
    }

    /// Chooses the split and builds the blocks.
    fn with_blocks(mut self) -> Self {
        self.split_node = self.choose_split();
        self.blocks = self.build_blocks();
        self
    }

    /// The fixed split of every block into two parts along axis 0 (a function of the problem
    /// only, never of the thread count): the index of axis 0 that best balances the
    /// admissible states on either side, as a node index. `None` if axis 0 is the blocking
    /// axis (each block is then one index of it) or has fewer than two points.
    fn choose_split(&self) -> Option<usize> {
        let shape = self.grid.shape();
        if self.block_axis() == Some(0) || shape[0] < 2 {
            return None;
        }
        let plane = self.strides[0] * self.n_w;
        let per: Vec<usize> = self
            .state_ok
            .chunks(plane)
            .map(|c| c.iter().filter(|&&ok| ok).count())
            .collect();
        let total: usize = per.iter().sum();
        let mut best = (usize::MAX, shape[0] / 2);
        let mut below = 0;
        for s in 1..shape[0] {
            below += per[s - 1];
            let imbalance = below.abs_diff(total - below);
            if imbalance < best.0 {
                best = (imbalance, s);
            }
        }
        Some(best.1 * self.strides[0])
    }

    /// The blocks, with each block's parts and the other part's nodes that each part reads
    /// (in parallel over blocks).
    fn build_blocks(&self) -> Vec<Block> {
        let (nw, m) = (self.n_w, self.m);
        self.orders()
            .into_par_iter()
            .map(|order| {
                let Some(sn) = self.split_node else {
                    let back_slots = vec![back_slots(&order)];
                    return Block {
                        order,
                        parts: Vec::new(),
                        here: Vec::new(),
                        below: Vec::new(),
                        back_slots,
                    };
                };
                let split_index = sn / self.strides[0];
                let mut in_block = vec![false; self.n];
                for &k in &order[0] {
                    in_block[k as usize] = true;
                }
                let mut parts = Vec::with_capacity(2);
                let mut here = Vec::with_capacity(2);
                let mut below = Vec::with_capacity(2);
                let mut slots = vec![back_slots(&order)];
                for p in 0..2 {
                    let own = |k: usize| (k >= sn) == (p == 1);
                    let own_index = |a0: usize| (a0 >= split_index) == (p == 1);
                    let dirs = [0, 1].map(|dir| {
                        order[dir]
                            .iter()
                            .copied()
                            .filter(|&k| own(k as usize))
                            .collect::<Vec<u32>>()
                    });
                    let mut foreign: Vec<u32> = Vec::new();
                    for &k in &dirs[0] {
                        for e in (k as usize * nw * m)..((k as usize + 1) * nw * m) {
                            if self.mask[e] == NONE {
                                continue;
                            }
                            let aw = self.axis_weights(e);
                            let (a, w) = (aw.start[0], aw.width[0]);
                            if own_index(a) && own_index(a + w - 1) {
                                continue;
                            }
                            self.for_corners(&aw, |c, _| {
                                if !own(c) {
                                    foreign.push(c as u32);
                                }
                            });
                        }
                    }
                    foreign.sort_unstable();
                    foreign.dedup();
                    let (h, b): (Vec<u32>, Vec<u32>) =
                        foreign.into_iter().partition(|&c| in_block[c as usize]);
                    slots.push(back_slots(&dirs));
                    parts.push(dirs);
                    here.push(h);
                    below.push(b);
                }
                Block {
                    order,
                    parts,
                    here,
                    below,
                    back_slots: slots,
                }
            })
            .collect()
    }

    /// Chooses node-block elimination (`true`: all `w` of a node solved together by a local
    /// policy iteration) or state-by-state updates with scalar self-loop removal (`false`,
    /// default; on the sUAV problem it is cheaper per pass and needs about as many passes).
    pub fn set_node_blocks(&mut self, on: bool) {
        self.block = on;
    }

    /// Turns the fixed split of each layer's passes on (default) or off. With the split, each
    /// block (layer) is cut along axis 0 into two parts, fixed by the problem (the index that
    /// balances the admissible states); in a pass both parts are updated concurrently, each
    /// in place (Gauss-Seidel within itself) and reading the other part's values as they were
    /// before the pass (block Jacobi between the parts). Results are the same for any number
    /// of threads (with one thread the parts run one after the other). Off: one part, the
    /// serial Gauss-Seidel order of the whole layer (a slightly different iteration to the
    /// same fixed point). The split does not exist when axis 0 is the blocking axis or has
    /// one point; the passes are then serial either way.
    pub fn set_layer_split(&mut self, on: bool) {
        self.split = on;
    }

    /// Whether passes run the two parts of the split (see [`Self::set_layer_split`]).
    pub fn layer_split(&self) -> bool {
        self.split && self.split_node.is_some()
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

    /// [`Self::for_corners`] of the successor of triple `e` (the same weights, computed
    /// directly for linear interpolation in three dimensions).
    #[inline(always)]
    fn for_corners_at(&self, e: usize, f: impl FnMut(usize, f64)) {
        if !self.lin3 {
            return self.for_corners(&self.axis_weights(e), f);
        }
        let (s0, s1) = (self.strides[0], self.strides[1]);
        let c = &self.cells[e * 3..e * 3 + 3];
        let t = &self.ts[e * 3..e * 3 + 3];
        let base = c[0] as usize * s0 + c[1] as usize * s1 + c[2] as usize;
        self.lin3_corners(base, [0, 1, 2].map(|a| [1.0 - t[a], t[a]]), f);
    }

    /// Calls `f(node, weight)` for the nonzero products of the axis weights `w` of linear
    /// interpolation in three dimensions at the cell whose first node is `base`.
    #[inline(always)]
    fn lin3_corners(&self, base: usize, w: [[f64; 2]; 3], mut f: impl FnMut(usize, f64)) {
        let (s0, s1) = (self.strides[0], self.strides[1]);
        for b0 in 0..2 {
            let w0 = w[0][b0];
            if w0 == 0.0 {
                continue;
            }
            for b1 in 0..2 {
                let w01 = w0 * w[1][b1];
                if w01 == 0.0 {
                    continue;
                }
                let o = base + b0 * s0 + b1 * s1;
                for b2 in 0..2 {
                    let w = w01 * w[2][b2];
                    if w != 0.0 {
                        f(o + b2, w);
                    }
                }
            }
        }
    }

    /// Calls `f(node, weight)` for every stencil node with a nonzero weight.
    #[inline]
    fn for_corners(&self, aw: &AxisWeights, mut f: impl FnMut(usize, f64)) {
        let d = self.d;
        if self.kind == Interpolation::Linear && d == 3 {
            let (s0, s1) = (self.strides[0], self.strides[1]);
            let base = aw.start[0] * s0 + aw.start[1] * s1 + aw.start[2];
            return self.lin3_corners(base, [0, 1, 2].map(|a| [aw.w[a][0], aw.w[a][1]]), f);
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

    /// The blocking axis' stride and number of points (`None`: the whole grid is one block).
    fn layer_of(&self) -> Option<(usize, usize)> {
        self.block_axis()
            .map(|a| (self.strides[a], self.grid.shape()[a]))
    }

    /// Node visiting orders: blocks (layers of the blocking axis, or the whole grid), each
    /// with a forward and a backward order of its nodes.
    fn orders(&self) -> Vec<[Vec<u32>; 2]> {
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

    /// `EV_i(k) = sum_j p_ij V(k, w_j)` for the given nodes, on node-major slices `v`, `ev`
    /// that start at node `lo`.
    fn resum_at(&self, nodes: &[u32], v: &[f64], ev: &mut [f64], lo: usize) {
        let nw = self.n_w;
        for &k in nodes {
            let k = k as usize - lo;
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
    fn q(&self, k: usize, i: usize, u: usize, delta: f64, view: &View<'_>) -> f64 {
        let (r, sum, self_w) = self.parts(k, i, u, view);
        let a = delta * self_w;
        if self_w > 0.0 && a < 1.0 {
            (r + delta * (sum - self_w * view.own(k, i))) / (1.0 - a)
        } else {
            r + delta * sum
        }
    }

    /// The plain backup `r + delta * sum_j p_ij F(x', w_j)` of `(x_k, w_i)` under `u` (no
    /// self-loop removal: one application of the Bellman operator's term).
    #[inline]
    fn q_plain(&self, k: usize, i: usize, u: usize, delta: f64, view: &View<'_>) -> f64 {
        let (r, sum, _) = self.parts(k, i, u, view);
        r + delta * sum
    }

    /// `(r, sum, s)` of `(x_k, w_i, u)`: the reward, the expected next value
    /// `sum_j p_ij F(x', w_j)` over the admissible `w_j` (from the values and expectations of
    /// `view`), and the weight `s` that this expectation puts on the state itself.
    #[inline(always)]
    fn parts(&self, k: usize, i: usize, u: usize, view: &View<'_>) -> (f64, f64, f64) {
        let nw = self.n_w;
        let e = (k * nw + i) * self.m + u;
        let r = self.reward[e];
        let mk = self.mask[e];
        if mk == NONE {
            return (r, 0.0, 0.0);
        }
        if mk == FULL && self.lin3 {
            let (sum, self_w) = self.parts_lin3(k, i, e, view);
            return (r, sum, self_w);
        }
        let mut sum = 0.0;
        let mut self_w = 0.0;
        if mk == FULL {
            self.for_corners_at(e, |c, w| {
                sum += w * view.ev(c, i);
                if c == k {
                    self_w = w;
                }
            });
            self_w *= self.p_self[i];
        } else {
            let list = &self.partial[(mk - 2) as usize];
            self.for_corners_at(e, |c, w| {
                let vc = view.v_row(c);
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
        part: &mut Part<'_>,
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
            let local = (k - part.lo) * nw;
            let view = part.view();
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
                                sum += w * view.ev(c, i);
                            }
                        });
                    } else {
                        let list = &self.partial[(mk - 2) as usize];
                        self.for_corners(&aw, |c, w| {
                            if c == k {
                                self_w = w;
                            } else {
                                let vc = view.v_row(c);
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
            vloc.copy_from_slice(view.v_row(k));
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
                    vloc.copy_from_slice(view.v_row(k));
                    for i in 0..nw {
                        if !self.state_ok[base + i] {
                            continue;
                        }
                        let mut best = f64::NEG_INFINITY;
                        for u in 0..m {
                            best = best.max(self.q(k, i, u, delta, &view));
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
                let d = vloc[i] - part.v[local + i];
                if d.is_nan() {
                    return f64::NAN;
                }
                residual = residual.max(d.abs());
                part.v[local + i] = vloc[i];
            }
            self.resum_at(&[k as u32], part.v, part.ev, part.lo);
        }
        residual
    }

    /// [`Self::parts`] for a full mask, linear interpolation in three dimensions (the common
    /// case, without the generic per-axis weights): `(sum, s)`.
    /// The four corners of each axis-0 plane lie in one part of the split (it cuts between
    /// planes), so each plane's expectations come from one slice.
    #[inline(always)]
    fn parts_lin3(&self, k: usize, i: usize, e: usize, view: &View<'_>) -> (f64, f64) {
        let nw = self.n_w;
        let (s0, s1) = (self.strides[0], self.strides[1]);
        let c = &self.cells[e * 3..e * 3 + 3];
        let t = &self.ts[e * 3..e * 3 + 3];
        let base = c[0] as usize * s0 + c[1] as usize * s1 + c[2] as usize;
        let (t0, t1, t2) = (t[0], t[1], t[2]);
        let (p0, o0) = view.ev_plane(base);
        let (p1, o1) = view.ev_plane(base + s0);
        let f0 = |node: usize| p0[(node - o0) * nw + i];
        let f1 = |node: usize| p1[(node - o1) * nw + i];
        let l0 = |node: usize| (1.0 - t2) * f0(node) + t2 * f0(node + 1);
        let l1 = |node: usize| (1.0 - t2) * f1(node) + t2 * f1(node + 1);
        let a = (1.0 - t1) * l0(base) + t1 * l0(base + s1);
        let b = (1.0 - t1) * l1(base + s0) + t1 * l1(base + s0 + s1);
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

    /// One in-place pass over `nodes` of `part` (w in the given direction at each node);
    /// returns the largest change. The policy slices of `backup` cover the part's nodes;
    /// its records are at the nodes' slots (`slots[t]` for `nodes[t]`; `None`: `t`).
    fn pass(
        &self,
        nodes: &[u32],
        slots: Option<&[u32]>,
        reverse_w: bool,
        delta: f64,
        part: &mut Part<'_>,
        backup: &mut Backup<'_>,
    ) -> f64 {
        let layer = self.layer_of();
        let m = self.m;
        match backup {
            Backup::Max => self.pass_with(nodes, slots, reverse_w, part, |part, k, i, _, _| {
                let view = part.view();
                let mut best = f64::NEG_INFINITY;
                for u in 0..m {
                    best = best.max(self.q(k, i, u, delta, &view));
                }
                best
            }),
            Backup::Improve(pol, rec) => {
                self.pass_with(nodes, slots, reverse_w, part, |part, k, i, s, r| {
                    let view = part.view();
                    let mut best = (f64::NEG_INFINITY, 0);
                    for u in 0..m {
                        let q = self.q(k, i, u, delta, &view);
                        if q > best.0 {
                            best = (q, u);
                        }
                    }
                    let old = std::mem::replace(&mut pol[s], best.1 as u32);
                    if old as usize != best.1 || !rec[r].is_compiled() {
                        rec[r] = self.compile(k, i, best.1, delta, &view, layer);
                    }
                    best.0
                })
            }
            Backup::Evaluate(pol, rec) => {
                self.pass_with(nodes, slots, reverse_w, part, |part, k, i, s, r| {
                    rec[r]
                        .value(part.ev, part.gev, part.v[s])
                        .unwrap_or_else(|| self.q(k, i, pol[s] as usize, delta, &part.view()))
                })
            }
        }
    }

    /// The loop of [`Self::pass`]: `backup(part, k, i, s, r)` is the new value of state
    /// `(x_k, w_i)`, `s` its index in the part's values and `r` in the records.
    #[inline(always)]
    fn pass_with(
        &self,
        nodes: &[u32],
        slots: Option<&[u32]>,
        reverse_w: bool,
        part: &mut Part<'_>,
        mut backup: impl FnMut(&Part<'_>, usize, usize, usize, usize) -> f64,
    ) -> f64 {
        let nw = self.n_w;
        let mut residual: f64 = 0.0;
        for (t, &k) in nodes.iter().enumerate() {
            let k = k as usize;
            let kl = (k - part.lo) * nw;
            let slot = slots.map_or(t, |s| s[t] as usize) * nw;
            for ii in 0..nw {
                let i = if reverse_w { nw - 1 - ii } else { ii };
                if !self.state_ok[k * nw + i] {
                    continue;
                }
                let best = backup(part, k, i, kl + i, slot + i);
                let diff = best - part.v[kl + i];
                if diff != 0.0 {
                    part.v[kl + i] = best;
                    for &(i2, p) in &self.cols[i] {
                        part.ev[kl + i2 as usize] += p * diff;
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
        loop {
            let mut changed = false;
            for b in &self.blocks {
                for (dir, nodes) in b.order.iter().enumerate() {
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
        let settings = LayerSettings::new(delta, epsilon, max_passes, v0.is_none());
        let out = self.solve_layers(settings, &mut v, None, on_pass)?;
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
            if let Some(at) = v0.iter().position(|x| !x.is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "warm-start value [{at}] = {}: expected a finite number",
                    v0[at]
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
    /// layers below. With the split ([`Self::set_layer_split`]) and `threads >= 2`, the second
    /// part of every pass runs on a helper thread. The outcome's `value` is empty.
    pub(super) fn solve_layers(
        &self,
        settings: LayerSettings,
        v: &mut [f64],
        pi: Option<&mut Improvement<'_>>,
        on_pass: impl FnMut(usize, f64),
    ) -> Result<GaussSeidelOutcome> {
        if !(self.layer_split() && settings.threads >= 2) {
            return self.solve_layers_with(settings, v, pi, None, on_pass);
        }
        let to_helper: Mailbox<Job> = Mailbox::default();
        let from_helper: Mailbox<(f64, PartBuf)> = Mailbox::default();
        let stop = AtomicBool::new(false);
        let dead = AtomicBool::new(false);
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let _dead = SetOnDrop(&dead);
                while let Some(mut job) = to_helper.take(&stop) {
                    let blk = &self.blocks[job.block];
                    let r = self.run_work(blk, 1, job.work, &mut job.buf);
                    from_helper.put((r, job.buf));
                }
            });
            let _stop = SetOnDrop(&stop);
            let helper = Helper {
                to: &to_helper,
                from: &from_helper,
                dead: &dead,
            };
            self.solve_layers_with(settings, v, pi, Some(&helper), on_pass)
        })
    }

    /// [`Self::solve_layers`] with the second part of each split pass run by `helper` (if
    /// given) or after the first on this thread (the same result).
    fn solve_layers_with(
        &self,
        settings: LayerSettings,
        v: &mut [f64],
        mut pi: Option<&mut Improvement<'_>>,
        helper: Option<&Helper<'_>>,
        mut on_pass: impl FnMut(usize, f64),
    ) -> Result<GaussSeidelOutcome> {
        let LayerSettings {
            delta,
            epsilon,
            max_passes,
            guess,
            ..
        } = settings;
        let (n, nw) = (self.n, self.n_w);
        let mut parts = Parts::new(self, v, pi.as_deref().map(|p| &*p.policy));
        let block_axis = self.block_axis();
        let mut residuals = Vec::new();
        let mut work = 0usize;
        let mut converged = true;
        let mut snap: Vec<f64> = Vec::new();
        let mut delta_v: Vec<f64> = Vec::new();
        'blocks: for (bi, blk) in self.blocks.iter().enumerate() {
            let b = &blk.order;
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
            // Rounding floor of the stopping rule (see [`Self::rounding_floor`]): `epsilon`
            // until the layer stalls (no pass with a new smallest change for `STALL_PASSES`
            // passes), then at least the rounding noise of the layer's backups, re-measured
            // at each stall. Layers that converge normally never use it.
            const STALL_PASSES: usize = 256;
            let mut floor: f64 = 0.0;
            let mut least_res = f64::INFINITY;
            let mut since_least = 0usize;
            let gather = |parts: &Parts, out: &mut Vec<f64>| {
                out.clear();
                for &k in &b[0] {
                    out.extend_from_slice(parts.row(k as usize));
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
                        let v1 = parts.row(k1)[i];
                        let g = if bi >= 2 {
                            let k2 = (k as isize - 2 * st) as usize;
                            2.0 * v1 - parts.row(k2)[i]
                        } else {
                            v1
                        };
                        parts.row_mut(k)[i] = g.max(0.0);
                    }
                }
            }
            parts.copy_ghosts(&blk.below, true);
            if let Some(imp) = pi.as_deref_mut()
                && imp.fixed
                && self.extrapolate
            {
                imp.anderson.reset();
                self.on_parts(bi, Work::Anderson(Step::Start), &mut parts, helper)
                    .ok_or_else(|| helper_stopped_at(residuals.len()))?;
            }
            // Values changed outside a pass since the expectations were last summed.
            let mut dirty = true;
            // No evaluation records for this block yet.
            let mut uncompiled = true;
            gather(&parts, &mut snap);
            loop {
                if residuals.len() >= max_passes {
                    converged = false;
                    break 'blocks;
                }
                let kind = match pi.as_deref_mut() {
                    Some(imp) if improving => {
                        imp.improvements += 1;
                        PassKind::Improve
                    }
                    Some(_) => PassKind::Evaluate,
                    None => PassKind::Max,
                };
                let spec = PassSpec {
                    dir,
                    delta,
                    kind,
                    resum: dirty || dir == 0,
                    compile: uncompiled && kind != PassKind::Max,
                    anderson: match kind {
                        PassKind::Improve => Some(Step::Start),
                        PassKind::Evaluate if dir == 1 => Some(Step::Measure),
                        _ => None,
                    }
                    .filter(|_| self.extrapolate),
                };
                dirty = false;
                uncompiled &= kind == PassKind::Max;
                let res = self
                    .on_parts(bi, Work::Pass(spec), &mut parts, helper)
                    .ok_or_else(|| helper_stopped_at(residuals.len() + 1))?;
                work += b[dir].len();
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
                if res < least_res {
                    least_res = res;
                    since_least = 0;
                } else {
                    since_least += 1;
                    if since_least >= STALL_PASSES {
                        floor = self.rounding_floor(blk, &parts, delta);
                        since_least = 0;
                    }
                }
                let epsilon = epsilon.max(floor);
                if let Some(imp) = pi.as_deref_mut() {
                    if improving {
                        if res <= epsilon {
                            break;
                        }
                        // Evaluate the improved policy (a new linear iteration: restart the
                        // extrapolation's history).
                        improving = false;
                        tolerance = (imp.tolerance)(res, epsilon);
                        // (The parts started their share after the pass.)
                        imp.anderson.reset();
                        continue;
                    }
                    if res <= tolerance.max(floor) {
                        if imp.fixed {
                            break;
                        }
                        improving = true;
                        continue;
                    }
                    if dir == 0 && self.extrapolate {
                        // After a forward + backward pair of the evaluation: Anderson mixing,
                        // the vector work in the parts (which measured after the pass).
                        let mut sums = parts.bufs[0].anderson.dots.clone();
                        for buf in &parts.bufs[1..] {
                            for (s, &x) in sums.iter_mut().zip(&buf.anderson.dots) {
                                *s += x;
                            }
                        }
                        let mix = imp.anderson.decide(&sums);
                        self.on_parts(bi, Work::Anderson(Step::Mix(mix)), &mut parts, helper)
                            .ok_or_else(|| helper_stopped_at(residuals.len()))?;
                        dirty = true;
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
                gather(&parts, &mut delta_v);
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
                        let row = parts.row_mut(k);
                        for i in 0..nw {
                            if self.state_ok[k * nw + i] {
                                row[i] += f * delta_v[t * nw + i];
                            }
                        }
                    }
                    dirty = true;
                    prev_change = None;
                    prev_ratio = None;
                    since_best += 1;
                } else {
                    prev_change = Some(change);
                    prev_ratio = ratio;
                }
                gather(&parts, &mut snap);
            }
            parts.resum_block(self, blk);
        }
        parts.write_back(v, pi.map(|p| &mut *p.policy));
        Ok(GaussSeidelOutcome {
            value: Vec::new(),
            residuals,
            sweeps: work as f64 / n as f64,
            converged,
        })
    }

    /// `work` on every part of block `bi` (part 1 by `helper`, concurrently, if given); for
    /// a pass, the ghost copies of the nodes each part reads from the other are refreshed
    /// first. Returns the largest change of a pass (NaN if a value is not finite; 0 for other
    /// work), or `None` if the helper stopped.
    fn on_parts(
        &self,
        bi: usize,
        work: Work,
        parts: &mut Parts,
        helper: Option<&Helper<'_>>,
    ) -> Option<f64> {
        let blk = &self.blocks[bi];
        if let Work::Pass(_) = work {
            parts.copy_ghosts(&blk.here, false);
        }
        let Some(h) = helper.filter(|_| parts.bufs.len() == 2) else {
            let mut res: f64 = 0.0;
            for (p, buf) in parts.bufs.iter_mut().enumerate() {
                res = nan_max(res, self.run_work(blk, p, work, buf));
            }
            return Some(res);
        };
        let mut second = parts.bufs.pop();
        if let Some(buf) = second.take() {
            h.to.put(Job {
                block: bi,
                work,
                buf,
            });
        }
        let r0 = self.run_work(blk, 0, work, &mut parts.bufs[0]);
        let (r1, buf) = h.from.take(h.dead)?;
        parts.bufs.push(buf);
        Some(nan_max(r0, r1))
    }

    /// One part's share of `work` (see [`Self::on_parts`]).
    fn run_work(&self, blk: &Block, p: usize, work: Work, buf: &mut PartBuf) -> f64 {
        match work {
            Work::Pass(spec) => {
                let res = self.run_part(blk, p, spec, buf);
                if let Some(step) = spec.anderson {
                    self.anderson_step(blk, p, step, buf);
                }
                res
            }
            Work::Anderson(step) => {
                self.anderson_step(blk, p, step, buf);
                0.0
            }
        }
    }

    /// One part's share of an Anderson step, on its values of the block.
    fn anderson_step(&self, blk: &Block, p: usize, step: Step, buf: &mut PartBuf) {
        let split = self.layer_split() && blk.parts.len() == 2;
        let nodes = if split {
            &blk.parts[p][0]
        } else {
            &blk.order[0]
        };
        let (nw, lo) = (self.n_w, buf.lo);
        match step {
            Step::Start => buf.anderson.start(rows(nodes, &buf.v, lo, nw)),
            Step::Measure => buf.anderson.measure(rows(nodes, &buf.v, lo, nw)),
            Step::Mix(mix) => {
                let x = buf.anderson.apply(&mix);
                for (&k, row) in nodes.iter().zip(x.chunks_exact(nw)) {
                    let o = (k as usize - lo) * nw;
                    buf.v[o..o + nw].copy_from_slice(row);
                }
            }
        }
    }

    /// One part's share of a pass: re-sums its expectations and the ghost expectations it
    /// reads, then updates its nodes in place. Returns the largest change.
    fn run_part(&self, blk: &Block, p: usize, spec: PassSpec, buf: &mut PartBuf) -> f64 {
        let PassSpec {
            dir,
            delta,
            kind,
            resum,
            compile,
            ..
        } = spec;
        let split = self.layer_split() && blk.parts.len() == 2;
        let (orders, here): (&[Vec<u32>; 2], &[u32]) = if split {
            (&blk.parts[p], &blk.here[p])
        } else {
            (&blk.order, &[])
        };
        let nodes = &orders[dir];
        let slots = (dir == 1).then(|| &blk.back_slots[if split { 1 + p } else { 0 }][..]);
        let PartBuf {
            lo,
            len,
            v,
            ev,
            glo,
            gv,
            gev,
            pol,
            rec,
            scratch,
            ..
        } = buf;
        if kind != PassKind::Max {
            rec.resize(nodes.len() * self.n_w, EvalRecord::default());
        }
        let mut part = Part {
            nw: self.n_w,
            lo: *lo,
            len: *len,
            v,
            ev,
            glo: *glo,
            gv,
            gev,
        };
        if resum {
            self.resum_at(nodes, part.v, part.ev, part.lo);
        }
        self.resum_at(here, part.gv, part.gev, part.glo);
        if compile {
            match kind {
                PassKind::Evaluate => self.compile_all(&orders[0], delta, &part, pol, rec),
                _ => rec.fill(EvalRecord::default()),
            }
        }
        let backup = &mut match kind {
            PassKind::Max if self.block => {
                return self.pass_block(nodes, delta, &mut part, scratch);
            }
            PassKind::Max => Backup::Max,
            PassKind::Improve => Backup::Improve(pol, rec),
            PassKind::Evaluate => Backup::Evaluate(pol, rec),
        };
        self.pass(nodes, slots, dir == 1, delta, &mut part, backup)
    }

    /// One application of the plain Bellman operator, in parallel over nodes: `out = T v`,
    /// both node-major; with `policy`, also the greedy policy table (node-major, tie-break of
    /// [`crate::policy::choose`] with the given tolerance; [`crate::policy::choice::NO_CONTROL`] at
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
                        p[i] = crate::policy::choice::NO_CONTROL;
                    }
                    residual = nan_max(residual, v[s].abs());
                    continue;
                }
                let view = View::whole(nw, v, &ev);
                for (u, qu) in q.iter_mut().enumerate() {
                    *qu = self.q_plain(k, i, u, delta, &view);
                }
                let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if let Some((p, eps)) = pol.as_mut() {
                    p[i] = crate::policy::choice::choose(q, self.neutral, *eps) as u32;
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

/// The settings of [`GaussSeidelPlan::solve_layers`].
#[derive(Debug, Clone, Copy)]
pub(super) struct LayerSettings {
    /// The discount factor.
    pub delta: f64,
    /// A block ends when a pass (an improvement pass, for policy iteration) changes no value
    /// by more than this.
    pub epsilon: f64,
    /// Cap on the passes in total.
    pub max_passes: usize,
    /// Start each layer from the layers below.
    pub guess: bool,
    /// Threads available (with the split, 2 or more run the parts concurrently).
    pub threads: usize,
}

impl LayerSettings {
    /// The settings, with the current rayon pool's number of threads.
    pub fn new(delta: f64, epsilon: f64, max_passes: usize, guess: bool) -> Self {
        Self {
            delta,
            epsilon,
            max_passes,
            guess,
            threads: rayon::current_num_threads(),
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

/// What a pass does at each state, without the policy (which lives in each part's buffers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PassKind {
    /// The max backup (Gauss-Seidel, or node blocks when chosen).
    Max,
    /// The max backup, recording the policy.
    Improve,
    /// The backup of the recorded policy.
    Evaluate,
}

/// The values, expectations and policy of one part's nodes `lo..lo + len` during a layered
/// solve (node-major), and its ghost copies of the other part's nodes (from node `glo`).
struct PartBuf {
    lo: usize,
    len: usize,
    v: Vec<f64>,
    ev: Vec<f64>,
    glo: usize,
    gv: Vec<f64>,
    gev: Vec<f64>,
    /// Empty unless policy iteration.
    pol: Vec<u32>,
    /// The compiled evaluation backups of the policy on the current block's nodes (policy
    /// iteration only).
    rec: Vec<EvalRecord>,
    /// The part's share of the Anderson mixing (policy iteration only).
    anderson: super::policy_iteration::AndersonPart,
    scratch: BlockScratch,
}

/// The state of a layered solve, split into its parts (one, or two with the split).
struct Parts {
    nw: usize,
    /// First node of part 1 (`n` without the split).
    split: usize,
    bufs: Vec<PartBuf>,
}

impl Parts {
    /// Splits node-major `v` (and the policy, if given) into the parts' buffers and sums
    /// their expectations.
    fn new(plan: &GaussSeidelPlan, v: &[f64], policy: Option<&[u32]>) -> Self {
        let (n, nw) = (plan.n, plan.n_w);
        let split = if plan.layer_split() {
            plan.split_node.unwrap_or(n)
        } else {
            n
        };
        let ranges = if split < n {
            vec![(0, split), (split, n)]
        } else {
            vec![(0, n)]
        };
        let bufs = ranges
            .iter()
            .enumerate()
            .map(|(p, &(lo, hi))| {
                let (glo, ghi) = if ranges.len() == 2 {
                    ranges[1 - p]
                } else {
                    (0, 0)
                };
                let v = v[lo * nw..hi * nw].to_vec();
                let mut ev = vec![0.0; v.len()];
                let nodes: Vec<u32> = (lo as u32..hi as u32).collect();
                plan.resum_at(&nodes, &v, &mut ev, lo);
                PartBuf {
                    lo,
                    len: hi - lo,
                    v,
                    ev,
                    glo,
                    gv: vec![0.0; (ghi - glo) * nw],
                    gev: vec![0.0; (ghi - glo) * nw],
                    pol: policy.map_or_else(Vec::new, |p| p[lo * nw..hi * nw].to_vec()),
                    rec: Vec::new(),
                    anderson: Default::default(),
                    scratch: BlockScratch::default(),
                }
            })
            .collect();
        Self { nw, split, bufs }
    }

    /// `V(k, .)`.
    #[inline]
    fn row(&self, k: usize) -> &[f64] {
        let b = &self.bufs[usize::from(k >= self.split)];
        let o = (k - b.lo) * self.nw;
        &b.v[o..o + self.nw]
    }

    /// `V(k, .)`, mutable.
    #[inline]
    fn row_mut(&mut self, k: usize) -> &mut [f64] {
        let b = &mut self.bufs[usize::from(k >= self.split)];
        let o = (k - b.lo) * self.nw;
        &mut b.v[o..o + self.nw]
    }

    /// Copies, for each part `p`, the values (and, with `with_ev`, the expectations) of the
    /// other part's nodes `nodes[p]` into part `p`'s ghost arrays (nothing without a split).
    fn copy_ghosts(&mut self, nodes: &[Vec<u32>], with_ev: bool) {
        if self.bufs.len() != 2 || nodes.len() != 2 {
            return;
        }
        let nw = self.nw;
        let copy = |nodes: &[u32], src: &PartBuf, dst: &mut PartBuf| {
            for &c in nodes {
                let (s, d) = ((c as usize - src.lo) * nw, (c as usize - dst.glo) * nw);
                dst.gv[d..d + nw].copy_from_slice(&src.v[s..s + nw]);
                if with_ev {
                    dst.gev[d..d + nw].copy_from_slice(&src.ev[s..s + nw]);
                }
            }
        };
        let (a, b) = self.bufs.split_at_mut(1);
        copy(&nodes[0], &b[0], &mut a[0]);
        copy(&nodes[1], &a[0], &mut b[0]);
    }

    /// Re-sums the expectations of a finished block's nodes (later blocks read them).
    fn resum_block(&mut self, plan: &GaussSeidelPlan, blk: &Block) {
        let two = self.bufs.len() == 2;
        for (p, buf) in self.bufs.iter_mut().enumerate() {
            let nodes = if two { &blk.parts[p][0] } else { &blk.order[0] };
            plan.resum_at(nodes, &buf.v, &mut buf.ev, buf.lo);
        }
    }

    /// Writes the values (and the policy, if given) back to node-major arrays.
    fn write_back(self, v: &mut [f64], policy: Option<&mut [u32]>) {
        let nw = self.nw;
        for b in &self.bufs {
            v[b.lo * nw..(b.lo + b.len) * nw].copy_from_slice(&b.v);
        }
        if let Some(pol) = policy {
            for b in &self.bufs {
                if !b.pol.is_empty() {
                    pol[b.lo * nw..(b.lo + b.len) * nw].copy_from_slice(&b.pol);
                }
            }
        }
    }
}

/// Work of part 1 for the helper thread: the block, the work, and the part's buffers (moved
/// there and back, so that each thread owns what it writes).
struct Job {
    block: usize,
    work: Work,
    buf: PartBuf,
}

/// What the parts of a block do at one call of [`GaussSeidelPlan::on_parts`].
#[derive(Debug, Clone, Copy)]
enum Work {
    /// A pass.
    Pass(PassSpec),
    /// Their share of an Anderson step of policy evaluation.
    Anderson(Step),
}

/// One part's share of the Anderson mixing of an evaluation (see
/// [`super::policy_iteration::Anderson`]), on the part's values of the block.
#[derive(Debug, Clone, Copy)]
enum Step {
    /// Forget the history; the values are the current iterate.
    Start,
    /// The values are the image of the current iterate: the partial products.
    Measure,
    /// Carry out the decision and write the next iterate into the values.
    Mix(super::policy_iteration::Mix),
}

/// The values `V(k, .)` of `nodes` one after the other, from node-major `v` starting at node
/// `lo`.
fn rows<'a>(
    nodes: &'a [u32],
    v: &'a [f64],
    lo: usize,
    nw: usize,
) -> impl Iterator<Item = f64> + 'a {
    nodes.iter().flat_map(move |&k| {
        let o = (k as usize - lo) * nw;
        v[o..o + nw].iter().copied()
    })
}

/// The error of a solve whose helper thread stopped before `pass`.
fn helper_stopped_at(pass: usize) -> Error {
    Error::WorkerStopped { pass }
}

/// What one pass does: direction (0 forward), discount, kind, and whether the parts first
/// re-sum their expectations from the values (needed after the values were changed outside
/// a pass; otherwise done before every forward pass, so that the rounding of the
/// incremental updates cannot build up over more than two passes).
#[derive(Debug, Clone, Copy)]
struct PassSpec {
    dir: usize,
    delta: f64,
    kind: PassKind,
    resum: bool,
    /// Each part's share of an Anderson step after the pass: start (after an improvement
    /// pass) or measure (after a backward evaluation pass).
    anderson: Option<Step>,
    /// The first pass of the block that is not a max pass: the evaluation records are
    /// compiled from the policy before the pass (when a fixed policy is evaluated), or reset
    /// for the improvement pass to compile (records of an earlier block are then never used;
    /// improvement passes compile a state's record when its control changes).
    compile: bool,
}

/// A one-place mailbox between the two threads of a split solve. A waiting thread polls
/// (spinning, then yielding) instead of sleeping: waking a sleeping thread can take as long
/// as a pass of half a layer (about 0.5 ms), which is why rayon's `join` did not help here.
struct Mailbox<T> {
    full: AtomicBool,
    item: Mutex<Option<T>>,
}

impl<T> Default for Mailbox<T> {
    fn default() -> Self {
        Self {
            full: AtomicBool::new(false),
            item: Mutex::new(None),
        }
    }
}

impl<T> Mailbox<T> {
    /// Leaves `x` for the other thread.
    fn put(&self, x: T) {
        if let Ok(mut g) = self.item.lock() {
            *g = Some(x);
        }
        self.full.store(true, Ordering::Release);
    }

    /// Waits for an item; `None` once `give_up` is set and no item is there.
    fn take(&self, give_up: &AtomicBool) -> Option<T> {
        let mut spins = 0u32;
        loop {
            if self.full.load(Ordering::Acquire) {
                self.full.store(false, Ordering::Relaxed);
                return self.item.lock().ok().and_then(|mut g| g.take());
            }
            if give_up.load(Ordering::Acquire) {
                return None;
            }
            if spins < 1 << 14 {
                spins += 1;
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// The controller's side of the helper thread of a split solve.
struct Helper<'a> {
    to: &'a Mailbox<Job>,
    from: &'a Mailbox<(f64, PartBuf)>,
    /// Set when the helper has stopped.
    dead: &'a AtomicBool,
}

/// Sets the flag when dropped (also on unwinding).
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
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

/// The position in `order[0]` of each node of `order[1]` (the same nodes in another order).
fn back_slots(order: &[Vec<u32>; 2]) -> Vec<u32> {
    let at: HashMap<u32, u32> = order[0]
        .iter()
        .enumerate()
        .map(|(t, &k)| (k, t as u32))
        .collect();
    order[1]
        .iter()
        .map(|k| {
            let t = at.get(k).copied();
            debug_assert!(
                t.is_some(),
                "node {k} of the backward order is not in the forward one"
            );
            t.unwrap_or(0)
        })
        .collect()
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
