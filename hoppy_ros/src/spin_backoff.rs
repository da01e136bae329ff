//! When a thread that polls (a subscription for its next sample, a realtime loop for its
//! next tick: [`DeadlineWait`]) should stop polling for a while.
//!
//! Polling pays when the cores are otherwise idle: a blocked thread lets its vCPU halt, and
//! waking it costs more than a lockstep reply. It is harmful when another process is busy on
//! the same cores, even at `nice 19`: the poller's `sched_yield` hands the core to that
//! process for a whole time slice (milliseconds), while a blocked thread would have been
//! woken ahead of it. Measured: two `nice 19` busy loops took a polling lockstep loop from 13x
//! to 0.9-1.6x real time; with this back-off, 8-10x, as blocking does. Telling a busy process
//! from the rest (session 21): most long yields of two polling realtime nodes on one CPU
//! were the nodes' own threads, and some the host taking the vCPU away; counted as
//! contention, they stopped the loop's polling for seconds every few seconds.

use std::time::{Duration, Instant};

/// A `sched_yield` that took longer than this ran a thread outside the loop for a time
/// slice: the core is contended. (The loop's own threads, ours and the peer's, run for tens
/// of microseconds per sample and for 200-500 µs at times, e.g. the DDS event loops' 100 ms
/// timers; a busy process's slice measured 2-5 ms. With 200 µs here, two polling realtime
/// nodes took their own work for contention and polled in only part of a run.)
pub(crate) const YIELD_LIMIT: Duration = Duration::from_millis(1);
/// Two contended yields ([`contended_yield`]) within this long start the back-off; one alone
/// is a kernel thread or a burst of the loop's own work.
pub(crate) const CONTENTION_WINDOW: Duration = Duration::from_millis(100);
/// How long waits block without polling once the back-off starts; then polling is tried
/// again. A back-off that follows the last one within [`CALM`] of polling lasts twice as
/// long as it, up to 32 times this: against a busy process each try costs late steps.
pub(crate) const BACKOFF: Duration = Duration::from_secs(1);
/// How long polling must go on without a back-off for the next one to be [`BACKOFF`] again.
pub(crate) const CALM: Duration = Duration::from_secs(10);
/// The longest back-off is `BACKOFF << MAX_DOUBLINGS`.
const MAX_DOUBLINGS: u32 = 5;

/// Yields the core; whether that was contended: too long by the caller's `too_long` (asked
/// once, right after the yield) and another thread ran meanwhile (assumed when that cannot
/// be told). A long yield in which this thread kept the CPU was the host taking the vCPU away
/// (this VM's spinning loops see 0.2-3 ms gaps every few seconds) or an interrupt, which
/// sleeping would not have avoided.
pub(crate) fn contended_yield(too_long: impl FnOnce() -> bool) -> bool {
    let switches = involuntary_switches();
    std::thread::yield_now();
    too_long() && (switches.is_none() || involuntary_switches() != switches)
}

/// This thread's involuntary context switches (a `sched_yield` that lets another thread run
/// is one).
fn involuntary_switches() -> Option<libc::c_long> {
    crate::lost_cpu::thread_usage().map(|u| u.ru_nivcsw)
}

/// Whether a wait of this thread starting at `now` may poll.
pub(crate) fn may_spin(now: Instant) -> bool {
    THREAD_BACKOFF.with_borrow_mut(|b| b.may_spin(now))
}

/// This thread had a contended yield at `now`.
pub(crate) fn contended(now: Instant) {
    THREAD_BACKOFF.with_borrow_mut(|b| b.contended(now));
}

thread_local! {
    /// One per thread: contention is a property of the CPU a thread runs on, whatever it
    /// waits for (the simulator polls for its command, then for its tick).
    static THREAD_BACKOFF: std::cell::RefCell<SpinBackoff> =
        std::cell::RefCell::new(SpinBackoff::default());
}

#[derive(Debug, Default)]
struct SpinBackoff {
    /// Until when waits block without polling.
    until: Option<Instant>,
    /// When the last contended yield was that did not start a back-off.
    last_contended: Option<Instant>,
    /// How often the back-off has doubled since polling was last calm.
    doublings: u32,
    /// When the last back-off ended (polling was tried again).
    polling_since: Option<Instant>,
}

impl SpinBackoff {
    /// Whether a wait starting at `now` may poll.
    fn may_spin(&mut self, now: Instant) -> bool {
        match self.until {
            Some(t) if now < t => false,
            Some(t) => {
                self.until = None;
                self.polling_since = Some(t);
                true
            }
            None => true,
        }
    }

    /// A contended yield at `now`.
    fn contended(&mut self, now: Instant) {
        let second = self
            .last_contended
            .is_some_and(|t| now.saturating_duration_since(t) < CONTENTION_WINDOW);
        if !second {
            self.last_contended = Some(now);
            return;
        }
        let calm = self
            .polling_since
            .is_none_or(|t| now.saturating_duration_since(t) >= CALM);
        if calm {
            self.doublings = 0;
        }
        let backoff = BACKOFF * (1 << self.doublings);
        self.doublings = (self.doublings + 1).min(MAX_DOUBLINGS);
        self.until = Some(now + backoff);
        self.last_contended = None;
        tracing::debug!("cores contended: blocking instead of polling for {backoff:?}");
    }
}

/// Waits to a deadline (a realtime loop's next tick): asleep until `spin` before it, then
/// polling the clock, yielding between looks, so that the thread keeps its vCPU awake. Paced
/// at 1 kHz on this VM a thread that sleeps to each tick wakes over 1 ms late 1.5-2.8 times a
/// second, one that spins about 0.15 times (`loop_bench jitter`); and a CPU that never halts
/// wakes the loop's other threads (the peer node's, the DDS event loops) at once. Like a
/// subscription's polling it backs off to sleeping while another process contends for the
/// core.
#[derive(Debug, Default)]
pub struct DeadlineWait {
    spin: Duration,
}

impl DeadlineWait {
    /// Spins for the last `spin` before each deadline (zero: only sleeps).
    pub fn new(spin: Duration) -> Self {
        DeadlineWait { spin }
    }

    /// Returns at or after `deadline` (at once if it has passed).
    pub fn wait_until(&self, deadline: Instant) {
        let now = Instant::now();
        if deadline <= now {
            return;
        }
        if self.spin.is_zero() || !may_spin(now) {
            std::thread::sleep(deadline - now);
            return;
        }
        if let Some(asleep) = (deadline - now).checked_sub(self.spin) {
            std::thread::sleep(asleep);
        }
        let mut now = Instant::now();
        while now < deadline {
            // The loop's own threads (the peer node's, the event loops) run inside these
            // yields, which is the point; a yield that ended well past the tick gave the CPU
            // to something that made us late.
            if contended_yield(|| {
                now = Instant::now();
                now > deadline + YIELD_LIMIT
            }) {
                contended(now);
            }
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
            assert!(
                b.may_spin(t0 + Duration::from_millis(150 * i)),
                "contention {i}"
            );
        }
    }

    #[test]
    fn repeated_contention_blocks_for_the_back_off_then_polls_again() {
        let mut b = SpinBackoff::default();
        let t0 = Instant::now();
        // One contended yield alone is not a busy neighbour.
        let ms = |n: u64| t0 + Duration::from_millis(n);
        b.contended(ms(0));
        assert!(b.may_spin(ms(0)), "one contended yield");
        b.contended(ms(30));
        assert!(!b.may_spin(ms(30)));
        assert!(!b.may_spin(ms(30) + BACKOFF - Duration::from_millis(1)));
        let after = ms(30) + BACKOFF;
        assert!(
            b.may_spin(after),
            "polling is tried again after the back-off"
        );
        // A fresh start: one contended yield after the back-off is not enough again.
        b.contended(after);
        assert!(b.may_spin(after));
    }

    #[test]
    fn back_offs_in_a_row_double_and_calm_polling_resets_them() {
        let mut b = SpinBackoff::default();
        let mut now = Instant::now();
        let back_off = |b: &mut SpinBackoff, now: Instant| {
            b.contended(now);
            b.contended(now);
            assert!(!b.may_spin(now));
        };
        for doubling in 0..=MAX_DOUBLINGS + 1 {
            back_off(&mut b, now);
            let length = BACKOFF * (1 << doubling.min(MAX_DOUBLINGS));
            assert!(
                !b.may_spin(now + length - Duration::from_millis(1)),
                "{doubling}"
            );
            now += length;
            assert!(b.may_spin(now), "{doubling}");
            // Contended again soon after polling resumed.
            now += Duration::from_millis(500);
        }
        // Calm polling for CALM: the next back-off is the short one again.
        now += CALM;
        back_off(&mut b, now);
        assert!(b.may_spin(now + BACKOFF));
    }

    #[test]
    fn a_deadline_wait_returns_at_its_deadline_spinning_or_not() {
        for spin in [
            Duration::ZERO,
            Duration::from_millis(1),
            Duration::from_millis(50),
        ] {
            let w = DeadlineWait::new(spin);
            let deadline = Instant::now() + Duration::from_millis(5);
            w.wait_until(deadline);
            assert!(Instant::now() >= deadline, "spin {spin:?}");
        }
    }
}
