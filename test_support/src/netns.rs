//! Running DDS tests inside a private network namespace.
//!
//! The network rule of the project: only loopback traffic is allowed, and DDS discovery
//! multicasts on every interface, so every process that speaks DDS runs inside a private
//! network namespace with only `lo` up. `scripts/netns` makes one (`unshare -rn`, or `-n` for
//! root) and exports [`IN_NETNS_VAR`]`=1` inside it; a test started by plain `cargo test`
//! re-runs itself there.

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

/// The variable `scripts/netns` sets to `1` inside the namespace it makes.
pub const IN_NETNS_VAR: &str = "HOPPY_IN_NETNS";

/// This checkout's `scripts/netns` (every crate sits one level below the workspace root).
pub const NETNS_SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/netns");

/// Whether `value`, the value of [`IN_NETNS_VAR`], says we are inside the namespace.
fn is_inside(value: Option<&str>) -> bool {
    value == Some("1")
}

/// Whether this process runs inside the namespace of `scripts/netns`.
fn inside_netns() -> bool {
    is_inside(std::env::var(IN_NETNS_VAR).ok().as_deref())
}

/// Makes sure the test `test` (its full name, as `cargo test --exact` takes it) runs inside a
/// private network namespace; returns whether the caller should run the test body now.
///
/// Inside the namespace ([`IN_NETNS_VAR`] is `1`) it does nothing and returns `true`. Outside,
/// it runs this test binary again through `scripts/netns`, with only `test` selected
/// (`--exact --nocapture --test-threads=1`), waits for it, and returns `false`: the body ran in
/// the child, and the caller returns.
///
/// # Panics
///
/// When `scripts/netns` cannot be started, or the test failed inside the namespace.
///
/// # Examples
///
/// ```no_run
/// #[test]
/// fn talks_dds() {
///     if !hoppy_test_support::in_netns("talks_dds") {
///         return;
///     }
///     // ...DDS, on loopback only.
/// }
/// ```
pub fn in_netns(test: &str) -> bool {
    in_netns_with(inside_netns(), Path::new(NETNS_SCRIPT), test)
}

/// [`in_netns`] with the decision and the script given.
fn in_netns_with(inside: bool, script: &Path, test: &str) -> bool {
    if inside {
        return true;
    }
    let exe = std::env::current_exe().expect("the test executable's path");
    let status = Command::new(script)
        .arg(exe)
        .args([test, "--exact", "--nocapture", "--test-threads=1"])
        .status()
        .unwrap_or_else(|e| {
            panic!(
                "{} (unshare) must work to run DDS tests: {e}",
                script.display()
            )
        });
    assert!(
        status.success(),
        "{test} failed inside the network namespace"
    );
    false
}

/// A command that runs `program` inside a private network namespace: `program` itself when
/// this process is already inside one, else `scripts/netns program`. Add the arguments, the
/// environment and the pipes as usual.
///
/// For tests that start DDS processes rather than speak DDS themselves.
///
/// # Examples
///
/// ```no_run
/// let out = hoppy_test_support::netns_command("ip")
///     .args(["-brief", "link"])
///     .output()
///     .unwrap();
/// // Only loopback in there.
/// assert!(String::from_utf8_lossy(&out.stdout).starts_with("lo "));
/// ```
pub fn netns_command(program: impl AsRef<OsStr>) -> Command {
    netns_command_with(inside_netns(), Path::new(NETNS_SCRIPT), program.as_ref())
}

/// [`netns_command`] with the decision and the script given.
fn netns_command_with(inside: bool, script: &Path, program: &OsStr) -> Command {
    if inside {
        Command::new(program)
    } else {
        let mut c = Command::new(script);
        c.arg(program);
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TempDir;
    use std::ffi::OsString;

    /// Records its arguments, one a line, in the file named by its second argument (where
    /// `in_netns` puts the test's name); a stand-in for `scripts/netns`.
    const RECORDER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/testdata/record_args.sh");

    #[test]
    fn only_the_value_1_means_inside() {
        assert!(is_inside(Some("1")));
        for v in [None, Some(""), Some("0"), Some("true"), Some("1 ")] {
            assert!(!is_inside(v), "{v:?}");
        }
    }

    #[test]
    fn inside_it_runs_the_body_without_starting_anything() {
        // A script that does not exist: starting it would panic.
        assert!(in_netns_with(true, Path::new("/nonexistent/netns"), "t"));
    }

    #[test]
    fn outside_it_reruns_this_binary_with_only_the_test_selected() {
        let dir = TempDir::new("netns_args");
        let record = dir.path().join("args");
        let test = record.to_str().expect("utf-8 temp dir");
        assert!(!in_netns_with(false, Path::new(RECORDER), test));
        let args = std::fs::read_to_string(&record).expect("the recorder ran");
        let exe = std::env::current_exe().expect("exe");
        let want = format!(
            "{}\n{test}\n--exact\n--nocapture\n--test-threads=1\n",
            exe.display()
        );
        assert_eq!(args, want);
    }

    #[test]
    #[should_panic(expected = "failed inside the network namespace")]
    fn a_failure_inside_fails_the_caller() {
        in_netns_with(false, Path::new("/bin/false"), "t");
    }

    #[test]
    fn the_env_var_decides_in_a_fresh_process() {
        // The variable is process-global: set it only for a child running the probe below.
        let exe = std::env::current_exe().expect("exe");
        let out = Command::new(exe)
            .args([
                "--exact",
                "netns::tests::probe_in_netns_inside",
                "--ignored",
                "--test-threads=1",
            ])
            .env(IN_NETNS_VAR, "1")
            .output()
            .expect("running the probe");
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && stdout.contains("1 passed"),
            "the probe failed ({}):\n{stdout}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// Child half of `the_env_var_decides_in_a_fresh_process`. `in_netns` returns `true` only
    /// without re-running anything (outside, the re-run would select no test and succeed, and
    /// `in_netns` would return `false`).
    #[test]
    #[ignore = "run by the_env_var_decides_in_a_fresh_process, with HOPPY_IN_NETNS=1"]
    fn probe_in_netns_inside() {
        assert!(in_netns("no_such_test"));
        assert_eq!(
            netns_command("prog").get_program(),
            OsStr::new("prog"),
            "inside, the program runs directly"
        );
    }

    #[test]
    fn the_command_is_wrapped_only_outside() {
        let inside = netns_command_with(true, Path::new("/x/netns"), OsStr::new("bash"));
        assert_eq!(inside.get_program(), OsStr::new("bash"));
        assert_eq!(inside.get_args().count(), 0);

        let mut outside = netns_command_with(false, Path::new("/x/netns"), OsStr::new("bash"));
        outside.args(["-c", "true"]);
        assert_eq!(outside.get_program(), OsStr::new("/x/netns"));
        let args: Vec<OsString> = outside.get_args().map(OsStr::to_owned).collect();
        assert_eq!(args, ["bash", "-c", "true"]);
    }
}
