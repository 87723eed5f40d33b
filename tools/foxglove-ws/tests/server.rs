//! The server over real sockets, with a tungstenite client: the handshake
//! and its subprotocol, serverInfo, advertisements (late channels too),
//! subscriptions, message data frames, bad input answered and counted,
//! the client limit.

use claploc_foxglove_ws::{Channel, Options, Server, protocol::SUBPROTOCOL};
use serde_json::{Value, json};
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(10);

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

fn channel(topic: &str) -> Channel {
    Channel {
        topic: topic.into(),
        encoding: "json".into(),
        schema_name: "foxglove.Log".into(),
        schema: "{\"type\":\"object\"}".into(),
        schema_encoding: "jsonschema".into(),
    }
}

fn server(max_clients: usize) -> Server {
    Server::start(
        "127.0.0.1:0",
        vec![channel("/a"), channel("/b")],
        Options {
            name: "test".into(),
            max_clients,
            ..Options::default()
        },
    )
    .unwrap()
}

fn connect(s: &Server, subprotocol: Option<&str>) -> Result<Ws, tungstenite::Error> {
    let mut req = format!("ws://{}/", s.local_addr())
        .into_client_request()
        .unwrap();
    if let Some(p) = subprotocol {
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", p.parse().unwrap());
    }
    let (ws, resp) = tungstenite::connect(req)?;
    if subprotocol.is_some() {
        assert_eq!(
            resp.headers().get("Sec-WebSocket-Protocol").unwrap(),
            SUBPROTOCOL
        );
    }
    if let MaybeTlsStream::Plain(t) = ws.get_ref() {
        t.set_read_timeout(Some(WAIT)).unwrap();
    }
    Ok(ws)
}

/// The next text message (as JSON) or binary message.
fn next(ws: &mut Ws) -> Result<Value, Vec<u8>> {
    let deadline = Instant::now() + WAIT;
    loop {
        assert!(Instant::now() < deadline, "nothing from the server");
        match ws.read().expect("a message from the server") {
            Message::Text(t) => return Ok(serde_json::from_str(t.as_str()).unwrap()),
            Message::Binary(b) => return Err(b.to_vec()),
            _ => {}
        }
    }
}

fn text(ws: &mut Ws) -> Value {
    next(ws).expect("a text message")
}

fn data(ws: &mut Ws) -> (u32, u64, Vec<u8>) {
    let b = next(ws).expect_err("a binary message");
    assert_eq!(b[0], 1, "message data opcode");
    (
        u32::from_le_bytes(b[1..5].try_into().unwrap()),
        u64::from_le_bytes(b[5..13].try_into().unwrap()),
        b[13..].to_vec(),
    )
}

fn send(ws: &mut Ws, v: Value) {
    ws.send(Message::text(v.to_string())).unwrap();
}

fn wait_for(what: &str, mut ok: impl FnMut() -> bool) {
    let deadline = Instant::now() + WAIT;
    while !ok() {
        assert!(Instant::now() < deadline, "{what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_client_gets_info_advertisements_and_its_subscriptions() {
    let s = server(8);
    // before any client: channel 0's message is kept for late subscribers
    assert!(s.publish(0, 42, b"{\"first\":1}"));
    wait_for("the server thread takes the message", || {
        s.stats().published == 1
    });
    std::thread::sleep(Duration::from_millis(50));
    let mut ws = connect(&s, Some(SUBPROTOCOL)).unwrap();
    let info = text(&mut ws);
    assert_eq!(info["op"], "serverInfo");
    assert_eq!(info["name"], "test");
    let adv = text(&mut ws);
    assert_eq!(adv["op"], "advertise");
    assert_eq!(adv["channels"].as_array().unwrap().len(), 1, "{adv}");
    assert_eq!(adv["channels"][0]["topic"], "/a");
    let a = adv["channels"][0]["id"].as_u64().unwrap();
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 5, "channelId": a}]}),
    );
    // the newest message of the channel at once
    assert_eq!(data(&mut ws), (5, 42, b"{\"first\":1}".to_vec()));
    // channel 1 appears with its first message
    assert!(s.publish(1, 43, b"{}"));
    let adv = text(&mut ws);
    assert_eq!(adv["channels"][0]["topic"], "/b");
    let b = adv["channels"][0]["id"].as_u64().unwrap();
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 6, "channelId": b}]}),
    );
    assert_eq!(data(&mut ws), (6, 43, b"{}".to_vec()));
    assert!(s.publish(0, 44, b"[1]"));
    assert_eq!(data(&mut ws), (5, 44, b"[1]".to_vec()));
    send(
        &mut ws,
        json!({"op": "unsubscribe", "subscriptionIds": [5]}),
    );
    // after the unsubscribe: nothing more of channel 0, channel 1 still
    std::thread::sleep(Duration::from_millis(50));
    assert!(s.publish(0, 45, b"[2]"));
    assert!(s.publish(1, 46, b"[3]"));
    assert_eq!(data(&mut ws), (6, 46, b"[3]".to_vec()));
    assert_eq!(s.stats().bad_client_messages, 0);
    assert_eq!(s.stats().clients, 1);
    // a message for a channel that does not exist is refused, counted
    assert!(!s.publish(2, 47, b"{}"));
    assert_eq!(s.stats().queue_drops, 1);
    drop(ws);
    wait_for("the closed client is gone", || s.stats().clients == 0);
}

#[test]
fn bad_client_input_is_answered_with_statuses_and_counted() {
    let s = server(8);
    assert!(s.publish(0, 1, b"{}"));
    std::thread::sleep(Duration::from_millis(50));
    let mut ws = connect(&s, Some(SUBPROTOCOL)).unwrap();
    assert_eq!(text(&mut ws)["op"], "serverInfo");
    assert_eq!(text(&mut ws)["op"], "advertise");
    let status = |ws: &mut Ws| {
        let v = text(ws);
        assert_eq!(v["op"], "status", "{v}");
        v
    };
    ws.send(Message::text("{oops")).unwrap();
    let v = status(&mut ws);
    assert_eq!(v["level"], 2);
    assert!(v["message"].as_str().unwrap().contains("bad JSON"), "{v}");
    // channel 1 has not been advertised; 99 never exists
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 1}, {"id": 2, "channelId": 99}]}),
    );
    assert!(
        status(&mut ws)["message"]
            .as_str()
            .unwrap()
            .contains("unknown channel id 1")
    );
    assert!(
        status(&mut ws)["message"]
            .as_str()
            .unwrap()
            .contains("unknown channel id 99")
    );
    send(
        &mut ws,
        json!({"op": "getParameters", "parameterNames": []}),
    );
    assert!(
        status(&mut ws)["message"]
            .as_str()
            .unwrap()
            .contains("not supported")
    );
    ws.send(Message::binary(vec![1u8, 2, 3])).unwrap();
    assert!(
        status(&mut ws)["message"]
            .as_str()
            .unwrap()
            .contains("binary client messages")
    );
    assert_eq!(s.stats().bad_client_messages, 5);
    // the connection still works
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 3, "channelId": 0}]}),
    );
    assert_eq!(data(&mut ws).0, 3);
    // an oversized message closes the connection, counted, no panic
    let big = "x".repeat((1 << 20) + 10);
    let _ = ws.send(Message::text(big));
    wait_for("the oversized client is closed", || s.stats().clients == 0);
    assert_eq!(s.stats().bad_client_messages, 6);
    // the server still serves
    let mut again = connect(&s, Some(SUBPROTOCOL)).unwrap();
    assert_eq!(text(&mut again)["op"], "serverInfo");
}

#[test]
fn connections_without_the_subprotocol_or_over_the_limit_are_refused() {
    let s = server(1);
    match connect(&s, None) {
        Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 400),
        other => panic!("expected HTTP 400, got {:?}", other.map(|_| ())),
    }
    match connect(&s, Some("some.other.v1")) {
        Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 400),
        other => panic!("expected HTTP 400, got {:?}", other.map(|_| ())),
    }
    let mut first = connect(&s, Some(SUBPROTOCOL)).unwrap();
    assert_eq!(text(&mut first)["op"], "serverInfo");
    wait_for("the first client is counted", || s.stats().clients == 1);
    assert!(connect(&s, Some(SUBPROTOCOL)).is_err(), "over the limit");
    // over the limit too: refused at once, without a handshake
    let _silent = TcpStream::connect(s.local_addr()).unwrap();
    assert!(s.publish(0, 1, b"{}"));
    assert_eq!(text(&mut first)["op"], "advertise");
    wait_for("four refusals counted", || s.stats().refused == 4);
}

#[test]
fn a_client_that_never_finishes_its_handshake_does_not_block_the_others() {
    let s = server(8);
    let _silent = TcpStream::connect(s.local_addr()).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    let mut ws = connect(&s, Some(SUBPROTOCOL)).unwrap();
    assert_eq!(text(&mut ws)["op"], "serverInfo");
    assert!(s.publish(1, 1, b"{}"));
    assert_eq!(text(&mut ws)["op"], "advertise");
}

#[test]
fn a_client_that_does_not_read_loses_its_oldest_messages_not_the_server() {
    let s = Server::start(
        "127.0.0.1:0",
        vec![channel("/a")],
        Options {
            client_backlog: 4,
            ..Options::default()
        },
    )
    .unwrap();
    assert!(s.publish(0, 0, b"{}"));
    std::thread::sleep(Duration::from_millis(50));
    let mut ws = connect(&s, Some(SUBPROTOCOL)).unwrap();
    text(&mut ws);
    text(&mut ws);
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 0}]}),
    );
    data(&mut ws);
    // 64 KiB messages until the socket and the backlog are full: the
    // publisher never blocks, the client's backlog drops its oldest
    let big = vec![b' '; 64 << 10];
    let deadline = Instant::now() + WAIT;
    while s.stats().backlog_drops == 0 {
        assert!(
            Instant::now() < deadline,
            "no backlog drop: {:?}",
            s.stats()
        );
        s.publish(0, 1, &big);
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(s.stats().sent >= 1);
}
