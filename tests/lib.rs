//! Cross-crate and interop tests live in `tests/`; this library holds shared test helpers.
#![warn(missing_docs)]
