//! The visiting order of the layered methods: monotone axes outermost and visited from the
//! end the drift goes toward, the others alternating direction between passes; the blocking
//! axis (layers solved one after the other); and the fixed split of every layer into two
//! parts along axis 0, with the nodes each part reads from the other.

use super::plan::{Block, GaussSeidelPlan, NONE};
use crate::grid::Interpolation;
use rayon::prelude::*;
use std::collections::HashMap;

impl GaussSeidelPlan {
    /// The axis along which layers are solved one after the other: the first monotone axis,
    /// with linear interpolation (successors then stay in visited layers).
    pub(super) fn block_axis(&self) -> Option<usize> {
        if self.kind != Interpolation::Linear {
            return None;
        }
        (0..self.d).find(|&a| self.monotone[a] != 0)
    }

    /// The blocking axis' stride and number of points (`None`: the whole grid is one block).
    pub(super) fn layer_of(&self) -> Option<(usize, usize)> {
        self.block_axis()
            .map(|a| (self.strides[a], self.grid.shape()[a]))
    }

    /// Node visiting orders: blocks (layers of the blocking axis, or the whole grid), each
    /// with a forward and a backward order of its nodes.
    pub(super) fn orders(&self) -> Vec<[Vec<u32>; 2]> {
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

    /// The fixed split of every block into two parts along axis 0 (a function of the problem
    /// only, never of the thread count): the index of axis 0 that best balances the
    /// admissible states on either side, as a node index. `None` if axis 0 is the blocking
    /// axis (each block is then one index of it) or has fewer than two points.
    pub(super) fn choose_split(&self) -> Option<usize> {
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
    pub(super) fn build_blocks(&self) -> Vec<Block> {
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
}

/// The position in `order[0]` of each node of `order[1]` (the same nodes in another order).
pub(super) fn back_slots(order: &[Vec<u32>; 2]) -> Vec<u32> {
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::TransitionMatrix;
    use crate::grid::{Axis, Grid};
    use crate::problem::{Problem, Transition};

    /// Axis 0 moves both ways (free), axis 1 only down (visit ascending), axis 2 only up
    /// (visit descending).
    struct Mixed;

    impl Problem for Mixed {
        fn dim(&self) -> usize {
            3
        }
        fn n_controls(&self) -> usize {
            1
        }
        fn neutral_control(&self) -> usize {
            0
        }
        fn n_disturbances(&self) -> usize {
            2
        }
        fn step(&self, x: &[f64], _u: usize, w: usize, next: &mut [f64]) -> Transition {
            next[0] = x[0] + if w == 0 { 0.3 } else { -0.3 };
            next[1] = x[1] - 0.4;
            next[2] = x[2] + 0.25;
            Transition::Next
        }
        fn admissible(&self, x: &[f64], _w: usize) -> bool {
            x[0] >= 0.0 && x[0] <= 2.0 && x[1] >= 0.0 && x[2] <= 4.0
        }
    }

    const SHAPE: [usize; 3] = [3, 4, 5];

    fn plan() -> GaussSeidelPlan {
        let axes = SHAPE
            .iter()
            .map(|&n| Axis::uniform(0.0, (n - 1) as f64, n).unwrap())
            .collect();
        let grid = Grid::new(axes).unwrap();
        let chain = TransitionMatrix::from_dense(&[vec![0.5, 0.5], vec![0.5, 0.5]]).unwrap();
        GaussSeidelPlan::new(&Mixed, &grid, &chain, Interpolation::Linear).unwrap()
    }

    /// The axis indices of a node (row-major, `SHAPE`).
    fn index(k: u32) -> [usize; 3] {
        let k = k as usize;
        [k / 20, (k / 5) % 4, k % 5]
    }

    #[test]
    fn every_node_once_in_each_direction() {
        let plan = plan();
        assert_eq!(plan.monotone_axes(), &[0, 1, -1]);
        let orders = plan.orders();
        assert_eq!(orders.len(), SHAPE[1], "one block per layer of axis 1");
        for dir in 0..2 {
            let mut seen = vec![0; plan.n];
            for o in &orders {
                for &k in &o[dir] {
                    seen[k as usize] += 1;
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "direction {dir}: {seen:?}");
        }
    }

    #[test]
    fn monotone_axes_follow_the_drift_and_the_others_alternate() {
        let plan = plan();
        let orders = plan.orders();
        for dir in 0..2 {
            let all: Vec<[usize; 3]> = orders
                .iter()
                .flat_map(|o| o[dir].iter().map(|&k| index(k)))
                .collect();
            // Axis 1 (drift down): ascending, one block per index.
            assert!(all.windows(2).all(|p| p[0][1] <= p[1][1]));
            for (l, o) in orders.iter().enumerate() {
                assert!(o[dir].iter().all(|&k| index(k)[1] == l));
            }
            // Axis 2 (drift up): descending within each layer, in both directions.
            for o in &orders {
                let idx: Vec<[usize; 3]> = o[dir].iter().map(|&k| index(k)).collect();
                assert!(idx.windows(2).all(|p| p[0][2] >= p[1][2]));
            }
            // Axis 0 (free, innermost): ascending forward, descending backward.
            for p in all
                .windows(2)
                .filter(|p| p[0][2] == p[1][2] && p[0][1] == p[1][1])
            {
                if dir == 0 {
                    assert!(p[0][0] < p[1][0], "{p:?}");
                } else {
                    assert!(p[0][0] > p[1][0], "{p:?}");
                }
            }
        }
    }
}
