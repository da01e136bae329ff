//! Consistent Overhead Byte Stuffing (COBS): removes every 0x00 from a frame so that 0x00
//! can delimit frames on the wire.

use crate::DriverError;

/// Worst-case COBS output length for `n` input bytes (without the delimiter).
///
/// # Examples
/// ```
/// # use hoppy_driver_node::protocol::cobs::max_encoded_len;
/// assert_eq!(max_encoded_len(0), 1);
/// assert_eq!(max_encoded_len(32), 33);
/// assert_eq!(max_encoded_len(253), 254);
/// assert_eq!(max_encoded_len(254), 256); // a full 0xFF block, then an empty one
/// assert_eq!(max_encoded_len(255), 257);
/// ```
pub const fn max_encoded_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// Appends the COBS encoding of `src` to `out` (no delimiter).
///
/// # Examples
/// ```
/// # use hoppy_driver_node::protocol::cobs::encode;
/// let mut out = Vec::new();
/// encode(&[0x11, 0x00, 0x22], &mut out);
/// assert_eq!(out, [0x02, 0x11, 0x02, 0x22]);
/// ```
pub fn encode(src: &[u8], out: &mut Vec<u8>) {
    let mut code_idx = out.len();
    out.push(0);
    let mut code: u8 = 1;
    for &b in src {
        if b == 0 {
            out[code_idx] = code;
            code_idx = out.len();
            out.push(0);
            code = 1;
        } else {
            out.push(b);
            code += 1;
            if code == 0xFF {
                out[code_idx] = code;
                code_idx = out.len();
                out.push(0);
                code = 1;
            }
        }
    }
    out[code_idx] = code;
}

/// Decodes one COBS block (the bytes between two delimiters) into `out` (cleared first).
///
/// # Errors
/// [`DriverError::Cobs`] if a code byte is zero or points past the end of `src`.
///
/// # Examples
/// ```
/// # use hoppy_driver_node::protocol::cobs::decode;
/// let mut out = Vec::new();
/// decode(&[0x02, 0x11, 0x02, 0x22], &mut out).unwrap();
/// assert_eq!(out, [0x11, 0x00, 0x22]);
/// assert!(decode(&[0x05, 0x11], &mut out).is_err());
/// ```
pub fn decode(src: &[u8], out: &mut Vec<u8>) -> Result<(), DriverError> {
    out.clear();
    let mut i = 0;
    while i < src.len() {
        let code = src[i];
        if code == 0 {
            return Err(DriverError::Cobs { offset: i, code });
        }
        let n = usize::from(code) - 1;
        let start = i + 1;
        let end = start + n;
        if end > src.len() {
            return Err(DriverError::Cobs { offset: i, code });
        }
        out.extend_from_slice(&src[start..end]);
        i = end;
        if code != 0xFF && i < src.len() {
            out.push(0);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_vectors() {
        // Vectors from the COBS paper's examples.
        let cases: &[(&[u8], &[u8])] = &[
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (raw, enc) in cases {
            let mut out = Vec::new();
            encode(raw, &mut out);
            assert_eq!(&out[..], *enc, "encode {raw:02x?}");
            let mut back = Vec::new();
            decode(enc, &mut back).unwrap();
            assert_eq!(&back[..], *raw, "decode {enc:02x?}");
        }
    }

    #[test]
    fn long_run_without_zero() {
        let raw: Vec<u8> = (1..=254u8).collect();
        let mut out = Vec::new();
        encode(&raw, &mut out);
        assert_eq!(out[0], 0xFF);
        assert_eq!(out.len(), max_encoded_len(raw.len()));
        let mut back = Vec::new();
        decode(&out, &mut back).unwrap();
        assert_eq!(back, raw);
    }

    proptest! {
        #[test]
        fn roundtrip_and_no_zero(raw in proptest::collection::vec(any::<u8>(), 0..700)) {
            let mut out = Vec::new();
            encode(&raw, &mut out);
            prop_assert!(!out.contains(&0));
            prop_assert!(out.len() <= max_encoded_len(raw.len()));
            let mut back = Vec::new();
            decode(&out, &mut back).unwrap();
            prop_assert_eq!(back, raw);
        }

        #[test]
        fn decode_never_panics(raw in proptest::collection::vec(any::<u8>(), 0..300)) {
            let mut back = Vec::new();
            let _ = decode(&raw, &mut back);
        }
    }
}
