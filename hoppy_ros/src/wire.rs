//! Adapting `hoppy_msgs` types to ros2-client.

use hoppy_msgs::RosMessage;
use serde::{Deserialize, Serialize};

/// A message wrapped for ros2-client's service API (which needs its `Message` marker trait);
/// serialized exactly like the inner message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: RosMessage> ros2_client::Message for Wire<T> {}

/// The ros2-client message type name of a message.
pub fn message_type_name<T: RosMessage>() -> ros2_client::MessageTypeName {
    ros2_client::MessageTypeName::new(T::package(), T::short_name())
}
