//! The controller node at the process boundary, over real DDS: this test is the fake robot. It
//! publishes `/joint_states` and `/contact` in lockstep and checks the `/motor_voltage` answers
//! (stamp, names, bounds, stance push), the pairing of the two topics in either order, repeated
//! and stale stamps, a malformed sample, `/cmd_speed`, `/diagnostics`, and the zero-volt command
//! on SIGTERM.
//!
//! Both participants are restricted to loopback (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`) on
//! a domain of their own; run it inside the project's network namespace all the same:
//! `scripts/netns cargo test --profile test-release -p hoppy_controller_node --test node_process`.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hoppy_ros::env::{DiscoveryRange, RosEnv};
use hoppy_ros::msgs::builtin_interfaces::Time;
use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{Bool, Float64, Header};
use hoppy_ros::msgs::{Contact, MotorVoltage};
use hoppy_ros::{qos, NodeBuilder, Publisher, Subscription};
use hoppy_test_support::KillOnDrop;

const MS: i64 = 1_000_000;

fn domain() -> u16 {
    // A domain per run (and per test binary), away from 0.
    100 + (std::process::id() % 100) as u16
}

fn spawn_node(domain: u16) -> KillOnDrop {
    let child = Command::new(env!("CARGO_BIN_EXE_hoppy_controller_node"))
        // A generous contact wait: the test checks the pairing, and on a loaded CI box a
        // contact can arrive more than the default 5 ms after its joint state.
        .args([
            "--ros-args",
            "-p",
            "speed:=0.8",
            "-p",
            "contact_wait:=0.5",
            "--log-level",
            "warn",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .spawn()
        .expect("spawn hoppy_controller_node");
    KillOnDrop(child)
}

struct Peer {
    _node: hoppy_ros::Node,
    joints: Publisher<JointState>,
    contact: Publisher<Contact>,
    speed: Publisher<Float64>,
    reset: Publisher<Bool>,
    volts: Subscription<MotorVoltage>,
    diag: Subscription<DiagnosticArray>,
}

fn peer(domain: u16) -> Peer {
    let mut node = NodeBuilder::from_args(["fake_robot"], "fake_robot")
        .expect("args")
        .env(RosEnv {
            domain_id: domain,
            range: DiscoveryRange::Localhost,
            static_peers: vec![],
        })
        .logging(false)
        .handle_signals(false)
        .build()
        .expect("peer node");
    Peer {
        joints: node
            .publisher("/joint_states", qos::SENSOR_STREAM)
            .expect("pub"),
        contact: node.publisher("/contact", qos::SENSOR_STREAM).expect("pub"),
        speed: node.publisher("/cmd_speed", qos::DEFAULT).expect("pub"),
        reset: node.publisher("/sim/reset", qos::DEFAULT).expect("pub"),
        volts: node
            .subscription("/motor_voltage", qos::SENSOR_STREAM)
            .expect("sub"),
        diag: node
            .subscription("/diagnostics", qos::DEFAULT)
            .expect("sub"),
        _node: node,
    }
}

fn joint_state(stamp_ns: i64, k: i64, nan: bool) -> JointState {
    let t = k as f64 * 1e-3;
    let knee = if nan { f64::NAN } else { -1.8 };
    JointState {
        header: Header::new(Time::from_nanos(stamp_ns), ""),
        name: [
            "boom_yaw_joint",
            "boom_pitch_joint",
            "hip_joint",
            "knee_joint",
        ]
        .map(String::from)
        .to_vec(),
        position: vec![-0.5 * t, 0.0, 1.0, knee],
        velocity: vec![-0.9, 0.0, 0.2, -0.1],
        effort: vec![],
    }
}

fn contact(stamp_ns: i64, in_contact: bool) -> Contact {
    Contact {
        header: Header::new(Time::from_nanos(stamp_ns), "toe"),
        in_contact,
        normal_force: f64::NAN,
        event: Contact::EVENT_NONE,
        hop_index: 0,
        source: Contact::SOURCE_SIMULATED,
    }
}

/// The next `/motor_voltage` with stamp `stamp_ns` within `timeout` (others are skipped).
fn answer(p: &Peer, stamp_ns: i64, timeout: Duration) -> Option<MotorVoltage> {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if let Some(m) = p.volts.wait(Duration::from_millis(20)).expect("take") {
            if m.header.stamp.to_nanos() == stamp_ns {
                return Some(m);
            }
        }
    }
    None
}

/// The value of `key` in the latest `/diagnostics` that satisfies `pred`, within `timeout`.
fn diag_value(
    p: &Peer,
    key: &str,
    timeout: Duration,
    pred: impl Fn(&str) -> bool,
) -> Option<String> {
    let end = Instant::now() + timeout;
    let mut last = None;
    while Instant::now() < end {
        if let Some(d) = p.diag.wait(Duration::from_millis(50)).expect("take") {
            if let Some(v) = d.status[0].values.iter().find(|v| v.key == key) {
                if pred(&v.value) {
                    return Some(v.value.clone());
                }
                last = Some(v.value.clone());
            }
        }
    }
    last
}

#[test]
fn answers_each_joint_state_with_its_stamp_and_stops_at_zero_volts() {
    let domain = domain();
    let node = spawn_node(domain);
    let p = peer(domain);

    // Discovery: repeat the first sample until the node answers it.
    let first = 1_000 * MS;
    let end = Instant::now() + Duration::from_secs(20);
    let mut got = None;
    while got.is_none() && Instant::now() < end {
        p.contact.publish(contact(first, false)).expect("pub");
        p.joints.publish(joint_state(first, 0, false)).expect("pub");
        got = answer(&p, first, Duration::from_millis(300));
    }
    let m = got.expect("the node answered the first joint state");
    assert_eq!(m.name, vec!["hip_joint", "knee_joint"]);
    assert_eq!(m.volts.len(), 2);

    // Lockstep: 150 samples; contact closed for samples 40..140 (a stance). Every other sample
    // the contact is sent after the joint state (the node must wait for it), else before.
    let mut stance_knee = Vec::new();
    for k in 1..150i64 {
        let stamp = first + k * MS;
        let c = contact(stamp, (40..140).contains(&k));
        if k % 2 == 0 {
            p.contact.publish(c).expect("pub");
            p.joints.publish(joint_state(stamp, k, false)).expect("pub");
        } else {
            p.joints.publish(joint_state(stamp, k, false)).expect("pub");
            std::thread::sleep(Duration::from_micros(300));
            p.contact.publish(c).expect("pub");
        }
        let m = answer(&p, stamp, Duration::from_secs(2))
            .unwrap_or_else(|| panic!("no answer for sample {k}"));
        assert!(m.volts.iter().all(|v| v.is_finite() && v.abs() <= 12.0));
        if (70..110).contains(&k) {
            stance_knee.push(m.volts[1]);
        }
    }
    // Mid-stance the knee pushes (the stance force profile), so its volts are large and
    // positive: the contact of each stamp was seen.
    let mean = stance_knee.iter().sum::<f64>() / stance_knee.len() as f64;
    assert!(mean > 3.0, "mid-stance knee volts {mean}");

    // A resent stamp gets the same answer again; an older one none.
    let last = first + 149 * MS;
    let before = {
        p.joints
            .publish(joint_state(last, 149, false))
            .expect("pub");
        answer(&p, last, Duration::from_secs(2)).expect("repeat answered")
    };
    p.joints
        .publish(joint_state(last - 10 * MS, 139, false))
        .expect("pub");
    assert!(answer(&p, last - 10 * MS, Duration::from_millis(500)).is_none());
    assert_eq!(before.volts.len(), 2);

    // A malformed sample is answered with zero volts (the simulator's lockstep waits for it).
    let bad = last + MS;
    p.contact.publish(contact(bad, false)).expect("pub");
    p.joints.publish(joint_state(bad, 150, true)).expect("pub");
    let m = answer(&p, bad, Duration::from_secs(2)).expect("answered");
    assert_eq!(m.volts, vec![0.0, 0.0]);

    // /cmd_speed reaches the controller; diagnostics count what happened.
    p.speed.publish(Float64 { data: 0.5 }).expect("pub");
    // Keep the node's loop busy for a moment (diagnostics are on its clock, at 1 Hz).
    let wait = Duration::from_secs(3);
    assert_eq!(
        diag_value(&p, "speed_command", wait, |v| v == "0.5").as_deref(),
        Some("0.5")
    );
    assert_eq!(
        diag_value(&p, "repeated", wait, |v| v == "1").as_deref(),
        Some("1")
    );
    assert_eq!(
        diag_value(&p, "stale", wait, |v| v == "1").as_deref(),
        Some("1")
    );
    assert_eq!(
        diag_value(&p, "rejected", wait, |v| v == "1").as_deref(),
        Some("1")
    );
    assert_eq!(
        diag_value(&p, "unpaired_contact", wait, |v| v == "0").as_deref(),
        Some("0"),
        "every joint state was paired with its own stamp's contact"
    );

    // /sim/reset: `false` is ignored, `true` restarts the controller from rest (its speed
    // reference ramps up from zero again).
    let v_ref = |p: &Peer| {
        diag_value(p, "speed_reference", wait, |_| true)
            .and_then(|v| v.parse::<f64>().ok())
            .expect("speed_reference in the diagnostics")
    };
    let ramped = v_ref(&p);
    assert!(ramped > 0.05, "speed reference before the reset {ramped}");
    p.reset.publish(Bool { data: false }).expect("pub");
    p.reset.publish(Bool { data: true }).expect("pub");
    assert_eq!(
        diag_value(&p, "resets", wait, |v| v == "1").as_deref(),
        Some("1")
    );
    let after = bad + MS;
    p.contact.publish(contact(after, false)).expect("pub");
    p.joints
        .publish(joint_state(after, 151, false))
        .expect("pub");
    answer(&p, after, Duration::from_secs(2)).expect("answered after the reset");
    let restarted = diag_value(&p, "speed_reference", wait, |v| {
        v.parse::<f64>().is_ok_and(|x| x < 0.01)
    });
    assert!(
        restarted
            .as_deref()
            .and_then(|v| v.parse::<f64>().ok())
            .is_some_and(|x| x < 0.01),
        "speed reference after the reset {restarted:?} (was {ramped})"
    );
    assert_eq!(
        diag_value(&p, "resets", wait, |_| true).as_deref(),
        Some("1"),
        "`false` must not reset"
    );

    // SIGTERM: zero volts once, exit code 0.
    while p.volts.take().expect("take").is_some() {}
    let pid = node.0.id().to_string();
    let status = Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .expect("kill");
    assert!(status.success());
    let mut node = node;
    let end = Instant::now() + Duration::from_secs(10);
    let mut zero = false;
    let code = loop {
        if let Some(m) = p.volts.wait(Duration::from_millis(20)).expect("take") {
            zero |= m.volts == vec![0.0, 0.0];
        }
        if let Some(s) = node.0.try_wait().expect("wait") {
            break s;
        }
        assert!(Instant::now() < end, "the node did not exit on SIGTERM");
    };
    // Collect what was in flight when it exited.
    while let Some(m) = p.volts.wait(Duration::from_millis(200)).expect("take") {
        zero |= m.volts == vec![0.0, 0.0];
    }
    assert!(code.success(), "exit status {code}");
    assert!(zero, "no zero-volt command on shutdown");
}
