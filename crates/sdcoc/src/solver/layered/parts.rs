//! The state of a layered solve split into its parts (one, or two with the layer split):
//! each part's values, expectations, ghost copies, policy and evaluation records, and what
//! one pass or Anderson step asks of the parts.

use super::anderson::{AndersonPart, Mix};
use super::blocks::BlockScratch;
use super::evaluation::EvalRecord;
use super::plan::{Block, GaussSeidelPlan};

/// What a pass does at each state, without the policy (which lives in each part's buffers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum PassKind {
    /// The max backup (Gauss-Seidel, or node blocks when chosen).
    Max,
    /// The max backup, recording the policy.
    Improve,
    /// The backup of the recorded policy.
    Evaluate,
}

impl PassKind {
    /// The parts' share of an Anderson step after a pass of this kind in direction `dir`
    /// (when the plan extrapolates): start after an improvement, measure after a backward
    /// evaluation.
    pub(super) fn anderson_step(self, dir: usize) -> Option<Step> {
        match self {
            PassKind::Improve => Some(Step::Start),
            PassKind::Evaluate if dir == 1 => Some(Step::Measure),
            _ => None,
        }
    }
}

/// What one pass does: direction (0 forward), discount, kind, and whether the parts first
/// re-sum their expectations from the values (needed after the values were changed outside
/// a pass; otherwise done before every forward pass, so that the rounding of the
/// incremental updates cannot build up over more than two passes).
#[derive(Debug, Clone, Copy)]
pub(super) struct PassSpec {
    pub(super) dir: usize,
    pub(super) delta: f64,
    pub(super) kind: PassKind,
    pub(super) resum: bool,
    /// Each part's share of an Anderson step after the pass: start (after an improvement
    /// pass) or measure (after a backward evaluation pass).
    pub(super) anderson: Option<Step>,
    /// The first pass of the block that is not a max pass: the evaluation records are
    /// compiled from the policy before the pass (when a fixed policy is evaluated), or reset
    /// for the improvement pass to compile (records of an earlier block are then never used;
    /// improvement passes compile a state's record when its control changes).
    pub(super) compile: bool,
}

/// What the parts of a block do at one call of [`GaussSeidelPlan::on_parts`].
#[derive(Debug, Clone, Copy)]
pub(super) enum Work {
    /// A pass.
    Pass(PassSpec),
    /// Their share of an Anderson step of policy evaluation.
    Anderson(Step),
}

/// One part's share of the Anderson mixing of an evaluation (see
/// [`super::anderson::Anderson`]), on the part's values of the block.
#[derive(Debug, Clone, Copy)]
pub(super) enum Step {
    /// Forget the history; the values are the current iterate.
    Start,
    /// The values are the image of the current iterate: the partial products.
    Measure,
    /// Carry out the decision and write the next iterate into the values.
    Mix(Mix),
}

/// The values, expectations and policy of one part's nodes `lo..lo + len` during a layered
/// solve (node-major), and its ghost copies of the other part's nodes (from node `glo`).
pub(super) struct PartBuf {
    pub(super) lo: usize,
    pub(super) len: usize,
    pub(super) v: Vec<f64>,
    pub(super) ev: Vec<f64>,
    pub(super) glo: usize,
    pub(super) gv: Vec<f64>,
    pub(super) gev: Vec<f64>,
    /// Empty unless policy iteration.
    pub(super) pol: Vec<u32>,
    /// The compiled evaluation backups of the policy on the current block's nodes (policy
    /// iteration only).
    pub(super) rec: Vec<EvalRecord>,
    /// The part's share of the Anderson mixing (policy iteration only).
    pub(super) anderson: AndersonPart,
    pub(super) scratch: BlockScratch,
}

/// The state of a layered solve, split into its parts (one, or two with the split).
pub(super) struct Parts {
    pub(super) nw: usize,
    /// First node of part 1 (`n` without the split).
    pub(super) split: usize,
    pub(super) bufs: Vec<PartBuf>,
}

impl Parts {
    /// Splits node-major `v` (and the policy, if given) into the parts' buffers and sums
    /// their expectations.
    pub(super) fn new(plan: &GaussSeidelPlan, v: &[f64], policy: Option<&[u32]>) -> Self {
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
    pub(super) fn row(&self, k: usize) -> &[f64] {
        let b = &self.bufs[usize::from(k >= self.split)];
        let o = (k - b.lo) * self.nw;
        &b.v[o..o + self.nw]
    }

    /// `V(k, .)`, mutable.
    #[inline]
    pub(super) fn row_mut(&mut self, k: usize) -> &mut [f64] {
        let b = &mut self.bufs[usize::from(k >= self.split)];
        let o = (k - b.lo) * self.nw;
        &mut b.v[o..o + self.nw]
    }

    /// Copies, for each part `p`, the values (and, with `with_ev`, the expectations) of the
    /// other part's nodes `nodes[p]` into part `p`'s ghost arrays (nothing without a split).
    pub(super) fn copy_ghosts(&mut self, nodes: &[Vec<u32>], with_ev: bool) {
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
    pub(super) fn resum_block(&mut self, plan: &GaussSeidelPlan, blk: &Block) {
        let two = self.bufs.len() == 2;
        for (p, buf) in self.bufs.iter_mut().enumerate() {
            let nodes = if two { &blk.parts[p][0] } else { &blk.order[0] };
            plan.resum_at(nodes, &buf.v, &mut buf.ev, buf.lo);
        }
    }

    /// Writes the values (and the policy, if given) back to node-major arrays.
    pub(super) fn write_back(self, v: &mut [f64], policy: Option<&mut [u32]>) {
        self.copy_to(v, policy);
    }

    /// Copies the expectations to a node-major array.
    pub(super) fn copy_ev_to(&self, ev: &mut [f64]) {
        let nw = self.nw;
        for b in &self.bufs {
            ev[b.lo * nw..(b.lo + b.len) * nw].copy_from_slice(&b.ev);
        }
    }

    /// Sets the expectations from a node-major array (a checkpoint's).
    pub(super) fn set_ev(&mut self, ev: &[f64]) {
        let nw = self.nw;
        for b in &mut self.bufs {
            b.ev.copy_from_slice(&ev[b.lo * nw..(b.lo + b.len) * nw]);
        }
    }

    /// Copies the values (and the policy, if given) to node-major arrays.
    pub(super) fn copy_to(&self, v: &mut [f64], policy: Option<&mut [u32]>) {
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
