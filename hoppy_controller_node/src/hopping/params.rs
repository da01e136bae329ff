//! The hopping controller's tuning point: every gain, duration and peak with its unit, default
//! and limits, in one place.

use serde::{Deserialize, Serialize};

use crate::ControlError;

/// Parameters of the hopping controller.
///
/// The paper's hardware values (aerial gains `Kp = 500`, `Kd = 50`, stance time 0.15 s,
/// vertical peak 80 N) are the starting point; where a default differs, its doc says why. The
/// simulated motors saturate at about 3.3 N m (12 V stall), which bounds the force the leg can
/// produce (see the crate README for the measurements behind each choice).
///
/// Speeds are *forward* speeds: positive is the direction in which the boom yaw angle
/// decreases (`v = -Rboom * dq1`), the direction the original simulator's gait runs, with the
/// knee trailing. See [`super::FORWARD_Y`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoppingParams {
    /// Control period (s), [1e-5, 0.1]. Default 1 ms (the paper's 1 kHz).
    pub period: f64,
    /// Flight task-space stiffness on the foot, y and z in the hip frame (N/m), [0, 5000].
    /// Default 500 (paper).
    pub kp_flight: f64,
    /// Flight task-space damping (N s/m), [0, 500]. Default 12: the paper's 50 makes the swing
    /// over-damped here (foot effective mass about 0.3 kg with the reflected rotor inertia), so
    /// the foot does not reach its placement within a 0.15 s flight.
    pub kd_flight: f64,
    /// Raibert foot placement gain (s), [-1, 1]: the foot is placed `gain * v` ahead of the hip.
    /// Default 0.07, about half the stance time, so that the foot sweeps symmetrically under
    /// the hip (the original's 0.1 belongs with its 0.27 s stance).
    pub raibert_gain: f64,
    /// Extra placement per unit speed error (s), [-1, 1]: `(v - v_cmd) * gain` ahead. Default
    /// 0.05.
    pub raibert_error_gain: f64,
    /// Foot height below the hip in flight (m), [-0.25, -0.08]. Default -0.18: a longer leg at
    /// touchdown gives a longer stroke and the knee a shorter lever arm (higher hops than the
    /// original's -0.15 with the same torque).
    pub foot_height: f64,
    /// Swing clearance (m), [0, 0.1]: the swing trajectory raises the foot by this much at
    /// mid-flight (a `16 h^2 (1-h)^2` bump over the predicted flight), so the swing does not
    /// scuff the ground on a low hop. Default 0.
    pub swing_lift: f64,
    /// Swing-leg retraction (horizontal ground speed matching), [0, 2]: the swing trajectory
    /// ends, at the predicted touchdown (last liftoff plus the previous flight's duration),
    /// with the foot moving backward under the hip at this fraction of the forward speed, so
    /// it meets the ground with little horizontal speed and the impact takes less of the
    /// robot's. Default 1.
    pub retraction: f64,
    /// Vertical ground speed matching, [0, 2]: the swing ends with the foot moving up at this
    /// fraction of the hip's sink rate, so the stance force, not the impact, stops the fall.
    /// Default 1.
    pub retraction_vertical: f64,
    /// Time constant with which the foot's matching velocity decays when the touchdown comes
    /// later than predicted (s), [0, 0.2]. Default 0.03.
    pub retraction_overrun: f64,
    /// Scale of the swing's inertial feed-forward, [0, 2]: the joint torques that give the
    /// swing trajectory's acceleration through the leg's inertia (with the rotors) and cancel
    /// its gravity, Coriolis and spring torques. 0 leaves the plain PD. Default 1.
    pub swing_feedforward: f64,
    /// While the switch is still closed after a stance ended, the foot target is this far above
    /// the foot (m), [0, 0.1]: the leg shortens until the foot leaves the ground before it
    /// swings. Default 0.03.
    pub liftoff_retraction: f64,
    /// Offset of the foot placement along the hip frame's y axis (m), [-0.1, 0.1]. Default 0.
    pub foot_offset: f64,
    /// Duration of the stance force profile (s), [0.02, 1]. Default 0.15 (paper).
    pub stance_time: f64,
    /// Peak of the vertical stance force (N), [0, 300]; sets the hop height. Default 80
    /// (paper); the motors saturate before it, and the command is then scaled down keeping its
    /// direction (see [`super::actuation`]).
    pub vertical_peak: f64,
    /// Interior Bezier coefficients `(a1, a2, a3)` of the vertical stance force shape over the
    /// stance phase `s` (degree 4, `a0 = a4 = 0`), multiplied by `vertical_peak`. Default
    /// `(0, 8/3, 0)`: `16 s^2 (1-s)^2`, peak 1 at mid-stance.
    pub vertical_profile: [f64; 3],
    /// Interior Bezier coefficients of the horizontal stance force shape, multiplied by the
    /// regulated horizontal peak. Default `(0, 8/3, 0)` like the vertical one.
    pub horizontal_profile: [f64; 3],
    /// Horizontal (forward) force peak at zero commanded speed (N), [-100, 100]. Default 0.
    pub horizontal_peak_offset: f64,
    /// Feed-forward of the horizontal peak per commanded speed (N s/m), [-100, 100].
    /// Default 10.
    pub horizontal_peak_per_speed: f64,
    /// Integral gain of the per-hop speed regulator on the horizontal peak (N per m/s of error,
    /// per hop), [-100, 100]. Default 4.
    pub speed_gain: f64,
    /// Limit of the horizontal peak magnitude (N), [0, 200]. Default 40.
    pub horizontal_peak_limit: f64,
    /// Stance joint stiffness (N m/rad), [0, 10]. Default 0.03 (the original's).
    pub kp_stance: f64,
    /// Stance joint damping (N m s/rad), [0, 10]. Default 0.08 (the original's).
    pub kd_stance: f64,
    /// Stance joint posture target (hip, knee) (rad), each in [-3.2, 3.2]. Default
    /// (pi/3, -pi/2) (the original's).
    pub q_stance: [f64; 2],
    /// Duration of the aerial-to-stance torque blend after touchdown (s), [0, 0.2]. Default
    /// 0.01 (paper: about 10 ms).
    pub blend_time: f64,
    /// Add the back-EMF term `kv N w_hat` to the voltage map. Default false (as in the paper's
    /// experiments).
    pub back_emf_compensation: bool,
    /// Cut-off `lambda` of the filtered derivative used when the source gives no velocity
    /// (rad/s), [0.1, 5000]. Default 60 (the simulator's and driver's sensor filter).
    pub velocity_filter_cutoff: f64,
    /// Commanded forward speed (m/s), [-3, 3]. Default 1.0. Tuned and tested for 0.6 to 1.4.
    pub speed_command: f64,
    /// Largest rate of change of the speed reference the controller tracks (m/s per s),
    /// [0.01, 20]: a new command (or the start from rest) is approached along a ramp, so the
    /// gait is not asked for a speed it cannot reach in one hop. Default 1.
    pub speed_ramp: f64,
    /// Cycle-average over stance-average forward speed, used by the estimate without gantry
    /// encoders (which sees the hip only in stance), [0.2, 3]. Default 1.
    pub stance_speed_ratio: f64,
    /// Largest leg length (hip to foot) (m), [0.15, 0.26]: reaching it ends the stance (the
    /// leg is straight and cannot push further; the robot would stand on it). Default 0.245
    /// (95 % of the full reach LH + L = 0.259).
    pub max_leg_length: f64,
    /// A sensed liftoff ends the stance only this long after touchdown (s), [0, 1]; earlier
    /// openings of the contact switch are bounces and are ignored. Default 0.03.
    pub min_stance_time: f64,
    /// A touchdown counts only this long after the last liftoff (s), [0, 1]; the foot grazing
    /// the ground while it is retracted does not start a new stance. Default 0.03.
    pub min_flight_time: f64,
    /// In flight, a contact that persists this long starts a new stance even if it began within
    /// `min_flight_time` or the switch never opened (the leg rests on the ground after a stance
    /// that did not lift it) (s), [0, 10]. Default 0.1.
    pub rearm_time: f64,
    /// The speed regulator counts a hop only if the flight before its stance lasted at least
    /// this long (s), [0, 1]; after a shorter one (or a re-armed stance) it releases its
    /// integral. Default 0.05.
    pub regulator_min_flight: f64,
    /// A measured hop slower than the speed reference by more than this (m/s), [0, 3], sets
    /// the reference down to the measured speed, from where it ramps back to the command at
    /// `speed_ramp`, as from rest: after a kick or a stumble the regulator then asks for what
    /// the gait can take from there, not for the full command at once. 0 (the default): off.
    pub speed_reset_error: f64,
    /// In flight, while the leg is at `max_leg_length`, the knee is first driven towards
    /// `q_stance[1]` with this stiffness (N m/rad), [0, 10]: the foot PD cannot bend a straight
    /// leg. Default 0.5.
    pub unfold_stiffness: f64,
    /// Damping of that knee drive (N m s/rad), [0, 10]. Default 0.05.
    pub unfold_damping: f64,
}

impl Default for HoppingParams {
    fn default() -> Self {
        Self {
            period: 1e-3,
            kp_flight: 1100.0,
            kd_flight: 20.0,
            raibert_gain: 0.065,
            raibert_error_gain: 0.01,
            foot_height: -0.20,
            swing_lift: 0.008,
            retraction: 0.7,
            retraction_vertical: 0.5,
            retraction_overrun: 0.03,
            swing_feedforward: 0.0,
            liftoff_retraction: 0.03,
            foot_offset: 0.0,
            stance_time: 0.10,
            vertical_peak: 95.0,
            vertical_profile: [0.0, 8.0 / 3.0, 0.0],
            horizontal_profile: [0.0, 8.0 / 3.0, 0.0],
            horizontal_peak_offset: 0.0,
            horizontal_peak_per_speed: 30.0,
            speed_gain: 7.0,
            horizontal_peak_limit: 80.0,
            kp_stance: 0.03,
            kd_stance: 0.08,
            q_stance: [std::f64::consts::FRAC_PI_3, -std::f64::consts::FRAC_PI_2],
            blend_time: 0.01,
            back_emf_compensation: false,
            velocity_filter_cutoff: hoppy_description::HoppyParams::default()
                .speed_filter
                .cutoff,
            speed_command: 1.0,
            speed_ramp: 1.0,
            stance_speed_ratio: 1.0,
            max_leg_length: 0.245,
            min_stance_time: 0.05,
            min_flight_time: 0.03,
            rearm_time: 0.1,
            regulator_min_flight: 0.05,
            speed_reset_error: 0.0,
            unfold_stiffness: 0.5,
            unfold_damping: 0.05,
        }
    }
}

/// Limits of one numeric parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Field name, as in YAML and the ROS parameter.
    pub name: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit and meaning, for parameter descriptors.
    pub description: &'static str,
}

macro_rules! param_table {
    ($( ($name:literal, $min:expr, $max:expr, $desc:literal, |$p:ident| $place:expr) ),* $(,)?) => {
        /// Limits of every numeric field, in declaration order (arrays as one entry per element,
        /// `q_stance[0]`).
        pub const LIMITS: &[Limits] = &[$(lim($name, $min, $max, $desc)),*];

        impl HoppingParams {
            /// The numeric field `name` (a [`LIMITS`] name), if there is one.
            pub fn value(&self, name: &str) -> Option<f64> {
                match name {
                    $($name => {
                        let $p = self;
                        Some($place)
                    })*
                    _ => None,
                }
            }

            /// The numeric field `name`, writable (not validated), if there is one.
            pub fn value_mut(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $($name => {
                        let $p = self;
                        Some(&mut $place)
                    })*
                    _ => None,
                }
            }
        }
    };
}

// The single table of numeric parameters: name, limits, description and field.
param_table! {
    ("period", 1e-5, 0.1, "control period (s)", |p| p.period),
    ("kp_flight", 0.0, 5000.0, "flight foot stiffness (N/m)", |p| p.kp_flight),
    ("kd_flight", 0.0, 500.0, "flight foot damping (N s/m)", |p| p.kd_flight),
    ("raibert_gain", -1.0, 1.0, "foot placement per forward speed (s)", |p| p.raibert_gain),
    ("raibert_error_gain", -1.0, 1.0, "foot placement per speed error (s)", |p| p.raibert_error_gain),
    ("foot_height", -0.25, -0.08, "flight foot height below the hip (m)", |p| p.foot_height),
    ("swing_lift", 0.0, 0.1, "swing clearance above the flight foot height (m)", |p| p.swing_lift),
    ("retraction", 0.0, 2.0, "swing retraction speed per forward speed (1)", |p| p.retraction),
    ("retraction_vertical", 0.0, 2.0, "vertical speed matching per sink rate (1)", |p| p.retraction_vertical),
    ("retraction_overrun", 0.0, 0.2, "matching continues past predicted touchdown (s)", |p| p.retraction_overrun),
    ("swing_feedforward", 0.0, 2.0, "swing inertial feed-forward scale (1)", |p| p.swing_feedforward),
    ("liftoff_retraction", 0.0, 0.1, "foot pulled up while still down after stance (m)", |p| p.liftoff_retraction),
    ("foot_offset", -0.1, 0.1, "foot placement offset along hip y (m)", |p| p.foot_offset),
    ("stance_time", 0.02, 1.0, "stance force profile duration (s)", |p| p.stance_time),
    ("vertical_peak", 0.0, 300.0, "vertical stance force peak (N)", |p| p.vertical_peak),
    ("vertical_profile[0]", -5.0, 5.0, "vertical force shape, Bezier a1 (1)", |p| p.vertical_profile[0]),
    ("vertical_profile[1]", -5.0, 5.0, "vertical force shape, Bezier a2 (1)", |p| p.vertical_profile[1]),
    ("vertical_profile[2]", -5.0, 5.0, "vertical force shape, Bezier a3 (1)", |p| p.vertical_profile[2]),
    ("horizontal_profile[0]", -5.0, 5.0, "horizontal force shape, Bezier a1 (1)", |p| p.horizontal_profile[0]),
    ("horizontal_profile[1]", -5.0, 5.0, "horizontal force shape, Bezier a2 (1)", |p| p.horizontal_profile[1]),
    ("horizontal_profile[2]", -5.0, 5.0, "horizontal force shape, Bezier a3 (1)", |p| p.horizontal_profile[2]),
    ("horizontal_peak_offset", -100.0, 100.0, "forward force peak at zero speed (N)", |p| p.horizontal_peak_offset),
    ("horizontal_peak_per_speed", -100.0, 100.0, "forward peak per commanded speed (N s/m)", |p| p.horizontal_peak_per_speed),
    ("speed_gain", -100.0, 100.0, "per-hop integral gain on the forward peak (N s/m)", |p| p.speed_gain),
    ("horizontal_peak_limit", 0.0, 200.0, "forward peak magnitude limit (N)", |p| p.horizontal_peak_limit),
    ("kp_stance", 0.0, 10.0, "stance joint stiffness (N m/rad)", |p| p.kp_stance),
    ("kd_stance", 0.0, 10.0, "stance joint damping (N m s/rad)", |p| p.kd_stance),
    ("q_stance[0]", -3.2, 3.2, "stance hip posture target (rad)", |p| p.q_stance[0]),
    ("q_stance[1]", -3.2, 3.2, "stance knee posture target (rad)", |p| p.q_stance[1]),
    ("blend_time", 0.0, 0.2, "torque blend after touchdown (s)", |p| p.blend_time),
    ("velocity_filter_cutoff", 0.1, 5000.0, "filtered derivative cut-off (rad/s)", |p| p.velocity_filter_cutoff),
    ("speed_command", -3.0, 3.0, "commanded forward speed (m/s)", |p| p.speed_command),
    ("speed_ramp", 0.01, 20.0, "speed reference rate limit (m/s^2)", |p| p.speed_ramp),
    ("stance_speed_ratio", 0.2, 3.0, "cycle over stance speed, no-gantry estimate", |p| p.stance_speed_ratio),
    ("max_leg_length", 0.15, 0.26, "leg length that ends the stance (m)", |p| p.max_leg_length),
    ("min_stance_time", 0.0, 1.0, "sensed liftoff ignored before this (s)", |p| p.min_stance_time),
    ("min_flight_time", 0.0, 1.0, "touchdown ignored before this (s)", |p| p.min_flight_time),
    ("rearm_time", 0.0, 10.0, "persistent contact starts a stance after (s)", |p| p.rearm_time),
    ("regulator_min_flight", 0.0, 1.0, "speed regulator skips hops with shorter flights (s)", |p| p.regulator_min_flight),
    ("speed_reset_error", 0.0, 3.0, "speed reference reset to a hop slower by more than this (m/s; 0 off)", |p| p.speed_reset_error),
    ("unfold_stiffness", 0.0, 10.0, "flight knee stiffness towards q_stance on a straight leg (N m/rad)", |p| p.unfold_stiffness),
    ("unfold_damping", 0.0, 10.0, "damping of that knee drive (N m s/rad)", |p| p.unfold_damping),
}

const fn lim(name: &'static str, min: f64, max: f64, description: &'static str) -> Limits {
    Limits {
        name,
        min,
        max,
        description,
    }
}

/// The controller node's name: its parameters in a ROS 2 parameter file are under it.
pub const NODE_NAME: &str = "hoppy_controller";

/// Fields whose ROS parameter has another name, `(field, parameter)`.
const ROS_RENAMED: [(&str, &str); 1] = [("speed_command", "speed")];

/// The node's parameter name for field `field`: the same, but the speed command is `speed`
/// (what the launch files and `hoppy run` pass); array elements are parameters of their array.
pub fn ros_param_name(field: &str) -> &str {
    ROS_RENAMED
        .iter()
        .find(|(f, _)| *f == field)
        .map_or(field, |(_, r)| r)
}

/// The field of the node's parameter `name` (the inverse of [`ros_param_name`]).
fn field_of_ros_param(name: &str) -> &str {
    ROS_RENAMED
        .iter()
        .find(|(_, r)| *r == name)
        .map_or(name, |(f, _)| f)
}

impl HoppingParams {
    /// [`Self::with_ros_params`] with what a ROS 2 parameter file sets for the controller node
    /// (`/hoppy_controller`, or a pattern matching it).
    pub fn with_params_file(
        &self,
        file: &hoppy_ros::params_file::ParamsFile,
    ) -> Result<Self, ControlError> {
        self.with_ros_params(&file.for_node(&format!("/{NODE_NAME}")))
    }

    /// These parameters with a ROS 2 parameter file's values for the controller node applied
    /// (`hoppy_ros::params_file::ParamsFile::for_node`): the node's names (`speed` for
    /// `speed_command`, arrays as double arrays), so one file serves the node and the
    /// in-process runs. The result is validated; errors name the parameter.
    ///
    /// ```
    /// use hoppy_controller_node::HoppingParams;
    /// use hoppy_ros::ParamValue;
    /// let set = [
    ///     ("speed".to_string(), ParamValue::Double(1.2)),
    ///     ("q_stance".to_string(), ParamValue::DoubleArray(vec![1.5, -1.6])),
    /// ];
    /// let p = HoppingParams::default().with_ros_params(&set).unwrap();
    /// assert_eq!((p.speed_command, p.q_stance), (1.2, [1.5, -1.6]));
    /// let bad = [("q_stance".to_string(), ParamValue::DoubleArray(vec![1.5]))];
    /// assert!(HoppingParams::default().with_ros_params(&bad).is_err());
    /// ```
    pub fn with_ros_params(
        &self,
        params: &[(String, hoppy_ros::ParamValue)],
    ) -> Result<Self, ControlError> {
        use hoppy_ros::ParamValue;
        let mut p = self.clone();
        for (name, value) in params {
            let field = field_of_ros_param(name);
            let unknown = || ControlError::UnknownParameter { name: name.clone() };
            match value {
                ParamValue::Bool(b) if field == "back_emf_compensation" => {
                    p.back_emf_compensation = *b;
                }
                // Setting is the guard: false for a name the controller does not have.
                ParamValue::Double(v) if p.set_value(field, *v) => {}
                ParamValue::Integer(i) if p.set_value(field, *i as f64) => {}
                ParamValue::Double(_) | ParamValue::Integer(_) => return Err(unknown()),
                ParamValue::DoubleArray(vs) => {
                    let prefix = format!("{field}[");
                    let len = LIMITS
                        .iter()
                        .filter(|l| l.name.starts_with(&prefix))
                        .count();
                    let Some(first) = LIMITS.iter().find(|l| l.name.starts_with(&prefix)) else {
                        return Err(unknown());
                    };
                    if vs.len() != len {
                        return Err(ControlError::BadParameter {
                            name: first.name,
                            reason: format!("`{field}` takes {len} values, got {}", vs.len()),
                        });
                    }
                    for (i, v) in vs.iter().enumerate() {
                        p.set_value(&format!("{field}[{i}]"), *v);
                    }
                }
                other => {
                    return match LIMITS.iter().find(|l| l.name == field) {
                        Some(l) => Err(ControlError::BadParameter {
                            name: l.name,
                            reason: format!("expected a number, got {other:?}"),
                        }),
                        None => Err(unknown()),
                    }
                }
            }
        }
        p.validate()?;
        Ok(p)
    }

    /// The numeric fields in [`LIMITS`] order.
    pub fn values(&self) -> Vec<f64> {
        LIMITS
            .iter()
            .map(|l| self.value(l.name).unwrap_or(f64::NAN))
            .collect()
    }

    /// Sets the numeric field `name` (a [`LIMITS`] name) without validating it; false if there is
    /// no such field.
    pub fn set_value(&mut self, name: &str, v: f64) -> bool {
        match self.value_mut(name) {
            Some(slot) => {
                *slot = v;
                true
            }
            None => false,
        }
    }

    /// Checks every field against its limits; the error names the field, the value and the
    /// interval.
    ///
    /// ```
    /// use hoppy_controller_node::HoppingParams;
    /// assert!(HoppingParams::default().validate().is_ok());
    /// let bad = HoppingParams { stance_time: 0.0, ..HoppingParams::default() };
    /// let e = bad.validate().unwrap_err().to_string();
    /// assert!(e.contains("stance_time"), "{e}");
    /// ```
    pub fn validate(&self) -> Result<(), ControlError> {
        for l in LIMITS {
            let v = self.value(l.name).unwrap_or(f64::NAN);
            if !(v.is_finite() && v >= l.min && v <= l.max) {
                return Err(ControlError::BadParameter {
                    name: l.name,
                    reason: format!("{v} is outside [{}, {}]", l.min, l.max),
                });
            }
        }
        Ok(())
    }

    /// Stance profile duration in nanoseconds.
    pub fn stance_time_ns(&self) -> u64 {
        seconds_to_ns(self.stance_time)
    }
}

/// Seconds (finite, non-negative, validated) to nanoseconds.
pub(crate) fn seconds_to_ns(s: f64) -> u64 {
    (s * 1e9).round().max(0.0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_limit_rejects_values_outside_and_nan() {
        for l in LIMITS.iter().copied() {
            for bad in [
                l.min - 1e-3 * (1.0 + l.min.abs()),
                l.max + 1e-3 * (1.0 + l.max.abs()),
            ] {
                let mut p = HoppingParams::default();
                assert!(p.set_value(l.name, bad), "{}", l.name);
                match p.validate() {
                    Err(ControlError::BadParameter { name, reason }) => {
                        assert_eq!(name, l.name);
                        assert!(reason.contains(&format!("{bad}")), "{reason}");
                    }
                    other => panic!("{} = {bad}: {other:?}", l.name),
                }
            }
            let mut p = HoppingParams::default();
            p.set_value(l.name, f64::NAN);
            assert!(p.validate().is_err(), "{} NaN accepted", l.name);
            // Both ends are inside.
            for ok in [l.min, l.max] {
                let mut p = HoppingParams::default();
                p.set_value(l.name, ok);
                assert!(p.validate().is_ok(), "{} = {ok} rejected", l.name);
            }
        }
    }

    #[test]
    fn values_and_set_value_agree() {
        let mut p = HoppingParams::default();
        for (i, l) in LIMITS.iter().enumerate() {
            assert!(p.set_value(l.name, i as f64 * 0.001 - 0.005));
        }
        for (i, v) in p.values().iter().enumerate() {
            assert_eq!(*v, i as f64 * 0.001 - 0.005, "{}", LIMITS[i].name);
        }
        assert!(!p.set_value("no_such_field", 1.0));
    }

    #[test]
    fn defaults_are_valid_and_yaml_round_trips() {
        let p = HoppingParams::default();
        p.validate().expect("defaults");
        let y = serde_yaml::to_string(&p).expect("yaml");
        let back: HoppingParams = serde_yaml::from_str(&y).expect("parse");
        assert_eq!(back, p);
        let partial: HoppingParams = serde_yaml::from_str("speed_command: 1.4\n").expect("partial");
        assert_eq!(partial.speed_command, 1.4);
        assert_eq!(partial.kp_flight, p.kp_flight);
        assert!(serde_yaml::from_str::<HoppingParams>("no_such: 1\n").is_err());
    }
}
