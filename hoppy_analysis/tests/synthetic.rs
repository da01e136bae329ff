//! The analysis of synthetic bags whose hops, speeds and energies are known exactly.

use std::path::PathBuf;

use hoppy_analysis::{analyze, AnalysisError, SyntheticGait, CSV_HEADER};
use hoppy_description::{Actuator, HoppyModel, Q};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hoppy_analysis_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn check_gait(gait: &SyntheticGait, name: &str) {
    let model = HoppyModel::packaged().unwrap();
    let dir = tmp(name);
    gait.write_bag(&dir, &model).unwrap();
    let report = analyze(&dir).unwrap();
    let hops = &report.hops;
    assert_eq!(hops.len() as u64, gait.hop_count(), "{name}");
    assert_eq!(hops.len(), 20);
    let radius = model.boom_radius();
    let mg = model.chain().total_mass() * 9.81;
    let expected_apex = model
        .hip_position(&Q::new(0.0, -gait.pitch_amplitude, 0.0, 0.0))
        .z;
    let start_height = model.hip_position(&Q::new(0.0, 0.0, 0.0, 0.0)).z;
    // The boom pitch is 0 in stance and lifts the hip in flight: the stance height is lowest.
    assert!(
        close(report.summary.lowest_hip_height_m, start_height, 1e-12),
        "{name}: lowest hip {} vs {start_height}",
        report.summary.lowest_hip_height_m
    );
    for (n, h) in hops.iter().enumerate() {
        let (td, lo) = gait.hop_ms(n as u64);
        assert_eq!(h.hop as usize, n + 1);
        assert!(
            close(h.touchdown_s, td as f64 * 1e-3, 1e-9),
            "{name} hop {n}: {}",
            h.touchdown_s
        );
        assert!(
            close(h.liftoff_s, lo as f64 * 1e-3, 1e-9),
            "{name} hop {n}: {}",
            h.liftoff_s
        );
        assert!(close(h.stance_s, (lo - td) as f64 * 1e-3, 1e-9));
        assert!(close(h.liftoff_speed_mps, gait.speed_mps, 1e-9));
        assert!(close(h.touchdown_speed_mps, gait.speed_mps, 1e-9));
        // Half-sine force sampled at 1 ms: the peak sample is within 0.1 % of the peak.
        assert!(h.peak_grf_z_n <= gait.peak_force_n && h.peak_grf_z_n > 0.999 * gait.peak_force_n);
        // Apex of the flight before touchdown: mid-flight pitch -A (sampled at 1 ms).
        assert!(
            close(h.apex_hip_height_m, expected_apex, 2e-5),
            "{} vs {expected_apex}",
            h.apex_hip_height_m
        );
        assert!(h.apex_hip_height_m > start_height + 0.05);
        assert!(close(h.commanded_fx_n, 10.0 + n as f64, 1e-12));
        if n + 1 < hops.len() {
            let cycle = gait.period_ms as f64 * 1e-3;
            assert!(close(h.cycle_s, cycle, 1e-9));
            assert!(close(h.speed_mps, gait.speed_mps, 1e-9));
            for (j, a) in [Actuator::Hip, Actuator::Knee].into_iter().enumerate() {
                let m = model.motor(a);
                let w = gait.leg_speeds[j];
                let v = gait.volts[j];
                let current = (v - m.back_emf_constant * m.gear_ratio * w) / m.winding_resistance;
                let elec = [h.elec_energy_hip_j, h.elec_energy_knee_j][j];
                let work = [h.mech_work_hip_j, h.mech_work_knee_j][j];
                assert!(
                    close(elec, v * current * cycle, 1e-9),
                    "{elec} vs {}",
                    v * current * cycle
                );
                assert!(close(work, gait.efforts[j] * w * cycle, 1e-12));
            }
            let d = gait.speed_mps * cycle;
            assert!(close(h.cot, h.electrical_energy_j() / (mg * d), 1e-9));
        } else {
            assert!(h.cycle_s.is_nan() && h.elec_energy_hip_j.is_nan());
        }
    }
    let s = &report.summary;
    // 8 s at 1.5 m/s from yaw 0.3 rad: crossings of 2π, 4π and 6π, two laps.
    assert_eq!(s.laps.len(), 2, "{:?}", s.laps);
    for lap in &s.laps {
        assert!(close(lap.speed_mps, gait.speed_mps, 1e-6), "{lap:?}");
        assert!(close(
            lap.time_s,
            std::f64::consts::TAU * radius / gait.speed_mps,
            1e-6
        ));
    }
    let first_crossing = (std::f64::consts::TAU - gait.yaw0) / (gait.speed_mps / radius);
    assert!(close(s.laps[0].start_s, first_crossing, 1e-6));
    assert!(close(s.lap_speed_mps, gait.speed_mps, 1e-6));
    assert!(close(s.mean_speed_mps, gait.speed_mps, 1e-9));
    assert_eq!(s.hops, 20);
    let stances: Vec<f64> = (0..20)
        .map(|n| {
            let (td, lo) = gait.hop_ms(n);
            (lo - td) as f64 * 1e-3
        })
        .collect();
    assert!(close(
        s.stance_s.mean,
        stances.iter().sum::<f64>() / 20.0,
        1e-12
    ));
    assert_eq!(s.stance_vs_speed.len(), 19);
    assert!(close(
        s.electrical_energy_per_hop_j.mean,
        hops[0].electrical_energy_j(),
        1e-9
    ));
    assert!(close(s.cost_of_transport, hops[0].cot, 1e-9));
    assert!(close(s.commanded_fx_n, 10.0 + 9.5, 1e-9));

    // Outputs: the CSV has the simulator's columns first and one row per hop.
    let csv = report.hops_csv();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    assert!(CSV_HEADER.starts_with(
        "hop,touchdown_s,liftoff_s,stance_s,apex_hip_height_m,liftoff_speed_mps,touchdown_speed_mps,peak_grf_z_n,"
    ));
    assert_eq!(lines.count(), 20);
    let out = dir.join("analysis");
    let files = report.write_all(&out, &model, &Default::default()).unwrap();
    assert_eq!(files.len(), 6);
    for png in ["figure.png", "experiments.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 20_000, "{png}: {} bytes", bytes.len());
    }
    let html = std::fs::read_to_string(out.join("animation.html")).unwrap();
    assert!(html.contains("<canvas") && html.contains("const D = {"));
    assert!(
        !html.contains("src=") && !html.contains("href="),
        "self-contained"
    );
    let json: serde_json_check::Value = serde_json_check::from_str(&report.summary_json());
    assert!(json.0.contains("\"lap_speed_mps\""));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Minimal JSON presence check without a JSON dev-dependency.
mod serde_json_check {
    pub struct Value(pub String);
    pub fn from_str(s: &str) -> Value {
        assert!(s.trim_start().starts_with('{') && s.trim_end().ends_with('}'));
        Value(s.to_owned())
    }
}

#[test]
fn sim_time_bag_gives_the_known_hops_speeds_and_energies() {
    check_gait(&SyntheticGait::default(), "sim");
}

#[test]
fn wall_clock_stamps_are_made_relative() {
    let gait = SyntheticGait {
        stamp_offset_ns: 1_700_000_000_000_000_000,
        ..SyntheticGait::default()
    };
    check_gait(&gait, "wall");
}

#[test]
fn missing_topics_and_non_bags_are_clear_errors() {
    let dir = tmp("missing");
    let mut bag = hoppy_bag::BagWriter::create(&dir, Default::default()).unwrap();
    bag.add_topic(hoppy_bag::TopicInfo::new(
        "/joint_states",
        "sensor_msgs/msg/JointState",
        "",
    ))
    .unwrap();
    bag.finish().unwrap();
    let err = analyze(&dir).unwrap_err();
    assert!(
        matches!(&err, AnalysisError::MissingTopic { topic, .. } if topic == "/contact"),
        "{err}"
    );
    assert!(err.to_string().contains("/contact"));
    std::fs::remove_dir_all(&dir).unwrap();
    let err = analyze(&dir).unwrap_err();
    assert!(
        matches!(err, AnalysisError::Bag(hoppy_bag::Error::NotABag { .. })),
        "{err}"
    );
}
