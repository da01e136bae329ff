//! Child processes that do not outlive a failed test.

use std::process::Child;

/// A child process killed (SIGKILL) and reaped when dropped, unless it has already exited.
///
/// Tests start nodes and fake devices as processes; a failing assert unwinds past the code
/// that would stop them. Left running, a DDS node would keep the test's private network
/// namespace (and `cargo test`'s output pipes) alive and publish into the next test. Stop it
/// the normal way in the test body (SIGINT/SIGTERM, then wait for it) when that is what the
/// test checks; this is the fallback.
///
/// # Examples
///
/// ```
/// use std::process::Command;
/// let sleeper = hoppy_test_support::KillOnDrop(Command::new("sleep").arg("30").spawn().unwrap());
/// let pid = sleeper.0.id();
/// drop(sleeper);
/// assert!(!std::path::Path::new(&format!("/proc/{pid}")).exists());
/// ```
#[derive(Debug)]
pub struct KillOnDrop(pub Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        // Already exited and reaped: nothing to do. Running, or its state unknown: kill it.
        if !matches!(self.0.try_wait(), Ok(Some(_))) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use std::process::{Command, Stdio};

    fn alive(pid: u32) -> bool {
        Path::new(&format!("/proc/{pid}")).exists()
    }

    #[test]
    fn a_running_child_is_killed_and_reaped_on_drop() {
        let child = Command::new("sleep")
            .arg("30")
            .stdin(Stdio::null())
            .spawn()
            .expect("sleep");
        let pid = child.id();
        let guard = KillOnDrop(child);
        assert!(alive(pid), "sleep 30 is running");
        drop(guard);
        // Reaped, not a zombie: the /proc entry is gone.
        assert!(!alive(pid), "sleep 30 survived the drop");
    }
}
