//! Running a [`Plan`]: start the processes, prefix their output, forward stop requests, stop
//! all when one exits, escalate SIGINT -> SIGTERM -> SIGKILL, report how each ended.
//!
//! Each child runs in a process group of its own, so a Ctrl-C in the terminal reaches only
//! the launcher, which forwards exactly one signal to each child's group (the child and
//! anything it started). On Linux a child also gets SIGTERM if the launcher dies without
//! stopping it (`PR_SET_PDEATHSIG`).

use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::console::{Console, Stream, Terminal};
use crate::error::{LaunchError, Result};
use crate::plan::{shell_join, OutputMode, Plan, ProcessPlan};
use crate::signals::{signal_name, StopHandle, SIGINT, SIGKILL, SIGTERM};

/// When the launch stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExitPolicy {
    /// When any process exits, for any reason, the others are stopped (the default).
    #[default]
    StopOnAnyExit,
    /// As `ros2 launch`: only a process with `on_exit="shutdown"` stops the others; otherwise
    /// the launch ends when all processes have exited.
    RosLaunch,
}

/// Options of [`run`].
#[derive(Clone)]
pub struct RunOptions {
    /// Where output goes.
    pub console: Arc<dyn Console>,
    /// Stop requests (connect it to SIGINT/SIGTERM with [`crate::SignalForwarding`]).
    pub stop: StopHandle,
    /// When the launch stops.
    pub policy: ExitPolicy,
    /// Directory for `output="log"`/`"both"` files (default: `ROS_LOG_DIR`-like location
    /// chosen by the caller; `None` drops what would go to log files).
    pub log_dir: Option<PathBuf>,
    /// How often children are polled for exit (default 10 ms).
    pub poll_interval: Duration,
    /// Print `[INFO] [label]: process started ...` lines (default true).
    pub status_lines: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            console: Arc::new(Terminal),
            stop: StopHandle::new(),
            policy: ExitPolicy::default(),
            log_dir: None,
            poll_interval: Duration::from_millis(10),
            status_lines: true,
        }
    }
}

/// How a process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitState {
    /// Exited with this code.
    Code(i32),
    /// Killed by this signal.
    Signal(i32),
}

impl ExitState {
    fn from_status(s: ExitStatus) -> ExitState {
        use std::os::unix::process::ExitStatusExt;
        match (s.code(), s.signal()) {
            (Some(c), _) => ExitState::Code(c),
            (None, Some(sig)) => ExitState::Signal(sig),
            (None, None) => ExitState::Code(-1),
        }
    }
}

impl fmt::Display for ExitState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExitState::Code(c) => write!(f, "exit code {c}"),
            ExitState::Signal(s) => write!(f, "killed by {}", signal_name(*s)),
        }
    }
}

/// What happened to one process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    /// Its label.
    pub label: String,
    /// Its pid (`None` if it could not be started).
    pub pid: Option<u32>,
    /// How it ended (`None` if it never started).
    pub exit: Option<ExitState>,
    /// The signals the launcher sent it, in order.
    pub signals_sent: Vec<i32>,
    /// True if it failed: it exited on its own with a non-zero code or a signal, could not
    /// be started, needed SIGKILL, or exited non-zero after being asked to stop.
    pub failed: bool,
}

/// Why the launch ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// Every process exited (only with [`ExitPolicy::RosLaunch`], or an empty plan).
    AllExited,
    /// This process exited first and the others were stopped.
    ProcessExited {
        /// Its label.
        label: String,
        /// How it ended.
        exit: ExitState,
    },
    /// A stop was requested with this signal.
    Requested(i32),
    /// This process could not be started.
    SpawnFailed {
        /// Its label.
        label: String,
        /// Why.
        error: String,
    },
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::AllExited => write!(f, "all processes exited"),
            StopReason::ProcessExited { label, exit } => write!(f, "{label} exited ({exit})"),
            StopReason::Requested(sig) => write!(f, "stop requested ({})", signal_name(*sig)),
            StopReason::SpawnFailed { label, error } => {
                write!(f, "{label} could not be started: {error}")
            }
        }
    }
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunReport {
    /// One per planned process, in plan order.
    pub outcomes: Vec<Outcome>,
    /// Why the launch ended.
    pub reason: StopReason,
}

impl RunReport {
    /// True if no process failed.
    pub fn success(&self) -> bool {
        !self.outcomes.iter().any(|o| o.failed)
    }

    /// The processes that failed.
    pub fn failures(&self) -> Vec<&Outcome> {
        self.outcomes.iter().filter(|o| o.failed).collect()
    }
}

struct Running {
    plan: ProcessPlan,
    child: Option<Child>,
    pid: Option<u32>,
    exit: Option<ExitState>,
    /// Signals sent, with the time of the latest.
    sent: Vec<i32>,
    last_sent: Option<Instant>,
    /// Exited before the shutdown began.
    on_its_own: bool,
    spawn_error: Option<String>,
}

/// Writes the plan's generated files (parameter files).
pub fn write_files(plan: &Plan) -> Result<()> {
    if plan.files.is_empty() {
        return Ok(());
    }
    for f in &plan.files {
        if let Some(dir) = f.path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| LaunchError::Io {
                action: "create directory",
                path: dir.to_path_buf(),
                source,
            })?;
        }
        std::fs::write(&f.path, &f.contents).map_err(|source| LaunchError::Io {
            action: "write",
            path: f.path.clone(),
            source,
        })?;
    }
    Ok(())
}

fn remove_files(plan: &Plan) {
    for f in &plan.files {
        let _ = std::fs::remove_file(&f.path);
    }
    let _ = std::fs::remove_dir(&plan.params_dir);
}

fn spawn(
    p: &ProcessPlan,
    console: &Arc<dyn Console>,
    log_dir: Option<&Path>,
    done: &mpsc::Sender<()>,
) -> std::io::Result<Child> {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(&p.argv[0]);
    cmd.args(&p.argv[1..])
        .env_clear()
        .envs(&p.env)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    if let Some(cwd) = &p.cwd {
        cmd.current_dir(cwd);
    }
    #[cfg(target_os = "linux")]
    {
        // SAFETY: the closure runs in the forked child before exec and only calls prctl(2),
        // which is async-signal-safe; it touches no memory shared with the parent.
        unsafe {
            cmd.pre_exec(|| {
                nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM)
                    .map_err(std::io::Error::from)
            });
        }
    }
    let mut child = cmd.spawn()?;
    let log = match (p.output, log_dir) {
        (OutputMode::Log | OutputMode::Both, Some(dir)) => {
            std::fs::create_dir_all(dir)?;
            Some(Arc::new(Mutex::new(File::create(
                dir.join(format!("{}.log", p.label)),
            )?)))
        }
        _ => None,
    };
    let streams: [(Option<Box<dyn Read + Send>>, Stream); 2] = [
        (
            child
                .stdout
                .take()
                .map(|s| Box::new(s) as Box<dyn Read + Send>),
            Stream::Stdout,
        ),
        (
            child
                .stderr
                .take()
                .map(|s| Box::new(s) as Box<dyn Read + Send>),
            Stream::Stderr,
        ),
    ];
    for (pipe, stream) in streams {
        let Some(pipe) = pipe else { continue };
        let to_screen = match p.output {
            OutputMode::Screen | OutputMode::Both => true,
            OutputMode::Log => stream == Stream::Stderr,
        };
        let console = Arc::clone(console);
        let log = log.clone();
        let label = p.label.clone();
        let done = done.clone();
        let reader = std::thread::Builder::new()
            .name(format!("out-{label}"))
            .spawn(move || {
                let mut r = BufReader::new(pipe);
                let mut buf = Vec::new();
                loop {
                    buf.clear();
                    match r.read_until(b'\n', &mut buf) {
                        Ok(0) | Err(_) => break,
                        Ok(_) => {}
                    }
                    while matches!(buf.last(), Some(b'\n' | b'\r')) {
                        buf.pop();
                    }
                    let line = String::from_utf8_lossy(&buf);
                    if to_screen {
                        console.line(stream, &format!("[{label}] {line}"));
                    }
                    if let Some(f) = &log {
                        if let Ok(mut f) = f.lock() {
                            let _ = writeln!(f, "{line}");
                        }
                    }
                }
                let _ = done.send(());
            });
        if let Err(e) = reader {
            tracing::warn!("cannot start the output reader of {}: {e}", p.label);
        }
    }
    Ok(child)
}

fn send(pid: u32, sig: i32) {
    use nix::sys::signal::{kill, killpg, Signal};
    use nix::unistd::Pid;
    let Ok(signal) = Signal::try_from(sig) else {
        return;
    };
    let Ok(raw) = i32::try_from(pid) else { return };
    // The child leads its own process group: signal the whole group, or the child alone if
    // the group is gone.
    if killpg(Pid::from_raw(raw), signal).is_err() {
        let _ = kill(Pid::from_raw(raw), signal);
    }
}

/// Starts the processes of `plan` and supervises them until all have ended.
///
/// Errors only for setup failures (writing parameter files); failures of the processes are
/// in the report.
pub fn run(plan: &Plan, opts: &RunOptions) -> Result<RunReport> {
    write_files(plan)?;
    let console = &opts.console;
    let status = |stream: Stream, line: String| {
        if opts.status_lines {
            console.line(stream, &line);
        }
    };
    for m in &plan.messages {
        status(Stream::Stderr, m.clone());
    }
    let (done_tx, done_rx) = mpsc::channel();
    let mut readers = 0usize;
    let mut procs: Vec<Running> = Vec::new();
    let mut reason: Option<StopReason> = None;
    let mut seen_requests = opts.stop.requests();
    for p in &plan.processes {
        let mut r = Running {
            plan: p.clone(),
            child: None,
            pid: None,
            exit: None,
            sent: Vec::new(),
            last_sent: None,
            on_its_own: false,
            spawn_error: None,
        };
        if reason.is_none() && opts.stop.requests() == seen_requests {
            match spawn(p, console, opts.log_dir.as_deref(), &done_tx) {
                Ok(child) => {
                    let pid = child.id();
                    status(
                        Stream::Stderr,
                        format!("[INFO] [{}]: process started with pid [{pid}]", p.label),
                    );
                    readers += 2;
                    r.pid = Some(pid);
                    r.child = Some(child);
                }
                Err(e) => {
                    status(
                        Stream::Stderr,
                        format!("[ERROR] [{}]: cannot start {}: {e}", p.label, p.argv[0]),
                    );
                    r.spawn_error = Some(e.to_string());
                    reason = Some(StopReason::SpawnFailed {
                        label: p.label.clone(),
                        error: e.to_string(),
                    });
                }
            }
        }
        procs.push(r);
    }
    drop(done_tx);

    let mut stopping = reason.is_some();
    loop {
        // Stop requests (Ctrl-C, SIGTERM, or code).
        let requests = opts.stop.requests();
        if requests > seen_requests {
            let sig = opts.stop.last_signal();
            if !stopping {
                status(
                    Stream::Stderr,
                    format!(
                        "[WARNING] [launch]: {} received, stopping all processes",
                        signal_name(sig)
                    ),
                );
                reason = Some(StopReason::Requested(sig));
                stopping = true;
                begin_stop(&mut procs, if sig == SIGTERM { SIGTERM } else { SIGINT });
            } else {
                status(
                    Stream::Stderr,
                    "[WARNING] [launch]: stop requested again, escalating".into(),
                );
                for p in procs.iter_mut() {
                    escalate(p);
                }
            }
            seen_requests = requests;
        }
        // Exits.
        for p in procs.iter_mut() {
            let Some(child) = p.child.as_mut() else {
                continue;
            };
            if p.exit.is_some() {
                continue;
            }
            let st = match child.try_wait() {
                Ok(Some(st)) => ExitState::from_status(st),
                Ok(None) => continue,
                Err(e) => {
                    tracing::warn!("waiting for {}: {e}", p.plan.label);
                    continue;
                }
            };
            p.exit = Some(st);
            p.on_its_own = !stopping;
            let pid = p.pid.unwrap_or(0);
            let line = match st {
                ExitState::Code(0) => format!(
                    "[INFO] [{}]: process has finished cleanly [pid {pid}]",
                    p.plan.label
                ),
                ExitState::Signal(s) if p.sent.contains(&s) => {
                    format!(
                        "[INFO] [{}]: process stopped by {} [pid {pid}]",
                        p.plan.label,
                        signal_name(s)
                    )
                }
                other => format!(
                    "[ERROR] [{}]: process has died [pid {pid}, {other}, cmd '{}']",
                    p.plan.label,
                    shell_join(&p.plan.argv)
                ),
            };
            status(Stream::Stderr, line);
            let stops_all = match opts.policy {
                ExitPolicy::StopOnAnyExit => true,
                ExitPolicy::RosLaunch => p.plan.on_exit_shutdown,
            };
            if !stopping && stops_all {
                stopping = true;
                reason = Some(StopReason::ProcessExited {
                    label: p.plan.label.clone(),
                    exit: st,
                });
                status(
                    Stream::Stderr,
                    format!(
                        "[INFO] [launch]: {} exited ({st}), stopping the other processes",
                        p.plan.label
                    ),
                );
                // Exits seen later in this pass happen after the stop: do not count them as first.
            }
        }
        if stopping {
            let pending: Vec<usize> = procs
                .iter()
                .enumerate()
                .filter(|(_, p)| p.child.is_some() && p.exit.is_none() && p.sent.is_empty())
                .map(|(i, _)| i)
                .collect();
            let first = match &reason {
                Some(StopReason::Requested(s)) if *s == SIGTERM => SIGTERM,
                _ => SIGINT,
            };
            for i in pending {
                signal(&mut procs[i], first);
            }
            for p in procs.iter_mut() {
                if p.exit.is_some() || p.child.is_none() {
                    continue;
                }
                let (Some(&last), Some(at)) = (p.sent.last(), p.last_sent) else {
                    continue;
                };
                let wait = match last {
                    SIGINT => p.plan.sigterm_timeout,
                    SIGTERM => p.plan.sigkill_timeout,
                    _ => f64::INFINITY,
                };
                if wait.is_finite() && at.elapsed() >= Duration::from_secs_f64(wait) {
                    let next = if last == SIGINT { SIGTERM } else { SIGKILL };
                    status(
                        Stream::Stderr,
                        format!(
                            "[ERROR] [{}]: still running {wait} s after {}, sending {}",
                            p.plan.label,
                            signal_name(last),
                            signal_name(next)
                        ),
                    );
                    signal(p, next);
                }
            }
        }
        let all_done = procs.iter().all(|p| p.child.is_none() || p.exit.is_some());
        if all_done {
            break;
        }
        std::thread::sleep(opts.poll_interval);
    }

    // Let the readers print what the processes wrote last.
    let deadline = Instant::now() + Duration::from_secs(5);
    for _ in 0..readers {
        let left = deadline.saturating_duration_since(Instant::now());
        if done_rx.recv_timeout(left).is_err() {
            break;
        }
    }
    remove_files(plan);

    let outcomes = procs
        .into_iter()
        .map(|p| {
            let failed = match (&p.spawn_error, p.exit) {
                (Some(_), _) => true,
                (None, None) => false,
                (None, Some(exit)) => {
                    if p.sent.contains(&SIGKILL) {
                        true
                    } else if p.on_its_own {
                        exit != ExitState::Code(0)
                    } else {
                        match exit {
                            ExitState::Code(0) => false,
                            ExitState::Signal(s) => !p.sent.contains(&s),
                            ExitState::Code(c) => !p.sent.iter().any(|s| c == 128 + s),
                        }
                    }
                }
            };
            Outcome {
                label: p.plan.label.clone(),
                pid: p.pid,
                exit: p.exit,
                signals_sent: p.sent,
                failed,
            }
        })
        .collect();
    Ok(RunReport {
        outcomes,
        reason: reason.unwrap_or(StopReason::AllExited),
    })
}

fn signal(p: &mut Running, sig: i32) {
    if let Some(pid) = p.pid {
        send(pid, sig);
        p.sent.push(sig);
        p.last_sent = Some(Instant::now());
    }
}

fn begin_stop(procs: &mut [Running], sig: i32) {
    for p in procs.iter_mut() {
        if p.child.is_some() && p.exit.is_none() && p.sent.is_empty() {
            signal(p, sig);
        }
    }
}

fn escalate(p: &mut Running) {
    if p.child.is_none() || p.exit.is_some() {
        return;
    }
    let next = match p.sent.last() {
        None => SIGINT,
        Some(&SIGINT) => SIGTERM,
        Some(_) => SIGKILL,
    };
    signal(p, next);
}

/// The environment as a map (for [`crate::PlanOptions::env`]).
pub fn current_env() -> BTreeMap<String, String> {
    std::env::vars_os()
        .filter_map(|(k, v)| Some((k.into_string().ok()?, v.into_string().ok()?)))
        .collect()
}
