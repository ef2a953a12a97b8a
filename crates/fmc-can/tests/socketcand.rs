//! The socketcand server and client on TCP loopback, bus level: the server's protocol as
//! raw TCP clients see it (socketcand's handshake, python-can's send form, errors), and
//! the client as a `CanBus` with filters and timestamps on its own clock. A responder
//! thread on the virtual bus stands in for a device: it answers identifier `0x0C1` with
//! `0x0A1` and the request's bytes followed by `0x38 0x46`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use fmc_can::{
    AcceptanceFilter, BitRate, CanFilter, ClockMode, SocketcandClient, SocketcandError,
    SocketcandServer, VirtualBus,
};
use fmc_devices::{CanBus, CanFrame, CanId, Clock, Error, ErrorKind};

const TCP: Duration = Duration::from_secs(10);

fn server() -> (VirtualBus, SocketcandServer) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
    let srv = SocketcandServer::spawn("127.0.0.1:0".parse().unwrap(), bus.clone(), "can0").unwrap();
    (bus, srv)
}

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(CanId::new(id).unwrap(), data).unwrap()
}

/// Answers `0x0C1 [a, b]` with `0x0A1 [a, b, 0x38, 0x46]` until dropped.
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
                        node.send(&frame(0x0a1, &d)).unwrap();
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

struct Raw {
    s: TcpStream,
    buf: Vec<u8>,
}

impl Raw {
    fn connect(srv: &SocketcandServer) -> Raw {
        let s = TcpStream::connect(srv.addr()).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        Raw { s, buf: Vec::new() }
    }
    fn send(&mut self, t: &str) {
        self.s.write_all(t.as_bytes()).unwrap();
    }
    /// Reads until `want` messages `< … >` have arrived (or 10 s), returns them.
    fn messages(&mut self, want: usize) -> Vec<String> {
        let end = Instant::now() + TCP;
        let mut b = [0u8; 1024];
        loop {
            let text = String::from_utf8_lossy(&self.buf).into_owned();
            let n = text.matches('>').count();
            if n >= want || Instant::now() > end {
                let mut out = Vec::new();
                let mut rest = text.as_str();
                while let (Some(a), Some(z)) = (rest.find('<'), rest.find('>')) {
                    out.push(rest[a..=z].to_string());
                    rest = &rest[z + 1..];
                }
                self.buf = rest.as_bytes().to_vec();
                return out;
            }
            match self.s.read(&mut b) {
                Ok(0) => return vec!["EOF".into()],
                Ok(k) => self.buf.extend_from_slice(&b[..k]),
                Err(_) => {}
            }
        }
    }
    fn handshake(&mut self) {
        assert_eq!(self.messages(1), ["< hi >"]);
        self.send("< open can0 >");
        assert_eq!(self.messages(1), ["< ok >"]);
        self.send("< rawmode >");
        assert_eq!(self.messages(1), ["< ok >"]);
    }
}

#[test]
fn the_server_speaks_socketcand_to_raw_clients() {
    let (bus, srv) = server();
    let _responder = Responder::spawn(&bus);
    // Unknown bus: error, then the server closes.
    let mut r = Raw::connect(&srv);
    assert_eq!(r.messages(1), ["< hi >"]);
    r.send("< open vcan9 >");
    assert_eq!(r.messages(1), ["< error could not open bus >"]);
    assert_eq!(r.messages(1), ["EOF"]);
    // NO_BUS: unknown command.
    let mut r = Raw::connect(&srv);
    assert_eq!(r.messages(1), ["< hi >"]);
    r.send("< rawmode >");
    assert_eq!(r.messages(1), ["< error unknown command >"]);
    r.send("< open can0 >");
    assert_eq!(r.messages(1), ["< ok >"]);
    // BCM after open: switching to BCM again is not a switch; echo works.
    r.send("< bcmmode >< echo >");
    assert_eq!(r.messages(2), ["< error unknown command >", "< echo >"]);
    r.send("< rawmode >");
    assert_eq!(r.messages(1), ["< ok >"]);

    // A second client sends python-can style (lowercase, unpadded): GET version of
    // module 1; the first client sees the request and the module's reply, the sender
    // sees only the reply.
    let mut py = Raw::connect(&srv);
    py.handshake();
    py.send("< send 0C1 2 a 1d >");
    let seen = r.messages(2);
    assert_eq!(seen.len(), 2, "{seen:?}");
    let check = |m: &str, id: &str, data: &str| {
        let parts: Vec<&str> = m.split(' ').collect();
        assert_eq!(parts[0], "<");
        assert_eq!(parts[1], "frame");
        assert_eq!(parts[2], id, "{m}");
        let (secs, micros) = parts[3].split_once('.').unwrap();
        assert!(secs.parse::<u64>().unwrap() > 1_600_000_000);
        assert_eq!(micros.len(), 6);
        assert_eq!(parts[4], data, "{m}");
        assert_eq!(parts[5], ">");
    };
    check(&seen[0], "0C1", "0A1D");
    check(&seen[1], "0A1", "0A1D3846");
    let got = py.messages(1);
    assert_eq!(got.len(), 1, "{got:?}");
    check(&got[0], "0A1", "0A1D3846");
    // Malformed sends are dropped silently; the session goes on.
    py.send("< send 0C1 3 a 1d >< send 12345678 0  >< echo >");
    assert_eq!(py.messages(1), ["< echo >"]);
    // A client of this crate shares the bus with the raw sessions.
    let mut c = SocketcandClient::connect(srv.addr(), "can0", TCP).unwrap();
    c.send(&frame(0x0c1, &[0x0a, 0x1d])).unwrap();
    let got = c.recv(TCP).unwrap().unwrap();
    assert_eq!(
        (got.id().raw(), got.data()),
        (0x0a1, &[0x0a, 0x1d, 0x38, 0x46][..])
    );
    assert!(srv.sessions() >= 3);
}

#[test]
fn the_client_filters_timestamps_and_reports_a_closed_server() {
    let (bus, srv) = server();
    let _responder = Responder::spawn(&bus);
    let mut a = SocketcandClient::connect(srv.addr(), "can0", TCP).unwrap();
    let mut b = SocketcandClient::connect(srv.addr(), "can0", TCP).unwrap();
    // Wait out the server's RAW grace period, so nothing sent now is held back.
    std::thread::sleep(Duration::from_millis(100));
    // `b` accepts replies only: it sees the reply but not `a`'s request, and `a` never
    // gets its own frame back.
    b.set_filters(&[CanFilter::new(0x0a0, 0x7e0)]).unwrap();
    let before = b.now();
    a.send(&frame(0x0c1, &[0x0a, 0x1d])).unwrap();
    let t = b.recv_timestamped(TCP).unwrap().unwrap();
    assert_eq!(t.frame.id().raw(), 0x0a1);
    // The server's timestamp, on `b`'s clock: after the send, not in the future.
    let after = b.now();
    assert!(
        t.at + Duration::from_millis(5) >= before && t.at <= after + Duration::from_millis(5),
        "{before} <= {} <= {after}",
        t.at
    );
    assert!(b.skipped() >= 1, "the request was filtered out");
    let first = a.recv(TCP).unwrap().unwrap();
    assert_eq!(first.id().raw(), 0x0a1);
    assert!(a.recv(Duration::from_millis(100)).unwrap().is_none());
    // Extended frames cannot be sent (the bus is 11-bit); nothing here makes one, so
    // check the error's kind mapping instead.
    assert_eq!(SocketcandError::BadFrame.kind(), ErrorKind::InvalidCommand);
    // An unknown bus is a refusal naming it.
    let e = SocketcandClient::connect(srv.addr(), "vcan9", TCP).unwrap_err();
    assert!(matches!(e, SocketcandError::Refused(_)), "{e}");
    assert_eq!(e.kind(), ErrorKind::Configuration);
    // The server goes away: the client sees a disconnection.
    drop(srv);
    let e = loop {
        match a.recv(Duration::from_millis(200)) {
            Ok(_) => continue,
            Err(e) => break e,
        }
    };
    assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
}
