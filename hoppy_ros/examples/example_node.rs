//! The smallest complete node: command line, parameters, publisher, validated subscription,
//! clock, logging and shutdown. Publishes a fake `/joint_states` at `rate` Hz whose hip
//! position follows the last valid `/motor_voltage` command.
//!
//! ```sh
//! scripts/netns target/release/examples/example_node --verbose --ros-args -p rate:=200.0 \
//!     -r __node:=demo --log-level debug
//! ```

use std::time::Duration;

use clap::Parser;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::Header;
use hoppy_ros::msgs::MotorVoltage;
use hoppy_ros::validate::MotorVoltageCheck;
use hoppy_ros::{qos, NodeBuilder, ParamDecl};

/// The node's own (non-ROS) options, parsed by clap from what `--ros-args` left over.
#[derive(Parser, Debug)]
struct Cli {
    /// Print every published sample.
    #[arg(long)]
    verbose: bool,
}

fn main() -> anyhow::Result<()> {
    // 1. Command line and environment (ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, ...).
    let builder = NodeBuilder::from_args(std::env::args(), "example_node")?;
    let cli = Cli::parse_from(builder.user_args());
    let mut node = builder.build()?;

    // 2. Parameters: typed, ranged, described; `ros2 param set` changes them live.
    let rate = node.declare_param(
        ParamDecl::new("rate", 100.0)
            .range(1.0, 1000.0, 0.0)
            .description("publish rate (Hz)"),
    )?;
    let gain = node.declare_param(
        ParamDecl::new("gain", 0.01)
            .description("hip position per volt and step (rad/V)")
            .validate(|g| {
                if g.is_finite() {
                    Ok(())
                } else {
                    Err("must be finite".into())
                }
            }),
    )?;

    // 3. Topics with the documented QoS.
    let states = node.publisher::<JointState>("/joint_states", qos::SENSOR_STREAM)?;
    let commands = node.subscription::<MotorVoltage>("/motor_voltage", qos::SENSOR_DATA)?;
    let mut check = MotorVoltageCheck::new(&["hip_joint", "knee_joint"], 12.0);

    // 4. The clock: wall or /clock, as `use_sim_time` says; the code is the same.
    let clock = node.clock();
    let shutdown = node.shutdown();
    tracing::info!(rate = rate.get(), "example node running");

    let mut hip = 0.0;
    while !shutdown.is_requested() {
        while let Some(cmd) = commands.take()? {
            if let Ok(volts) = check.check(&cmd, clock.now_nanos()) {
                hip += gain.get() * volts[0];
            }
        }
        let msg = JointState {
            header: Header::new(clock.now(), ""),
            name: vec!["hip_joint".into(), "knee_joint".into()],
            position: vec![hip, 0.0],
            velocity: vec![],
            effort: vec![],
        };
        if cli.verbose {
            tracing::debug!(?msg.position, "publish");
        }
        if let Err(e) = states.publish(msg) {
            tracing::warn!(error = %e, "dropped a joint state");
        }
        // 5. Sleep one period, waking at once on SIGINT/SIGTERM.
        shutdown.wait_timeout(Duration::from_secs_f64(1.0 / rate.get()));
    }
    tracing::info!(
        sent = states.sent(),
        accepted = check.counters().accepted,
        rejected = check.counters().rejected,
        "example node stopped"
    );
    Ok(())
}
