//! The Foxglove WebSocket protocol (`foxglove.websocket.v1`) as far as the live view
//! speaks it: the server's JSON messages (`serverInfo`, `advertise`, `status`), the
//! client's (`subscribe`, `unsubscribe`) parsed and checked, and the binary `messageData`
//! frame. Pure: no sockets here.

use serde_json::{Value, json};

/// The WebSocket subprotocol the server negotiates.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// The opcode of a binary `messageData` frame (server to client).
pub const OP_MESSAGE_DATA: u8 = 0x01;

/// Bytes before the payload in a `messageData` frame: opcode, u32 subscription id, u64
/// receive timestamp.
pub const MESSAGE_DATA_HEADER: usize = 1 + 4 + 8;

/// `status` levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    Warning = 1,
    Error = 2,
}

/// The channel id advertised for the channel at `index` in [`fmc_record::CHANNELS`].
pub(crate) fn channel_id(index: usize) -> u32 {
    u32::try_from(index + 1).unwrap_or(u32::MAX)
}

/// The index in [`fmc_record::CHANNELS`] of an advertised channel id.
pub(crate) fn channel_index(id: u64) -> Option<usize> {
    let i = usize::try_from(id).ok()?.checked_sub(1)?;
    (i < fmc_record::CHANNELS.len()).then_some(i)
}

/// `serverInfo`: no optional capability (the server only publishes).
pub(crate) fn server_info(session_id: &str, metadata: &[(&str, String)]) -> String {
    let meta: serde_json::Map<String, Value> = metadata
        .iter()
        .map(|(k, v)| ((*k).to_string(), Value::from(v.as_str())))
        .collect();
    json!({
        "op": "serverInfo",
        "name": "fmc live view",
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": meta,
        "sessionId": session_id,
    })
    .to_string()
}

/// `advertise` of every channel of a recording: JSON messages, JSON Schema schemas.
pub(crate) fn advertise() -> String {
    let channels: Vec<Value> = fmc_record::CHANNELS
        .iter()
        .enumerate()
        .map(|(i, t)| {
            json!({
                "id": channel_id(i),
                "topic": t.topic,
                "encoding": "json",
                "schemaName": t.schema_name,
                "schema": t.schema,
                "schemaEncoding": "jsonschema",
            })
        })
        .collect();
    json!({"op": "advertise", "channels": channels}).to_string()
}

/// `status` with `level` and `message`.
pub(crate) fn status(level: Level, message: &str) -> String {
    json!({"op": "status", "level": level as u8, "message": message}).to_string()
}

/// A client request the server acts on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Request {
    /// `(subscription id, channel index)` pairs; the channel ids are checked.
    Subscribe(Vec<(u32, usize)>),
    /// Subscription ids.
    Unsubscribe(Vec<u32>),
}

/// Parses a client's text message. `Err` is the `status` message to send back.
pub(crate) fn parse(text: &str) -> Result<Request, String> {
    let v: Value =
        serde_json::from_str(text).map_err(|e| format!("the message is not JSON: {e}"))?;
    let op = v
        .get("op")
        .and_then(Value::as_str)
        .ok_or("the message has no string field `op`")?;
    let u32_field = |x: &Value, key: &str| -> Result<u64, String> {
        x.get(key)
            .and_then(Value::as_u64)
            .filter(|n| *n <= u64::from(u32::MAX))
            .ok_or_else(|| format!("{op}: `{key}` is not an unsigned 32-bit integer"))
    };
    match op {
        "subscribe" => {
            let subs = v
                .get("subscriptions")
                .and_then(Value::as_array)
                .ok_or("subscribe: no array `subscriptions`")?;
            let mut out = Vec::with_capacity(subs.len());
            for s in subs {
                let id = u32_field(s, "id")?;
                let ch = u32_field(s, "channelId")?;
                let index = channel_index(ch)
                    .ok_or_else(|| format!("subscribe: no channel {ch} was advertised"))?;
                out.push((u32::try_from(id).unwrap_or(u32::MAX), index));
            }
            Ok(Request::Subscribe(out))
        }
        "unsubscribe" => {
            let ids = v
                .get("subscriptionIds")
                .and_then(Value::as_array)
                .ok_or("unsubscribe: no array `subscriptionIds`")?;
            ids.iter()
                .map(|x| {
                    x.as_u64()
                        .and_then(|n| u32::try_from(n).ok())
                        .ok_or_else(|| {
                            "unsubscribe: a subscription id is not an unsigned 32-bit integer"
                                .to_string()
                        })
                })
                .collect::<Result<Vec<u32>, String>>()
                .map(Request::Unsubscribe)
        }
        other => Err(format!(
            "operation `{other}` is not supported: this server only publishes (capabilities [])"
        )),
    }
}

/// Writes a `messageData` frame into `buf` (cleared first): opcode 0x01, the subscription
/// id and the receive time (ns) little-endian, then the payload.
pub(crate) fn message_data(buf: &mut Vec<u8>, subscription: u32, time_ns: u64, payload: &[u8]) {
    buf.clear();
    buf.reserve(MESSAGE_DATA_HEADER + payload.len());
    buf.push(OP_MESSAGE_DATA);
    buf.extend_from_slice(&subscription.to_le_bytes());
    buf.extend_from_slice(&time_ns.to_le_bytes());
    buf.extend_from_slice(payload);
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn advertise_names_every_channel_with_its_schema() {
        let v: Value = serde_json::from_str(&advertise()).unwrap();
        let chans = v["channels"].as_array().unwrap();
        assert_eq!(chans.len(), fmc_record::CHANNELS.len());
        for (i, c) in chans.iter().enumerate() {
            assert_eq!(c["id"], channel_id(i));
            assert_eq!(c["encoding"], "json");
            assert_eq!(c["schemaEncoding"], "jsonschema");
            let schema: Value = serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
            assert_eq!(schema["type"], "object");
        }
        let info: Value = serde_json::from_str(&server_info("1", &[("task", "t".into())])).unwrap();
        assert_eq!(info["op"], "serverInfo");
        assert_eq!(info["metadata"]["task"], "t");
        assert_eq!(info["capabilities"], json!([]));
    }

    #[test]
    fn requests_parse_and_bad_ones_say_why() {
        assert_eq!(
            parse(r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":1}]}"#),
            Ok(Request::Subscribe(vec![(7, 0)]))
        );
        assert_eq!(
            parse(r#"{"op":"unsubscribe","subscriptionIds":[7, 8]}"#),
            Ok(Request::Unsubscribe(vec![7, 8]))
        );
        for (bad, says) in [
            ("not json", "not JSON"),
            ("[1,2]", "`op`"),
            (r#"{"op":3}"#, "`op`"),
            (r#"{"op":"subscribe"}"#, "subscriptions"),
            (
                r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]}"#,
                "`id`",
            ),
            (
                r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]}"#,
                "channel 99",
            ),
            (
                r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":0}]}"#,
                "channel 0",
            ),
            (r#"{"op":"unsubscribe","subscriptionIds":["a"]}"#, "32-bit"),
            (
                r#"{"op":"getParameters","parameterNames":[]}"#,
                "not supported",
            ),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn message_data_is_little_endian_after_the_opcode() {
        let mut b = Vec::new();
        message_data(&mut b, 0x0102_0304, 0x1122_3344_5566_7788, b"{}");
        assert_eq!(
            b,
            [
                1, 4, 3, 2, 1, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11, b'{', b'}'
            ]
        );
    }
}
