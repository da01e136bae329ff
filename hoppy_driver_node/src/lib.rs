#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod core;
mod error;
pub mod protocol;

pub use error::DriverError;
