//! The firmware's protocol behaviour (PROTOCOL.md section 3) as a sans-io state machine,
//! the Rust twin of `firmware/hoppy_proto.c`'s watchdog.

use super::plant::PlantReading;
use crate::protocol::{
    status, Decoder, DeviceInfo, Encoder, Heartbeat, Payload, Sensor, PROTOCOL_VERSION,
};
use serde::Serialize;

/// Fixed facts the fake firmware reports in its handshake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirmwareConfig {
    /// Firmware id.
    pub firmware_id: [u8; crate::protocol::FIRMWARE_ID_LEN],
    /// Counts per revolution x10 [hip, knee].
    pub counts_per_rev_x10: [u32; 2],
    /// Sensor rate, Hz.
    pub sensor_rate_hz: u16,
    /// Watchdog default, ms.
    pub watchdog_ms: u16,
    /// Supply (clamp), mV.
    pub max_mv: i16,
}

impl Default for FirmwareConfig {
    fn default() -> Self {
        Self {
            firmware_id: DeviceInfo::make_firmware_id("fake-mcu-1"),
            counts_per_rev_x10: [7532, 8064],
            sensor_rate_hz: 1000,
            watchdog_ms: 50,
            max_mv: 12_000,
        }
    }
}

/// Counters of the firmware side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FirmwareStats {
    /// Valid frames received.
    pub rx_frames: u64,
    /// Rejected blocks received.
    pub rx_errors: u64,
    /// Commands received.
    pub commands: u64,
    /// Hellos received.
    pub hellos: u64,
    /// Watchdog trips while live (rising edges).
    pub watchdog_trips: u64,
    /// E-stop engages.
    pub estops: u64,
}

/// Firmware state.
#[derive(Debug, Clone)]
pub struct Firmware {
    config: FirmwareConfig,
    decoder: Decoder,
    encoder: Encoder,
    streaming: bool,
    timeout_us: u32,
    last_cmd_us: Option<u32>,
    cmd_mv: [i16; 2],
    enabled: bool,
    estop: bool,
    live: bool,
    last_cmd_seq: u16,
    last_cmd_host_us: u32,
    rx_error: bool,
    last_heartbeat_us: Option<u32>,
    stats: FirmwareStats,
}

impl Firmware {
    /// Just after reset.
    pub fn new(config: FirmwareConfig) -> Self {
        Self {
            timeout_us: u32::from(config.watchdog_ms) * 1000,
            config,
            decoder: Decoder::new(),
            encoder: Encoder::new(),
            streaming: false,
            last_cmd_us: None,
            cmd_mv: [0; 2],
            enabled: false,
            estop: false,
            live: false,
            last_cmd_seq: 0,
            last_cmd_host_us: 0,
            rx_error: false,
            last_heartbeat_us: None,
            stats: FirmwareStats::default(),
        }
    }

    /// Counters.
    pub fn stats(&self) -> FirmwareStats {
        self.stats
    }

    /// Whether Sensor frames are streaming (a Hello was received).
    pub fn streaming(&self) -> bool {
        self.streaming
    }

    /// Bytes from the host; replies (DeviceInfo) are appended to `out`.
    pub fn receive(&mut self, bytes: &[u8], now_us: u32, out: &mut Vec<u8>) {
        self.decoder.push(bytes);
        while let Some(r) = self.decoder.next_frame() {
            let Ok(frame) = r else {
                self.stats.rx_errors += 1;
                self.rx_error = true;
                continue;
            };
            self.stats.rx_frames += 1;
            match frame.payload {
                Payload::Hello(h) => {
                    self.stats.hellos += 1;
                    if h.watchdog_ms != 0 {
                        self.timeout_us = u32::from(h.watchdog_ms.clamp(5, 1000)) * 1000;
                    }
                    self.streaming = true;
                    let c = self.config;
                    self.encoder.encode(
                        Payload::DeviceInfo(DeviceInfo {
                            t_us: now_us,
                            firmware_id: c.firmware_id,
                            hip_cpr_x10: c.counts_per_rev_x10[0],
                            knee_cpr_x10: c.counts_per_rev_x10[1],
                            sensor_rate_hz: c.sensor_rate_hz,
                            watchdog_ms: (self.timeout_us / 1000) as u16,
                        }),
                        out,
                    );
                }
                Payload::Command(c) => {
                    self.stats.commands += 1;
                    self.last_cmd_us = Some(now_us);
                    let m = self.config.max_mv;
                    self.cmd_mv = [c.hip_mv.clamp(-m, m), c.knee_mv.clamp(-m, m)];
                    self.enabled = c.enabled();
                    self.last_cmd_seq = frame.seq;
                    self.last_cmd_host_us = c.host_time_us;
                }
                Payload::EStop(e) => {
                    self.estop = e.engage != 0;
                    if self.estop {
                        self.stats.estops += 1;
                    }
                    self.enabled = false;
                }
                _ => {}
            }
        }
    }

    /// The volts to apply now and the status bits (watchdog, e-stop, faults).
    pub fn outputs(&mut self, now_us: u32, faults: u8) -> ([f64; 2], u8) {
        let tripped = self
            .last_cmd_us
            .is_none_or(|t| now_us.wrapping_sub(t) > self.timeout_us);
        let live = !tripped && !self.estop && self.enabled && faults == 0;
        if tripped && self.live {
            self.stats.watchdog_trips += 1;
        }
        self.live = live;
        let mut st = 0;
        if live {
            st |= status::ENABLED;
        }
        if tripped {
            st |= status::WATCHDOG;
        }
        if self.estop {
            st |= status::ESTOP;
        }
        let volts = if live {
            self.cmd_mv.map(|mv| f64::from(mv) * 1e-3)
        } else {
            [0.0; 2]
        };
        (volts, st)
    }

    /// Appends this tick's frame: a Sensor frame when streaming, else a Heartbeat every
    /// 100 ms.
    pub fn emit(
        &mut self,
        now_us: u32,
        reading: &PlantReading,
        status_bits: u8,
        faults: u8,
        out: &mut Vec<u8>,
    ) {
        if !self.streaming {
            if self
                .last_heartbeat_us
                .is_none_or(|t| now_us.wrapping_sub(t) >= 100_000)
            {
                self.last_heartbeat_us = Some(now_us);
                self.encoder.encode(
                    Payload::Heartbeat(Heartbeat {
                        t_us: now_us,
                        state: 0,
                    }),
                    out,
                );
            }
            return;
        }
        let mut st = status_bits;
        if reading.contact_switch {
            st |= status::CONTACT_SWITCH;
        }
        if std::mem::take(&mut self.rx_error) {
            st |= status::RX_ERROR;
        }
        let ma = |a: f64| {
            (a * 1000.0)
                .round()
                .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        };
        self.encoder.encode(
            Payload::Sensor(Sensor {
                t_us: now_us,
                hip_counts: reading.counts[0],
                knee_counts: reading.counts[1],
                hip_current_ma: ma(reading.currents_a[0]),
                knee_current_ma: ma(reading.currents_a[1]),
                contact_adc: reading.contact_adc,
                status: st,
                faults,
                cmd_seq: self.last_cmd_seq,
                cmd_host_time_us: self.last_cmd_host_us,
            }),
            out,
        );
    }

    /// The protocol version this firmware speaks.
    pub fn version(&self) -> u8 {
        PROTOCOL_VERSION
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{encode_frame, Command, EStop, Frame, Hello};

    fn send(fw: &mut Firmware, payload: Payload, seq: u16, now: u32) -> Vec<u8> {
        let mut wire = Vec::new();
        encode_frame(&Frame { seq, payload }, &mut wire);
        let mut out = Vec::new();
        fw.receive(&wire, now, &mut out);
        out
    }

    fn cmd(mv: i16, enable: bool) -> Payload {
        Payload::Command(Command {
            host_time_us: 77,
            hip_mv: mv,
            knee_mv: mv,
            flags: if enable { Command::ENABLE } else { 0 },
        })
    }

    #[test]
    fn hello_starts_streaming_and_sets_the_watchdog() {
        let mut fw = Firmware::new(FirmwareConfig::default());
        let mut out = Vec::new();
        fw.emit(0, &PlantReading::default(), 0, 0, &mut out);
        assert!(!out.is_empty(), "heartbeat before the handshake");
        let reply = send(
            &mut fw,
            Payload::Hello(Hello {
                host_time_us: 1,
                watchdog_ms: 20,
            }),
            0,
            10,
        );
        let mut d = Decoder::new();
        d.push(&reply);
        match d.next_frame() {
            Some(Ok(Frame {
                payload: Payload::DeviceInfo(i),
                ..
            })) => assert_eq!(i.watchdog_ms, 20),
            other => panic!("{other:?}"),
        }
        assert!(fw.streaming());
        send(&mut fw, cmd(5000, true), 1, 1000);
        assert_eq!(fw.outputs(21_000, 0).0, [5.0, 5.0]);
        assert_eq!(fw.outputs(21_001, 0), ([0.0, 0.0], status::WATCHDOG));
        assert_eq!(fw.stats().watchdog_trips, 1);
    }

    #[test]
    fn estop_and_faults_zero_the_outputs() {
        let mut fw = Firmware::new(FirmwareConfig::default());
        send(&mut fw, cmd(20_000, true), 1, 0);
        assert_eq!(fw.outputs(1, 0).0, [12.0, 12.0], "clamped to the supply");
        assert_eq!(fw.outputs(2, status::FAULT_HIP_DRIVER).0, [0.0, 0.0]);
        send(&mut fw, Payload::EStop(EStop { engage: 1 }), 2, 3);
        send(&mut fw, cmd(1000, true), 3, 4);
        assert_eq!(fw.outputs(5, 0), ([0.0, 0.0], status::ESTOP));
        send(&mut fw, Payload::EStop(EStop { engage: 0 }), 4, 6);
        assert_eq!(fw.outputs(7, 0).0, [0.0, 0.0], "release does not enable");
        send(&mut fw, cmd(1000, true), 5, 8);
        assert_eq!(fw.outputs(9, 0).0, [1.0, 1.0]);
    }
}
