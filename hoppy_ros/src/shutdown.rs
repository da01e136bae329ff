//! Clean shutdown on SIGINT/SIGTERM: a flag nodes poll, a wait with timeout, and wakers so
//! poll loops wake up at once.
//!
//! ```
//! use hoppy_ros::Shutdown;
//! let s = Shutdown::new();
//! assert!(!s.is_requested());
//! s.request();
//! assert!(s.is_requested());
//! assert!(s.wait_timeout(std::time::Duration::from_secs(1)));
//! ```

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::Duration;

use crate::{Result, RosError};

#[derive(Debug, Default)]
struct Inner {
    flag: AtomicBool,
    lock: Mutex<()>,
    cv: Condvar,
    wakers: Mutex<Vec<Arc<mio::Waker>>>,
}

/// A shutdown flag shared by a process's nodes and threads.
#[derive(Debug, Clone, Default)]
pub struct Shutdown {
    inner: Arc<Inner>,
}

impl Shutdown {
    /// A new, independent flag.
    pub fn new() -> Shutdown {
        Shutdown::default()
    }

    /// The process-wide flag, set by SIGINT and SIGTERM once [`Self::install_signal_handlers`]
    /// has run (the node builder does that).
    pub fn global() -> Shutdown {
        static GLOBAL: OnceLock<Shutdown> = OnceLock::new();
        GLOBAL.get_or_init(Shutdown::new).clone()
    }

    /// Installs SIGINT/SIGTERM handling for the global flag (idempotent): a small thread
    /// receives the signals and requests shutdown. A second signal while shutting down exits
    /// the process with status 130.
    pub fn install_signal_handlers() -> Result<Shutdown> {
        static INSTALLED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
        let global = Self::global();
        let outcome = INSTALLED.get_or_init(|| {
            use signal_hook::consts::{SIGINT, SIGTERM};
            let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
                .map_err(|e| e.to_string())?;
            let flag = global.clone();
            std::thread::Builder::new()
                .name("hoppy-signals".into())
                .spawn(move || {
                    for sig in signals.forever() {
                        if flag.is_requested() {
                            std::process::exit(130);
                        }
                        tracing::info!(signal = sig, "shutdown requested");
                        flag.request();
                    }
                })
                .map(|_| ())
                .map_err(|e| e.to_string())
        });
        match outcome {
            Ok(()) => Ok(global),
            Err(reason) => Err(RosError::Io {
                what: "installing signal handlers".into(),
                source: std::io::Error::other(reason.clone()),
            }),
        }
    }

    /// Requests shutdown and wakes every waiter.
    pub fn request(&self) {
        self.inner.flag.store(true, Ordering::Release);
        let _guard = self.inner.lock.lock().unwrap_or_else(|e| e.into_inner());
        self.inner.cv.notify_all();
        for w in self
            .inner
            .wakers
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
        {
            if let Err(e) = w.wake() {
                tracing::warn!(error = %e, "cannot wake a poll loop for shutdown");
            }
        }
    }

    /// Whether shutdown was requested.
    pub fn is_requested(&self) -> bool {
        self.inner.flag.load(Ordering::Acquire)
    }

    /// Waits up to `timeout` for shutdown; returns whether it was requested.
    pub fn wait_timeout(&self, timeout: Duration) -> bool {
        let guard = self.inner.lock.lock().unwrap_or_else(|e| e.into_inner());
        if self.is_requested() {
            return true;
        }
        let _ = self
            .inner
            .cv
            .wait_timeout_while(guard, timeout, |_| !self.is_requested());
        self.is_requested()
    }

    /// Wakes `waker` when shutdown is requested (at once if it already was).
    pub fn add_waker(&self, waker: Arc<mio::Waker>) {
        if self.is_requested() {
            let _ = waker.wake();
        }
        self.inner
            .wakers
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(waker);
    }
}
