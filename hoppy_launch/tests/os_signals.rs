//! A launcher process (the `mini_launch` example) under real signals: Ctrl-C and SIGTERM
//! reach each child once, a dying child stops the launch with a failing exit code, and the
//! children do not outlive a launcher killed with SIGKILL.

mod common;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::*;
use hoppy_test_support::stat_state;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

/// `target/<profile>/examples/mini_launch` (cargo test builds the examples).
fn mini_launch() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(|d| d.parent()).unwrap();
    profile_dir.join("examples").join("mini_launch")
}

struct Launcher {
    child: Child,
    lines: mpsc::Receiver<Option<String>>,
    seen: Vec<String>,
    /// Pipes that reached their end.
    closed: usize,
    /// The launch file's directory, removed when the launcher is dropped.
    _dir: hoppy_test_support::TempDir,
}

impl Launcher {
    fn start(xml: &str) -> Launcher {
        let dir_guard = scratch("os");
        let dir = dir_guard.path();
        let f = dir.join("t.launch.xml");
        std::fs::write(&f, xml).unwrap();
        let mut child = Command::new(mini_launch())
            .arg(&f)
            .env("PATH", env()["PATH"].clone())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the mini_launch example is not built: run `cargo test -p hoppy_launch` (it builds the examples) or `cargo build --example mini_launch` first");
        let (tx, rx) = mpsc::channel();
        for pipe in [
            Box::new(child.stdout.take().unwrap()) as Box<dyn std::io::Read + Send>,
            Box::new(child.stderr.take().unwrap()),
        ] {
            let tx = tx.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    let _ = tx.send(Some(line));
                }
                let _ = tx.send(None); // end of this pipe
            });
        }
        Launcher {
            child,
            lines: rx,
            seen: Vec::new(),
            closed: 0,
            _dir: dir_guard,
        }
    }

    /// Waits for a line satisfying `pred`.
    fn wait_for(&mut self, what: &str, pred: impl Fn(&str) -> bool) -> String {
        if let Some(l) = self.seen.iter().find(|l| pred(l)) {
            return l.clone();
        }
        let t0 = Instant::now();
        loop {
            let left = Duration::from_secs(10).saturating_sub(t0.elapsed());
            match self.lines.recv_timeout(left) {
                Ok(None) => self.closed += 1,
                Ok(Some(l)) => {
                    self.seen.push(l.clone());
                    if pred(&l) {
                        return l;
                    }
                }
                Err(_) => panic!("no {what} within 10 s; output: {:#?}", self.seen),
            }
        }
    }

    fn signal(&self, sig: Signal) {
        kill(Pid::from_raw(self.child.id() as i32), sig).unwrap();
    }

    /// Exit code, and all output.
    fn finish(mut self) -> (Option<i32>, Vec<String>) {
        let status = self.child.wait().unwrap();
        // Until both pipes reached their end: every line the launcher wrote.
        while self.closed < 2 {
            match self.lines.recv_timeout(Duration::from_secs(10)) {
                Ok(Some(l)) => self.seen.push(l),
                Ok(None) => self.closed += 1,
                Err(_) => break,
            }
        }
        (status.code(), self.seen)
    }
}

const TWO: &str = "<launch>\
    <executable cmd=\"fake_node\" name=\"a\" output=\"screen\"/>\
    <executable cmd=\"fake_node\" name=\"b\" output=\"screen\"/>\
  </launch>";

fn count(lines: &[String], exact: &str) -> usize {
    lines.iter().filter(|l| *l == exact).count()
}

#[test]
fn ctrl_c_reaches_each_child_exactly_once() {
    let mut l = Launcher::start(TWO);
    l.wait_for("a ready", |s| s == "[a-1] ready");
    l.wait_for("b ready", |s| s == "[b-2] ready");
    l.signal(Signal::SIGINT);
    let (code, out) = l.finish();
    assert_eq!(code, Some(0), "{out:#?}");
    assert_eq!(count(&out, "[a-1] got INT"), 1, "{out:#?}");
    assert_eq!(count(&out, "[b-2] got INT"), 1, "{out:#?}");
}

#[test]
fn sigterm_is_forwarded_as_sigterm() {
    let mut l = Launcher::start(TWO);
    l.wait_for("a ready", |s| s == "[a-1] ready");
    l.wait_for("b ready", |s| s == "[b-2] ready");
    l.signal(Signal::SIGTERM);
    let (code, out) = l.finish();
    assert_eq!(code, Some(0), "{out:#?}");
    assert_eq!(count(&out, "[a-1] got TERM"), 1, "{out:#?}");
    assert_eq!(count(&out, "[b-2] got TERM"), 1, "{out:#?}");
}

#[test]
fn a_dying_child_stops_the_launch_and_fails_it() {
    let l = Launcher::start(
        "<launch>\
           <executable cmd=\"fake_node\" name=\"server\" output=\"screen\"/>\
           <executable cmd=\"fake_node\" name=\"crasher\" output=\"screen\">\
             <env name=\"FAKE_EXIT\" value=\"7\"/><env name=\"FAKE_AFTER\" value=\"0.3\"/>\
           </executable>\
         </launch>",
    );
    let (code, out) = l.finish();
    assert_eq!(code, Some(1), "{out:#?}");
    assert_eq!(count(&out, "[server-1] got INT"), 1, "{out:#?}");
    assert!(
        out.iter()
            .any(|s| s.contains("crasher-2 exited (exit code 7)")),
        "the launcher names the dead process and its code: {out:#?}"
    );
}

#[test]
fn children_do_not_outlive_a_killed_launcher() {
    let mut l = Launcher::start(TWO);
    let pid_of = |line: String| -> i32 { line.rsplit(' ').next().unwrap().parse().unwrap() };
    let a = pid_of(l.wait_for("a pid", |s| s.starts_with("[a-1] stderr line of ")));
    let b = pid_of(l.wait_for("b pid", |s| s.starts_with("[b-2] stderr line of ")));
    l.wait_for("b ready", |s| s == "[b-2] ready");
    l.signal(Signal::SIGKILL);
    let _ = l.finish();
    let t0 = Instant::now();
    for pid in [a, b] {
        // Gone (or a zombie waiting for init): signal 0 fails with ESRCH, or the process is
        // no longer our fake node.
        while kill(Pid::from_raw(pid), None).is_ok()
            && std::fs::read_to_string(format!("/proc/{pid}/stat"))
                .is_ok_and(|s| stat_state(&s) != Some("Z"))
        {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "child {pid} still running"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}
