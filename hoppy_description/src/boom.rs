//! The boom's geometry as the controllers and the simulator need it: the boom radius that turns
//! the gantry rate into forward speed, and the hip point's Jacobian (kicks on the boom, apex).

use nalgebra::Matrix3x4;

use crate::hoppy::{HoppyModel, Q};

/// Index of the boom pitch joint, the last joint that moves the hip axis.
const BOOM_PITCH: usize = 1;

impl HoppyModel {
    /// Boom radius `Rboom` (m): horizontal distance from the yaw axis to the hip axis along the
    /// boom at the zero pose (the spec's LB); forward speed is `dq1 * Rboom`.
    pub fn boom_radius(&self) -> f64 {
        self.hip_position(&Q::zeros()).x
    }

    /// Jacobian (3x4) of the hip axis point (frame 2 origin), world.
    pub fn hip_jacobian(&self, q: &Q) -> Matrix3x4<f64> {
        let kin = self.kinematics(q);
        let hip = self.hip_position(q);
        kin.jacobian_of_world_point(Some(BOOM_PITCH), &hip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boom_radius_is_lb_and_hip_jacobian_matches_finite_differences() {
        let m = HoppyModel::packaged().expect("model");
        assert!((m.boom_radius() - 0.556).abs() < 1e-12);
        let q = Q::new(0.3, -0.2, 1.0, -1.4);
        let j = m.hip_jacobian(&q);
        let h = 1e-6;
        for c in 0..4 {
            let mut qp = q;
            let mut qm = q;
            qp[c] += h;
            qm[c] -= h;
            let fd = (m.hip_position(&qp) - m.hip_position(&qm)) / (2.0 * h);
            assert!((fd - j.column(c)).norm() < 1e-8, "column {c}");
        }
    }
}
