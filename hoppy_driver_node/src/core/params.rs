//! Driver parameters, one struct per concern (style rule 4). Defaults mirror HOPPY_MODEL.md
//! sections 3 and 6 and PROTOCOL.md.

use super::joints::JointVelocity;
use crate::DriverError;
use hoppy_description::{Actuator, Discretization, FilteredDerivative, HoppyParams};
use serde::{Deserialize, Serialize};

/// How the foot contact is sensed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ContactSource {
    /// The spring-return linear potentiometer (analog), with hysteresis and debouncing.
    #[default]
    Analog,
    /// The digital foot switch bit, debounced.
    Switch,
}

/// Foot contact detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Which sensor decides contact. Default [`ContactSource::Analog`].
    pub source: ContactSource,
    /// Analog: ADC counts at or above which the foot is in contact. Default 2000.
    pub threshold_on: u16,
    /// Analog: ADC counts at or below which the foot is out of contact (< `threshold_on`).
    /// Default 1800.
    pub threshold_off: u16,
    /// A new state must persist this long before it is reported, ms. Default 2.
    pub debounce_ms: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            source: ContactSource::Analog,
            threshold_on: 2000,
            threshold_off: 1800,
            debounce_ms: 2.0,
        }
    }
}

/// How the encoder zero is found (incremental encoders have no absolute reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum CalibrationMode {
    /// Uncalibrated until [`DriverCore::calibrate`](super::DriverCore::calibrate) is
    /// called (the `calibrate` service) with the leg held at the calibration pose.
    #[default]
    OnRequest,
    /// The counts of the first sensor frame after start-up are the calibration pose: hold the
    /// leg at the pose when starting the driver.
    AtStartup,
    /// Use `hip_zero_counts`/`knee_zero_counts` as given (counts read at the pose, e.g. when
    /// the microcontroller was powered up at the pose they are 0).
    Offsets,
}

/// Encoders and calibration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointParams {
    /// Hip encoder counts per joint revolution (28 CPR x 26.9). Default 753.2.
    pub hip_counts_per_rev: f64,
    /// Knee encoder counts per joint revolution (28 CPR x 28.8). Default 806.4.
    pub knee_counts_per_rev: f64,
    /// Calibration mode. Default [`CalibrationMode::OnRequest`].
    pub calibration: CalibrationMode,
    /// Hip counts at the calibration pose (mode `Offsets`). Default 0.
    pub hip_zero_counts: i32,
    /// Knee counts at the calibration pose (mode `Offsets`). Default 0.
    pub knee_zero_counts: i32,
    /// Hip angle of the calibration pose, rad. Default pi/3 (the nominal pose q3).
    pub hip_pose_rad: f64,
    /// Knee angle of the calibration pose, rad. Default -pi/2 (the nominal pose q4).
    pub knee_pose_rad: f64,
    /// +1 if hip counts increase with the angle, -1 otherwise. Default from the description.
    pub hip_direction: i8,
    /// +1 if knee counts increase with the angle, -1 otherwise. Default from the description.
    pub knee_direction: i8,
    /// Filtered-derivative cutoff lambda of `lambda s / (s + lambda)`, rad/s. Default 10.
    pub velocity_lambda: f64,
    /// Filtered-derivative sample period T, s (the sensor period). Default 0.001.
    pub velocity_period_s: f64,
    /// Hip soft limits [min, max], rad: no voltage pushing further past them.
    /// Default [-0.6, 2.4] (placeholder, measure on the robot).
    pub hip_limits_rad: [f64; 2],
    /// Knee soft limits [min, max], rad. Default [-2.6, -0.15] (placeholder).
    pub knee_limits_rad: [f64; 2],
    /// Motor torque constant kT, N m/A (effort = kT N i). Default 0.0135.
    pub torque_constant: f64,
    /// Hip gear ratio. Default 26.9.
    pub hip_gear_ratio: f64,
    /// Knee gear ratio. Default 28.8.
    pub knee_gear_ratio: f64,
}

impl Default for JointParams {
    /// Spec values from `hoppy_description`'s packaged parameters, plus the driver's own
    /// calibration pose and placeholder soft limits.
    fn default() -> Self {
        let d = HoppyParams::default();
        let hip = d.encoder(Actuator::Hip);
        let knee = d.encoder(Actuator::Knee);
        Self {
            hip_counts_per_rev: hip.counts_per_joint_rev,
            knee_counts_per_rev: knee.counts_per_joint_rev,
            calibration: CalibrationMode::OnRequest,
            hip_zero_counts: 0,
            knee_zero_counts: 0,
            hip_pose_rad: std::f64::consts::FRAC_PI_3,
            knee_pose_rad: -std::f64::consts::FRAC_PI_2,
            hip_direction: hip.direction,
            knee_direction: knee.direction,
            velocity_lambda: d.speed_filter.cutoff,
            velocity_period_s: d.speed_filter.sample_period,
            hip_limits_rad: [-0.6, 2.4],
            knee_limits_rad: [-2.6, -0.15],
            torque_constant: d.motor.torque_constant,
            hip_gear_ratio: d.actuator(Actuator::Hip).gear_ratio(),
            knee_gear_ratio: d.actuator(Actuator::Knee).gear_ratio(),
        }
    }
}

impl JointParams {
    /// A fresh velocity filter for one joint.
    pub fn velocity_filter(&self) -> JointVelocity {
        JointVelocity::new(
            match FilteredDerivative::new(
                self.velocity_lambda,
                self.velocity_period_s,
                Discretization::Tustin,
            ) {
                Ok(f) => f,
                // validate() rejects these values; fall back to the spec filter.
                Err(_) => HoppyParams::default().speed_filter(),
            },
        )
    }

    /// Counts per revolution as the protocol carries them (x10, rounded).
    pub fn counts_per_rev_x10(&self) -> [u32; 2] {
        [
            (self.hip_counts_per_rev * 10.0).round() as u32,
            (self.knee_counts_per_rev * 10.0).round() as u32,
        ]
    }
}

/// Safety limits and timeouts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyParams {
    /// Voltage clamp, V (the 12 V supply; description `driver.supply_voltage`). Default 12.
    pub max_volts: f64,
    /// A `/motor_voltage` command older than this drives zero volts, ms. Default 20.
    pub command_timeout_ms: f64,
    /// No sensor frame for this long = the microcontroller stalled, ms. Default 20.
    pub sensor_timeout_ms: f64,
    /// Command watchdog timeout requested from the microcontroller, ms. Default 50.
    pub mcu_watchdog_ms: u16,
    /// Host-side over-current trip on either motor, A (0 disables). Default 25 (driver 30 A).
    pub overcurrent_a: f64,
    /// While no sensor frames arrive, send a zero command this often, ms. Default 10.
    pub idle_command_period_ms: f64,
}

impl Default for SafetyParams {
    fn default() -> Self {
        Self {
            max_volts: HoppyParams::default().driver.supply_voltage,
            command_timeout_ms: 20.0,
            sensor_timeout_ms: 20.0,
            mcu_watchdog_ms: 50,
            overcurrent_a: 25.0,
            idle_command_period_ms: 10.0,
        }
    }
}

/// Link: port, handshake and reconnection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkParams {
    /// Serial port path. Default `/dev/ttyUSB0` (the LaunchPad's XDS100 UART channel).
    pub port: String,
    /// Baud rate (PROTOCOL.md section 4). Default 921600.
    pub baud: u32,
    /// Port read timeout, ms. Default 1.
    pub read_timeout_ms: u64,
    /// Resend Hello this often until DeviceInfo arrives, ms. Default 100.
    pub handshake_retry_ms: f64,
    /// Give up the handshake (and reconnect) after, ms. Default 2000.
    pub handshake_timeout_ms: f64,
    /// First reconnect delay, ms; doubles per failure. Default 50.
    pub reconnect_min_ms: u64,
    /// Largest reconnect delay, ms. Default 2000.
    pub reconnect_max_ms: u64,
}

impl Default for LinkParams {
    fn default() -> Self {
        Self {
            port: "/dev/ttyUSB0".to_string(),
            baud: 921_600,
            read_timeout_ms: 1,
            handshake_retry_ms: 100.0,
            handshake_timeout_ms: 2000.0,
            reconnect_min_ms: 50,
            reconnect_max_ms: 2000,
        }
    }
}

/// All driver parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DriverParams {
    /// Link.
    pub link: LinkParams,
    /// Joints and calibration.
    pub joints: JointParams,
    /// Contact detection.
    pub contact: ContactParams,
    /// Safety.
    pub safety: SafetyParams,
}

fn check(ok: bool, name: &str, reason: &str) -> Result<(), DriverError> {
    if ok {
        Ok(())
    } else {
        Err(DriverError::InvalidParam {
            name: name.to_string(),
            reason: reason.to_string(),
        })
    }
}

impl DriverParams {
    /// Rejects NaN, non-positive rates and inverted ranges.
    ///
    /// # Examples
    /// ```
    /// # use hoppy_driver_node::core::DriverParams;
    /// let mut p = DriverParams::default();
    /// assert!(p.validate().is_ok());
    /// p.safety.max_volts = f64::NAN;
    /// assert!(p.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), DriverError> {
        let j = &self.joints;
        let s = &self.safety;
        let c = &self.contact;
        let l = &self.link;
        let pos = |x: f64| x.is_finite() && x > 0.0;
        check(
            pos(j.hip_counts_per_rev),
            "hip_counts_per_rev",
            "must be > 0",
        )?;
        check(
            pos(j.knee_counts_per_rev),
            "knee_counts_per_rev",
            "must be > 0",
        )?;
        check(j.hip_pose_rad.is_finite(), "hip_pose_rad", "must be finite")?;
        check(
            j.knee_pose_rad.is_finite(),
            "knee_pose_rad",
            "must be finite",
        )?;
        check(pos(j.velocity_lambda), "velocity_lambda", "must be > 0")?;
        check(pos(j.velocity_period_s), "velocity_period_s", "must be > 0")?;
        check(
            j.hip_direction.abs() == 1 && j.knee_direction.abs() == 1,
            "direction",
            "must be +1 or -1",
        )?;
        for (name, lim) in [
            ("hip_limits_rad", j.hip_limits_rad),
            ("knee_limits_rad", j.knee_limits_rad),
        ] {
            check(
                lim[0].is_finite() && lim[1].is_finite() && lim[0] < lim[1],
                name,
                "needs finite min < max",
            )?;
        }
        check(pos(j.torque_constant), "torque_constant", "must be > 0")?;
        check(
            pos(j.hip_gear_ratio) && pos(j.knee_gear_ratio),
            "gear_ratio",
            "must be > 0",
        )?;
        check(
            pos(s.max_volts) && s.max_volts <= 32.0,
            "max_volts",
            "must be in (0, 32]",
        )?;
        check(
            pos(s.command_timeout_ms),
            "command_timeout_ms",
            "must be > 0",
        )?;
        check(pos(s.sensor_timeout_ms), "sensor_timeout_ms", "must be > 0")?;
        check(
            pos(s.idle_command_period_ms),
            "idle_command_period_ms",
            "must be > 0",
        )?;
        check(
            s.overcurrent_a.is_finite() && s.overcurrent_a >= 0.0,
            "overcurrent_a",
            "must be >= 0",
        )?;
        check(
            c.threshold_off < c.threshold_on,
            "contact_threshold_off",
            "must be below contact_threshold_on",
        )?;
        check(
            c.debounce_ms.is_finite() && c.debounce_ms >= 0.0,
            "contact_debounce_ms",
            "must be >= 0",
        )?;
        check(!l.port.is_empty(), "port", "must not be empty")?;
        check(l.baud > 0, "baud", "must be > 0")?;
        check(
            pos(l.handshake_retry_ms),
            "handshake_retry_ms",
            "must be > 0",
        )?;
        check(
            pos(l.handshake_timeout_ms),
            "handshake_timeout_ms",
            "must be > 0",
        )?;
        check(
            l.reconnect_min_ms > 0 && l.reconnect_min_ms <= l.reconnect_max_ms,
            "reconnect_min_ms",
            "needs 0 < min <= max",
        )?;
        Ok(())
    }
}

/// Milliseconds (f64) to nanoseconds.
pub(crate) fn ms_to_ns(ms: f64) -> u64 {
    (ms * 1e6).round().max(0.0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_spec_values() {
        let j = JointParams::default();
        assert!((j.hip_counts_per_rev - 753.2).abs() < 1e-9);
        assert!((j.knee_counts_per_rev - 806.4).abs() < 1e-9);
        assert_eq!(j.counts_per_rev_x10(), [7532, 8064]);
        assert!(
            (j.hip_gear_ratio - 26.9).abs() < 1e-12 && (j.knee_gear_ratio - 28.8).abs() < 1e-12
        );
        // The description's speed filter (config/hoppy.yaml: 60 rad/s, not the paper's ~10; see there).
        assert_eq!((j.velocity_lambda, j.velocity_period_s), (60.0, 0.001));
        assert_eq!(SafetyParams::default().max_volts, 12.0);
    }

    #[test]
    fn validate_rejects_bad_values() {
        let bad: [fn(&mut DriverParams); 5] = [
            |p| p.joints.hip_direction = 0,
            |p| p.contact.threshold_off = p.contact.threshold_on,
            |p| p.joints.knee_limits_rad = [0.0, -1.0],
            |p| p.link.reconnect_min_ms = p.link.reconnect_max_ms + 1,
            |p| p.safety.command_timeout_ms = f64::NAN,
        ];
        for f in bad {
            let mut p = DriverParams::default();
            f(&mut p);
            assert!(matches!(
                p.validate(),
                Err(DriverError::InvalidParam { .. })
            ));
        }
    }
}
