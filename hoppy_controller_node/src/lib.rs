//! HOPPY hopping controllers and the ROS 2 controller node.
#![warn(missing_docs)]
