//! Rust types of the hoppy_msgs ROS 2 interface package and the standard ROS 2 messages we use.
#![warn(missing_docs)]
