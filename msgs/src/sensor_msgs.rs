//! `sensor_msgs`: joint states.

use crate::std_msgs::Header;

ros_message! {
    /// `sensor_msgs/msg/JointState`, published on `/joint_states` (rad, rad/s, N m).
    /// `position`, `velocity` and `effort` are each either empty or as long as `name`.
    pub struct JointState = "sensor_msgs/msg/JointState" {
        /// Stamp of the sample.
        pub header: Header,
        /// Joint names.
        pub name: Vec<String>,
        /// Joint positions (rad or m).
        pub position: Vec<f64>,
        /// Joint velocities (rad/s or m/s).
        pub velocity: Vec<f64>,
        /// Joint efforts (N m or N).
        pub effort: Vec<f64>,
    }
}
