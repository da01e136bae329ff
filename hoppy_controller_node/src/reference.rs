//! The reference controller of the original simulator (spec section 5): task-space PD with
//! Raibert foot placement in flight, a Bezier force profile plus soft joint PD in stance.
//!
//! It is a pure function of time, state and contact phase, so the simulator can evaluate it at
//! every evaluation of the dynamics exactly as the original does.

use hoppy_description::HoppyModel;
use nalgebra::{Matrix2, Vector2, Vector4};
use serde::{Deserialize, Serialize};

use crate::bezier::bezier;

/// Gains and profiles of the reference controller; defaults are the original simulator's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReferenceGains {
    /// Flight task-space stiffness on the foot, y and z in the hip frame (N/m). Default 150.
    pub kp_flight: [f64; 2],
    /// Flight task-space damping (N s/m). Default 5.
    pub kd_flight: [f64; 2],
    /// Raibert foot placement gain: desired foot y = `raibert_gain * vx` (s). Default 0.1.
    pub raibert_gain: f64,
    /// Desired foot height below the hip in flight (m). Default -0.15.
    pub foot_height: f64,
    /// Nominal stance duration of the force profile (s). Default 0.35.
    pub stance_time: f64,
    /// Bezier coefficients of the stance force along the hip frame's y axis (N).
    /// Default (0, 0, -25, 0, 0).
    pub force_y_bezier: Vec<f64>,
    /// Bezier coefficients of the stance force along z (N). Default (0, 20, 100, 0, 0).
    pub force_z_bezier: Vec<f64>,
    /// Stance joint stiffness, hip and knee (N m/rad). Default 0.03.
    pub kp_stance: f64,
    /// Stance joint damping (N m s/rad). Default 0.08.
    pub kd_stance: f64,
    /// Stance joint posture target (hip, knee) (rad). Default (pi/3, -pi/2).
    pub q_stance: [f64; 2],
}

impl Default for ReferenceGains {
    fn default() -> Self {
        Self {
            kp_flight: [150.0; 2],
            kd_flight: [5.0; 2],
            raibert_gain: 0.1,
            foot_height: -0.15,
            stance_time: 0.35,
            force_y_bezier: vec![0.0, 0.0, -25.0, 0.0, 0.0],
            force_z_bezier: vec![0.0, 20.0, 100.0, 0.0, 0.0],
            kp_stance: 0.03,
            kd_stance: 0.08,
            q_stance: [std::f64::consts::FRAC_PI_3, -std::f64::consts::FRAC_PI_2],
        }
    }
}

/// The reference controller.
#[derive(Debug, Clone)]
pub struct ReferenceController {
    /// Gains.
    pub gains: ReferenceGains,
    boom_radius: f64,
}

impl ReferenceController {
    /// A controller for `model` with `gains`.
    pub fn new(model: &HoppyModel, gains: ReferenceGains) -> Self {
        Self {
            gains,
            boom_radius: model.boom_radius(),
        }
    }

    /// Joint torques (hip, knee) before saturation, at time `t` (s) in state `(q, dq)`;
    /// `touchdown` is the time of the touchdown that started the current stance, `None` in
    /// flight.
    pub fn torque(
        &self,
        model: &HoppyModel,
        t: f64,
        q: &Vector4<f64>,
        dq: &Vector4<f64>,
        touchdown: Option<f64>,
    ) -> [f64; 2] {
        self.torque_with_foot(t, q, dq, touchdown, &model.foot_in_hip_with_jacobian(q))
    }

    /// [`Self::torque`] with the foot `(y, z)` in the hip frame and its Jacobian already
    /// known (from the simulator's step terms at the same state: the same bits as
    /// [`HoppyModel::foot_in_hip_with_jacobian`], without computing them again).
    pub fn torque_with_foot(
        &self,
        t: f64,
        q: &Vector4<f64>,
        dq: &Vector4<f64>,
        touchdown: Option<f64>,
        (p, j): &(Vector2<f64>, Matrix2<f64>),
    ) -> [f64; 2] {
        let (p, j) = (*p, *j);
        let g = &self.gains;
        let dq34 = Vector2::new(dq[2], dq[3]);
        let u = match touchdown {
            None => {
                let vx = dq[0] * self.boom_radius;
                let p_d = Vector2::new(g.raibert_gain * vx, g.foot_height);
                let v = j * dq34;
                let f = Vector2::new(
                    g.kp_flight[0] * (p_d[0] - p[0]) - g.kd_flight[0] * v[0],
                    g.kp_flight[1] * (p_d[1] - p[1]) - g.kd_flight[1] * v[1],
                );
                j.transpose() * f
            }
            Some(t_td) => {
                let s = ((t - t_td) / g.stance_time).clamp(0.0, 1.0);
                let f = Vector2::new(bezier(&g.force_y_bezier, s), bezier(&g.force_z_bezier, s));
                let q34 = Vector2::new(q[2], q[3]);
                let qd = Vector2::from(g.q_stance);
                -(j.transpose() * f) + (qd - q34) * g.kp_stance - dq34 * g.kd_stance
            }
        };
        [u[0], u[1]]
    }
}
