//! `rosgraph_msgs`: the simulated clock.

use crate::builtin_interfaces::Time;

ros_message! {
    /// `rosgraph_msgs/msg/Clock`, published on `/clock` by the simulator.
    pub struct Clock = "rosgraph_msgs/msg/Clock" {
        /// Current simulated time.
        pub clock: Time,
    }
}
