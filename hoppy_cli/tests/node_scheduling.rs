//! Where the nodes' threads run: `hoppy run` puts the simulator and the controller on one
//! CPU (`--cpu auto`), as `batch` in lockstep and at nice -20 in realtime (where permitted),
//! through the nodes' `cpu_affinity`, `scheduling_policy` and `nice` parameters; every thread
//! of each node follows, RustDDS's included. Bad values stop a node with an error that names
//! them.
//!
//! DDS traffic stays in a private network namespace (`scripts/netns`).

use std::process::Stdio;
use std::time::{Duration, Instant};

use hoppy_test_support::{netns_command, stat_fields, wait_for_descendant, KillOnDrop};

/// `SCHED_BATCH` in `/proc/<pid>/task/<tid>/stat`'s policy field.
const SCHED_BATCH: u32 = 3;
/// `SCHED_FIFO` there.
const SCHED_FIFO: u32 = 1;

/// A thread's name, CPUs allowed (as `/proc` lists them: `1`, `0-1`), scheduling policy and
/// nice value.
type Thread = (String, String, u32, i32);

/// Every thread of `pid`.
fn threads(pid: u32) -> Vec<Thread> {
    let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    dir.filter_map(|e| {
        let task = e.ok()?.path();
        let status = std::fs::read_to_string(task.join("status")).ok()?;
        let field = |key: &str| {
            status
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .map(|v| v.trim().to_string())
        };
        let stat = std::fs::read_to_string(task.join("stat")).ok()?;
        // Policy is field 41 of proc(5), nice field 19, and this list starts at 3.
        let policy = stat_fields(&stat)?.nth(41 - 3)?.parse().ok()?;
        let nice = stat_fields(&stat)?.nth(19 - 3)?.parse().ok()?;
        Some((field("Name:")?, field("Cpus_allowed_list:")?, policy, nice))
    })
    .collect()
}

/// Waits until every thread of `pid`, RustDDS's among them, satisfies `ok`; the last view
/// of the threads otherwise.
fn settled(pid: u32, ok: impl Fn(&Thread) -> bool) -> Result<Vec<Thread>, Vec<Thread>> {
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        let t = threads(pid);
        if t.iter().any(|(name, ..)| name.starts_with("RustDDS")) && t.iter().all(&ok) {
            return Ok(t);
        }
        if Instant::now() > deadline {
            return Err(t);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The controller node's binary, beside `hoppy`.
fn controller_exe() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_BIN_EXE_hoppy")).with_file_name("hoppy_controller_node")
}

/// `hoppy run` with `args` on its own DDS domain (the tests run in parallel, in one network
/// namespace under `scripts/test`); bounded runs, so that nodes orphaned by a failed test end
/// too.
fn start_run(domain: u32, args: &[&str]) -> KillOnDrop {
    KillOnDrop(
        netns_command(env!("CARGO_BIN_EXE_hoppy"))
            .env("ROS_DOMAIN_ID", domain.to_string())
            .arg("run")
            .args(args)
            .args(["--timeout", "120"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("hoppy run"),
    )
}

#[test]
fn hoppy_run_puts_both_nodes_on_one_cpu_and_batches_lockstep() {
    let mut run = start_run(71, &["--duration", "60"]);
    let root = run.0.id();
    let start = Duration::from_secs(20);
    let sim = wait_for_descendant(root, "hoppy_sim_node", start);
    let ctrl = wait_for_descendant(root, "hoppy_controller_node", start);
    let one_cpu_batch = |(_, cpus, policy, nice): &Thread| {
        !cpus.contains([',', '-']) && *policy == SCHED_BATCH && *nice == 0
    };
    let sim_threads = settled(sim, one_cpu_batch).unwrap_or_else(|t| panic!("sim: {t:?}"));
    let ctrl_threads = settled(ctrl, one_cpu_batch).unwrap_or_else(|t| panic!("ctrl: {t:?}"));
    let cpu = &sim_threads[0].1;
    assert!(
        sim_threads.iter().chain(&ctrl_threads).all(|t| &t.1 == cpu),
        "not all on CPU {cpu}: {sim_threads:?} {ctrl_threads:?}"
    );
    assert!(run.0.wait().expect("hoppy run").success());
}

#[test]
fn realtime_keeps_the_default_policy_at_the_highest_nice_permitted_and_cpu_none_leaves_the_cpus_alone(
) {
    let allowed = hoppy_ros::scheduling::allowed_cpus().expect("affinity");
    // `hoppy run` runs in the same namespace as this test, with the same privileges.
    let expected_nice = if hoppy_ros::scheduling::may_set_nice(-20) {
        -20
    } else {
        0
    };
    let mut run = start_run(72, &["--stepping", "realtime", "--duration", "5"]);
    let sim = wait_for_descendant(run.0.id(), "hoppy_sim_node", Duration::from_secs(20));
    let ctrl = wait_for_descendant(run.0.id(), "hoppy_controller_node", Duration::from_secs(20));
    let pinned_default = |(_, cpus, policy, nice): &Thread| {
        (allowed.len() < 2 || !cpus.contains([',', '-'])) && *policy == 0 && *nice == expected_nice
    };
    settled(sim, pinned_default).unwrap_or_else(|t| panic!("realtime sim: {t:?}"));
    settled(ctrl, pinned_default).unwrap_or_else(|t| panic!("realtime ctrl: {t:?}"));
    assert!(run.0.wait().expect("hoppy run").success());

    let mut run = start_run(73, &["--cpu", "none", "--duration", "60"]);
    let ctrl = wait_for_descendant(run.0.id(), "hoppy_controller_node", Duration::from_secs(20));
    // Unpinned: the whole allowed set. Wait for the RustDDS threads, then judge every one.
    let t = settled(ctrl, |_| true).unwrap_or_else(|t| panic!("ctrl: {t:?}"));
    let full = threads(std::process::id())[0].1.clone();
    assert!(
        t.iter()
            .all(|(_, cpus, policy, nice)| *cpus == full && *policy == 0 && *nice == 0),
        "{t:?}"
    );
    assert!(run.0.wait().expect("hoppy run").success());
}

#[test]
fn bad_cpu_or_policy_values_stop_the_node_naming_them() {
    let ctrl = controller_exe();
    for (param, expect) in [
        ("cpu_affinity:=[4096]", "CPU 4096"),
        ("cpu_affinity:=[-1]", "CPU -1"),
        ("scheduling_policy:=rr", "other, batch, fifo"),
        ("scheduling_policy:=fifo:100", "1 to 99"),
        ("nice:=-21", "-20"),
        ("nice:=20", "19"),
    ] {
        let out = netns_command(&ctrl)
            .env("ROS_DOMAIN_ID", "74")
            .args(["--ros-args", "-p", param])
            .output()
            .expect("hoppy_controller_node");
        let err = String::from_utf8_lossy(&out.stderr);
        let name = param.split(':').next().unwrap_or_default();
        assert!(!out.status.success(), "{param} accepted");
        assert!(err.contains(name) && err.contains(expect), "{param}: {err}");
    }
    let out = netns_command(env!("CARGO_BIN_EXE_hoppy"))
        .env("ROS_DOMAIN_ID", "74")
        .args(["run", "--cpu", "4096"])
        .output()
        .expect("hoppy run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--cpu 4096"), "{err}");
}

#[test]
fn a_nice_value_the_node_may_not_set_stops_it_saying_what_would_allow_it() {
    if let Some(err) = refused_in_a_user_namespace("nice:=-5", libc::RLIMIT_NICE, 25, 75) {
        assert!(
            err.contains("nice value -5") && err.contains("ulimit -e") && err.contains("25"),
            "{err}"
        );
    }
}

/// Starts the controller with `param` in a user namespace of its own, where root's
/// `CAP_SYS_NICE` does not reach, so only the `resource` limit could permit it: checks that
/// it stops, and returns what it said. None (with a note) where that limit is `needed` or more,
/// so that there is nothing to refuse.
fn refused_in_a_user_namespace(
    param: &str,
    resource: libc::__rlimit_resource_t,
    needed: libc::rlim_t,
    domain: u32,
) -> Option<String> {
    let ctrl = controller_exe();
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: the pointer is to `limit`, which lives for the call.
    assert_eq!(unsafe { libc::getrlimit(resource, &mut limit) }, 0);
    if limit.rlim_cur >= needed {
        eprintln!(
            "the limit {} permits {param} anywhere: nothing to refuse",
            limit.rlim_cur
        );
        return None;
    }
    let out = netns_command("unshare")
        .env("ROS_DOMAIN_ID", domain.to_string())
        .args(["-r", "--"])
        .arg(&ctrl)
        .args(["--ros-args", "-p", param])
        .output()
        .expect("unshare -r hoppy_controller_node");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{param} accepted: {err}");
    Some(err)
}

#[test]
fn fifo_puts_every_thread_of_a_node_under_sched_fifo_or_says_what_would_allow_it() {
    let ctrl = controller_exe();
    let fifo = hoppy_ros::scheduling::Policy::Fifo(7);
    if hoppy_ros::scheduling::may_set_policy(fifo) {
        // The controller waits for joint states that never come: it blocks, never polls.
        let mut node = KillOnDrop(
            netns_command(&ctrl)
                .env("ROS_DOMAIN_ID", "76")
                .args(["--ros-args", "-p", "scheduling_policy:=fifo:7"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("hoppy_controller_node"),
        );
        // `scripts/netns`, where it wraps the node, execs into it: the child becomes the node.
        let pid = node.0.id();
        let deadline = Instant::now() + Duration::from_secs(20);
        while !std::fs::read_to_string(format!("/proc/{pid}/comm"))
            .is_ok_and(|c| c.starts_with("hoppy_controlle"))
        {
            assert!(Instant::now() < deadline, "the controller did not start");
            std::thread::sleep(Duration::from_millis(20));
        }
        settled(pid, |(_, _, policy, _)| *policy == SCHED_FIFO)
            .unwrap_or_else(|t| panic!("not all SCHED_FIFO: {t:?}"));
        let _ = node.0.kill();
    } else {
        eprintln!("SCHED_FIFO not permitted here: checking the refusal");
    }
    if let Some(err) =
        refused_in_a_user_namespace("scheduling_policy:=fifo:7", libc::RLIMIT_RTPRIO, 7, 76)
    {
        assert!(
            err.contains("SCHED_FIFO priority 7") && err.contains("ulimit -r"),
            "{err}"
        );
    }
}
