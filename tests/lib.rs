//! Cross-crate and interop tests: the independent peers in `python/` (pytest), run by
//! `scripts/test`. This crate has no code of its own; the Rust integration tests' shared
//! helpers are in `hoppy_test_support` (`test_support/`).
#![warn(missing_docs)]
