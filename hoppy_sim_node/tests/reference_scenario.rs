//! The original simulator's 15-hop reference scenario: physics checks that would catch a wrong
//! sign, frame or unit.

mod common;

use hoppy_sim_node::integrator::Tolerances;
use hoppy_sim_node::{
    Engine, Event, FidelityMode, Observer, Phase, Scenario, SimParams, SimState, StepView,
    StopReason,
};

/// Checks, at every accepted stance step, that the toe stays on its foothold.
struct ConstraintProbe {
    engine: Engine,
    worst: f64,
    steps: usize,
}

impl Observer for ConstraintProbe {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        if let Phase::Stance { .. } = view.phase {
            let (y, _) = (view.eval)(view.t_stop);
            let mut s = SimState::new([0.0; 4], [0.0; 4]);
            s.y = y;
            s.phase = view.phase;
            // The dense output before projection: drift inside one step only.
            let e = self.engine.constraint_error(&s).amax();
            self.worst = self.worst.max(e);
            self.steps += 1;
        }
    }
    fn on_event(&mut self, _: &Event, _: &SimState) {}
}

#[test]
fn fifteen_hops_complete_with_a_periodic_gait() {
    let r = common::run_reference(SimParams::default(), Scenario::default(), &mut ());
    assert_eq!(r.stop, StopReason::Hops);
    assert_eq!(r.hops.len(), 15);
    for h in &r.hops {
        let st = h.stance_s.expect("every hop lifts off");
        assert!(st > 0.05 && st < 0.6, "stance {st} s of hop {}", h.hop);
        assert!(
            h.peak_grf_z_n > 10.0,
            "peak force {} of hop {}",
            h.peak_grf_z_n,
            h.hop
        );
    }
    // After the transient, consecutive hops look alike (periodic gait).
    let tail = &r.hops[8..];
    for w in tail.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let ds = (a.stance_s.unwrap_or(0.0) - b.stance_s.unwrap_or(0.0)).abs();
        assert!(
            ds < 0.02,
            "stance varies by {ds} s between hops {} and {}",
            a.hop,
            b.hop
        );
        let da = (a.apex_hip_height_m - b.apex_hip_height_m).abs();
        assert!(
            da < 0.01,
            "apex varies by {da} m between hops {} and {}",
            a.hop,
            b.hop
        );
    }
    // The gait moves forward: the boom turns one way, steadily.
    let speeds: Vec<f64> = tail.iter().filter_map(|h| h.liftoff_speed_mps).collect();
    assert!(speeds.iter().all(|v| v.abs() > 0.05), "speeds {speeds:?}");
    assert!(speeds.iter().all(|v| v.signum() == speeds[0].signum()));
}

#[test]
fn clamp_kinks_are_stepped_onto_not_shrunk_towards() {
    // About three actuator-clamp kinks per hop. Shrinking the step towards each by the error's
    // 5th root took 329 rejected steps in this run; stepping onto the kink the stages saw
    // (`integrator::KinkLog`) takes 120.
    let r = common::run_reference(SimParams::default(), Scenario::default(), &mut ());
    assert!(r.stats.rejected < 200, "{:?}", r.stats);
}

fn energy_balance(mode: FidelityMode) -> (f64, hoppy_sim_node::Energy) {
    let m = common::model();
    let params = SimParams {
        mode,
        ..SimParams::default()
    };
    let engine = Engine::new(m, params.clone(), Scenario::default()).expect("engine");
    let e0 = engine.mechanical_energy(&engine.initial_state());
    let r = common::run_reference(params, Scenario::default(), &mut ());
    let e1 = engine.mechanical_energy(&r.final_state);
    let flows = r.final_state.energy();
    ((e1 - e0) - flows.net_mechanical(), flows)
}

#[test]
fn energy_balance_holds_over_the_whole_run() {
    // Reference mode: the impact map ignores the rotors (as the original), so the rotors' share
    // of kinetic energy can jump up at an impact: "impact loss" may be negative, but the books
    // must still balance to integration accuracy.
    let (err, flows) = energy_balance(FidelityMode::Reference);
    assert!(flows.actuator_work.abs() > 1.0, "{flows:?}");
    assert!(flows.back_emf_loss > 1.0, "{flows:?}");
    assert!(flows.impact_loss.abs() > 0.1, "{flows:?}");
    assert!(err.abs() < 1e-5, "energy balance off by {err} J: {flows:?}");
    // Physical mode: the impact includes the rotors, so it can only dissipate.
    let (err, flows) = energy_balance(FidelityMode::Physical);
    assert!(flows.impact_loss > 0.1, "{flows:?}");
    assert_eq!(flows.back_emf_loss, 0.0);
    assert!(err.abs() < 1e-5, "energy balance off by {err} J: {flows:?}");
}

#[test]
fn stance_constraint_error_stays_below_a_nanometre() {
    let m = common::model();
    let engine = Engine::new(m, SimParams::default(), Scenario::default()).expect("engine");
    let mut probe = ConstraintProbe {
        engine,
        worst: 0.0,
        steps: 0,
    };
    let r = common::run_reference(SimParams::default(), Scenario::default(), &mut probe);
    assert!(probe.steps > 100);
    assert!(probe.worst < 1e-9, "constraint error {} m", probe.worst);
    let final_err = probe.engine.constraint_error(&r.final_state).amax();
    assert!(final_err < 1e-9);
}

#[test]
fn touchdown_times_converge_as_the_tolerance_tightens() {
    let run = |rtol: f64| {
        let p = SimParams {
            tolerances: Tolerances {
                rtol,
                atol: rtol * 1e-2,
            },
            ..SimParams::default()
        };
        let mut s = Scenario::default();
        s.stop.hops = Some(5);
        common::run_reference(p, s, &mut ()).hops
    };
    let loose = run(1e-6);
    let mid = run(1e-8);
    let tight = run(1e-11);
    let diff = |a: &[hoppy_sim_node::HopRecord], b: &[hoppy_sim_node::HopRecord]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x.touchdown_s - y.touchdown_s).abs())
            .fold(0.0, f64::max)
    };
    let d_loose = diff(&loose, &tight);
    let d_mid = diff(&mid, &tight);
    assert!(d_mid < d_loose || d_loose < 1e-9, "{d_mid} vs {d_loose}");
    assert!(
        d_mid < 1e-5,
        "rtol 1e-8 touchdowns differ by {d_mid} s from rtol 1e-11"
    );
}

#[test]
fn touchdown_is_localised_on_the_ground() {
    let m = common::model();
    let engine = Engine::new(m, SimParams::default(), Scenario::default()).expect("engine");
    let r = common::run_reference(SimParams::default(), Scenario::default(), &mut ());
    for e in &r.events {
        if let Event::Touchdown { pf, t, .. } = e {
            assert!(
                pf[2].abs() < 1e-9,
                "toe at {} m at touchdown t = {t}",
                pf[2]
            );
        }
    }
    let _ = engine;
}

#[test]
fn physical_mode_hops_too() {
    let p = SimParams {
        mode: FidelityMode::Physical,
        ..SimParams::default()
    };
    let mut s = Scenario::default();
    s.stop.hops = Some(6);
    let r = common::run_reference(p, s, &mut ());
    assert_eq!(r.hops.len(), 6);
    assert!(r.hops.iter().all(|h| h.liftoff_s.is_some()));
}

/// The lowest hip height of every accepted step, sampled densely (31 points per step).
struct HipSampler {
    model: std::sync::Arc<hoppy_description::HoppyModel>,
    lowest: f64,
}

impl Observer for HipSampler {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        let (t0, t1) = (view.step.t0, view.t_stop);
        for i in 0..=30 {
            let y = view.step.eval(t0 + (t1 - t0) * i as f64 / 30.0);
            let q = y.fixed_rows::<4>(0).into_owned();
            self.lowest = self.lowest.min(self.model.hip_position(&q).z);
        }
    }
    fn on_event(&mut self, _: &Event, _: &SimState) {}
}

#[test]
fn the_lowest_hip_height_is_the_trajectorys_minimum() {
    let mut sampler = HipSampler {
        model: common::model(),
        lowest: f64::INFINITY,
    };
    let r = common::run_reference(SimParams::default(), Scenario::default(), &mut sampler);
    // The tracker finds the bottom of each stance exactly: never above the samples' minimum,
    // and not far below it (the samples are close together).
    assert!(
        r.lowest_hip_height_m <= sampler.lowest + 1e-12,
        "{} above the sampled {}",
        r.lowest_hip_height_m,
        sampler.lowest
    );
    assert!(
        r.lowest_hip_height_m > sampler.lowest - 1e-5,
        "{} far below the sampled {}",
        r.lowest_hip_height_m,
        sampler.lowest
    );
    // A hopping robot keeps its hip well above the floor.
    assert!(r.lowest_hip_height_m > 0.1, "{}", r.lowest_hip_height_m);
}
