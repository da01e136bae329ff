//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong in the node plumbing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RosError {
    /// A message could not be encoded as CDR.
    #[error("cannot encode a {type_name} as CDR: {reason}")]
    Cdr {
        /// The Rust type.
        type_name: String,
        /// Why.
        reason: String,
    },
    /// The recording tap's socket could not be used, or its stream is corrupt.
    #[error("recording tap {path}: {reason}")]
    Tap {
        /// The socket (or "tap stream").
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// A `--ros-args` flag we do not support (or do not know).
    #[error("unsupported ROS argument `{flag}`: {reason}")]
    UnsupportedArgument {
        /// The flag as given.
        flag: String,
        /// Why it is not supported / what is supported.
        reason: String,
    },
    /// A `--ros-args` flag whose value is malformed or missing.
    #[error("malformed ROS argument `{flag} {value}`: {reason}")]
    MalformedArgument {
        /// The flag.
        flag: String,
        /// Its value (empty when missing).
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameters file could not be read or parsed.
    #[error("parameters file {path}: {reason}")]
    ParamsFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An environment variable has a value we cannot use.
    #[error("environment variable {name}={value:?}: {reason}")]
    BadEnvironment {
        /// Variable name.
        name: String,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A node, topic or namespace name that ROS 2 does not allow.
    #[error("invalid name `{name}`: {reason}")]
    InvalidName {
        /// The name.
        name: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A parameter operation failed (unknown, wrong type, out of range, read-only, rejected).
    #[error("parameter `{name}`: {reason}")]
    Parameter {
        /// Parameter name.
        name: String,
        /// Why.
        reason: String,
    },
    /// The DDS layer failed to create an entity.
    #[error("DDS: cannot create {what}: {reason}")]
    Dds {
        /// What was being created.
        what: String,
        /// The DDS error.
        reason: String,
    },
    /// Publishing a sample failed.
    #[error("publish on {topic}: {reason}")]
    Publish {
        /// Topic name.
        topic: String,
        /// The DDS error.
        reason: String,
    },
    /// Taking a sample failed.
    #[error("take on {topic}: {reason}")]
    Take {
        /// Topic name.
        topic: String,
        /// The DDS error.
        reason: String,
    },
    /// Message definitions (type hash etc.).
    #[error(transparent)]
    Msg(#[from] hoppy_msgs::MsgError),
    /// An operating-system call failed (signals, threads, poll).
    #[error("{what}: {source}")]
    Io {
        /// What was attempted.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// `Result` with [`RosError`].
pub type Result<T, E = RosError> = std::result::Result<T, E>;

/// An error and its causes on one line, as `{:#}` prints them, without repeating a cause
/// that the message before it already ends with: most error types here write their source
/// into their own message (`"{action} {path}: {source}"`) and also return it from
/// `source()`, so `{:#}` alone gives "create x: No such file (os error 2): No such file (os
/// error 2)". Pass an `anyhow::Error` as `e.as_ref()`.
pub fn chain_message(error: &dyn std::error::Error) -> String {
    let mut out = String::new();
    let mut cause = Some(error);
    while let Some(c) = cause {
        cause = c.source();
        let text = c.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn a_cause_the_message_quotes_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let own = RosError::Io {
            what: "open /x".into(),
            source: io,
        };
        let e = Err::<(), _>(own).context("starting the node").unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "starting the node: open /x: No such file: No such file"
        );
        assert_eq!(
            chain_message(e.as_ref()),
            "starting the node: open /x: No such file"
        );
    }

    #[test]
    fn a_cause_quoted_elsewhere_than_at_the_end_is_kept() {
        let e = anyhow::anyhow!("3").context("expected 3 values, got 2");
        assert_eq!(chain_message(e.as_ref()), "expected 3 values, got 2: 3");
    }

    #[test]
    fn distinct_causes_are_all_kept() {
        let e = anyhow::anyhow!("bad value 3")
            .context("parameter `rate`")
            .context("loading parameters");
        assert_eq!(
            chain_message(e.as_ref()),
            "loading parameters: parameter `rate`: bad value 3"
        );
    }
}
