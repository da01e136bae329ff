//! Shared helpers of the simulator's integration tests.
#![allow(dead_code)]

use std::sync::Arc;

use hoppy_controller_node::{ReferenceController, ReferenceGains};
use hoppy_description::{HoppyModel, StepTerms};
use hoppy_sim_node::run::{run_scenario, RunResult};
use hoppy_sim_node::state::StateVector;
use hoppy_sim_node::{Command, Engine, Observer, Phase, Scenario, SimParams};

pub fn model() -> Arc<HoppyModel> {
    Arc::new(HoppyModel::packaged().expect("packaged model"))
}

/// The reference controller as a continuous control law.
pub fn reference_law(
    model: Arc<HoppyModel>,
) -> impl FnMut(f64, &StateVector, &Phase, &StepTerms) -> Command {
    let ctrl = ReferenceController::new(&model, ReferenceGains::default());
    move |t, y, phase, terms| {
        let q = y.fixed_rows::<4>(0).into_owned();
        let dq = y.fixed_rows::<4>(4).into_owned();
        let td = match phase {
            Phase::Stance { t_touchdown, .. } => Some(*t_touchdown),
            Phase::Flight => None,
        };
        Command::Torque(ctrl.torque_with_foot(t, &q, &dq, td, &terms.foot_in_hip))
    }
}

/// Runs the reference scenario with the given settings.
pub fn run_reference(params: SimParams, scenario: Scenario, extra: &mut dyn Observer) -> RunResult {
    let m = model();
    let mut engine = Engine::new(m.clone(), params, scenario).expect("engine");
    let mut law = reference_law(m);
    run_scenario(&mut engine, &mut law, extra).expect("run")
}
