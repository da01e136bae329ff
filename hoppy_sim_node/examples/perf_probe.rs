//! Quick look at the cost of the reference scenario (integrator statistics and wall time).
use std::sync::Arc;
use std::time::Instant;

use hoppy_description::{HoppyModel, Q};
use hoppy_sim_node::run::run_scenario;
use hoppy_sim_node::{Command, Engine, Phase, Scenario, SimParams};

fn main() {
    let model = Arc::new(HoppyModel::packaged().expect("model"));
    let q = Q::new(0.1, 0.2, 1.0, -1.5);
    let dq = Q::new(1.0, -0.5, 2.0, -3.0);
    let n = 200_000;
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += model.mass_matrix(&q)[(2, 2)];
    }
    println!(
        "mass_matrix {:.0} ns",
        t.elapsed().as_nanos() as f64 / n as f64
    );
    let t = Instant::now();
    for _ in 0..n {
        acc += model.bias(&q, &dq)[2];
    }
    println!("bias {:.0} ns", t.elapsed().as_nanos() as f64 / n as f64);
    let pf = model.toe_position(&q);
    let t = Instant::now();
    for _ in 0..n {
        acc += model.step_terms(&q, &dq, Some(&pf)).bias[1];
    }
    println!(
        "step_terms {:.0} ns ({acc})",
        t.elapsed().as_nanos() as f64 / n as f64
    );

    let ctrl = hoppy_controller_node::ReferenceController::new(&model, Default::default());
    let mut law = move |t: f64,
                        y: &hoppy_sim_node::state::StateVector,
                        ph: &Phase,
                        terms: &hoppy_description::StepTerms| {
        let q = y.fixed_rows::<4>(0).into_owned();
        let dq = y.fixed_rows::<4>(4).into_owned();
        let td = match ph {
            Phase::Stance { t_touchdown, .. } => Some(*t_touchdown),
            Phase::Flight => None,
        };
        Command::Torque(ctrl.torque_with_foot(t, &q, &dq, td, &terms.foot_in_hip))
    };
    let mut engine =
        Engine::new(model.clone(), SimParams::default(), Scenario::default()).expect("e");
    let t = Instant::now();
    let r = run_scenario(&mut engine, &mut law, &mut ()).expect("run");
    let wall = t.elapsed().as_secs_f64();
    println!(
        "scenario: {:.3} s sim in {:.4} s wall = {:.0}x; stats {:?}",
        r.final_state.t,
        wall,
        r.final_state.t / wall,
        r.stats
    );
}
