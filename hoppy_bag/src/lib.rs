//! rosbag2 (MCAP storage) writer and reader.
#![warn(missing_docs)]
