//! Cost of the simulator: how wall time, right-hand-side evaluations and steps grow with the
//! simulated time (5, 15, 50 hops) and the tolerance (rtol 1e-6 .. 1e-12), and the cost of the
//! closed-loop stepping API at 1 kHz (hopping controller, and the engine alone replaying the
//! same commands), and floors under it: 4, 2 and 1 bare evaluations of the dynamics per
//! period from the same period starts, with nothing else (what any method of that many stages
//! costs at least with today's model evaluation).
//!
//! ```text
//! cargo run --release -p hoppy_sim_node --example cost_table            # the tables
//! cargo run --release -p hoppy_sim_node --example cost_table -- 25      # best of 25 runs
//! # one run only, for `valgrind --tool=callgrind` or `perf stat`:
//! cargo run --release -p hoppy_sim_node --example cost_table -- once scenario
//! cargo run --release -p hoppy_sim_node --example cost_table -- once closed
//! cargo run --release -p hoppy_sim_node --example cost_table -- once replay
//! # how far 4, 2 and 1 bare evaluations per period land from the engine's period end:
//! cargo run --release -p hoppy_sim_node --example cost_table -- once floor-error
//! # the hop table and final state at full precision (compare two builds):
//! cargo run --release -p hoppy_sim_node --example cost_table -- once table
//! ```
//!
//! Wall times are the best of N runs (the machine is shared); instruction counts from
//! callgrind are the repeatable comparison.
use std::sync::Arc;
use std::time::Instant;

use hoppy_controller_node::{ControllerInput, HoppingController, HoppingParams};
use hoppy_controller_node::{ReferenceController, ReferenceGains};
use hoppy_description::{HoppyModel, StepTerms};
use hoppy_sim_node::integrator::{Stats, Tolerances};
use hoppy_sim_node::run::run_scenario;
use hoppy_sim_node::state::StateVector;
use hoppy_sim_node::{
    Command, Engine, Measurement, Phase, Plant, Scenario, SensorModel, SensorParams, SimParams,
    Stepper, StopCondition,
};
use nalgebra::Vector3;

/// Simulated seconds of the closed-loop measurement.
const CLOSED_LOOP_SECONDS: f64 = 5.0;

/// The control period of the closed loop (1 kHz), in nanoseconds and seconds.
const PERIOD_NS: u64 = 1_000_000;
const PERIOD_S: f64 = PERIOD_NS as f64 / 1e9;

fn reference_law(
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

/// One headless run: (simulated s, wall s, integrator stats, completed hops).
fn headless(model: &Arc<HoppyModel>, hops: u32, rtol: f64) -> (f64, f64, Stats, u32) {
    let params = SimParams {
        tolerances: Tolerances {
            rtol,
            atol: rtol * 1e-2,
        },
        ..SimParams::default()
    };
    let scenario = Scenario {
        stop: StopCondition {
            hops: Some(hops),
            duration: None,
        },
        ..Scenario::default()
    };
    let mut engine = Engine::new(model.clone(), params, scenario).expect("engine");
    let mut law = reference_law(model.clone());
    let t = Instant::now();
    let r = run_scenario(&mut engine, &mut law, &mut ()).expect("run");
    let wall = t.elapsed().as_secs_f64();
    (r.final_state.t, wall, r.stats, r.final_state.liftoffs)
}

fn stepper(model: &Arc<HoppyModel>) -> Stepper {
    let scenario = Scenario {
        stop: StopCondition {
            hops: None,
            duration: Some(CLOSED_LOOP_SECONDS),
        },
        ..Scenario::default()
    };
    let engine = Engine::new(model.clone(), SimParams::default(), scenario).expect("engine");
    let sensors =
        SensorModel::new(model, SensorParams::default(), PERIOD_S).expect("sensor parameters");
    Stepper::new(engine, sensors, PERIOD_NS).expect("stepper")
}

fn input(m: &Measurement) -> ControllerInput {
    ControllerInput {
        t_ns: (m.t * 1e9).round() as u64,
        q_gantry: Some([m.q[0], m.q[1]]),
        q_leg: [m.q[2], m.q[3]],
        dq_gantry: Some([m.dq[0], m.dq[1]]),
        dq_leg: Some([m.dq[2], m.dq[3]]),
        in_contact: m.in_contact,
    }
}

/// The closed loop with the hopping controller at 1 kHz: (wall s, periods, stats, hops,
/// commands sent).
fn closed_loop(model: &Arc<HoppyModel>) -> (f64, u64, Stats, u32, Vec<Command>) {
    let mut s = stepper(model);
    let mut ctrl = HoppingController::new(model.clone(), HoppingParams::default()).expect("ctrl");
    ctrl.start();
    let mut cmds = Vec::with_capacity((CLOSED_LOOP_SECONDS * 1e3) as usize + 1);
    let t = Instant::now();
    while s.state().t < CLOSED_LOOP_SECONDS - 1e-12 {
        let (m, _) = s.measurement();
        let cmd = match ctrl.process(&input(&m)) {
            Ok(out) => Command::Voltage(out.volts),
            Err(_) => Command::ZERO,
        };
        cmds.push(cmd);
        s.step(cmd).expect("step");
    }
    let wall = t.elapsed().as_secs_f64();
    (
        wall,
        s.period_index(),
        s.engine().stats(),
        s.state().liftoffs,
        cmds,
    )
}

/// The state, phase and held command at the start of a control period.
type PeriodStart = (StateVector, Phase, Command);

/// The start of every period of the replayed loop.
fn period_starts(model: &Arc<HoppyModel>, cmds: &[Command]) -> Vec<PeriodStart> {
    let mut s = stepper(model);
    let mut out = Vec::with_capacity(cmds.len());
    for cmd in cmds {
        out.push((s.state().y, s.state().phase, *cmd));
        s.step(*cmd).expect("step");
    }
    out
}

/// A floor, not a simulator: `stages` bare evaluations of the dynamics per period from each
/// recorded period start, combined by [`bare_step`], with no error control, events,
/// projection or observers. Any method of that many stages costs at least this with today's
/// model evaluation. Returns the wall time.
fn bare_stages(model: &HoppyModel, starts: &[PeriodStart], stages: usize) -> f64 {
    let params = SimParams::default();
    let plant = Plant::new(model, &params);
    let mut acc = StateVector::zeros();
    let t = Instant::now();
    for start in starts {
        acc += std::hint::black_box(bare_period(&plant, start, stages));
    }
    let wall = t.elapsed().as_secs_f64();
    std::hint::black_box(acc);
    wall
}

/// The state at the end of one period from `start`, by [`bare_step`] over the dynamics under
/// the start's phase and held command.
fn bare_period(plant: &Plant, (y, phase, cmd): &PeriodStart, stages: usize) -> StateVector {
    let ext = Vector3::zeros();
    bare_step(
        |y| plant.evaluate(y, phase, cmd, &ext).dy,
        y,
        PERIOD_S,
        stages,
    )
}

/// One step of `h` with `stages` evaluations: classical RK4 for 4, the explicit midpoint rule
/// for 2, explicit Euler for 1.
fn bare_step(
    f: impl Fn(&StateVector) -> StateVector,
    y: &StateVector,
    h: f64,
    stages: usize,
) -> StateVector {
    match stages {
        4 => {
            let k1 = f(y);
            let k2 = f(&(y + k1 * (h / 2.0)));
            let k3 = f(&(y + k2 * (h / 2.0)));
            let k4 = f(&(y + k3 * h));
            y + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
        }
        2 => y + f(&(y + f(y) * (h / 2.0))) * h,
        _ => y + f(y) * h,
    }
}

/// How far the bare steps land from the engine's own period end (rtol 1e-8), over the
/// periods without an event: the median and largest error of the joint angles (rad) and
/// rates (rad/s).
fn bare_errors(model: &HoppyModel, starts: &[PeriodStart], stages: usize) -> [f64; 4] {
    let params = SimParams::default();
    let plant = Plant::new(model, &params);
    let (mut eq, mut edq) = (Vec::new(), Vec::new());
    for w in starts.windows(2) {
        let (start, (y_end, phase_end, _)) = (&w[0], &w[1]);
        if start.1 != *phase_end {
            continue;
        }
        let d = bare_period(&plant, start, stages) - y_end;
        eq.push(d.fixed_rows::<4>(0).amax());
        edq.push(d.fixed_rows::<4>(4).amax());
    }
    let stat = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() - 1])
    };
    let ((mq, xq), (mdq, xdq)) = (stat(&mut eq), stat(&mut edq));
    [mq, xq, mdq, xdq]
}

/// The engine alone: the stepper replaying recorded commands (same trajectory, no controller).
fn replay(model: &Arc<HoppyModel>, cmds: &[Command]) -> (f64, Stats, u32) {
    let mut s = stepper(model);
    let t = Instant::now();
    for cmd in cmds {
        let _ = s.measurement();
        s.step(*cmd).expect("step");
    }
    let wall = t.elapsed().as_secs_f64();
    (wall, s.engine().stats(), s.state().liftoffs)
}

fn best<T>(n: usize, mut f: impl FnMut() -> (f64, T)) -> (f64, T) {
    let mut out = f();
    for _ in 1..n {
        let r = f();
        if r.0 < out.0 {
            out = r;
        }
    }
    out
}

fn main() {
    let model = Arc::new(HoppyModel::packaged().expect("packaged model"));
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("once") {
        match args.get(1).map(String::as_str) {
            Some("closed") => {
                let (wall, periods, stats, hops, _) = closed_loop(&model);
                println!("closed loop: {periods} periods, {hops} hops, {wall:.4} s, {stats:?}");
            }
            Some("replay") => {
                let (_, _, _, _, cmds) = closed_loop(&model);
                let (wall, stats, hops) = replay(&model, &cmds);
                println!("replay: {hops} hops, {wall:.4} s, {stats:?}");
            }
            Some("floor-error") => {
                let (_, _, _, _, cmds) = closed_loop(&model);
                let starts = period_starts(&model, &cmds);
                for stages in [4, 2, 1] {
                    let [mq, xq, mdq, xdq] = bare_errors(&model, &starts, stages);
                    println!("{stages} evaluations: q error median {mq:.1e} max {xq:.1e} rad, dq error median {mdq:.1e} max {xdq:.1e} rad/s");
                }
            }
            Some("table") => {
                // The hop table at full precision (to compare two builds' results).
                let mut engine =
                    Engine::new(model.clone(), SimParams::default(), Scenario::default())
                        .expect("engine");
                let mut law = reference_law(model.clone());
                let r = run_scenario(&mut engine, &mut law, &mut ()).expect("run");
                for h in &r.hops {
                    println!(
                        "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
                        h.hop,
                        h.touchdown_s,
                        h.liftoff_s.unwrap_or(f64::NAN),
                        h.apex_hip_height_m,
                        h.liftoff_speed_mps.unwrap_or(f64::NAN),
                        h.touchdown_speed_mps,
                        h.peak_grf_z_n
                    );
                }
                println!("final state {:?}", r.final_state.y.as_slice());
            }
            _ => {
                let (sim, wall, stats, hops) = headless(&model, 15, 1e-8);
                println!("scenario: {hops} hops, {sim:.3} s sim, {wall:.4} s, {stats:?}");
            }
        }
        return;
    }
    let n: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(15);
    println!("Headless reference scenario (reference controller, reference mode), best of {n}:");
    println!();
    println!("| hops | rtol | simulated (s) | wall (ms) | x real time | RHS evals | accepted | rejected | RHS evals / sim s |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut rows: Vec<(u32, f64)> = [5, 15, 50].iter().map(|&h| (h, 1e-8)).collect();
    rows.extend(
        [1e-6, 1e-7, 1e-9, 1e-10, 1e-11, 1e-12]
            .iter()
            .map(|&r| (15, r)),
    );
    for (hops, rtol) in rows {
        let (wall, (sim, stats, done)) = best(n, || {
            let (sim, wall, stats, done) = headless(&model, hops, rtol);
            (wall, (sim, stats, done))
        });
        let note = if done < hops {
            format!(" ({done} hops done)")
        } else {
            String::new()
        };
        println!(
            "| {hops}{note} | {rtol:.0e} | {sim:.3} | {:.2} | {:.0} | {} | {} | {} | {:.0} |",
            wall * 1e3,
            sim / wall,
            stats.rhs_evals,
            stats.accepted,
            stats.rejected,
            stats.rhs_evals as f64 / sim
        );
    }
    println!();
    println!(
        "Closed loop at 1 kHz, {CLOSED_LOOP_SECONDS} s simulated (Stepper, hopping controller, \
         reference mode, ideal sensors), best of {n}:"
    );
    println!();
    println!("| driver | wall (ms) | ns / period | x real time | RHS evals / period | steps / period | hops |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let (wall, (periods, stats, hops, cmds)) = best(n, || {
        let (wall, periods, stats, hops, cmds) = closed_loop(&model);
        (wall, (periods, stats, hops, cmds))
    });
    let row = |name: &str, wall: f64, stats: Stats, hops: u32| {
        let p = periods as f64;
        println!(
            "| {name} | {:.2} | {:.0} | {:.0} | {:.2} | {:.2} | {hops} |",
            wall * 1e3,
            wall * 1e9 / p,
            p * PERIOD_S / wall,
            stats.rhs_evals as f64 / p,
            (stats.accepted + stats.rejected) as f64 / p,
        );
    };
    row("hopping controller + engine", wall, stats, hops);
    let (wall, (stats, hops)) = best(n, || {
        let (wall, stats, hops) = replay(&model, &cmds);
        (wall, (stats, hops))
    });
    row("engine alone (replayed commands)", wall, stats, hops);
    // The floors: what a fixed number of bare evaluations per period costs along the same
    // trajectory (2000x real time is 500 ns per period).
    let starts = period_starts(&model, &cmds);
    for (stages, name) in [
        (
            4,
            "floor: 4 bare evaluations (one RK4 step, no error control, events or projection)",
        ),
        (2, "floor: 2 bare evaluations (explicit midpoint rule)"),
        (1, "floor: 1 bare evaluation (explicit Euler)"),
    ] {
        let (wall, ()) = best(n, || (bare_stages(&model, &starts, stages), ()));
        let p = starts.len() as f64;
        println!(
            "| {name} | {:.2} | {:.0} | {:.0} | {stages} | 1 | - |",
            wall * 1e3,
            wall * 1e9 / p,
            p * PERIOD_S / wall,
        );
    }
}
