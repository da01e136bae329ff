//! A generic serial chain of revolute joints (fixed joints lumped), built from a URDF.
//!
//! [`Chain<N>`] holds the constant data of an `N`-joint chain in fixed-size arrays;
//! [`Chain::kinematics`] evaluates the forward kinematics once for a configuration and returns a
//! [`Kinematics`] from which positions, Jacobians, the mass matrix (CRBA), gravity, the
//! Coriolis matrix, energies and the centre of mass follow; [`Kinematics::motion`] adds the
//! velocity pass, from which the RNEA bias, point velocities and `dJ/dt dq` follow. Nothing is
//! specific to HOPPY here: any serial chain of revolute, continuous and fixed joints works.
//!
//! All quantities are in the root link's frame (the "world"); body `i` is the link moved by
//! the `i`-th moving joint, with its origin on the joint axis.

mod dynamics;
mod kinematics;

pub use kinematics::{Kinematics, Motion};

use nalgebra::{Matrix3, Vector3};

use crate::error::DescriptionError;
use crate::urdf::{parse_chain, BodyInertia, ChainSpec, FrameSpec, MovingKind, Transform};

/// Index of a frame (a URDF link) of a [`Chain`], from [`Chain::frame_id`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId(usize);

/// How the elementary rotation of a joint is evaluated (exactly for the coordinate axes).
#[derive(Debug, Clone, Copy, PartialEq)]
enum AxisKind {
    X,
    Y,
    Z,
    General,
}

/// The constant data of one moving joint and the body it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
struct JointData {
    /// Joint frame in the parent body frame (rotation, exactly identity flagged).
    origin: Transform,
    origin_is_translation: bool,
    axis: Vector3<f64>,
    axis_kind: AxisKind,
    body: BodyInertia,
}

impl JointData {
    /// `r * rotation(q)`, with the elementary rotations done column-wise (12 products
    /// instead of 27).
    #[inline]
    fn rotate(&self, r: &Matrix3<f64>, q: f64) -> Matrix3<f64> {
        let (s, c) = q.sin_cos();
        let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
        match self.axis_kind {
            // R Rx = [c0, c c1 + s c2, -s c1 + c c2]
            AxisKind::X => Matrix3::from_columns(&[c0.into(), c1 * c + c2 * s, c2 * c - c1 * s]),
            // R Ry = [c c0 - s c2, c1, s c0 + c c2]
            AxisKind::Y => Matrix3::from_columns(&[c0 * c - c2 * s, c1.into(), c0 * s + c2 * c]),
            // R Rz = [c c0 + s c1, -s c0 + c c1, c2]
            AxisKind::Z => Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into()]),
            AxisKind::General => r * self.rotation(q),
        }
    }

    /// Rotation of the body frame relative to the joint frame at angle `q`.
    #[inline]
    fn rotation(&self, q: f64) -> Matrix3<f64> {
        let (s, c) = q.sin_cos();
        match self.axis_kind {
            AxisKind::X => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
            AxisKind::Y => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
            AxisKind::Z => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            AxisKind::General => {
                let a = self.axis;
                let k = a.cross_matrix();
                Matrix3::identity() * c + k * s + a * a.transpose() * (1.0 - c)
            }
        }
    }
}

/// A serial chain with `N` moving (revolute or continuous) joints, parsed from a URDF.
///
/// # Examples
///
/// ```
/// use hoppy_description::chain::Chain;
/// use nalgebra::{Vector1, Vector3};
///
/// // A pendulum: 1 kg point-like bob 0.5 m below a y-axis hinge.
/// let urdf = r#"<robot name="pendulum">
///   <link name="world"/>
///   <joint name="hinge" type="continuous">
///     <parent link="world"/><child link="rod"/><axis xyz="0 1 0"/>
///   </joint>
///   <link name="rod"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
///     <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>
/// </robot>"#;
/// let chain = Chain::<1>::from_urdf_str(urdf)?;
/// let kin = chain.kinematics(&Vector1::new(0.0));
/// let m = kin.mass_matrix();
/// assert!((m[(0, 0)] - (0.25 + 1e-6)).abs() < 1e-12); // m l^2 + I_yy
/// let g = kin.gravity(&Vector3::new(0.0, 0.0, -9.81));
/// assert!(g[0].abs() < 1e-12); // hanging straight down: no gravity torque
/// # Ok::<(), hoppy_description::DescriptionError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Chain<const N: usize> {
    robot: String,
    root: String,
    joints: [JointData; N],
    joint_names: Vec<String>,
    joint_kinds: Vec<MovingKind>,
    frames: Vec<FrameSpec>,
    total_mass: f64,
}

impl<const N: usize> Chain<N> {
    /// Parses URDF text into an `N`-joint chain (see [`crate::urdf::parse_chain`] for the
    /// checks); [`DescriptionError::DofMismatch`] if the chain has another number of moving
    /// joints.
    pub fn from_urdf_str(urdf: &str) -> Result<Self, DescriptionError> {
        Self::from_spec(&parse_chain(urdf)?)
    }

    /// Builds the chain from an already validated [`ChainSpec`].
    pub fn from_spec(spec: &ChainSpec) -> Result<Self, DescriptionError> {
        if spec.joints.len() != N {
            return Err(DescriptionError::DofMismatch {
                expected: N,
                found: spec.joints.len(),
            });
        }
        let joints = std::array::from_fn(|i| {
            let j = &spec.joints[i];
            let axis_kind = if j.axis == Vector3::x() {
                AxisKind::X
            } else if j.axis == Vector3::y() {
                AxisKind::Y
            } else if j.axis == Vector3::z() {
                AxisKind::Z
            } else {
                AxisKind::General
            };
            JointData {
                origin: j.origin,
                origin_is_translation: j.origin.rotation == Matrix3::identity(),
                axis: j.axis,
                axis_kind,
                body: j.body,
            }
        });
        Ok(Self {
            robot: spec.robot.clone(),
            root: spec.root.clone(),
            joints,
            joint_names: spec.joints.iter().map(|j| j.name.clone()).collect(),
            joint_kinds: spec.joints.iter().map(|j| j.kind).collect(),
            frames: spec.frames.clone(),
            total_mass: spec.joints.iter().map(|j| j.body.mass).sum(),
        })
    }

    /// The URDF robot name.
    pub fn robot_name(&self) -> &str {
        &self.robot
    }

    /// The root link: the frame all results are expressed in.
    pub fn root_name(&self) -> &str {
        &self.root
    }

    /// Names of the moving joints, root to tip (the order of `q`).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Declared type and limits of moving joint `i`, or `None` if `i >= N`.
    pub fn joint_kind(&self, i: usize) -> Option<MovingKind> {
        self.joint_kinds.get(i).copied()
    }

    /// Index of the moving joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }

    /// The frame of the link called `name`.
    pub fn frame_id(&self, name: &str) -> Result<FrameId, DescriptionError> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId)
            .ok_or_else(|| DescriptionError::UnknownFrame {
                frame: name.to_owned(),
            })
    }

    /// Names of every link frame, root to tip (index = [`FrameId`] order).
    pub fn frame_names(&self) -> impl Iterator<Item = &str> {
        self.frames.iter().map(|f| f.name.as_str())
    }

    /// The moving body a frame is attached to (`None`: the root, which never moves).
    pub fn frame_body(&self, frame: FrameId) -> Option<usize> {
        self.frames[frame.0].body
    }

    /// Rigid-body data of body `i` (fixed links lumped in), in its own frame, or `None` if
    /// `i >= N`.
    pub fn body_inertia(&self, i: usize) -> Option<BodyInertia> {
        self.joints.get(i).map(|j| j.body)
    }

    /// Sum of the moving bodies' masses, kg (links fixed to the root are not included).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }
}
