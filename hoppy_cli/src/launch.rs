//! `hoppy launch sim|hardware|FILE [name:=value ...]`: runs the project's ROS 2 launch files
//! (or any launch XML file) without a ROS installation, with the `hoppy_launch` crate.
//!
//! `sim`, `hardware` and `hoppy` name `launch/<name>.launch.xml` of this repository (found
//! from `HOPPY_SOURCE_DIR`, from the directory of this `hoppy` binary, or from the current
//! directory) or `share/hoppy_description/launch/` of a colcon install (`AMENT_PREFIX_PATH`).
//! Node executables are looked up in `--bin-dir`, `HOPPY_BIN_DIR`, the directory of this
//! `hoppy` (e.g. `target/release`), then the install prefixes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use hoppy_launch::{
    packages, parse_argument, plan, resolver_for, run as run_plan, PlanOptions, RunOptions,
    SignalForwarding, StopHandle, StopReason, Terminal,
};

/// Output format of `--dry-run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlanFormat {
    /// Commented shell command lines.
    Text,
    /// The whole plan as JSON (processes, argv, environment changes, parameter files).
    Json,
}

/// Arguments of `hoppy launch`.
#[derive(Debug, Args)]
pub struct LaunchArgs {
    /// `sim`, `hardware`, `hoppy` (the project's launch files) or the path of a launch XML file.
    pub launch: String,
    /// Launch arguments, `name:=value` (see `--show-args`).
    pub arguments: Vec<String>,
    /// Print the commands that would run (with their parameter files) instead of running them.
    #[arg(long)]
    pub dry_run: bool,
    /// Format of `--dry-run`.
    #[arg(long, value_enum, default_value = "text")]
    pub format: PlanFormat,
    /// List the launch arguments (name, description, default, choices) and exit.
    #[arg(long, short = 's')]
    pub show_args: bool,
    /// Where the node executables are (default: `HOPPY_BIN_DIR`, else next to this `hoppy`).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
}

/// The variable ROS 2 Jazzy uses to keep discovery on this host.
const DISCOVERY_RANGE: &str = "ROS_AUTOMATIC_DISCOVERY_RANGE";

/// Runs `hoppy launch`.
pub fn run(args: LaunchArgs) -> Result<()> {
    let env = hoppy_launch::supervisor::current_env();
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf));
    let bin_dirs: Vec<PathBuf> = match (&args.bin_dir, env.get("HOPPY_BIN_DIR")) {
        (Some(d), _) => vec![d.clone()],
        (None, Some(d)) if !d.is_empty() => vec![PathBuf::from(d)],
        _ => exe_dir.iter().cloned().collect(),
    };
    let cwd = std::env::current_dir().context("current directory")?;
    let file = launch_file(&args.launch, &env, exe_dir.as_deref(), &cwd)?;

    let mut arguments = Vec::new();
    for a in &args.arguments {
        match parse_argument(a) {
            Some(kv) => arguments.push(kv),
            None => bail!("launch argument `{a}` is not of the form name:=value"),
        }
    }
    // Like `hoppy run`: DDS traffic stays on this machine unless asked otherwise.
    let local_by_default = !env.contains_key(DISCOVERY_RANGE);
    let mut env_overrides = BTreeMap::new();
    if local_by_default {
        env_overrides.insert(DISCOVERY_RANGE.to_string(), "LOCALHOST".to_string());
    }
    let resolver = resolver_for(&file, &env, bin_dirs);
    let params_dir = std::env::temp_dir().join(format!("hoppy-launch-{}", std::process::id()));
    let listing = args.show_args;
    let opts = PlanOptions {
        arguments,
        env: env.clone(),
        env_overrides,
        params_dir,
        cwd,
        resolver,
        require_executables: !(args.dry_run || listing),
        allow_missing_arguments: listing,
    };
    let plan = plan(&file, &opts).with_context(|| format!("launch file {}", file.display()))?;

    if listing {
        print!("{}", show_arguments(&plan));
        return Ok(());
    }
    if args.dry_run {
        match args.format {
            PlanFormat::Text => print!("{}", plan.render_text()),
            PlanFormat::Json => println!("{}", plan.to_json()),
        }
        return Ok(());
    }
    if plan.processes.is_empty() {
        bail!("{} starts no process with these arguments", file.display());
    }
    if local_by_default {
        eprintln!(
            "[INFO] [launch]: {DISCOVERY_RANGE}=LOCALHOST: the nodes are visible on this machine \
             only (set {DISCOVERY_RANGE}=SUBNET to reach other hosts)"
        );
    }
    let stop = StopHandle::new();
    let _signals = SignalForwarding::install(&stop)?;
    let run_opts = RunOptions {
        console: Arc::new(Terminal),
        stop,
        log_dir: Some(log_dir(&env)),
        ..RunOptions::default()
    };
    let report = run_plan(&plan, &run_opts)?;
    if report.success() {
        return Ok(());
    }
    let failures: Vec<String> = report
        .failures()
        .iter()
        .map(|o| match o.exit {
            Some(e) => format!("{} ({e})", o.label),
            None => format!("{} (not started)", o.label),
        })
        .collect();
    match &report.reason {
        StopReason::ProcessExited { label, exit } => {
            bail!("{label} exited ({exit}); failed: {}", failures.join(", "))
        }
        reason => bail!("{reason}; failed: {}", failures.join(", ")),
    }
}

/// Resolves `sim`/`hardware`/`hoppy` (or another bare name) to the project's launch file;
/// anything with a `/` or ending in `.xml` is a path.
fn launch_file(
    name: &str,
    env: &BTreeMap<String, String>,
    exe_dir: Option<&Path>,
    cwd: &Path,
) -> Result<PathBuf> {
    if name.contains('/') || name.ends_with(".xml") {
        let p = cwd.join(name);
        if !p.is_file() {
            bail!("launch file {} does not exist", p.display());
        }
        return Ok(p);
    }
    let file = format!("{name}.launch.xml");
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(src) = env.get("HOPPY_SOURCE_DIR") {
        dirs.push(Path::new(src).join("launch"));
    }
    if let Some(root) = exe_dir.and_then(packages::find_source_root) {
        dirs.push(root.join("launch"));
    }
    let mut prefixes: Vec<PathBuf> = env
        .get("AMENT_PREFIX_PATH")
        .map(|p| {
            p.split(':')
                .filter(|s| !s.is_empty())
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default();
    if let Some(d) = exe_dir {
        prefixes.extend(packages::prefixes_around(&d.join("hoppy")));
    }
    dirs.extend(
        prefixes
            .iter()
            .map(|p| p.join("share").join("hoppy_description").join("launch")),
    );
    if let Some(root) = packages::find_source_root(cwd) {
        dirs.push(root.join("launch"));
    }
    for d in &dirs {
        let p = d.join(&file);
        if p.is_file() {
            return Ok(p);
        }
    }
    let searched: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
    bail!(
        "no launch file {file} (searched: {}); give a path, or set HOPPY_SOURCE_DIR to the \
         repository",
        if searched.is_empty() {
            "nowhere".to_string()
        } else {
            searched.join(", ")
        }
    )
}

/// `ROS_LOG_DIR`, else `ROS_HOME/log`, else `~/.ros/log`, plus a directory for this launch.
fn log_dir(env: &BTreeMap<String, String>) -> PathBuf {
    let base = env
        .get("ROS_LOG_DIR")
        .map(PathBuf::from)
        .or_else(|| env.get("ROS_HOME").map(|h| Path::new(h).join("log")))
        .or_else(|| {
            env.get("HOME")
                .map(|h| Path::new(h).join(".ros").join("log"))
        })
        .unwrap_or_else(|| std::env::temp_dir().join("ros_log"));
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    base.join(format!("hoppy-launch-{secs}-{}", std::process::id()))
}

/// The arguments as `ros2 launch --show-args` lists them.
fn show_arguments(plan: &hoppy_launch::Plan) -> String {
    let mut s = String::from("Arguments (pass arguments as '<name>:=<value>'):\n");
    for a in &plan.arguments {
        s.push_str(&format!("\n    '{}':\n        {}", a.name, a.description));
        if !a.choices.is_empty() {
            let quoted: Vec<String> = a.choices.iter().map(|c| format!("'{c}'")).collect();
            s.push_str(&format!(". Valid choices are: [{}]", quoted.join(", ")));
        }
        s.push('\n');
        match &a.default {
            Some(d) => s.push_str(&format!("        (default: '{d}')\n")),
            None => s.push_str("        (required)\n"),
        }
    }
    s
}
