//! A value that one of two threads makes and both may read: a piece of work either may run
//! (the first to claim it runs it, the other waits only if it needs the result), or an input
//! one thread publishes for the other.
//!
//! Why not rayon alone: the analysis of a small calibration is a chain of pieces of a few tens
//! of microseconds each, and handing each piece to the pool as its own job made a pool worker
//! that had gone to sleep between them wake up for every one, and the caller sleep at every
//! scope's end: 20–40 µs per wake-up on a 2-core VM (issue 19's probe, docs/benchmarks.md),
//! a third of a calibration at 120 touches. With hand-offs, one job on the pool walks the side's
//! pieces in order while the caller walks its own, and a thread that needs the other's result
//! spins for about the cost of a wake-up before it blocks.
//!
//! No thread ever waits for work nobody has claimed: it runs it itself. So the caller never
//! depends on the pool job starting (in a one-thread pool, or one busy with other work, the
//! job runs at the scope's end and finds everything done), and the results are the same to
//! the last bit whoever runs what. Claimed work must not wait for anything (nor enter rayon,
//! which could nest another job that waits): a thread that waits for it must know it ends.

use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How long a thread spins for a value another thread is making before it blocks: about one
/// wake-up of a blocked thread on a VM (20–40 µs measured, docs/benchmarks.md). Spinning
/// longer cannot save more than it costs (the classic spin-then-block bound: at most twice the
/// better of the two); blocking at once pays the wake-up on every short wait.
const SPIN_BEFORE_BLOCKING: Duration = Duration::from_micros(50);
/// Spins between two looks at the clock (a look costs a few tens of nanoseconds).
const SPINS_PER_LOOK: u32 = 64;

/// Nobody runs it yet.
const OPEN: u8 = 0;
/// A thread runs it.
const CLAIMED: u8 = 1;
/// The value is set (final).
const READY: u8 = 2;
/// No value will come (final): the thread that was to make it left (an error or a panic).
const ABANDONED: u8 = 3;

/// A value made once by one of two threads; see the module docs.
pub(crate) struct Handoff<T> {
    state: AtomicU8,
    value: OnceLock<T>,
    /// Threads blocked in [`Handoff::wait`]: the maker wakes them only when there are some.
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    done: Condvar,
}

impl<T> Default for Handoff<T> {
    fn default() -> Self {
        Handoff {
            state: AtomicU8::new(OPEN),
            value: OnceLock::new(),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            done: Condvar::new(),
        }
    }
}

impl<T> Handoff<T> {
    /// Publishes `value` (an input one thread makes for the other). Only the one thread that
    /// owns this input calls it, once.
    pub(crate) fn put(&self, value: T) {
        // The owner is the only writer: the cell is empty.
        let _ = self.value.set(value);
        self.finish(READY);
    }

    /// The value: runs `work` here unless the other thread claimed it first, and then waits
    /// for it. `None` when it was abandoned.
    pub(crate) fn run_or_wait(&self, work: impl FnOnce() -> T) -> Option<&T> {
        if self.try_run(work) { self.value.get() } else { self.wait() }
    }

    /// Runs `work` here if nobody claimed it yet; whether it did. For a thread that does not
    /// need the value itself.
    pub(crate) fn try_run(&self, work: impl FnOnce() -> T) -> bool {
        if self.state.compare_exchange(OPEN, CLAIMED, Ordering::AcqRel, Ordering::Acquire).is_err() {
            return false;
        }
        // A panic in `work` must not leave the other thread waiting for ever.
        let guard = AbandonOnUnwind(self);
        let value = work();
        std::mem::forget(guard);
        self.put(value);
        true
    }

    /// The value if it is final now: `Some(Some(value))`, `Some(None)` when abandoned, `None`
    /// while it is still to come.
    pub(crate) fn peek(&self) -> Option<Option<&T>> {
        match self.state.load(Ordering::Acquire) {
            READY => Some(self.value.get()),
            ABANDONED => Some(None),
            _ => None,
        }
    }

    /// The value once it is final (`Some(None)`: abandoned), or `None` after spinning for
    /// `patience`; `between` runs at every look at the clock (a waiter with other work to do).
    pub(crate) fn wait_for(&self, patience: Duration, mut between: impl FnMut()) -> Option<Option<&T>> {
        let start = Instant::now();
        loop {
            for _ in 0..SPINS_PER_LOOK {
                if let Some(value) = self.peek() {
                    return Some(value);
                }
                std::hint::spin_loop();
            }
            if start.elapsed() >= patience {
                return None;
            }
            between();
        }
    }

    /// The value another thread publishes or is making; `None` when it was abandoned. Call
    /// only when that thread will set it without waiting for this one: it owns the input and
    /// is not waiting, or it claimed the work (which never waits).
    pub(crate) fn wait(&self) -> Option<&T> {
        if let Some(value) = self.wait_for(SPIN_BEFORE_BLOCKING, || {}) {
            return value;
        }
        let mut guard = self.lock.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        self.sleepers.fetch_add(1, Ordering::SeqCst);
        while !matches!(self.state.load(Ordering::SeqCst), READY | ABANDONED) {
            guard = self.done.wait(guard).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        self.sleepers.fetch_sub(1, Ordering::SeqCst);
        drop(guard);
        self.value.get()
    }

    /// The value, if it was made (for the owner of the handoff once both threads are done).
    pub(crate) fn into_inner(self) -> Option<T> {
        self.value.into_inner()
    }

    /// Gives it up if nobody made or claimed it: a thread waiting for it (or about to) gets
    /// `None`. Work already claimed is left to its runner.
    pub(crate) fn abandon(&self) {
        // Sequentially consistent, as `finish`'s store: the state's change and the look at
        // the waiters must be in one order with the waiters' count and look (`wake`).
        if self.state.compare_exchange(OPEN, ABANDONED, Ordering::SeqCst, Ordering::SeqCst).is_ok() {
            self.wake();
        }
    }

    /// Sets the final state and wakes the blocked waiters.
    fn finish(&self, state: u8) {
        self.state.store(state, Ordering::SeqCst);
        self.wake();
    }

    /// Wakes the waiters blocked on the condition variable. A waiter counts itself (under the
    /// lock) before it looks at the state, and the maker sets the state before it looks at the
    /// count (both sequentially consistent): either the waiter sees the final state or the
    /// maker sees the waiter, whose wait has begun once the maker holds the lock.
    fn wake(&self) {
        if self.sleepers.load(Ordering::SeqCst) > 0 {
            let _guard = self.lock.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            self.done.notify_all();
        }
    }
}

/// Marks the work abandoned if its runner unwinds.
struct AbandonOnUnwind<'a, T>(&'a Handoff<T>);

impl<T> Drop for AbandonOnUnwind<'_, T> {
    fn drop(&mut self) {
        self.0.finish(ABANDONED);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_claim_runs_the_work_and_the_other_reads_its_value() {
        let h = Handoff::default();
        assert_eq!(h.run_or_wait(|| 1), Some(&1));
        assert!(!h.try_run(|| 2), "claimed work does not run twice");
        assert_eq!(h.run_or_wait(|| 3), Some(&1));
        assert_eq!(h.wait(), Some(&1));
    }

    #[test]
    fn an_abandoned_value_reads_none_and_claimed_work_is_not_abandoned() {
        let h = Handoff::<u32>::default();
        h.abandon();
        assert_eq!(h.wait(), None);
        assert!(!h.try_run(|| 1), "abandoned work is not run");
        let done = Handoff::default();
        done.put(7);
        done.abandon();
        assert_eq!(done.wait(), Some(&7), "a value already made stays");
    }

    /// Waits across threads, past the spin (blocked) and within it, whoever comes first.
    #[test]
    fn a_waiter_on_another_thread_gets_the_value_after_a_long_or_a_short_wait() {
        for delay in [Duration::ZERO, Duration::from_micros(10), 4 * SPIN_BEFORE_BLOCKING] {
            let h = Handoff::default();
            let got = std::thread::scope(|s| {
                let waiter = s.spawn(|| h.wait().copied());
                std::thread::sleep(delay);
                h.put(42u64);
                waiter.join().unwrap()
            });
            assert_eq!(got, Some(42), "after {delay:?}");
            let a = Handoff::default();
            let got = std::thread::scope(|s| {
                let waiter = s.spawn(|| a.wait().copied());
                std::thread::sleep(delay);
                a.abandon();
                waiter.join().unwrap()
            });
            assert_eq!(got, None::<u64>, "abandoned after {delay:?}");
        }
    }

    /// Two threads race for the same work many times: it runs exactly once and both read it.
    #[test]
    fn racing_claims_run_the_work_once() {
        for _ in 0..200 {
            let h = Handoff::default();
            let runs = AtomicUsize::new(0);
            let work = || {
                runs.fetch_add(1, Ordering::SeqCst);
                5u8
            };
            let (a, b) = std::thread::scope(|s| {
                let other = s.spawn(|| h.run_or_wait(work).copied());
                let here = h.run_or_wait(work).copied();
                (here, other.join().unwrap())
            });
            assert_eq!((a, b), (Some(5), Some(5)));
            assert_eq!(runs.load(Ordering::SeqCst), 1);
        }
    }

    #[test]
    fn a_panicking_runner_abandons_its_work() {
        let h = Handoff::<u8>::default();
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| h.try_run(|| panic!("in the work"))));
        assert!(caught.is_err());
        assert_eq!(h.wait(), None);
    }
}
