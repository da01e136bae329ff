//! Cholesky factorisation of the 4x4 joint-space inertia, written out: the dynamics solve one
//! or two such systems at every evaluation, and the general factorisation's loops and checks
//! cost more than the arithmetic (about 40 flops to factor, 32 per solve).

use nalgebra::{Matrix4, Vector4};

/// `A = L L^T` of a symmetric positive definite 4x4 matrix (its lower triangle is read).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chol4 {
    /// Row-major lower triangle of `L`, off-diagonal entries only: (1,0) (2,0) (2,1) (3,0)
    /// (3,1) (3,2).
    off: [f64; 6],
    /// `1 / L[i][i]`.
    inv_diag: [f64; 4],
}

impl Chol4 {
    /// Factors `a`; `None` unless every pivot is positive and finite (`a` not positive
    /// definite, or not finite).
    #[inline]
    pub fn new(a: &Matrix4<f64>) -> Option<Self> {
        let pivot = |d: f64| (d > 0.0 && d.is_finite()).then(|| 1.0 / d.sqrt());
        let i0 = pivot(a[(0, 0)])?;
        let l10 = a[(1, 0)] * i0;
        let l20 = a[(2, 0)] * i0;
        let l30 = a[(3, 0)] * i0;
        let i1 = pivot(a[(1, 1)] - l10 * l10)?;
        let l21 = (a[(2, 1)] - l20 * l10) * i1;
        let l31 = (a[(3, 1)] - l30 * l10) * i1;
        let i2 = pivot(a[(2, 2)] - l20 * l20 - l21 * l21)?;
        let l32 = (a[(3, 2)] - l30 * l20 - l31 * l21) * i2;
        let i3 = pivot(a[(3, 3)] - l30 * l30 - l31 * l31 - l32 * l32)?;
        Some(Self {
            off: [l10, l20, l21, l30, l31, l32],
            inv_diag: [i0, i1, i2, i3],
        })
    }

    /// Solves `A x = b`.
    #[inline]
    pub fn solve(&self, b: &Vector4<f64>) -> Vector4<f64> {
        let [l10, l20, l21, l30, l31, l32] = self.off;
        let [i0, i1, i2, i3] = self.inv_diag;
        // L z = b
        let z0 = b[0] * i0;
        let z1 = (b[1] - l10 * z0) * i1;
        let z2 = (b[2] - l20 * z0 - l21 * z1) * i2;
        let z3 = (b[3] - l30 * z0 - l31 * z1 - l32 * z2) * i3;
        // L^T x = z
        let x3 = z3 * i3;
        let x2 = (z2 - l32 * x3) * i2;
        let x1 = (z1 - l21 * x2 - l31 * x3) * i1;
        let x0 = (z0 - l10 * x1 - l20 * x2 - l30 * x3) * i0;
        Vector4::new(x0, x1, x2, x3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(seed: u64) -> Matrix4<f64> {
        let mut s = seed;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let b = Matrix4::from_fn(|_, _| next());
        // Badly scaled like HOPPY's inertia (0.6 down to 5e-4 on the diagonal).
        let d = Matrix4::from_diagonal(&Vector4::new(0.8, 0.8, 0.06, 0.02));
        d * (b * b.transpose() + Matrix4::identity() * 0.05) * d
    }

    #[test]
    fn solves_like_the_general_factorisation() {
        for seed in 1..200u64 {
            let a = spd(seed * 0x9e37_79b9_7f4a_7c15);
            let b = Vector4::new(1.0, -2.0, 0.5, 3.0);
            let ours = Chol4::new(&a).expect("SPD").solve(&b);
            let general = a.cholesky().expect("SPD").solve(&b);
            let scale = general.amax();
            assert!(
                (ours - general).amax() <= 1e-12 * scale,
                "{a} {ours} {general}"
            );
            assert!((a * ours - b).amax() <= 1e-12 * b.amax() * a.amax() / a.amin().max(1e-3));
        }
    }

    #[test]
    fn refuses_what_is_not_positive_definite() {
        let mut a = Matrix4::identity();
        a[(2, 2)] = -1.0;
        assert!(Chol4::new(&a).is_none());
        a[(2, 2)] = 0.0;
        assert!(Chol4::new(&a).is_none());
        a[(2, 2)] = f64::NAN;
        assert!(Chol4::new(&a).is_none());
        // Rank one: the second pivot vanishes.
        let v = Vector4::new(1.0, 2.0, 3.0, 4.0);
        assert!(Chol4::new(&(v * v.transpose())).is_none());
        assert!(Chol4::new(&Matrix4::identity()).is_some());
    }
}
