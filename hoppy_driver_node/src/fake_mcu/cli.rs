//! The `hoppy fake-mcu [--link PATH]` behaviour as a library function: the CLI crate and
//! this crate's `hoppy_fake_mcu` binary both call [`run_cli`].

use super::{FakeMcu, Fault};
use crate::DriverError;
use std::io::{BufRead, Write};
use std::path::Path;

/// Opens a fake microcontroller, prints its pty path as the first line of `out`, then
/// executes control lines from `input` until `quit` (or end of input when
/// `exit_on_eof`; otherwise it keeps running until the process is stopped):
///
/// - a [`Fault`] in its text form (`drop 5`, `corrupt 3`, `truncate 2`, `garbage 64`,
///   `corrupt-rx 3`, `delay 30`, `stall 100`, `disconnect 200`, `fault 0x04 100`, `reset`)
///   -> `ok <fault>`
/// - `stats` -> one JSON line of [`McuStats`](super::McuStats)
/// - `path` -> the current pty path
/// - `plant` -> one JSON line of what the plant knows ([`Plant::truth`](super::Plant::truth))
///
/// Bad lines answer `error <reason>` and are otherwise ignored.
///
/// # Errors
/// [`DriverError::Port`] if the pty cannot be opened or `out` cannot be written.
pub fn run_cli(
    link: Option<&Path>,
    input: impl BufRead,
    out: impl Write,
    exit_on_eof: bool,
) -> Result<(), DriverError> {
    let mcu = FakeMcu::open(link)?;
    serve_cli(&mcu, input, out, exit_on_eof)
}

/// [`run_cli`] for a fake microcontroller opened by the caller (e.g. with the simulator as its
/// plant, [`FakeMcu::open_with`]).
///
/// # Errors
/// [`DriverError::Port`] if `out` cannot be written.
pub fn serve_cli(
    mcu: &FakeMcu,
    input: impl BufRead,
    mut out: impl Write,
    exit_on_eof: bool,
) -> Result<(), DriverError> {
    let werr = |e: std::io::Error| DriverError::Port {
        path: "stdout".into(),
        reason: e.to_string(),
    };
    writeln!(out, "{}", mcu.path().display()).map_err(werr)?;
    out.flush().map_err(werr)?;
    for line in input.lines() {
        let Ok(line) = line else { break };
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let reply = match line {
            "quit" => return Ok(()),
            "stats" => serde_json::to_string(&mcu.stats()).unwrap_or_else(|e| format!("error {e}")),
            "path" => mcu.path().display().to_string(),
            "plant" => mcu
                .plant_truth(std::time::Duration::from_secs(1))
                .map_or_else(
                    || "error no answer from the firmware thread".into(),
                    |v| v.to_string(),
                ),
            _ => match line.parse::<Fault>() {
                Ok(f) => {
                    mcu.inject(f);
                    format!("ok {f}")
                }
                Err(e) => format!("error {e}"),
            },
        };
        writeln!(out, "{reply}").map_err(werr)?;
        out.flush().map_err(werr)?;
    }
    if !exit_on_eof {
        loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
    }
    Ok(())
}
