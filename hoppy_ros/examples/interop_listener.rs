//! Interop peer (node under test): subscribes `/motor_voltage` (best-effort reader, as the
//! sensor profile), validates each command and prints `MV <sec> <nanosec> <name>=<volts>…`
//! for accepted ones and `REJECT <kind> <reason>` for rejected ones; ends with
//! `COUNTS accepted=N rejected=M`.
//!
//! `interop_listener [--count N] [--timeout S] [--ros-args ...]`

use std::time::{Duration, Instant};

use clap::Parser;
use hoppy_ros::msgs::MotorVoltage;
use hoppy_ros::validate::MotorVoltageCheck;
use hoppy_ros::{qos, NodeBuilder};

#[derive(Parser, Debug)]
struct Cli {
    /// Exit after this many accepted commands.
    #[arg(long, default_value_t = 10)]
    count: u64,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 20.0)]
    timeout: f64,
}

fn main() -> anyhow::Result<()> {
    let builder = NodeBuilder::from_args(std::env::args(), "interop_listener")?;
    let cli = Cli::parse_from(builder.user_args());
    let mut node = builder.build()?;
    let sub = node.subscription::<MotorVoltage>("/motor_voltage", qos::SENSOR_DATA)?;
    let mut check = MotorVoltageCheck::new(&["hip_joint", "knee_joint"], 12.0);
    println!("READY {}", node.fully_qualified_name());
    let deadline = Instant::now() + Duration::from_secs_f64(cli.timeout);
    while check.counters().accepted < cli.count && !node.shutdown_requested() {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        let Some(mv) = sub.wait(left.min(Duration::from_millis(200)))? else {
            continue;
        };
        match check.check(&mv, 0) {
            Ok(volts) => {
                let pairs: Vec<String> = ["hip_joint", "knee_joint"]
                    .iter()
                    .zip(&volts)
                    .map(|(n, v)| format!("{n}={v}"))
                    .collect();
                println!(
                    "MV {} {} {}",
                    mv.header.stamp.sec,
                    mv.header.stamp.nanosec,
                    pairs.join(" ")
                );
            }
            Err(e) => println!("REJECT {} {e}", e.kind()),
        }
    }
    let c = check.counters();
    println!("COUNTS accepted={} rejected={}", c.accepted, c.rejected);
    Ok(())
}
