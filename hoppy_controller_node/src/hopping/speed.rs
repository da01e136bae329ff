//! Forward speed: the per-hop estimate and the regulator that sets the horizontal force peak.
//!
//! Estimates, one per hop, made at each liftoff:
//! - with gantry encoders: the boom yaw travelled since the previous liftoff over the time
//!   taken, `-Rboom * dq1` averaged over the whole hop (what lap timing measures, without
//!   differentiating the encoder);
//! - without them (the robot as built): the foot-hip relative velocity averaged over the stance,
//!   i.e. how far the foot moved back under the hip from touchdown to liftoff over the stance
//!   time (the foot is planted, so the hip moved forward by as much), scaled by
//!   `stance_speed_ratio` (the cycle-average speed over the stance-average speed).

use serde::{Deserialize, Serialize};

use super::params::HoppingParams;

/// The per-hop speed estimator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedEstimator {
    boom_radius: f64,
    last_liftoff: Option<(u64, f64)>,
    touchdown: Option<(u64, f64)>,
    estimate: Option<f64>,
}

impl SpeedEstimator {
    /// An estimator for a boom of radius `boom_radius` (m).
    pub fn new(boom_radius: f64) -> Self {
        Self {
            boom_radius,
            last_liftoff: None,
            touchdown: None,
            estimate: None,
        }
    }

    /// Forgets the history (keeps the last estimate).
    pub fn reset(&mut self) {
        self.last_liftoff = None;
        self.touchdown = None;
    }

    /// The latest estimate (m/s), if a hop has been measured.
    pub fn estimate(&self) -> Option<f64> {
        self.estimate
    }

    /// A stance began at `t_ns` with the foot at forward position `foot_forward` (m, the hip
    /// frame's y projected on the forward direction).
    pub fn touchdown(&mut self, t_ns: u64, foot_forward: f64) {
        self.touchdown = Some((t_ns, foot_forward));
    }

    /// A stance ended at `t_ns`; `boom_yaw` is the gantry angle if measured, `foot_forward` the
    /// foot's forward position. Returns the new estimate, if this hop gave one.
    pub fn liftoff(
        &mut self,
        t_ns: u64,
        boom_yaw: Option<f64>,
        foot_forward: f64,
        stance_speed_ratio: f64,
    ) -> Option<f64> {
        let new = match boom_yaw {
            Some(q1) => {
                let prev = self.last_liftoff.replace((t_ns, q1));
                prev.and_then(|(t0, q0)| {
                    let dt = t_ns.saturating_sub(t0) as f64 * 1e-9;
                    // Wrapped difference: a hop covers far less than half a lap.
                    let dq = (q1 - q0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                        - std::f64::consts::PI;
                    (dt > 0.0).then(|| -self.boom_radius * dq / dt)
                })
            }
            None => self.touchdown.take().and_then(|(t0, y0)| {
                let dt = t_ns.saturating_sub(t0) as f64 * 1e-9;
                // The foot moved back by (y0 - y): the hip moved forward by as much.
                (dt > 0.0).then(|| stance_speed_ratio * (y0 - foot_forward) / dt)
            }),
        };
        if new.is_some() {
            self.estimate = new;
        }
        new
    }
}

/// The per-hop integral regulator on the horizontal force peak: `peak = offset +
/// per_speed * v_ref + integral`, with `integral += speed_gain * (v_ref - v_hat)` at every
/// measured hop (`v_ref` is the ramped speed command); the peak is limited to
/// `+-horizontal_peak_limit` and the integral stops growing at the limit (anti-windup).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SpeedRegulator {
    integral: f64,
}

impl SpeedRegulator {
    /// The feed-forward part of the peak for the reference speed `v_ref` (N).
    pub fn feed_forward(p: &HoppingParams, v_ref: f64) -> f64 {
        p.horizontal_peak_offset + p.horizontal_peak_per_speed * v_ref
    }

    /// The horizontal peak now (N), forward positive.
    pub fn peak(&self, p: &HoppingParams, v_ref: f64) -> f64 {
        (Self::feed_forward(p, v_ref) + self.integral)
            .clamp(-p.horizontal_peak_limit, p.horizontal_peak_limit)
    }

    /// The integral part (N).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Clears the integral.
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }

    /// One hop measured at speed `v_hat` against the reference `v_ref`; returns the new
    /// peak.
    pub fn update(&mut self, p: &HoppingParams, v_ref: f64, v_hat: f64) -> f64 {
        let ff = Self::feed_forward(p, v_ref);
        let lim = p.horizontal_peak_limit;
        let next = self.integral + p.speed_gain * (v_ref - v_hat);
        // Keep the integral where the peak is not beyond its limit.
        self.integral = next.clamp(-lim - ff, lim - ff);
        self.peak(p, v_ref)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn gantry_estimate_is_the_yaw_travel_over_the_hop() {
        let mut e = SpeedEstimator::new(0.5);
        assert_eq!(e.liftoff(S, Some(0.0), 0.0, 1.0), None);
        // 0.4 rad of negative yaw in 0.25 s: forward 0.5 * 0.4 / 0.25 = 0.8 m/s.
        let v = e
            .liftoff(S + S / 4, Some(-0.4), 0.0, 1.0)
            .expect("estimate");
        assert!((v - 0.8).abs() < 1e-12);
        // Across the +-pi wrap.
        let mut e = SpeedEstimator::new(0.5);
        e.liftoff(0, Some(-3.1), 0.0, 1.0);
        let v = e.liftoff(S / 4, Some(3.1), 0.0, 1.0).expect("estimate");
        let dq = 3.1 - (-3.1) - std::f64::consts::TAU;
        assert!((v - (-0.5 * dq / 0.25)).abs() < 1e-9, "{v}");
        assert_eq!(e.estimate(), Some(v));
    }

    #[test]
    fn stance_estimate_is_the_foot_travel_under_the_hip() {
        let mut e = SpeedEstimator::new(0.5);
        // No touchdown seen: no estimate.
        assert_eq!(e.liftoff(S, None, 0.0, 1.0), None);
        e.touchdown(2 * S, 0.06);
        // The foot went from 6 cm ahead to 6 cm behind in 0.12 s: 1 m/s, times the ratio.
        let v = e
            .liftoff(2 * S + S * 12 / 100, None, -0.06, 0.9)
            .expect("estimate");
        assert!((v - 0.9).abs() < 1e-12, "{v}");
        // The touchdown is used once.
        assert_eq!(e.liftoff(3 * S, None, 0.0, 1.0), None);
        assert_eq!(e.estimate(), Some(v));
    }

    #[test]
    fn regulator_integrates_the_error_and_limits_the_peak() {
        let p = HoppingParams {
            speed_command: 1.0,
            horizontal_peak_offset: 2.0,
            horizontal_peak_per_speed: 10.0,
            speed_gain: 5.0,
            horizontal_peak_limit: 20.0,
            ..HoppingParams::default()
        };
        let mut r = SpeedRegulator::default();
        assert_eq!(r.peak(&p, 1.0), 12.0);
        // Too slow by 0.2 m/s: +1 N per hop.
        assert!((r.update(&p, 1.0, 0.8) - 13.0).abs() < 1e-12);
        assert!((r.update(&p, 1.0, 0.8) - 14.0).abs() < 1e-12);
        // Far too slow for long: the peak saturates and the integral does not wind up.
        for _ in 0..100 {
            r.update(&p, 1.0, 0.0);
        }
        assert_eq!(r.peak(&p, 1.0), 20.0);
        assert!((r.integral() - 8.0).abs() < 1e-12);
        // One hop too fast already brings it off the limit.
        assert!(r.update(&p, 1.0, 1.5) < 20.0);
        // A new reference changes the feed-forward and keeps the integral.
        let i = r.integral();
        assert!((r.peak(&p, 0.5) - (2.0 + 5.0 + i)).abs() < 1e-12);
        r.reset();
        assert_eq!(r.integral(), 0.0);
    }
}
