//! The view bridge end to end, through the real `./hoppy` wrapper: the wrapper runs hoppy in
//! a (nested) private network namespace and bridges its view to this namespace's loopback.
//! From here: the page and the Foxglove WebSocket answer on the printed URL, a busy port
//! gives a one-line error while the command goes on, signals reach hoppy, its exit code is
//! kept, and the socket is removed.
//!
//! Run it inside a namespace like every other test (`scripts/netns cargo test ...`); the
//! wrapper is run with `HOPPY_IN_NETNS` unset, so it makes its own, as for a user. The view
//! replays a synthetic bag, so no DDS node is needed.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::os::unix::fs::FileTypeExt;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

use hoppy_analysis::SyntheticGait;
use hoppy_description::HoppyModel;
use hoppy_test_support::{TempDir, IN_NETNS_VAR};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;

const WAIT: Duration = Duration::from_secs(60);

/// A checkout-shaped directory: the real `hoppy` script and `scripts/`, and this build's
/// binary as `target/release/hoppy`; a runtime dir for the sockets; a bag. Removed on drop.
struct Sandbox {
    root: TempDir,
    runtime: PathBuf,
    bag: PathBuf,
}

impl Sandbox {
    fn new(name: &str) -> Sandbox {
        let dir = TempDir::new(&format!("view_bridge_{name}"));
        let root = dir.path();
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        std::fs::create_dir_all(root.join("target/release")).unwrap();
        std::os::unix::fs::symlink(repo.join("hoppy"), root.join("hoppy")).unwrap();
        std::os::unix::fs::symlink(repo.join("scripts"), root.join("scripts")).unwrap();
        std::os::unix::fs::symlink(
            env!("CARGO_BIN_EXE_hoppy"),
            root.join("target/release/hoppy"),
        )
        .unwrap();
        let runtime = root.join("run");
        std::fs::create_dir_all(&runtime).unwrap();
        let bag = root.join("bag");
        let gait = SyntheticGait {
            duration_ms: 2000,
            ..SyntheticGait::default()
        };
        gait.write_bag(&bag, &HoppyModel::packaged().unwrap())
            .unwrap();
        Sandbox {
            root: dir,
            runtime,
            bag,
        }
    }

    fn hoppy(&self, args: &[&str]) -> Command {
        let mut c = Command::new(self.root.path().join("hoppy"));
        c.args(args)
            .env_remove(IN_NETNS_VAR)
            .env_remove("HOPPY_VIEW_SOCKET")
            .env_remove("HOPPY_VIEW_PUBLIC_ADDR")
            // The wrapper runs `$CARGO_TARGET_DIR/release/hoppy` when it is set.
            .env_remove("CARGO_TARGET_DIR")
            .env("HOPPY_SKIP_BUILD", "1")
            .env("XDG_RUNTIME_DIR", &self.runtime)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    }

    fn replay(&self, port: u16) -> Running {
        let bag = self.bag.to_str().unwrap().to_string();
        let port = port.to_string();
        Running::start(self.hoppy(&["view", "--bag", &bag, "--port", &port, "--loop"]))
    }

    /// The sockets the wrapper made (each in its own `hoppy-view.*` directory).
    fn sockets(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        for d in std::fs::read_dir(&self.runtime).unwrap() {
            let d = d.unwrap().path();
            let s = d.join("view.sock");
            if std::fs::metadata(&s).is_ok_and(|m| m.file_type().is_socket()) {
                found.push(s);
            }
        }
        found
    }

    /// Whatever the wrappers left in the runtime dir.
    fn leftovers(&self) -> Vec<PathBuf> {
        std::fs::read_dir(&self.runtime)
            .unwrap()
            .map(|d| d.unwrap().path())
            .collect()
    }
}

/// A running wrapper, its stderr read line by line.
struct Running {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Running {
    fn start(mut cmd: Command) -> Running {
        let mut child = cmd.spawn().expect("starting ./hoppy");
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(stderr).lines() {
                let Ok(l) = l else { break };
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Running {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The first stderr line containing `needle` (waits for it).
    fn line_with(&mut self, needle: &str) -> String {
        if let Some(l) = self.seen.iter().find(|l| l.contains(needle)) {
            return l.clone();
        }
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if l.contains(needle) {
                        return l;
                    }
                }
                Err(_) => panic!("no line with {needle:?}; stderr so far: {:#?}", self.seen),
            }
        }
    }

    /// The URL in hoppy's "replaying ... on URL" line.
    fn url(&mut self) -> String {
        let line = self.line_with("hoppy view: replaying");
        let start = line.find("http://").expect("a URL");
        line[start..].split_whitespace().next().unwrap().to_string()
    }

    fn signal(&self, sig: Signal) {
        kill(Pid::from_raw(self.child.id() as i32), sig).unwrap();
    }

    fn wait(&mut self) -> (ExitStatus, Vec<String>) {
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                while let Ok(l) = self.lines.recv_timeout(Duration::from_secs(5)) {
                    self.seen.push(l);
                }
                return (s, self.seen.clone());
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("./hoppy did not exit; stderr: {:#?}", self.seen);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            self.signal(Signal::SIGTERM);
            let _ = self.wait();
        }
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn addr_of(url: &str) -> SocketAddr {
    url.trim_start_matches("http://")
        .trim_end_matches('/')
        .parse()
        .unwrap_or_else(|e| panic!("{url}: {e}"))
}

/// The response head (up to the blank line) and whatever body bytes came with it.
fn read_head(s: &mut TcpStream) -> (String, Vec<u8>) {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&buf[..end]).into_owned();
            return (head, buf[end + 4..].to_vec());
        }
        let n = s.read(&mut chunk).unwrap();
        assert!(n > 0, "connection closed in the head: {:?}", buf);
        buf.extend_from_slice(&chunk[..n]);
    }
}

fn header<'a>(head: &'a str, name: &str) -> Option<&'a str> {
    head.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case(name).then_some(v.trim())
    })
}

/// GET / through `addr`: the status line and the body.
fn get_page(addr: SocketAddr) -> (String, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(WAIT)).unwrap();
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let (head, mut body) = read_head(&mut s);
    let len: usize = header(&head, "Content-Length")
        .expect("a Content-Length")
        .parse()
        .unwrap();
    let mut chunk = [0u8; 4096];
    while body.len() < len {
        let n = s.read(&mut chunk).unwrap();
        assert!(n > 0, "body cut at {} of {len}", body.len());
        body.extend_from_slice(&chunk[..n]);
    }
    let status = head.lines().next().unwrap_or_default().to_string();
    (status, String::from_utf8_lossy(&body).into_owned())
}

/// One server-to-client WebSocket frame (unmasked): opcode and payload.
fn read_frame(s: &mut impl Read) -> (u8, Vec<u8>) {
    let mut h = [0u8; 2];
    s.read_exact(&mut h).unwrap();
    let mut len = u64::from(h[1] & 0x7f);
    if len == 126 {
        let mut b = [0u8; 2];
        s.read_exact(&mut b).unwrap();
        len = u64::from(u16::from_be_bytes(b));
    } else if len == 127 {
        let mut b = [0u8; 8];
        s.read_exact(&mut b).unwrap();
        len = u64::from_be_bytes(b);
    }
    assert_eq!(h[1] & 0x80, 0, "server frames are not masked");
    let mut payload = vec![0u8; len as usize];
    s.read_exact(&mut payload).unwrap();
    (h[0] & 0x0f, payload)
}

/// A Foxglove WebSocket handshake through `addr`; returns the ops of the first text messages
/// and the advertised topic names.
fn foxglove_hello(addr: SocketAddr) -> (Vec<String>, Vec<String>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(WAIT)).unwrap();
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n"
    )
    .unwrap();
    let (head, rest) = read_head(&mut s);
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    assert_eq!(
        header(&head, "Sec-WebSocket-Accept"),
        Some("s3pPLMBiTxaQ9kYGzzhZRbK+xOo="),
        "{head}"
    );
    assert_eq!(
        header(&head, "Sec-WebSocket-Protocol"),
        Some("foxglove.websocket.v1")
    );
    let mut stream = std::io::Cursor::new(rest).chain(s);
    let mut ops = Vec::new();
    let mut topics = Vec::new();
    while !(ops.iter().any(|o| o == "serverInfo") && ops.iter().any(|o| o == "advertise")) {
        let (opcode, payload) = read_frame(&mut stream);
        if opcode != 1 {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&payload).unwrap();
        let op = v["op"].as_str().unwrap_or_default().to_string();
        if op == "advertise" {
            for c in v["channels"].as_array().unwrap() {
                topics.push(c["topic"].as_str().unwrap().to_string());
            }
        }
        ops.push(op);
        assert!(ops.len() < 50, "no serverInfo and advertise: {ops:?}");
    }
    (ops, topics)
}

/// The network namespace (its `/proc/PID/ns/net` link) of each process whose command line
/// has every one of `words`, `view-bridge` or not.
fn namespaces_of(words: &[&str]) -> Vec<(bool, String)> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let dir = e.path();
        let Ok(cmd) = std::fs::read(dir.join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        if !args.first().is_some_and(|a| a.ends_with("/hoppy")) {
            continue;
        }
        if !words.iter().all(|w| args.iter().any(|a| a == w)) {
            continue;
        }
        if let Ok(ns) = std::fs::read_link(dir.join("ns/net")) {
            let bridge = args.iter().any(|a| a == "view-bridge");
            found.push((bridge, ns.display().to_string()));
        }
    }
    found
}

#[test]
fn the_view_answers_on_this_loopback_through_the_wrapper() {
    let sb = Sandbox::new("through");
    let port = free_port();
    let mut run = sb.replay(port);
    let url = run.url();
    assert_eq!(url, format!("http://127.0.0.1:{port}/"));
    let sockets = sb.sockets();
    assert_eq!(sockets.len(), 1, "{:?}", sb.leftovers());
    // The bridge shares this namespace; the hoppy serving the view is in another one.
    let ours = std::fs::read_link("/proc/self/ns/net")
        .unwrap()
        .display()
        .to_string();
    let procs = namespaces_of(&["--bag", sb.bag.to_str().unwrap()]);
    assert_eq!(procs.len(), 2, "{procs:?}");
    for (bridge, ns) in &procs {
        assert_eq!(*bridge, *ns == ours, "{procs:?} (ours {ours})");
    }

    let (status, body) = get_page(addr_of(&url));
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    assert!(body.contains("<title>HOPPY live view</title>"), "{body}");

    let (ops, topics) = foxglove_hello(addr_of(&url));
    assert_eq!(ops[0], "serverInfo", "{ops:?}");
    for t in ["/joint_states", "/contact", "/motor_voltage"] {
        assert!(topics.iter().any(|x| x == t), "{t} not in {topics:?}");
    }
    // Many connections at once.
    let pages: Vec<_> = (0..12)
        .map(|_| {
            let a = addr_of(&url);
            std::thread::spawn(move || get_page(a))
        })
        .collect();
    for p in pages {
        let (status, body) = p.join().unwrap();
        assert!(status.starts_with("HTTP/1.1 200") && body.contains("HOPPY live view"));
    }

    // SIGTERM to the wrapper reaches hoppy, which stops cleanly; everything is removed.
    run.signal(Signal::SIGTERM);
    let (status, lines) = run.wait();
    assert!(status.success(), "{status}: {lines:#?}");
    assert!(!sockets[0].exists());
    assert!(sb.leftovers().is_empty(), "{:?}", sb.leftovers());
    assert!(
        TcpStream::connect(("127.0.0.1", port)).is_err(),
        "the bridge still listens"
    );
}

#[test]
fn a_wrapper_killed_with_sigkill_takes_hoppy_and_the_bridge_down() {
    let sb = Sandbox::new("sigkill");
    let mut run = sb.replay(0);
    let _ = run.url();
    let bag = sb.bag.to_str().unwrap().to_string();
    let procs = || namespaces_of(&["--bag", &bag]);
    assert_eq!(procs().len(), 2, "{:?}", procs());
    // SIGKILL: the wrapper can neither trap it nor forward anything, nor clean up.
    run.signal(Signal::SIGKILL);
    let (status, _) = run.wait();
    assert_eq!(status.signal(), Some(Signal::SIGKILL as i32), "{status}");
    let deadline = Instant::now() + Duration::from_secs(20);
    while !procs().is_empty() || !sb.leftovers().is_empty() {
        assert!(
            Instant::now() < deadline,
            "20 s after the wrapper's SIGKILL: still running {:?}, left {:?}",
            procs(),
            sb.leftovers()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn port_zero_prints_the_port_that_works() {
    let sb = Sandbox::new("zero");
    let mut run = sb.replay(0);
    let url = run.url();
    let addr = addr_of(&url);
    assert_ne!(addr.port(), 0, "{url}");
    let (status, body) = get_page(addr);
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    assert!(body.contains("HOPPY live view"));
    // SIGINT from outside a terminal is forwarded too.
    run.signal(Signal::SIGINT);
    let (status, lines) = run.wait();
    assert!(status.success(), "{status}: {lines:#?}");
    assert!(sb.leftovers().is_empty(), "{:?}", sb.leftovers());
}

#[test]
fn a_busy_port_is_one_clear_line_and_the_command_goes_on() {
    let sb = Sandbox::new("busy");
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let mut run = sb.replay(port);
    let err = run.line_with("already in use");
    assert!(err.starts_with("hoppy: "), "{err}");
    assert!(err.contains(&format!("port {port} ")), "{err}");
    assert!(err.contains("--port"), "{err}");
    // The replay still starts (in its namespace).
    run.line_with("hoppy view: replaying");
    assert!(sb.sockets().is_empty(), "no bridge, no socket");
    // The port's owner is untouched: a connection reaches it, not hoppy.
    let mut probe = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let (mut owner_side, _) = taken.accept().unwrap();
    probe.write_all(b"x").unwrap();
    let mut b = [0u8; 1];
    owner_side.read_exact(&mut b).unwrap();
    assert_eq!(&b, b"x");
    run.signal(Signal::SIGTERM);
    let (status, lines) = run.wait();
    assert!(status.success(), "{status}: {lines:#?}");
    assert_eq!(
        lines
            .iter()
            .filter(|l| l.contains("already in use"))
            .count(),
        1,
        "{lines:#?}"
    );
    assert!(sb.leftovers().is_empty(), "{:?}", sb.leftovers());
}

#[test]
fn the_exit_code_is_hoppys_and_commands_without_a_view_pass_through() {
    let sb = Sandbox::new("codes");
    let port = free_port();
    let missing = sb.root.path().join("no_such_bag");
    let mut run = Running::start(sb.hoppy(&[
        "view",
        "--bag",
        missing.to_str().unwrap(),
        "--port",
        &port.to_string(),
    ]));
    let (status, lines) = run.wait();
    assert_eq!(status.code(), Some(1), "{lines:#?}");
    assert!(
        lines.iter().any(|l| l.starts_with("hoppy: error:")),
        "{lines:#?}"
    );
    assert!(sb.leftovers().is_empty(), "{:?}", sb.leftovers());
    assert!(TcpStream::connect(("127.0.0.1", port)).is_err());

    // Bad arguments: clap's exit code 2 and its message, once (the bridge stays silent).
    let out = sb.hoppy(&["view", "--no-such-flag"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "{err}"
    );

    // A command without a view: its output, nothing from the bridge.
    let out = sb
        .hoppy(&["sim", "--hops", "2", "--format", "csv"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 3);
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(sb.leftovers().is_empty(), "{:?}", sb.leftovers());
}

/// `HOPPY_PROFILE` picks the build the wrapper runs (`target/<profile>/hoppy`, `debug` for
/// `dev`); a name that is not a cargo profile name is refused before anything runs.
#[test]
fn the_wrapper_runs_the_build_of_hoppy_profile() {
    use std::os::unix::fs::PermissionsExt;
    let sb = Sandbox::new("profile");
    // A stand-in build that says which it is, beside the real `target/release/hoppy`.
    for dir in ["test-release", "debug"] {
        let bin = sb.root.path().join("target").join(dir).join("hoppy");
        std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
        std::fs::write(&bin, format!("#!/bin/sh\necho \"{dir} build: $*\"\n")).unwrap();
        std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let run = |profile: Option<&str>| {
        let mut c = sb.hoppy(&["--version"]);
        c.env(IN_NETNS_VAR, "1"); // exec the build directly, no namespace of its own
        match profile {
            Some(p) => c.env("HOPPY_PROFILE", p),
            None => c.env_remove("HOPPY_PROFILE"),
        };
        c.output().unwrap()
    };
    let stdout = |o: &std::process::Output| String::from_utf8_lossy(&o.stdout).trim().to_string();

    let out = run(Some("test-release"));
    assert!(out.status.success(), "{out:?}");
    assert_eq!(stdout(&out), "test-release build: --version");
    let out = run(Some("dev"));
    assert_eq!(stdout(&out), "debug build: --version");
    let out = run(None);
    assert!(out.status.success(), "{out:?}");
    assert!(stdout(&out).starts_with("hoppy "), "{out:?}");

    for bad in ["../release", "a b", "release;true"] {
        let out = run(Some(bad));
        assert_eq!(out.status.code(), Some(2), "{bad}: {out:?}");
        assert!(out.stdout.is_empty(), "{bad}: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("is not a cargo profile name"), "{bad}: {err}");
    }
}

/// `run --view` through the wrapper: simulator and controller in the nested namespace, the
/// view on this loopback at the printed URL. Needs the node binaries next to `hoppy`
/// (`cargo build --release --bins`), as the other closed-loop tests.
#[test]
fn run_view_is_reachable_at_the_printed_url() {
    let sb = Sandbox::new("run");
    let mut run =
        Running::start(sb.hoppy(&["run", "--view", "--view-port", "0", "--duration", "60"]));
    let line = run.line_with("hoppy run: live view on");
    let start = line.find("http://").expect("a URL");
    let url = line[start..].split_whitespace().next().unwrap().to_string();
    assert!(
        line.contains(&format!("(Foxglove: ws://{})", addr_of(&url))),
        "{line}"
    );
    let (status, body) = get_page(addr_of(&url));
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    assert!(body.contains("HOPPY live view"));
    let (ops, _) = foxglove_hello(addr_of(&url));
    assert_eq!(ops[0], "serverInfo", "{ops:?}");
    assert_eq!(sb.sockets().len(), 1);
    // Let it hop a while (realtime), then Ctrl-C (here: SIGINT to the wrapper) ends the view
    // run normally, with its table.
    std::thread::sleep(std::time::Duration::from_secs(3));
    run.signal(Signal::SIGINT);
    let mut stdout = String::new();
    run.child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    let (status, lines) = run.wait();
    assert!(status.success(), "{status}: {lines:#?}");
    assert!(stdout.contains("mean apex hip height"), "{stdout}");
    // The interrupted simulator still reports how far it got: simulated time and a speed.
    let simulated: f64 = stdout
        .split(" s simulated")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no simulated time in {stdout}"));
    assert!(simulated > 0.0, "{stdout}");
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(sb.leftovers().is_empty(), "{:?}", sb.leftovers());
}
