//! A precise wake-up for [`crate::Subscription::wait`]: mio rounds poll timeouts up to whole
//! milliseconds (`epoll_wait`), so a 300 us wait would sleep 1 ms. A `timerfd` armed for the
//! deadline and registered next to the DDS reader wakes the poll at the microsecond.

use std::io;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::time::Duration;

/// A monotonic, non-blocking `timerfd`.
#[derive(Debug)]
pub(crate) struct DeadlineTimer {
    fd: OwnedFd,
}

impl DeadlineTimer {
    /// Creates the timer (disarmed).
    pub(crate) fn new() -> io::Result<Self> {
        // SAFETY: timerfd_create takes no pointers; a negative result is an error.
        let fd = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
            )
        };
        if fd < 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: `fd` is a fresh descriptor that nothing else owns.
        Ok(Self {
            fd: unsafe { OwnedFd::from_raw_fd(fd) },
        })
    }

    /// The descriptor, for registering with a poll.
    pub(crate) fn raw_fd(&self) -> i32 {
        self.fd.as_raw_fd()
    }

    /// Fires once after `after` (a zero duration disarms, as timerfd does; use 1 ns to fire
    /// at once). Re-arming clears a pending expiry.
    pub(crate) fn arm(&self, after: Duration) -> io::Result<()> {
        let ns = after.max(Duration::from_nanos(1));
        let spec = libc::itimerspec {
            it_interval: libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            },
            it_value: libc::timespec {
                tv_sec: libc::time_t::try_from(ns.as_secs()).unwrap_or(libc::time_t::MAX),
                tv_nsec: ns.subsec_nanos() as libc::c_long,
            },
        };
        // SAFETY: `spec` is a valid itimerspec for the call's duration; a null old value is
        // allowed.
        let r = unsafe { libc::timerfd_settime(self.raw_fd(), 0, &spec, std::ptr::null_mut()) };
        if r < 0 {
            return Err(io::Error::last_os_error());
        }
        Ok(())
    }

    /// Consumes a pending expiry (so the edge-triggered poll sees the next one).
    pub(crate) fn clear(&self) {
        let mut count = [0u8; 8];
        // SAFETY: the buffer is 8 writable bytes, as timerfd reads need; the descriptor is
        // non-blocking, so this returns EAGAIN when nothing expired.
        let _ = unsafe { libc::read(self.raw_fd(), count.as_mut_ptr().cast(), count.len()) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    #[test]
    fn the_timer_wakes_the_poll_before_its_timeout() {
        let timer = DeadlineTimer::new().expect("timerfd");
        let mut poll = mio::Poll::new().expect("poll");
        let fd = timer.raw_fd();
        poll.registry()
            .register(
                &mut mio::unix::SourceFd(&fd),
                mio::Token(1),
                mio::Interest::READABLE,
            )
            .expect("register");
        let mut events = mio::Events::with_capacity(2);
        for _ in 0..3 {
            let t0 = Instant::now();
            timer.arm(Duration::from_micros(200)).expect("arm");
            // Without the timer this poll would sleep the whole 10 s.
            poll.poll(&mut events, Some(Duration::from_secs(10)))
                .expect("poll");
            assert!(
                events.iter().any(|e| e.token() == mio::Token(1)),
                "woken by the timer"
            );
            assert!(t0.elapsed() >= Duration::from_micros(200));
            // Cleared and re-armed: it fires again (the poll is edge-triggered).
            timer.clear();
        }
        // Re-arming replaces a pending deadline: a far one does not fire now.
        timer.arm(Duration::from_secs(60)).expect("arm");
        poll.poll(&mut events, Some(Duration::from_millis(5)))
            .expect("poll");
        assert!(events.is_empty());
    }
}
