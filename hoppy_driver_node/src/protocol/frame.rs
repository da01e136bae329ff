//! Frame types and their little-endian payload layout (see `PROTOCOL.md` for the tables).

use super::kind;
use crate::DriverError;

/// Length of the ASCII firmware id in [`DeviceInfo`] (NUL padded).
pub const FIRMWARE_ID_LEN: usize = 12;

/// Bits of [`Sensor::status`] and [`Sensor::faults`].
pub mod status {
    /// `status`: the foot switch input is closed.
    pub const CONTACT_SWITCH: u8 = 1 << 0;
    /// `status`: the motor outputs are live (enabled, no e-stop, watchdog not tripped).
    pub const ENABLED: u8 = 1 << 1;
    /// `status`: the command watchdog tripped (no command within the timeout).
    pub const WATCHDOG: u8 = 1 << 2;
    /// `status`: the software e-stop is latched.
    pub const ESTOP: u8 = 1 << 3;
    /// `status`: the microcontroller's decoder rejected a frame since the last sensor frame.
    pub const RX_ERROR: u8 = 1 << 4;

    /// `faults`: hip motor over-current.
    pub const FAULT_HIP_OVERCURRENT: u8 = 1 << 0;
    /// `faults`: knee motor over-current.
    pub const FAULT_KNEE_OVERCURRENT: u8 = 1 << 1;
    /// `faults`: hip VNH5019 reports a fault on its EN/DIAG line.
    pub const FAULT_HIP_DRIVER: u8 = 1 << 2;
    /// `faults`: knee VNH5019 reports a fault on its EN/DIAG line.
    pub const FAULT_KNEE_DRIVER: u8 = 1 << 3;
    /// `faults`: encoder error (impossible quadrature transition).
    pub const FAULT_ENCODER: u8 = 1 << 4;
    /// `faults`: motor supply out of range.
    pub const FAULT_SUPPLY: u8 = 1 << 5;
}

/// Sensor sample, microcontroller to host at 1 kHz (26-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Sensor {
    /// Microcontroller time of the sample, microseconds (wraps at 2^32).
    pub t_us: u32,
    /// Hip encoder, counts (quadrature-decoded, signed, joint sign convention).
    pub hip_counts: i32,
    /// Knee encoder, counts.
    pub knee_counts: i32,
    /// Hip motor current, milliamperes (signed with the applied voltage).
    pub hip_current_ma: i16,
    /// Knee motor current, milliamperes.
    pub knee_current_ma: i16,
    /// Contact potentiometer, raw ADC counts (12-bit on the F28379D: 0..4095).
    pub contact_adc: u16,
    /// Status bits, see [`status`].
    pub status: u8,
    /// Fault bits, see [`status`] (`FAULT_*`); non-zero means outputs are zeroed.
    pub faults: u8,
    /// Sequence number of the last command frame applied to the motors.
    pub cmd_seq: u16,
    /// `host_time_us` of that command, echoed for round-trip measurement.
    pub cmd_host_time_us: u32,
}

/// Motor command, host to microcontroller (9-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Command {
    /// Host time when the command was sent, microseconds (echoed back in [`Sensor`]).
    pub host_time_us: u32,
    /// Hip motor voltage, millivolts (the firmware clamps to its supply).
    pub hip_mv: i16,
    /// Knee motor voltage, millivolts.
    pub knee_mv: i16,
    /// Bit 0: enable motor outputs. Other bits reserved (send 0).
    pub flags: u8,
}

impl Command {
    /// `flags` bit: enable the motor outputs.
    pub const ENABLE: u8 = 1 << 0;

    /// Whether the enable bit is set.
    pub fn enabled(&self) -> bool {
        self.flags & Self::ENABLE != 0
    }
}

/// Handshake request, host to microcontroller (6-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Hello {
    /// Host time, microseconds.
    pub host_time_us: u32,
    /// Requested command watchdog timeout, milliseconds (0 keeps the firmware default).
    pub watchdog_ms: u16,
}

/// Handshake reply, microcontroller to host (28-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeviceInfo {
    /// Microcontroller time, microseconds.
    pub t_us: u32,
    /// ASCII firmware id, NUL padded.
    pub firmware_id: [u8; FIRMWARE_ID_LEN],
    /// Hip encoder counts per joint revolution x10 (spec: 7532).
    pub hip_cpr_x10: u32,
    /// Knee encoder counts per joint revolution x10 (spec: 8064).
    pub knee_cpr_x10: u32,
    /// Sensor frame rate, Hz.
    pub sensor_rate_hz: u16,
    /// Command watchdog timeout in force, milliseconds.
    pub watchdog_ms: u16,
}

impl DeviceInfo {
    /// The firmware id as text (up to the first NUL, lossy UTF-8).
    pub fn firmware_id_str(&self) -> String {
        let end = self
            .firmware_id
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(FIRMWARE_ID_LEN);
        String::from_utf8_lossy(&self.firmware_id[..end]).into_owned()
    }

    /// Builds a NUL-padded firmware id from text (truncated to [`FIRMWARE_ID_LEN`] bytes).
    pub fn make_firmware_id(text: &str) -> [u8; FIRMWARE_ID_LEN] {
        let mut id = [0u8; FIRMWARE_ID_LEN];
        for (dst, src) in id.iter_mut().zip(text.bytes()) {
            *dst = src;
        }
        id
    }
}

/// Link keep-alive, either direction (5-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Heartbeat {
    /// Sender time, microseconds.
    pub t_us: u32,
    /// Sender state: 0 idle (no handshake yet), 1 streaming.
    pub state: u8,
}

/// Software e-stop, host to microcontroller (1-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EStop {
    /// 1 engages (latched, outputs zero), 0 releases.
    pub engage: u8,
}

/// The payload of a frame, one variant per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Payload {
    /// [`kind::SENSOR`].
    Sensor(Sensor),
    /// [`kind::COMMAND`].
    Command(Command),
    /// [`kind::HELLO`].
    Hello(Hello),
    /// [`kind::DEVICE_INFO`].
    DeviceInfo(DeviceInfo),
    /// [`kind::HEARTBEAT`].
    Heartbeat(Heartbeat),
    /// [`kind::ESTOP`].
    EStop(EStop),
}

/// One decoded frame: the sender's sequence number and the payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Sender's sequence number (one counter per sender, over all kinds, wraps at 2^16).
    pub seq: u16,
    /// The payload.
    pub payload: Payload,
}

impl Payload {
    /// The kind byte of this payload.
    pub fn kind(&self) -> u8 {
        match self {
            Payload::Sensor(_) => kind::SENSOR,
            Payload::Command(_) => kind::COMMAND,
            Payload::Hello(_) => kind::HELLO,
            Payload::DeviceInfo(_) => kind::DEVICE_INFO,
            Payload::Heartbeat(_) => kind::HEARTBEAT,
            Payload::EStop(_) => kind::ESTOP,
        }
    }

    /// Payload length of a kind in bytes, `None` for an unknown kind.
    pub fn len_of_kind(kind_byte: u8) -> Option<usize> {
        match kind_byte {
            kind::SENSOR => Some(26),
            kind::COMMAND => Some(9),
            kind::HELLO => Some(6),
            kind::DEVICE_INFO => Some(28),
            kind::HEARTBEAT => Some(5),
            kind::ESTOP => Some(1),
            _ => None,
        }
    }

    /// Appends the little-endian payload bytes to `out`.
    pub fn write(&self, out: &mut Vec<u8>) {
        match self {
            Payload::Sensor(s) => {
                out.extend_from_slice(&s.t_us.to_le_bytes());
                out.extend_from_slice(&s.hip_counts.to_le_bytes());
                out.extend_from_slice(&s.knee_counts.to_le_bytes());
                out.extend_from_slice(&s.hip_current_ma.to_le_bytes());
                out.extend_from_slice(&s.knee_current_ma.to_le_bytes());
                out.extend_from_slice(&s.contact_adc.to_le_bytes());
                out.push(s.status);
                out.push(s.faults);
                out.extend_from_slice(&s.cmd_seq.to_le_bytes());
                out.extend_from_slice(&s.cmd_host_time_us.to_le_bytes());
            }
            Payload::Command(c) => {
                out.extend_from_slice(&c.host_time_us.to_le_bytes());
                out.extend_from_slice(&c.hip_mv.to_le_bytes());
                out.extend_from_slice(&c.knee_mv.to_le_bytes());
                out.push(c.flags);
            }
            Payload::Hello(h) => {
                out.extend_from_slice(&h.host_time_us.to_le_bytes());
                out.extend_from_slice(&h.watchdog_ms.to_le_bytes());
            }
            Payload::DeviceInfo(d) => {
                out.extend_from_slice(&d.t_us.to_le_bytes());
                out.extend_from_slice(&d.firmware_id);
                out.extend_from_slice(&d.hip_cpr_x10.to_le_bytes());
                out.extend_from_slice(&d.knee_cpr_x10.to_le_bytes());
                out.extend_from_slice(&d.sensor_rate_hz.to_le_bytes());
                out.extend_from_slice(&d.watchdog_ms.to_le_bytes());
            }
            Payload::Heartbeat(h) => {
                out.extend_from_slice(&h.t_us.to_le_bytes());
                out.push(h.state);
            }
            Payload::EStop(e) => out.push(e.engage),
        }
    }

    /// Parses a payload of the given kind.
    ///
    /// # Errors
    /// [`DriverError::UnknownKind`] or [`DriverError::Length`] (wrong payload length).
    pub fn read(kind_byte: u8, bytes: &[u8]) -> Result<Payload, DriverError> {
        let expected =
            Self::len_of_kind(kind_byte).ok_or(DriverError::UnknownKind { kind: kind_byte })?;
        if bytes.len() != expected {
            return Err(DriverError::Length {
                kind: kind_byte,
                len: bytes.len(),
                expected,
            });
        }
        let mut r = Reader { bytes, pos: 0 };
        Ok(match kind_byte {
            kind::SENSOR => Payload::Sensor(Sensor {
                t_us: r.u32(),
                hip_counts: r.u32() as i32,
                knee_counts: r.u32() as i32,
                hip_current_ma: r.u16() as i16,
                knee_current_ma: r.u16() as i16,
                contact_adc: r.u16(),
                status: r.u8(),
                faults: r.u8(),
                cmd_seq: r.u16(),
                cmd_host_time_us: r.u32(),
            }),
            kind::COMMAND => Payload::Command(Command {
                host_time_us: r.u32(),
                hip_mv: r.u16() as i16,
                knee_mv: r.u16() as i16,
                flags: r.u8(),
            }),
            kind::HELLO => Payload::Hello(Hello {
                host_time_us: r.u32(),
                watchdog_ms: r.u16(),
            }),
            kind::DEVICE_INFO => {
                let t_us = r.u32();
                let mut firmware_id = [0u8; FIRMWARE_ID_LEN];
                for b in firmware_id.iter_mut() {
                    *b = r.u8();
                }
                Payload::DeviceInfo(DeviceInfo {
                    t_us,
                    firmware_id,
                    hip_cpr_x10: r.u32(),
                    knee_cpr_x10: r.u32(),
                    sensor_rate_hz: r.u16(),
                    watchdog_ms: r.u16(),
                })
            }
            kind::HEARTBEAT => Payload::Heartbeat(Heartbeat {
                t_us: r.u32(),
                state: r.u8(),
            }),
            _ => Payload::EStop(EStop { engage: r.u8() }),
        })
    }
}

/// Little-endian reader over a slice whose length was checked beforehand.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.bytes.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_lengths_match_written_lengths() {
        let payloads = [
            Payload::Sensor(Sensor::default()),
            Payload::Command(Command::default()),
            Payload::Hello(Hello::default()),
            Payload::DeviceInfo(DeviceInfo::default()),
            Payload::Heartbeat(Heartbeat::default()),
            Payload::EStop(EStop::default()),
        ];
        for p in payloads {
            let mut out = Vec::new();
            p.write(&mut out);
            assert_eq!(Some(out.len()), Payload::len_of_kind(p.kind()), "{p:?}");
            assert!(out.len() <= super::super::MAX_PAYLOAD_LEN);
        }
    }

    #[test]
    fn firmware_id_text_roundtrip() {
        let id = DeviceInfo::make_firmware_id("hoppy-fw-1.0-extra-long");
        let info = DeviceInfo {
            firmware_id: id,
            ..Default::default()
        };
        assert_eq!(info.firmware_id_str(), "hoppy-fw-1.0");
        let short = DeviceInfo {
            firmware_id: DeviceInfo::make_firmware_id("fake"),
            ..Default::default()
        };
        assert_eq!(short.firmware_id_str(), "fake");
    }
}
