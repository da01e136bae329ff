//! Fidelity against the original MATLAB simulator: its 15-hop reference scenario, run by us in
//! GNU Octave at RelTol = AbsTol = 1e-12 with accurately located events
//! (`tests/data/original_hop_table.json`, provenance inside; method in ORIGINAL_NOTES.md).
//!
//! Target (issue 3): touchdown and liftoff within 1 ms and apex within 1 mm for the first five
//! hops, the same gait over all fifteen. At tight tolerance we hold far tighter bounds, which
//! would catch a wrong sign, frame, unit or quirk long before the target does.

mod common;

use hoppy_sim_node::integrator::Tolerances;
use hoppy_sim_node::{Scenario, SimParams};
use serde::Deserialize;

#[derive(Deserialize)]
struct Table {
    hops: Vec<Row>,
}

#[derive(Deserialize)]
struct Row {
    hop: u32,
    touchdown_s: f64,
    liftoff_s: f64,
    apex_hip_height_m: f64,
    liftoff_speed_mps: f64,
    touchdown_speed_mps: f64,
    peak_grf_z_n: f64,
}

fn original() -> Vec<Row> {
    let text = include_str!("data/original_hop_table.json");
    serde_json::from_str::<Table>(text)
        .expect("reference table")
        .hops
}

fn ours(rtol: f64) -> Vec<hoppy_sim_node::HopRecord> {
    let p = SimParams {
        tolerances: Tolerances {
            rtol,
            atol: rtol * 1e-2,
        },
        ..SimParams::default()
    };
    common::run_reference(p, Scenario::default(), &mut ()).hops
}

#[test]
fn first_five_hops_match_the_original_within_the_target() {
    let reference = original();
    let hops = ours(1e-8);
    assert_eq!(hops.len(), 15);
    for (r, h) in reference.iter().zip(&hops).take(5) {
        assert_eq!(r.hop, h.hop);
        let lo = h.liftoff_s.expect("liftoff");
        assert!(
            (h.touchdown_s - r.touchdown_s).abs() < 1e-3,
            "hop {} touchdown",
            r.hop
        );
        assert!((lo - r.liftoff_s).abs() < 1e-3, "hop {} liftoff", r.hop);
        assert!(
            (h.apex_hip_height_m - r.apex_hip_height_m).abs() < 1e-3,
            "hop {} apex",
            r.hop
        );
    }
}

#[test]
fn all_fifteen_hops_match_the_original_closely_at_tight_tolerance() {
    let reference = original();
    let hops = ours(1e-11);
    assert_eq!(hops.len(), reference.len());
    for (r, h) in reference.iter().zip(&hops) {
        let lo = h.liftoff_s.expect("liftoff");
        let ctx = format!("hop {}", r.hop);
        assert!(
            (h.touchdown_s - r.touchdown_s).abs() < 1e-6,
            "{ctx} touchdown {}",
            h.touchdown_s
        );
        assert!((lo - r.liftoff_s).abs() < 1e-6, "{ctx} liftoff {lo}");
        assert!(
            (h.apex_hip_height_m - r.apex_hip_height_m).abs() < 1e-6,
            "{ctx} apex"
        );
        let lo_v = h.liftoff_speed_mps.expect("liftoff speed");
        assert!(
            (lo_v - r.liftoff_speed_mps).abs() < 1e-5,
            "{ctx} liftoff speed"
        );
        assert!(
            (h.touchdown_speed_mps - r.touchdown_speed_mps).abs() < 1e-5,
            "{ctx} td speed"
        );
        // Our peak is sampled on the dense output (a few points per step): within 0.1 %.
        assert!(
            (h.peak_grf_z_n - r.peak_grf_z_n).abs() < 1e-3 * r.peak_grf_z_n,
            "{ctx} peak force {} vs {}",
            h.peak_grf_z_n,
            r.peak_grf_z_n
        );
    }
}
