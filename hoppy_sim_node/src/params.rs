//! The simulator's tuning point: every setting of the engine, with its default, in one place.
//!
//! Numbers that describe the robot are not here: they come from the URDF and its parameters file
//! through [`hoppy_description::HoppyModel`].

use serde::{Deserialize, Serialize};

use crate::integrator::Tolerances;
use crate::SimError;

/// Which model of the actuators and contact the engine uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FidelityMode {
    /// Exactly what the original MATLAB simulator does: joint torque commands clamped per joint to
    /// the torque-speed polygon at the current speed, reflected rotor inertia and back-EMF damping
    /// in the dynamics, impact map without rotor inertia, liftoff force evaluated with the
    /// unsaturated command.
    #[default]
    Reference,
    /// Closer to the real robot: voltage commands through the DC motor model (back-EMF, current
    /// limit, supply voltage), rotor inertia in the impact, optional gearbox friction.
    Physical,
}

impl std::str::FromStr for FidelityMode {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        match s {
            "reference" => Ok(Self::Reference),
            "physical" => Ok(Self::Physical),
            other => Err(SimError::BadParameter {
                name: "mode",
                reason: format!(
                    "unknown fidelity mode `{other}` (expected `reference` or `physical`)"
                ),
            }),
        }
    }
}

/// Gearbox friction at each actuated joint (physical mode only): a smoothed Coulomb term plus
/// viscous damping, `tau_f = -(coulomb * tanh(w / smoothing) + viscous * w)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Coulomb friction torque at the joint, hip and knee (N m). Default 0 (off).
    pub coulomb: [f64; 2],
    /// Viscous friction at the joint, hip and knee (N m s/rad). Default 0 (off).
    pub viscous: [f64; 2],
    /// Joint speed over which the Coulomb term is smoothed (rad/s). Default 0.05; keeps the
    /// dynamics smooth for the adaptive integrator.
    pub smoothing: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Self {
            coulomb: [0.0; 2],
            viscous: [0.0; 2],
            smoothing: 0.05,
        }
    }
}

impl Friction {
    /// True when both terms are zero at both joints.
    pub fn is_off(&self) -> bool {
        self.coulomb == [0.0; 2] && self.viscous == [0.0; 2]
    }
}

/// The body's ground contact (physical mode only): the hip motor housing, reaching
/// [`hoppy_description::HoppyModel::hip_clearance`] below the hip axis, pressed into the floor
/// gets a spring-damper normal force and smoothed Coulomb friction along the ground, so a
/// robot whose leg folds comes to rest on its body instead of sinking through the floor (the
/// toe is the only contact of the original simulator, which reference mode keeps).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyContact {
    /// Normal stiffness (N/m). Default 3e4: about 1 mm under the robot's weight. 0: off.
    pub stiffness: f64,
    /// Normal damping (N s/m), only while pressed in; the normal force never pulls. Default 300.
    pub damping: f64,
    /// Friction coefficient along the ground. Default 0.6.
    pub friction: f64,
    /// Sliding speed over which the friction is smoothed (m/s). Default 0.01.
    pub smoothing: f64,
}

impl Default for BodyContact {
    fn default() -> Self {
        Self {
            stiffness: 3e4,
            damping: 300.0,
            friction: 0.6,
            smoothing: 0.01,
        }
    }
}

/// All settings of the simulation engine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// Fidelity mode. Default [`FidelityMode::Reference`].
    pub mode: FidelityMode,
    /// Integration tolerances. Default rtol 1e-8, atol 1e-10.
    pub tolerances: Tolerances,
    /// Largest integration step (s). Default 5 ms.
    pub max_step: f64,
    /// Event localisation tolerance in time (s). Default 1e-12.
    pub event_time_tol: f64,
    /// Interior samples of the event functions per integration step, so that an event that
    /// begins and ends inside one step is still seen. Default 4.
    pub event_samples: usize,
    /// Project the stance state back onto the contact constraint after every step, so that the
    /// toe does not drift (keeps the constraint error far below 1e-9 m). Default true.
    pub project_constraint: bool,
    /// Gearbox friction (physical mode only). Default off.
    pub friction: Friction,
    /// The body's ground contact at the hip housing (physical mode only). Default on.
    pub body_contact: BodyContact,
    /// Largest number of hybrid events (touchdown, liftoff) accepted at one instant before the
    /// engine reports chattering. Default 8.
    pub max_events_per_instant: usize,
    /// Upward acceleration of the freed toe (m/s^2) above which a stance whose contact force
    /// would pull lifts off; at or below it the stance goes on. Default 0.01 (0.1 % of g).
    /// At zero, a toe that lands at rest with a pulling contact force and an upward
    /// acceleration that shrinks with each bounce touches down and lifts off ever faster
    /// (a Zeno sequence) until the engine reports chattering; found in a realtime run.
    pub separation_acceleration: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            mode: FidelityMode::Reference,
            tolerances: Tolerances::default(),
            max_step: 5e-3,
            event_time_tol: 1e-12,
            event_samples: 4,
            project_constraint: true,
            friction: Friction::default(),
            body_contact: BodyContact::default(),
            max_events_per_instant: 8,
            separation_acceleration: 0.01,
        }
    }
}

impl SimParams {
    /// Checks every field; the error names the field and the problem.
    pub fn validate(&self) -> Result<(), SimError> {
        self.tolerances
            .validate()
            .map_err(|e| SimError::BadParameter {
                name: "tolerances",
                reason: e.to_string(),
            })?;
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::BadParameter {
                    name,
                    reason: format!("must be finite and positive, got {v}"),
                })
            }
        };
        let non_negative = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(SimError::BadParameter {
                    name,
                    reason: format!("must be finite and non-negative, got {v}"),
                })
            }
        };
        positive("max_step", self.max_step)?;
        positive("event_time_tol", self.event_time_tol)?;
        positive("friction.smoothing", self.friction.smoothing)?;
        positive("body_contact.smoothing", self.body_contact.smoothing)?;
        non_negative("body_contact.stiffness", self.body_contact.stiffness)?;
        non_negative("body_contact.damping", self.body_contact.damping)?;
        non_negative("body_contact.friction", self.body_contact.friction)?;
        for (name, v) in [
            ("friction.coulomb", self.friction.coulomb),
            ("friction.viscous", self.friction.viscous),
        ] {
            if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                return Err(SimError::BadParameter {
                    name,
                    reason: format!("must be finite and non-negative, got {v:?}"),
                });
            }
        }
        non_negative("separation_acceleration", self.separation_acceleration)?;
        if self.max_events_per_instant == 0 {
            return Err(SimError::BadParameter {
                name: "max_events_per_instant",
                reason: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}
