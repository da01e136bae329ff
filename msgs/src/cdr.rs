//! Hand-written CDR (little endian) codecs for the messages that cross DDS at the control
//! rate: `sensor_msgs/JointState` and `hoppy_msgs/MotorVoltage`, both ways on every 1 kHz
//! loop period.
//!
//! The serde path (`cdr-encoding`, through RustDDS's adapter) spends ~1.7 k instructions
//! encoding a 4-joint `JointState` and ~2.5 k decoding it (one call, alignment check and buffer write per
//! number). These write and read the same bytes directly: the body (no encapsulation
//! header), aligned from its first byte, as ROS 2 and the serde path lay it out. They give
//! exactly the serde path's bytes and values, and fail where it fails
//! (`tests/fast_cdr.rs` checks both on random and corrupted messages); RustDDS uses them
//! once registered (`hoppy_ros` does, third_party/README.md, change 27).

use crate::builtin_interfaces::Time;
use crate::hoppy::MotorVoltage;
use crate::sensor_msgs::JointState;
use crate::std_msgs::Header;

/// A CDR body that does not decode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CdrError {
    /// The body ends before a field does.
    #[error("the CDR body ends at byte {len}, but `{field}` needs {need} bytes at byte {at}")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Its offset in the body.
        at: usize,
        /// The bytes it needs from there.
        need: usize,
        /// The body's length.
        len: usize,
    },
    /// A string that is not UTF-8.
    #[error("`{field}` at byte {at} is not UTF-8")]
    BadUtf8 {
        /// The field being read.
        field: &'static str,
        /// Its offset in the body.
        at: usize,
    },
}

/// The padding that brings offset `at` to a multiple of `align` (a power of two): CDR aligns
/// each number to its size, counted from the body's first byte.
#[inline]
fn padding(at: usize, align: usize) -> usize {
    at.wrapping_neg() & (align - 1)
}

/// Where an encoding goes: a buffer, or a counter that sizes the buffer first.
pub trait CdrSink {
    /// Bytes written so far (CDR aligns relative to the body's start).
    fn position(&self) -> usize;
    /// Appends `bytes`.
    fn put(&mut self, bytes: &[u8]);
    /// Appends `n` zero bytes (padding).
    fn zeros(&mut self, n: usize);

    /// Pads to a multiple of `align` (a power of two).
    #[inline]
    fn align(&mut self, align: usize) {
        let pad = padding(self.position(), align);
        if pad > 0 {
            self.zeros(pad);
        }
    }
    /// An `int32`.
    #[inline]
    fn i32(&mut self, v: i32) {
        self.align(4);
        self.put(&v.to_le_bytes());
    }
    /// A `uint32` (also every sequence's and string's length).
    #[inline]
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.put(&v.to_le_bytes());
    }
    /// A `string`: its length with the terminating NUL, its bytes, the NUL.
    #[inline]
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.put(s.as_bytes());
        self.put(&[0]);
    }
    /// A `float64[]`: its length, then (aligned to 8 if any) the numbers.
    #[inline]
    fn f64_seq(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        if !v.is_empty() {
            self.align(8);
            for x in v {
                self.put(&x.to_le_bytes());
            }
        }
    }
    /// A `string[]`.
    #[inline]
    fn string_seq(&mut self, v: &[String]) {
        self.u32(v.len() as u32);
        for s in v {
            self.string(s);
        }
    }
}

/// Counts the bytes an encoding takes.
#[derive(Debug, Default)]
pub struct CdrCounter(pub usize);

impl CdrSink for CdrCounter {
    #[inline]
    fn position(&self) -> usize {
        self.0
    }
    #[inline]
    fn put(&mut self, bytes: &[u8]) {
        self.0 += bytes.len();
    }
    #[inline]
    fn zeros(&mut self, n: usize) {
        self.0 += n;
    }
}

impl CdrSink for Vec<u8> {
    #[inline]
    fn position(&self) -> usize {
        self.len()
    }
    #[inline]
    fn put(&mut self, bytes: &[u8]) {
        self.extend_from_slice(bytes);
    }
    #[inline]
    fn zeros(&mut self, n: usize) {
        self.resize(self.len() + n, 0);
    }
}

/// Reads a CDR body from its first byte.
#[derive(Debug)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    at: usize,
}

impl<'a> CdrReader<'a> {
    /// A reader at the start of `body`.
    #[inline]
    pub fn new(body: &'a [u8]) -> Self {
        CdrReader { body, at: 0 }
    }

    #[inline]
    fn take(&mut self, field: &'static str, need: usize) -> Result<&'a [u8], CdrError> {
        match self
            .at
            .checked_add(need)
            .and_then(|end| Some((end, self.body.get(self.at..end)?)))
        {
            Some((end, bytes)) => {
                self.at = end;
                Ok(bytes)
            }
            None => Err(self.truncated(field, need)),
        }
    }

    #[cold]
    fn truncated(&self, field: &'static str, need: usize) -> CdrError {
        CdrError::Truncated {
            field,
            at: self.at,
            need,
            len: self.body.len(),
        }
    }

    #[inline]
    fn align(&mut self, field: &'static str, align: usize) -> Result<(), CdrError> {
        let pad = padding(self.at, align);
        self.take(field, pad).map(drop)
    }

    #[inline]
    fn four(&mut self, field: &'static str) -> Result<[u8; 4], CdrError> {
        let pad = padding(self.at, 4);
        let b = self.take(field, pad + 4)?;
        Ok([b[pad], b[pad + 1], b[pad + 2], b[pad + 3]])
    }

    /// An `int32`.
    #[inline]
    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrError> {
        self.four(field).map(i32::from_le_bytes)
    }

    /// A `uint32`.
    #[inline]
    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        self.four(field).map(u32::from_le_bytes)
    }

    /// A `string`. As the serde path: the length counts a terminating byte, which is
    /// dropped (a length of 0 is an empty string).
    #[inline]
    pub fn string(&mut self, field: &'static str) -> Result<String, CdrError> {
        let len = self.u32(field)? as usize;
        let at = self.at;
        let bytes = self.take(field, len)?;
        let text = bytes.split_last().map_or(bytes, |(_, text)| text);
        if text.is_ascii() {
            // Joint names are ASCII: a word-at-a-time check instead of the UTF-8 decoder.
            // SAFETY: ASCII is UTF-8.
            return Ok(unsafe { std::str::from_utf8_unchecked(text) }.to_owned());
        }
        match std::str::from_utf8(text) {
            Ok(s) => Ok(s.to_owned()),
            Err(_) => Err(CdrError::BadUtf8 { field, at }),
        }
    }

    /// A `float64[]`; the body must hold all of it before anything is allocated.
    #[inline]
    pub fn f64_seq(&mut self, field: &'static str) -> Result<Vec<f64>, CdrError> {
        let n = self.u32(field)? as usize;
        if n == 0 {
            return Ok(Vec::new());
        }
        self.align(field, 8)?;
        let bytes = self.take(field, n.saturating_mul(8))?;
        Ok(bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
            .collect())
    }

    /// A `string[]`; each string takes at least 4 bytes, which bounds what is allocated.
    #[inline]
    pub fn string_seq(&mut self, field: &'static str) -> Result<Vec<String>, CdrError> {
        let n = self.u32(field)? as usize;
        let left = self.body.len().saturating_sub(self.at);
        if n.saturating_mul(4) > left {
            return Err(self.truncated(field, n.saturating_mul(4)));
        }
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            out.push(self.string(field)?);
        }
        Ok(out)
    }
}

/// A message with a hand-written CDR codec.
pub trait FastCdr: Sized {
    /// Writes the body's fields in IDL order.
    fn write_cdr<S: CdrSink>(&self, out: &mut S);
    /// Reads the fields in IDL order.
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// The CDR body, in a buffer of exactly its size.
    #[inline]
    fn to_cdr_body(&self) -> Vec<u8> {
        let mut size = CdrCounter::default();
        self.write_cdr(&mut size);
        let mut out = Vec::with_capacity(size.0);
        self.write_cdr(&mut out);
        out
    }

    /// The message from a CDR body (bytes after it are ignored, as on the serde path).
    #[inline]
    fn from_cdr_body(body: &[u8]) -> Result<Self, CdrError> {
        Self::read_cdr(&mut CdrReader::new(body))
    }
}

impl FastCdr for Time {
    #[inline]
    fn write_cdr<S: CdrSink>(&self, out: &mut S) {
        out.i32(self.sec);
        out.u32(self.nanosec);
    }
    #[inline]
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Time {
            sec: r.i32("header.stamp.sec")?,
            nanosec: r.u32("header.stamp.nanosec")?,
        })
    }
}

impl FastCdr for Header {
    #[inline]
    fn write_cdr<S: CdrSink>(&self, out: &mut S) {
        self.stamp.write_cdr(out);
        out.string(&self.frame_id);
    }
    #[inline]
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Header {
            stamp: Time::read_cdr(r)?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

impl FastCdr for JointState {
    #[inline]
    fn write_cdr<S: CdrSink>(&self, out: &mut S) {
        self.header.write_cdr(out);
        out.string_seq(&self.name);
        out.f64_seq(&self.position);
        out.f64_seq(&self.velocity);
        out.f64_seq(&self.effort);
    }
    #[inline]
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(JointState {
            header: Header::read_cdr(r)?,
            name: r.string_seq("name")?,
            position: r.f64_seq("position")?,
            velocity: r.f64_seq("velocity")?,
            effort: r.f64_seq("effort")?,
        })
    }
}

impl FastCdr for MotorVoltage {
    #[inline]
    fn write_cdr<S: CdrSink>(&self, out: &mut S) {
        self.header.write_cdr(out);
        out.string_seq(&self.name);
        out.f64_seq(&self.volts);
    }
    #[inline]
    fn read_cdr(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(MotorVoltage {
            header: Header::read_cdr(r)?,
            name: r.string_seq("name")?,
            volts: r.f64_seq("volts")?,
        })
    }
}
