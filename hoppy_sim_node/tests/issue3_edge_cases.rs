//! The hybrid edge cases issue 3 names: a touchdown with the leg already moving up, several
//! events inside one integration step, and a hop that never lifts off.

mod common;

use hoppy_description::StepTerms;
use hoppy_sim_node::run::run_scenario;
use hoppy_sim_node::state::StateVector;
use hoppy_sim_node::{
    BodyContact, Command, Engine, Event, FidelityMode, Observer, Phase, Scenario, SimParams,
    SimState, StepView, StopCondition, StopReason,
};
use nalgebra::Vector4;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_3};

struct EventLog(Vec<Event>);

impl Observer for EventLog {
    fn on_step(&mut self, _: &mut StepView<'_>) {}
    fn on_event(&mut self, event: &Event, _: &SimState) {
        self.0.push(*event);
    }
}

fn zero_torque(_t: f64, _y: &StateVector, _p: &Phase, _terms: &StepTerms) -> Command {
    Command::Torque([0.0; 2])
}

fn touchdowns(events: &[Event]) -> Vec<f64> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Touchdown { t, .. } => Some(*t),
            _ => None,
        })
        .collect()
}

fn liftoffs(events: &[Event]) -> Vec<f64> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Liftoff { t, .. } => Some(*t),
            _ => None,
        })
        .collect()
}

#[test]
fn touchdown_while_the_hip_moves_up_is_an_impact_like_any_other() {
    let model = common::model();
    let q0 = Vector4::new(0.0, 0.0, FRAC_PI_3, -FRAC_PI_2);
    // Boom pitch rate that lifts the hip at 0.5 m/s, knee rate that swings the toe down at
    // 1.2 m/s: the toe meets the ground while the body is still rising.
    let jh = model.hip_jacobian(&q0);
    let jt = model.toe_jacobian(&q0);
    let pitch_rate = 0.5 / jh[(2, 1)];
    let knee_rate = (-1.2 - jt[(2, 1)] * pitch_rate) / jt[(2, 3)];
    let dq0 = Vector4::new(0.0, pitch_rate, 0.0, knee_rate);
    assert!((jh * dq0)[2] > 0.49 && (jt * dq0)[2] < -1.19);
    for mode in [FidelityMode::Reference, FidelityMode::Physical] {
        let scenario = Scenario {
            q0: q0.into(),
            dq0: dq0.into(),
            stop: StopCondition {
                hops: None,
                duration: Some(0.3),
            },
            ..Scenario::default()
        };
        let params = SimParams {
            mode,
            ..SimParams::default()
        };
        let mut engine = Engine::new(model.clone(), params, scenario).expect("engine");
        let r = run_scenario(&mut engine, &mut zero_torque, &mut ()).expect("run");
        let td = touchdowns(&r.events);
        // The toe starts about 15 mm up: at 1.2 m/s it lands within ~15 ms, while gravity has
        // taken at most 0.2 m/s off the hip's 0.5 m/s upward speed.
        assert!(!td.is_empty() && td[0] < 0.02, "{mode:?}: {:?}", r.events);
        match r.events.first() {
            Some(Event::Touchdown {
                dq1_before,
                dq1_after,
                ..
            }) => {
                assert!(dq1_before.is_finite() && dq1_after.is_finite());
            }
            other => panic!("{mode:?}: first event {other:?}"),
        }
        // The impact took energy, the state stayed finite and on the constraint.
        let s = &r.final_state;
        assert!(
            s.impact_loss > 0.0,
            "{mode:?}: impact loss {}",
            s.impact_loss
        );
        assert!(s.y.iter().all(|v| v.is_finite()));
        assert!(engine.constraint_error(s).norm() < 1e-9, "{mode:?}");
        assert_eq!(r.stop, StopReason::Time);
    }
}

#[test]
fn events_inside_one_long_step_are_all_found_in_order() {
    // Loose tolerance and a 0.2 s step limit: integration steps then span a whole stance (about
    // 0.1 s), so touchdown and liftoff crossings fall inside one step. The interior samples of
    // the event functions must still find each, in order, at the right time.
    let tight = common::run_reference(SimParams::default(), Scenario::default(), &mut ());
    let loose_params = SimParams {
        max_step: 0.2,
        tolerances: hoppy_sim_node::integrator::Tolerances {
            rtol: 1e-5,
            atol: 1e-7,
        },
        ..SimParams::default()
    };
    let loose = common::run_reference(loose_params, Scenario::default(), &mut ());
    let (td_t, lo_t) = (touchdowns(&tight.events), liftoffs(&tight.events));
    let (td_l, lo_l) = (touchdowns(&loose.events), liftoffs(&loose.events));
    assert_eq!((td_l.len(), lo_l.len()), (td_t.len(), lo_t.len()));
    assert_eq!(lo_l.len(), 15);
    for (a, b) in td_t.iter().zip(&td_l).chain(lo_t.iter().zip(&lo_l)) {
        assert!((a - b).abs() < 2e-3, "event at {a} found at {b}");
    }
    // Alternating, strictly increasing: no event lost or doubled inside a step.
    let mut last = -1.0;
    for (i, e) in loose.events.iter().enumerate() {
        let ok = matches!(
            (i % 2, e),
            (0, Event::Touchdown { .. }) | (1, Event::Liftoff { .. })
        );
        assert!(ok && e.time() > last, "event {i}: {e:?}");
        last = e.time();
    }
    // The steps really were long: far fewer steps than in the tight run.
    assert!(
        loose.stats.accepted * 3 < tight.stats.accepted,
        "{:?} vs {:?}",
        loose.stats,
        tight.stats
    );
}

#[test]
fn a_stance_that_never_lifts_off_stays_one_stance_on_the_ground() {
    // No motor torque: the robot lands and sinks onto its spring; nothing
    // pushes it off again. The run must end at its duration, in one stance, without
    // chattering and with the toe held on the ground. (Toe contact only: in physical mode
    // the body's contact would take the robot's weight off the toe, see the next test.)
    for mode in [FidelityMode::Reference, FidelityMode::Physical] {
        let scenario = Scenario {
            stop: StopCondition {
                hops: Some(3),
                duration: Some(3.0),
            },
            ..Scenario::default()
        };
        let params = SimParams {
            mode,
            body_contact: BodyContact {
                stiffness: 0.0,
                ..BodyContact::default()
            },
            ..SimParams::default()
        };
        let mut engine = Engine::new(common::model(), params, scenario).expect("engine");
        let r = run_scenario(&mut engine, &mut zero_torque, &mut ()).expect("run");
        assert_eq!(r.stop, StopReason::Time, "{mode:?}");
        assert_eq!(touchdowns(&r.events).len(), 1, "{mode:?}: {:?}", r.events);
        assert!(liftoffs(&r.events).is_empty(), "{mode:?}: {:?}", r.events);
        let s = &r.final_state;
        assert!(s.phase.in_contact());
        assert!(engine.constraint_error(s).norm() < 1e-9);
        assert!((s.t - 3.0).abs() < 1e-9);
        // It lost energy (impact, and back-EMF in the motors): nothing is gained from nothing.
        let e0 = engine.mechanical_energy(&engine.initial_state());
        assert!(engine.mechanical_energy(s) < e0, "{mode:?}");
        // The hop table shows the stance in progress, without a liftoff.
        assert_eq!(r.hops.len(), 1);
        assert!(r.hops[0].liftoff_s.is_none());
    }
}

/// The lowest hip axis height of a run, and where the run ended.
struct LowestHip {
    model: std::sync::Arc<hoppy_description::HoppyModel>,
    lowest: f64,
}

impl Observer for LowestHip {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        let y = view.step.eval(view.t_stop);
        let q = y.fixed_rows::<4>(0).into_owned();
        self.lowest = self.lowest.min(self.model.hip_position(&q).z);
    }
    fn on_event(&mut self, _: &Event, _: &SimState) {}
}

#[test]
fn an_unpowered_robot_comes_to_rest_on_its_hip_housing_in_physical_mode() {
    // The leg folds under the unpowered robot. With the toe as the only contact the hip
    // sinks below the floor; with the body's contact (physical mode) the housing, which
    // reaches the model's hip clearance below the hip axis, stops it at the floor.
    let model = common::model();
    let clearance = model
        .hip_clearance()
        .expect("the packaged URDF has a housing");
    let run = |body_contact: BodyContact| {
        let scenario = Scenario {
            stop: StopCondition {
                hops: None,
                duration: Some(3.0),
            },
            ..Scenario::default()
        };
        let params = SimParams {
            mode: FidelityMode::Physical,
            body_contact,
            ..SimParams::default()
        };
        let mut engine = Engine::new(model.clone(), params, scenario).expect("engine");
        let mut probe = LowestHip {
            model: model.clone(),
            lowest: f64::INFINITY,
        };
        let r = run_scenario(&mut engine, &mut zero_torque, &mut probe).expect("run");
        let q = r.final_state.q();
        let dq = r.final_state.dq();
        (
            probe.lowest,
            model.hip_height_and_rate(&q, &dq),
            r.lowest_hip_height_m,
        )
    };
    let toe_only = run(BodyContact {
        stiffness: 0.0,
        ..BodyContact::default()
    });
    assert!(
        toe_only.0 < 0.0,
        "toe only: the hip came down to {}",
        toe_only.0
    );
    let (lowest, (z_end, vz_end), tracked) = run(BodyContact::default());
    // Pressed in by a few mm at most (3e4 N/m under the robot's weight), and at rest there.
    assert!(
        lowest > clearance - 0.005 && lowest < clearance,
        "lowest hip {lowest} with a clearance of {clearance}"
    );
    assert!(
        (z_end - clearance).abs() < 0.003 && vz_end.abs() < 1e-3,
        "at the end: hip at {z_end} m, moving at {vz_end} m/s"
    );
    assert!(
        (tracked - lowest).abs() < 1e-3,
        "tracked {tracked}, sampled {lowest}"
    );
}

#[test]
fn a_kick_at_the_touchdown_instant_gives_both_events() {
    // Two events at one instant inside one control period: find the touchdown time of an
    // unpowered drop, then kick the boom at exactly that time.
    let run = |kicks: Vec<hoppy_sim_node::Kick>| {
        let scenario = Scenario {
            kicks,
            stop: StopCondition {
                hops: None,
                duration: Some(0.2),
            },
            ..Scenario::default()
        };
        let mut engine =
            Engine::new(common::model(), SimParams::default(), scenario).expect("engine");
        let mut state = engine.initial_state();
        let mut log = EventLog(Vec::new());
        // One held command over a 200 ms "period": the engine localises everything inside.
        engine
            .step_period(&mut state, Command::Torque([0.0; 2]), 0.2, &mut log)
            .expect("period");
        (log.0, state)
    };
    let (events, _) = run(Vec::new());
    let t_td = touchdowns(&events)[0];
    let (events, state) = run(vec![hoppy_sim_node::Kick {
        t: t_td,
        duration: 0.0,
        force: [0.0, 0.5, 0.0],
    }]);
    let kinds: Vec<(&str, f64)> = events
        .iter()
        .map(|e| match e {
            Event::Touchdown { t, .. } => ("touchdown", *t),
            Event::Liftoff { t, .. } => ("liftoff", *t),
            Event::Kick { t, .. } => ("kick", *t),
        })
        .collect();
    assert_eq!(kinds.len(), 2, "{kinds:?}");
    assert!(kinds.iter().any(|k| k.0 == "touchdown") && kinds.iter().any(|k| k.0 == "kick"));
    assert!(kinds.iter().all(|k| (k.1 - t_td).abs() < 1e-9), "{kinds:?}");
    assert!(state.phase.in_contact() && state.y.iter().all(|v| v.is_finite()));
}
