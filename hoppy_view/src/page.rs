//! Turns CDR messages into what the page draws: samples (joint state, forward kinematics,
//! contact), hop summaries and status values. The same code serves live topics and bags.

use std::sync::Arc;

use byteorder::{BigEndian, LittleEndian};
use hoppy_ros::msgs::diagnostic_msgs::DiagnosticArray;
use hoppy_ros::msgs::sensor_msgs::JointState;
use hoppy_ros::msgs::std_msgs::{Float64, String as RosString};
use hoppy_ros::msgs::{Contact, HopSummary, MotorVoltage, RosMessage};
use serde::Serialize;

use crate::hub::Hub;
use crate::model::ViewModel;
use crate::{Result, ViewError};

/// One joint-state sample, ready to draw.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Sample {
    /// Stamp (s).
    pub t: f64,
    /// Joint positions (rad), state order; a joint the source does not report is 0.
    pub q: [f64; 4],
    /// Joint velocities (rad/s).
    pub dq: [f64; 4],
    /// Joint efforts (N m).
    pub e: [f64; 4],
    /// Sensed contact (latest `/contact`).
    pub c: bool,
    /// Normal contact force (N, latest `/contact`).
    pub f: f64,
    /// World points (frames then toe), see [`crate::model::Pose`].
    pub p: Vec<[f64; 3]>,
    /// Side-view points.
    pub s: Vec<[f64; 2]>,
}

/// One hop, from `/hop_summary`.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct HopEvent {
    /// Hop index.
    pub hop: u32,
    /// Liftoff time (s).
    pub t: f64,
    /// Apex hip height (m).
    pub apex: f64,
    /// Mean forward speed since the previous liftoff (m/s; null when unknown).
    pub mean_speed: Option<f64>,
    /// Stance duration (s).
    pub stance: Option<f64>,
    /// Peak normal force (N).
    pub peak_force: f64,
}

/// Decodes a CDR payload (encapsulation header included).
pub fn from_cdr<T: RosMessage>(data: &[u8]) -> Result<T> {
    let err = |reason: String| ViewError::Cdr {
        type_name: T::TYPE_NAME.into(),
        reason,
    };
    if data.len() < 4 {
        return Err(err("shorter than the encapsulation header".into()));
    }
    let body = &data[4..];
    let decoded = match data[1] {
        0x01 | 0x03 => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        0x00 | 0x02 => cdr_encoding::from_bytes::<T, BigEndian>(body),
        other => return Err(err(format!("unknown encapsulation 0x{other:02x}"))),
    };
    decoded.map(|(v, _)| v).map_err(|e| err(e.to_string()))
}

/// Encodes as CDR little-endian with the encapsulation header, as on the wire.
pub fn to_cdr<T: RosMessage>(msg: &T) -> Result<Vec<u8>> {
    hoppy_ros::cdr::to_cdr(msg).map_err(|e| ViewError::Cdr {
        type_name: T::TYPE_NAME.into(),
        reason: e.to_string(),
    })
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Feeds messages into a [`Hub`]: Foxglove fan-out for every channel, page data for the
/// types it knows.
pub struct Feeder {
    hub: Arc<Hub>,
    contact: (bool, f64),
    joint_names: Vec<String>,
    /// Index in the model's state for each name of the last JointState layout.
    layout: Option<(Vec<String>, Vec<Option<usize>>)>,
    bad: u64,
}

impl Feeder {
    /// A feeder for `hub`.
    pub fn new(hub: Arc<Hub>) -> Self {
        let joint_names = hub.model().info().joints.clone();
        Self {
            hub,
            contact: (false, 0.0),
            joint_names,
            layout: None,
            bad: 0,
        }
    }

    /// The hub.
    pub fn hub(&self) -> &Arc<Hub> {
        &self.hub
    }

    /// Messages that could not be decoded so far.
    pub fn bad_messages(&self) -> u64 {
        self.bad
    }

    /// One message of `topic` (type `type_name`) stamped `stamp_ns`.
    pub fn feed(&mut self, topic: &str, type_name: &str, stamp_ns: u64, data: Arc<[u8]>) {
        if let Some(i) = self.hub.channel_index(topic) {
            self.hub.publish(i, stamp_ns, Arc::clone(&data));
        }
        if let Err(e) = self.decode(topic, type_name, &data) {
            self.bad += 1;
            if self.bad <= 10 {
                tracing::warn!(topic, error = %e, "cannot decode a message for the page");
            }
        }
    }

    fn decode(&mut self, topic: &str, type_name: &str, data: &[u8]) -> Result<()> {
        match type_name {
            JointState::TYPE_NAME => {
                let js: JointState = from_cdr(data)?;
                self.joint_state(&js);
            }
            Contact::TYPE_NAME => {
                let c: Contact = from_cdr(data)?;
                self.contact = (c.in_contact, c.normal_force);
            }
            HopSummary::TYPE_NAME => {
                let h: HopSummary = from_cdr(data)?;
                self.hub.push_hop(HopEvent {
                    hop: h.hop_index,
                    t: h.liftoff_stamp.to_secs_f64(),
                    apex: h.apex_height,
                    mean_speed: finite(h.mean_speed),
                    stance: finite(h.stance_duration),
                    peak_force: h.peak_normal_force,
                });
            }
            Float64::TYPE_NAME if topic == "/cmd_speed" => {
                let v: Float64 = from_cdr(data)?;
                self.hub
                    .set_status("cmd_speed", serde_json::json!(finite(v.data)));
            }
            MotorVoltage::TYPE_NAME => {
                let v: MotorVoltage = from_cdr(data)?;
                self.hub.set_status("volts", serde_json::json!(v.volts));
            }
            RosString::TYPE_NAME if topic == "/robot_description" => {
                let s: RosString = from_cdr(data)?;
                match ViewModel::from_urdf(&s.data) {
                    Ok(m) => {
                        if m.info() != self.hub.model().info() {
                            self.joint_names = m.info().joints.clone();
                            self.layout = None;
                            self.hub.set_model(m);
                        }
                    }
                    Err(e) => tracing::warn!(error = %e, "ignoring /robot_description"),
                }
            }
            DiagnosticArray::TYPE_NAME => {
                let d: DiagnosticArray = from_cdr(data)?;
                for s in d.status {
                    let values: serde_json::Map<String, serde_json::Value> = s
                        .values
                        .into_iter()
                        .map(|kv| (kv.key, serde_json::Value::String(kv.value)))
                        .collect();
                    self.hub.set_status(
                        &format!("diag:{}", s.name),
                        serde_json::Value::Object(values),
                    );
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn joint_state(&mut self, js: &JointState) {
        let same = matches!(&self.layout, Some((names, _)) if *names == js.name);
        if !same {
            let map = js
                .name
                .iter()
                .map(|n| self.joint_names.iter().position(|m| m == n))
                .collect();
            self.layout = Some((js.name.clone(), map));
        }
        let Some((_, map)) = &self.layout else {
            return;
        };
        let mut s = Sample {
            t: js.header.stamp.to_secs_f64(),
            c: self.contact.0,
            f: self.contact.1,
            ..Sample::default()
        };
        for (k, idx) in map.iter().enumerate() {
            let Some(i) = *idx else { continue };
            let get = |v: &Vec<f64>| v.get(k).copied().filter(|x| x.is_finite()).unwrap_or(0.0);
            s.q[i] = get(&js.position);
            s.dq[i] = get(&js.velocity);
            s.e[i] = get(&js.effort);
        }
        let pose = self.hub.model().pose(&s.q);
        s.p = pose.points;
        s.s = pose.side;
        self.hub.push_sample(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hub::PageCursor;
    use hoppy_ros::msgs::builtin_interfaces::Time;
    use hoppy_ros::msgs::std_msgs::Header;

    #[test]
    fn joint_states_in_any_name_order_become_samples_with_the_latest_contact() {
        let hub = Hub::new(Vec::new(), ViewModel::packaged().unwrap());
        let mut f = Feeder::new(Arc::clone(&hub));
        let c = Contact {
            in_contact: true,
            normal_force: 42.0,
            ..Contact::default()
        };
        f.feed(
            "/contact",
            Contact::TYPE_NAME,
            1,
            to_cdr(&c).unwrap().into(),
        );
        // Reversed order, no gantry pitch: the missing joint reads 0.
        let js = JointState {
            header: Header::new(Time::from_nanos(1_500_000_000), ""),
            name: vec![
                "knee_joint".into(),
                "hip_joint".into(),
                "boom_yaw_joint".into(),
            ],
            position: vec![-0.6, 0.3, 0.25],
            velocity: vec![1.0, 2.0, 3.0],
            effort: vec![0.5, f64::NAN, 0.0],
        };
        f.feed(
            "/joint_states",
            JointState::TYPE_NAME,
            1,
            to_cdr(&js).unwrap().into(),
        );
        let mut cur = PageCursor::default();
        let u = hub.poll_page(&mut cur);
        assert_eq!(u.samples.len(), 1);
        let s = &u.samples[0];
        assert_eq!(s.q, [0.25, 0.0, 0.3, -0.6]);
        assert_eq!(s.dq, [3.0, 0.0, 2.0, 1.0]);
        assert_eq!(s.e, [0.0, 0.0, 0.0, 0.5]);
        assert!(s.c && s.f == 42.0);
        assert_eq!(s.t, 1.5);
        assert_eq!(s.p.len(), s.s.len());
        // A truncated message is counted, not fatal.
        f.feed(
            "/joint_states",
            JointState::TYPE_NAME,
            2,
            Arc::from(vec![0u8, 1, 0, 0, 9]),
        );
        assert_eq!(f.bad_messages(), 1);
    }
}
