//! Physics simulator of HOPPY (hybrid flight/impact/stance dynamics) and its ROS 2 node.
#![warn(missing_docs)]
