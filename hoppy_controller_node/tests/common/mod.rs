//! The in-process closed loop used by the integration tests and the tuning example: the
//! simulator's fixed-rate [`Stepper`] with the hopping controller, and per-hop statistics from
//! the true simulated state.
#![allow(dead_code)]

pub mod battery;

/// Lowest hip axis height a run may reach (m): below it the body would be on the ground
/// (contact is modelled at the toe only in reference mode, so it could sink through).
pub const FLOOR: f64 = 0.03;

/// Lowest apex hip height of a hop that still counts as hopping (m): above standing height.
pub const MIN_APEX: f64 = 0.165;

use std::sync::Arc;

use hoppy_controller_node::{ControlPhase, ControllerInput, HoppingController, HoppingParams};
use hoppy_description::HoppyModel;
use hoppy_sim_node::{
    Command, Engine, FidelityMode, Kick, Measurement, Scenario, SensorModel, SensorParams,
    SimParams, Stepper,
};

/// What to simulate.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Fidelity mode; physical mode also uses the non-ideal sensors.
    pub mode: FidelityMode,
    /// Controller parameters (the speed command is in there).
    pub params: HoppingParams,
    /// Simulated time (s).
    pub duration: f64,
    /// Kicks on the hip.
    pub kicks: Vec<Kick>,
    /// Give the controller the gantry joints.
    pub gantry: bool,
    /// Give the controller the measured joint velocities.
    pub velocities: bool,
    /// Speed command changes `(t, speed)` applied live.
    pub speed_changes: Vec<(f64, f64)>,
    /// Print a trace line every this many periods (0: none).
    pub trace_every: u64,
    /// Control periods between a sample and the period its command is applied in (0: the
    /// same period, as in lockstep; the robot through USB serial and DDS has 1-2).
    pub delay_periods: usize,
    /// Share of periods (0..1) whose command comes too late and the previous one is applied
    /// again, as the realtime loop does with a late command (seeded, reproducible).
    pub late_share: f64,
    /// Seed of the late-command draw.
    pub late_seed: u64,
    /// Stalled command streams `(t, duration)` (s): the previous command is held for
    /// `hold` s, then zero volts, as the realtime simulator does when its commands stop.
    pub stalls: Vec<(f64, f64)>,
    /// How long the simulator holds the last command of a stalled stream (s).
    pub hold: f64,
}

impl RunConfig {
    /// Defaults: reference mode, default parameters at `speed`, 8 s, gantry and velocities.
    pub fn new(mode: FidelityMode, speed: f64) -> Self {
        Self {
            mode,
            params: HoppingParams {
                speed_command: speed,
                ..HoppingParams::default()
            },
            duration: 8.0,
            kicks: Vec::new(),
            gantry: true,
            velocities: true,
            speed_changes: Vec::new(),
            trace_every: 0,
            delay_periods: 0,
            late_share: 0.0,
            late_seed: 1,
            stalls: Vec::new(),
            hold: 0.05,
        }
    }
}

/// One hop as the controller counts it (ends at the controller's liftoff), measured on the
/// true state.
#[derive(Debug, Clone, Copy)]
pub struct Hop {
    /// Time of the liftoff that ends the hop (s).
    pub t_end: f64,
    /// Duration since the previous liftoff (s).
    pub period: f64,
    /// Controller stance duration (s).
    pub stance: f64,
    /// Mean true forward speed `-R dq1` over the hop (m/s).
    pub speed: f64,
    /// Highest true hip height in the hop (m).
    pub apex: f64,
    /// The controller's speed estimate after the hop (m/s).
    pub estimate: f64,
    /// Horizontal force peak after the hop (N).
    pub peak: f64,
    /// Forward ground impulse over the hop (N s).
    pub impulse_fwd: f64,
    /// Vertical ground impulse over the hop (N s).
    pub impulse_z: f64,
    /// Mean stance force scale (share of the commanded force that fitted).
    pub force_scale: f64,
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Controller hops.
    pub hops: Vec<Hop>,
    /// Error that ended the run early, if any.
    pub error: Option<String>,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Lowest true hip height after the first second (m).
    pub min_hip: f64,
    /// Controller errors (rejected inputs).
    pub rejected: u32,
}

impl RunReport {
    /// Mean true forward speed over the last `n` hops (time-weighted), if there are that many.
    pub fn mean_speed_last(&self, n: usize) -> Option<f64> {
        if self.hops.len() < n || n == 0 {
            return None;
        }
        let tail = &self.hops[self.hops.len() - n..];
        let dist: f64 = tail.iter().map(|h| h.speed * h.period).sum();
        let time: f64 = tail.iter().map(|h| h.period).sum();
        Some(dist / time)
    }

    /// Mean true forward speed (time-weighted) over the hops that end after `t` (s), and how
    /// many there are.
    pub fn mean_speed_after(&self, t: f64) -> (f64, usize) {
        let tail: Vec<&Hop> = self.hops.iter().filter(|h| h.t_end > t).collect();
        let dist: f64 = tail.iter().map(|h| h.speed * h.period).sum();
        let time: f64 = tail.iter().map(|h| h.period).sum();
        (if time > 0.0 { dist / time } else { 0.0 }, tail.len())
    }

    /// Lowest apex hip height over the hops that end after `t` (s).
    pub fn min_apex_after(&self, t: f64) -> f64 {
        self.hops
            .iter()
            .filter(|h| h.t_end > t)
            .map(|h| h.apex)
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest relative deviation of single-hop speeds from `v` over the last `n` hops.
    pub fn worst_hop_error_last(&self, n: usize, v: f64) -> f64 {
        self.hops[self.hops.len().saturating_sub(n)..]
            .iter()
            .map(|h| ((h.speed - v) / v).abs())
            .fold(0.0, f64::max)
    }

    /// Hops completed after time `t`.
    pub fn hops_after(&self, t: f64) -> usize {
        self.hops.iter().filter(|h| h.t_end > t).count()
    }
}

/// The packaged model.
pub fn model() -> Arc<HoppyModel> {
    Arc::new(HoppyModel::packaged().expect("packaged model"))
}

/// The controller's view of a measurement, with the sources the config allows.
pub fn input(m: &Measurement, cfg: &RunConfig) -> ControllerInput {
    ControllerInput {
        t_ns: (m.t * 1e9).round() as u64,
        q_gantry: cfg.gantry.then_some([m.q[0], m.q[1]]),
        q_leg: [m.q[2], m.q[3]],
        dq_gantry: (cfg.gantry && cfg.velocities).then_some([m.dq[0], m.dq[1]]),
        dq_leg: cfg.velocities.then_some([m.dq[2], m.dq[3]]),
        in_contact: m.in_contact,
    }
}

/// Runs the closed loop.
pub fn simulate(cfg: &RunConfig) -> RunReport {
    let model = model();
    let scenario = Scenario {
        kicks: cfg.kicks.clone(),
        stop: hoppy_sim_node::StopCondition {
            hops: None,
            duration: Some(cfg.duration),
        },
        ..Scenario::default()
    };
    let sim = SimParams {
        mode: cfg.mode,
        ..SimParams::default()
    };
    let engine = Engine::new(model.clone(), sim, scenario).expect("engine");
    let sensors = SensorModel::new(
        &model,
        SensorParams {
            ideal: cfg.mode == FidelityMode::Reference,
            ..SensorParams::default()
        },
        cfg.params.period,
    )
    .expect("sensors");
    let period_ns = (cfg.params.period * 1e9).round() as u64;
    let mut stepper = Stepper::new(engine, sensors, period_ns).expect("stepper");
    let mut ctrl = HoppingController::new(model.clone(), cfg.params.clone()).expect("params");
    ctrl.start();
    let r = model.boom_radius();
    let mut hops = Vec::new();
    let mut last_liftoff = (0.0, stepper.state().q()[0]);
    let mut apex = f64::MIN;
    let mut min_hip = f64::MAX;
    let mut t_touchdown = 0.0;
    let mut prev_phase = ControlPhase::Flight;
    let mut error = None;
    let mut rejected = 0;
    let mut in_flight: std::collections::VecDeque<[f64; 2]> =
        std::iter::repeat_n([0.0; 2], cfg.delay_periods).collect();
    let mut changes = cfg.speed_changes.clone();
    changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut changes = changes.into_iter().peekable();
    let (mut imp_f, mut imp_z, mut scale_sum, mut scale_n) = (0.0, 0.0, 0.0, 0u32);
    let dt = cfg.params.period;
    let mut late_rng = cfg.late_seed.max(1);
    let mut last_applied = [0.0; 2];
    while stepper.state().t < cfg.duration - 1e-12 {
        let t = stepper.state().t;
        while changes.peek().is_some_and(|c| c.0 <= t) {
            if let Some((_, v)) = changes.next() {
                ctrl.set_speed_command(v).expect("speed command");
            }
        }
        let (m, _) = stepper.measurement();
        let out = match ctrl.process(&input(&m, cfg)) {
            Ok(o) => o,
            Err(_) => {
                rejected += 1;
                ctrl.stop()
            }
        };
        let q = stepper.state().q();
        let hip = model.hip_position(&q).z;
        apex = apex.max(hip);
        if t > 1.0 {
            min_hip = min_hip.min(hip);
        }
        if out.phase == ControlPhase::Stance && prev_phase != ControlPhase::Stance {
            t_touchdown = t;
        }
        if out.phase == ControlPhase::Flight && prev_phase == ControlPhase::Stance {
            let period = t - last_liftoff.0;
            hops.push(Hop {
                t_end: t,
                period,
                stance: t - t_touchdown,
                speed: -(q[0] - last_liftoff.1) * r / period,
                apex,
                estimate: out.speed_estimate,
                peak: out.horizontal_peak,
                impulse_fwd: imp_f,
                impulse_z: imp_z,
                force_scale: if scale_n > 0 {
                    scale_sum / f64::from(scale_n)
                } else {
                    1.0
                },
            });
            (imp_f, imp_z, scale_sum, scale_n) = (0.0, 0.0, 0.0, 0);
            last_liftoff = (t, q[0]);
            apex = f64::MIN;
        }
        prev_phase = out.phase;
        let cmd = Command::Voltage(out.volts);
        let ext = nalgebra::Vector3::from(stepper.engine().scenario().kick_force(t));
        let ev = stepper.engine().plant().evaluate(
            &stepper.state().y,
            &stepper.state().phase,
            &cmd,
            &ext,
        );
        let grf = ev.grf.unwrap_or_default();
        // Contact frame y is along +q1: forward is -y.
        imp_f -= grf[0] * dt;
        imp_z += grf[1] * dt;
        if out.phase == ControlPhase::Stance {
            scale_sum += out.force_scale;
            scale_n += 1;
        }
        if cfg.trace_every > 0 && stepper.period_index() % cfg.trace_every == 0 {
            let dq = stepper.state().dq();
            let foot = model.foot_in_hip(&q);
            let jac = model.foot_jacobian_in_hip(&q);
            let fv = jac * nalgebra::Vector2::new(dq[2], dq[3]);
            println!(
                "t {t:.3} {}{} {:7} hip {hip:.4} v {:6.3} vz {:6.3} foot {:6.3} {:6.3} fvel {:6.3} {:6.3} grf {:6.2} {:6.2} V {:6.2} {:6.2} sc {:.2}",
                u8::from(stepper.state().phase.in_contact()),
                u8::from(m.in_contact),
                format!("{:?}", out.phase),
                -dq[0] * r,
                -dq[1] * r,
                foot[0], foot[1], fv[0], fv[1], grf[0], grf[1],
                out.volts[0], out.volts[1], out.force_scale
            );
        }
        in_flight.push_back(out.volts);
        let mut applied = in_flight.pop_front().unwrap_or(out.volts);
        if cfg.late_share > 0.0 {
            // xorshift64: a late command leaves the previous one applied.
            late_rng ^= late_rng << 13;
            late_rng ^= late_rng >> 7;
            late_rng ^= late_rng << 17;
            if (late_rng >> 11) as f64 / (1u64 << 53) as f64 <= cfg.late_share {
                applied = last_applied;
            }
        }
        if let Some(&(t0, _)) = cfg.stalls.iter().find(|(t0, d)| t >= *t0 && t < t0 + d) {
            applied = if t < t0 + cfg.hold {
                last_applied
            } else {
                [0.0; 2]
            };
        } else {
            last_applied = applied;
        }
        if let Err(e) = stepper.step(Command::Voltage(applied)) {
            error = Some(e.to_string());
            break;
        }
    }
    RunReport {
        hops,
        error,
        t_end: stepper.state().t,
        min_hip,
        rejected,
    }
}
