//! The robot's software without the robot: `hoppy fake-mcu` (the simulator in physical mode
//! behind the serial protocol, on a pseudo-terminal) + `hoppy_driver_node` +
//! `hoppy_controller_node`, started by `hoppy launch` from `launch/hardware.launch.xml` exactly
//! as on the real robot. The controller sees only what the driver publishes (hip and knee from
//! quantised encoder counts, the analog contact sensor; no gantry encoders), on the wall clock.
//!
//! Judged by the simulated robot's own state (the fake microcontroller's `plant` command), not
//! by the topics: it must hop steadily, stay upright and move forward at about the commanded
//! speed, as the simulator loop does.
//!
//! DDS stays in a private network namespace: outside one, the test re-runs itself in one.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use hoppy_test_support::{in_netns, KillOnDrop, TempDir};

const SPEED: f64 = 1.0;
/// Wall time the loop runs before it is judged (the first hops accelerate from rest).
const SETTLE: Duration = Duration::from_secs(5);
/// Wall time over which it is judged.
const WINDOW: Duration = Duration::from_secs(8);

/// One answer of the fake microcontroller's `plant` command.
#[derive(Debug, Clone, Copy)]
struct Truth {
    t_s: f64,
    yaw: f64,
    pitch: f64,
    liftoffs: u64,
}

struct FakeMcu {
    child: KillOnDrop,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl FakeMcu {
    fn ask(&mut self, line: &str) -> serde_json::Value {
        writeln!(self.stdin, "{line}").expect("writing to hoppy fake-mcu");
        self.stdin.flush().expect("flush");
        let mut reply = String::new();
        self.stdout
            .read_line(&mut reply)
            .expect("reading hoppy fake-mcu");
        serde_json::from_str(&reply).unwrap_or_else(|e| panic!("`{line}` answered {reply:?}: {e}"))
    }

    fn truth(&mut self) -> Truth {
        let v = self.ask("plant");
        let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
        Truth {
            t_s: f(&v["t_s"]),
            yaw: f(&v["q_rad"][0]),
            pitch: f(&v["q_rad"][1]),
            liftoffs: v["liftoffs"].as_u64().unwrap_or(0),
        }
    }
}

fn bin_dir() -> PathBuf {
    let hoppy = Path::new(env!("CARGO_BIN_EXE_hoppy"));
    let dir = hoppy.parent().expect("bin dir").to_path_buf();
    for exe in ["hoppy_driver_node", "hoppy_controller_node"] {
        assert!(
            dir.join(exe).exists(),
            "{exe} is not built next to {} (build the workspace first: cargo build --release)",
            hoppy.display()
        );
    }
    dir
}

#[test]
fn driver_and_controller_hop_the_fake_microcontroller() {
    if !in_netns("driver_and_controller_hop_the_fake_microcontroller") {
        return;
    }
    let bins = bin_dir();
    // Two attempts: the fake microcontroller, driver and controller are user-space processes
    // on the wall clock, and a shared CI host can deschedule them for milliseconds (measured:
    // raw UDP ping-pong p50 rose 21 -> 60-110 us on a noisy host); the controller without
    // gantry encoders loses its gait at ~2 ms of latency, which a real microcontroller does
    // not add. A failure of both attempts fails the test, with both reasons.
    let first = match attempt(&bins) {
        Ok(report) => {
            eprintln!("{report}");
            return;
        }
        Err(e) => e,
    };
    eprintln!("first attempt failed (retrying once):\n{first}");
    match attempt(&bins) {
        Ok(report) => eprintln!("{report}"),
        Err(second) => panic!("both attempts failed.\nfirst: {first}\nsecond: {second}"),
    }
}

/// One run of the loop, judged; the report, or why it is not hopping as it should.
fn attempt(bins: &Path) -> Result<String, String> {
    let dir = TempDir::new("hw_loop");
    let link = dir.path().join("mcu");
    let params = dir.path().join("params.yaml");
    // The calibration pose is the simulated robot's start pose (it is held there until the
    // motors are enabled). The stall timeout is relaxed from 30 ms: on a shared 2-core CI box
    // the fake microcontroller, a user-space thread, can be descheduled that long, which a real
    // one never is.
    std::fs::write(
        &params,
        "hoppy_driver:\n  ros__parameters:\n    calibration: at_startup\n    auto_enable: true\n    \
         sensor_timeout_ms: 150.0\n",
    )
    .expect("params file");

    let mut mcu_child = Command::new(bins.join("hoppy"))
        .args(["fake-mcu", "--exit-on-eof", "--link"])
        .arg(&link)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("starting hoppy fake-mcu");
    let stdin = mcu_child.stdin.take().expect("stdin");
    let stdout = BufReader::new(mcu_child.stdout.take().expect("stdout"));
    let mut mcu = FakeMcu {
        child: KillOnDrop(mcu_child),
        stdin,
        stdout,
    };
    let mut pty = String::new();
    mcu.stdout.read_line(&mut pty).expect("pty path");
    assert!(
        pty.starts_with("/dev/"),
        "first line must be the pty: {pty:?}"
    );

    let launch_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/hardware.launch.xml");
    let log = std::fs::File::create(dir.path().join("launch.log")).expect("log");
    let launch = Command::new(bins.join("hoppy"))
        .arg("launch")
        .arg(launch_file)
        .arg(format!("port:={}", link.display()))
        .arg(format!("params_file:={}", params.display()))
        .arg(format!("speed:={SPEED}"))
        .env("HOPPY_BIN_DIR", bins)
        .env("ROS_DOMAIN_ID", (150 + std::process::id() % 80).to_string())
        .stdout(log.try_clone().expect("log"))
        .stderr(log)
        .spawn()
        .expect("starting hoppy launch");
    let mut launch = KillOnDrop(launch);

    let t0 = Instant::now();
    let mut samples: Vec<(Duration, Truth)> = Vec::new();
    while t0.elapsed() < SETTLE + WINDOW {
        std::thread::sleep(Duration::from_millis(250));
        samples.push((t0.elapsed(), mcu.truth()));
        if let Ok(Some(status)) = launch.0.try_wait() {
            let log = std::fs::read_to_string(dir.path().join("launch.log")).unwrap_or_default();
            panic!("hoppy launch ended early ({status}):\n{log}");
        }
    }
    // Ctrl-C as a user would; the launch stops both nodes.
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(launch.0.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .expect("SIGINT");
    let stopped = launch.0.wait().expect("launch exit");
    let stats = mcu.ask("stats");
    let _ = writeln!(mcu.stdin, "quit");
    let _ = mcu.child.0.wait();
    let log = std::fs::read_to_string(dir.path().join("launch.log")).unwrap_or_default();
    let judged: Vec<Truth> = samples
        .iter()
        .filter(|(at, _)| *at >= SETTLE)
        .map(|(_, t)| *t)
        .collect();
    let (first, last) = (judged[0], judged[judged.len() - 1]);
    let radius = hoppy_description::HoppyModel::packaged()
        .expect("model")
        .boom_radius();
    // Forward is -yaw (the hop table's convention: forward speed = -dq1 * Rboom).
    let speed = -(last.yaw - first.yaw) * radius / (last.t_s - first.t_s);
    let hops = last.liftoffs - first.liftoffs;
    let period = (last.t_s - first.t_s) / hops.max(1) as f64;
    let max_pitch = judged.iter().map(|t| t.pitch.abs()).fold(0.0, f64::max);
    let sim_rate = (last.t_s - first.t_s) / WINDOW.as_secs_f64();
    let report = format!(
        "hardware loop: {hops} hops in {:.2} s simulated ({sim_rate:.2} of wall time), hop period \
         {period:.3} s, speed {speed:.3} m/s (commanded {SPEED}), max |boom pitch| {max_pitch:.3} \
         rad; fake mcu stats {stats}",
        last.t_s - first.t_s
    );
    let fail = |why: String| Err(format!("{report}\n{why}\n{judged:#?}\n{log}"));
    if !stopped.success() {
        return fail(format!(
            "hoppy launch did not stop cleanly on SIGINT ({stopped})"
        ));
    }
    // A steady gait: the simulator's loop hops every ~0.2-0.25 s at this speed.
    if !((0.12..0.4).contains(&period) && hops >= 15) {
        return fail(format!(
            "{hops} hops, period {period:.3} s: not hopping steadily"
        ));
    }
    // Upright: hopping keeps the boom within a few degrees of level; a fallen robot lies on
    // the ground with the boom tilted 0.7 rad.
    if max_pitch >= 0.2 {
        return fail(format!("boom pitch {max_pitch:.3} rad: fell"));
    }
    // Forward at about the commanded speed (the simulator's loop without gantry encoders is
    // within 5 %; here the loop also runs on the wall clock through serial and DDS).
    if (speed - SPEED).abs() >= 0.25 * SPEED {
        return fail(format!("speed {speed:.3} m/s for {SPEED} commanded"));
    }
    Ok(report)
}
