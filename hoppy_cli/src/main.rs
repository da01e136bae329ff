//! `hoppy`: the user's entry points. One file per subcommand; only `main` maps results to exit
//! codes.

mod analyze;
mod bridge;
mod fake_mcu;
mod launch;
mod output;
mod record;
mod run;
mod sim;
mod tap_source;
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
    /// Internal (used by the `./hoppy` wrapper): serve on this machine the view that the
    /// given command line serves inside hoppy's network namespace, through a Unix socket.
    #[command(hide = true)]
    ViewBridge(ViewBridgeArgs),
}

/// Arguments of `hoppy view-bridge`.
#[derive(Debug, clap::Args)]
struct ViewBridgeArgs {
    /// The Unix socket the namespaced command listens on (its `HOPPY_VIEW_SOCKET`).
    #[arg(long)]
    socket: std::path::PathBuf,
    /// The user's command line, after `--` (without the program name).
    #[arg(last = true, allow_hyphen_values = true)]
    args: Vec<std::ffi::OsString>,
}

/// The view a `hoppy` command line serves, parsed with the real definitions; None when it
/// serves none (or does not parse: the real command then reports that).
fn served_view(args: &[std::ffi::OsString]) -> Option<bridge::ViewTarget> {
    let argv = std::iter::once(std::ffi::OsString::from("hoppy")).chain(args.iter().cloned());
    match Cli::try_parse_from(argv).ok()?.command {
        Command::Run(r) if r.view => Some(bridge::ViewTarget {
            addr: std::net::SocketAddr::from(([127, 0, 0, 1], r.view_port)),
            port_option: "--view-port",
        }),
        Command::View(v) => Some(bridge::ViewTarget {
            addr: std::net::SocketAddr::new(v.addr, v.port),
            port_option: "--port",
        }),
        _ => None,
    }
}

/// Set by the `./hoppy` wrapper to its own pid for the hoppy it starts in the network
/// namespace (its direct child).
const WRAPPER_PID_VAR: &str = "HOPPY_WRAPPER_PID";

/// Under the `./hoppy` wrapper: ask the kernel for SIGTERM when the wrapper dies. A SIGKILLed
/// wrapper cannot forward anything, and without this the namespaced hoppy (and the nodes it
/// supervises) would run on, orphaned; SIGTERM stops it as Ctrl-C does. Runs before any
/// thread starts, and clears the variable so that processes hoppy starts do not inherit it.
fn die_with_wrapper() -> Result<(), String> {
    let Some(value) = std::env::var_os(WRAPPER_PID_VAR) else {
        return Ok(());
    };
    std::env::remove_var(WRAPPER_PID_VAR);
    let wrapper: i32 = value
        .to_str()
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| format!("{WRAPPER_PID_VAR}={value:?} is not a process id"))?;
    nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM)
        .map_err(|e| format!("cannot follow the ./hoppy wrapper (prctl): {e}"))?;
    // The wrapper may have died before the request: then we are someone else's child already.
    if nix::unistd::getppid().as_raw() != wrapper {
        return Err("the ./hoppy wrapper that started this process is gone".into());
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = die_with_wrapper() {
        eprintln!("hoppy: error: {e}");
        return std::process::ExitCode::FAILURE;
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Sim(args) => sim::run(args),
        Command::Record(args) => record::run(args),
        Command::FakeMcu(args) => fake_mcu::run(args),
        Command::Launch(args) => launch::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::View(args) => view::run(args),
        Command::ViewBridge(args) => bridge::outside(&args.socket, served_view(&args.args)),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "hoppy: error: {}",
                hoppy_ros::error::chain_message(e.as_ref())
            );
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn served(line: &str) -> Option<(String, &'static str)> {
        let args: Vec<std::ffi::OsString> = line.split_whitespace().map(Into::into).collect();
        served_view(&args).map(|t| (t.addr.to_string(), t.port_option))
    }

    #[test]
    fn the_bridge_reads_the_view_address_from_the_users_command_line() {
        assert_eq!(served("run"), None);
        assert_eq!(served("run --hops 3"), None);
        assert_eq!(
            served("run --view"),
            Some(("127.0.0.1:8765".into(), "--view-port"))
        );
        assert_eq!(
            served("run --hops 4 --view --view-port 9001"),
            Some(("127.0.0.1:9001".into(), "--view-port"))
        );
        assert_eq!(served("view"), Some(("127.0.0.1:8765".into(), "--port")));
        assert_eq!(
            served("view --bag b --loop --port 0 --addr 0.0.0.0"),
            Some(("0.0.0.0:0".into(), "--port"))
        );
        assert_eq!(served("sim --hops 2"), None);
        assert_eq!(served("--help"), None);
        assert_eq!(served("view --no-such-flag"), None);
        assert_eq!(served("run --view --view-port 70000"), None);
        assert_eq!(served(""), None);
    }
}
