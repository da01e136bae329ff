//! `tf2_msgs`: the `/tf` and `/tf_static` message.

use crate::geometry_msgs::TransformStamped;

ros_message! {
    /// `tf2_msgs/msg/TFMessage`.
    pub struct TFMessage = "tf2_msgs/msg/TFMessage" {
        /// The transforms.
        pub transforms: Vec<TransformStamped>,
    }
}
