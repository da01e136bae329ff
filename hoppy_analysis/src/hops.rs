//! Splits a run into hops at the `/contact` transitions and measures each hop.

use hoppy_description::{Actuator, HoppyModel, Q};
use serde::Serialize;

use crate::data::BagData;

/// The per-hop CSV header: the simulator's columns, then energy and work per joint.
pub const CSV_HEADER: &str =
    "hop,touchdown_s,liftoff_s,stance_s,apex_hip_height_m,liftoff_speed_mps,\
touchdown_speed_mps,peak_grf_z_n,cycle_s,speed_mps,elec_energy_hip_j,elec_energy_knee_j,\
mech_work_hip_j,mech_work_knee_j,cot,commanded_fx_n";

/// One hop: a touchdown, its liftoff, and the cycle up to the next touchdown.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Hop {
    /// Hop number, 1 for the first touchdown.
    pub hop: u32,
    /// Touchdown time, s.
    pub touchdown_s: f64,
    /// Liftoff time, s.
    pub liftoff_s: f64,
    /// Stance duration, s.
    pub stance_s: f64,
    /// Highest hip-axis height in the flight that ends at this touchdown, m.
    pub apex_hip_height_m: f64,
    /// Forward speed `dq1 Rboom` at liftoff, m/s.
    pub liftoff_speed_mps: f64,
    /// Forward speed just after impact, m/s.
    pub touchdown_speed_mps: f64,
    /// Peak normal ground force in this stance, N (NaN if the bag has no forces).
    pub peak_grf_z_n: f64,
    /// Touchdown to next touchdown, s (NaN for the last hop).
    pub cycle_s: f64,
    /// Mean forward speed over the cycle (arc length / cycle time), m/s.
    pub speed_mps: f64,
    /// Hip motor electrical energy over the cycle, `∫ V i dt`, J.
    pub elec_energy_hip_j: f64,
    /// Knee motor electrical energy over the cycle, J.
    pub elec_energy_knee_j: f64,
    /// Hip mechanical work over the cycle, `∫ tau w dt`, J.
    pub mech_work_hip_j: f64,
    /// Knee mechanical work over the cycle, J.
    pub mech_work_knee_j: f64,
    /// Cost of transport of the cycle: electrical energy / (m g distance).
    pub cot: f64,
    /// Commanded horizontal stance force peak at touchdown, N (NaN if unknown).
    pub commanded_fx_n: f64,
}

impl Hop {
    /// Electrical energy of both motors over the cycle, J.
    pub fn electrical_energy_j(&self) -> f64 {
        self.elec_energy_hip_j + self.elec_energy_knee_j
    }

    /// The CSV row (same order as [`CSV_HEADER`]).
    pub fn csv_row(&self) -> String {
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:.6}")
            } else {
                "nan".to_owned()
            }
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.hop,
            f(self.touchdown_s),
            f(self.liftoff_s),
            f(self.stance_s),
            f(self.apex_hip_height_m),
            f(self.liftoff_speed_mps),
            f(self.touchdown_speed_mps),
            f(self.peak_grf_z_n),
            f(self.cycle_s),
            f(self.speed_mps),
            f(self.elec_energy_hip_j),
            f(self.elec_energy_knee_j),
            f(self.mech_work_hip_j),
            f(self.mech_work_knee_j),
            f(self.cot),
            f(self.commanded_fx_n),
        )
    }
}

/// Touchdown and liftoff times from the contact flag (false→true, true→false).
pub fn contact_events(data: &BagData) -> (Vec<f64>, Vec<f64>) {
    let mut touchdowns = Vec::new();
    let mut liftoffs = Vec::new();
    let mut prev: Option<bool> = None;
    for c in &data.contact {
        match (prev, c.in_contact) {
            (Some(false), true) => touchdowns.push(c.t),
            (Some(true), false) => liftoffs.push(c.t),
            _ => {}
        }
        prev = Some(c.in_contact);
    }
    (touchdowns, liftoffs)
}

/// Stance intervals (touchdown, liftoff), including a stance still open at the end.
pub fn stance_intervals(data: &BagData) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    for c in &data.contact {
        match (start, c.in_contact) {
            (None, true) => start = Some(c.t),
            (Some(s), false) => {
                out.push((s, c.t));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(last)) = (start, data.contact.last()) {
        out.push((s, last.t));
    }
    out
}

/// First joint sample at or after `t`.
fn sample_at(data: &BagData, t: f64) -> Option<usize> {
    let i = data.joints.t.partition_point(|&s| s < t);
    (i < data.joints.t.len()).then_some(i)
}

/// Boom yaw angle at `t`, linearly interpolated.
pub(crate) fn yaw_at(data: &BagData, t: f64) -> f64 {
    let ts = &data.joints.t;
    let i = ts.partition_point(|&s| s < t);
    if i == 0 {
        return data.joints.q.first().map_or(f64::NAN, |q| q[0]);
    }
    if i >= ts.len() {
        return data.joints.q.last().map_or(f64::NAN, |q| q[0]);
    }
    let (t0, t1) = (ts[i - 1], ts[i]);
    let (a, b) = (data.joints.q[i - 1][0], data.joints.q[i][0]);
    if t1 > t0 {
        a + (b - a) * (t - t0) / (t1 - t0)
    } else {
        b
    }
}

/// Electrical energy and mechanical work of (hip, knee) over `[a, b)`.
fn energy(data: &BagData, model: &HoppyModel, a: f64, b: f64) -> ([f64; 2], [f64; 2]) {
    let motors = [model.motor(Actuator::Hip), model.motor(Actuator::Knee)];
    let mut elec = [0.0; 2];
    let mut work = [0.0; 2];
    let ts = &data.joints.t;
    let start = ts.partition_point(|&s| s < a);
    for k in start..ts.len() {
        if ts[k] >= b {
            break;
        }
        let end = ts.get(k + 1).copied().unwrap_or(b).min(b);
        let dt = end - ts[k];
        if dt <= 0.0 {
            continue;
        }
        let v = data.volts_at(ts[k]);
        for (j, motor) in motors.iter().enumerate() {
            let w = data.joints.dq[k][2 + j];
            if !w.is_finite() {
                continue;
            }
            let i = motor.current(v[j], w);
            elec[j] += v[j].clamp(-motor.max_voltage, motor.max_voltage) * i * dt;
            let tau = data.joints.effort[k][2 + j];
            let tau = if tau.is_finite() {
                tau
            } else {
                motor.torque(v[j], w)
            };
            work[j] += tau * w * dt;
        }
    }
    (elec, work)
}

/// The lowest height of the hip axis over the run's `/joint_states` samples, m (NaN without
/// finite gantry angles, e.g. a robot without gantry encoders). From a simulator with contact
/// at the toe only, below 0 means the robot fell through the floor.
pub fn lowest_hip_height(data: &BagData, model: &HoppyModel) -> f64 {
    data.joints
        .q
        .iter()
        .map(|q| model.hip_position(&Q::new(q[0], q[1], q[2], q[3])).z)
        .filter(|z| z.is_finite())
        .fold(f64::NAN, f64::min)
}

/// Measures every hop that has a liftoff.
pub fn hops(data: &BagData, model: &HoppyModel) -> Vec<Hop> {
    let (touchdowns, liftoffs) = contact_events(data);
    let radius = model.boom_radius();
    let mg = model.chain().total_mass() * model.gravity_vector().norm();
    let mut out = Vec::new();
    let mut flight_start = data.joints.t.first().copied().unwrap_or(0.0);
    for (n, &td) in touchdowns.iter().enumerate() {
        let next_td = touchdowns.get(n + 1).copied();
        let Some(&lo) = liftoffs
            .iter()
            .find(|&&l| l > td && next_td.is_none_or(|nt| l <= nt))
        else {
            continue;
        };
        let ts = &data.joints.t;
        let apex = ts
            .iter()
            .zip(&data.joints.q)
            .filter(|(t, _)| **t >= flight_start && **t <= td)
            .map(|(_, q)| model.hip_position(&Q::new(q[0], q[1], q[2], q[3])).z)
            .filter(|z| z.is_finite())
            .fold(f64::NAN, f64::max);
        let speed_at =
            |t: f64| sample_at(data, t).map_or(f64::NAN, |k| data.joints.dq[k][0] * radius);
        let peak = data
            .contact
            .iter()
            .filter(|c| c.t >= td && c.t < lo && c.normal_force.is_finite())
            .map(|c| c.normal_force)
            .fold(f64::NAN, f64::max);
        let (cycle, speed, elec, work, cot) = match next_td {
            Some(b) => {
                let cycle = b - td;
                let distance = radius * (yaw_at(data, b) - yaw_at(data, td)).abs();
                let (elec, work) = energy(data, model, td, b);
                let cot = (elec[0] + elec[1]) / (mg * distance);
                (cycle, distance / cycle, elec, work, cot)
            }
            None => (f64::NAN, f64::NAN, [f64::NAN; 2], [f64::NAN; 2], f64::NAN),
        };
        out.push(Hop {
            hop: n as u32 + 1,
            touchdown_s: td,
            liftoff_s: lo,
            stance_s: lo - td,
            apex_hip_height_m: apex,
            liftoff_speed_mps: speed_at(lo),
            touchdown_speed_mps: speed_at(td),
            peak_grf_z_n: peak,
            cycle_s: cycle,
            speed_mps: speed,
            elec_energy_hip_j: elec[0],
            elec_energy_knee_j: elec[1],
            mech_work_hip_j: work[0],
            mech_work_knee_j: work[1],
            cot,
            commanded_fx_n: data.fx_at(td),
        });
        flight_start = lo;
    }
    out
}
