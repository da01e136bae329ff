//! `hoppy_fake_mcu [--link PATH] [--exit-on-eof]`: a fake HOPPY microcontroller on a
//! pseudo-terminal (first stdout line: its path), fault injection by lines on stdin.
//! Same behaviour as `hoppy fake-mcu`.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let mut link = None;
    let mut exit_on_eof = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--link" => link = Some(PathBuf::from(args.next().context("--link needs a path")?)),
            "--exit-on-eof" => exit_on_eof = true,
            "-h" | "--help" => {
                println!("usage: hoppy_fake_mcu [--link PATH] [--exit-on-eof]");
                return Ok(());
            }
            other => bail!("unknown argument {other}"),
        }
    }
    let stdin = std::io::stdin();
    hoppy_driver_node::fake_mcu::run_cli(
        link.as_deref(),
        stdin.lock(),
        std::io::stdout(),
        exit_on_eof,
    )?;
    Ok(())
}
