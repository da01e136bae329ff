//! Time source for the I/O loop: the libraries take a clock (style rule 6); only binaries
//! construct the monotonic one.

use std::time::Instant;

/// Nanoseconds from an arbitrary, fixed origin.
pub trait Clock: Send + Sync {
    /// Now, ns.
    fn now_ns(&self) -> u64;
}

/// The OS monotonic clock, origin at creation (plus 1 s, so that 0 never occurs).
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: Instant,
}

impl MonotonicClock {
    /// Starts the clock.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl MonotonicClock {
    /// The instant that [`Clock::now_ns`] maps to 1 s (for relating other `Instant`s).
    pub fn origin(&self) -> Instant {
        self.origin
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        self.origin.elapsed().as_nanos() as u64 + 1_000_000_000
    }
}
