//! The HOPPY robot description (URDF) and the one kinematic/dynamic model built from it.
#![warn(missing_docs)]
