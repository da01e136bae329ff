//! Encoder counts to joint angles, the filtered-derivative velocity and the microcontroller
//! clock unwrapping.

use super::params::JointParams;
use hoppy_description::{Encoder, FilteredDerivative};

/// Gaps longer than this many sample periods restart the velocity filter.
const MAX_GAP_PERIODS: f64 = 50.0;

/// The paper's filtered derivative `lambda s / (s + lambda)` (the shared
/// [`hoppy_description::FilteredDerivative`], fixed period T) fed from samples whose
/// spacing comes from the microcontroller's timestamps: a gap of n periods (lost frames) is
/// bridged by n linearly interpolated samples, so the estimate neither spikes nor lags a
/// period; a gap longer than 50 periods restarts the filter.
#[derive(Debug, Clone, Copy)]
pub struct JointVelocity {
    filter: FilteredDerivative,
    prev: Option<f64>,
}

impl JointVelocity {
    /// Wraps a filter (its sample period is the nominal sensor period).
    pub fn new(filter: FilteredDerivative) -> Self {
        Self { filter, prev: None }
    }

    /// Feeds angle `x` taken `dt_s` after the previous one; returns the velocity estimate.
    ///
    /// # Examples
    /// ```
    /// # use hoppy_driver_node::core::JointVelocity;
    /// # use hoppy_description::{Discretization, FilteredDerivative};
    /// let f = FilteredDerivative::new(10.0, 1e-3, Discretization::Tustin).unwrap();
    /// let mut v = JointVelocity::new(f);
    /// let mut w = 0.0;
    /// for k in (0..5000).step_by(2) {
    ///     w = v.update(2.0 * k as f64 * 1e-3, 2e-3); // every other sample lost
    /// }
    /// assert!((w - 2.0).abs() < 1e-9);
    /// ```
    pub fn update(&mut self, x: f64, dt_s: f64) -> f64 {
        let period = self.filter.sample_period();
        let n = (dt_s / period).round();
        match self.prev {
            Some(p) if n <= MAX_GAP_PERIODS => {
                let n = n.max(1.0) as u32;
                for i in 1..=n {
                    self.filter
                        .update(p + (x - p) * f64::from(i) / f64::from(n));
                }
            }
            _ => {
                self.filter.reset();
                self.filter.update(x);
            }
        }
        self.prev = Some(x);
        self.filter.value()
    }

    /// Forgets the history (next sample re-initialises, velocity 0).
    pub fn reset(&mut self) {
        self.prev = None;
        self.filter.reset();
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

/// Joint angles [hip, knee] in rad from counts, given a calibration: the pose angle plus
/// the shared [`Encoder`] conversion of the counts relative to the pose.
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
    let hip = Encoder {
        counts_per_joint_rev: p.hip_counts_per_rev,
        zero_offset_counts: i64::from(cal.hip_zero_counts),
        direction: p.hip_direction,
    };
    let knee = Encoder {
        counts_per_joint_rev: p.knee_counts_per_rev,
        zero_offset_counts: i64::from(cal.knee_zero_counts),
        direction: p.knee_direction,
    };
    [
        p.hip_pose_rad + hip.to_radians(i64::from(counts[0])),
        p.knee_pose_rad + knee.to_radians(i64::from(counts[1])),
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

    fn velocity() -> JointVelocity {
        JointVelocity::new(
            FilteredDerivative::new(10.0, 1e-3, hoppy_description::Discretization::Tustin).unwrap(),
        )
    }

    #[test]
    fn a_lost_sample_is_bridged_like_the_uninterrupted_stream() {
        // A 3 rad/s ramp with one sample missing gives, from the next sample on, exactly the
        // estimate of the full stream (the bridge interpolates the ramp exactly).
        let mut a = velocity();
        let mut b = velocity();
        for k in 0..300 {
            let x = 3.0 * k as f64 * 1e-3;
            let va = a.update(x, 1e-3);
            if k == 100 {
                continue;
            }
            let vb = b.update(x, if k == 101 { 2e-3 } else { 1e-3 });
            assert!((va - vb).abs() < 1e-12, "k={k}: {va} vs {vb}");
        }
    }

    #[test]
    fn a_long_gap_restarts_the_filter() {
        let mut v = velocity();
        v.update(0.0, 1e-3);
        v.update(0.01, 1e-3);
        assert!(v.update(0.02, 1e-3) > 0.0);
        assert_eq!(v.update(5.0, 0.2), 0.0);
    }

    #[test]
    fn encoder_direction_flips_the_angle() {
        let mut p = JointParams::default();
        let cal = Calibration {
            hip_zero_counts: 0,
            knee_zero_counts: 0,
        };
        let q = counts_to_rad(&p, &cal, [100, 100]);
        p.hip_direction = -1;
        let r = counts_to_rad(&p, &cal, [100, 100]);
        assert!((r[0] - p.hip_pose_rad + (q[0] - p.hip_pose_rad)).abs() < 1e-12);
        assert_eq!(r[1], q[1]);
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
