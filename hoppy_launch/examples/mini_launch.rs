//! The smallest launcher on top of `hoppy_launch`: `mini_launch FILE [name:=value ...]`.
//!
//! Plans the file (executables from `HOPPY_BIN_DIR` and `PATH`), forwards SIGINT/SIGTERM to
//! the processes, and exits 0 if none failed, 1 otherwise. `hoppy launch` does the same with
//! the project's file names, dry runs and argument listing; the tests use this example to
//! send real signals to a launcher process.

use std::path::PathBuf;
use std::process::ExitCode;

use hoppy_launch::{
    plan, resolver_for, run, PlanOptions, RunOptions, SignalForwarding, StopHandle,
};

fn main() -> ExitCode {
    match main_inner() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("mini_launch: {e}");
            ExitCode::from(2)
        }
    }
}

fn main_inner() -> Result<bool, Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let file = PathBuf::from(
        args.next()
            .ok_or("usage: mini_launch FILE [name:=value ...]")?,
    );
    let arguments = args
        .map(|a| hoppy_launch::parse_argument(&a).ok_or(format!("bad argument {a}")))
        .collect::<Result<Vec<_>, _>>()?;
    let env = hoppy_launch::supervisor::current_env();
    let bin_dirs = env
        .get("HOPPY_BIN_DIR")
        .map(PathBuf::from)
        .into_iter()
        .collect();
    let opts = PlanOptions {
        arguments,
        resolver: resolver_for(&file, &env, bin_dirs),
        env,
        params_dir: std::env::temp_dir().join(format!("mini-launch-{}", std::process::id())),
        cwd: std::env::current_dir()?,
        require_executables: true,
        ..PlanOptions::default()
    };
    let plan = plan(&file, &opts)?;
    let stop = StopHandle::new();
    let _signals = SignalForwarding::install(&stop)?;
    let report = run(
        &plan,
        &RunOptions {
            stop,
            ..RunOptions::default()
        },
    )?;
    if !report.success() {
        eprintln!("mini_launch: {}", report.reason);
    }
    Ok(report.success())
}
