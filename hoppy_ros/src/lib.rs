//! ROS 2 plumbing shared by every HOPPY node: --ros-args, parameters, clock, QoS, environment.
#![warn(missing_docs)]
