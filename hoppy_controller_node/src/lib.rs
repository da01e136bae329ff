#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod bezier;
pub mod hopping;
pub mod reference;

pub use hopping::{
    ControlPhase, ControllerInput, ControllerOutput, HoppingController, HoppingParams,
};
pub use reference::{ReferenceController, ReferenceGains};

/// Errors of the controllers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is outside its limits.
    #[error("invalid controller parameter `{name}`: {reason}")]
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// Why it was rejected.
        reason: String,
    },
    /// A parameter file names a parameter the controller does not have.
    #[error("unknown controller parameter `{name}`")]
    UnknownParameter {
        /// The name in the file.
        name: String,
    },
    /// An input sample was rejected.
    #[error("rejected controller input: {reason}")]
    BadInput {
        /// Why.
        reason: String,
    },
}
