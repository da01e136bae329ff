//! Where the launcher writes its children's prefixed output and its own status lines.

use std::io::Write;
use std::sync::Mutex;

/// Which standard stream a line belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Standard output.
    Stdout,
    /// Standard error.
    Stderr,
}

/// A sink for whole lines (without the newline).
pub trait Console: Send + Sync {
    /// Writes one line.
    fn line(&self, stream: Stream, line: &str);
}

/// The launcher's own stdout and stderr (write errors, e.g. a closed pipe, are ignored).
#[derive(Debug, Default, Clone, Copy)]
pub struct Terminal;

impl Console for Terminal {
    /// One `write` per line (atomic on pipes up to 4 KiB), so that lines written to stdout and
    /// stderr by different threads never interleave when both go to the same pipe or file.
    fn line(&self, stream: Stream, line: &str) {
        let mut buf = String::with_capacity(line.len() + 1);
        buf.push_str(line);
        buf.push('\n');
        match stream {
            Stream::Stdout => {
                let mut out = std::io::stdout().lock();
                let _ = out.write_all(buf.as_bytes());
                let _ = out.flush();
            }
            Stream::Stderr => {
                let mut err = std::io::stderr().lock();
                let _ = err.write_all(buf.as_bytes());
            }
        }
    }
}

/// Keeps every line in memory (for tests and for callers that post-process output).
#[derive(Debug, Default)]
pub struct Capture {
    lines: Mutex<Vec<(Stream, String)>>,
}

impl Capture {
    /// All lines so far, in arrival order.
    pub fn lines(&self) -> Vec<(Stream, String)> {
        self.lines.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// The lines of one stream.
    pub fn stream(&self, stream: Stream) -> Vec<String> {
        self.lines()
            .into_iter()
            .filter(|(s, _)| *s == stream)
            .map(|(_, l)| l)
            .collect()
    }
}

impl Console for Capture {
    fn line(&self, stream: Stream, line: &str) {
        if let Ok(mut l) = self.lines.lock() {
            l.push((stream, line.to_string()));
        }
    }
}
