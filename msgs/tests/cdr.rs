//! CDR encoding: round trips of every message kind, and one byte-exact encoding.

use byteorder::LittleEndian;
use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::rcl_interfaces::{
    FloatingPointRange, Log, Parameter, ParameterDescriptor, ParameterEvent, ParameterValue,
};
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::std_msgs::Header;
use hoppy_msgs::{Contact, HopSummary, MotorVoltage, RosMessage};

fn round_trip<T: RosMessage>(value: &T) -> T {
    let bytes = cdr_encoding::to_vec::<T, LittleEndian>(value).unwrap();
    let (back, consumed) = cdr_encoding::from_bytes::<T, LittleEndian>(&bytes).unwrap();
    assert_eq!(consumed, bytes.len(), "{} left bytes unread", T::TYPE_NAME);
    back
}

fn header(sec: i32) -> Header {
    Header::new(
        Time {
            sec,
            nanosec: 250_000_000,
        },
        "world",
    )
}

/// The JointState encoding worked out by hand from the CDR rules (little endian, body only,
/// alignment relative to the body start): strings are u32 length (with NUL) + bytes + NUL,
/// sequences a u32 count, f64 aligned to 8.
#[test]
fn joint_state_is_byte_exact() {
    let js = JointState {
        header: Header::new(Time { sec: 1, nanosec: 2 }, "base"),
        name: vec!["hip_joint".into()],
        position: vec![0.5],
        velocity: vec![],
        effort: vec![],
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        1, 0, 0, 0,   2, 0, 0, 0,                      // stamp
        5, 0, 0, 0,   b'b', b'a', b's', b'e', 0,       // frame_id
        0, 0, 0,                                       // pad to 4
        1, 0, 0, 0,                                    // name: 1 element
        10, 0, 0, 0,  b'h', b'i', b'p', b'_', b'j', b'o', b'i', b'n', b't', 0,
        0, 0,                                          // pad to 4
        1, 0, 0, 0,                                    // position: 1 element
        0, 0, 0, 0,                                    // pad to 8
        0, 0, 0, 0, 0, 0, 0xe0, 0x3f,                  // 0.5
        0, 0, 0, 0,                                    // velocity: empty
        0, 0, 0, 0,                                    // effort: empty
    ];
    let bytes = cdr_encoding::to_vec::<_, LittleEndian>(&js).unwrap();
    assert_eq!(bytes, expected);
    let (back, _) = cdr_encoding::from_bytes::<JointState, LittleEndian>(&expected).unwrap();
    assert_eq!(back, js);
}

#[test]
fn our_messages_round_trip_with_nan() {
    let contact = Contact {
        header: header(3),
        in_contact: true,
        normal_force: f64::NAN,
        event: Contact::EVENT_TOUCHDOWN,
        hop_index: 7,
        source: Contact::SOURCE_FOOT_SWITCH,
    };
    let back = round_trip(&contact);
    assert!(back.normal_force.is_nan());
    assert_eq!((back.event, back.hop_index, back.source), (1, 7, 2));
    assert_eq!(back.header, contact.header);

    let mv = MotorVoltage {
        header: header(4),
        name: vec!["hip_joint".into(), "knee_joint".into()],
        volts: vec![-12.0, 3.25],
    };
    assert_eq!(round_trip(&mv), mv);

    let hop = HopSummary {
        header: header(5),
        hop_index: 2,
        touchdown_stamp: Time { sec: 4, nanosec: 1 },
        liftoff_stamp: Time {
            sec: 4,
            nanosec: 200_000_001,
        },
        stance_duration: 0.2,
        flight_duration: 0.31,
        apex_height: 0.42,
        touchdown_speed: 1.0,
        liftoff_speed: 1.1,
        mean_speed: 1.05,
        peak_normal_force: 60.0,
        electrical_energy: 9.5,
    };
    assert_eq!(round_trip(&hop), hop);
}

#[test]
fn parameter_messages_round_trip() {
    let value = ParameterValue {
        r#type: 8,
        double_array_value: vec![1.0, 2.0],
        byte_array_value: vec![1, 2, 3],
        string_array_value: vec!["a".into()],
        ..Default::default()
    };
    let event = ParameterEvent {
        stamp: Time { sec: 1, nanosec: 0 },
        node: "/hoppy".into(),
        new_parameters: vec![],
        changed_parameters: vec![Parameter {
            name: "kp".into(),
            value,
        }],
        deleted_parameters: vec![],
    };
    assert_eq!(round_trip(&event), event);
    let descriptor = ParameterDescriptor {
        name: "kp".into(),
        r#type: 3,
        description: "gain".into(),
        read_only: true,
        floating_point_range: vec![FloatingPointRange {
            from_value: 0.0,
            to_value: 10.0,
            step: 0.0,
        }],
        ..Default::default()
    };
    assert_eq!(round_trip(&descriptor), descriptor);
    let log = Log {
        level: Log::WARN,
        msg: "m".into(),
        line: 42,
        ..Default::default()
    };
    assert_eq!(round_trip(&log), log);
}

#[test]
fn truncated_input_is_an_error_not_a_panic() {
    let mv = MotorVoltage {
        header: header(1),
        name: vec!["hip_joint".into()],
        volts: vec![1.0],
    };
    let bytes = cdr_encoding::to_vec::<_, LittleEndian>(&mv).unwrap();
    for cut in 0..bytes.len() {
        assert!(cdr_encoding::from_bytes::<MotorVoltage, LittleEndian>(&bytes[..cut]).is_err());
    }
}
