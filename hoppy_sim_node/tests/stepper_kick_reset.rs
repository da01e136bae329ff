//! Run-time kicks and reset of the fixed-rate stepper (what a live view's buttons use).

mod common;

use hoppy_sim_node::{Command, Engine, Scenario, SensorModel, SensorParams, SimParams, Stepper};

fn stepper() -> Stepper {
    let model = common::model();
    let engine = Engine::new(model.clone(), SimParams::default(), Scenario::default()).expect("e");
    let sensors = SensorModel::new(&model, SensorParams::default(), 1e-3).expect("sensors");
    Stepper::new(engine, sensors, 1_000_000).expect("stepper")
}

fn run(s: &mut Stepper, periods: u32) {
    for _ in 0..periods {
        s.step(Command::ZERO).expect("step");
    }
}

#[test]
fn an_impulse_kick_turns_the_boom_at_the_period_it_is_given() {
    let mut kicked = stepper();
    let mut quiet = stepper();
    run(&mut kicked, 100);
    run(&mut quiet, 100);
    assert_eq!(kicked.state().dq()[0], quiet.state().dq()[0]);
    // 0.5 N s sideways at the hip (world y is tangential at yaw 0).
    kicked.kick([0.0, 0.5, 0.0], 0.0).expect("kick");
    run(&mut kicked, 1);
    run(&mut quiet, 1);
    let dyaw = kicked.state().dq()[0] - quiet.state().dq()[0];
    assert!(dyaw.abs() > 0.05, "kick changed yaw rate by only {dyaw}");
}

#[test]
fn a_sustained_kick_acts_for_its_duration_only() {
    // 2 N for 50 ms is the same push as an impulse of 0.1 N s; a kick that kept acting
    // would keep speeding the boom up.
    let mut sustained = stepper();
    sustained.kick([0.0, 2.0, 0.0], 0.05).expect("kick");
    let mut impulse = stepper();
    impulse.kick([0.0, 0.1, 0.0], 0.0).expect("kick");
    let mut quiet = stepper();
    run(&mut sustained, 200);
    run(&mut impulse, 200);
    run(&mut quiet, 200);
    let w0 = quiet.state().dq()[0];
    let (ws, wi) = (sustained.state().dq()[0] - w0, impulse.state().dq()[0] - w0);
    assert!(wi.abs() > 1e-3, "the impulse did nothing: {wi}");
    assert!(
        (ws - wi).abs() < 0.1 * wi.abs(),
        "sustained {ws} vs impulse {wi}"
    );
}

#[test]
fn a_bad_kick_is_rejected_with_a_reason() {
    let mut s = stepper();
    let err = s.kick([f64::NAN, 0.0, 0.0], 0.0).expect_err("NaN kick");
    assert!(err.to_string().contains("kick"), "{err}");
    let err = s
        .kick([0.0, 1.0, 0.0], -1.0)
        .expect_err("negative duration");
    assert!(err.to_string().contains("kick"), "{err}");
    // The stepper still works.
    run(&mut s, 10);
}

#[test]
fn reset_restores_the_start_state_and_keeps_time_running() {
    let mut s = stepper();
    let q_start = s.state().q();
    s.kick([0.0, 0.5, 0.0], 0.0).expect("kick");
    run(&mut s, 700);
    assert!((s.state().q() - q_start).norm() > 1e-3);
    let t_before = s.t_ns();
    s.reset();
    assert_eq!(s.t_ns(), t_before, "reset must not move the clock");
    assert_eq!(s.state().q(), q_start);
    assert_eq!(s.state().dq().norm(), 0.0);
    assert_eq!(s.sensed_hops(), 0);
    assert!(s.hop_table().is_empty());
    // After the reset it falls from the start state exactly as a fresh run does (the clock
    // offset aside), and the run-time kick is gone.
    let mut fresh = stepper();
    run(&mut s, 300);
    run(&mut fresh, 300);
    let d = (s.state().q() - fresh.state().q()).norm();
    assert!(d < 1e-9, "reset run differs from a fresh one by {d}");
}
