//! The helper thread of a split solve: a one-place mailbox each way, and the dispatch of one
//! pass or step to both parts (part 1 on the helper, part 0 on the calling thread).
//!
//! A waiting thread first spins (a pass of half a layer is short, and waking a parked thread
//! costs about as much; see docs/performance.md), then parks on a condition variable with a
//! timeout, so an idle helper does not hold a core.

use super::parts::{PartBuf, Parts, Work};
use super::plan::GaussSeidelPlan;
use crate::solver::fast::nan_max;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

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
    use std::time::Instant;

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
