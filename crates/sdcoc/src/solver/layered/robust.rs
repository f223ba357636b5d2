//! The robust backup on the layered plan, and robust modified policy iteration layer by layer
//! (the kernel of [`crate::robust::solve_policy_iteration`]).
//!
//! The plan is a [`GaussSeidelPlan`] built over the *candidates* of every row (a chain whose
//! row `i` holds the candidates `C_i` of the robust set, any masses): it then holds, per
//! `(x_k, w_i, u)`, the reward, the successor's cell and local coordinates, and which
//! candidates are admissible there, node-major, and the blocks (layers of the monotone axis)
//! in drift order. The robust backup of a triple enumerates the successor's stencil nodes once,
//! interpolates each candidate's value from the node-major values (the candidates of a node
//! are adjacent in memory), and takes the greedy worst case over the row's L1 ball
//! ([`crate::robust`]); the state's own weight `s = q_ii c_k` (the worst row's mass on `w_i`
//! times the stencil weight of node `k`) is removed by the same Newton step as the nominal
//! layered methods, `Q = (r + delta (E - s V)) / (1 - delta s)`.
//!
//! The solve is robust modified policy iteration (Kaufman and Schaefer, INFORMS Journal on
//! Computing 25(3), 2013): per layer, an improvement pass (the robust max backup in place,
//! recording the maximizing control) and then evaluation passes of that policy, each the
//! robust backup of the one chosen control (the worst case re-taken at every pass: the
//! evaluation operator of the fixed policy is itself a min over the rectangular set, so the
//! iteration keeps the monotonicity of the robust operator and converges from below), until a
//! pass changes no value by more than `max(theta * change of the improvement, epsilon / 2)`.
//! No extrapolation: Lyusternik extrapolation of the evaluations' slow mode (as the nominal
//! layered methods do) was tried and diverged on the sUAV chains at `delta = 1` (the robust
//! evaluation is only piecewise affine, and a steady ratio near 1 multiplied an overshoot by
//! up to 199 every pair).
//! A layer ends when an improvement pass changes no value by more than `epsilon`; its
//! successors lie in it and in the layers before (linear interpolation, monotone axis), so
//! finished layers are never visited again. Directions alternate between passes. The passes
//! are sequential (Gauss-Seidel in the layer's order), so the result does not depend on the
//! number of threads.

use super::anderson::{Anderson, AndersonPart};
use super::plan::{FULL, GaussSeidelPlan, NONE};
use crate::robust::{UncertainChain, worst_in};
use crate::{Error, Result};

/// `theta` of the evaluations (as [`super::policy_iteration::EVALUATION_FRACTION`]).
const THETA: f64 = super::policy_iteration::EVALUATION_FRACTION;

/// Evaluation passes at most after one improvement (a policy whose evaluation does not
/// settle is improved again).
const MAX_EVALUATIONS: usize = 50;

/// The robust sets on a plan built over the rows' candidates.
pub(crate) struct RobustLayered<'a> {
    plan: &'a GaussSeidelPlan,
    /// Per row: `(j, p_ij)` of each candidate, in the order of the plan's row.
    cand: Vec<Vec<(u32, f64)>>,
    /// Per row: the index of `j = i` among its candidates (`u32::MAX` if none).
    own: Vec<u32>,
    radius: Vec<f64>,
    /// Per row: `(lo, hi)` per candidate (the order of `cand`) where the row's set is a box
    /// (empty: the L1 ball of `radius`).
    bounds: Vec<Vec<(f64, f64)>>,
    /// Per partial mask (`mask - 2`): the admitted candidates' indices, increasing.
    partial: Vec<Vec<u32>>,
    delta: f64,
}

/// What a robust layered solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RobustOutcome {
    /// Passes (improvements and evaluations).
    pub passes: usize,
    /// Improvement passes.
    pub improvements: usize,
    /// Work in full-grid sweep equivalents (an evaluation pass counted as one control's
    /// share of a pass).
    pub sweeps: f64,
    /// Whether every layer met the stopping rule within the cap.
    pub converged: bool,
}

impl<'a> RobustLayered<'a> {
    /// The sets on `plan` (built over the candidates): row `i`'s nominal masses `nominal(i)`
    /// (each successor among the plan's row) and its radius.
    pub(crate) fn new(
        plan: &'a GaussSeidelPlan,
        nominal: impl Fn(usize) -> Vec<(usize, f64)>,
        radius: Vec<f64>,
        delta: f64,
    ) -> Self {
        let nw = plan.n_w;
        let cand: Vec<Vec<(u32, f64)>> = (0..nw)
            .map(|i| {
                let row = nominal(i);
                plan.rows[i]
                    .iter()
                    .map(|&(j, _)| {
                        let p: f64 = row.iter().filter(|e| e.0 == j as usize).map(|e| e.1).sum();
                        (j, p)
                    })
                    .collect()
            })
            .collect();
        let own = cand
            .iter()
            .enumerate()
            .map(|(i, c)| {
                c.iter()
                    .position(|e| e.0 as usize == i)
                    .map_or(u32::MAX, |x| x as u32)
            })
            .collect();
        // The row of each partial mask, from the first triple that uses it.
        let mut partial = vec![Vec::new(); plan.partial.len()];
        let mut seen = vec![false; plan.partial.len()];
        for (e, &mk) in plan.mask.iter().enumerate() {
            if mk > FULL && !seen[(mk - 2) as usize] {
                let id = (mk - 2) as usize;
                seen[id] = true;
                let i = (e / plan.m) % nw;
                let mut idx: Vec<u32> = plan.partial[id]
                    .iter()
                    .filter_map(|&(j, _)| cand[i].iter().position(|c| c.0 == j))
                    .map(|x| x as u32)
                    .collect();
                idx.sort_unstable();
                partial[id] = idx;
            }
        }
        Self {
            plan,
            bounds: vec![Vec::new(); cand.len()],
            cand,
            own,
            radius,
            partial,
            delta,
        }
    }

    /// The boxes of `chain`'s rows where its sets are boxes (each row's masses must be
    /// `chain`'s estimate; rows with an L1 ball keep their radius).
    pub(crate) fn with_boxes_of(mut self, chain: &UncertainChain) -> Self {
        self.bounds = (0..self.cand.len())
            .map(|i| chain.intervals_in(i, self.cand[i].iter().map(|e| e.0 as usize)))
            .collect();
        self
    }

    /// The robust backup of `(x_k, w_i, u)` from the node-major values `v` (the state's own
    /// weight removed, see the module documentation).
    #[inline]
    fn backup(&self, k: usize, i: usize, u: usize, v: &[f64], buf: &mut Buffers) -> f64 {
        let p = self.plan;
        let nw = p.n_w;
        let e = (k * nw + i) * p.m + u;
        let r = p.reward[e];
        let mk = p.mask[e];
        if mk == NONE {
            return r;
        }
        buf.corners.clear();
        let mut wk = 0.0;
        p.for_corners_at(e, |c, w| {
            if c == k {
                wk = w;
            }
            buf.corners.push((c * nw, w));
        });
        let adm: Option<&[u32]> = (mk != FULL).then(|| &self.partial[(mk - 2) as usize][..]);
        buf.items.clear();
        let mut a = 0;
        let mut own_admitted = false;
        for (c, &(j, pj)) in self.cand[i].iter().enumerate() {
            let admitted = match adm {
                None => true,
                Some(list) if list.get(a) == Some(&(c as u32)) => {
                    a += 1;
                    true
                }
                Some(_) => false,
            };
            let val = if admitted {
                if c as u32 == self.own[i] {
                    own_admitted = true;
                }
                let j = j as usize;
                buf.corners.iter().map(|&(at, w)| w * v[at + j]).sum()
            } else {
                0.0
            };
            buf.items.push((val, pj, c as u32));
        }
        let exact = buf.exact && own_admitted && wk > 0.0;
        if exact {
            buf.base.clone_from(&buf.items);
        }
        let (ex, q_own) = worst_in(&mut buf.items, self.radius[i], &self.bounds[i], self.own[i]);
        let d = self.delta;
        let s = if own_admitted { q_own * wk } else { 0.0 };
        let old = v[k * nw + i];
        let newton = |ex: f64, s: f64, x: f64| {
            if s > 0.0 && d * s < 1.0 {
                (r + d * (ex - s * x)) / (1.0 - d * s)
            } else {
                r + d * ex
            }
        };
        let mut x = newton(ex, s, old);
        if exact {
            // The state's own equation `x = r + delta min_q E(x)` solved to round-off: its
            // right side is concave and piecewise affine in `x` (slope `delta q_own w_k < 1`),
            // so Newton's steps from the first on approach the root from above and end on
            // the root's piece.
            let own = self.own[i];
            for _ in 0..EXACT_STEPS {
                buf.items.clear();
                buf.items.extend(buf.base.iter().map(|&(val, pj, c)| {
                    if c == own {
                        (val + wk * (x - old), pj, c)
                    } else {
                        (val, pj, c)
                    }
                }));
                let (ex, q_own) = worst_in(&mut buf.items, self.radius[i], &self.bounds[i], own);
                let next = newton(ex, q_own * wk, x);
                let done = (next - x).abs() <= 1e-13 * x.abs().max(1.0);
                x = next;
                if done {
                    break;
                }
            }
        }
        x
    }

    /// One in-place pass over `nodes`: the max backup recording the policy (`improve`), or
    /// the backup of the policy's control. Returns the largest change (NaN if a value is
    /// not finite).
    fn pass(
        &self,
        nodes: &[u32],
        v: &mut [f64],
        policy: &mut [u32],
        improve: bool,
        buf: &mut Buffers,
    ) -> f64 {
        let p = self.plan;
        let (nw, m) = (p.n_w, p.m);
        let mut change: f64 = 0.0;
        for &k in nodes {
            let k = k as usize;
            for i in 0..nw {
                let s = k * nw + i;
                if !p.state_ok[s] {
                    continue;
                }
                let old = v[s];
                let new = if improve {
                    let mut best = f64::NEG_INFINITY;
                    let mut bu = 0;
                    for u in 0..m {
                        let q = self.backup(k, i, u, v, buf);
                        if q > best {
                            best = q;
                            bu = u;
                        }
                    }
                    policy[s] = bu as u32;
                    best
                } else {
                    self.backup(k, i, policy[s] as usize, v, buf)
                };
                if !new.is_finite() {
                    return f64::NAN;
                }
                v[s] = new;
                change = change.max((new - old).abs());
            }
        }
        change
    }

    /// Robust modified policy iteration on the node-major value `v` (updated in place), layer
    /// by layer until an improvement pass changes no value by more than `epsilon`, at most
    /// `max_sweeps` sweep equivalents in all. `on_pass(pass, change)` after each pass.
    pub(crate) fn solve(
        &self,
        v: &mut [f64],
        epsilon: f64,
        max_sweeps: f64,
        mut on_pass: impl FnMut(usize, f64),
    ) -> Result<RobustOutcome> {
        let p = self.plan;
        let mut policy = vec![0u32; v.len()];
        // Each state's own equation solved exactly (as the evaluation does): one Newton step
        // from the old value can overshoot where the worst case changes pieces, by a factor
        // up to `1 / (1 - delta s)` for a state's own weight `s` near 1 (a persistent row, a
        // successor at its own node). On the small sUAV grid this took the solves from 98-124
        // to 75-84 sweep equivalents (docs/robustness.md).
        let mut buf = Buffers {
            exact: true,
            ..Buffers::default()
        };
        let mut out = RobustOutcome {
            passes: 0,
            improvements: 0,
            sweeps: 0.0,
            converged: true,
        };
        let mut anderson = Anderson::default();
        let mut part = AndersonPart::default();
        let nw = p.n_w;
        // The layer's states, in a fixed order (the mixing's vector).
        let states = |blk: &'a super::plan::Block| {
            blk.order[0].iter().flat_map(move |&k| {
                let k = k as usize;
                (0..nw).map(move |i| k * nw + i).filter(|&s| p.state_ok[s])
            })
        };
        let share = |len: usize, improve: bool| {
            len as f64 / p.n as f64 / if improve { 1.0 } else { p.m as f64 }
        };
        'blocks: for blk in &p.blocks {
            let len = blk.order[0].len();
            let mut dir = 0;
            loop {
                let ch = self.pass(&blk.order[dir], v, &mut policy, true, &mut buf);
                dir ^= 1;
                out.passes += 1;
                out.improvements += 1;
                out.sweeps += share(len, true);
                on_pass(out.passes, ch);
                if ch.is_nan() {
                    return Err(Error::Numerical {
                        iteration: out.passes,
                        reason: "a robust value is not finite".into(),
                    });
                }
                if ch <= epsilon {
                    break;
                }
                if out.sweeps >= max_sweeps {
                    out.converged = false;
                    break 'blocks;
                }
                let tol = (THETA * ch).max(0.5 * epsilon);
                // The evaluation's fixed-point map `G` is a pair of passes (one each way),
                // accelerated by Anderson mixing over the layer's values.
                anderson.reset();
                part.start(states(blk).map(|s| v[s]));
                let mut done = 0;
                while done < MAX_EVALUATIONS {
                    let mut ce = 0.0;
                    for _ in 0..2 {
                        ce = self.pass(&blk.order[dir], v, &mut policy, false, &mut buf);
                        dir ^= 1;
                        done += 1;
                        out.passes += 1;
                        out.sweeps += share(len, false);
                        on_pass(out.passes, ce);
                        if ce.is_nan() {
                            return Err(Error::Numerical {
                                iteration: out.passes,
                                reason: "a robust value is not finite".into(),
                            });
                        }
                    }
                    if ce <= tol {
                        break;
                    }
                    part.measure(states(blk).map(|s| v[s]));
                    let mix = anderson.decide(&part.dots);
                    for (s, &x) in states(blk).zip(part.apply(&mix)) {
                        v[s] = x;
                    }
                    if v.iter().any(|x| !x.is_finite()) {
                        return Err(Error::Numerical {
                            iteration: out.passes,
                            reason: "a robust value is not finite after mixing".into(),
                        });
                    }
                }
            }
        }
        Ok(out)
    }
}

impl RobustLayered<'_> {
    /// Robust evaluation of the fixed node-major `policy` (the kernel of
    /// [`crate::robust::PolicyEvaluator`]): on the node-major value `v` (updated in place),
    /// layer by layer, in-place passes of the robust backup of each state's control
    /// ([`Self::pass`] without improvement, directions alternating) until a pass changes no
    /// value by more than `epsilon`, at most `max_sweeps` sweep equivalents in all (one pass
    /// over a layer counts as one control's share of it). At radius 0 it is the nominal
    /// evaluation of the policy in the chain of the rows' masses. `policy` is not changed.
    pub(crate) fn evaluate(
        &self,
        v: &mut [f64],
        policy: &[u32],
        epsilon: f64,
        max_sweeps: f64,
    ) -> Result<RobustOutcome> {
        let p = self.plan;
        let mut pol = policy.to_vec();
        let mut buf = Buffers {
            exact: true,
            ..Buffers::default()
        };
        let mut out = RobustOutcome {
            passes: 0,
            improvements: 0,
            sweeps: 0.0,
            converged: true,
        };
        'blocks: for blk in &p.blocks {
            let len = blk.order[0].len();
            let mut dir = 0;
            loop {
                let ch = self.pass(&blk.order[dir], v, &mut pol, false, &mut buf);
                dir ^= 1;
                out.passes += 1;
                out.sweeps += len as f64 / p.n as f64 / p.m as f64;
                if ch.is_nan() {
                    return Err(Error::Numerical {
                        iteration: out.passes,
                        reason: "a policy's robust value is not finite".into(),
                    });
                }
                if ch <= epsilon {
                    break;
                }
                if out.sweeps >= max_sweeps {
                    out.converged = false;
                    break 'blocks;
                }
            }
        }
        Ok(out)
    }
}

/// Scratch of the backups.
#[derive(Default)]
struct Buffers {
    /// `(node * n_w, weight)` of the successor's stencil.
    corners: Vec<(usize, f64)>,
    /// `(value, nominal mass, candidate)` of the row.
    items: Vec<(f64, f64, u32)>,
    /// Whether a backup solves the state's own equation exactly (the evaluation of
    /// [`RobustLayered::evaluate`]), not by one Newton step.
    exact: bool,
    /// `items` before the worst case reorders them (for the exact backups).
    base: Vec<(f64, f64, u32)>,
}

/// Newton steps at most of an exact backup (the root's piece is reached in a few).
const EXACT_STEPS: usize = 30;
