//! `hoppy`: the user's entry points. One file per subcommand; only `main` maps results to exit
//! codes.

mod analyze;
mod fake_mcu;
mod launch;
mod output;
mod record;
mod run;
mod sim;
mod view;

use clap::{Parser, Subcommand};

/// HOPPY for ROS 2: simulate, run, record and analyse the HOPPY hopping robot.
#[derive(Debug, Parser)]
#[command(name = "hoppy", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job: simulator and controller as ROS 2 nodes over DDS, hopping in closed loop.
    Run(run::RunArgs),
    /// Headless simulation (no ROS): prints the per-hop table.
    Sim(sim::SimArgs),
    /// Record HOPPY topics into a rosbag2 bag (MCAP storage).
    Record(record::RecordArgs),
    /// A fake HOPPY microcontroller on a pseudo-terminal, simulating the robot (physical mode).
    ///
    /// Prints the pty path first, then answers control lines on stdin: a fault (`drop 5`,
    /// `corrupt 3`, `delay 30`, `stall 100`, `disconnect 200`, `reset`, ...), `stats`, `path`,
    /// `plant` (the simulated robot's true state as JSON), `quit`. The robot is held at its start
    /// pose (the driver's calibration pose) until the motors are first driven.
    FakeMcu(fake_mcu::FakeMcuArgs),
    /// Run a launch file (sim, hardware, or a path) without ROS.
    Launch(launch::LaunchArgs),
    /// Per-hop table, summary, figures and an animation from a recorded bag.
    Analyze(analyze::AnalyzeArgs),
    /// Live view in the browser and over the Foxglove WebSocket protocol (or replay a bag).
    View(view::ViewArgs),
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Sim(args) => sim::run(args),
        Command::Record(args) => record::run(args),
        Command::FakeMcu(args) => fake_mcu::run(args),
        Command::Launch(args) => launch::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::View(args) => view::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hoppy: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
