//! Quadrature encoder counts <-> joint angle.

use serde::{Deserialize, Serialize};

/// An incremental encoder seen from the joint: `counts_per_joint_rev` counts per joint
/// revolution (motor counts per revolution x gear ratio), a zero offset and a direction.
///
/// # Examples
///
/// ```
/// use hoppy_description::{Actuator, HoppyParams};
///
/// let enc = HoppyParams::packaged()?.encoder(Actuator::Hip);
/// assert!((enc.counts_per_joint_rev - 753.2).abs() < 1e-9);
/// let q = enc.to_radians(1000);
/// assert_eq!(enc.to_counts(q), 1000);
/// # Ok::<(), hoppy_description::DescriptionError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Encoder {
    /// Counts per joint revolution (hip 753.2 = 28 x 26.9, knee 806.4 = 28 x 28.8).
    pub counts_per_joint_rev: f64,
    /// Count reading at joint angle zero.
    pub zero_offset_counts: i64,
    /// +1 if counts increase with the joint angle, -1 otherwise.
    pub direction: i8,
}

impl Encoder {
    /// Joint angle resolution, rad per count.
    pub fn radians_per_count(&self) -> f64 {
        std::f64::consts::TAU / self.counts_per_joint_rev
    }

    /// Joint angle, rad, of a raw count reading.
    pub fn to_radians(&self, counts: i64) -> f64 {
        let rel = counts.wrapping_sub(self.zero_offset_counts) as f64;
        f64::from(self.direction) * rel * self.radians_per_count()
    }

    /// Joint angle, rad, of a fractional count value (e.g. an interpolated reading).
    pub fn to_radians_f64(&self, counts: f64) -> f64 {
        f64::from(self.direction)
            * (counts - self.zero_offset_counts as f64)
            * self.radians_per_count()
    }

    /// The raw count reading nearest to joint angle `radians` (saturating at the `i64` range;
    /// NaN gives the zero offset).
    pub fn to_counts(&self, radians: f64) -> i64 {
        let rel = f64::from(self.direction) * radians / self.radians_per_count();
        (rel.round() as i64).saturating_add(self.zero_offset_counts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Actuator, HoppyParams};
    use std::f64::consts::TAU;

    #[test]
    fn packaged_resolutions() {
        let p = HoppyParams::packaged().unwrap();
        assert!((p.encoder(Actuator::Hip).counts_per_joint_rev - 753.2).abs() < 1e-9);
        assert!((p.encoder(Actuator::Knee).counts_per_joint_rev - 806.4).abs() < 1e-9);
    }

    #[test]
    fn counts_radians_round_trip_with_offset_and_direction() {
        let enc = Encoder {
            counts_per_joint_rev: 806.4,
            zero_offset_counts: -1234,
            direction: -1,
        };
        assert_eq!(enc.to_radians(-1234), 0.0);
        // one joint revolution backwards in counts is +2 pi with direction -1
        assert!((enc.to_radians_f64(-1234.0 - 806.4) - TAU).abs() < 1e-12);
        for c in [-100_000i64, -1235, -1234, 0, 7, 99_999] {
            assert_eq!(enc.to_counts(enc.to_radians(c)), c);
        }
        // rounding to the nearest count
        let q = enc.to_radians(10) - 0.4 * enc.radians_per_count();
        assert_eq!(enc.to_counts(q), 10);
        assert_eq!(enc.to_counts(f64::NAN), enc.zero_offset_counts);
    }
}
