//! What the page needs to know about the robot, computed from the URDF: the frames to draw,
//! the boom radius, the actuator torque-speed polygons as vertex lists, and the forward
//! kinematics of one joint state (world points and side-view coordinates).

use hoppy_description::motor::TorquePolygon;
use hoppy_description::{Actuator, HoppyModel, HoppyParams, Q};
use nalgebra::{Rotation3, Vector3};
use serde::Serialize;

use crate::Result;

/// The robot as the page draws it.
#[derive(Debug, Clone)]
pub struct ViewModel {
    model: HoppyModel,
    info: ModelInfo,
}

/// The static part, sent to each page once.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ModelInfo {
    /// Robot name from the URDF.
    pub robot: String,
    /// Joint names in state order (boom yaw, boom pitch, hip, knee).
    pub joints: Vec<String>,
    /// Frame (link) names, root to tip; [`Pose::points`] follows this order, plus the toe point.
    pub frames: Vec<String>,
    /// Boom radius (m): forward speed is `dq[0] * boom_radius`.
    pub boom_radius: f64,
    /// Hip and knee torque-speed polygons, vertices `(speed rad/s, torque N m)` in order.
    pub polygons: Vec<PolygonInfo>,
    /// Index in [`ModelInfo::frames`] of the frame whose origin is the hip axis.
    pub hip_frame: usize,
}

/// One actuator's feasible set.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PolygonInfo {
    /// Joint name.
    pub joint: String,
    /// Index of the joint in the state.
    pub index: usize,
    /// Vertices `(w, tau)`, counter-clockwise.
    pub vertices: Vec<[f64; 2]>,
}

/// Forward kinematics of one configuration.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Pose {
    /// World positions (m) of every frame origin, then the toe contact point.
    pub points: Vec<[f64; 3]>,
    /// Side view: `(s, z)` per point, `s` the distance along the boom's circle (m, forward
    /// positive: `-(Rboom q_yaw + tangential offset)`), `z` the height.
    pub side: Vec<[f64; 2]>,
}

impl ViewModel {
    /// The model of `urdf` with the packaged parameters.
    pub fn from_urdf(urdf: &str) -> Result<Self> {
        let model = HoppyModel::from_urdf_str(urdf, HoppyParams::packaged()?)?;
        Ok(Self::from_model(model, urdf))
    }

    /// The packaged robot.
    pub fn packaged() -> Result<Self> {
        Self::from_urdf(hoppy_description::PACKAGED_URDF)
    }

    fn from_model(model: HoppyModel, urdf: &str) -> Self {
        let frames: Vec<String> = model
            .kinematics(&Q::zeros())
            .frame_poses()
            .into_iter()
            .map(|(n, _)| n.to_string())
            .collect();
        let hip = model.hip_position(&Q::zeros());
        let poses = model.kinematics(&Q::zeros()).frame_poses();
        let hip_frame = poses
            .iter()
            .position(|(_, t)| (t.translation - hip).norm() < 1e-9)
            .unwrap_or(0);
        let joints: Vec<String> = model.joint_names().iter().map(|s| s.to_string()).collect();
        let actuated = model.actuated_joints();
        let polygons = [Actuator::Hip, Actuator::Knee]
            .iter()
            .zip(actuated)
            .map(|(a, index)| PolygonInfo {
                joint: joints.get(index).cloned().unwrap_or_default(),
                index,
                vertices: polygon_vertices(&model.motor(*a).polygon),
            })
            .collect();
        let robot = robot_name(urdf);
        let info = ModelInfo {
            robot,
            joints,
            frames,
            boom_radius: model.boom_radius(),
            polygons,
            hip_frame,
        };
        Self { model, info }
    }

    /// The static description.
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// Forward kinematics of `q` (state order).
    pub fn pose(&self, q: &[f64; 4]) -> Pose {
        let qv = Q::from(*q);
        let kin = self.model.kinematics(&qv);
        let mut points: Vec<Vector3<f64>> = kin
            .frame_poses()
            .into_iter()
            .map(|(_, t)| t.translation)
            .collect();
        points.push(self.model.toe_position(&qv));
        let unyaw = Rotation3::from_axis_angle(&Vector3::z_axis(), -q[0]);
        let r = self.info.boom_radius;
        let side = points
            .iter()
            .map(|p| {
                let b = unyaw * p;
                [-(r * q[0] + b.y), p.z]
            })
            .collect();
        Pose {
            points: points.iter().map(|p| [p.x, p.y, p.z]).collect(),
            side,
        }
    }
}

fn robot_name(urdf: &str) -> String {
    urdf.split("<robot")
        .nth(1)
        .and_then(|rest| rest.split("name=\"").nth(1))
        .and_then(|rest| rest.split('"').next())
        .unwrap_or("robot")
        .to_string()
}

/// The vertices of a bounded polygon `A [w; tau] <= b`, counter-clockwise: every pairwise
/// intersection of the boundary lines that satisfies all rows, sorted by angle around their
/// centroid, duplicates removed.
pub fn polygon_vertices(p: &TorquePolygon) -> Vec<[f64; 2]> {
    let rows = p.rows();
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for i in 0..rows.len() {
        for j in i + 1..rows.len() {
            let (a, b) = (rows[i], rows[j]);
            let det = a.speed_coeff * b.torque_coeff - a.torque_coeff * b.speed_coeff;
            if det.abs() < 1e-12 {
                continue;
            }
            let w = (a.bound * b.torque_coeff - a.torque_coeff * b.bound) / det;
            let tau = (a.speed_coeff * b.bound - a.bound * b.speed_coeff) / det;
            let ok = rows
                .iter()
                .all(|r| r.speed_coeff * w + r.torque_coeff * tau <= r.bound + 1e-9);
            if ok
                && w.is_finite()
                && tau.is_finite()
                && !pts
                    .iter()
                    .any(|q| (q[0] - w).abs() < 1e-9 && (q[1] - tau).abs() < 1e-9)
            {
                pts.push([w, tau]);
            }
        }
    }
    if pts.is_empty() {
        return pts;
    }
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    pts.sort_by(|a, b| {
        let ta = (a[1] - cy).atan2(a[0] - cx);
        let tb = (b[1] - cy).atan2(b[0] - cx);
        ta.total_cmp(&tb)
    });
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_polygon_is_a_parallelogram_inside_itself() {
        // |tau| <= 4, |tau + 0.1 w| <= 3: a parallelogram.
        let p = TorquePolygon::symmetric(4.0, 0.1, 3.0);
        let v = polygon_vertices(&p);
        assert_eq!(v.len(), 4, "{v:?}");
        for [w, tau] in &v {
            assert!(p.contains(*w, *tau));
        }
        // Counter-clockwise: positive shoelace area.
        let area: f64 = (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        assert!(area > 0.0);
    }

    #[test]
    fn model_info_reads_the_urdf() {
        let m = ViewModel::packaged().unwrap();
        let info = m.info();
        assert_eq!(info.joints[2], "hip_joint");
        assert_eq!(info.polygons.len(), 2);
        assert_eq!(info.polygons[0].joint, "hip_joint");
        assert!(info.polygons.iter().all(|p| p.vertices.len() >= 3));
        assert!(info.frames.iter().any(|f| f == "toe_link"));
        assert!((info.boom_radius - 0.556).abs() < 1e-9);
        assert!(info.hip_frame > 0);
    }

    #[test]
    fn side_view_follows_the_boom_and_the_toe_hangs_below_the_hip() {
        let m = ViewModel::packaged().unwrap();
        let a = m.pose(&[0.0, 0.0, 0.3, -0.6]);
        let b = m.pose(&[-0.5, 0.0, 0.3, -0.6]);
        let hip = m.info().hip_frame;
        let toe = a.points.len() - 1;
        // Yawing by -0.5 rad moves everything forward by Rboom * 0.5 in the side view.
        for i in 0..a.side.len() {
            assert!((b.side[i][0] - a.side[i][0] - 0.5 * 0.556).abs() < 1e-9);
            assert!((b.side[i][1] - a.side[i][1]).abs() < 1e-9);
        }
        assert!(a.side[toe][1] < a.side[hip][1] - 0.1);
        // World points keep their distance from the yaw axis under yaw.
        let r = |p: [f64; 3]| (p[0] * p[0] + p[1] * p[1]).sqrt();
        assert!((r(a.points[toe]) - r(b.points[toe])).abs() < 1e-9);
    }
}
