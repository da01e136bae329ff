//! `hoppy view`: the live view (web page + Foxglove WebSocket server) of a running simulator
//! or driver, or of a recorded bag (`--bag DIR [--rate X]`).

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use clap::Args;
use hoppy_ros::NodeBuilder;
use hoppy_view::{live, LiveOptions, Replay, Server, ServerOptions};

use crate::tap_source::TapFeed;

/// Default port of the page and the Foxglove server (Foxglove's usual one).
pub const DEFAULT_PORT: u16 = 8765;

/// Arguments of `hoppy view`.
#[derive(Debug, Args, Clone)]
pub struct ViewArgs {
    /// Port of the page and the Foxglove WebSocket server (0: any free port).
    #[arg(long, default_value_t = DEFAULT_PORT)]
    pub port: u16,
    /// Address to listen on (default loopback only).
    #[arg(long, default_value = "127.0.0.1")]
    pub addr: IpAddr,
    /// Replay this bag (directory or .mcap file) instead of joining the ROS graph.
    #[arg(long)]
    pub bag: Option<PathBuf>,
    /// Replay speed, times the recorded one.
    #[arg(long, default_value_t = 1.0, requires = "bag")]
    pub rate: f64,
    /// Replay in a loop.
    #[arg(long = "loop", requires = "bag")]
    pub looping: bool,
    /// Controller node whose `vertical_peak` the hop-height control sets.
    #[arg(long, default_value = "/hoppy_controller")]
    pub controller: String,
    /// Show only; the page's controls are disabled.
    #[arg(long)]
    pub read_only: bool,
}

/// A viewer running in the background of another command (`hoppy run --view`).
pub struct Background {
    server: Server,
    /// Forwards the view out of the network namespace, when `./hoppy` asked for it.
    bridge: Option<crate::bridge::Inner>,
    shutdown: hoppy_ros::Shutdown,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Background {
    /// The page's URL (where the user's browser reaches it).
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr())
    }

    /// The address of the page and the Foxglove server, for the user.
    pub fn addr(&self) -> SocketAddr {
        crate::bridge::shown_addr(self.bridge.as_ref(), self.server.addr())
    }

    /// Stops the viewer node and the server.
    pub fn stop(mut self) {
        self.bridge = None;
        self.shutdown.request();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.server.stop();
    }
}

fn default_localhost() {
    // Like `hoppy run`: stay on this machine unless the environment says otherwise.
    if std::env::var_os("ROS_AUTOMATIC_DISCOVERY_RANGE").is_none()
        && std::env::var_os("ROS_LOCALHOST_ONLY").is_none()
    {
        std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    }
}

/// Starts the live viewer in the background: its node (signals left to the caller) and server.
/// With `tap`, the simulator's 1 kHz topics come from its recording tap instead of DDS.
pub fn start_live(args: &ViewArgs, tap: Option<TapFeed>) -> Result<Background> {
    default_localhost();
    let hub = live::live_hub()?;
    let server = Server::start(
        Arc::clone(&hub),
        ServerOptions {
            addr: SocketAddr::new(args.addr, args.port),
            ..ServerOptions::default()
        },
    )?;
    let node = NodeBuilder::from_args(["hoppy_view"], "hoppy_view")?
        .handle_signals(false)
        .logging(false)
        .build()
        .context("starting the viewer node")?;
    let shutdown = node.shutdown();
    let opts = LiveOptions {
        controller: args.controller.clone(),
        controls: !args.read_only,
    };
    let thread = std::thread::Builder::new()
        .name("view-live".into())
        .spawn(move || {
            let tapped = tap.map(|t| t.frames);
            if let Err(e) = live::run_with_tap(node, hub, &opts, tapped) {
                tracing::error!(error = %e, "viewer node failed");
            }
        })
        .context("starting the viewer thread")?;
    let bridge = crate::bridge::Inner::from_env(server.addr());
    Ok(Background {
        server,
        bridge,
        shutdown,
        thread: Some(thread),
    })
}

/// `hoppy view`.
pub fn run(args: ViewArgs) -> Result<()> {
    if let Some(bag) = &args.bag {
        if !(args.rate.is_finite() && args.rate > 0.0) {
            bail!("--rate must be positive, got {}", args.rate);
        }
        let replay = Replay::open(bag)?;
        let hub = replay.hub()?;
        let server = Server::start(
            Arc::clone(&hub),
            ServerOptions {
                addr: SocketAddr::new(args.addr, args.port),
                ..ServerOptions::default()
            },
        )?;
        // Before the line below, which tells the user (and tests) that the replay is up.
        let shutdown = hoppy_ros::Shutdown::install_signal_handlers()?;
        let bridge = crate::bridge::Inner::from_env(server.addr());
        let shown = crate::bridge::shown_addr(bridge.as_ref(), server.addr());
        eprintln!(
            "hoppy view: replaying {} ({} messages) at {}x on http://{shown}/  (Foxglove: ws://{shown})",
            bag.display(),
            replay.len(),
            args.rate,
        );
        let stop = AtomicBool::new(false);
        std::thread::scope(|s| -> Result<()> {
            let player = s.spawn(|| replay.play(&hub, args.rate, args.looping, &stop));
            while !shutdown.is_requested() {
                std::thread::sleep(Duration::from_millis(50));
            }
            stop.store(true, std::sync::atomic::Ordering::Release);
            match player.join() {
                Ok(r) => r.map(|_| ()).map_err(anyhow::Error::from),
                Err(_) => bail!("the replay thread panicked"),
            }
        })?;
        drop(bridge);
        server.stop();
        return Ok(());
    }
    default_localhost();
    let hub = live::live_hub()?;
    let server = Server::start(
        Arc::clone(&hub),
        ServerOptions {
            addr: SocketAddr::new(args.addr, args.port),
            ..ServerOptions::default()
        },
    )?;
    let node = NodeBuilder::from_args(["hoppy_view"], "hoppy_view")?
        .build()
        .context("starting the viewer node")?;
    let bridge = crate::bridge::Inner::from_env(server.addr());
    let shown = crate::bridge::shown_addr(bridge.as_ref(), server.addr());
    eprintln!("hoppy view: open http://{shown}/  (Foxglove: ws://{shown}); Ctrl-C stops");
    let opts = LiveOptions {
        controller: args.controller.clone(),
        controls: !args.read_only,
    };
    live::run(node, hub, &opts)?;
    drop(bridge);
    server.stop();
    Ok(())
}
