//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong while loading a robot description or its parameters.
///
/// Every variant names the offending element (link, joint, parameter) and carries the value
/// that was rejected, so the message alone locates the problem.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DescriptionError {
    /// The text is not well-formed XML or not a URDF that `urdf-rs` can read.
    #[error("cannot parse URDF: {message}")]
    UrdfParse {
        /// The parser's message.
        message: String,
    },
    /// Two links or two joints share a name.
    #[error("URDF has two {kind}s named `{name}`")]
    DuplicateName {
        /// `"link"` or `"joint"`.
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A link that is required (by a joint or by the robot model) does not exist.
    #[error("URDF has no link `{link}` (required by {required_by})")]
    MissingLink {
        /// The missing link's name.
        link: String,
        /// Who needs it, e.g. `joint hip_joint (parent)` or `the HOPPY model`.
        required_by: String,
    },
    /// A joint that is required by the robot model does not exist.
    #[error("URDF has no joint `{joint}` (required by {required_by})")]
    MissingJoint {
        /// The missing joint's name.
        joint: String,
        /// Who needs it.
        required_by: String,
    },
    /// A joint type the serial-chain model cannot represent (only revolute, continuous and
    /// fixed are supported), or a joint that must be revolute but is not.
    #[error("joint `{joint}` has type {joint_type}, but {expected}")]
    UnsupportedJointType {
        /// The joint's name.
        joint: String,
        /// Its URDF type, e.g. `prismatic`.
        joint_type: String,
        /// What was expected instead.
        expected: &'static str,
    },
    /// A revolute joint whose axis has zero (or non-finite) length.
    #[error("joint `{joint}` has an axis of length {norm}, which cannot be normalised")]
    BadAxis {
        /// The joint's name.
        joint: String,
        /// The length of the given axis.
        norm: f64,
    },
    /// A link with a negative mass, or a zero mass with a non-zero inertia.
    #[error("link `{link}` has non-positive mass {mass} kg")]
    NonPositiveMass {
        /// The link's name.
        link: String,
        /// The rejected mass, kg.
        mass: f64,
    },
    /// A link with mass whose inertia tensor (about its CoM) is not positive definite.
    #[error(
        "link `{link}` has an inertia tensor that is not positive definite \
         (smallest eigenvalue {min_eigenvalue} kg m^2)"
    )]
    InertiaNotPositiveDefinite {
        /// The link's name.
        link: String,
        /// The smallest eigenvalue of the symmetric tensor, kg m^2.
        min_eigenvalue: f64,
    },
    /// A number in the URDF that is NaN or infinite where a finite value is needed.
    #[error("{element}: {what} is not finite ({value})")]
    NonFinite {
        /// The element, e.g. `link thigh_link`.
        element: String,
        /// Which attribute, e.g. `inertial origin`.
        what: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A link with more than one child joint: the model only handles serial chains.
    #[error("link `{link}` branches into joints {children:?}; only serial chains are supported")]
    BranchingChain {
        /// The link where the chain branches.
        link: String,
        /// Its child joints.
        children: Vec<String>,
    },
    /// A link that is the child of more than one joint.
    #[error("link `{link}` is the child of several joints {parents:?}")]
    MultipleParents {
        /// The link's name.
        link: String,
        /// The joints that claim it as child.
        parents: Vec<String>,
    },
    /// The links do not form one chain from a single root (several roots, or a cycle).
    #[error(
        "URDF links must form one chain from a single root: roots {roots:?}, \
         links not reachable from a root {unreachable:?}"
    )]
    BadRoot {
        /// The links that have no parent joint (empty when every link is in a cycle).
        roots: Vec<String>,
        /// Links that cannot be reached from the root (part of a cycle).
        unreachable: Vec<String>,
    },
    /// The chain has a different number of moving joints than the model expects.
    #[error("URDF chain has {found} moving joints, the model needs {expected}")]
    DofMismatch {
        /// Moving joints the model needs.
        expected: usize,
        /// Moving joints found in the URDF chain.
        found: usize,
    },
    /// A required joint is in the chain but at the wrong position.
    #[error("joint `{found}` is at chain position {index}, where `{expected}` is required")]
    JointOrder {
        /// Position in the chain (0 = nearest the root).
        index: usize,
        /// The joint required there.
        expected: String,
        /// The joint found there.
        found: String,
    },
    /// A frame name that the chain does not contain.
    #[error("unknown frame `{frame}`")]
    UnknownFrame {
        /// The name that was looked up.
        frame: String,
    },
    /// The parameters file is not valid YAML or does not match the expected structure.
    #[error("cannot parse parameters: {message}")]
    ParamsParse {
        /// The parser's message.
        message: String,
    },
    /// A parameter has a value outside its physical range.
    #[error("parameter `{field}` = {value} is invalid: {reason}")]
    InvalidParam {
        /// The parameter's path, e.g. `motor.winding_resistance`.
        field: String,
        /// The rejected value.
        value: f64,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A parameter names a joint that is not in the URDF.
    #[error("parameter `{field}` names joint `{joint}`, which the URDF chain does not have")]
    UnknownJointParam {
        /// The parameter's path, e.g. `spring.joint`.
        field: String,
        /// The joint name given.
        joint: String,
    },
}
