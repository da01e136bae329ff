//! Samples as CDR the way DDS carries them and rosbag2 stores them: little endian, after the
//! 4-byte encapsulation header.

use std::sync::Once;

use hoppy_msgs::cdr::FastCdr;
use hoppy_msgs::sensor_msgs::JointState;
use hoppy_msgs::{MotorVoltage, RosMessage};
use serde::Serialize;

use crate::error::{Result, RosError};

/// The encapsulation header of plain little-endian CDR (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encodes `msg` as CDR little endian with its encapsulation header, as a DDS writer does
/// (through RustDDS's encoder, so a type with a registered codec uses it: the same bytes).
pub fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>> {
    use rustdds::no_key::SerializerAdapter;
    let body = <rustdds::CDRSerializerAdapter<T, byteorder::LittleEndian> as SerializerAdapter<
        T,
    >>::to_bytes(msg)
    .map_err(|e| RosError::Cdr {
        type_name: std::any::type_name::<T>().to_string(),
        reason: e.to_string(),
    })?;
    let mut out = Vec::with_capacity(CDR_LE_HEADER.len() + body.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Hands RustDDS the hand-written codecs of [`hoppy_msgs::cdr`] for the messages of the
/// 1 kHz loop (`JointState`, `MotorVoltage`), once per process (RustDDS change 27): their
/// samples are then encoded and decoded without serde, with the same bytes. Every node
/// calls it when it is built; other types, and big-endian samples, keep the serde path.
pub fn register_fast_codecs() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        register::<JointState>();
        register::<MotorVoltage>();
    });
}

fn register<T: RosMessage + FastCdr>() {
    let codec = rustdds::FastCdrCodec::<T> {
        encode: T::to_cdr_body,
        decode: |body| T::from_cdr_body(body).map_err(|e| format!("{}: {e}", T::TYPE_NAME)),
    };
    if !rustdds::register_fast_cdr(codec) {
        tracing::warn!(
            type_name = T::TYPE_NAME,
            "no room for its CDR codec: serde is used"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::std_msgs::Float64;

    use rustdds::no_key::{Decode, DefaultDecoder, SerializerAdapter};
    use rustdds::{CDRDeserializerAdapter, CDRSerializerAdapter, RepresentationIdentifier};

    fn joint_state() -> JointState {
        JointState {
            header: crate::msgs::std_msgs::Header::default(),
            name: vec!["hip_joint".into(), "knee_joint".into()],
            position: vec![0.5, f64::NAN],
            velocity: vec![1.0, -1.0],
            effort: vec![],
        }
    }

    fn rustdds_decode(body: &[u8], rep: RepresentationIdentifier) -> Result<JointState> {
        <CDRDeserializerAdapter<JointState> as DefaultDecoder<JointState>>::DECODER
            .decode_bytes(body, rep)
            .map_err(|e| RosError::Cdr {
                type_name: "JointState".into(),
                reason: e.to_string(),
            })
    }

    #[test]
    fn registered_codecs_are_what_rustdds_encodes_and_decodes_with() {
        register_fast_codecs();
        let msg = joint_state();
        let serde_body = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&msg).expect("serde");
        let body =
            <CDRSerializerAdapter<JointState> as SerializerAdapter<JointState>>::to_bytes(&msg)
                .expect("encode");
        assert_eq!(&body[..], &serde_body[..]);
        let back = rustdds_decode(&body, RepresentationIdentifier::CDR_LE).expect("decode");
        assert_eq!(
            to_cdr(&back).expect("encode"),
            to_cdr(&msg).expect("encode")
        );
        // A truncated sample's error is the hand-written decoder's: it names the type and
        // the field, where serde's says only that the input ended.
        let err = rustdds_decode(&body[..body.len() - 8], RepresentationIdentifier::CDR_LE)
            .expect_err("truncated");
        assert!(
            err.to_string()
                .contains("sensor_msgs/msg/JointState: the CDR body ends"),
            "{err}"
        );
        // Big-endian samples keep the serde path.
        let be = cdr_encoding::to_vec::<_, byteorder::BigEndian>(&msg).expect("serde");
        let back = rustdds_decode(&be, RepresentationIdentifier::CDR_BE).expect("decode BE");
        assert_eq!(back.name, msg.name);
    }

    #[test]
    fn a_sample_is_the_header_then_its_little_endian_body() {
        let cdr = to_cdr(&Float64 { data: 1.5 }).expect("encode");
        assert_eq!(&cdr[..4], &CDR_LE_HEADER);
        assert_eq!(&cdr[4..], &1.5f64.to_le_bytes());
    }
}
