//! The socketcand server's bounded session model under bursts of connections, over TCP
//! on loopback: the connection limit (clients beyond it are refused with a message, not
//! left hanging), the handshake time-out, and recovery after a burst — how soon a new
//! client is served (`< hi >`, `< ok >` to `open` and to `rawmode`, and a request
//! answered through the bus) once the burst's sessions have closed.
//!
//! The quick tests run a burst of 300; the measurement of the issue's 3,000 is ignored
//! by default:
//!
//! ```sh
//! cargo test -p fmc-can --release --test socketcand_burst -- --ignored --nocapture
//! ```
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)] // helpers outside #[test] fns; the measurement prints its numbers

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use fmc_can::{
    AcceptanceFilter, BitRate, CanFilter, ClockMode, DEFAULT_MAX_SESSIONS, ServerLimits,
    SocketcandClient, SocketcandError, SocketcandServer, VirtualBus,
};
use fmc_devices::{CanBus, CanFrame, CanId};

/// Answers `0x0C1 [a, b]` with `0x0A1 [a, b, 0x38, 0x46]` until dropped (a device).
struct Responder {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Responder {
    fn spawn(bus: &VirtualBus) -> Responder {
        let mut node = bus.node();
        node.set_filters(&[CanFilter::exact(0x0c1)]).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    if let Ok(Some(f)) = node.recv(Duration::from_millis(20)) {
                        let mut d = f.data().to_vec();
                        d.extend_from_slice(&[0x38, 0x46]);
                        let reply = CanFrame::new(CanId::new(0x0a1).unwrap(), &d).unwrap();
                        let _ = node.send(&reply);
                    }
                }
            })
        };
        Responder {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Responder {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn served_bus(limits: ServerLimits) -> (VirtualBus, SocketcandServer, Responder) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
    let srv =
        SocketcandServer::spawn_with("127.0.0.1:0".parse().unwrap(), bus.clone(), "can0", limits)
            .unwrap();
    let r = Responder::spawn(&bus);
    (bus, srv, r)
}

/// Reads one `< … >` message (or `None` at EOF or after `deadline`).
fn message(s: &mut TcpStream, deadline: Instant) -> Option<String> {
    let mut buf = Vec::new();
    let mut b = [0u8; 1];
    while Instant::now() < deadline {
        let left = deadline.saturating_duration_since(Instant::now());
        s.set_read_timeout(Some(left.max(Duration::from_millis(1))))
            .ok()?;
        match s.read(&mut b) {
            Ok(0) => return None,
            Ok(_) => {
                buf.push(b[0]);
                if b[0] == b'>' {
                    return Some(String::from_utf8_lossy(&buf).into_owned());
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => return None,
        }
    }
    None
}

/// How one connection attempt went.
#[derive(Debug)]
enum Outcome {
    /// Handshake done: in RAW mode.
    Raw(TcpStream),
    /// `< error too many sessions >` instead of `< hi >`.
    Refused,
    /// Anything else (time-out, EOF, a wrong reply).
    Failed(String),
}

/// Connects and does the handshake python-can does, each step within `t`.
fn session(addr: SocketAddr, t: Duration) -> Outcome {
    let deadline = Instant::now() + t;
    let mut s = match TcpStream::connect_timeout(&addr, t) {
        Ok(s) => s,
        Err(e) => return Outcome::Failed(format!("connect: {e}")),
    };
    let _ = s.set_nodelay(true);
    match message(&mut s, deadline).as_deref() {
        Some("< hi >") => {}
        Some("< error too many sessions >") => return Outcome::Refused,
        other => return Outcome::Failed(format!("instead of hi: {other:?}")),
    }
    for (cmd, what) in [(&b"< open can0 >"[..], "open"), (b"< rawmode >", "rawmode")] {
        if s.write_all(cmd).is_err() {
            return Outcome::Failed(format!("write {what}"));
        }
        match message(&mut s, deadline).as_deref() {
            Some("< ok >") => {}
            other => return Outcome::Failed(format!("{what}: {other:?}")),
        }
    }
    Outcome::Raw(s)
}

/// How long until a new client is served: handshake done and a request answered by the
/// responder through the bus. Retries until `give_up`.
fn time_to_serve(addr: SocketAddr, give_up: Duration) -> Option<Duration> {
    let t0 = Instant::now();
    while t0.elapsed() < give_up {
        if let Ok(mut c) = SocketcandClient::connect(addr, "can0", Duration::from_secs(1)) {
            let req = CanFrame::new(CanId::new(0x0c1).unwrap(), &[0x0a, 0x1d]).unwrap();
            if c.send(&req).is_ok() {
                let end = Instant::now() + Duration::from_secs(1);
                while Instant::now() < end {
                    match c.recv(Duration::from_millis(100)) {
                        Ok(Some(f)) if f.id().raw() == 0x0a1 => return Some(t0.elapsed()),
                        Ok(_) => {}
                        Err(_) => break,
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

/// What a burst did and how the server came out of it.
#[derive(Debug)]
struct Burst {
    raw: usize,
    refused: usize,
    failed: Vec<String>,
    opened_in: Duration,
    /// The server's threads with every burst connection open.
    threads_at_peak: usize,
    sessions_at_peak: usize,
    /// From closing every burst connection to a new client served.
    recovery: Option<Duration>,
    /// From closing to the server counting no session.
    drained: Option<Duration>,
}

/// `n` connections from `workers` threads, all held open, then all closed at once.
fn concurrent_burst(srv: &SocketcandServer, n: usize, workers: usize) -> Burst {
    let addr = srv.addr();
    let t0 = Instant::now();
    let per = n.div_ceil(workers);
    let handles: Vec<_> = (0..workers)
        .map(|w| {
            let count = per.min(n.saturating_sub(w * per));
            std::thread::spawn(move || {
                (0..count)
                    .map(|_| session(addr, Duration::from_secs(5)))
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    let outcomes: Vec<Outcome> = handles
        .into_iter()
        .flat_map(|h| h.join().unwrap())
        .collect();
    let opened_in = t0.elapsed();
    let sessions_at_peak = srv.sessions();
    let threads_at_peak = srv.threads();
    let mut b = Burst {
        raw: 0,
        refused: 0,
        failed: Vec::new(),
        opened_in,
        threads_at_peak,
        sessions_at_peak,
        recovery: None,
        drained: None,
    };
    let mut open = Vec::new();
    for o in outcomes {
        match o {
            Outcome::Raw(s) => {
                b.raw += 1;
                open.push(s);
            }
            Outcome::Refused => b.refused += 1,
            Outcome::Failed(e) => b.failed.push(e),
        }
    }
    drop(open);
    let closed = Instant::now();
    b.recovery = time_to_serve(addr, Duration::from_secs(30));
    let end = closed + Duration::from_secs(30);
    while Instant::now() < end {
        if srv.sessions() == 0 {
            b.drained = Some(closed.elapsed());
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    b
}

/// `n` sessions opened and closed one after another.
fn sequential_burst(srv: &SocketcandServer, n: usize) -> Burst {
    let addr = srv.addr();
    let t0 = Instant::now();
    let mut b = Burst {
        raw: 0,
        refused: 0,
        failed: Vec::new(),
        opened_in: Duration::ZERO,
        threads_at_peak: 0,
        sessions_at_peak: 0,
        recovery: None,
        drained: None,
    };
    for _ in 0..n {
        match session(addr, Duration::from_secs(5)) {
            Outcome::Raw(s) => {
                b.raw += 1;
                drop(s);
            }
            Outcome::Refused => b.refused += 1,
            Outcome::Failed(e) => b.failed.push(e),
        }
    }
    b.opened_in = t0.elapsed();
    let closed = Instant::now();
    b.recovery = time_to_serve(addr, Duration::from_secs(30));
    let end = closed + Duration::from_secs(30);
    while Instant::now() < end {
        if srv.sessions() == 0 {
            b.drained = Some(closed.elapsed());
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    b
}

fn check(b: &Burst, n: usize, cap: usize, concurrent: bool) {
    assert!(
        b.failed.is_empty(),
        "{} failed: {:?}",
        b.failed.len(),
        &b.failed[..b.failed.len().min(5)]
    );
    assert_eq!(b.raw + b.refused, n, "{b:?}");
    if concurrent {
        // Every connection held open: exactly `cap` admitted, the rest refused; the
        // server's threads bounded (accept + session + RAW forwarder per session).
        assert_eq!(b.raw, cap.min(n), "{b:?}");
        assert_eq!(b.sessions_at_peak, cap.min(n), "{b:?}");
        assert_eq!(b.threads_at_peak, 1 + 2 * cap.min(n), "{b:?}");
    } else {
        assert_eq!(b.refused, 0, "{b:?}");
    }
    let recovery = b.recovery.expect("a new client is served after the burst");
    assert!(
        recovery < Duration::from_secs(1),
        "served {recovery:?} after the burst: {b:?}"
    );
    assert!(
        b.drained.is_some_and(|d| d < Duration::from_secs(1)),
        "{b:?}"
    );
}

#[test]
fn a_burst_of_300_connections_is_capped_refused_clearly_and_recovered_from_at_once() {
    let cap = 16;
    let limits = ServerLimits {
        max_sessions: cap,
        ..ServerLimits::default()
    };
    let (_bus, srv, _r) = served_bus(limits);
    let b = concurrent_burst(&srv, 300, 4);
    check(&b, 300, cap, true);
    // (More if the client measuring recovery came before the last sessions had ended.)
    assert!(srv.refused() >= 300 - cap as u64);
    assert_eq!(srv.threads(), 1, "only the accept thread is left");
    // Our client reports the refusal as a refusal naming the cause.
    let held: Vec<_> = (0..cap)
        .map(|_| SocketcandClient::connect(srv.addr(), "can0", Duration::from_secs(5)).unwrap())
        .collect();
    let e = SocketcandClient::connect(srv.addr(), "can0", Duration::from_secs(5)).unwrap_err();
    assert!(
        matches!(&e, SocketcandError::Refused(m) if m.contains("too many sessions")),
        "{e}"
    );
    drop(held);
    assert!(
        time_to_serve(srv.addr(), Duration::from_secs(5))
            .is_some_and(|t| t < Duration::from_secs(1))
    );
}

#[test]
fn a_churn_of_300_sessions_leaves_nothing_behind() {
    let (_bus, srv, _r) = served_bus(ServerLimits::default());
    let b = sequential_burst(&srv, 300);
    check(&b, 300, DEFAULT_MAX_SESSIONS, false);
    assert_eq!(srv.served(), 301, "300 and the one measuring recovery");
}

#[test]
fn a_connection_that_never_opens_the_bus_is_closed() {
    let limits = ServerLimits {
        max_sessions: 2,
        handshake_timeout: Duration::from_millis(300),
        ..ServerLimits::default()
    };
    let (_bus, srv, _r) = served_bus(limits);
    // Two silent connections fill the server.
    let mut a = TcpStream::connect(srv.addr()).unwrap();
    let mut b = TcpStream::connect(srv.addr()).unwrap();
    let end = Instant::now() + Duration::from_secs(2);
    assert_eq!(message(&mut a, end).as_deref(), Some("< hi >"));
    assert_eq!(message(&mut b, end).as_deref(), Some("< hi >"));
    assert!(matches!(
        session(srv.addr(), Duration::from_secs(2)),
        Outcome::Refused
    ));
    // After the handshake time-out both are closed and their slots free.
    let t0 = Instant::now();
    assert_eq!(message(&mut a, t0 + Duration::from_secs(5)), None, "closed");
    let closed_after = t0.elapsed();
    assert!(closed_after < Duration::from_secs(2), "{closed_after:?}");
    assert!(time_to_serve(srv.addr(), Duration::from_secs(5)).is_some());
}

/// The issue's burst: 3,000 connections at once (from 8 threads, all held open, then
/// closed), and 3,000 sessions opened and closed one after another; prints the numbers.
#[test]
#[ignore = "measurement: 3,000-session bursts (a few seconds in release); run with --ignored --nocapture"]
fn measure_recovery_after_3000_sessions() {
    let (_bus, srv, _r) = served_bus(ServerLimits::default());
    let b = concurrent_burst(&srv, 3000, 8);
    eprintln!(
        "concurrent burst of 3000: {} served, {} refused, {} failed, in {:.2?}; {} sessions and {} server threads at the peak; new client served {:.2?} after close; no session left after {:.2?}",
        b.raw,
        b.refused,
        b.failed.len(),
        b.opened_in,
        b.sessions_at_peak,
        b.threads_at_peak,
        b.recovery.unwrap_or(Duration::MAX),
        b.drained.unwrap_or(Duration::MAX)
    );
    check(&b, 3000, DEFAULT_MAX_SESSIONS, true);
    let b = sequential_burst(&srv, 3000);
    eprintln!(
        "sequential churn of 3000: {} served, {} refused, {} failed, in {:.2?}; new client served {:.2?} after the last close; no session left after {:.2?}",
        b.raw,
        b.refused,
        b.failed.len(),
        b.opened_in,
        b.recovery.unwrap_or(Duration::MAX),
        b.drained.unwrap_or(Duration::MAX)
    );
    check(&b, 3000, DEFAULT_MAX_SESSIONS, false);
}
