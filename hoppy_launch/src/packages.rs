//! Where packages and executables are: `$(find-pkg-share)`, `$(find-pkg-prefix)`,
//! `$(exec-in-pkg)` and `<node pkg exec>`.
//!
//! Two layouts are understood, looked up in this order:
//! 1. **Source tree** (this repository): a package is a top-level directory with a
//!    `package.xml`; its share directory is that directory, so
//!    `$(find-pkg-share hoppy_description)/urdf/hoppy.urdf` is `hoppy_description/urdf/hoppy.urdf`
//!    here and `share/hoppy_description/urdf/hoppy.urdf` after `colcon build`.
//! 2. **Install prefixes** (`AMENT_PREFIX_PATH`, as `colcon build` / ROS set it): the share
//!    directory is `<prefix>/share/<pkg>` (it has a `package.xml`), executables are
//!    `<prefix>/lib/<pkg>/<exec>`.
//!
//! In the source tree, a package whose `Cargo.toml` lists `[package.metadata.ros]
//! install_to_share = [...]` (what `cargo ament-build` copies to `share/<pkg>`) gets a *share
//! view*: a directory of symlinks laid out as the install would be (`package.xml` and one link
//! per entry, named by its last component), so `$(find-pkg-share hoppy_description)/launch/...`
//! finds `launch/` of the repository root (`install_to_share = ["../launch"]`) exactly as it
//! finds `share/hoppy_description/launch/` after `colcon build`. Views live in
//! `<repository>/target/hoppy_launch/share/<pkg>`.
//!
//! Executables are first looked for in the binary directories (`HOPPY_BIN_DIR`, or the
//! directory of the running `hoppy`, e.g. `target/release`), then in the install prefixes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{LaunchError, Location, Result};

/// Finds packages and executables.
#[derive(Debug, Clone, Default)]
pub struct Resolver {
    /// Directories searched first for executables (by file name).
    pub bin_dirs: Vec<PathBuf>,
    /// Source packages: name -> directory.
    pub source_packages: BTreeMap<String, PathBuf>,
    /// Install prefixes, in priority order.
    pub prefixes: Vec<PathBuf>,
    /// Where share views of source packages are made (`None`: a source package's share
    /// directory is its own directory).
    pub share_views: Option<PathBuf>,
}

/// The `install_to_share` entries of a `Cargo.toml` (`[package.metadata.ros]`), read with a
/// small line-based reader that understands the array on one or several lines.
pub fn install_to_share(cargo_toml: &str) -> Vec<String> {
    let mut in_table = false;
    let mut collecting = false;
    let mut text = String::new();
    for line in cargo_toml.lines() {
        let t = line.split('#').next().unwrap_or("").trim();
        if t.starts_with('[') && !collecting {
            in_table = t == "[package.metadata.ros]";
            continue;
        }
        if !in_table {
            continue;
        }
        if !collecting {
            if let Some(rest) = t.strip_prefix("install_to_share") {
                if let Some(v) = rest.trim_start().strip_prefix('=') {
                    collecting = true;
                    text.push_str(v);
                }
            }
        } else {
            text.push_str(t);
        }
        if collecting && text.contains(']') {
            break;
        }
    }
    let mut out = Vec::new();
    let mut rest = text.as_str();
    while let Some(start) = rest.find('"') {
        let after = &rest[start + 1..];
        let Some(end) = after.find('"') else { break };
        out.push(after[..end].to_string());
        rest = &after[end + 1..];
    }
    out
}

/// Makes (or refreshes) the share view of a source package in `views/<pkg>`: a symlink to
/// its `package.xml` and one per `install_to_share` entry.
fn make_share_view(views: &Path, package: &str, dir: &Path) -> std::io::Result<PathBuf> {
    let view = views.join(package);
    std::fs::create_dir_all(&view)?;
    let mut links = vec![("package.xml".to_string(), dir.join("package.xml"))];
    if let Ok(cargo) = std::fs::read_to_string(dir.join("Cargo.toml")) {
        for entry in install_to_share(&cargo) {
            let target = dir.join(&entry);
            if let Some(name) = target.file_name() {
                links.push((name.to_string_lossy().into_owned(), target.clone()));
            }
        }
    }
    for (name, target) in links {
        let target = std::fs::canonicalize(&target).unwrap_or(target);
        let link = view.join(&name);
        if std::fs::read_link(&link).is_ok_and(|t| t == target) {
            continue;
        }
        // Replace atomically: a concurrent launcher never sees the link missing.
        let tmp = view.join(format!(".{name}.{}", std::process::id()));
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&target, &tmp)?;
        std::fs::rename(&tmp, &link)?;
    }
    Ok(view)
}

/// The `<name>` of a `package.xml`.
pub fn package_xml_name(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    let name = doc
        .root_element()
        .children()
        .find(|n| n.has_tag_name("name"))?
        .text()?
        .trim()
        .to_string();
    (!name.is_empty()).then_some(name)
}

/// The source packages of a repository root: its direct subdirectories with a `package.xml`.
pub fn scan_source_packages(root: &Path) -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(root) else {
        return out;
    };
    let mut dirs: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    dirs.sort();
    for dir in dirs {
        if let Some(name) = package_xml_name(&dir.join("package.xml")) {
            out.entry(name).or_insert(dir);
        }
    }
    out
}

/// Walks up from `start` to the first directory that looks like this repository's root
/// (a `Cargo.toml` with a `[workspace]` and a `launch/` directory).
pub fn find_source_root(start: &Path) -> Option<PathBuf> {
    let mut dir = Some(start);
    while let Some(d) = dir {
        let cargo = d.join("Cargo.toml");
        if d.join("launch").is_dir()
            && std::fs::read_to_string(&cargo).is_ok_and(|t| t.contains("[workspace]"))
        {
            return Some(d.to_path_buf());
        }
        dir = d.parent();
    }
    None
}

/// The install prefix of a file inside an installed package (`<prefix>/share/<pkg>/...` with
/// a `package.xml` in `<prefix>/share/<pkg>`).
pub fn install_prefix_of(file: &Path) -> Option<PathBuf> {
    let mut dir = file.parent();
    while let Some(d) = dir {
        let parent = d.parent()?;
        if parent.file_name().is_some_and(|n| n == "share") && d.join("package.xml").is_file() {
            return parent.parent().map(Path::to_path_buf);
        }
        dir = Some(parent);
    }
    None
}

/// Prefixes implied by a file inside an install tree: for `<prefix>/share/<pkg>/...` or
/// `<prefix>/lib/<pkg>/...` that is `<prefix>`, plus its siblings (colcon's default isolated
/// layout `install/<pkg>/`).
pub fn prefixes_around(file: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut dir = file.parent();
    while let Some(d) = dir {
        if d.file_name().is_some_and(|n| n == "share" || n == "lib") {
            if let Some(prefix) = d.parent() {
                out.push(prefix.to_path_buf());
                if let Some(install) = prefix.parent() {
                    if let Ok(entries) = std::fs::read_dir(install) {
                        let mut sib: Vec<PathBuf> = entries
                            .filter_map(|e| e.ok())
                            .map(|e| e.path())
                            .filter(|p| p.join("share").is_dir() && p != prefix)
                            .collect();
                        sib.sort();
                        out.extend(sib);
                    }
                }
            }
            break;
        }
        dir = d.parent();
    }
    out
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

fn list(paths: &[PathBuf]) -> String {
    if paths.is_empty() {
        return "nowhere: no source tree, no install prefix".into();
    }
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Resolver {
    /// The share directory of `package`.
    pub fn package_share(&self, package: &str, at: &Location) -> Result<PathBuf> {
        if let Some(dir) = self.source_packages.get(package) {
            let Some(views) = &self.share_views else {
                return Ok(dir.clone());
            };
            return make_share_view(views, package, dir).map_err(|source| LaunchError::Io {
                action: "make the share view of a source package in",
                path: views.join(package),
                source,
            });
        }
        let mut searched = Vec::new();
        for prefix in &self.prefixes {
            let share = prefix.join("share").join(package);
            if share.join("package.xml").is_file() {
                return Ok(share);
            }
            searched.push(share);
        }
        Err(self.not_found(package, at, searched))
    }

    /// The install prefix of `package` (only in install trees).
    pub fn package_prefix(&self, package: &str, at: &Location) -> Result<PathBuf> {
        let mut searched = Vec::new();
        for prefix in &self.prefixes {
            let share = prefix.join("share").join(package);
            if share.join("package.xml").is_file() {
                return Ok(prefix.clone());
            }
            searched.push(share);
        }
        if self.source_packages.contains_key(package) {
            return Err(LaunchError::Substitution {
                at: at.clone(),
                message: format!(
                    "package `{package}` is a source package here: it has no install prefix \
                     (use $(find-pkg-share {package}), or run from a colcon install)"
                ),
            });
        }
        Err(self.not_found(package, at, searched))
    }

    /// True if `package` is known (source tree or install prefix).
    pub fn has_package(&self, package: &str) -> bool {
        self.source_packages.contains_key(package)
            || self
                .prefixes
                .iter()
                .any(|p| p.join("share").join(package).join("package.xml").is_file())
    }

    fn not_found(&self, package: &str, at: &Location, mut searched: Vec<PathBuf>) -> LaunchError {
        let mut s = String::new();
        if !self.source_packages.is_empty() {
            s.push_str(&format!(
                "source packages [{}]",
                self.source_packages
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        searched.retain(|p| !p.as_os_str().is_empty());
        if !searched.is_empty() {
            if !s.is_empty() {
                s.push_str("; ");
            }
            s.push_str(&list(&searched));
        }
        if s.is_empty() {
            s = list(&[]);
        }
        LaunchError::PackageNotFound {
            at: at.clone(),
            package: package.to_string(),
            searched: s,
        }
    }

    /// The program of `<node pkg exec>` / `$(exec-in-pkg exec pkg)`. A `None` package means
    /// `exec` is a path or a name on `PATH` (given in `path_env`).
    ///
    /// With `must_exist == false` (dry runs) a missing program is not an error: the first
    /// candidate path is returned and the flag says it does not exist.
    pub fn executable(
        &self,
        package: Option<&str>,
        exec: &str,
        path_env: Option<&str>,
        at: &Location,
        must_exist: bool,
    ) -> Result<(PathBuf, bool)> {
        let mut candidates = Vec::new();
        match package {
            Some(pkg) => {
                if !self.has_package(pkg) {
                    if !must_exist {
                        let guess = self.bin_dirs.first().map(|d| d.join(exec));
                        return Ok((guess.unwrap_or_else(|| PathBuf::from(exec)), false));
                    }
                    return Err(self.not_found(pkg, at, Vec::new()));
                }
                candidates.extend(self.bin_dirs.iter().map(|d| d.join(exec)));
                candidates.extend(
                    self.prefixes
                        .iter()
                        .map(|p| p.join("lib").join(pkg).join(exec)),
                );
            }
            None if exec.contains('/') => candidates.push(PathBuf::from(exec)),
            None => {
                candidates.extend(
                    path_env
                        .unwrap_or("")
                        .split(':')
                        .map(|d| Path::new(d).join(exec)),
                );
            }
        }
        if let Some(found) = candidates.iter().find(|c| is_executable(c)) {
            return Ok((found.clone(), true));
        }
        if !must_exist {
            let first = candidates
                .first()
                .cloned()
                .unwrap_or_else(|| PathBuf::from(exec));
            return Ok((first, false));
        }
        Err(LaunchError::ExecutableNotFound {
            at: at.clone(),
            package: package.unwrap_or("(PATH)").to_string(),
            executable: exec.to_string(),
            searched: list(&candidates),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn here() -> Location {
        Location {
            file: "x.launch.xml".into(),
            line: 1,
        }
    }

    #[test]
    fn this_repository_is_a_source_tree() {
        let root = find_source_root(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        let pkgs = scan_source_packages(&root);
        assert_eq!(pkgs.get("hoppy_msgs"), Some(&root.join("msgs")));
        let r = Resolver {
            source_packages: pkgs,
            ..Resolver::default()
        };
        assert_eq!(
            r.package_share("hoppy_msgs", &here()).unwrap(),
            root.join("msgs")
        );
        let err = r.package_share("no_such_pkg", &here()).unwrap_err();
        assert!(err.to_string().contains("hoppy_msgs"), "{err}");
        assert!(r.package_prefix("hoppy_msgs", &here()).is_err());
    }

    #[test]
    fn install_to_share_entries() {
        let toml = "[package]\nname = \"x\"\n\n[package.metadata.ros]\n\
                    install_to_share = [\n  \"urdf\", # models\n  \"../launch\",\n]\n[dependencies]\n";
        assert_eq!(install_to_share(toml), ["urdf", "../launch"]);
        assert_eq!(
            install_to_share("[package.metadata.ros]\ninstall_to_share = [\"a\", \"b/c\"]\n"),
            ["a", "b/c"]
        );
        assert!(install_to_share("[package]\ninstall_to_share = [\"a\"]\n").is_empty());
    }

    #[test]
    fn share_view_mirrors_the_install_layout() {
        let tmp = std::env::temp_dir().join(format!("hoppy_launch_view_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let pkg = tmp.join("src/pkg_v");
        std::fs::create_dir_all(pkg.join("urdf")).unwrap();
        std::fs::create_dir_all(tmp.join("src/launch")).unwrap();
        std::fs::write(pkg.join("urdf/r.urdf"), "<robot/>").unwrap();
        std::fs::write(tmp.join("src/launch/a.launch.xml"), "<launch/>").unwrap();
        std::fs::write(
            pkg.join("package.xml"),
            "<package><name>pkg_v</name></package>",
        )
        .unwrap();
        std::fs::write(
            pkg.join("Cargo.toml"),
            "[package.metadata.ros]\ninstall_to_share = [\"urdf\", \"../launch\"]\n",
        )
        .unwrap();
        let r = Resolver {
            source_packages: [("pkg_v".to_string(), pkg.clone())].into_iter().collect(),
            share_views: Some(tmp.join("views")),
            ..Resolver::default()
        };
        for _ in 0..2 {
            let share = r.package_share("pkg_v", &here()).unwrap();
            assert_eq!(share, tmp.join("views/pkg_v"));
            assert_eq!(
                std::fs::read_to_string(share.join("urdf/r.urdf")).unwrap(),
                "<robot/>"
            );
            assert!(share.join("launch/a.launch.xml").is_file());
            assert!(share.join("package.xml").is_file());
        }
        let _ = std::fs::remove_dir_all(&tmp);
    }

    #[test]
    fn install_tree_lookup() {
        let tmp = std::env::temp_dir().join(format!("hoppy_launch_pk_{}", std::process::id()));
        let prefix = tmp.join("install").join("pkg_a");
        std::fs::create_dir_all(prefix.join("share/pkg_a/launch")).unwrap();
        std::fs::create_dir_all(prefix.join("lib/pkg_a")).unwrap();
        std::fs::write(
            prefix.join("share/pkg_a/package.xml"),
            "<package format=\"3\"><name>pkg_a</name></package>",
        )
        .unwrap();
        let exe = prefix.join("lib/pkg_a/tool");
        std::fs::write(&exe, "#!/bin/sh\n").unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();

        let launch = prefix.join("share/pkg_a/launch/x.launch.xml");
        let r = Resolver {
            prefixes: prefixes_around(&launch),
            ..Resolver::default()
        };
        assert_eq!(r.prefixes[0], prefix);
        assert_eq!(
            r.package_share("pkg_a", &here()).unwrap(),
            prefix.join("share/pkg_a")
        );
        assert_eq!(r.package_prefix("pkg_a", &here()).unwrap(), prefix);
        assert_eq!(
            r.executable(Some("pkg_a"), "tool", None, &here(), true)
                .unwrap(),
            (exe.clone(), true)
        );
        assert!(matches!(
            r.executable(Some("pkg_a"), "nope", None, &here(), true),
            Err(LaunchError::ExecutableNotFound { .. })
        ));
        assert!(
            !r.executable(Some("pkg_a"), "nope", None, &here(), false)
                .unwrap()
                .1
        );
        assert!(matches!(
            r.executable(Some("pkg_b"), "tool", None, &here(), true),
            Err(LaunchError::PackageNotFound { .. })
        ));
        // A dry run shows what it would start even if the package is not installed.
        assert!(
            !r.executable(Some("pkg_b"), "tool", None, &here(), false)
                .unwrap()
                .1
        );
        assert_eq!(install_prefix_of(&launch), Some(prefix.clone()));
        assert_eq!(install_prefix_of(&tmp.join("elsewhere/x.xml")), None);
        let _ = std::fs::remove_dir_all(&tmp);
    }
}
