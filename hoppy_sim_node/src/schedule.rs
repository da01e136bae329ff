//! The realtime loop's wall-clock schedule: step `k` runs from `start + k period` to
//! `start + (k + 1) period`.
//!
//! When the process was not scheduled for a while (a loaded machine, a debugger, a pause of
//! the whole VM), the loop finds itself behind. A few periods behind it catches up, so the
//! real-time factor stays 1, at the controller's pace: each step still gives the controller a
//! full period after its state was published to answer (the *command deadline*), so a
//! step caught up is not one on a held command. Further behind it drops the backlog instead (a
//! *slip*): running the missed steps in a burst would simulate them faster than any controller
//! can answer, with the last command held and, past the command timeout, zero volts: a robot
//! that falls because its simulator was descheduled. After a slip the simulated world has
//! simply paused, as for a pause request.

use std::time::{Duration, Instant};

/// How far behind the schedule the loop may fall before it drops the backlog. Small
/// against the simulator's command timeout (50 ms by default), so that a slip never turns
/// into steps without a command.
pub const MAX_LAG: Duration = Duration::from_millis(10);

/// When a step ends and until when it waits for its own command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepTimes {
    /// The step's scheduled end: the next step begins then, not before.
    pub tick: Instant,
    /// Until when the step waits for the command that answers its state: one period after
    /// the state went out, or the tick if that is later. On schedule the state goes out a few
    /// microseconds after the step's start (the integration and the publishing), behind
    /// schedule up to the lag bound later. A controller slower than one period still misses;
    /// a simulator that was descheduled does not make its controller miss.
    pub command_deadline: Instant,
    /// The deadline as first set, before any extension.
    first_deadline: Instant,
    period: Duration,
    extended: bool,
}

impl StepTimes {
    /// The command deadline has passed at `now` without the command. If the simulator sees
    /// that more than a period late, it was not running when the deadline came (the process
    /// or the whole VM was stopped), and neither, most likely, was its controller: the
    /// deadline moves to a period after `now`, once per step. True if it moved. A simulator
    /// that was running sees its deadlines within microseconds, so a slow controller still
    /// misses.
    pub fn extend_after_stall(&mut self, now: Instant) -> bool {
        if self.extended || now.saturating_duration_since(self.command_deadline) <= self.period {
            return false;
        }
        self.extended = true;
        self.command_deadline = now + self.period;
        true
    }

    /// The deadline has passed without the command, and the simulator, which polled for it
    /// throughout, could not run for `lost` of that wait: its CPU was taken from it (steal
    /// time on a VM, a stopped process; `hoppy_ros::LostCpu`), and from a controller on the
    /// same CPU alike. The deadline moves that much past its first value, up to [`MAX_LAG`].
    /// True if it is then still ahead of `now`.
    pub fn extend_for_lost_cpu(&mut self, lost: Duration, now: Instant) -> bool {
        let moved = self.first_deadline + lost.min(MAX_LAG);
        if moved <= now || moved <= self.command_deadline {
            return false;
        }
        self.command_deadline = moved;
        true
    }
}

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

    /// When step `k`, whose state was published at `now`, ends and until when it waits for
    /// its command. Drops the backlog first if the step is due more than the allowed lag ago.
    pub fn end_of_step(&mut self, k: u64, now: Instant) -> StepTimes {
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
        let tick = self.start + Duration::from_nanos((k + 1) * self.period_ns);
        let period = Duration::from_nanos(self.period_ns);
        let command_deadline = tick.max(now + period);
        StepTimes {
            tick,
            command_deadline,
            first_deadline: command_deadline,
            period,
            extended: false,
        }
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
            let end = s.end_of_step(k, now);
            assert_eq!(end.tick, t0 + Duration::from_nanos((k + 1) * MS));
            // The state went out a third of a period into the step: its command may come
            // a period after that.
            assert_eq!(end.command_deadline, now + Duration::from_nanos(MS));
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
        let end = s.end_of_step(3, now);
        assert_eq!(end.tick, t0 + Duration::from_millis(4));
        // Its command may still come a period after its state went out: catching up is
        // not running on held commands.
        assert_eq!(end.command_deadline, now + Duration::from_millis(1));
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
        let end = s.end_of_step(3, now);
        assert_eq!(end.tick, now + Duration::from_millis(1));
        assert_eq!(end.command_deadline, end.tick);
        let end = s.end_of_step(4, now + Duration::from_micros(1500));
        assert_eq!(end.tick, now + Duration::from_millis(2));
        assert_eq!(end.command_deadline, now + Duration::from_micros(2500));
        assert_eq!(s.slips(), 1);
        assert_eq!(s.slipped(), Duration::from_millis(200));
    }

    #[test]
    fn a_deadline_seen_late_moves_once_and_one_seen_in_time_does_not() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        let published = t0 + Duration::from_micros(20);
        let mut end = s.end_of_step(0, published);
        let deadline = end.command_deadline;
        // Seen 50 us after it passed: the simulator was running, the controller was late.
        assert!(!end.extend_after_stall(deadline + Duration::from_micros(50)));
        assert_eq!(end.command_deadline, deadline);
        // Seen 5 ms after it passed: the simulator was stopped too.
        let woke = deadline + Duration::from_millis(5);
        assert!(end.extend_after_stall(woke));
        assert_eq!(end.command_deadline, woke + Duration::from_millis(1));
        assert_eq!(end.tick, t0 + Duration::from_millis(1), "the tick stays");
        // Once per step.
        assert!(!end.extend_after_stall(woke + Duration::from_millis(5)));
    }

    #[test]
    fn cpu_lost_during_the_wait_moves_the_deadline_by_as_much_and_no_further() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        let published = t0 + Duration::from_micros(20);
        let mut end = s.end_of_step(0, published);
        let deadline = end.command_deadline;
        let us = Duration::from_micros;
        // 60 us past the deadline, the simulator had lost 900 us of its wait: 840 us left.
        assert!(end.extend_for_lost_cpu(us(900), deadline + us(60)));
        assert_eq!(end.command_deadline, deadline + us(900));
        // At that deadline, 950 us lost in all: moved from the first deadline, not stacked.
        assert!(end.extend_for_lost_cpu(us(950), deadline + us(900)));
        assert_eq!(end.command_deadline, deadline + us(950));
        // Nothing more lost: the controller is late, the deadline stays.
        assert!(!end.extend_for_lost_cpu(us(950), deadline + us(950)));
        assert_eq!(end.command_deadline, deadline + us(950));
        // Lost time that ends before now gives nothing (the step is missed).
        let mut end = s.end_of_step(1, t0 + Duration::from_millis(1) + us(20));
        let deadline = end.command_deadline;
        assert!(!end.extend_for_lost_cpu(us(300), deadline + us(400)));
        assert_eq!(end.command_deadline, deadline);
        // Bounded by the lag bound, whatever was lost.
        assert!(end.extend_for_lost_cpu(Duration::from_secs(1), deadline + us(400)));
        assert_eq!(end.command_deadline, deadline + MAX_LAG);
    }

    #[test]
    fn a_pause_moves_the_schedule_without_a_slip() {
        let t0 = Instant::now();
        let mut s = Schedule::new(t0, MS, MAX_LAG);
        s.shift(Duration::from_millis(500));
        let now = t0 + Duration::from_millis(503);
        assert_eq!(s.end_of_step(3, now).tick, t0 + Duration::from_millis(504));
        assert_eq!(s.slips(), 0);
    }
}
