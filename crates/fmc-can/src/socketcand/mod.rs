//! socketcand over TCP (reference `socketcand.md`): a [`SocketcandClient`] that is a
//! [`CanBus`] for a bus on another machine (real socketcand, or this crate's server), and
//! a [`SocketcandServer`] that serves a [`VirtualBus`] to any socketcand client
//! (python-can's `socketcand` interface, socketcandcl, this crate's client).
//!
//! ```
//! use std::time::Duration;
//! use fmc_devices::{CanBus, CanFrame, CanId};
//! use fmc_can::{BitRate, ClockMode, SocketcandClient, SocketcandServer, VirtualBus};
//!
//! let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
//! let server = SocketcandServer::spawn("127.0.0.1:0".parse()?, bus.clone(), "can0")?;
//! let mut a = SocketcandClient::connect(server.addr(), "can0", Duration::from_secs(5))?;
//! let mut b = SocketcandClient::connect(server.addr(), "can0", Duration::from_secs(5))?;
//! a.send(&CanFrame::new(CanId::new(0x0e1)?, &[0x0a, 0x1d])?)?;
//! let f = b.recv(Duration::from_secs(5))?.expect("frame");
//! assert_eq!(f.data(), &[0x0a, 0x1d]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod proto;

use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use fmc_devices::{
    CanBus, CanFrame, CanId, Clock, Error, ErrorKind, ErrorType, Timestamp, WallClock,
};
use thiserror::Error;

use self::proto::{
    Framer, Message, Simple, WireFrame, WireTimestamp, format_frame, format_send, parse,
};
use crate::virtual_bus::{NodeCloser, VirtualBus, VirtualNode};
use crate::{AcceptanceFilter, CanFilter, Timestamped};

/// Grace period after the RAW-mode `< ok >` before the server forwards bus frames, so no
/// frame shares a TCP segment with the `< ok >` (reference §8.3, §10.5).
pub const RAW_GRACE: Duration = Duration::from_millis(50);

/// What went wrong talking socketcand.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SocketcandError {
    /// The socket failed.
    #[error("socketcand {context}: {source}")]
    Io {
        /// What was being done.
        context: &'static str,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The server closed the connection.
    #[error("socketcand server closed the connection")]
    Closed,
    /// The handshake did not go as the protocol says.
    #[error("socketcand handshake: expected `{expected}`, got `{got}`")]
    Handshake {
        /// The message expected.
        expected: &'static str,
        /// What arrived.
        got: String,
    },
    /// The server refused (`< error … >`), e.g. an unknown bus name.
    #[error("socketcand server refused: {0}")]
    Refused(String),
    /// The frame cannot be sent (the server carries classic frames only).
    #[error("frame cannot be sent over socketcand")]
    BadFrame,
}

impl SocketcandError {
    fn io(context: &'static str, source: io::Error) -> Self {
        SocketcandError::Io { context, source }
    }
}

impl Error for SocketcandError {
    fn kind(&self) -> ErrorKind {
        match self {
            SocketcandError::Io { source, .. }
                if matches!(
                    source.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                ErrorKind::Timeout
            }
            SocketcandError::Io { .. } | SocketcandError::Closed => ErrorKind::Disconnected,
            SocketcandError::Handshake { .. } => ErrorKind::Protocol,
            SocketcandError::Refused(_) => ErrorKind::Configuration,
            SocketcandError::BadFrame => ErrorKind::InvalidCommand,
        }
    }
}

/// A socketcand client in RAW mode: a [`CanBus`] over TCP.
///
/// Frames with extended identifiers, error messages and anything else the server sends
/// that is not a standard frame are counted and skipped (this crate's frames are 11-bit,
/// as the project's devices use). Filters are applied in the client (socketcand's RAW
/// mode has none). The [`Clock`] is the host's monotonic clock from the moment of
/// connect; received frames carry the server's timestamp in
/// [`SocketcandClient::recv_timestamped`] converted to this clock (which assumes the
/// server's and this host's wall clocks agree).
#[derive(Debug)]
pub struct SocketcandClient {
    stream: TcpStream,
    framer: Framer,
    filters: Vec<CanFilter>,
    clock: WallClock,
    start_wall: SystemTime,
    skipped: u64,
    buf: Box<[u8; 4096]>,
}

impl SocketcandClient {
    /// Connects to `addr`, opens bus `bus` and switches to RAW mode (the handshake of
    /// reference §2), each step within `timeout`.
    ///
    /// # Errors
    /// [`SocketcandError`]: connection, handshake or a refusal.
    pub fn connect(
        addr: impl ToSocketAddrs,
        bus: &str,
        timeout: Duration,
    ) -> Result<SocketcandClient, SocketcandError> {
        let addr = addr
            .to_socket_addrs()
            .map_err(|e| SocketcandError::io("resolve", e))?
            .next()
            .ok_or_else(|| SocketcandError::io("resolve", io::Error::other("no address")))?;
        let stream = TcpStream::connect_timeout(&addr, timeout)
            .map_err(|e| SocketcandError::io("connect", e))?;
        stream
            .set_nodelay(true)
            .map_err(|e| SocketcandError::io("set TCP_NODELAY", e))?;
        let mut c = SocketcandClient {
            stream,
            framer: Framer::new(),
            filters: Vec::new(),
            clock: WallClock::new(),
            start_wall: SystemTime::now(),
            skipped: 0,
            buf: Box::new([0; 4096]),
        };
        c.expect("< hi >", timeout, |m| matches!(m, Message::Hi))?;
        c.write(Simple("open", Some(bus)).to_string().as_bytes())?;
        c.expect("< ok >", timeout, |m| matches!(m, Message::Ok))?;
        c.write(b"< rawmode >")?;
        c.expect("< ok >", timeout, |m| matches!(m, Message::Ok))?;
        tracing::debug!(%addr, bus, "socketcand client in RAW mode");
        Ok(c)
    }

    fn write(&mut self, b: &[u8]) -> Result<(), SocketcandError> {
        self.stream
            .write_all(b)
            .map_err(|e| SocketcandError::io("write", e))
    }

    fn fill(&mut self, timeout: Duration) -> Result<bool, SocketcandError> {
        self.stream
            .set_read_timeout(Some(timeout.max(Duration::from_micros(100))))
            .map_err(|e| SocketcandError::io("set read timeout", e))?;
        match self.stream.read(&mut self.buf[..]) {
            Ok(0) => Err(SocketcandError::Closed),
            Ok(n) => {
                self.framer.extend(&self.buf[..n]);
                Ok(true)
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(false)
            }
            Err(e) => Err(SocketcandError::io("read", e)),
        }
    }

    fn expect(
        &mut self,
        expected: &'static str,
        timeout: Duration,
        ok: impl Fn(&Message<'_>) -> bool,
    ) -> Result<(), SocketcandError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(m) = self.framer.next_message() {
                let text = String::from_utf8_lossy(m).into_owned();
                return match parse(m) {
                    Ok(ref msg) if ok(msg) => Ok(()),
                    Ok(Message::Error(e)) => Err(SocketcandError::Refused(e.to_string())),
                    _ => Err(SocketcandError::Handshake {
                        expected,
                        got: text,
                    }),
                };
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(SocketcandError::io(
                    "handshake",
                    io::Error::new(io::ErrorKind::TimedOut, expected),
                ));
            }
            self.fill(deadline - now)?;
        }
    }

    /// Messages skipped so far (not standard frames, or rejected by the filters).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    fn next_buffered(&mut self) -> Option<Timestamped> {
        while let Some(m) = self.framer.next_message() {
            match parse(m) {
                Ok(Message::Frame { frame, timestamp }) if !frame.extended => {
                    let accepted = CanFilter::any_matches(&self.filters, frame.id as u16);
                    let can = CanId::new(frame.id as u16)
                        .ok()
                        .and_then(|id| CanFrame::new(id, frame.data()).ok());
                    match can {
                        Some(f) if accepted => {
                            let wall =
                                UNIX_EPOCH + Duration::new(timestamp.secs, timestamp.micros * 1000);
                            let at = Timestamp::from_duration(
                                wall.duration_since(self.start_wall)
                                    .unwrap_or(Duration::ZERO),
                            );
                            return Some(Timestamped { frame: f, at });
                        }
                        _ => self.skipped += 1,
                    }
                }
                Ok(other) => {
                    tracing::trace!(?other, "socketcand message skipped");
                    self.skipped += 1;
                }
                Err(e) => {
                    tracing::debug!(error = %e, "bad socketcand message skipped");
                    self.skipped += 1;
                }
            }
        }
        None
    }

    /// The next frame with the server's timestamp (on this client's clock), or `None`
    /// after `timeout`.
    ///
    /// # Errors
    /// [`SocketcandError`] if the connection fails or closes.
    pub fn recv_timestamped(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<Timestamped>, SocketcandError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(t) = self.next_buffered() {
                return Ok(Some(t));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            self.fill(deadline - now)?;
        }
    }
}

impl ErrorType for SocketcandClient {
    type Error = SocketcandError;
}

impl CanBus for SocketcandClient {
    fn send(&mut self, frame: &CanFrame) -> Result<(), SocketcandError> {
        let w = WireFrame::standard(u32::from(frame.id().raw()), frame.data())
            .ok_or(SocketcandError::BadFrame)?;
        let mut buf = [0u8; 64];
        let n = format_send(&w, &mut buf);
        self.write(&buf[..n])
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, SocketcandError> {
        Ok(self.recv_timestamped(timeout)?.map(|t| t.frame))
    }
}

impl AcceptanceFilter for SocketcandClient {
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<(), SocketcandError> {
        self.filters = filters.to_vec();
        Ok(())
    }
}

impl Clock for SocketcandClient {
    fn now(&self) -> Timestamp {
        self.clock.now()
    }
}

/// The bounds of a [`SocketcandServer`]: how many sessions it serves at once and how
/// long a client may keep a session busy without doing its part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServerLimits {
    /// Sessions served at once. A client beyond them gets `< error too many sessions >`
    /// in place of `< hi >` and is closed (python-can reports the text; this crate's
    /// client a [`SocketcandError::Refused`]).
    pub max_sessions: usize,
    /// How long a new connection has to `< open >` the bus before it is closed, so idle
    /// connections cannot hold session slots.
    pub handshake_timeout: Duration,
    /// How long a write to a client may block (the client stopped reading) before its
    /// session is ended.
    pub write_timeout: Duration,
}

/// Idle time after which a session's TCP keepalive probes start.
const KEEPALIVE_IDLE: Duration = Duration::from_secs(10);

/// Sessions a server serves at once by default ([`ServerLimits::default`]).
pub const DEFAULT_MAX_SESSIONS: usize = 32;

impl Default for ServerLimits {
    fn default() -> Self {
        ServerLimits {
            max_sessions: DEFAULT_MAX_SESSIONS,
            handshake_timeout: Duration::from_secs(10),
            write_timeout: Duration::from_secs(2),
        }
    }
}

/// Serves a [`VirtualBus`] over the socketcand protocol (reference §10's checklist):
/// `< hi >` on accept, `< open NAME >` for the one bus served, RAW mode (frames out in
/// socketcand's exact RAW layout with the bus's time as Unix timestamps, `< send >`
/// in), BCM mode for `send` and `echo` only, `< echo >` everywhere after `open`,
/// `< error unknown command >` otherwise. Each session is an unclocked pair of bus nodes,
/// so a client never receives its own frames. Extended-ID sends are dropped (the virtual
/// bus is 11-bit), as socketcand drops malformed sends: silently, with a log line.
///
/// **Bounded sessions** ([`ServerLimits`]): at most `max_sessions` at once (beyond:
/// `< error too many sessions >`, then close); each session is one thread, plus one
/// forwarding bus frames while it is in RAW mode, so the server never runs more than
/// `1 + 2 × max_sessions` threads; a session's backlog of bus frames is its node's
/// receive queue ([`crate::virtual_bus::RX_QUEUE_LEN`] frames, the oldest dropped
/// first); a connection that does not `open` within `handshake_timeout`, or whose
/// client stops reading for `write_timeout`, is closed, and TCP keepalive drops a client
/// that vanished without closing after about 25 s of silence. Sessions end as soon as their
/// client closes, so a burst of thousands of connections leaves nothing behind (a new
/// client is served within milliseconds: `tests/socketcand_burst.rs`).
///
/// Serve a [`ClockMode::Paced`](crate::ClockMode::Paced) bus: outside clients live in
/// wall-clock time.
#[derive(Debug)]
pub struct SocketcandServer {
    addr: SocketAddr,
    limits: ServerLimits,
    shared: Arc<ServerShared>,
    accept: Option<JoinHandle<()>>,
}

#[derive(Debug, Default)]
struct ServerShared {
    stop: AtomicBool,
    live: AtomicUsize,
    forwarders: AtomicUsize,
    served: AtomicU64,
    refused: AtomicU64,
    sessions: Mutex<Vec<Session>>,
}

impl ServerShared {
    fn registry(&self) -> std::sync::MutexGuard<'_, Vec<Session>> {
        self.sessions.lock().unwrap_or_else(|e| e.into_inner())
    }
}

#[derive(Debug)]
struct Session {
    stream: TcpStream,
    thread: Option<JoinHandle<()>>,
}

/// Counts a session as live until dropped (at the end of its thread, however it ends).
struct Live(Arc<ServerShared>);

impl Drop for Live {
    fn drop(&mut self) {
        self.0.live.fetch_sub(1, Ordering::SeqCst);
    }
}

impl SocketcandServer {
    /// Listens on `bind` (port 0 picks a free port) and serves `bus` under `bus_name`
    /// with the [`ServerLimits::default`].
    ///
    /// # Errors
    /// The listener could not be opened.
    pub fn spawn(
        bind: SocketAddr,
        bus: VirtualBus,
        bus_name: &str,
    ) -> io::Result<SocketcandServer> {
        SocketcandServer::spawn_with(bind, bus, bus_name, ServerLimits::default())
    }

    /// [`SocketcandServer::spawn`] with explicit limits (`max_sessions` at least 1).
    ///
    /// # Errors
    /// The listener could not be opened.
    pub fn spawn_with(
        bind: SocketAddr,
        bus: VirtualBus,
        bus_name: &str,
        limits: ServerLimits,
    ) -> io::Result<SocketcandServer> {
        let limits = ServerLimits {
            max_sessions: limits.max_sessions.max(1),
            ..limits
        };
        let listener = TcpListener::bind(bind)?;
        let addr = listener.local_addr()?;
        let shared = Arc::new(ServerShared::default());
        let name = bus_name.to_string();
        let accept = {
            let shared = Arc::clone(&shared);
            std::thread::Builder::new()
                .name("socketcand-accept".into())
                .spawn(move || accept_loop(&listener, &bus, &name, limits, &shared))?
        };
        tracing::info!(%addr, bus = bus_name, max_sessions = limits.max_sessions, "socketcand server listening");
        Ok(SocketcandServer {
            addr,
            limits,
            shared,
            accept: Some(accept),
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Its limits.
    pub fn limits(&self) -> ServerLimits {
        self.limits
    }

    /// Sessions currently open.
    pub fn sessions(&self) -> usize {
        self.shared.live.load(Ordering::SeqCst)
    }

    /// Threads the server runs now: the accept thread, one per session, and one per
    /// session in RAW mode (at most `1 + 2 × max_sessions`).
    pub fn threads(&self) -> usize {
        1 + self.shared.live.load(Ordering::SeqCst) + self.shared.forwarders.load(Ordering::SeqCst)
    }

    /// Sessions served since it started.
    pub fn served(&self) -> u64 {
        self.shared.served.load(Ordering::SeqCst)
    }

    /// Connections refused because `max_sessions` were open.
    pub fn refused(&self) -> u64 {
        self.shared.refused.load(Ordering::SeqCst)
    }
}

impl Drop for SocketcandServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        // Wake the blocking accept with a connection of our own.
        let mut wake = self.addr;
        if wake.ip().is_unspecified() {
            wake.set_ip(match wake {
                SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
                SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
            });
        }
        let woke = TcpStream::connect_timeout(&wake, Duration::from_secs(1)).is_ok();
        if let Some(t) = self.accept.take() {
            if woke {
                let _ = t.join();
            } else {
                tracing::warn!(
                    "socketcand accept thread could not be woken; left to exit with the process"
                );
            }
        }
        let mut sessions = self.shared.registry();
        for s in sessions.iter_mut() {
            let _ = s.stream.shutdown(std::net::Shutdown::Both);
        }
        for s in sessions.iter_mut() {
            if let Some(t) = s.thread.take() {
                let _ = t.join();
            }
        }
    }
}

fn refuse(mut stream: TcpStream) {
    let _ = stream.set_write_timeout(Some(Duration::from_millis(100)));
    let _ = stream.write_all(b"< error too many sessions >");
    let _ = stream.shutdown(std::net::Shutdown::Write);
}

fn accept_loop(
    listener: &TcpListener,
    bus: &VirtualBus,
    name: &str,
    limits: ServerLimits,
    shared: &Arc<ServerShared>,
) {
    loop {
        let accepted = listener.accept();
        if shared.stop.load(Ordering::SeqCst) {
            break;
        }
        let (stream, peer) = match accepted {
            Ok(x) => x,
            Err(e) => {
                // E.g. EMFILE under a burst: back off briefly rather than spin.
                tracing::warn!(error = %e, "socketcand accept failed");
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
        };
        if shared.live.load(Ordering::SeqCst) >= limits.max_sessions {
            shared.refused.fetch_add(1, Ordering::SeqCst);
            tracing::debug!(%peer, "socketcand session refused: too many sessions");
            refuse(stream);
            continue;
        }
        tracing::debug!(%peer, "socketcand session");
        let Ok(keep) = stream.try_clone() else {
            continue;
        };
        shared.live.fetch_add(1, Ordering::SeqCst);
        shared.served.fetch_add(1, Ordering::SeqCst);
        let live = Live(Arc::clone(shared));
        let bus = bus.clone();
        let name = name.to_string();
        let thread = std::thread::Builder::new()
            .name("socketcand-session".into())
            .spawn(move || {
                let shared = Arc::clone(&live.0);
                let _live = live;
                if let Err(e) = serve_session(stream, &bus, &name, limits, shared) {
                    tracing::debug!(error = %e, "socketcand session ended");
                }
            });
        let thread = match thread {
            Ok(t) => Some(t),
            Err(e) => {
                // The closure (and its `Live`) was dropped: the count is back.
                tracing::warn!(error = %e, "socketcand session thread could not start");
                let _ = keep.shutdown(std::net::Shutdown::Both);
                continue;
            }
        };
        let mut s = shared.registry();
        s.retain(|x| x.thread.as_ref().is_some_and(|t| !t.is_finished()));
        s.push(Session {
            stream: keep,
            thread,
        });
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    NoBus,
    Bcm,
    Raw,
}

struct Forwarder {
    closer: NodeCloser,
    thread: JoinHandle<()>,
}

impl Forwarder {
    fn stop(self) {
        self.closer.close();
        let _ = self.thread.join();
    }
}

fn write_locked(out: &Mutex<TcpStream>, b: &[u8]) -> io::Result<()> {
    out.lock().unwrap_or_else(|e| e.into_inner()).write_all(b)
}

fn serve_session(
    stream: TcpStream,
    bus: &VirtualBus,
    name: &str,
    limits: ServerLimits,
    shared: Arc<ServerShared>,
) -> io::Result<()> {
    stream.set_nodelay(true)?;
    // A client that vanishes without closing (host down, cable pulled) is dropped after
    // about 25 s of silence: keepalive probes after 10 s, 3 of them 5 s apart.
    let keepalive = socket2::TcpKeepalive::new().with_time(KEEPALIVE_IDLE);
    #[cfg(target_os = "linux")]
    let keepalive = keepalive
        .with_interval(Duration::from_secs(5))
        .with_retries(3);
    if let Err(e) = socket2::SockRef::from(&stream).set_tcp_keepalive(&keepalive) {
        tracing::debug!(error = %e, "socketcand session without TCP keepalive");
    }
    stream.set_write_timeout(Some(limits.write_timeout))?;
    // Until the bus is open: a connection that says nothing is closed.
    stream.set_read_timeout(Some(limits.handshake_timeout))?;
    let out = Arc::new(Mutex::new(stream.try_clone()?));
    let mut input = stream;
    write_locked(&out, b"< hi >")?;
    let mut framer = Framer::new();
    let mut buf = [0u8; 4096];
    let mut mode = Mode::NoBus;
    let mut tx: Option<VirtualNode> = None;
    let mut forwarder: Option<Forwarder> = None;
    let result = 'session: loop {
        let n = match input.read(&mut buf) {
            Ok(0) => break 'session Ok(()),
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e)
                if mode == Mode::NoBus
                    && matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
            {
                tracing::debug!("socketcand connection closed: no `open` in time");
                break 'session Ok(());
            }
            Err(e) => break 'session Err(e),
        };
        framer.extend(&buf[..n]);
        while let Some(m) = framer.next_message() {
            let msg = parse(m);
            let reply: Option<&[u8]> = match (mode, msg) {
                (Mode::NoBus, Ok(Message::Open(bus_name))) => {
                    if bus_name == name {
                        mode = Mode::Bcm;
                        if let Err(e) = input.set_read_timeout(None) {
                            break 'session Err(e);
                        }
                        let mut t = bus.unclocked_node();
                        // The sending node receives nothing (its sibling does, in RAW mode).
                        let _ = t.set_filters(&[CanFilter::NONE]);
                        tx = Some(t);
                        Some(b"< ok >")
                    } else {
                        let _ = write_locked(&out, b"< error could not open bus >");
                        break 'session Ok(());
                    }
                }
                (Mode::NoBus, _) => Some(b"< error unknown command >"),
                (_, Ok(Message::Echo)) => Some(b"< echo >"),
                (Mode::Bcm, Ok(Message::RawMode)) => {
                    mode = Mode::Raw;
                    if let Some(t) = &tx {
                        let rx = t.sibling();
                        forwarder = Some(spawn_forwarder(
                            rx,
                            Arc::clone(&out),
                            bus.epoch(),
                            Arc::clone(&shared),
                        )?);
                    }
                    Some(b"< ok >")
                }
                (Mode::Raw, Ok(Message::BcmMode)) => {
                    mode = Mode::Bcm;
                    if let Some(f) = forwarder.take() {
                        f.stop();
                    }
                    Some(b"< ok >")
                }
                (_, Ok(Message::Send(w))) => {
                    match (&mut tx, CanId::new(w.id as u16)) {
                        (Some(t), Ok(id)) if !w.extended => {
                            if let Ok(f) = CanFrame::new(id, w.data())
                                && let Err(e) = t.send(&f)
                            {
                                tracing::warn!(error = %e, "virtual bus refused a frame");
                            }
                        }
                        _ => tracing::debug!(id = w.id, "extended-ID send dropped"),
                    }
                    None
                }
                (_, Err(e)) if m.starts_with(b"< send") => {
                    tracing::debug!(error = %e, "malformed send dropped");
                    None
                }
                _ => Some(b"< error unknown command >"),
            };
            if let Some(r) = reply
                && let Err(e) = write_locked(&out, r)
            {
                break 'session Err(e);
            }
        }
    };
    if let Some(f) = forwarder.take() {
        f.stop();
    }
    let _ = out
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .shutdown(std::net::Shutdown::Both);
    result
}

fn spawn_forwarder(
    mut rx: VirtualNode,
    out: Arc<Mutex<TcpStream>>,
    epoch: SystemTime,
    shared: Arc<ServerShared>,
) -> io::Result<Forwarder> {
    let closer = rx.closer();
    shared.forwarders.fetch_add(1, Ordering::SeqCst);
    let counted = Forwarding(shared);
    let thread = std::thread::Builder::new()
        .name("socketcand-forward".into())
        .spawn(move || {
            let _counted = counted;
            let mut buf = [0u8; 64];
            let mut send = |t: Timestamped| -> bool {
                let wall = epoch + t.at.as_duration();
                let d = wall.duration_since(UNIX_EPOCH).unwrap_or(Duration::ZERO);
                let ts = WireTimestamp {
                    secs: d.as_secs(),
                    micros: d.subsec_micros(),
                };
                let Some(w) = WireFrame::standard(u32::from(t.frame.id().raw()), t.frame.data())
                else {
                    return true;
                };
                let n = format_frame(&w, ts, &mut buf);
                if let Err(e) = write_locked(&out, &buf[..n]) {
                    // The client stopped reading (write time-out) or went away: end the
                    // whole session, not just the forwarding.
                    tracing::debug!(error = %e, "socketcand client not reading; session ends");
                    let _ = out
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .shutdown(std::net::Shutdown::Both);
                    return false;
                }
                true
            };
            // Frames arriving during the grace period are held (in order, as many as a
            // node's queue) and sent after it; closing the node ends the wait at once.
            let grace_end = Instant::now() + RAW_GRACE;
            let mut held: std::collections::VecDeque<Timestamped> =
                std::collections::VecDeque::new();
            loop {
                let now = Instant::now();
                if now >= grace_end {
                    break;
                }
                match rx.recv_timestamped(grace_end - now) {
                    Ok(Some(t)) => {
                        if held.len() >= crate::virtual_bus::RX_QUEUE_LEN {
                            held.pop_front();
                        }
                        held.push_back(t);
                    }
                    Ok(None) => {}
                    Err(_) => return,
                }
            }
            for t in held {
                if !send(t) {
                    return;
                }
            }
            loop {
                match rx.recv_timestamped(Duration::from_millis(200)) {
                    Ok(Some(t)) => {
                        if !send(t) {
                            break;
                        }
                    }
                    Ok(None) => {}
                    Err(_) => break,
                }
            }
        })?;
    Ok(Forwarder { closer, thread })
}

/// Counts a forwarding thread until dropped.
struct Forwarding(Arc<ServerShared>);

impl Drop for Forwarding {
    fn drop(&mut self) {
        self.0.forwarders.fetch_sub(1, Ordering::SeqCst);
    }
}
