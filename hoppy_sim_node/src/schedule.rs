//! The realtime loop's wall-clock schedule: step `k` runs from `start + k period` to
//! `start + (k + 1) period`.
//!
//! When the process was not scheduled for a while (a loaded machine, a debugger), the loop
//! finds itself behind. A few periods behind it catches up, so the real-time factor stays 1.
//! Further behind it drops the backlog instead (a *slip*): running the missed steps in a burst
//! would simulate them faster than any controller can answer, with the last command held
//! and, past the command timeout, zero volts: a robot that falls because its simulator was
//! descheduled. After a slip the simulated world has simply paused, as for a pause request.

use std::time::{Duration, Instant};

/// How far behind the schedule the loop may fall before it drops the backlog. Small
/// against the simulator's command timeout (50 ms by default), so that a slip never turns
/// into steps without a command.
pub const MAX_LAG: Duration = Duration::from_millis(10);

/// The schedule, and the wall time it gave up.
#[derive(Debug, Clone)]
pub struct Schedule {
    start: Instant,
    period_ns: u64,
    max_lag: Duration,
    slipped: Duration,
    slips: u64,
}

impl Schedule {
    /// A schedule whose step 0 begins at `start`.
    pub fn new(start: Instant, period_ns: u64, max_lag: Duration) -> Self {
        Self {
            start,
            period_ns,
            max_lag,
            slipped: Duration::ZERO,
            slips: 0,
        }
    }

    /// Moves every later step by `pause` (the simulation was paused that long).
    pub fn shift(&mut self, pause: Duration) {
        self.start += pause;
    }

    /// The wall time at which step `k`, begun at `now`, should end. Drops the backlog first if
    /// the step is due more than the allowed lag ago.
    pub fn end_of_step(&mut self, k: u64, now: Instant) -> Instant {
        let due = self.start + Duration::from_nanos(k * self.period_ns);
        let lag = now.saturating_duration_since(due);
        if lag > self.max_lag {
            self.start += lag;
            self.slipped += lag;
            self.slips += 1;
            tracing::warn!(
                lag_ms = lag.as_secs_f64() * 1e3,
                "realtime: the simulator was not scheduled for a while; the world pauses \
                 instead of running the missed steps in a burst"
            );
        }
        self.start + Duration::from_nanos((k + 1) * self.period_ns)
    }

    /// Wall time since the start, without the pauses (the slips count: the simulation fell
    /// behind real time by that much).
    pub fn wall_elapsed(&self) -> Duration {
        self.start.elapsed() + self.slipped
    }

    /// How often the backlog was dropped.
    pub fn slips(&self) -> u64 {
        self.slips
    }

    /// Wall time given up by dropping backlogs.
    pub fn slipped(&self) -> Duration {
        self.slipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn on_time_steps_end_one_period_after_they_are_due() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        for k in 0..5 {
            let now = t0 + Duration::from_nanos(k * MS + MS / 3);
            assert_eq!(
                s.end_of_step(k, now),
                t0 + Duration::from_nanos((k + 1) * MS)
            );
        }
        assert_eq!(s.slips(), 0);
    }

    #[test]
    fn a_small_lag_is_caught_up() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        // Step 3 begins 8 ms late: it ends at its own tick (already past: no sleep), so the
        // next steps run back to back until the loop is on time again.
        let now = t0 + Duration::from_millis(11);
        assert_eq!(s.end_of_step(3, now), t0 + Duration::from_millis(4));
        assert_eq!(s.slips(), 0);
        assert_eq!(s.slipped(), Duration::ZERO);
    }

    #[test]
    fn a_long_stall_drops_the_backlog() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        // Step 3 was due at 3 ms and begins at 203 ms: it ends a period after it began, and
        // the steps after it keep that pace.
        let now = t0 + Duration::from_millis(203);
        assert_eq!(s.end_of_step(3, now), now + Duration::from_millis(1));
        assert_eq!(
            s.end_of_step(4, now + Duration::from_micros(1500)),
            now + Duration::from_millis(2)
        );
        assert_eq!(s.slips(), 1);
        assert_eq!(s.slipped(), Duration::from_millis(200));
    }

    #[test]
    fn a_pause_moves_the_schedule_without_a_slip() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        s.shift(Duration::from_millis(500));
        let now = t0 + Duration::from_millis(503);
        assert_eq!(s.end_of_step(3, now), t0 + Duration::from_millis(504));
        assert_eq!(s.slips(), 0);
    }
}
