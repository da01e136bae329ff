//! Synthetic bags with a known gait, for tests and demos.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, PI};
use std::path::Path;

use byteorder::LittleEndian;
use hoppy_bag::{BagWriter, QosProfile, TopicInfo, WriterOptions};
use hoppy_description::HoppyModel;
use hoppy_msgs::builtin_interfaces::Time;
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::std_msgs::{Float64, Header};
use hoppy_msgs::{Contact, MotorVoltage, RosMessage};

use crate::{AnalysisError, Result};

/// The gait of a synthetic run. Times are whole milliseconds so samples hit events exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticGait {
    /// Run length, ms.
    pub duration_ms: u64,
    /// First touchdown, ms.
    pub first_touchdown_ms: u64,
    /// Touchdown to touchdown, ms.
    pub period_ms: u64,
    /// Stance of hop n (0-based) is `stance_ms + stance_step_ms * (n % 3)`.
    pub stance_ms: u64,
    /// See `stance_ms`.
    pub stance_step_ms: u64,
    /// Forward speed of the hip, m/s (constant yaw rate `speed / Rboom`).
    pub speed_mps: f64,
    /// Initial yaw angle, rad.
    pub yaw0: f64,
    /// Boom pitch amplitude in flight, rad (the hip rises by `LB sin` of it at mid-flight).
    pub pitch_amplitude: f64,
    /// Constant hip and knee speeds, rad/s.
    pub leg_speeds: [f64; 2],
    /// Constant hip and knee efforts, N m.
    pub efforts: [f64; 2],
    /// Constant hip and knee voltage commands, V.
    pub volts: [f64; 2],
    /// Peak normal force (half-sine over stance), N.
    pub peak_force_n: f64,
    /// Added to every stamp, ns (0: sim time from zero; large: wall-clock stamps).
    pub stamp_offset_ns: u64,
}

impl Default for SyntheticGait {
    fn default() -> Self {
        Self {
            duration_ms: 8000,
            first_touchdown_ms: 250,
            period_ms: 400,
            stance_ms: 120,
            stance_step_ms: 5,
            speed_mps: 1.5,
            yaw0: 0.3,
            pitch_amplitude: 0.2,
            leg_speeds: [0.2, -0.1],
            efforts: [0.5, -0.3],
            volts: [2.0, -1.5],
            peak_force_n: 100.0,
            stamp_offset_ns: 0,
        }
    }
}

impl SyntheticGait {
    /// Touchdown and liftoff of hop n, ms.
    pub fn hop_ms(&self, n: u64) -> (u64, u64) {
        let td = self.first_touchdown_ms + n * self.period_ms;
        (td, td + self.stance_ms + self.stance_step_ms * (n % 3))
    }

    /// Hops whose liftoff happens within the run.
    pub fn hop_count(&self) -> u64 {
        (0..)
            .take_while(|&n| self.hop_ms(n).1 < self.duration_ms)
            .count() as u64
    }

    /// Whether the toe is on the ground at `ms`.
    pub fn in_stance(&self, ms: u64) -> Option<u64> {
        (0..=ms / self.period_ms + 1).find(|&n| {
            let (td, lo) = self.hop_ms(n);
            ms >= td && ms < lo
        })
    }

    /// Boom pitch and its rate at `ms`: `-A sin(pi s)` over each flight (s from 0 to 1).
    pub fn pitch(&self, ms: u64) -> (f64, f64) {
        if self.in_stance(ms).is_some() {
            return (0.0, 0.0);
        }
        // The flight containing ms: from the previous liftoff (or 0) to the next touchdown.
        let mut start = 0;
        let mut end = self.first_touchdown_ms;
        for n in 0.. {
            let (td, lo) = self.hop_ms(n);
            if ms < td {
                end = td;
                break;
            }
            start = lo;
        }
        let len = (end - start) as f64 * 1e-3;
        let s = (ms - start) as f64 * 1e-3 / len;
        let a = self.pitch_amplitude;
        (-a * (PI * s).sin(), -a * PI / len * (PI * s).cos())
    }

    /// Writes the run as a bag with `/joint_states`, `/contact`, `/motor_voltage` and
    /// `/controller/fx_peak` (10 N + hop index, published at each touchdown).
    pub fn write_bag(&self, dir: &Path, model: &HoppyModel) -> Result<()> {
        let err = |e: hoppy_bag::Error| AnalysisError::Bag(e);
        let mut bag = BagWriter::create(dir, WriterOptions::new()).map_err(err)?;
        add::<JointState>(&mut bag, "/joint_states")?;
        add::<Contact>(&mut bag, "/contact")?;
        add::<MotorVoltage>(&mut bag, "/motor_voltage")?;
        add::<Float64>(&mut bag, "/controller/fx_peak")?;
        let omega = self.speed_mps / model.boom_radius();
        for ms in 0..self.duration_ms {
            let t = ms as f64 * 1e-3;
            let ns = ms * 1_000_000 + self.stamp_offset_ns;
            let header = Header {
                stamp: Time {
                    sec: (ns / 1_000_000_000) as i32,
                    nanosec: (ns % 1_000_000_000) as u32,
                },
                frame_id: String::new(),
            };
            let (pitch, pitch_rate) = self.pitch(ms);
            let js = JointState {
                header: header.clone(),
                name: hoppy_description::JOINT_NAMES
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                position: vec![
                    self.yaw0 + omega * t,
                    pitch,
                    FRAC_PI_3 + self.leg_speeds[0] * t,
                    -FRAC_PI_2 + self.leg_speeds[1] * t,
                ],
                velocity: vec![omega, pitch_rate, self.leg_speeds[0], self.leg_speeds[1]],
                effort: vec![0.0, 0.0, self.efforts[0], self.efforts[1]],
            };
            write(&mut bag, "/joint_states", ns, &js)?;
            let stance = self.in_stance(ms);
            let force = stance.map_or(0.0, |n| {
                let (td, lo) = self.hop_ms(n);
                self.peak_force_n * (PI * (ms - td) as f64 / (lo - td) as f64).sin()
            });
            let event = match stance {
                Some(n) if self.hop_ms(n).0 == ms => Contact::EVENT_TOUCHDOWN,
                None if ms > 0 && self.in_stance(ms - 1).is_some() => Contact::EVENT_LIFTOFF,
                _ => Contact::EVENT_NONE,
            };
            let contact = Contact {
                header: header.clone(),
                in_contact: stance.is_some(),
                normal_force: force,
                event,
                hop_index: stance.map_or(0, |n| n as u32 + 1),
                source: Contact::SOURCE_SIMULATED,
            };
            write(&mut bag, "/contact", ns, &contact)?;
            let mv = MotorVoltage {
                header,
                name: vec!["hip_joint".into(), "knee_joint".into()],
                volts: self.volts.to_vec(),
            };
            write(&mut bag, "/motor_voltage", ns, &mv)?;
            if event == Contact::EVENT_TOUCHDOWN {
                let n = stance.unwrap_or(0);
                write(
                    &mut bag,
                    "/controller/fx_peak",
                    ns,
                    &Float64 {
                        data: 10.0 + n as f64,
                    },
                )?;
            }
        }
        bag.finish().map_err(err)?;
        Ok(())
    }
}

fn add<T: RosMessage>(bag: &mut BagWriter, topic: &str) -> Result<()> {
    let def = T::full_definition().map_err(|e| AnalysisError::Output {
        path: topic.into(),
        reason: e.to_string(),
    })?;
    bag.add_topic(TopicInfo::new(topic, T::TYPE_NAME, def).with_qos(vec![QosProfile::reliable()]))
        .map_err(AnalysisError::Bag)
}

fn write<T: RosMessage>(bag: &mut BagWriter, topic: &str, ns: u64, msg: &T) -> Result<()> {
    let mut cdr = vec![0, 1, 0, 0];
    cdr.extend(cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|e| {
        AnalysisError::Output {
            path: topic.into(),
            reason: e.to_string(),
        }
    })?);
    bag.write(topic, ns, &cdr).map_err(AnalysisError::Bag)
}
