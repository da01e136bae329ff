//! The simulator's recording tap (`hoppy_ros::tap`), read once in this process and handed to
//! its consumers: the bag recorder (every sample) and the live view (what it keeps up with).
//!
//! Both would otherwise be DDS readers of every 1 kHz sample, and each such reader measurably
//! delays the simulator-controller loop on a small machine (README, Measured).

use std::io::Read;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use hoppy_ros::tap::{take_frames, TapFrame};

/// The simulator's topics that come through its tap.
pub const TAPPED: [&str; 5] = [
    "/joint_states",
    "/contact",
    "/clock",
    "/tf",
    "/motor_voltage",
];

/// Samples a lossy consumer may fall behind by before it loses the newest ones.
const LOSSY_DEPTH: usize = 4096;

/// How often the accept loop checks for a stop while no simulator has connected.
const ACCEPT_POLL: Duration = Duration::from_millis(2);

enum Out {
    Lossless(Sender<TapFrame>),
    Lossy(SyncSender<TapFrame>),
}

/// One consumer's stream of tapped samples; disconnected when the tap ends.
pub struct TapFeed {
    /// The samples, in order.
    pub frames: Receiver<TapFrame>,
    connected: Arc<AtomicBool>,
}

impl TapFeed {
    /// Whether a node has connected to the tap (if not, its stream will not end by itself).
    pub fn connected(&self) -> bool {
        self.connected.load(Ordering::Relaxed)
    }
}

/// A listening tap socket and the consumers its samples go to.
pub struct TapSource {
    listener: UnixListener,
    path: PathBuf,
    outs: Vec<Out>,
    connected: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
}

/// Listens on `path` for a recording tap, replacing a stale socket file left by a process that
/// died (but not one that is still listening).
pub fn bind_tap(path: &Path) -> Result<UnixListener> {
    if path.exists() {
        if UnixStream::connect(path).is_ok() {
            bail!(
                "recording tap socket {} is in use by another recorder",
                path.display()
            );
        }
        std::fs::remove_file(path)
            .with_context(|| format!("removing the stale socket {}", path.display()))?;
    }
    UnixListener::bind(path).with_context(|| format!("recording tap socket {}", path.display()))
}

impl TapSource {
    /// Listens on `path` (see [`bind_tap`]).
    pub fn listen(path: &Path) -> Result<TapSource> {
        let listener = bind_tap(path)?;
        listener
            .set_nonblocking(true)
            .context("recording tap socket")?;
        Ok(TapSource {
            listener,
            path: path.to_path_buf(),
            outs: Vec::new(),
            connected: Arc::new(AtomicBool::new(false)),
            stop: Arc::new(AtomicBool::new(false)),
        })
    }

    /// The socket's path (the simulator's `tap_socket`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A consumer that gets every sample (the recorder: it keeps up on average, and a bag must
    /// not have gaps).
    pub fn lossless_feed(&mut self) -> TapFeed {
        let (tx, rx) = mpsc::channel();
        self.outs.push(Out::Lossless(tx));
        self.feed(rx)
    }

    /// A consumer that loses samples rather than letting them pile up (a viewer).
    pub fn lossy_feed(&mut self) -> TapFeed {
        let (tx, rx) = mpsc::sync_channel(LOSSY_DEPTH);
        self.outs.push(Out::Lossy(tx));
        self.feed(rx)
    }

    fn feed(&self, frames: Receiver<TapFrame>) -> TapFeed {
        TapFeed {
            frames,
            connected: Arc::clone(&self.connected),
        }
    }

    /// Starts the reader thread: it takes the first node that connects, reads its samples and
    /// hands each to every consumer until the node closes the stream (or a stop before any
    /// node connected). Dropping the handle stops a reader still waiting for a node.
    pub fn start(self) -> Result<TapReader> {
        let stop = Arc::clone(&self.stop);
        let thread = std::thread::Builder::new()
            .name("hoppy-tap-reader".into())
            .spawn(move || self.read_loop())
            .context("starting the tap reader")?;
        Ok(TapReader {
            stop,
            thread: Some(thread),
        })
    }

    fn read_loop(mut self) {
        let mut conn = loop {
            if self.stop.load(Ordering::Relaxed) {
                return;
            }
            match self.listener.accept() {
                Ok((c, _)) => break c,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    std::thread::sleep(ACCEPT_POLL)
                }
                Err(e) => {
                    tracing::error!(error = %e, "recording tap: accept failed");
                    return;
                }
            }
        };
        self.connected.store(true, Ordering::Relaxed);
        if let Err(e) = conn.set_nonblocking(false) {
            tracing::error!(error = %e, "recording tap stream");
            return;
        }
        let mut buf = Vec::new();
        let mut chunk = vec![0u8; 1 << 16];
        loop {
            let n = match conn.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    tracing::error!(error = %e, "recording tap: read failed; its topics stop here");
                    break;
                }
            };
            buf.extend_from_slice(&chunk[..n]);
            let frames = match take_frames(&mut buf) {
                Ok(f) => f,
                Err(e) => {
                    tracing::error!(%e, "recording tap stream corrupt: its topics stop here");
                    break;
                }
            };
            for f in frames {
                self.hand_out(f);
            }
        }
        if !buf.is_empty() {
            tracing::warn!(
                bytes = buf.len(),
                "recording tap ended inside a sample: it is lost"
            );
        }
        let _ = std::fs::remove_file(&self.path);
    }

    fn hand_out(&mut self, f: TapFrame) {
        // A consumer that went away is forgotten; a full lossy one skips this sample.
        self.outs.retain(|out| match out {
            Out::Lossless(tx) => tx.send(f.clone()).is_ok(),
            Out::Lossy(tx) => !matches!(tx.try_send(f.clone()), Err(TrySendError::Disconnected(_))),
        });
    }
}

/// The running reader of a [`TapSource`].
pub struct TapReader {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for TapReader {
    fn drop(&mut self) {
        // A reader with a node connected ends with the node's stream; one still waiting for a
        // node stops here.
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hoppy_ros::msgs::std_msgs::Float64;
    use hoppy_ros::tap::Tap;

    fn socket(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("hoppy_tapsrc_{}_{name}.sock", std::process::id()))
    }

    #[test]
    fn every_consumer_gets_the_samples_and_the_end() {
        let path = socket("fan");
        let _ = std::fs::remove_file(&path);
        let mut src = TapSource::listen(&path).expect("listen");
        let rec = src.lossless_feed();
        let view = src.lossy_feed();
        let _reader = src.start().expect("start");
        assert!(!rec.connected());
        let tap = Tap::connect(&path).expect("connect");
        for k in 0..500u64 {
            tap.record("/joint_states", k, k, &Float64 { data: k as f64 });
        }
        drop(tap);
        let got: Vec<u64> = rec.frames.iter().map(|f| f.log_ns).collect();
        assert_eq!(got, (0..500).collect::<Vec<_>>());
        assert!(rec.connected());
        let seen: Vec<u64> = view.frames.iter().map(|f| f.log_ns).collect();
        assert_eq!(seen.len(), 500);
        assert!(!path.exists(), "the socket is removed when the tap ends");
    }

    #[test]
    fn a_lossy_consumer_that_lags_loses_samples_but_the_recorder_does_not() {
        let path = socket("lag");
        let _ = std::fs::remove_file(&path);
        let mut src = TapSource::listen(&path).expect("listen");
        let rec = src.lossless_feed();
        let view = src.lossy_feed();
        let _reader = src.start().expect("start");
        let tap = Tap::connect(&path).expect("connect");
        let n = (LOSSY_DEPTH * 3) as u64;
        for k in 0..n {
            tap.record("/joint_states", k, k, &Float64 { data: 0.0 });
        }
        drop(tap);
        assert_eq!(rec.frames.iter().count() as u64, n);
        let seen = view.frames.iter().count();
        assert!(seen >= LOSSY_DEPTH && (seen as u64) < n, "{seen}");
    }

    #[test]
    fn a_live_socket_is_not_taken_over() {
        let path = socket("busy");
        let _ = std::fs::remove_file(&path);
        let _first = TapSource::listen(&path).expect("listen");
        let err = TapSource::listen(&path).err().expect("busy");
        assert!(err.to_string().contains("in use"), "{err}");
        drop(_first);
        let _ = std::fs::remove_file(&path);
    }
}
