#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod args;
pub mod cdr;
pub mod clock;
mod deadline;
pub mod env;
pub mod error;
pub mod latency;
pub mod listener;
pub mod logging;
pub mod lost_cpu;
pub mod names;
pub mod node;
pub mod param_value;
pub mod params;
pub mod params_file;
pub mod qos;
pub mod scheduling;
pub mod shutdown;
mod spin;
mod spin_backoff;
pub mod tap;
pub mod validate;
pub mod wire;

pub use clock::{Clock, ClockKind};
pub use error::{Result, RosError};
pub use listener::Listener;
pub use lost_cpu::{CpuMark, LostCpu};
pub use node::{Node, NodeBuilder, Publisher, Subscription};
pub use param_value::{ParamKind, ParamType, ParamValue};
pub use params::{Param, ParamDecl, ParamStore};
pub use shutdown::Shutdown;
pub use spin_backoff::DeadlineWait;

/// Re-exported so node crates need not depend on them directly.
pub use hoppy_msgs as msgs;
pub use ros2_client::{MessageInfo, QosProfile};
