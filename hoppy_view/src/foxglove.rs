//! The Foxglove WebSocket protocol, version 1 (subprotocol `foxglove.websocket.v1`), server
//! side, as far as a read-only live source needs it: `serverInfo`, `advertise`,
//! `subscribe`/`unsubscribe`, binary message-data frames and the `time` capability.
//! Pure functions; the socket loop lives in [`crate::server`].

use serde::Deserialize;
use serde_json::json;

use crate::hub::Channel;

/// The WebSocket subprotocol name.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Binary opcode of a message-data frame.
pub const OP_MESSAGE_DATA: u8 = 0x01;
/// Binary opcode of a time frame.
pub const OP_TIME: u8 = 0x02;

/// The `serverInfo` text message.
pub fn server_info(name: &str, session_id: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": ["time"],
        "supportedEncodings": [],
        "metadata": {},
        "sessionId": session_id,
    })
    .to_string()
}

/// The `advertise` text message for `channels` (encoding `cdr`, schema encoding `ros2msg`).
pub fn advertise(channels: &[Channel]) -> String {
    let list: Vec<serde_json::Value> = channels
        .iter()
        .map(|c| {
            json!({
                "id": c.id,
                "topic": c.topic,
                "encoding": "cdr",
                "schemaName": c.schema_name,
                "schema": c.schema,
                "schemaEncoding": "ros2msg",
            })
        })
        .collect();
    json!({ "op": "advertise", "channels": list }).to_string()
}

/// A `status` text message (level 0 info, 1 warning, 2 error).
pub fn status(level: u8, message: &str) -> String {
    json!({ "op": "status", "level": level, "message": message }).to_string()
}

/// A client request the server acts on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClientOp {
    /// `subscribe`: (subscription id, channel id) pairs.
    Subscribe(Vec<(u32, u32)>),
    /// `unsubscribe`: subscription ids.
    Unsubscribe(Vec<u32>),
    /// Any other op (ignored, named for the log).
    Other(String),
}

#[derive(Deserialize)]
struct Sub {
    id: u32,
    #[serde(rename = "channelId")]
    channel_id: u32,
}

#[derive(Deserialize)]
#[serde(tag = "op")]
enum Raw {
    #[serde(rename = "subscribe")]
    Subscribe { subscriptions: Vec<Sub> },
    #[serde(rename = "unsubscribe")]
    Unsubscribe {
        #[serde(rename = "subscriptionIds")]
        subscription_ids: Vec<u32>,
    },
}

/// Parses a client text message. `Err`: not JSON or a malformed known op.
pub fn parse_client(text: &str) -> Result<ClientOp, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let op = v
        .get("op")
        .and_then(|o| o.as_str())
        .ok_or("no op")?
        .to_string();
    if op != "subscribe" && op != "unsubscribe" {
        return Ok(ClientOp::Other(op));
    }
    match serde_json::from_value::<Raw>(v).map_err(|e| format!("{op}: {e}"))? {
        Raw::Subscribe { subscriptions } => Ok(ClientOp::Subscribe(
            subscriptions.iter().map(|s| (s.id, s.channel_id)).collect(),
        )),
        Raw::Unsubscribe { subscription_ids } => Ok(ClientOp::Unsubscribe(subscription_ids)),
    }
}

/// A message-data frame: opcode, subscription id (u32 LE), timestamp ns (u64 LE), payload.
pub fn message_data(subscription: u32, stamp_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(13 + payload.len());
    out.push(OP_MESSAGE_DATA);
    out.extend_from_slice(&subscription.to_le_bytes());
    out.extend_from_slice(&stamp_ns.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// A time frame: opcode, timestamp ns (u64 LE).
pub fn time(stamp_ns: u64) -> Vec<u8> {
    let mut out = Vec::with_capacity(9);
    out.push(OP_TIME);
    out.extend_from_slice(&stamp_ns.to_le_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn client_ops_parse_and_bad_ones_are_errors() {
        assert_eq!(
            parse_client(
                r#"{"op":"subscribe","subscriptions":[{"id":3,"channelId":1},{"id":4,"channelId":2}]}"#
            ),
            Ok(ClientOp::Subscribe(vec![(3, 1), (4, 2)]))
        );
        assert_eq!(
            parse_client(r#"{"op":"unsubscribe","subscriptionIds":[3]}"#),
            Ok(ClientOp::Unsubscribe(vec![3]))
        );
        assert_eq!(
            parse_client(r#"{"op":"getParameters","parameterNames":[]}"#),
            Ok(ClientOp::Other("getParameters".into()))
        );
        assert!(parse_client(r#"{"op":"subscribe","subscriptions":[{"id":-1}]}"#).is_err());
        assert!(parse_client("not json").is_err());
        assert!(parse_client(r#"{"no":"op"}"#).is_err());
    }

    #[test]
    fn frames_have_the_protocol_layout() {
        let f = message_data(0x0102_0304, 0x1122_3344_5566_7788, b"abc");
        assert_eq!(f[0], 1);
        assert_eq!(&f[1..5], &[4, 3, 2, 1]);
        assert_eq!(
            u64::from_le_bytes(f[5..13].try_into().unwrap()),
            0x1122_3344_5566_7788
        );
        assert_eq!(&f[13..], b"abc");
        assert_eq!(time(5), vec![2, 5, 0, 0, 0, 0, 0, 0, 0]);
        let ad: serde_json::Value = serde_json::from_str(&advertise(&[Channel {
            id: 1,
            topic: "/a".into(),
            schema_name: "std_msgs/msg/String".into(),
            schema: "string data".into(),
        }]))
        .unwrap();
        assert_eq!(ad["channels"][0]["encoding"], "cdr");
        assert_eq!(ad["channels"][0]["schemaEncoding"], "ros2msg");
    }
}
