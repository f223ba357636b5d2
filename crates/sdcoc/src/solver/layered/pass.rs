//! Passes over one part of a block: the in-place loop over its nodes (max backup, policy
//! improvement or evaluation of the recorded policy), and each part's share of the work of a
//! pass or of an Anderson step.

use super::backup::Backup;
use super::evaluation::EvalRecord;
use super::parts::{PartBuf, PassKind, PassSpec, Step, Work};
use super::plan::{Block, GaussSeidelPlan};
use super::view::Part;

impl GaussSeidelPlan {
    /// One in-place pass over `nodes` of `part` (w in the given direction at each node);
    /// returns the largest change. The policy slices of `backup` cover the part's nodes;
    /// its records are at the nodes' slots (`slots[t]` for `nodes[t]`; `None`: `t`).
    pub(super) fn pass(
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
                    let rc = &rec[r];
                    rc.value(part.ev, part.gev, part.v[s]).unwrap_or_else(|| {
                        let u = pol[s] as usize;
                        if rc.is_partial() {
                            let mk = self.mask[(k * self.n_w + i) * m + u];
                            let rest = &self.partial_rest[(mk - 2) as usize];
                            rc.partial_value(rest, i, &part.view(), part.v[s])
                        } else {
                            self.q(k, i, u, delta, &part.view())
                        }
                    })
                })
            }
        }
    }

    /// The loop of [`Self::pass`]: `backup(part, k, i, s, r)` is the new value of state
    /// `(x_k, w_i)`, `s` its index in the part's values and `r` in the records.
    #[inline(always)]
    pub(super) fn pass_with(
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

    /// One part's share of `work` (see [`Self::on_parts`]).
    pub(super) fn run_work(&self, blk: &Block, p: usize, work: Work, buf: &mut PartBuf) -> f64 {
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
    pub(super) fn anderson_step(&self, blk: &Block, p: usize, step: Step, buf: &mut PartBuf) {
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
    pub(super) fn run_part(&self, blk: &Block, p: usize, spec: PassSpec, buf: &mut PartBuf) -> f64 {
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
}

/// The values `V(k, .)` of `nodes` one after the other, from node-major `v` starting at node
/// `lo`.
pub(super) fn rows<'a>(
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
