//! The simulation state: everything needed to continue a run, serializable (rapier style).

use nalgebra::{SVector, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// Length of the integrated vector: q (4), dq (4) and the energy accumulators.
pub const STATE_LEN: usize = 8 + Energy::LEN;

/// The integrated vector.
pub type StateVector = SVector<f64, STATE_LEN>;

/// Contact phase of the leg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "phase", rename_all = "snake_case")]
pub enum Phase {
    /// The toe is in the air.
    Flight,
    /// The toe is on the ground at `pf`, held by the two-constraint contact.
    Stance {
        /// Toe position at touchdown (world, m).
        pf: [f64; 3],
        /// Touchdown time (s).
        t_touchdown: f64,
        /// The normal force has been above the liftoff threshold in this stance. Until then
        /// only a pulling ground (negative normal force) ends the stance: liftoff is a
        /// downward crossing of the threshold, as the original's event detection has it.
        armed: bool,
    },
}

impl Phase {
    /// True in stance.
    pub fn in_contact(&self) -> bool {
        matches!(self, Phase::Stance { .. })
    }

    /// The touchdown toe position, in stance.
    pub fn foothold(&self) -> Option<Vector3<f64>> {
        match self {
            Phase::Stance { pf, .. } => Some(Vector3::from(*pf)),
            Phase::Flight => None,
        }
    }
}

/// Energy flows integrated along the trajectory (J), for energy balance and cost of transport.
///
/// With `E = kinetic (incl. rotor) + gravity potential`, over any interval:
/// `dE = actuator_work - back_emf_loss + spring_work - friction_loss - impact_loss + kick_work`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    /// Work of the actuator torques at the joints: the applied command in reference mode, the
    /// full motor torque (back-EMF included) in physical mode.
    pub actuator_work: f64,
    /// Dissipation of the back-EMF damping term (reference mode only; in physical mode it is
    /// already inside the motor torque).
    pub back_emf_loss: f64,
    /// Work of the knee spring.
    pub spring_work: f64,
    /// Dissipation by gearbox friction.
    pub friction_loss: f64,
    /// Electrical energy drawn by the motors, `integral of V i dt` (negative while regenerating).
    pub electrical: f64,
    /// Work of external kicks.
    pub kick_work: f64,
    /// Kinetic energy lost in impacts (not integrated: added at each impact).
    pub impact_loss: f64,
}

impl Energy {
    /// Number of integrated accumulators.
    pub const LEN: usize = 6;

    pub(crate) fn from_vector(y: &StateVector, impact_loss: f64) -> Self {
        Self {
            actuator_work: y[8],
            back_emf_loss: y[9],
            spring_work: y[10],
            friction_loss: y[11],
            electrical: y[12],
            kick_work: y[13],
            impact_loss,
        }
    }

    /// The net change of mechanical energy these flows predict.
    pub fn net_mechanical(&self) -> f64 {
        self.actuator_work - self.back_emf_loss + self.spring_work
            - self.friction_loss
            - self.impact_loss
            + self.kick_work
    }
}

/// Complete simulation state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Simulated time (s).
    pub t: f64,
    /// Joint positions, velocities and energy accumulators.
    pub y: StateVector,
    /// Contact phase.
    pub phase: Phase,
    /// Number of touchdowns so far (the hop in progress is `touchdowns` in stance, or
    /// `touchdowns + 1` in flight).
    pub touchdowns: u32,
    /// Number of liftoffs so far (completed hops).
    pub liftoffs: u32,
    /// Kinetic energy lost in impacts so far (J).
    pub impact_loss: f64,
    /// The integrator's next step size (s); part of the state so that a restored run continues
    /// bit-exactly. 0 lets the integrator choose.
    pub h_next: f64,
}

impl SimState {
    /// A state at rest in flight at `t = 0`.
    pub fn new(q: [f64; 4], dq: [f64; 4]) -> Self {
        let mut y = StateVector::zeros();
        y.fixed_rows_mut::<4>(0).copy_from(&Vector4::from(q));
        y.fixed_rows_mut::<4>(4).copy_from(&Vector4::from(dq));
        Self {
            t: 0.0,
            y,
            phase: Phase::Flight,
            touchdowns: 0,
            liftoffs: 0,
            impact_loss: 0.0,
            h_next: 0.0,
        }
    }

    /// Joint positions.
    pub fn q(&self) -> Vector4<f64> {
        self.y.fixed_rows::<4>(0).into_owned()
    }

    /// Joint velocities.
    pub fn dq(&self) -> Vector4<f64> {
        self.y.fixed_rows::<4>(4).into_owned()
    }

    /// Energy flows so far.
    pub fn energy(&self) -> Energy {
        Energy::from_vector(&self.y, self.impact_loss)
    }
}
