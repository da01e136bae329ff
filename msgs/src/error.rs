//! The one error type of this crate.

/// Everything that can go wrong reading interface definitions or checking messages.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MsgError {
    /// A line of a `.msg`/`.srv` file could not be parsed.
    #[error("line {line}: {reason}: `{text}`")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// The offending line.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An error inside the definition of a named type.
    #[error("in the definition of {name}: {source}")]
    InFile {
        /// The type whose file failed.
        name: String,
        /// The underlying error.
        source: Box<MsgError>,
    },
    /// A type name that is not of the form `pkg/msg/Type`.
    #[error("bad ROS type name `{name}` (expected pkg/msg/Type)")]
    BadTypeName {
        /// The name given.
        name: String,
    },
    /// A type whose definition is not embedded in this crate.
    #[error("no definition embedded for type `{name}`")]
    UnknownType {
        /// The name given.
        name: String,
    },
    /// Definitions nested deeper than any real message (a cycle).
    #[error("definition nesting deeper than {depth} levels")]
    TooDeep {
        /// Depth reached.
        depth: usize,
    },
}
