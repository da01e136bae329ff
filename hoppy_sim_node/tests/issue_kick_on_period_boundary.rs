//! Regression: a kick whose start or end falls on a control-period boundary stopped the run
//! with "step size fell below the minimum". Cause: the boundary, computed as `k * period`,
//! lands a few ulps past the kick's end, leaving a sliver of 1e-16 s to integrate.

mod common;

use hoppy_sim_node::{Command, Engine, Kick, Scenario, SimParams};

#[test]
fn kick_ending_on_a_period_boundary_does_not_stop_the_run() {
    let scenario = Scenario {
        kicks: vec![
            Kick {
                t: 0.3,
                duration: 0.05,
                force: [0.0, 0.0, -30.0],
            },
            Kick {
                t: 0.7,
                duration: 0.0,
                force: [0.0, 0.5, 0.0],
            },
        ],
        ..Scenario::default()
    };
    let mut engine = Engine::new(common::model(), SimParams::default(), scenario).expect("e");
    let mut state = engine.initial_state();
    let period = 1e-3;
    for k in 1..=1000u32 {
        let dt = f64::from(k) * period - state.t;
        engine
            .step_period(&mut state, Command::ZERO, dt, &mut ())
            .unwrap_or_else(|e| panic!("period {k}: {e}"));
    }
    assert!((state.t - 1.0).abs() < 1e-12);
    // The kicks did something: the impulse along y set the boom turning.
    assert!(state.dq()[0].abs() > 1e-3, "{:?}", state.dq());
}
