//! A closed-form kernel for HOPPY's own chain shape: a yaw joint (z) carrying a pitch joint
//! (y) carrying a planar two-joint leg (x, x), the tracked point on the last body.
//!
//! [`FastChain`] walks any serial chain; this kernel is that same rigid-body algebra written
//! out once for this shape (2 510 instructions per call against 3 940, `sin_cos` included):
//!
//! - every spatial quantity is expressed in one basis, the boom's (body 2, the spec's frame
//!   2), about one point, the hip axis point. The yaw and pitch axes, the boom's inertia and
//!   the hip's twist are then constants or two-term vectors, and the leg bodies only turn
//!   about that basis' x axis (a plane rotation of their inertia, no general 3x3 products);
//! - the yaw post (body 1) drops out of the bias altogether (it turns about the vertical,
//!   so neither gravity nor its own velocity product has a moment about its axis) and adds a
//!   constant to `M[0][0]`;
//! - the results are rotated to the world once, at the end, for the tracked point only.
//!
//! [`BoomLeg::from_chain`] returns `None` for any other shape (rotated joint origins, other
//! axes, gravity off the yaw axis, the point on another body), and the model falls back to
//! the general kernel. The two agree to rounding (`tests/fast_kernel.rs` checks 1e-12).

use nalgebra::{Matrix2, Matrix3, Matrix3x4, Matrix4, Vector2, Vector3, Vector4};

use super::{Anchor, FastChain, FastJoint, FastTerms, LocalAxis};
use crate::trig::{sin_cos, sin_cos4};

type V3 = Vector3<f64>;

/// Spatial inertia about a reference point (in the kernel: the hip axis point, boom basis):
/// mass, first moment `m c` and the rotational inertia about that point.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Inertia {
    mass: f64,
    moment: V3,
    rot: Matrix3<f64>,
}

impl Inertia {
    fn of_body(j: &FastJoint) -> Self {
        Self {
            mass: j.mass,
            moment: j.first_moment,
            rot: j.inertia,
        }
    }

    /// Spatial momentum of the motion `(w, v)` (`v` the velocity at the reference point):
    /// `(I w + h x v, m v - h x w)`.
    #[inline(always)]
    fn momentum(&self, w: &V3, v: &V3) -> (V3, V3) {
        (
            self.rot * w + self.moment.cross(v),
            v * self.mass - self.moment.cross(w),
        )
    }

    /// The momentum of the hip twist `(x, 0)`.
    #[inline(always)]
    fn momentum_of_hip(&self) -> (V3, V3) {
        (self.rot.column(0).into(), -cross_x(&self.moment))
    }

    /// The momentum of the knee twist `(x, b)`, `b` with no x component.
    #[inline(always)]
    fn momentum_of_knee(&self, b: &V3) -> (V3, V3) {
        let h = &self.moment;
        (
            V3::from(self.rot.column(0)) - yz_cross(b, h),
            b * self.mass - cross_x(h),
        )
    }

    /// The momentum of the pitch twist `(y, b)`, `b` with no y component.
    #[inline(always)]
    fn momentum_of_pitch(&self, b: &V3) -> (V3, V3) {
        let h = &self.moment;
        let hb = V3::new(h.y * b.z, h.z * b.x - h.x * b.z, -h.y * b.x);
        (
            V3::from(self.rot.column(1)) + hb,
            b * self.mass - cross_y(h),
        )
    }

    /// The momentum of the yaw twist `(a, b)`, `a` with no y component.
    #[inline(always)]
    fn momentum_of_yaw(&self, a: &V3, b: &V3) -> (V3, V3) {
        let r = &self.rot;
        let ra = V3::from(r.column(0)) * a.x + V3::from(r.column(2)) * a.z;
        (
            ra + self.moment.cross(b),
            b * self.mass + xz_cross(a, &self.moment),
        )
    }

    /// The same body with its reference point moved by `-p` (the old point sits at `p` from
    /// the new one): `h' = h + m p`, `I' = I + 2 (h.p) 1 - h p^T - p h^T + m (|p|^2 1 - p p^T)`.
    #[inline(always)]
    fn about(&self, p: &V3) -> Self {
        let h = &self.moment;
        let m = self.mass;
        let diag = 2.0 * h.dot(p) + m * p.dot(p);
        // -h p^T - p h^T - m p p^T = -(h + m p) p^T - p h^T, symmetric: six entries.
        let hm = h + p * m;
        let e = |r: usize, c: usize| -(hm[r] * p[c] + p[r] * h[c]);
        let i = &self.rot;
        let (xx, yy, zz) = (
            i[(0, 0)] + diag + e(0, 0),
            i[(1, 1)] + diag + e(1, 1),
            i[(2, 2)] + diag + e(2, 2),
        );
        let (xy, xz, yz) = (
            i[(0, 1)] + e(0, 1),
            i[(0, 2)] + e(0, 2),
            i[(1, 2)] + e(1, 2),
        );
        Self {
            mass: m,
            moment: hm,
            rot: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// Turned by `Rx` with `(s, c) = sin_cos(angle)`: `h' = Rx h`, `I' = Rx I Rx^T`.
    #[inline(always)]
    fn turned_about_x(&self, s: f64, c: f64) -> Self {
        let i = &self.rot;
        let (ixx, ixy, ixz) = (i[(0, 0)], i[(0, 1)], i[(0, 2)]);
        let (iyy, iyz, izz) = (i[(1, 1)], i[(1, 2)], i[(2, 2)]);
        let (cc, ss, cs) = (c * c, s * s, c * s);
        let xy = c * ixy - s * ixz;
        let xz = s * ixy + c * ixz;
        let yy = cc * iyy - 2.0 * cs * iyz + ss * izz;
        let zz = ss * iyy + 2.0 * cs * iyz + cc * izz;
        let yz = cs * (iyy - izz) + (cc - ss) * iyz;
        Self {
            mass: self.mass,
            moment: rot_x(s, c, &self.moment),
            rot: Matrix3::new(ixx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    fn plus(&self, o: &Self) -> Self {
        Self {
            mass: self.mass + o.mass,
            moment: self.moment + o.moment,
            rot: self.rot + o.rot,
        }
    }

    /// The force this body needs for spatial acceleration `(al, a)` at velocity `(w, v)`:
    /// `I A + V x* (I V)`.
    #[inline(always)]
    fn force(&self, w: &V3, v: &V3, al: &V3, a: &V3) -> (V3, V3) {
        let (n_a, f_a) = self.momentum(al, a);
        let (n_v, f_v) = self.momentum(w, v);
        (n_a + w.cross(&n_v) + v.cross(&f_v), f_a + w.cross(&f_v))
    }
}

/// `Rx(angle) v` with `(s, c) = sin_cos(angle)`.
#[inline(always)]
fn rot_x(s: f64, c: f64, v: &V3) -> V3 {
    V3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z)
}

// Products with the unit axes, written out: the compiler may not drop `0 * x` (it is NaN for
// an infinite x), so the general forms would multiply by every zero.

/// `x x v`.
#[inline(always)]
fn x_cross(v: &V3) -> V3 {
    V3::new(0.0, -v.z, v.y)
}

/// `v x x`.
#[inline(always)]
fn cross_x(v: &V3) -> V3 {
    V3::new(0.0, v.z, -v.y)
}

/// `y x v`.
#[inline(always)]
fn y_cross(v: &V3) -> V3 {
    V3::new(v.z, 0.0, -v.x)
}

/// `v x y`.
#[inline(always)]
fn cross_y(v: &V3) -> V3 {
    V3::new(-v.z, 0.0, v.x)
}

/// `a x v` for `a` with no y component (the yaw axis in the boom basis).
#[inline(always)]
fn xz_cross(a: &V3, v: &V3) -> V3 {
    V3::new(-a.z * v.y, a.z * v.x - a.x * v.z, a.x * v.y)
}

/// `a x v` for `a` with no x component (the knee twist's velocity part).
#[inline(always)]
fn yz_cross(a: &V3, v: &V3) -> V3 {
    V3::new(a.y * v.z - a.z * v.y, a.z * v.x, -a.y * v.x)
}

/// Power pairing of the yaw twist `(a, b)` (`a` with no y) with a spatial force `(n, f)`.
#[inline(always)]
fn pair_yaw(a: &V3, b: &V3, (n, f): &(V3, V3)) -> f64 {
    a.x * n.x + a.z * n.z + b.dot(f)
}

/// Power pairing of the pitch twist `(y, b)` (`b` with no y) with `(n, f)`.
#[inline(always)]
fn pair_pitch(b: &V3, (n, f): &(V3, V3)) -> f64 {
    n.y + b.x * f.x + b.z * f.z
}

/// Power pairing of the knee twist `(x, b)` (`b` with no x) with `(n, f)`.
#[inline(always)]
fn pair_knee(b: &V3, (n, f): &(V3, V3)) -> f64 {
    n.x + b.y * f.y + b.z * f.z
}

/// HOPPY's chain in closed form. See the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct BoomLeg {
    /// Yaw joint origin in the root, m.
    yaw_origin: V3,
    /// Pitch joint origin in the yaw body, m.
    pitch_origin: V3,
    /// Hip joint origin in the boom body (the hip axis point), m.
    hip_origin: V3,
    /// Knee joint origin in the thigh body, m.
    knee_origin: V3,
    /// Tracked point in the shank body, m.
    point: V3,
    /// Vertical gravity, m/s^2 (negative: down).
    gravity_z: f64,
    /// The yaw post's inertia about the yaw axis, kg m^2.
    post_inertia: f64,
    /// The boom about the hip axis point (constant in its own basis).
    boom: Inertia,
    /// The thigh about its origin (the hip axis point), thigh basis.
    thigh: Inertia,
    /// The shank about its origin (the knee), shank basis.
    shank: Inertia,
    /// Velocity of the hip axis point per unit pitch rate, boom basis: `-t_hip x y`.
    pitch_twist: V3,
}

/// The sines and cosines of one configuration, with the knee's absolute angle.
#[derive(Debug, Clone, Copy)]
struct Trig {
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    s3: f64,
    c3: f64,
    s34: f64,
    c34: f64,
}

impl Trig {
    #[inline(always)]
    fn new(q: &Vector4<f64>) -> Self {
        let ([s1, s2, s3, s4], [c1, c2, c3, c4]) = sin_cos4([q[0], q[1], q[2], q[3]]);
        let (s34, c34) = angle_sum((s3, c3), (s4, c4));
        Self {
            s1,
            c1,
            s2,
            c2,
            s3,
            c3,
            s34,
            c34,
        }
    }
}

/// The toe `(y, z)` from the hip axis point and its Jacobian in `(q3, q4)`, from the knee and
/// the toe in the boom basis.
#[inline(always)]
fn foot_of(knee: &V3, toe: &V3) -> (Vector2<f64>, Matrix2<f64>) {
    let (hip_col, knee_col) = (x_cross(toe), x_cross(&(toe - knee)));
    (
        Vector2::new(toe.y, toe.z),
        Matrix2::new(hip_col.y, knee_col.y, hip_col.z, knee_col.z),
    )
}

/// One evaluation of [`BoomLeg::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoomLegStep {
    /// `M(q)`, kg m^2.
    pub mass_matrix: Matrix4<f64>,
    /// `C(q, dq) dq + G(q)`, N m.
    pub bias: Vector4<f64>,
    /// The tracked point, world, m.
    pub point: Vector3<f64>,
    /// The toe `(y, z)` in the hip frame (the spec's frame 2 about the hip axis point), m.
    pub foot_in_hip: Vector2<f64>,
    /// Its Jacobian with respect to `(q3, q4)`.
    pub foot_jacobian_in_hip: Matrix2<f64>,
    /// With `point_motion`: the tracked point's velocity (m/s), Jacobian (3x4) and
    /// `dJ/dt dq` (m/s^2), world.
    pub point_motion: Option<(Vector3<f64>, Matrix3x4<f64>, Vector3<f64>)>,
}

/// A configuration: its trigonometry, the knee and the tracked point (boom basis, from the
/// hip axis point).
#[derive(Debug, Clone, Copy)]
struct Pose {
    trig: Trig,
    knee: V3,
    toe: V3,
}

/// The joint twists at the hip axis point, boom basis (see [`BoomLeg::twists`]).
#[derive(Debug, Clone, Copy)]
struct Twists {
    a1: V3,
    b1: V3,
    b2: V3,
    b4: V3,
}

/// `(sin, cos)` of `a + b` from those of `a` and `b` (the shank's angle from the thigh's and
/// the knee's, which saves a `sin_cos`).
#[inline(always)]
fn angle_sum((sa, ca): (f64, f64), (sb, cb): (f64, f64)) -> (f64, f64) {
    (sa * cb + ca * sb, ca * cb - sa * sb)
}

/// `(s3, c3, s34, c34)`: the thigh's and the shank's angles.
#[inline(always)]
fn leg_trig(q3: f64, q4: f64) -> (f64, f64, f64, f64) {
    let (s3, c3) = sin_cos(q3);
    let (s34, c34) = angle_sum((s3, c3), sin_cos(q4));
    (s3, c3, s34, c34)
}

impl BoomLeg {
    /// The closed form of `chain`, if it has HOPPY's shape: joint axes z, y, x, x with no
    /// rotation in any joint origin, gravity along z and the tracked point on the last body.
    pub fn from_chain(chain: &FastChain<4>) -> Option<Self> {
        let j = &chain.joints;
        let axes_match = matches!(
            (j[0].axis, j[1].axis, j[2].axis, j[3].axis),
            (LocalAxis::Z, LocalAxis::Y, LocalAxis::X, LocalAxis::X)
        );
        let unrotated = j.iter().all(|j| j.origin_rotation.is_none());
        let g = chain.gravity;
        let vertical = g.x == 0.0 && g.y == 0.0;
        let point = match chain.anchor {
            Anchor::Body { body: 3, offset } => offset,
            _ => return None,
        };
        if !(axes_match && unrotated && vertical) {
            return None;
        }
        let hip_origin = j[2].origin_translation;
        Some(Self {
            yaw_origin: j[0].origin_translation,
            pitch_origin: j[1].origin_translation,
            hip_origin,
            knee_origin: j[3].origin_translation,
            point,
            gravity_z: g.z,
            post_inertia: j[0].inertia[(2, 2)],
            boom: Inertia::of_body(&j[1]).about(&-hip_origin),
            thigh: Inertia::of_body(&j[2]),
            shank: Inertia::of_body(&j[3]),
            pitch_twist: cross_y(&-hip_origin),
        })
    }

    /// `R2 v`: a boom-basis vector in the world, `R2 = Rz(q1) Ry(q2)`.
    #[inline(always)]
    fn to_world(t: &Trig, v: &V3) -> V3 {
        let (x, z) = (t.c2 * v.x + t.s2 * v.z, -t.s2 * v.x + t.c2 * v.z);
        V3::new(t.c1 * x - t.s1 * v.y, t.s1 * x + t.c1 * v.y, z)
    }

    /// The hip axis point in the world, m.
    #[inline(always)]
    fn hip_world(&self, t: &Trig) -> V3 {
        let p = &self.pitch_origin;
        let yawed = V3::new(t.c1 * p.x - t.s1 * p.y, t.s1 * p.x + t.c1 * p.y, p.z);
        self.yaw_origin + yawed + Self::to_world(t, &self.hip_origin)
    }

    /// The knee (from the hip axis point) and the tracked point (from the hip axis point),
    /// boom basis.
    #[inline(always)]
    fn leg_points(&self, s3: f64, c3: f64, s34: f64, c34: f64) -> (V3, V3) {
        let knee = rot_x(s3, c3, &self.knee_origin);
        (knee, knee + rot_x(s34, c34, &self.point))
    }

    /// The configuration's trigonometry, knee and tracked point (boom basis, from the hip
    /// axis point).
    #[inline(always)]
    fn pose(&self, q: &Vector4<f64>) -> Pose {
        let trig = Trig::new(q);
        let (knee, toe) = self.leg_points(trig.s3, trig.c3, trig.s34, trig.c34);
        Pose { trig, knee, toe }
    }

    /// Joint twists at the hip axis point, boom basis: yaw `(a1, b1)`, pitch `(y, b2)`, hip
    /// `(x, 0)`, knee `(x, b4)`.
    #[inline(always)]
    fn twists(&self, pose: &Pose) -> Twists {
        let t = &pose.trig;
        let a1 = V3::new(-t.s2, 0.0, t.c2);
        // The yaw post's top (on the yaw axis) from the hip axis point: -Ry^T t_pitch - t_hip.
        let p = &self.pitch_origin;
        let ry_t = V3::new(t.c2 * p.x - t.s2 * p.z, p.y, t.s2 * p.x + t.c2 * p.z);
        let post_top = -ry_t - self.hip_origin;
        Twists {
            a1,
            b1: post_top.cross(&a1),
            b2: self.pitch_twist,
            b4: cross_x(&pose.knee),
        }
    }

    /// The thigh and the shank about the hip axis point, boom basis.
    #[inline(always)]
    fn leg_inertias(&self, pose: &Pose) -> (Inertia, Inertia) {
        let t = &pose.trig;
        (
            self.thigh.turned_about_x(t.s3, t.c3),
            self.shank.turned_about_x(t.s34, t.c34).about(&pose.knee),
        )
    }

    /// `M(q)` by composite rigid bodies.
    #[inline(always)]
    fn mass_matrix_of(&self, tw: &Twists, thigh: &Inertia, shank: &Inertia) -> Matrix4<f64> {
        let Twists { a1, b1, b2, b4 } = tw;
        let leg = thigh.plus(shank);
        let all = self.boom.plus(&leg);
        let g4 = shank.momentum_of_knee(b4);
        let g3 = leg.momentum_of_hip();
        let g2 = all.momentum_of_pitch(b2);
        let g1 = all.momentum_of_yaw(a1, b1);
        let m44 = pair_knee(b4, &g4);
        let m34 = g4.0.x;
        let m24 = pair_pitch(b2, &g4);
        let m14 = pair_yaw(a1, b1, &g4);
        let m33 = g3.0.x;
        let m23 = pair_pitch(b2, &g3);
        let m13 = pair_yaw(a1, b1, &g3);
        let m22 = pair_pitch(b2, &g2);
        let m12 = pair_yaw(a1, b1, &g2);
        let m11 = pair_yaw(a1, b1, &g1) + self.post_inertia;
        Matrix4::new(
            m11, m12, m13, m14, m12, m22, m23, m24, m13, m23, m33, m34, m14, m24, m34, m44,
        )
    }

    /// The tracked point's Jacobian (world): columns `R2 (b + a x p)`.
    #[inline(always)]
    fn jacobian_of(pose: &Pose, tw: &Twists) -> Matrix3x4<f64> {
        let toe = &pose.toe;
        let cols = [
            tw.b1 + xz_cross(&tw.a1, toe),
            tw.b2 + y_cross(toe),
            x_cross(toe),
            tw.b4 + x_cross(toe),
        ];
        Matrix3x4::from_columns(&cols.map(|c| Self::to_world(&pose.trig, &c)))
    }

    /// The tracked point in the world, m.
    #[inline(always)]
    fn point_of(&self, pose: &Pose) -> V3 {
        self.hip_world(&pose.trig) + Self::to_world(&pose.trig, &pose.toe)
    }

    /// Everything at once, as [`FastChain::terms`]: `M(q)`, bias `C dq + G`, and the tracked
    /// point's position, velocity, Jacobian and `dJ/dt dq` (world).
    pub fn terms(&self, q: &Vector4<f64>, dq: &Vector4<f64>) -> FastTerms<4> {
        let t = self.step(q, dq, true);
        let m = t
            .point_motion
            .unwrap_or((V3::zeros(), Matrix3x4::zeros(), V3::zeros()));
        FastTerms {
            mass_matrix: t.mass_matrix,
            bias: t.bias,
            point_position: t.point,
            point_velocity: m.0,
            point_jacobian: m.1,
            point_jdot_dq: m.2,
        }
    }

    /// What a simulator step needs: `M(q)`, the bias, the tracked point, the foot in the hip
    /// frame with its Jacobian (for a controller, from the same trigonometry), and with
    /// `point_motion` the point's velocity, Jacobian and `dJ/dt dq` (a flight phase does not
    /// need them). The same bits as [`Self::terms`] and [`Self::foot_in_hip`].
    pub fn step(&self, q: &Vector4<f64>, dq: &Vector4<f64>, point_motion: bool) -> BoomLegStep {
        if point_motion {
            self.pass::<true>(q, dq)
        } else {
            self.pass::<false>(q, dq)
        }
    }

    /// The kernel: with `POINT_MOTION`, also the tracked point's velocity, Jacobian and
    /// `dJ/dt dq`.
    #[inline(always)]
    fn pass<const POINT_MOTION: bool>(&self, q: &Vector4<f64>, dq: &Vector4<f64>) -> BoomLegStep {
        let pose = self.pose(q);
        let tw = self.twists(&pose);
        let Twists { a1, b1, b2, b4 } = tw;
        let (thigh, shank) = self.leg_inertias(&pose);
        let boom = &self.boom;
        let toe = pose.toe;

        // Velocities (a1 has no y, b2 no y, b4 no x).
        let (d1, d2, d3, d4) = (dq[0], dq[1], dq[2], dq[3]);
        let w2 = V3::new(a1.x * d1, d2, a1.z * d1);
        let v2 = V3::new(b1.x * d1 + b2.x * d2, b1.y * d1, b1.z * d1 + b2.z * d2);
        let w3 = V3::new(w2.x + d3, w2.y, w2.z);
        let w4 = V3::new(w3.x + d4, w3.y, w3.z);
        let v4 = V3::new(v2.x, v2.y + b4.y * d4, v2.z + b4.z * d4);

        // Velocity-product accelerations on top of the base's `-g` (gravity as a lift).
        let lift = a1 * -self.gravity_z;
        let d12 = d1 * d2;
        let al2 = cross_y(&a1) * d12;
        let a2 = lift + (xz_cross(&a1, &b2) + cross_y(&b1)) * d12;
        let al3 = al2 + cross_x(&w2) * d3;
        let v2x = cross_x(&v2);
        let a3 = a2 + v2x * d3;
        let al4 = al3 + cross_x(&w3) * d4;
        let a4 = a3 + (w3.cross(&b4) + v2x) * d4;

        // Newton-Euler, tip to root.
        let f4 = shank.force(&w4, &v4, &al4, &a4);
        let f3 = thigh.force(&w3, &v2, &al3, &a3);
        let f2 = boom.force(&w2, &v2, &al2, &a2);
        let f3 = (f3.0 + f4.0, f3.1 + f4.1);
        let f2 = (f2.0 + f3.0, f2.1 + f3.1);
        let bias = Vector4::new(
            pair_yaw(&a1, &b1, &f2),
            pair_pitch(&b2, &f2),
            f3.0.x,
            pair_knee(&b4, &f4),
        );

        // The tracked point's velocity and `dJ/dt dq` (its acceleration at ddq = 0, less
        // the lift).
        let motion = POINT_MOTION.then(|| {
            let vel = v4 + w4.cross(&toe);
            let acc = a4 + al4.cross(&toe) + w4.cross(&vel) - lift;
            (
                Self::to_world(&pose.trig, &vel),
                Self::jacobian_of(&pose, &tw),
                Self::to_world(&pose.trig, &acc),
            )
        });
        let (foot_in_hip, foot_jacobian_in_hip) = foot_of(&pose.knee, &toe);
        BoomLegStep {
            mass_matrix: self.mass_matrix_of(&tw, &thigh, &shank),
            bias,
            point: self.point_of(&pose),
            foot_in_hip,
            foot_jacobian_in_hip,
            point_motion: motion,
        }
    }

    /// `M(q)` alone (the same bits as [`Self::terms`]).
    pub fn mass_matrix(&self, q: &Vector4<f64>) -> Matrix4<f64> {
        let pose = self.pose(q);
        let (thigh, shank) = self.leg_inertias(&pose);
        self.mass_matrix_of(&self.twists(&pose), &thigh, &shank)
    }

    /// The tracked point alone, world, m (the same bits as [`Self::terms`]).
    pub fn point_position(&self, q: &Vector4<f64>) -> V3 {
        self.point_of(&self.pose(q))
    }

    /// The tracked point's Jacobian alone (the same bits as [`Self::terms`]).
    pub fn point_jacobian(&self, q: &Vector4<f64>) -> Matrix3x4<f64> {
        let pose = self.pose(q);
        Self::jacobian_of(&pose, &self.twists(&pose))
    }

    /// The hip axis point (origin of the spec's frame 2) in the world, m.
    pub fn hip_position(&self, q: &Vector4<f64>) -> V3 {
        self.hip_world(&Trig::new(q))
    }

    /// Height of the hip axis point (m) and its rate (m/s): only the pitch moves it
    /// vertically.
    pub fn hip_height_and_rate(&self, q: &Vector4<f64>, dq: &Vector4<f64>) -> (f64, f64) {
        let (s2, c2) = sin_cos(q[1]);
        let h = &self.hip_origin;
        let z = self.yaw_origin.z + self.pitch_origin.z + (-s2 * h.x + c2 * h.z);
        (z, dq[1] * (-c2 * h.x - s2 * h.z))
    }

    /// The toe `(y, z)` in the hip frame (the spec's frame 2, about the hip axis point) and
    /// its Jacobian with respect to `(q3, q4)`; needs only the leg's two angles.
    pub fn foot_in_hip(&self, q3: f64, q4: f64) -> (Vector2<f64>, Matrix2<f64>) {
        let (s3, c3, s34, c34) = leg_trig(q3, q4);
        let (knee, toe) = self.leg_points(s3, c3, s34, c34);
        foot_of(&knee, &toe)
    }
}
