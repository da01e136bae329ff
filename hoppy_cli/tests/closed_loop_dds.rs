//! The closed loop over real DDS (`hoppy run`: simulator and controller as two processes) against
//! the same controller run in-process (`hoppy sim --controller hopping`): in lockstep the hop
//! tables must be identical, digit for digit.
//!
//! DDS traffic stays in a private network namespace: outside one, the commands run through
//! `scripts/netns`.

use hoppy_test_support::netns_command;

fn hoppy(args: &[&str]) -> String {
    let out = netns_command(env!("CARGO_BIN_EXE_hoppy"))
        .args(args)
        .output()
        .expect("running hoppy");
    assert!(
        out.status.success(),
        "hoppy {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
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

#[test]
fn lockstep_over_dds_matches_the_in_process_loop() {
    let over_dds = hoppy(&["run", "--hops", "6", "--format", "csv", "--timeout", "120"]);
    let in_process = hoppy(&[
        "sim",
        "--controller",
        "hopping",
        "--hops",
        "6",
        "--format",
        "csv",
    ]);
    assert_eq!(over_dds, in_process);
    let table = rows(&over_dds);
    assert_eq!(table.len(), 6, "{over_dds}");
    for r in &table {
        // A real gait: stance of tens of ms, a normal force well above the body's weight share.
        assert!(r[3] > 0.05 && r[3] < 0.5, "stance {r:?}");
        assert!(r[7] > 15.0, "peak force {r:?}");
    }
}
