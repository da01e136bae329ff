//! The driver core: a ROS-free, port-free state machine. It consumes decoded frames, host
//! events and a mock-able clock (`now_ns: u64`), and produces joint samples, the frames to
//! send and diagnostics. Safety decisions all live here.

mod contact;
mod diagnostics;
mod driver;
mod joints;
mod params;

pub use contact::{ContactDetector, ContactEvent};
pub use diagnostics::{Diagnostics, FaultCounters, LinkState, RateMeter, RttStats, ZeroReason};
pub use driver::{CoreEvent, DriverCore, SensorSample};
pub use joints::{counts_to_rad, Calibration, ClockUnwrapper, JointVelocity};
pub use params::{
    CalibrationMode, ContactParams, ContactSource, DriverParams, JointParams, LinkParams,
    SafetyParams,
};

#[cfg(test)]
mod tests;
