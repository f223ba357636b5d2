//! Compiled evaluation backups of modified policy iteration.
//!
//! While a policy is evaluated on a block (a layer of the blocking axis), the backup of a
//! state under its one control is an affine function of a few values that change during the
//! evaluation: with the self-loop removed (see [`super`]),
//!
//! `Q(k, i) = (r + delta (sum_c w_c EV_i(c) - s V(k, i))) / (1 - delta s)`,
//!
//! where only the stencil nodes `c` inside the block change; the nodes of the blocks solved
//! before are final. An improvement pass therefore compiles, for the control it chooses at
//! each state, one [`EvalRecord`]: the constant (reward and the finished blocks' part of the
//! expectation, divided by `1 - delta s`), the weights of the at most four stencil nodes
//! inside the block, and the weight of the state's own value. An evaluation pass then reads
//! that record instead of the plan of every control (reward, mask, cells and local
//! coordinates) and interpolates over the block's corners only (four expectations instead
//! of eight with linear interpolation in three dimensions).
//!
//! The records express the same backup with other rounding (products of the axis weights
//! instead of nested linear interpolation), so the evaluations converge to the same fixed
//! point. A state whose successor admits only some `w_j` (a partial mask) gets a *partial*
//! record: its expectation at a stencil node `c` is `EV_i(c) - sum_{j left out} p_ij V(c, j)`
//! (the full expectation, kept up to date, less the few terms of the `w_j` the mask leaves
//! out, read from the values), where the plan's backup sums the admitted terms one by one;
//! the same sum with other rounding. It is used where the left-out terms are no more than the
//! admitted ones. States whose successor needs the generic path (a long left-out list, or
//! more than four stencil nodes inside the block) keep a record that says so, and are
//! evaluated from the plan as before.

use super::plan::{FULL, GaussSeidelPlan, NONE};
use super::view::{Part, View};

/// Marks an index into the ghost expectations (else the part's own).
const GHOST: u32 = 1 << 31;

/// Stencil nodes inside the block that a record holds.
const SLOTS: usize = 4;

/// `at[0]` of a record not compiled since its block started (the default).
const NEVER: u32 = u32::MAX;

/// `at[0]` of a record whose state is evaluated through the plan.
const FALLBACK: u32 = u32::MAX - 1;

/// The evaluation backup of one state under one control (see the module documentation):
/// `Q = c + sum_s w[s] EV(at[s]) - d V(k, i)`, `at` indexing the part's own expectations or,
/// with [`GHOST`], the ghost ones. Unused slots have weight 0 and index 0; `at[0]` is
/// [`NEVER`] or [`FALLBACK`] where the record holds no backup. A partial record (the state's
/// mask admits only some `w_j`) stores `-d` (its sign bit set, also for `d = 0`), so the
/// common path tells it apart by one sign test. One cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct EvalRecord {
    c: f64,
    d: f64,
    w: [f64; SLOTS],
    at: [u32; SLOTS],
}

impl Default for EvalRecord {
    fn default() -> Self {
        Self {
            c: 0.0,
            d: 0.0,
            w: [0.0; SLOTS],
            at: [NEVER, 0, 0, 0],
        }
    }
}

impl EvalRecord {
    /// A record that evaluates through the plan.
    const FALLBACK: Self = Self {
        c: 0.0,
        d: 0.0,
        w: [0.0; SLOTS],
        at: [FALLBACK, 0, 0, 0],
    };

    /// Whether the record was compiled since its block started (records are reset when a
    /// block starts; an improvement pass compiles a state's record when its control changes
    /// or when it was not compiled yet).
    #[inline(always)]
    pub(super) fn is_compiled(&self) -> bool {
        self.at[0] != NEVER
    }

    /// Whether the record is partial (evaluated by [`Self::partial_value`]).
    #[inline(always)]
    pub(super) fn is_partial(&self) -> bool {
        self.d.is_sign_negative() && self.at[0] < FALLBACK
    }

    /// The backup from the part's current expectations `ev` and ghost expectations `gev`
    /// and the state's own value `own`; `None` if the state is to be evaluated through the
    /// plan or is partial.
    #[inline(always)]
    pub(super) fn value(&self, ev: &[f64], gev: &[f64], own: f64) -> Option<f64> {
        if self.at[0] >= FALLBACK || self.d.is_sign_negative() {
            return None;
        }
        let read = |a: u32| {
            if a & GHOST == 0 {
                ev[a as usize]
            } else {
                gev[(a & !GHOST) as usize]
            }
        };
        let inner = self.w[0] * read(self.at[0])
            + self.w[1] * read(self.at[1])
            + (self.w[2] * read(self.at[2]) + self.w[3] * read(self.at[3]));
        Some(self.c + inner - self.d * own)
    }
}

impl EvalRecord {
    /// The backup of a partial record of `(x_k, w_i)` from the values and expectations of
    /// `view`: at each stencil node `c`, `EV_i(c) - sum_{(j, p) in rest} p V(c, j)`, `rest`
    /// being the left-out part of the row ([`GaussSeidelPlan`]'s `partial_rest` of the
    /// state's mask), and the state's own value `own`.
    pub(super) fn partial_value(
        &self,
        rest: &[(u32, f64)],
        i: usize,
        view: &View<'_>,
        own: f64,
    ) -> f64 {
        let mut inner = 0.0;
        for (&w, &a) in self.w.iter().zip(&self.at) {
            if w == 0.0 {
                continue;
            }
            let (ev, v, at) = if a & GHOST == 0 {
                (view.ev, view.v, a as usize)
            } else {
                (view.gev, view.gv, (a & !GHOST) as usize)
            };
            let row = at - i;
            let mut s = ev[at];
            for &(j, p) in rest {
                s -= p * v[row + j as usize];
            }
            inner += w * s;
        }
        // `d` is stored negated in a partial record.
        self.c + inner + self.d * own
    }
}

impl GaussSeidelPlan {
    /// The record of `(x_k, w_i)` under control `u` (`k` a node of the block being solved,
    /// `layer` the blocking axis' stride and number of points, `None` if the whole grid is
    /// one block), from the expectations of `view` at the finished blocks' nodes.
    pub(super) fn compile(
        &self,
        k: usize,
        i: usize,
        u: usize,
        delta: f64,
        view: &View<'_>,
        layer: Option<(usize, usize)>,
    ) -> EvalRecord {
        let nw = self.n_w;
        let e = (k * nw + i) * self.m + u;
        let r = self.reward[e];
        let mk = self.mask[e];
        let mut rec = EvalRecord {
            c: r,
            at: [0; SLOTS],
            ..EvalRecord::default()
        };
        if mk == NONE {
            return rec;
        }
        // A partial mask: the admitted `(j, p_ij)`, and `p_ii` if `w_i` is among them.
        let partial = (mk != FULL).then(|| (mk - 2) as usize);
        if let Some(pm) = partial
            && self.partial_rest[pm].len() > self.partial[pm].len()
        {
            return EvalRecord::FALLBACK;
        }
        let p_self = partial.map_or(self.p_self[i], |pm| self.partial_self[pm]);
        let index = |node: usize| layer.map_or(0, |(stride, size)| (node / stride) % size);
        let here = index(k);
        let mut below = 0.0;
        let mut self_w = 0.0;
        let mut used = 0;
        let mut ok = true;
        self.for_corners_at(e, |c, w| {
            if c == k {
                self_w = w * p_self;
            }
            if index(c) != here {
                below += w * match partial {
                    None => view.ev(c, i),
                    Some(pm) => {
                        let vc = view.v_row(c);
                        let mut s = 0.0;
                        for &(j, p) in &self.partial[pm] {
                            s += p * vc[j as usize];
                        }
                        s
                    }
                };
            } else if let Some(at) = view.ev_index(c, i).filter(|_| used < SLOTS) {
                rec.w[used] = w;
                rec.at[used] = at;
                used += 1;
            } else {
                ok = false;
            }
        });
        if !ok {
            return EvalRecord::FALLBACK;
        }
        let a = delta * self_w;
        let scale = if self_w > 0.0 && a < 1.0 {
            rec.d = a / (1.0 - a);
            1.0 / (1.0 - a)
        } else {
            1.0
        };
        rec.c = (r + delta * below) * scale;
        for w in &mut rec.w[..used] {
            *w *= delta * scale;
        }
        if partial.is_some() {
            // The mark of a partial record (see [`EvalRecord`]): `d` negated, sign bit set.
            rec.d = -rec.d;
        }
        rec
    }

    /// Compiles the records of every admissible state of `nodes` (a block's nodes of `part`
    /// in forward order: the record of `nodes[t]` and `w_i` goes to `rec[t * n_w + i]`) for
    /// the controls of `pol` (the part's policy, node-major).
    pub(super) fn compile_all(
        &self,
        nodes: &[u32],
        delta: f64,
        part: &Part<'_>,
        pol: &[u32],
        rec: &mut [EvalRecord],
    ) {
        let nw = self.n_w;
        let layer = self.layer_of();
        let view = part.view();
        for (t, &k) in nodes.iter().enumerate() {
            let k = k as usize;
            let kl = (k - part.lo) * nw;
            for i in 0..nw {
                if self.state_ok[k * nw + i] {
                    let u = pol[kl + i] as usize;
                    rec[t * nw + i] = self.compile(k, i, u, delta, &view, layer);
                }
            }
        }
    }
}

impl View<'_> {
    /// Where `EV_i(node)` lies: an index into the own expectations, or into the ghost ones
    /// marked with [`GHOST`]; `None` if it lies in neither (or the index does not fit).
    fn ev_index(&self, node: usize, i: usize) -> Option<u32> {
        let (at, ghost) = if node.wrapping_sub(self.lo) < self.len {
            ((node - self.lo) * self.nw + i, 0)
        } else if node >= self.glo && (node - self.glo) * self.nw + i < self.gev.len() {
            ((node - self.glo) * self.nw + i, GHOST)
        } else {
            return None;
        };
        u32::try_from(at)
            .ok()
            .filter(|&a| a < GHOST && a | ghost < FALLBACK)
            .map(|a| a | ghost)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::grid::Interpolation;
    use crate::test_problems::Synthetic;

    /// Every compiled record of every control gives the plan's backup (up to rounding) in
    /// every block, and states that need the generic path say so.
    #[test]
    fn records_give_the_plans_backup() {
        let p = Synthetic::new([4, 5, 6], 3, 2, 3, 17).unwrap();
        let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
        let plan = GaussSeidelPlan::new(&p, &g, &c, Interpolation::Linear).unwrap();
        let (n, nw) = (plan.n, plan.n_w);
        let layer = plan.layer_of();
        assert!(layer.is_some());
        let v: Vec<f64> = (0..n * nw)
            .map(|s| {
                if plan.state_ok[s] {
                    1.0 + (s % 7) as f64
                } else {
                    0.0
                }
            })
            .collect();
        let mut ev = vec![0.0; v.len()];
        let all: Vec<u32> = (0..n as u32).collect();
        plan.resum_at(&all, &v, &mut ev, 0);
        let view = View::whole(nw, &v, &ev);
        let (mut compiled, mut partial, mut generic) = (0, 0, 0);
        for blk in &plan.blocks {
            for &k in &blk.order[0] {
                let k = k as usize;
                for i in (0..nw).filter(|&i| plan.state_ok[k * nw + i]) {
                    for u in 0..plan.m {
                        let rec = plan.compile(k, i, u, 0.97, &view, layer);
                        assert!(rec.is_compiled());
                        let q = plan.q(k, i, u, 0.97, &view);
                        let mk = plan.mask[(k * nw + i) * plan.m + u];
                        match rec.value(&ev, &[], v[k * nw + i]) {
                            Some(x) => {
                                compiled += 1;
                                assert!((x - q).abs() <= 1e-12 * q.abs().max(1.0), "{x} {q}");
                            }
                            None if rec.is_partial() => {
                                // The full expectation less the left-out terms.
                                partial += 1;
                                assert!(mk >= 2);
                                let rest = &plan.partial_rest[(mk - 2) as usize];
                                let x = rec.partial_value(rest, i, &view, v[k * nw + i]);
                                assert!((x - q).abs() <= 1e-12 * q.abs().max(1.0), "{x} {q}");
                            }
                            None => {
                                generic += 1;
                                assert!(mk >= 2);
                            }
                        }
                    }
                }
            }
        }
        assert!(
            compiled > 0 && partial > 0,
            "{compiled} {partial} {generic}"
        );
    }

    /// Indices into the ghost expectations are marked, and nodes in neither slice have none.
    #[test]
    fn ev_index_of_own_and_ghost_nodes() {
        let (v, ev) = (vec![0.0; 6], vec![0.0; 6]);
        let (gv, gev) = (vec![0.0; 4], vec![0.0; 4]);
        // Own nodes 3..6, ghost nodes 1..3, two disturbances.
        let view = View {
            nw: 2,
            lo: 3,
            len: 3,
            v: &v,
            ev: &ev,
            glo: 1,
            gv: &gv,
            gev: &gev,
        };
        assert_eq!(view.ev_index(4, 1), Some(3));
        assert_eq!(view.ev_index(2, 1), Some(3 | GHOST));
        assert_eq!(view.ev_index(0, 0), None);
        assert_eq!(view.ev_index(6, 0), None);
        assert!(!EvalRecord::default().is_compiled());
        assert!(EvalRecord::FALLBACK.is_compiled());
        assert_eq!(EvalRecord::FALLBACK.value(&ev, &gev, 1.0), None);
    }
}
