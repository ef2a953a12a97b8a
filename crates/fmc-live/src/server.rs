//! [`LiveServer`]: a bounded queue in front of a server thread that speaks the Foxglove
//! WebSocket protocol to its clients.

use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, SyncSender, TrySendError, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use fmc_record::{CycleSample, RunInfo};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::protocol::frame::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Error as WsError, Message, WebSocket};

use crate::protocol::{self, Level, SUBPROTOCOL};

/// How the live view serves (`LiveConfig::new` gives the defaults).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveConfig {
    /// The address to listen on, e.g. `127.0.0.1:8765`.
    pub addr: SocketAddr,
    /// How long a run waits for a first client to subscribe before it starts (zero: it
    /// starts at once). The server does not wait by itself: the caller asks
    /// ([`LiveServer::wait_for_subscriber`]).
    pub wait_for_client: Duration,
    /// The queue between the loop and the server thread, cycles (at least 1).
    pub queue: usize,
    /// The most clients served at once; one more is told why (a `status` error) and
    /// closed.
    pub max_clients: usize,
    /// A client whose socket takes nothing for this long is disconnected; the
    /// handshake's reads and writes time out after it as well.
    pub write_timeout: Duration,
    /// Bytes of messages held for one client whose socket is full; past it, that
    /// client's messages are dropped and counted.
    pub client_buffer: usize,
}

impl LiveConfig {
    /// Serves on `addr`: no wait, a queue of 4096 cycles, 8 clients, a 2 s write time-out,
    /// 4 MiB held per client.
    pub fn new(addr: SocketAddr) -> LiveConfig {
        LiveConfig {
            addr,
            wait_for_client: Duration::ZERO,
            queue: 4096,
            max_clients: 8,
            write_timeout: Duration::from_secs(2),
            client_buffer: 4 << 20,
        }
    }
}

/// The live view could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// The address could not be listened on.
    #[error("live view: cannot listen on {addr}: {message}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        message: String,
    },
    /// The server thread could not be started, or it panicked.
    #[error("live view: {0}")]
    Thread(String),
}

/// What a live view served.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LiveSummary {
    /// Clients served (after the handshake, within the cap).
    pub clients: u64,
    /// Clients refused because the cap was reached.
    pub refused: u64,
    /// Cycles the server thread took from the queue.
    pub cycles: u64,
    /// Cycles dropped because the queue was full (the server fell behind).
    pub queue_dropped: u64,
    /// `messageData` frames sent (queued on a socket).
    pub messages_sent: u64,
    /// Frames dropped for clients too slow to take them.
    pub messages_dropped: u64,
}

#[allow(clippy::large_enum_variant)] // the queue's slots hold samples by value: no allocation
enum Msg {
    Sample(CycleSample),
    End(Option<String>),
}

/// Counters shared by the loop's side, the server thread and the handshake threads.
#[derive(Debug, Default)]
struct Shared {
    /// Clients admitted and not yet gone.
    clients: AtomicUsize,
    /// Handshakes in progress.
    handshakes: AtomicUsize,
    /// Active subscriptions over every client.
    subscriptions: AtomicUsize,
    /// Cycles dropped at the queue.
    dropped: AtomicU64,
    /// Clients refused at the cap.
    refused: AtomicU64,
    /// Clients admitted.
    admitted: AtomicU64,
}

/// The live view of a run (crate doc).
///
/// The loop's side is [`LiveServer::publish`]: a non-blocking push of a copy of the sample
/// into a bounded queue whose slots are allocated when the server starts, so the loop's
/// thread never allocates and never waits. The server thread accepts clients, encodes
/// each sample's messages once (only those of channels someone subscribed to) and queues
/// a `messageData` frame on every subscriber's non-blocking socket.
#[derive(Debug)]
pub struct LiveServer {
    tx: Option<SyncSender<Msg>>,
    shared: Arc<Shared>,
    addr: SocketAddr,
    handle: Option<JoinHandle<LiveSummary>>,
}

/// Handshake threads in flight at most; past it a new connection is closed unanswered.
const MAX_HANDSHAKES: usize = 16;
/// How long the server thread waits for a sample before it tends its sockets.
const TICK: Duration = Duration::from_millis(2);
/// Client messages read per client per tick.
const READS_PER_TICK: usize = 32;
/// The largest client message taken (subscriptions are small).
const MAX_CLIENT_MESSAGE: usize = 64 << 10;
/// How long the end of a run waits for the clients to answer the close.
const CLOSE_WAIT: Duration = Duration::from_secs(1);

fn epoch_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

impl LiveServer {
    /// Listens on `config.addr` and starts the server thread for the run `info`.
    ///
    /// # Errors
    /// [`LiveError::Bind`] when the address cannot be listened on; [`LiveError::Thread`]
    /// when the thread cannot start.
    pub fn start(config: &LiveConfig, info: &RunInfo) -> Result<LiveServer, LiveError> {
        let bind = |e: std::io::Error| LiveError::Bind {
            addr: config.addr,
            message: e.to_string(),
        };
        let listener = TcpListener::bind(config.addr).map_err(bind)?;
        listener.set_nonblocking(true).map_err(bind)?;
        let addr = listener.local_addr().map_err(bind)?;
        let (tx, rx) = std::sync::mpsc::sync_channel::<Msg>(config.queue.max(1));
        let shared = Arc::new(Shared::default());
        let session = epoch_ns().to_string();
        let mut metadata = vec![
            ("task", info.task.clone()),
            ("backend", info.backend.clone()),
            ("rate_hz", info.rate_hz.to_string()),
            ("phases", info.phases.join(",")),
        ];
        metadata.push((
            "time",
            "receive times are the Unix time of the run's start plus the run time, ns".into(),
        ));
        let greeting = Greeting {
            server_info: protocol::server_info(&session, &metadata),
            advertise: protocol::advertise(),
        };
        let server = Server {
            listener,
            config: config.clone(),
            shared: shared.clone(),
            phases: info.phases.clone(),
            greeting: Arc::new(greeting),
            clients: Vec::new(),
            base_ns: None,
            last_ns: 0,
            summary: LiveSummary::default(),
        };
        let handle = std::thread::Builder::new()
            .name("fmc-live".into())
            .spawn(move || server.run(&rx))
            .map_err(|e| LiveError::Thread(e.to_string()))?;
        tracing::info!(%addr, "live view listening");
        Ok(LiveServer {
            tx: Some(tx),
            shared,
            addr,
            handle: Some(handle),
        })
    }

    /// The address the server listens on (the port the system chose for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The URL a client connects to, `ws://HOST:PORT`.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Waits until a client has subscribed to a channel, at most `timeout`; whether one
    /// has.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            if self.shared.subscriptions.load(Ordering::Relaxed) > 0 {
                return true;
            }
            let now = Instant::now();
            if now >= end {
                return false;
            }
            std::thread::sleep((end - now).min(Duration::from_millis(10)));
        }
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.shared.clients.load(Ordering::Relaxed)
    }

    /// Queues one cycle. Never blocks and never allocates: when the queue is full (or the
    /// server has stopped) the sample is dropped and counted.
    pub fn publish(&self, sample: &CycleSample) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(Msg::Sample(*sample)) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Cycles dropped at the queue so far.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Ends the live view: the queue drained, the run's end sent on `/fmc/run`
    /// (`stopped`: the stop code, `None` for a completed run), every client closed
    /// (close code 1000), the server thread joined.
    ///
    /// # Errors
    /// [`LiveError::Thread`] when the server thread panicked.
    pub fn finish(mut self, stopped: Option<&str>) -> Result<LiveSummary, LiveError> {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Msg::End(stopped.map(str::to_string)));
        }
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(s)) => Ok(s),
            Some(Err(_)) => Err(LiveError::Thread("the server thread panicked".into())),
            None => Err(LiveError::Thread("already finished".into())),
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        // Dropped without finish (the run failed): no run's end; the clients are closed
        // with code 1001 (going away).
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// What every admitted client is sent first.
struct Greeting {
    server_info: String,
    advertise: String,
}

/// One connected client.
struct Client {
    ws: WebSocket<TcpStream>,
    peer: SocketAddr,
    /// `(subscription id, channel index)`.
    subs: Vec<(u32, usize)>,
    /// Since when its socket has taken nothing.
    stalled_since: Option<Instant>,
    dropped: u64,
    /// Gone: to be removed.
    gone: bool,
}

struct Server {
    listener: TcpListener,
    config: LiveConfig,
    shared: Arc<Shared>,
    phases: Vec<String>,
    greeting: Arc<Greeting>,
    clients: Vec<Client>,
    /// Unix time of the run's start, ns (set by the first sample).
    base_ns: Option<u64>,
    /// The latest receive time given, ns.
    last_ns: u64,
    summary: LiveSummary,
}

fn ws_config(config: &LiveConfig) -> WebSocketConfig {
    WebSocketConfig::default()
        .read_buffer_size(16 << 10)
        .write_buffer_size(0)
        .max_write_buffer_size(config.client_buffer.max(64 << 10))
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE))
}

impl Server {
    fn run(mut self, rx: &Receiver<Msg>) -> LiveSummary {
        let (new_tx, new_rx) = channel::<Client>();
        let stopped = loop {
            self.accept(&new_tx);
            while let Ok(c) = new_rx.try_recv() {
                self.clients.push(c);
            }
            match rx.recv_timeout(TICK) {
                Ok(Msg::Sample(s)) => {
                    self.sample(&s);
                    // Catch up: what else is queued, a bounded number at a time.
                    let mut end = None;
                    for _ in 0..256 {
                        match rx.try_recv() {
                            Ok(Msg::Sample(s)) => self.sample(&s),
                            Ok(Msg::End(stopped)) => {
                                end = Some(Some(stopped));
                                break;
                            }
                            Err(_) => break,
                        }
                    }
                    if let Some(stopped) = end {
                        break stopped;
                    }
                }
                Ok(Msg::End(stopped)) => break Some(stopped),
                Err(RecvTimeoutError::Timeout) => {}
                // Dropped without finish: the run failed.
                Err(RecvTimeoutError::Disconnected) => break None,
            }
            self.tend();
        };
        // Handshakes under way finish first, so that their clients are closed too.
        let deadline = Instant::now() + CLOSE_WAIT;
        loop {
            while let Ok(c) = new_rx.try_recv() {
                self.clients.push(c);
            }
            if self.shared.handshakes.load(Ordering::Relaxed) == 0 || Instant::now() > deadline {
                break;
            }
            std::thread::sleep(TICK);
        }
        while let Ok(c) = new_rx.try_recv() {
            self.clients.push(c);
        }
        self.end(stopped.as_ref().map(Option::as_deref));
        self.summary.queue_dropped = self.shared.dropped.load(Ordering::Relaxed);
        self.summary.clients = self.shared.admitted.load(Ordering::Relaxed);
        self.summary.refused = self.shared.refused.load(Ordering::Relaxed);
        self.summary
    }

    /// Takes new connections; each one's handshake runs on a thread of its own.
    fn accept(&mut self, new_tx: &Sender<Client>) {
        loop {
            let (stream, peer) = match self.listener.accept() {
                Ok(c) => c,
                Err(e) if e.kind() == ErrorKind::WouldBlock => return,
                Err(e) => {
                    tracing::debug!(error = %e, "live view: accept failed");
                    return;
                }
            };
            let pending = self.shared.handshakes.fetch_add(1, Ordering::Relaxed);
            if pending >= MAX_HANDSHAKES {
                self.shared.handshakes.fetch_sub(1, Ordering::Relaxed);
                tracing::warn!(%peer, "live view: too many handshakes at once; connection closed");
                continue;
            }
            let shared = self.shared.clone();
            let greeting = self.greeting.clone();
            let config = self.config.clone();
            let tx = new_tx.clone();
            let spawned = std::thread::Builder::new()
                .name("fmc-live-handshake".into())
                .spawn(move || {
                    greet(stream, peer, &config, &shared, &greeting, &tx);
                    shared.handshakes.fetch_sub(1, Ordering::Relaxed);
                });
            if let Err(e) = spawned {
                self.shared.handshakes.fetch_sub(1, Ordering::Relaxed);
                tracing::warn!(error = %e, "live view: cannot start a handshake");
            }
        }
    }

    /// Sends one cycle's messages to their subscribers.
    fn sample(&mut self, s: &CycleSample) {
        self.summary.cycles += 1;
        let t_ns = if s.t_s.is_finite() && s.t_s > 0.0 {
            (s.t_s * 1e9).round() as u64
        } else {
            0
        };
        let base = *self
            .base_ns
            .get_or_insert_with(|| epoch_ns().saturating_sub(t_ns));
        let time_ns = base.saturating_add(t_ns);
        self.last_ns = self.last_ns.max(time_ns);
        if !self.clients.iter().any(|c| !c.subs.is_empty()) {
            return;
        }
        let dropped = self.shared.dropped.load(Ordering::Relaxed);
        for (i, v) in fmc_record::messages(s, &self.phases, dropped) {
            self.send(i, time_ns, &v);
        }
    }

    /// Sends `v` on channel `index` to every subscriber.
    fn send(&mut self, index: usize, time_ns: u64, v: &serde_json::Value) {
        if !self
            .clients
            .iter()
            .any(|c| c.subs.iter().any(|(_, ch)| *ch == index))
        {
            return;
        }
        let Ok(payload) = serde_json::to_vec(v) else {
            return;
        };
        for c in self.clients.iter_mut().filter(|c| !c.gone) {
            for (sub, _) in c.subs.iter().filter(|(_, ch)| *ch == index) {
                let mut frame = Vec::new();
                protocol::message_data(&mut frame, *sub, time_ns, &payload);
                match c.ws.write(Message::binary(frame)) {
                    Ok(()) => self.summary.messages_sent += 1,
                    // Queued, not yet on the wire.
                    Err(WsError::Io(e)) if e.kind() == ErrorKind::WouldBlock => {
                        self.summary.messages_sent += 1;
                    }
                    Err(WsError::WriteBufferFull(_)) => {
                        c.dropped += 1;
                        self.summary.messages_dropped += 1;
                    }
                    Err(e) => {
                        tracing::debug!(peer = %c.peer, error = %e, "live view: client gone");
                        c.gone = true;
                        break;
                    }
                }
            }
        }
    }

    /// Reads what the clients sent, flushes what they are owed, removes those gone or
    /// stalled.
    fn tend(&mut self) {
        let now = Instant::now();
        for c in &mut self.clients {
            if c.gone {
                continue;
            }
            for _ in 0..READS_PER_TICK {
                match c.ws.read() {
                    Ok(Message::Text(t)) => request(c, t.as_str(), &self.shared),
                    Ok(Message::Binary(_)) => reply(
                        c,
                        Level::Error,
                        "binary client messages are not supported: this server only publishes (capabilities [])",
                    ),
                    Ok(_) => {}
                    Err(WsError::Io(e)) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(WsError::Capacity(e)) => {
                        tracing::debug!(peer = %c.peer, error = %e, "live view: message too large");
                        reply(c, Level::Error, &format!("message refused: {e}"));
                        let _ = c.ws.close(Some(CloseFrame {
                            code: CloseCode::Size,
                            reason: "message too large".into(),
                        }));
                        let _ = c.ws.flush();
                        c.gone = true;
                        break;
                    }
                    Err(e) => {
                        tracing::debug!(peer = %c.peer, error = %e, "live view: client gone");
                        c.gone = true;
                        break;
                    }
                }
            }
            if c.gone {
                continue;
            }
            match c.ws.flush() {
                Ok(()) => c.stalled_since = None,
                Err(WsError::Io(e)) if e.kind() == ErrorKind::WouldBlock => {
                    let since = *c.stalled_since.get_or_insert(now);
                    if now.duration_since(since) > self.config.write_timeout {
                        tracing::warn!(peer = %c.peer, dropped = c.dropped, "live view: client took nothing for {:?}; disconnected", self.config.write_timeout);
                        c.gone = true;
                    }
                }
                Err(e) => {
                    tracing::debug!(peer = %c.peer, error = %e, "live view: client gone");
                    c.gone = true;
                }
            }
        }
        self.remove_gone();
    }

    fn remove_gone(&mut self) {
        let shared = &self.shared;
        self.clients.retain(|c| {
            if c.gone {
                shared.clients.fetch_sub(1, Ordering::Relaxed);
                shared
                    .subscriptions
                    .fetch_sub(c.subs.len(), Ordering::Relaxed);
                tracing::info!(peer = %c.peer, dropped = c.dropped, "live view: client left");
            }
            !c.gone
        });
    }

    /// The end of the run (`Some(stopped)`: it ended, with the stop code if it stopped;
    /// `None`: it failed): `/fmc/run` to its subscribers when it ended, then a close to
    /// every client (1000 when it ended, 1001 when it failed), answered or not within
    /// [`CLOSE_WAIT`].
    fn end(&mut self, stopped: Option<Option<&str>>) {
        if let Some(stopped) = stopped {
            let end = fmc_record::run_end(
                self.summary.cycles,
                self.shared.dropped.load(Ordering::Relaxed),
                stopped,
            );
            let last = if self.base_ns.is_some() {
                self.last_ns
            } else {
                epoch_ns()
            };
            self.send(fmc_record::RUN_END_CHANNEL, last, &end);
        }
        let (code, reason) = match stopped {
            Some(_) => (CloseCode::Normal, "the run ended"),
            None => (CloseCode::Away, "the run failed"),
        };
        for c in &mut self.clients {
            if !c.gone {
                let _ = c.ws.close(Some(CloseFrame {
                    code,
                    reason: reason.into(),
                }));
            }
        }
        let deadline = Instant::now() + CLOSE_WAIT;
        while Instant::now() < deadline && self.clients.iter().any(|c| !c.gone) {
            for c in self.clients.iter_mut().filter(|c| !c.gone) {
                loop {
                    match c.ws.read() {
                        Ok(_) => {}
                        Err(WsError::Io(e)) if e.kind() == ErrorKind::WouldBlock => {
                            let _ = c.ws.flush();
                            break;
                        }
                        // Closed (the handshake done) or broken: either way, gone.
                        Err(_) => {
                            c.gone = true;
                            break;
                        }
                    }
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        for c in &mut self.clients {
            c.gone = true;
        }
        self.remove_gone();
    }
}

/// Acts on one text message of a client; a malformed one gets a `status` error.
fn request(c: &mut Client, text: &str, shared: &Shared) {
    match protocol::parse(text) {
        Ok(protocol::Request::Subscribe(subs)) => {
            for (id, ch) in subs {
                if c.subs.iter().any(|(s, _)| *s == id) {
                    reply(
                        c,
                        Level::Error,
                        &format!("subscribe: subscription id {id} is in use"),
                    );
                } else if c.subs.iter().any(|(_, x)| *x == ch) {
                    reply(
                        c,
                        Level::Warning,
                        &format!(
                            "subscribe: channel {} ({}) is already subscribed",
                            protocol::channel_id(ch),
                            fmc_record::CHANNELS[ch].topic
                        ),
                    );
                } else {
                    c.subs.push((id, ch));
                    shared.subscriptions.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        Ok(protocol::Request::Unsubscribe(ids)) => {
            for id in ids {
                match c.subs.iter().position(|(s, _)| *s == id) {
                    Some(i) => {
                        c.subs.swap_remove(i);
                        shared.subscriptions.fetch_sub(1, Ordering::Relaxed);
                    }
                    None => reply(
                        c,
                        Level::Warning,
                        &format!("unsubscribe: no subscription {id}"),
                    ),
                }
            }
        }
        Err(why) => reply(c, Level::Error, &why),
    }
}

/// Queues a `status` message for `c` (a client too slow for it misses it).
fn reply(c: &mut Client, level: Level, message: &str) {
    tracing::debug!(peer = %c.peer, message, "live view: status to client");
    match c.ws.write(Message::text(protocol::status(level, message))) {
        Ok(()) | Err(WsError::WriteBufferFull(_)) => {}
        Err(WsError::Io(e)) if e.kind() == ErrorKind::WouldBlock => {}
        Err(_) => c.gone = true,
    }
}

/// The handshake with one connection (blocking, with time-outs), on its own thread: the
/// subprotocol negotiated, then `serverInfo` and `advertise`, or — past the cap — a
/// `status` error and a close. An admitted client goes to the server thread.
fn greet(
    stream: TcpStream,
    peer: SocketAddr,
    config: &LiveConfig,
    shared: &Shared,
    greeting: &Greeting,
    tx: &Sender<Client>,
) {
    let timeout = Some(config.write_timeout.max(Duration::from_millis(100)));
    if stream.set_nonblocking(false).is_err()
        || stream.set_read_timeout(timeout).is_err()
        || stream.set_write_timeout(timeout).is_err()
    {
        return;
    }
    let _ = stream.set_nodelay(true);
    let negotiate = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        let offered = req
            .headers()
            .get_all("Sec-WebSocket-Protocol")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(','))
            .any(|p| p.trim() == SUBPROTOCOL);
        if offered {
            resp.headers_mut().insert(
                "Sec-WebSocket-Protocol",
                tungstenite::http::HeaderValue::from_static(SUBPROTOCOL),
            );
            Ok(resp)
        } else {
            let mut e = ErrorResponse::new(Some(format!(
                "this server speaks the WebSocket subprotocol {SUBPROTOCOL} only\n"
            )));
            *e.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
            Err(e)
        }
    };
    let mut ws =
        match tungstenite::accept_hdr_with_config(stream, negotiate, Some(ws_config(config))) {
            Ok(ws) => ws,
            Err(e) => {
                tracing::debug!(%peer, error = %e, "live view: handshake failed");
                return;
            }
        };
    let cap = config.max_clients;
    let admitted = shared
        .clients
        .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| {
            (n < cap).then_some(n + 1)
        })
        .is_ok();
    if ws
        .send(Message::text(greeting.server_info.clone()))
        .is_err()
    {
        if admitted {
            shared.clients.fetch_sub(1, Ordering::Relaxed);
        }
        return;
    }
    if !admitted {
        shared.refused.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(%peer, cap, "live view: client refused, the cap is reached");
        let _ = ws.send(Message::text(protocol::status(
            Level::Error,
            &format!("too many clients: this server serves at most {cap} at once"),
        )));
        let _ = ws.close(Some(CloseFrame {
            code: CloseCode::Again,
            reason: "too many clients".into(),
        }));
        // Until the client answers the close (or the time-out).
        while ws.read().is_ok() {}
        return;
    }
    let ready = ws.send(Message::text(greeting.advertise.clone())).is_ok()
        && ws.get_ref().set_read_timeout(None).is_ok()
        && ws.get_ref().set_write_timeout(None).is_ok()
        && ws.get_ref().set_nonblocking(true).is_ok();
    if !ready {
        shared.clients.fetch_sub(1, Ordering::Relaxed);
        return;
    }
    shared.admitted.fetch_add(1, Ordering::Relaxed);
    tracing::info!(%peer, "live view: client connected");
    let client = Client {
        ws,
        peer,
        subs: Vec::new(),
        stalled_since: None,
        dropped: 0,
        gone: false,
    };
    if tx.send(client).is_err() {
        // The server has ended.
        shared.clients.fetch_sub(1, Ordering::Relaxed);
    }
}
