//! `hoppy run`: the main job. Starts the simulator and the controller as separate ROS 2 nodes
//! talking over DDS, hops for a number of hops or seconds at a commanded speed, records a bag,
//! and prints the per-hop table (from `/hop_summary`) and a summary.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::HopSummary;
use hoppy_ros::{qos, NodeBuilder};
use hoppy_sim_node::{FidelityMode, HopRecord};

use crate::output::{self, Format, LoopHealth, Summary};
use crate::record::{writer_options, Recorder};
use crate::tap_source::TapSource;

/// Arguments of `hoppy run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Number of hops (default 20 unless --duration is given).
    #[arg(long, conflicts_with = "duration")]
    pub hops: Option<u32>,
    /// Simulated seconds to run instead of a number of hops.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Commanded forward speed (m/s; negative: backwards).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Record a rosbag2 bag of every topic into this directory.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Simulator fidelity mode: reference or physical.
    #[arg(long, default_value = "reference")]
    pub mode: FidelityMode,
    /// Stepping: lockstep (deterministic, as fast as possible) or realtime (wall clock, 1 kHz).
    /// Default lockstep, realtime with --view. In realtime both nodes run at nice -20 where
    /// this process may set it (root, or `ulimit -e` 40), ahead of other work on the machine
    /// (`--sim-param nice:=N --controller-param nice:=N` to choose).
    #[arg(long, value_parser = ["lockstep", "realtime"])]
    pub stepping: Option<String>,
    /// Serve the live view (page and Foxglove server) while running; without --hops or
    /// --duration the run then goes on until Ctrl-C.
    #[arg(long)]
    pub view: bool,
    /// Port of the view (with --view).
    #[arg(long, default_value_t = crate::view::DEFAULT_PORT)]
    pub view_port: u16,
    /// Give up if the run takes longer than this on the wall clock (s).
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
    /// Pass the nodes' own log output through (otherwise it goes to a log file).
    #[arg(long)]
    pub verbose: bool,
    /// Extra `--ros-args` parameters for the controller, `name:=value` (repeatable).
    #[arg(long = "controller-param", value_name = "NAME:=VALUE")]
    pub controller_params: Vec<String>,
    /// A ROS 2 parameter file for the controller (`--params-file`), e.g.
    /// `hoppy_controller_node/config/high_speed.yaml`; `--speed` and `--controller-param`
    /// override it.
    #[arg(long, value_name = "FILE")]
    pub controller_params_file: Option<PathBuf>,
    /// Extra `--ros-args` parameters for the simulator, `name:=value` (repeatable).
    #[arg(long = "sim-param", value_name = "NAME:=VALUE")]
    pub sim_params: Vec<String>,
    /// Busy-poll (yielding the core between looks) for the other node's reply up to this long
    /// before blocking, in the simulator and the controller (s, 0 to 0.1; the nodes'
    /// `spin_wait`; in realtime the simulator also polls the clock for the last this long
    /// before each tick). Default: in lockstep 0 when the nodes are pinned (`--cpu`), else
    /// 0.0003; in realtime 0.002 when pinned (the nodes never sleep: one CPU stays busy for
    /// the run), else 0.
    #[arg(long, value_name = "SECONDS")]
    pub spin_wait: Option<f64>,
    /// Run the simulator and the controller on one CPU (the nodes' `cpu_affinity`): `auto`
    /// picks the idlest CPU this process may use (of near-equals, one by process id; nothing
    /// to pin on a one-CPU machine), `none` leaves them to the kernel, a number names the CPU.
    /// Each step is one chain of hand-offs between the two nodes' threads; on one CPU none of
    /// them waits for a halted CPU to wake. In lockstep the pinned nodes also run
    /// `scheduling_policy:=batch` (`--sim-param` and `--controller-param` override either).
    #[arg(long, default_value = "auto", value_name = "auto|none|CPU")]
    pub cpu: String,
    /// Do not start a controller: use one started elsewhere (e.g. `hoppy_controller_node` on
    /// another host, both with `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`).
    #[arg(long, conflicts_with_all = ["controller_params", "controller_params_file"])]
    pub external_controller: bool,
}

/// Above this commanded speed (m/s) the default gains saturate (measured: about 1.07 m/s for a
/// 1.4 m/s command, hoppy_controller_node's README); `config/high_speed.yaml` goes faster.
const DEFAULT_GAINS_TOP_SPEED: f64 = 1.1;

/// A note for a fast command run with the default gains, which cannot reach it.
fn fast_running_note(args: &RunArgs) -> Option<String> {
    let defaults = args.controller_params_file.is_none()
        && args.controller_params.is_empty()
        && !args.external_controller;
    (defaults && args.speed.abs() > DEFAULT_GAINS_TOP_SPEED).then(|| {
        format!(
            "hoppy run: note: with the default gains the controller tops out at about 1.07 m/s; \
             for {} m/s add --controller-params-file \
             hoppy_controller_node/config/high_speed.yaml",
            args.speed
        )
    })
}

/// How long the nodes poll for a lockstep reply before blocking, by default. A lockstep step
/// waits for a reply that takes 50-150 µs; blocking for it lets this VM's idle vCPU halt, and
/// waking a halted vCPU costs more than the reply itself: measured (LOOP.md) 5.2x real time
/// blocking, 12.9-14.8x polling in both nodes. 0.3 ms covers the reply with margin; in
/// realtime the next sample is a whole period away, so polling would only burn the core.
pub const LOCKSTEP_SPIN_WAIT: f64 = 0.0003;

/// How long the nodes poll by default in realtime when pinned to one CPU: two 1 kHz periods,
/// so neither ever sleeps. A thread that sleeps to each tick lets the vCPU halt, and this VM
/// then wakes it over 1 ms late 1.5-2.8 times a second; on a CPU kept busy by the two polling
/// nodes (each yielding to the other and to the DDS threads) 60 s runs had no late command in
/// 14 of 18, 1-3 in the others, against 3-4 sleeping (LOOP.md, session 22). Polling backs off
/// while another process contends for the CPU.
pub const REALTIME_SPIN_WAIT: f64 = 0.002;

/// The nodes' `spin_wait`: the user's, checked against the nodes' range, or the default for
/// the stepping. In lockstep nodes pinned to one CPU do not poll by default: the reply they
/// would poll for needs that CPU (measured: 17-18x real time either way, LOOP.md); in
/// realtime only pinned nodes do: spread over the CPUs, two polling nodes keep both busy and
/// their DDS threads wait for them.
pub fn spin_wait(requested: Option<f64>, stepping: &str, pinned: bool) -> Result<f64> {
    match requested {
        Some(s) if s.is_finite() && (0.0..=0.1).contains(&s) => Ok(s),
        Some(s) => bail!("--spin-wait must be between 0 and 0.1 s, got {s}"),
        None if stepping == "lockstep" && !pinned => Ok(LOCKSTEP_SPIN_WAIT),
        None if stepping == "realtime" && pinned => Ok(REALTIME_SPIN_WAIT),
        None => Ok(0.0),
    }
}

/// The nodes' `cpu_affinity` and `scheduling_policy` for `--cpu`'s choice: on one CPU a
/// lockstep loop also runs `batch`, so that a node woken by the other's sample does not
/// preempt it before it has sent the rest of its step (measured: 27.5-28x real time against
/// 20.4-20.8x, LOOP.md). Realtime keeps the default policy: a `batch` thread woken by its
/// sample would wait behind whatever else runs on that CPU.
pub fn scheduling_params(cpu: Option<usize>, stepping: &str) -> Vec<String> {
    let Some(c) = cpu else { return Vec::new() };
    let mut params = vec![format!("cpu_affinity:=[{c}]")];
    if stepping == "lockstep" {
        params.push("scheduling_policy:=batch".into());
    }
    params
}

/// The nodes' nice value in realtime, where this process may set it: the most CPU share
/// against other work on the machine. With two busy loops beside a 60 s realtime run, 76-102
/// steps ran on a late command at nice 0 and 3-13 at -20, p99 1.7-2.3 ms against 0.2-0.3 ms
/// (LOOP.md, session 29).
pub const REALTIME_NICE: i32 = hoppy_ros::scheduling::HIGHEST_PRIORITY_NICE;

/// The nice value `hoppy run` gives both nodes: [`REALTIME_NICE`] in realtime if `permitted`
/// (root, or `ulimit -e` high enough), else none (their own default, 0) with a note to say why;
/// none in lockstep, whose loop uses the CPU it gets and waits for nothing else.
pub fn nodes_nice(
    stepping: &str,
    permitted: impl FnOnce(i32) -> bool,
) -> (Option<i32>, Option<String>) {
    if stepping != "realtime" {
        return (None, None);
    }
    if permitted(REALTIME_NICE) {
        return (Some(REALTIME_NICE), None);
    }
    let note = format!(
        "hoppy run: note: the nodes run at nice 0: nice {REALTIME_NICE}, which keeps the realtime \
         loop ahead of other work on this machine, needs root or ulimit -e {}",
        20 - REALTIME_NICE
    );
    (None, Some(note))
}

/// How long `--cpu auto` watches the CPUs' idle time before choosing one.
const CPU_SAMPLE: Duration = Duration::from_millis(50);

/// Where `--cpu` puts both nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// Where the kernel schedules them (`none`, or `auto` on a one-CPU machine).
    Kernel,
    /// On this CPU.
    Cpu(usize),
    /// On the idlest CPU (`auto`), chosen when the nodes start.
    Idlest,
}

impl Placement {
    /// `--cpu`'s value, checked against `allowed` (the CPUs this process may use).
    pub fn parse(requested: &str, allowed: &[usize]) -> Result<Placement> {
        match requested {
            "none" => Ok(Placement::Kernel),
            "auto" if allowed.len() < 2 => Ok(Placement::Kernel),
            "auto" => Ok(Placement::Idlest),
            n => {
                let cpu: usize = n.parse().map_err(|_| {
                    anyhow::anyhow!("--cpu must be auto, none or a CPU number, got {n:?}")
                })?;
                if !allowed.contains(&cpu) {
                    bail!("--cpu {cpu}: not a CPU this process may run on (allowed: {allowed:?})");
                }
                Ok(Placement::Cpu(cpu))
            }
        }
    }

    /// Whether the nodes get pinned.
    pub fn pins(self) -> bool {
        self != Placement::Kernel
    }

    /// The CPU, `None` for no pinning; `idlest` chooses for `auto`, and without an answer
    /// the last allowed CPU is taken.
    pub fn cpu(self, allowed: &[usize], idlest: impl FnOnce() -> Option<usize>) -> Option<usize> {
        match self {
            Placement::Kernel => None,
            Placement::Cpu(c) => Some(c),
            Placement::Idlest => idlest().or(allowed.last().copied()),
        }
    }
}

/// Where the node executables are: `HOPPY_BIN_DIR`, or next to this binary.
pub fn bin_dir() -> Result<PathBuf> {
    if let Some(d) = std::env::var_os("HOPPY_BIN_DIR") {
        return Ok(PathBuf::from(d));
    }
    let exe = std::env::current_exe().context("locating the hoppy binary")?;
    Ok(exe
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".")))
}

fn executable(name: &str) -> Result<PathBuf> {
    let dir = bin_dir()?;
    let p = dir.join(name);
    if !p.is_file() {
        bail!(
            "{} not found: build it with `{}` (or set HOPPY_BIN_DIR)",
            p.display(),
            build_command_for(&dir)
        );
    }
    Ok(p)
}

/// The cargo command that builds the binaries into `dir` when it is a cargo profile's
/// directory (`target/debug`, `target/test-release`, ...: it has cargo's `.fingerprint`),
/// else the release build's.
fn build_command_for(dir: &Path) -> String {
    let profile = dir
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|_| dir.join(".fingerprint").is_dir());
    match profile {
        Some("debug") => "cargo build --bins".to_string(),
        Some(p) if p != "release" => format!("cargo build --profile {p} --bins"),
        _ => "cargo build --release --bins".to_string(),
    }
}

/// A child node whose output is prefixed or logged.
struct NodeProcess {
    name: &'static str,
    child: Child,
    log: PathBuf,
    /// The threads forwarding its stdout and stderr (joined once it exits, so its last
    /// lines are written before we go on).
    forwarders: Vec<std::thread::JoinHandle<()>>,
    /// SIGINT sent (a second one makes a node exit at once, skipping its last messages).
    interrupted: bool,
}

fn spawn_node(
    name: &'static str,
    exe: &Path,
    (params_file, params): (Option<&Path>, &[String]),
    log_dir: &Path,
    verbose: bool,
) -> Result<NodeProcess> {
    let log = log_dir.join(format!("{name}.log"));
    let mut cmd = Command::new(exe);
    cmd.arg("--ros-args");
    if let Some(f) = params_file {
        cmd.arg("--params-file").arg(f);
    }
    for p in params {
        cmd.arg("-p").arg(p);
    }
    if !verbose {
        cmd.args(["--log-level", "warn"]);
    }
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd
        .spawn()
        .with_context(|| format!("starting {}", exe.display()))?;
    // Forward the output: to our stderr with a prefix when verbose, to the log file always.
    let file =
        std::fs::File::create(&log).with_context(|| format!("creating {}", log.display()))?;
    let mut forwarders = Vec::new();
    for stream in [
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
    ]
    .into_iter()
    .flatten()
    {
        let mut file = file.try_clone().context("log file")?;
        forwarders.push(std::thread::spawn(move || {
            use std::io::Write;
            for line in BufReader::new(stream).lines().map_while(Result::ok) {
                let _ = writeln!(file, "{line}");
                if verbose {
                    eprintln!("[{name}] {line}");
                }
            }
        }));
    }
    Ok(NodeProcess {
        name,
        child,
        log,
        forwarders,
        interrupted: false,
    })
}

/// Asks the node to stop (once).
fn interrupt(p: &mut NodeProcess) {
    if std::mem::replace(&mut p.interrupted, true) {
        return;
    }
    let pid = nix::unistd::Pid::from_raw(p.child.id() as i32);
    let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT);
}

fn stop(p: &mut NodeProcess, grace: Duration) -> Option<std::process::ExitStatus> {
    let status = stop_child(p, grace);
    // The child is gone, so its pipes are closed: the forwarders finish their last lines.
    for f in p.forwarders.drain(..) {
        let _ = f.join();
    }
    status
}

fn stop_child(p: &mut NodeProcess, grace: Duration) -> Option<std::process::ExitStatus> {
    if let Ok(Some(s)) = p.child.try_wait() {
        return Some(s);
    }
    interrupt(p);
    let deadline = Instant::now() + grace;
    while Instant::now() < deadline {
        if let Ok(Some(s)) = p.child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = p.child.kill();
    p.child.wait().ok()
}

fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// The simulator's stepping status, from its `/diagnostics`.
#[derive(Debug, Clone, Copy)]
struct SimStatus {
    sim_time_s: f64,
    distance_m: f64,
    electrical_energy_j: Option<f64>,
    lowest_hip_height_m: Option<f64>,
    finished: bool,
    steps: u64,
    missed: u64,
    timeouts: u64,
    cpu_lost: u64,
    slips: u64,
    slipped_s: f64,
    loop_rate: f64,
}

impl SimStatus {
    /// The simulator's status in `d`, if `d` is the simulator's.
    fn from_diagnostics(d: &DiagnosticArray) -> Option<SimStatus> {
        let st = d.status.iter().find(|s| s.name == "hoppy_sim: stepping")?;
        let get = |k: &str| {
            st.values
                .iter()
                .find(|v| v.key == k)
                .map(|v| v.value.as_str())
        };
        let count = |k: &str| get(k).and_then(|v| v.parse().ok()).unwrap_or(0);
        Some(SimStatus {
            sim_time_s: get("sim_time_s")?.parse().ok()?,
            distance_m: get("distance_m")?.parse().ok()?,
            electrical_energy_j: get("electrical_energy_j").and_then(|v| v.parse().ok()),
            lowest_hip_height_m: get("lowest_hip_height_m").and_then(|v| v.parse().ok()),
            finished: get("finished") == Some("true"),
            steps: count("steps"),
            missed: count("missed_commands"),
            timeouts: count("command_timeouts"),
            cpu_lost: count("cpu_lost_steps"),
            slips: count("slips"),
            slipped_s: get("slipped_s").and_then(|v| v.parse().ok()).unwrap_or(0.0),
            loop_rate: get("loop_rate")
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN),
        })
    }

    fn loop_health(&self, realtime: bool, cpu: Option<usize>, nice: Option<i32>) -> LoopHealth {
        LoopHealth {
            realtime,
            steps: self.steps,
            steps_without_their_command: self.missed,
            steps_at_zero_volts: self.timeouts,
            steps_given_lost_cpu_time: self.cpu_lost,
            slips: self.slips,
            slipped_s: self.slipped_s,
            loop_rate: self.loop_rate,
            cpu,
            nice,
        }
    }
}

/// What `hoppy run` keeps of `/hop_summary`: the hop table, the energy, and each cycle's
/// liftoff time and mean speed (for the steady speed).
#[derive(Default)]
struct HopLog {
    table: Vec<HopRecord>,
    energy: f64,
    cycles: Vec<(u32, f64, f64)>,
}

impl HopLog {
    fn add(&mut self, h: &HopSummary) {
        if h.electrical_energy.is_finite() {
            self.energy += h.electrical_energy;
        }
        self.table.push(to_record(h));
        self.cycles
            .push((h.hop_index, h.liftoff_stamp.to_secs_f64(), h.mean_speed));
    }

    /// `(liftoff time, forward distance since the first liftoff)` per hop, in hop order: each
    /// cycle's mean speed (negative forward, as `dq1 R`) times its duration.
    fn liftoffs(&mut self) -> Vec<(f64, f64)> {
        self.cycles.sort_by_key(|c| c.0);
        self.cycles.dedup_by_key(|c| c.0);
        let mut out: Vec<(f64, f64)> = Vec::with_capacity(self.cycles.len());
        for &(_, t, v) in &self.cycles {
            // NaN: a hop reported in the same simulator step as the one before (contact
            // chatter when the gait is lost), so no distance between the two reports.
            let v = if v.is_finite() { v } else { 0.0 };
            let d = out.last().map_or(0.0, |&(t0, d0)| d0 - v * (t - t0));
            out.push((t, d));
        }
        out
    }
}

fn to_record(h: &HopSummary) -> HopRecord {
    let opt = |v: f64| v.is_finite().then_some(v);
    HopRecord {
        hop: h.hop_index,
        touchdown_s: h.touchdown_stamp.to_secs_f64(),
        liftoff_s: Some(h.liftoff_stamp.to_secs_f64()),
        stance_s: opt(h.stance_duration),
        apex_hip_height_m: h.apex_height,
        liftoff_speed_mps: opt(h.liftoff_speed),
        touchdown_speed_mps: h.touchdown_speed,
        peak_grf_z_n: h.peak_normal_force,
    }
}

/// `hoppy run`.
pub fn run(args: RunArgs) -> Result<()> {
    if !(args.speed.is_finite() && args.speed.abs() <= 3.0) {
        bail!("--speed must be within +-3 m/s, got {}", args.speed);
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration must be positive, got {d}");
        }
    }
    let hops = if args.duration.is_some() {
        None
    } else if args.view && args.hops.is_none() {
        Some(0)
    } else {
        Some(args.hops.unwrap_or(20))
    };
    let stepping = args
        .stepping
        .clone()
        .unwrap_or_else(|| if args.view { "realtime" } else { "lockstep" }.to_string());
    let allowed = hoppy_ros::scheduling::allowed_cpus()?;
    let placement = Placement::parse(&args.cpu, &allowed)?;
    // The idle time is sampled while the monitor node starts, not before it.
    let idle = (placement == Placement::Idlest)
        .then(hoppy_ros::scheduling::IdleSample::start)
        .flatten();
    let spin_wait = spin_wait(args.spin_wait, &stepping, placement.pins())?;
    if hops == Some(0) && !args.view {
        bail!("--hops must be at least 1");
    }
    // Our nodes stay on this machine unless the user asked otherwise.
    if std::env::var_os("ROS_AUTOMATIC_DISCOVERY_RANGE").is_none()
        && std::env::var_os("ROS_LOCALHOST_ONLY").is_none()
    {
        std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    }
    let sim_exe = executable("hoppy_sim_node")?;
    let ctrl_exe = if args.external_controller {
        None
    } else {
        Some(executable("hoppy_controller_node")?)
    };
    let log_dir = std::env::temp_dir().join(format!("hoppy_run_{}", std::process::id()));
    std::fs::create_dir_all(&log_dir).context("creating the log directory")?;

    // Our own node: hop summaries for the table, the simulator's diagnostics for the distance
    // and the end (not the 1 kHz topics: every extra reader costs the lockstep loop), and the
    // bag (its 1 kHz topics through the simulator's recording tap).
    let mut monitor = NodeBuilder::from_args(["hoppy_run"], "hoppy_run_monitor")?
        .build()
        .context("starting the monitor node")?;
    let summaries = monitor.subscription::<HopSummary>("/hop_summary", qos::HOP_SUMMARY)?;
    let diagnostics = monitor.subscription::<DiagnosticArray>("/diagnostics", qos::DEFAULT)?;
    // The simulator's 1 kHz topics reach the recorder and the view through its recording tap,
    // not DDS (each DDS reader of every sample delays the loop: measured, README). A socket
    // path longer than the system allows (a long TMPDIR) falls back to DDS.
    let mut tap = if args.record.is_some() || args.view {
        let socket = log_dir.join("tap.sock");
        match TapSource::listen(&socket) {
            Ok(t) => Some(t),
            Err(e) => {
                tracing::warn!(error = %hoppy_ros::error::chain_message(e.as_ref()), "no recording tap: reading over DDS");
                None
            }
        }
    } else {
        None
    };
    let tap_socket = tap.as_ref().map(|t| t.path().to_path_buf());
    let view_feed = match (&mut tap, args.view) {
        (Some(t), true) => Some(t.lossy_feed()),
        _ => None,
    };
    let recorder = match &args.record {
        Some(dir) => {
            let feed = tap.as_mut().map(TapSource::lossless_feed);
            // With the tap the recorder takes the simulated time from it; without, from
            // /clock.
            let mut ros_args = vec!["hoppy_run".to_string()];
            if feed.is_none() {
                ros_args.extend(["--ros-args", "-p", "use_sim_time:=true"].map(String::from));
            }
            let node = NodeBuilder::from_args(ros_args, "hoppy_run_recorder")?
                .build()
                .context("starting the recorder node")?;
            Some(Recorder::start(
                node,
                dir.clone(),
                &[],
                writer_options("zstd", None, None)?,
                feed,
            )?)
        }
        None => None,
    };
    let _tap_reader = tap.map(TapSource::start).transpose()?;

    let mode = match args.mode {
        FidelityMode::Reference => "reference",
        FidelityMode::Physical => "physical",
    };
    let mut sim_params = vec![
        format!("mode:={mode}"),
        format!("stepping:={stepping}"),
        format!("hops:={}", hops.unwrap_or(0)),
        format!("duration:={}", args.duration.unwrap_or(0.0)),
        format!("spin_wait:={spin_wait}"),
    ];
    if let Some(socket) = &tap_socket {
        sim_params.push(format!("tap_socket:={}", socket.display()));
    }
    let mut ctrl_params = vec![
        format!("speed:={}", args.speed),
        format!("spin_wait:={spin_wait}"),
    ];
    let cpu = placement.cpu(&allowed, || {
        idle?.idlest(CPU_SAMPLE, std::process::id() as usize)
    });
    // A nice value of the user's own (`--sim-param nice:=...`) is theirs to choose and report.
    let users_nice = args
        .sim_params
        .iter()
        .chain(&args.controller_params)
        .any(|p| p.starts_with("nice:="));
    let (nice, nice_note) = if users_nice {
        (None, None)
    } else {
        nodes_nice(&stepping, hoppy_ros::scheduling::may_set_nice)
    };
    if let Some(note) = nice_note {
        eprintln!("{note}");
    }
    let mut placed = scheduling_params(cpu, &stepping);
    placed.extend(nice.map(|n| format!("nice:={n}")));
    for p in placed {
        sim_params.push(p.clone());
        ctrl_params.push(p);
    }
    sim_params.extend(args.sim_params.iter().cloned());
    ctrl_params.extend(args.controller_params.iter().cloned());
    if let Some(f) = &args.controller_params_file {
        // Checked here, so a bad file is our error, not a controller that will not start.
        crate::sim::controller_params_from_ros_file(f)?;
    }
    if let Some(note) = fast_running_note(&args) {
        eprintln!("{note}");
    }

    // Controller first, so the simulator's first step finds it.
    let mut ctrl = match &ctrl_exe {
        Some(exe) => Some(spawn_node(
            "controller",
            exe,
            (args.controller_params_file.as_deref(), &ctrl_params),
            &log_dir,
            args.verbose,
        )?),
        None => None,
    };
    let mut sim = spawn_node("sim", &sim_exe, (None, &sim_params), &log_dir, args.verbose)?;
    let viewer = if args.view {
        let v = crate::view::start_live(
            &crate::view::ViewArgs {
                port: args.view_port,
                addr: std::net::IpAddr::from([127, 0, 0, 1]),
                bag: None,
                rate: 1.0,
                looping: false,
                controller: "/hoppy_controller".into(),
                read_only: false,
            },
            view_feed,
        )?;
        eprintln!(
            "hoppy run: live view on {}  (Foxglove: ws://{})",
            v.url(),
            v.addr()
        );
        Some(v)
    } else {
        None
    };
    let shutdown = monitor.shutdown();
    let wall = Instant::now();
    let mut hop_log = HopLog::default();
    let mut status: Option<SimStatus> = None;
    let mut failure: Option<String> = None;
    loop {
        while let Some(h) = summaries.take()? {
            hop_log.add(&h);
        }
        while let Some(d) = diagnostics.take()? {
            if let Some(s) = SimStatus::from_diagnostics(&d) {
                status = Some(s);
            }
        }
        if complete(&hop_log.table, hops, status) {
            break;
        }
        if let Ok(Some(status)) = sim.child.try_wait() {
            if !status.success() {
                failure = Some(format!(
                    "the simulator exited with {status}; its log ({}):\n{}",
                    sim.log.display(),
                    tail(&sim.log, 20)
                ));
            }
            break;
        }
        if let Some(ctrl) = &mut ctrl {
            if let Ok(Some(status)) = ctrl.child.try_wait() {
                failure = Some(format!(
                    "the controller exited early with {status}; its log ({}):\n{}",
                    ctrl.log.display(),
                    tail(&ctrl.log, 20)
                ));
                break;
            }
        }
        if shutdown.is_requested() {
            if !args.view {
                failure = Some("interrupted".into());
            }
            break;
        }
        if !args.view && wall.elapsed().as_secs_f64() > args.timeout {
            failure = Some(format!(
                "no result after {} s (see {}{})",
                args.timeout,
                sim.log.display(),
                ctrl.as_ref()
                    .map_or(String::new(), |c| format!(" and {}", c.log.display()))
            ));
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // Both nodes stop together (each lingers briefly to deliver its last messages).
    interrupt(&mut sim);
    if let Some(ctrl) = &mut ctrl {
        interrupt(ctrl);
    }
    // Late summaries still in flight (none when the run is complete).
    let settle = Instant::now();
    while failure.is_none()
        && !complete(&hop_log.table, hops, status)
        && settle.elapsed() < Duration::from_millis(300)
    {
        while let Some(h) = summaries.take()? {
            hop_log.add(&h);
        }
        while let Some(d) = diagnostics.take()? {
            if let Some(s) = SimStatus::from_diagnostics(&d) {
                status = Some(s);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    if let Some(v) = viewer {
        v.stop();
    }
    let _ = stop(&mut sim, Duration::from_secs(3));
    let ctrl_status = ctrl
        .as_mut()
        .and_then(|c| stop(c, Duration::from_secs(3)).map(|s| (c.name, s)));
    let recorded = match recorder {
        Some(r) => {
            let dir = r.dir.clone();
            Some((dir, r.finish()?))
        }
        None => None,
    };
    let wall_s = wall.elapsed().as_secs_f64();
    if let Some(f) = failure {
        bail!("{f}");
    }
    if let Some((name, s)) = ctrl_status {
        if !s.success() && s.code().is_some() {
            tracing::warn!(name, %s, "controller exit status");
        }
    }
    let liftoffs = hop_log.liftoffs();
    let HopLog {
        mut table, energy, ..
    } = hop_log;
    table.sort_by_key(|h| h.hop);
    table.dedup_by_key(|h| h.hop);
    if let Some(n) = hops.filter(|&n| n > 0 && table.len() < n as usize) {
        eprintln!(
            "hoppy run: warning: {} of {n} hop summaries arrived on /hop_summary; the table is \
             incomplete",
            table.len()
        );
    }
    // As the in-process run: distance along the boom over the simulated time.
    let (sim_time, mean_speed) = match status {
        // The boom arc is negative forward (q1 decreases as HOPPY hops ahead).
        Some(s) if s.sim_time_s > 0.0 => (s.sim_time_s, -s.distance_m / s.sim_time_s),
        _ => (0.0, f64::NAN),
    };
    // Per completed hop, as `hoppy sim`: all the energy drawn over the run (the simulator's
    // total; the sum over whole hop cycles if its status lacks it).
    let n = table.len().max(1) as f64;
    let energy = status.and_then(|s| s.electrical_energy_j).unwrap_or(energy);
    let mut summary = Summary::from_table(&table, sim_time, mean_speed, energy / n, wall_s);
    summary.steady_speed_mps = output::steady_speed(&liftoffs);
    summary.lowest_hip_height_m = status
        .and_then(|s| s.lowest_hip_height_m)
        .unwrap_or(f64::NAN);
    summary.closed_loop = status.map(|s| s.loop_health(stepping == "realtime", cpu, nice));
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    output::write_hops(&mut out, args.format, &table, &summary)?;
    if let Some(w) = output::below_floor_warning(&summary) {
        eprintln!("{w}");
    }
    if let Some((dir, count)) = recorded {
        eprintln!(
            "hoppy run: recorded {count} messages into {}",
            dir.display()
        );
    }
    let _ = std::fs::remove_dir_all(&log_dir);
    Ok(())
}

/// Whether everything a `--hops` run waits for has arrived: every hop summary and the
/// simulator's final status. Duration runs end with the simulator process.
fn complete(table: &[HopRecord], hops: Option<u32>, status: Option<SimStatus>) -> bool {
    let Some(n) = hops else {
        return false;
    };
    let finished = status.is_some_and(|s| s.finished);
    let mut seen: Vec<u32> = table.iter().map(|h| h.hop).collect();
    seen.sort_unstable();
    seen.dedup();
    finished && seen.len() >= n as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_missing_binary_error_names_the_build_of_its_profile() {
        let root = hoppy_test_support::TempDir::new("run_build_command");
        let target = root.path().join("target");
        for profile in ["release", "debug", "test-release"] {
            std::fs::create_dir_all(target.join(profile).join(".fingerprint")).unwrap();
        }
        let cmd = |d: &str| build_command_for(&target.join(d));
        assert_eq!(cmd("release"), "cargo build --release --bins");
        assert_eq!(cmd("debug"), "cargo build --bins");
        assert_eq!(
            cmd("test-release"),
            "cargo build --profile test-release --bins"
        );
        // An install directory is not a profile's: the release build is what to make.
        std::fs::create_dir_all(root.path().join("bin")).unwrap();
        assert_eq!(
            build_command_for(&root.path().join("bin")),
            "cargo build --release --bins"
        );
    }

    #[test]
    fn a_hop_without_a_cycle_speed_does_not_void_the_distance() {
        // Hops 3 and 4 were reported in one step: hop 4 has no cycle speed (NaN).
        let mut log = HopLog {
            cycles: vec![
                (1, 0.2, f64::NAN),
                (2, 0.4, -1.0),
                (4, 0.6005, f64::NAN),
                (3, 0.6, -1.0),
                (5, 0.8, -1.0),
                (6, 1.0, -1.0),
            ],
            ..HopLog::default()
        };
        let lo = log.liftoffs();
        assert_eq!(lo.len(), 6);
        assert!((lo[5].1 - 0.8).abs() < 1e-3, "{lo:?}");
        assert!((output::steady_speed(&lo) - 1.0).abs() < 0.01, "{lo:?}");
    }

    #[test]
    fn a_fast_command_with_the_default_gains_gets_a_note() {
        #[derive(clap::Parser)]
        struct Cmd {
            #[command(flatten)]
            run: RunArgs,
        }
        let note = |argv: &[&str]| {
            let cmd = <Cmd as clap::Parser>::try_parse_from(
                std::iter::once("run").chain(argv.iter().copied()),
            )
            .expect("arguments");
            fast_running_note(&cmd.run)
        };
        let n = note(&["--speed", "1.4"]).expect("a note at 1.4 m/s");
        assert!(n.contains("high_speed.yaml"), "{n}");
        assert!(note(&["--speed", "-1.3"]).is_some());
        assert_eq!(note(&["--speed", "1.0"]), None);
        let file = ["--speed", "1.4", "--controller-params-file", "f.yaml"];
        assert_eq!(note(&file), None);
        assert_eq!(
            note(&["--speed", "1.4", "--controller-param", "kp_flight:=900.0"]),
            None
        );
    }

    #[test]
    fn realtime_nodes_get_the_highest_nice_where_permitted_and_a_note_where_not() {
        let asked = std::cell::Cell::new(None);
        let yes = |n| {
            asked.set(Some(n));
            true
        };
        assert_eq!(nodes_nice("realtime", yes), (Some(-20), None));
        assert_eq!(asked.get(), Some(-20));
        let (nice, note) = nodes_nice("realtime", |_| false);
        assert_eq!(nice, None);
        let note = note.expect("a note");
        assert!(
            note.contains("nice 0") && note.contains("ulimit -e 40"),
            "{note}"
        );
        // Lockstep does not even ask.
        assert_eq!(
            nodes_nice("lockstep", |_| panic!("lockstep asked for a nice value")),
            (None, None)
        );
    }

    #[test]
    fn spin_wait_defaults_by_stepping_and_refuses_what_the_nodes_would() {
        assert_eq!(
            spin_wait(None, "lockstep", false).unwrap(),
            LOCKSTEP_SPIN_WAIT
        );
        assert_eq!(spin_wait(None, "lockstep", true).unwrap(), 0.0);
        assert_eq!(spin_wait(None, "realtime", false).unwrap(), 0.0);
        assert_eq!(
            spin_wait(None, "realtime", true).unwrap(),
            REALTIME_SPIN_WAIT
        );
        assert_eq!(spin_wait(Some(0.0), "lockstep", false).unwrap(), 0.0);
        assert_eq!(spin_wait(Some(0.002), "realtime", true).unwrap(), 0.002);
        for bad in [-1e-6, 0.2, f64::NAN, f64::INFINITY] {
            let e = spin_wait(Some(bad), "lockstep", false)
                .unwrap_err()
                .to_string();
            assert!(e.contains("--spin-wait"), "{e}");
        }
    }

    #[test]
    fn one_cpu_runs_lockstep_as_batch_and_realtime_as_default() {
        assert!(scheduling_params(None, "lockstep").is_empty());
        assert_eq!(
            scheduling_params(Some(1), "lockstep"),
            ["cpu_affinity:=[1]", "scheduling_policy:=batch"]
        );
        assert_eq!(
            scheduling_params(Some(0), "realtime"),
            ["cpu_affinity:=[0]"]
        );
    }

    #[test]
    fn cpu_placement_pins_to_the_idlest_or_the_named_cpu_and_refuses_others() {
        let two = [0, 1];
        let auto = Placement::parse("auto", &two).unwrap();
        assert_eq!(auto, Placement::Idlest);
        assert!(auto.pins());
        assert_eq!(auto.cpu(&two, || Some(0)), Some(0));
        // No idle figures: the last allowed CPU.
        assert_eq!(auto.cpu(&two, || None), Some(1));
        let one_cpu = Placement::parse("auto", &[3]).unwrap();
        assert_eq!(one_cpu, Placement::Kernel);
        assert_eq!(one_cpu.cpu(&[3], || panic!("nothing to choose")), None);
        let none = Placement::parse("none", &two).unwrap();
        assert!(!none.pins());
        assert_eq!(none.cpu(&two, || Some(0)), None);
        assert_eq!(
            Placement::parse("1", &two).unwrap().cpu(&two, || None),
            Some(1)
        );
        let e = Placement::parse("2", &two).unwrap_err().to_string();
        assert!(e.contains("--cpu 2") && e.contains("[0, 1]"), "{e}");
        let e = Placement::parse("fast", &two).unwrap_err().to_string();
        assert!(e.contains("auto, none or a CPU number"), "{e}");
    }
}
