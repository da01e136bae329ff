//! `sin_cos` for the dynamics kernels, written out so that it inlines.
//!
//! Why not `f64::sin_cos`: it is a call into the platform's libm, ~175 instructions here
//! (glibc's `__sincos_fma`, with its rounding-mode save and restore), and the kernels take four
//! per evaluation: 13 % of the closed loop's instructions. This one is ~60, inlined, and its
//! bits do not depend on which libm the machine has, so neither do the kernels'.
//!
//! The method is the classic one (fdlibm, musl): reduce `x` by the nearest multiple `n` of
//! `pi/2` with a Cody-Waite split of `pi/2` (exact for `|n| < 2^20`, as `n` times a 33-bit
//! part has at most 53 significant bits), keep the remainder as a head and a tail, evaluate
//! the minimax polynomials of `sin` and `cos` on `[-pi/4, pi/4]` and pick by the quadrant
//! `n mod 4`. Errors stay within one unit in the last place of libm's result for
//! `|x| < 1.6e6` (checked in the tests); larger and non-finite arguments go to
//! `f64::sin_cos`.

/// `2 / pi`.
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
// `pi/2` in three 33-bit parts and their tails (fdlibm's e_rem_pio2.c): `PIO2_k` exact to 33
// bits, `PIO2_kT = pi/2 - PIO2_1 - ... - PIO2_k`.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_1T: f64 = 6.077_100_506_506_192e-11;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_6e-21;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
const PIO2_3T: f64 = 8.478_427_660_368_9e-32;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer.
const TO_INT: f64 = 1.5 / f64::EPSILON;
/// `|n| < 2^20` keeps `n * PIO2_k` exact; beyond this libm takes over.
const REDUCTION_LIMIT: f64 = 1.6e6;

/// The biased binary exponent of `x`.
#[inline(always)]
fn exponent(x: f64) -> i64 {
    ((x.to_bits() >> 52) & 0x7ff) as i64
}

/// `x - n pi/2` as a head and a tail, for `n` the nearest integer to `x / (pi/2)`. The first
/// round is good to ~85 bits relative to `x`; where the remainder has cancelled more than 16
/// (then 49) of `x`'s bits, the next part of `pi/2` is taken in (fdlibm's medium case).
#[inline(always)]
fn reduce(x: f64, n: f64) -> (f64, f64) {
    let mut r = x - n * PIO2_1;
    let mut w = n * PIO2_1T;
    let mut head = r - w;
    let ex = exponent(x);
    if ex - exponent(head) > 16 {
        (r, w, head) = next_part(r, n, PIO2_2, PIO2_2T);
        if ex - exponent(head) > 49 {
            (r, w, head) = next_part(r, n, PIO2_3, PIO2_3T);
        }
    }
    (head, (r - head) - w)
}

/// One more round of the reduction: `r - n part`, exactly, and the new tail `w` and head.
#[inline(always)]
fn next_part(t: f64, n: f64, part: f64, tail: f64) -> (f64, f64, f64) {
    let w = n * part;
    let r = t - w;
    let w = n * tail - ((t - r) - w);
    (r, w, r - w)
}

/// The two-part reduction of [`sin_cos4`], branch-free: `next_part` after the first 33 bits.
#[inline(always)]
fn reduce_two_parts(x: f64, n: f64) -> (f64, f64) {
    let (r, w, head) = next_part(x - n * PIO2_1, n, PIO2_2, PIO2_2T);
    (head, (r - head) - w)
}

// fdlibm's kernel coefficients (k_sin.c, k_cos.c), |error| < 2^-58 on [-pi/4, pi/4].
const S1: f64 = -1.666_666_666_666_663_2e-1;
const S2: f64 = 8.333_333_333_322_49e-3;
const S3: f64 = -1.984_126_982_985_795e-4;
const S4: f64 = 2.755_731_370_707_006_8e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;
const C1: f64 = 4.166_666_666_666_66e-2;
const C2: f64 = -1.388_888_888_887_411e-3;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// `sin` of `x + y` on `[-pi/4, pi/4]`, `y` the tail of the reduced argument.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// `cos` of `x + y` on `[-pi/4, pi/4]`.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    one_minus + (((1.0 - one_minus) - hz) + (z * r - x * y))
}

/// Whether the reduction is exact for `x` (false for NaN and infinities too).
#[inline(always)]
fn in_range(x: f64) -> bool {
    x.abs() < REDUCTION_LIMIT
}

/// `n`, the nearest integer to `x / (pi/2)`, and `n mod 4`, read from the low mantissa bits
/// of the rounding sum (they hold `n` in two's complement), so no float-to-integer
/// conversion is needed.
#[inline(always)]
fn quadrant(x: f64) -> (f64, u64) {
    let shifted = x * INV_PIO2 + TO_INT;
    (shifted - TO_INT, shifted.to_bits() & 3)
}

/// `(sin, cos)` of `n pi/2 + head + tail` for quadrant `q = n mod 4`: odd `q` swaps sin and
/// cos, `q` = 2, 3 negate sin and `q` = 1, 2 negate cos. Selected by bits, without
/// branches, so the values are exactly the kernels' own.
#[inline(always)]
fn in_quadrant(q: u64, head: f64, tail: f64) -> (f64, f64) {
    let (ks, kc) = (
        kernel_sin(head, tail).to_bits(),
        kernel_cos(head, tail).to_bits(),
    );
    let swap = 0u64.wrapping_sub(q & 1);
    let sin_bits = (kc & swap) | (ks & !swap);
    let cos_bits = (ks & swap) | (kc & !swap);
    (
        f64::from_bits(sin_bits ^ ((q >> 1) << 63)),
        f64::from_bits(cos_bits ^ ((((q + 1) >> 1) & 1) << 63)),
    )
}

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !in_range(x) {
        return x.sin_cos();
    }
    let (n, q) = quadrant(x);
    let (head, tail) = reduce(x, n);
    in_quadrant(q, head, tail)
}

/// `(sin, cos)` of four angles at once, branch-free so that the lanes vectorise: the
/// reduction always takes two parts of `pi/2` (good to ~118 bits relative to `x`, which only
/// an argument within ~2^-50 of a nonzero multiple of `pi/2` could outrun).
#[inline(always)]
pub fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    if !x.iter().all(|&x| in_range(x)) {
        let sc = x.map(f64::sin_cos);
        return (sc.map(|p| p.0), sc.map(|p| p.1));
    }
    let mut s = [0.0; 4];
    let mut c = [0.0; 4];
    for i in 0..4 {
        let (n, q) = quadrant(x[i]);
        let (head, tail) = reduce_two_parts(x[i], n);
        (s[i], c[i]) = in_quadrant(q, head, tail);
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between `a` and the libm reference `b`, with `b`'s own ulp
    /// (at least that of 2^-60, so that results near zero are judged absolutely).
    fn ulps(a: f64, b: f64) -> f64 {
        let scale = b.abs().max(2f64.powi(-60));
        let ulp = f64::EPSILON * 2f64.powi(scale.log2().floor() as i32);
        (a - b).abs() / ulp
    }

    /// A small deterministic generator (xorshift), uniform in `[lo, hi)`.
    fn uniform(state: &mut u64, lo: f64, hi: f64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        lo + (hi - lo) * ((*state >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn worst_over(lo: f64, hi: f64, samples: usize) -> f64 {
        let mut state = 0x9e37_79b9_7f4a_7c15;
        let mut worst: f64 = 0.0;
        for _ in 0..samples {
            let x = uniform(&mut state, lo, hi);
            let (s, c) = sin_cos(x);
            let (s_ref, c_ref) = x.sin_cos();
            worst = worst.max(ulps(s, s_ref)).max(ulps(c, c_ref));
        }
        worst
    }

    #[test]
    fn within_one_ulp_of_libm_over_joint_ranges_and_many_turns() {
        for (lo, hi) in [
            (-4.0, 4.0),
            (-0.8, 0.8),
            (-1e-6, 1e-6),
            (-700.0, 700.0),
            (1e3, 1e6),
        ] {
            let worst = worst_over(lo, hi, 200_000);
            assert!(worst <= 1.0, "[{lo}, {hi}]: {worst} ulp");
        }
    }

    #[test]
    fn four_at_once_within_one_ulp_of_libm() {
        let mut state = 0x2545_f491_4f6c_dd1d;
        let mut worst: f64 = 0.0;
        for (lo, hi) in [(-4.0, 4.0), (-700.0, 700.0), (1e3, 1e6)] {
            for _ in 0..50_000 {
                let x = [0; 4].map(|_| uniform(&mut state, lo, hi));
                let (s, c) = sin_cos4(x);
                for i in 0..4 {
                    let (s_ref, c_ref) = x[i].sin_cos();
                    worst = worst.max(ulps(s[i], s_ref)).max(ulps(c[i], c_ref));
                }
            }
        }
        assert!(worst <= 1.0, "{worst} ulp");
        for k in -64..=64 {
            let x = [
                k as f64 * std::f64::consts::FRAC_PI_2,
                k as f64 * 0.5,
                1e-9,
                -0.0,
            ];
            let (s, c) = sin_cos4(x);
            for i in 0..4 {
                let (s_ref, c_ref) = x[i].sin_cos();
                assert!(
                    ulps(s[i], s_ref) <= 1.0 && ulps(c[i], c_ref) <= 1.0,
                    "{}",
                    x[i]
                );
            }
        }
        let (s, c) = sin_cos4([0.0, f64::NAN, 1e300, 1.0]);
        assert_eq!((s[0], c[0], s[3], c[3]), (0.0, 1.0, 1f64.sin(), 1f64.cos()));
        assert!(s[1].is_nan() && c[1].is_nan());
        assert_eq!((s[2], c[2]), 1e300f64.sin_cos());
    }

    #[test]
    fn quadrant_boundaries_and_multiples_of_half_pi() {
        for k in -64..=64 {
            let centre = k as f64 * std::f64::consts::FRAC_PI_2;
            for dx in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9, 0.78, -0.78] {
                let x = centre + dx;
                let (s, c) = sin_cos(x);
                let (s_ref, c_ref) = x.sin_cos();
                assert!(ulps(s, s_ref) <= 1.0, "sin({x}): {s} against {s_ref}");
                assert!(ulps(c, c_ref) <= 1.0, "cos({x}): {c} against {c_ref}");
            }
        }
    }

    /// The constants are fdlibm's bit patterns (e_rem_pio2.c, k_sin.c, k_cos.c).
    #[test]
    fn constants_are_fdlibms_bits() {
        let bits = [
            (INV_PIO2, 0x3FE4_5F30_6DC9_C883),
            (PIO2_1, 0x3FF9_21FB_5440_0000),
            (PIO2_1T, 0x3DD0_B461_1A62_6331),
            (PIO2_2, 0x3DD0_B461_1A60_0000),
            (PIO2_2T, 0x3BA3_198A_2E03_7073),
            (PIO2_3, 0x3BA3_198A_2E00_0000),
            (PIO2_3T, 0x397B_839A_2520_49C1),
            (S1, 0xBFC5_5555_5555_5549),
            (S2, 0x3F81_1111_1110_F8A6),
            (S3, 0xBF2A_01A0_19C1_61D5),
            (S4, 0x3EC7_1DE3_57B1_FE7D),
            (S5, 0xBE5A_E5E6_8A2B_9CEB),
            (S6, 0x3DE5_D93A_5ACF_D57C),
            (C1, 0x3FA5_5555_5555_554C),
            (C2, 0xBF56_C16C_16C1_5177),
            (C3, 0x3EFA_01A0_19CB_1590),
            (C4, 0xBE92_7E4F_809C_52AD),
            (C5, 0x3E21_EE9E_BDB4_B1C4),
            (C6, 0xBDA8_FAE9_BE88_38D4),
        ];
        for (i, (value, expected)) in bits.into_iter().enumerate() {
            assert_eq!(value.to_bits(), expected, "constant {i}: {value:e}");
        }
    }

    #[test]
    fn exact_values_signs_and_what_libm_takes_over() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(-0.0).0.is_sign_negative());
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        // Beyond the reduction's range the answer is libm's own.
        assert_eq!(sin_cos(1e300), 1e300f64.sin_cos());
        assert_eq!(sin_cos(-3e6), (-3e6f64).sin_cos());
    }
}
