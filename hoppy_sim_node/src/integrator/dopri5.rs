//! Dormand–Prince 5(4) with Hairer's dense output of order 4.
//!
//! One accepted step at a time: the caller (the hybrid engine) decides what happens between
//! steps (event checks, phase switches, held inputs), so the integrator keeps only its step-size
//! hint and statistics.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::IntegrationError;

// Butcher tableau (Dormand & Prince 1980); the last stage is FSAL.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error estimate: 5th minus embedded 4th order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer, Nørsett & Wanner, `contd5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Error tolerances of the adaptive integrator: a component's local error must stay below
/// `atol + rtol * |y|`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Relative tolerance (default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-10).
    pub atol: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
        }
    }
}

impl Tolerances {
    /// Checks that both tolerances are finite and positive.
    pub fn validate(&self) -> Result<(), IntegrationError> {
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.atol.is_finite() && self.atol > 0.0) {
            return Err(IntegrationError::BadTolerance {
                rtol: self.rtol,
                atol: self.atol,
            });
        }
        Ok(())
    }
}

/// Counters of the integrator's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps.
    pub rejected: u64,
}

/// An accepted step with its dense output: `y(t)` for any `t` in `[t0, t1]`.
#[derive(Debug, Clone)]
pub struct DenseStep<const N: usize> {
    /// Start of the step.
    pub t0: f64,
    /// End of the step.
    pub t1: f64,
    /// State at `t1`.
    pub y1: SVector<f64, N>,
    /// Derivative at `t1` (FSAL: the next step's first stage, if the dynamics do not switch).
    pub dy1: SVector<f64, N>,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> DenseStep<N> {
    /// The 4th-order continuous extension at time `t` (clamped to the step).
    pub fn eval(&self, t: f64) -> SVector<f64, N> {
        let h = self.t1 - self.t0;
        if h <= 0.0 {
            return self.y1;
        }
        let theta = ((t - self.t0) / h).clamp(0.0, 1.0);
        let theta1 = 1.0 - theta;
        self.r[0]
            + (self.r[1] + (self.r[2] + (self.r[3] + self.r[4] * theta1) * theta) * theta1) * theta
    }
}

/// The adaptive Dormand–Prince 5(4) integrator.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Dopri5 {
    /// Tolerances.
    pub tol: Tolerances,
    /// Largest step allowed (s).
    pub h_max: f64,
    /// Step size below which integration fails (s).
    pub h_min: f64,
    /// Next step size to try; 0 lets the integrator choose an initial step.
    pub h_next: f64,
    /// Work counters.
    pub stats: Stats,
}

impl Dopri5 {
    /// A new integrator with the given tolerances and maximum step.
    pub fn new(tol: Tolerances, h_max: f64) -> Self {
        Self {
            tol,
            h_max,
            h_min: 1e-14,
            h_next: 0.0,
            stats: Stats::default(),
        }
    }

    fn err_norm<const N: usize>(
        &self,
        err: &SVector<f64, N>,
        y0: &SVector<f64, N>,
        y1: &SVector<f64, N>,
    ) -> f64 {
        let mut sum = 0.0;
        for i in 0..N {
            let sc = self.tol.atol + self.tol.rtol * y0[i].abs().max(y1[i].abs());
            let e = err[i] / sc;
            sum += e * e;
        }
        (sum / N as f64).sqrt()
    }

    /// Hairer's starting step heuristic.
    fn initial_step<const N: usize, F>(
        &mut self,
        f: &mut F,
        t: f64,
        y: &SVector<f64, N>,
        dy: &SVector<f64, N>,
        span: f64,
    ) -> f64
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        let scale = |v: f64| self.tol.atol + self.tol.rtol * v.abs();
        let mut d0 = 0.0;
        let mut d1 = 0.0;
        for i in 0..N {
            let s = scale(y[i]);
            d0 += (y[i] / s).powi(2);
            d1 += (dy[i] / s).powi(2);
        }
        let (d0, d1) = ((d0 / N as f64).sqrt(), (d1 / N as f64).sqrt());
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(self.h_max).min(span);
        let y1 = y + dy * h0;
        let dy1 = f(t + h0, &y1);
        self.stats.rhs_evals += 1;
        let mut d2 = 0.0;
        for i in 0..N {
            d2 += ((dy1[i] - dy[i]) / scale(y[i])).powi(2);
        }
        let d2 = (d2 / N as f64).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        (100.0 * h0).min(h1).min(self.h_max).min(span)
    }

    /// Evaluations of `f` per attempt of [`Self::step`] (stages 2 to 7; the first is the given
    /// `dy`). The accepted attempt is the last thing `step` does, so the last this many calls
    /// of `f` are the accepted step's stages (at `t + c h`, c = 1/5, 3/10, 4/5, 8/9, 1, 1).
    pub const EVALS_PER_ATTEMPT: usize = 6;

    /// Takes one accepted step from `(t, y)` with `dy = f(t, y)` towards `t_end` (never past it),
    /// retrying with smaller steps as needed.
    pub fn step<const N: usize, F>(
        &mut self,
        f: &mut F,
        t: f64,
        y: &SVector<f64, N>,
        dy: &SVector<f64, N>,
        t_end: f64,
    ) -> Result<DenseStep<N>, IntegrationError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        self.step_with_kinks(f, &mut || None, t, y, dy, t_end)
    }

    /// [`Self::step`] for a right-hand side with kinks (continuous, not smooth: clamps). After a
    /// rejected attempt, `kink` may give the time of the first kink that the attempt's stages
    /// saw (see [`super::KinkLog`]); the next attempt then ends there, instead of shrinking by
    /// the error's 5th root, which at a kink takes many rejections. The error test decides as
    /// always: a wrong hint costs a step, not accuracy.
    pub fn step_with_kinks<const N: usize, F, K>(
        &mut self,
        f: &mut F,
        kink: &mut K,
        t: f64,
        y: &SVector<f64, N>,
        dy: &SVector<f64, N>,
        t_end: f64,
    ) -> Result<DenseStep<N>, IntegrationError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
        K: FnMut() -> Option<f64>,
    {
        let span = t_end - t;
        if span <= 0.0 {
            return Err(IntegrationError::EmptyInterval { t, t_end });
        }
        let mut h = if self.h_next > 0.0 {
            self.h_next
        } else {
            self.initial_step(f, t, y, dy, span)
        };
        h = h.min(self.h_max);
        let h_planned = h;
        let mut rejected_last = false;
        let mut hints = 0;
        let mut onto_kink = false;
        loop {
            // Land exactly on t_end when close, instead of leaving a sliver.
            let mut last = false;
            // (Not for a step onto a kink just before t_end: stretched to t_end it would be
            // the attempt that just failed.)
            if h >= span * (1.0 - 1e-12) || (!onto_kink && t + h * 1.01 >= t_end) {
                h = span;
                last = true;
            }
            if h < self.h_min {
                return Err(IntegrationError::StepSizeUnderflow { t, h });
            }
            let k1 = *dy;
            let k2 = f(t + C2 * h, &(y + k1 * (A21 * h)));
            let k3 = f(t + C3 * h, &(y + (k1 * A31 + k2 * A32) * h));
            let k4 = f(t + C4 * h, &(y + (k1 * A41 + k2 * A42 + k3 * A43) * h));
            let k5 = f(
                t + C5 * h,
                &(y + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
            );
            let t1 = if last { t_end } else { t + h };
            let k6 = f(
                t1,
                &(y + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
            );
            let y1 = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
            let k7 = f(t1, &y1);
            self.stats.rhs_evals += Self::EVALS_PER_ATTEMPT as u64;
            let err = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
            let en = self.err_norm(&err, y, &y1);
            if !en.is_finite() || y1.iter().any(|v| !v.is_finite()) {
                // A non-finite trial is treated as a failed step; shrink hard.
                self.stats.rejected += 1;
                h *= 0.1;
                rejected_last = true;
                // A tenth of a step onto a kink no longer ends on it.
                onto_kink = false;
                if h < self.h_min {
                    return Err(IntegrationError::NonFinite { t });
                }
                continue;
            }
            if en <= 1.0 {
                self.stats.accepted += 1;
                let mut fac = if en == 0.0 { 5.0 } else { 0.9 * en.powf(-0.2) };
                fac = fac.clamp(0.2, if rejected_last { 1.0 } else { 5.0 });
                // A step cut short to land on t_end says nothing about the natural step size:
                // keep the planned one for the next call. (Not after a step that ended on a
                // kink: keeping the planned step there cost more rejections, measured.)
                let h_natural = if last && !rejected_last {
                    (h * fac).max(h_planned)
                } else {
                    h * fac
                };
                self.h_next = h_natural.min(self.h_max);
                let ydiff = y1 - y;
                let bspl = k1 * h - ydiff;
                let r = [
                    *y,
                    ydiff,
                    bspl,
                    ydiff - k7 * h - bspl,
                    (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
                ];
                return Ok(DenseStep {
                    t0: t,
                    t1,
                    y1,
                    dy1: k7,
                    r,
                });
            }
            self.stats.rejected += 1;
            rejected_last = true;
            let shrunk = h * (0.9 * en.powf(-0.2)).clamp(0.1, 0.9);
            let t1 = t + h;
            // A kink right at the start is where this step already begins: not a reason for
            // a short step. Two tries at most: an error that is not the kink's would otherwise
            // creep towards it forever (a rejection whose stages keep seeing a sign change
            // just before their end).
            (h, onto_kink) = match kink() {
                Some(tk) if hints < 2 && tk > t + 1e-2 * h && tk < t1 => {
                    hints += 1;
                    (tk - t, true)
                }
                _ => (shrunk, false),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn integrate(tol: Tolerances, t_end: f64) -> (Vector2<f64>, Stats) {
        // Harmonic oscillator x'' = -x: exact solution (cos t, -sin t).
        let mut f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
        let mut dp = Dopri5::new(tol, 1.0);
        let mut t = 0.0;
        let mut y = Vector2::new(1.0, 0.0);
        let mut dy = f(t, &y);
        while t < t_end {
            let s = dp.step(&mut f, t, &y, &dy, t_end).expect("step");
            t = s.t1;
            y = s.y1;
            dy = s.dy1;
        }
        (y, dp.stats)
    }

    #[test]
    fn oscillator_error_shrinks_with_tolerance() {
        let exact = Vector2::new(10f64.cos(), -10f64.sin());
        let mut last_err = f64::INFINITY;
        for &rtol in &[1e-4, 1e-7, 1e-10] {
            let (y, _) = integrate(
                Tolerances {
                    rtol,
                    atol: rtol * 1e-2,
                },
                10.0,
            );
            let err = (y - exact).norm();
            assert!(err < last_err, "error {err} did not shrink at rtol {rtol}");
            assert!(err < rtol * 100.0, "error {err} too large for rtol {rtol}");
            last_err = err;
        }
    }

    #[test]
    fn lands_exactly_on_t_end() {
        let mut f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
        let mut dp = Dopri5::new(Tolerances::default(), 1.0);
        let y = Vector2::new(1.0, 0.0);
        let dy = f(0.0, &y);
        let s = dp.step(&mut f, 0.0, &y, &dy, 1e-3).expect("step");
        assert_eq!(s.t1, 1e-3);
    }

    #[test]
    fn dense_output_is_accurate_inside_the_step() {
        let mut f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
        let mut dp = Dopri5::new(
            Tolerances {
                rtol: 1e-9,
                atol: 1e-12,
            },
            0.5,
        );
        let y = Vector2::new(1.0, 0.0);
        let dy = f(0.0, &y);
        let s = dp.step(&mut f, 0.0, &y, &dy, 10.0).expect("step");
        for i in 0..=10 {
            let t = s.t0 + (s.t1 - s.t0) * i as f64 / 10.0;
            let yi = s.eval(t);
            assert!((yi[0] - t.cos()).abs() < 1e-8, "dense x at {t}");
            assert!((yi[1] + t.sin()).abs() < 1e-8, "dense v at {t}");
        }
    }

    /// `y' = min(10 t, 5 + (t - 0.5))`: a clamp-like kink at t = 0.5. Integrated to t = 1 with
    /// and without the kink hints of a [`super::super::KinkLog`].
    fn across_a_kink(hinted: bool) -> (f64, Stats) {
        use nalgebra::Vector1;
        use std::cell::RefCell;
        let margin = |t: f64| [5.0 + (t - 0.5) - 10.0 * t];
        let rate = |t: f64| (10.0 * t).min(5.0 + (t - 0.5));
        let tol = Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
        };
        let mut dp = Dopri5::new(tol, 1.0);
        let (mut t, mut y) = (0.0, Vector1::new(0.0));
        while t < 1.0 {
            let log = RefCell::new(super::super::KinkLog::new(t, margin(t)));
            let mut f = |t: f64, _: &Vector1<f64>| {
                log.borrow_mut().record(t, margin(t));
                Vector1::new(rate(t))
            };
            let mut kink = || hinted.then(|| log.borrow().first_kink()).flatten();
            let dy = Vector1::new(rate(t));
            let s = dp
                .step_with_kinks(&mut f, &mut kink, t, &y, &dy, 1.0)
                .expect("step");
            t = s.t1;
            y = s.y1;
        }
        (y[0], dp.stats)
    }

    #[test]
    fn kink_hints_save_rejections_and_keep_accuracy() {
        // 5 t^2 up to 0.5, then 1.25 + 5 (t - 0.5) + (t - 0.5)^2 / 2.
        let exact = 1.25 + 5.0 * 0.5 + 0.125;
        let (plain, plain_stats) = across_a_kink(false);
        let (hinted, hinted_stats) = across_a_kink(true);
        assert!((plain - exact).abs() < 1e-8, "plain {plain}");
        assert!((hinted - exact).abs() < 1e-8, "hinted {hinted}");
        assert!(
            hinted_stats.rejected * 2 <= plain_stats.rejected && plain_stats.rejected >= 4,
            "rejections: hinted {hinted_stats:?}, plain {plain_stats:?}"
        );
        assert!(hinted_stats.rhs_evals < plain_stats.rhs_evals);
    }

    #[test]
    fn a_kink_just_before_the_end_is_stepped_onto_not_stretched_over() {
        // Regression: a hint within 1 % of t_end was stretched to t_end, the attempt that had
        // just failed, forever (found in the closed loop, a clamp releasing 4.5 us before a
        // period boundary).
        use nalgebra::Vector1;
        use std::cell::{Cell, RefCell};
        let t_kink = 0.9955e-3;
        let margin = |t: f64| [t_kink - t];
        let rate = |t: f64| 1e4 * (t.min(t_kink) + 0.01 * (t - t_kink).max(0.0));
        let mut dp = Dopri5::new(
            Tolerances {
                rtol: 1e-12,
                atol: 1e-14,
            },
            1.0,
        );
        dp.h_next = 1e-3;
        let calls = Cell::new(0u32);
        let (mut t, mut y) = (0.0, Vector1::new(0.0));
        while t < 1e-3 {
            let log = RefCell::new(super::super::KinkLog::new(t, margin(t)));
            let mut f = |t: f64, _: &Vector1<f64>| {
                calls.set(calls.get() + 1);
                assert!(calls.get() < 10_000, "no progress at t = {t}");
                log.borrow_mut().record(t, margin(t));
                Vector1::new(rate(t))
            };
            let dy = Vector1::new(rate(t));
            let s = dp
                .step_with_kinks(&mut f, &mut || log.borrow().first_kink(), t, &y, &dy, 1e-3)
                .expect("step");
            t = s.t1;
            y = s.y1;
        }
        assert_eq!(t, 1e-3);
        let d = 1e-3 - t_kink;
        let exact = 1e4 * (0.5 * t_kink * t_kink + t_kink * d + 0.005 * d * d);
        assert!(
            (y[0] - exact).abs() < 1e-12 * exact.abs().max(1.0),
            "{} vs {exact}",
            y[0]
        );
    }

    #[test]
    fn rejects_bad_tolerances() {
        assert!(Tolerances {
            rtol: -1.0,
            atol: 1e-9
        }
        .validate()
        .is_err());
        assert!(Tolerances {
            rtol: f64::NAN,
            atol: 1e-9
        }
        .validate()
        .is_err());
    }
}
