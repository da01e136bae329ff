//! A fake microcontroller: speaks the protocol on a pseudo-terminal at its own 1 kHz clock,
//! with a [`Plant`] behind it and fault injection on command.
//!
//! ```no_run
//! # use hoppy_driver_node::fake_mcu::{FakeMcu, Fault};
//! let mcu = FakeMcu::open(Some(std::path::Path::new("/tmp/hoppy_mcu")))?;
//! println!("{}", mcu.path().display()); // /dev/pts/N; /tmp/hoppy_mcu links to it
//! mcu.inject(Fault::Drop(5));
//! # Ok::<(), hoppy_driver_node::DriverError>(())
//! ```

mod cli;
mod faults;
mod firmware;
mod plant;

pub use cli::{run_cli, serve_cli};
pub use faults::Fault;
pub use firmware::{Firmware, FirmwareConfig, FirmwareStats};
pub use plant::{Plant, PlantReading, TrivialPlant};

use crate::DriverError;
use serde::Serialize;
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::{debug, warn};

/// What the fake microcontroller did, including every injected fault.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct McuStats {
    /// Firmware time, us.
    pub t_us: u64,
    /// Control ticks run.
    pub ticks: u64,
    /// Frames written to the port.
    pub frames_sent: u64,
    /// Bytes that could not be written (nobody reading, buffer full).
    pub bytes_overflowed: u64,
    /// Sensor frames dropped on purpose.
    pub dropped: u64,
    /// Sensor frames corrupted on purpose.
    pub corrupted: u64,
    /// Sensor frames truncated on purpose.
    pub truncated: u64,
    /// Garbage bursts sent.
    pub garbage_bursts: u64,
    /// Host frames corrupted on purpose.
    pub corrupted_rx: u64,
    /// Delays injected.
    pub delays: u64,
    /// Stalls injected.
    pub stalls: u64,
    /// Disconnects injected.
    pub disconnects: u64,
    /// Fault-flag episodes injected.
    pub fault_flags: u64,
    /// Resets injected.
    pub resets: u64,
    /// Firmware counters (since the last reset).
    pub firmware: FirmwareStats,
    /// Volts applied on the last tick.
    pub outputs: [f64; 2],
    /// Ticks with non-zero output.
    pub live_ticks: u64,
    /// Time from the last injected fault to the first tick with zero output, us (`None`
    /// until the outputs are zero after it).
    pub zero_latency_us: Option<u64>,
}

enum Control {
    Inject(Fault),
    Mark,
    /// Asks for [`Plant::truth`]; answered on the next tick.
    Truth(Sender<serde_json::Value>),
}

struct Shared {
    path: Mutex<PathBuf>,
    boot: Mutex<Option<Instant>>,
    stats: Mutex<McuStats>,
    stop: AtomicBool,
}

/// Handle to a running fake microcontroller; stops it when dropped.
pub struct FakeMcu {
    shared: Arc<Shared>,
    ctrl: Sender<Control>,
    link: Option<PathBuf>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for FakeMcu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FakeMcu")
            .field("path", &self.path())
            .finish()
    }
}

struct Pty {
    master: OwnedFd,
    // Kept open so that the pts device exists and stays raw while no driver has it open.
    _slave: OwnedFd,
    path: PathBuf,
}

fn io_err(what: &str, e: impl std::fmt::Display) -> DriverError {
    DriverError::Port {
        path: what.to_string(),
        reason: e.to_string(),
    }
}

fn open_pty(link: Option<&Path>) -> Result<Pty, DriverError> {
    use nix::fcntl::{fcntl, FcntlArg, OFlag};
    use nix::sys::termios;
    let pty = nix::pty::openpty(None, None).map_err(|e| io_err("openpty", e))?;
    // Raw from the start: no echo, no line buffering, no CR/LF mangling.
    let mut t = termios::tcgetattr(pty.slave.as_fd()).map_err(|e| io_err("tcgetattr", e))?;
    termios::cfmakeraw(&mut t);
    termios::tcsetattr(pty.slave.as_fd(), termios::SetArg::TCSANOW, &t)
        .map_err(|e| io_err("tcsetattr", e))?;
    fcntl(pty.master.as_fd(), FcntlArg::F_SETFL(OFlag::O_NONBLOCK))
        .map_err(|e| io_err("fcntl", e))?;
    let path = nix::unistd::ttyname(pty.slave.as_fd()).map_err(|e| io_err("ttyname", e))?;
    if let Some(link) = link {
        // Atomically point the link at the new pty.
        let tmp = link.with_extension(format!("tmp{}", std::process::id()));
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&path, &tmp)
            .map_err(|e| io_err(&tmp.display().to_string(), e))?;
        std::fs::rename(&tmp, link).map_err(|e| io_err(&link.display().to_string(), e))?;
    }
    Ok(Pty {
        master: pty.master,
        _slave: pty.slave,
        path,
    })
}

impl FakeMcu {
    /// Starts a fake microcontroller with a [`TrivialPlant`] on a new pseudo-terminal;
    /// `link`, if given, becomes a symlink to it (and follows it across `disconnect`).
    ///
    /// # Errors
    /// [`DriverError::Port`] if the pseudo-terminal or the link cannot be made.
    pub fn open(link: Option<&Path>) -> Result<Self, DriverError> {
        Self::open_with(
            link,
            Box::new(TrivialPlant::default()),
            FirmwareConfig::default(),
        )
    }

    /// Same with a plant and firmware facts of your choice.
    ///
    /// # Errors
    /// As [`open`](Self::open).
    pub fn open_with(
        link: Option<&Path>,
        plant: Box<dyn Plant>,
        config: FirmwareConfig,
    ) -> Result<Self, DriverError> {
        let pty = open_pty(link)?;
        let shared = Arc::new(Shared {
            path: Mutex::new(pty.path.clone()),
            boot: Mutex::new(None),
            stats: Mutex::new(McuStats::default()),
            stop: AtomicBool::new(false),
        });
        let (tx, rx) = channel();
        let link_owned = link.map(Path::to_path_buf);
        let sh = Arc::clone(&shared);
        let lk = link_owned.clone();
        let thread = std::thread::Builder::new()
            .name("fake-mcu".into())
            .spawn(move || Runner::new(pty, lk, plant, config, sh, rx).run())
            .map_err(|e| io_err("thread", e))?;
        Ok(Self {
            shared,
            ctrl: tx,
            link: link_owned,
            thread: Some(thread),
        })
    }

    /// The current pseudo-terminal path (changes after a `disconnect`).
    pub fn path(&self) -> PathBuf {
        self.shared
            .path
            .lock()
            .map(|p| p.clone())
            .unwrap_or_default()
    }

    /// The symlink, if one was asked for.
    pub fn link(&self) -> Option<&Path> {
        self.link.as_deref()
    }

    /// Injects a fault (applied on the next tick).
    pub fn inject(&self, fault: Fault) {
        let _ = self.ctrl.send(Control::Inject(fault));
    }

    /// Starts a zero-output latency measurement now without injecting anything (for faults
    /// raised on the host side): see [`McuStats::zero_latency_us`].
    pub fn mark(&self) {
        let _ = self.ctrl.send(Control::Mark);
    }

    /// The plant's own view of the robot ([`Plant::truth`]), answered by the firmware thread
    /// on its next tick; `None` if it does not answer within `timeout`.
    pub fn plant_truth(&self, timeout: Duration) -> Option<serde_json::Value> {
        let (tx, rx) = channel();
        self.ctrl.send(Control::Truth(tx)).ok()?;
        rx.recv_timeout(timeout).ok()
    }

    /// The instant the firmware clock (`t_us`) counts from (changes on `reset`); `None`
    /// before the first tick.
    pub fn boot_instant(&self) -> Option<Instant> {
        self.shared.boot.lock().ok().and_then(|b| *b)
    }

    /// A copy of the counters.
    pub fn stats(&self) -> McuStats {
        self.shared.stats.lock().map(|s| *s).unwrap_or_default()
    }
}

impl Drop for FakeMcu {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(link) = &self.link {
            let _ = std::fs::remove_file(link);
        }
    }
}

/// Pending fault state of the runner.
#[derive(Default)]
struct Pending {
    drop: u32,
    corrupt: u32,
    truncate: u32,
    corrupt_rx: u32,
    delay_until: Option<Instant>,
    stall_until: Option<Instant>,
    reopen_at: Option<Instant>,
    fault_until: Option<(Instant, u8)>,
    mark_us: Option<u64>,
}

struct Runner {
    pty: Option<Pty>,
    link: Option<PathBuf>,
    plant: Box<dyn Plant>,
    config: FirmwareConfig,
    firmware: Firmware,
    shared: Arc<Shared>,
    rx: Receiver<Control>,
    boot: Instant,
    count_offset: [i32; 2],
    last_counts: [i32; 2],
    pending: Pending,
    delayed: Vec<u8>,
    rng: u64,
    stats: McuStats,
}

impl Runner {
    fn new(
        pty: Pty,
        link: Option<PathBuf>,
        plant: Box<dyn Plant>,
        config: FirmwareConfig,
        shared: Arc<Shared>,
        rx: Receiver<Control>,
    ) -> Self {
        Self {
            pty: Some(pty),
            link,
            plant,
            config,
            firmware: Firmware::new(config),
            shared,
            rx,
            boot: Instant::now(),
            count_offset: [0; 2],
            last_counts: [0; 2],
            pending: Pending::default(),
            delayed: Vec::new(),
            rng: 0x2545_F491_4F6C_DD1D,
            stats: McuStats::default(),
        }
    }

    fn rand(&mut self) -> u64 {
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 7;
        self.rng ^= self.rng << 17;
        self.rng
    }

    fn run(mut self) {
        let period = Duration::from_millis(1);
        let mut next = Instant::now();
        while !self.shared.stop.load(Ordering::SeqCst) {
            next += period;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else if now - next > Duration::from_millis(50) {
                next = now; // far behind (machine busy): do not burst to catch up
            }
            self.tick(Instant::now());
        }
    }

    fn now_us(&self, at: Instant) -> u64 {
        at.duration_since(self.boot).as_micros() as u64
    }

    fn apply(&mut self, fault: Fault, at: Instant) {
        debug!(%fault, "fake mcu: inject");
        let p = &mut self.pending;
        p.mark_us = Some(at.duration_since(self.boot).as_micros() as u64);
        self.stats.zero_latency_us = None;
        let ms = |m: u64| at + Duration::from_millis(m);
        match fault {
            Fault::Drop(n) => p.drop += n,
            Fault::Corrupt(n) => p.corrupt += n,
            Fault::Truncate(n) => p.truncate += n,
            Fault::CorruptRx(n) => p.corrupt_rx += n,
            Fault::Garbage(n) => {
                let mut g: Vec<u8> = (0..n).map(|_| self.rand() as u8).collect();
                g.push(0);
                self.stats.garbage_bursts += 1;
                self.write(&g);
            }
            Fault::Delay(m) => {
                self.stats.delays += 1;
                self.pending.delay_until = Some(ms(m));
            }
            Fault::Stall(m) => {
                self.stats.stalls += 1;
                self.pending.stall_until = Some(ms(m));
            }
            Fault::Disconnect(m) => {
                self.stats.disconnects += 1;
                self.pty = None;
                self.delayed.clear();
                self.pending.reopen_at = Some(ms(m));
            }
            Fault::FaultFlag { bits, ms: m } => {
                self.stats.fault_flags += 1;
                self.pending.fault_until = Some((ms(m), bits));
            }
            Fault::Reset => {
                self.stats.resets += 1;
                self.firmware = Firmware::new(self.config);
                self.boot = at;
                self.count_offset = self.last_counts;
                self.pending.mark_us = Some(0);
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) {
        let Some(pty) = &self.pty else { return };
        let mut off = 0;
        while off < bytes.len() {
            match nix::unistd::write(&pty.master, &bytes[off..]) {
                Ok(n) if n > 0 => off += n,
                _ => break,
            }
        }
        self.stats.bytes_overflowed += (bytes.len() - off) as u64;
    }

    fn read_host(&mut self, now_us: u32, replies: &mut Vec<u8>) {
        let mut buf = [0u8; 1024];
        loop {
            let Some(pty) = &self.pty else { return };
            let n = match nix::unistd::read(&pty.master, &mut buf) {
                Ok(n) if n > 0 => n,
                _ => return,
            };
            let bytes = &mut buf[..n];
            if self.pending.corrupt_rx > 0 {
                // Corrupt one byte per received frame (delimiters excluded).
                let mut i = 0;
                while i < n && self.pending.corrupt_rx > 0 {
                    if bytes[i] != 0 {
                        bytes[i] ^= 0x10;
                        if bytes[i] == 0 {
                            bytes[i] = 0x11;
                        }
                        self.pending.corrupt_rx -= 1;
                        self.stats.corrupted_rx += 1;
                        // Skip to the end of this frame.
                        while i < n && bytes[i] != 0 {
                            i += 1;
                        }
                    }
                    i += 1;
                }
            }
            self.firmware.receive(bytes, now_us, replies);
        }
    }

    fn tick(&mut self, at: Instant) {
        while let Ok(c) = self.rx.try_recv() {
            match c {
                Control::Inject(f) => self.apply(f, at),
                Control::Mark => {
                    self.pending.mark_us = Some(self.now_us(at));
                    self.stats.zero_latency_us = None;
                }
                Control::Truth(reply) => {
                    let _ = reply.send(self.plant.truth());
                }
            }
        }
        if let Some(t) = self.pending.reopen_at {
            if at >= t {
                self.pending.reopen_at = None;
                match open_pty(self.link.as_deref()) {
                    Ok(p) => {
                        if let Ok(mut path) = self.shared.path.lock() {
                            path.clone_from(&p.path);
                        }
                        self.pty = Some(p);
                    }
                    Err(e) => {
                        warn!(%e, "fake mcu: cannot reopen pty, retrying");
                        self.pending.reopen_at = Some(at + Duration::from_millis(10));
                    }
                }
            }
        }
        let now_us = self.now_us(at);
        let t32 = now_us as u32;
        let mut out = Vec::new();
        self.read_host(t32, &mut out);

        let faults = match self.pending.fault_until {
            Some((until, bits)) if at < until => bits,
            _ => 0,
        };
        let (volts, status_bits) = self.firmware.outputs(t32, faults);
        let mut reading = self.plant.step(volts, 1e-3);
        self.last_counts = reading.counts;
        reading.counts = [
            reading.counts[0].wrapping_sub(self.count_offset[0]),
            reading.counts[1].wrapping_sub(self.count_offset[1]),
        ];
        self.stats.ticks += 1;
        self.stats.outputs = volts;
        if volts != [0.0; 2] {
            self.stats.live_ticks += 1;
        } else if self.stats.zero_latency_us.is_none() {
            if let Some(mark) = self.pending.mark_us {
                self.stats.zero_latency_us = Some(now_us.saturating_sub(mark));
            }
        }

        let stalled = self.pending.stall_until.is_some_and(|t| at < t);
        if !stalled {
            let mut frame = Vec::new();
            self.firmware
                .emit(t32, &reading, status_bits, faults, &mut frame);
            self.mangle(&mut frame);
            out.extend(frame);
        }
        if !out.is_empty() {
            self.stats.frames_sent += out.iter().filter(|&&b| b == 0).count() as u64;
            if self.pending.delay_until.is_some_and(|t| at < t) {
                self.delayed.extend(out);
            } else {
                let mut all = std::mem::take(&mut self.delayed);
                all.extend(out);
                self.write(&all);
            }
        }
        self.stats.t_us = now_us;
        if let Ok(mut b) = self.shared.boot.lock() {
            *b = Some(self.boot);
        }
        self.stats.firmware = self.firmware.stats();
        if let Ok(mut s) = self.shared.stats.lock() {
            *s = self.stats;
        }
    }

    /// Applies drop/corrupt/truncate to one outgoing sensor frame.
    fn mangle(&mut self, frame: &mut Vec<u8>) {
        if frame.len() < 3 || !self.firmware.streaming() {
            return;
        }
        if self.pending.drop > 0 {
            self.pending.drop -= 1;
            self.stats.dropped += 1;
            frame.clear();
        } else if self.pending.corrupt > 0 {
            self.pending.corrupt -= 1;
            self.stats.corrupted += 1;
            let i = (self.rand() % (frame.len() as u64 - 1)) as usize;
            let k = (self.rand() % 8) as u32;
            let orig = frame[i];
            let mut b = orig ^ (1 << k);
            if b == 0 {
                b = orig ^ (1 << ((k + 1) % 8));
            }
            frame[i] = b;
        } else if self.pending.truncate > 0 {
            self.pending.truncate -= 1;
            self.stats.truncated += 1;
            let keep = frame.len() / 2;
            frame.truncate(keep);
            frame.push(0);
        }
    }
}
