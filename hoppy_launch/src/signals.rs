//! Stop requests: from the operating system's SIGINT/SIGTERM, or from code.

use std::sync::atomic::{AtomicI32, AtomicU32, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

use crate::error::{LaunchError, Result};

/// SIGINT (Ctrl-C).
pub const SIGINT: i32 = signal_hook::consts::SIGINT;
/// SIGTERM.
pub const SIGTERM: i32 = signal_hook::consts::SIGTERM;
/// SIGKILL.
pub const SIGKILL: i32 = signal_hook::consts::SIGKILL;

/// A shareable "please stop" flag carrying the signal to forward. Each request after the
/// first escalates the shutdown by one step (SIGINT, SIGTERM, SIGKILL).
#[derive(Debug, Clone, Default)]
pub struct StopHandle {
    inner: Arc<Inner>,
}

#[derive(Debug, Default)]
struct Inner {
    requests: AtomicU32,
    last: AtomicI32,
}

impl StopHandle {
    /// A handle with no request yet.
    pub fn new() -> StopHandle {
        StopHandle::default()
    }

    /// Asks the launch to stop, forwarding `signal` (SIGINT or SIGTERM) to the processes.
    pub fn request(&self, signal: i32) {
        self.inner.last.store(signal, Ordering::SeqCst);
        self.inner.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// How many requests were made so far.
    pub fn requests(&self) -> u32 {
        self.inner.requests.load(Ordering::SeqCst)
    }

    /// The signal of the latest request (0 if none).
    pub fn last_signal(&self) -> i32 {
        self.inner.last.load(Ordering::SeqCst)
    }
}

/// Keeps SIGINT and SIGTERM turned into stop requests until dropped.
pub struct SignalForwarding {
    handle: signal_hook::iterator::Handle,
    thread: Option<JoinHandle<()>>,
}

impl SignalForwarding {
    /// Installs handlers for SIGINT and SIGTERM that call [`StopHandle::request`] (the
    /// process no longer dies of them).
    pub fn install(stop: &StopHandle) -> Result<SignalForwarding> {
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
            .map_err(|source| LaunchError::Signals { source })?;
        let handle = signals.handle();
        let stop = stop.clone();
        let thread = std::thread::Builder::new()
            .name("hoppy-launch-signals".into())
            .spawn(move || {
                for sig in signals.forever() {
                    stop.request(sig);
                }
            })
            .map_err(|source| LaunchError::Signals { source })?;
        Ok(SignalForwarding {
            handle,
            thread: Some(thread),
        })
    }
}

impl Drop for SignalForwarding {
    fn drop(&mut self) {
        self.handle.close();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The conventional name of a signal number (`SIGINT`, ...).
pub fn signal_name(sig: i32) -> String {
    match nix::sys::signal::Signal::try_from(sig) {
        Ok(s) => s.as_str().to_string(),
        Err(_) => format!("signal {sig}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_count_and_keep_the_last_signal() {
        let s = StopHandle::new();
        let c = s.clone();
        assert_eq!(s.requests(), 0);
        c.request(SIGTERM);
        c.request(SIGINT);
        assert_eq!(s.requests(), 2);
        assert_eq!(s.last_signal(), SIGINT);
        assert_eq!(signal_name(SIGINT), "SIGINT");
        assert_eq!(signal_name(SIGKILL), "SIGKILL");
    }
}
