//! Serial protocol to HOPPY's microcontroller and the ROS 2 hardware driver node.
#![warn(missing_docs)]
