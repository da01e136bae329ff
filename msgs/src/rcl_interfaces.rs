//! `rcl_interfaces`: `/rosout` log records, parameters, parameter events and the parameter
//! services (`ros2 param`).

use crate::builtin_interfaces::Time;
use crate::RosService;

ros_message! {
    /// `rcl_interfaces/msg/Log`, published on `/rosout`.
    pub struct Log = "rcl_interfaces/msg/Log" {
        /// When the record was made.
        pub stamp: Time,
        /// Severity, one of the level constants.
        pub level: u8,
        /// Logger name (the node's name, dots for sub-loggers).
        pub name: String,
        /// Message text.
        pub msg: String,
        /// Source file.
        pub file: String,
        /// Function (or module path).
        pub function: String,
        /// Source line.
        pub line: u32,
    }
    consts {
        /// Debug level.
        DEBUG: u8 = 10;
        /// Info level.
        INFO: u8 = 20;
        /// Warning level.
        WARN: u8 = 30;
        /// Error level.
        ERROR: u8 = 40;
        /// Fatal level.
        FATAL: u8 = 50;
    }
}

ros_message! {
    /// `rcl_interfaces/msg/ParameterType`: only constants (rosidl gives the empty structure a
    /// placeholder member).
    pub struct ParameterType = "rcl_interfaces/msg/ParameterType" {
        /// The placeholder member rosidl adds to empty structures.
        pub structure_needs_at_least_one_member: u8,
    }
    consts {
        /// Not set.
        PARAMETER_NOT_SET: u8 = 0;
        /// `bool`.
        PARAMETER_BOOL: u8 = 1;
        /// `int64`.
        PARAMETER_INTEGER: u8 = 2;
        /// `float64`.
        PARAMETER_DOUBLE: u8 = 3;
        /// `string`.
        PARAMETER_STRING: u8 = 4;
        /// `byte[]`.
        PARAMETER_BYTE_ARRAY: u8 = 5;
        /// `bool[]`.
        PARAMETER_BOOL_ARRAY: u8 = 6;
        /// `int64[]`.
        PARAMETER_INTEGER_ARRAY: u8 = 7;
        /// `float64[]`.
        PARAMETER_DOUBLE_ARRAY: u8 = 8;
        /// `string[]`.
        PARAMETER_STRING_ARRAY: u8 = 9;
    }
}

ros_message! {
    /// `rcl_interfaces/msg/ParameterValue`: a variant; `type` says which field is valid.
    pub struct ParameterValue = "rcl_interfaces/msg/ParameterValue" {
        /// A `ParameterType::PARAMETER_*` constant.
        pub r#type: u8,
        /// Boolean value.
        pub bool_value: bool,
        /// Integer value.
        pub integer_value: i64,
        /// Double value.
        pub double_value: f64,
        /// String value.
        pub string_value: String,
        /// Byte array value.
        pub byte_array_value: Vec<u8> as byte,
        /// Boolean array value.
        pub bool_array_value: Vec<bool>,
        /// Integer array value.
        pub integer_array_value: Vec<i64>,
        /// Double array value.
        pub double_array_value: Vec<f64>,
        /// String array value.
        pub string_array_value: Vec<String>,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/Parameter`: a name and a value.
    pub struct Parameter = "rcl_interfaces/msg/Parameter" {
        /// Parameter name.
        pub name: String,
        /// Parameter value.
        pub value: ParameterValue,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/FloatingPointRange`: inclusive range, `step` 0 for continuous.
    pub struct FloatingPointRange = "rcl_interfaces/msg/FloatingPointRange" {
        /// Lower bound.
        pub from_value: f64,
        /// Upper bound.
        pub to_value: f64,
        /// Step (0: any value).
        pub step: f64,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/IntegerRange`: inclusive range, `step` 0 for any value.
    pub struct IntegerRange = "rcl_interfaces/msg/IntegerRange" {
        /// Lower bound.
        pub from_value: i64,
        /// Upper bound.
        pub to_value: i64,
        /// Step (0: any value).
        pub step: u64,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/ParameterDescriptor`.
    pub struct ParameterDescriptor = "rcl_interfaces/msg/ParameterDescriptor" {
        /// Parameter name.
        pub name: String,
        /// A `ParameterType::PARAMETER_*` constant.
        pub r#type: u8,
        /// Description.
        pub description: String,
        /// Constraints in words.
        pub additional_constraints: String,
        /// Whether the value can only be set at start-up.
        pub read_only: bool,
        /// Whether the type may change.
        pub dynamic_typing: bool,
        /// At most one floating point range.
        pub floating_point_range: Vec<FloatingPointRange> as bounded 1,
        /// At most one integer range.
        pub integer_range: Vec<IntegerRange> as bounded 1,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/SetParametersResult`.
    pub struct SetParametersResult = "rcl_interfaces/msg/SetParametersResult" {
        /// Whether the set succeeded.
        pub successful: bool,
        /// Why not, if it did not.
        pub reason: String,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/ListParametersResult`.
    pub struct ListParametersResult = "rcl_interfaces/msg/ListParametersResult" {
        /// Parameter names.
        pub names: Vec<String>,
        /// Their prefixes.
        pub prefixes: Vec<String>,
    }
}

ros_message! {
    /// `rcl_interfaces/msg/ParameterEvent`, published on `/parameter_events`.
    pub struct ParameterEvent = "rcl_interfaces/msg/ParameterEvent" {
        /// When the change happened.
        pub stamp: Time,
        /// Fully qualified node name.
        pub node: String,
        /// Newly declared parameters.
        pub new_parameters: Vec<Parameter>,
        /// Changed parameters.
        pub changed_parameters: Vec<Parameter>,
        /// Undeclared parameters.
        pub deleted_parameters: Vec<Parameter>,
    }
}

macro_rules! ros_service {
    (
        $(#[$meta:meta])*
        $service:ident = $ros:literal;
        $(#[$rqmeta:meta])* $request:ident = $rqros:literal { $($rq:tt)* }
        $(+ consts { $($rqc:tt)* })?
        $(#[$rsmeta:meta])* $response:ident = $rsros:literal { $($rs:tt)* }
    ) => {
        ros_message! {
            $(#[$rqmeta])*
            pub struct $request = $rqros { $($rq)* }
            $(consts { $($rqc)* })?
        }
        ros_message! {
            $(#[$rsmeta])*
            pub struct $response = $rsros { $($rs)* }
        }
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub struct $service;
        impl RosService for $service {
            const TYPE_NAME: &'static str = $ros;
            type Request = $request;
            type Response = $response;
        }
    };
}

ros_service! {
    /// `rcl_interfaces/srv/ListParameters`.
    ListParameters = "rcl_interfaces/srv/ListParameters";
    /// Request of [`ListParameters`].
    ListParametersRequest = "rcl_interfaces/srv/ListParameters_Request" {
        /// Prefixes to list (empty: all).
        pub prefixes: Vec<String>,
        /// Depth below the prefixes (0: recursive).
        pub depth: u64,
    }
    + consts {
        /// Any depth.
        DEPTH_RECURSIVE: u64 = 0;
    }
    /// Response of [`ListParameters`].
    ListParametersResponse = "rcl_interfaces/srv/ListParameters_Response" {
        /// Names and prefixes.
        pub result: ListParametersResult,
    }
}

ros_service! {
    /// `rcl_interfaces/srv/GetParameters`.
    GetParameters = "rcl_interfaces/srv/GetParameters";
    /// Request of [`GetParameters`].
    GetParametersRequest = "rcl_interfaces/srv/GetParameters_Request" {
        /// Names to get.
        pub names: Vec<String>,
    }
    /// Response of [`GetParameters`].
    GetParametersResponse = "rcl_interfaces/srv/GetParameters_Response" {
        /// Values, in request order (`PARAMETER_NOT_SET` for unknown names).
        pub values: Vec<ParameterValue>,
    }
}

ros_service! {
    /// `rcl_interfaces/srv/SetParameters`.
    SetParameters = "rcl_interfaces/srv/SetParameters";
    /// Request of [`SetParameters`].
    SetParametersRequest = "rcl_interfaces/srv/SetParameters_Request" {
        /// Parameters to set, each on its own.
        pub parameters: Vec<Parameter>,
    }
    /// Response of [`SetParameters`].
    SetParametersResponse = "rcl_interfaces/srv/SetParameters_Response" {
        /// One result per parameter.
        pub results: Vec<SetParametersResult>,
    }
}

ros_service! {
    /// `rcl_interfaces/srv/SetParametersAtomically`.
    SetParametersAtomically = "rcl_interfaces/srv/SetParametersAtomically";
    /// Request of [`SetParametersAtomically`].
    SetParametersAtomicallyRequest = "rcl_interfaces/srv/SetParametersAtomically_Request" {
        /// Parameters to set, all or none.
        pub parameters: Vec<Parameter>,
    }
    /// Response of [`SetParametersAtomically`].
    SetParametersAtomicallyResponse = "rcl_interfaces/srv/SetParametersAtomically_Response" {
        /// One result for all.
        pub result: SetParametersResult,
    }
}

ros_service! {
    /// `rcl_interfaces/srv/DescribeParameters`.
    DescribeParameters = "rcl_interfaces/srv/DescribeParameters";
    /// Request of [`DescribeParameters`].
    DescribeParametersRequest = "rcl_interfaces/srv/DescribeParameters_Request" {
        /// Names to describe.
        pub names: Vec<String>,
    }
    /// Response of [`DescribeParameters`].
    DescribeParametersResponse = "rcl_interfaces/srv/DescribeParameters_Response" {
        /// Descriptors, in request order.
        pub descriptors: Vec<ParameterDescriptor>,
    }
}

ros_service! {
    /// `rcl_interfaces/srv/GetParameterTypes`.
    GetParameterTypes = "rcl_interfaces/srv/GetParameterTypes";
    /// Request of [`GetParameterTypes`].
    GetParameterTypesRequest = "rcl_interfaces/srv/GetParameterTypes_Request" {
        /// Names to look up.
        pub names: Vec<String>,
    }
    /// Response of [`GetParameterTypes`].
    GetParameterTypesResponse = "rcl_interfaces/srv/GetParameterTypes_Response" {
        /// `PARAMETER_*` type per name.
        pub types: Vec<u8>,
    }
}
