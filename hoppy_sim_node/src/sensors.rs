//! What the robot's sensors report of a simulated state: ideal in reference mode; in physical
//! mode quantised encoders (the spec's counts per joint revolution), a foot contact switch with
//! a force threshold, seeded noise, and velocities from the same filtered derivative the driver
//! uses (the real robot measures no velocity).

use hoppy_description::{Actuator, Discretization, FilteredDerivative, HoppyModel};
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Sensor settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Ideal sensors: exact positions and velocities, contact from the contact phase.
    /// Default true (the reference mode); physical mode sets it false.
    pub ideal: bool,
    /// Encoder counts per revolution of the gantry joints (boom yaw, boom pitch); the robot has
    /// none unless fitted, the simulator reports them with this resolution. Default 4096.
    pub gantry_counts_per_rev: f64,
    /// Standard deviation of additive position noise, per joint (rad). Default 0.
    pub position_noise: [f64; 4],
    /// Normal force above which the contact switch closes (N). Default 5.
    pub contact_threshold: f64,
    /// Standard deviation of noise on the sensed normal force (N). Default 0.
    pub force_noise: f64,
    /// Cut-off of the filtered derivative for velocities from positions (rad/s). Default 60.
    pub velocity_filter_cutoff: f64,
    /// Seed of the noise generator. Default 1.
    pub seed: u64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            ideal: true,
            gantry_counts_per_rev: 4096.0,
            position_noise: [0.0; 4],
            contact_threshold: 5.0,
            force_noise: 0.0,
            velocity_filter_cutoff: hoppy_description::HoppyParams::default()
                .speed_filter
                .cutoff,
            seed: 1,
        }
    }
}

impl SensorParams {
    /// Checks every field; the error names the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name: &'static str, reason: String| Err(SimError::BadParameter { name, reason });
        if !(self.gantry_counts_per_rev.is_finite() && self.gantry_counts_per_rev >= 1.0) {
            return bad(
                "sensors.gantry_counts_per_rev",
                format!("must be at least 1, got {}", self.gantry_counts_per_rev),
            );
        }
        if self
            .position_noise
            .iter()
            .any(|s| !s.is_finite() || *s < 0.0)
        {
            return bad(
                "sensors.position_noise",
                format!("must be finite and >= 0, got {:?}", self.position_noise),
            );
        }
        if !(self.force_noise.is_finite() && self.force_noise >= 0.0) {
            return bad(
                "sensors.force_noise",
                format!("must be >= 0, got {}", self.force_noise),
            );
        }
        if !self.contact_threshold.is_finite() {
            return bad("sensors.contact_threshold", "must be finite".into());
        }
        if !(self.velocity_filter_cutoff.is_finite() && self.velocity_filter_cutoff > 0.0) {
            return bad(
                "sensors.velocity_filter_cutoff",
                format!("must be positive, got {}", self.velocity_filter_cutoff),
            );
        }
        Ok(())
    }
}

/// One sensor reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Time of the reading (s).
    pub t: f64,
    /// Joint positions (rad).
    pub q: [f64; 4],
    /// Joint velocities (rad/s): exact when ideal, filtered derivative of `q` otherwise.
    pub dq: [f64; 4],
    /// Joint efforts: hip and knee actuator torque (N m); gantry joints 0.
    pub effort: [f64; 4],
    /// Foot contact as the sensor reports it.
    pub in_contact: bool,
    /// Sensed normal force (N); 0 in flight.
    pub normal_force: f64,
}

/// SplitMix64: a small, fast, seedable generator; bit-identical across platforms.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// The sensor model: quantisation, noise, contact switch, velocity filter.
#[derive(Debug, Clone)]
pub struct SensorModel {
    params: SensorParams,
    counts_per_rev: [f64; 4],
    rng: SplitMix64,
    velocity: [FilteredDerivative; 4],
}

impl SensorModel {
    /// A sensor model for `model` sampled every `period` seconds.
    pub fn new(model: &HoppyModel, params: SensorParams, period: f64) -> Result<Self, SimError> {
        params.validate()?;
        let f = FilteredDerivative::new(
            params.velocity_filter_cutoff,
            period,
            Discretization::Tustin,
        )
        .map_err(|e| SimError::BadParameter {
            name: "sensors.velocity_filter_cutoff",
            reason: e.to_string(),
        })?;
        let cpr = |a| model.params().encoder(a).counts_per_joint_rev;
        Ok(Self {
            counts_per_rev: [
                params.gantry_counts_per_rev,
                params.gantry_counts_per_rev,
                cpr(Actuator::Hip),
                cpr(Actuator::Knee),
            ],
            rng: SplitMix64::new(params.seed),
            velocity: [f; 4],
            params,
        })
    }

    /// Settings.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Reads the sensors at time `t` for true positions `q`, velocities `dq`, actuator torques
    /// and the true normal force (`None` in flight).
    pub fn measure(
        &mut self,
        t: f64,
        q: [f64; 4],
        dq: [f64; 4],
        torque: [f64; 2],
        normal_force: Option<f64>,
    ) -> Measurement {
        let effort = [0.0, 0.0, torque[0], torque[1]];
        if self.params.ideal {
            return Measurement {
                t,
                q,
                dq,
                effort,
                in_contact: normal_force.is_some(),
                normal_force: normal_force.unwrap_or(0.0),
            };
        }
        let mut qm = [0.0; 4];
        let mut dqm = [0.0; 4];
        for k in 0..4 {
            let noisy = q[k] + self.params.position_noise[k] * self.rng.normal();
            // An incremental encoder reports whole counts (floor, as a counter does).
            let step = std::f64::consts::TAU / self.counts_per_rev[k];
            qm[k] = (noisy / step).floor() * step;
            dqm[k] = self.velocity[k].update(qm[k]);
        }
        let force = normal_force.unwrap_or(0.0) + self.params.force_noise * self.rng.normal();
        Measurement {
            t,
            q: qm,
            dq: dqm,
            effort,
            in_contact: force > self.params.contact_threshold,
            normal_force: force,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_is_deterministic_and_roughly_normal() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let xs: Vec<f64> = (0..20000).map(|_| a.normal()).collect();
        let ys: Vec<f64> = (0..20000).map(|_| b.normal()).collect();
        assert_eq!(xs, ys);
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
