//! The layer driver shared by Gauss-Seidel and policy iteration: the blocks (layers) one after
//! the other, each from an extrapolated start, with passes until the stopping rule holds;
//! Lyusternik extrapolation of the slow mode (value iteration) or improvement and evaluation
//! passes with Anderson mixing (policy iteration); the helper thread when the split runs on
//! two threads.

use super::anderson::Anderson;
use super::helper::{Helper, Job, Mailbox, SetOnDrop, serve};
use super::parts::{PartBuf, Parts, PassKind, PassSpec, Step, Work};
use super::plan::GaussSeidelPlan;
use crate::{Error, Result};
use std::sync::atomic::AtomicBool;

/// The settings of [`GaussSeidelPlan::solve_layers`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct LayerSettings {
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
pub(crate) struct Improvement<'p> {
    /// The current policy, node-major.
    pub policy: &'p mut [u32],
    /// Tolerance of an evaluation given the change of the improvement pass before it and
    /// `epsilon`.
    pub tolerance: &'p dyn Fn(f64, f64) -> f64,
    /// Improvement passes done.
    pub improvements: usize,
    /// Acceleration of the evaluations.
    pub anderson: Anderson,
    /// Evaluate `policy` only (each block to `epsilon`), never improve it.
    pub fixed: bool,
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

/// The error of a solve whose helper thread stopped before `pass`.
pub(super) fn helper_stopped_at(pass: usize) -> Error {
    Error::WorkerStopped { pass }
}

impl GaussSeidelPlan {
    /// The layer-by-layer solve shared by Gauss-Seidel (`pi = None`: every pass a max backup)
    /// and modified policy iteration (`pi`: improvement passes, each followed by evaluation
    /// passes of the improved policy until their change is `<= tolerance(change of the
    /// improvement)`; a block ends when an improvement pass changes no value by more than
    /// `epsilon`). `v` is node-major and updated in place; `guess`: start each layer from the
    /// layers below. With the split ([`Self::set_layer_split`]) and `threads >= 2`, the second
    /// part of every pass runs on a helper thread. The outcome's `value` is empty.
    pub(crate) fn solve_layers(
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
                serve(self, &to_helper, &from_helper, &stop);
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
    pub(super) fn solve_layers_with(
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
}
