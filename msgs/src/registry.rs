//! The interface definitions this crate knows, embedded at build time.
//!
//! Standard types come verbatim from the ROS 2 Jazzy interface packages (`std_msg_defs/`),
//! ours from `msg/`. Lookups take full ROS type names (`"sensor_msgs/msg/JointState"`).

/// One embedded `.msg` or `.srv` file.
#[derive(Debug, Clone, Copy)]
pub struct InterfaceFile {
    /// Full ROS type name: `pkg/msg/Type` or `pkg/srv/Type`.
    pub type_name: &'static str,
    /// Path of the file relative to the crate root.
    pub path: &'static str,
    /// File text, verbatim.
    pub text: &'static str,
}

macro_rules! interface {
    ($name:literal, $path:literal) => {
        InterfaceFile {
            type_name: $name,
            path: $path,
            text: include_str!(concat!("../", $path)),
        }
    };
}

/// Every embedded interface file, ours first.
pub static INTERFACES: &[InterfaceFile] = &[
    interface!("hoppy_msgs/msg/Contact", "msg/Contact.msg"),
    interface!("hoppy_msgs/msg/HopSummary", "msg/HopSummary.msg"),
    interface!("hoppy_msgs/msg/MotorVoltage", "msg/MotorVoltage.msg"),
    interface!(
        "builtin_interfaces/msg/Duration",
        "std_msg_defs/builtin_interfaces/msg/Duration.msg"
    ),
    interface!(
        "builtin_interfaces/msg/Time",
        "std_msg_defs/builtin_interfaces/msg/Time.msg"
    ),
    interface!(
        "diagnostic_msgs/msg/DiagnosticArray",
        "std_msg_defs/diagnostic_msgs/msg/DiagnosticArray.msg"
    ),
    interface!(
        "diagnostic_msgs/msg/DiagnosticStatus",
        "std_msg_defs/diagnostic_msgs/msg/DiagnosticStatus.msg"
    ),
    interface!(
        "diagnostic_msgs/msg/KeyValue",
        "std_msg_defs/diagnostic_msgs/msg/KeyValue.msg"
    ),
    interface!(
        "geometry_msgs/msg/Quaternion",
        "std_msg_defs/geometry_msgs/msg/Quaternion.msg"
    ),
    interface!(
        "geometry_msgs/msg/Transform",
        "std_msg_defs/geometry_msgs/msg/Transform.msg"
    ),
    interface!(
        "geometry_msgs/msg/TransformStamped",
        "std_msg_defs/geometry_msgs/msg/TransformStamped.msg"
    ),
    interface!(
        "geometry_msgs/msg/Vector3",
        "std_msg_defs/geometry_msgs/msg/Vector3.msg"
    ),
    interface!(
        "rcl_interfaces/msg/FloatingPointRange",
        "std_msg_defs/rcl_interfaces/msg/FloatingPointRange.msg"
    ),
    interface!(
        "rcl_interfaces/msg/IntegerRange",
        "std_msg_defs/rcl_interfaces/msg/IntegerRange.msg"
    ),
    interface!(
        "rcl_interfaces/msg/ListParametersResult",
        "std_msg_defs/rcl_interfaces/msg/ListParametersResult.msg"
    ),
    interface!(
        "rcl_interfaces/msg/Log",
        "std_msg_defs/rcl_interfaces/msg/Log.msg"
    ),
    interface!(
        "rcl_interfaces/msg/Parameter",
        "std_msg_defs/rcl_interfaces/msg/Parameter.msg"
    ),
    interface!(
        "rcl_interfaces/msg/ParameterDescriptor",
        "std_msg_defs/rcl_interfaces/msg/ParameterDescriptor.msg"
    ),
    interface!(
        "rcl_interfaces/msg/ParameterEvent",
        "std_msg_defs/rcl_interfaces/msg/ParameterEvent.msg"
    ),
    interface!(
        "rcl_interfaces/msg/ParameterType",
        "std_msg_defs/rcl_interfaces/msg/ParameterType.msg"
    ),
    interface!(
        "rcl_interfaces/msg/ParameterValue",
        "std_msg_defs/rcl_interfaces/msg/ParameterValue.msg"
    ),
    interface!(
        "rcl_interfaces/msg/SetParametersResult",
        "std_msg_defs/rcl_interfaces/msg/SetParametersResult.msg"
    ),
    interface!(
        "rcl_interfaces/srv/DescribeParameters",
        "std_msg_defs/rcl_interfaces/srv/DescribeParameters.srv"
    ),
    interface!(
        "rcl_interfaces/srv/GetParameterTypes",
        "std_msg_defs/rcl_interfaces/srv/GetParameterTypes.srv"
    ),
    interface!(
        "rcl_interfaces/srv/GetParameters",
        "std_msg_defs/rcl_interfaces/srv/GetParameters.srv"
    ),
    interface!(
        "rcl_interfaces/srv/ListParameters",
        "std_msg_defs/rcl_interfaces/srv/ListParameters.srv"
    ),
    interface!(
        "rcl_interfaces/srv/SetParameters",
        "std_msg_defs/rcl_interfaces/srv/SetParameters.srv"
    ),
    interface!(
        "rcl_interfaces/srv/SetParametersAtomically",
        "std_msg_defs/rcl_interfaces/srv/SetParametersAtomically.srv"
    ),
    interface!(
        "rmw_dds_common/msg/Gid",
        "std_msg_defs/rmw_dds_common/msg/Gid.msg"
    ),
    interface!(
        "rmw_dds_common/msg/NodeEntitiesInfo",
        "std_msg_defs/rmw_dds_common/msg/NodeEntitiesInfo.msg"
    ),
    interface!(
        "rmw_dds_common/msg/ParticipantEntitiesInfo",
        "std_msg_defs/rmw_dds_common/msg/ParticipantEntitiesInfo.msg"
    ),
    interface!(
        "rosgraph_msgs/msg/Clock",
        "std_msg_defs/rosgraph_msgs/msg/Clock.msg"
    ),
    interface!(
        "sensor_msgs/msg/JointState",
        "std_msg_defs/sensor_msgs/msg/JointState.msg"
    ),
    interface!(
        "service_msgs/msg/ServiceEventInfo",
        "std_msg_defs/service_msgs/msg/ServiceEventInfo.msg"
    ),
    interface!("std_msgs/msg/Bool", "std_msg_defs/std_msgs/msg/Bool.msg"),
    interface!(
        "std_msgs/msg/Float64",
        "std_msg_defs/std_msgs/msg/Float64.msg"
    ),
    interface!(
        "std_msgs/msg/Header",
        "std_msg_defs/std_msgs/msg/Header.msg"
    ),
    interface!(
        "std_msgs/msg/String",
        "std_msg_defs/std_msgs/msg/String.msg"
    ),
    interface!(
        "tf2_msgs/msg/TFMessage",
        "std_msg_defs/tf2_msgs/msg/TFMessage.msg"
    ),
];

/// The embedded file defining `type_name` (`pkg/msg/Type` or `pkg/srv/Type`).
pub fn interface_file(type_name: &str) -> Option<&'static InterfaceFile> {
    INTERFACES.iter().find(|f| f.type_name == type_name)
}
