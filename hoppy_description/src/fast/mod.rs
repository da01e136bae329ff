//! A fast dynamics kernel for the simulator's inner loop.
//!
//! [`FastChain<N>`] is precomputed once from a generic [`Chain<N>`] (any serial chain of
//! revolute, continuous and fixed joints parsed from a URDF) plus the gravity vector and one
//! tracked point (for HOPPY the toe). [`FastChain::terms`] then evaluates, in one allocation-free
//! forward pass and one backward pass over fixed-size arrays, everything a simulator step needs:
//!
//! - forward kinematics of the joint frames (one `sin_cos` per joint),
//! - the mass matrix `M(q)` by the composite rigid body algorithm (CRBA),
//! - the bias `C(q, dq) dq + G(q)` by the recursive Newton-Euler algorithm (RNEA),
//! - the tracked point's position, velocity, Jacobian and `dJ/dt dq`.
//!
//! The kinematics are done in the world frame (the point's Jacobian needs world axes and
//! origins); the dynamics in body frames, Featherstone style: body inertias are constants
//! there, and the transform across a joint whose origin has no rotation and whose axis is a
//! coordinate axis is a plane rotation (four products per vector) plus a translation. Each
//! joint's transform type is dispatched once per pass step, so the step is compiled for it.
//! Joints with rotated origins or skew axes take a general 3x3 path.
//!
//! The results equal the generic [`Chain`] path to rounding (about 1e-15 relative; the tests
//! in `tests/fast_kernel.rs` check 1e-12 at random states, for HOPPY and a 5-joint arm with
//! rotated origins and skew axes). The per-quantity methods ([`FastChain::mass_matrix`],
//! [`FastChain::bias`], ...) run the same code as [`FastChain::terms`], so their results are
//! bit-identical to the combined call.
//!
//! # Examples
//!
//! ```
//! use hoppy_description::fast::FastChain;
//! use hoppy_description::{HoppyModel, Q, TOE_LINK};
//! use nalgebra::Vector3;
//!
//! let model = HoppyModel::packaged()?;
//! let chain = model.chain();
//! let toe = chain.frame_id(TOE_LINK)?;
//! let gravity = Vector3::new(0.0, 0.0, -9.81);
//! let fast = FastChain::new(chain, &gravity, toe, &Vector3::zeros());
//!
//! let (q, dq) = (Q::new(0.3, 0.1, 1.0, -1.6), Q::new(1.0, -0.5, 2.0, -3.0));
//! let terms = fast.terms(&q, &dq);
//! let kin = chain.kinematics(&q);
//! let generic_m = kin.mass_matrix();
//! let generic_bias = kin.motion(&dq, None).inverse_dynamics(&gravity);
//! assert!((terms.mass_matrix - generic_m).abs().max() < 1e-14);
//! assert!((terms.bias - generic_bias).abs().max() < 1e-12);
//! assert_eq!(terms.mass_matrix, fast.mass_matrix(&q)); // same code, same bits
//! # Ok::<(), hoppy_description::DescriptionError>(())
//! ```

mod boom_leg;
mod pass;

pub use boom_leg::{BoomLeg, BoomLegStep};
pub use pass::{FastFrames, FastTerms};

use nalgebra::{Matrix3, SVector, Vector3};

use crate::chain::{Chain, FrameId};
use crate::urdf::BodyInertia;

/// Entries of a derived origin rotation or axis closer than this to an exact identity or
/// coordinate axis are snapped to it (they are rounding residue of the zero-pose kinematics).
const SNAP: f64 = 1e-14;

/// The elementary rotation of a joint, specialised for the coordinate axes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LocalAxis {
    X,
    Y,
    Z,
    /// Any other unit axis `a`: `R = I c + K s + a a^T (1 - c)`, `K = [a]x`.
    General {
        axis: Vector3<f64>,
        cross: Matrix3<f64>,
        outer: Matrix3<f64>,
    },
}

impl LocalAxis {
    /// Classifies a unit axis given in the joint frame.
    fn new(axis: Vector3<f64>) -> Self {
        let near = |e: Vector3<f64>| (axis - e).amax() < SNAP;
        if near(Vector3::x()) {
            LocalAxis::X
        } else if near(Vector3::y()) {
            LocalAxis::Y
        } else if near(Vector3::z()) {
            LocalAxis::Z
        } else {
            let axis = axis.normalize();
            LocalAxis::General {
                axis,
                cross: axis.cross_matrix(),
                outer: axis * axis.transpose(),
            }
        }
    }

    /// `(rj Rot(q), rj a)`: the body rotation and the world axis, for the joint frame's
    /// rotation `rj` and `(s, c) = sin_cos(q)`.
    #[inline(always)]
    fn apply(&self, rj: &Matrix3<f64>, s: f64, c: f64) -> (Matrix3<f64>, Vector3<f64>) {
        let (c0, c1, c2) = (rj.column(0), rj.column(1), rj.column(2));
        match self {
            LocalAxis::X => (
                Matrix3::from_columns(&[c0.into(), c1 * c + c2 * s, c2 * c - c1 * s]),
                c0.into(),
            ),
            LocalAxis::Y => (
                Matrix3::from_columns(&[c0 * c - c2 * s, c1.into(), c0 * s + c2 * c]),
                c1.into(),
            ),
            LocalAxis::Z => (
                Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into()]),
                c2.into(),
            ),
            LocalAxis::General { axis, cross, outer } => {
                let rot = Matrix3::identity() * c + cross * s + outer * (1.0 - c);
                (rj * rot, rj * axis)
            }
        }
    }
}

/// The constant data of one moving joint and its body, in the parent body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FastJoint {
    /// Rotation of the joint frame in the parent body frame; `None` when it is the identity.
    origin_rotation: Option<Matrix3<f64>>,
    /// Joint origin in the parent body frame, m.
    origin_translation: Vector3<f64>,
    /// The joint axis (in the joint frame, which is also the body frame's axis).
    axis: LocalAxis,
    /// Body mass, kg.
    mass: f64,
    /// Centre of mass in the body frame, m.
    com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body frame, kg m^2.
    inertia_com: Matrix3<f64>,
    /// First moment of mass `m c` in the body frame, kg m.
    first_moment: Vector3<f64>,
    /// Rotational inertia about the body origin, body frame, kg m^2.
    inertia: Matrix3<f64>,
}

impl FastJoint {
    fn new(
        origin_rotation: Matrix3<f64>,
        origin_translation: Vector3<f64>,
        axis: Vector3<f64>,
        body: &BodyInertia,
    ) -> Self {
        let identity = (origin_rotation - Matrix3::identity()).amax() < SNAP;
        let c = body.com;
        let m = body.mass;
        // parallel axis to the body origin: I_o = I_c + m (|c|^2 I - c c^T)
        let inertia =
            body.inertia + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        Self {
            origin_rotation: (!identity).then_some(origin_rotation),
            origin_translation,
            axis: LocalAxis::new(axis),
            mass: m,
            com: c,
            inertia_com: body.inertia,
            first_moment: c * m,
            inertia,
        }
    }
}

/// Where the tracked point sits.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    /// Fixed in the root frame at this position (it never moves).
    Root(Vector3<f64>),
    /// Fixed on a moving body, at `offset` in that body's frame.
    Body { body: usize, offset: Vector3<f64> },
}

/// The fast kernel of an `N`-joint serial chain: constant data precomputed from a [`Chain<N>`],
/// the gravity vector and one tracked point. See the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct FastChain<const N: usize> {
    joints: [FastJoint; N],
    gravity: Vector3<f64>,
    anchor: Anchor,
}

impl<const N: usize> FastChain<N> {
    /// Precomputes the kernel of `chain` for gravity `gravity` (root frame, m/s^2) and the
    /// point `point` given in the coordinates of `frame` (a link of `chain`).
    ///
    /// The joint origins, axes and body inertias are read back from the chain's own zero-pose
    /// kinematics, so the kernel works for any chain the generic model accepts. Panics if
    /// `frame` comes from another, larger chain (as [`crate::Kinematics::frame_pose`]).
    pub fn new(
        chain: &Chain<N>,
        gravity: &Vector3<f64>,
        frame: FrameId,
        point: &Vector3<f64>,
    ) -> Self {
        let kin = chain.kinematics(&SVector::zeros());
        let joints = std::array::from_fn(|i| {
            let (r_parent, p_parent) = match i.checked_sub(1) {
                None => (Matrix3::identity(), Vector3::zeros()),
                Some(p) => {
                    let b = kin.body_pose(p);
                    (b.rotation, b.translation)
                }
            };
            // At q = 0 each joint's own rotation is exactly the identity, so the joint frame
            // is the body frame and the parent-relative origin follows from two poses.
            let jf = kin.joint_frame_pose(i);
            let body = chain.body_inertia(i).unwrap_or_else(BodyInertia::zero);
            FastJoint::new(
                r_parent.transpose() * jf.rotation,
                r_parent.transpose() * (jf.translation - p_parent),
                jf.rotation.transpose() * kin.joint_axis(i),
                &body,
            )
        });
        let world = kin.frame_pose(frame).apply(point);
        let anchor = match chain.frame_body(frame) {
            None => Anchor::Root(world),
            Some(body) => {
                let b = kin.body_pose(body);
                Anchor::Body {
                    body,
                    offset: b.rotation.transpose() * (world - b.translation),
                }
            }
        };
        Self {
            joints,
            gravity: *gravity,
            anchor,
        }
    }

    /// The gravity vector the bias is computed for, root frame, m/s^2.
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// The moving body the tracked point is fixed on (`None`: the root).
    pub fn point_body(&self) -> Option<usize> {
        match self.anchor {
            Anchor::Root(_) => None,
            Anchor::Body { body, .. } => Some(body),
        }
    }
}
