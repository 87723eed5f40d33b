//! The view's WebSocket server: the official Foxglove SDK's
//! ([`foxglove::WebSocketServer`], subprotocols `foxglove.sdk.v1` and
//! `foxglove.sdk.v1.1`), on a [`foxglove::Context`] of the view's own and
//! a tokio runtime of one worker thread, serving raw JSON channels whose
//! messages [`claploc_trace::foxglove`] makes.
//!
//! - A channel is created (and so advertised) with its first message: one
//!   that never gets a message is not shown.
//! - [`Server::publish`] never blocks: the SDK queues each message for each
//!   subscribed client in a bounded backlog (`view.client_backlog`) that
//!   loses its oldest messages when the client does not keep up.
//! - A client that subscribes to a channel gets the channel's newest
//!   message at once (the field scene is sent once; a rare channel would
//!   otherwise stay empty until its next message).
//! - The SDK answers a client's bad input (bad JSON, an unknown op, an
//!   unknown channel, a message on a channel the client never advertised)
//!   with an error or warning status and refuses a connection without its
//!   subprotocol; the server counts both from the SDK's own `tracing`
//!   events, read by a subscriber of this server's runtime threads alone
//!   ([`Stats`]).

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{
    ChannelBuilder, ChannelId, Context, PartialMetadata, RawChannel, Schema, WebSocketServer,
    WebSocketServerHandle,
};
use std::cell::RefCell;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use tracing_subscriber::layer::{Context as LayerContext, SubscriberExt};
use tracing_subscriber::{Layer, filter};

/// One channel the server may serve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Topic.
    pub topic: String,
    /// Message encoding (`json`).
    pub encoding: String,
    /// Schema name (`foxglove.SceneUpdate`, ...).
    pub schema_name: String,
    /// Schema encoding (`jsonschema`).
    pub schema_encoding: String,
    /// The schema.
    pub schema: Vec<u8>,
}

/// How the server runs.
#[derive(Debug, Clone)]
pub struct Options {
    /// Name in the serverInfo.
    pub name: String,
    /// Metadata of the serverInfo.
    pub metadata: Vec<(String, String)>,
    /// Messages queued per client ([`WebSocketServer::message_backlog_size`]).
    pub client_backlog: usize,
}

/// What the server counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Messages handed to the SDK ([`Server::publish`]).
    pub published: u64,
    /// Channels advertised (created with their first message).
    pub channels: u64,
    /// Clients connected now.
    pub clients: u64,
    /// Connections accepted since the start.
    pub connections: u64,
    /// Subscriptions made (to channels that exist).
    pub subscriptions: u64,
    /// A client's bad input, answered by the SDK with an error or warning
    /// status.
    pub bad_client_messages: u64,
    /// Connections refused (no `foxglove.sdk.v1` subprotocol, a failed
    /// handshake).
    pub refused: u64,
}

#[derive(Default)]
struct Counters {
    connections: AtomicU64,
    subscriptions: AtomicU64,
    bad: AtomicU64,
    refused: AtomicU64,
}

/// A channel once it has had a message: the SDK's channel and its newest
/// message (log time, bytes), replayed to each new subscriber.
struct Live {
    channel: Arc<RawChannel>,
    newest: (u64, Vec<u8>),
}

struct Shared {
    context: Arc<Context>,
    specs: Vec<ChannelSpec>,
    live: Vec<Option<Live>>,
    /// SDK channel id -> index in `specs`.
    index: HashMap<ChannelId, usize>,
    published: u64,
}

fn lock(m: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    // a panic elsewhere leaves plain data: serve on
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The SDK's callbacks: counts connections and subscriptions, replays the
/// newest message of a channel to its new subscriber.
struct Listener {
    shared: Arc<Mutex<Shared>>,
    counters: Arc<Counters>,
}

impl ServerListener for Listener {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        self.counters.subscriptions.fetch_add(1, Ordering::Relaxed);
        let s = lock(&self.shared);
        if let Some(&i) = s.index.get(&channel.id())
            && let Some(live) = &s.live[i]
        {
            let (ns, bytes) = &live.newest;
            live.channel.log_with_meta_to_sink(
                bytes,
                PartialMetadata {
                    log_time: Some(*ns),
                },
                client.sink_id(),
            );
        }
    }

    fn on_client_connect(&self) {
        self.counters.connections.fetch_add(1, Ordering::Relaxed);
    }
}

/// Counts the SDK's answers to bad input and its refused handshakes from
/// its `tracing` events (each error or warning status it sends a client
/// is a debug event `Sending error|warning to client ...`; a refused
/// connection an error `Dropping client ...`).
struct CountLayer(Arc<Counters>);

struct MessageText(String);

impl tracing::field::Visit for MessageText {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            use std::fmt::Write;
            let _ = write!(self.0, "{value:?}");
        }
    }
}

impl<S: tracing::Subscriber> Layer<S> for CountLayer {
    fn on_event(&self, event: &tracing::Event<'_>, _: LayerContext<'_, S>) {
        let mut text = MessageText(String::new());
        event.record(&mut text);
        let t = text.0.as_str();
        if t.starts_with("Sending error to client") || t.starts_with("Sending warning to client") {
            self.0.bad.fetch_add(1, Ordering::Relaxed);
        } else if t.starts_with("Dropping client") {
            self.0.refused.fetch_add(1, Ordering::Relaxed);
        }
    }
}

thread_local! {
    /// The server's `tracing` dispatcher, the default of each of its
    /// runtime's threads.
    static DISPATCH: RefCell<Option<tracing::dispatcher::DefaultGuard>> = const { RefCell::new(None) };
}

/// The dispatcher of the server's runtime threads: the counting layer on
/// the SDK's events (down to debug), and the SDK's log on stderr only when
/// `CLAPLOC_LOG` asks for it (a client's bad input must not fill the log).
fn dispatch(counters: Arc<Counters>) -> tracing::Dispatch {
    let counting = CountLayer(counters)
        .with_filter(filter::Targets::new().with_target("foxglove", tracing::Level::DEBUG));
    let log = std::env::var("CLAPLOC_LOG").ok().map(|f| {
        tracing_subscriber::fmt::layer()
            .with_writer(std::io::stderr)
            .with_ansi(false)
            .with_filter(tracing_subscriber::EnvFilter::new(f))
    });
    tracing::Dispatch::new(tracing_subscriber::registry().with(counting).with(log))
}

/// The running server; stops when dropped.
pub struct Server {
    shared: Arc<Mutex<Shared>>,
    counters: Arc<Counters>,
    handle: Option<WebSocketServerHandle>,
    addr: SocketAddr,
    runtime: Option<tokio::runtime::Runtime>,
}

impl Server {
    /// Listens on `address` (`IP:PORT`; port 0 picks a free one) for
    /// `channels` (none advertised before its first message).
    pub fn start(
        address: &str,
        channels: Vec<ChannelSpec>,
        options: Options,
    ) -> Result<Self, String> {
        let addr: SocketAddr = address
            .parse()
            .map_err(|_| format!("{address:?} is not an IP:PORT address"))?;
        let counters = Arc::new(Counters::default());
        let d = dispatch(counters.clone());
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("claploc-view-ws")
            .enable_all()
            .on_thread_start(move || {
                let guard = tracing::dispatcher::set_default(&d);
                DISPATCH.with(|g| *g.borrow_mut() = Some(guard));
            })
            .on_thread_stop(|| DISPATCH.with(|g| drop(g.borrow_mut().take())))
            .build()
            .map_err(|e| format!("cannot start the server's runtime: {e}"))?;
        let context = Context::new();
        let shared = Arc::new(Mutex::new(Shared {
            context: context.clone(),
            live: channels.iter().map(|_| None).collect(),
            specs: channels,
            index: HashMap::new(),
            published: 0,
        }));
        let listener = Arc::new(Listener {
            shared: shared.clone(),
            counters: counters.clone(),
        });
        let handle = WebSocketServer::new()
            .context(&context)
            .name(options.name)
            .server_info(options.metadata.into_iter().collect())
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(options.client_backlog)
            .listener(listener)
            .tokio_runtime(runtime.handle())
            .start_blocking()
            .map_err(|e| format!("cannot listen on {address}: {e}"))?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(Self {
            shared,
            counters,
            handle: Some(handle),
            addr,
            runtime: Some(runtime),
        })
    }

    /// The address it listens on (the port chosen for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Sends `bytes` on channel `index` (of the start's list) with log time
    /// `ns` to every subscribed client; never blocks (module doc). A
    /// channel's first message creates and advertises it. An index out of
    /// range is a programming error, ignored.
    pub fn publish(&self, index: usize, ns: u64, bytes: Vec<u8>) {
        let mut guard = lock(&self.shared);
        let s = &mut *guard;
        let Some(spec) = s.specs.get(index) else {
            return;
        };
        if s.live[index].is_none() {
            let channel = ChannelBuilder::new(spec.topic.clone())
                .context(&s.context)
                .message_encoding(spec.encoding.clone())
                .schema(Schema::new(
                    spec.schema_name.clone(),
                    spec.schema_encoding.clone(),
                    spec.schema.clone(),
                ))
                .build_raw();
            let Ok(channel) = channel else { return };
            s.index.insert(channel.id(), index);
            s.live[index] = Some(Live {
                channel,
                newest: (0, Vec::new()),
            });
        }
        let Some(live) = s.live[index].as_mut() else {
            return;
        };
        live.channel
            .log_with_meta(&bytes, PartialMetadata { log_time: Some(ns) });
        live.newest = (ns, bytes);
        s.published += 1;
    }

    /// The counters so far.
    pub fn stats(&self) -> Stats {
        let (published, channels) = {
            let s = lock(&self.shared);
            (s.published, s.live.iter().flatten().count() as u64)
        };
        let c = &self.counters;
        let connections = c.connections.load(Ordering::Relaxed);
        Stats {
            published,
            channels,
            clients: self.handle.as_ref().map_or(0, |h| h.client_count() as u64),
            connections,
            subscriptions: c.subscriptions.load(Ordering::Relaxed),
            bad_client_messages: c.bad.load(Ordering::Relaxed),
            refused: c.refused.load(Ordering::Relaxed),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            // closes the clients; its runtime's tasks end with the runtime
            drop(h.stop());
        }
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_timeout(std::time::Duration::from_secs(1));
        }
    }
}

#[cfg(test)]
mod tests {
    //! The server over real sockets with a tungstenite client (not the
    //! SDK's code), speaking `foxglove.sdk.v1`.

    use super::*;
    use serde_json::{Value, json};
    use std::net::TcpStream;
    use std::time::{Duration, Instant};
    use tungstenite::client::IntoClientRequest;
    use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

    /// A bound against hanging, not a timing assertion.
    const WAIT: Duration = Duration::from_secs(20);

    type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

    fn spec(topic: &str) -> ChannelSpec {
        ChannelSpec {
            topic: topic.into(),
            encoding: "json".into(),
            schema_name: "test.Thing".into(),
            schema_encoding: "jsonschema".into(),
            schema: br#"{"type": "object"}"#.to_vec(),
        }
    }

    fn start(backlog: usize) -> Server {
        Server::start(
            "127.0.0.1:0",
            vec![spec("/a"), spec("/b")],
            Options {
                name: "test view".into(),
                metadata: vec![("prefix".into(), "p_".into())],
                client_backlog: backlog,
            },
        )
        .unwrap()
    }

    fn connect(s: &Server) -> Ws {
        let mut req = format!("ws://{}/", s.local_addr())
            .into_client_request()
            .unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        let (ws, resp) = tungstenite::connect(req).unwrap();
        assert_eq!(
            resp.headers().get("Sec-WebSocket-Protocol").unwrap(),
            "foxglove.sdk.v1"
        );
        if let MaybeTlsStream::Plain(t) = ws.get_ref() {
            t.set_read_timeout(Some(WAIT)).unwrap();
        }
        ws
    }

    /// The next text message with `op`.
    fn next_op(ws: &mut Ws, op: &str) -> Value {
        loop {
            if let Message::Text(t) = ws.read().unwrap() {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                if v["op"] == op {
                    return v;
                }
            }
        }
    }

    /// The next message data frame: (subscription, log time, payload).
    fn next_data(ws: &mut Ws) -> (u32, u64, Value) {
        loop {
            if let Message::Binary(b) = ws.read().unwrap() {
                assert_eq!(b[0], 1, "message data opcode");
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
                return (sub, t, serde_json::from_slice(&b[13..]).unwrap());
            }
        }
    }

    fn subscribe(ws: &mut Ws, sub: u32, channel: &Value) {
        let m = json!({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel}]});
        ws.send(Message::text(m.to_string())).unwrap();
    }

    fn eventually(s: &Server, what: &str, ok: impl Fn(&Stats) -> bool) -> Stats {
        let deadline = Instant::now() + WAIT;
        loop {
            let st = s.stats();
            if ok(&st) {
                return st;
            }
            assert!(Instant::now() < deadline, "{what}: {st:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn channels_are_advertised_with_their_first_message_and_replayed_to_a_subscriber() {
        let s = start(64);
        s.publish(0, 7, br#"{"n": 1}"#.to_vec());
        let mut ws = connect(&s);
        let info = next_op(&mut ws, "serverInfo");
        assert_eq!(info["name"], "test view");
        assert_eq!(info["metadata"]["prefix"], "p_");
        let adv = next_op(&mut ws, "advertise");
        let channels = adv["channels"].as_array().unwrap();
        assert_eq!(channels.len(), 1, "only /a has had a message: {adv}");
        let a = &channels[0];
        assert_eq!(a["topic"], "/a");
        assert_eq!(a["encoding"], "json");
        assert_eq!(a["schemaName"], "test.Thing");
        assert_eq!(a["schemaEncoding"], "jsonschema");
        assert_eq!(a["schema"], r#"{"type": "object"}"#);
        subscribe(&mut ws, 5, &a["id"]);
        // the newest message at once, with its log time
        assert_eq!(next_data(&mut ws), (5, 7, json!({"n": 1})));
        eventually(&s, "the subscription", |st| st.subscriptions == 1);
        s.publish(0, 8, br#"{"n": 2}"#.to_vec());
        assert_eq!(next_data(&mut ws), (5, 8, json!({"n": 2})));
        // /b's first message advertises it
        s.publish(1, 9, br#"{"b": true}"#.to_vec());
        let adv = next_op(&mut ws, "advertise");
        assert_eq!(adv["channels"][0]["topic"], "/b");
        let st = s.stats();
        assert_eq!((st.published, st.channels, st.clients), (3, 2, 1));
        assert_eq!(st.connections, 1);
        // an index out of range is ignored
        s.publish(2, 10, b"{}".to_vec());
        assert_eq!(s.stats().published, 3);
    }

    #[test]
    fn bad_input_is_answered_and_counted_a_wrong_subprotocol_refused() {
        let s = start(64);
        s.publish(0, 1, b"{}".to_vec());
        let mut ws = connect(&s);
        next_op(&mut ws, "serverInfo");
        let adv = next_op(&mut ws, "advertise");
        ws.send(Message::text("{oops")).unwrap();
        let st = next_op(&mut ws, "status");
        assert_eq!(st["level"], 2, "an error: {st}");
        subscribe(&mut ws, 1, &json!(4242));
        let st = next_op(&mut ws, "status");
        assert!(
            st["message"].as_str().unwrap().contains("4242"),
            "names the channel: {st}"
        );
        ws.send(Message::text(r#"{"op": "fly"}"#)).unwrap();
        next_op(&mut ws, "status");
        eventually(&s, "three bad messages", |st| st.bad_client_messages == 3);
        // still served
        subscribe(&mut ws, 2, &adv["channels"][0]["id"]);
        assert_eq!(next_data(&mut ws).0, 2);

        let mut req = format!("ws://{}/", s.local_addr())
            .into_client_request()
            .unwrap();
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.websocket.v0".parse().unwrap(),
        );
        assert!(tungstenite::connect(req).is_err());
        eventually(&s, "the refusal", |st| st.refused == 1);
        assert_eq!(s.stats().bad_client_messages, 3);
    }

    #[test]
    fn a_client_that_does_not_read_never_blocks_the_publisher() {
        let s = start(16);
        s.publish(0, 1, b"{}".to_vec());
        // subscribes, then never reads again
        let mut stuck = connect(&s);
        let adv = next_op(&mut stuck, "advertise");
        subscribe(&mut stuck, 1, &adv["channels"][0]["id"]);
        eventually(&s, "the subscription", |st| st.subscriptions == 1);
        let big = format!(r#"{{"pad": "{}"}}"#, "x".repeat(64 * 1024)).into_bytes();
        for k in 0..2000u64 {
            s.publish(0, k + 2, big.clone());
        }
        s.publish(0, 5000, br#"{"last": 1}"#.to_vec());
        assert_eq!(s.stats().published, 2002);
        // another client is served the newest message
        let mut ws = connect(&s);
        let adv = next_op(&mut ws, "advertise");
        subscribe(&mut ws, 1, &adv["channels"][0]["id"]);
        assert_eq!(next_data(&mut ws), (1, 5000, json!({"last": 1})));
        drop(stuck);
    }
}
