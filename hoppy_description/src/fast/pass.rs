//! The hot loops of [`FastChain`].
//!
//! Two representations are used, each where it is cheapest:
//!
//! - world frame: the forward kinematics (body rotations and origins), which the tracked
//!   point's position and Jacobian need;
//! - body frames (Featherstone's local spatial algebra): the velocity pass, RNEA and CRBA.
//!   There the body inertias are constants, and the parent-to-child transform of a joint about
//!   a coordinate axis is a plane rotation plus a translation.
//!
//! Each joint's rotation is dispatched once per pass step ([`Rel`] to a [`JointRot`] type),
//! so the step's code is specialised for it. The forward step does the kinematics, the
//! velocity pass and the body's Newton-Euler force together; the backward step does the RNEA
//! force recursion and the CRBA together, so the independent dependency chains overlap.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::{Anchor, FastChain, FastJoint, LocalAxis};
use crate::trig::sin_cos;
use crate::urdf::Transform;

/// Forward kinematics of a [`FastChain`] at one configuration, root frame.
///
/// Made by [`FastChain::frames`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastFrames<const N: usize> {
    /// Rotation of joint i's frame before its own rotation.
    joint_rot: [Matrix3<f64>; N],
    /// Rotation of body i.
    rot: [Matrix3<f64>; N],
    /// Origin of body i (on joint i's axis), m.
    pos: [Vector3<f64>; N],
    /// Unit axis `z_i` of joint i.
    axis: [Vector3<f64>; N],
    /// The body the tracked point is fixed on (`None`: the root).
    point_body: Option<usize>,
    /// The tracked point, m.
    point: Vector3<f64>,
}

impl<const N: usize> FastFrames<N> {
    /// Pose of body `i` (the child link of moving joint `i`). Panics if `i >= N`.
    pub fn body_pose(&self, i: usize) -> Transform {
        Transform {
            rotation: self.rot[i],
            translation: self.pos[i],
        }
    }

    /// Pose of moving joint `i`'s frame before its own rotation (as
    /// [`crate::Kinematics::joint_frame_pose`]). Panics if `i >= N`.
    pub fn joint_frame_pose(&self, i: usize) -> Transform {
        Transform {
            rotation: self.joint_rot[i],
            translation: self.pos[i],
        }
    }

    /// Unit axis of moving joint `i`, root frame. Panics if `i >= N`.
    pub fn joint_axis(&self, i: usize) -> Vector3<f64> {
        self.axis[i]
    }

    /// Position of the tracked point, m.
    pub fn point(&self) -> Vector3<f64> {
        self.point
    }

    /// Linear Jacobian `d p / d q` (3 x N) of the tracked point: column `j` is
    /// `z_j x (p - o_j)` for the joints that move it, zero for the others.
    #[inline]
    pub fn point_jacobian(&self) -> SMatrix<f64, 3, N> {
        jacobian(&self.axis, &self.pos, self.point_body, &self.point)
    }

    /// Linear Jacobian (3 x N) of any point `p` (root frame, m) fixed on body `body` (`None`:
    /// the root): column `j` is `z_j x (p - o_j)` for `j <= body`, zero for the others. With
    /// `p` the tracked point and its body this is [`Self::point_jacobian`], bit for bit.
    ///
    /// Panics if `body >= N`.
    ///
    /// # Examples
    ///
    /// ```
    /// use hoppy_description::fast::FastChain;
    /// use hoppy_description::{HoppyModel, Q};
    ///
    /// let model = HoppyModel::packaged()?;
    /// let fast = FastChain::new(model.chain(), &model.gravity_vector(), model.toe_frame(),
    ///     &nalgebra::Vector3::zeros());
    /// let q = Q::new(0.3, -0.2, 1.0, -1.4);
    /// let frames = fast.frames(&q);
    /// // The hip axis point (joint 2's origin) is carried by the boom pitch body (1).
    /// let hip = frames.joint_frame_pose(2).translation;
    /// let j = frames.jacobian_of_point(Some(1), &hip);
    /// assert!((j - model.hip_jacobian(&q)).abs().max() < 1e-12);
    /// assert_eq!(frames.jacobian_of_point(fast.point_body(), &frames.point()),
    ///     frames.point_jacobian());
    /// # Ok::<(), hoppy_description::DescriptionError>(())
    /// ```
    #[inline]
    pub fn jacobian_of_point(&self, body: Option<usize>, p: &Vector3<f64>) -> SMatrix<f64, 3, N> {
        jacobian(&self.axis, &self.pos, body, p)
    }
}

/// Column `j` is `z_j x (p - o_j)` for `j <= body`.
#[inline(always)]
fn jacobian<const N: usize>(
    axis: &[Vector3<f64>; N],
    pos: &[Vector3<f64>; N],
    body: Option<usize>,
    p: &Vector3<f64>,
) -> SMatrix<f64, 3, N> {
    let mut jac = SMatrix::<f64, 3, N>::zeros();
    if let Some(b) = body {
        for j in 0..=b {
            jac.set_column(j, &axis[j].cross(&(p - pos[j])));
        }
    }
    jac
}

/// Everything one simulator step needs from the rigid-body model, from [`FastChain::terms`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastTerms<const N: usize> {
    /// Joint-space mass matrix `M(q)`, kg m^2 (exactly symmetric).
    pub mass_matrix: SMatrix<f64, N, N>,
    /// Bias `C(q, dq) dq + G(q)`, N m.
    pub bias: SVector<f64, N>,
    /// Tracked point position, m.
    pub point_position: Vector3<f64>,
    /// Tracked point velocity `J dq`, m/s.
    pub point_velocity: Vector3<f64>,
    /// Tracked point Jacobian (3 x N).
    pub point_jacobian: SMatrix<f64, 3, N>,
    /// Tracked point `dJ/dt dq`, m/s^2.
    pub point_jdot_dq: Vector3<f64>,
}

/// The rotation `Q` of a body frame relative to its parent (child to parent coordinates) at
/// the current angle, with the joint's unit axis `a` in the body frame.
trait JointRot {
    /// `Q x`.
    fn up(&self, x: &Vector3<f64>) -> Vector3<f64>;
    /// `Q^T x`.
    fn down(&self, x: &Vector3<f64>) -> Vector3<f64>;
    /// `a . x`.
    fn axis_dot(&self, x: &Vector3<f64>) -> f64;
    /// `a k`.
    fn axis_times(&self, k: f64) -> Vector3<f64>;
    /// `x x (a k)`.
    fn cross_axis(&self, x: &Vector3<f64>, k: f64) -> Vector3<f64>;
    /// `m a`.
    fn pick(&self, m: &Matrix3<f64>) -> Vector3<f64>;

    /// `Q S Q^T` for a symmetric `S`: `B = Q S` by columns, then `Q B^T` by columns.
    #[inline(always)]
    fn up_symmetric(&self, s: &Matrix3<f64>) -> Matrix3<f64> {
        let b0 = self.up(&s.column(0).into_owned());
        let b1 = self.up(&s.column(1).into_owned());
        let b2 = self.up(&s.column(2).into_owned());
        Matrix3::from_columns(&[
            self.up(&Vector3::new(b0.x, b1.x, b2.x)),
            self.up(&Vector3::new(b0.y, b1.y, b2.y)),
            self.up(&Vector3::new(b0.z, b1.z, b2.z)),
        ])
    }

    /// `R Q`.
    fn right_of(&self, r: &Matrix3<f64>) -> Matrix3<f64>;
}

/// Rotation about the body's `x` axis, `(sin, cos)`.
#[derive(Debug, Clone, Copy)]
struct RotX(f64, f64);
/// Rotation about the body's `y` axis, `(sin, cos)`.
#[derive(Debug, Clone, Copy)]
struct RotY(f64, f64);
/// Rotation about the body's `z` axis, `(sin, cos)`.
#[derive(Debug, Clone, Copy)]
struct RotZ(f64, f64);
/// Any rotation and axis.
#[derive(Debug, Clone, Copy)]
struct RotFull(Matrix3<f64>, Vector3<f64>);

impl JointRot for RotX {
    #[inline(always)]
    fn up(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let RotX(s, c) = *self;
        Vector3::new(x.x, c * x.y - s * x.z, s * x.y + c * x.z)
    }
    #[inline(always)]
    fn down(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let RotX(s, c) = *self;
        Vector3::new(x.x, c * x.y + s * x.z, c * x.z - s * x.y)
    }
    #[inline(always)]
    fn axis_dot(&self, x: &Vector3<f64>) -> f64 {
        x.x
    }
    #[inline(always)]
    fn axis_times(&self, k: f64) -> Vector3<f64> {
        Vector3::new(k, 0.0, 0.0)
    }
    #[inline(always)]
    fn cross_axis(&self, x: &Vector3<f64>, k: f64) -> Vector3<f64> {
        Vector3::new(0.0, x.z * k, -(x.y * k))
    }
    #[inline(always)]
    fn pick(&self, m: &Matrix3<f64>) -> Vector3<f64> {
        m.column(0).into_owned()
    }
    #[inline(always)]
    fn right_of(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        let RotX(s, c) = *self;
        let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
        Matrix3::from_columns(&[c0.into(), c1 * c + c2 * s, c2 * c - c1 * s])
    }
}

impl JointRot for RotY {
    #[inline(always)]
    fn up(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let RotY(s, c) = *self;
        Vector3::new(c * x.x + s * x.z, x.y, c * x.z - s * x.x)
    }
    #[inline(always)]
    fn down(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let RotY(s, c) = *self;
        Vector3::new(c * x.x - s * x.z, x.y, s * x.x + c * x.z)
    }
    #[inline(always)]
    fn axis_dot(&self, x: &Vector3<f64>) -> f64 {
        x.y
    }
    #[inline(always)]
    fn axis_times(&self, k: f64) -> Vector3<f64> {
        Vector3::new(0.0, k, 0.0)
    }
    #[inline(always)]
    fn cross_axis(&self, x: &Vector3<f64>, k: f64) -> Vector3<f64> {
        Vector3::new(-(x.z * k), 0.0, x.x * k)
    }
    #[inline(always)]
    fn pick(&self, m: &Matrix3<f64>) -> Vector3<f64> {
        m.column(1).into_owned()
    }
    #[inline(always)]
    fn right_of(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        let RotY(s, c) = *self;
        let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
        Matrix3::from_columns(&[c0 * c - c2 * s, c1.into(), c0 * s + c2 * c])
    }
}

impl JointRot for RotZ {
    #[inline(always)]
    fn up(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let RotZ(s, c) = *self;
        Vector3::new(c * x.x - s * x.y, s * x.x + c * x.y, x.z)
    }
    #[inline(always)]
    fn down(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let RotZ(s, c) = *self;
        Vector3::new(c * x.x + s * x.y, c * x.y - s * x.x, x.z)
    }
    #[inline(always)]
    fn axis_dot(&self, x: &Vector3<f64>) -> f64 {
        x.z
    }
    #[inline(always)]
    fn axis_times(&self, k: f64) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, k)
    }
    #[inline(always)]
    fn cross_axis(&self, x: &Vector3<f64>, k: f64) -> Vector3<f64> {
        Vector3::new(x.y * k, -(x.x * k), 0.0)
    }
    #[inline(always)]
    fn pick(&self, m: &Matrix3<f64>) -> Vector3<f64> {
        m.column(2).into_owned()
    }
    #[inline(always)]
    fn right_of(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        let RotZ(s, c) = *self;
        let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
        Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into()])
    }
}

impl JointRot for RotFull {
    #[inline(always)]
    fn up(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.0 * x
    }
    #[inline(always)]
    fn down(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.0.tr_mul(x)
    }
    #[inline(always)]
    fn axis_dot(&self, x: &Vector3<f64>) -> f64 {
        self.1.dot(x)
    }
    #[inline(always)]
    fn axis_times(&self, k: f64) -> Vector3<f64> {
        self.1 * k
    }
    #[inline(always)]
    fn cross_axis(&self, x: &Vector3<f64>, k: f64) -> Vector3<f64> {
        x.cross(&(self.1 * k))
    }
    #[inline(always)]
    fn pick(&self, m: &Matrix3<f64>) -> Vector3<f64> {
        m * self.1
    }
    #[inline(always)]
    fn right_of(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        r * self.0
    }
}

/// Runs `$body` with `$r` bound to joint `$joint`'s rotation at `$sc = (sin, cos)`, as the
/// concrete [`JointRot`] type: an elementary rotation when the joint origin has no rotation
/// and the axis is a coordinate axis, the full matrix otherwise.
macro_rules! dispatch {
    ($joint:expr, $sc:expr, |$r:ident| $body:expr) => {{
        let joint: &FastJoint = $joint;
        let (s, c): (f64, f64) = $sc;
        match (&joint.origin_rotation, &joint.axis) {
            (None, LocalAxis::X) => {
                let $r = RotX(s, c);
                $body
            }
            (None, LocalAxis::Y) => {
                let $r = RotY(s, c);
                $body
            }
            (None, LocalAxis::Z) => {
                let $r = RotZ(s, c);
                $body
            }
            (e, axis) => {
                let e = e.unwrap_or_else(Matrix3::identity);
                let a = match axis {
                    LocalAxis::X => Vector3::x(),
                    LocalAxis::Y => Vector3::y(),
                    LocalAxis::Z => Vector3::z(),
                    LocalAxis::General { axis, .. } => *axis,
                };
                let $r = RotFull(axis.apply(&e, s, c).0, a);
                $body
            }
        }
    }};
}

/// A spatial force `(n, f)`: moment about the frame origin and force, in that frame.
type Force = (Vector3<f64>, Vector3<f64>);

/// Force of a child frame expressed in its parent frame: `f' = Q f`, `n' = Q n + t x f'`.
#[inline(always)]
fn force_up<R: JointRot>(rot: &R, t: &Vector3<f64>, (n, f): &Force) -> Force {
    let fp = rot.up(f);
    (rot.up(n) + t.cross(&fp), fp)
}

/// A composite inertia in a body frame about its origin: mass, first moment, rotational
/// inertia.
#[derive(Debug, Clone, Copy)]
struct Composite {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

/// A child's composite inertia expressed in its parent's frame about the parent's origin
/// (child origin at `t` in parent coordinates).
#[inline(always)]
fn composite_up<R: JointRot>(rot: &R, t: &Vector3<f64>, c: &Composite) -> Composite {
    let hr = rot.up(&c.h);
    let ir = rot.up_symmetric(&c.i);
    let h = hr + t * c.m;
    // I_p = I_r + (t.h + t.hr) 1 - t h^T - hr t^T (the last two terms sum to a symmetric matrix)
    let d = t.dot(&h) + t.dot(&hr);
    let sym = |a: usize, b: usize| t[a] * h[b] + hr[a] * t[b];
    let (xy, xz, yz) = (
        ir[(0, 1)] - sym(0, 1),
        ir[(0, 2)] - sym(0, 2),
        ir[(1, 2)] - sym(1, 2),
    );
    Composite {
        m: c.m,
        h,
        i: Matrix3::new(
            ir[(0, 0)] + d - sym(0, 0),
            xy,
            xz,
            xy,
            ir[(1, 1)] + d - sym(1, 1),
            yz,
            xz,
            yz,
            ir[(2, 2)] + d - sym(2, 2),
        ),
    }
}

/// State carried root to tip by the forward pass.
#[derive(Debug, Clone, Copy)]
struct Forward {
    /// World rotation and origin of the previous body.
    r: Matrix3<f64>,
    p: Vector3<f64>,
    /// Previous body's spatial velocity, velocity-product acceleration (no gravity) and the
    /// gravity, in its own frame at its origin.
    w: Vector3<f64>,
    v: Vector3<f64>,
    alpha: Vector3<f64>,
    acc: Vector3<f64>,
    g: Vector3<f64>,
}

/// What the forward pass leaves for the backward pass and the tracked point.
#[derive(Debug, Clone, Copy)]
struct Pass<const N: usize> {
    /// `(sin, cos)` of every joint angle.
    sc: [(f64, f64); N],
    /// World frames (only when the kinematics were asked for).
    rot: [Matrix3<f64>; N],
    pos: [Vector3<f64>; N],
    axis: [Vector3<f64>; N],
    /// Newton-Euler force of each body alone, own frame, about its origin (only with `dq`).
    force: [Force; N],
    /// The tracked body's motion, own frame: `(w, v, alpha, acc)` (only with `dq`).
    tracked: [Vector3<f64>; 4],
}

impl<const N: usize> FastChain<N> {
    /// The forward pass root to tip: `(sin, cos)` of every angle first (a libm call clobbers
    /// every vector register, so calls inside the recursion would spill its state), then per
    /// joint the world kinematics (if `KIN`), and the body-frame velocity pass and the body's
    /// Newton-Euler force (if `dq` is given).
    #[inline(always)]
    fn forward<const KIN: bool>(
        &self,
        q: &SVector<f64, N>,
        dq: Option<&SVector<f64, N>>,
    ) -> Pass<N> {
        let mut sc = [(0.0, 1.0); N];
        for (out, q) in sc.iter_mut().zip(q.iter()) {
            *out = sin_cos(*q);
        }
        let zero = Vector3::zeros();
        let mut out = Pass {
            sc,
            rot: [Matrix3::zeros(); N],
            pos: [zero; N],
            axis: [zero; N],
            force: [(zero, zero); N],
            tracked: [zero; 4],
        };
        let tracked = match self.anchor {
            Anchor::Root(_) => N,
            Anchor::Body { body, .. } => body,
        };
        let mut st = Forward {
            r: Matrix3::identity(),
            p: zero,
            w: zero,
            v: zero,
            alpha: zero,
            acc: zero,
            g: self.gravity,
        };
        for (i, j) in self.joints.iter().enumerate() {
            dispatch!(j, sc[i], |r| {
                if KIN {
                    let (ri, pi, zi) = fk_step(&r, j, &st.r, &st.p);
                    out.rot[i] = ri;
                    out.pos[i] = pi;
                    out.axis[i] = zi;
                    st.r = ri;
                    st.p = pi;
                }
                if let Some(dq) = dq {
                    motion_step(&r, j, dq[i], &mut st);
                    out.force[i] = newton_euler(j, &st);
                    if i == tracked {
                        out.tracked = [st.w, st.v, st.alpha, st.acc];
                    }
                }
            });
        }
        out
    }

    /// The backward pass tip to root: the RNEA force recursion `F_{i-1} += X_i^T F_i`,
    /// `tau_i = S_i . F_i` (if `BIAS`) and the composite rigid body algorithm (if `MASS`),
    /// both in body frames.
    #[inline(always)]
    fn backward<const MASS: bool, const BIAS: bool>(
        &self,
        pass: &Pass<N>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        let zero = Vector3::zeros();
        let mut mass = SMatrix::<f64, N, N>::zeros();
        let mut tau = SVector::<f64, N>::zeros();
        let mut carried: Force = (zero, zero);
        let mut comp = Composite {
            m: 0.0,
            h: zero,
            i: Matrix3::zeros(),
        };
        // Ic_k S_k of the joints below, expressed in the current body's frame.
        let mut columns: [Force; N] = [(zero, zero); N];
        for i in (0..N).rev() {
            let j = &self.joints[i];
            let t = &j.origin_translation;
            dispatch!(j, pass.sc[i], |r| {
                if BIAS {
                    let (n, f) = &pass.force[i];
                    let total = (n + carried.0, f + carried.1);
                    tau[i] = r.axis_dot(&total.0);
                    if i > 0 {
                        carried = force_up(&r, t, &total);
                    }
                }
                if MASS {
                    comp.m += j.mass;
                    comp.h += j.first_moment;
                    comp.i += j.inertia;
                    // Ic S_i = (Ic a, a x h)
                    columns[i] = (r.pick(&comp.i), -r.cross_axis(&comp.h, 1.0));
                    for k in i..N {
                        let mik = r.axis_dot(&columns[k].0);
                        mass[(i, k)] = mik;
                        mass[(k, i)] = mik;
                    }
                    if i > 0 {
                        for col in columns.iter_mut().skip(i) {
                            *col = force_up(&r, t, col);
                        }
                        comp = composite_up(&r, t, &comp);
                    }
                }
            });
        }
        (mass, tau)
    }

    /// World velocity and `dJ/dt dq` of the tracked point from its body's motion.
    #[inline(always)]
    fn point_motion_of(&self, pass: &Pass<N>) -> (Vector3<f64>, Vector3<f64>) {
        match self.anchor {
            Anchor::Root(_) => (Vector3::zeros(), Vector3::zeros()),
            Anchor::Body { body, offset } => {
                let [w, v, alpha, acc] = &pass.tracked;
                let vp = v + w.cross(&offset);
                let ap = acc + alpha.cross(&offset) + w.cross(&vp);
                let r = &pass.rot[body];
                (r * vp, r * ap)
            }
        }
    }

    /// World position of the tracked point.
    #[inline(always)]
    fn point_of(&self, pass: &Pass<N>) -> (Option<usize>, Vector3<f64>) {
        match self.anchor {
            Anchor::Root(world) => (None, world),
            Anchor::Body { body, offset } => (Some(body), pass.rot[body] * offset + pass.pos[body]),
        }
    }

    /// World kinematics only: the same per-joint step as the dynamics' forward pass, so the
    /// results are the same bits. `JOINT_FRAMES`: also the joint frames' rotations.
    #[inline(always)]
    fn kinematics<const JOINT_FRAMES: bool>(&self, q: &SVector<f64, N>) -> FastFrames<N> {
        let mut sc = [(0.0, 1.0); N];
        for (out, q) in sc.iter_mut().zip(q.iter()) {
            *out = sin_cos(*q);
        }
        let zero = Vector3::zeros();
        let mut out = FastFrames {
            joint_rot: [Matrix3::zeros(); N],
            rot: [Matrix3::zeros(); N],
            pos: [zero; N],
            axis: [zero; N],
            point_body: None,
            point: zero,
        };
        let mut r = Matrix3::identity();
        let mut p = zero;
        for (i, j) in self.joints.iter().enumerate() {
            if JOINT_FRAMES {
                out.joint_rot[i] = match &j.origin_rotation {
                    None => r,
                    Some(e) => r * e,
                };
            }
            dispatch!(j, sc[i], |rot| {
                let (ri, pi, zi) = fk_step(&rot, j, &r, &p);
                out.rot[i] = ri;
                out.pos[i] = pi;
                out.axis[i] = zi;
                r = ri;
                p = pi;
            });
        }
        match self.anchor {
            Anchor::Root(world) => out.point = world,
            Anchor::Body { body, offset } => {
                out.point_body = Some(body);
                out.point = out.rot[body] * offset + out.pos[body];
            }
        }
        out
    }

    /// Forward kinematics at `q` (rad, root to tip): one `sin_cos` per joint.
    #[inline]
    pub fn frames(&self, q: &SVector<f64, N>) -> FastFrames<N> {
        self.kinematics::<true>(q)
    }

    /// Everything at once: forward kinematics, `M(q)`, bias `C dq + G`, and the tracked point's
    /// position, velocity, Jacobian and `dJ/dt dq`.
    #[inline]
    pub fn terms(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> FastTerms<N> {
        let pass = self.forward::<true>(q, Some(dq));
        let (mass_matrix, bias) = self.backward::<true, true>(&pass);
        let (body, point_position) = self.point_of(&pass);
        let (point_velocity, point_jdot_dq) = self.point_motion_of(&pass);
        FastTerms {
            mass_matrix,
            bias,
            point_position,
            point_velocity,
            point_jacobian: jacobian(&pass.axis, &pass.pos, body, &point_position),
            point_jdot_dq,
        }
    }

    /// The joint-space mass matrix `M(q)` (CRBA), kg m^2.
    #[inline]
    pub fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let pass = self.forward::<false>(q, None);
        self.backward::<true, false>(&pass).0
    }

    /// The bias `C(q, dq) dq + G(q)` (RNEA with `ddq = 0`), N m.
    #[inline]
    pub fn bias(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> SVector<f64, N> {
        let pass = self.forward::<false>(q, Some(dq));
        self.backward::<false, true>(&pass).1
    }

    /// Position of the tracked point, m.
    #[inline]
    pub fn point_position(&self, q: &SVector<f64, N>) -> Vector3<f64> {
        self.kinematics::<false>(q).point
    }

    /// Jacobian (3 x N) of the tracked point.
    #[inline]
    pub fn point_jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, 3, N> {
        self.kinematics::<false>(q).point_jacobian()
    }

    /// Velocity `J dq` (m/s) and `dJ/dt dq` (m/s^2) of the tracked point.
    #[inline]
    pub fn point_motion(
        &self,
        q: &SVector<f64, N>,
        dq: &SVector<f64, N>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        self.point_motion_of(&self.forward::<true>(q, Some(dq)))
    }
}

/// World kinematics of one joint: `R_i = R_{i-1} Q`, `p_i = p_{i-1} + R_{i-1} t`, `z_i = R_i a`.
#[inline(always)]
fn fk_step<R: JointRot>(
    rot: &R,
    j: &FastJoint,
    r_prev: &Matrix3<f64>,
    p_prev: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
    let p = p_prev + r_prev * j.origin_translation;
    let r = rot.right_of(r_prev);
    let z = rot.pick(&r);
    (r, p, z)
}

/// The velocity pass through one joint, in the child's frame: the parent's motion moved to
/// the joint origin and rotated, plus `S dq` and the velocity product `v x S dq`.
#[inline(always)]
fn motion_step<R: JointRot>(rot: &R, j: &FastJoint, dq: f64, st: &mut Forward) {
    let t = &j.origin_translation;
    let w = rot.down(&st.w) + rot.axis_times(dq);
    let v = rot.down(&(st.v + st.w.cross(t)));
    st.acc = rot.down(&(st.acc + st.alpha.cross(t))) + rot.cross_axis(&v, dq);
    st.alpha = rot.down(&st.alpha) + rot.cross_axis(&w, dq);
    st.g = rot.down(&st.g);
    st.w = w;
    st.v = v;
}

/// Newton-Euler force of one body about its CoM, moments moved to the body origin: the
/// spatial force `(n, f)` it needs for its motion against gravity.
#[inline(always)]
fn newton_euler(j: &FastJoint, st: &Forward) -> Force {
    let c = &j.com;
    let (w, al) = (&st.w, &st.alpha);
    // classical acceleration of the CoM: spatial acceleration at c plus w x v_c
    let v_c = st.v + w.cross(c);
    let a_c = st.acc - st.g + al.cross(c) + w.cross(&v_c);
    let f = a_c * j.mass;
    let ic = &j.inertia_com;
    (ic * al + w.cross(&(ic * w)) + c.cross(&f), f)
}
