//! The messages of the Foxglove WebSocket protocol this server speaks, and
//! one client's session: its subscriptions and what its text messages ask.
//! Pure: no sockets, so every input a client can send is tested here.
//!
//! Server -> client: `serverInfo`, `advertise` and `status` (JSON text),
//! message data (binary: opcode 1, subscription id u32 LE, log time u64
//! LE ns, payload). Client -> server: `subscribe` and `unsubscribe`;
//! anything else (bad JSON, an unknown op, client publishing, which this
//! server does not offer) is answered with a `status` and counted.

use crate::Channel;
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// The WebSocket subprotocol.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Opcode of a message data frame.
pub const MESSAGE_DATA: u8 = 0x01;
/// Subscriptions one client may hold.
pub const MAX_SUBSCRIPTIONS: usize = 1024;

/// Status levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// 0
    Info = 0,
    /// 1
    Warning = 1,
    /// 2
    Error = 2,
}

/// `serverInfo`: no capabilities (no client publishing, parameters,
/// services or time), the given metadata.
pub fn server_info(name: &str, metadata: &[(String, String)], session_id: &str) -> String {
    let metadata: serde_json::Map<String, Value> = metadata
        .iter()
        .map(|(k, v)| (k.clone(), Value::String(v.clone())))
        .collect();
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": metadata,
        "sessionId": session_id,
    })
    .to_string()
}

/// `advertise` of `channels` (id, channel).
pub fn advertise<'a>(channels: impl IntoIterator<Item = (u32, &'a Channel)>) -> String {
    let list: Vec<Value> = channels
        .into_iter()
        .map(|(id, c)| {
            json!({
                "id": id,
                "topic": c.topic,
                "encoding": c.encoding,
                "schemaName": c.schema_name,
                "schema": c.schema,
                "schemaEncoding": c.schema_encoding,
            })
        })
        .collect();
    json!({"op": "advertise", "channels": list}).to_string()
}

/// `status` at `level` with `message`.
pub fn status(level: Level, message: &str) -> String {
    json!({"op": "status", "level": level as u8, "message": message}).to_string()
}

/// A message data frame.
pub fn message_data(subscription: u32, log_time_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(13 + payload.len());
    b.push(MESSAGE_DATA);
    b.extend_from_slice(&subscription.to_le_bytes());
    b.extend_from_slice(&log_time_ns.to_le_bytes());
    b.extend_from_slice(payload);
    b
}

/// What one client message asked for.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Reply {
    /// `status` messages to send back (one per problem).
    pub statuses: Vec<String>,
    /// New subscriptions (id, channel): the newest message of each channel
    /// goes out at once.
    pub subscribed: Vec<(u32, u32)>,
    /// Problems found (bad input), counted by the server.
    pub problems: u64,
}

impl Reply {
    fn problem(&mut self, level: Level, message: String) {
        self.statuses.push(status(level, &message));
        self.problems += 1;
    }
}

/// One client's subscriptions: subscription id -> channel id.
#[derive(Debug, Default)]
pub struct Session {
    subscriptions: BTreeMap<u32, u32>,
}

fn as_u32(v: &Value) -> Option<u32> {
    v.as_u64().and_then(|n| u32::try_from(n).ok())
}

impl Session {
    /// The subscription ids on `channel`.
    pub fn subscribers_of(&self, channel: u32) -> impl Iterator<Item = u32> + '_ {
        self.subscriptions
            .iter()
            .filter(move |(_, c)| **c == channel)
            .map(|(s, _)| *s)
    }

    /// Subscriptions held.
    pub fn len(&self) -> usize {
        self.subscriptions.len()
    }

    /// No subscription held.
    pub fn is_empty(&self) -> bool {
        self.subscriptions.is_empty()
    }

    /// Handles one text message; `advertised(id)` tells whether channel
    /// `id` has been advertised to the client.
    pub fn handle_text(&mut self, text: &str, advertised: &dyn Fn(u32) -> bool) -> Reply {
        let mut r = Reply::default();
        let v: Value = match serde_json::from_str(text) {
            Ok(v) => v,
            Err(e) => {
                r.problem(Level::Error, format!("bad JSON: {e}"));
                return r;
            }
        };
        let Some(op) = v.get("op").and_then(Value::as_str) else {
            r.problem(
                Level::Error,
                "a client message must be a JSON object with an \"op\" string".into(),
            );
            return r;
        };
        match op {
            "subscribe" => self.subscribe(&v, advertised, &mut r),
            "unsubscribe" => self.unsubscribe(&v, &mut r),
            other => r.problem(
                Level::Error,
                format!(
                    "op {other:?} is not supported by this server (it has no capabilities: subscribe and unsubscribe only)"
                ),
            ),
        }
        r
    }

    fn subscribe(&mut self, v: &Value, advertised: &dyn Fn(u32) -> bool, r: &mut Reply) {
        let Some(list) = v.get("subscriptions").and_then(Value::as_array) else {
            r.problem(
                Level::Error,
                "subscribe: \"subscriptions\" must be an array".into(),
            );
            return;
        };
        for (i, s) in list.iter().enumerate() {
            let (Some(id), Some(channel)) = (
                s.get("id").and_then(as_u32),
                s.get("channelId").and_then(as_u32),
            ) else {
                r.problem(
                    Level::Error,
                    format!(
                        "subscribe: subscriptions[{i}] needs \"id\" and \"channelId\" as u32 numbers"
                    ),
                );
                continue;
            };
            if !advertised(channel) {
                r.problem(
                    Level::Warning,
                    format!("subscribe: unknown channel id {channel} (subscription {id})"),
                );
            } else if self.subscriptions.contains_key(&id) {
                r.problem(
                    Level::Error,
                    format!("subscribe: subscription id {id} is already in use"),
                );
            } else if self.subscriptions.len() >= MAX_SUBSCRIPTIONS {
                r.problem(
                    Level::Error,
                    format!("subscribe: at most {MAX_SUBSCRIPTIONS} subscriptions per client"),
                );
            } else {
                self.subscriptions.insert(id, channel);
                r.subscribed.push((id, channel));
            }
        }
    }

    fn unsubscribe(&mut self, v: &Value, r: &mut Reply) {
        let Some(list) = v.get("subscriptionIds").and_then(Value::as_array) else {
            r.problem(
                Level::Error,
                "unsubscribe: \"subscriptionIds\" must be an array".into(),
            );
            return;
        };
        for id in list {
            match as_u32(id) {
                Some(id) if self.subscriptions.remove(&id).is_some() => {}
                Some(id) => r.problem(
                    Level::Warning,
                    format!("unsubscribe: unknown subscription id {id}"),
                ),
                None => r.problem(
                    Level::Error,
                    format!("unsubscribe: subscription id {id} is not a u32"),
                ),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn op(s: &str) -> Value {
        serde_json::from_str(s).unwrap()
    }

    #[test]
    fn subscribe_and_unsubscribe() {
        let mut s = Session::default();
        let r = s.handle_text(
            r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":2},{"id":8,"channelId":2}]}"#,
            &|c| c < 3,
        );
        assert_eq!(r.subscribed, [(7, 2), (8, 2)]);
        assert_eq!(r.problems, 0);
        assert_eq!(s.subscribers_of(2).collect::<Vec<_>>(), [7, 8]);
        let r = s.handle_text(r#"{"op":"unsubscribe","subscriptionIds":[7]}"#, &|_| true);
        assert_eq!(r, Reply::default());
        assert_eq!(s.subscribers_of(2).collect::<Vec<_>>(), [8]);
    }

    #[test]
    fn bad_input_is_answered_with_a_status_each_and_counted() {
        let mut s = Session::default();
        let advertised = |c: u32| c == 1;
        let cases: &[(&str, u64, &str)] = &[
            ("{not json", 1, "bad JSON"),
            ("[1, 2]", 1, "\"op\" string"),
            (r#"{"op":"advertise","channels":[]}"#, 1, "not supported"),
            (r#"{"op":"subscribe"}"#, 1, "must be an array"),
            (
                r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]}"#,
                1,
                "unknown channel id 99",
            ),
            (
                r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":1},{"id":1}]}"#,
                2,
                "as u32 numbers",
            ),
            (
                r#"{"op":"unsubscribe","subscriptionIds":[5, "x"]}"#,
                2,
                "unknown subscription id 5",
            ),
        ];
        for (text, problems, needle) in cases {
            let r = s.handle_text(text, &advertised);
            assert_eq!(r.problems, *problems, "{text}");
            assert_eq!(r.statuses.len() as u64, *problems, "{text}");
            assert!(r.subscribed.is_empty(), "{text}");
            let first = op(&r.statuses[0]);
            assert_eq!(first["op"], "status");
            assert!(
                first["message"].as_str().unwrap().contains(needle),
                "{text}: {first}"
            );
        }
        assert!(s.is_empty());
        // a subscription id in use
        s.handle_text(
            r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]}"#,
            &advertised,
        );
        let r = s.handle_text(
            r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]}"#,
            &advertised,
        );
        assert_eq!(r.problems, 1);
        assert_eq!(op(&r.statuses[0])["level"], 2);
        assert_eq!(s.len(), 1);
    }

    #[test]
    fn frames_and_json_have_the_protocols_shape() {
        let d = message_data(0x0102_0304, 0x1122_3344_5566_7788, b"{}");
        assert_eq!(d[0], 1);
        assert_eq!(u32::from_le_bytes(d[1..5].try_into().unwrap()), 0x0102_0304);
        assert_eq!(
            u64::from_le_bytes(d[5..13].try_into().unwrap()),
            0x1122_3344_5566_7788
        );
        assert_eq!(&d[13..], b"{}");
        let c = Channel {
            topic: "/a".into(),
            encoding: "json".into(),
            schema_name: "foxglove.Log".into(),
            schema: "{}".into(),
            schema_encoding: "jsonschema".into(),
        };
        let a = op(&advertise([(3, &c)]));
        assert_eq!(a["channels"][0]["id"], 3);
        assert_eq!(a["channels"][0]["schemaName"], "foxglove.Log");
        let i = op(&server_info("x", &[("k".into(), "v".into())], "s"));
        assert_eq!(i["op"], "serverInfo");
        assert_eq!(i["metadata"]["k"], "v");
        assert!(i["capabilities"].as_array().unwrap().is_empty());
    }
}
