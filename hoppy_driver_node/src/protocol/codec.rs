//! Sans-io encoder and decoder: bytes in, frames out, no port code (style rule 9).

use super::{cobs, crc::crc16, Frame, Payload, CRC_LEN, DELIMITER, HEADER_LEN, MAX_ENCODED_LEN};
use super::{MAX_RAW_LEN, PROTOCOL_VERSION};
use crate::DriverError;
use serde::Serialize;

/// Appends one complete wire frame (COBS-stuffed header + payload + CRC, then the 0x00
/// delimiter) to `out`.
///
/// # Examples
/// ```
/// # use hoppy_driver_node::protocol::{encode_frame, Decoder, EStop, Frame, Payload};
/// let frame = Frame { seq: 7, payload: Payload::EStop(EStop { engage: 1 }) };
/// let mut wire = Vec::new();
/// encode_frame(&frame, &mut wire);
/// assert_eq!(wire.last(), Some(&0));
/// let mut dec = Decoder::new();
/// dec.push(&wire);
/// assert_eq!(dec.next_frame().unwrap().unwrap(), frame);
/// assert!(dec.next_frame().is_none());
/// ```
pub fn encode_frame(frame: &Frame, out: &mut Vec<u8>) {
    let mut raw = Vec::with_capacity(MAX_RAW_LEN);
    raw.push(PROTOCOL_VERSION);
    raw.push(frame.payload.kind());
    raw.extend_from_slice(&frame.seq.to_le_bytes());
    frame.payload.write(&mut raw);
    let crc = crc16(&raw);
    raw.extend_from_slice(&crc.to_le_bytes());
    cobs::encode(&raw, out);
    out.push(DELIMITER);
}

/// Stamps outgoing payloads with consecutive sequence numbers.
#[derive(Debug, Clone, Default)]
pub struct Encoder {
    next_seq: u16,
}

impl Encoder {
    /// A new encoder whose first frame has sequence number 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends `payload` as the next frame to `out`; returns the sequence number used.
    pub fn encode(&mut self, payload: Payload, out: &mut Vec<u8>) -> u16 {
        let seq = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        encode_frame(&Frame { seq, payload }, out);
        seq
    }

    /// The sequence number the next frame will carry.
    pub fn next_seq(&self) -> u16 {
        self.next_seq
    }
}

/// What the decoder has seen, cumulative since creation or [`Decoder::reset_stats`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct DecoderStats {
    /// Bytes pushed.
    pub bytes: u64,
    /// Valid frames returned.
    pub frames: u64,
    /// Blocks whose COBS stuffing was invalid (garbage, or bytes lost mid-frame).
    pub cobs: u64,
    /// Frames whose CRC did not match.
    pub crc: u64,
    /// Frames shorter than header + CRC, or shorter than their kind's payload.
    pub truncated: u64,
    /// Runs of more than [`MAX_ENCODED_LEN`] bytes without a delimiter (dropped).
    pub oversized: u64,
    /// CRC-valid frames with a wrong version, an unknown kind or an over-long payload.
    pub malformed: u64,
    /// Frames missing according to sequence-number gaps.
    pub lost: u64,
    /// Backward sequence jumps (sender restarted, or duplicates), resynchronised.
    pub seq_resets: u64,
}

impl DecoderStats {
    /// All rejected blocks: COBS + CRC + truncated + oversized + malformed.
    pub fn rejected(&self) -> u64 {
        self.cobs + self.crc + self.truncated + self.oversized + self.malformed
    }
}

/// Sans-io frame decoder: [`push`](Self::push) bytes as they arrive, then call
/// [`next_frame`](Self::next_frame) until it returns `None`.
///
/// Resynchronises on the next 0x00 after any error. Holds at most [`MAX_ENCODED_LEN`]
/// bytes of a partial frame; unread pushed bytes are buffered until `next_frame` consumes
/// them.
#[derive(Debug, Clone, Default)]
pub struct Decoder {
    input: Vec<u8>,
    pos: usize,
    block: Vec<u8>,
    raw: Vec<u8>,
    discarding: bool,
    last_seq: Option<u16>,
    stats: DecoderStats,
}

impl Decoder {
    /// A new, empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Buffers received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.pos > 0 {
            self.input.drain(..self.pos);
            self.pos = 0;
        }
        self.input.extend_from_slice(bytes);
        self.stats.bytes += bytes.len() as u64;
    }

    /// The next valid frame or error, `None` once the buffered bytes hold no complete frame.
    pub fn next_frame(&mut self) -> Option<Result<Frame, DriverError>> {
        while self.pos < self.input.len() {
            let b = self.input[self.pos];
            self.pos += 1;
            if b == DELIMITER {
                if self.discarding {
                    self.discarding = false;
                    self.block.clear();
                    continue;
                }
                if self.block.is_empty() {
                    continue;
                }
                let result = self.decode_block();
                self.block.clear();
                return Some(result);
            }
            if self.discarding {
                continue;
            }
            if self.block.len() >= MAX_ENCODED_LEN {
                self.discarding = true;
                self.block.clear();
                self.stats.oversized += 1;
                return Some(Err(DriverError::Oversized {
                    limit: MAX_ENCODED_LEN,
                }));
            }
            self.block.push(b);
        }
        None
    }

    /// Counters so far.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Zeroes the counters (the partial frame and sequence tracking are kept).
    pub fn reset_stats(&mut self) {
        self.stats = DecoderStats::default();
    }

    /// Drops any partial frame and the sequence history (e.g. after a reconnect).
    pub fn reset_stream(&mut self) {
        self.input.clear();
        self.pos = 0;
        self.block.clear();
        self.discarding = false;
        self.last_seq = None;
    }

    fn decode_block(&mut self) -> Result<Frame, DriverError> {
        if let Err(e) = cobs::decode(&self.block, &mut self.raw) {
            self.stats.cobs += 1;
            return Err(e);
        }
        let raw = &self.raw;
        if raw.len() < HEADER_LEN + CRC_LEN {
            self.stats.truncated += 1;
            return Err(DriverError::Truncated {
                len: raw.len(),
                min: HEADER_LEN + CRC_LEN,
            });
        }
        let body = &raw[..raw.len() - CRC_LEN];
        let saved = u16::from_le_bytes([raw[raw.len() - 2], raw[raw.len() - 1]]);
        let calculated = crc16(body);
        if saved != calculated {
            self.stats.crc += 1;
            return Err(DriverError::Crc { saved, calculated });
        }
        if body[0] != PROTOCOL_VERSION {
            self.stats.malformed += 1;
            return Err(DriverError::Version {
                got: body[0],
                expected: PROTOCOL_VERSION,
            });
        }
        let kind = body[1];
        let seq = u16::from_le_bytes([body[2], body[3]]);
        let payload = match Payload::read(kind, &body[HEADER_LEN..]) {
            Ok(p) => p,
            Err(e) => {
                match e {
                    DriverError::Length { len, expected, .. } if len < expected => {
                        self.stats.truncated += 1
                    }
                    _ => self.stats.malformed += 1,
                }
                return Err(e);
            }
        };
        if let Some(last) = self.last_seq {
            let gap = seq.wrapping_sub(last.wrapping_add(1));
            if gap < 0x8000 {
                self.stats.lost += u64::from(gap);
            } else {
                self.stats.seq_resets += 1;
            }
        }
        self.last_seq = Some(seq);
        self.stats.frames += 1;
        Ok(Frame { seq, payload })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{Command, Heartbeat, Sensor};

    fn sensor(seq: u16) -> Frame {
        Frame {
            seq,
            payload: Payload::Sensor(Sensor {
                t_us: u32::from(seq) * 1000,
                hip_counts: -5,
                knee_counts: 300,
                ..Default::default()
            }),
        }
    }

    fn wire(frames: &[Frame]) -> Vec<u8> {
        let mut out = Vec::new();
        for f in frames {
            encode_frame(f, &mut out);
        }
        out
    }

    fn drain(dec: &mut Decoder) -> (Vec<Frame>, Vec<DriverError>) {
        let mut ok = Vec::new();
        let mut err = Vec::new();
        while let Some(r) = dec.next_frame() {
            match r {
                Ok(f) => ok.push(f),
                Err(e) => err.push(e),
            }
        }
        (ok, err)
    }

    #[test]
    fn byte_by_byte_equals_all_at_once() {
        let frames: Vec<Frame> = (0..5).map(sensor).collect();
        let bytes = wire(&frames);
        let mut dec = Decoder::new();
        let mut got = Vec::new();
        for b in &bytes {
            dec.push(std::slice::from_ref(b));
            got.extend(drain(&mut dec).0);
        }
        assert_eq!(got, frames);
        assert_eq!(dec.stats().frames, 5);
        assert_eq!(dec.stats().lost, 0);
    }

    #[test]
    fn crc_error_is_counted_and_next_frame_survives() {
        let mut bytes = wire(&[sensor(1)]);
        bytes[5] ^= 0x40; // flip a payload bit (never creates a 0x00 here)
        assert_ne!(bytes[5], 0);
        bytes.extend(wire(&[sensor(2)]));
        let mut dec = Decoder::new();
        dec.push(&bytes);
        let (ok, err) = drain(&mut dec);
        assert_eq!(ok, vec![sensor(2)]);
        assert!(matches!(
            err[..],
            [DriverError::Crc { .. }] | [DriverError::Cobs { .. }]
        ));
        assert_eq!(dec.stats().rejected(), 1);
    }

    #[test]
    fn sequence_gaps_count_lost_frames_and_restarts() {
        let bytes = wire(&[sensor(10), sensor(11), sensor(15), sensor(3), sensor(4)]);
        let mut dec = Decoder::new();
        dec.push(&bytes);
        let (ok, _) = drain(&mut dec);
        assert_eq!(ok.len(), 5);
        assert_eq!(dec.stats().lost, 3);
        assert_eq!(dec.stats().seq_resets, 1);
    }

    #[test]
    fn sequence_wraps_without_loss() {
        let bytes = wire(&[sensor(65534), sensor(65535), sensor(0), sensor(1)]);
        let mut dec = Decoder::new();
        dec.push(&bytes);
        drain(&mut dec);
        assert_eq!(dec.stats().lost, 0);
        assert_eq!(dec.stats().seq_resets, 0);
    }

    #[test]
    fn oversized_run_is_dropped_until_delimiter() {
        let mut bytes = vec![0x55u8; MAX_ENCODED_LEN * 3];
        bytes.push(0);
        let good = Frame {
            seq: 1,
            payload: Payload::Heartbeat(Heartbeat { t_us: 9, state: 1 }),
        };
        bytes.extend(wire(&[good]));
        let mut dec = Decoder::new();
        dec.push(&bytes);
        let (ok, err) = drain(&mut dec);
        assert_eq!(ok, vec![good]);
        assert_eq!(
            err,
            vec![DriverError::Oversized {
                limit: MAX_ENCODED_LEN
            }]
        );
        assert_eq!(dec.stats().oversized, 1);
    }

    #[test]
    fn short_and_wrong_version_frames_are_classified() {
        // A 3-byte block: too short for header + CRC.
        let mut bytes = Vec::new();
        cobs::encode(&[1, 2, 3], &mut bytes);
        bytes.push(0);
        // A CRC-valid frame with version 9.
        let mut raw = vec![9u8, 0x20, 0, 0, 1, 2, 3, 4, 5];
        let crc = crc16(&raw);
        raw.extend_from_slice(&crc.to_le_bytes());
        cobs::encode(&raw, &mut bytes);
        bytes.push(0);
        // A CRC-valid command frame one byte short.
        let mut raw = vec![
            PROTOCOL_VERSION,
            super::super::kind::COMMAND,
            0,
            0,
            1,
            2,
            3,
            4,
            5,
            6,
            7,
            8,
        ];
        let crc = crc16(&raw);
        raw.extend_from_slice(&crc.to_le_bytes());
        cobs::encode(&raw, &mut bytes);
        bytes.push(0);
        let mut dec = Decoder::new();
        dec.push(&bytes);
        let (ok, err) = drain(&mut dec);
        assert!(ok.is_empty());
        assert_eq!(
            err,
            vec![
                DriverError::Truncated { len: 3, min: 6 },
                DriverError::Version {
                    got: 9,
                    expected: 1
                },
                DriverError::Length {
                    kind: 2,
                    len: 8,
                    expected: 9
                },
            ]
        );
        assert_eq!(dec.stats().truncated, 2);
        assert_eq!(dec.stats().malformed, 1);
    }

    #[test]
    fn encoder_numbers_frames() {
        let mut enc = Encoder::new();
        let mut out = Vec::new();
        let c = Payload::Command(Command::default());
        assert_eq!(enc.encode(c, &mut out), 0);
        assert_eq!(enc.encode(c, &mut out), 1);
        assert_eq!(enc.next_seq(), 2);
        let mut dec = Decoder::new();
        dec.push(&out);
        let (ok, _) = drain(&mut dec);
        assert_eq!(ok.iter().map(|f| f.seq).collect::<Vec<_>>(), vec![0, 1]);
    }
}
