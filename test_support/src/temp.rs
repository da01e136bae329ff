//! Scratch directories that do not pile up under the temp dir.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh, empty directory under the system temp dir, removed with its contents on drop.
///
/// Tests put pty links, parameter files and logs there. The name holds the process id and a
/// counter, so every call gets its own directory, also across the parent test process and
/// its re-run inside the network namespace (see [`in_netns`](crate::in_netns)).
///
/// # Examples
///
/// ```
/// let dir = hoppy_test_support::TempDir::new("doc");
/// let path = dir.path().to_path_buf();
/// std::fs::write(path.join("params.yaml"), "{}").unwrap();
/// drop(dir);
/// assert!(!path.exists());
/// ```
#[derive(Debug)]
pub struct TempDir(PathBuf);

impl TempDir {
    /// Creates `hoppy_<tag>_<pid>_<n>` under [`std::env::temp_dir`], after removing whatever
    /// a dead process with the same id left there.
    ///
    /// # Panics
    ///
    /// When the directory cannot be created.
    pub fn new(tag: &str) -> Self {
        static N: AtomicU64 = AtomicU64::new(0);
        let path = std::env::temp_dir().join(format!(
            "hoppy_{tag}_{}_{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path)
            .unwrap_or_else(|e| panic!("creating {}: {e}", path.display()));
        Self(path)
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_call_gets_its_own_empty_directory() {
        let a = TempDir::new("same");
        std::fs::write(a.path().join("f"), "x").expect("write");
        let b = TempDir::new("same");
        assert_ne!(a.path(), b.path());
        assert!(b.path().is_dir());
        assert_eq!(std::fs::read_dir(b.path()).expect("read").count(), 0);
        assert!(a.path().join("f").exists(), "b did not touch a");
    }

    #[test]
    fn drop_removes_it_with_its_contents() {
        let dir = TempDir::new("drop");
        let path = dir.path().to_path_buf();
        std::fs::create_dir_all(path.join("sub/deeper")).expect("mkdir");
        std::fs::write(path.join("sub/deeper/f"), "x").expect("write");
        std::os::unix::fs::symlink("/nonexistent", path.join("link")).expect("symlink");
        drop(dir);
        assert!(!path.exists(), "{} is still there", path.display());
    }

    #[test]
    fn the_tag_names_it_under_the_temp_dir() {
        let dir = TempDir::new("tagged");
        assert_eq!(dir.path().parent(), Some(std::env::temp_dir().as_path()));
        let name = dir
            .path()
            .file_name()
            .and_then(|n| n.to_str())
            .expect("name");
        assert!(
            name.starts_with(&format!("hoppy_tagged_{}_", std::process::id())),
            "{name}"
        );
    }
}
