#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod error;
pub mod protocol;

pub use error::DriverError;
