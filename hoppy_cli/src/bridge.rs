//! The view bridge: makes the live view served inside hoppy's private network namespace
//! reachable from the user's browser on the same machine.
//!
//! `./hoppy` runs the binary in a loopback-only network namespace, so a page served there on
//! `127.0.0.1:8765` is a different `127.0.0.1` from the browser's. A Unix domain socket is a
//! file, and files are shared across network namespaces, so the bytes go through one:
//!
//! ```text
//! browser --TCP--> view-bridge (host) --Unix socket--> hoppy (namespace) --TCP--> view server
//! ```
//!
//! - Inside, [`Inner`] listens on the socket named by [`SOCKET_ENV`] and forwards each
//!   connection to the view server's TCP address.
//! - Outside, `hoppy view-bridge --socket PATH -- ARGS...` ([`outside`]) listens on the host
//!   address the user asked for and forwards each connection to that socket.
//!
//! Forwarding is a plain byte copy both ways ([`splice`]): one thread per direction, a
//! half-close (EOF) is passed on as a half-close, an error in either direction closes both
//! connections. Nothing here touches the nodes' threads.

use std::io::{self, Read, Write};
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Environment variable naming the Unix socket the namespaced `hoppy` serves its view on.
pub const SOCKET_ENV: &str = "HOPPY_VIEW_SOCKET";
/// Environment variable with the host address the bridge listens on (`IP:PORT`): the one
/// printed in the view's URL.
pub const PUBLIC_ADDR_ENV: &str = "HOPPY_VIEW_PUBLIC_ADDR";

/// Bytes copied per read.
const BUFFER: usize = 16 * 1024;
/// Connecting to the view server inside the namespace gives up after this long.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);
/// A browser connecting before the namespaced view is up waits this long for its socket.
const SOCKET_WAIT: Duration = Duration::from_secs(60);
/// How often the outside bridge looks at its socket and its parent.
const WATCH_PERIOD: Duration = Duration::from_millis(100);

/// A connected byte stream that can be cloned (one clone per direction) and half-closed.
pub trait Duplex: Read + Write + Send + Sized + 'static {
    /// A second handle on the same connection.
    fn duplicate(&self) -> io::Result<Self>;
    /// Shuts down one or both directions (errors ignored: the peer may be gone already).
    fn close(&self, how: Shutdown);
}

impl Duplex for TcpStream {
    fn duplicate(&self) -> io::Result<Self> {
        self.try_clone()
    }
    fn close(&self, how: Shutdown) {
        let _ = self.shutdown(how);
    }
}

impl Duplex for UnixStream {
    fn duplicate(&self) -> io::Result<Self> {
        self.try_clone()
    }
    fn close(&self, how: Shutdown) {
        let _ = self.shutdown(how);
    }
}

/// Copies `from` into `to` until EOF (then half-closes `to`) or an error (then closes both
/// connections entirely, which also ends the other direction). Returns the bytes copied.
fn pump<R: Duplex, W: Duplex>(mut from: R, mut to: W) -> u64 {
    let mut buf = vec![0u8; BUFFER];
    let mut copied = 0u64;
    loop {
        match from.read(&mut buf) {
            Ok(0) => {
                to.close(Shutdown::Write);
                return copied;
            }
            Ok(n) => {
                if to.write_all(&buf[..n]).is_err() {
                    break;
                }
                copied += n as u64;
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(_) => break,
        }
    }
    from.close(Shutdown::Both);
    to.close(Shutdown::Both);
    copied
}

/// Copies bytes both ways between `a` and `b` until both directions have ended; returns the
/// bytes copied `a` to `b` and `b` to `a`. Runs one direction on a new thread, the other on
/// the caller's; both connections are closed when it returns.
pub fn splice<A: Duplex, B: Duplex>(a: A, b: B) -> io::Result<(u64, u64)> {
    let (a2, b2) = (a.duplicate()?, b.duplicate()?);
    let forward = std::thread::Builder::new()
        .name("view-bridge-pump".into())
        .spawn(move || pump(a2, b2))?;
    let back = pump(b, a);
    let there = forward.join().unwrap_or(0);
    Ok((there, back))
}

/// Runs [`splice`] on a new thread (a connection's two directions then have a thread each).
fn spawn_splice<A: Duplex, B: Duplex>(a: A, b: B) {
    let spawned = std::thread::Builder::new()
        .name("view-bridge-conn".into())
        .spawn(move || {
            if let Err(e) = splice(a, b) {
                tracing::debug!(error = %e, "view bridge connection failed");
            }
        });
    if let Err(e) = spawned {
        tracing::warn!(error = %e, "view bridge: cannot start a connection thread");
    }
}

/// Where to connect for a server bound to `addr`: an unspecified address (`0.0.0.0`, `::`)
/// is reached on loopback.
fn reachable(addr: SocketAddr) -> SocketAddr {
    match addr.ip() {
        IpAddr::V4(ip) if ip.is_unspecified() => {
            SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), addr.port())
        }
        IpAddr::V6(ip) if ip.is_unspecified() => {
            SocketAddr::new(IpAddr::V6(Ipv6Addr::LOCALHOST), addr.port())
        }
        _ => addr,
    }
}

/// The inside end: a Unix socket listener forwarding each connection to the view's TCP
/// address. Dropping it stops accepting and removes the socket file (open connections go on
/// until their peers close them or the process ends).
#[derive(Debug)]
pub struct Inner {
    path: PathBuf,
    public: Option<SocketAddr>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Inner {
    /// Listens on `path` (which must not exist) and forwards to `target`.
    pub fn start(path: &Path, target: SocketAddr) -> io::Result<Inner> {
        let listener = UnixListener::bind(path)?;
        let target = reachable(target);
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("view-bridge-inner".into())
            .spawn(move || {
                for conn in listener.incoming() {
                    if stop2.load(Ordering::Acquire) {
                        break;
                    }
                    match conn {
                        Ok(unix) => {
                            match TcpStream::connect_timeout(&target, CONNECT_TIMEOUT) {
                                Ok(tcp) => {
                                    let _ = tcp.set_nodelay(true);
                                    spawn_splice(unix, tcp);
                                }
                                Err(e) => {
                                    tracing::warn!(%target, error = %e, "view bridge: cannot reach the view")
                                }
                            }
                        }
                        Err(e) => {
                            tracing::warn!(error = %e, "view bridge: accept failed");
                            std::thread::sleep(WATCH_PERIOD);
                        }
                    }
                }
            });
        let thread = match thread {
            Ok(t) => t,
            Err(e) => {
                let _ = std::fs::remove_file(path);
                return Err(e);
            }
        };
        Ok(Inner {
            path: path.to_owned(),
            public: None,
            stop,
            thread: Some(thread),
        })
    }

    /// The bridge asked for by the environment ([`SOCKET_ENV`], with the host address from
    /// [`PUBLIC_ADDR_ENV`]), forwarding to the view served on `served`. None when not asked
    /// for, or when the socket cannot be made (a warning says why; the view goes on).
    pub fn from_env(served: SocketAddr) -> Option<Inner> {
        let path = PathBuf::from(std::env::var_os(SOCKET_ENV).filter(|p| !p.is_empty())?);
        match Inner::start(&path, served) {
            Ok(mut inner) => {
                inner.public = std::env::var(PUBLIC_ADDR_ENV)
                    .ok()
                    .and_then(|a| a.trim().parse().ok());
                Some(inner)
            }
            Err(e) => {
                eprintln!(
                    "hoppy: warning: cannot listen on the view bridge socket {}: {e}; the view is reachable inside this network namespace only",
                    path.display()
                );
                None
            }
        }
    }

    /// The host address the bridge serves the view on, when it said.
    pub fn public_addr(&self) -> Option<SocketAddr> {
        self.public
    }
}

impl Drop for Inner {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        // Wake the blocked accept; if that fails the thread is left to end with the process.
        let woke = UnixStream::connect(&self.path).is_ok();
        if let Some(t) = self.thread.take() {
            if woke {
                let _ = t.join();
            }
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The address to print in the view's URL: the bridge's host address when the view is
/// bridged and the bridge said it, else the one the server is bound to.
pub fn shown_addr(bridge: Option<&Inner>, served: SocketAddr) -> SocketAddr {
    bridge.and_then(Inner::public_addr).unwrap_or(served)
}

/// Which view a command line serves: the address asked for and the option that sets its
/// port (named in the busy-port message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ViewTarget {
    /// Host address (port 0: any free one).
    pub addr: SocketAddr,
    /// `--view-port` or `--port`.
    pub port_option: &'static str,
}

/// Connects to the inside socket, waiting for it to appear (the namespaced command may
/// still be starting) until `give_up`, or while `gone` says its owner is gone.
fn connect_inside(path: &Path, gone: &AtomicBool, give_up: Instant) -> Option<UnixStream> {
    loop {
        match UnixStream::connect(path) {
            Ok(s) => return Some(s),
            Err(e) => {
                if gone.load(Ordering::Acquire) || Instant::now() >= give_up {
                    tracing::debug!(error = %e, "view bridge: no view behind the socket");
                    return None;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

/// The outside end (`hoppy view-bridge`): with no view to serve, returns at once. Otherwise
/// listens on the target address; a busy or unusable address is reported in one line on
/// stderr and the bridge returns (the namespaced command goes on). Once listening, writes
/// the bound address as one line on stdout (the wrapper reads it; nothing more is written
/// there), forwards each TCP connection to `socket`, and returns when the socket, once
/// seen, is gone, or when the parent process (the wrapper) is gone.
pub fn outside(socket: &Path, target: Option<ViewTarget>) -> anyhow::Result<()> {
    let Some(target) = target else {
        return Ok(());
    };
    let listener = match TcpListener::bind(target.addr) {
        Ok(l) => l,
        Err(e) => {
            let why = if e.kind() == io::ErrorKind::AddrInUse {
                format!("port {} is already in use", target.addr.port())
            } else {
                e.to_string()
            };
            eprintln!(
                "hoppy: the view cannot be reached from this machine on {}: {why}; choose another port with {} (0: any free port). The command goes on.",
                target.addr, target.port_option
            );
            return Ok(());
        }
    };
    let bound = listener.local_addr()?;
    {
        let mut out = io::stdout().lock();
        let _ = writeln!(out, "{bound}");
        let _ = out.flush();
    }
    let parent = nix::unistd::getppid();
    let gone = Arc::new(AtomicBool::new(false));
    let path = socket.to_owned();
    let gone2 = Arc::clone(&gone);
    std::thread::Builder::new()
        .name("view-bridge-outer".into())
        .spawn(move || {
            for conn in listener.incoming() {
                let tcp = match conn {
                    Ok(s) => s,
                    Err(e) => {
                        tracing::warn!(error = %e, "view bridge: accept failed");
                        std::thread::sleep(WATCH_PERIOD);
                        continue;
                    }
                };
                let _ = tcp.set_nodelay(true);
                let (path, gone) = (path.clone(), Arc::clone(&gone2));
                let spawned = std::thread::Builder::new()
                    .name("view-bridge-conn".into())
                    .spawn(move || {
                        let give_up = Instant::now() + SOCKET_WAIT;
                        if let Some(unix) = connect_inside(&path, &gone, give_up) {
                            if let Err(e) = splice(tcp, unix) {
                                tracing::debug!(error = %e, "view bridge connection failed");
                            }
                        }
                    });
                if let Err(e) = spawned {
                    tracing::warn!(error = %e, "view bridge: cannot start a connection thread");
                }
            }
        })?;
    let mut seen = false;
    loop {
        if nix::unistd::getppid() != parent {
            // The wrapper died without its cleanup (SIGKILL): the namespaced hoppy gets
            // SIGTERM from the kernel; remove what the wrapper would have.
            remove_wrapper_dir(socket);
            break;
        }
        let exists = socket.exists();
        if seen && !exists {
            break;
        }
        seen |= exists;
        std::thread::sleep(WATCH_PERIOD);
    }
    gone.store(true, Ordering::Release);
    Ok(())
}

/// Removes the socket and its directory, if that is one the `./hoppy` wrapper made
/// (`hoppy-view.*`) and nothing else is left in it.
fn remove_wrapper_dir(socket: &Path) {
    let Some(dir) = socket.parent() else { return };
    let ours = dir
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with("hoppy-view."));
    if ours {
        let _ = std::fs::remove_file(socket);
        // Fails, harmlessly, while anything else is in it.
        let _ = std::fs::remove_dir(dir);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_wrappers_own_directory_is_removed() {
        let root = tmp("wrapper_dir");
        let ours = root.join("hoppy-view.abc123");
        std::fs::create_dir_all(&ours).unwrap();
        std::fs::write(ours.join("view.sock"), b"").unwrap();
        remove_wrapper_dir(&ours.join("view.sock"));
        assert!(!ours.exists());
        // Another directory, or one with something else in it, stays.
        let other = root.join("elsewhere");
        std::fs::create_dir_all(&other).unwrap();
        std::fs::write(other.join("view.sock"), b"").unwrap();
        remove_wrapper_dir(&other.join("view.sock"));
        assert!(other.join("view.sock").exists());
        let busy = root.join("hoppy-view.busy");
        std::fs::create_dir_all(&busy).unwrap();
        std::fs::write(busy.join("view.sock"), b"").unwrap();
        std::fs::write(busy.join("keep"), b"").unwrap();
        remove_wrapper_dir(&busy.join("view.sock"));
        assert!(busy.join("keep").exists());
        let _ = std::fs::remove_dir_all(&root);
    }

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hoppy_bridge_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// An echo server on loopback: each connection gets back what it sent, in upper case,
    /// and then, after the client's EOF, a trailer with the byte count (so a half-close must
    /// travel through the bridge, and the answer must come back after it).
    fn echo_server() -> SocketAddr {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        std::thread::spawn(move || {
            for c in l.incoming() {
                let mut c = c.unwrap();
                std::thread::spawn(move || {
                    let mut buf = [0u8; 4096];
                    let mut n = 0usize;
                    loop {
                        let k = c.read(&mut buf).unwrap();
                        if k == 0 {
                            break;
                        }
                        n += k;
                        c.write_all(&buf[..k].to_ascii_uppercase()).unwrap();
                    }
                    c.write_all(format!("<{n}>").as_bytes()).unwrap();
                });
            }
        });
        addr
    }

    fn exchange<S: Read + Write + Duplex>(mut s: S, payload: &[u8]) -> Vec<u8> {
        let mut w = s.duplicate().unwrap();
        let data = payload.to_vec();
        let writer = std::thread::spawn(move || {
            w.write_all(&data).unwrap();
            w.close(Shutdown::Write);
        });
        let mut got = Vec::new();
        s.read_to_end(&mut got).unwrap();
        writer.join().unwrap();
        got
    }

    fn expected(payload: &[u8]) -> Vec<u8> {
        let mut e = payload.to_ascii_uppercase();
        e.extend_from_slice(format!("<{}>", payload.len()).as_bytes());
        e
    }

    #[test]
    fn splice_copies_both_ways_and_passes_half_close_on() {
        let server = echo_server();
        // Client <-> (a, b) <-> server over a Unix pair, as the inside end does.
        let (client, a) = UnixStream::pair().unwrap();
        let b = TcpStream::connect(server).unwrap();
        let relay = std::thread::spawn(move || splice(a, b).unwrap());
        let payload: Vec<u8> = (0..300_000u32).map(|i| b'a' + (i % 26) as u8).collect();
        let got = exchange(client, &payload);
        assert_eq!(got, expected(&payload));
        let (there, back) = relay.join().unwrap();
        assert_eq!(there, payload.len() as u64);
        assert_eq!(back, got.len() as u64);
    }

    #[test]
    fn splice_closes_both_when_one_side_fails() {
        // The far side goes away: its EOF is passed on (the client reads to the end), and the
        // client's next writes fail on the far side, which closes the client's connection too
        // instead of leaving the relay waiting for the client to close.
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        let (mut client, a) = UnixStream::pair().unwrap();
        let b = TcpStream::connect(addr).unwrap();
        let (far, _) = l.accept().unwrap();
        let relay = std::thread::spawn(move || splice(a, b).unwrap());
        drop(far);
        client
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let mut got = Vec::new();
        client.read_to_end(&mut got).unwrap();
        assert!(got.is_empty());
        let mut writes = 0;
        while client.write_all(&[7u8; 1024]).is_ok() {
            writes += 1;
            assert!(writes < 100_000, "the relay never closed the client's side");
            std::thread::sleep(Duration::from_millis(1));
        }
        let (there, back) = relay.join().unwrap();
        assert_eq!(back, 0);
        assert!(there <= writes * 1024);
    }

    #[test]
    fn inner_and_outer_ends_forward_many_connections() {
        let server = echo_server();
        let dir = tmp("many");
        let sock = dir.join("view.sock");
        let inner = Inner::start(&sock, server).unwrap();
        assert!(std::os::unix::fs::FileTypeExt::is_socket(
            &std::fs::metadata(&sock).unwrap().file_type()
        ));
        // The outside end's forwarding, as `outside` does it, in front of the Unix socket.
        let front = TcpListener::bind("127.0.0.1:0").unwrap();
        let front_addr = front.local_addr().unwrap();
        let path = sock.clone();
        std::thread::spawn(move || {
            let gone = AtomicBool::new(false);
            for c in front.incoming() {
                let c = c.unwrap();
                let u = connect_inside(&path, &gone, Instant::now() + SOCKET_WAIT).unwrap();
                spawn_splice(c, u);
            }
        });
        let clients: Vec<_> = (0..40)
            .map(|i| {
                std::thread::spawn(move || {
                    let payload = format!("connection {i} ").repeat(100 + 37 * i);
                    let s = TcpStream::connect(front_addr).unwrap();
                    (
                        exchange(s, payload.as_bytes()),
                        expected(payload.as_bytes()),
                    )
                })
            })
            .collect();
        for c in clients {
            let (got, want) = c.join().unwrap();
            assert_eq!(got, want);
        }
        drop(inner);
        assert!(!sock.exists(), "the socket file is removed");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn unspecified_addresses_are_reached_on_loopback() {
        let a: SocketAddr = "0.0.0.0:81".parse().unwrap();
        assert_eq!(reachable(a), "127.0.0.1:81".parse().unwrap());
        let b: SocketAddr = "[::]:82".parse().unwrap();
        assert_eq!(reachable(b), "[::1]:82".parse().unwrap());
        let c: SocketAddr = "127.0.0.2:83".parse().unwrap();
        assert_eq!(reachable(c), c);
    }
}
