//! Rigid-body dynamics of a [`Chain`]: CRBA mass matrix, RNEA, gravity, the Christoffel
//! Coriolis matrix, energies and the centre of mass. All in the root frame; gravity is an
//! argument (the root frame's gravitational acceleration, e.g. `(0, 0, -9.81)` m/s^2).
//!
//! Spatial vectors are written as pairs of 3-vectors in Plücker coordinates at the root
//! origin: a motion `(w, v)` (angular velocity, velocity of the body point at the origin) and
//! a force `(n, f)` (moment about the origin, force).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::{Kinematics, Motion};

/// Mass, CoM and inertia about the CoM of every body, in the root frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WorldBodies<const N: usize> {
    m: [f64; N],
    c: [Vector3<f64>; N],
    i_c: [Matrix3<f64>; N],
}

/// A spatial inertia at the root origin: mass, first moment `h = m c`, rotational inertia
/// about the origin.
#[derive(Debug, Clone, Copy)]
struct SpatialInertia {
    m: f64,
    h: Vector3<f64>,
    i_o: Matrix3<f64>,
}

impl SpatialInertia {
    fn zero() -> Self {
        Self {
            m: 0.0,
            h: Vector3::zeros(),
            i_o: Matrix3::zeros(),
        }
    }

    /// Body of mass `m`, CoM `c` and inertia `i_c` about the CoM (all in the root frame).
    fn from_body(m: f64, c: &Vector3<f64>, i_c: &Matrix3<f64>) -> Self {
        let mut i_o = *i_c;
        // parallel axis: + m (|c|^2 I - c c^T)
        let cc = c.norm_squared();
        for r in 0..3 {
            for k in 0..3 {
                let delta = if r == k { cc } else { 0.0 };
                i_o[(r, k)] += m * (delta - c[r] * c[k]);
            }
        }
        Self { m, h: c * m, i_o }
    }

    fn add(&mut self, other: &Self) {
        self.m += other.m;
        self.h += other.h;
        self.i_o += other.i_o;
    }

    /// Momentum `(n, f)` of this inertia moving with `(w, v)`.
    #[inline]
    fn apply(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (self.i_o * w + self.h.cross(v), v * self.m - self.h.cross(w))
    }
}

/// Spatial motion cross product `(w1, v1) x (w2, v2)`.
#[inline]
fn motion_cross(
    a: &(Vector3<f64>, Vector3<f64>),
    b: &(Vector3<f64>, Vector3<f64>),
) -> (Vector3<f64>, Vector3<f64>) {
    (a.0.cross(&b.0), a.0.cross(&b.1) + a.1.cross(&b.0))
}

/// Pairing of a motion and a force.
#[inline]
fn dot(m: &(Vector3<f64>, Vector3<f64>), f: &(Vector3<f64>, Vector3<f64>)) -> f64 {
    m.0.dot(&f.0) + m.1.dot(&f.1)
}

impl<const N: usize> Kinematics<'_, N> {
    /// Mass and world CoM of body `i`.
    #[inline]
    fn body_world_com(&self, i: usize) -> (f64, Vector3<f64>) {
        let b = &self.chain.joints[i].body;
        (b.mass, self.pos[i] + self.rot[i] * b.com)
    }

    /// Mass, CoM and inertia about the CoM of every body, in the root frame (computed once
    /// and shared by CRBA and RNEA in a simulator step).
    pub(crate) fn world_bodies(&self) -> WorldBodies<N> {
        let mut wb = WorldBodies {
            m: [0.0; N],
            c: [Vector3::zeros(); N],
            i_c: [Matrix3::zeros(); N],
        };
        for i in 0..N {
            let b = &self.chain.joints[i].body;
            let r = &self.rot[i];
            wb.m[i] = b.mass;
            wb.c[i] = self.pos[i] + r * b.com;
            wb.i_c[i] = r * b.inertia * r.transpose();
        }
        wb
    }

    /// Joint `i`'s unit motion `S_i` in Plücker coordinates at the root origin.
    #[inline]
    fn joint_motion(&self, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let z = self.axis[i];
        (z, self.pos[i].cross(&z))
    }

    /// Composite spatial inertias: entry `i` is the sum over bodies `i..N`.
    fn composite_inertias(&self, wb: &WorldBodies<N>) -> [SpatialInertia; N] {
        let mut comp = [SpatialInertia::zero(); N];
        let mut acc = SpatialInertia::zero();
        for i in (0..N).rev() {
            acc.add(&SpatialInertia::from_body(wb.m[i], &wb.c[i], &wb.i_c[i]));
            comp[i] = acc;
        }
        comp
    }

    /// The joint-space mass matrix `M(q)` (composite rigid body algorithm), kg m^2.
    pub fn mass_matrix(&self) -> SMatrix<f64, N, N> {
        self.mass_matrix_with(&self.world_bodies())
    }

    /// [`Kinematics::mass_matrix`] from precomputed world bodies.
    pub(crate) fn mass_matrix_with(&self, wb: &WorldBodies<N>) -> SMatrix<f64, N, N> {
        let comp = self.composite_inertias(wb);
        let mut m = SMatrix::<f64, N, N>::zeros();
        for i in (0..N).rev() {
            let (w, v) = self.joint_motion(i);
            let (n, f) = comp[i].apply(&w, &v);
            for j in 0..=i {
                // angular momentum about joint j's origin, along its axis
                let mji = self.axis[j].dot(&(n - self.pos[j].cross(&f)));
                m[(j, i)] = mji;
                m[(i, j)] = mji;
            }
        }
        m
    }

    /// Gravity torques `G(q)` for the gravitational acceleration `gravity`, N m.
    pub fn gravity(&self, gravity: &Vector3<f64>) -> SVector<f64, N> {
        let mut tau = SVector::<f64, N>::zeros();
        let mut m = 0.0;
        let mut mc = Vector3::zeros();
        for i in (0..N).rev() {
            let (mi, ci) = self.body_world_com(i);
            m += mi;
            mc += ci * mi;
            tau[i] = self.axis[i].dot(&(mc - self.pos[i] * m).cross(&(-gravity)));
        }
        tau
    }

    /// Partial derivatives `dM/dq_k`, `k = 0..N` (analytic, from the composite inertias).
    pub fn mass_matrix_partials(&self) -> [SMatrix<f64, N, N>; N] {
        let comp = self.composite_inertias(&self.world_bodies());
        let s: [_; N] = std::array::from_fn(|i| self.joint_motion(i));
        let mut out = [SMatrix::<f64, N, N>::zeros(); N];
        for (k, dm) in out.iter_mut().enumerate() {
            for j in 0..N {
                for i in 0..=j {
                    let val = if k <= j {
                        if i <= k {
                            let f = comp[j].apply(&s[j].0, &s[j].1);
                            dot(&motion_cross(&s[i], &s[k]), &f)
                        } else {
                            0.0
                        }
                    } else {
                        let fj = comp[k].apply(&s[j].0, &s[j].1);
                        let fi = comp[k].apply(&s[i].0, &s[i].1);
                        dot(&motion_cross(&s[i], &s[k]), &fj)
                            + dot(&motion_cross(&s[j], &s[k]), &fi)
                    };
                    dm[(i, j)] = val;
                    dm[(j, i)] = val;
                }
            }
        }
        out
    }

    /// The Coriolis matrix `C(q, dq)` in Christoffel form,
    /// `C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k`, so that
    /// `dM/dt - 2C` is skew-symmetric and `C dq` is the velocity part of the RNEA bias.
    pub fn coriolis_matrix(&self, dq: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let dm = self.mass_matrix_partials();
        let mut c = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            for j in 0..N {
                let mut sum = 0.0;
                for k in 0..N {
                    sum += (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * dq[k];
                }
                c[(i, j)] = 0.5 * sum;
            }
        }
        c
    }

    /// Potential energy `-sum_i m_i gravity . c_i` (zero at the root origin), J.
    pub fn potential_energy(&self, gravity: &Vector3<f64>) -> f64 {
        (0..N)
            .map(|i| {
                let (m, c) = self.body_world_com(i);
                -m * gravity.dot(&c)
            })
            .sum()
    }

    /// Centre of mass of the moving bodies, m (the origin if the chain has no mass).
    pub fn com(&self) -> Vector3<f64> {
        let total = self.chain.total_mass;
        if total <= 0.0 {
            return Vector3::zeros();
        }
        let mut mc = Vector3::zeros();
        for i in 0..N {
            let (m, c) = self.body_world_com(i);
            mc += c * m;
        }
        mc / total
    }
}

impl<const N: usize> Motion<'_, '_, N> {
    /// Inverse dynamics (recursive Newton-Euler): the joint torques, N m, that produce the
    /// motion's `ddq` under `gravity`. With `ddq = None` this is the bias `C(q,dq) dq + G(q)`.
    pub fn inverse_dynamics(&self, gravity: &Vector3<f64>) -> SVector<f64, N> {
        self.inverse_dynamics_with(&self.kin.world_bodies(), gravity)
    }

    /// [`Motion::inverse_dynamics`] from precomputed world bodies.
    pub(crate) fn inverse_dynamics_with(
        &self,
        wb: &WorldBodies<N>,
        gravity: &Vector3<f64>,
    ) -> SVector<f64, N> {
        let kin = self.kin;
        let mut tau = SVector::<f64, N>::zeros();
        // Force and moment (about the child's origin) transmitted from the child body.
        let mut f_child = Vector3::zeros();
        let mut n_child = Vector3::zeros();
        let mut o_child = Vector3::zeros();
        for i in (0..N).rev() {
            let (m, c, i_c) = (wb.m[i], wb.c[i], wb.i_c[i]);
            let o = kin.pos[i];
            let r = c - o;
            let w = self.omega[i];
            let a_c = self.acc[i] + self.alpha[i].cross(&r) + w.cross(&w.cross(&r));
            let f = (a_c - gravity) * m;
            let n_c = i_c * self.alpha[i] + w.cross(&(i_c * w));
            let n = n_c + r.cross(&f) + n_child + (o_child - o).cross(&f_child);
            let f_tot = f + f_child;
            tau[i] = kin.axis[i].dot(&n);
            f_child = f_tot;
            n_child = n;
            o_child = o;
        }
        tau
    }

    /// Kinetic energy `sum_i 1/2 (m_i |v_ci|^2 + w_i . I_i w_i)`, J (equals `1/2 dq^T M dq`).
    pub fn kinetic_energy(&self) -> f64 {
        let kin = self.kin;
        let wb = kin.world_bodies();
        (0..N)
            .map(|i| {
                let (m, c, i_c) = (wb.m[i], wb.c[i], wb.i_c[i]);
                let w = self.omega[i];
                let v = self.vel[i] + w.cross(&(c - kin.pos[i]));
                0.5 * (m * v.norm_squared() + w.dot(&(i_c * w)))
            })
            .sum()
    }
}
