//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while analysing a bag.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// The bag could not be read (not a bag, truncated middle file, ...).
    #[error(transparent)]
    Bag(#[from] hoppy_bag::Error),
    /// The robot model could not be loaded.
    #[error("robot model: {0}")]
    Model(#[from] hoppy_description::DescriptionError),
    /// A topic the analysis needs is absent.
    #[error("the bag has no {topic} topic (type {type_name}); topics present: {present:?}")]
    MissingTopic {
        /// The topic.
        topic: String,
        /// Its expected type.
        type_name: String,
        /// What the bag has.
        present: Vec<String>,
    },
    /// A topic has an unexpected type.
    #[error("topic {topic} has type {found}, expected {expected}")]
    WrongType {
        /// The topic.
        topic: String,
        /// Its type in the bag.
        found: String,
        /// The type the analysis reads.
        expected: String,
    },
    /// A message could not be decoded as CDR of its type.
    #[error("cannot decode message {index} on {topic} ({len} bytes): {reason}")]
    Decode {
        /// The topic.
        topic: String,
        /// The message's position on its topic.
        index: usize,
        /// Its length.
        len: usize,
        /// The decoder's complaint.
        reason: String,
    },
    /// `/joint_states` lacks a joint the analysis needs.
    #[error("/joint_states has no {joint} (names: {names:?})")]
    MissingJoint {
        /// The joint.
        joint: String,
        /// The names present.
        names: Vec<String>,
    },
    /// Writing an output file failed.
    #[error("write {path}: {reason}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

/// This crate's result type.
pub type Result<T, E = AnalysisError> = std::result::Result<T, E>;

pub(crate) fn output_err(path: &std::path::Path) -> impl FnOnce(String) -> AnalysisError + '_ {
    move |reason| AnalysisError::Output {
        path: path.to_owned(),
        reason,
    }
}
