//! Decodes the topics the analysis uses from a bag into time series.

use std::collections::BTreeMap;

use byteorder::{BigEndian, LittleEndian};
use hoppy_bag::{BagMessage, BagReader};
use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::std_msgs::Float64;
use hoppy_msgs::{Contact, HopSummary, MotorVoltage, RosMessage};
use serde::de::DeserializeOwned;

use crate::{AnalysisError, AnalysisOptions, Result};

/// The four joints in model order.
pub const JOINTS: [&str; 4] = hoppy_description::JOINT_NAMES;

/// Joint-state samples (model joint order: boom yaw, boom pitch, hip, knee).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointSamples {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Positions, rad (NaN where a joint is not reported).
    pub q: Vec<[f64; 4]>,
    /// Velocities, rad/s (finite differences when the source reports none).
    pub dq: Vec<[f64; 4]>,
    /// Efforts (joint torques), N m (NaN when not reported).
    pub effort: Vec<[f64; 4]>,
}

/// One `/contact` sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSample {
    /// Time, s.
    pub t: f64,
    /// Toe on the ground.
    pub in_contact: bool,
    /// Normal force, N (NaN when unknown).
    pub normal_force: f64,
}

/// One `/motor_voltage` command (hip, knee), V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageSample {
    /// Time, s.
    pub t: f64,
    /// Hip and knee volts (NaN when the command omits one).
    pub volts: [f64; 2],
}

/// Everything the analysis reads from one bag.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BagData {
    /// Offset subtracted from all stamps, ns (0 for sim time, else the first joint stamp).
    pub time_origin_ns: i128,
    /// `/joint_states`.
    pub joints: JointSamples,
    /// `/contact`.
    pub contact: Vec<ContactSample>,
    /// `/motor_voltage`.
    pub volts: Vec<VoltageSample>,
    /// Commanded horizontal stance force peak, (t s, N), from the configured topic.
    pub fx_command: Vec<(f64, f64)>,
    /// `/hop_summary` as published by the nodes.
    pub hop_summaries: Vec<HopSummary>,
    /// The bag's `custom_data`.
    pub custom_data: BTreeMap<String, String>,
    /// Reader warnings (truncated or unfinished files) as text.
    pub warnings: Vec<String>,
}

fn stamp_ns(t: &Time) -> i128 {
    i128::from(t.sec) * 1_000_000_000 + i128::from(t.nanosec)
}

/// Decodes one CDR message (4-byte encapsulation header, little or big endian).
pub fn decode<T: DeserializeOwned>(m: &BagMessage<'_>, index: usize) -> Result<T> {
    let err = |reason: String| AnalysisError::Decode {
        topic: m.topic.to_owned(),
        index,
        len: m.data.len(),
        reason,
    };
    if m.data.len() < 4 {
        return Err(err("shorter than the encapsulation header".into()));
    }
    let body = &m.data[4..];
    let decoded = match m.data[1] {
        0x01 | 0x03 => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        0x00 | 0x02 => cdr_encoding::from_bytes::<T, BigEndian>(body),
        other => return Err(err(format!("unknown CDR encapsulation 0x{other:02x}"))),
    };
    decoded.map(|(v, _)| v).map_err(|e| err(e.to_string()))
}

fn check_type<T: RosMessage>(bag: &BagReader, topic: &str) -> Result<bool> {
    match bag.topic(topic) {
        Ok(info) if info.type_name == T::TYPE_NAME => Ok(true),
        Ok(info) => Err(AnalysisError::WrongType {
            topic: topic.to_owned(),
            found: info.type_name.clone(),
            expected: T::TYPE_NAME.to_owned(),
        }),
        Err(_) => Ok(false),
    }
}

fn messages<'a, T: RosMessage>(
    bag: &'a BagReader,
    topic: &str,
) -> Result<Vec<(BagMessage<'a>, T)>> {
    if !check_type::<T>(bag, topic)? {
        return Ok(Vec::new());
    }
    bag.messages_on(&[topic])?
        .enumerate()
        .map(|(i, m)| decode::<T>(&m, i).map(|v| (m, v)))
        .collect()
}

/// A message's time: its header stamp, or its log time when the stamp is zero.
fn time_of(stamp: &Time, m: &BagMessage<'_>) -> i128 {
    let s = stamp_ns(stamp);
    if s == 0 {
        i128::from(m.log_time_ns)
    } else {
        s
    }
}

impl BagData {
    /// Reads the analysis topics. `/joint_states` and `/contact` are required.
    pub fn read(bag: &BagReader, options: &AnalysisOptions) -> Result<Self> {
        let present = || {
            bag.topics()
                .iter()
                .map(|t| t.name.clone())
                .collect::<Vec<_>>()
        };
        let missing = |topic: &str, type_name: &str| AnalysisError::MissingTopic {
            topic: topic.to_owned(),
            type_name: type_name.to_owned(),
            present: present(),
        };
        if !check_type::<JointState>(bag, &options.joint_states_topic)? {
            return Err(missing(&options.joint_states_topic, JointState::TYPE_NAME));
        }
        if !check_type::<Contact>(bag, &options.contact_topic)? {
            return Err(missing(&options.contact_topic, Contact::TYPE_NAME));
        }
        let js = messages::<JointState>(bag, &options.joint_states_topic)?;
        let mut stamped: Vec<(i128, JointState)> = js
            .into_iter()
            .map(|(m, v)| (time_of(&v.header.stamp, &m), v))
            .collect();
        stamped.sort_by_key(|(t, _)| *t);
        stamped.dedup_by_key(|(t, _)| *t);
        // Sim time starts near zero; wall-clock stamps are made relative to the first sample.
        let origin = match stamped.first() {
            Some((t, _)) if *t > 1_000_000 * 1_000_000_000 => *t,
            _ => 0,
        };
        let secs = |t: i128| (t - origin) as f64 * 1e-9;

        let mut joints = JointSamples::default();
        let mut index = [None; 4];
        let mut names: &[String] = &[];
        let mut any_velocity = false;
        for (t, m) in &stamped {
            // Map names to indices again whenever the name list changes.
            if m.name.as_slice() != names {
                index = JOINTS.map(|j| m.name.iter().position(|n| n == j));
                for j in [2, 3] {
                    if index[j].is_none() {
                        return Err(AnalysisError::MissingJoint {
                            joint: JOINTS[j].to_owned(),
                            names: m.name.clone(),
                        });
                    }
                }
                names = &m.name;
            }
            let idx = index;
            let pick =
                |v: &[f64]| idx.map(|i| i.and_then(|i| v.get(i).copied()).unwrap_or(f64::NAN));
            joints.t.push(secs(*t));
            joints.q.push(pick(&m.position));
            any_velocity |= !m.velocity.is_empty();
            joints.dq.push(pick(&m.velocity));
            joints.effort.push(pick(&m.effort));
        }
        if !any_velocity {
            joints.dq = finite_differences(&joints.t, &joints.q);
        }

        let mut contact: Vec<ContactSample> = messages::<Contact>(bag, &options.contact_topic)?
            .into_iter()
            .map(|(m, c)| ContactSample {
                t: secs(time_of(&c.header.stamp, &m)),
                in_contact: c.in_contact,
                normal_force: c.normal_force,
            })
            .collect();
        contact.sort_by(|a, b| a.t.total_cmp(&b.t));

        let mut volts: Vec<VoltageSample> =
            messages::<MotorVoltage>(bag, &options.motor_voltage_topic)?
                .into_iter()
                .map(|(m, v)| {
                    let get = |name: &str| {
                        v.name
                            .iter()
                            .position(|n| n == name)
                            .and_then(|i| v.volts.get(i).copied())
                            .unwrap_or(f64::NAN)
                    };
                    VoltageSample {
                        t: secs(time_of(&v.header.stamp, &m)),
                        volts: [get(JOINTS[2]), get(JOINTS[3])],
                    }
                })
                .collect();
        volts.sort_by(|a, b| a.t.total_cmp(&b.t));

        let mut fx_command: Vec<(f64, f64)> = match &options.fx_command_topic {
            Some(topic) => messages::<Float64>(bag, topic)?
                .into_iter()
                .map(|(m, v)| (secs(i128::from(m.log_time_ns)), v.data))
                .collect(),
            None => Vec::new(),
        };
        if fx_command.is_empty() {
            if let Some(fx) = bag
                .metadata()
                .custom_data
                .get(&options.fx_command_key)
                .and_then(|v| v.trim().parse::<f64>().ok())
            {
                fx_command.push((f64::NEG_INFINITY, fx));
            }
        }
        fx_command.sort_by(|a, b| a.0.total_cmp(&b.0));

        let hop_summaries = messages::<HopSummary>(bag, &options.hop_summary_topic)?
            .into_iter()
            .map(|(_, h)| h)
            .collect();
        Ok(Self {
            time_origin_ns: origin,
            joints,
            contact,
            volts,
            fx_command,
            hop_summaries,
            custom_data: bag.metadata().custom_data.clone(),
            warnings: bag.warnings().iter().map(|w| w.to_string()).collect(),
        })
    }

    /// The voltage command in force at `t` (zero-order hold; zero before the first).
    pub fn volts_at(&self, t: f64) -> [f64; 2] {
        let i = self.volts.partition_point(|v| v.t <= t);
        if i == 0 {
            [0.0; 2]
        } else {
            self.volts[i - 1]
                .volts
                .map(|v| if v.is_finite() { v } else { 0.0 })
        }
    }

    /// The commanded horizontal force in force at `t`, N (NaN if none).
    pub fn fx_at(&self, t: f64) -> f64 {
        let i = self.fx_command.partition_point(|v| v.0 <= t);
        if i == 0 {
            self.fx_command.first().map_or(f64::NAN, |v| v.1)
        } else {
            self.fx_command[i - 1].1
        }
    }
}

fn finite_differences(t: &[f64], q: &[[f64; 4]]) -> Vec<[f64; 4]> {
    (0..t.len())
        .map(|k| {
            let (a, b) = match (k.checked_sub(1), k + 1 < t.len()) {
                (Some(a), true) => (a, k + 1),
                (None, true) => (k, k + 1),
                (Some(a), false) => (a, k),
                (None, false) => return [0.0; 4],
            };
            let dt = t[b] - t[a];
            std::array::from_fn(|j| {
                if dt > 0.0 {
                    (q[b][j] - q[a][j]) / dt
                } else {
                    0.0
                }
            })
        })
        .collect()
}
