//! URDF → serial-chain description: every check on the input lives here.
//!
//! [`parse_chain`] reads a URDF with `urdf-rs` and turns it into a [`ChainSpec`]: the moving
//! joints from root to tip with their fixed offsets, the rigid-body data lumped per moving
//! body, and every link as a named frame. Ignored URDF content: visual and collision geometry,
//! materials, `<dynamics>`, `<mimic>`, `<calibration>`, `<safety_controller>`, transmissions
//! and any other extension element (`urdf-rs` drops unknown elements).

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Vector3};

use crate::error::DescriptionError;

/// A rigid transform: rotation matrix and translation (`x_parent = R x_child + t`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Rotation of the child frame in the parent frame.
    pub rotation: Matrix3<f64>,
    /// Origin of the child frame in the parent frame, m.
    pub translation: Vector3<f64>,
}

impl Transform {
    /// The identity transform.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    /// Maps a point given in the child frame into the parent frame.
    pub fn apply(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * point + self.translation
    }

    /// The same transform as an `Isometry3` (unit quaternion + translation), e.g. for TF.
    ///
    /// # Examples
    ///
    /// ```
    /// use hoppy_description::urdf::Transform;
    /// use nalgebra::{Rotation3, Vector3};
    ///
    /// let t = Transform {
    ///     rotation: Rotation3::from_euler_angles(0.1, -0.2, 0.3).into_inner(),
    ///     translation: Vector3::new(1.0, 2.0, 3.0),
    /// };
    /// let p = Vector3::new(0.5, -0.5, 0.25);
    /// let iso = t.to_isometry();
    /// assert!((iso.transform_point(&p.into()).coords - t.apply(&p)).norm() < 1e-15);
    /// ```
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let rotation = nalgebra::UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(self.rotation),
        );
        nalgebra::Isometry3::from_parts(self.translation.into(), rotation)
    }
}

/// Mass, centre of mass and rotational inertia of one rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass, kg (zero for a massless frame).
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the body frame's axes, kg m^2.
    pub inertia: Matrix3<f64>,
}

impl BodyInertia {
    /// A body without mass.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// This body seen from a frame in which its own frame has pose `pose`.
    pub fn transformed(&self, pose: &Transform) -> Self {
        Self {
            mass: self.mass,
            com: pose.apply(&self.com),
            inertia: pose.rotation * self.inertia * pose.rotation.transpose(),
        }
    }

    /// The two bodies rigidly joined (both given in the same frame), by the parallel-axis
    /// theorem about the combined centre of mass.
    pub fn combined(&self, other: &Self) -> Self {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return Self::zero();
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |b: &Self| {
            let d = b.com - com;
            b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        Self {
            mass,
            com,
            inertia: shift(self) + shift(other),
        }
    }
}

/// How a moving joint was declared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MovingKind {
    /// `revolute`, with its `<limit>` (rad, N m, rad/s).
    Revolute {
        /// Lower position limit, rad.
        lower: f64,
        /// Upper position limit, rad.
        upper: f64,
        /// Effort limit, N m.
        effort: f64,
        /// Velocity limit, rad/s.
        velocity: f64,
    },
    /// `continuous`: revolute without position limits.
    Continuous,
}

/// One moving (revolute or continuous) joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingJoint {
    /// The joint's URDF name.
    pub name: String,
    /// The joint's child link (the body it moves).
    pub child_link: String,
    /// Pose of the joint frame in the previous moving body's frame (or the root frame), at
    /// zero joint angle: every fixed joint in between composed with this joint's `<origin>`.
    pub origin: Transform,
    /// Unit rotation axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Declared type and limits.
    pub kind: MovingKind,
    /// Rigid-body data of the body moved by this joint, every link rigidly attached to it
    /// (fixed joints) lumped in, in the body frame.
    pub body: BodyInertia,
}

/// A link as a named frame rigidly attached to a moving body (or the root).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSpec {
    /// The link's name.
    pub name: String,
    /// Index of the moving body it is attached to; `None` for the root.
    pub body: Option<usize>,
    /// Pose of the link frame in that body's frame.
    pub offset: Transform,
}

/// A URDF serial chain after validation, independent of the number of joints.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainSpec {
    /// The robot's name.
    pub robot: String,
    /// The root link's name (the world frame of the model).
    pub root: String,
    /// Moving joints from the root to the tip.
    pub joints: Vec<MovingJoint>,
    /// Every link, in chain order.
    pub frames: Vec<FrameSpec>,
}

/// URDF roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
fn rpy_matrix(rpy: &[f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

/// The lowest point (smallest z, in the link's frame) of a link's collision shapes: boxes,
/// cylinders, capsules and spheres at any origin; meshes are not looked at. `None` without
/// such a shape or with a non-finite value.
pub(crate) fn lowest_collision_z(link: &urdf_rs::Link) -> Option<f64> {
    let mut lowest: Option<f64> = None;
    for c in &link.collision {
        let r = rpy_matrix(&c.origin.rpy);
        // How far each local axis reaches down: |R[2][i]| per unit of extent along it.
        let down = |i: usize| r[(2, i)].abs();
        let across_z = (1.0 - r[(2, 2)] * r[(2, 2)]).max(0.0).sqrt();
        let reach = match &c.geometry {
            urdf_rs::Geometry::Box { size } => (0..3).map(|i| down(i) * size[i] / 2.0).sum(),
            urdf_rs::Geometry::Cylinder { radius, length } => {
                down(2) * length / 2.0 + radius * across_z
            }
            urdf_rs::Geometry::Capsule { radius, length } => down(2) * length / 2.0 + radius,
            urdf_rs::Geometry::Sphere { radius } => *radius,
            urdf_rs::Geometry::Mesh { .. } => continue,
        };
        let z = c.origin.xyz[2] - reach;
        if !z.is_finite() {
            return None;
        }
        lowest = Some(lowest.map_or(z, |l: f64| l.min(z)));
    }
    lowest
}

fn check_finite(element: &str, what: &'static str, values: &[f64]) -> Result<(), DescriptionError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(DescriptionError::NonFinite {
            element: element.to_owned(),
            what,
            value,
        }),
        None => Ok(()),
    }
}

fn pose(p: &urdf_rs::Pose, element: &str) -> Result<Transform, DescriptionError> {
    check_finite(element, "origin xyz", &p.xyz[..])?;
    check_finite(element, "origin rpy", &p.rpy[..])?;
    Ok(Transform {
        rotation: rpy_matrix(&p.rpy),
        translation: Vector3::from(*p.xyz),
    })
}

/// Validates one link's `<inertial>`; a link without one (all zero) is a massless frame.
fn link_inertia(link: &urdf_rs::Link) -> Result<BodyInertia, DescriptionError> {
    let element = format!("link {}", link.name);
    let i = &link.inertial.inertia;
    let m = link.inertial.mass.value;
    check_finite(&element, "mass", &[m])?;
    check_finite(
        &element,
        "inertia",
        &[i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz],
    )?;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let origin = pose(&link.inertial.origin, &element)?;
    if m == 0.0 && tensor.iter().all(|&v| v == 0.0) {
        return Ok(BodyInertia::zero());
    }
    if m <= 0.0 {
        return Err(DescriptionError::NonPositiveMass {
            link: link.name.clone(),
            mass: m,
        });
    }
    let min_eigenvalue = SymmetricEigen::new(tensor).eigenvalues.min();
    if min_eigenvalue <= 0.0 {
        return Err(DescriptionError::InertiaNotPositiveDefinite {
            link: link.name.clone(),
            min_eigenvalue,
        });
    }
    Ok(BodyInertia {
        mass: m,
        com: origin.translation,
        inertia: origin.rotation * tensor * origin.rotation.transpose(),
    })
}

pub(crate) fn joint_type_name(t: &urdf_rs::JointType) -> &'static str {
    match t {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
}

/// Parses URDF text into a validated serial chain.
///
/// Errors name the element and the problem: unparsable XML, duplicate or missing links,
/// unsupported joint types, zero axes, non-positive masses, non-positive-definite inertias,
/// branching chains, several roots or cycles.
pub fn parse_chain(urdf: &str) -> Result<ChainSpec, DescriptionError> {
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| DescriptionError::UrdfParse {
        message: e.to_string(),
    })?;
    chain_from_robot(&robot)
}

/// Validates an already parsed `urdf_rs::Robot` into a serial chain (see [`parse_chain`]).
pub fn chain_from_robot(robot: &urdf_rs::Robot) -> Result<ChainSpec, DescriptionError> {
    let mut links: HashMap<&str, &urdf_rs::Link> = HashMap::new();
    for link in &robot.links {
        if links.insert(link.name.as_str(), link).is_some() {
            return Err(DescriptionError::DuplicateName {
                kind: "link",
                name: link.name.clone(),
            });
        }
    }
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    let mut children_of: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    let mut parents_of: HashMap<&str, Vec<&str>> = HashMap::new();
    for joint in &robot.joints {
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(DescriptionError::DuplicateName {
                kind: "joint",
                name: joint.name.clone(),
            });
        }
        for (link, role) in [(&joint.parent.link, "parent"), (&joint.child.link, "child")] {
            if !links.contains_key(link.as_str()) {
                return Err(DescriptionError::MissingLink {
                    link: link.clone(),
                    required_by: format!("joint {} ({role})", joint.name),
                });
            }
        }
        children_of
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(joint);
        parents_of
            .entry(joint.child.link.as_str())
            .or_default()
            .push(joint.name.as_str());
    }
    for link in &robot.links {
        if let Some(parents) = parents_of.get(link.name.as_str()) {
            if parents.len() > 1 {
                return Err(DescriptionError::MultipleParents {
                    link: link.name.clone(),
                    parents: parents.iter().map(|s| s.to_string()).collect(),
                });
            }
        }
    }
    for link in &robot.links {
        if let Some(children) = children_of.get(link.name.as_str()) {
            if children.len() > 1 {
                return Err(DescriptionError::BranchingChain {
                    link: link.name.clone(),
                    children: children.iter().map(|j| j.name.clone()).collect(),
                });
            }
        }
    }
    let roots: Vec<&urdf_rs::Link> = robot
        .links
        .iter()
        .filter(|l| !parents_of.contains_key(l.name.as_str()))
        .collect();
    let [root] = roots.as_slice() else {
        return Err(DescriptionError::BadRoot {
            roots: roots.iter().map(|l| l.name.clone()).collect(),
            unreachable: Vec::new(),
        });
    };

    // Walk root -> tip, lumping fixed links into the current moving body.
    let mut joints: Vec<MovingJoint> = Vec::new();
    let mut frames = vec![FrameSpec {
        name: root.name.clone(),
        body: None,
        offset: Transform::identity(),
    }];
    // Validate the root's inertial too (its mass does not enter the dynamics).
    link_inertia(root)?;
    let mut current_body: Option<usize> = None;
    let mut offset = Transform::identity(); // current link frame in the current body frame
    let mut link_name = root.name.as_str();
    while let Some(children) = children_of.get(link_name) {
        let joint = children[0];
        let child = links[joint.child.link.as_str()];
        let element = format!("joint {}", joint.name);
        let origin = pose(&joint.origin, &element)?;
        let inertia = link_inertia(child)?;
        match joint.joint_type {
            urdf_rs::JointType::Fixed => {
                offset = offset.compose(&origin);
                if let Some(b) = current_body {
                    let lumped = inertia.transformed(&offset);
                    joints[b].body = joints[b].body.combined(&lumped);
                }
                frames.push(FrameSpec {
                    name: child.name.clone(),
                    body: current_body,
                    offset,
                });
            }
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                check_finite(&element, "axis", &joint.axis.xyz[..])?;
                let axis = Vector3::from(*joint.axis.xyz);
                let norm = axis.norm();
                if norm <= 1e-12 {
                    return Err(DescriptionError::BadAxis {
                        joint: joint.name.clone(),
                        norm,
                    });
                }
                let kind = if joint.joint_type == urdf_rs::JointType::Revolute {
                    let l = &joint.limit;
                    MovingKind::Revolute {
                        lower: l.lower,
                        upper: l.upper,
                        effort: l.effort,
                        velocity: l.velocity,
                    }
                } else {
                    MovingKind::Continuous
                };
                joints.push(MovingJoint {
                    name: joint.name.clone(),
                    child_link: child.name.clone(),
                    origin: offset.compose(&origin),
                    axis: axis / norm,
                    kind,
                    body: inertia,
                });
                current_body = Some(joints.len() - 1);
                offset = Transform::identity();
                frames.push(FrameSpec {
                    name: child.name.clone(),
                    body: current_body,
                    offset,
                });
            }
            ref other => {
                return Err(DescriptionError::UnsupportedJointType {
                    joint: joint.name.clone(),
                    joint_type: joint_type_name(other).to_owned(),
                    expected:
                        "the serial-chain model supports only revolute, continuous and fixed joints",
                })
            }
        }
        link_name = child.name.as_str();
    }
    if frames.len() != robot.links.len() {
        // Links unreachable from the single root form a separate cycle.
        let reached: Vec<&str> = frames.iter().map(|f| f.name.as_str()).collect();
        return Err(DescriptionError::BadRoot {
            roots: vec![root.name.clone()],
            unreachable: robot
                .links
                .iter()
                .filter(|l| !reached.contains(&l.name.as_str()))
                .map(|l| l.name.clone())
                .collect(),
        });
    }
    Ok(ChainSpec {
        robot: robot.name.clone(),
        root: root.name.clone(),
        joints,
        frames,
    })
}
