//! Bezier (Bernstein) polynomials: the stance force profiles.

/// Evaluates the Bezier polynomial with coefficients `alpha` (degree `alpha.len() - 1`) at
/// `s` in `[0, 1]`: `sum_k alpha_k C(M, k) s^k (1 - s)^(M - k)`.
///
/// ```
/// use hoppy_controller_node::bezier::bezier;
/// // The end coefficients are the end values.
/// assert_eq!(bezier(&[2.0, 5.0, -1.0], 0.0), 2.0);
/// assert_eq!(bezier(&[2.0, 5.0, -1.0], 1.0), -1.0);
/// ```
pub fn bezier(alpha: &[f64], s: f64) -> f64 {
    // de Casteljau on a stack copy (the controller evaluates this at every evaluation of the
    // dynamics; `powi` is a libcall).
    const MAX: usize = 16;
    let n = alpha.len();
    if n == 0 {
        return 0.0;
    }
    if n > MAX {
        return bezier_powi(alpha, s);
    }
    let t = 1.0 - s;
    let mut b = [0.0; MAX];
    b[..n].copy_from_slice(alpha);
    for r in 1..n {
        for i in 0..n - r {
            b[i] = b[i] * t + b[i + 1] * s;
        }
    }
    b[0]
}

/// [`bezier`] for any degree, with `powi`.
fn bezier_powi(alpha: &[f64], s: f64) -> f64 {
    let m = alpha.len().saturating_sub(1);
    let s1 = 1.0 - s;
    let mut binom = 1.0;
    let mut sum = 0.0;
    for (k, a) in alpha.iter().enumerate() {
        sum += a * binom * s.powi(k as i32) * s1.powi((m - k) as i32);
        binom = binom * (m - k) as f64 / (k + 1) as f64;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_explicit_degree_four_basis() {
        let a = [0.0, 20.0, 100.0, 0.0, 0.0];
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let t = 1.0 - s;
            let explicit = 20.0 * 4.0 * s * t.powi(3) + 100.0 * 6.0 * s * s * t * t;
            assert!((bezier(&a, s) - explicit).abs() < 1e-12);
        }
    }

    #[test]
    fn high_degrees_agree_with_the_powi_form() {
        let a: Vec<f64> = (0..20).map(|k| (k as f64 * 0.7).sin()).collect();
        assert_eq!(bezier(&[], 0.3), 0.0);
        for n in [1, 2, 5, 15, 16, 17, 20] {
            for i in 0..=10 {
                let s = i as f64 / 10.0;
                let (fast, slow) = (bezier(&a[..n], s), bezier_powi(&a[..n], s));
                assert!((fast - slow).abs() < 1e-12, "{n} {s}: {fast} {slow}");
            }
        }
    }

    #[test]
    fn constant_coefficients_give_a_constant() {
        for i in 0..=4 {
            assert!((bezier(&[3.0; 5], i as f64 / 4.0) - 3.0).abs() < 1e-12);
        }
    }
}
