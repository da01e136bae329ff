//! What a run simulates: start state, terrain, external kicks and when to stop.

use serde::{Deserialize, Serialize};

use crate::SimError;

/// A raised block of terrain between two gantry angles, with linear ramps on both sides.
///
/// The gantry angle is the toe's angle around the post, `atan2(y, x)` of the toe, in radians,
/// wrapped to `[0, 2 pi)`; HOPPY hops around the post, so terrain repeats every lap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Gantry angle where the flat top begins (rad).
    pub start_rad: f64,
    /// Gantry angle where the flat top ends (rad), greater than `start_rad`.
    pub end_rad: f64,
    /// Height of the flat top above the floor (m).
    pub height_m: f64,
    /// Angular width of each ramp (rad); 0 gives a step.
    #[serde(default)]
    pub ramp_rad: f64,
}

/// Terrain height as a function of the gantry angle: the floor (z = 0) plus obstacles.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terrain {
    /// Obstacles; where they overlap the highest wins.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
}

impl Terrain {
    /// Height of the ground (m) under a point at world `(x, y)`.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        if self.obstacles.is_empty() {
            return 0.0;
        }
        let angle = y.atan2(x).rem_euclid(std::f64::consts::TAU);
        self.obstacles
            .iter()
            .map(|o| o.height_at(angle))
            .fold(0.0, f64::max)
    }
}

impl Obstacle {
    fn height_at(&self, angle: f64) -> f64 {
        let tau = std::f64::consts::TAU;
        // Distance into the obstacle's support, accounting for wrap-around at 2 pi.
        let (lo, hi) = (self.start_rad - self.ramp_rad, self.end_rad + self.ramp_rad);
        let a = if angle < lo { angle + tau } else { angle };
        if a < lo || a > hi {
            return 0.0;
        }
        let rise = if self.ramp_rad > 0.0 {
            ((a - lo) / self.ramp_rad)
                .min((hi - a) / self.ramp_rad)
                .min(1.0)
        } else {
            1.0
        };
        self.height_m * rise
    }
}

/// An external push on the boom at the hip axis (frame 2 origin), in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kick {
    /// When it starts (s).
    pub t: f64,
    /// How long the force acts (s). 0 makes it an impulse.
    #[serde(default)]
    pub duration: f64,
    /// Force (N) over `duration`, or impulse (N s) when `duration` is 0, in world x, y, z.
    pub force: [f64; 3],
}

/// When a run ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopCondition {
    /// Stop at the liftoff that completes this many hops (a hop is a flight and the stance that
    /// ends it). Default 15, as the original simulator.
    pub hops: Option<u32>,
    /// Stop at this simulated time (s) at the latest. Default 2 s per hop (the original's
    /// `tfinal = 2 * Nstep`).
    pub duration: Option<f64>,
}

impl Default for StopCondition {
    fn default() -> Self {
        Self {
            hops: Some(15),
            duration: None,
        }
    }
}

impl StopCondition {
    /// The latest simulated time of the run (s).
    pub fn end_time(&self) -> f64 {
        match (self.duration, self.hops) {
            (Some(d), _) => d,
            (None, Some(h)) => 2.0 * f64::from(h.max(1)),
            (None, None) => 30.0,
        }
    }
}

/// A full scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Start joint positions (rad), (boom_yaw, boom_pitch, hip, knee). Default (0, 0, pi/3, -pi/2).
    pub q0: [f64; 4],
    /// Start joint velocities (rad/s). Default zero.
    pub dq0: [f64; 4],
    /// Terrain. Default flat floor at z = 0.
    pub terrain: Terrain,
    /// Kicks, in any order.
    pub kicks: Vec<Kick>,
    /// When to stop.
    pub stop: StopCondition,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            q0: [
                0.0,
                0.0,
                std::f64::consts::FRAC_PI_3,
                -std::f64::consts::FRAC_PI_2,
            ],
            dq0: [0.0; 4],
            terrain: Terrain::default(),
            kicks: Vec::new(),
            stop: StopCondition::default(),
        }
    }
}

impl Scenario {
    /// Checks every value; the error names the field and the problem.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name: &'static str, reason: String| Err(SimError::BadParameter { name, reason });
        if self.q0.iter().chain(&self.dq0).any(|v| !v.is_finite()) {
            return bad("q0/dq0", "start state must be finite".into());
        }
        for o in &self.terrain.obstacles {
            let finite = [o.start_rad, o.end_rad, o.height_m, o.ramp_rad]
                .iter()
                .all(|v| v.is_finite());
            if !finite || o.end_rad <= o.start_rad || o.ramp_rad < 0.0 || o.height_m < 0.0 {
                return bad(
                    "terrain.obstacles",
                    format!(
                        "obstacle {o:?} needs finite values, end_rad > start_rad, ramp_rad >= 0 \
                         and height_m >= 0"
                    ),
                );
            }
            if o.end_rad - o.start_rad + 2.0 * o.ramp_rad > std::f64::consts::TAU {
                return bad(
                    "terrain.obstacles",
                    format!("obstacle {o:?} is wider than a full lap"),
                );
            }
        }
        for k in &self.kicks {
            let times_ok =
                k.t.is_finite() && k.t >= 0.0 && k.duration.is_finite() && k.duration >= 0.0;
            if !times_ok || k.force.iter().any(|f| !f.is_finite()) {
                return bad(
                    "kicks",
                    format!("kick {k:?} needs t >= 0, duration >= 0 and a finite force"),
                );
            }
        }
        if let Some(d) = self.stop.duration {
            if !(d.is_finite() && d > 0.0) {
                return bad("stop.duration", format!("must be positive, got {d}"));
            }
        }
        if self.stop.hops == Some(0) {
            return bad("stop.hops", "must be at least 1".into());
        }
        Ok(())
    }

    /// Total external force (N) on the hip at time `t` from the kicks of non-zero duration.
    pub fn kick_force(&self, t: f64) -> [f64; 3] {
        let mut f = [0.0; 3];
        for k in &self.kicks {
            if k.duration > 0.0 && t >= k.t && t < k.t + k.duration {
                for (fi, ki) in f.iter_mut().zip(k.force) {
                    *fi += ki;
                }
            }
        }
        f
    }

    /// Times at which the external force switches (kick starts and ends), sorted: the engine
    /// ends integration steps there so that no step straddles a discontinuity.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self
            .kicks
            .iter()
            .flat_map(|k| {
                if k.duration > 0.0 {
                    vec![k.t, k.t + k.duration]
                } else {
                    vec![k.t]
                }
            })
            .collect();
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obstacle_with_ramps() {
        let t = Terrain {
            obstacles: vec![Obstacle {
                start_rad: 1.0,
                end_rad: 2.0,
                height_m: 0.02,
                ramp_rad: 0.5,
            }],
        };
        let at = |a: f64| t.height_at(a.cos(), a.sin());
        assert_eq!(at(0.2), 0.0);
        assert!((at(0.75) - 0.01).abs() < 1e-12);
        assert!((at(1.5) - 0.02).abs() < 1e-12);
        assert!((at(2.25) - 0.01).abs() < 1e-12);
        assert_eq!(at(3.0), 0.0);
    }

    #[test]
    fn obstacle_wraps_around_zero() {
        let t = Terrain {
            obstacles: vec![Obstacle {
                start_rad: 6.0,
                end_rad: 6.5,
                height_m: 0.01,
                ramp_rad: 0.0,
            }],
        };
        assert!((t.height_at(1.0, 0.05) - 0.01).abs() < 1e-12);
        assert_eq!(t.height_at(1.0, 0.5), 0.0);
    }

    #[test]
    fn validation_names_the_field() {
        let mut s = Scenario::default();
        s.kicks.push(Kick {
            t: -1.0,
            duration: 0.0,
            force: [0.0; 3],
        });
        let e = s.validate().expect_err("negative kick time");
        assert!(e.to_string().contains("kicks"), "{e}");
        let mut s = Scenario::default();
        s.stop.hops = Some(0);
        assert!(s
            .validate()
            .expect_err("0 hops")
            .to_string()
            .contains("stop.hops"));
    }

    #[test]
    fn kick_force_and_breakpoints() {
        let s = Scenario {
            kicks: vec![
                Kick {
                    t: 1.0,
                    duration: 0.1,
                    force: [0.0, 5.0, 0.0],
                },
                Kick {
                    t: 0.5,
                    duration: 0.0,
                    force: [1.0, 0.0, 0.0],
                },
            ],
            ..Scenario::default()
        };
        assert_eq!(s.kick_force(1.05), [0.0, 5.0, 0.0]);
        assert_eq!(s.kick_force(1.1), [0.0; 3]);
        assert_eq!(s.breakpoints(), vec![0.5, 1.0, 1.1]);
    }
}
