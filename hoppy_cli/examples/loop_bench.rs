//! Closed-loop benchmark over DDS: `hoppy run` (simulator and controller as two processes)
//! in lockstep, repeated, and in realtime at 1 kHz. Prints, per run and as medians:
//!
//! - lockstep: the loop rate (simulated s per wall s, from the first command to the last
//!   step, as the simulator measures it), the end-to-end rate of `hoppy run` (start-up and
//!   shutdown included), the round trip per step (p50/p99/max: publishing the sample of step
//!   k until the command stamped k is received), and the CPU time of all processes per
//!   simulated second;
//! - realtime: command latency p50/p99/max, commands over 1 ms, missed/late/overruns;
//! - jitter: the machine's own floor for a 1 kHz loop (a sleeping and a spinning loop pinned
//!   to one CPU, no DDS).
//!
//! ```sh
//! cargo build --release --bins --examples -p hoppy_cli -p hoppy_sim_node -p hoppy_controller_node
//! target/release/examples/loop_bench lockstep --runs 5 --hops 20
//! target/release/examples/loop_bench realtime --duration 60
//! target/release/examples/loop_bench jitter --duration 10
//! ```
//!
//! DDS traffic stays in a private network namespace: outside one, the bench re-runs itself
//! under `scripts/netns`. The binaries are taken from
//! `HOPPY_BIN_DIR`, else from the directory above this example (`target/release`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Lockstep runs of `hoppy run --hops N`.
    Lockstep {
        /// Number of runs (the medians are over these).
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Hops per run.
        #[arg(long, default_value_t = 20)]
        hops: u32,
        #[command(flatten)]
        run: RunOptions,
    },
    /// One realtime run at 1 kHz.
    Realtime {
        /// Simulated (= wall) seconds.
        #[arg(long, default_value_t = 60.0)]
        duration: f64,
        #[command(flatten)]
        run: RunOptions,
    },
    /// What this machine alone does to a 1 kHz loop (no DDS, no simulator): a thread pinned
    /// to one CPU that sleeps to each 1 ms tick, then one that only spins, counting the ticks
    /// it wakes more than 1 ms late and the gaps longer than 1 ms. The floor under
    /// realtime's late commands.
    Jitter {
        /// Seconds for each of the two loops.
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        /// CPU to pin the loops to (default: the idlest).
        #[arg(long)]
        cpu: Option<usize>,
    },
}

/// What is passed on to every `hoppy run`.
#[derive(clap::Args, Debug)]
struct RunOptions {
    /// Extra `--sim-param NAME:=VALUE` for the simulator (repeatable).
    #[arg(long = "sim-param")]
    sim_params: Vec<String>,
    /// Extra `--controller-param NAME:=VALUE` for the controller (repeatable).
    #[arg(long = "controller-param")]
    controller_params: Vec<String>,
    /// `hoppy run --cpu` (auto, none or a CPU; hoppy run's default when not given).
    #[arg(long)]
    cpu: Option<String>,
}

impl RunOptions {
    fn args(&self) -> Vec<String> {
        let mut a = Vec::new();
        for p in &self.sim_params {
            a.extend(["--sim-param".to_string(), p.clone()]);
        }
        for p in &self.controller_params {
            a.extend(["--controller-param".to_string(), p.clone()]);
        }
        if let Some(c) = &self.cpu {
            a.extend(["--cpu".to_string(), c.clone()]);
        }
        a
    }
}

fn main() -> Result<()> {
    if std::env::var("HOPPY_IN_NETNS").as_deref() != Ok("1") {
        return reexec_in_netns();
    }
    let cli = Cli::parse();
    if let Cmd::Jitter { duration, cpu } = cli.cmd {
        println!("{}", machine_line());
        return jitter(duration, cpu);
    }
    let hoppy = bin_dir()?.join("hoppy");
    for exe in ["hoppy", "hoppy_sim_node", "hoppy_controller_node"] {
        let p = bin_dir()?.join(exe);
        if !p.is_file() {
            bail!(
                "{} not found: cargo build --release --bins (or set HOPPY_BIN_DIR)",
                p.display()
            );
        }
    }
    println!("{}", machine_line());
    match cli.cmd {
        Cmd::Lockstep { runs, hops, run } => lockstep(&hoppy, runs, hops, &run),
        Cmd::Realtime { duration, run } => realtime(&hoppy, duration, &run),
        Cmd::Jitter { .. } => unreachable!("handled above"),
    }
}

fn reexec_in_netns() -> Result<()> {
    let me = std::env::current_exe().context("locating this bench")?;
    // The project's own wrapper, so that the bench's namespace is the one `hoppy run` gets.
    let netns = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/netns");
    let status = Command::new(netns)
        .arg(me)
        .args(std::env::args().skip(1))
        .status()
        .with_context(|| format!("running {netns} (a private network namespace)"))?;
    std::process::exit(status.code().unwrap_or(1));
}

fn bin_dir() -> Result<PathBuf> {
    if let Some(d) = std::env::var_os("HOPPY_BIN_DIR") {
        return Ok(PathBuf::from(d));
    }
    let exe = std::env::current_exe().context("locating this bench")?;
    // target/release/examples/loop_bench -> target/release
    exe.parent()
        .and_then(|p| p.parent())
        .map(PathBuf::from)
        .context("no parent directory")
}

fn machine_line() -> String {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "machine: {cores} cores, load average {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    )
}

/// CPU seconds (user + system) of the waited-for descendants of this process.
fn children_cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which is in parentheses and may contain spaces).
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    // cutime and cstime are fields 16 and 17 of stat(5); f[0] is field 3.
    let ticks = |i: usize| {
        f.get(i - 3)
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // /proc reports these in USER_HZ, which is 100 on Linux.
    (ticks(16) + ticks(17)) / 100.0
}

/// The `key=value` fields of the simulator's final log line.
fn final_line(stderr: &str) -> Result<BTreeMap<String, String>> {
    let line = stderr
        .lines()
        .rev()
        .find(|l| l.contains("simulation stopped"))
        .context("the simulator's final line is missing (is hoppy_sim_node up to date?)")?;
    Ok(line
        .split_whitespace()
        .filter_map(|w| w.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect())
}

fn num(fields: &BTreeMap<String, String>, key: &str) -> f64 {
    fields
        .get(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

struct Run {
    fields: BTreeMap<String, String>,
    cpu_s: f64,
    wall_s: f64,
}

fn hoppy_run(hoppy: &PathBuf, args: &[String]) -> Result<Run> {
    let cpu0 = children_cpu_s();
    let t0 = Instant::now();
    let out = Command::new(hoppy)
        .arg("run")
        .args(args)
        .args(["--verbose", "--format", "json"])
        .output()
        .context("running hoppy run")?;
    let wall_s = t0.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        bail!("hoppy run {args:?} failed:\n{stderr}");
    }
    // The output must be the complete JSON document.
    let _: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("hoppy run's JSON output")?;
    Ok(Run {
        fields: final_line(&stderr)?,
        cpu_s: children_cpu_s() - cpu0,
        wall_s,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn lockstep(hoppy: &PathBuf, runs: usize, hops: u32, run: &RunOptions) -> Result<()> {
    let mut args = vec!["--hops".to_string(), hops.to_string()];
    args.extend(run.args());
    println!(
        "| run | sim s | loop rate (x real time) | hoppy run end to end (x) | round trip p50 / p99 / max (us) | CPU s per sim s |"
    );
    println!("|---|---|---|---|---|---|");
    let (mut rates, mut e2e, mut p50, mut p99, mut cpu) = (vec![], vec![], vec![], vec![], vec![]);
    for i in 0..runs {
        let r = hoppy_run(hoppy, &args)?;
        let sim_s = num(&r.fields, "t");
        let rate = num(&r.fields, "loop_rate");
        let end_to_end = sim_s / r.wall_s;
        let cpu_per = r.cpu_s / sim_s;
        println!(
            "| {} | {sim_s:.3} | {rate:.2} | {end_to_end:.2} | {:.0} / {:.0} / {:.0} | {cpu_per:.3} |",
            i + 1,
            num(&r.fields, "latency_p50_us"),
            num(&r.fields, "latency_p99_us"),
            num(&r.fields, "latency_max_us"),
        );
        if num(&r.fields, "missed") > 0.0 {
            println!("  (run {}: {} missed steps)", i + 1, r.fields["missed"]);
        }
        rates.push(rate);
        e2e.push(end_to_end);
        p50.push(num(&r.fields, "latency_p50_us"));
        p99.push(num(&r.fields, "latency_p99_us"));
        cpu.push(cpu_per);
    }
    let rate = median(rates);
    println!(
        "RESULT lockstep loop_rate_median={rate:.2}x end_to_end_median={:.2}x round_trip_p50_median={:.0}us \
         round_trip_p99_median={:.0}us cpu_per_sim_s_median={:.3} us_per_step={:.0}",
        median(e2e),
        median(p50),
        median(p99),
        median(cpu),
        1e3 / rate
    );
    Ok(())
}

fn realtime(hoppy: &PathBuf, duration: f64, run: &RunOptions) -> Result<()> {
    let mut args = vec![
        "--stepping".to_string(),
        "realtime".into(),
        "--duration".into(),
        duration.to_string(),
        "--timeout".into(),
        (duration * 2.0 + 30.0).to_string(),
    ];
    args.extend(run.args());
    let r = hoppy_run(hoppy, &args)?;
    let f = &r.fields;
    println!(
        "realtime 1 kHz, {:.1} s simulated, {} steps, {} hops, {:.1} s wall",
        num(f, "t"),
        f.get("steps").map_or("?", String::as_str),
        f.get("hops").map_or("?", String::as_str),
        r.wall_s
    );
    println!(
        "command latency (sample k published -> command k received): n={} p50={:.0}us p99={:.0}us max={:.0}us, over 1 ms: {}",
        f.get("latency_n").map_or("?", String::as_str),
        num(f, "latency_p50_us"),
        num(f, "latency_p99_us"),
        num(f, "latency_max_us"),
        f.get("latency_over_1ms").map_or("?", String::as_str),
    );
    println!(
        "missed={} late={} overruns={} timeouts={} CPU {:.3} s per s",
        f.get("missed").map_or("?", String::as_str),
        f.get("late").map_or("?", String::as_str),
        f.get("overruns").map_or("?", String::as_str),
        f.get("timeouts").map_or("?", String::as_str),
        r.cpu_s / num(f, "t"),
    );
    println!(
        "RESULT realtime p50_us={:.0} p99_us={:.0} max_us={:.0} missed={} late={} overruns={}",
        num(f, "latency_p50_us"),
        num(f, "latency_p99_us"),
        num(f, "latency_max_us"),
        f.get("missed").map_or("?", String::as_str),
        f.get("late").map_or("?", String::as_str),
        f.get("overruns").map_or("?", String::as_str),
    );
    Ok(())
}

/// `jitter`: a sleeping and a spinning 1 kHz loop on one CPU.
fn jitter(duration: f64, cpu: Option<usize>) -> Result<()> {
    let cpu = match cpu {
        Some(c) => c,
        None => hoppy_ros::scheduling::idlest_cpu(Duration::from_millis(50), 0).unwrap_or(0),
    };
    hoppy_ros::scheduling::pin_process(&[cpu]).context("pinning the loops")?;
    let period = Duration::from_millis(1);
    let run_for = Duration::from_secs_f64(duration);

    // Sleep to each tick, as the realtime simulator does once a step's command is in.
    let (mut ticks, mut late, mut worst) = (0u64, 0u64, Duration::ZERO);
    let start = Instant::now();
    let mut next = start;
    while start.elapsed() < run_for {
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
        let behind = Instant::now().saturating_duration_since(next);
        ticks += 1;
        worst = worst.max(behind);
        if behind > period {
            late += 1;
            next = Instant::now(); // start afresh, as the simulator drops a backlog
        }
    }
    println!(
        "sleeping loop on CPU {cpu}: {ticks} ticks, {late} woke more than 1 ms late, worst {:.2} ms",
        worst.as_secs_f64() * 1e3
    );

    // Spin without ever sleeping: the CPU never halts, so what is left is the time the
    // thread loses its CPU (kernel threads, interrupts, the hypervisor).
    let (mut gaps, mut worst_gap) = (0u64, Duration::ZERO);
    let start = Instant::now();
    let mut last = start;
    while last.duration_since(start) < run_for {
        let now = Instant::now();
        let gap = now - last;
        worst_gap = worst_gap.max(gap);
        if gap > period {
            gaps += 1;
        }
        last = now;
    }
    println!(
        "spinning loop on CPU {cpu}: {gaps} gaps longer than 1 ms, worst {:.2} ms",
        worst_gap.as_secs_f64() * 1e3
    );
    println!(
        "RESULT jitter cpu={cpu} sleep_late_per_s={:.2} spin_gaps_per_s={:.2}",
        late as f64 / duration,
        gaps as f64 / duration
    );
    Ok(())
}
