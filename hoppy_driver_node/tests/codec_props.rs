//! Property tests of the sans-io codec: roundtrip of every frame kind, random bytes never
//! panic, and garbage between valid frames still yields every valid frame.

use hoppy_driver_node::protocol::{
    encode_frame, Command, Decoder, DeviceInfo, EStop, Frame, Heartbeat, Hello, Payload, Sensor,
    FIRMWARE_ID_LEN,
};
use proptest::prelude::*;

fn payload() -> impl Strategy<Value = Payload> {
    prop_oneof![
        (
            any::<u32>(),
            any::<i32>(),
            any::<i32>(),
            any::<i16>(),
            any::<i16>(),
            any::<u16>(),
            any::<u8>(),
            any::<u8>(),
            any::<u16>(),
            any::<u32>()
        )
            .prop_map(
                |(t, h, k, hc, kc, a, s, f, cs, ct)| Payload::Sensor(Sensor {
                    t_us: t,
                    hip_counts: h,
                    knee_counts: k,
                    hip_current_ma: hc,
                    knee_current_ma: kc,
                    contact_adc: a,
                    status: s,
                    faults: f,
                    cmd_seq: cs,
                    cmd_host_time_us: ct,
                })
            ),
        (any::<u32>(), any::<i16>(), any::<i16>(), any::<u8>()).prop_map(|(t, h, k, f)| {
            Payload::Command(Command {
                host_time_us: t,
                hip_mv: h,
                knee_mv: k,
                flags: f,
            })
        }),
        (any::<u32>(), any::<u16>()).prop_map(|(t, w)| Payload::Hello(Hello {
            host_time_us: t,
            watchdog_ms: w
        })),
        (
            any::<u32>(),
            any::<[u8; FIRMWARE_ID_LEN]>(),
            any::<u32>(),
            any::<u32>(),
            any::<u16>(),
            any::<u16>()
        )
            .prop_map(|(t, id, h, k, r, w)| Payload::DeviceInfo(DeviceInfo {
                t_us: t,
                firmware_id: id,
                hip_cpr_x10: h,
                knee_cpr_x10: k,
                sensor_rate_hz: r,
                watchdog_ms: w,
            })),
        (any::<u32>(), any::<u8>())
            .prop_map(|(t, s)| Payload::Heartbeat(Heartbeat { t_us: t, state: s })),
        any::<u8>().prop_map(|e| Payload::EStop(EStop { engage: e })),
    ]
}

fn frame() -> impl Strategy<Value = Frame> {
    (any::<u16>(), payload()).prop_map(|(seq, payload)| Frame { seq, payload })
}

fn decode_all(bytes: &[u8]) -> (Vec<Frame>, Decoder) {
    let mut dec = Decoder::new();
    dec.push(bytes);
    let mut out = Vec::new();
    while let Some(r) = dec.next_frame() {
        if let Ok(f) = r {
            out.push(f);
        }
    }
    (out, dec)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn roundtrip_every_kind(f in frame()) {
        let mut wire = Vec::new();
        encode_frame(&f, &mut wire);
        prop_assert_eq!(wire.iter().filter(|&&b| b == 0).count(), 1);
        let (got, dec) = decode_all(&wire);
        prop_assert_eq!(got, vec![f]);
        prop_assert_eq!(dec.stats().rejected(), 0);
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000),
                                split in 0usize..2000) {
        let mut dec = Decoder::new();
        let split = split.min(bytes.len());
        dec.push(&bytes[..split]);
        while dec.next_frame().is_some() {}
        dec.push(&bytes[split..]);
        while dec.next_frame().is_some() {}
        let s = dec.stats();
        prop_assert_eq!(s.bytes, bytes.len() as u64);
    }

    #[test]
    fn garbage_between_frames_keeps_every_valid_frame(
        frames in proptest::collection::vec(frame(), 1..20),
        garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..120), 20),
        chunk in 1usize..64,
    ) {
        let mut wire = Vec::new();
        for (i, f) in frames.iter().enumerate() {
            // Garbage then a delimiter: the receiver resynchronises on it, as documented.
            wire.extend_from_slice(&garbage[i]);
            wire.push(0);
            encode_frame(f, &mut wire);
        }
        let mut dec = Decoder::new();
        let mut got = Vec::new();
        for piece in wire.chunks(chunk) {
            dec.push(piece);
            while let Some(r) = dec.next_frame() {
                if let Ok(f) = r {
                    got.push(f);
                }
            }
        }
        // Every valid frame comes out in order; garbage may (rarely, 1 in 65536 per block
        // with a lucky CRC) add a frame, so check the valid ones form a subsequence.
        let mut it = got.iter();
        for f in &frames {
            prop_assert!(it.any(|g| g == f), "frame {:?} missing", f);
        }
    }
}
