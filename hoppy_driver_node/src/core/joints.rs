//! Encoder counts to joint angles, the filtered-derivative velocity and the microcontroller
//! clock unwrapping.

use super::params::JointParams;
use std::f64::consts::TAU;

/// The paper's filtered derivative `lambda s / (s + lambda)`, discretised with the Tustin
/// transform at the actual sample interval (taken from the microcontroller's timestamps, so
/// a lost frame widens `dt` instead of corrupting the estimate).
///
/// Kept local until `hoppy_description` publishes its `FilteredDerivative`.
#[derive(Debug, Clone, Copy)]
pub struct FilteredDerivative {
    lambda: f64,
    prev_x: Option<f64>,
    y: f64,
}

impl FilteredDerivative {
    /// Filter with bandwidth `lambda` (rad/s).
    pub fn new(lambda: f64) -> Self {
        Self {
            lambda,
            prev_x: None,
            y: 0.0,
        }
    }

    /// Feeds sample `x` taken `dt_s` after the previous one; returns the derivative estimate.
    /// The first sample (and any `dt_s <= 0`) only initialises the filter.
    ///
    /// # Examples
    /// ```
    /// # use hoppy_driver_node::core::FilteredDerivative;
    /// let mut d = FilteredDerivative::new(10.0);
    /// let mut v = 0.0;
    /// for k in 0..5000 {
    ///     v = d.update(2.0 * k as f64 * 1e-3, 1e-3); // a 2 rad/s ramp
    /// }
    /// assert!((v - 2.0).abs() < 1e-9);
    /// ```
    pub fn update(&mut self, x: f64, dt_s: f64) -> f64 {
        match self.prev_x {
            Some(px) if dt_s > 0.0 && dt_s.is_finite() => {
                let lt = self.lambda * dt_s;
                let a = (2.0 - lt) / (2.0 + lt);
                let b = 2.0 * self.lambda / (2.0 + lt);
                self.y = a * self.y + b * (x - px);
            }
            _ => {}
        }
        self.prev_x = Some(x);
        self.y
    }

    /// Forgets the history (next sample re-initialises, velocity 0).
    pub fn reset(&mut self) {
        self.prev_x = None;
        self.y = 0.0;
    }
}

/// Encoder zero offsets in counts (the counts read at the calibration pose).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Calibration {
    /// Hip counts at the pose.
    pub hip_zero_counts: i32,
    /// Knee counts at the pose.
    pub knee_zero_counts: i32,
}

/// Joint angles [hip, knee] in rad from counts, given a calibration.
///
/// # Examples
/// ```
/// # use hoppy_driver_node::core::{counts_to_rad, Calibration, JointParams};
/// let p = JointParams::default();
/// let cal = Calibration { hip_zero_counts: 100, knee_zero_counts: -50 };
/// let q = counts_to_rad(&p, &cal, [100 + 753, -50 - 806]);
/// // ~one revolution past the pose: 753 of 753.2 counts.
/// assert!((q[0] - (p.hip_pose_rad + std::f64::consts::TAU * 753.0 / 753.2)).abs() < 1e-12);
/// assert!((q[1] - (p.knee_pose_rad - std::f64::consts::TAU * 806.0 / 806.4)).abs() < 1e-12);
/// ```
pub fn counts_to_rad(p: &JointParams, cal: &Calibration, counts: [i32; 2]) -> [f64; 2] {
    let dh = i64::from(counts[0]) - i64::from(cal.hip_zero_counts);
    let dk = i64::from(counts[1]) - i64::from(cal.knee_zero_counts);
    [
        p.hip_pose_rad + TAU * dh as f64 / p.hip_counts_per_rev,
        p.knee_pose_rad + TAU * dk as f64 / p.knee_counts_per_rev,
    ]
}

/// Unwraps the microcontroller's 32-bit microsecond clock into a 64-bit one.
#[derive(Debug, Clone, Copy, Default)]
pub struct ClockUnwrapper {
    last: Option<u32>,
    high: u64,
}

impl ClockUnwrapper {
    /// Returns the unwrapped time in microseconds. Forward steps of less than 2^31 us are
    /// taken as forward (one wrap allowed); a backward step restarts nothing (returns an
    /// earlier time) and is for the caller to judge (e.g. a microcontroller reset).
    pub fn unwrap(&mut self, t_us: u32) -> u64 {
        if let Some(last) = self.last {
            if t_us < last && last - t_us > (1u32 << 31) {
                self.high += 1 << 32;
            }
        }
        self.last = Some(t_us);
        self.high + u64::from(t_us)
    }

    /// Forgets the history (after a microcontroller reset).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_step_response_matches_first_order_decay() {
        // Position step of 1 rad at k = 1: the continuous response of lambda s/(s+lambda)
        // to a step is lambda e^(-lambda t); Tustin keeps the decay ratio per sample.
        let lambda = 10.0;
        let dt = 1e-3;
        let mut d = FilteredDerivative::new(lambda);
        d.update(0.0, dt);
        let y0 = d.update(1.0, dt);
        let y1 = d.update(1.0, dt);
        let ratio = (2.0 - lambda * dt) / (2.0 + lambda * dt);
        assert!((y0 - 2.0 * lambda / (2.0 + lambda * dt)).abs() < 1e-12);
        assert!((y1 / y0 - ratio).abs() < 1e-12);
        assert!((ratio - (-lambda * dt).exp()).abs() < 1e-6);
    }

    #[test]
    fn filter_handles_a_missing_sample() {
        // A ramp sampled with one 2 ms gap converges to the same slope as without it.
        let mut a = FilteredDerivative::new(10.0);
        let mut b = FilteredDerivative::new(10.0);
        let mut t_b = 0.0;
        let (mut va, mut vb) = (0.0, 0.0);
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            va = a.update(3.0 * t, 1e-3);
            if k != 100 {
                vb = b.update(3.0 * t, t - t_b);
                t_b = t;
            }
        }
        assert!((va - 3.0).abs() < 1e-6 && (vb - 3.0).abs() < 1e-6);
    }

    #[test]
    fn clock_unwraps_across_2_pow_32() {
        let mut c = ClockUnwrapper::default();
        assert_eq!(c.unwrap(u32::MAX - 10), u64::from(u32::MAX - 10));
        assert_eq!(c.unwrap(5), (1u64 << 32) + 5);
        assert_eq!(c.unwrap(1000), (1u64 << 32) + 1000);
        // A small backward step is not a wrap.
        assert_eq!(c.unwrap(900), (1u64 << 32) + 900);
    }
}
