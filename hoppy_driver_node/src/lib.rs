#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod clock;
pub mod core;
mod error;
pub mod fake_mcu;
pub mod link;
pub mod protocol;
pub mod transport;

pub use error::DriverError;
