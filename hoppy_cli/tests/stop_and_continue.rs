//! The realtime closed loop (`hoppy run --stepping realtime`) survives its nodes being stopped
//! and continued (Ctrl-Z then `fg`, SIGSTOP/SIGCONT, a debugger's pause):
//!
//! - the controller, stopped five times for 20 ms, still answers every sample afterwards:
//!   RustDDS's event loop used to end on the EINTR a stop causes, leaving the node deaf for
//!   good (patched in `third_party/rustdds`);
//! - the simulator, stopped for 300 ms (longer than its 50 ms command timeout), does not run
//!   the missed steps in a burst on held and then zero commands: the world pauses (a *slip* in
//!   its diagnostics); a burst made the robot fall;
//! - the simulator, stopped eight times for 5 ms (less than its 10 ms lag bound), catches up
//!   with every step on its own command.
//!
//! DDS traffic stays in a private network namespace (`scripts/netns`).

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use hoppy_test_support::{log_field, netns_command, stat_state, wait_for_descendant, KillOnDrop};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

/// How long the nodes may take to start.
const START_TIMEOUT: Duration = Duration::from_secs(20);

/// Stops `pid` for `how_long`; an error if it is gone (the run ended early: its log says why).
fn stop_for(pid: u32, how_long: Duration) -> Result<(), String> {
    let pid = Pid::from_raw(pid as i32);
    kill(pid, Signal::SIGSTOP).map_err(|e| format!("SIGSTOP {pid}: {e}"))?;
    std::thread::sleep(how_long);
    kill(pid, Signal::SIGCONT).map_err(|e| format!("SIGCONT {pid}: {e}"))
}

/// Waits until every thread of `pid` is in the stopped state (`T` in its `stat`).
fn wait_until_stopped(pid: u32) {
    let end = std::time::Instant::now() + Duration::from_secs(5);
    let stopped = || -> bool {
        let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
            return false;
        };
        tasks.flatten().all(|t| {
            std::fs::read_to_string(t.path().join("stat"))
                .is_ok_and(|st| stat_state(&st) == Some("T"))
        })
    };
    while !stopped() {
        assert!(std::time::Instant::now() < end, "{pid} did not stop");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// `key=value` from the simulator's final log line.
fn final_counter(log: &str, key: &str) -> u64 {
    let line = log
        .lines()
        .find(|l| l.contains("simulation stopped"))
        .unwrap_or_else(|| panic!("no final simulator line in:\n{log}"));
    log_field(line, key).unwrap_or_else(|| panic!("no {key} in {line}"))
}

/// The two realtime loops of this file, one at a time: each would take the other's CPU time
/// (and the counts it asserts).
static ONE_LOOP: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A running `hoppy run --stepping realtime --duration SECS` on ROS domain `domain`.
struct RealtimeRun {
    child: KillOnDrop,
    log: std::thread::JoinHandle<String>,
    controller: u32,
    sim: u32,
}

impl RealtimeRun {
    fn start(domain: u32, secs: &str) -> Self {
        let hoppy = Path::new(env!("CARGO_BIN_EXE_hoppy"));
        let mut child = KillOnDrop(
            netns_command(hoppy)
                .env("ROS_DOMAIN_ID", domain.to_string())
                .args([
                    "run",
                    "--stepping",
                    "realtime",
                    "--duration",
                    secs,
                    "--format",
                    "csv",
                    "--verbose",
                    "--timeout",
                    "60",
                ])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("hoppy run"),
        );
        let root = child.0.id();
        let stderr = child.0.stderr.take().expect("stderr");
        let log = std::thread::spawn(move || {
            let mut s = String::new();
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                s.push_str(&line);
                s.push('\n');
            }
            s
        });
        let controller = wait_for_descendant(root, "hoppy_controller_node", START_TIMEOUT);
        let sim = wait_for_descendant(root, "hoppy_sim_node", START_TIMEOUT);
        Self {
            child,
            log,
            controller,
            sim,
        }
    }

    /// Waits for the run's end: its hop table (CSV) and log. Panics if it failed, or with
    /// `stops`' error (a node had exited before it could be stopped).
    fn finish(mut self, stops: Result<(), String>) -> (String, String) {
        let mut csv = String::new();
        self.child
            .0
            .stdout
            .take()
            .expect("stdout")
            .read_to_string(&mut csv)
            .expect("reading the hop table");
        let status = self.child.0.wait().expect("hoppy run");
        let log = self.log.join().expect("log reader");
        assert!(status.success(), "hoppy run failed:\n{log}");
        if let Err(e) = stops {
            panic!("{e}: a node had exited:\n{log}");
        }
        (csv, log)
    }
}

#[test]
fn stopped_and_continued_nodes_keep_the_loop_running() {
    let _one = ONE_LOOP.lock().unwrap_or_else(|e| e.into_inner());
    let run = RealtimeRun::start(0, "8");
    let (controller, sim) = (run.controller, run.sim);
    // Let it hop, then stop and continue each node.
    std::thread::sleep(Duration::from_millis(2500));
    let stops = (|| {
        for _ in 0..5 {
            stop_for(controller, Duration::from_millis(20))?;
            std::thread::sleep(Duration::from_millis(150));
        }
        std::thread::sleep(Duration::from_millis(500));
        stop_for(sim, Duration::from_millis(300))
    })();
    let (csv, log) = run.finish(stops);

    // The hop table runs to the end with a real gait (a deaf controller would leave the robot
    // at zero volts: no hops after the stops).
    let hops: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    // Real hops: a stance of tens of ms and a normal force well above the weight share (a
    // foot grazing the ground for a millisecond also makes a row, also in a calm gait).
    let real = hops
        .iter()
        .filter(|h| h[1] > 5.5 && h[2].is_finite())
        .filter(|h| h[3] > 0.05 && h[7] > 15.0)
        .count();
    assert!(real >= 8, "{real} real hops after the stops:\n{csv}\n{log}");
    // The simulator's 300 ms stop was dropped from the schedule. Run as a burst instead (the
    // schedule's lag bound raised, measured once): 58 steps at zero volts, the robot fell
    // and the hop check above failed.
    assert!(final_counter(&log, "slips") >= 1, "{log}");
}

/// A simulator stopped for less than its lag bound (10 ms) catches up, at the controller's
/// pace: every step caught up still waits for the command answering its state. It used to
/// run them on the held command (late and missed commands: about one per millisecond
/// stopped, ~40 here), which a pause of the whole VM also caused. Stops of 5 ms, eight.
#[test]
fn a_simulator_stopped_briefly_catches_up_on_its_own_commands() {
    let _one = ONE_LOOP.lock().unwrap_or_else(|e| e.into_inner());
    let run = RealtimeRun::start(77, "5");
    let sim = run.sim;
    std::thread::sleep(Duration::from_millis(2000));
    let stops = (|| {
        for _ in 0..8 {
            stop_for(sim, Duration::from_millis(5))?;
            std::thread::sleep(Duration::from_millis(250));
        }
        Ok(())
    })();
    let (_, log) = run.finish(stops);
    // Each stop made a step end over a period late (an overrun), unless it was long enough
    // to slip (a loaded machine's sleep): either way the stops were seen.
    let seen = final_counter(&log, "overruns") + final_counter(&log, "slips");
    assert!(seen >= 8, "{seen} overruns and slips for 8 stops:\n{log}");
    // Misses for other reasons than the stops (the machine's own hiccups) stay possible:
    // a bound well under the old ~40.
    let missed = final_counter(&log, "missed");
    eprintln!("8 stops of 5 ms: {seen} overruns and slips, {missed} missed commands");
    assert!(missed <= 12, "{missed} missed commands:\n{log}");
}

/// `Publisher::wait_for_all_acked` (RustDDS patch 10), with which the nodes' final messages
/// end their shutdown: true once the simulator's reliable `/motor_voltage` reader has
/// acknowledged, false while the simulator is stopped (a reader that cannot acknowledge),
/// true again once it is continued. Domain 76: the other test of this file runs a closed
/// loop in the same namespace, which must not hear this test's commands.
#[test]
fn wait_for_all_acked_waits_for_a_stopped_subscriber() {
    use hoppy_ros::env::{DiscoveryRange, RosEnv};
    use hoppy_ros::msgs::sensor_msgs::JointState;
    use hoppy_ros::msgs::MotorVoltage;
    use hoppy_ros::{qos, NodeBuilder};
    use hoppy_test_support::in_netns;

    if !in_netns("wait_for_all_acked_waits_for_a_stopped_subscriber") {
        return;
    }
    let sim_bin = Path::new(env!("CARGO_BIN_EXE_hoppy")).with_file_name("hoppy_sim_node");
    let sim = KillOnDrop(
        std::process::Command::new(&sim_bin)
            .env("ROS_DOMAIN_ID", "76")
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("{}: {e}", sim_bin.display())),
    );
    let mut node = NodeBuilder::new("acked_controller")
        .env(RosEnv {
            domain_id: 76,
            range: DiscoveryRange::Localhost,
            static_peers: vec![],
        })
        .logging(false)
        .handle_signals(false)
        .build()
        .expect("node");
    let commands = node
        .publisher::<MotorVoltage>("/motor_voltage", qos::SENSOR_STREAM)
        .expect("publisher");
    let states = node
        .subscription::<JointState>("/joint_states", qos::SENSOR_STREAM)
        .expect("subscription");
    let command = |js: &JointState| MotorVoltage {
        header: js.header.clone(),
        name: vec!["hip_joint".into(), "knee_joint".into()],
        volts: vec![0.0, 0.0],
    };
    // Answer the lockstep simulator until it steps: then it hears us.
    let end = std::time::Instant::now() + START_TIMEOUT;
    let mut first_stamp = None;
    let last = loop {
        assert!(
            std::time::Instant::now() < end,
            "the simulator did not step"
        );
        let Some(js) = states.wait(Duration::from_millis(50)).expect("wait") else {
            continue;
        };
        let stamp = js.header.stamp.to_nanos();
        commands.publish(command(&js)).expect("publish");
        match first_stamp {
            None => first_stamp = Some(stamp),
            Some(first) if stamp > first => break js,
            Some(_) => {}
        }
    };
    assert!(
        commands.wait_for_all_acked(Duration::from_secs(5)),
        "a running subscriber acknowledges"
    );

    let pid = Pid::from_raw(sim.0.id() as i32);
    kill(pid, Signal::SIGSTOP).expect("SIGSTOP");
    // The signal stops the threads asynchronously: one still running could acknowledge.
    wait_until_stopped(sim.0.id());
    commands.publish(command(&last)).expect("publish");
    let acked_while_stopped = commands.wait_for_all_acked(Duration::from_millis(300));
    kill(pid, Signal::SIGCONT).expect("SIGCONT");
    assert!(
        !acked_while_stopped,
        "a stopped subscriber cannot have acknowledged"
    );
    assert!(
        commands.wait_for_all_acked(Duration::from_secs(5)),
        "acknowledged once continued"
    );
}
