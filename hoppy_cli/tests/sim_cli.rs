//! `hoppy sim` at the process boundary (in process, no DDS): what it tells of a robot that fell.

use std::process::Command;

fn sim(extra: &[&str]) -> (serde_json::Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hoppy"))
        .args([
            "sim",
            "--controller",
            "hopping",
            "--hops",
            "10",
            "--format",
            "json",
        ])
        .args(extra)
        .output()
        .expect("hoppy sim runs");
    assert!(out.status.success(), "{out:?}");
    let doc = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    (doc, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_robot_pushed_through_the_floor_is_reported() {
    // Hopping: the hip stays well above the floor, no warning.
    let (doc, err) = sim(&[]);
    let lowest = doc["summary"]["lowest_hip_height_m"]
        .as_f64()
        .expect("a number");
    assert!(lowest > 0.1, "{lowest}");
    assert!(!err.contains("below the floor"), "{err}");
    // 100 N down on the hip for 0.2 s folds the leg: reference mode's toe-only contact lets
    // the hip sink through the floor, which the summary and a warning say.
    let push = ["--kick", "1.0:0,0,-100:0.2"];
    let (doc, err) = sim(&push);
    let lowest = doc["summary"]["lowest_hip_height_m"]
        .as_f64()
        .expect("a number");
    assert!(lowest < 0.0, "{lowest}");
    assert!(
        err.contains(&format!("went {:.3} m below the floor", -lowest)),
        "{err}"
    );
    // Physical mode: the hip housing (2.5 cm below the hip axis) lands on the floor.
    let (doc, err) = sim(&[&push[..], &["--mode", "physical"]].concat());
    let lowest = doc["summary"]["lowest_hip_height_m"]
        .as_f64()
        .expect("a number");
    assert!(lowest > 0.005 && lowest < 0.025, "{lowest}");
    assert!(!err.contains("below the floor"), "{err}");
}
