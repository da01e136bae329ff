//! Samples as CDR the way DDS carries them and rosbag2 stores them: little endian, after the
//! 4-byte encapsulation header.

use serde::Serialize;

use crate::error::{Result, RosError};

/// The encapsulation header of plain little-endian CDR (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encodes `msg` as CDR little endian with its encapsulation header.
pub fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>> {
    let body =
        cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg).map_err(|e| RosError::Cdr {
            type_name: std::any::type_name::<T>().to_string(),
            reason: e.to_string(),
        })?;
    let mut out = Vec::with_capacity(CDR_LE_HEADER.len() + body.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend(body);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::std_msgs::Float64;

    #[test]
    fn a_sample_is_the_header_then_its_little_endian_body() {
        let cdr = to_cdr(&Float64 { data: 1.5 }).expect("encode");
        assert_eq!(&cdr[..4], &CDR_LE_HEADER);
        assert_eq!(&cdr[4..], &1.5f64.to_le_bytes());
    }
}
