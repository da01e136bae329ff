//! Shared helpers: the fixture directory, a resolver whose packages `pkg_a`/`pkg_b` have
//! their executables in `tests/data/bin`, and plan options with a private parameter dir.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hoppy_launch::{PlanOptions, Resolver};
use hoppy_test_support::TempDir;

pub fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

pub fn bin() -> PathBuf {
    data().join("bin")
}

pub fn fake_node() -> String {
    bin().join("fake_node").display().to_string()
}

/// A fresh directory under the system temp dir, removed when the returned guard drops.
pub fn scratch(tag: &str) -> TempDir {
    TempDir::new(&format!("launch_{tag}"))
}

pub fn env() -> BTreeMap<String, String> {
    let mut env = BTreeMap::new();
    let sys_path = std::env::var("PATH").unwrap_or_else(|_| "/usr/bin:/bin".into());
    env.insert("PATH".into(), format!("{}:{sys_path}", bin().display()));
    env.insert("HOME".into(), "/tmp".into());
    env
}

pub fn resolver() -> Resolver {
    let mut source_packages = BTreeMap::new();
    source_packages.insert("pkg_a".to_string(), data().join("pkg_a"));
    source_packages.insert("pkg_b".to_string(), data().join("pkg_b"));
    Resolver {
        bin_dirs: vec![bin()],
        source_packages,
        prefixes: Vec::new(),
        share_views: None,
    }
}

pub fn options(params_dir: &Path, args: &[(&str, &str)]) -> PlanOptions {
    PlanOptions {
        arguments: args
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        env: env(),
        params_dir: params_dir.to_path_buf(),
        cwd: data(),
        resolver: resolver(),
        require_executables: true,
        allow_missing_arguments: false,
        env_overrides: BTreeMap::new(),
    }
}

pub fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}
