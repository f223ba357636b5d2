//! The helper thread of a split solve: a one-place mailbox each way, and the dispatch of one
//! pass or step to both parts (part 1 on the helper, part 0 on the calling thread).
//!
//! A waiting thread first spins (a pass of half a layer is short, and waking a parked thread
//! costs about as much; see docs/performance.md), then parks on a condition variable with a
//! timeout, so an idle helper does not hold a core.
//!
//! The helper pays only when both threads run at once. On a machine whose cores are taken by
//! other work (a second solve, a build), every hand-over waits for a descheduled thread, so
//! [`Pace`] chooses per pass, by measured wall time, whether the two parts run on both
//! threads or one after the other on the calling thread. The parts of a pass are independent,
//! so both ways give the same numbers to the bit; only the time differs.

use super::parts::{PartBuf, Parts, PassKind, PassSpec, Work};
use super::plan::{Block, GaussSeidelPlan};
use crate::solver::fast::nan_max;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// Work of part 1 for the helper thread: the block, the work, and the part's buffers (moved
/// there and back, so that each thread owns what it writes).
pub(super) struct Job {
    pub(super) block: usize,
    pub(super) work: Work,
    pub(super) buf: PartBuf,
}

/// A one-place mailbox between the two threads of a split solve. A waiting thread first
/// spins, then parks on a condition variable (with a timeout, so that it still notices
/// `give_up`); a poisoned lock is an error ([`Poisoned`]), never a lost item.
pub(super) struct Mailbox<T> {
    full: AtomicBool,
    item: Mutex<Option<T>>,
    ready: Condvar,
}

/// The lock of a [`Mailbox`] was poisoned (a thread panicked while holding it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Poisoned;

/// Spins of [`Mailbox::take`] before it parks.
const SPINS: u32 = 1 << 14;

/// Longest park of [`Mailbox::take`] before it checks `give_up` again.
const PARK: Duration = Duration::from_millis(1);

impl<T> Default for Mailbox<T> {
    fn default() -> Self {
        Self {
            full: AtomicBool::new(false),
            item: Mutex::new(None),
            ready: Condvar::new(),
        }
    }
}

impl<T> Mailbox<T> {
    /// Leaves `x` for the other thread and wakes it if it is parked.
    pub(super) fn put(&self, x: T) -> Result<(), Poisoned> {
        {
            let mut g = self.item.lock().map_err(|_| Poisoned)?;
            *g = Some(x);
            self.full.store(true, Ordering::Release);
        }
        self.ready.notify_one();
        Ok(())
    }

    /// Waits for an item; `Ok(None)` once `give_up` is set and no item is there.
    pub(super) fn take(&self, give_up: &AtomicBool) -> Result<Option<T>, Poisoned> {
        for _ in 0..SPINS {
            if self.full.load(Ordering::Acquire) {
                return self.grab();
            }
            if give_up.load(Ordering::Acquire) {
                return Ok(None);
            }
            std::hint::spin_loop();
        }
        let mut g = self.item.lock().map_err(|_| Poisoned)?;
        loop {
            if let Some(x) = g.take() {
                self.full.store(false, Ordering::Relaxed);
                return Ok(Some(x));
            }
            if give_up.load(Ordering::Acquire) {
                return Ok(None);
            }
            g = self.ready.wait_timeout(g, PARK).map_err(|_| Poisoned)?.0;
        }
    }

    /// The item (there is one: `full` was seen set).
    fn grab(&self) -> Result<Option<T>, Poisoned> {
        let mut g = self.item.lock().map_err(|_| Poisoned)?;
        self.full.store(false, Ordering::Relaxed);
        Ok(g.take())
    }
}

/// The controller's side of the helper thread of a split solve.
pub(super) struct Helper<'a> {
    pub(super) to: &'a Mailbox<Job>,
    pub(super) from: &'a Mailbox<(f64, PartBuf)>,
    /// Set when the helper has stopped.
    pub(super) dead: &'a AtomicBool,
    /// Whether the next pass runs on both threads.
    pub(super) pace: Pace,
}

/// Passes between two probes of the other way of running the parts, at first.
const PROBE_EVERY: u32 = 64;

/// The longest interval between probes (it doubles each time a probe loses).
const PROBE_EVERY_MAX: u32 = 4096;

/// Passes of a probe; the first is not measured (it wakes a parked helper or leaves it idle).
const PROBE_PASSES: u32 = 8;

/// A probe wins when its passes took less than this fraction of the time the current way's
/// recent passes of the same shapes predict for them.
const SWITCH_BELOW: f64 = 0.8;

/// Shapes of pass told apart by [`Pace`] (see [`shape`]).
const SHAPES: usize = 32;

/// The shape of a pass, for [`Pace`]: passes of one shape cost about the same per node (the
/// kind, the direction, whether expectations are re-summed or evaluation records compiled
/// first, whether an Anderson step follows).
pub(super) fn shape(spec: &PassSpec) -> usize {
    usize::from(spec.kind == PassKind::Evaluate)
        | usize::from(spec.dir != 0) << 1
        | usize::from(spec.resum) << 2
        | usize::from(spec.compile) << 3
        | usize::from(spec.anderson.is_some()) << 4
}

/// Chooses, pass by pass, whether the two parts of a split pass run on both threads or one
/// after the other on the calling thread, by measured wall time per node: a short probe of
/// the other way every [`PROBE_EVERY`] passes is compared with what the current way's recent
/// passes of the same shapes predict for the probe's passes (an exponential mean per
/// [`shape`]: a max backup costs about as many evaluations as there are controls, and a pass
/// that compiles records or re-sums expectations costs more), backing off to
/// [`PROBE_EVERY_MAX`] while the probes lose. On an idle machine the helper wins and the
/// probes cost under 1% of the passes; with the cores shared, one thread doing both parts does
/// not wait for a descheduled partner on every pass. Only the time depends on the choice,
/// never the result.
#[derive(Debug, Default)]
pub(super) struct Pace(Cell<PaceState>);

/// The state of a [`Pace`].
#[derive(Debug, Clone, Copy)]
struct PaceState {
    serial: bool,
    /// Seconds per node of recent passes of the current way, per [`shape`]; NaN while none
    /// was measured.
    cost: [f64; SHAPES],
    /// Passes until the next probe.
    countdown: u32,
    /// The current interval between probes.
    interval: u32,
    /// Passes of the running probe still to run (0: no probe).
    probe_left: u32,
    /// The running probe's measured passes whose shape the current way has measured: their
    /// seconds, and the seconds the current way's costs predict for them.
    probe: (f64, f64),
}

impl Default for PaceState {
    fn default() -> Self {
        Self {
            serial: false,
            cost: [f64::NAN; SHAPES],
            countdown: PROBE_EVERY,
            interval: PROBE_EVERY,
            probe_left: 0,
            probe: (0.0, 0.0),
        }
    }
}

impl Pace {
    /// Whether work of this kind (`pass`: a pass, else an Anderson step) runs on both threads.
    pub(super) fn parallel(&self, pass: bool) -> bool {
        let s = self.0.get();
        let probing = pass && s.probe_left > 0;
        s.serial == probing
    }

    /// Records a pass of shape `shape` ([`shape`]) over `nodes` nodes that took `secs`.
    pub(super) fn record(&self, shape: usize, secs: f64, nodes: usize) {
        let k = shape % SHAPES;
        let nodes = nodes.max(1) as f64;
        let mut s = self.0.get();
        if s.probe_left > 0 {
            if s.probe_left < PROBE_PASSES && !s.cost[k].is_nan() {
                s.probe.0 += secs;
                s.probe.1 += s.cost[k] * nodes;
            }
            s.probe_left -= 1;
            if s.probe_left == 0 {
                s.decide();
            }
        } else {
            let per = secs / nodes;
            s.cost[k] = if s.cost[k].is_nan() {
                per
            } else {
                s.cost[k] + (per - s.cost[k]) / 8.0
            };
            s.countdown = s.countdown.saturating_sub(1);
            if s.countdown == 0 {
                s.probe_left = PROBE_PASSES;
                s.probe = (0.0, 0.0);
            }
        }
        self.0.set(s);
    }

    /// Whether the parts now run one after the other on the calling thread.
    #[cfg(test)]
    fn serial(&self) -> bool {
        self.0.get().serial
    }
}

impl PaceState {
    /// After a probe: switch if the probed way took less time than the current way predicts
    /// for the same passes.
    fn decide(&mut self) {
        let (took, predicted) = self.probe;
        let ratio = took / predicted;
        if ratio.is_finite() && ratio < SWITCH_BELOW {
            self.serial = !self.serial;
            // The new way's costs are learnt afresh.
            self.cost = [f64::NAN; SHAPES];
            self.interval = PROBE_EVERY;
        } else if ratio.is_finite() {
            self.interval = (2 * self.interval).min(PROBE_EVERY_MAX);
        }
        self.countdown = self.interval;
    }
}

/// The helper thread's loop: runs part 1 of every job from `to` and returns it on `from`,
/// until `stop` is set (or a mailbox is poisoned).
pub(super) fn serve(
    plan: &GaussSeidelPlan,
    to: &Mailbox<Job>,
    from: &Mailbox<(f64, PartBuf)>,
    stop: &AtomicBool,
) {
    while let Ok(Some(mut job)) = to.take(stop) {
        let blk = &plan.blocks[job.block];
        let r = plan.run_work(blk, 1, job.work, &mut job.buf);
        if from.put((r, job.buf)).is_err() {
            return;
        }
    }
}

/// Sets the flag when dropped (also on unwinding).
pub(super) struct SetOnDrop<'a>(pub(super) &'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

impl GaussSeidelPlan {
    /// `work` on every part of block `bi` (part 1 by `helper`, concurrently, if given); for
    /// a pass, the ghost copies of the nodes each part reads from the other are refreshed
    /// first. Returns the largest change of a pass (NaN if a value is not finite; 0 for other
    /// work), or `None` if the helper stopped.
    pub(super) fn on_parts(
        &self,
        bi: usize,
        work: Work,
        parts: &mut Parts,
        helper: Option<&Helper<'_>>,
    ) -> Option<f64> {
        let blk = &self.blocks[bi];
        let kind = match work {
            Work::Pass(spec) => {
                parts.copy_ghosts(&blk.here, false);
                Some(shape(&spec))
            }
            Work::Anderson(_) => None,
        };
        let Some(h) = helper.filter(|_| parts.bufs.len() == 2) else {
            return Some(self.run_here(blk, work, parts));
        };
        if !h.pace.parallel(kind.is_some()) {
            let start = Instant::now();
            let res = self.run_here(blk, work, parts);
            if let Some(k) = kind {
                h.pace
                    .record(k, start.elapsed().as_secs_f64(), blk.order[0].len());
            }
            return Some(res);
        }
        let start = Instant::now();
        let res = self.run_on_both(blk, bi, work, parts, h);
        if let (Some(k), Some(_)) = (kind, res) {
            h.pace
                .record(k, start.elapsed().as_secs_f64(), blk.order[0].len());
        }
        res
    }

    /// `work` on every part of `blk`, one after the other on this thread.
    fn run_here(&self, blk: &Block, work: Work, parts: &mut Parts) -> f64 {
        let mut res: f64 = 0.0;
        for (p, buf) in parts.bufs.iter_mut().enumerate() {
            res = nan_max(res, self.run_work(blk, p, work, buf));
        }
        res
    }

    /// `work` on part 0 of block `bi` on this thread and on part 1 by the helper, at once;
    /// `None` if the helper stopped.
    fn run_on_both(
        &self,
        blk: &Block,
        bi: usize,
        work: Work,
        parts: &mut Parts,
        h: &Helper<'_>,
    ) -> Option<f64> {
        let mut second = parts.bufs.pop();
        if let Some(buf) = second.take() {
            h.to.put(Job {
                block: bi,
                work,
                buf,
            })
            .ok()?;
        }
        let r0 = self.run_work(blk, 0, work, &mut parts.bufs[0]);
        let (r1, buf) = h.from.take(h.dead).ok()??;
        parts.bufs.push(buf);
        Some(nan_max(r0, r1))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// Feeds `n` passes of shape `shape` over 100 nodes, each taking `serial` or `parallel`
    /// seconds per node depending on the way the pace chooses for it.
    fn feed(pace: &Pace, n: u32, shape: usize, serial: f64, parallel: f64) {
        for _ in 0..n {
            let per = if pace.parallel(true) {
                parallel
            } else {
                serial
            };
            pace.record(shape, per * 100.0, 100);
        }
    }

    #[test]
    fn the_pace_stays_on_both_threads_while_they_are_faster() {
        let pace = Pace::default();
        feed(&pace, 20_000, 0, 2.0, 1.1);
        assert!(!pace.serial());
        // The probes backed off to the longest interval.
        assert_eq!(pace.0.get().interval, PROBE_EVERY_MAX);
    }

    #[test]
    fn the_pace_goes_serial_when_the_helper_waits_and_back_when_it_pays_again() {
        let pace = Pace::default();
        // Another job takes the cores: a pass on both threads now costs four times a pass
        // on one.
        feed(&pace, PROBE_EVERY + PROBE_PASSES, 1, 1.0, 4.0);
        assert!(pace.serial(), "{:?}", pace.0.get());
        feed(&pace, 5_000, 1, 1.0, 4.0);
        assert!(pace.serial());
        // The other job ends: the next probe of the helper wins within the longest interval.
        feed(&pace, PROBE_EVERY_MAX + PROBE_PASSES, 1, 1.0, 0.55);
        assert!(!pace.serial(), "{:?}", pace.0.get());
    }

    #[test]
    fn the_pace_compares_like_with_like() {
        // Outside the probes, passes that compile records first (ten times the cost) alternate
        // with plain ones of the same kind; the probes happen to see only plain ones. The
        // helper halves every pass. Compared by kind alone, the serial probe would look three
        // times faster than the parallel passes' mean; compared shape by shape it never does.
        let pace = Pace::default();
        for i in 0u32..20_000 {
            let probing = pace.parallel(true) != pace.parallel(false);
            let (shape, base) = if probing || i % 2 == 0 {
                (0, 1.0)
            } else {
                (8, 10.0)
            };
            let per = if pace.parallel(true) {
                0.55 * base
            } else {
                base
            };
            pace.record(shape, per * 100.0, 100);
            assert!(!pace.serial(), "pass {i}: {:?}", pace.0.get());
        }
    }

    #[test]
    fn every_flag_of_a_pass_changes_its_shape() {
        use super::super::parts::Step;
        let base = PassSpec {
            dir: 0,
            delta: 1.0,
            kind: PassKind::Improve,
            resum: false,
            anderson: None,
            compile: false,
        };
        let variants = [
            PassSpec {
                kind: PassKind::Evaluate,
                ..base
            },
            PassSpec { dir: 1, ..base },
            PassSpec {
                resum: true,
                ..base
            },
            PassSpec {
                compile: true,
                ..base
            },
            PassSpec {
                anderson: Some(Step::Start),
                ..base
            },
        ];
        let mut seen = vec![shape(&base)];
        for v in &variants {
            let k = shape(v);
            assert!(k < SHAPES && !seen.contains(&k), "{v:?}");
            seen.push(k);
        }
        // Max and Improve passes cost the same per node.
        let max = PassSpec {
            kind: PassKind::Max,
            ..base
        };
        assert_eq!(shape(&max), shape(&base));
    }

    #[test]
    fn anderson_steps_run_the_current_way_even_during_a_probe() {
        let pace = Pace::default();
        feed(&pace, PROBE_EVERY, 1, 2.0, 1.0);
        // A probe of the serial way has started.
        assert!(!pace.parallel(true));
        assert!(pace.parallel(false));
    }

    #[test]
    fn put_then_take() {
        let mb = Mailbox::default();
        let stop = AtomicBool::new(false);
        mb.put(7).unwrap();
        assert_eq!(mb.take(&stop), Ok(Some(7)));
        mb.put(8).unwrap();
        assert_eq!(mb.take(&stop), Ok(Some(8)));
    }

    #[test]
    fn give_up_ends_a_wait_but_not_a_delivery() {
        let mb: Mailbox<u32> = Mailbox::default();
        let stop = AtomicBool::new(true);
        assert_eq!(mb.take(&stop), Ok(None));
        // An item already there is still delivered.
        mb.put(3).unwrap();
        assert_eq!(mb.take(&stop), Ok(Some(3)));
        // A parked taker notices a late give-up.
        let stop = AtomicBool::new(false);
        std::thread::scope(|s| {
            let t = s.spawn(|| mb.take(&stop));
            std::thread::sleep(Duration::from_millis(30));
            stop.store(true, Ordering::Release);
            assert_eq!(t.join().unwrap(), Ok(None));
        });
    }

    #[test]
    fn a_parked_taker_wakes_on_put() {
        let mb = Mailbox::default();
        let stop = AtomicBool::new(false);
        std::thread::scope(|s| {
            let t = s.spawn(|| {
                let start = Instant::now();
                (mb.take(&stop), start.elapsed())
            });
            // Long enough for the taker to be past its spins and parked.
            std::thread::sleep(Duration::from_millis(50));
            mb.put(11u64).unwrap();
            let (got, waited) = t.join().unwrap();
            assert_eq!(got, Ok(Some(11)));
            assert!(waited < Duration::from_secs(5), "{waited:?}");
        });
    }

    #[test]
    fn hand_over_both_ways() {
        let to: Mailbox<u64> = Mailbox::default();
        let from: Mailbox<u64> = Mailbox::default();
        let stop = AtomicBool::new(false);
        let dead = AtomicBool::new(false);
        std::thread::scope(|s| {
            s.spawn(|| {
                let _dead = SetOnDrop(&dead);
                while let Ok(Some(x)) = to.take(&stop) {
                    from.put(2 * x).unwrap();
                }
            });
            let _stop = SetOnDrop(&stop);
            for x in 0..200 {
                to.put(x).unwrap();
                assert_eq!(from.take(&dead), Ok(Some(2 * x)));
            }
        });
        assert!(dead.load(Ordering::Acquire));
    }

    #[test]
    fn a_poisoned_lock_is_an_error() {
        let mb = Mailbox::default();
        let stop = AtomicBool::new(false);
        let _ = std::thread::scope(|s| {
            s.spawn(|| {
                let _g = mb.item.lock();
                panic!("poison the mailbox");
            })
            .join()
        });
        assert_eq!(mb.put(1), Err(Poisoned));
        assert_eq!(mb.take(&stop), Err(Poisoned));
    }
}
