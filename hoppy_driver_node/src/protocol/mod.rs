//! The HOPPY serial protocol (see `PROTOCOL.md`): frame types, COBS framing, CRC, and a
//! sans-io [`Decoder`]/[`Encoder`] pair that never touches a port.

pub mod cobs;
mod codec;
pub mod crc;
mod frame;

pub use codec::{encode_frame, Decoder, DecoderStats, Encoder};
pub use frame::{
    status, Command, DeviceInfo, EStop, Frame, Heartbeat, Hello, Payload, Sensor, FIRMWARE_ID_LEN,
};

/// Protocol version carried in every frame header.
pub const PROTOCOL_VERSION: u8 = 1;
/// Header length: version (u8), kind (u8), sequence number (u16 LE).
pub const HEADER_LEN: usize = 4;
/// CRC trailer length (CRC-16/CCITT-FALSE, little-endian).
pub const CRC_LEN: usize = 2;
/// Largest payload of any frame kind (bytes).
pub const MAX_PAYLOAD_LEN: usize = 28;
/// Largest unstuffed frame: header + payload + CRC.
pub const MAX_RAW_LEN: usize = HEADER_LEN + MAX_PAYLOAD_LEN + CRC_LEN;
/// Largest stuffed frame on the wire without its delimiter; the decoder drops longer runs.
pub const MAX_ENCODED_LEN: usize = cobs::max_encoded_len(MAX_RAW_LEN);
/// The frame delimiter.
pub const DELIMITER: u8 = 0x00;

/// Frame kind byte values.
pub mod kind {
    /// Sensor frame, microcontroller to host, 1 kHz.
    pub const SENSOR: u8 = 0x01;
    /// Motor command, host to microcontroller.
    pub const COMMAND: u8 = 0x02;
    /// Handshake request, host to microcontroller.
    pub const HELLO: u8 = 0x10;
    /// Handshake reply, microcontroller to host.
    pub const DEVICE_INFO: u8 = 0x11;
    /// Link keep-alive, either direction.
    pub const HEARTBEAT: u8 = 0x20;
    /// Software e-stop engage/release, host to microcontroller.
    pub const ESTOP: u8 = 0x30;
}
