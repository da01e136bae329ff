//! Checking what comes in on the wire before node code uses it: joint states and motor
//! voltage commands with wrong names or counts, NaN, oversized arrays or stale stamps are
//! rejected with a reason, logged (rate-limited) and counted, never a panic.
//!
//! ```
//! use hoppy_ros::validate::{MotorVoltageCheck, Reject};
//! use hoppy_msgs::MotorVoltage;
//! let mut check = MotorVoltageCheck::new(&["hip_joint", "knee_joint"], 12.0);
//! let mut mv = MotorVoltage { name: vec!["hip_joint".into(), "knee_joint".into()],
//!                             volts: vec![1.0, f64::NAN], ..Default::default() };
//! assert!(matches!(check.check(&mv, 0), Err(Reject::NotFinite { .. })));
//! mv.volts[1] = 2.0;
//! assert_eq!(check.check(&mv, 0), Ok([1.0, 2.0].to_vec()));
//! assert_eq!(check.counters().rejected, 1);
//! ```

use std::collections::BTreeMap;

use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::MotorVoltage;

/// Why a message was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Reject {
    /// More elements than any valid message has.
    #[error("{field} has {len} elements, at most {max} allowed")]
    Oversized {
        /// Field name.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Arrays whose lengths disagree.
    #[error("{field} has {len} elements but name has {names}")]
    LengthMismatch {
        /// Field name.
        field: &'static str,
        /// Its length.
        len: usize,
        /// Length of `name`.
        names: usize,
    },
    /// A required joint is missing.
    #[error("joint {joint} is missing")]
    MissingJoint {
        /// The joint.
        joint: String,
    },
    /// A joint we do not know, or one listed twice.
    #[error("unexpected or duplicate joint {joint}")]
    UnexpectedJoint {
        /// The joint.
        joint: String,
    },
    /// NaN or infinity.
    #[error("{field}[{index}] is {value}")]
    NotFinite {
        /// Field name.
        field: &'static str,
        /// Element index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value beyond its physical limit (volts beyond the supply).
    #[error("{field}[{index}] = {value} exceeds the limit {limit}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Element index.
        index: usize,
        /// The value.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// A stamp too old (or from the future) relative to the receiver's clock.
    #[error("stamp {stamp_ns} ns is {age_ns} ns from now, more than {max_ns} ns")]
    Stale {
        /// The stamp.
        stamp_ns: i64,
        /// now - stamp.
        age_ns: i64,
        /// The limit.
        max_ns: i64,
    },
    /// A stamp whose nanoseconds are out of range.
    #[error("invalid stamp (nanosec >= 1e9)")]
    BadStamp,
}

impl Reject {
    /// A short, stable key for counters.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Oversized { .. } => "oversized",
            Self::LengthMismatch { .. } => "length_mismatch",
            Self::MissingJoint { .. } => "missing_joint",
            Self::UnexpectedJoint { .. } => "unexpected_joint",
            Self::NotFinite { .. } => "not_finite",
            Self::OutOfRange { .. } => "out_of_range",
            Self::Stale { .. } => "stale",
            Self::BadStamp => "bad_stamp",
        }
    }
}

/// Accepted/rejected counts, rejections by kind.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Messages accepted.
    pub accepted: u64,
    /// Messages rejected.
    pub rejected: u64,
    /// Rejections per [`Reject::kind`].
    pub by_kind: BTreeMap<&'static str, u64>,
}

impl Counters {
    fn record<T>(&mut self, r: &Result<T, Reject>, what: &str) {
        match r {
            Ok(_) => self.accepted += 1,
            Err(e) => {
                self.rejected += 1;
                *self.by_kind.entry(e.kind()).or_default() += 1;
                // Log the first few, then every 1000th, so a flood cannot flood the log.
                if self.rejected <= 10 || self.rejected % 1000 == 0 {
                    tracing::warn!(rejected = self.rejected, reason = %e, "{what} rejected");
                }
            }
        }
    }
}

/// Largest array any of our messages may carry.
pub const MAX_ELEMENTS: usize = 64;

fn check_stamp(stamp: &Time, now_ns: i64, max_age_ns: Option<i64>) -> Result<(), Reject> {
    if !stamp.is_valid() {
        return Err(Reject::BadStamp);
    }
    if let Some(max) = max_age_ns {
        let age = now_ns.saturating_sub(stamp.to_nanos());
        if age.saturating_abs() > max {
            return Err(Reject::Stale {
                stamp_ns: stamp.to_nanos(),
                age_ns: age,
                max_ns: max,
            });
        }
    }
    Ok(())
}

fn finite(field: &'static str, values: &[f64]) -> Result<(), Reject> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Reject::NotFinite {
            field,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Maps message names onto `expected` order: result[i] is the index in the message of
/// `expected[i]`, or `None` if not present (checked for duplicates and strangers).
fn index_names(
    names: &[String],
    expected: &[String],
    optional: &[String],
) -> Result<Vec<Option<usize>>, Reject> {
    let mut out = vec![None; expected.len()];
    let mut seen_optional = Vec::new();
    for (i, n) in names.iter().enumerate() {
        if let Some(k) = expected.iter().position(|e| e == n) {
            if out[k].replace(i).is_some() {
                return Err(Reject::UnexpectedJoint { joint: n.clone() });
            }
        } else if optional.contains(n) && !seen_optional.contains(n) {
            seen_optional.push(n.clone());
        } else {
            return Err(Reject::UnexpectedJoint { joint: n.clone() });
        }
    }
    Ok(out)
}

/// A joint state reordered to the receiver's joint order.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedJointState {
    /// Stamp (ns).
    pub stamp_ns: i64,
    /// Positions in the expected order.
    pub position: Vec<f64>,
    /// Velocities in the expected order (empty if the source sends none).
    pub velocity: Vec<f64>,
    /// Efforts in the expected order (empty if the source sends none).
    pub effort: Vec<f64>,
}

/// Validates `sensor_msgs/JointState` for a receiver that needs `required` joints and
/// tolerates `optional` ones (e.g. the passive gantry joints on hardware).
#[derive(Debug, Clone)]
pub struct JointStateCheck {
    required: Vec<String>,
    optional: Vec<String>,
    max_age_ns: Option<i64>,
    counters: Counters,
}

impl JointStateCheck {
    /// Checks for `required` joints (any order), allowing `optional` ones.
    pub fn new(required: &[&str], optional: &[&str]) -> Self {
        JointStateCheck {
            required: required.iter().map(|s| s.to_string()).collect(),
            optional: optional.iter().map(|s| s.to_string()).collect(),
            max_age_ns: None,
            counters: Counters::default(),
        }
    }

    /// Rejects stamps more than `max_age_ns` from the receiver's `now`.
    pub fn max_age_ns(mut self, max_age_ns: i64) -> Self {
        self.max_age_ns = Some(max_age_ns);
        self
    }

    /// Counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Checks `js` at receiver time `now_ns`; returns the required joints in order.
    pub fn check(&mut self, js: &JointState, now_ns: i64) -> Result<CheckedJointState, Reject> {
        let r = self.check_inner(js, now_ns);
        self.counters.record(&r, "joint state");
        r
    }

    fn check_inner(&self, js: &JointState, now_ns: i64) -> Result<CheckedJointState, Reject> {
        let n = js.name.len();
        for (field, len) in [
            ("name", n),
            ("position", js.position.len()),
            ("velocity", js.velocity.len()),
            ("effort", js.effort.len()),
        ] {
            if len > MAX_ELEMENTS {
                return Err(Reject::Oversized {
                    field,
                    len,
                    max: MAX_ELEMENTS,
                });
            }
        }
        if js.position.len() != n {
            return Err(Reject::LengthMismatch {
                field: "position",
                len: js.position.len(),
                names: n,
            });
        }
        for (field, len) in [("velocity", js.velocity.len()), ("effort", js.effort.len())] {
            if len != 0 && len != n {
                return Err(Reject::LengthMismatch {
                    field,
                    len,
                    names: n,
                });
            }
        }
        check_stamp(&js.header.stamp, now_ns, self.max_age_ns)?;
        let index = index_names(&js.name, &self.required, &self.optional)?;
        let mut order = Vec::with_capacity(index.len());
        for (k, i) in index.iter().enumerate() {
            match i {
                Some(i) => order.push(*i),
                None => {
                    return Err(Reject::MissingJoint {
                        joint: self.required[k].clone(),
                    })
                }
            }
        }
        let pick = |v: &[f64]| -> Vec<f64> {
            if v.is_empty() {
                Vec::new()
            } else {
                order.iter().map(|&i| v[i]).collect()
            }
        };
        let out = CheckedJointState {
            stamp_ns: js.header.stamp.to_nanos(),
            position: pick(&js.position),
            velocity: pick(&js.velocity),
            effort: pick(&js.effort),
        };
        finite("position", &out.position)?;
        finite("velocity", &out.velocity)?;
        finite("effort", &out.effort)?;
        Ok(out)
    }
}

/// Validates `hoppy_msgs/MotorVoltage` commands: exactly the expected joints (any order),
/// finite volts within `±max_volts`, optional stamp age.
#[derive(Debug, Clone)]
pub struct MotorVoltageCheck {
    joints: Vec<String>,
    max_volts: f64,
    max_age_ns: Option<i64>,
    counters: Counters,
}

impl MotorVoltageCheck {
    /// Expects exactly `joints`, volts within `±max_volts`.
    pub fn new(joints: &[&str], max_volts: f64) -> Self {
        MotorVoltageCheck {
            joints: joints.iter().map(|s| s.to_string()).collect(),
            max_volts,
            max_age_ns: None,
            counters: Counters::default(),
        }
    }

    /// Rejects stamps more than `max_age_ns` from the receiver's `now`.
    pub fn max_age_ns(mut self, max_age_ns: i64) -> Self {
        self.max_age_ns = Some(max_age_ns);
        self
    }

    /// Counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Checks `mv` at receiver time `now_ns`; returns the volts in the expected order.
    pub fn check(&mut self, mv: &MotorVoltage, now_ns: i64) -> Result<Vec<f64>, Reject> {
        let r = self.check_inner(mv, now_ns);
        self.counters.record(&r, "motor voltage");
        r
    }

    fn check_inner(&self, mv: &MotorVoltage, now_ns: i64) -> Result<Vec<f64>, Reject> {
        for (field, len) in [("name", mv.name.len()), ("volts", mv.volts.len())] {
            if len > MAX_ELEMENTS {
                return Err(Reject::Oversized {
                    field,
                    len,
                    max: MAX_ELEMENTS,
                });
            }
        }
        if mv.volts.len() != mv.name.len() {
            return Err(Reject::LengthMismatch {
                field: "volts",
                len: mv.volts.len(),
                names: mv.name.len(),
            });
        }
        check_stamp(&mv.header.stamp, now_ns, self.max_age_ns)?;
        let index = index_names(&mv.name, &self.joints, &[])?;
        let mut out = Vec::with_capacity(index.len());
        for (k, i) in index.iter().enumerate() {
            let Some(i) = i else {
                return Err(Reject::MissingJoint {
                    joint: self.joints[k].clone(),
                });
            };
            out.push(mv.volts[*i]);
        }
        finite("volts", &out)?;
        if let Some((index, &value)) = out
            .iter()
            .enumerate()
            .find(|(_, v)| v.abs() > self.max_volts)
        {
            return Err(Reject::OutOfRange {
                field: "volts",
                index,
                value,
                limit: self.max_volts,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hoppy_msgs::std_msgs::Header;

    fn js(names: &[&str], pos: &[f64], stamp_ns: i64) -> JointState {
        JointState {
            header: Header::new(Time::from_nanos(stamp_ns), ""),
            name: names.iter().map(|s| s.to_string()).collect(),
            position: pos.to_vec(),
            velocity: vec![],
            effort: vec![],
        }
    }

    #[test]
    fn joint_states_are_reordered_and_checked() {
        let mut c = JointStateCheck::new(&["hip_joint", "knee_joint"], &["boom_yaw_joint"])
            .max_age_ns(10_000_000);
        let ok = c
            .check(
                &js(
                    &["knee_joint", "boom_yaw_joint", "hip_joint"],
                    &[2.0, 9.0, 1.0],
                    0,
                ),
                0,
            )
            .unwrap();
        assert_eq!(ok.position, [1.0, 2.0]);
        let cases: Vec<(JointState, &str)> = vec![
            (js(&["hip_joint"], &[1.0], 0), "missing_joint"),
            (
                js(&["hip_joint", "knee_joint", "foo"], &[1.0, 2.0, 3.0], 0),
                "unexpected_joint",
            ),
            (
                js(&["hip_joint", "hip_joint"], &[1.0, 2.0], 0),
                "unexpected_joint",
            ),
            (
                js(&["hip_joint", "knee_joint"], &[1.0], 0),
                "length_mismatch",
            ),
            (
                js(&["hip_joint", "knee_joint"], &[1.0, f64::NAN], 0),
                "not_finite",
            ),
            (
                js(&["hip_joint", "knee_joint"], &[1.0, 2.0], -20_000_000),
                "stale",
            ),
            (js(&vec!["x"; 65], &[0.0; 65], 0), "oversized"),
        ];
        for (msg, kind) in cases {
            let err = c.check(&msg, 0).unwrap_err();
            assert_eq!(err.kind(), kind, "{err}");
        }
        assert_eq!(c.counters().accepted, 1);
        assert_eq!(c.counters().rejected, 7);
        assert_eq!(c.counters().by_kind["unexpected_joint"], 2);
        let mut bad = js(&["hip_joint", "knee_joint"], &[1.0, 2.0], 0);
        bad.header.stamp.nanosec = 1_000_000_000;
        assert_eq!(c.check(&bad, 0).unwrap_err(), Reject::BadStamp);
    }

    #[test]
    fn motor_voltage_limits() {
        let mut c = MotorVoltageCheck::new(&["hip_joint", "knee_joint"], 12.0);
        let mv = |names: &[&str], volts: &[f64]| MotorVoltage {
            header: Header::default(),
            name: names.iter().map(|s| s.to_string()).collect(),
            volts: volts.to_vec(),
        };
        assert_eq!(
            c.check(&mv(&["knee_joint", "hip_joint"], &[1.0, -2.0]), 0),
            Ok(vec![-2.0, 1.0])
        );
        assert_eq!(
            c.check(&mv(&["hip_joint", "knee_joint"], &[13.0, 0.0]), 0)
                .unwrap_err()
                .kind(),
            "out_of_range"
        );
        assert_eq!(
            c.check(&mv(&["hip_joint"], &[1.0]), 0).unwrap_err().kind(),
            "missing_joint"
        );
        assert_eq!(
            c.check(&mv(&["hip_joint", "knee_joint"], &[f64::INFINITY, 0.0]), 0)
                .unwrap_err()
                .kind(),
            "not_finite"
        );
        assert_eq!(c.counters().rejected, 3);
    }
}
