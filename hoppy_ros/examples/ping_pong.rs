//! Round-trip latency bench: a 1 kHz ping-pong of a 4-joint `JointState` between two of our
//! processes (blocking, both polling, and both on one CPU, also as SCHED_BATCH), next to a
//! raw UDP ping-pong (also on one CPU), Cyclone DDS's own `ddsperf` and our node against a
//! Python cyclonedds pong, all measured in the same run, then the fastest pair in rounds
//! alternating with a polling raw UDP pair. Run inside the network namespace:
//!
//! ```sh
//! scripts/netns target/release/examples/ping_pong bench --count 5000
//! ```
//!
//! Subcommands: `bench` (everything, prints a table), `ping` / `pong` (our DDS nodes; `ping`
//! talks to whatever pong runs), `udp-ping` / `udp-pong`; `--cpu N` and `--batch` before any
//! of them place that process as a node's `cpu_affinity` / `scheduling_policy` do.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _};
use clap::{Parser, Subcommand};
use hoppy_ros::msgs::builtin_interfaces::Time;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::Header;
use hoppy_ros::{qos, NodeBuilder};

#[derive(Parser, Debug)]
struct Cli {
    /// Run this process (every thread) on this CPU, as a node's `cpu_affinity` does.
    #[arg(long, global = true)]
    cpu: Option<usize>,
    /// Run this process as SCHED_BATCH, as a node's `scheduling_policy:=batch` does.
    #[arg(long, global = true)]
    batch: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug, Clone)]
enum Cmd {
    /// Run every pair and print a table.
    Bench(PingArgs),
    /// Our DDS ping (needs a pong on /ping -> /pong).
    Ping(PingArgs),
    /// Our DDS pong: echoes /ping to /pong.
    Pong {
        /// Exit after this many seconds.
        #[arg(long, default_value_t = 120.0)]
        duration: f64,
        /// Best-effort instead of reliable.
        #[arg(long)]
        best_effort: bool,
        /// Busy-poll for the next ping this many microseconds before blocking.
        #[arg(long, default_value_t = 0)]
        spin_us: u64,
        /// Answer from a listener on the DDS event loop's thread (no hand-off to this one).
        #[arg(long)]
        listener: bool,
        /// The DDS event loop polls this many microseconds after each event before blocking.
        #[arg(long, default_value_t = 0)]
        event_loop_spin_us: u64,
        /// Each publish ends by yielding the CPU (`Publisher::set_yield_after_publish`).
        #[arg(long)]
        yield_after_publish: bool,
    },
    /// Raw UDP ping.
    UdpPing(PingArgs),
    /// Raw UDP pong.
    UdpPong {
        /// Exit after this many seconds.
        #[arg(long, default_value_t = 120.0)]
        duration: f64,
        /// Busy-poll for the next ping this many microseconds before blocking.
        #[arg(long, default_value_t = 0)]
        spin_us: u64,
    },
}

#[derive(clap::Args, Debug, Clone)]
struct PingArgs {
    /// Pings per second.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Measured round trips (after warm-up).
    #[arg(long, default_value_t = 5000)]
    count: usize,
    /// Round trips discarded first.
    #[arg(long, default_value_t = 200)]
    warmup: usize,
    /// Best-effort instead of reliable (both directions).
    #[arg(long)]
    best_effort: bool,
    /// Busy-poll for the pong this many microseconds before blocking (0: block at once).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    /// Take the pong in a listener on the DDS event loop's thread, which timestamps it.
    #[arg(long)]
    listener: bool,
    /// The DDS event loop polls this many microseconds after each event before blocking
    /// (both ends: the bench passes it to its pong).
    #[arg(long, default_value_t = 0)]
    event_loop_spin_us: u64,
    /// Each publish ends by yielding the CPU (`Publisher::set_yield_after_publish`; both
    /// ends: the bench passes it to its pong). The ping's `publish_call` time then includes
    /// the pong's turn on a shared CPU.
    #[arg(long)]
    yield_after_publish: bool,
}

fn profile(best_effort: bool) -> hoppy_ros::QosProfile {
    if best_effort {
        qos::SENSOR_DATA
    } else {
        qos::SENSOR_STREAM
    }
}

const UDP_PORT: u16 = 47_811;
/// Longer than the 1 ms ping period, so a polling pong never blocks.
const POLLING_SPIN_US: u64 = 1500;

const CYCLONE_LOOPBACK: &str = "<CycloneDDS><Domain id=\"any\"><General><Interfaces>\
    <NetworkInterface name=\"lo\"/></Interfaces><AllowMulticast>false</AllowMulticast>\
    </General><Discovery><ParticipantIndex>auto</ParticipantIndex>\
    <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/>\
    </Peers></Discovery></Domain></CycloneDDS>";

#[derive(Debug, Clone)]
struct Stats {
    n: usize,
    lost: usize,
    p50: f64,
    p90: f64,
    p99: f64,
    max: f64,
}

impl Stats {
    fn from(mut rtt_us: Vec<f64>, lost: usize) -> Stats {
        rtt_us.sort_by(f64::total_cmp);
        let q = |p: f64| {
            if rtt_us.is_empty() {
                f64::NAN
            } else {
                rtt_us[((rtt_us.len() - 1) as f64 * p).round() as usize]
            }
        };
        Stats {
            n: rtt_us.len(),
            lost,
            p50: q(0.5),
            p90: q(0.9),
            p99: q(0.99),
            max: rtt_us.last().copied().unwrap_or(f64::NAN),
        }
    }

    /// Back from a [`Self::line`] (a child's output).
    fn parse(line: &str) -> Option<Stats> {
        let field = |key: &str| -> Option<f64> {
            line.split_whitespace()
                .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))?
                .parse()
                .ok()
        };
        Some(Stats {
            n: field("n")? as usize,
            lost: field("lost")? as usize,
            p50: field("p50")?,
            p90: field("p90")?,
            p99: field("p99")?,
            max: field("max")?,
        })
    }

    fn line(&self, name: &str) -> String {
        format!(
            "STATS {name} n={} lost={} p50={:.1} p90={:.1} p99={:.1} max={:.1}",
            self.n, self.lost, self.p50, self.p90, self.p99, self.max
        )
    }
}

fn wall_ns_mod() -> f64 {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or_default();
    (ns % 1_000_000_000_000) as f64
}

fn pace(next: &mut Instant, period: Duration) {
    *next += period;
    let now = Instant::now();
    if *next > now {
        std::thread::sleep(*next - now);
    } else {
        *next = now;
    }
}

fn joint_state(seq: u64) -> JointState {
    JointState {
        header: Header::new(Time::from_nanos(seq as i64), ""),
        name: [
            "boom_yaw_joint",
            "boom_pitch_joint",
            "hip_joint",
            "knee_joint",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        position: vec![0.1, 0.2, 0.3, 0.4],
        velocity: vec![0.0; 4],
        effort: vec![0.0; 4],
    }
}

/// A pong as the ping sees it first: when (monotonic) and at what wall time (ns mod 1e12).
struct Reply {
    msg: JointState,
    at: Instant,
    wall: f64,
}

/// Where the ping's replies come from: its own thread's wait, or a listener on the DDS
/// event loop's thread that timestamps each one there and passes it on.
enum Replies {
    Wait(Box<hoppy_ros::Subscription<JointState>>),
    Listen {
        /// Keeps the callback running.
        _listener: hoppy_ros::Listener<JointState>,
        replies: std::sync::mpsc::Receiver<Reply>,
    },
}

impl Replies {
    fn new(sub: hoppy_ros::Subscription<JointState>, listener: bool) -> Replies {
        if !listener {
            return Replies::Wait(Box::new(sub));
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let l = sub.into_listener(move |msg, _| {
            let _ = tx.send(Reply {
                msg,
                at: Instant::now(),
                wall: wall_ns_mod(),
            });
        });
        Replies::Listen {
            _listener: l,
            replies: rx,
        }
    }

    fn next(&self, timeout: Duration) -> anyhow::Result<Option<Reply>> {
        Ok(match self {
            Replies::Wait(sub) => sub.wait(timeout)?.map(|msg| Reply {
                msg,
                at: Instant::now(),
                wall: wall_ns_mod(),
            }),
            Replies::Listen { replies, .. } => replies.recv_timeout(timeout).ok(),
        })
    }
}

fn dds_ping(a: &PingArgs) -> anyhow::Result<Stats> {
    let mut node = NodeBuilder::new("hoppy_ping").logging(false).build()?;
    node.set_event_loop_spin(Duration::from_micros(a.event_loop_spin_us));
    let ping = node.publisher::<JointState>("/ping", profile(a.best_effort))?;
    ping.set_yield_after_publish(a.yield_after_publish);
    let pong = node.subscription::<JointState>("/pong", profile(a.best_effort))?;
    pong.set_spin(Duration::from_micros(a.spin_us));
    let pong = Replies::new(pong, a.listener);
    // Discovery: ping every 20 ms until the first answer.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        ping.publish(joint_state(u64::MAX))?;
        if pong.next(Duration::from_millis(20))?.is_some() {
            break;
        }
        if Instant::now() > deadline {
            bail!("no pong within 30 s");
        }
    }
    while pong.next(Duration::ZERO)?.is_some() {}
    let period = Duration::from_secs_f64(1.0 / a.rate);
    let mut rtts = Vec::with_capacity(a.count);
    let (mut out_leg, mut in_pong, mut back_leg) = (Vec::new(), Vec::new(), Vec::new());
    let mut publish_call = Vec::new();
    let mut lost = 0;
    let mut next = Instant::now();
    let mut cpu_before = Vec::new();
    for seq in 0..(a.warmup + a.count) as u64 {
        if seq as usize == a.warmup {
            cpu_before = thread_cpu_ticks();
        }
        // The message is built before the clock starts, as the raw UDP ping's payload is:
        // both round trips run from the send call.
        let msg = joint_state(seq);
        let t0 = Instant::now();
        let w0 = wall_ns_mod();
        let p0 = Instant::now();
        ping.publish(msg)?;
        publish_call.push(p0.elapsed().as_secs_f64() * 1e6);
        let mut got = None;
        let wait_until = t0 + Duration::from_millis(100);
        while let Some(r) = pong.next(wait_until.saturating_duration_since(Instant::now()))? {
            if r.msg.header.stamp.to_nanos() == seq as i64 {
                got = Some(r);
                break;
            }
        }
        if seq as usize >= a.warmup {
            match got {
                Some(Reply { msg: m, at, wall }) => {
                    rtts.push((at - t0).as_secs_f64() * 1e6);
                    if m.effort.len() >= 2 && m.effort[0] > 0.0 {
                        out_leg.push((m.effort[0] - w0) / 1e3);
                        in_pong.push((m.effort[1] - m.effort[0]) / 1e3);
                        back_leg.push((wall - m.effort[1]) / 1e3);
                    }
                }
                None => lost += 1,
            }
        }
        pace(&mut next, period);
    }
    print_thread_cpu(&cpu_before, &thread_cpu_ticks(), a.count);
    if !out_leg.is_empty() {
        for (name, v) in [
            ("publish_call", publish_call),
            ("leg_ping_to_pong_app", out_leg),
            ("pong_app", in_pong),
            ("leg_pong_to_ping_app", back_leg),
        ] {
            println!("{}", Stats::from(v, 0).line(name));
        }
    }
    Ok(Stats::from(rtts, lost))
}

/// CPU time (user + system, clock ticks) of each thread of this process, by thread id:
/// where the CPU of a round trip goes (the application thread or RustDDS's event loop).
fn thread_cpu_ticks() -> Vec<(u64, String, u64)> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return out;
    };
    for entry in dir.flatten() {
        let path = entry.path();
        let (Ok(comm), Ok(stat)) = (
            std::fs::read_to_string(path.join("comm")),
            std::fs::read_to_string(path.join("stat")),
        ) else {
            continue;
        };
        // After the parenthesised name: the state (field 3) first, utime and stime are
        // fields 14 and 15.
        let Some((_, rest)) = stat.rsplit_once(')') else {
            continue;
        };
        let f: Vec<&str> = rest.split_whitespace().collect();
        let tick = |i: usize| f.get(i).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
        let tid = entry.file_name().to_string_lossy().parse().unwrap_or(0);
        out.push((tid, comm.trim().to_string(), tick(11) + tick(12)));
    }
    out
}

/// Prints each thread's CPU per round trip between two snapshots (threads that used any).
fn print_thread_cpu(before: &[(u64, String, u64)], after: &[(u64, String, u64)], n: usize) {
    // SAFETY: sysconf takes no pointers.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz <= 0 || n == 0 {
        return;
    }
    for (tid, name, t1) in after {
        let t0 = before
            .iter()
            .find(|(b, _, _)| b == tid)
            .map_or(0, |(_, _, t)| *t);
        if *t1 > t0 {
            let us = (t1 - t0) as f64 * 1e6 / hz as f64 / n as f64;
            println!(
                "CPU thread={} us_per_round_trip={us:.1}",
                name.replace(' ', "_")
            );
        }
    }
}

/// The pong's answer: wall-clock receive and send times (ns mod 1e12, exact in f64) for the
/// per-leg breakdown on the ping side.
fn answer(mut m: JointState) -> JointState {
    if m.effort.len() >= 2 {
        m.effort[0] = wall_ns_mod();
        m.effort[1] = wall_ns_mod();
    }
    m
}

fn dds_pong(
    duration: f64,
    best_effort: bool,
    spin_us: u64,
    listener: bool,
    event_loop_spin: Duration,
    yield_after_publish: bool,
) -> anyhow::Result<()> {
    let mut node = NodeBuilder::new("hoppy_pong").logging(false).build()?;
    node.set_event_loop_spin(event_loop_spin);
    let ping = node.subscription::<JointState>("/ping", profile(best_effort))?;
    ping.set_spin(Duration::from_micros(spin_us));
    let pong = std::sync::Arc::new(node.publisher::<JointState>("/pong", profile(best_effort))?);
    pong.set_yield_after_publish(yield_after_publish);
    let failed = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    // Listening, the answers leave from the event loop's thread and this one only watches.
    let (waiting, _listener) = if listener {
        let (pong, failed) = (pong.clone(), failed.clone());
        let l = ping.into_listener(move |m, _| {
            if pong.publish(answer(m)).is_err() {
                failed.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        });
        (None, Some(l))
    } else {
        (Some(ping), None)
    };
    println!("READY");
    let end = Instant::now() + Duration::from_secs_f64(duration);
    while Instant::now() < end && !node.shutdown_requested() {
        match &waiting {
            Some(ping) => {
                if let Some(m) = ping.wait(Duration::from_millis(200))? {
                    pong.publish(answer(m))?;
                }
            }
            None if failed.load(std::sync::atomic::Ordering::Relaxed) => {
                bail!("publishing a pong failed")
            }
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    }
    Ok(())
}

fn udp_ping(a: &PingArgs) -> anyhow::Result<Stats> {
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    sock.connect(("127.0.0.1", UDP_PORT))?;
    sock.set_read_timeout(Some(Duration::from_millis(100)))?;
    let mut buf = [0u8; 256];
    let spin = Duration::from_micros(a.spin_us);
    sock.set_nonblocking(!spin.is_zero())?;
    let payload = [0u8; 120]; // about a JointState in CDR
    let period = Duration::from_secs_f64(1.0 / a.rate);
    let mut rtts = Vec::with_capacity(a.count);
    let mut lost = 0;
    let mut next = Instant::now();
    for seq in 0..(a.warmup + a.count) as u64 {
        let mut msg = payload;
        msg[..8].copy_from_slice(&seq.to_le_bytes());
        let t0 = Instant::now();
        sock.send(&msg)?;
        let mut got = false;
        while let Ok(n) = udp_receive(&sock, spin, |s| s.recv(&mut buf)) {
            if n >= 8 && buf[..8] == seq.to_le_bytes() {
                got = true;
                break;
            }
        }
        let rtt = t0.elapsed().as_secs_f64() * 1e6;
        if seq as usize >= a.warmup {
            if got {
                rtts.push(rtt);
            } else {
                lost += 1;
            }
        }
        pace(&mut next, period);
    }
    Ok(Stats::from(rtts, lost))
}

fn udp_pong(duration: f64, spin_us: u64) -> anyhow::Result<()> {
    let sock = UdpSocket::bind(("127.0.0.1", UDP_PORT))?;
    sock.set_read_timeout(Some(Duration::from_millis(200)))?;
    println!("READY");
    let end = Instant::now() + Duration::from_secs_f64(duration);
    let spin = Duration::from_micros(spin_us);
    sock.set_nonblocking(!spin.is_zero())?;
    let mut buf = [0u8; 2048];
    while Instant::now() < end {
        if let Ok((n, from)) = udp_receive(&sock, spin, |s| s.recv_from(&mut buf)) {
            sock.send_to(&buf[..n], from)?;
        }
    }
    Ok(())
}

/// `recv` on `sock`, first polling it (yielding between looks) for `spin`, as our
/// subscriptions' `set_spin` does, then blocking with the socket's read timeout. With `spin`
/// the socket is non-blocking (set once by the caller, so a poll costs one `recv`), and
/// made blocking only for a wait that outlasts it.
fn udp_receive<T>(
    sock: &UdpSocket,
    spin: Duration,
    mut recv: impl FnMut(&UdpSocket) -> std::io::Result<T>,
) -> std::io::Result<T> {
    if spin.is_zero() {
        return recv(sock);
    }
    let start = Instant::now();
    loop {
        match recv(sock) {
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
            other => return other,
        }
        if start.elapsed() >= spin {
            break;
        }
        std::thread::yield_now();
    }
    sock.set_nonblocking(false)?;
    let blocked = recv(sock);
    sock.set_nonblocking(true)?;
    blocked
}

struct Peer(Child);

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_ready(mut cmd: Command) -> anyhow::Result<Peer> {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("starting {cmd:?}"))?;
    let out = child.stdout.take().context("no stdout")?;
    let mut lines = BufReader::new(out).lines();
    loop {
        match lines.next() {
            Some(Ok(l)) if l.starts_with("READY") => break,
            Some(Ok(_)) => {}
            _ => bail!("{cmd:?} ended before READY"),
        }
    }
    // Keep draining stdout so the child never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    Ok(Peer(child))
}

/// Runs `ddsperf` ping/pong at the rate for the same time; returns its reported stats.
fn ddsperf(a: &PingArgs) -> anyhow::Result<Option<Stats>> {
    if Command::new("ddsperf").arg("help").output().is_err() {
        return Ok(None);
    }
    let secs = ((a.count + a.warmup) as f64 / a.rate).ceil().max(3.0) as u64 + 2;
    // The loopback unicast configuration of ROS2_NOTES.md (no multicast in the namespace).
    let uri = std::env::var("CYCLONEDDS_URI").unwrap_or_else(|_| CYCLONE_LOOPBACK.to_string());
    let _pong = {
        let mut c = Command::new("ddsperf");
        c.env("CYCLONEDDS_URI", &uri);
        c.args(["-D", &(secs + 5).to_string(), "pong"]);
        Peer(c.stdout(Stdio::null()).stderr(Stdio::null()).spawn()?)
    };
    let rate = format!("{}Hz", a.rate as u64);
    let out = Command::new("ddsperf")
        .env("CYCLONEDDS_URI", &uri)
        .args(["-D", &secs.to_string(), "ping", &rate])
        .output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    // Lines like: "  3.002  12345  1000 mean 45.123us min 30.1us 50% 41.2us 90% ... 99% 80.2us max 110us cnt 1000"
    let mut all = Vec::new();
    for line in text
        .lines()
        .filter(|l| l.contains(" mean ") && l.contains("99%"))
    {
        let num = |key: &str| -> Option<f64> {
            let rest = line.split(key).nth(1)?;
            let tok = rest.split_whitespace().next()?;
            let (v, unit) = tok.split_at(tok.find(|c: char| c.is_ascii_alphabetic())?);
            let v: f64 = v.parse().ok()?;
            Some(match unit {
                "ns" => v / 1000.0,
                "ms" => v * 1000.0,
                "s" => v * 1e6,
                _ => v,
            })
        };
        if let (Some(p50), Some(p90), Some(p99), Some(max)) =
            (num("50% "), num("90% "), num("99% "), num("max "))
        {
            all.push((p50, p90, p99, max));
        }
    }
    if all.is_empty() {
        eprintln!("ddsperf printed no latency lines:\n{text}");
        return Ok(None);
    }
    // ddsperf reports per second; skip the first (warm-up) second, take medians of the
    // percentiles and the overall max.
    let body = if all.len() > 2 { &all[1..] } else { &all[..] };
    let med = |f: fn(&(f64, f64, f64, f64)) -> f64| {
        let mut v: Vec<f64> = body.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok(Some(Stats {
        n: body.len(),
        lost: 0,
        p50: med(|x| x.0),
        p90: med(|x| x.1),
        p99: med(|x| x.2),
        max: body.iter().map(|x| x.3).fold(0.0, f64::max),
    }))
}

fn python_peer() -> Option<(PathBuf, PathBuf)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = std::fs::canonicalize(&root).unwrap_or(root);
    let py = std::env::var_os("HOPPY_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv/bin/python"));
    let script = root.join("tests/python/ros_pong.py");
    (py.is_file() && script.is_file()).then_some((py, script))
}

/// Our pong's flags matching the ping's `a`: both ends must agree on the reliability (a
/// reliable reader never matches a best-effort writer), and a listening ping pairs with a
/// listening pong.
fn pong_flags(a: &PingArgs) -> Vec<String> {
    let mut f = Vec::new();
    if a.best_effort {
        f.push("--best-effort".into());
    }
    if a.listener {
        f.push("--listener".into());
    }
    if a.event_loop_spin_us > 0 {
        f.push(format!("--event-loop-spin-us={}", a.event_loop_spin_us));
    }
    if a.yield_after_publish {
        f.push("--yield-after-publish".into());
    }
    f
}

/// Our ping (`a`) against our pong, started here, polling `pong_spin_us` for each ping.
fn our_pair(me: &Path, a: &PingArgs, pong_spin_us: u64) -> anyhow::Result<Stats> {
    let _p = spawn_ready({
        let mut c = Command::new(me);
        c.args(["pong", "--spin-us", &pong_spin_us.to_string()]);
        c.args(pong_flags(a));
        c
    })?;
    dds_ping(a)
}

/// The ping/pong arguments of `a` as command-line flags.
fn ping_flags(a: &PingArgs) -> Vec<String> {
    let mut f = vec![
        format!("--rate={}", a.rate),
        format!("--count={}", a.count),
        format!("--warmup={}", a.warmup),
        format!("--spin-us={}", a.spin_us),
    ];
    f.extend(pong_flags(a));
    f
}

/// A pair run as two child processes of `me`, both on `cpu` (and `batch`): `pong` and
/// `ping` are the subcommands (`pong`/`ping` or `udp-pong`/`udp-ping`).
fn pair_on_cpu(
    me: &Path,
    a: &PingArgs,
    (pong, ping): (&str, &str),
    cpu: usize,
    batch: bool,
) -> anyhow::Result<Stats> {
    let placed = |c: &mut Command| {
        c.arg(format!("--cpu={cpu}"));
        if batch {
            c.arg("--batch");
        }
    };
    let _p = spawn_ready({
        let mut c = Command::new(me);
        placed(&mut c);
        c.args([pong, "--spin-us", &a.spin_us.to_string()]);
        if pong == "pong" {
            c.args(pong_flags(a));
        }
        c
    })?;
    let mut c = Command::new(me);
    placed(&mut c);
    let out = c.arg(ping).args(ping_flags(a)).output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .rev()
        .find_map(|l| l.starts_with("STATS").then(|| Stats::parse(l)).flatten())
        .with_context(|| format!("{ping} on CPU {cpu} printed no STATS line:\n{text}"))
}

/// Prints `s`'s STATS line as `tag` and adds it to the bench's table as `label`.
fn row(rows: &mut Vec<(String, Stats)>, label: impl Into<String>, tag: &str, s: &Stats) {
    println!("{}", s.line(tag));
    rows.push((label.into(), s.clone()));
}

/// Rounds of the bench's alternating comparison (odd, so the median is one of them).
const ALTERNATING_ROUNDS: usize = 5;

fn bench(a: &PingArgs) -> anyhow::Result<()> {
    let me = std::env::current_exe()?;
    if let Ok(load) = std::fs::read_to_string("/proc/loadavg") {
        println!("LOADAVG {}", load.trim());
    }
    let mut rows: Vec<(String, Stats)> = Vec::new();

    let udp = {
        let _p = spawn_ready({
            let mut c = Command::new(&me);
            c.arg("udp-pong");
            c
        })?;
        udp_ping(a)?
    };
    row(&mut rows, "raw UDP (Rust, blocking sockets)", "udp", &udp);

    let ours = our_pair(&me, a, 0)?;
    row(
        &mut rows,
        "hoppy_ros <-> hoppy_ros (RustDDS)",
        "hoppy_ros",
        &ours,
    );

    // Both ends take their sample in a listener on the DDS event loop's thread: one thread
    // hand-off less on each leg (RustDDS patch 8).
    let listening = PingArgs {
        listener: true,
        ..a.clone()
    };
    let ours_listening = our_pair(&me, &listening, 0)?;
    row(
        &mut rows,
        "hoppy_ros <-> hoppy_ros, listeners",
        "hoppy_ros-listeners",
        &ours_listening,
    );

    // Both ends polling for longer than the ping period: neither ever blocks, so no vCPU
    // halts between messages (each end keeps a core busy). What the blocking row above
    // loses to waking halted vCPUs, as opposed to DDS's own work.
    let polling = our_pair(
        &me,
        &PingArgs {
            spin_us: POLLING_SPIN_US,
            ..a.clone()
        },
        POLLING_SPIN_US,
    )?;
    row(
        &mut rows,
        format!("hoppy_ros <-> hoppy_ros, both polling {POLLING_SPIN_US} us (a busy core each)"),
        "hoppy_ros-polling",
        &polling,
    );

    // Both processes on one CPU (each hand-off a context switch, never the wake-up of a
    // halted CPU; what `hoppy run` does for its nodes), raw UDP placed the same way.
    let free_udp_p50 = udp.p50;
    let mut polling_ratios = Vec::new();
    let one_cpu = hoppy_ros::scheduling::idlest_cpu(Duration::from_millis(50), 0);
    let pinned = match one_cpu {
        Some(cpu) => {
            let udp = pair_on_cpu(&me, a, ("udp-pong", "udp-ping"), cpu, false)?;
            row(
                &mut rows,
                format!("raw UDP, both on CPU {cpu}"),
                "udp-one-cpu",
                &udp,
            );
            let ours = pair_on_cpu(&me, a, ("pong", "ping"), cpu, false)?;
            row(
                &mut rows,
                format!("hoppy_ros <-> hoppy_ros, both on CPU {cpu}"),
                "hoppy_ros-one-cpu",
                &ours,
            );
            let batch = pair_on_cpu(&me, a, ("pong", "ping"), cpu, true)?;
            row(
                &mut rows,
                format!("hoppy_ros <-> hoppy_ros, both on CPU {cpu}, SCHED_BATCH"),
                "hoppy_ros-one-cpu-batch",
                &batch,
            );
            let listening = pair_on_cpu(&me, &listening, ("pong", "ping"), cpu, false)?;
            row(
                &mut rows,
                format!("hoppy_ros <-> hoppy_ros, both on CPU {cpu}, listeners"),
                "hoppy_ros-one-cpu-listeners",
                &listening,
            );
            // Both ends polling on that CPU, raw UDP too: it never halts (the realtime
            // simulator's and controller's default in `hoppy run`).
            let spinning = PingArgs {
                spin_us: POLLING_SPIN_US,
                ..a.clone()
            };
            let udp_polling = pair_on_cpu(&me, &spinning, ("udp-pong", "udp-ping"), cpu, false)?;
            row(
                &mut rows,
                format!("raw UDP, both on CPU {cpu}, both polling {POLLING_SPIN_US} us"),
                "udp-one-cpu-polling",
                &udp_polling,
            );
            let ours_polling = pair_on_cpu(&me, &spinning, ("pong", "ping"), cpu, false)?;
            row(
                &mut rows,
                format!(
                    "hoppy_ros <-> hoppy_ros, both on CPU {cpu}, both polling {POLLING_SPIN_US} us"
                ),
                "hoppy_ros-one-cpu-polling",
                &ours_polling,
            );
            // Listeners with polling event loops: the sample is read and answered on the
            // event loop's thread, which does not block between pings (RustDDS patch 12).
            let event_loops_polling = PingArgs {
                listener: true,
                event_loop_spin_us: POLLING_SPIN_US,
                ..a.clone()
            };
            let ours_ev_polling =
                pair_on_cpu(&me, &event_loops_polling, ("pong", "ping"), cpu, false)?;
            row(
                &mut rows,
                format!(
                    "hoppy_ros <-> hoppy_ros, both on CPU {cpu}, listeners, event loops polling \
                     {POLLING_SPIN_US} us"
                ),
                "hoppy_ros-one-cpu-listeners-polling",
                &ours_ev_polling,
            );
            // The same, each publish ending with a yield of the CPU: the answering side runs
            // as soon as the datagram is out, as in the raw UDP pair, instead of after the
            // rest of the sender's round.
            let yielding = PingArgs {
                yield_after_publish: true,
                ..event_loops_polling
            };
            let ours_yielding = pair_on_cpu(&me, &yielding, ("pong", "ping"), cpu, false)?;
            row(
                &mut rows,
                format!(
                    "hoppy_ros <-> hoppy_ros, both on CPU {cpu}, listeners, event loops polling \
                     {POLLING_SPIN_US} us, yield after publish"
                ),
                "hoppy_ros-one-cpu-listeners-polling-yield",
                &ours_yielding,
            );
            // Like for like: each polling pair against the raw UDP pair that polls too.
            let ratio = |what: &str, s: &Stats| {
                format!(
                    "RATIO one CPU, {what}: hoppy_ros p50 {:.2}x the polling raw UDP, {:.2}x \
                     the blocking one on that CPU, {:.2}x the free raw UDP; p99 {:.0} us",
                    s.p50 / udp_polling.p50,
                    s.p50 / udp.p50,
                    s.p50 / free_udp_p50,
                    s.p99
                )
            };
            polling_ratios = vec![
                ratio("both polling", &ours_polling),
                ratio("listeners with polling event loops", &ours_ev_polling),
                ratio(
                    "listeners with polling event loops, yield after publish",
                    &ours_yielding,
                ),
            ];
            // The rows above run minutes apart, and the host's speed drifts meanwhile. The
            // fastest comparison again in short alternating rounds (raw UDP polling, then the
            // yielding pair), so that drift hits both: each round's p50 ratio, and their median.
            let round_count = (a.count / ALTERNATING_ROUNDS).max(100);
            let per_round = |s: &PingArgs| PingArgs {
                count: round_count,
                ..s.clone()
            };
            let (udp_round, ours_round) = (per_round(&spinning), per_round(&yielding));
            let mut round_ratios = Vec::new();
            for _ in 0..ALTERNATING_ROUNDS {
                let u = pair_on_cpu(&me, &udp_round, ("udp-pong", "udp-ping"), cpu, false)?;
                let o = pair_on_cpu(&me, &ours_round, ("pong", "ping"), cpu, false)?;
                let ratio = o.p50 / u.p50;
                println!(
                    "ROUND udp p50={:.1} hoppy_ros-yield p50={:.1} ratio={ratio:.2}",
                    u.p50, o.p50
                );
                round_ratios.push(ratio);
            }
            round_ratios.sort_by(f64::total_cmp);
            let listed: Vec<String> = round_ratios.iter().map(|r| format!("{r:.2}")).collect();
            polling_ratios.push(format!(
                "RATIO one CPU, yield after publish, {ALTERNATING_ROUNDS} alternating rounds of \
                 {} pings against the polling raw UDP pair: p50 ratios {}, median {:.2}x",
                round_count,
                listed.join(" "),
                round_ratios[round_ratios.len() / 2]
            ));
            Some((udp, ours, batch, listening))
        }
        None => {
            println!("SKIP one-CPU rows (this process may run on one CPU only)");
            None
        }
    };

    if let Some((py, script)) = python_peer() {
        let _p = spawn_ready({
            let mut c = Command::new(py);
            c.arg(script);
            if a.best_effort {
                c.arg("--best-effort");
            }
            c
        })?;
        let s = dds_ping(a)?;
        row(
            &mut rows,
            "hoppy_ros <-> Cyclone DDS (Python pong)",
            "hoppy_ros-cyclone_py",
            &s,
        );
    } else {
        println!("SKIP python pong (no .venv or tests/python/ros_pong.py)");
    }

    match ddsperf(a)? {
        Some(s) => {
            row(
                &mut rows,
                "Cyclone DDS ddsperf (C, per-second medians)",
                "ddsperf",
                &s,
            );
        }
        None => println!(
            "SKIP ddsperf (not installed: scripts/setup --bench installs Debian cyclonedds-tools)"
        ),
    }

    println!();
    println!("| pair | n | lost | p50 (us) | p90 (us) | p99 (us) | max (us) |");
    println!("|---|---|---|---|---|---|---|");
    for (name, s) in &rows {
        println!(
            "| {name} | {} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
            s.n, s.lost, s.p50, s.p90, s.p99, s.max
        );
    }
    println!();
    println!(
        "RATIO hoppy_ros/udp p50 = {:.2}, p99 hoppy_ros = {:.0} us; polling: p50 {:.2}x udp, p99 {:.0} us",
        ours.p50 / udp.p50,
        ours.p99,
        polling.p50 / udp.p50,
        polling.p99
    );
    println!(
        "RATIO listeners: p50 {:.2}x udp, p99 {:.0} us",
        ours_listening.p50 / udp.p50,
        ours_listening.p99
    );
    if let Some((udp1, ours1, batch1, listening1)) = pinned {
        println!(
            "RATIO one CPU: hoppy_ros/udp p50 = {:.2} (against the free raw UDP: {:.2}), \
             batch {:.2} ({:.2}), listeners {:.2} ({:.2}); p99 {:.0} / {:.0} / {:.0} us",
            ours1.p50 / udp1.p50,
            ours1.p50 / udp.p50,
            batch1.p50 / udp1.p50,
            batch1.p50 / udp.p50,
            listening1.p50 / udp1.p50,
            listening1.p50 / udp.p50,
            ours1.p99,
            batch1.p99,
            listening1.p99
        );
    }
    for line in polling_ratios {
        println!("{line}");
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    if let Some(cpu) = cli.cpu {
        hoppy_ros::scheduling::pin_process(&[cpu])?;
    }
    if cli.batch {
        hoppy_ros::scheduling::set_policy(hoppy_ros::scheduling::Policy::Batch)?;
    }
    match cli.cmd {
        Cmd::Bench(a) => bench(&a),
        Cmd::Ping(a) => {
            println!("{}", dds_ping(&a)?.line("hoppy_ros"));
            Ok(())
        }
        Cmd::Pong {
            duration,
            best_effort,
            spin_us,
            listener,
            event_loop_spin_us,
            yield_after_publish,
        } => dds_pong(
            duration,
            best_effort,
            spin_us,
            listener,
            Duration::from_micros(event_loop_spin_us),
            yield_after_publish,
        ),
        Cmd::UdpPing(a) => {
            println!("{}", udp_ping(&a)?.line("udp"));
            Ok(())
        }
        Cmd::UdpPong { duration, spin_us } => udp_pong(duration, spin_us),
    }
}
