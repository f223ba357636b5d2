//! The plan of the layered methods: per `(node, w_i, u)` the reward, the successor's cell and
//! local coordinates and which `w_j` are admissible there, built once from the problem (one
//! `step` per triple), with the chain's rows and columns, the monotone axes and the blocks of
//! the visiting order; also the states of infinite value at `delta = 1`.

use crate::grid::{Grid, Interpolation};
use crate::problem::{Problem, Transition};
use crate::solver::check::validate;
use crate::solver::separable::SuccessorTable;
use crate::{Result, TransitionMatrix};
use rayon::prelude::*;
use std::collections::HashMap;

/// Mask code: the successor counts for nothing (an exit, or no `w_j` admissible).
pub(super) const NONE: u32 = 0;
/// Mask code: every `w_j` of the row is admissible at the successor.
pub(super) const FULL: u32 = 1;

/// The precomputed plan of the Gauss-Seidel method, laid out by `(node, w_i, u)`.
pub struct GaussSeidelPlan {
    pub(super) n: usize,
    pub(super) n_w: usize,
    pub(super) m: usize,
    pub(super) d: usize,
    pub(super) kind: Interpolation,
    pub(super) strides: Vec<usize>,
    /// Per-axis points (for the cubic weights).
    pub(super) grid: Grid,
    /// `admissible(x_k, w_i)`, node-major.
    pub(super) state_ok: Vec<bool>,
    /// Per `(k, i, u)`: reward.
    pub(super) reward: Vec<f64>,
    /// Per `(k, i, u)`: [`NONE`], [`FULL`] or `2 + index` into `partial`.
    pub(super) mask: Vec<u32>,
    /// Per `(k, i, u)`, `d` entries each: the successor's cell on each axis.
    pub(super) cells: Vec<u32>,
    /// Like `cells`: the local coordinate on each axis.
    pub(super) ts: Vec<f64>,
    /// Partial masks: the admissible `(j, p_ij)` of a row.
    pub(super) partial: Vec<Vec<(u32, f64)>>,
    /// Per partial mask: `p_ii` if `w_i` is among them, else 0.
    pub(super) partial_self: Vec<f64>,
    /// Per partial mask: the rest of its chain row, the `(j, p_ij)` it leaves out (what an
    /// evaluation record subtracts from the full expectation, see `layered/evaluation.rs`).
    pub(super) partial_rest: Vec<Vec<(u32, f64)>>,
    /// Chain rows `(j, p_ij)` and columns `(i, p_ij)`.
    pub(super) rows: Vec<Vec<(u32, f64)>>,
    pub(super) cols: Vec<Vec<(u32, f64)>>,
    /// `p_ii` per row.
    pub(super) p_self: Vec<f64>,
    /// Smallest reward over admissible `(x_k, w_i, u)` (`+inf` if none).
    pub(super) r_min: f64,
    /// Per axis: +1 if no successor coordinate exceeds the current one (the drift goes
    /// down: visit ascending), -1 if none is below (visit descending), 0 otherwise.
    pub(super) monotone: Vec<i8>,
    /// Node-block elimination rather than state-by-state updates (default off).
    pub(super) block: bool,
    /// Lyusternik extrapolation of the slow mode (default on).
    pub(super) extrapolate: bool,
    /// Initial guess of each layer from the layers below (default on).
    pub(super) guess: bool,
    /// Linear interpolation in three dimensions (specialized backup).
    pub(super) lin3: bool,
    /// The problem's neutral control (tie-break target of the policy table).
    pub(super) neutral: usize,
    /// First node of the second part of every block: the fixed split along axis 0 (see
    /// [`GaussSeidelPlan::set_layer_split`]); `None` where axis 0 cannot be split.
    pub(super) split_node: Option<usize>,
    /// Whether passes use the split (default on).
    pub(super) split: bool,
    /// Visiting orders, parts and ghost nodes of each block.
    pub(super) blocks: Vec<Block>,
}

/// One block (a layer of the blocking axis, or the whole grid) of the visiting order.
pub(super) struct Block {
    /// All its nodes, in forward and backward order.
    pub(super) order: [Vec<u32>; 2],
    /// With the split: per part (0: nodes before the split node, 1: the others) the part's
    /// nodes in forward and backward order; empty without a split.
    pub(super) parts: Vec<[Vec<u32>; 2]>,
    /// Per part: the other part's nodes in this block that the part's backups read (copied
    /// to the ghost arrays before each pass).
    pub(super) here: Vec<Vec<u32>>,
    /// Per part: the other part's nodes in earlier blocks that the part's backups read
    /// (final when the block starts; copied once).
    pub(super) below: Vec<Vec<u32>>,
    /// For `order` and then per part of `parts`: the position in the forward order of each
    /// node of the backward order (where its evaluation records lie).
    pub(super) back_slots: Vec<Vec<u32>>,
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
        let (rows, cols, p_self) = chain_tables(chain);
        let mut state_ok = vec![false; n * n_w];
        let mut reward = vec![0.0; n * n_w * m];
        let mut mask = vec![NONE; n * n_w * m];
        let mut cells = vec![0u32; n * n_w * m * d];
        let mut ts = vec![0.0; n * n_w * m * d];
        // Successors from 1-D tables when the problem declares its step dependencies (the
        // same to the bit as `step`; see `crate::solver::separable`).
        let table = SuccessorTable::for_plan(problem, grid)?;
        let build = NodeBuild {
            problem,
            grid,
            table: table.as_ref(),
            rows: &rows,
            n_w,
            m,
            d,
        };
        // Per node (in parallel, written in place): everything about its (i, u) triples;
        // the rows with only some admissible `w_j` are collected per node and numbered after.
        let parts: Vec<NodePart> = state_ok
            .par_chunks_mut(n_w)
            .zip(reward.par_chunks_mut(n_w * m))
            .zip(mask.par_chunks_mut(n_w * m))
            .zip(cells.par_chunks_mut(n_w * m * d))
            .zip(ts.par_chunks_mut(n_w * m * d))
            .enumerate()
            .map(|(k, ((((ok, reward), mask), cells), ts))| {
                build.node(
                    k,
                    NodeOut {
                        ok,
                        reward,
                        mask,
                        cells,
                        ts,
                    },
                )
            })
            .collect();
        let merged = merge_parts(parts, &mut mask, &rows, n_w, m, d);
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
            partial: merged.partial,
            partial_self: merged.partial_self,
            partial_rest: merged.partial_rest,
            rows,
            cols,
            p_self,
            r_min: merged.r_min,
            monotone: merged.monotone,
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
    pub(super) fn with_blocks(mut self) -> Self {
        self.split_node = self.choose_split();
        self.blocks = self.build_blocks();
        self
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
}

/// The chain's rows `(j, p_ij)`, columns `(i, p_ij)` and diagonal `p_ii`.
type ChainTables = (Vec<Vec<(u32, f64)>>, Vec<Vec<(u32, f64)>>, Vec<f64>);

/// [`ChainTables`] of `chain`.
fn chain_tables(chain: &TransitionMatrix) -> ChainTables {
    let n_w = chain.n_states();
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
    (rows, cols, p_self)
}

/// What the build of one node found beyond its slices: its rows with only some admissible
/// `w_j` (triple index within the node, the admissible `j`), the drift directions per axis and
/// its smallest reward.
struct NodePart {
    partial: Vec<(usize, Vec<u32>)>,
    up: Vec<bool>,
    down: Vec<bool>,
    r_min: f64,
}

/// One node's slices of the plan arrays, written by [`NodeBuild::node`].
struct NodeOut<'a> {
    ok: &'a mut [bool],
    reward: &'a mut [f64],
    mask: &'a mut [u32],
    cells: &'a mut [u32],
    ts: &'a mut [f64],
}

/// What the build of every node reads.
struct NodeBuild<'a, P: Problem> {
    problem: &'a P,
    grid: &'a Grid,
    table: Option<&'a SuccessorTable>,
    rows: &'a [Vec<(u32, f64)>],
    n_w: usize,
    m: usize,
    d: usize,
}

impl<P: Problem> NodeBuild<'_, P> {
    /// Fills node `k`'s slices: admissibility, rewards, masks, successor cells and local
    /// coordinates of every `(w_i, u)`.
    fn node(&self, k: usize, out: NodeOut<'_>) -> NodePart {
        let NodeBuild {
            problem,
            grid,
            table,
            rows,
            n_w,
            m,
            d,
        } = *self;
        let NodeOut {
            ok: ok_k,
            reward: reward_k,
            mask: mask_k,
            cells: cells_k,
            ts: ts_k,
        } = out;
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
                let outcome = match table {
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
    }
}

/// The nodes' findings merged: the numbered partial masks (written into `mask`), the
/// smallest reward and the monotone axes.
struct Merged {
    partial: Vec<Vec<(u32, f64)>>,
    partial_self: Vec<f64>,
    partial_rest: Vec<Vec<(u32, f64)>>,
    r_min: f64,
    monotone: Vec<i8>,
}

/// Merges the nodes' parts in node order: numbers each distinct partial row `(i, js)` once.
fn merge_parts(
    parts: Vec<NodePart>,
    mask: &mut [u32],
    rows: &[Vec<(u32, f64)>],
    n_w: usize,
    m: usize,
    d: usize,
) -> Merged {
    let mut partial: Vec<Vec<(u32, f64)>> = Vec::new();
    let mut partial_self = Vec::new();
    let mut partial_rest = Vec::new();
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
                    partial_self.push(list.iter().find(|e| e.0 as usize == i).map_or(0.0, |e| e.1));
                    let rest = rows[i]
                        .iter()
                        .filter(|e| !key.1.contains(&e.0))
                        .copied()
                        .collect();
                    partial_rest.push(rest);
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
    Merged {
        partial,
        partial_self,
        partial_rest,
        r_min,
        monotone,
    }
}
