//! A driver + fake microcontroller rig over a real pseudo-terminal.

use hoppy_driver_node::clock::{Clock, MonotonicClock};
use hoppy_driver_node::core::{DriverCore, DriverParams, LinkState, SensorSample};
use hoppy_driver_node::fake_mcu::FakeMcu;
use hoppy_driver_node::link::DriverLink;
use hoppy_driver_node::transport::SerialConnector;
use hoppy_test_support::TempDir;
use std::time::{Duration, Instant};

/// Rigs in one test binary run one at a time: each is two 1 kHz loops with timing
/// bounds, and the CI machine has 2 cores.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The rig: a fake MCU behind a symlink, the driver connected to the symlink.
pub struct Rig {
    pub mcu: FakeMcu,
    pub link: DriverLink<SerialConnector>,
    pub clock: MonotonicClock,
    pub samples: Vec<SensorSample>,
    _dir: TempDir,
    _serial: std::sync::MutexGuard<'static, ()>,
}

pub fn params(port: &str) -> DriverParams {
    let mut p = DriverParams::default();
    p.link.port = port.to_string();
    p
}

impl Rig {
    pub fn new(tag: &str) -> Self {
        Self::with_params(tag, |_| {})
    }

    pub fn with_params(tag: &str, f: impl FnOnce(&mut DriverParams)) -> Self {
        let serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
        let dir = TempDir::new(&format!("driver_{tag}"));
        let link_path = dir.path().join("mcu");
        let mcu = FakeMcu::open(Some(&link_path)).unwrap();
        let mut p = params(&link_path.display().to_string());
        f(&mut p);
        let connector = SerialConnector {
            path: p.link.port.clone(),
            baud: p.link.baud,
            read_timeout: Duration::from_millis(p.link.read_timeout_ms),
        };
        let core = DriverCore::new(p).unwrap();
        Self {
            mcu,
            link: DriverLink::new(connector, core),
            clock: MonotonicClock::new(),
            samples: Vec::new(),
            _dir: dir,
            _serial: serial,
        }
    }

    /// Steps the driver for `ms` milliseconds of wall time, calling `each` after every step.
    pub fn run_ms(&mut self, ms: u64, mut each: impl FnMut(&mut DriverLink<SerialConnector>, u64)) {
        let end = Instant::now() + Duration::from_millis(ms);
        while Instant::now() < end {
            let s = self.link.step(&self.clock);
            self.samples.extend(s);
            let now = self.clock.now_ns();
            each(&mut self.link, now);
            self.link.flush(&self.clock);
        }
    }

    /// Steps until `cond` holds or `timeout_ms` passes; returns whether it held.
    pub fn run_until(
        &mut self,
        timeout_ms: u64,
        mut cond: impl FnMut(&DriverLink<SerialConnector>) -> bool,
    ) -> bool {
        let end = Instant::now() + Duration::from_millis(timeout_ms);
        while Instant::now() < end {
            let s = self.link.step(&self.clock);
            self.samples.extend(s);
            if cond(&self.link) {
                return true;
            }
        }
        false
    }

    /// Streaming, calibrated, enabled.
    pub fn ready(&mut self) {
        // A stall of the host longer than `sensor_timeout_ms` (20 ms) between the handshake
        // and the calibration drops the link, as it must; seen once on a loaded 2-core VM.
        // The setup then waits for the stream again rather than failing the fault test.
        for attempt in 1..=3 {
            assert!(
                self.run_until(3000, |l| l.core().link() == LinkState::Streaming),
                "no handshake: {:?}",
                self.link.core().diagnostics(self.clock.now_ns())
            );
            self.run_ms(20, |_, _| {});
            let now = self.clock.now_ns();
            let core = self.link.core_mut();
            match core.calibrate(now).and_then(|_| core.set_enable(now, true)) {
                Ok(()) => {
                    self.link.flush(&self.clock);
                    return;
                }
                Err(e) if attempt < 3 && self.link.core().link() != LinkState::Streaming => {
                    eprintln!("rig setup: the link dropped before enabling ({e}); again");
                }
                Err(e) => panic!(
                    "rig setup: {e}: {:?}",
                    self.link.core().diagnostics(self.clock.now_ns())
                ),
            }
        }
    }

    pub fn now(&self) -> u64 {
        self.clock.now_ns()
    }
}
