//! The clock all node code reads: wall time or simulated time (from our own `/clock`
//! subscription), chosen by the `use_sim_time` parameter, or a mock clock in tests. Node code
//! calls [`Clock::now`] and never looks at which one it has.
//!
//! ```
//! use hoppy_ros::Clock;
//! let clock = Clock::mock(5_000_000_000);
//! assert_eq!(clock.now().sec, 5);
//! clock.advance_nanos(1_500_000);
//! assert_eq!(clock.now_nanos(), 5_001_500_000);
//! ```

use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, SystemTime};

use hoppy_msgs::builtin_interfaces::Time;

/// The current wall clock as a ROS stamp.
pub fn wall_now() -> Time {
    Time::from_system_time(SystemTime::now())
}

#[derive(Debug)]
enum Source {
    /// ROS time: wall clock unless `use_sim` is set, then the last `/clock` value.
    Ros { use_sim: AtomicBool },
    /// Settable by tests.
    Mock,
}

#[derive(Debug)]
struct Inner {
    source: Source,
    /// Simulated or mock time (ns); 0 until the first `/clock` message.
    nanos: AtomicI64,
    received: AtomicBool,
    tick: (Mutex<u64>, Condvar),
}

/// A clock handle; clones share the same time.
#[derive(Debug, Clone)]
pub struct Clock {
    inner: Arc<Inner>,
}

/// What a clock currently follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockKind {
    /// The system wall clock.
    Wall,
    /// `/clock` (simulated time).
    Sim,
    /// A mock clock set by code.
    Mock,
}

impl Clock {
    fn with_source(source: Source, nanos: i64) -> Clock {
        Clock {
            inner: Arc::new(Inner {
                source,
                nanos: AtomicI64::new(nanos),
                received: AtomicBool::new(false),
                tick: (Mutex::new(0), Condvar::new()),
            }),
        }
    }

    /// A ROS clock (wall time until [`Self::set_use_sim_time`] switches it to `/clock`).
    pub fn ros(use_sim_time: bool) -> Clock {
        Self::with_source(
            Source::Ros {
                use_sim: AtomicBool::new(use_sim_time),
            },
            0,
        )
    }

    /// A mock clock starting at `nanos`.
    pub fn mock(nanos: i64) -> Clock {
        Self::with_source(Source::Mock, nanos)
    }

    /// What the clock follows now.
    pub fn kind(&self) -> ClockKind {
        match &self.inner.source {
            Source::Ros { use_sim } if use_sim.load(Ordering::Acquire) => ClockKind::Sim,
            Source::Ros { .. } => ClockKind::Wall,
            Source::Mock => ClockKind::Mock,
        }
    }

    /// Switches a ROS clock between wall and simulated time (the `use_sim_time` parameter).
    pub fn set_use_sim_time(&self, on: bool) {
        if let Source::Ros { use_sim } = &self.inner.source {
            use_sim.store(on, Ordering::Release);
        }
    }

    /// Current time in nanoseconds since the epoch (simulated: since the simulation start).
    pub fn now_nanos(&self) -> i64 {
        match self.kind() {
            ClockKind::Wall => wall_now().to_nanos(),
            ClockKind::Sim | ClockKind::Mock => self.inner.nanos.load(Ordering::Acquire),
        }
    }

    /// Current time as a ROS stamp.
    pub fn now(&self) -> Time {
        match self.kind() {
            ClockKind::Wall => wall_now(),
            ClockKind::Sim | ClockKind::Mock => Time::from_nanos(self.now_nanos()),
        }
    }

    /// Whether a simulated clock has received its first `/clock` message.
    pub fn sim_time_received(&self) -> bool {
        self.inner.received.load(Ordering::Acquire)
    }

    /// Sets simulated/mock time (the `/clock` subscription calls this).
    pub fn set_nanos(&self, nanos: i64) {
        self.inner.nanos.store(nanos, Ordering::Release);
        self.inner.received.store(true, Ordering::Release);
        let (m, cv) = &self.inner.tick;
        let mut ticks = m.lock().unwrap_or_else(|e| e.into_inner());
        *ticks = ticks.wrapping_add(1);
        cv.notify_all();
    }

    /// Advances a mock clock.
    pub fn advance_nanos(&self, delta: i64) {
        let now = self.inner.nanos.load(Ordering::Acquire);
        self.set_nanos(now.saturating_add(delta));
    }

    /// Waits until simulated/mock time reaches `nanos` or `timeout` passes (wall time);
    /// for a wall clock, sleeps. Returns whether the time was reached.
    pub fn wait_until(&self, nanos: i64, timeout: Duration) -> bool {
        if self.kind() == ClockKind::Wall {
            let ahead = nanos.saturating_sub(self.now_nanos());
            if ahead > 0 {
                let sleep = Duration::from_nanos(ahead as u64).min(timeout);
                std::thread::sleep(sleep);
            }
            return self.now_nanos() >= nanos;
        }
        let deadline = std::time::Instant::now() + timeout;
        let (m, cv) = &self.inner.tick;
        let mut guard = m.lock().unwrap_or_else(|e| e.into_inner());
        while self.now_nanos() < nanos {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return false;
            }
            guard = cv
                .wait_timeout(guard, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_clock_switches_between_wall_and_sim() {
        let c = Clock::ros(false);
        assert_eq!(c.kind(), ClockKind::Wall);
        assert!(c.now().sec > 1_600_000_000);
        c.set_use_sim_time(true);
        assert_eq!(c.now_nanos(), 0);
        assert!(!c.sim_time_received());
        c.set_nanos(42);
        assert_eq!(c.now_nanos(), 42);
        assert!(c.sim_time_received());
        c.set_use_sim_time(false);
        assert!(c.now().sec > 1_600_000_000);
    }

    #[test]
    fn wait_until_wakes_on_sim_updates() {
        let c = Clock::mock(0);
        let c2 = c.clone();
        let t = std::thread::spawn(move || c2.wait_until(1_000, Duration::from_secs(5)));
        std::thread::sleep(Duration::from_millis(20));
        c.set_nanos(500);
        c.set_nanos(1_000);
        assert!(t.join().unwrap());
        assert!(!c.wait_until(2_000, Duration::from_millis(10)));
    }
}
