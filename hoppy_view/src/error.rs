//! The one error type of the crate.

/// Errors of the viewer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// A socket or file operation failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The ROS side failed (participant, topic, publisher, subscription).
    #[error("ROS: {0}")]
    Ros(#[from] hoppy_ros::RosError),
    /// A DDS call outside hoppy_ros failed (the parameter client).
    #[error("DDS: {what}: {reason}")]
    Dds {
        /// What was being done.
        what: String,
        /// The library's message.
        reason: String,
    },
    /// The robot model could not be built from the URDF.
    #[error("robot model: {0}")]
    Model(#[from] hoppy_description::DescriptionError),
    /// The bag could not be read.
    #[error("bag {path}: {source}")]
    Bag {
        /// Bag directory.
        path: String,
        /// Cause.
        source: hoppy_bag::Error,
    },
    /// A message could not be encoded or decoded as CDR.
    #[error("CDR of {type_name}: {reason}")]
    Cdr {
        /// ROS type name.
        type_name: String,
        /// What went wrong.
        reason: String,
    },
    /// A setting is out of range.
    #[error("invalid setting `{name}` = {value}: {reason}")]
    BadSetting {
        /// Which setting.
        name: &'static str,
        /// The value given.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A remote parameter set was refused or not answered.
    #[error("setting parameter {name} on {node}: {reason}")]
    Param {
        /// Target node.
        node: String,
        /// Parameter name.
        name: String,
        /// Why it failed.
        reason: String,
    },
}

/// Shorthand.
pub type Result<T, E = ViewError> = std::result::Result<T, E>;

pub(crate) fn io_err(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> ViewError {
    let what = what.into();
    move |source| ViewError::Io { what, source }
}
