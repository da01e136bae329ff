//! The in-process closed loop that the DDS tests compare against.

use std::path::Path;
use std::process::Command;

/// `hoppy sim --controller hopping --hops N --format FORMAT` (the hopping controller in
/// process, no DDS): the hop table a lockstep run over DDS must reproduce digit for digit.
/// Panics with hoppy's stderr if it fails.
pub fn in_process_hop_table(hoppy: impl AsRef<Path>, hops: u32, format: &str) -> String {
    let hops = hops.to_string();
    crate::stdout_of(
        Command::new(hoppy.as_ref()).args([
            "sim",
            "--controller",
            "hopping",
            "--hops",
            &hops,
            "--format",
            format,
        ]),
        "hoppy sim",
    )
}
