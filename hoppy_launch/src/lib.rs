#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod ast;
pub mod cmdline;
pub mod console;
pub mod error;
pub mod eval;
pub mod packages;
pub mod plan;
pub mod signals;
pub mod subst;
pub mod supervisor;
pub mod value;
pub mod xml;

pub use console::{Capture, Console, Stream, Terminal};
pub use error::{LaunchError, Location, Result};
pub use eval::{parse_argument, plan, PlanOptions};
pub use packages::Resolver;
pub use plan::{OutputMode, Plan, ProcessPlan};
pub use signals::{SignalForwarding, StopHandle};
pub use supervisor::{run, ExitPolicy, ExitState, Outcome, RunOptions, RunReport, StopReason};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Builds the [`Resolver`] for running `file`:
/// - source packages of this repository when `HOPPY_SOURCE_DIR` is set, or when `file` (not
///   an installed package's file) or a binary directory lies inside it, with share views in
///   `<repository>/target/hoppy_launch`;
/// - install prefixes from `AMENT_PREFIX_PATH`, then those around `file` and the binary
///   directories (`<prefix>/share/<pkg>/...`, `<prefix>/lib/<pkg>`);
/// - `bin_dirs` searched first for executables.
pub fn resolver_for(
    file: &Path,
    env: &BTreeMap<String, String>,
    bin_dirs: Vec<PathBuf>,
) -> Resolver {
    // A file of an installed package is run against the install, even if the install tree
    // happens to lie inside a checkout of this repository.
    let installed = packages::install_prefix_of(file).is_some();
    let root = env.get("HOPPY_SOURCE_DIR").map(PathBuf::from).or_else(|| {
        if installed {
            return None;
        }
        file.parent()
            .and_then(packages::find_source_root)
            .or_else(|| bin_dirs.iter().find_map(|d| packages::find_source_root(d)))
    });
    let mut prefixes: Vec<PathBuf> = env
        .get("AMENT_PREFIX_PATH")
        .map(|p| {
            p.split(':')
                .filter(|s| !s.is_empty())
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default();
    prefixes.extend(packages::prefixes_around(file));
    for d in &bin_dirs {
        prefixes.extend(packages::prefixes_around(&d.join("x")));
    }
    let mut seen = std::collections::BTreeSet::new();
    prefixes.retain(|p| seen.insert(p.clone()));
    Resolver {
        bin_dirs,
        source_packages: root
            .as_deref()
            .map(packages::scan_source_packages)
            .unwrap_or_default(),
        prefixes,
        share_views: root.map(|r| r.join("target").join("hoppy_launch").join("share")),
    }
}
