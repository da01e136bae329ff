//! Determinism as a contract: the same inputs give bit-identical output, and a state saved
//! mid-run and restored continues exactly as the uninterrupted run.

mod common;

use hoppy_sim_node::{Command, Engine, Scenario, SimParams, SimState};

fn run_closed_loop(engine: &mut Engine, state: &mut SimState, periods: usize) {
    // A crude but deterministic voltage law keeps the test independent of the controllers.
    for k in 0..periods {
        let v = 4.0 * ((k as f64) * 0.013).sin();
        engine
            .step_period(state, Command::Voltage([v, -v]), 1e-3, &mut ())
            .expect("step");
    }
}

#[test]
fn two_runs_are_bit_identical() {
    let a = common::run_reference(SimParams::default(), Scenario::default(), &mut ());
    let b = common::run_reference(SimParams::default(), Scenario::default(), &mut ());
    let bits = |s: &SimState| s.y.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.final_state), bits(&b.final_state));
    assert_eq!(a.hops.len(), b.hops.len());
    for (x, y) in a.hops.iter().zip(&b.hops) {
        assert_eq!(x.touchdown_s.to_bits(), y.touchdown_s.to_bits());
    }
}

#[test]
fn save_and_restore_continues_bit_exactly() {
    let m = common::model();
    let mut e1 = Engine::new(m.clone(), SimParams::default(), Scenario::default()).expect("e");
    let mut s1 = e1.initial_state();
    run_closed_loop(&mut e1, &mut s1, 300);
    let saved = serde_json::to_string(&s1).expect("serialize");
    run_closed_loop(&mut e1, &mut s1, 300);

    // A fresh engine: everything needed to continue is in the state.
    let mut s2: SimState = serde_json::from_str(&saved).expect("deserialize");
    let mut e2 = Engine::new(m, SimParams::default(), Scenario::default()).expect("e");
    run_closed_loop(&mut e2, &mut s2, 300);
    let bits = |s: &SimState| s.y.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&s1), bits(&s2));
    assert_eq!(s1.phase, s2.phase);
}
