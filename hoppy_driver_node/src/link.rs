//! [`DriverLink`]: the I/O loop around [`DriverCore`]: owns the port, the codec and the
//! reconnect backoff. ROS-free; the node and the tests drive it with [`DriverLink::step`].

use crate::clock::Clock;
use crate::core::{CoreEvent, DriverCore, SensorSample};
use crate::protocol::{Decoder, Encoder, DELIMITER};
use crate::transport::{Backoff, Connector, Transport};
use std::time::Duration;
use tracing::{info, warn};

/// Port + codec + core.
pub struct DriverLink<C: Connector> {
    connector: C,
    port: Option<C::Port>,
    decoder: Decoder,
    encoder: Encoder,
    core: DriverCore,
    backoff: Backoff,
    next_attempt_ns: u64,
    rx: Vec<u8>,
    tx: Vec<u8>,
    connect_failures: u64,
}

impl<C: Connector> DriverLink<C> {
    /// A link that will connect on the first [`step`](Self::step).
    pub fn new(connector: C, core: DriverCore) -> Self {
        let l = &core.params().link;
        let backoff = Backoff::new(l.reconnect_min_ms, l.reconnect_max_ms);
        Self {
            connector,
            port: None,
            decoder: Decoder::new(),
            encoder: Encoder::new(),
            core,
            backoff,
            next_attempt_ns: 0,
            rx: vec![0; 4096],
            tx: Vec::with_capacity(256),
            connect_failures: 0,
        }
    }

    /// The core (state, diagnostics).
    pub fn core(&self) -> &DriverCore {
        &self.core
    }

    /// The core, to pass host commands (`set_command`, `set_enable`, `set_estop`,
    /// `calibrate`); call [`flush`](Self::flush) or `step` afterwards to send what they queued.
    pub fn core_mut(&mut self) -> &mut DriverCore {
        &mut self.core
    }

    /// Whether a port is open.
    pub fn connected(&self) -> bool {
        self.port.is_some()
    }

    /// Failed connection attempts so far.
    pub fn connect_failures(&self) -> u64 {
        self.connect_failures
    }

    /// One iteration: connect if due, read what arrived (blocking at most the port's read
    /// timeout, or sleeping 1 ms while disconnected), run the core's timers, write its
    /// frames. Returns the samples to publish.
    pub fn step(&mut self, clock: &dyn Clock) -> Vec<SensorSample> {
        if self.port.is_none() {
            let now = clock.now_ns();
            if now >= self.next_attempt_ns {
                self.try_connect(now);
            }
            if self.port.is_none() {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        if let Some(port) = self.port.as_mut() {
            match port.read(&mut self.rx) {
                Ok(n) => {
                    self.decoder.push(&self.rx[..n]);
                    let now = clock.now_ns();
                    while let Some(r) = self.decoder.next_frame() {
                        match r {
                            Ok(frame) => self.core.on_frame(now, &frame),
                            Err(e) => self.core.on_decode_error(now, &e),
                        }
                    }
                }
                Err(e) => self.lose_port(clock.now_ns(), &e.to_string()),
            }
        }
        self.core.set_decoder_stats(*self.decoder.stats());
        self.core.poll(clock.now_ns());
        self.flush(clock)
    }

    /// Sends the frames the core queued and handles its reconnect requests; returns the
    /// samples among its events.
    pub fn flush(&mut self, clock: &dyn Clock) -> Vec<SensorSample> {
        let mut samples = Vec::new();
        for ev in self.core.take_events() {
            match ev {
                CoreEvent::Send(payload) => {
                    if self.port.is_none() {
                        continue;
                    }
                    self.tx.clear();
                    self.encoder.encode(payload, &mut self.tx);
                    if let Some(port) = self.port.as_mut() {
                        if let Err(e) = port.write_all(&self.tx) {
                            self.lose_port(clock.now_ns(), &e.to_string());
                        }
                    }
                }
                CoreEvent::Sample(s) => samples.push(s),
                CoreEvent::Reconnect { reason } => {
                    warn!(%reason, "reconnecting");
                    self.port = None;
                    let now = clock.now_ns();
                    self.core.on_disconnected(now, &reason);
                    self.schedule_reconnect(now);
                }
            }
        }
        samples
    }

    fn try_connect(&mut self, now: u64) {
        match self.connector.connect() {
            Ok(mut port) => {
                info!(port = %self.connector.describe(), "port open");
                // A leading delimiter flushes any partial frame in the receiver.
                if port.write_all(&[DELIMITER]).is_err() {
                    self.connect_failed(now, "write failed right after open");
                    return;
                }
                self.port = Some(port);
                self.backoff.reset();
                self.decoder.reset_stream();
                self.core.set_reconnect_delay_ms(0);
                self.core.on_connected(now);
            }
            Err(e) => self.connect_failed(now, &e.to_string()),
        }
    }

    fn connect_failed(&mut self, now: u64, reason: &str) {
        self.connect_failures += 1;
        if self.connect_failures == 1 || self.connect_failures % 20 == 0 {
            warn!(port = %self.connector.describe(), reason, failures = self.connect_failures, "cannot open port");
        }
        self.core.on_disconnected(now, reason);
        self.schedule_reconnect(now);
    }

    fn schedule_reconnect(&mut self, now: u64) {
        let delay = self.backoff.next_delay_ms();
        self.core.set_reconnect_delay_ms(delay);
        self.next_attempt_ns = now + delay * 1_000_000;
    }

    fn lose_port(&mut self, now: u64, reason: &str) {
        warn!(reason, "port lost");
        self.port = None;
        self.core.on_disconnected(now, reason);
        self.schedule_reconnect(now);
    }
}
