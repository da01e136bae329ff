//! `hoppy_driver_node [--ros-args ...]`: the real HOPPY behind the same topics as the
//! simulator. See README.md and PROTOCOL.md.

mod ros;

use anyhow::Context;

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "hoppy_driver_node: error: {}",
                hoppy_ros::error::chain_message(e.as_ref())
            );
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> anyhow::Result<()> {
    let builder = hoppy_ros::NodeBuilder::from_args(std::env::args(), "hoppy_driver")?;
    if builder.user_args().len() > 1 {
        anyhow::bail!(
            "unexpected arguments {:?} (parameters go after --ros-args -p)",
            &builder.user_args()[1..]
        );
    }
    let node = builder.build().context("starting the ROS node")?;
    ros::run(node)
}
