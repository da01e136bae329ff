//! `hoppy_sim_node`: the HOPPY simulator as a ROS 2 node.
//!
//! Publishes `/clock`, `/joint_states`, `/contact`, `/robot_description`, `/tf`, `/hop_summary`
//! and `/diagnostics`; subscribes `/motor_voltage`. Standard `--ros-args`; parameters below.

mod controls;
mod node;
mod schedule;

fn main() -> std::process::ExitCode {
    match node::run(std::env::args()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "hoppy_sim_node: error: {}",
                hoppy_ros::error::chain_message(e.as_ref())
            );
            std::process::ExitCode::FAILURE
        }
    }
}
