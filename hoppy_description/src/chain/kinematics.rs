//! Forward kinematics, velocity/acceleration pass and point Jacobians of a [`Chain`].

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::{Chain, FrameId};
use crate::urdf::Transform;

/// The forward kinematics of a [`Chain`] at one configuration `q`, in the root frame.
///
/// Made by [`Chain::kinematics`]; everything that depends only on `q` is a method here.
#[derive(Debug, Clone)]
pub struct Kinematics<'a, const N: usize> {
    pub(super) chain: &'a Chain<N>,
    pub(super) q: SVector<f64, N>,
    /// Rotation of body i's frame.
    pub(super) rot: [Matrix3<f64>; N],
    /// Origin of body i's frame (a point of joint i's axis), m.
    pub(super) pos: [Vector3<f64>; N],
    /// Unit axis of joint i.
    pub(super) axis: [Vector3<f64>; N],
}

/// Velocities and accelerations of every body (the recursive velocity pass), in the root frame.
///
/// Made by [`Kinematics::motion`]. With `ddq = 0` the accelerations are the velocity-product
/// terms `dJ/dt dq`.
#[derive(Debug, Clone)]
pub struct Motion<'k, 'a, const N: usize> {
    pub(super) kin: &'k Kinematics<'a, N>,
    pub(super) dq: SVector<f64, N>,
    /// Angular velocity of body i, rad/s.
    pub(super) omega: [Vector3<f64>; N],
    /// Linear velocity of body i's origin, m/s.
    pub(super) vel: [Vector3<f64>; N],
    /// Angular acceleration of body i, rad/s^2.
    pub(super) alpha: [Vector3<f64>; N],
    /// Linear acceleration of body i's origin, m/s^2.
    pub(super) acc: [Vector3<f64>; N],
}

impl<const N: usize> Chain<N> {
    /// Forward kinematics at `q` (rad, root to tip).
    pub fn kinematics(&self, q: &SVector<f64, N>) -> Kinematics<'_, N> {
        let mut rot = [Matrix3::identity(); N];
        let mut pos = [Vector3::zeros(); N];
        let mut axis = [Vector3::zeros(); N];
        let mut r_parent = Matrix3::identity();
        let mut p_parent = Vector3::zeros();
        for i in 0..N {
            let j = &self.joints[i];
            let r_joint = if j.origin_is_translation {
                r_parent
            } else {
                r_parent * j.origin.rotation
            };
            let p = p_parent + r_parent * j.origin.translation;
            axis[i] = r_joint * j.axis;
            let r = j.rotate(&r_joint, q[i]);
            rot[i] = r;
            pos[i] = p;
            r_parent = r;
            p_parent = p;
        }
        Kinematics {
            chain: self,
            q: *q,
            rot,
            pos,
            axis,
        }
    }
}

impl<'a, const N: usize> Kinematics<'a, N> {
    /// The chain these kinematics belong to.
    pub fn chain(&self) -> &'a Chain<N> {
        self.chain
    }

    /// The configuration, rad.
    pub fn q(&self) -> &SVector<f64, N> {
        &self.q
    }

    /// Pose of body `i` (the child link of moving joint `i`). Panics if `i >= N`.
    pub fn body_pose(&self, i: usize) -> Transform {
        Transform {
            rotation: self.rot[i],
            translation: self.pos[i],
        }
    }

    /// Unit axis of moving joint `i` in the root frame. Panics if `i >= N`.
    pub fn joint_axis(&self, i: usize) -> Vector3<f64> {
        self.axis[i]
    }

    /// Pose of moving joint `i`'s frame before its own rotation, i.e. the frame in which its
    /// `<origin>` places it (the parent body's orientation composed with the origin's rpy).
    /// Panics if `i >= N`.
    pub fn joint_frame_pose(&self, i: usize) -> Transform {
        let r_body = self.chain.joints[i].rotation(self.q[i]);
        Transform {
            rotation: self.rot[i] * r_body.transpose(),
            translation: self.pos[i],
        }
    }

    /// Pose of a frame (a link). Panics if `frame` belongs to another, larger chain.
    pub fn frame_pose(&self, frame: FrameId) -> Transform {
        let f = &self.chain.frames[frame.0];
        match f.body {
            None => f.offset,
            Some(b) => self.body_pose(b).compose(&f.offset),
        }
    }

    /// Pose of every frame, root to tip, with its link name.
    pub fn frame_poses(&self) -> Vec<(&'a str, Transform)> {
        (0..self.chain.frames.len())
            .map(|i| {
                (
                    self.chain.frames[i].name.as_str(),
                    self.frame_pose(FrameId(i)),
                )
            })
            .collect()
    }

    /// Position of a point given in `frame`'s coordinates, m.
    pub fn point_position(&self, frame: FrameId, point: &Vector3<f64>) -> Vector3<f64> {
        self.frame_pose(frame).apply(point)
    }

    /// Body that `frame` moves with and the point's world position.
    #[inline]
    fn locate(&self, frame: FrameId, point: &Vector3<f64>) -> (Option<usize>, Vector3<f64>) {
        let f = &self.chain.frames[frame.0];
        let p = match f.body {
            None => f.offset.apply(point),
            Some(b) => self.rot[b] * f.offset.apply(point) + self.pos[b],
        };
        (f.body, p)
    }

    /// Linear Jacobian `d p / d q` (3 x N) of a point given in `frame`'s coordinates.
    ///
    /// Column `j` is `z_j x (p - o_j)` for the joints that move the point, zero otherwise.
    pub fn point_jacobian(&self, frame: FrameId, point: &Vector3<f64>) -> SMatrix<f64, 3, N> {
        let (body, p) = self.locate(frame, point);
        self.jacobian_of_world_point(body, &p)
    }

    /// Linear Jacobian (3 x N) of a world point `p` rigidly attached to `body` (`None`: the
    /// root, giving zeros).
    #[inline]
    pub fn jacobian_of_world_point(
        &self,
        body: Option<usize>,
        p: &Vector3<f64>,
    ) -> SMatrix<f64, 3, N> {
        let mut jac = SMatrix::<f64, 3, N>::zeros();
        if let Some(b) = body {
            for j in 0..=b {
                jac.set_column(j, &self.axis[j].cross(&(p - self.pos[j])));
            }
        }
        jac
    }

    /// Angular Jacobian (3 x N) of any frame attached to body `body` (`None`: the root).
    pub fn angular_jacobian(&self, body: Option<usize>) -> SMatrix<f64, 3, N> {
        let mut jac = SMatrix::<f64, 3, N>::zeros();
        if let Some(b) = body {
            for j in 0..=b {
                jac.set_column(j, &self.axis[j]);
            }
        }
        jac
    }

    /// The velocity pass: body velocities for `dq` (rad/s) and accelerations for `ddq`
    /// (rad/s^2; `None` = zero, which makes the accelerations the `dJ/dt dq` terms).
    pub fn motion<'k>(
        &'k self,
        dq: &SVector<f64, N>,
        ddq: Option<&SVector<f64, N>>,
    ) -> Motion<'k, 'a, N> {
        let mut omega = [Vector3::zeros(); N];
        let mut vel = [Vector3::zeros(); N];
        let mut alpha = [Vector3::zeros(); N];
        let mut acc = [Vector3::zeros(); N];
        let (mut w_p, mut v_p, mut al_p, mut a_p) = (
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
        );
        let mut o_p = Vector3::zeros();
        for i in 0..N {
            let d = self.pos[i] - o_p;
            let wd = w_p.cross(&d);
            v_p += wd;
            a_p += al_p.cross(&d) + w_p.cross(&wd);
            let zdq = self.axis[i] * dq[i];
            al_p += w_p.cross(&zdq);
            if let Some(ddq) = ddq {
                al_p += self.axis[i] * ddq[i];
            }
            w_p += zdq;
            o_p = self.pos[i];
            omega[i] = w_p;
            vel[i] = v_p;
            alpha[i] = al_p;
            acc[i] = a_p;
        }
        Motion {
            kin: self,
            dq: *dq,
            omega,
            vel,
            alpha,
            acc,
        }
    }
}

impl<const N: usize> Motion<'_, '_, N> {
    /// The joint velocities, rad/s.
    pub fn dq(&self) -> &SVector<f64, N> {
        &self.dq
    }

    /// Angular velocity of body `i`, rad/s. Panics if `i >= N`.
    pub fn angular_velocity(&self, i: usize) -> Vector3<f64> {
        self.omega[i]
    }

    /// Velocity (m/s) and acceleration (m/s^2) of a world point `p` rigidly attached to `body`.
    #[inline]
    pub fn world_point_motion(
        &self,
        body: Option<usize>,
        p: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match body {
            None => (Vector3::zeros(), Vector3::zeros()),
            Some(b) => {
                let r = p - self.kin.pos[b];
                let w = self.omega[b];
                let wr = w.cross(&r);
                (
                    self.vel[b] + wr,
                    self.acc[b] + self.alpha[b].cross(&r) + w.cross(&wr),
                )
            }
        }
    }

    /// Velocity `J dq` of a point given in `frame`'s coordinates, m/s.
    pub fn point_velocity(&self, frame: FrameId, point: &Vector3<f64>) -> Vector3<f64> {
        let (body, p) = self.kin.locate(frame, point);
        self.world_point_motion(body, &p).0
    }

    /// Acceleration of a point given in `frame`'s coordinates, m/s^2: `J ddq + dJ/dt dq`, i.e.
    /// `dJ/dt dq` when the motion was made with `ddq = None`.
    pub fn point_acceleration(&self, frame: FrameId, point: &Vector3<f64>) -> Vector3<f64> {
        let (body, p) = self.kin.locate(frame, point);
        self.world_point_motion(body, &p).1
    }

    /// The time derivative `dJ/dt` (3 x N) of [`Kinematics::point_jacobian`].
    pub fn point_jacobian_dot(&self, frame: FrameId, point: &Vector3<f64>) -> SMatrix<f64, 3, N> {
        let (body, p) = self.kin.locate(frame, point);
        let mut jd = SMatrix::<f64, 3, N>::zeros();
        if let Some(b) = body {
            let v_point = self.world_point_motion(body, &p).0;
            for j in 0..=b {
                let z = self.kin.axis[j];
                let z_dot = self.omega[j].cross(&z);
                let col = z_dot.cross(&(p - self.kin.pos[j])) + z.cross(&(v_point - self.vel[j]));
                jd.set_column(j, &col);
            }
        }
        jd
    }
}
