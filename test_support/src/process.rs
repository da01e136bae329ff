//! Child processes that do not outlive a failed test.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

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

/// Runs `cmd` to its end and returns its stdout; panics, with `what` and the command's
/// stderr, if it cannot start or fails.
pub fn stdout_of(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("running {what}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

/// The fields of a `/proc/<pid>[/task/<tid>]/stat` text after `(comm)`, from the state
/// (field 3 of proc(5)) on. `stat` is "pid (comm) state ppid ...", and the command may
/// contain spaces and parentheses: the fields start after the last ')'.
pub fn stat_fields(stat: &str) -> Option<std::str::SplitWhitespace<'_>> {
    Some(stat[stat.rfind(')')? + 1..].split_whitespace())
}

/// The state letter of a `/proc/<pid>[/task/<tid>]/stat` text (`R`, `S`, `T`, `Z`, ...).
pub fn stat_state(stat: &str) -> Option<&str> {
    stat_fields(stat)?.next()
}

/// The parent of process `pid`, from `/proc/<pid>/stat`.
fn parent_of(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat_fields(&stat)?.nth(1)?.parse().ok()
}

/// A descendant of `root` (up to 16 generations: `scripts/netns` and `unshare` sit between a
/// test and the nodes it starts) whose executable is named `name`.
pub fn descendant(root: u32, name: &str) -> Option<u32> {
    let exe_name = |pid: u32| -> Option<String> {
        let exe = std::fs::read_link(format!("/proc/{pid}/exe")).ok()?;
        Some(exe.file_name()?.to_string_lossy().into_owned())
    };
    std::fs::read_dir("/proc").ok()?.find_map(|e| {
        let pid: u32 = e.ok()?.file_name().to_str()?.parse().ok()?;
        if exe_name(pid)? != name {
            return None;
        }
        let mut p = pid;
        for _ in 0..16 {
            p = parent_of(p)?;
            if p == root {
                return Some(pid);
            }
        }
        None
    })
}

/// [`descendant`], waited for up to `timeout`; panics naming `name` if it does not appear.
pub fn wait_for_descendant(root: u32, name: &str, timeout: Duration) -> u32 {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(pid) = descendant(root, name) {
            return pid;
        }
        assert!(Instant::now() < deadline, "{name} did not start");
        std::thread::sleep(Duration::from_millis(50));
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

    #[test]
    fn a_grandchild_is_found_by_its_executable_name() {
        let child = Command::new("sh")
            .args(["-c", "sleep 30; true"])
            .spawn()
            .expect("sh");
        let guard = KillOnDrop(child);
        let root = guard.0.id();
        let sleeper = wait_for_descendant(root, "sleep", Duration::from_secs(5));
        assert_eq!(parent_of(sleeper), Some(root));
        assert_eq!(descendant(root, "no_such_program"), None);
        let _ = Command::new("kill").arg(sleeper.to_string()).status();
    }

    #[test]
    fn stat_fields_start_after_a_command_name_with_spaces_and_parentheses() {
        let stat = "4242 (a ) b (c)) T 17 4242 0";
        let fields: Vec<&str> = stat_fields(stat).unwrap().collect();
        assert_eq!(fields, ["T", "17", "4242", "0"]);
        assert_eq!(stat_state(stat), Some("T"));
        assert!(stat_fields("no command name").is_none());
    }
}
