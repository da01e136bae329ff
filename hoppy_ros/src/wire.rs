//! Adapting `hoppy_msgs` types to ros2-client.

use hoppy_msgs::{MsgError, RosMessage, RosService};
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

/// Announces `T`'s RIHS01 type hash with every endpoint of its DDS type from now on, as
/// Jazzy's rmw does (`typehash=RIHS01_<hex>;` in USER_DATA, REP-2011; RustDDS patch 16): what
/// `ros2 topic info -v` shows and rosbag2 records. A type without a known hash announces none.
pub(crate) fn announce_type_hash<T: RosMessage>() {
    announce(&T::dds_type_name(), T::type_hash());
}

/// The same for a service: rmw announces the service's hash on its request and reply topics.
pub(crate) fn announce_service_hash<S: RosService>() {
    announce(&S::Request::dds_type_name(), S::type_hash());
    announce(&S::Response::dds_type_name(), S::type_hash());
}

/// The hashes of the endpoints that ros2-client creates on its own: the `ros_discovery_info`
/// reader and writer of its Context, and the `/parameter_events` writer of every node. Called
/// before the Context is made, so that they announce them too.
pub(crate) fn announce_graph_hashes() {
    // Keyed by ros2-client's own name for its endpoints' type, so the two cannot differ.
    announce(
        ros2_client::builtin_topics::ros_discovery::TYPE_NAME,
        hoppy_msgs::type_description::type_hash("rmw_dds_common/msg/ParticipantEntitiesInfo"),
    );
    announce_type_hash::<hoppy_msgs::rcl_interfaces::ParameterEvent>();
}

fn announce(dds_type: &str, hash: Result<String, MsgError>) {
    match hash {
        Ok(hash) => rustdds::set_type_user_data(dds_type, format!("typehash={hash};").into_bytes()),
        Err(e) => tracing::debug!(dds_type, error = %e, "no type hash to announce"),
    }
}
