//! When a subscription that polls for its next sample should stop polling for a while.
//!
//! Polling pays when the cores are otherwise idle: a blocked thread lets its vCPU halt, and
//! waking it costs more than a lockstep reply. It is harmful when another process is busy on
//! the same cores, even at `nice 19`: the poller's `sched_yield` hands the core to that
//! process for a whole time slice (milliseconds), while a blocked thread would have been
//! woken ahead of it. Measured: two `nice 19` busy loops took a polling lockstep loop from 13x
//! to 0.9-1.6x real time; with this back-off, 8-10x, as blocking does.

use std::time::{Duration, Instant};

/// A `sched_yield` that took longer than this ran a thread outside the loop for a time
/// slice: the core is contended. (The loop's own threads, ours and the peer's, run for tens
/// of microseconds per sample; a busy process's slice is milliseconds.)
pub(crate) const YIELD_LIMIT: Duration = Duration::from_micros(200);
/// Two contended yields within this long start the back-off; one alone is a kernel thread or
/// an interrupt, not a busy neighbour.
pub(crate) const CONTENTION_WINDOW: Duration = Duration::from_millis(100);
/// How many waits block without polling after the back-off starts (about a second of a fast
/// lockstep loop, then polling is tried again).
pub(crate) const BACKOFF_WAITS: u64 = 10_000;

#[derive(Debug, Default)]
pub(crate) struct SpinBackoff {
    /// Waits left that block without polling.
    waits_left: u64,
    /// When a yield last gave the core away for a time slice.
    last_contended: Option<Instant>,
}

impl SpinBackoff {
    /// Whether this wait may poll (counts the wait off the back-off if not).
    pub(crate) fn may_spin(&mut self) -> bool {
        if self.waits_left > 0 {
            self.waits_left -= 1;
            false
        } else {
            true
        }
    }

    /// A yield at `now` took longer than [`YIELD_LIMIT`].
    pub(crate) fn contended(&mut self, now: Instant) {
        match self.last_contended {
            Some(t) if now.saturating_duration_since(t) < CONTENTION_WINDOW => {
                self.waits_left = BACKOFF_WAITS;
                self.last_contended = None;
            }
            _ => self.last_contended = Some(now),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_off_long_yield_does_not_stop_polling() {
        let mut b = SpinBackoff::default();
        let t0 = Instant::now();
        for i in 0..5 {
            // One contended yield every 150 ms: further apart than the window.
            b.contended(t0 + Duration::from_millis(150 * i));
            assert!(b.may_spin(), "contention {i}");
        }
    }

    #[test]
    fn repeated_contention_blocks_for_the_back_off_then_polls_again() {
        let mut b = SpinBackoff::default();
        let t0 = Instant::now();
        b.contended(t0);
        assert!(b.may_spin());
        b.contended(t0 + Duration::from_millis(3));
        for _ in 0..BACKOFF_WAITS {
            assert!(!b.may_spin());
        }
        assert!(b.may_spin(), "polling is tried again after the back-off");
        // A fresh start: one contended yield after the back-off is not enough again.
        b.contended(t0 + Duration::from_secs(5));
        assert!(b.may_spin());
    }
}
