//! Logging: `tracing` to stdout and to `/rosout` (`rcl_interfaces/msg/Log`), with the levels
//! of `--log-level` (or `RUST_LOG`, which wins when set).
//!
//! `--log-level LEVEL` sets the default; `--log-level NAME:=LEVEL` sets the level of the
//! `tracing` target `NAME` (a module path; a node's crate name works when it equals the node
//! name). DDS internals (`rustdds`, `ros2_client`) log through the `log` crate: their records
//! reach `tracing` (targets `rustdds`, `ros2_client`) only when one of them is named,
//! `--log-level rustdds:=warn`.
//! The `/rosout` records carry the node's name as logger name, wall-clock stamps, file,
//! module path and line of the event.

use std::cell::Cell;
use std::fmt::Write as _;
use std::sync::{Mutex, OnceLock};

use hoppy_msgs::rcl_interfaces::Log;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

use crate::args::RosArgs;
use crate::node::Publisher;

struct Sink {
    name: String,
    publisher: Publisher<Log>,
}

fn sink() -> &'static Mutex<Option<Sink>> {
    static SINK: OnceLock<Mutex<Option<Sink>>> = OnceLock::new();
    SINK.get_or_init(|| Mutex::new(None))
}

/// The `EnvFilter` directives for these arguments.
///
/// ```
/// let a = hoppy_ros::args::RosArgs::parse(["p", "--ros-args", "--log-level", "debug",
///     "--log-level", "hoppy_sim_node:=warn"])?;
/// assert_eq!(hoppy_ros::logging::directives(&a), "debug,rustdds=warn,ros2_client=warn,hoppy_sim_node=warn");
/// # Ok::<(), hoppy_ros::RosError>(())
/// ```
pub fn directives(args: &RosArgs) -> String {
    let default = args
        .log_levels
        .iter()
        .rev()
        .find(|l| l.logger.is_none())
        .map_or("info", |l| l.level.tracing_directive());
    let mut out = format!("{default},rustdds=warn,ros2_client=warn");
    for l in args.log_levels.iter().filter(|l| l.logger.is_some()) {
        if let Some(logger) = &l.logger {
            let _ = write!(out, ",{logger}={}", l.level.tracing_directive());
        }
    }
    out
}

/// Installs the process-wide subscriber (once; later calls do nothing).
pub fn init(args: &RosArgs, node: &str) {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let filter = match std::env::var("RUST_LOG") {
            Ok(v) if !v.is_empty() => EnvFilter::new(v),
            _ => EnvFilter::new(directives(args)),
        };
        let stdout = (args.stdout_logs != Some(false)).then(|| {
            tracing_subscriber::fmt::layer()
                .with_target(true)
                .with_ansi(false)
        });
        let result = tracing_subscriber::registry()
            .with(filter)
            .with(stdout)
            .with(RosoutLayer)
            .try_init();
        if result.is_err() {
            // Someone else installed a subscriber first; keep theirs.
            tracing::debug!(node, "tracing subscriber already installed");
        }
        // RustDDS and ros2-client log through `log`. Forwarded only when asked for by name
        // (`--log-level rustdds:=warn`): even their errors include expected ones here (leaving
        // the multicast group that LOCALHOST never joined), and their `log` calls then cost
        // nothing.
        if let Some(level) = dds_log_level(args) {
            if log::set_logger(&LOG_BRIDGE).is_ok() {
                log::set_max_level(level);
            }
        }
    });
}

/// The most verbose level asked for a DDS crate (`rustdds`, `ros2_client`) by
/// `--log-level NAME:=LEVEL`, if any.
fn dds_log_level(args: &RosArgs) -> Option<log::LevelFilter> {
    use crate::args::LogLevel;
    args.log_levels
        .iter()
        .filter(|l| {
            l.logger
                .as_deref()
                .is_some_and(|n| bridge_target(n) != "dds")
        })
        .map(|l| match l.level {
            LogLevel::Debug => log::LevelFilter::Debug,
            LogLevel::Info => log::LevelFilter::Info,
            LogLevel::Warn => log::LevelFilter::Warn,
            LogLevel::Error | LogLevel::Fatal => log::LevelFilter::Error,
        })
        .max()
}

/// Forwards `log` records to `tracing` (at the level set by [`dds_log_level`]), under the
/// target `rustdds` or `ros2_client` so that the filter directives above apply, with the
/// record's own target as a field.
struct LogBridge;

static LOG_BRIDGE: LogBridge = LogBridge;

impl log::Log for LogBridge {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::max_level()
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let from = record.target();
        let args = record.args();
        // tracing's targets are static: one per crate we know, the rest as `dds`.
        macro_rules! forward {
            ($target:literal) => {
                match record.level() {
                    log::Level::Error => tracing::error!(target: $target, from, "{args}"),
                    log::Level::Warn => tracing::warn!(target: $target, from, "{args}"),
                    log::Level::Info => tracing::info!(target: $target, from, "{args}"),
                    _ => tracing::debug!(target: $target, from, "{args}"),
                }
            };
        }
        match bridge_target(from) {
            "ros2_client" => forward!("ros2_client"),
            "rustdds" => forward!("rustdds"),
            _ => forward!("dds"),
        }
    }

    fn flush(&self) {}
}

/// The `tracing` target for a `log` record's target.
fn bridge_target(log_target: &str) -> &'static str {
    if log_target.starts_with("ros2_client") {
        "ros2_client"
    } else if log_target.starts_with("rustdds") {
        "rustdds"
    } else {
        "dds"
    }
}

/// Routes log records to `/rosout` through `publisher`, as node `name`.
pub(crate) fn attach_rosout(name: &str, publisher: Publisher<Log>) {
    let mut s = sink().lock().unwrap_or_else(|e| e.into_inner());
    if s.is_none() {
        *s = Some(Sink {
            name: name.to_string(),
            publisher,
        });
    }
}

/// Stops `/rosout` output if node `name` owns it (the node is going away).
pub(crate) fn detach_rosout(name: &str) {
    let mut s = sink().lock().unwrap_or_else(|e| e.into_inner());
    if s.as_ref().is_some_and(|sink| sink.name == name) {
        *s = None;
    }
}

/// The `tracing` layer that publishes to `/rosout`.
pub struct RosoutLayer;

#[derive(Default)]
struct Collect {
    message: String,
    fields: String,
}

impl Visit for Collect {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.fields, " {}={value}", field.name());
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.fields, " {}={value:?}", field.name());
        }
    }
}

fn level(l: &Level) -> u8 {
    match *l {
        Level::ERROR => Log::ERROR,
        Level::WARN => Log::WARN,
        Level::INFO => Log::INFO,
        _ => Log::DEBUG,
    }
}

thread_local! {
    static IN_ROSOUT: Cell<bool> = const { Cell::new(false) };
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        if IN_ROSOUT.with(|f| f.replace(true)) {
            return; // an event from inside publishing: do not recurse
        }
        let meta = event.metadata();
        if !(meta.target().starts_with("rustdds") || meta.target().starts_with("ros2_client")) {
            if let Ok(guard) = sink().try_lock() {
                if let Some(s) = guard.as_ref() {
                    let mut c = Collect::default();
                    event.record(&mut c);
                    let record = Log {
                        stamp: crate::clock::wall_now(),
                        level: level(meta.level()),
                        name: s.name.clone(),
                        msg: format!("{}{}", c.message, c.fields),
                        file: meta.file().unwrap_or_default().to_string(),
                        function: meta.module_path().unwrap_or_default().to_string(),
                        line: meta.line().unwrap_or_default(),
                    };
                    // A failed /rosout publish is not worth a log line of its own.
                    let _ = s.publisher.publish(record);
                }
            }
        }
        IN_ROSOUT.with(|f| f.set(false));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dds_log_records_are_forwarded_only_when_asked_for() {
        assert_eq!(bridge_target("rustdds::rtps::dp_event_loop"), "rustdds");
        assert_eq!(bridge_target("ros2_client::node"), "ros2_client");
        assert_eq!(bridge_target("mio::poll"), "dds");
        let level = |argv: &[&str]| {
            let a = RosArgs::parse(argv.iter().copied()).expect("arguments");
            dds_log_level(&a)
        };
        assert_eq!(level(&["n", "--ros-args", "--log-level", "debug"]), None);
        assert_eq!(
            level(&["n", "--ros-args", "--log-level", "hoppy_sim_node:=debug"]),
            None
        );
        assert_eq!(
            level(&["n", "--ros-args", "--log-level", "rustdds:=warn"]),
            Some(log::LevelFilter::Warn)
        );
        assert_eq!(
            level(&[
                "n",
                "--ros-args",
                "--log-level",
                "rustdds:=error",
                "--log-level",
                "ros2_client:=info"
            ]),
            Some(log::LevelFilter::Info)
        );
    }
}
