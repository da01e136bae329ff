//! Typed parameters: motor, gearbox, spring, encoder, contact, driver and filter.
//!
//! The values live once, in `config/hoppy.yaml` next to the URDF ([`crate::PACKAGED_PARAMS`]);
//! these structs mirror that file, one struct per concern, and each field's doc gives its unit.
//! Derived values (gear ratio, counts per joint revolution, back-EMF damping, ...) are methods.
//! Rigid-body data (lengths, masses, inertias) is not here: it is in the URDF.

use serde::{Deserialize, Serialize};

use crate::encoder::Encoder;
use crate::error::DescriptionError;
use crate::filter::FilteredDerivative;
use crate::motor::{Motor, TorquePolygon};

/// The two actuated joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Actuator {
    /// The hip motor (drives `hip_joint`).
    Hip,
    /// The knee motor, through a belt (drives `knee_joint`).
    Knee,
}

impl Actuator {
    /// Both actuators, in the order of the actuation matrix columns (`u = (u_hip, u_knee)`).
    pub const ALL: [Actuator; 2] = [Actuator::Hip, Actuator::Knee];

    /// The lower-case name used in the parameters file.
    pub fn name(self) -> &'static str {
        match self {
            Actuator::Hip => "hip",
            Actuator::Knee => "knee",
        }
    }
}

/// All HOPPY parameters that are not rigid-body data (`config/hoppy.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoppyParams {
    /// Gravity.
    pub environment: EnvironmentParams,
    /// The DC motor type that drives both actuated joints.
    pub motor: MotorParams,
    /// Supply and motor driver.
    pub driver: DriverParams,
    /// Per-joint gear trains, torque-speed polygons and encoders.
    pub actuators: ActuatorsParams,
    /// The knee spring.
    pub spring: SpringParams,
    /// Ground contact.
    pub contact: ContactParams,
    /// The joint-speed estimate of the hardware controller.
    pub speed_filter: SpeedFilterParams,
}

/// The environment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentParams {
    /// Gravitational acceleration, m/s^2, acting along -z (packaged: 9.81).
    pub gravity: f64,
}

/// The brushed DC motor (same type on both joints), at the motor shaft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Torque constant kT, N m / A (packaged: 0.0135).
    pub torque_constant: f64,
    /// Back-EMF constant kv, V s / rad (packaged: 0.0186).
    pub back_emf_constant: f64,
    /// Winding resistance Rw, ohm (packaged: 1.3).
    pub winding_resistance: f64,
    /// Rotor inertia I_rotor, kg m^2 (packaged: 7e-6).
    pub rotor_inertia: f64,
    /// Quadrature encoder counts per motor revolution (packaged: 28).
    pub encoder_counts_per_rev: f64,
}

/// Supply and motor driver (Pololu VNH5019).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverParams {
    /// Supply voltage = largest motor voltage magnitude Vmax, V (packaged: 12).
    pub supply_voltage: f64,
    /// Driver current limit, A (packaged: 30, from the paper).
    pub current_limit: f64,
}

/// The two actuated joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorsParams {
    /// The hip actuator.
    pub hip: ActuatorParams,
    /// The knee actuator.
    pub knee: ActuatorParams,
}

/// One actuated joint: gear train, torque-speed polygon, encoder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorParams {
    /// URDF name of the driven joint (packaged: `hip_joint`, `knee_joint`).
    pub joint: String,
    /// Gearbox reduction, motor turns per output turn (packaged: hip 26.9, knee 19.2).
    pub gearbox_ratio: f64,
    /// Belt reduction after the gearbox (packaged: hip 1, knee 1.5).
    pub belt_ratio: f64,
    /// Feasible (torque, joint speed) polygon of the original simulator.
    pub polygon: PolygonParams,
    /// Encoder calibration.
    pub encoder: EncoderParams,
}

impl ActuatorParams {
    /// Total reduction N = gearbox x belt (hip 26.9, knee 28.8).
    pub fn gear_ratio(&self) -> f64 {
        self.gearbox_ratio * self.belt_ratio
    }
}

/// A symmetric torque-speed polygon `|tau| <= torque_bound`,
/// `|tau + back_emf_slope * w| <= back_emf_bound` (w: joint speed, rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolygonParams {
    /// Largest joint torque magnitude, N m (packaged: hip 4.3578, knee 4.6656).
    pub torque_bound: f64,
    /// Slope of the back-EMF rows, N m s / rad (packaged: hip 0.1391, knee 0.1594).
    pub back_emf_slope: f64,
    /// Bound of the back-EMF rows, N m (packaged: hip 3.3356, knee 3.5712).
    pub back_emf_bound: f64,
}

impl PolygonParams {
    /// Joint speed at which the back-EMF rows allow zero torque: `back_emf_bound /
    /// back_emf_slope`, rad/s.
    pub fn no_load_speed(&self) -> f64 {
        self.back_emf_bound / self.back_emf_slope
    }
}

/// Encoder calibration of one joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderParams {
    /// Count reading at joint angle zero, counts (packaged: 0).
    pub zero_offset_counts: i64,
    /// +1 if counts increase with the joint angle, -1 otherwise (packaged: +1).
    pub direction: i8,
}

/// The knee spring: `count` identical springs, each `tau = slope * q + offset`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringParams {
    /// URDF name of the sprung joint (packaged: `knee_joint`).
    pub joint: String,
    /// Number of springs in parallel (packaged: 2).
    pub count: u32,
    /// Torque slope of one spring, N m / rad (packaged: -0.0242).
    pub slope: f64,
    /// Torque of one spring at q = 0, N m (packaged: 0.0108).
    pub offset: f64,
}

impl SpringParams {
    /// Total spring torque at joint angle `q` (rad), N m.
    pub fn torque(&self, q: f64) -> f64 {
        f64::from(self.count) * (self.slope * q + self.offset)
    }
}

/// Ground contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// Height of the flat ground, m (packaged: 0).
    pub ground_height: f64,
    /// Liftoff threshold: stance ends when the vertical contact force falls below it, N
    /// (packaged: 1.5).
    pub liftoff_force: f64,
}

/// The filtered derivative `lambda s / (s + lambda)` used as joint-speed estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedFilterParams {
    /// Cutoff lambda, rad/s (packaged: 10).
    pub cutoff: f64,
    /// Sample period T, s (packaged: 0.001, 1 kHz control).
    pub sample_period: f64,
}

fn check(
    field: String,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), DescriptionError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(DescriptionError::InvalidParam {
            field,
            value,
            reason,
        })
    }
}

fn positive(field: &str, value: f64) -> Result<(), DescriptionError> {
    check(
        field.to_owned(),
        value,
        value > 0.0,
        "must be positive and finite",
    )
}

impl HoppyParams {
    /// The packaged parameters ([`crate::PACKAGED_PARAMS`]).
    pub fn packaged() -> Result<Self, DescriptionError> {
        Self::from_yaml_str(crate::PACKAGED_PARAMS)
    }

    /// Parses and validates a parameters file.
    ///
    /// # Examples
    ///
    /// ```
    /// use hoppy_description::{HoppyParams, PACKAGED_PARAMS};
    ///
    /// let p = HoppyParams::from_yaml_str(PACKAGED_PARAMS)?;
    /// assert!((p.actuators.knee.gear_ratio() - 28.8).abs() < 1e-12);
    /// let bad = PACKAGED_PARAMS.replace("winding_resistance: 1.3", "winding_resistance: -1.3");
    /// assert!(HoppyParams::from_yaml_str(&bad).is_err());
    /// # Ok::<(), hoppy_description::DescriptionError>(())
    /// ```
    pub fn from_yaml_str(yaml: &str) -> Result<Self, DescriptionError> {
        let params: Self =
            serde_yaml::from_str(yaml).map_err(|e| DescriptionError::ParamsParse {
                message: e.to_string(),
            })?;
        params.validate()?;
        Ok(params)
    }

    /// Checks every value's physical range.
    pub fn validate(&self) -> Result<(), DescriptionError> {
        let e = &self.environment;
        check(
            "environment.gravity".into(),
            e.gravity,
            e.gravity >= 0.0,
            "must be non-negative and finite (it acts along -z)",
        )?;
        let m = &self.motor;
        positive("motor.torque_constant", m.torque_constant)?;
        positive("motor.back_emf_constant", m.back_emf_constant)?;
        positive("motor.winding_resistance", m.winding_resistance)?;
        check(
            "motor.rotor_inertia".into(),
            m.rotor_inertia,
            m.rotor_inertia >= 0.0,
            "must be non-negative and finite",
        )?;
        positive("motor.encoder_counts_per_rev", m.encoder_counts_per_rev)?;
        positive("driver.supply_voltage", self.driver.supply_voltage)?;
        positive("driver.current_limit", self.driver.current_limit)?;
        for act in Actuator::ALL {
            let a = self.actuator(act);
            let path = |f: &str| format!("actuators.{}.{f}", act.name());
            positive(&path("gearbox_ratio"), a.gearbox_ratio)?;
            positive(&path("belt_ratio"), a.belt_ratio)?;
            positive(&path("polygon.torque_bound"), a.polygon.torque_bound)?;
            positive(&path("polygon.back_emf_slope"), a.polygon.back_emf_slope)?;
            positive(&path("polygon.back_emf_bound"), a.polygon.back_emf_bound)?;
            let d = a.encoder.direction;
            check(
                path("encoder.direction"),
                f64::from(d),
                d == 1 || d == -1,
                "must be +1 or -1",
            )?;
        }
        let s = &self.spring;
        check("spring.slope".into(), s.slope, true, "must be finite")?;
        check("spring.offset".into(), s.offset, true, "must be finite")?;
        let c = &self.contact;
        check(
            "contact.ground_height".into(),
            c.ground_height,
            true,
            "must be finite",
        )?;
        check(
            "contact.liftoff_force".into(),
            c.liftoff_force,
            c.liftoff_force >= 0.0,
            "must be non-negative and finite",
        )?;
        positive("speed_filter.cutoff", self.speed_filter.cutoff)?;
        positive(
            "speed_filter.sample_period",
            self.speed_filter.sample_period,
        )?;
        Ok(())
    }

    /// The gravity vector `(0, 0, -g)`, m/s^2.
    pub fn gravity_vector(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(0.0, 0.0, -self.environment.gravity)
    }

    /// One actuator's parameters.
    pub fn actuator(&self, actuator: Actuator) -> &ActuatorParams {
        match actuator {
            Actuator::Hip => &self.actuators.hip,
            Actuator::Knee => &self.actuators.knee,
        }
    }

    /// The motor model of one actuated joint, with its gear train, the driver limits and the
    /// torque-speed polygon.
    pub fn motor(&self, actuator: Actuator) -> Motor {
        let a = self.actuator(actuator);
        Motor {
            gear_ratio: a.gear_ratio(),
            torque_constant: self.motor.torque_constant,
            back_emf_constant: self.motor.back_emf_constant,
            winding_resistance: self.motor.winding_resistance,
            max_voltage: self.driver.supply_voltage,
            current_limit: self.driver.current_limit,
            rotor_inertia: self.motor.rotor_inertia,
            polygon: TorquePolygon::symmetric(
                a.polygon.torque_bound,
                a.polygon.back_emf_slope,
                a.polygon.back_emf_bound,
            ),
        }
    }

    /// The encoder of one actuated joint: motor counts x gear ratio per joint revolution
    /// (hip 753.2, knee 806.4).
    pub fn encoder(&self, actuator: Actuator) -> Encoder {
        let a = self.actuator(actuator);
        Encoder {
            counts_per_joint_rev: self.motor.encoder_counts_per_rev * a.gear_ratio(),
            zero_offset_counts: a.encoder.zero_offset_counts,
            direction: a.encoder.direction,
        }
    }

    /// A fresh joint-speed filter with the configured cutoff and sample period (Tustin).
    pub fn speed_filter(&self) -> FilteredDerivative {
        FilteredDerivative::new_validated(
            self.speed_filter.cutoff,
            self.speed_filter.sample_period,
            crate::filter::Discretization::Tustin,
        )
    }
}

impl Default for HoppyParams {
    /// The packaged parameters. The packaged file is part of the crate and is checked by its
    /// tests, so this cannot fail in a released build.
    fn default() -> Self {
        match Self::packaged() {
            Ok(p) => p,
            Err(e) => unreachable!("packaged config/hoppy.yaml is invalid: {e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packaged_values_and_derived_quantities() {
        let p = HoppyParams::packaged().unwrap();
        assert_eq!(p, HoppyParams::default());
        assert_eq!(p.gravity_vector(), nalgebra::Vector3::new(0.0, 0.0, -9.81));
        assert!((p.actuators.hip.gear_ratio() - 26.9).abs() < 1e-12);
        assert!((p.actuators.knee.gear_ratio() - 28.8).abs() < 1e-12);
        // spring: 2 * (-0.0242 q + 0.0108)
        assert!((p.spring.torque(-1.0) - 2.0 * (0.0242 + 0.0108)).abs() < 1e-15);
        assert_eq!(p.contact.liftoff_force, 1.5);
        let f = p.speed_filter();
        assert_eq!((f.cutoff(), f.sample_period()), (60.0, 0.001));
    }

    #[test]
    fn yaml_round_trip() {
        let p = HoppyParams::packaged().unwrap();
        let text = serde_yaml::to_string(&p).unwrap();
        assert_eq!(HoppyParams::from_yaml_str(&text).unwrap(), p);
    }

    #[test]
    fn out_of_range_values_name_the_field() {
        let yaml = crate::PACKAGED_PARAMS.replace("supply_voltage: 12.0", "supply_voltage: -12.0");
        match HoppyParams::from_yaml_str(&yaml) {
            Err(DescriptionError::InvalidParam { field, value, .. }) => {
                assert_eq!(field, "driver.supply_voltage");
                assert_eq!(value, -12.0);
            }
            other => panic!("{other:?}"),
        }
        let yaml = crate::PACKAGED_PARAMS.replace("cutoff: 60.0", "cutoff: .nan");
        assert!(matches!(
            HoppyParams::from_yaml_str(&yaml),
            Err(DescriptionError::InvalidParam { field, .. }) if field == "speed_filter.cutoff"
        ));
    }
}
