//! Run-level numbers: lap-timed speed, stance and hop height statistics, energy and CoT.

use std::f64::consts::TAU;
use std::fmt;

use serde::Serialize;

use crate::data::BagData;
use crate::hops::Hop;

/// One lap of the gantry, between two crossings of multiples of 2π by `boom_yaw_joint`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Lap {
    /// Time the lap started, s.
    pub start_s: f64,
    /// Time it ended, s.
    pub end_s: f64,
    /// Lap time, s.
    pub time_s: f64,
    /// `2 π Rboom / lap time`, m/s.
    pub speed_mps: f64,
}

/// Mean and standard deviation of a set of values (NaN when empty).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Number of finite values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
}

impl Stat {
    /// Over the finite values of `values`.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Self {
                n,
                mean: f64::NAN,
                std: f64::NAN,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Self {
            n,
            mean,
            std: var.sqrt(),
        }
    }
}

/// The run summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Time covered by `/joint_states`, s.
    pub duration_s: f64,
    /// Hops with a liftoff.
    pub hops: usize,
    /// Complete gantry laps.
    pub laps: Vec<Lap>,
    /// Mean lap-timed speed (total laps distance / total lap time), m/s; NaN without a lap.
    pub lap_speed_mps: f64,
    /// Mean speed from the yaw angle over the whole run, m/s.
    pub mean_speed_mps: f64,
    /// Stance duration over hops, s.
    pub stance_s: Stat,
    /// Apex hip height over hops, m.
    pub apex_hip_height_m: Stat,
    /// Lowest hip axis height over the run, m ([`crate::hops::lowest_hip_height`]).
    pub lowest_hip_height_m: f64,
    /// Per-hop forward speed over complete cycles, m/s.
    pub hop_speed_mps: Stat,
    /// Electrical energy per hop cycle (both motors), J.
    pub electrical_energy_per_hop_j: Stat,
    /// Cost of transport: total electrical energy of complete cycles / (m g total distance).
    pub cost_of_transport: f64,
    /// (speed m/s, stance duration s) per complete hop: the stance-vs-speed relation.
    pub stance_vs_speed: Vec<(f64, f64)>,
    /// Least-squares slope of stance duration over speed, s per m/s (NaN with < 2 hops).
    pub stance_vs_speed_slope: f64,
    /// Mean commanded horizontal force peak over hops, N (NaN if unknown).
    pub commanded_fx_n: f64,
    /// Hops published on `/hop_summary` by the nodes (for comparison).
    pub published_hop_summaries: usize,
    /// Reader warnings.
    pub warnings: Vec<String>,
}

/// Crossings of multiples of 2π by the (unwrapped) yaw angle, and the laps between them.
pub fn laps(data: &BagData, radius: f64) -> Vec<Lap> {
    let mut crossings = Vec::new();
    let t = &data.joints.t;
    let q: Vec<f64> = data.joints.q.iter().map(|q| q[0]).collect();
    for k in 1..q.len() {
        let (a, b) = (q[k - 1], q[k]);
        if !(a.is_finite() && b.is_finite()) {
            continue;
        }
        let (na, nb) = ((a / TAU).floor(), (b / TAU).floor());
        if na == nb {
            continue;
        }
        // The multiple crossed (one per sample at any sane speed).
        let m = if nb > na { nb } else { na };
        let level = m * TAU;
        let f = (level - a) / (b - a);
        crossings.push(t[k - 1] + f * (t[k] - t[k - 1]));
    }
    crossings
        .windows(2)
        .map(|w| Lap {
            start_s: w[0],
            end_s: w[1],
            time_s: w[1] - w[0],
            speed_mps: TAU * radius / (w[1] - w[0]),
        })
        .collect()
}

fn slope(points: &[(f64, f64)]) -> f64 {
    if points.len() < 2 {
        return f64::NAN;
    }
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    // Speeds that do not vary (within 1e-6 m/s) give no slope.
    if sxx > 1e-12 * n {
        sxy / sxx
    } else {
        f64::NAN
    }
}

impl Summary {
    /// Builds the summary from the data and its hops.
    pub fn new(
        data: &BagData,
        hops: &[Hop],
        radius: f64,
        mg: f64,
        lowest_hip_height_m: f64,
    ) -> Self {
        let t = &data.joints.t;
        let duration = match (t.first(), t.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let laps = laps(data, radius);
        let lap_time: f64 = laps.iter().map(|l| l.time_s).sum();
        let lap_speed = if laps.is_empty() {
            f64::NAN
        } else {
            laps.len() as f64 * TAU * radius / lap_time
        };
        let yaw = |i: Option<&[f64; 4]>| i.map_or(f64::NAN, |q| q[0]);
        let mean_speed =
            radius * (yaw(data.joints.q.last()) - yaw(data.joints.q.first())).abs() / duration;
        let complete: Vec<&Hop> = hops.iter().filter(|h| h.cycle_s.is_finite()).collect();
        let energy: f64 = complete.iter().map(|h| h.electrical_energy_j()).sum();
        let distance: f64 = complete.iter().map(|h| h.speed_mps * h.cycle_s).sum();
        let stance_vs_speed: Vec<(f64, f64)> = complete
            .iter()
            .filter(|h| h.speed_mps.is_finite() && h.stance_s.is_finite())
            .map(|h| (h.speed_mps, h.stance_s))
            .collect();
        Self {
            duration_s: duration,
            hops: hops.len(),
            lap_speed_mps: lap_speed,
            laps,
            mean_speed_mps: mean_speed,
            stance_s: Stat::of(hops.iter().map(|h| h.stance_s)),
            apex_hip_height_m: Stat::of(hops.iter().map(|h| h.apex_hip_height_m)),
            lowest_hip_height_m,
            hop_speed_mps: Stat::of(complete.iter().map(|h| h.speed_mps)),
            electrical_energy_per_hop_j: Stat::of(complete.iter().map(|h| h.electrical_energy_j())),
            cost_of_transport: if distance > 0.0 {
                energy / (mg * distance)
            } else {
                f64::NAN
            },
            stance_vs_speed_slope: slope(&stance_vs_speed),
            stance_vs_speed,
            commanded_fx_n: Stat::of(hops.iter().map(|h| h.commanded_fx_n)).mean,
            published_hop_summaries: data.hop_summaries.len(),
            warnings: data.warnings.clone(),
        }
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pm = |s: &Stat, digits: usize| {
            format!("{:.*} ± {:.*} (n={})", digits, s.mean, digits, s.std, s.n)
        };
        writeln!(f, "duration              {:.3} s", self.duration_s)?;
        writeln!(f, "hops                  {}", self.hops)?;
        writeln!(
            f,
            "speed (lap timing)    {:.3} m/s over {} laps",
            self.lap_speed_mps,
            self.laps.len()
        )?;
        writeln!(f, "speed (yaw angle)     {:.3} m/s", self.mean_speed_mps)?;
        writeln!(
            f,
            "speed per hop         {} m/s",
            pm(&self.hop_speed_mps, 3)
        )?;
        writeln!(f, "stance duration       {} s", pm(&self.stance_s, 4))?;
        writeln!(
            f,
            "stance vs speed       {:.4} s per m/s",
            self.stance_vs_speed_slope
        )?;
        writeln!(
            f,
            "apex hip height       {} m",
            pm(&self.apex_hip_height_m, 4)
        )?;
        writeln!(f, "lowest hip height     {:.4} m", self.lowest_hip_height_m)?;
        if self.lowest_hip_height_m < 0.0 {
            writeln!(
                f,
                "warning: the hip axis went below the floor (the robot fell; a simulator with \
                 contact at the toe only lets it sink through)"
            )?;
        }
        writeln!(
            f,
            "electrical energy     {} J per hop",
            pm(&self.electrical_energy_per_hop_j, 3)
        )?;
        writeln!(f, "cost of transport     {:.3}", self.cost_of_transport)?;
        if self.commanded_fx_n.is_finite() {
            writeln!(f, "commanded Fx peak     {:.2} N", self.commanded_fx_n)?;
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::JointSamples;

    fn yaw_run(rate: f64, q0: f64, seconds: f64) -> BagData {
        let n = (seconds * 1000.0) as usize;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        BagData {
            joints: JointSamples {
                q: t.iter().map(|&t| [q0 + rate * t, 0.0, 0.0, 0.0]).collect(),
                dq: vec![[rate, 0.0, 0.0, 0.0]; n],
                effort: vec![[0.0; 4]; n],
                t,
            },
            ..BagData::default()
        }
    }

    #[test]
    fn laps_in_both_directions_give_the_speed() {
        let r = 0.556;
        for rate in [2.0, -2.0] {
            let data = yaw_run(rate, 0.1 * rate.signum(), 10.0);
            let laps = laps(&data, r);
            // 20 rad in 10 s from ±0.1: crossings of ±2π, ±4π, ±6π: 2 laps.
            assert_eq!(laps.len(), 2, "rate {rate}");
            for lap in &laps {
                assert!((lap.time_s - TAU / 2.0).abs() < 1e-9);
                assert!((lap.speed_mps - 2.0 * r).abs() < 1e-9);
            }
        }
        assert!(laps(&yaw_run(0.1, 0.0, 5.0), r).is_empty());
    }

    #[test]
    fn stats_ignore_non_finite_values() {
        let s = Stat::of([1.0, f64::NAN, 3.0]);
        assert_eq!((s.n, s.mean), (2, 2.0));
        assert!((s.std - 2f64.sqrt()).abs() < 1e-12);
        assert!(Stat::of([]).mean.is_nan());
    }

    #[test]
    fn slope_of_a_line_and_of_constant_speed() {
        assert!((slope(&[(1.0, 0.2), (2.0, 0.15), (3.0, 0.1)]) + 0.05).abs() < 1e-12);
        assert!(slope(&[(1.5, 0.12), (1.5, 0.13)]).is_nan());
    }
}
