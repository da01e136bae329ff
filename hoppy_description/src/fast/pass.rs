//! The hot loops of [`FastChain`]: forward kinematics, the velocity pass, CRBA and RNEA.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::{Anchor, FastChain};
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
    /// `p_i x z_i`: linear part of joint i's unit motion at the root origin, m.
    moment: [Vector3<f64>; N],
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
        let mut jac = SMatrix::<f64, 3, N>::zeros();
        if let Some(b) = self.point_body {
            for j in 0..=b {
                jac.set_column(j, &self.axis[j].cross(&(self.point - self.pos[j])));
            }
        }
        jac
    }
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

/// Spatial velocities and velocity-product accelerations (`ddq = 0`, no gravity) of every body,
/// Plücker coordinates at the root origin.
#[derive(Debug, Clone, Copy)]
struct Velocities<const N: usize> {
    w: [Vector3<f64>; N],
    v: [Vector3<f64>; N],
    alpha: [Vector3<f64>; N],
    acc: [Vector3<f64>; N],
}

/// A spatial inertia at the root origin: mass, first moment `h = m c`, rotational inertia
/// about the origin.
#[derive(Debug, Clone, Copy)]
struct Inertia {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl Inertia {
    /// Momentum `(n, f)` of this inertia moving with `(w, v)`.
    #[inline(always)]
    fn apply(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (self.i * w + self.h.cross(v), v * self.m - self.h.cross(w))
    }

    #[inline(always)]
    fn add(&mut self, other: &Self) {
        self.m += other.m;
        self.h += other.h;
        self.i += other.i;
    }
}

/// `R S R^T` for a symmetric `S`, computing the six distinct entries only.
#[inline(always)]
fn rotate_symmetric(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    let a = r * s;
    let e =
        |x: usize, y: usize| a[(x, 0)] * r[(y, 0)] + a[(x, 1)] * r[(y, 1)] + a[(x, 2)] * r[(y, 2)];
    let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

impl<const N: usize> FastChain<N> {
    /// Forward kinematics at `q` (rad, root to tip): one `sin_cos` per joint.
    #[inline]
    pub fn frames(&self, q: &SVector<f64, N>) -> FastFrames<N> {
        let mut out = FastFrames {
            joint_rot: [Matrix3::zeros(); N],
            rot: [Matrix3::zeros(); N],
            pos: [Vector3::zeros(); N],
            axis: [Vector3::zeros(); N],
            moment: [Vector3::zeros(); N],
            point_body: None,
            point: Vector3::zeros(),
        };
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        for (i, j) in self.joints.iter().enumerate() {
            let rj = match &j.origin_rotation {
                None => r,
                Some(e) => r * e,
            };
            p += r * j.origin_translation;
            let (s, c) = q[i].sin_cos();
            let (ri, zi) = j.axis.apply(&rj, s, c);
            out.joint_rot[i] = rj;
            out.rot[i] = ri;
            out.pos[i] = p;
            out.axis[i] = zi;
            out.moment[i] = p.cross(&zi);
            r = ri;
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

    /// Body velocities for `dq` and velocity-product accelerations, forward recursion
    /// `v_i = v_{i-1} + S_i dq_i`, `a_i = a_{i-1} + v_{i-1} x S_i dq_i`.
    #[inline(always)]
    fn velocities(&self, f: &FastFrames<N>, dq: &SVector<f64, N>) -> Velocities<N> {
        let mut out = Velocities {
            w: [Vector3::zeros(); N],
            v: [Vector3::zeros(); N],
            alpha: [Vector3::zeros(); N],
            acc: [Vector3::zeros(); N],
        };
        let (mut w, mut v) = (Vector3::zeros(), Vector3::zeros());
        let (mut al, mut a) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..N {
            let zq = f.axis[i] * dq[i];
            let mq = f.moment[i] * dq[i];
            al += w.cross(&zq);
            a += w.cross(&mq) + v.cross(&zq);
            w += zq;
            v += mq;
            out.w[i] = w;
            out.v[i] = v;
            out.alpha[i] = al;
            out.acc[i] = a;
        }
        out
    }

    /// Velocity and `dJ/dt dq` of the tracked point.
    #[inline(always)]
    fn point_motion_of(
        &self,
        f: &FastFrames<N>,
        vel: &Velocities<N>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match f.point_body {
            None => (Vector3::zeros(), Vector3::zeros()),
            Some(b) => {
                let p = f.point;
                let w = vel.w[b];
                let vp = vel.v[b] + w.cross(&p);
                (vp, vel.acc[b] + vel.alpha[b].cross(&p) + w.cross(&vp))
            }
        }
    }

    /// Spatial inertia of body `i` at the root origin.
    #[inline(always)]
    fn body_inertia(&self, f: &FastFrames<N>, i: usize) -> Inertia {
        let j = &self.joints[i];
        let (r, p) = (&f.rot[i], &f.pos[i]);
        let hw = r * j.first_moment;
        let h = p * j.mass + hw;
        // shift from the body origin p to the root origin:
        // I_O = I_p + (p.h + p.hw) 1 - p h^T - hw p^T, with h = m p + hw
        let d = p.dot(&h) + p.dot(&hw);
        let mut i_o = rotate_symmetric(r, &j.inertia) - p * h.transpose() - hw * p.transpose();
        for k in 0..3 {
            i_o[(k, k)] += d;
        }
        Inertia {
            m: j.mass,
            h,
            i: i_o,
        }
    }

    /// The backward pass: composite inertias and the mass matrix (if `MASS`), body forces and
    /// the bias (if `vel` is given).
    #[inline(always)]
    fn backward<const MASS: bool>(
        &self,
        f: &FastFrames<N>,
        vel: Option<&Velocities<N>>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        let mut mass = SMatrix::<f64, N, N>::zeros();
        let mut tau = SVector::<f64, N>::zeros();
        let mut comp = Inertia {
            m: 0.0,
            h: Vector3::zeros(),
            i: Matrix3::zeros(),
        };
        let (mut f_n, mut f_f) = (Vector3::zeros(), Vector3::zeros());
        let g = &self.gravity;
        for i in (0..N).rev() {
            let body = self.body_inertia(f, i);
            let (z, s) = (&f.axis[i], &f.moment[i]);
            if MASS {
                comp.add(&body);
                let (n, fo) = comp.apply(z, s);
                for j in 0..=i {
                    let mji = f.axis[j].dot(&n) + f.moment[j].dot(&fo);
                    mass[(j, i)] = mji;
                    mass[(i, j)] = mji;
                }
            }
            if let Some(vel) = vel {
                // f_i = I a + v x* (I v) - I (0, g)
                let (w, v) = (&vel.w[i], &vel.v[i]);
                let (ln, lf) = body.apply(w, v);
                let (an, af) = body.apply(&vel.alpha[i], &vel.acc[i]);
                f_n += an + w.cross(&ln) + v.cross(&lf) - body.h.cross(g);
                f_f += af + w.cross(&lf) - g * body.m;
                tau[i] = z.dot(&f_n) + s.dot(&f_f);
            }
        }
        (mass, tau)
    }

    /// Everything at once: forward kinematics, `M(q)`, bias `C dq + G`, and the tracked point's
    /// position, velocity, Jacobian and `dJ/dt dq`.
    #[inline]
    pub fn terms(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> FastTerms<N> {
        let f = self.frames(q);
        let vel = self.velocities(&f, dq);
        let (mass_matrix, bias) = self.backward::<true>(&f, Some(&vel));
        let (point_velocity, point_jdot_dq) = self.point_motion_of(&f, &vel);
        FastTerms {
            mass_matrix,
            bias,
            point_position: f.point,
            point_velocity,
            point_jacobian: f.point_jacobian(),
            point_jdot_dq,
        }
    }

    /// The joint-space mass matrix `M(q)` (CRBA), kg m^2.
    #[inline]
    pub fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let f = self.frames(q);
        self.backward::<true>(&f, None).0
    }

    /// The bias `C(q, dq) dq + G(q)` (RNEA with `ddq = 0`), N m.
    #[inline]
    pub fn bias(&self, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> SVector<f64, N> {
        let f = self.frames(q);
        let vel = self.velocities(&f, dq);
        self.backward::<false>(&f, Some(&vel)).1
    }

    /// Position of the tracked point, m.
    #[inline]
    pub fn point_position(&self, q: &SVector<f64, N>) -> Vector3<f64> {
        self.frames(q).point
    }

    /// Jacobian (3 x N) of the tracked point.
    #[inline]
    pub fn point_jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, 3, N> {
        self.frames(q).point_jacobian()
    }

    /// Velocity `J dq` (m/s) and `dJ/dt dq` (m/s^2) of the tracked point.
    #[inline]
    pub fn point_motion(
        &self,
        q: &SVector<f64, N>,
        dq: &SVector<f64, N>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let f = self.frames(q);
        let vel = self.velocities(&f, dq);
        self.point_motion_of(&f, &vel)
    }
}
