//! Numerical integration: an adaptive embedded Runge–Kutta with dense output, and event
//! localisation on that dense output.

mod dopri5;
mod events;
mod kinks;

pub use dopri5::{DenseStep, Dopri5, Stats, Tolerances};
pub use events::first_falling_crossing;
pub use kinks::KinkLog;

/// Why an integration could not proceed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// Tolerances must be finite and positive.
    #[error("integration tolerances must be finite and positive (rtol {rtol}, atol {atol})")]
    BadTolerance {
        /// Relative tolerance given.
        rtol: f64,
        /// Absolute tolerance given.
        atol: f64,
    },
    /// Asked to integrate over an empty or backwards interval.
    #[error("cannot integrate from t = {t} s to t = {t_end} s")]
    EmptyInterval {
        /// Start time.
        t: f64,
        /// Requested end time.
        t_end: f64,
    },
    /// The step size fell below the minimum (the dynamics are too stiff or singular).
    #[error("step size {h:e} s fell below the minimum at t = {t} s")]
    StepSizeUnderflow {
        /// Time at which it happened.
        t: f64,
        /// Step size at failure.
        h: f64,
    },
    /// The state or its derivative became NaN or infinite.
    #[error("the state became non-finite at t = {t} s")]
    NonFinite {
        /// Time at which it happened.
        t: f64,
    },
}
