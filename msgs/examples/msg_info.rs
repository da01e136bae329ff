//! Prints, for every message type of this crate, one JSON line with its ROS and DDS type
//! names, RIHS01 hash, `ros2msg` full definition and a sample encoded in CDR (hex, with the
//! 4-byte encapsulation header), for the Python cross-checks in `tests/python/test_ros_msgs.py`.

use byteorder::LittleEndian;
use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hoppy_msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
use hoppy_msgs::rcl_interfaces as rcl;
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::std_msgs::{self, Header};
use hoppy_msgs::{Contact, HopSummary, MotorVoltage, RosMessage};

fn json_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn line<T: RosMessage>(sample: &T) -> Result<String, Box<dyn std::error::Error>> {
    let mut cdr = vec![0u8, 1, 0, 0];
    cdr.extend(cdr_encoding::to_vec::<T, LittleEndian>(sample)?);
    let hex: String = cdr.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!(
        "{{\"type\": {}, \"dds\": {}, \"hash\": {}, \"definition\": {}, \"cdr\": {}}}",
        json_str(T::TYPE_NAME),
        json_str(&T::dds_type_name()),
        json_str(&T::type_hash()?),
        json_str(&T::full_definition()?),
        json_str(&hex)
    ))
}

fn header() -> Header {
    Header::new(
        Time {
            sec: 12,
            nanosec: 345,
        },
        "world",
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let js = JointState {
        header: header(),
        name: vec!["hip_joint".into(), "knee_joint".into()],
        position: vec![0.5, -1.25],
        velocity: vec![0.0, 2.0],
        effort: vec![],
    };
    let contact = Contact {
        header: header(),
        in_contact: true,
        normal_force: 42.5,
        event: Contact::EVENT_TOUCHDOWN,
        hop_index: 3,
        source: Contact::SOURCE_SIMULATED,
    };
    let mv = MotorVoltage {
        header: header(),
        name: vec!["hip_joint".into(), "knee_joint".into()],
        volts: vec![3.0, -4.5],
    };
    let hop = HopSummary {
        header: header(),
        hop_index: 4,
        touchdown_stamp: Time { sec: 1, nanosec: 2 },
        liftoff_stamp: Time {
            sec: 1,
            nanosec: 200_000_002,
        },
        stance_duration: 0.2,
        flight_duration: 0.3,
        apex_height: 0.4,
        touchdown_speed: 1.0,
        liftoff_speed: 1.1,
        mean_speed: 1.05,
        peak_normal_force: 80.0,
        electrical_energy: 5.5,
    };
    let tf = hoppy_msgs::tf2_msgs::TFMessage {
        transforms: vec![TransformStamped {
            header: header(),
            child_frame_id: "hip".into(),
            transform: Transform {
                translation: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                rotation: Quaternion::IDENTITY,
            },
        }],
    };
    let diag = DiagnosticArray {
        header: header(),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "sim".into(),
            message: "late".into(),
            hardware_id: "hoppy".into(),
            values: vec![KeyValue {
                key: "late".into(),
                value: "3".into(),
            }],
        }],
    };
    let log = rcl::Log {
        stamp: Time { sec: 5, nanosec: 6 },
        level: rcl::Log::INFO,
        name: "sim".into(),
        msg: "hello".into(),
        file: "main.rs".into(),
        function: "main".into(),
        line: 7,
    };
    let lines = [
        line(&js)?,
        line(&contact)?,
        line(&mv)?,
        line(&hop)?,
        line(&tf)?,
        line(&diag)?,
        line(&log)?,
        line(&std_msgs::String {
            data: "<robot/>".into(),
        })?,
        line(&std_msgs::Float64 { data: 1.5 })?,
        line(&hoppy_msgs::rosgraph_msgs::Clock {
            clock: Time {
                sec: 9,
                nanosec: 10,
            },
        })?,
        line(&rcl::ParameterEvent::default())?,
        line(&rcl::ParameterDescriptor::default())?,
    ];
    for l in lines {
        println!("{l}");
    }
    Ok(())
}
