//! Physics simulator of HOPPY: hybrid flight / impact / stance dynamics of the boom-mounted
//! hopping leg (spec `HOPPY_MODEL.md` sections 2-5), voltage-driven motors and the knee spring.
//!
//! The core never touches ROS: [`engine::Engine`] integrates a [`state::SimState`] under a
//! command (held for a control period, or a control law evaluated continuously); the ROS node
//! adapter lives in the binary.
#![warn(missing_docs)]

mod chol4;
pub mod closed_loop;
pub mod engine;
pub mod hop_table;
pub mod integrator;
pub mod params;
pub mod plant;
pub mod run;
pub mod scenario;
pub mod sensors;
pub mod state;
pub mod stepper;

pub use engine::{Engine, Event, Observer, StepView, StopReason};
pub use hop_table::{HopObserver, HopRecord, HopTracker, HOP_COLUMNS};
pub use params::{BodyContact, FidelityMode, Friction, SimParams};
pub use plant::{ActuatorOutput, Command, Evaluation, Plant};
pub use scenario::{Kick, Obstacle, Scenario, StopCondition, Terrain};
pub use sensors::{Measurement, SensorModel, SensorParams};
pub use state::{Energy, Phase, SimState};
pub use stepper::{ContactEvent, StepOutcome, Stepper};

/// Errors of the simulator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting or scenario value is invalid.
    #[error("invalid simulator parameter `{name}`: {reason}")]
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A command contained NaN or infinity.
    #[error("non-finite motor command at t = {t} s")]
    BadCommand {
        /// Simulated time.
        t: f64,
    },
    /// The integrator failed.
    #[error("integration failed at t = {t} s: {source}")]
    Integration {
        /// Simulated time.
        t: f64,
        /// Cause.
        source: integrator::IntegrationError,
    },
    /// Touchdown and liftoff kept alternating at one instant (the leg cannot settle).
    #[error("{events} contact events at the same instant t = {t} s: the contact is chattering")]
    Chattering {
        /// Simulated time.
        t: f64,
        /// Number of events at that instant.
        events: usize,
    },
}
