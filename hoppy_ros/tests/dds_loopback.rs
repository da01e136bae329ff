//! Node plumbing over real DDS (RustDDS to RustDDS) in one process. Every participant here
//! is restricted to loopback (`DiscoveryRange::Localhost`, or `Off`), so these tests send
//! nothing beyond 127.0.0.1 even outside the project's network namespace.

use std::time::{Duration, Instant};

use hoppy_ros::env::{DiscoveryRange, RosEnv};
use hoppy_ros::msgs::builtin_interfaces::Time;
use hoppy_ros::msgs::rosgraph_msgs::Clock as ClockMsg;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs;
use hoppy_ros::{qos, ClockKind, NodeBuilder, ParamValue};

fn env(domain_id: u16, range: DiscoveryRange) -> RosEnv {
    RosEnv {
        domain_id,
        range,
        static_peers: vec![],
    }
}

fn node(name: &str, args: &[&str], domain: u16, range: DiscoveryRange) -> hoppy_ros::Node {
    let mut all = vec!["test"];
    all.extend_from_slice(args);
    NodeBuilder::from_args(all, name)
        .unwrap()
        .env(env(domain, range))
        .logging(false)
        .handle_signals(false)
        .build()
        .unwrap()
}

fn js(seq: u32) -> JointState {
    JointState {
        name: vec!["hip_joint".into()],
        position: vec![f64::from(seq)],
        ..Default::default()
    }
}

/// Publishes until the subscription sees a sample or `timeout` passes.
fn delivered(
    publisher: &hoppy_ros::Publisher<JointState>,
    sub: &hoppy_ros::Subscription<JointState>,
    timeout: Duration,
) -> bool {
    let end = Instant::now() + timeout;
    let mut seq = 0;
    while Instant::now() < end {
        publisher.publish(js(seq)).unwrap();
        seq += 1;
        if sub.wait(Duration::from_millis(50)).unwrap().is_some() {
            return true;
        }
    }
    false
}

#[test]
fn remapped_topic_reaches_a_subscriber() {
    let mut a = node(
        "talker",
        &["--ros-args", "-r", "states:=/robot/js"],
        11,
        DiscoveryRange::Localhost,
    );
    let mut b = node(
        "listener",
        &["--ros-args", "-r", "__ns:=/robot"],
        11,
        DiscoveryRange::Localhost,
    );
    let p = a
        .publisher::<JointState>("states", qos::SENSOR_STREAM)
        .unwrap();
    assert_eq!(p.topic(), "/robot/js");
    let s = b
        .subscription::<JointState>("js", qos::SENSOR_DATA)
        .unwrap();
    assert_eq!(s.topic(), "/robot/js");
    assert!(delivered(&p, &s, Duration::from_secs(15)));
    assert!(p.sent() > 0 && s.received() > 0);
}

#[test]
fn domains_and_discovery_off_isolate_nodes() {
    let mut a = node("a", &[], 12, DiscoveryRange::Localhost);
    let mut other_domain = node("b", &[], 13, DiscoveryRange::Localhost);
    let mut off = node("c", &[], 12, DiscoveryRange::Off);
    let p = a
        .publisher::<JointState>("/iso", qos::SENSOR_STREAM)
        .unwrap();
    let s1 = other_domain
        .subscription::<JointState>("/iso", qos::SENSOR_DATA)
        .unwrap();
    let s2 = off
        .subscription::<JointState>("/iso", qos::SENSOR_DATA)
        .unwrap();
    // Control: a same-domain loopback node does receive.
    let mut same = node("d", &[], 12, DiscoveryRange::Localhost);
    let s3 = same
        .subscription::<JointState>("/iso", qos::SENSOR_DATA)
        .unwrap();
    assert!(delivered(&p, &s3, Duration::from_secs(15)));
    for _ in 0..40 {
        p.publish(js(1)).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(s1.take().unwrap(), None, "another domain must not receive");
    assert_eq!(s2.take().unwrap(), None, "discovery OFF must not receive");
}

#[test]
fn late_transient_local_reader_gets_the_latched_sample() {
    let mut a = node("desc", &[], 14, DiscoveryRange::Localhost);
    let p = a
        .publisher::<std_msgs::String>("/robot_description", qos::LATCHED)
        .unwrap();
    p.publish(std_msgs::String {
        data: "<robot/>".into(),
    })
    .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let mut b = node("late", &[], 14, DiscoveryRange::Localhost);
    let s = b
        .subscription::<std_msgs::String>("/robot_description", qos::LATCHED)
        .unwrap();
    let got = s.wait(Duration::from_secs(15)).unwrap();
    assert_eq!(got.map(|m| m.data).as_deref(), Some("<robot/>"));
}

#[test]
fn sim_time_follows_our_clock_topic() {
    let sim = node("sim_clock_src", &[], 15, DiscoveryRange::Localhost);
    let mut sim = sim;
    let clock_pub = sim.publisher::<ClockMsg>("/clock", qos::CLOCK).unwrap();
    let ctl = node(
        "ctl",
        &["--ros-args", "-p", "use_sim_time:=true"],
        15,
        DiscoveryRange::Localhost,
    );
    let clock = ctl.clock();
    assert_eq!(clock.kind(), ClockKind::Sim);
    assert_eq!(clock.now_nanos(), 0, "no /clock yet: time zero, as in ROS");
    let end = Instant::now() + Duration::from_secs(15);
    let mut k = 0;
    while clock.now().sec < 42 && Instant::now() < end {
        k += 1;
        clock_pub
            .publish(ClockMsg {
                clock: Time {
                    sec: 42,
                    nanosec: k,
                },
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(clock.now().sec, 42);
    assert!(clock.sim_time_received());
    // Switching back to wall time is a parameter, not a code path.
    let r = ctl.set_params(&[("use_sim_time".into(), ParamValue::Bool(false))]);
    assert!(r[0].successful, "{}", r[0].reason);
    let end = Instant::now() + Duration::from_secs(5);
    while clock.kind() != ClockKind::Wall && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(clock.now().sec > 1_600_000_000);
    // A node started without sim time refuses to switch to it live.
    let wall = node("wall", &[], 15, DiscoveryRange::Localhost);
    let r = wall.set_params(&[("use_sim_time".into(), ParamValue::Bool(true))]);
    assert!(!r[0].successful && r[0].reason.contains("start-up"));
}

#[test]
fn bad_startup_parameters_fail_the_declaration() {
    let n = node(
        "p",
        &["--ros-args", "-p", "rate:=hello"],
        16,
        DiscoveryRange::Off,
    );
    let err = n
        .declare_param(hoppy_ros::ParamDecl::new("rate", 1000_i64))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("rate") && err.contains("wrong parameter type"),
        "{err}"
    );
}
