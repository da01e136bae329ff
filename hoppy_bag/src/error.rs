//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while writing or reading a bag.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An I/O operation on a bag file failed.
    #[error("{action} {path}: {source}")]
    Io {
        /// What was being done ("create", "write", "read", ...).
        action: &'static str,
        /// The file or directory involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP library rejected a record or a file.
    #[error("MCAP error in {path}: {source}")]
    Mcap {
        /// The storage file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// The bag directory to create already holds a bag or other files.
    #[error("bag directory {path} already exists and is not empty")]
    AlreadyExists {
        /// The directory.
        path: PathBuf,
    },
    /// The path is not a rosbag2 bag (no metadata.yaml and no .mcap file).
    #[error("{path} is not a rosbag2 bag: {reason}")]
    NotABag {
        /// The path given.
        path: PathBuf,
        /// Why it is not accepted.
        reason: String,
    },
    /// `metadata.yaml` exists but cannot be understood.
    #[error("invalid bag metadata in {path}: {reason}")]
    BadMetadata {
        /// The metadata file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The bag's storage plugin or serialization format is not one this crate reads.
    #[error("unsupported bag {what} {value:?} in {path} (only mcap storage with cdr messages)")]
    Unsupported {
        /// The bag.
        path: PathBuf,
        /// The setting ("storage", "serialization format", "compression mode").
        what: &'static str,
        /// Its value in the bag.
        value: String,
    },
    /// A storage file other than the last one is truncated or damaged.
    #[error(
        "bag file {path} is truncated or damaged at byte {offset} of {size} \
         ({messages} messages read before): {reason}"
    )]
    Truncated {
        /// The storage file.
        path: PathBuf,
        /// The byte offset where reading stopped (0 if unknown).
        offset: u64,
        /// The file's size in bytes.
        size: u64,
        /// How many messages of that file were readable.
        messages: u64,
        /// The reader's complaint.
        reason: String,
    },
    /// A topic name that the bag (or writer) does not know.
    #[error("unknown topic {topic:?} (known: {known:?})")]
    UnknownTopic {
        /// The topic asked for.
        topic: String,
        /// The topics that exist.
        known: Vec<String>,
    },
    /// A topic was added twice with different types or definitions.
    #[error("topic {topic:?} already added with type {existing:?}, not {requested:?}")]
    TopicConflict {
        /// The topic.
        topic: String,
        /// Its existing type name.
        existing: String,
        /// The type name given now.
        requested: String,
    },
    /// A topic description is invalid (empty name or type, bad type name).
    #[error("invalid topic {topic:?}: {reason}")]
    InvalidTopic {
        /// The topic.
        topic: String,
        /// What is wrong.
        reason: String,
    },
    /// A CDR message is too short to hold the 4-byte encapsulation header.
    #[error(
        "message on {topic:?} has {len} bytes; CDR needs at least the 4-byte encapsulation header"
    )]
    BadMessage {
        /// The topic.
        topic: String,
        /// The message length.
        len: usize,
    },
    /// A writer option is out of range.
    #[error("invalid writer option {option}: {reason}")]
    InvalidOption {
        /// The option's name.
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An earlier error left the writer in an unknown state; it refuses further writes.
    #[error("the bag writer failed earlier ({first_error}); it accepts no further writes")]
    WriterFailed {
        /// The first error's message.
        first_error: String,
    },
    /// The writer was already finished.
    #[error("the bag writer is already finished")]
    Finished,
}

/// This crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn io_err(
    action: &'static str,
    path: impl Into<PathBuf>,
) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.into();
    move |source| Error::Io {
        action,
        path,
        source,
    }
}
