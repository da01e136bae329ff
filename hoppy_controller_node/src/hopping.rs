//! The paper's hardware hopping controller (spec section 5, "Hardware controller"), run at a
//! fixed rate: a contact finite-state machine with a torque blend after touchdown, a Bezier
//! stance force profile through the foot Jacobian, task-space PD with Raibert foot placement in
//! flight, the voltage map, a filtered-derivative velocity estimate when the source gives no
//! velocity, and a per-hop speed regulator acting on the horizontal force peak.
//!
//! Typed lifecycle (copper style): [`HoppingController::start`], [`HoppingController::process`]
//! once per control period, [`HoppingController::stop`]. No wall clock: every input carries its
//! time in nanoseconds.

use std::sync::Arc;

use hoppy_description::{Actuator, Discretization, FilteredDerivative, HoppyModel};
use nalgebra::{Matrix2, Vector2, Vector4};
use serde::{Deserialize, Serialize};

use crate::bezier::bezier;
use crate::ControlError;

/// Normalised stance force shape: `16 s^2 (1-s)^2` as a degree-4 Bezier, peak 1 at `s = 0.5`.
const UNIT_BUMP: [f64; 5] = [0.0, 0.0, 8.0 / 3.0, 0.0, 0.0];

/// Parameters of the hopping controller. Defaults are the paper's experiments where it gives
/// them (aerial gains, stance time, vertical peak), otherwise chosen to hop stably in the
/// simulator at about 1 m/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoppingParams {
    /// Control period (s). Default 1 ms (1 kHz).
    pub period: f64,
    /// Flight task-space stiffness, foot y and z in the hip frame (N/m). Default 500.
    pub kp_flight: f64,
    /// Flight task-space damping (N s/m). Default 50.
    pub kd_flight: f64,
    /// Raibert foot placement gain (s): desired foot y = gain * forward speed. Default 0.1.
    pub raibert_gain: f64,
    /// Extra foot placement per unit speed error (s): `(v - v_cmd) * gain`. Default 0.05.
    pub raibert_error_gain: f64,
    /// Foot height below the hip in flight (m). Default -0.15.
    pub foot_height: f64,
    /// Duration of the stance force profile (s). Default 0.15.
    pub stance_time: f64,
    /// Peak of the vertical stance force (N); sets the hop height. Default 80.
    pub vertical_peak: f64,
    /// Horizontal force peak at zero commanded speed (N); the regulator adds to it.
    /// Default 0.
    pub horizontal_peak_offset: f64,
    /// Feed-forward of the horizontal peak per commanded speed (N s/m). Default 12.
    pub horizontal_peak_per_speed: f64,
    /// Integral gain of the per-hop speed regulator on the horizontal peak (N per m/s of error
    /// per hop). Default 4.
    pub speed_gain: f64,
    /// Limit of the horizontal peak magnitude (N). Default 40.
    pub horizontal_peak_limit: f64,
    /// Stance joint stiffness (N m/rad). Default 0.03.
    pub kp_stance: f64,
    /// Stance joint damping (N m s/rad). Default 0.08.
    pub kd_stance: f64,
    /// Stance joint posture target (hip, knee) (rad). Default (pi/3, -pi/2).
    pub q_stance: [f64; 2],
    /// Duration of the aerial-to-stance torque blend after touchdown (s). Default 0.01.
    pub blend_time: f64,
    /// Add the back-EMF term `kv N w_hat` to the voltage map. Default false (as in the paper's
    /// experiments).
    pub back_emf_compensation: bool,
    /// Cut-off of the filtered derivative used when the source gives no velocity (rad/s).
    /// Default 60.
    pub velocity_filter_cutoff: f64,
    /// Commanded forward speed (m/s). Default 1.0.
    pub speed_command: f64,
    /// In flight, a contact that persists this long starts a new stance even if the sensor was
    /// not seen open (the leg rests on the ground after a stance that did not lift it) (s).
    /// Default 0.1.
    pub rearm_time: f64,
}

impl Default for HoppingParams {
    fn default() -> Self {
        Self {
            period: 1e-3,
            kp_flight: 500.0,
            kd_flight: 50.0,
            raibert_gain: 0.1,
            raibert_error_gain: 0.05,
            foot_height: -0.15,
            stance_time: 0.15,
            vertical_peak: 80.0,
            horizontal_peak_offset: 0.0,
            horizontal_peak_per_speed: 12.0,
            speed_gain: 4.0,
            horizontal_peak_limit: 40.0,
            kp_stance: 0.03,
            kd_stance: 0.08,
            q_stance: [std::f64::consts::FRAC_PI_3, -std::f64::consts::FRAC_PI_2],
            blend_time: 0.01,
            back_emf_compensation: false,
            velocity_filter_cutoff: 60.0,
            speed_command: 1.0,
            rearm_time: 0.1,
        }
    }
}

impl HoppingParams {
    /// Checks every field against its limits; the error names the field.
    pub fn validate(&self) -> Result<(), ControlError> {
        let check = |name: &'static str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(ControlError::BadParameter {
                    name,
                    reason: format!("{v} is outside [{lo}, {hi}]"),
                })
            }
        };
        check("period", self.period, 1e-5, 0.1)?;
        check("kp_flight", self.kp_flight, 0.0, 5000.0)?;
        check("kd_flight", self.kd_flight, 0.0, 500.0)?;
        check("raibert_gain", self.raibert_gain, -1.0, 1.0)?;
        check("raibert_error_gain", self.raibert_error_gain, -1.0, 1.0)?;
        check("foot_height", self.foot_height, -0.26, -0.05)?;
        check("stance_time", self.stance_time, 0.02, 1.0)?;
        check("vertical_peak", self.vertical_peak, 0.0, 300.0)?;
        check(
            "horizontal_peak_offset",
            self.horizontal_peak_offset,
            -100.0,
            100.0,
        )?;
        check(
            "horizontal_peak_per_speed",
            self.horizontal_peak_per_speed,
            -100.0,
            100.0,
        )?;
        check("speed_gain", self.speed_gain, -100.0, 100.0)?;
        check(
            "horizontal_peak_limit",
            self.horizontal_peak_limit,
            0.0,
            200.0,
        )?;
        check("kp_stance", self.kp_stance, 0.0, 10.0)?;
        check("kd_stance", self.kd_stance, 0.0, 10.0)?;
        check("q_stance[0]", self.q_stance[0], -3.2, 3.2)?;
        check("q_stance[1]", self.q_stance[1], -3.2, 3.2)?;
        check("blend_time", self.blend_time, 0.0, 0.2)?;
        check(
            "velocity_filter_cutoff",
            self.velocity_filter_cutoff,
            0.1,
            5000.0,
        )?;
        check("speed_command", self.speed_command, -3.0, 3.0)?;
        check("rearm_time", self.rearm_time, 0.0, 10.0)?;
        Ok(())
    }
}

/// Contact phase as the controller sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlPhase {
    /// Not started, or stopped: zero volts.
    Idle,
    /// Foot in the air.
    Flight,
    /// Foot on the ground.
    Stance,
}

/// One control period's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerInput {
    /// Time of the measurement (ns).
    pub t_ns: u64,
    /// Joint positions (boom_yaw, boom_pitch, hip, knee) (rad); the gantry joints are `None`
    /// on a robot without gantry encoders.
    pub q_gantry: Option<[f64; 2]>,
    /// Hip and knee positions (rad).
    pub q_leg: [f64; 2],
    /// Joint velocities (same layout) if the source measures them.
    pub dq_gantry: Option<[f64; 2]>,
    /// Hip and knee velocities if the source gives them.
    pub dq_leg: Option<[f64; 2]>,
    /// Foot contact.
    pub in_contact: bool,
}

/// One control period's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutput {
    /// Motor voltages, hip and knee (V).
    pub volts: [f64; 2],
    /// Joint torque command before the voltage map (N m).
    pub torque: [f64; 2],
    /// Phase.
    pub phase: ControlPhase,
    /// Forward speed estimate used by the regulator (m/s).
    pub speed_estimate: f64,
    /// Horizontal force peak in use (N).
    pub horizontal_peak: f64,
    /// Hops completed (liftoffs seen).
    pub hops: u32,
}

/// The hopping controller.
#[derive(Debug, Clone)]
pub struct HoppingController {
    model: Arc<HoppyModel>,
    params: HoppingParams,
    phase: ControlPhase,
    t_touchdown_ns: u64,
    velocity: [FilteredDerivative; 4],
    last_t_ns: Option<u64>,
    horizontal_peak: f64,
    speed_estimate: f64,
    // Per-hop speed measurement: sum and count of samples since the last liftoff (gantry), or
    // over the stance (stance estimate).
    speed_sum: f64,
    speed_samples: u32,
    hops: u32,
    // A new touchdown counts only after the contact sensor has been seen open in flight, so
    // that a stance ended by its timer does not restart while the foot is still down.
    armed: bool,
}

impl HoppingController {
    /// A controller for `model`; validates the parameters.
    pub fn new(model: Arc<HoppyModel>, params: HoppingParams) -> Result<Self, ControlError> {
        params.validate()?;
        let filter = FilteredDerivative::new(
            params.velocity_filter_cutoff,
            params.period,
            Discretization::Tustin,
        )
        .map_err(|e| ControlError::BadParameter {
            name: "velocity_filter_cutoff",
            reason: e.to_string(),
        })?;
        let horizontal_peak = Self::feed_forward_peak(&params);
        Ok(Self {
            model,
            velocity: [filter; 4],
            params,
            phase: ControlPhase::Idle,
            t_touchdown_ns: 0,
            last_t_ns: None,
            horizontal_peak,
            speed_estimate: 0.0,
            speed_sum: 0.0,
            speed_samples: 0,
            hops: 0,
            armed: true,
        })
    }

    fn feed_forward_peak(p: &HoppingParams) -> f64 {
        (p.horizontal_peak_offset + p.horizontal_peak_per_speed * p.speed_command)
            .clamp(-p.horizontal_peak_limit, p.horizontal_peak_limit)
    }

    /// Current parameters.
    pub fn params(&self) -> &HoppingParams {
        &self.params
    }

    /// Replaces the parameters live (validated; on error nothing changes). A new speed command
    /// re-seeds the horizontal peak from the feed-forward map.
    pub fn set_params(&mut self, params: HoppingParams) -> Result<(), ControlError> {
        params.validate()?;
        if params.velocity_filter_cutoff != self.params.velocity_filter_cutoff
            || params.period != self.params.period
        {
            let f = FilteredDerivative::new(
                params.velocity_filter_cutoff,
                params.period,
                Discretization::Tustin,
            )
            .map_err(|e| ControlError::BadParameter {
                name: "velocity_filter_cutoff",
                reason: e.to_string(),
            })?;
            self.velocity = [f; 4];
        }
        let reseed = params.speed_command != self.params.speed_command
            || params.horizontal_peak_per_speed != self.params.horizontal_peak_per_speed
            || params.horizontal_peak_offset != self.params.horizontal_peak_offset;
        self.params = params;
        if reseed {
            self.horizontal_peak = Self::feed_forward_peak(&self.params);
        }
        Ok(())
    }

    /// Sets the commanded forward speed (m/s), e.g. from `/cmd_speed`.
    pub fn set_speed_command(&mut self, speed: f64) -> Result<(), ControlError> {
        let mut p = self.params.clone();
        p.speed_command = speed;
        self.set_params(p)
    }

    /// Phase.
    pub fn phase(&self) -> ControlPhase {
        self.phase
    }

    /// Starts (or restarts) the controller in flight.
    pub fn start(&mut self) {
        self.phase = ControlPhase::Flight;
        self.last_t_ns = None;
        for f in &mut self.velocity {
            f.reset();
        }
    }

    /// Stops the controller: zero volts from now on until [`Self::start`].
    pub fn stop(&mut self) -> ControllerOutput {
        self.phase = ControlPhase::Idle;
        self.output([0.0; 2], [0.0; 2])
    }

    fn output(&self, volts: [f64; 2], torque: [f64; 2]) -> ControllerOutput {
        ControllerOutput {
            volts,
            torque,
            phase: self.phase,
            speed_estimate: self.speed_estimate,
            horizontal_peak: self.horizontal_peak,
            hops: self.hops,
        }
    }

    /// One control period. Non-finite inputs give zero volts and an error.
    pub fn process(&mut self, input: &ControllerInput) -> Result<ControllerOutput, ControlError> {
        if self.phase == ControlPhase::Idle {
            return Ok(self.output([0.0; 2], [0.0; 2]));
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&input.q_leg)
            || !input.q_gantry.is_none_or(|g| finite(&g))
            || !input.dq_leg.is_none_or(|v| finite(&v))
            || !input.dq_gantry.is_none_or(|v| finite(&v))
        {
            return Err(ControlError::BadInput {
                reason: "non-finite joint state".into(),
            });
        }
        let q = Vector4::new(
            input.q_gantry.map_or(0.0, |g| g[0]),
            input.q_gantry.map_or(0.0, |g| g[1]),
            input.q_leg[0],
            input.q_leg[1],
        );
        let dq = self.velocities(input, &q);
        self.last_t_ns = Some(input.t_ns);

        // Contact FSM: touchdown on the sensor, liftoff when the stance profile has run its
        // course (as the paper's controller) or the sensor opens.
        let since_touchdown = input.t_ns.saturating_sub(self.t_touchdown_ns) as f64 * 1e-9;
        match (self.phase, input.in_contact) {
            (ControlPhase::Flight, true)
                if self.armed
                    || since_touchdown >= self.params.stance_time + self.params.rearm_time =>
            {
                self.phase = ControlPhase::Stance;
                self.t_touchdown_ns = input.t_ns;
                self.armed = false;
            }
            (ControlPhase::Flight, false) => self.armed = true,
            (ControlPhase::Stance, false) => {
                self.phase = ControlPhase::Flight;
                self.armed = true;
                self.end_of_hop();
            }
            (ControlPhase::Stance, true) if since_touchdown >= self.params.stance_time => {
                self.phase = ControlPhase::Flight;
                self.end_of_hop();
            }
            _ => {}
        }

        let j: Matrix2<f64> = self.model.foot_jacobian_in_hip(&q);
        let dq34 = Vector2::new(dq[2], dq[3]);
        let speed_now = match input.q_gantry {
            Some(_) => Some(dq[0] * self.model.boom_radius()),
            None => None,
        };
        // Per-hop speed samples: the whole cycle with gantry encoders, the stance otherwise
        // (hip speed = minus the foot's velocity relative to the hip while the foot is planted).
        match (speed_now, self.phase) {
            (Some(v), _) => {
                self.speed_sum += v;
                self.speed_samples += 1;
            }
            (None, ControlPhase::Stance) => {
                self.speed_sum += -(j * dq34)[0];
                self.speed_samples += 1;
            }
            _ => {}
        }
        let v_for_placement = speed_now.unwrap_or(self.speed_estimate);

        let u_flight = self.flight_torque(&q, &j, &dq34, v_for_placement);
        let torque = match self.phase {
            ControlPhase::Stance => {
                let dt = input.t_ns.saturating_sub(self.t_touchdown_ns) as f64 * 1e-9;
                let u_stance = self.stance_torque(&q, &j, &dq34, dt);
                let a = if self.params.blend_time > 0.0 {
                    (dt / self.params.blend_time).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                u_stance * a + u_flight * (1.0 - a)
            }
            _ => u_flight,
        };
        let volts = [0, 1].map(|k| {
            self.model.motor(Actuator::ALL[k]).volts_for_torque(
                torque[k],
                dq[2 + k],
                self.params.back_emf_compensation,
            )
        });
        Ok(self.output(volts, [torque[0], torque[1]]))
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

    fn end_of_hop(&mut self) {
        self.hops += 1;
        if self.speed_samples > 0 {
            self.speed_estimate = self.speed_sum / f64::from(self.speed_samples);
            let p = &self.params;
            let err = p.speed_command - self.speed_estimate;
            self.horizontal_peak = (self.horizontal_peak + p.speed_gain * err)
                .clamp(-p.horizontal_peak_limit, p.horizontal_peak_limit);
        }
        self.speed_sum = 0.0;
        self.speed_samples = 0;
    }

    fn flight_torque(
        &self,
        q: &Vector4<f64>,
        j: &Matrix2<f64>,
        dq34: &Vector2<f64>,
        speed: f64,
    ) -> Vector2<f64> {
        let p = &self.params;
        let y_d = p.raibert_gain * speed + p.raibert_error_gain * (speed - p.speed_command);
        let p_d = Vector2::new(y_d, p.foot_height);
        let foot = self.model.foot_in_hip(q);
        let f = (p_d - foot) * p.kp_flight - (j * dq34) * p.kd_flight;
        j.transpose() * f
    }

    fn stance_torque(
        &self,
        q: &Vector4<f64>,
        j: &Matrix2<f64>,
        dq34: &Vector2<f64>,
        t_since_touchdown: f64,
    ) -> Vector2<f64> {
        let p = &self.params;
        let s = (t_since_touchdown / p.stance_time).clamp(0.0, 1.0);
        let shape = bezier(&UNIT_BUMP, s);
        let f = Vector2::new(self.horizontal_peak * shape, p.vertical_peak * shape);
        let q34 = Vector2::new(q[2], q[3]);
        -(j.transpose() * f) + (Vector2::from(p.q_stance) - q34) * p.kp_stance - dq34 * p.kd_stance
    }
}
