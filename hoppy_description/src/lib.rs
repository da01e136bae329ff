#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod boom;
pub mod chain;
pub mod encoder;
pub mod error;
pub mod fast;
pub mod filter;
pub mod hoppy;
pub mod motor;
pub mod params;
pub mod trig;
pub mod urdf;

pub use chain::{Chain, FrameId, Kinematics, Motion};
pub use encoder::Encoder;
pub use error::DescriptionError;
pub use fast::{FastChain, FastFrames, FastTerms};
pub use filter::{Discretization, FilteredDerivative};
pub use hoppy::{ContactFrame, ContactTerms, HoppyModel, StepTerms, JOINT_NAMES, Q, TOE_LINK};
pub use motor::{HalfPlane, Motor, TorquePolygon};
pub use params::{Actuator, HoppyParams};

/// The packaged URDF (`urdf/hoppy.urdf`), the text every crate and `/robot_description` use.
pub const PACKAGED_URDF: &str = include_str!("../urdf/hoppy.urdf");

/// The packaged parameters (`config/hoppy.yaml`), parsed by [`HoppyParams::packaged`].
pub const PACKAGED_PARAMS: &str = include_str!("../config/hoppy.yaml");

/// Absolute path of the packaged URDF in the source tree this crate was built from.
pub const PACKAGED_URDF_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/hoppy.urdf");

/// Absolute path of the packaged parameters in the source tree this crate was built from.
pub const PACKAGED_PARAMS_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/hoppy.yaml");
