//! The HTTP and WebSocket server on `std::net`: the page and its script (embedded in the
//! binary), the page's JSON WebSocket (`/ws`), and the Foxglove WebSocket protocol (any path,
//! selected by the `foxglove.websocket.v1` subprotocol). One thread per connection, a
//! bounded number of connections; each client's socket has a write timeout, so a stuck
//! browser only ever stalls (and then loses) its own thread.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::json;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::{Message, WebSocket};

use crate::error::io_err;
use crate::foxglove::{self, ClientOp};
use crate::hub::{Control, Hub, PageCursor};
use crate::Result;

const INDEX_HTML: &str = include_str!("../assets/index.html");
const VIEW_JS: &str = include_str!("../assets/view.js");

/// Most connections served at once; more are refused with 503.
pub const MAX_CONNECTIONS: usize = 32;
/// A page gets a frame this often.
pub const PAGE_FRAME: Duration = Duration::from_millis(33);
/// A page frame carries samples at most this dense (s of data time).
pub const PAGE_SAMPLE_SPACING: f64 = 0.004;
/// A client whose socket accepts nothing for this long is dropped.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(2);

/// Server settings.
#[derive(Debug, Clone)]
pub struct ServerOptions {
    /// Address to listen on. Default `127.0.0.1:8765` (Foxglove's usual port).
    pub addr: SocketAddr,
    /// Name announced to Foxglove clients. Default `hoppy_view`.
    pub name: String,
}

impl Default for ServerOptions {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8765)),
            name: "hoppy_view".into(),
        }
    }
}

/// A running server; dropping it does not stop it, [`Server::stop`] does.
pub struct Server {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Binds and starts serving `hub`.
    pub fn start(hub: Arc<Hub>, opts: ServerOptions) -> Result<Server> {
        let listener =
            TcpListener::bind(opts.addr).map_err(io_err(format!("binding {}", opts.addr)))?;
        let addr = listener.local_addr().map_err(io_err("local address"))?;
        listener
            .set_nonblocking(true)
            .map_err(io_err("non-blocking listener"))?;
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = Arc::clone(&stop);
        let name = opts.name.clone();
        let thread = std::thread::Builder::new()
            .name("view-accept".into())
            .spawn(move || accept_loop(listener, hub, stop2, name))
            .map_err(io_err("starting the accept thread"))?;
        Ok(Server {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// The bound address (the port is chosen by the OS when 0 was asked).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's URL.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Stops accepting; open connections end when their peers go away.
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn accept_loop(listener: TcpListener, hub: Arc<Hub>, stop: Arc<AtomicBool>, name: String) {
    let active = Arc::new(AtomicUsize::new(0));
    while !stop.load(Ordering::Acquire) {
        match listener.accept() {
            Ok((stream, peer)) => {
                if active.load(Ordering::Acquire) >= MAX_CONNECTIONS {
                    let mut s = stream;
                    let _ = s.write_all(b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
                    continue;
                }
                active.fetch_add(1, Ordering::AcqRel);
                let (hub, active, name) = (Arc::clone(&hub), Arc::clone(&active), name.clone());
                let spawned = std::thread::Builder::new()
                    .name("view-client".into())
                    .spawn(move || {
                        if let Err(e) = serve(stream, &hub, &name) {
                            tracing::debug!(%peer, error = %e, "client ended");
                        }
                        active.fetch_sub(1, Ordering::AcqRel);
                    });
                if spawned.is_err() {
                    tracing::warn!("cannot start a client thread");
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => {
                tracing::warn!(error = %e, "accept failed");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

/// The request head, peeked (not consumed) so that the WebSocket handshake can read it again.
fn peek_head(stream: &TcpStream) -> std::io::Result<String> {
    let mut buf = vec![0u8; 8192];
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let n = stream.peek(&mut buf)?;
        let text = String::from_utf8_lossy(&buf[..n]).to_string();
        if text.contains("\r\n\r\n") || n == buf.len() {
            return Ok(text);
        }
        if n == 0 || Instant::now() > deadline {
            return Err(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "incomplete request head",
            ));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn header<'a>(head: &'a str, name: &str) -> Option<&'a str> {
    head.lines().skip(1).find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

fn serve(stream: TcpStream, hub: &Arc<Hub>, name: &str) -> Result<()> {
    stream
        .set_nonblocking(false)
        .map_err(io_err("blocking socket"))?;
    stream
        .set_write_timeout(Some(WRITE_TIMEOUT))
        .map_err(io_err("write timeout"))?;
    stream.set_nodelay(true).map_err(io_err("nodelay"))?;
    let head = peek_head(&stream).map_err(io_err("reading the request"))?;
    let mut first = head.lines().next().unwrap_or_default().split_whitespace();
    let (method, path) = (
        first.next().unwrap_or_default(),
        first.next().unwrap_or("/"),
    );
    let upgrade = header(&head, "upgrade").is_some_and(|v| v.eq_ignore_ascii_case("websocket"));
    if upgrade {
        let foxglove = header(&head, "sec-websocket-protocol")
            .is_some_and(|v| v.split(',').any(|p| p.trim() == foxglove::SUBPROTOCOL));
        if foxglove {
            return foxglove_session(stream, hub, name);
        }
        if path == "/ws" {
            return page_session(stream, hub);
        }
    }
    let (status, ctype, body): (&str, &str, &str) = match (method, path.split('?').next()) {
        ("GET", Some("/")) | ("GET", Some("/index.html")) => {
            ("200 OK", "text/html; charset=utf-8", INDEX_HTML)
        }
        ("GET", Some("/view.js")) => ("200 OK", "text/javascript; charset=utf-8", VIEW_JS),
        _ => ("404 Not Found", "text/plain", "not found\n"),
    };
    // Consume the request head we peeked.
    let mut stream = stream;
    let mut sink = vec![0u8; head.len().min(8192)];
    let _ = stream.read_exact(&mut sink);
    let response = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    stream
        .write_all(response.as_bytes())
        .map_err(io_err("writing the response"))?;
    Ok(())
}

fn handshake(stream: TcpStream, subprotocol: Option<&'static str>) -> Result<WebSocket<TcpStream>> {
    let cb = move |_req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        if let Some(p) = subprotocol {
            if let Ok(v) = p.parse() {
                resp.headers_mut().insert("Sec-WebSocket-Protocol", v);
            }
        }
        Ok(resp)
    };
    tungstenite::accept_hdr(stream, cb).map_err(|e| crate::ViewError::Io {
        what: "WebSocket handshake".into(),
        source: std::io::Error::other(e.to_string()),
    })
}

fn ws_err(what: &str) -> impl FnOnce(tungstenite::Error) -> crate::ViewError + '_ {
    move |e| crate::ViewError::Io {
        what: what.into(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// `Ok(None)`: nothing arrived before the read timeout.
fn read_some(ws: &mut WebSocket<TcpStream>) -> Result<Option<Message>> {
    match ws.read() {
        Ok(m) => Ok(Some(m)),
        Err(tungstenite::Error::Io(e))
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            Ok(None)
        }
        Err(e) => Err(ws_err("reading")(e)),
    }
}

fn foxglove_session(stream: TcpStream, hub: &Arc<Hub>, name: &str) -> Result<()> {
    let mut ws = handshake(stream, Some(foxglove::SUBPROTOCOL))?;
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_millis(5)))
        .map_err(io_err("read timeout"))?;
    let session = format!("{:x}", std::process::id());
    ws.send(Message::text(foxglove::server_info(name, &session)))
        .map_err(ws_err("serverInfo"))?;
    ws.send(Message::text(foxglove::advertise(hub.channels())))
        .map_err(ws_err("advertise"))?;
    let (id, rx) = hub.add_foxglove_client();
    tracing::info!(client = id, "Foxglove client connected");
    let result = (|| -> Result<()> {
        let mut last_time = Instant::now();
        loop {
            match read_some(&mut ws)? {
                Some(Message::Text(t)) => match foxglove::parse_client(t.as_str()) {
                    Ok(ClientOp::Subscribe(subs)) => {
                        for (sub, chan) in subs {
                            if !hub.subscribe(id, sub, chan) {
                                ws.send(Message::text(foxglove::status(
                                    2,
                                    &format!("no channel {chan}"),
                                )))
                                .map_err(ws_err("status"))?;
                            }
                        }
                    }
                    Ok(ClientOp::Unsubscribe(subs)) => {
                        for sub in subs {
                            hub.unsubscribe(id, sub);
                        }
                    }
                    Ok(ClientOp::Other(op)) => tracing::debug!(op, "ignored Foxglove op"),
                    Err(e) => {
                        ws.send(Message::text(foxglove::status(
                            2,
                            &format!("bad request: {e}"),
                        )))
                        .map_err(ws_err("status"))?;
                    }
                },
                Some(Message::Close(_)) => return Ok(()),
                _ => {}
            }
            let mut any = false;
            for m in rx.try_iter().take(512) {
                ws.write(Message::binary(foxglove::message_data(
                    m.subscription,
                    m.stamp_ns,
                    &m.data,
                )))
                .map_err(ws_err("message data"))?;
                any = true;
            }
            if last_time.elapsed() >= Duration::from_millis(50) {
                last_time = Instant::now();
                ws.write(Message::binary(foxglove::time(hub.now_ns())))
                    .map_err(ws_err("time"))?;
                any = true;
            }
            if any {
                ws.flush().map_err(ws_err("flush"))?;
            }
        }
    })();
    hub.remove_foxglove_client(id);
    tracing::info!(client = id, "Foxglove client gone");
    result
}

/// Keeps samples at least [`PAGE_SAMPLE_SPACING`] apart in data time, and the last one.
fn thin<T: AsRef<crate::page::Sample>>(samples: &[T]) -> Vec<&crate::page::Sample> {
    let mut out: Vec<&crate::page::Sample> = Vec::new();
    let mut last = f64::NEG_INFINITY;
    for (i, s) in samples.iter().enumerate() {
        let s = s.as_ref();
        if s.t - last >= PAGE_SAMPLE_SPACING - 1e-9 || s.t < last || i + 1 == samples.len() {
            last = s.t;
            out.push(s);
        }
    }
    out
}

fn parse_control(v: &serde_json::Value) -> Option<Control> {
    let num = |k: &str| v.get(k).and_then(|x| x.as_f64()).filter(|x| x.is_finite());
    match v.get("op")?.as_str()? {
        "speed" => num("value").map(Control::Speed),
        "vertical_peak" => num("value").map(Control::VerticalPeak),
        "kick" => {
            let f = v.get("force")?.as_array()?;
            let g = |i: usize| f.get(i).and_then(|x| x.as_f64()).filter(|x| x.is_finite());
            Some(Control::Kick([g(0)?, g(1)?, g(2)?]))
        }
        "pause" => v.get("value")?.as_bool().map(Control::Pause),
        "reset" => Some(Control::Reset),
        _ => None,
    }
}

fn page_session(stream: TcpStream, hub: &Arc<Hub>) -> Result<()> {
    let mut ws = handshake(stream, None)?;
    ws.get_mut()
        .set_read_timeout(Some(Duration::from_millis(10)))
        .map_err(io_err("read timeout"))?;
    let mut cursor = PageCursor::default();
    let mut next_frame = Instant::now();
    loop {
        match read_some(&mut ws)? {
            Some(Message::Text(t)) => {
                let ok = serde_json::from_str::<serde_json::Value>(t.as_str())
                    .ok()
                    .as_ref()
                    .and_then(parse_control)
                    .map(|c| hub.control(c));
                let reply = json!({"type": "ack", "ok": ok == Some(true), "request": t.as_str()});
                ws.send(Message::text(reply.to_string()))
                    .map_err(ws_err("ack"))?;
            }
            Some(Message::Close(_)) => return Ok(()),
            _ => {}
        }
        if Instant::now() < next_frame {
            continue;
        }
        next_frame = Instant::now() + PAGE_FRAME;
        let u = hub.poll_page(&mut cursor);
        if let Some(model) = &u.model {
            let msg = json!({"type": "model", "model": model, "controls": hub.has_controls()});
            ws.send(Message::text(msg.to_string()))
                .map_err(ws_err("model"))?;
        }
        let frame = json!({
            "type": "frame",
            "samples": thin(&u.samples),
            "hops": u.hops,
            "status": u.status,
        });
        ws.send(Message::text(frame.to_string()))
            .map_err(ws_err("frame"))?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controls_parse_and_reject_non_finite_values() {
        let p = |s: &str| parse_control(&serde_json::from_str(s).unwrap());
        assert_eq!(
            p(r#"{"op":"speed","value":1.2}"#),
            Some(Control::Speed(1.2))
        );
        assert_eq!(
            p(r#"{"op":"kick","force":[0,20,5]}"#),
            Some(Control::Kick([0.0, 20.0, 5.0]))
        );
        assert_eq!(
            p(r#"{"op":"pause","value":true}"#),
            Some(Control::Pause(true))
        );
        assert_eq!(p(r#"{"op":"reset"}"#), Some(Control::Reset));
        assert_eq!(p(r#"{"op":"vertical_peak","value":"x"}"#), None);
        assert_eq!(p(r#"{"op":"kick","force":[0,1]}"#), None);
        assert_eq!(p(r#"{"op":"launch"}"#), None);
    }

    #[test]
    fn thinning_keeps_spacing_and_the_newest_sample() {
        use crate::page::Sample;
        let v: Vec<Arc<Sample>> = (0..100)
            .map(|i| {
                Arc::new(Sample {
                    t: i as f64 * 0.001,
                    ..Sample::default()
                })
            })
            .collect();
        let t = thin(&v);
        assert_eq!(t.len(), 26);
        assert!((t[t.len() - 1].t - 0.099).abs() < 1e-12);
        for w in t.windows(2).take(t.len() - 2) {
            assert!(w[1].t - w[0].t >= PAGE_SAMPLE_SPACING - 1e-12);
        }
    }

    #[test]
    fn headers_are_found_case_insensitively() {
        let head = "GET / HTTP/1.1\r\nUpgrade: WebSocket\r\nsec-websocket-protocol: a, foxglove.websocket.v1\r\n\r\n";
        assert_eq!(header(head, "Upgrade"), Some("WebSocket"));
        assert_eq!(
            header(head, "Sec-WebSocket-Protocol"),
            Some("a, foxglove.websocket.v1")
        );
        assert_eq!(header(head, "Host"), None);
    }
}
