//! Running plans with the fake node: the argv each process really receives, prefixed
//! output, stop-on-exit, signal forwarding and escalation, exit status reporting.

mod common;

use std::path::Path;

use hoppy_test_support::TempDir;
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::*;
use hoppy_launch::signals::{SIGINT, SIGKILL, SIGTERM};
use hoppy_launch::{
    plan, run, Capture, ExitPolicy, ExitState, Plan, RunOptions, StopHandle, StopReason, Stream,
};

fn opts(capture: &Arc<Capture>) -> RunOptions {
    RunOptions {
        console: capture.clone(),
        poll_interval: Duration::from_millis(5),
        ..RunOptions::default()
    }
}

/// Plans `xml` (written to a scratch file) with extra arguments; the scratch directory (with
/// the parameter files the plan refers to) lives as long as the returned guard.
fn plan_of(tag: &str, xml: &str, args: &[(&str, &str)]) -> (Plan, TempDir) {
    let dir_guard = scratch(tag);
    let dir = dir_guard.path();
    let f = dir.join("t.launch.xml");
    std::fs::write(&f, xml).unwrap();
    let p = plan(&f, &options(&dir.join("params"), args)).unwrap();
    (p, dir_guard)
}

/// Waits until every process printed `ready` (or the timeout).
fn wait_ready(c: &Capture, n: usize) {
    let t0 = Instant::now();
    while c
        .stream(Stream::Stdout)
        .iter()
        .filter(|l| l.ends_with("] ready"))
        .count()
        < n
    {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "processes did not start: {:?}",
            c.lines()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn lines_of(c: &Capture, label: &str) -> Vec<String> {
    let prefix = format!("[{label}] ");
    c.stream(Stream::Stdout)
        .iter()
        .filter_map(|l| l.strip_prefix(&prefix).map(str::to_string))
        .collect()
}

#[test]
fn processes_receive_exactly_the_planned_argv_and_env() {
    let dir_guard = scratch("real_argv");
    let dir = dir_guard.path();
    let p = plan(Path::new("nodes.launch.xml"), &options(dir, &[])).unwrap();
    let c = Arc::new(Capture::default());
    let o = opts(&c);
    let stop = o.stop.clone();
    let handle = std::thread::spawn({
        let p = p.clone();
        move || run(&p, &o).unwrap()
    });
    wait_ready(&c, 2);
    // Parameter files exist while the processes run.
    for f in &p.files {
        assert_eq!(std::fs::read_to_string(&f.path).unwrap(), f.contents);
    }
    stop.request(SIGINT);
    let report = handle.join().unwrap();
    for proc_ in &p.processes {
        let got: Vec<String> = lines_of(&c, &proc_.label)
            .into_iter()
            .filter_map(|l| l.strip_prefix("arg: ").map(str::to_string))
            .collect();
        assert_eq!(got, proc_.argv[1..], "{}", proc_.label);
    }
    assert!(lines_of(&c, "fake_node-1").contains(&"env FAKE_MARK=x y".to_string()));
    assert!(lines_of(&c, "fake_node-2").contains(&"env FAKE_MARK=unset".to_string()));
    // stderr is prefixed too, on stderr.
    assert!(c
        .stream(Stream::Stderr)
        .iter()
        .any(|l| l.starts_with("[fake_node-2] stderr line of ")));
    assert!(report.success(), "{report:?}");
    assert_eq!(report.reason, StopReason::Requested(SIGINT));
    // Generated files are removed afterwards.
    assert!(p.files.iter().all(|f| !f.path.exists()));
}

#[test]
fn stop_request_is_forwarded_once_as_sigint() {
    let (p, _dir) = plan_of(
        "fwd",
        "<launch><executable cmd=\"fake_node one\" name=\"a\" output=\"screen\"/>\
         <executable cmd=\"fake_node two\" name=\"b\" output=\"screen\"/></launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let o = opts(&c);
    let stop = o.stop.clone();
    let h = std::thread::spawn(move || run(&p, &o).unwrap());
    wait_ready(&c, 2);
    stop.request(SIGINT);
    let r = h.join().unwrap();
    for o in &r.outcomes {
        assert_eq!(o.signals_sent, [SIGINT], "{o:?}");
        assert_eq!(o.exit, Some(ExitState::Code(0)));
        assert!(!o.failed);
    }
    for label in ["a-1", "b-2"] {
        let got = lines_of(&c, label);
        assert_eq!(
            got.iter().filter(|l| *l == "got INT").count(),
            1,
            "{label}: {got:?}"
        );
    }
}

#[test]
fn sigterm_request_is_forwarded_as_sigterm() {
    let (p, _dir) = plan_of(
        "term",
        "<launch><executable cmd=\"fake_node\" name=\"a\" output=\"screen\"/></launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let o = opts(&c);
    let stop = o.stop.clone();
    let h = std::thread::spawn(move || run(&p, &o).unwrap());
    wait_ready(&c, 1);
    stop.request(SIGTERM);
    let r = h.join().unwrap();
    assert_eq!(r.outcomes[0].signals_sent, [SIGTERM]);
    assert!(lines_of(&c, "a-1").contains(&"got TERM".to_string()));
    assert!(r.success());
}

#[test]
fn one_death_stops_the_others_and_fails_the_launch() {
    let (p, _dir) = plan_of(
        "death",
        "<launch>\
           <executable cmd=\"fake_node\" name=\"survivor\" output=\"screen\"/>\
           <executable cmd=\"fake_node\" name=\"dier\" output=\"screen\">\
             <env name=\"FAKE_EXIT\" value=\"3\"/><env name=\"FAKE_AFTER\" value=\"0.3\"/>\
           </executable>\
         </launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let r = run(&p, &opts(&c)).unwrap();
    assert_eq!(
        r.reason,
        StopReason::ProcessExited {
            label: "dier-2".into(),
            exit: ExitState::Code(3)
        }
    );
    assert!(!r.success());
    let failures: Vec<&str> = r.failures().iter().map(|o| o.label.as_str()).collect();
    assert_eq!(failures, ["dier-2"]);
    assert_eq!(r.outcomes[0].signals_sent, [SIGINT]);
    assert_eq!(r.outcomes[1].signals_sent, Vec::<i32>::new());
    assert!(lines_of(&c, "survivor-1").contains(&"got INT".to_string()));
    let err = c.stream(Stream::Stderr);
    assert!(
        err.iter()
            .any(|l| l.contains("[dier-2]: process has died") && l.contains("exit code 3")),
        "{err:?}"
    );
}

#[test]
fn clean_exit_also_stops_the_launch_successfully() {
    let (p, _dir) = plan_of(
        "clean",
        "<launch>\
           <executable cmd=\"fake_node\" name=\"server\" output=\"screen\"/>\
           <executable cmd=\"fake_node\" name=\"job\" output=\"screen\"><env name=\"FAKE_EXIT\" value=\"0\"/></executable>\
         </launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let r = run(&p, &opts(&c)).unwrap();
    assert!(
        matches!(r.reason, StopReason::ProcessExited { ref label, exit: ExitState::Code(0) } if label == "job-2")
    );
    assert!(r.success(), "{r:?}");
    assert_eq!(r.outcomes[0].signals_sent, [SIGINT]);
}

#[test]
fn ros_launch_policy_keeps_others_unless_on_exit_shutdown() {
    let xml = "<launch>\
           <executable cmd=\"fake_node\" name=\"short\" output=\"screen\"><env name=\"FAKE_EXIT\" value=\"0\"/><env name=\"FAKE_AFTER\" value=\"0.1\"/></executable>\
           <executable cmd=\"fake_node\" name=\"long\" output=\"screen\" on_exit=\"shutdown\"><env name=\"FAKE_EXIT\" value=\"0\"/><env name=\"FAKE_AFTER\" value=\"0.6\"/></executable>\
           <executable cmd=\"fake_node\" name=\"server\" output=\"screen\"/>\
         </launch>";
    let (p, _dir) = plan_of("rospolicy", xml, &[]);
    let c = Arc::new(Capture::default());
    let mut o = opts(&c);
    o.policy = ExitPolicy::RosLaunch;
    let r = run(&p, &o).unwrap();
    // `short` ending did not stop anything; `long` (on_exit=shutdown) did.
    assert!(
        matches!(r.reason, StopReason::ProcessExited { ref label, .. } if label == "long-2"),
        "{r:?}"
    );
    assert_eq!(r.outcomes[0].signals_sent, Vec::<i32>::new());
    assert_eq!(r.outcomes[2].signals_sent, [SIGINT]);
    assert!(r.success());
}

#[test]
fn escalation_to_sigterm_and_sigkill() {
    let (p, _dir) = plan_of(
        "escalate",
        "<launch>\
           <executable cmd=\"fake_node\" name=\"stubborn\" output=\"screen\" sigterm_timeout=\"0.2\" sigkill_timeout=\"0.2\">\
             <env name=\"FAKE_INT\" value=\"ignore\"/>\
           </executable>\
           <executable cmd=\"fake_node\" name=\"deaf\" output=\"screen\" sigterm_timeout=\"0.2\" sigkill_timeout=\"0.2\">\
             <env name=\"FAKE_INT\" value=\"ignore\"/><env name=\"FAKE_TERM\" value=\"ignore\"/>\
           </executable>\
         </launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let o = opts(&c);
    let stop = o.stop.clone();
    let h = std::thread::spawn(move || run(&p, &o).unwrap());
    wait_ready(&c, 2);
    let t0 = Instant::now();
    stop.request(SIGINT);
    let r = h.join().unwrap();
    let took = t0.elapsed();
    assert_eq!(r.outcomes[0].signals_sent, [SIGINT, SIGTERM]);
    assert!(lines_of(&c, "stubborn-1").contains(&"got TERM".to_string()));
    assert!(!r.outcomes[0].failed);
    assert_eq!(r.outcomes[1].signals_sent, [SIGINT, SIGTERM, SIGKILL]);
    assert_eq!(r.outcomes[1].exit, Some(ExitState::Signal(SIGKILL)));
    assert!(r.outcomes[1].failed, "needing SIGKILL is a failure");
    assert!(took >= Duration::from_millis(400), "{took:?}");
}

#[test]
fn second_request_escalates_immediately() {
    let (p, _dir) = plan_of(
        "again",
        "<launch><executable cmd=\"fake_node\" name=\"x\" output=\"screen\"><env name=\"FAKE_INT\" value=\"ignore\"/></executable></launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let o = opts(&c);
    let stop = o.stop.clone();
    let h = std::thread::spawn(move || run(&p, &o).unwrap());
    wait_ready(&c, 1);
    let t0 = Instant::now();
    stop.request(SIGINT);
    std::thread::sleep(Duration::from_millis(100));
    stop.request(SIGINT);
    let r = h.join().unwrap();
    assert_eq!(r.outcomes[0].signals_sent, [SIGINT, SIGTERM]);
    assert!(
        t0.elapsed() < Duration::from_secs(4),
        "did not wait for the 5 s sigterm_timeout"
    );
}

#[test]
fn exit_code_after_sigint_counts_as_failure_unless_128_plus_signal() {
    for (code, failed) in [("130", false), ("1", true)] {
        let (p, _dir) = plan_of(
            "intexit",
            &format!(
                "<launch><executable cmd=\"fake_node\" name=\"x\" output=\"screen\"><env name=\"FAKE_INT_EXIT\" value=\"{code}\"/></executable></launch>"
            ),
            &[],
        );
        let c = Arc::new(Capture::default());
        let o = opts(&c);
        let stop = o.stop.clone();
        let h = std::thread::spawn(move || run(&p, &o).unwrap());
        wait_ready(&c, 1);
        stop.request(SIGINT);
        let r = h.join().unwrap();
        assert_eq!(r.outcomes[0].failed, failed, "exit {code}: {r:?}");
    }
}

#[test]
fn spawn_failure_stops_what_started() {
    let dir_guard = scratch("spawnfail");
    let dir = dir_guard.path();
    let f = dir.join("t.launch.xml");
    let not_exec = dir.join("not_executable");
    std::fs::write(&not_exec, "plain file").unwrap();
    std::fs::write(
        &f,
        format!(
            "<launch><executable cmd=\"fake_node\" name=\"ok\" output=\"screen\"/>\
             <executable cmd=\"{}\" name=\"broken\"/>\
             <executable cmd=\"fake_node\" name=\"never\"/></launch>",
            not_exec.display()
        ),
    )
    .unwrap();
    let mut o = options(dir, &[]);
    o.require_executables = false;
    let p = plan(&f, &o).unwrap();
    let c = Arc::new(Capture::default());
    let r = run(&p, &opts(&c)).unwrap();
    assert!(matches!(r.reason, StopReason::SpawnFailed { ref label, .. } if label == "broken-2"));
    assert!(r.outcomes[1].failed && r.outcomes[1].pid.is_none());
    assert!(r.outcomes[2].pid.is_none() && !r.outcomes[2].failed);
    assert_eq!(r.outcomes[0].signals_sent, [SIGINT]);
    assert!(!r.success());
}

#[test]
fn log_output_goes_to_a_file_and_stderr_still_to_screen() {
    let (p, _dir) = plan_of(
        "logout",
        "<launch><executable cmd=\"fake_node logged\" name=\"l\" output=\"log\"><env name=\"FAKE_EXIT\" value=\"0\"/></executable></launch>",
        &[],
    );
    let c = Arc::new(Capture::default());
    let logs_guard = scratch("logs");
    let logs = logs_guard.path();
    let mut o = opts(&c);
    o.log_dir = Some(logs.to_path_buf());
    let r = run(&p, &o).unwrap();
    assert!(r.success());
    assert!(
        lines_of(&c, "l-1").is_empty(),
        "stdout must not reach the screen"
    );
    assert!(c
        .stream(Stream::Stderr)
        .iter()
        .any(|l| l.starts_with("[l-1] stderr line")));
    let log = std::fs::read_to_string(logs.join("l-1.log")).unwrap();
    assert!(
        log.contains("arg: logged") && log.contains("stderr line"),
        "{log}"
    );
}

#[test]
fn stop_handle_is_shareable() {
    let s = StopHandle::new();
    let t = s.clone();
    std::thread::spawn(move || t.request(SIGINT))
        .join()
        .unwrap();
    assert_eq!(s.requests(), 1);
}
