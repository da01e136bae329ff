//! Shared by the golden-vector generator (`examples/gen_golden.rs`) and `tests/golden.rs`:
//! the list of golden frames and their text form (kind, seq, then the payload fields in
//! PROTOCOL.md's table order, as decimal integers).

use hoppy_driver_node::protocol::{
    encode_frame, kind, Command, DeviceInfo, EStop, Frame, Heartbeat, Hello, Payload, Sensor,
};

/// The golden frames: every kind, extreme values, and fields holding zeros (COBS work).
pub fn golden_frames() -> Vec<(&'static str, Frame)> {
    let id = DeviceInfo::make_firmware_id("hoppy-fw-1.0");
    vec![
        (
            "sensor_typical",
            Frame {
                seq: 42,
                payload: Payload::Sensor(Sensor {
                    t_us: 1_234_567,
                    hip_counts: 126,
                    knee_counts: -202,
                    hip_current_ma: 1500,
                    knee_current_ma: -830,
                    contact_adc: 2100,
                    status: 0x03,
                    faults: 0,
                    cmd_seq: 41,
                    cmd_host_time_us: 1_233_900,
                }),
            },
        ),
        (
            "sensor_zeros",
            Frame {
                seq: 0,
                payload: Payload::Sensor(Sensor::default()),
            },
        ),
        (
            "sensor_extremes",
            Frame {
                seq: 65535,
                payload: Payload::Sensor(Sensor {
                    t_us: u32::MAX,
                    hip_counts: i32::MIN,
                    knee_counts: i32::MAX,
                    hip_current_ma: i16::MIN,
                    knee_current_ma: i16::MAX,
                    contact_adc: 4095,
                    status: 0x1F,
                    faults: 0x3F,
                    cmd_seq: 65535,
                    cmd_host_time_us: 0x8000_0000,
                }),
            },
        ),
        (
            "command_enable",
            Frame {
                seq: 7,
                payload: Payload::Command(Command {
                    host_time_us: 5_000_000,
                    hip_mv: 6000,
                    knee_mv: -12000,
                    flags: Command::ENABLE,
                }),
            },
        ),
        (
            "command_zero",
            Frame {
                seq: 256,
                payload: Payload::Command(Command::default()),
            },
        ),
        (
            "hello",
            Frame {
                seq: 1,
                payload: Payload::Hello(Hello {
                    host_time_us: 99,
                    watchdog_ms: 50,
                }),
            },
        ),
        (
            "device_info",
            Frame {
                seq: 3,
                payload: Payload::DeviceInfo(DeviceInfo {
                    t_us: 100_000,
                    firmware_id: id,
                    hip_cpr_x10: 7532,
                    knee_cpr_x10: 8064,
                    sensor_rate_hz: 1000,
                    watchdog_ms: 50,
                }),
            },
        ),
        (
            "heartbeat",
            Frame {
                seq: 9,
                payload: Payload::Heartbeat(Heartbeat {
                    t_us: 300_000,
                    state: 0,
                }),
            },
        ),
        (
            "estop_engage",
            Frame {
                seq: 12,
                payload: Payload::EStop(EStop { engage: 1 }),
            },
        ),
        (
            "estop_release",
            Frame {
                seq: 13,
                payload: Payload::EStop(EStop { engage: 0 }),
            },
        ),
    ]
}

/// "kind seq fields..." for a frame.
pub fn fields(f: &Frame) -> String {
    let mut v: Vec<i64> = vec![i64::from(f.payload.kind()), i64::from(f.seq)];
    match f.payload {
        Payload::Sensor(s) => v.extend([
            i64::from(s.t_us),
            i64::from(s.hip_counts),
            i64::from(s.knee_counts),
            i64::from(s.hip_current_ma),
            i64::from(s.knee_current_ma),
            i64::from(s.contact_adc),
            i64::from(s.status),
            i64::from(s.faults),
            i64::from(s.cmd_seq),
            i64::from(s.cmd_host_time_us),
        ]),
        Payload::Command(c) => v.extend([
            i64::from(c.host_time_us),
            i64::from(c.hip_mv),
            i64::from(c.knee_mv),
            i64::from(c.flags),
        ]),
        Payload::Hello(h) => v.extend([i64::from(h.host_time_us), i64::from(h.watchdog_ms)]),
        Payload::DeviceInfo(d) => {
            v.push(i64::from(d.t_us));
            v.extend(d.firmware_id.iter().map(|&b| i64::from(b)));
            v.extend([
                i64::from(d.hip_cpr_x10),
                i64::from(d.knee_cpr_x10),
                i64::from(d.sensor_rate_hz),
                i64::from(d.watchdog_ms),
            ]);
        }
        Payload::Heartbeat(h) => v.extend([i64::from(h.t_us), i64::from(h.state)]),
        Payload::EStop(e) => v.push(i64::from(e.engage)),
    }
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Parses the output of [`fields`] back into a frame.
pub fn parse_fields(text: &str) -> Option<Frame> {
    let v: Vec<i64> = text
        .split_whitespace()
        .map(|t| t.parse().ok())
        .collect::<Option<_>>()?;
    let (k, seq, p) = (
        u8::try_from(*v.first()?).ok()?,
        u16::try_from(*v.get(1)?).ok()?,
        &v[2..],
    );
    let payload = match k {
        kind::SENSOR if p.len() == 10 => Payload::Sensor(Sensor {
            t_us: p[0] as u32,
            hip_counts: p[1] as i32,
            knee_counts: p[2] as i32,
            hip_current_ma: p[3] as i16,
            knee_current_ma: p[4] as i16,
            contact_adc: p[5] as u16,
            status: p[6] as u8,
            faults: p[7] as u8,
            cmd_seq: p[8] as u16,
            cmd_host_time_us: p[9] as u32,
        }),
        kind::COMMAND if p.len() == 4 => Payload::Command(Command {
            host_time_us: p[0] as u32,
            hip_mv: p[1] as i16,
            knee_mv: p[2] as i16,
            flags: p[3] as u8,
        }),
        kind::HELLO if p.len() == 2 => Payload::Hello(Hello {
            host_time_us: p[0] as u32,
            watchdog_ms: p[1] as u16,
        }),
        kind::DEVICE_INFO if p.len() == 17 => {
            let mut firmware_id = [0u8; 12];
            for (d, s) in firmware_id.iter_mut().zip(&p[1..13]) {
                *d = *s as u8;
            }
            Payload::DeviceInfo(DeviceInfo {
                t_us: p[0] as u32,
                firmware_id,
                hip_cpr_x10: p[13] as u32,
                knee_cpr_x10: p[14] as u32,
                sensor_rate_hz: p[15] as u16,
                watchdog_ms: p[16] as u16,
            })
        }
        kind::HEARTBEAT if p.len() == 2 => Payload::Heartbeat(Heartbeat {
            t_us: p[0] as u32,
            state: p[1] as u8,
        }),
        kind::ESTOP if p.len() == 1 => Payload::EStop(EStop { engage: p[0] as u8 }),
        _ => return None,
    };
    Some(Frame { seq, payload })
}

/// Lowercase hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Parses lowercase/uppercase hex.
pub fn unhex(text: &str) -> Option<Vec<u8>> {
    let t = text.trim();
    if t.len() % 2 != 0 {
        return None;
    }
    (0..t.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(t.get(i..i + 2)?, 16).ok())
        .collect()
}

/// The golden file's full text, as the generator writes it.
pub fn golden_text() -> String {
    let mut s = String::from(
        "# HOPPY protocol v1 golden frames. Generated by tests/data/generate.sh; do not edit.\n\
         # name kind seq payload-fields... = wire bytes (hex, COBS + 0x00 delimiter)\n",
    );
    for (name, f) in golden_frames() {
        let mut wire = Vec::new();
        encode_frame(&f, &mut wire);
        s.push_str(&format!("{name} {} = {}\n", fields(&f), hex(&wire)));
    }
    s
}
