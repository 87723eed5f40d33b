//! The server side of the Foxglove WebSocket protocol
//! (<https://github.com/foxglove/ws-protocol>, subprotocol
//! `foxglove.websocket.v1`), on plain threads and the small synchronous
//! `tungstenite` WebSocket crate: what `claploc view` serves Foxglove with.
//!
//! - The caller names its channels up front; each is advertised to the
//!   clients with its first message (a channel that never gets one, such as
//!   the truth without a simulator, is never shown).
//! - [`Server::publish`] never blocks: it puts the message into a bounded
//!   queue and counts it as dropped when the queue is full.
//! - One server thread accepts connections (handshakes on short threads of
//!   their own, with a timeout), reads the clients' requests and writes to
//!   them without blocking. Each client has a bounded backlog: a client
//!   that does not keep up loses its oldest messages (counted), never slows
//!   the others or the caller.
//! - A client's bad input (bad JSON, unknown ops, unknown channel or
//!   subscription ids, binary messages) is answered with a `status` message
//!   and counted; a broken connection is closed. Nothing a client sends can
//!   make the server panic.
//! - A client that subscribes gets the channel's newest message at once
//!   (the field scene, sent once, appears for late clients too).
#![warn(missing_docs)]

pub mod protocol;

use protocol::{Level, SUBPROTOCOL, Session};
use std::collections::VecDeque;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// One channel the server offers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Topic name.
    pub topic: String,
    /// Message encoding (`json`).
    pub encoding: String,
    /// Schema name (`foxglove.SceneUpdate`).
    pub schema_name: String,
    /// Schema text.
    pub schema: String,
    /// Schema encoding (`jsonschema`).
    pub schema_encoding: String,
}

/// Server settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Options {
    /// The name in `serverInfo`.
    pub name: String,
    /// `serverInfo` metadata.
    pub metadata: Vec<(String, String)>,
    /// Messages [`Server::publish`] queues for the server thread.
    pub queue: usize,
    /// Messages queued per client before its oldest are dropped.
    pub client_backlog: usize,
    /// Clients at once; more are refused (HTTP 503).
    pub max_clients: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            name: "foxglove-ws".into(),
            metadata: Vec::new(),
            queue: 1024,
            client_backlog: 256,
            max_clients: 8,
        }
    }
}

/// What the server has done so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Messages given to [`Server::publish`].
    pub published: u64,
    /// Of them, dropped because the queue to the server thread was full.
    pub queue_drops: u64,
    /// Messages dropped from a slow client's backlog.
    pub backlog_drops: u64,
    /// Message data frames written to clients.
    pub sent: u64,
    /// Client messages that were bad (each answered with a status).
    pub bad_client_messages: u64,
    /// Connections refused (not a WebSocket, no `foxglove.websocket.v1`,
    /// too many clients, handshake timeout).
    pub refused: u64,
    /// Clients that completed the handshake, ever.
    pub connections: u64,
    /// Clients connected now.
    pub clients: u64,
}

#[derive(Default)]
struct Counters {
    published: AtomicU64,
    queue_drops: AtomicU64,
    backlog_drops: AtomicU64,
    sent: AtomicU64,
    bad: AtomicU64,
    refused: AtomicU64,
    connections: AtomicU64,
    clients: AtomicU64,
}

impl Counters {
    fn add(c: &AtomicU64, n: u64) {
        c.fetch_add(n, Ordering::Relaxed);
    }
}

/// A message on its way to the clients.
struct Item {
    channel: u32,
    log_time_ns: u64,
    payload: Arc<[u8]>,
}

/// A running server; dropping it stops the server thread and closes the
/// connections.
pub struct Server {
    addr: SocketAddr,
    channels: usize,
    tx: Option<SyncSender<Item>>,
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// How long the server thread waits for a message before it serves the
/// sockets again.
const POLL: Duration = Duration::from_millis(10);
/// A client's handshake must finish within this.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(5);
/// Largest client message (clients only subscribe).
const MAX_CLIENT_MESSAGE: usize = 1 << 20;
/// Most client messages read per client and turn (a flooding client does
/// not starve the others).
const READS_PER_TURN: usize = 64;

impl Server {
    /// Binds `addr` (`127.0.0.1:8765`; port 0 for any free one) and starts
    /// serving `channels` (ids: their indexes).
    pub fn start(addr: &str, channels: Vec<Channel>, options: Options) -> Result<Server, String> {
        let listener =
            TcpListener::bind(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let local = listener
            .local_addr()
            .map_err(|e| format!("listening on {addr}: {e}"))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| format!("listening on {addr}: {e}"))?;
        let (tx, rx) = mpsc::sync_channel(options.queue.max(1));
        let counters = Arc::new(Counters::default());
        let stop = Arc::new(AtomicBool::new(false));
        let n = channels.len();
        let mut state = Loop {
            listener,
            channels,
            advertised: vec![false; n],
            latest: vec![None; n],
            clients: Vec::new(),
            options,
            counters: Arc::clone(&counters),
            session_id: format!(
                "{}-{}",
                std::process::id(),
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos())
            ),
            pending: Arc::new(AtomicUsize::new(0)),
            handshaken: Arc::new(Mutex::new(Vec::new())),
        };
        let stop_flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("foxglove-ws".into())
            .spawn(move || state.run(&rx, &stop_flag))
            .map_err(|e| format!("cannot start the server thread: {e}"))?;
        Ok(Server {
            addr: local,
            channels: n,
            tx: Some(tx),
            counters,
            stop,
            thread: Some(thread),
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Queues a message of `channel` (log time `log_time_ns`) for the
    /// subscribed clients; `false` (counted) when the queue is full or the
    /// channel does not exist. Never blocks.
    pub fn publish(&self, channel: usize, log_time_ns: u64, payload: &[u8]) -> bool {
        Counters::add(&self.counters.published, 1);
        let Some(tx) = self.tx.as_ref().filter(|_| channel < self.channels) else {
            Counters::add(&self.counters.queue_drops, 1);
            return false;
        };
        let item = Item {
            channel: channel as u32,
            log_time_ns,
            payload: Arc::from(payload),
        };
        match tx.try_send(item) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                Counters::add(&self.counters.queue_drops, 1);
                false
            }
        }
    }

    /// The counters.
    pub fn stats(&self) -> Stats {
        let c = &self.counters;
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        Stats {
            published: g(&c.published),
            queue_drops: g(&c.queue_drops),
            backlog_drops: g(&c.backlog_drops),
            sent: g(&c.sent),
            bad_client_messages: g(&c.bad),
            refused: g(&c.refused),
            connections: g(&c.connections),
            clients: g(&c.clients),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What goes to one client.
enum Out {
    Text(String),
    Data {
        subscription: u32,
        log_time_ns: u64,
        payload: Arc<[u8]>,
    },
}

struct Client {
    ws: WebSocket<TcpStream>,
    session: Session,
    backlog: VecDeque<Out>,
    /// Channels advertised to this client.
    advertised: Vec<bool>,
    dead: bool,
}

/// The server thread's state.
struct Loop {
    listener: TcpListener,
    channels: Vec<Channel>,
    /// Channels that have had a message (advertised to every client).
    advertised: Vec<bool>,
    /// Each channel's newest message.
    latest: Vec<Option<(u64, Arc<[u8]>)>>,
    clients: Vec<Client>,
    options: Options,
    counters: Arc<Counters>,
    session_id: String,
    /// Handshakes under way.
    pending: Arc<AtomicUsize>,
    /// Finished handshakes, for the loop to take over.
    handshaken: Arc<Mutex<Vec<WebSocket<TcpStream>>>>,
}

fn would_block(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if io.kind() == ErrorKind::WouldBlock)
}

impl Loop {
    fn run(&mut self, rx: &Receiver<Item>, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            self.accept();
            self.adopt();
            match rx.recv_timeout(POLL) {
                Ok(item) => self.dispatch(item),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            while let Ok(item) = rx.try_recv() {
                self.dispatch(item);
            }
            for i in 0..self.clients.len() {
                self.serve(i);
            }
            let before = self.clients.len();
            self.clients.retain(|c| !c.dead);
            let gone = (before - self.clients.len()) as u64;
            self.counters.clients.fetch_sub(gone, Ordering::Relaxed);
        }
        for c in &mut self.clients {
            let _ = c.ws.close(None);
            let _ = c.ws.flush();
        }
        self.counters
            .clients
            .fetch_sub(self.clients.len() as u64, Ordering::Relaxed);
    }

    /// Takes new connections; each handshake on a thread of its own.
    fn accept(&mut self) {
        loop {
            let stream = match self.listener.accept() {
                Ok((s, _)) => s,
                Err(e) if e.kind() == ErrorKind::WouldBlock => return,
                Err(_) => return,
            };
            let busy = self.clients.len() + self.pending.load(Ordering::Relaxed);
            if busy >= self.options.max_clients {
                Counters::add(&self.counters.refused, 1);
                refuse_busy(stream, self.options.max_clients);
                continue;
            }
            self.pending.fetch_add(1, Ordering::Relaxed);
            let pending = Arc::clone(&self.pending);
            let done = Arc::clone(&self.handshaken);
            let counters = Arc::clone(&self.counters);
            let spawned = std::thread::Builder::new()
                .name("foxglove-ws-handshake".into())
                .spawn(move || {
                    match handshake(stream) {
                        Some(ws) => done.lock().unwrap_or_else(|e| e.into_inner()).push(ws),
                        None => Counters::add(&counters.refused, 1),
                    }
                    pending.fetch_sub(1, Ordering::Relaxed);
                });
            if spawned.is_err() {
                self.pending.fetch_sub(1, Ordering::Relaxed);
                Counters::add(&self.counters.refused, 1);
            }
        }
    }

    /// Takes over the finished handshakes: serverInfo, then the channels
    /// advertised so far.
    fn adopt(&mut self) {
        let new: Vec<WebSocket<TcpStream>> =
            std::mem::take(&mut *self.handshaken.lock().unwrap_or_else(|e| e.into_inner()));
        for ws in new {
            if ws.get_ref().set_nonblocking(true).is_err() {
                continue;
            }
            Counters::add(&self.counters.connections, 1);
            Counters::add(&self.counters.clients, 1);
            let mut c = Client {
                ws,
                session: Session::default(),
                backlog: VecDeque::new(),
                advertised: self.advertised.clone(),
                dead: false,
            };
            c.backlog.push_back(Out::Text(protocol::server_info(
                &self.options.name,
                &self.options.metadata,
                &self.session_id,
            )));
            let known: Vec<(u32, &Channel)> = self
                .channels
                .iter()
                .enumerate()
                .filter(|(i, _)| self.advertised[*i])
                .map(|(i, ch)| (i as u32, ch))
                .collect();
            if !known.is_empty() {
                c.backlog.push_back(Out::Text(protocol::advertise(known)));
            }
            self.clients.push(c);
        }
    }

    /// One message to the subscribed clients (advertising its channel
    /// first when it is the channel's first message).
    fn dispatch(&mut self, item: Item) {
        let ch = item.channel as usize;
        if !self.advertised[ch] {
            self.advertised[ch] = true;
            let text = protocol::advertise([(item.channel, &self.channels[ch])]);
            for c in &mut self.clients {
                c.advertised[ch] = true;
                c.backlog.push_back(Out::Text(text.clone()));
            }
        }
        self.latest[ch] = Some((item.log_time_ns, Arc::clone(&item.payload)));
        let cap = self.options.client_backlog.max(1);
        for c in &mut self.clients {
            let subs: Vec<u32> = c.session.subscribers_of(item.channel).collect();
            for subscription in subs {
                push_data(
                    &mut c.backlog,
                    cap,
                    &self.counters,
                    Out::Data {
                        subscription,
                        log_time_ns: item.log_time_ns,
                        payload: Arc::clone(&item.payload),
                    },
                );
            }
        }
    }

    /// Reads what client `i` sent, answers it, writes its backlog.
    fn serve(&mut self, i: usize) {
        let cap = self.options.client_backlog.max(1);
        let c = &mut self.clients[i];
        for _ in 0..READS_PER_TURN {
            match c.ws.read() {
                Ok(Message::Text(t)) => {
                    let advertised = &c.advertised;
                    let r = c.session.handle_text(t.as_str(), &|id| {
                        advertised.get(id as usize).copied().unwrap_or(false)
                    });
                    Counters::add(&self.counters.bad, r.problems);
                    c.backlog.extend(r.statuses.into_iter().map(Out::Text));
                    for (subscription, channel) in r.subscribed {
                        if let Some((t, p)) = &self.latest[channel as usize] {
                            push_data(
                                &mut c.backlog,
                                cap,
                                &self.counters,
                                Out::Data {
                                    subscription,
                                    log_time_ns: *t,
                                    payload: Arc::clone(p),
                                },
                            );
                        }
                    }
                }
                Ok(Message::Binary(_)) => {
                    Counters::add(&self.counters.bad, 1);
                    c.backlog.push_back(Out::Text(protocol::status(
                        Level::Error,
                        "binary client messages (client publishing, service calls) are not supported by this server",
                    )));
                }
                Ok(_) => {} // ping, pong (answered by tungstenite), close
                Err(e) if would_block(&e) => break,
                Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                    c.dead = true;
                    return;
                }
                Err(_) => {
                    // a protocol violation, an oversized or non-UTF-8
                    // message, a reset connection: counted, closed
                    Counters::add(&self.counters.bad, 1);
                    c.dead = true;
                    return;
                }
            }
        }
        while let Some(o) = c.backlog.front() {
            let msg = match o {
                Out::Text(t) => Message::text(t.clone()),
                Out::Data {
                    subscription,
                    log_time_ns,
                    payload,
                } => Message::binary(protocol::message_data(*subscription, *log_time_ns, payload)),
            };
            let data = matches!(o, Out::Data { .. });
            match c.ws.write(msg) {
                Ok(()) => {}
                Err(tungstenite::Error::WriteBufferFull(_)) => break,
                // the frame is in the write buffer; the socket is full
                Err(e) if would_block(&e) => {
                    c.backlog.pop_front();
                    Counters::add(&self.counters.sent, u64::from(data));
                    break;
                }
                Err(_) => {
                    c.dead = true;
                    return;
                }
            }
            c.backlog.pop_front();
            Counters::add(&self.counters.sent, u64::from(data));
        }
        match c.ws.flush() {
            Ok(()) => {}
            Err(e) if would_block(&e) => {}
            Err(_) => c.dead = true,
        }
    }
}

/// Appends a data message to a backlog of at most `cap`, dropping the
/// oldest data message (never a status or an advertisement) when full.
fn push_data(backlog: &mut VecDeque<Out>, cap: usize, counters: &Counters, out: Out) {
    if backlog.len() >= cap
        && let Some(i) = backlog.iter().position(|o| matches!(o, Out::Data { .. }))
    {
        backlog.remove(i);
        Counters::add(&counters.backlog_drops, 1);
    }
    backlog.push_back(out);
}

/// The WebSocket handshake of one connection (blocking, with a timeout):
/// the client must offer `foxglove.websocket.v1`.
fn handshake(stream: TcpStream) -> Option<WebSocket<TcpStream>> {
    stream.set_nonblocking(false).ok()?;
    stream.set_read_timeout(Some(HANDSHAKE_TIMEOUT)).ok()?;
    stream.set_write_timeout(Some(HANDSHAKE_TIMEOUT)).ok()?;
    let _ = stream.set_nodelay(true);
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE))
        .max_write_buffer_size(16 << 20);
    let ws = tungstenite::accept_hdr_with_config(stream, choose_subprotocol, Some(config)).ok()?;
    ws.get_ref().set_read_timeout(None).ok()?;
    ws.get_ref().set_write_timeout(None).ok()?;
    Some(ws)
}

/// Accepts a client that offers `foxglove.websocket.v1`, and says so.
#[allow(clippy::result_large_err)] // tungstenite's callback signature
fn choose_subprotocol(req: &Request, mut resp: Response) -> Result<Response, ErrorResponse> {
    let offered = req
        .headers()
        .get_all("Sec-WebSocket-Protocol")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|p| p.trim() == SUBPROTOCOL);
    if !offered {
        let mut e = ErrorResponse::new(Some(format!(
            "this is a Foxglove WebSocket server: connect with the subprotocol {SUBPROTOCOL}\n"
        )));
        *e.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
        return Err(e);
    }
    resp.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        tungstenite::http::HeaderValue::from_static(SUBPROTOCOL),
    );
    Ok(resp)
}

/// Answers a connection over the client limit with HTTP 503 and closes it.
fn refuse_busy(mut stream: TcpStream, max: usize) {
    use std::io::Write;
    let body = format!("at most {max} clients at once\n");
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_write_timeout(Some(Duration::from_millis(200)));
    let _ = write!(
        stream,
        "HTTP/1.1 503 Service Unavailable\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
}
