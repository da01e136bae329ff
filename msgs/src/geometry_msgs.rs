//! `geometry_msgs`: the transform types `/tf` needs.

use crate::std_msgs::Header;

ros_message! {
    /// `geometry_msgs/msg/Vector3`.
    pub struct Vector3 = "geometry_msgs/msg/Vector3" {
        /// x
        pub x: f64,
        /// y
        pub y: f64,
        /// z
        pub z: f64,
    }
}

ros_message! {
    manual_default;
    /// `geometry_msgs/msg/Quaternion`; `Default` is the identity (`w = 1`) like in ROS.
    pub struct Quaternion = "geometry_msgs/msg/Quaternion" {
        /// x
        pub x: f64,
        /// y
        pub y: f64,
        /// z
        pub z: f64,
        /// w
        pub w: f64,
    }
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

ros_message! {
    /// `geometry_msgs/msg/Transform`.
    pub struct Transform = "geometry_msgs/msg/Transform" {
        /// Translation (m).
        pub translation: Vector3,
        /// Rotation.
        pub rotation: Quaternion,
    }
}

ros_message! {
    /// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
    pub struct TransformStamped = "geometry_msgs/msg/TransformStamped" {
        /// Stamp and parent frame.
        pub header: Header,
        /// Child frame.
        pub child_frame_id: String,
        /// The transform.
        pub transform: Transform,
    }
}
