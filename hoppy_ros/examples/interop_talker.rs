//! Interop peer (node under test): publishes `/joint_states` and `/contact` at `--rate`,
//! `/robot_description` once (latched), and declares parameters for `ros2 param` tests.
//! Prints `READY <fqn>` once everything is created, and `PARAM name=value` on changes.
//!
//! `interop_talker [--rate HZ] [--duration S] [--ros-args ...]`

use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Parser;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{self, Header};
use hoppy_ros::msgs::Contact;
use hoppy_ros::{qos, NodeBuilder, ParamDecl};

#[derive(Parser, Debug)]
struct Cli {
    /// Publish rate (Hz); overridden by the `rate` parameter if set there.
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
    /// Stop after this many seconds (0: until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0.0)]
    duration: f64,
}

const JOINTS: [&str; 4] = [
    "boom_yaw_joint",
    "boom_pitch_joint",
    "hip_joint",
    "knee_joint",
];

fn main() -> anyhow::Result<()> {
    let builder = NodeBuilder::from_args(std::env::args(), "interop_talker")?;
    let cli = Cli::parse_from(builder.user_args());
    let mut node = builder.build().context("starting the node")?;

    let rate = node.declare_param(
        ParamDecl::new("rate", cli.rate)
            .range(1.0, 10_000.0, 0.0)
            .description("publish rate (Hz)"),
    )?;
    let mut gain = node.declare_param(
        ParamDecl::new("gain", 1.5)
            .range(0.0, 10.0, 0.0)
            .description("a gain (1)")
            .validate(|g| {
                if *g == 7.0 {
                    Err("7 is not allowed".into())
                } else {
                    Ok(())
                }
            }),
    )?;
    node.declare_param(ParamDecl::new("mode", String::from("sim")).read_only())?;
    node.declare_param(ParamDecl::new("limits.hip", vec![-1.0, 1.0]))?;
    node.declare_param(ParamDecl::new("count", 3_i64).range(0, 10, 1))?;

    let js_pub = node.publisher::<JointState>("/joint_states", qos::SENSOR_STREAM)?;
    let contact_pub = node.publisher::<Contact>("/contact", qos::SENSOR_STREAM)?;
    let desc_pub = node.publisher::<std_msgs::String>("/robot_description", qos::LATCHED)?;
    desc_pub.publish(std_msgs::String {
        data: "<robot name=\"hoppy\"/>".into(),
    })?;
    println!("READY {}", node.fully_qualified_name());

    let clock = node.clock();
    let start = Instant::now();
    let mut seq: u32 = 0;
    let mut next = Instant::now();
    while !node.shutdown_requested() {
        if cli.duration > 0.0 && start.elapsed().as_secs_f64() > cli.duration {
            break;
        }
        if let Some(g) = gain.changed() {
            println!("PARAM gain={g}");
        }
        let header = Header::new(clock.now(), "");
        let s = f64::from(seq);
        js_pub.publish(JointState {
            header: header.clone(),
            name: JOINTS.iter().map(|s| s.to_string()).collect(),
            position: vec![s, 0.1, 0.2, 0.3],
            velocity: vec![0.0; 4],
            effort: vec![0.0; 4],
        })?;
        contact_pub.publish(Contact {
            header,
            in_contact: seq % 2 == 0,
            normal_force: if seq % 2 == 0 { 10.0 } else { f64::NAN },
            event: Contact::EVENT_NONE,
            hop_index: seq,
            source: Contact::SOURCE_SIMULATED,
        })?;
        seq = seq.wrapping_add(1);
        next += Duration::from_secs_f64(1.0 / rate.get());
        let now = Instant::now();
        if next > now {
            node.shutdown().wait_timeout(next - now);
        } else {
            next = now;
        }
    }
    println!("DONE sent={}", js_pub.sent());
    Ok(())
}
