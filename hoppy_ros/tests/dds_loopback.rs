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

/// A node of domain 17 with one `/burst` subscription.
fn burst_reader(
    name: &str,
    profile: hoppy_ros::QosProfile,
) -> (hoppy_ros::Node, hoppy_ros::Subscription<JointState>) {
    let mut n = node(name, &[], 17, DiscoveryRange::Localhost);
    let s = n.subscription::<JointState>("/burst", profile).unwrap();
    (n, s)
}

/// Takes every sample now available, appending the sequence numbers (position[0]).
fn drain(sub: &hoppy_ros::Subscription<JointState>, into: &mut Vec<u32>) {
    while let Some(m) = sub.take().unwrap() {
        into.push(m.position[0] as u32);
    }
}

/// Drains `sub` into `into` until `done` holds of it, for at most 10 s.
fn drain_until(
    sub: &hoppy_ros::Subscription<JointState>,
    into: &mut Vec<u32>,
    done: impl Fn(&[u32]) -> bool,
) {
    let end = Instant::now() + Duration::from_secs(10);
    while !done(into) && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
        drain(sub, into);
    }
}

/// Publishes until `sub` hears `publisher`, then lets the stragglers arrive and drops them:
/// the two are matched and the stream starts empty.
fn connect(
    publisher: &hoppy_ros::Publisher<JointState>,
    sub: &hoppy_ros::Subscription<JointState>,
) {
    assert!(delivered(publisher, sub, Duration::from_secs(15)));
    std::thread::sleep(Duration::from_millis(100));
    drain(sub, &mut Vec::new());
}

/// Two nodes, `asker` publishing `/ask` and reading `/answer`, `answerer` the other way,
/// matched both ways before a stream starts.
struct AskAndAnswer {
    asker: hoppy_ros::Node,
    answerer: hoppy_ros::Node,
    ask: hoppy_ros::Publisher<JointState>,
    answers: hoppy_ros::Subscription<JointState>,
    asked: hoppy_ros::Subscription<JointState>,
    answer: hoppy_ros::Publisher<JointState>,
}

impl AskAndAnswer {
    fn connected(prefix: &str, domain: u16) -> Self {
        let local = |name: &str| {
            node(
                &format!("{prefix}{name}"),
                &[],
                domain,
                DiscoveryRange::Localhost,
            )
        };
        let mut asker = local("asker");
        let ask = asker.publisher("/ask", qos::SENSOR_STREAM).unwrap();
        let answers = asker.subscription("/answer", qos::SENSOR_STREAM).unwrap();
        let mut answerer = local("answerer");
        let asked = answerer.subscription("/ask", qos::SENSOR_STREAM).unwrap();
        let answer = answerer.publisher("/answer", qos::SENSOR_STREAM).unwrap();
        connect(&ask, &asked);
        connect(&answer, &answers);
        Self {
            asker,
            answerer,
            ask,
            answers,
            asked,
            answer,
        }
    }
}

/// A writer sends fresh samples from the publishing thread when every matched reader has
/// one unicast route (our RustDDS patch, `third_party/README.md`), and through the event
/// loop otherwise. While readers join and leave mid-stream, every reader must still get
/// its samples once each and in order: a route not refreshed on a join starves the new
/// reader, and a sample sent by both paths or out of order shows in the best-effort one.
#[test]
fn readers_joining_and_leaving_mid_stream_get_every_sample_in_order() {
    let mut a = node("burst_writer", &[], 17, DiscoveryRange::Localhost);
    let p = a
        .publisher::<JointState>("/burst", qos::SENSOR_STREAM)
        .unwrap();
    let (_b, sb) = burst_reader("burst_reliable", qos::RECORDER_STREAM);
    connect(&p, &sb);

    let (first, last) = (1000_u32, 1600_u32);
    let (mut got_b, mut got_c, mut got_d) = (Vec::new(), Vec::new(), Vec::new());
    let mut c: Option<(hoppy_ros::Node, hoppy_ros::Subscription<JointState>)> = None;
    let mut d: Option<(hoppy_ros::Node, hoppy_ros::Subscription<JointState>)> = None;
    for seq in first..=last {
        p.publish(js(seq)).unwrap();
        std::thread::sleep(Duration::from_micros(500));
        drain(&sb, &mut got_b);
        if seq == 1100 {
            d = Some(burst_reader("burst_best_effort", qos::SENSOR_DATA));
        }
        if seq == 1150 {
            c = Some(burst_reader("burst_late", qos::RECORDER_STREAM));
        }
        if seq == 1450 {
            c = None; // the late reader leaves; the writer goes on
        }
        if let Some((_, s)) = &c {
            drain(s, &mut got_c);
        }
        if let Some((_, s)) = &d {
            drain(s, &mut got_d);
        }
    }
    drain_until(&sb, &mut got_b, |g| g.last() == Some(&last));
    if let Some((_, s)) = &d {
        std::thread::sleep(Duration::from_millis(100));
        drain(s, &mut got_d);
    }
    let want: Vec<u32> = (first..=last).collect();
    assert_eq!(got_b, want, "the reliable reader present throughout");
    assert!(
        got_c.len() >= 100,
        "the late reliable reader got {} samples",
        got_c.len()
    );
    assert!(
        got_c.windows(2).all(|w| w[1] == w[0] + 1),
        "the late reliable reader's samples are not consecutive: {got_c:?}"
    );
    assert!(
        got_d.len() >= 100,
        "the best-effort reader got {} samples",
        got_d.len()
    );
    assert!(
        got_d.windows(2).all(|w| w[1] > w[0]),
        "the best-effort reader's samples are not strictly increasing: {got_d:?}"
    );
}

/// A listener (RustDDS patch 8) gets the samples that waited before it was set on the
/// setting thread, then every later one in order on the DDS event loop's thread, and can
/// publish from there; once dropped it is never called again.
#[test]
fn a_listener_answers_every_sample_in_order_from_the_event_loop_thread() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::{Arc, Mutex};

    // Every field bound: the nodes live to the end of the test.
    let AskAndAnswer {
        asker: _asker,
        answerer: _answerer,
        ask,
        answers,
        asked,
        answer,
    } = AskAndAnswer::connected("", 18);

    // Waiting in the reader's cache before the listener exists.
    for seq in 1..=5 {
        ask.publish(js(seq)).unwrap();
    }
    std::thread::sleep(Duration::from_millis(200));

    let taken_before = asked.received();
    let me = std::thread::current().id();
    let threads = Arc::new(Mutex::new(Vec::new()));
    let calls = Arc::new(AtomicUsize::new(0));
    let listener = asked.into_listener({
        let (threads, calls) = (threads.clone(), calls.clone());
        move |m: JointState, _| {
            calls.fetch_add(1, Ordering::SeqCst);
            threads
                .lock()
                .unwrap()
                .push((m.position[0] as u32, std::thread::current().id()));
            answer.publish(m).unwrap();
        }
    });
    let (last, mut got) = (505_u32, Vec::new());
    for seq in 6..=last {
        ask.publish(js(seq)).unwrap();
        std::thread::sleep(Duration::from_micros(200));
        drain(&answers, &mut got);
    }
    drain_until(&answers, &mut got, |g| g.last() == Some(&last));
    assert_eq!(got, (1..=last).collect::<Vec<_>>(), "answers");
    let threads = threads.lock().unwrap().clone();
    assert!(
        threads.iter().take(5).all(|(_, t)| *t == me),
        "the waiting samples are handed over by into_listener itself: {:?}",
        &threads[..5]
    );
    assert!(
        threads.iter().skip(5).all(|(_, t)| *t != me),
        "later samples must come on the event loop's thread"
    );
    assert_eq!(
        listener.subscription().received() - taken_before,
        u64::from(last)
    );

    drop(listener);
    let before = calls.load(Ordering::SeqCst);
    for seq in last + 1..last + 50 {
        ask.publish(js(seq)).unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        calls.load(Ordering::SeqCst),
        before,
        "called after the drop"
    );
}

/// A listener's callback that panics (on the DDS event loop's thread) is not called again,
/// and the node's event loop goes on: another subscription of the same node still receives.
#[test]
fn a_panicking_listener_does_not_stop_the_nodes_other_traffic() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;

    let mut a = node("panic_source", &[], 19, DiscoveryRange::Localhost);
    let first = a
        .publisher::<JointState>("/first", qos::SENSOR_STREAM)
        .unwrap();
    let second = a
        .publisher::<JointState>("/second", qos::SENSOR_STREAM)
        .unwrap();
    let mut b = node("panic_sink", &[], 19, DiscoveryRange::Localhost);
    let on_first = b
        .subscription::<JointState>("/first", qos::SENSOR_STREAM)
        .unwrap();
    let on_second = b
        .subscription::<JointState>("/second", qos::SENSOR_STREAM)
        .unwrap();
    connect(&first, &on_first);
    connect(&second, &on_second);

    let calls = Arc::new(AtomicUsize::new(0));
    let listener = on_first.into_listener({
        let calls = calls.clone();
        move |m: JointState, _| {
            calls.fetch_add(1, Ordering::SeqCst);
            assert!(m.position[0] < 3.0, "a callback bug on the third sample");
        }
    });
    for seq in 1..=10 {
        first.publish(js(seq)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let end = Instant::now() + Duration::from_secs(10);
    while !listener.panicked() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(listener.panicked());
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(calls.load(Ordering::SeqCst), 3, "called after its panic");
    // The event loop is alive: the other subscription still gets a fresh stream.
    let mut got = Vec::new();
    for seq in 100..110 {
        second.publish(js(seq)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    drain_until(&on_second, &mut got, |g| g.len() >= 10);
    assert_eq!(got, (100..110).collect::<Vec<_>>());
}

/// Samples a reliable reader has received but not yet taken stay takeable when their
/// writer's node goes away (RustDDS patch 11: they were withheld for good once the reader
/// had processed the writer's departure, so a node's last messages before it exited were
/// lost to a reader that had not taken them in time).
#[test]
fn samples_of_a_writer_that_has_gone_can_still_be_taken() {
    let mut b = node("keeper", &[], 20, DiscoveryRange::Localhost);
    let kept = b
        .subscription::<JointState>("/last_words", qos::SENSOR_STREAM)
        .unwrap();
    {
        let mut a = node("leaver", &[], 20, DiscoveryRange::Localhost);
        let p = a
            .publisher::<JointState>("/last_words", qos::SENSOR_STREAM)
            .unwrap();
        connect(&p, &kept);
        for seq in 1..=5 {
            p.publish(js(seq)).unwrap();
        }
        assert!(p.wait_for_all_acked(Duration::from_secs(5)), "delivered");
        // `a` drops here: its participant says goodbye.
    }
    // Time for the reader's side to process the departure.
    std::thread::sleep(Duration::from_millis(500));
    let mut got = Vec::new();
    drain(&kept, &mut got);
    assert_eq!(got, [1, 2, 3, 4, 5]);
}

/// CPU time (ns) thread `tid` of this process has run (`/proc/self/task/TID/schedstat`).
fn thread_cpu_ns(tid: i64) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/self/task/{tid}/schedstat")).unwrap();
    s.split_whitespace().next().unwrap().parse().unwrap()
}

/// CPU time thread `tid` uses in the next `window`.
fn cpu_in(tid: i64, window: Duration) -> Duration {
    let before = thread_cpu_ns(tid);
    std::thread::sleep(window);
    Duration::from_nanos(thread_cpu_ns(tid) - before)
}

/// `Node::set_event_loop_spin` (RustDDS patch 12): while samples come, the node's event loop
/// polls (it keeps running, yielding) instead of blocking between them, and the samples
/// keep coming in order; once they stop it blocks again after the spin. Without it the loop
/// is idle between samples.
#[test]
fn an_event_loop_told_to_spin_polls_while_samples_come_then_blocks() {
    use std::sync::{Arc, Mutex};

    let AskAndAnswer {
        asker: _asker,
        answerer,
        ask,
        answers,
        asked,
        answer,
    } = AskAndAnswer::connected("spin_", 16);
    // The listener runs on b's event loop thread: it tells which thread that is.
    let tid = Arc::new(Mutex::new(None));
    let _listener = asked.into_listener({
        let tid = tid.clone();
        move |m: JointState, _| {
            // SAFETY: gettid has no preconditions.
            *tid.lock().unwrap() = Some(unsafe { libc::syscall(libc::SYS_gettid) });
            answer.publish(m).unwrap();
        }
    });
    let mut got = Vec::new();
    ask.publish(js(1)).unwrap();
    drain_until(&answers, &mut got, |g| g == [1]);
    let tid = tid.lock().unwrap().expect("the listener ran");
    // Samples every 2 ms for 300 ms, the event loop's CPU time meanwhile.
    let stream = |from: u32, got: &mut Vec<u32>| {
        let before = thread_cpu_ns(tid);
        for seq in from..from + 150 {
            ask.publish(js(seq)).unwrap();
            std::thread::sleep(Duration::from_millis(2));
            drain(&answers, got);
        }
        Duration::from_nanos(thread_cpu_ns(tid) - before)
    };
    let blocking = stream(2, &mut got);

    let spin = Duration::from_millis(100);
    answerer.set_event_loop_spin(spin);
    let spinning = stream(152, &mut got);
    drain_until(&answers, &mut got, |g| g.last() == Some(&301));
    assert_eq!(got, (1..=301).collect::<Vec<_>>(), "answers");
    // The samples stopped: blocked again after the spin. A periodic HEARTBEAT of a's writer
    // (one a second) may start one more spin in the window.
    std::thread::sleep(spin * 3);
    let after = cpu_in(tid, Duration::from_millis(500));
    eprintln!(
        "event loop CPU: {blocking:?} blocking and {spinning:?} spinning in 300 ms of \
         samples; {after:?} in 500 ms after"
    );
    assert!(
        blocking < Duration::from_millis(40),
        "blocking between the samples: {blocking:?} of CPU in 300 ms"
    );
    assert!(
        spinning > Duration::from_millis(90),
        "spinning between the samples: only {spinning:?} of CPU in 300 ms"
    );
    assert!(
        after < spin + spin / 2,
        "after the samples stopped: {after:?} of CPU in 500 ms"
    );
}
