//! The closed loop over real DDS (`hoppy run`: simulator and controller as two processes) against
//! the same controller run in-process (`hoppy sim --controller hopping`): in lockstep the hop
//! tables must be identical, digit for digit.
//!
//! DDS traffic stays in a private network namespace: outside one, the commands run through
//! `scripts/netns`.

use hoppy_test_support::{in_process_hop_table, netns_command, stdout_of};

/// Runs `hoppy` on ROS domain `domain`. The tests of this file run at the same time, in one
/// network namespace when the suite runs inside one: each on its own domain, or one run's
/// controller would answer the other's simulator.
fn hoppy(domain: u32, args: &[&str]) -> String {
    stdout_of(
        netns_command(env!("CARGO_BIN_EXE_hoppy"))
            .env("ROS_DOMAIN_ID", domain.to_string())
            .args(args),
        &format!("hoppy {args:?}"),
    )
}

fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// Six hops in `format`: over DDS in lockstep (`hoppy run`), and in process (`hoppy sim`).
fn six_hops(domain: u32, format: &str) -> (String, String) {
    let over_dds = hoppy(
        domain,
        &["run", "--hops", "6", "--format", format, "--timeout", "120"],
    );
    let in_process = in_process_hop_table(env!("CARGO_BIN_EXE_hoppy"), 6, format);
    (over_dds, in_process)
}

#[test]
fn lockstep_over_dds_matches_the_in_process_loop() {
    let (over_dds, in_process) = six_hops(11, "csv");
    assert_eq!(over_dds, in_process);
    let table = rows(&over_dds);
    assert_eq!(table.len(), 6, "{over_dds}");
    for r in &table {
        // A real gait: stance of tens of ms, a normal force well above the body's weight share.
        assert!(r[3] > 0.05 && r[3] < 0.5, "stance {r:?}");
        assert!(r[7] > 15.0, "peak force {r:?}");
    }
}

#[test]
fn over_dds_the_lowest_hip_height_is_the_in_process_one() {
    let lowest = |json: &str| -> f64 {
        let doc: serde_json::Value = serde_json::from_str(json).expect("JSON summary");
        doc["summary"]["lowest_hip_height_m"]
            .as_f64()
            .unwrap_or_else(|| panic!("no lowest hip height in {doc}"))
    };
    let (over_dds, in_process) = six_hops(13, "json");
    let (over_dds, in_process) = (lowest(&over_dds), lowest(&in_process));
    // The simulator's /diagnostics give it to 1e-9 m.
    assert!(
        (over_dds - in_process).abs() < 2e-9,
        "{over_dds} over DDS, {in_process} in process"
    );
    assert!(over_dds > 0.1, "{over_dds}");
}

/// Steady speed (second half of the hops, from the simulator's `/hop_summary`) of a 10 s
/// `hoppy run` from rest, with its hop count; asserts that no step went without its command.
fn steady_speed_over_dds(mode: &str, v: f64, extra: &[&str]) -> (f64, u64) {
    let speed = v.to_string();
    let mut args = vec![
        "run",
        "--duration",
        "10",
        "--speed",
        &speed,
        "--mode",
        mode,
        "--format",
        "json",
        "--timeout",
        "120",
    ];
    args.extend_from_slice(extra);
    let doc: serde_json::Value = serde_json::from_str(&hoppy(12, &args)).expect("json");
    let s = &doc["summary"];
    let missed = s["closed_loop"]["steps_without_their_command"].as_u64();
    assert_eq!(missed, Some(0), "{mode} at {v} m/s: {s}");
    (
        s["steady_speed_mps"].as_f64().unwrap_or(f64::NAN),
        s["hops_completed"].as_u64().unwrap_or(0),
    )
}

/// The tracking test over DDS: from rest, 0.6 and 1.0 m/s in both fidelity modes within 10 %
/// with the defaults, and 1.4 m/s within 10 % with the fast-running parameter file
/// (`hoppy_controller_node/config/high_speed.yaml`; the defaults saturate at about 1.07).
#[test]
fn over_dds_it_tracks_commanded_speeds_in_both_modes() {
    for mode in ["reference", "physical"] {
        for v in [0.6, 1.0] {
            let (steady, hops) = steady_speed_over_dds(mode, v, &[]);
            assert!(hops >= 30, "{mode} at {v} m/s: only {hops} hops");
            assert!(
                ((steady - v) / v).abs() < 0.10,
                "{mode} at {v} m/s: steady speed {steady:.3} m/s over {hops} hops"
            );
        }
        let file = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../hoppy_controller_node/config/high_speed.yaml"
        );
        let (steady, hops) = steady_speed_over_dds(mode, 1.4, &["--controller-params-file", file]);
        assert!(
            ((steady - 1.4) / 1.4).abs() < 0.10,
            "{mode} at 1.4 m/s, high-speed parameters: {steady:.3} m/s over {hops} hops"
        );
    }
}

/// Realtime holds the robot at its start pose until the controller's first command, so a
/// realtime run starts as the lockstep one does, whatever the discovery took. Before, the
/// unpowered robot had landed by the time the controller ran (first touchdown 48.2 ms against
/// 36.7 ms, a stance of 0.14 s against 0.09 s).
#[test]
fn a_realtime_run_starts_as_a_lockstep_one() {
    let first_hop = |stepping: &str| -> Vec<f64> {
        let csv = hoppy(
            14,
            &[
                "run",
                "--hops",
                "2",
                "--stepping",
                stepping,
                "--format",
                "csv",
                "--timeout",
                "120",
            ],
        );
        rows(&csv).into_iter().next().expect("a first hop")
    };
    let lockstep = first_hop("lockstep");
    let realtime = first_hop("realtime");
    // Late commands on a loaded machine may move it a little; an unpowered start by 11 ms.
    assert!(
        (realtime[1] - lockstep[1]).abs() < 0.003,
        "first touchdown {} s in realtime, {} s in lockstep",
        realtime[1],
        lockstep[1]
    );
    assert!(
        (realtime[3] - lockstep[3]).abs() < 0.02,
        "first stance {} s in realtime, {} s in lockstep",
        realtime[3],
        lockstep[3]
    );
}

/// Without a controller: by default the realtime simulator waits (its 0.2 s run does not end);
/// with `wait_for_first_command:=false` the world runs from the start and the run ends.
#[test]
fn without_a_controller_a_realtime_simulator_waits_unless_told_not_to() {
    let sim = std::path::Path::new(env!("CARGO_BIN_EXE_hoppy")).with_file_name("hoppy_sim_node");
    let start = |extra: &[&str]| {
        let mut c = netns_command(&sim);
        c.env("ROS_DOMAIN_ID", "15")
            .args([
                "--ros-args",
                "-p",
                "stepping:=realtime",
                "-p",
                "duration:=0.2",
            ])
            .args(extra.iter().flat_map(|p| ["-p", p]))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        hoppy_test_support::KillOnDrop(c.spawn().expect("hoppy_sim_node starts"))
    };
    let ended_within = |child: &mut hoppy_test_support::KillOnDrop, secs: f64| {
        let t0 = std::time::Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            if let Some(status) = child.0.try_wait().expect("try_wait") {
                return Some(status);
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        None
    };
    let mut free = start(&["wait_for_first_command:=false"]);
    let status = ended_within(&mut free, 30.0).expect("a 0.2 s run without waiting ends");
    assert!(status.success(), "{status}");
    let mut held = start(&[]);
    assert!(
        ended_within(&mut held, 2.0).is_none(),
        "the simulator ran 0.2 s without a command"
    );
}
