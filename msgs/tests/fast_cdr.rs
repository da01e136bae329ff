//! The hand-written codecs (`hoppy_msgs::cdr`) against the serde path (`cdr-encoding`), the
//! one every other message type and every ROS 2 peer test uses: the same bytes for random
//! messages, and the same outcome (the same value, or an error) on truncated and corrupted
//! bodies.

use byteorder::LittleEndian;
use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::cdr::{CdrError, FastCdr};
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::std_msgs::Header;
use hoppy_msgs::{MotorVoltage, RosMessage};

/// xorshift64*: reproducible without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> usize {
        (self.next() % n) as usize
    }
    fn text(&mut self) -> String {
        const PIECES: [&str; 6] = ["hip_joint", "k", "", "é", "boom_pitch_joint", "漢"];
        (0..self.below(4))
            .map(|_| PIECES[self.below(PIECES.len() as u64)])
            .collect()
    }
    fn numbers(&mut self) -> Vec<f64> {
        (0..self.below(6))
            .map(|_| match self.below(4) {
                0 => f64::NAN,
                1 => f64::NEG_INFINITY,
                _ => f64::from_bits(self.next()),
            })
            .collect()
    }
    fn header(&mut self) -> Header {
        Header {
            stamp: Time {
                sec: self.next() as i32,
                nanosec: self.next() as u32,
            },
            frame_id: self.text(),
        }
    }
    fn names(&mut self) -> Vec<String> {
        (0..self.below(6)).map(|_| self.text()).collect()
    }
}

fn joint_state(rng: &mut Rng) -> JointState {
    JointState {
        header: rng.header(),
        name: rng.names(),
        position: rng.numbers(),
        velocity: rng.numbers(),
        effort: rng.numbers(),
    }
}

fn motor_voltage(rng: &mut Rng) -> MotorVoltage {
    MotorVoltage {
        header: rng.header(),
        name: rng.names(),
        volts: rng.numbers(),
    }
}

fn serde_body<T: RosMessage>(value: &T) -> Vec<u8> {
    cdr_encoding::to_vec::<T, LittleEndian>(value).expect("serde encodes")
}

/// What decoding `body` gives: the value's serde re-encoding (bit-exact, NaN included), or
/// that it failed.
fn outcome_fast<T: RosMessage + FastCdr>(body: &[u8]) -> Option<Vec<u8>> {
    T::from_cdr_body(body).ok().map(|v| serde_body(&v))
}

fn outcome_serde<T: RosMessage>(body: &[u8]) -> Option<Vec<u8>> {
    cdr_encoding::from_bytes::<T, LittleEndian>(body)
        .ok()
        .map(|(v, _)| serde_body(&v))
}

fn check_same_as_serde<T: RosMessage + FastCdr>(make: fn(&mut Rng) -> T, seed: u64) {
    let mut rng = Rng(seed);
    let (mut corrupted_ok, mut corrupted_err) = (0, 0);
    for i in 0..400 {
        let msg = make(&mut rng);
        let body = msg.to_cdr_body();
        assert_eq!(body, serde_body(&msg), "{} #{i}: {msg:?}", T::TYPE_NAME);
        assert_eq!(body.capacity(), body.len(), "sized exactly");
        assert_eq!(outcome_fast::<T>(&body), Some(body.clone()), "#{i}");
        for cut in 0..body.len() {
            assert_eq!(
                outcome_fast::<T>(&body[..cut]),
                outcome_serde::<T>(&body[..cut]),
                "{} #{i} cut at {cut}",
                T::TYPE_NAME
            );
        }
        for _ in 0..20 {
            let mut bad = body.clone();
            for _ in 0..1 + rng.below(3) {
                let at = rng.below(bad.len() as u64);
                bad[at] = rng.next() as u8;
            }
            let fast = outcome_fast::<T>(&bad);
            assert_eq!(fast, outcome_serde::<T>(&bad), "#{i} corrupted {bad:?}");
            if fast.is_some() {
                corrupted_ok += 1;
            } else {
                corrupted_err += 1;
            }
        }
    }
    // Both kinds of outcome were exercised.
    assert!(
        corrupted_ok > 100 && corrupted_err > 100,
        "{corrupted_ok} ok, {corrupted_err} err"
    );
}

#[test]
fn joint_state_codec_is_the_serde_encoding_and_decoding() {
    check_same_as_serde(joint_state, 0x9e37_79b9_7f4a_7c15);
}

#[test]
fn motor_voltage_codec_is_the_serde_encoding_and_decoding() {
    check_same_as_serde(motor_voltage, 0x2545_f491_4f6c_dd1d);
}

#[test]
fn a_bad_body_names_the_field_and_where() {
    let msg = JointState {
        header: Header::default(),
        name: vec!["hip_joint".into(), "knee_joint".into()],
        position: vec![0.1, 0.2],
        velocity: vec![],
        effort: vec![],
    };
    let body = msg.to_cdr_body();
    let err = JointState::from_cdr_body(&body[..body.len() - 9]).unwrap_err();
    assert!(
        matches!(
            err,
            CdrError::Truncated {
                field: "position",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("`position`"), "{err}");

    // A sequence length far beyond the body fails before anything is allocated.
    let mut huge = body.clone();
    // The stamp (8 bytes), the empty frame_id (its length 1, its NUL), padding to 4: the
    // names' count is at byte 16, the first name's bytes at 24.
    let names_at = 16;
    huge[names_at..names_at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    let err = JointState::from_cdr_body(&huge).unwrap_err();
    assert!(
        matches!(err, CdrError::Truncated { field: "name", .. }),
        "{err}"
    );

    let mut not_utf8 = body;
    not_utf8[names_at + 8] = 0xff; // first byte of "hip_joint"
    let err = JointState::from_cdr_body(&not_utf8).unwrap_err();
    assert_eq!(
        err,
        CdrError::BadUtf8 {
            field: "name",
            at: names_at + 8
        }
    );
}

#[test]
fn strings_of_length_zero_decode_as_on_the_serde_path() {
    // Some DDS implementations send an empty string as a bare length 0 (no NUL): sixteen
    // such names take 4 bytes each, the least any string takes (the bound that keeps a bad
    // count from allocating must allow that).
    let mut body = vec![0u8; 8]; // stamp
    body.extend_from_slice(&0u32.to_le_bytes()); // frame_id, length 0
    body.extend_from_slice(&16u32.to_le_bytes()); // sixteen names
    for _ in 0..16 {
        body.extend_from_slice(&0u32.to_le_bytes());
    }
    body.extend_from_slice(&[0u8; 12]); // three empty arrays
    let fast = JointState::from_cdr_body(&body).expect("decodes");
    assert_eq!(fast.name, vec![String::new(); 16]);
    assert_eq!(Some(serde_body(&fast)), outcome_serde::<JointState>(&body));
}
