//! Regression: a toe landing at rest with a pulling contact force and a small upward
//! acceleration of the freed toe bounced ever faster (touchdown, liftoff at once, touchdown
//! 0.43 ms later, then 78 us, 13 us, 2 us ...: a Zeno sequence) until the engine stopped with
//! "9 contact events at the same instant: the contact is chattering". Found in a realtime
//! `hoppy run` on a loaded machine (held commands of -11.5 V on both motors); the state and
//! command are the simulator node's own log of the failed step.

mod common;

use hoppy_sim_node::{Command, Engine, Phase, Scenario, SimParams, SimState};

const STATE: &str = r#"{"t":1.107,"y":[-0.49624279356071066,-0.009159099247209838,1.1302068170128012,-1.3004569335413823,-1.1961258755056334,-0.29404902505111347,-0.789250692668016,4.252976940937225,2.4629952454537984,2.3718525881425667,0.024623682209731393,0.0,47.58830530200606,0.0],"phase":{"phase":"flight"},"touchdowns":7,"liftoffs":7,"impact_loss":-0.4785322809534538,"h_next":0.005}"#;
const VOLTS: [f64; 2] = [-11.547734537367045, -11.490387547449519];

fn run(params: SimParams, periods: usize) -> (Result<(), hoppy_sim_node::SimError>, SimState) {
    let mut state: SimState = serde_json::from_str(STATE).expect("state");
    let mut engine = Engine::new(common::model(), params, Scenario::default()).expect("engine");
    for k in 0..periods {
        // The node's period boundaries: integer milliseconds.
        let dt = (1108 + k) as f64 * 1e-3 - state.t;
        if let Err(e) = engine.step_period(&mut state, Command::Voltage(VOLTS), dt, &mut ()) {
            return (Err(e), state);
        }
    }
    (Ok(()), state)
}

#[test]
fn a_toe_that_lands_again_and_again_ends_in_a_stance() {
    let (result, state) = run(SimParams::default(), 60);
    result.expect("no chattering");
    // A few bounces, then a stance that the motors' push loads: armed for liftoff.
    assert!(
        state.touchdowns - 7 <= 4,
        "{} touchdowns",
        state.touchdowns - 7
    );
    assert!(
        matches!(state.phase, Phase::Stance { armed: true, .. }),
        "{:?}",
        state.phase
    );
}

/// How far the sequence runs without the threshold depends on the state's last bits: with
/// libm's `sin_cos` in the kernels it chattered to the engine's limit within the first
/// period; with the kernels' own (`hoppy_description::trig`, 1e-16 apart) it bounces 7 times
/// in 0.1 ms and then stays down. Either way it bounces more than with the threshold.
#[test]
fn without_the_separation_threshold_it_bounces_on() {
    let (result, with_threshold) = run(SimParams::default(), 60);
    result.expect("no chattering");
    let params = SimParams {
        separation_acceleration: 0.0,
        ..SimParams::default()
    };
    match run(params, 60) {
        (Err(err), _) => assert!(err.to_string().contains("chattering"), "{err}"),
        (Ok(()), state) => assert!(
            state.touchdowns > with_threshold.touchdowns + 2,
            "{} touchdowns without the threshold, {} with it",
            state.touchdowns,
            with_threshold.touchdowns
        ),
    }
}

#[test]
fn a_bad_threshold_is_named() {
    for v in [-1.0, f64::NAN] {
        let params = SimParams {
            separation_acceleration: v,
            ..SimParams::default()
        };
        let err = Engine::new(common::model(), params, Scenario::default()).expect_err("bad");
        assert!(err.to_string().contains("separation_acceleration"), "{err}");
    }
}
