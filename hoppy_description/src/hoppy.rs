//! The HOPPY layer: the 4-joint chain of the packaged URDF plus the actuator, spring and
//! contact models, with fixed-size types for the simulator's inner loop.

use nalgebra::{Matrix2, Matrix2x4, Matrix3x4, Matrix4, Matrix4x2, Vector2, Vector3, Vector4};

use crate::chain::{Chain, FrameId, Kinematics};
use crate::error::DescriptionError;
use crate::fast::{BoomLeg, FastChain};
use crate::motor::Motor;
use crate::params::{Actuator, HoppyParams};
use crate::urdf::{chain_from_robot, joint_type_name, MovingKind};

/// Joint configuration (or velocity, torque) `(boom_yaw, boom_pitch, hip, knee)`.
pub type Q = Vector4<f64>;

/// The four joints, in the order of [`Q`] (HOPPY_MODEL.md section 1).
pub const JOINT_NAMES: [&str; 4] = [
    "boom_yaw_joint",
    "boom_pitch_joint",
    "hip_joint",
    "knee_joint",
];

/// The link at the foot contact point.
pub const TOE_LINK: &str = "toe_link";

/// Index of the hip joint in [`Q`]; its pre-rotation frame is the spec's frame 2.
const HIP: usize = 2;

/// The stance contact frame of spec section 4 for a touchdown point `pf`: `x` radial
/// `(pf_x, pf_y, 0)/|.|`, `z` up, `y = z x x`. The constraint holds the toe's `y` and `z`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactFrame {
    /// Unit radial direction (may slide), world frame.
    pub x: Vector3<f64>,
    /// Unit tangential direction (held), world frame.
    pub y: Vector3<f64>,
    /// Unit vertical direction (held), world frame.
    pub z: Vector3<f64>,
}

impl ContactFrame {
    /// The frame for touchdown point `pf`. If `pf` lies on the post axis (horizontal distance
    /// below 1e-12 m, impossible for HOPPY whose boom is 0.556 m long) the radial direction
    /// defaults to world `x`.
    pub fn at_touchdown(pf: &Vector3<f64>) -> Self {
        let r = pf.x.hypot(pf.y);
        let x = if r > 1e-12 {
            Vector3::new(pf.x / r, pf.y / r, 0.0)
        } else {
            Vector3::x()
        };
        Self {
            x,
            y: Vector3::new(-x.y, x.x, 0.0),
            z: Vector3::z(),
        }
    }

    /// The 2x3 selection of the held directions (rows `y^T`, `z^T`).
    pub fn held_rows(&self) -> nalgebra::Matrix2x3<f64> {
        nalgebra::Matrix2x3::from_rows(&[self.y.transpose(), self.z.transpose()])
    }
}

/// Contact terms of one stance step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactTerms {
    /// Contact constraint Jacobian `Jhc` (2x4).
    pub jacobian: Matrix2x4<f64>,
    /// `dJhc/dt dq` (2).
    pub jdot_dq: Vector2<f64>,
}

/// Everything one simulator step needs, computed with one forward-kinematics and one
/// velocity pass ([`HoppyModel::step_terms`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepTerms {
    /// `M(q)` without rotor inertia (add [`HoppyModel::rotor_inertia`]).
    pub mass_matrix: Matrix4<f64>,
    /// `C(q, dq) dq + G(q)`.
    pub bias: Q,
    /// Toe position, world, m.
    pub toe_position: Vector3<f64>,
    /// The toe `(y, z)` in the hip frame and its Jacobian in `(q3, q4)`: the same bits as
    /// [`HoppyModel::foot_in_hip_with_jacobian`], for a controller evaluated with the dynamics.
    pub foot_in_hip: (Vector2<f64>, Matrix2<f64>),
    /// Contact terms, when a touchdown point was given (the toe's Jacobian and `dJ dq` are
    /// computed only then).
    pub contact: Option<ContactTerms>,
}

/// The HOPPY model: rigid-body dynamics from the URDF, actuators, spring and contact from the
/// parameters.
///
/// # Examples
///
/// ```
/// use hoppy_description::{HoppyModel, Q};
/// use std::f64::consts::PI;
///
/// let model = HoppyModel::packaged()?;
/// let q = Q::new(0.0, 0.0, PI / 3.0, -PI / 2.0);
/// let toe = model.toe_position(&q);
/// assert!((toe.y - 0.0496303870).abs() < 1e-9); // HOPPY_MODEL.md section 1
/// let m = model.mass_matrix(&q);
/// assert!(m.cholesky().is_some());
/// # Ok::<(), hoppy_description::DescriptionError>(())
/// ```
#[derive(Debug, Clone)]
pub struct HoppyModel {
    chain: Chain<4>,
    /// The same chain as a fast kernel tracking the toe (the hot-path methods use it when
    /// the closed form does not apply).
    fast: FastChain<4>,
    /// The closed form of the chain ([`BoomLeg`]), when the URDF has HOPPY's shape (the
    /// packaged one does): what the hot-path methods use.
    closed: Option<BoomLeg>,
    params: HoppyParams,
    toe: FrameId,
    toe_body: usize,
    toe_offset: Vector3<f64>,
    gravity: Vector3<f64>,
    actuated: [usize; 2],
    spring_joint: usize,
    motors: [Motor; 2],
    rotor_inertia: Matrix4<f64>,
    back_emf_damping: Matrix4<f64>,
    actuation: Matrix4x2<f64>,
    /// How far the hip's parent link (the boom's motor housing) reaches below the hip axis, m.
    hip_clearance: Option<f64>,
}

impl HoppyModel {
    /// The packaged URDF and parameters ([`crate::PACKAGED_URDF`], [`crate::PACKAGED_PARAMS`]).
    pub fn packaged() -> Result<HoppyModel, DescriptionError> {
        Self::from_urdf_str(crate::PACKAGED_URDF, HoppyParams::packaged()?)
    }

    /// Builds the model from URDF text and parameters.
    ///
    /// The URDF must be a serial chain whose moving joints are exactly [`JOINT_NAMES`], in
    /// that order, all `revolute`, with a link [`TOE_LINK`] at the foot contact point; the
    /// parameters' actuator and spring joints must be among them.
    pub fn from_urdf_str(urdf: &str, params: HoppyParams) -> Result<HoppyModel, DescriptionError> {
        params.validate()?;
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| DescriptionError::UrdfParse {
            message: e.to_string(),
        })?;
        for name in JOINT_NAMES {
            let joint = robot
                .joints
                .iter()
                .find(|j| j.name == name)
                .ok_or_else(|| DescriptionError::MissingJoint {
                    joint: name.to_owned(),
                    required_by: "the HOPPY model".to_owned(),
                })?;
            if joint.joint_type != urdf_rs::JointType::Revolute {
                return Err(DescriptionError::UnsupportedJointType {
                    joint: name.to_owned(),
                    joint_type: joint_type_name(&joint.joint_type).to_owned(),
                    expected: "every HOPPY joint must be revolute",
                });
            }
        }
        if !robot.links.iter().any(|l| l.name == TOE_LINK) {
            return Err(DescriptionError::MissingLink {
                link: TOE_LINK.to_owned(),
                required_by: "the HOPPY model (foot contact point)".to_owned(),
            });
        }
        // The housing the hip motor sits in: the collision shapes of the hip joint's parent
        // link, measured down from the hip axis (at the link's zero pose).
        let hip_clearance = robot
            .joints
            .iter()
            .find(|j| j.name == JOINT_NAMES[HIP])
            .and_then(|j| {
                let parent = robot.links.iter().find(|l| l.name == j.parent.link)?;
                let lowest = crate::urdf::lowest_collision_z(parent)?;
                Some(j.origin.xyz[2] - lowest)
            })
            .filter(|c| *c > 0.0);
        let spec = chain_from_robot(&robot)?;
        let chain = Chain::<4>::from_spec(&spec)?;
        for (index, (found, expected)) in chain.joint_names().iter().zip(JOINT_NAMES).enumerate() {
            if found != expected {
                return Err(DescriptionError::JointOrder {
                    index,
                    expected: expected.to_owned(),
                    found: found.clone(),
                });
            }
        }
        debug_assert!(
            (0..4).all(|i| matches!(chain.joint_kind(i), Some(MovingKind::Revolute { .. })))
        );
        let toe = chain.frame_id(TOE_LINK)?;
        let toe_body = chain
            .frame_body(toe)
            .ok_or_else(|| DescriptionError::MissingLink {
                link: TOE_LINK.to_owned(),
                required_by: "the HOPPY model (the toe must move with the leg)".to_owned(),
            })?;
        let toe_offset = {
            // toe origin in its body's frame
            let kin = chain.kinematics(&Q::zeros());
            let body = kin.body_pose(toe_body);
            let world = kin.frame_pose(toe).translation;
            body.rotation.transpose() * (world - body.translation)
        };
        let joint_of = |field: String, joint: &str| {
            chain
                .joint_index(joint)
                .ok_or_else(|| DescriptionError::UnknownJointParam {
                    field,
                    joint: joint.to_owned(),
                })
        };
        let actuated = [
            joint_of("actuators.hip.joint".into(), &params.actuators.hip.joint)?,
            joint_of("actuators.knee.joint".into(), &params.actuators.knee.joint)?,
        ];
        let spring_joint = joint_of("spring.joint".into(), &params.spring.joint)?;
        let motors = Actuator::ALL.map(|a| params.motor(a));
        let mut rotor_inertia = Matrix4::zeros();
        let mut back_emf_damping = Matrix4::zeros();
        let mut actuation = Matrix4x2::zeros();
        for (col, (&j, motor)) in actuated.iter().zip(&motors).enumerate() {
            rotor_inertia[(j, j)] += motor.reflected_inertia();
            back_emf_damping[(j, j)] += motor.back_emf_damping();
            actuation[(j, col)] = 1.0;
        }
        let fast = FastChain::new(&chain, &params.gravity_vector(), toe, &Vector3::zeros());
        let closed = BoomLeg::from_chain(&fast);
        Ok(HoppyModel {
            gravity: params.gravity_vector(),
            chain,
            fast,
            closed,
            params,
            toe,
            toe_body,
            toe_offset,
            actuated,
            spring_joint,
            motors,
            rotor_inertia,
            back_emf_damping,
            actuation,
            hip_clearance,
        })
    }

    /// How far the hip motor housing (the collision shapes of the hip joint's parent link in
    /// the URDF) reaches below the hip axis, m; `None` when the URDF gives no such shape. The
    /// simulator's physical mode puts the body's ground contact there.
    pub fn hip_clearance(&self) -> Option<f64> {
        self.hip_clearance
    }

    /// The parameters (motor, spring, encoder, contact, ...).
    pub fn params(&self) -> &HoppyParams {
        &self.params
    }

    /// The underlying generic chain.
    pub fn chain(&self) -> &Chain<4> {
        &self.chain
    }

    /// The frame of [`TOE_LINK`].
    pub fn toe_frame(&self) -> FrameId {
        self.toe
    }

    /// Joint names in the order of [`Q`].
    pub fn joint_names(&self) -> [&str; 4] {
        let n = self.chain.joint_names();
        [&n[0], &n[1], &n[2], &n[3]]
    }

    /// Forward kinematics at `q`, for everything the shortcuts below do not cover.
    pub fn kinematics(&self, q: &Q) -> Kinematics<'_, 4> {
        self.chain.kinematics(q)
    }

    /// Joint-space mass matrix `M(q)`, without rotor inertia, kg m^2.
    pub fn mass_matrix(&self, q: &Q) -> Matrix4<f64> {
        match &self.closed {
            Some(c) => c.mass_matrix(q),
            None => self.fast.mass_matrix(q),
        }
    }

    /// True when the model runs the closed form of HOPPY's chain shape ([`BoomLeg`]) rather
    /// than the general fast kernel (both agree to rounding).
    pub fn uses_closed_form(&self) -> bool {
        self.closed.is_some()
    }

    /// Coriolis matrix `C(q, dq)` (Christoffel form: `dM/dt - 2C` is skew), N m s.
    pub fn coriolis_matrix(&self, q: &Q, dq: &Q) -> Matrix4<f64> {
        self.chain.kinematics(q).coriolis_matrix(dq)
    }

    /// Bias `C(q, dq) dq + G(q)`, N m.
    pub fn bias(&self, q: &Q, dq: &Q) -> Q {
        match &self.closed {
            Some(c) => c.step(q, dq, false).bias,
            None => self.fast.bias(q, dq),
        }
    }

    /// Inverse dynamics `M ddq + C dq + G` (no rotor inertia, no motor or spring), N m.
    pub fn inverse_dynamics(&self, q: &Q, dq: &Q, ddq: &Q) -> Q {
        let kin = self.chain.kinematics(q);
        kin.motion(dq, Some(ddq)).inverse_dynamics(&self.gravity)
    }

    /// Gravity torques `G(q)`, N m.
    pub fn gravity(&self, q: &Q) -> Q {
        self.chain.kinematics(q).gravity(&self.gravity)
    }

    /// Toe (foot contact point) position, world, m.
    pub fn toe_position(&self, q: &Q) -> Vector3<f64> {
        match &self.closed {
            Some(c) => c.point_position(q),
            None => self.fast.point_position(q),
        }
    }

    #[inline]
    fn toe_world(&self, kin: &Kinematics<'_, 4>) -> Vector3<f64> {
        let b = kin.body_pose(self.toe_body);
        b.rotation * self.toe_offset + b.translation
    }

    /// Toe Jacobian `d p_toe / d q` (3x4).
    pub fn toe_jacobian(&self, q: &Q) -> Matrix3x4<f64> {
        match &self.closed {
            Some(c) => c.point_jacobian(q),
            None => self.fast.point_jacobian(q),
        }
    }

    /// Toe velocity `J dq`, m/s.
    pub fn toe_velocity(&self, q: &Q, dq: &Q) -> Vector3<f64> {
        match &self.closed {
            Some(c) => c.terms(q, dq).point_velocity,
            None => self.fast.point_motion(q, dq).0,
        }
    }

    /// Toe `dJ/dt dq`, m/s^2.
    pub fn toe_jdot_dq(&self, q: &Q, dq: &Q) -> Vector3<f64> {
        match &self.closed {
            Some(c) => c.terms(q, dq).point_jdot_dq,
            None => self.fast.point_motion(q, dq).1,
        }
    }

    /// Time derivative `dJ/dt` of the toe Jacobian (3x4).
    pub fn toe_jacobian_dot(&self, q: &Q, dq: &Q) -> Matrix3x4<f64> {
        let kin = self.chain.kinematics(q);
        kin.motion(dq, None)
            .point_jacobian_dot(self.toe, &Vector3::zeros())
    }

    /// Hip axis position (origin of the spec's frame 2), world, m.
    pub fn hip_position(&self, q: &Q) -> Vector3<f64> {
        match &self.closed {
            Some(c) => c.hip_position(q),
            None => self.fast.frames(q).joint_frame_pose(HIP).translation,
        }
    }

    /// Height of the hip axis point (m) and its vertical rate (m/s).
    pub fn hip_height_and_rate(&self, q: &Q, dq: &Q) -> (f64, f64) {
        match &self.closed {
            Some(c) => c.hip_height_and_rate(q, dq),
            None => {
                let frames = self.fast.frames(q);
                let hip = frames.joint_frame_pose(HIP).translation;
                let jac = frames.jacobian_of_point(Some(HIP - 1), &hip);
                (hip.z, (jac * dq).z)
            }
        }
    }

    /// [`HoppyModel::foot_in_hip`] and [`HoppyModel::foot_jacobian_in_hip`] together (the
    /// same bits), from one kinematics pass.
    pub fn foot_in_hip_with_jacobian(&self, q: &Q) -> (Vector2<f64>, Matrix2<f64>) {
        match &self.closed {
            Some(c) => c.foot_in_hip(q[HIP], q[HIP + 1]),
            None => {
                let frames = self.fast.frames(q);
                let hip = frames.joint_frame_pose(HIP);
                let r = &hip.rotation;
                let j = frames.point_jacobian();
                let d = frames.point() - hip.translation;
                // Rows y, z of R^T (p - o) and of R^T J (columns q3, q4).
                let rt = |row: usize, v: &Vector3<f64>| {
                    r[(0, row)] * v[0] + r[(1, row)] * v[1] + r[(2, row)] * v[2]
                };
                let col = |c: usize| Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
                let (c3, c4) = (col(HIP), col(HIP + 1));
                (
                    Vector2::new(rt(1, &d), rt(2, &d)),
                    Matrix2::new(rt(1, &c3), rt(1, &c4), rt(2, &c3), rt(2, &c4)),
                )
            }
        }
    }

    /// `(y, z)` of the toe in the hip frame (spec frame 2: the hip joint's frame before its
    /// own rotation), m.
    pub fn foot_in_hip(&self, q: &Q) -> Vector2<f64> {
        self.foot_in_hip_with_jacobian(q).0
    }

    /// Jacobian (2x2) of [`HoppyModel::foot_in_hip`] with respect to `(q3, q4)`.
    pub fn foot_jacobian_in_hip(&self, q: &Q) -> Matrix2<f64> {
        self.foot_in_hip_with_jacobian(q).1
    }

    /// Stance contact constraint Jacobian `Jhc` (2x4) for touchdown point `pf` (spec
    /// section 4): rows `y^T J_toe`, `z^T J_toe` of the [`ContactFrame`].
    pub fn contact_jacobian(&self, q: &Q, pf: &Vector3<f64>) -> Matrix2x4<f64> {
        ContactFrame::at_touchdown(pf).held_rows() * self.toe_jacobian(q)
    }

    /// `dJhc/dt dq` (2) for touchdown point `pf` (the frame is fixed during stance).
    pub fn contact_jdot_dq(&self, q: &Q, dq: &Q, pf: &Vector3<f64>) -> Vector2<f64> {
        ContactFrame::at_touchdown(pf).held_rows() * self.toe_jdot_dq(q, dq)
    }

    /// `dJhc/dt` (2x4) for touchdown point `pf`.
    pub fn contact_jacobian_dot(&self, q: &Q, dq: &Q, pf: &Vector3<f64>) -> Matrix2x4<f64> {
        ContactFrame::at_touchdown(pf).held_rows() * self.toe_jacobian_dot(q, dq)
    }

    /// Centre of mass of the robot, world, m.
    pub fn com(&self, q: &Q) -> Vector3<f64> {
        self.chain.kinematics(q).com()
    }

    /// Kinetic energy of the links (no rotor), J.
    pub fn kinetic_energy(&self, q: &Q, dq: &Q) -> f64 {
        let kin = self.chain.kinematics(q);
        kin.motion(dq, None).kinetic_energy()
    }

    /// Gravitational potential energy (zero at height 0), J.
    pub fn potential_energy(&self, q: &Q) -> f64 {
        self.chain.kinematics(q).potential_energy(&self.gravity)
    }

    /// Reflected rotor inertia `Mr = I_rotor diag(0, 0, Nh^2, Nk^2)`, kg m^2.
    pub fn rotor_inertia(&self) -> Matrix4<f64> {
        self.rotor_inertia
    }

    /// Back-EMF damping `B_emf = diag(0, 0, kv kT Nh^2 / Rw, kv kT Nk^2 / Rw)`, N m s.
    pub fn back_emf_damping(&self) -> Matrix4<f64> {
        self.back_emf_damping
    }

    /// Actuation matrix `Be` (4x2): joint torques from `u = (u_hip, u_knee)`.
    pub fn actuation_matrix(&self) -> Matrix4x2<f64> {
        self.actuation
    }

    /// Indices in [`Q`] of the hip and knee actuators.
    pub fn actuated_joints(&self) -> [usize; 2] {
        self.actuated
    }

    /// The motor of one actuated joint.
    pub fn motor(&self, actuator: Actuator) -> &Motor {
        match actuator {
            Actuator::Hip => &self.motors[0],
            Actuator::Knee => &self.motors[1],
        }
    }

    /// Knee spring torque `(0, 0, 0, count (slope q4 + offset))`, N m.
    pub fn spring_torque(&self, q: &Q) -> Q {
        let mut tau = Q::zeros();
        tau[self.spring_joint] = self.params.spring.torque(q[self.spring_joint]);
        tau
    }

    /// Gravity vector, world, m/s^2.
    pub fn gravity_vector(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Everything one simulator step needs, in one pass: `M`, bias, toe position, and for a
    /// touchdown point `pf` the contact Jacobian `Jhc` and `dJhc dq`. Uses the closed form
    /// ([`BoomLeg`]) or the fast kernel ([`crate::fast`]); bit-identical to the individual
    /// methods ([`HoppyModel::mass_matrix`], [`HoppyModel::bias`], ...).
    pub fn step_terms(&self, q: &Q, dq: &Q, pf: Option<&Vector3<f64>>) -> StepTerms {
        let contact_of = |jac: &Matrix3x4<f64>, jdot: &Vector3<f64>, pf: &Vector3<f64>| {
            let rows = ContactFrame::at_touchdown(pf).held_rows();
            ContactTerms {
                jacobian: rows * jac,
                jdot_dq: rows * jdot,
            }
        };
        match &self.closed {
            Some(c) => {
                // Flight needs no toe motion.
                let t = c.step(q, dq, pf.is_some());
                StepTerms {
                    mass_matrix: t.mass_matrix,
                    bias: t.bias,
                    toe_position: t.point,
                    foot_in_hip: (t.foot_in_hip, t.foot_jacobian_in_hip),
                    contact: pf
                        .zip(t.point_motion)
                        .map(|(pf, (_, jac, jdot))| contact_of(&jac, &jdot, pf)),
                }
            }
            None => {
                let t = self.fast.terms(q, dq);
                StepTerms {
                    mass_matrix: t.mass_matrix,
                    bias: t.bias,
                    toe_position: t.point_position,
                    foot_in_hip: self.foot_in_hip_with_jacobian(q),
                    contact: pf.map(|pf| contact_of(&t.point_jacobian, &t.point_jdot_dq, pf)),
                }
            }
        }
    }

    /// [`HoppyModel::step_terms`] through the generic [`Chain`] path (shared [`Kinematics`]):
    /// the reference the fast kernel is tested and benchmarked against (equal to about 1e-15
    /// relative, not bit for bit).
    pub fn step_terms_generic(&self, q: &Q, dq: &Q, pf: Option<&Vector3<f64>>) -> StepTerms {
        let kin = self.chain.kinematics(q);
        let bodies = kin.world_bodies();
        let mass_matrix = kin.mass_matrix_with(&bodies);
        let motion = kin.motion(dq, None);
        let bias = motion.inverse_dynamics_with(&bodies, &self.gravity);
        let toe_position = self.toe_world(&kin);
        let toe_jacobian = kin.jacobian_of_world_point(Some(self.toe_body), &toe_position);
        let (_, toe_jdot_dq) = motion.world_point_motion(Some(self.toe_body), &toe_position);
        let contact = pf.map(|pf| {
            let rows = ContactFrame::at_touchdown(pf).held_rows();
            ContactTerms {
                jacobian: rows * toe_jacobian,
                jdot_dq: rows * toe_jdot_dq,
            }
        });
        StepTerms {
            mass_matrix,
            bias,
            toe_position,
            foot_in_hip: self.foot_in_hip_with_jacobian(q),
            contact,
        }
    }
}

#[cfg(test)]
mod hip_clearance_tests {
    use super::*;

    #[test]
    fn the_hip_clearance_comes_from_the_housings_collision_shapes() {
        // The packaged boom link: a 5 cm tall box centred on the hip axis (and a 1 cm boom).
        let m = HoppyModel::packaged().unwrap();
        assert!((m.hip_clearance().unwrap() - 0.025).abs() < 1e-12);
        let p = || HoppyParams::packaged().unwrap();
        // A taller housing, rotated a quarter turn about the boom: its y extent points down.
        let taller = crate::PACKAGED_URDF.replace(
            r#"<collision>
      <origin xyz="0.556 0.024 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.048 0.05"/></geometry>"#,
            r#"<collision>
      <origin xyz="0.556 0.024 0" rpy="1.5707963267948966 0 0"/>
      <geometry><box size="0.05 0.048 0.05"/></geometry>"#,
        );
        assert_ne!(taller, crate::PACKAGED_URDF);
        let m = HoppyModel::from_urdf_str(&taller, p()).unwrap();
        assert!((m.hip_clearance().unwrap() - 0.024).abs() < 1e-12);
        // Without collision shapes on the boom link: no clearance.
        let bare = crate::PACKAGED_URDF
            .replace("<collision>", "<!--")
            .replace("</collision>", "-->");
        let m = HoppyModel::from_urdf_str(&bare, p()).unwrap();
        assert_eq!(m.hip_clearance(), None);
    }
}
