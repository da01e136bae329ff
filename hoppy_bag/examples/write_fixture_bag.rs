//! Writes a bag with known content for the reader tests (Rust and `tests/python/test_bag_readers.py`).
//!
//! ```text
//! write_fixture_bag OUT_DIR [--steps N] [--compression none|zstd|lz4] [--split-size BYTES]
//!                   [--split-duration-ms MS] [--chunk-duration-ms MS] [--realtime]
//! ```
//!
//! Step k (k = 0..N) is at log time `T0 + k ms`. Every step writes /joint_states, /clock,
//! /contact and /motor_voltage; every 10th step /chatter and /tf; every 100th /hop_summary.
//! Field values are simple functions of k (see `step`), so a reader can check every field.
//! `--realtime` paces steps at 1 kHz wall time and runs until killed if `--steps` is absent,
//! printing `step K` after each 100 steps (the kill test uses that).

use std::io::Write as _;
use std::time::{Duration, Instant};

use byteorder::LittleEndian;
use hoppy_bag::{BagWriter, QosProfile, TopicInfo, WriterOptions};
use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::geometry_msgs::{Quaternion, Transform, TransformStamped, Vector3};
use hoppy_msgs::rosgraph_msgs::Clock;
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::std_msgs::{self, Header};
use hoppy_msgs::tf2_msgs::TFMessage;
use hoppy_msgs::{Contact, HopSummary, MotorVoltage, RosMessage};

/// Log time of step 0, ns (2023-11-14T22:13:20Z).
const T0: u64 = 1_700_000_000_000_000_000;
const JOINTS: [&str; 4] = [
    "boom_yaw_joint",
    "boom_pitch_joint",
    "hip_joint",
    "knee_joint",
];

fn time(ns: u64) -> Time {
    Time {
        sec: (ns / 1_000_000_000) as i32,
        nanosec: (ns % 1_000_000_000) as u32,
    }
}

fn header(ns: u64, frame: &str) -> Header {
    Header {
        stamp: time(ns),
        frame_id: frame.to_owned(),
    }
}

fn cdr<T: serde::Serialize>(msg: &T) -> anyhow_free::Result<Vec<u8>> {
    let mut out = vec![0, 1, 0, 0];
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|e| e.to_string())?);
    Ok(out)
}

mod anyhow_free {
    pub type Result<T> = std::result::Result<T, String>;
}

fn topic<T: RosMessage>(name: &str, qos: QosProfile) -> anyhow_free::Result<TopicInfo> {
    Ok(TopicInfo::new(
        name,
        T::TYPE_NAME,
        T::full_definition().map_err(|e| e.to_string())?,
    )
    .with_qos(vec![qos])
    .with_type_hash(T::type_hash().map_err(|e| e.to_string())?))
}

fn step(bag: &mut BagWriter, k: u64) -> anyhow_free::Result<()> {
    let t = T0 + k * 1_000_000;
    let kf = k as f64;
    let js = JointState {
        header: header(t, ""),
        name: JOINTS.iter().map(|s| s.to_string()).collect(),
        position: (0..4).map(|j| kf * 0.001 * (j + 1) as f64).collect(),
        velocity: (0..4).map(|j| -0.5 * (j + 1) as f64 + kf * 1e-3).collect(),
        effort: (0..4).map(|j| 0.25 * j as f64 + kf * 1e-6).collect(),
    };
    let e = |r: hoppy_bag::Result<()>| r.map_err(|e| e.to_string());
    e(bag.write("/joint_states", t, &cdr(&js)?))?;
    e(bag.write("/clock", t, &cdr(&Clock { clock: time(t) })?))?;
    let contact = Contact {
        header: header(t, "toe"),
        in_contact: (k / 100) % 2 == 1,
        normal_force: if k % 7 == 0 { f64::NAN } else { kf * 0.5 },
        event: (k % 3) as u8,
        hop_index: (k / 100) as u32,
        source: Contact::SOURCE_SIMULATED,
    };
    e(bag.write("/contact", t, &cdr(&contact)?))?;
    let mv = MotorVoltage {
        header: header(t, ""),
        name: vec!["hip_joint".into(), "knee_joint".into()],
        volts: vec![(k % 100) as f64 * 0.1 - 5.0, 3.0 - (k % 50) as f64 * 0.2],
    };
    e(bag.write("/motor_voltage", t, &cdr(&mv)?))?;
    if k % 10 == 0 {
        let s = std_msgs::String {
            data: format!("hop {k} \u{e9}t\u{e9}"),
        };
        e(bag.write("/chatter", t, &cdr(&s)?))?;
        let tf = TFMessage {
            transforms: vec![TransformStamped {
                header: header(t, "world"),
                child_frame_id: "boom".into(),
                transform: Transform {
                    translation: Vector3 {
                        x: kf * 0.01,
                        y: 2.0,
                        z: 3.0,
                    },
                    rotation: Quaternion::default(),
                },
            }],
        };
        e(bag.write("/tf", t, &cdr(&tf)?))?;
    }
    if k % 100 == 0 {
        let hs = HopSummary {
            header: header(t, ""),
            hop_index: (k / 100) as u32,
            touchdown_stamp: time(t - 300_000_000.min(t)),
            liftoff_stamp: time(t),
            stance_duration: 0.3,
            flight_duration: if k == 0 { f64::NAN } else { 0.2 },
            apex_height: 0.25 + kf * 1e-5,
            touchdown_speed: 1.0,
            liftoff_speed: 1.1,
            mean_speed: kf * 1e-4,
            peak_normal_force: 80.0,
            electrical_energy: 12.5,
        };
        e(bag.write("/hop_summary", t, &cdr(&hs)?))?;
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("write_fixture_bag: {e}");
        std::process::exit(1);
    }
}

fn run() -> anyhow_free::Result<()> {
    let mut args = std::env::args().skip(1);
    let mut out = None;
    let mut steps: Option<u64> = None;
    let mut options = WriterOptions::new();
    let mut realtime = false;
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        let num = |v: String| v.parse::<u64>().map_err(|e| format!("{v}: {e}"));
        match a.as_str() {
            "--steps" => steps = Some(num(value()?)?),
            "--compression" => {
                options = options.compression(
                    value()?
                        .parse()
                        .map_err(|e: hoppy_bag::Error| e.to_string())?,
                )
            }
            "--split-size" => options = options.max_file_size(Some(num(value()?)?)),
            "--split-duration-ms" => {
                options = options.max_file_duration_ns(Some(num(value()?)? * 1_000_000))
            }
            "--chunk-duration-ms" => {
                options = options.chunk_duration_ns(Some(num(value()?)? * 1_000_000))
            }
            "--realtime" => realtime = true,
            _ if out.is_none() && !a.starts_with('-') => out = Some(a),
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    let out = out.ok_or("usage: write_fixture_bag OUT_DIR [options]")?;
    let options = options.custom_data("generator", "hoppy_bag write_fixture_bag");
    let mut bag = BagWriter::create(&out, options).map_err(|e| e.to_string())?;
    let e = |r: hoppy_bag::Result<()>| r.map_err(|e| e.to_string());
    e(bag.add_topic(topic::<JointState>(
        "/joint_states",
        QosProfile::reliable(),
    )?))?;
    e(bag.add_topic(topic::<Clock>("/clock", QosProfile::best_effort())?))?;
    e(bag.add_topic(topic::<Contact>("/contact", QosProfile::reliable())?))?;
    e(bag.add_topic(topic::<MotorVoltage>(
        "/motor_voltage",
        QosProfile::reliable(),
    )?))?;
    e(bag.add_topic(topic::<std_msgs::String>(
        "/chatter",
        QosProfile::reliable(),
    )?))?;
    e(bag.add_topic(topic::<TFMessage>("/tf", QosProfile::reliable())?))?;
    e(bag.add_topic(topic::<HopSummary>(
        "/hop_summary",
        QosProfile::transient_local(),
    )?))?;
    let start = Instant::now();
    let limit = steps.unwrap_or(if realtime { u64::MAX } else { 1000 });
    let stdout = std::io::stdout();
    for k in 0..limit {
        if realtime {
            let due = start + Duration::from_millis(k);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        step(&mut bag, k)?;
        if realtime && k % 100 == 99 {
            let mut lock = stdout.lock();
            let _ = writeln!(lock, "step {k}");
            let _ = lock.flush();
        }
    }
    let meta = bag.finish().map_err(|e| e.to_string())?;
    println!(
        "wrote {} messages in {} files",
        meta.message_count,
        meta.files.len()
    );
    Ok(())
}
