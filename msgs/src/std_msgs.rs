//! `std_msgs`: the header and the scalar wrappers we use.

use crate::builtin_interfaces::Time;

ros_message! {
    /// `std_msgs/msg/Header`: stamp and coordinate frame of a message.
    pub struct Header = "std_msgs/msg/Header" {
        /// Time the data was acquired (or computed).
        pub stamp: Time,
        /// Coordinate frame the data is expressed in.
        pub frame_id: ::std::string::String,
    }
}

ros_message! {
    /// `std_msgs/msg/String`, used for `/robot_description`.
    pub struct String = "std_msgs/msg/String" {
        /// The text.
        pub data: ::std::string::String,
    }
}

ros_message! {
    /// `std_msgs/msg/Float64`, used for `/cmd_speed` (m/s).
    pub struct Float64 = "std_msgs/msg/Float64" {
        /// The value.
        pub data: f64,
    }
}

ros_message! {
    /// `std_msgs/msg/Bool`, used for `/sim/pause` and `/sim/reset`.
    pub struct Bool = "std_msgs/msg/Bool" {
        /// The value.
        pub data: bool,
    }
}

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<::std::string::String>) -> Header {
        Header {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}
