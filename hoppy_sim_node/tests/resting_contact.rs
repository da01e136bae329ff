//! Contacts with little or no normal force: the robot must stay on the ground or leave it,
//! not chatter between touchdown and liftoff.

mod common;

use hoppy_sim_node::{
    BodyContact, Command, Engine, FidelityMode, Scenario, SensorModel, SensorParams, SimParams,
    SimState, Stepper,
};

fn stepper_with(params: SimParams) -> Stepper {
    let model = common::model();
    let engine = Engine::new(model.clone(), params, Scenario::default()).expect("engine");
    let sensors = SensorModel::new(&model, SensorParams::default(), 1e-3).expect("sensors");
    Stepper::new(engine, sensors, 1_000_000).expect("stepper")
}

#[test]
fn an_unpowered_robot_lands_and_stays_on_the_ground() {
    // The toe is the only contact here: with the body's contact (physical mode's default)
    // the housing takes the weight of the folded robot off the toe (issue3_edge_cases.rs).
    for mode in [FidelityMode::Reference, FidelityMode::Physical] {
        let mut s = stepper_with(SimParams {
            mode,
            body_contact: BodyContact {
                stiffness: 0.0,
                ..BodyContact::default()
            },
            ..SimParams::default()
        });
        for k in 0..3000 {
            if let Err(e) = s.step(Command::ZERO) {
                panic!("{mode:?}: period {k}: {e}");
            }
        }
        let st = s.state();
        assert!(st.phase.in_contact(), "{mode:?}: {:?}", st.phase);
        assert_eq!((st.touchdowns, st.liftoffs), (1, 0), "{mode:?}");
    }
}

/// A state logged by the sim node when a realtime run (late commands at start-up) failed
/// with "9 contact events at the same instant": a long stance that never armed liftoff.
const CHATTER_STATE: &str = r#"{"t":0.161,"y":[0.006278162448420689,0.006586753253330593,0.9946009315947224,-1.525981156256153,-0.02721022661488803,-0.5575291018207558,-2.6528998873887497,3.8116745520580286,0.2620824065046186,0.21118155474046685,0.004326546870406768,0.0,6.211423487282235,0.0],"phase":{"phase":"stance","pf":[0.5538064427206426,0.04932302094995637,0.0],"t_touchdown":0.04821483625792635,"armed":false},"touchdowns":1,"liftoffs":0,"impact_loss":-0.03578788019834178,"h_next":0.005}"#;

/// Counts contact events and the shortest flight.
#[derive(Default)]
struct Events {
    touchdowns: usize,
    liftoffs: usize,
    last_liftoff: Option<f64>,
    shortest_flight: f64,
}

impl hoppy_sim_node::Observer for Events {
    fn on_step(&mut self, _: &mut hoppy_sim_node::StepView<'_>) {}
    fn on_event(&mut self, e: &hoppy_sim_node::Event, _: &hoppy_sim_node::SimState) {
        match e {
            hoppy_sim_node::Event::Touchdown { t, .. } => {
                self.touchdowns += 1;
                if let Some(lo) = self.last_liftoff {
                    self.shortest_flight = self.shortest_flight.min(t - lo);
                }
            }
            hoppy_sim_node::Event::Liftoff { t, .. } => {
                self.liftoffs += 1;
                self.last_liftoff = Some(*t);
            }
            hoppy_sim_node::Event::Kick { .. } => {}
        }
    }
}

/// 20 periods from `CHATTER_STATE` under its logged command.
fn from_the_chatter_state(params: SimParams) -> (Events, SimState) {
    let model = common::model();
    let mut engine = Engine::new(model, params, Scenario::default()).expect("engine");
    let mut state: SimState = serde_json::from_str(CHATTER_STATE).expect("state");
    let cmd = Command::Voltage([0.9019475175455727, 0.3795098936690176]);
    let mut events = Events {
        shortest_flight: f64::INFINITY,
        ..Events::default()
    };
    for period in 0..20 {
        if let Err(e) = engine.step_period(&mut state, cmd, 1e-3, &mut events) {
            panic!("period {period}: {e}");
        }
    }
    (events, state)
}

#[test]
fn a_liftoff_with_a_vanishing_normal_force_does_not_chatter() {
    // Regression: from this state the normal force reaches zero at the period start and the
    // toe lifts off while still ~5e-15 m below the ground (the foothold's rounding); that
    // read as an immediate touchdown, and the run stopped with 9 events at one instant.
    // The freed toe rises at only 4e-4 m/s^2 there: with the default separation threshold
    // (0.01 m/s^2) the stance goes on; without it, it lifts off, as when this was found.
    let params = SimParams {
        separation_acceleration: 0.0,
        ..SimParams::default()
    };
    let (events, state) = from_the_chatter_state(params);
    assert!(
        events.liftoffs >= 1,
        "the stance did not end: {:?}",
        state.phase
    );
    // Any touchdown after it is a real one: the toe went down, it did not stay at the ground.
    assert!(
        events.shortest_flight > 1e-5,
        "a flight of {} s: the contact chatters",
        events.shortest_flight
    );
}

#[test]
fn a_toe_that_barely_rises_stays_on_the_ground() {
    let (events, state) = from_the_chatter_state(SimParams::default());
    assert_eq!((events.touchdowns, events.liftoffs), (0, 0));
    assert!(state.phase.in_contact(), "{:?}", state.phase);
}
