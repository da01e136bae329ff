//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in the protocol, the driver core and the transports.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum DriverError {
    /// A COBS code byte is zero or points past the end of the block.
    #[error("invalid COBS stuffing: code {code:#04x} at offset {offset}")]
    Cobs {
        /// Offset of the bad code byte in the block.
        offset: usize,
        /// The code byte.
        code: u8,
    },
    /// The unstuffed frame is shorter than it must be.
    #[error("truncated frame: {len} bytes, need at least {min}")]
    Truncated {
        /// Unstuffed length.
        len: usize,
        /// Minimum length.
        min: usize,
    },
    /// CRC mismatch.
    #[error("CRC mismatch: frame says {saved:#06x}, calculated {calculated:#06x}")]
    Crc {
        /// CRC carried by the frame.
        saved: u16,
        /// CRC computed over the received bytes.
        calculated: u16,
    },
    /// The peer speaks another protocol version.
    #[error("protocol version {got}, expected {expected}")]
    Version {
        /// Version in the frame header.
        got: u8,
        /// Our version.
        expected: u8,
    },
    /// Unknown frame kind.
    #[error("unknown frame kind {kind:#04x}")]
    UnknownKind {
        /// The kind byte.
        kind: u8,
    },
    /// Payload length does not match the kind.
    #[error("frame kind {kind:#04x} has a {len}-byte payload, expected {expected}")]
    Length {
        /// The kind byte.
        kind: u8,
        /// Payload length received.
        len: usize,
        /// Payload length of that kind.
        expected: usize,
    },
    /// More than `limit` bytes without a delimiter.
    #[error("frame longer than {limit} bytes without delimiter")]
    Oversized {
        /// The limit.
        limit: usize,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParam {
        /// Parameter name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The serial port or pseudo-terminal failed.
    #[error("port {path}: {reason}")]
    Port {
        /// Port path.
        path: String,
        /// The OS or library message.
        reason: String,
    },
    /// The port is not open (lost, reconnecting).
    #[error("port not connected")]
    NotConnected,
    /// The handshake failed or timed out.
    #[error("handshake failed: {reason}")]
    Handshake {
        /// Why.
        reason: String,
    },
    /// A request (enable, calibrate) was refused.
    #[error("refused: {reason}")]
    Refused {
        /// Why.
        reason: String,
    },
}
