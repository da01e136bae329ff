//! The ROS side of the controller node, kept thin: joint-state and contact conversion, pairing
//! of the two topics by stamp, the duplicate-stamp gate, the ROS parameters that mirror
//! [`HoppingParams`], and the diagnostics message. Everything here is plain data in, plain data
//! out (unit-tested); `main.rs` owns the node and the loop.

use std::collections::VecDeque;

use hoppy_controller_node::hopping::{ros_param_name, LIMITS};
use hoppy_controller_node::{ControllerInput, ControllerOutput, HoppingParams};
use hoppy_ros::msgs::builtin_interfaces::Time;
use hoppy_ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::Header;
use hoppy_ros::msgs::MotorVoltage;
use hoppy_ros::validate::{JointStateCheck, Reject};
use hoppy_ros::{Node, Param, ParamDecl};

/// Boom yaw (gantry) joint name.
pub const YAW: &str = "boom_yaw_joint";
/// Boom pitch (gantry) joint name.
pub const PITCH: &str = "boom_pitch_joint";
/// Hip joint name.
pub const HIP: &str = "hip_joint";
/// Knee joint name.
pub const KNEE: &str = "knee_joint";

/// Turns `sensor_msgs/JointState` into the controller's input: hip and knee required, the
/// gantry joints optional (a robot without gantry encoders), velocities used when the message
/// carries them (else the controller differentiates the positions).
#[derive(Debug, Clone)]
pub struct JointInput {
    check: JointStateCheck,
}

impl Default for JointInput {
    fn default() -> Self {
        Self {
            check: JointStateCheck::new(&[HIP, KNEE], &[YAW, PITCH]),
        }
    }
}

impl JointInput {
    /// Accepted and rejected counts.
    #[cfg(test)]
    pub fn counters(&self) -> &hoppy_ros::validate::Counters {
        self.check.counters()
    }

    /// Converts `js` with the foot contact `in_contact`; rejects malformed messages (wrong or
    /// duplicate names, length mismatches, NaN, a negative stamp) with the reason.
    pub fn convert(
        &mut self,
        js: &JointState,
        in_contact: bool,
    ) -> Result<ControllerInput, Reject> {
        let checked = self.check.check(js, 0)?;
        let t_ns = u64::try_from(checked.stamp_ns).map_err(|_| Reject::BadStamp)?;
        let gantry = |values: &[f64], field: &'static str| -> Result<Option<[f64; 2]>, Reject> {
            let at = |name: &str| js.name.iter().position(|n| n == name);
            let (Some(a), Some(b)) = (at(YAW), at(PITCH)) else {
                return Ok(None);
            };
            if values.is_empty() {
                return Ok(None);
            }
            for i in [a, b] {
                if !values[i].is_finite() {
                    return Err(Reject::NotFinite {
                        field,
                        index: i,
                        value: values[i],
                    });
                }
            }
            Ok(Some([values[a], values[b]]))
        };
        let q_gantry = gantry(&js.position, "position")?;
        let dq_gantry = match q_gantry {
            Some(_) => gantry(&js.velocity, "velocity")?,
            None => None,
        };
        let leg = |v: &[f64]| (v.len() == 2).then(|| [v[0], v[1]]);
        let q_leg = leg(&checked.position).ok_or(Reject::MissingJoint { joint: HIP.into() })?;
        Ok(ControllerInput {
            t_ns,
            q_gantry,
            q_leg,
            dq_gantry,
            dq_leg: leg(&checked.velocity),
            in_contact,
        })
    }
}

/// Contact samples by stamp: `/contact` and `/joint_states` arrive on two topics, in either
/// order; a joint state is paired with the contact of the same stamp, or else the latest.
#[derive(Debug, Clone, Default)]
pub struct ContactPairing {
    recent: VecDeque<(i64, bool)>,
    latest: Option<bool>,
}

/// How many contact samples are remembered for pairing.
const PAIRING_DEPTH: usize = 64;

impl ContactPairing {
    /// A contact sample arrived.
    pub fn push(&mut self, stamp_ns: i64, in_contact: bool) {
        self.latest = Some(in_contact);
        self.recent.push_back((stamp_ns, in_contact));
        while self.recent.len() > PAIRING_DEPTH {
            self.recent.pop_front();
        }
    }

    /// The contact with exactly this stamp, if it has arrived.
    pub fn for_stamp(&self, stamp_ns: i64) -> Option<bool> {
        self.recent
            .iter()
            .rev()
            .find(|(t, _)| *t == stamp_ns)
            .map(|(_, c)| *c)
    }

    /// The latest contact received (false before any).
    pub fn latest(&self) -> bool {
        self.latest.unwrap_or(false)
    }

    /// Forgets samples older than `stamp_ns` (they can no longer be paired).
    pub fn forget_before(&mut self, stamp_ns: i64) {
        while self.recent.front().is_some_and(|(t, _)| *t < stamp_ns) {
            self.recent.pop_front();
        }
    }
}

/// What to do with a joint state, by its stamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// A new stamp: run the controller.
    New,
    /// The stamp just answered again (the simulator resent the step): repeat that answer
    /// without stepping the controller.
    Repeat([f64; 2]),
    /// Older than the last answered stamp, or a repeat of a stamp not answered: ignore.
    Stale,
}

/// Accepts each stamp once, in increasing order.
#[derive(Debug, Clone, Default)]
pub struct StampGate {
    last: Option<(i64, Option<[f64; 2]>)>,
}

impl StampGate {
    /// Classifies a joint state's stamp.
    pub fn classify(&self, stamp_ns: i64) -> Gate {
        match self.last {
            None => Gate::New,
            Some((t, _)) if stamp_ns > t => Gate::New,
            Some((t, Some(v))) if stamp_ns == t => Gate::Repeat(v),
            Some(_) => Gate::Stale,
        }
    }

    /// The answer sent for `stamp_ns`.
    pub fn answered(&mut self, stamp_ns: i64, volts: [f64; 2]) {
        self.last = Some((stamp_ns, Some(volts)));
    }
}

/// The `/motor_voltage` command for the joint state stamped `stamp`.
pub fn motor_voltage(stamp: Time, volts: [f64; 2]) -> MotorVoltage {
    MotorVoltage {
        header: Header::new(stamp, ""),
        name: vec![HIP.into(), KNEE.into()],
        volts: volts.to_vec(),
    }
}

/// Splits `name[i]` into the array name and index.
fn array_element(field: &str) -> Option<(&str, usize)> {
    let (name, rest) = field.split_once('[')?;
    let index = rest.strip_suffix(']')?.parse().ok()?;
    Some((name, index))
}

/// The node's parameters: one per [`HoppingParams`] field (same names and limits; arrays as
/// double arrays; `speed_command` as `speed`), settable live.
pub struct NodeParams {
    scalars: Vec<(&'static str, Param<f64>)>,
    arrays: Vec<(&'static str, Param<Vec<f64>>)>,
    back_emf: Param<bool>,
}

impl NodeParams {
    /// Declares them on `node` with `defaults`, the limits as ranges and descriptions with units.
    pub fn declare(node: &Node, defaults: &HoppingParams) -> hoppy_ros::Result<Self> {
        let mut scalars = Vec::new();
        let mut arrays: Vec<(&'static str, Param<Vec<f64>>)> = Vec::new();
        for l in LIMITS {
            let default = defaults.value(l.name).unwrap_or(f64::NAN);
            match array_element(l.name) {
                None => {
                    let decl = ParamDecl::new(ros_param_name(l.name), default)
                        .range(l.min, l.max, 0.0)
                        .description(l.description);
                    scalars.push((l.name, node.declare_param(decl)?));
                }
                Some((array, 0)) => {
                    let elements: Vec<_> = LIMITS
                        .iter()
                        .filter(|m| array_element(m.name).is_some_and(|(a, _)| a == array))
                        .copied()
                        .collect();
                    let values: Vec<f64> = elements
                        .iter()
                        .map(|m| defaults.value(m.name).unwrap_or(f64::NAN))
                        .collect();
                    let text = format!(
                        "{} ({} values, each within its range: {})",
                        l.description.split(',').next().unwrap_or(array),
                        elements.len(),
                        elements
                            .iter()
                            .map(|m| format!("[{}, {}]", m.min, m.max))
                            .collect::<Vec<_>>()
                            .join(", ")
                    );
                    let decl = ParamDecl::new(array, values)
                        .description(text)
                        .validate(move |v: &Vec<f64>| check_array(&elements, v));
                    // The field name of element 0 identifies the array in `current`.
                    arrays.push((l.name, node.declare_param(decl)?));
                }
                Some(_) => {}
            }
        }
        let back_emf = node.declare_param(
            ParamDecl::new("back_emf_compensation", defaults.back_emf_compensation)
                .description("add kv N w_hat to the voltage map"),
        )?;
        Ok(Self {
            scalars,
            arrays,
            back_emf,
        })
    }

    /// The parameters as they are now.
    pub fn current(&self) -> HoppingParams {
        let mut p = HoppingParams::default();
        for (field, param) in &self.scalars {
            p.set_value(field, param.get());
        }
        for (field0, param) in &self.arrays {
            if let Some((array, _)) = array_element(field0) {
                for (i, v) in param.get().into_iter().enumerate() {
                    p.set_value(&format!("{array}[{i}]"), v);
                }
            }
        }
        p.back_emf_compensation = self.back_emf.get();
        p
    }

    /// True if any parameter changed since the last call.
    pub fn changed(&mut self) -> bool {
        let mut any = false;
        for (_, param) in &mut self.scalars {
            any |= param.changed().is_some();
        }
        for (_, param) in &mut self.arrays {
            any |= param.changed().is_some();
        }
        any |= self.back_emf.changed().is_some();
        any
    }
}

/// Checks a double-array parameter against the limits of its elements.
fn check_array(
    elements: &[hoppy_controller_node::hopping::Limits],
    v: &[f64],
) -> Result<(), String> {
    if v.len() != elements.len() {
        return Err(format!("needs {} values, got {}", elements.len(), v.len()));
    }
    for (l, x) in elements.iter().zip(v) {
        if !(x.is_finite() && *x >= l.min && *x <= l.max) {
            return Err(format!(
                "{} = {x} is outside [{}, {}]",
                l.name, l.min, l.max
            ));
        }
    }
    Ok(())
}

/// Counters the node reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NodeCounters {
    /// Joint states answered.
    pub answered: u64,
    /// Answers repeated for a resent stamp.
    pub repeated: u64,
    /// Joint states ignored for an old stamp.
    pub stale: u64,
    /// Joint states rejected (malformed, or refused by the controller): answered with zero
    /// volts.
    pub rejected: u64,
    /// Joint states paired with the latest contact, not their own stamp's.
    pub unpaired: u64,
    /// Restarts on `/sim/reset`.
    pub resets: u64,
}

/// The `/diagnostics` message: controller state and counters.
pub fn diagnostics(
    stamp: Time,
    out: Option<&ControllerOutput>,
    params: &HoppingParams,
    counters: &NodeCounters,
) -> DiagnosticArray {
    let kv = |key: &str, value: String| KeyValue {
        key: key.into(),
        value,
    };
    let healthy = counters.rejected == 0;
    let mut values = vec![
        kv("speed_command", format!("{}", params.speed_command)),
        kv("answered", counters.answered.to_string()),
        kv("repeated", counters.repeated.to_string()),
        kv("stale", counters.stale.to_string()),
        kv("rejected", counters.rejected.to_string()),
        kv("unpaired_contact", counters.unpaired.to_string()),
        kv("resets", counters.resets.to_string()),
    ];
    if let Some(o) = out {
        values.extend([
            kv("phase", format!("{:?}", o.phase)),
            kv("hops", o.hops.to_string()),
            kv("speed_estimate", format!("{:.4}", o.speed_estimate)),
            kv("speed_reference", format!("{:.4}", o.speed_reference)),
            kv("horizontal_peak", format!("{:.3}", o.horizontal_peak)),
            kv("volts_hip", format!("{:.3}", o.volts[0])),
            kv("volts_knee", format!("{:.3}", o.volts[1])),
        ]);
    }
    DiagnosticArray {
        header: Header::new(stamp, ""),
        status: vec![DiagnosticStatus {
            level: if healthy {
                DiagnosticStatus::OK
            } else {
                DiagnosticStatus::WARN
            },
            name: "hoppy_controller".into(),
            message: match out {
                Some(o) => format!("{:?}, {} hops", o.phase, o.hops),
                None => "waiting for joint states".into(),
            },
            hardware_id: String::new(),
            values,
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn js(stamp_ns: i64, names: &[&str], pos: &[f64], vel: &[f64]) -> JointState {
        JointState {
            header: Header::new(Time::from_nanos(stamp_ns), ""),
            name: names.iter().map(|s| s.to_string()).collect(),
            position: pos.to_vec(),
            velocity: vel.to_vec(),
            effort: vec![],
        }
    }

    #[test]
    fn converts_with_and_without_gantry_and_velocities() {
        let mut c = JointInput::default();
        let full = js(
            5_000_000,
            &[KNEE, YAW, HIP, PITCH],
            &[-1.5, 0.3, 1.0, 0.02],
            &[0.4, -1.0, 2.0, 0.1],
        );
        let i = c.convert(&full, true).expect("valid");
        assert_eq!(i.t_ns, 5_000_000);
        assert_eq!(i.q_leg, [1.0, -1.5]);
        assert_eq!(i.q_gantry, Some([0.3, 0.02]));
        assert_eq!(i.dq_leg, Some([2.0, 0.4]));
        assert_eq!(i.dq_gantry, Some([-1.0, 0.1]));
        assert!(i.in_contact);
        // Hardware without gantry encoders and without velocities.
        let leg_only = js(6_000_000, &[HIP, KNEE], &[1.0, -1.5], &[]);
        let i = c.convert(&leg_only, false).expect("valid");
        assert_eq!(i.q_gantry, None);
        assert_eq!(i.dq_leg, None);
        assert_eq!(i.dq_gantry, None);
    }

    #[test]
    fn rejects_malformed_joint_states_with_a_reason() {
        let mut c = JointInput::default();
        let cases = [
            js(1, &[HIP], &[1.0], &[]),
            js(1, &[HIP, KNEE], &[1.0, f64::NAN], &[]),
            js(
                1,
                &[HIP, KNEE, YAW, PITCH],
                &[1.0, 1.0, f64::INFINITY, 0.0],
                &[],
            ),
            js(1, &[HIP, KNEE], &[1.0], &[]),
            js(1, &[HIP, KNEE, "elbow"], &[1.0, 1.0, 1.0], &[]),
            js(1, &[HIP, HIP], &[1.0, 1.0], &[]),
            js(-5, &[HIP, KNEE], &[1.0, 1.0], &[]),
        ];
        for (k, m) in cases.iter().enumerate() {
            assert!(c.convert(m, false).is_err(), "case {k} accepted");
        }
        // The gantry NaN and the negative stamp are caught after the structural check.
        assert_eq!(c.counters().rejected, cases.len() as u64 - 2);
    }

    #[test]
    fn pairs_contacts_by_stamp_in_either_order() {
        let mut p = ContactPairing::default();
        assert!(!p.latest());
        p.push(10, true);
        p.push(11, false);
        assert_eq!(p.for_stamp(10), Some(true));
        assert_eq!(p.for_stamp(11), Some(false));
        assert_eq!(p.for_stamp(12), None);
        assert!(!p.latest());
        p.forget_before(11);
        assert_eq!(p.for_stamp(10), None);
        assert_eq!(p.for_stamp(11), Some(false));
        for t in 0..200 {
            p.push(100 + t, t % 2 == 0);
        }
        assert_eq!(p.for_stamp(100), None, "bounded memory");
        assert_eq!(p.for_stamp(299), Some(false));
    }

    #[test]
    fn gate_answers_each_stamp_once_and_repeats_the_last_answer() {
        let mut g = StampGate::default();
        assert_eq!(g.classify(5), Gate::New);
        g.answered(5, [1.0, -2.0]);
        assert_eq!(g.classify(5), Gate::Repeat([1.0, -2.0]));
        assert_eq!(g.classify(4), Gate::Stale);
        assert_eq!(g.classify(6), Gate::New);
    }

    #[test]
    fn ros_names_and_arrays() {
        assert_eq!(ros_param_name("speed_command"), "speed");
        assert_eq!(ros_param_name("kp_flight"), "kp_flight");
        assert_eq!(array_element("q_stance[1]"), Some(("q_stance", 1)));
        assert_eq!(array_element("kp_flight"), None);
        let elements: Vec<_> = LIMITS
            .iter()
            .filter(|l| l.name.starts_with("q_stance"))
            .copied()
            .collect();
        assert!(check_array(&elements, &[1.0, -1.5]).is_ok());
        assert!(check_array(&elements, &[1.0])
            .unwrap_err()
            .contains("needs 2"));
        assert!(check_array(&elements, &[1.0, 9.0])
            .unwrap_err()
            .contains("q_stance[1]"));
    }

    #[test]
    fn diagnostics_report_the_state_and_warn_on_rejections() {
        let p = HoppingParams::default();
        let mut n = NodeCounters::default();
        let d = diagnostics(Time::from_nanos(0), None, &p, &n);
        assert_eq!(d.status[0].level, DiagnosticStatus::OK);
        n.rejected = 1;
        let d = diagnostics(Time::from_nanos(0), None, &p, &n);
        assert_eq!(d.status[0].level, DiagnosticStatus::WARN);
        let rejected = d.status[0]
            .values
            .iter()
            .find(|v| v.key == "rejected")
            .expect("key");
        assert_eq!(rejected.value, "1");
    }
}
