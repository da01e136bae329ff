#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod cdr;
pub mod error;
pub mod msg_spec;
pub mod registry;
pub mod type_description;

mod field;
#[macro_use]
mod macros;

pub mod builtin_interfaces;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod hoppy;
pub mod rcl_interfaces;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;

pub use error::MsgError;
pub use field::{RosField, RustField};
pub use hoppy::{Contact, HopSummary, MotorVoltage};

use serde::{de::DeserializeOwned, Serialize};

/// A ROS 2 message type: a serde struct whose field order is the IDL order (CDR is
/// positional), plus what the wire and the tools need to know about it.
///
/// ```
/// use hoppy_msgs::{sensor_msgs::JointState, RosMessage};
/// assert_eq!(JointState::TYPE_NAME, "sensor_msgs/msg/JointState");
/// assert_eq!(JointState::dds_type_name(), "sensor_msgs::msg::dds_::JointState_");
/// assert_eq!(JointState::package(), "sensor_msgs");
/// assert_eq!(JointState::short_name(), "JointState");
/// assert!(JointState::type_hash()?.starts_with("RIHS01_"));
/// assert!(JointState::full_definition()?.contains("MSG: std_msgs/Header"));
/// # Ok::<(), hoppy_msgs::MsgError>(())
/// ```
pub trait RosMessage:
    Serialize + DeserializeOwned + Clone + std::fmt::Debug + PartialEq + Send + Sync + 'static
{
    /// Full ROS type name, `pkg/msg/Type` (service halves: `pkg/srv/Type_Request`).
    const TYPE_NAME: &'static str;

    /// The fields of the Rust struct in serialization order, with their ROS types.
    fn rust_fields() -> Vec<RustField>;

    /// The constants defined on the Rust type, as (name, value printed with `Display`).
    fn rust_constants() -> Vec<(&'static str, String)>;

    /// The package part of [`Self::TYPE_NAME`].
    fn package() -> &'static str {
        Self::TYPE_NAME.split('/').next().unwrap_or_default()
    }

    /// The type part of [`Self::TYPE_NAME`] (`JointState`, `ListParameters_Request`).
    fn short_name() -> &'static str {
        Self::TYPE_NAME.rsplit('/').next().unwrap_or_default()
    }

    /// DDS type name, `pkg::msg::dds_::Type_`.
    fn dds_type_name() -> String {
        let kind = Self::TYPE_NAME.split('/').nth(1).unwrap_or("msg");
        format!("{}::{kind}::dds_::{}_", Self::package(), Self::short_name())
    }

    /// The RIHS01 type hash, as ROS 2 Jazzy computes it.
    fn type_hash() -> Result<String, MsgError> {
        type_description::type_hash(Self::TYPE_NAME)
    }

    /// The `ros2msg` full definition, as rosbag2 stores it in an MCAP schema.
    fn full_definition() -> Result<String, MsgError> {
        type_description::full_definition(Self::TYPE_NAME)
    }
}

/// A ROS 2 service type: the request and response messages.
pub trait RosService: 'static {
    /// Full ROS service type name, `pkg/srv/Type`.
    const TYPE_NAME: &'static str;
    /// Request message.
    type Request: RosMessage;
    /// Response message.
    type Response: RosMessage;

    /// The RIHS01 hash of the service type (what rmw announces on its request and reply
    /// topics).
    fn type_hash() -> Result<String, MsgError> {
        type_description::type_hash(Self::TYPE_NAME)
    }
}
