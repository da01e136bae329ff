//! The one error type of this crate.

use std::fmt;
use std::path::PathBuf;

/// Where in a launch file something was written: the file and the 1-based line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The launch file.
    pub file: PathBuf,
    /// 1-based line number (0 when unknown).
    pub line: u32,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}", self.file.display())
        } else {
            write!(f, "{}:{}", self.file.display(), self.line)
        }
    }
}

/// Everything that can go wrong while reading, evaluating or running a launch file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LaunchError {
    /// A file could not be read, written or created.
    #[error("{action} {path}: {source}")]
    Io {
        /// What was being done ("read", "write", "create directory", ...).
        action: &'static str,
        /// The file or directory involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not well-formed XML.
    #[error("{at}: not well-formed XML: {message}")]
    Xml {
        /// Where the XML parser stopped.
        at: Location,
        /// The XML parser's message.
        message: String,
    },
    /// An element that ROS 2 launch XML does not have (or not at this place).
    #[error("{at}: unknown element <{element}> inside <{parent}>")]
    UnknownElement {
        /// Where the element starts.
        at: Location,
        /// The element's tag.
        element: String,
        /// The enclosing element's tag.
        parent: String,
    },
    /// An attribute that the element does not have.
    #[error("{at}: unknown attribute `{attribute}` on <{element}> (allowed: {allowed})")]
    UnknownAttribute {
        /// Where the element starts.
        at: Location,
        /// The element's tag.
        element: String,
        /// The attribute's name.
        attribute: String,
        /// The attributes the element accepts, comma separated.
        allowed: String,
    },
    /// A required attribute is missing.
    #[error("{at}: <{element}> needs the attribute `{attribute}`")]
    MissingAttribute {
        /// Where the element starts.
        at: Location,
        /// The element's tag.
        element: String,
        /// The missing attribute.
        attribute: String,
    },
    /// An element or attribute that ROS 2 launch has but this launcher does not implement.
    #[error("{at}: {what} is not supported by hoppy launch: {reason}")]
    Unsupported {
        /// Where it was written.
        at: Location,
        /// The element, attribute or substitution (e.g. `<timer>`, `$(eval)`).
        what: String,
        /// Why, or what to use instead.
        reason: String,
    },
    /// An attribute value or element content is malformed.
    #[error("{at}: invalid {what}: {reason}")]
    Invalid {
        /// Where it was written.
        at: Location,
        /// What was invalid (e.g. "substitution `$(var speed`", "value of `scoped`").
        what: String,
        /// Why.
        reason: String,
    },
    /// A substitution could not be performed (unknown variable, missing environment variable...).
    #[error("{at}: {message}")]
    Substitution {
        /// Where the substitution was written.
        at: Location,
        /// What failed.
        message: String,
    },
    /// A launch argument without default was not given.
    #[error("{at}: required launch argument `{name}` was not provided ({description}); pass {name}:=VALUE")]
    MissingArgument {
        /// Where the argument is declared.
        at: Location,
        /// The argument.
        name: String,
        /// Its description.
        description: String,
    },
    /// A launch argument has a value outside its `<choice>` list.
    #[error("{at}: argument `{name}` has value `{value}`, valid: {choices}")]
    InvalidChoice {
        /// Where the argument is declared.
        at: Location,
        /// The argument.
        name: String,
        /// The value given.
        value: String,
        /// The valid values, comma separated.
        choices: String,
    },
    /// An `if`/`unless` expression did not evaluate to true/false/1/0.
    #[error("{at}: condition `{expression}` evaluated to `{value}`, expected true, false, 1 or 0")]
    Condition {
        /// Where the condition was written.
        at: Location,
        /// The expression as written.
        expression: String,
        /// What it evaluated to.
        value: String,
    },
    /// A package named by `pkg=`, `$(find-pkg-share)` or `$(exec-in-pkg)` is unknown.
    #[error("{at}: package `{package}` not found (searched: {searched})")]
    PackageNotFound {
        /// Where it was referenced.
        at: Location,
        /// The package.
        package: String,
        /// The places looked at.
        searched: String,
    },
    /// A node's or an executable's program was not found.
    #[error(
        "{at}: executable `{executable}` of package `{package}` not found (searched: {searched})"
    )]
    ExecutableNotFound {
        /// Where it was referenced.
        at: Location,
        /// The package.
        package: String,
        /// The executable.
        executable: String,
        /// The places looked at.
        searched: String,
    },
    /// An `<include>` (directly or indirectly) includes itself.
    #[error("{at}: include cycle: {file} is already being included")]
    IncludeCycle {
        /// Where the include is.
        at: Location,
        /// The file included again.
        file: PathBuf,
    },
    /// A process could not be started.
    #[error("cannot start {label} ({program}): {source}")]
    Spawn {
        /// The process label (`name-N`).
        label: String,
        /// The program.
        program: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Installing the signal handlers failed.
    #[error("cannot install signal handlers: {source}")]
    Signals {
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// This crate's result type.
pub type Result<T, E = LaunchError> = std::result::Result<T, E>;
