//! The realtime closed loop (`hoppy run --stepping realtime`) survives its nodes being stopped
//! and continued (Ctrl-Z then `fg`, SIGSTOP/SIGCONT, a debugger's pause):
//!
//! - the controller, stopped five times for 20 ms, still answers every sample afterwards:
//!   RustDDS's event loop used to end on the EINTR a stop causes, leaving the node deaf for
//!   good (patched in `third_party/rustdds`);
//! - the simulator, stopped for 300 ms (longer than its 50 ms command timeout), does not run
//!   the missed steps in a burst on held and then zero commands: the world pauses (a *slip* in
//!   its diagnostics); a burst made the robot fall.
//!
//! DDS traffic stays in a private network namespace (`scripts/netns`).

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use hoppy_test_support::{netns_command, stat_fields, wait_for_descendant, KillOnDrop};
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
                .is_ok_and(|st| stat_fields(&st).and_then(|mut f| f.next()) == Some("T"))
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
    let v = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("no {key} in {line}"));
    v.parse().unwrap_or_else(|_| panic!("{key}={v}"))
}

#[test]
fn stopped_and_continued_nodes_keep_the_loop_running() {
    let hoppy = Path::new(env!("CARGO_BIN_EXE_hoppy"));
    let mut child = KillOnDrop(
        netns_command(hoppy)
            .args([
                "run",
                "--stepping",
                "realtime",
                "--duration",
                "8",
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

    let mut csv = String::new();
    child
        .0
        .stdout
        .take()
        .expect("stdout")
        .read_to_string(&mut csv)
        .expect("reading the hop table");
    let status = child.0.wait().expect("hoppy run");
    let log = log.join().expect("log reader");
    assert!(status.success(), "hoppy run failed:\n{log}");
    if let Err(e) = stops {
        panic!("{e}: a node had exited:\n{log}");
    }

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
