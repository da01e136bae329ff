//! The paper's hardware hopping controller (spec section 5, "Hardware controller"), run at a
//! fixed rate: a contact finite-state machine with a torque blend after touchdown, a Bezier
//! stance force profile through the foot Jacobian, task-space PD with Raibert foot placement in
//! flight, the voltage map, a filtered-derivative velocity estimate when the source gives no
//! velocity, and a per-hop speed regulator acting on the horizontal force peak.
//!
//! Typed lifecycle (copper style): [`HoppingController::start`], [`HoppingController::process`]
//! once per control period, [`HoppingController::stop`]. No wall clock: every input carries its
//! time in nanoseconds.
//!
//! Forward is the hip frame's `-y` direction ([`FORWARD_Y`]): positive speeds and positive
//! horizontal peaks move the robot towards decreasing boom yaw, `v = -Rboom * dq1`.

pub mod actuation;
mod fsm;
mod params;
mod speed;
mod swing;

use std::sync::Arc;

use hoppy_description::{Actuator, Discretization, FilteredDerivative, HoppyModel};
use nalgebra::{Matrix2, Vector2, Vector4};
use serde::{Deserialize, Serialize};

pub use fsm::{ContactFsm, ControlPhase, LiftoffCause, Transition};
pub use params::{ros_param_name, HoppingParams, Limits, LIMITS, NODE_NAME};
pub use speed::{SpeedEstimator, SpeedRegulator};
pub use swing::{swing, SwingPoint};

use crate::bezier::bezier;
use crate::ControlError;

/// The hip frame's y component of the forward direction. Forward is `-y`: the direction the
/// original simulator's gait runs (its `Fx = -25` coefficient), with the knee (which bends
/// towards `+y`) trailing. Hopping the other way, knee first, the leg's lever arms waste the
/// motors' torque and the robot stalls on a swept-back leg above about 0.3 m/s in simulation.
pub const FORWARD_Y: f64 = -1.0;

/// One control period's input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerInput {
    /// Time of the measurement (ns); strictly increasing from one call to the next.
    pub t_ns: u64,
    /// Gantry joint positions (boom yaw, boom pitch) (rad); `None` on a robot without gantry
    /// encoders.
    pub q_gantry: Option<[f64; 2]>,
    /// Hip and knee positions (rad).
    pub q_leg: [f64; 2],
    /// Gantry joint velocities (rad/s) if the source measures them.
    pub dq_gantry: Option<[f64; 2]>,
    /// Hip and knee velocities (rad/s) if the source gives them.
    pub dq_leg: Option<[f64; 2]>,
    /// Foot contact.
    pub in_contact: bool,
}

/// One control period's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutput {
    /// Motor voltages, hip and knee (V).
    pub volts: [f64; 2],
    /// Joint torque command before the voltage map, after saturation (N m).
    pub torque: [f64; 2],
    /// Phase after this sample.
    pub phase: ControlPhase,
    /// The phase change this sample caused, if any.
    pub transition: Option<Transition>,
    /// Latest per-hop forward speed estimate (m/s); 0 before the first.
    pub speed_estimate: f64,
    /// The ramped speed reference the regulator tracks (m/s).
    pub speed_reference: f64,
    /// Forward horizontal force peak in use (N).
    pub horizontal_peak: f64,
    /// Share of the stance force (vertical part) that fitted the motors' limits this sample, in
    /// `[0, 1]`; 1 in flight.
    pub force_scale: f64,
    /// Hops completed (liftoffs).
    pub hops: u32,
}

/// The hopping controller.
#[derive(Debug, Clone)]
pub struct HoppingController {
    model: Arc<HoppyModel>,
    params: HoppingParams,
    fsm: ContactFsm,
    velocity: [FilteredDerivative; 4],
    last_t_ns: Option<u64>,
    speed: SpeedEstimator,
    regulator: SpeedRegulator,
    hops: u32,
    // Duration of the last flight that ended in a sensed touchdown (s): predicts the next.
    last_flight: Option<f64>,
    // Hip vertical velocity at the last liftoff (m/s, up positive).
    liftoff_vz: Option<f64>,
    // The ramped speed reference (m/s).
    v_ref: f64,
    // The last flight torque command, faded out by the blend after touchdown (N m).
    last_flight_torque: Vector2<f64>,
    // Time, foot position and velocity relative to the hip when the foot left the ground
    // (the first flight sample with the switch open): the swing's start.
    swing_start: Option<(u64, Vector2<f64>, Vector2<f64>)>,
    // Vertical acceleration of the hip in flight (m/s^2, down positive), from the model.
    fall_acceleration: f64,
    // The model's boom radius (m), computed once (it is a forward kinematics pass).
    boom_radius: f64,
}

fn filter_for(p: &HoppingParams) -> Result<FilteredDerivative, ControlError> {
    FilteredDerivative::new(p.velocity_filter_cutoff, p.period, Discretization::Tustin).map_err(
        |e| ControlError::BadParameter {
            name: "velocity_filter_cutoff",
            reason: e.to_string(),
        },
    )
}

impl HoppingController {
    /// A controller for `model`; validates the parameters. It starts idle (zero volts).
    pub fn new(model: Arc<HoppyModel>, params: HoppingParams) -> Result<Self, ControlError> {
        params.validate()?;
        let filter = filter_for(&params)?;
        let q0 = Vector4::new(0.0, 0.0, params.q_stance[0], params.q_stance[1]);
        let fall_acceleration =
            model.boom_radius() * -model.gravity(&q0)[1] / model.mass_matrix(&q0)[(1, 1)];
        Ok(Self {
            liftoff_vz: None,
            swing_start: None,
            v_ref: 0.0,
            last_flight_torque: Vector2::zeros(),
            fall_acceleration,
            boom_radius: model.boom_radius(),
            speed: SpeedEstimator::new(model.boom_radius()),
            model,
            velocity: [filter; 4],
            params,
            fsm: ContactFsm::new(),
            last_t_ns: None,
            regulator: SpeedRegulator::default(),
            hops: 0,
            last_flight: None,
        })
    }

    /// Current parameters.
    pub fn params(&self) -> &HoppingParams {
        &self.params
    }

    /// Replaces the parameters live (validated; on error nothing changes). The regulator keeps
    /// its integral, so a new speed command only moves the feed-forward part of the peak. A new
    /// period or filter cut-off restarts the velocity filters.
    pub fn set_params(&mut self, params: HoppingParams) -> Result<(), ControlError> {
        params.validate()?;
        if params.velocity_filter_cutoff != self.params.velocity_filter_cutoff
            || params.period != self.params.period
        {
            self.velocity = [filter_for(&params)?; 4];
        }
        self.params = params;
        Ok(())
    }

    /// Sets the commanded forward speed (m/s), e.g. from `/cmd_speed`; rejected (nothing
    /// changes) outside the parameter's limits or if not finite.
    pub fn set_speed_command(&mut self, speed: f64) -> Result<(), ControlError> {
        let mut p = self.params.clone();
        p.speed_command = speed;
        self.set_params(p)
    }

    /// Phase.
    pub fn phase(&self) -> ControlPhase {
        self.fsm.phase()
    }

    /// Hops completed since [`Self::start`].
    pub fn hops(&self) -> u32 {
        self.hops
    }

    /// Starts (or restarts) the controller in flight, with fresh filters, speed estimate and
    /// regulator.
    pub fn start(&mut self) {
        self.fsm.start();
        self.last_t_ns = None;
        for f in &mut self.velocity {
            f.reset();
        }
        self.speed = SpeedEstimator::new(self.boom_radius);
        self.regulator.reset();
        self.hops = 0;
        self.last_flight = None;
        self.liftoff_vz = None;
        self.swing_start = None;
        self.v_ref = 0.0;
        self.last_flight_torque = Vector2::zeros();
    }

    /// Stops the controller: zero volts from now on until [`Self::start`].
    pub fn stop(&mut self) -> ControllerOutput {
        self.fsm.stop();
        self.output([0.0; 2], [0.0; 2], None, 1.0)
    }

    fn output(
        &self,
        volts: [f64; 2],
        torque: [f64; 2],
        transition: Option<Transition>,
        force_scale: f64,
    ) -> ControllerOutput {
        ControllerOutput {
            volts,
            torque,
            phase: self.fsm.phase(),
            transition,
            speed_estimate: self.speed.estimate().unwrap_or(0.0),
            speed_reference: self.v_ref,
            horizontal_peak: self.regulator.peak(&self.params, self.v_ref),
            force_scale,
            hops: self.hops,
        }
    }

    /// One control period. A non-finite value or a time not after the previous sample's is
    /// rejected with an error and changes nothing (the caller should then command zero volts).
    pub fn process(&mut self, input: &ControllerInput) -> Result<ControllerOutput, ControlError> {
        if self.fsm.phase() == ControlPhase::Idle {
            return Ok(self.output([0.0; 2], [0.0; 2], None, 1.0));
        }
        check_input(input, self.last_t_ns)?;
        let q = Vector4::new(
            input.q_gantry.map_or(0.0, |g| g[0]),
            input.q_gantry.map_or(0.0, |g| g[1]),
            input.q_leg[0],
            input.q_leg[1],
        );
        let dq = self.velocities(input, &q);
        let dt = self.last_t_ns.map_or(self.params.period, |t0| {
            input.t_ns.saturating_sub(t0) as f64 * 1e-9
        });
        self.last_t_ns = Some(input.t_ns);
        let step = self.params.speed_ramp * dt;
        self.v_ref += (self.params.speed_command - self.v_ref).clamp(-step, step);

        let foot = self.model.foot_in_hip(&q);
        let foot_forward = foot[0] * FORWARD_Y;
        let j: Matrix2<f64> = self.model.foot_jacobian_in_hip(&q);
        let dq34 = Vector2::new(dq[2], dq[3]);
        let foot_vel = j * dq34;
        let extended = foot.norm() >= self.params.max_leg_length;
        let transition = self
            .fsm
            .update(input.t_ns, input.in_contact, extended, &self.params);
        match transition {
            Some(Transition::Touchdown { rearm }) => {
                self.speed.touchdown(input.t_ns, foot_forward);
                self.last_flight = match (rearm, self.swing_start) {
                    (false, Some((t0, ..))) => Some(input.t_ns.saturating_sub(t0) as f64 * 1e-9),
                    _ => None,
                };
                self.swing_start = None;
            }
            Some(Transition::Liftoff { .. }) => {
                self.hops += 1;
                self.swing_start = None;
                // The foot was still planted: the hip moved opposite to the foot.
                self.liftoff_vz = Some(match input.q_gantry {
                    Some(_) => -self.boom_radius * dq[1],
                    None => -foot_vel[1],
                });
                let yaw = input.q_gantry.map(|g| g[0]);
                let ratio = self.params.stance_speed_ratio;
                if let Some(v) = self.speed.liftoff(input.t_ns, yaw, foot_forward, ratio) {
                    // Only a hop that flew says something about the gait's speed. After a
                    // stance with (almost) no flight before it the robot has lost its gait (a
                    // dropout, a fall): the integral would wind up to the limit, and a large
                    // forward push takes the saturated motors' torque from the vertical push
                    // the robot needs to hop again. Release it; the feed-forward remains.
                    let flew = self
                        .last_flight
                        .is_some_and(|f| f >= self.params.regulator_min_flight);
                    // Slower means towards zero from the reference's side (commands may be
                    // backwards); the reference is not reversed or raised by this.
                    let reset = self.params.speed_reset_error;
                    let along = self.v_ref.signum();
                    if reset > 0.0 && along * (self.v_ref - v) > reset {
                        self.v_ref = along * (along * v).clamp(0.0, along * self.v_ref);
                    }
                    if flew {
                        self.regulator.update(&self.params, self.v_ref, v);
                    } else {
                        self.regulator.reset();
                    }
                }
            }
            None => {}
        }
        if self.fsm.phase() == ControlPhase::Flight
            && !input.in_contact
            && self.swing_start.is_none()
        {
            self.swing_start = Some((input.t_ns, foot, foot_vel));
        }

        let speed_now = match input.q_gantry {
            Some(_) => -self.boom_radius * dq[0],
            None => self.speed.estimate().unwrap_or(0.0),
        };
        let since_liftoff = self
            .fsm
            .t_liftoff_ns()
            .map_or(0.0, |lo| input.t_ns.saturating_sub(lo) as f64 * 1e-9);
        let sink_now = match input.q_gantry {
            Some(_) => self.boom_radius * dq[1],
            None => self.fall_acceleration * since_liftoff - self.liftoff_vz.unwrap_or(0.0),
        };
        let parts = match self.fsm.phase() {
            ControlPhase::Stance => {
                // u = a u_stance + (1 - a) u_aerial, with u_aerial the last flight command.
                let t = self.fsm.stance_elapsed(input.t_ns);
                let a = blend(t, self.params.blend_time);
                let (pd, vertical, horizontal) = self.stance_parts(&q, &j, &dq34, t);
                [
                    pd * a + self.last_flight_torque * (1.0 - a),
                    (vertical + horizontal) * a,
                    Vector2::zeros(),
                ]
            }
            _ => {
                let (z, y) = self.flight_parts(
                    input.t_ns, &q, &dq, &foot, &foot_vel, &j, speed_now, sink_now,
                );
                if extended {
                    // A straight leg is singular: the foot PD's force runs along the leg and
                    // gives the knee almost no torque, so a leg left straight (a stance ended
                    // by extension, a robot standing on its leg after a fall) stays straight.
                    // Bend the knee towards the stance posture, with the vertical part (the
                    // first in priority).
                    let p = &self.params;
                    let knee =
                        p.unfold_stiffness * (p.q_stance[1] - q[3]) - p.unfold_damping * dq[3];
                    [z + Vector2::new(0.0, knee), y, Vector2::zeros()]
                } else {
                    [z, y, Vector2::zeros()]
                }
            }
        };
        let comp = self.params.back_emf_compensation;
        let motors = Actuator::ALL.map(|a| self.model.motor(a));
        let bounds = [0, 1].map(|k| actuation::torque_bounds(motors[k], dq[2 + k], comp));
        let fitted = actuation::prioritized(
            &parts,
            [bounds[0].0, bounds[1].0],
            [bounds[0].1, bounds[1].1],
        );
        if self.fsm.phase() != ControlPhase::Stance {
            self.last_flight_torque = fitted.torque;
        }
        let torque = [fitted.torque[0], fitted.torque[1]];
        let volts = [0, 1].map(|k| actuation::volts(motors[k], torque[k], dq[2 + k], comp));
        let force_scale = match self.fsm.phase() {
            ControlPhase::Stance => fitted.scales[1],
            _ => 1.0,
        };
        Ok(self.output(volts, torque, transition, force_scale))
    }

    fn velocities(&mut self, input: &ControllerInput, q: &Vector4<f64>) -> Vector4<f64> {
        let mut dq = Vector4::zeros();
        let measured = [
            input.dq_gantry.map(|v| v[0]),
            input.dq_gantry.map(|v| v[1]),
            input.dq_leg.map(|v| v[0]),
            input.dq_leg.map(|v| v[1]),
        ];
        for k in 0..4 {
            // Always run the filter so that switching sources does not start it cold.
            let est = self.velocity[k].update(q[k]);
            dq[k] = measured[k].unwrap_or(est);
        }
        dq
    }

    /// Flight task-space PD towards the Raibert foot placement, split into the joint torques of
    /// its vertical and horizontal force components.
    /// Flight: task-space PD around the swing trajectory (towards the Raibert placement), plus
    /// the joint torques that give the trajectory's acceleration through the leg's inertia
    /// (the boom free to react), split into the torques of the vertical part (with the
    /// feed-forward) and of the horizontal part.
    #[allow(clippy::too_many_arguments)]
    fn flight_parts(
        &self,
        t_ns: u64,
        q: &Vector4<f64>,
        dq: &Vector4<f64>,
        foot: &Vector2<f64>,
        foot_vel: &Vector2<f64>,
        j: &Matrix2<f64>,
        speed: f64,
        sink: f64,
    ) -> (Vector2<f64>, Vector2<f64>) {
        let p = &self.params;
        let ahead = p.raibert_gain * speed + p.raibert_error_gain * (speed - self.v_ref);
        let back = -FORWARD_Y;
        let place = Vector2::new(p.foot_offset - back * ahead, p.foot_height);
        // At touchdown the foot should stand still over the ground: relative to the hip it
        // moves backward at the forward speed and up at the sink rate.
        let v_match = Vector2::new(
            back * p.retraction * speed,
            p.retraction_vertical * sink.max(0.0),
        );
        let target = match (self.swing_start, self.last_flight) {
            (Some((t0, p0, v0)), Some(tf)) => {
                let t = t_ns.saturating_sub(t0) as f64 * 1e-9;
                swing(
                    p0,
                    v0,
                    place,
                    v_match,
                    tf,
                    t,
                    p.retraction_overrun,
                    p.swing_lift,
                )
            }
            // The first flight, or one that followed a re-armed stance: straight to the
            // placement.
            (Some(_), None) => SwingPoint {
                pos: place,
                vel: Vector2::zeros(),
                acc: Vector2::zeros(),
            },
            // The switch is still closed after the stance ended: pull the foot up first
            // (a constant `liftoff_retraction` above where it is) and leave it free along y
            // (target = where and how it moves), so the swing neither drags it along the
            // ground nor brakes the robot through it.
            (None, _) => SwingPoint {
                pos: Vector2::new(foot[0], foot[1] + p.liftoff_retraction),
                vel: Vector2::new(foot_vel[0], 0.0),
                acc: Vector2::zeros(),
            },
        };
        let f = (target.pos - foot) * p.kp_flight + (target.vel - foot_vel) * p.kd_flight;
        let jt = j.transpose();
        let ff = if p.swing_feedforward > 0.0 {
            self.swing_feedforward(q, dq, j, &target.acc) * p.swing_feedforward
        } else {
            Vector2::zeros()
        };
        (
            jt * Vector2::new(0.0, f[1]) + ff,
            jt * Vector2::new(f[0], 0.0),
        )
    }

    /// Leg joint torques that give the foot the acceleration `acc` relative to the hip in
    /// flight: `S J^-1 (acc - dJ dq) + h_leg - M_lb M_bb^-1 h_b - spring`, with `S` the leg
    /// block's Schur complement (the boom reacts freely) including the rotor inertia.
    fn swing_feedforward(
        &self,
        q: &Vector4<f64>,
        dq: &Vector4<f64>,
        j: &Matrix2<f64>,
        acc: &Vector2<f64>,
    ) -> Vector2<f64> {
        let Some(j_inv) = j.try_inverse() else {
            return Vector2::zeros();
        };
        let m = self.model.mass_matrix(q) + self.model.rotor_inertia();
        let h = self.model.bias(q, dq) - self.model.spring_torque(q);
        let m_bb = m.fixed_view::<2, 2>(0, 0).into_owned();
        let m_bl = m.fixed_view::<2, 2>(0, 2).into_owned();
        let m_ll = m.fixed_view::<2, 2>(2, 2).into_owned();
        let Some(m_bb_inv) = m_bb.try_inverse() else {
            return Vector2::zeros();
        };
        let schur = m_ll - m_bl.transpose() * m_bb_inv * m_bl;
        let h_b = Vector2::new(h[0], h[1]);
        let h_l = Vector2::new(h[2], h[3]);
        // dJ/dt dq34 by a directional difference of the Jacobian along the joint motion.
        let eps = 1e-4;
        let dq34 = Vector2::new(dq[2], dq[3]);
        let mut q2 = *q;
        q2[2] += dq[2] * eps;
        q2[3] += dq[3] * eps;
        let jdot_dq = (self.model.foot_jacobian_in_hip(&q2) - j) * dq34 / eps;
        let ddq = j_inv * (acc - jdot_dq);
        schur * ddq + h_l - m_bl.transpose() * m_bb_inv * h_b
    }

    /// Stance torques: the joint posture PD, and the vertical and horizontal parts of the
    /// Bezier ground-force profile through the foot Jacobian (`u = -J^T F`: the leg pushes the
    /// ground with `-F`).
    fn stance_parts(
        &self,
        q: &Vector4<f64>,
        j: &Matrix2<f64>,
        dq34: &Vector2<f64>,
        t_since_touchdown: f64,
    ) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let p = &self.params;
        let s = (t_since_touchdown / p.stance_time).clamp(0.0, 1.0);
        let [a, b, c] = p.vertical_profile;
        let shape_z = bezier(&[0.0, a, b, c, 0.0], s);
        let [a, b, c] = p.horizontal_profile;
        let shape_y = bezier(&[0.0, a, b, c, 0.0], s);
        let jt = j.transpose();
        let vertical = -(jt * Vector2::new(0.0, p.vertical_peak * shape_z));
        let fy = FORWARD_Y * self.regulator.peak(p, self.v_ref) * shape_y;
        let horizontal = -(jt * Vector2::new(fy, 0.0));
        let q34 = Vector2::new(q[2], q[3]);
        let pd = (Vector2::from(p.q_stance) - q34) * p.kp_stance - dq34 * p.kd_stance;
        (pd, vertical, horizontal)
    }
}

/// The blend weight of the stance torque `t` seconds after touchdown: a linear ramp over
/// `blend_time` (a step when it is 0).
///
/// ```
/// use hoppy_controller_node::hopping::blend;
/// assert_eq!(blend(0.0, 0.01), 0.0);
/// assert!((blend(0.0025, 0.01) - 0.25).abs() < 1e-12);
/// assert_eq!(blend(0.02, 0.01), 1.0);
/// assert_eq!(blend(0.0, 0.0), 1.0);
/// ```
pub fn blend(t: f64, blend_time: f64) -> f64 {
    if blend_time > 0.0 {
        (t / blend_time).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

fn check_input(input: &ControllerInput, last_t_ns: Option<u64>) -> Result<(), ControlError> {
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(&input.q_leg)
        || !input.q_gantry.is_none_or(|g| finite(&g))
        || !input.dq_leg.is_none_or(|v| finite(&v))
        || !input.dq_gantry.is_none_or(|v| finite(&v))
    {
        return Err(ControlError::BadInput {
            reason: format!("non-finite joint state at t = {} ns", input.t_ns),
        });
    }
    if let Some(last) = last_t_ns {
        if input.t_ns <= last {
            return Err(ControlError::BadInput {
                reason: format!(
                    "sample time {} ns is not after the previous {} ns",
                    input.t_ns, last
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
