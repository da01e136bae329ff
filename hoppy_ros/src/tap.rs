//! A recording tap: copies of the samples a node publishes (or receives), streamed to a
//! recorder in another process on this machine over a Unix socket, not through DDS.
//!
//! Why: a DDS recorder is one more reliable reader of every 1 kHz sample. The writer serves one
//! more reader and a third process wakes at every sample, which measurably delays a control
//! loop on a small machine (see the root README). The tap costs the publishing thread one CDR
//! encoding and a copy into a buffer; a background thread sends the batch every few
//! milliseconds. It never blocks the publisher: when the recorder falls behind and the buffer
//! is full, samples are dropped and counted. This is the same idea as rosbag2's recorder
//! composed into the publishing process, across a process boundary.
//!
//! Wire format, one frame per sample, little endian:
//! `u32 frame_len` (bytes after this field), `u16 topic_len`, topic (UTF-8), `u64 log_time_ns`,
//! `u64 publish_time_ns`, then the sample as CDR with its 4-byte encapsulation header (what a
//! bag stores).

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use hoppy_msgs::RosMessage;
use serde::Serialize;

use crate::cdr::to_cdr;
use crate::error::{Result, RosError};
use crate::node::Publisher;

/// How often the sender thread hands the batch to the socket.
const SEND_PERIOD: Duration = Duration::from_millis(5);

/// Most bytes waiting for the recorder before samples are dropped (~15 s of the simulator's
/// 1 kHz topics).
const MAX_PENDING: usize = 16 << 20;

/// Longest frame a reader accepts (a sample is far smaller; a larger length is corruption).
pub const MAX_FRAME: usize = 16 << 20;

/// Bytes of a frame after its length field that are not the sample: topic length, log and
/// publish times.
const FRAME_FIXED: usize = 2 + 16;

struct Shared {
    pending: Mutex<Vec<u8>>,
    dropped: AtomicU64,
    sent: AtomicU64,
    stop: AtomicBool,
    broken: AtomicBool,
}

impl Shared {
    fn drop_one(&self) {
        self.dropped.fetch_add(1, Ordering::Relaxed);
    }
}

/// The publishing side of a tap.
pub struct Tap {
    shared: Arc<Shared>,
    sender: Option<JoinHandle<()>>,
}

impl Tap {
    /// Connects to the recorder listening on the Unix socket `path`.
    pub fn connect(path: &Path) -> Result<Tap> {
        let stream = UnixStream::connect(path).map_err(|e| RosError::Tap {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::start(path, Some(stream))
    }

    /// A tap whose recorder may not be listening yet (processes of a launch start in any
    /// order): the sender thread connects when it can, retrying every 100 ms, and samples wait
    /// in the buffer meanwhile (up to its limit, then they are dropped and counted).
    pub fn connect_when_ready(path: &Path) -> Result<Tap> {
        Self::start(path, UnixStream::connect(path).ok())
    }

    fn start(path: &Path, stream: Option<UnixStream>) -> Result<Tap> {
        let shared = Arc::new(Shared {
            pending: Mutex::new(Vec::with_capacity(1 << 16)),
            dropped: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            broken: AtomicBool::new(false),
        });
        let s = shared.clone();
        let target = path.to_path_buf();
        let sender = std::thread::Builder::new()
            .name("hoppy-tap".into())
            .spawn(move || send_loop(stream, &target, &s))
            .map_err(|e| RosError::Tap {
                path: path.display().to_string(),
                reason: format!("starting the sender thread: {e}"),
            })?;
        Ok(Tap {
            shared,
            sender: Some(sender),
        })
    }

    /// Queues a copy of `msg` on `topic`; never blocks on the recorder. A sample that cannot
    /// be encoded, or that finds the buffer full or the recorder gone, is counted as dropped.
    pub fn record<T: Serialize>(&self, topic: &str, log_ns: u64, publish_ns: u64, msg: &T) {
        if self.shared.broken.load(Ordering::Relaxed) {
            return self.shared.drop_one();
        }
        let Ok(sample) = to_cdr(msg) else {
            return self.shared.drop_one();
        };
        let Ok(topic_len) = u16::try_from(topic.len()) else {
            return self.shared.drop_one();
        };
        let frame_len = FRAME_FIXED + topic.len() + sample.len();
        let mut pending = match self.shared.pending.lock() {
            Ok(p) => p,
            Err(poisoned) => poisoned.into_inner(),
        };
        if pending.len() + 4 + frame_len > MAX_PENDING {
            return self.shared.drop_one();
        }
        pending.extend_from_slice(&(frame_len as u32).to_le_bytes());
        pending.extend_from_slice(&topic_len.to_le_bytes());
        pending.extend_from_slice(topic.as_bytes());
        pending.extend_from_slice(&log_ns.to_le_bytes());
        pending.extend_from_slice(&publish_ns.to_le_bytes());
        pending.extend_from_slice(&sample);
    }

    /// [`Self::record`] with the wall clock as publish time, as a DDS writer's source timestamp
    /// (for a sample published or received now).
    pub fn record_now<T: Serialize>(&self, topic: &str, log_ns: u64, msg: &T) {
        self.record(topic, log_ns, wall_ns(), msg);
    }

    /// Samples handed to the socket so far.
    pub fn sent(&self) -> u64 {
        self.shared.sent.load(Ordering::Relaxed)
    }

    /// Samples dropped: buffer full, recorder gone, or not encodable.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }
}

impl Drop for Tap {
    /// Sends what is queued, then closes the socket (the recorder sees the end of the stream).
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.sender.take() {
            let _ = t.join();
        }
    }
}

/// Publishes `msg` on `publisher`, after giving `tap` (if any) a copy logged at `log_ns`.
pub fn publish_tapped<T: RosMessage>(
    publisher: &Publisher<T>,
    tap: Option<&Tap>,
    log_ns: u64,
    msg: T,
) -> Result<()> {
    if let Some(t) = tap {
        t.record_now(publisher.topic(), log_ns, &msg);
    }
    publisher.publish(msg)
}

/// The wall clock (ns since the Unix epoch).
fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Number of frames in a batch of whole frames.
fn count_frames(mut bytes: &[u8]) -> u64 {
    let mut n = 0;
    while let Some(len) = bytes.get(..4) {
        let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]) as usize;
        bytes = bytes.get(4 + len..).unwrap_or(&[]);
        n += 1;
    }
    n
}

/// How often an unconnected tap retries its recorder.
const CONNECT_RETRY: Duration = Duration::from_millis(100);

fn send_loop(stream: Option<UnixStream>, path: &Path, shared: &Shared) {
    let mut batch = Vec::with_capacity(1 << 16);
    let mut stream = stream;
    let mut next_try = std::time::Instant::now();
    loop {
        let stopping = shared.stop.load(Ordering::Relaxed);
        let Some(conn) = stream.as_mut() else {
            if stopping {
                return;
            }
            if std::time::Instant::now() >= next_try {
                stream = UnixStream::connect(path).ok();
                next_try = std::time::Instant::now() + CONNECT_RETRY;
                if stream.is_some() {
                    tracing::info!(socket = %path.display(), "recording tap connected");
                    continue;
                }
            }
            std::thread::sleep(SEND_PERIOD);
            continue;
        };
        {
            let mut pending = match shared.pending.lock() {
                Ok(p) => p,
                Err(poisoned) => poisoned.into_inner(),
            };
            std::mem::swap(&mut *pending, &mut batch);
        }
        if !batch.is_empty() {
            let frames = count_frames(&batch);
            if let Err(e) = conn.write_all(&batch) {
                tracing::warn!(error = %e, "recording tap: the recorder went away; not recording");
                shared.broken.store(true, Ordering::Relaxed);
                shared.dropped.fetch_add(frames, Ordering::Relaxed);
                return;
            }
            shared.sent.fetch_add(frames, Ordering::Relaxed);
            batch.clear();
        }
        if stopping {
            let _ = conn.flush();
            return;
        }
        std::thread::sleep(SEND_PERIOD);
    }
}

/// One sample read from a tap.
#[derive(Debug, Clone, PartialEq)]
pub struct TapFrame {
    /// Topic it was published (or received) on.
    pub topic: String,
    /// Log time (ns): when the node published or received it, on the node's clock.
    pub log_ns: u64,
    /// Publish time (ns): the wall clock when it was published or received.
    pub publish_ns: u64,
    /// The sample as CDR with its encapsulation header.
    pub cdr: Vec<u8>,
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut word = [0u8; 8];
    word.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(word)
}

/// Splits complete frames off the front of `buf` (bytes read from a tap so far); leaves an
/// incomplete trailing frame in `buf`. A frame that cannot be valid is an error naming why.
pub fn take_frames(buf: &mut Vec<u8>) -> Result<Vec<TapFrame>> {
    let bad = |reason: String| RosError::Tap {
        path: "stream".into(),
        reason,
    };
    let mut frames = Vec::new();
    let mut at = 0;
    while let Some(head) = buf.get(at..at + 4) {
        let len = u32::from_le_bytes([head[0], head[1], head[2], head[3]]) as usize;
        if !(FRAME_FIXED + 4..=MAX_FRAME).contains(&len) {
            return Err(bad(format!("frame length {len} out of range")));
        }
        let Some(f) = buf.get(at + 4..at + 4 + len) else {
            break;
        };
        let topic_len = u16::from_le_bytes([f[0], f[1]]) as usize;
        if FRAME_FIXED + topic_len + 4 > len {
            return Err(bad(format!(
                "topic length {topic_len} does not fit a {len}-byte frame"
            )));
        }
        let topic = std::str::from_utf8(&f[2..2 + topic_len])
            .map_err(|e| bad(format!("topic is not UTF-8: {e}")))?
            .to_string();
        frames.push(TapFrame {
            topic,
            log_ns: u64_at(f, 2 + topic_len),
            publish_ns: u64_at(f, 2 + topic_len + 8),
            cdr: f[FRAME_FIXED + topic_len..].to_vec(),
        });
        at += 4 + len;
    }
    buf.drain(..at);
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::std_msgs::Float64;
    use std::io::Read;
    use std::os::unix::net::UnixListener;

    fn temp_socket(name: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("hoppy_tap_{}_{name}.sock", std::process::id()));
        let _ = std::fs::remove_file(&p);
        p
    }

    fn frame(topic: &str, v: f64) -> Vec<u8> {
        let body = v.to_le_bytes();
        let len = FRAME_FIXED + topic.len() + 4 + body.len();
        let mut f = Vec::new();
        f.extend_from_slice(&(len as u32).to_le_bytes());
        f.extend_from_slice(&(topic.len() as u16).to_le_bytes());
        f.extend_from_slice(topic.as_bytes());
        f.extend_from_slice(&7u64.to_le_bytes());
        f.extend_from_slice(&8u64.to_le_bytes());
        f.extend_from_slice(&[0, 1, 0, 0]);
        f.extend_from_slice(&body);
        f
    }

    #[test]
    fn samples_arrive_in_order_with_their_times_and_cdr() {
        let path = temp_socket("order");
        let listener = UnixListener::bind(&path).expect("bind");
        let tap = Tap::connect(&path).expect("connect");
        let (mut conn, _) = listener.accept().expect("accept");
        for k in 0..1000u64 {
            tap.record("/x", k * 1_000_000, k, &Float64 { data: k as f64 });
        }
        drop(tap); // flushes and closes
        let mut buf = Vec::new();
        conn.read_to_end(&mut buf).expect("read");
        let frames = take_frames(&mut buf).expect("frames");
        assert!(buf.is_empty(), "{} bytes left over", buf.len());
        assert_eq!(frames.len(), 1000);
        for (k, f) in frames.iter().enumerate() {
            let k = k as u64;
            assert_eq!(
                (f.topic.as_str(), f.log_ns, f.publish_ns),
                ("/x", k * 1_000_000, k)
            );
            let mut expected = vec![0x00, 0x01, 0x00, 0x00];
            expected.extend_from_slice(&(k as f64).to_le_bytes());
            assert_eq!(f.cdr, expected);
        }
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn frames_split_across_reads_are_reassembled() {
        let mut stream = frame("/a", 1.0);
        stream.extend(frame("/bb", 2.0));
        let mut buf = Vec::new();
        let mut got = Vec::new();
        for byte in &stream {
            buf.push(*byte);
            got.extend(take_frames(&mut buf).expect("frames"));
        }
        assert_eq!(got.len(), 2);
        assert_eq!(
            (got[0].topic.as_str(), got[1].topic.as_str()),
            ("/a", "/bb")
        );
        assert_eq!((got[1].log_ns, got[1].publish_ns), (7, 8));
        assert!(buf.is_empty());
        assert_eq!(count_frames(&stream), 2);
    }

    #[test]
    fn a_corrupt_stream_is_an_error_naming_what_is_wrong() {
        let mut buf = vec![0xff, 0xff, 0xff, 0x7f, 0, 0];
        let err = take_frames(&mut buf).expect_err("corrupt length");
        assert!(err.to_string().contains("frame length"), "{err}");
        let mut buf = vec![30, 0, 0, 0, 200, 0];
        buf.resize(34, 0);
        let err = take_frames(&mut buf).expect_err("corrupt topic length");
        assert!(err.to_string().contains("topic length"), "{err}");
        let mut buf = frame("/a", 1.0);
        buf[6] = 0xff;
        let err = take_frames(&mut buf).expect_err("bad topic");
        assert!(err.to_string().contains("UTF-8"), "{err}");
    }

    #[test]
    fn a_vanished_recorder_never_blocks_the_publisher() {
        let path = temp_socket("gone");
        let listener = UnixListener::bind(&path).expect("bind");
        let tap = Tap::connect(&path).expect("connect");
        let (conn, _) = listener.accept().expect("accept");
        drop(conn);
        drop(listener);
        // Far more than a socket buffer: the publisher must neither block nor fail.
        for k in 0..200_000u64 {
            tap.record("/x", k, k, &Float64 { data: 0.0 });
        }
        let end = std::time::Instant::now() + Duration::from_secs(5);
        while tap.dropped() == 0 && std::time::Instant::now() < end {
            std::thread::sleep(Duration::from_millis(10));
            tap.record("/x", 0, 0, &Float64 { data: 0.0 });
        }
        assert!(tap.dropped() > 0, "nothing counted as dropped");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn a_recorder_that_starts_later_gets_every_sample() {
        let path = temp_socket("late");
        let tap = Tap::connect_when_ready(&path).expect("tap");
        for k in 0..100u64 {
            tap.record("/x", k, k, &Float64 { data: k as f64 });
        }
        std::thread::sleep(Duration::from_millis(150));
        let listener = UnixListener::bind(&path).expect("bind");
        let (mut conn, _) = listener.accept().expect("accept");
        tap.record("/x", 100, 100, &Float64 { data: 100.0 });
        drop(tap);
        let mut buf = Vec::new();
        conn.read_to_end(&mut buf).expect("read");
        let frames = take_frames(&mut buf).expect("frames");
        let times: Vec<u64> = frames.iter().map(|f| f.log_ns).collect();
        assert_eq!(times, (0..=100).collect::<Vec<_>>());
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn connecting_to_no_recorder_names_the_socket() {
        let path = temp_socket("none");
        let err = Tap::connect(&path).err().expect("no listener");
        assert!(
            err.to_string().contains(&path.display().to_string()),
            "{err}"
        );
    }
}
