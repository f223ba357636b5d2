//! The layer driver shared by Gauss-Seidel and policy iteration: the blocks (layers) one after
//! the other, each from an extrapolated start, with passes until the stopping rule holds;
//! Lyusternik extrapolation of the slow mode (value iteration) or improvement and evaluation
//! passes with Anderson mixing (policy iteration); the helper thread when the split runs on
//! two threads.

use super::anderson::Anderson;
use super::helper::{Helper, Job, Mailbox, Pace, SetOnDrop, serve};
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

/// The stopping and extrapolation state of the block being solved: set afresh when a block
/// starts, and saved by a checkpoint taken inside a block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BlockState {
    /// Lyusternik extrapolation: the change of the previous pair of passes.
    pub prev_change: Option<f64>,
    /// Lyusternik extrapolation: the ratio of the last two changes of pairs.
    pub prev_ratio: Option<f64>,
    /// The smallest change of a pair so far in the block.
    pub best_change: f64,
    /// Extrapolations since `best_change` last fell.
    pub since_best: usize,
    /// Whether extrapolation is still on in this block.
    pub extrapolate: bool,
    /// The rounding floor of the stopping rule (0 until the block stalls).
    pub floor: f64,
    /// The smallest change of a pass so far in the block.
    pub least_res: f64,
    /// Passes since `least_res` last fell.
    pub since_least: usize,
}

impl BlockState {
    /// Rounding floor of the stopping rule (see [`GaussSeidelPlan::rounding_floor`], which
    /// `measure` computes): 0 (the rule is `epsilon`) until the block stalls (no pass with a
    /// new smallest change `res` for `STALL_PASSES` passes), then the rounding noise of the
    /// block's backups, re-measured at each stall. Blocks that converge normally never use
    /// it.
    fn track_floor(&mut self, res: f64, measure: impl FnOnce() -> f64) {
        const STALL_PASSES: usize = 256;
        if res < self.least_res {
            self.least_res = res;
            self.since_least = 0;
        } else {
            self.since_least += 1;
            if self.since_least >= STALL_PASSES {
                self.floor = measure();
                self.since_least = 0;
            }
        }
    }

    /// The state at the start of a block (`extrapolate`: the plan's setting).
    fn new(extrapolate: bool) -> Self {
        Self {
            prev_change: None,
            prev_ratio: None,
            best_change: f64::INFINITY,
            since_best: 0,
            extrapolate,
            floor: 0.0,
            least_res: f64::INFINITY,
            since_least: 0,
        }
    }
}

/// A layered solve stopped between two passes at a point from which it goes on to the same
/// result, bit for bit: with the node-major values and policy, what a checkpoint holds (see
/// [`Checkpoints`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LayerState {
    /// The block being solved.
    pub block: usize,
    /// The largest change of every pass so far.
    pub residuals: Vec<f64>,
    /// Nodes visited so far.
    pub work: usize,
    /// Improvement passes so far (policy iteration).
    pub improvements: usize,
    /// The block's stopping and extrapolation state.
    pub at: BlockState,
    /// The direction of the next pass (0 forward).
    pub dir: usize,
    /// Whether the next pass re-sums the expectations before it.
    pub dirty: bool,
}

/// What [`Checkpoints::save`] receives: the state, the node-major values, their expectations
/// (kept up to date incrementally within a block, so saved as they are) and, for policy
/// iteration, the node-major policy.
pub(crate) type SaveCheckpoint<'a> =
    &'a mut dyn FnMut(&LayerState, &[f64], &[f64], Option<&[u32]>) -> Result<()>;

/// Checkpoints of a layered solve: the state it resumes from, and how often it saves one.
///
/// A checkpoint is taken only between passes where the rest of the state is small or
/// rebuilt by the next pass: for Gauss-Seidel before a forward pass (the Lyusternik
/// extrapolation then needs no snapshot of the pair before), for policy iteration before an
/// improvement pass, which starts the Anderson history afresh and recompiles the evaluation
/// records (the same records: they depend on the control and the finished blocks only). The
/// first such point after every `every` passes saves one; between improvements an
/// evaluation can run for many more passes. Evaluations of a fixed policy take none.
pub(crate) struct Checkpoints<'a> {
    /// Where the solve resumes (`None`: from the start), with the checkpoint's expectations;
    /// the values and the policy given to the solve are the checkpoint's.
    pub resume: Option<(LayerState, Vec<f64>)>,
    /// Passes between checkpoints (0: none).
    pub every: usize,
    /// Writes a checkpoint.
    pub save: Option<SaveCheckpoint<'a>>,
}

impl Checkpoints<'_> {
    /// From the start, without checkpoints.
    pub(crate) fn none() -> Self {
        Self {
            resume: None,
            every: 0,
            save: None,
        }
    }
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
    /// part of every pass runs on a helper thread. `ckpt`: where to resume and when to save
    /// checkpoints. The outcome's `value` is empty.
    pub(crate) fn solve_layers(
        &self,
        settings: LayerSettings,
        v: &mut [f64],
        pi: Option<&mut Improvement<'_>>,
        on_pass: impl FnMut(usize, f64),
        ckpt: Checkpoints<'_>,
    ) -> Result<GaussSeidelOutcome> {
        if !(self.layer_split() && settings.threads >= 2) {
            return self.solve_layers_with(settings, v, pi, None, on_pass, ckpt);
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
                pace: Pace::default(),
            };
            self.solve_layers_with(settings, v, pi, Some(&helper), on_pass, ckpt)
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
        on_pass: impl FnMut(usize, f64),
        mut ckpt: Checkpoints<'_>,
    ) -> Result<GaussSeidelOutcome> {
        let mut parts = Parts::new(self, v, pi.as_deref().map(|p| &*p.policy));
        let resume = ckpt.resume.take().map(|(state, ev)| {
            parts.set_ev(&ev);
            state
        });
        if let (Some(state), Some(imp)) = (&resume, pi.as_deref_mut()) {
            imp.improvements = state.improvements;
        }
        let (first, residuals, work) = resume.as_ref().map_or((0, Vec::new(), 0), |s| {
            (s.block, s.residuals.clone(), s.work)
        });
        let mut run = Run {
            plan: self,
            settings,
            helper,
            on_pass,
            saved: residuals.len(),
            residuals,
            work,
            ckpt,
        };
        let mut converged = true;
        for bi in first..self.blocks.len() {
            let resumed = resume.as_ref().filter(|s| s.block == bi);
            if !run.block(bi, &mut parts, pi.as_deref_mut(), resumed)? {
                converged = false;
                break;
            }
            parts.resum_block(self, &self.blocks[bi]);
        }
        parts.write_back(v, pi.map(|p| &mut *p.policy));
        Ok(GaussSeidelOutcome {
            value: Vec::new(),
            residuals: run.residuals,
            sweeps: run.work as f64 / self.n as f64,
            converged,
        })
    }
}

/// The passes of a layered solve: the plan and settings, the history so far and the
/// checkpoints.
struct Run<'r, 'h, 'c, F> {
    plan: &'r GaussSeidelPlan,
    settings: LayerSettings,
    helper: Option<&'r Helper<'h>>,
    on_pass: F,
    residuals: Vec<f64>,
    work: usize,
    /// Passes at the last checkpoint (or at the start).
    saved: usize,
    ckpt: Checkpoints<'c>,
}

impl<F: FnMut(usize, f64)> Run<'_, '_, '_, F> {
    /// Solves block `bi` (from `resumed` if the solve resumes inside it, else from its
    /// start); false if the cap on passes ended it first.
    fn block(
        &mut self,
        bi: usize,
        parts: &mut Parts,
        mut pi: Option<&mut Improvement<'_>>,
        resumed: Option<&LayerState>,
    ) -> Result<bool> {
        let plan = self.plan;
        let LayerSettings {
            delta,
            epsilon,
            max_passes,
            ..
        } = self.settings;
        let blk = &plan.blocks[bi];
        let b = &blk.order;
        let mut st = resumed.map_or_else(|| BlockState::new(plan.extrapolate), |s| s.at);
        let mut dir = resumed.map_or(0, |s| s.dir);
        // Policy iteration: whether the next pass improves the policy, and the tolerance
        // of the current evaluation.
        let mut improving = pi.as_ref().is_some_and(|p| !p.fixed);
        let mut tolerance = epsilon;
        if resumed.is_none() {
            self.start_block(bi, parts, pi.as_deref_mut())?;
        } else {
            parts.copy_ghosts(&blk.below, true);
        }
        let mut snap: Vec<f64> = Vec::new();
        let mut delta_v: Vec<f64> = Vec::new();
        // Values changed outside a pass since the expectations were last summed.
        let mut dirty = resumed.is_none_or(|s| s.dirty);
        // No evaluation records for this block yet.
        let mut uncompiled = true;
        gather(b, parts, &mut snap);
        loop {
            let safe = match pi.as_deref() {
                None => dir == 0,
                Some(p) => !p.fixed && improving,
            };
            if safe {
                self.checkpoint(bi, parts, pi.as_deref(), (st, dir, dirty))?;
            }
            if self.residuals.len() >= max_passes {
                return Ok(false);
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
                anderson: kind.anderson_step(dir).filter(|_| plan.extrapolate),
            };
            dirty = false;
            uncompiled &= kind == PassKind::Max;
            let res = self.on_parts(bi, Work::Pass(spec), parts, self.residuals.len() + 1)?;
            self.work += b[dir].len();
            self.residuals.push(res);
            (self.on_pass)(self.residuals.len(), res);
            if !res.is_finite() {
                return Err(Error::Numerical {
                    iteration: self.residuals.len(),
                    reason: "a value is not finite (check the problem's step and reward)".into(),
                });
            }
            dir = 1 - dir;
            st.track_floor(res, || plan.rounding_floor(blk, parts, delta));
            let epsilon = epsilon.max(st.floor);
            if let Some(imp) = pi.as_deref_mut() {
                if improving {
                    if res <= epsilon {
                        return Ok(true);
                    }
                    // Evaluate the improved policy (a new linear iteration: restart the
                    // extrapolation's history).
                    improving = false;
                    tolerance = (imp.tolerance)(res, epsilon);
                    // (The parts started their share after the pass.)
                    imp.anderson.reset();
                    continue;
                }
                if res <= tolerance.max(st.floor) {
                    if imp.fixed {
                        return Ok(true);
                    }
                    improving = true;
                    continue;
                }
                if dir == 0 && plan.extrapolate {
                    self.anderson_mix(bi, parts, imp)?;
                    dirty = true;
                }
                continue;
            } else if res <= epsilon {
                return Ok(true);
            }
            if dir == 1 || !st.extrapolate {
                continue;
            }
            dirty |= plan.lyusternik(b, parts, &mut st, &snap, &mut delta_v);
            gather(b, parts, &mut snap);
        }
    }

    /// After a forward + backward pair of an evaluation: Anderson mixing, the vector work in
    /// the parts (which measured after the pass).
    fn anderson_mix(&self, bi: usize, parts: &mut Parts, imp: &mut Improvement<'_>) -> Result<()> {
        let mut sums = parts.bufs[0].anderson.dots.clone();
        for buf in &parts.bufs[1..] {
            for (s, &x) in sums.iter_mut().zip(&buf.anderson.dots) {
                *s += x;
            }
        }
        let mix = imp.anderson.decide(&sums);
        self.on_parts(
            bi,
            Work::Anderson(Step::Mix(mix)),
            parts,
            self.residuals.len(),
        )?;
        Ok(())
    }

    /// The start of block `bi`: its initial guess, the ghost copies of the finished blocks
    /// it reads, and for the evaluation of a fixed policy the start of the Anderson history.
    fn start_block(
        &mut self,
        bi: usize,
        parts: &mut Parts,
        pi: Option<&mut Improvement<'_>>,
    ) -> Result<()> {
        let plan = self.plan;
        let blk = &plan.blocks[bi];
        if self.settings.guess && plan.guess && bi >= 1 {
            plan.guess_block(bi, parts);
        }
        parts.copy_ghosts(&blk.below, true);
        if let Some(imp) = pi
            && imp.fixed
            && plan.extrapolate
        {
            imp.anderson.reset();
            self.on_parts(bi, Work::Anderson(Step::Start), parts, self.residuals.len())?;
        }
        Ok(())
    }

    /// [`GaussSeidelPlan::on_parts`], a stopped helper reported as stopped before `pass`.
    fn on_parts(&self, bi: usize, work: Work, parts: &mut Parts, pass: usize) -> Result<f64> {
        self.plan
            .on_parts(bi, work, parts, self.helper)
            .ok_or_else(|| helper_stopped_at(pass))
    }

    /// Saves a checkpoint at this safe point of block `bi` if one is due.
    fn checkpoint(
        &mut self,
        bi: usize,
        parts: &Parts,
        pi: Option<&Improvement<'_>>,
        (at, dir, dirty): (BlockState, usize, bool),
    ) -> Result<()> {
        let passes = self.residuals.len();
        let every = self.ckpt.every;
        let Some(save) = self.ckpt.save.as_mut() else {
            return Ok(());
        };
        if every == 0 || passes < self.saved + every {
            return Ok(());
        }
        let (n, nw) = (self.plan.n, self.plan.n_w);
        let mut v = vec![0.0; n * nw];
        let mut ev = vec![0.0; n * nw];
        let mut policy = pi.map(|_| vec![0u32; n * nw]);
        parts.copy_to(&mut v, policy.as_deref_mut());
        parts.copy_ev_to(&mut ev);
        let state = LayerState {
            block: bi,
            residuals: self.residuals.clone(),
            work: self.work,
            improvements: pi.map_or(0, |p| p.improvements),
            at,
            dir,
            dirty,
        };
        save(&state, &v, &ev, policy.as_deref())?;
        self.saved = passes;
        Ok(())
    }
}

/// The values of a block's nodes `b[0]` one after the other, into `out`.
fn gather(b: &[Vec<u32>; 2], parts: &Parts, out: &mut Vec<f64>) {
    out.clear();
    for &k in &b[0] {
        out.extend_from_slice(parts.row(k as usize));
    }
}

impl GaussSeidelPlan {
    /// Initial guess of block `bi`: linear extrapolation from the two blocks visited before
    /// it (a copy of one after the first). Soundness does not depend on it: the bounds are
    /// certified afterwards.
    fn guess_block(&self, bi: usize, parts: &mut Parts) {
        let Some(a) = self.block_axis() else {
            return;
        };
        let nw = self.n_w;
        let st = self.strides[a] as isize * self.monotone[a] as isize;
        for &k in &self.blocks[bi].order[0] {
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

    /// After a forward + backward pair of Gauss-Seidel passes: Lyusternik extrapolation when
    /// the change shrinks by a steady ratio rho (one dominant slow mode), the remaining
    /// error being about `change * rho / (1 - rho)`. `snap` holds the block's values before
    /// the pair; `delta_v` is scratch. Returns whether the values were changed.
    ///
    /// Safeguard: the max over controls is not a linear iteration, and a spurious "steady"
    /// ratio can make the extrapolations cycle without progress. After `STALL`
    /// extrapolations without a new smallest change of a pair, extrapolation stops for the
    /// rest of the block (plain Gauss-Seidel passes then converge).
    fn lyusternik(
        &self,
        b: &[Vec<u32>; 2],
        parts: &mut Parts,
        st: &mut BlockState,
        snap: &[f64],
        delta_v: &mut Vec<f64>,
    ) -> bool {
        const STALL: usize = 8;
        let nw = self.n_w;
        gather(b, parts, delta_v);
        let mut change: f64 = 0.0;
        for (dv, &old) in delta_v.iter_mut().zip(snap) {
            *dv -= old;
            change = change.max(dv.abs());
        }
        if change < st.best_change {
            st.best_change = change;
            st.since_best = 0;
        } else if st.since_best >= STALL {
            st.extrapolate = false;
        }
        let ratio = st.prev_change.map(|p| change / p);
        let steady = match (ratio, st.prev_ratio) {
            (Some(r), Some(q)) => r > 0.5 && r < 0.9999 && (r - q).abs() <= 0.01 * r,
            _ => false,
        };
        if !steady {
            st.prev_change = Some(change);
            st.prev_ratio = ratio;
            return false;
        }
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
        st.prev_change = None;
        st.prev_ratio = None;
        st.since_best += 1;
        true
    }
}
