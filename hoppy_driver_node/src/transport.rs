//! Byte transports to the microcontroller: a trait, the `serialport` implementation (with
//! Linux low-latency settings) and the reconnect backoff.

use crate::DriverError;
use std::io::{Read, Write};
use std::time::Duration;
use tracing::debug;

/// A connected byte stream.
pub trait Transport: Send {
    /// Reads what is available, waiting at most the transport's read timeout. `Ok(0)` means
    /// nothing arrived in time; an error means the link is gone.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, DriverError>;
    /// Writes all bytes; an error means the link is gone.
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), DriverError>;
}

/// Opens transports (called again after each loss).
pub trait Connector: Send {
    /// The transport type.
    type Port: Transport;
    /// Tries to open the link once.
    fn connect(&mut self) -> Result<Self::Port, DriverError>;
    /// What is being opened (for logs).
    fn describe(&self) -> String;
}

/// A serial port (or pseudo-terminal) opened with `serialport`.
pub struct SerialTransport {
    port: serialport::TTYPort,
    path: String,
}

impl std::fmt::Debug for SerialTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialTransport")
            .field("path", &self.path)
            .finish()
    }
}

fn port_err(path: &str, e: impl std::fmt::Display) -> DriverError {
    DriverError::Port {
        path: path.to_string(),
        reason: e.to_string(),
    }
}

impl SerialTransport {
    /// Opens `path` at `baud` 8N1, no flow control, with a read timeout, and asks the kernel
    /// for low latency (ignored where unsupported, e.g. on a pseudo-terminal).
    ///
    /// # Errors
    /// [`DriverError::Port`] if the port cannot be opened.
    pub fn open(path: &str, baud: u32, read_timeout: Duration) -> Result<Self, DriverError> {
        let port = serialport::new(path, baud)
            .timeout(read_timeout)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .open_native()
            .map_err(|e| port_err(path, e))?;
        match set_low_latency(&port) {
            Ok(()) => debug!(path, "ASYNC_LOW_LATENCY set"),
            Err(e) => debug!(path, %e, "low-latency mode not available (fine on a pty)"),
        }
        Ok(Self {
            port,
            path: path.to_string(),
        })
    }
}

impl Transport for SerialTransport {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, DriverError> {
        match self.port.read(buf) {
            Ok(0) => Err(port_err(&self.path, "end of file (port closed)")),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(port_err(&self.path, e)),
        }
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<(), DriverError> {
        self.port
            .write_all(bytes)
            .map_err(|e| port_err(&self.path, e))
    }
}

/// Linux `struct serial_struct` (include/uapi/linux/serial.h).
#[cfg(target_os = "linux")]
#[repr(C)]
#[derive(Default)]
struct SerialStruct {
    kind: libc::c_int,
    line: libc::c_int,
    port: libc::c_uint,
    irq: libc::c_int,
    flags: libc::c_int,
    xmit_fifo_size: libc::c_int,
    custom_divisor: libc::c_int,
    baud_base: libc::c_int,
    close_delay: libc::c_ushort,
    io_type: libc::c_char,
    reserved_char: libc::c_char,
    hub6: libc::c_int,
    closing_wait: libc::c_ushort,
    closing_wait2: libc::c_ushort,
    iomem_base: usize,
    iomem_reg_shift: libc::c_ushort,
    port_high: libc::c_uint,
    iomap_base: libc::c_ulong,
}

/// `ASYNC_LOW_LATENCY` (include/uapi/linux/tty_flags.h): for USB serial bridges like the
/// LaunchPad's FTDI this sets the 1 ms latency timer instead of the default 16 ms.
#[cfg(target_os = "linux")]
const ASYNC_LOW_LATENCY: libc::c_int = 1 << 13;

#[cfg(target_os = "linux")]
fn set_low_latency(port: &serialport::TTYPort) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    let fd = port.as_raw_fd();
    let mut ss = SerialStruct::default();
    // SAFETY: TIOCGSERIAL writes one `struct serial_struct` into the pointer, which points to
    // a live, properly sized and aligned #[repr(C)] value; `fd` is open for the whole call.
    let r = unsafe { libc::ioctl(fd, libc::TIOCGSERIAL, &mut ss as *mut SerialStruct) };
    if r != 0 {
        return Err(std::io::Error::last_os_error());
    }
    ss.flags |= ASYNC_LOW_LATENCY;
    // SAFETY: as above; TIOCSSERIAL only reads the struct.
    let r = unsafe { libc::ioctl(fd, libc::TIOCSSERIAL, &ss as *const SerialStruct) };
    if r != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn set_low_latency(_port: &serialport::TTYPort) -> std::io::Result<()> {
    Err(std::io::Error::other("not supported on this OS"))
}

/// Opens a [`SerialTransport`] by path (a symlink is followed at each attempt, so a fake
/// microcontroller can move to a new pseudo-terminal behind the same link).
#[derive(Debug, Clone)]
pub struct SerialConnector {
    /// Port path.
    pub path: String,
    /// Baud rate.
    pub baud: u32,
    /// Read timeout.
    pub read_timeout: Duration,
}

impl Connector for SerialConnector {
    type Port = SerialTransport;

    fn connect(&mut self) -> Result<SerialTransport, DriverError> {
        SerialTransport::open(&self.path, self.baud, self.read_timeout)
    }

    fn describe(&self) -> String {
        format!("{} @ {} baud", self.path, self.baud)
    }
}

/// Exponential reconnect backoff: `min`, 2 `min`, 4 `min`... capped at `max`; reset on
/// success.
#[derive(Debug, Clone, Copy)]
pub struct Backoff {
    min_ms: u64,
    max_ms: u64,
    next_ms: u64,
}

impl Backoff {
    /// A backoff between `min_ms` and `max_ms`.
    pub fn new(min_ms: u64, max_ms: u64) -> Self {
        let min_ms = min_ms.max(1);
        Self {
            min_ms,
            max_ms: max_ms.max(min_ms),
            next_ms: min_ms,
        }
    }

    /// The delay before the next attempt, ms; doubles the one after.
    ///
    /// # Examples
    /// ```
    /// # use hoppy_driver_node::transport::Backoff;
    /// let mut b = Backoff::new(50, 300);
    /// assert_eq!([b.next_delay_ms(), b.next_delay_ms(), b.next_delay_ms(), b.next_delay_ms()], [50, 100, 200, 300]);
    /// b.reset();
    /// assert_eq!(b.next_delay_ms(), 50);
    /// ```
    pub fn next_delay_ms(&mut self) -> u64 {
        let d = self.next_ms;
        self.next_ms = (self.next_ms.saturating_mul(2)).min(self.max_ms);
        d
    }

    /// After a successful connection.
    pub fn reset(&mut self) {
        self.next_ms = self.min_ms;
    }
}
