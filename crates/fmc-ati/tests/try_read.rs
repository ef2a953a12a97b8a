//! `try_read` of the streaming drivers over real OS channels, against devices played by
//! the test itself (no simulator needed, so this runs in a hardware build too): the
//! Net F/T over UDP loopback and the serial controller's stream over a pseudo-terminal. A
//! burst of N records comes out exactly, in order, then `None`; `FtPipeline::read_latest`
//! returns the newest and has filtered all N.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::io::{Read, Write};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

use fmc_ati::netft::codec::RdtRecord;
use fmc_ati::serial::codec::{Checksum, RawRecord, encode_ascii_record, encode_binary_record};
use fmc_ati::{Calibration, NetFt, NetFtConfig, SerialConfig, SerialFt, SerialFtStream};
use fmc_devices::{ForceTorqueSensor, FtPipeline, WrenchSample};
use serialport::{SerialPort, TTYPort};

/// A box played by the test: a UDP socket connected to the driver once it has sent its
/// start request.
struct FakeBox {
    socket: UdpSocket,
    rdt_sequence: u32,
    ft_sequence: u32,
}

impl FakeBox {
    /// The datagram of the next `n` records; record i carries Fx = ft_sequence counts.
    fn datagram(&mut self, n: usize) -> Vec<u8> {
        self.rdt_sequence += 1;
        let mut d = Vec::with_capacity(36 * n);
        for _ in 0..n {
            self.ft_sequence += 1;
            let rec = RdtRecord {
                rdt_sequence: self.rdt_sequence,
                ft_sequence: self.ft_sequence,
                status: 0,
                counts: [i32::try_from(self.ft_sequence).unwrap(), 0, 0, 0, 0, 0],
            };
            d.extend_from_slice(&rec.encode());
        }
        d
    }

    fn send(&mut self, n: usize) {
        let d = self.datagram(n);
        self.socket.send(&d).unwrap();
    }
}

/// A driver started (real-time) against a fake box; the start handshake's datagram
/// (record 1) is already taken.
fn netft() -> (NetFt, FakeBox) {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut cfg = NetFtConfig::new(socket.local_addr().unwrap())
        .with_calibration(Calibration::netft_default());
    cfg.timeout = Duration::from_secs(2);
    cfg.start_wait = Duration::from_secs(2);
    cfg.start_attempts = 1;
    let mut ft = NetFt::connect(cfg).unwrap();
    let mut fake = FakeBox {
        socket,
        rdt_sequence: 0,
        ft_sequence: 0,
    };
    std::thread::scope(|s| {
        s.spawn(|| {
            let mut req = [0u8; 8];
            let (_, from) = fake.socket.recv_from(&mut req).unwrap();
            fake.socket.connect(from).unwrap();
            fake.send(1);
        });
        ft.start_realtime(0).unwrap();
    });
    (ft, fake)
}

/// `try_read` until `n` samples came (the datagrams may still be on their way), within 5 s.
fn gather(
    ft: &mut impl ForceTorqueSensor<Error = fmc_ati::AtiError>,
    n: usize,
) -> Vec<WrenchSample> {
    let t0 = Instant::now();
    let mut out = Vec::new();
    while out.len() < n {
        match ft.try_read().unwrap() {
            Some(s) => out.push(s),
            None => {
                assert!(
                    t0.elapsed() < Duration::from_secs(5),
                    "only {} of {n}",
                    out.len()
                );
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }
    out
}

#[test]
fn netft_try_read_gives_a_buffered_burst_exactly_then_none() {
    let (mut ft, mut fake) = netft();
    // The handshake's record first, then nothing.
    assert_eq!(ft.try_read().unwrap().unwrap().sequence, 1);
    assert!(ft.try_read().unwrap().is_none());
    // One datagram of 40 records: once it is in the socket, all 40 are there.
    fake.send(40);
    assert!(
        ft.transport_mut()
            .wait_readable(Duration::from_secs(5))
            .unwrap()
    );
    let got: Vec<u64> = std::iter::from_fn(|| ft.try_read().unwrap())
        .map(|s| {
            assert_eq!(s.wrench.force.x, s.sequence as f64 * 1e-6);
            s.sequence
        })
        .collect();
    assert_eq!(got, (2..=41).collect::<Vec<_>>());
    assert!(ft.try_read().unwrap().is_none());
    let st = ft.stats();
    assert_eq!((st.packets, st.records, st.lost_packets), (2, 41, 0));
}

#[test]
fn netft_try_read_gives_a_real_time_burst_in_order_then_none() {
    let (mut ft, mut fake) = netft();
    ft.try_read().unwrap();
    for _ in 0..25 {
        fake.send(1);
    }
    let got = gather(&mut ft, 25);
    let seqs: Vec<u64> = got.iter().map(|s| s.sequence).collect();
    assert_eq!(seqs, (2..=26).collect::<Vec<_>>());
    // Nothing else was sent: nothing else comes.
    std::thread::sleep(Duration::from_millis(50));
    assert!(ft.try_read().unwrap().is_none());
    assert_eq!(ft.stats().lost_packets + ft.stats().out_of_order, 0);
    // A late duplicate is dropped by try_read as by read.
    let old = {
        fake.rdt_sequence -= 1;
        fake.ft_sequence -= 1;
        fake.datagram(1)
    };
    fake.socket.send(&old).unwrap();
    fake.send(1);
    assert_eq!(gather(&mut ft, 1)[0].sequence, 27);
    assert_eq!(ft.stats().out_of_order, 1);
}

#[test]
fn netft_read_latest_returns_the_newest_and_delivers_all() {
    let (ft, mut fake) = netft();
    let mut p = FtPipeline::new(ft);
    fake.send(30);
    assert!(
        p.sensor_mut()
            .transport_mut()
            .wait_readable(Duration::from_secs(5))
            .unwrap()
    );
    let s = p.read_latest().unwrap();
    // The handshake's record and the 30 of the burst: 31 through the pipeline.
    assert_eq!(s.sequence, 31);
    assert_eq!(p.stats().delivered, 31);
    // With nothing queued, read_latest waits for the next one.
    fake.send(1);
    assert_eq!(p.read_latest().unwrap().sequence, 32);
    assert_eq!(p.stats().delivered, 32);
}

#[test]
fn netft_try_read_when_idle_is_none_and_sends_nothing() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let cfg = NetFtConfig::new(socket.local_addr().unwrap())
        .with_calibration(Calibration::netft_default());
    let mut ft = NetFt::connect(cfg).unwrap();
    assert!(!ft.is_streaming());
    assert!(ft.try_read().unwrap().is_none());
    socket.set_nonblocking(true).unwrap();
    assert!(socket.recv(&mut [0u8; 16]).is_err(), "a request was sent");
}

/// The controller played by the test on the master end of a pseudo-terminal: echo,
/// CR LF and the prompt for every command, until `QS`, whose echo it sends before
/// handing the master end back.
fn fake_controller(mut master: TTYPort) -> TTYPort {
    master.set_timeout(Duration::from_secs(5)).unwrap();
    let mut cmd = Vec::new();
    let mut b = [0u8; 1];
    loop {
        if master.read(&mut b).unwrap_or(0) == 0 {
            continue;
        }
        match b[0] {
            b'\r' => {
                let qs = cmd == b"QS";
                master.write_all(b"\r\n").unwrap();
                if qs {
                    master.flush().unwrap();
                    return master;
                }
                master.write_all(b">").unwrap();
                master.flush().unwrap();
                cmd.clear();
            }
            c => {
                master.write_all(&[c]).unwrap();
                cmd.push(c);
            }
        }
    }
}

fn serial_stream(cfg: SerialConfig) -> (SerialFtStream, TTYPort) {
    let (master, slave) = TTYPort::pair().unwrap();
    let fake = std::thread::spawn(move || fake_controller(master));
    let ft = SerialFt::from_port(Box::new(slave), cfg).unwrap();
    let stream = ft.start_stream().unwrap();
    (stream, fake.join().unwrap())
}

fn serial_config() -> SerialConfig {
    let mut c = SerialConfig::new(Calibration::serial_simulator_default());
    c.timeout = Duration::from_secs(2);
    c
}

fn record(k: i32) -> RawRecord {
    RawRecord {
        status: 0,
        counts: [k, -k, 2 * k, 3, -4, k % 7],
    }
}

#[test]
fn serial_stream_try_read_gives_whole_records_exactly_then_none() {
    let (mut stream, mut master) = serial_stream(serial_config());
    assert!(stream.try_read().unwrap().is_none());
    let mut bytes = Vec::new();
    for k in 1..=30 {
        let mut line = [0u8; 64];
        let n = encode_ascii_record(&record(k), true, &mut line);
        bytes.extend_from_slice(&line[..n]);
    }
    master.write_all(&bytes).unwrap();
    let got = gather(&mut stream, 30);
    for (i, s) in got.iter().enumerate() {
        assert_eq!(s.sequence, i as u64 + 1);
        let fx = s.wrench.force.x / Calibration::serial_simulator_default().newtons_per_count();
        assert!((fx - (i as f64 + 1.0)).abs() < 1e-9, "{fx}");
    }
    std::thread::sleep(Duration::from_millis(50));
    assert!(stream.try_read().unwrap().is_none());
    // Half a record is held in the framer, not returned, not lost.
    let mut line = [0u8; 64];
    let n = encode_ascii_record(&record(31), true, &mut line);
    master.write_all(&line[..n / 2]).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    assert!(stream.try_read().unwrap().is_none());
    master.write_all(&line[n / 2..n]).unwrap();
    assert_eq!(gather(&mut stream, 1)[0].sequence, 31);
    assert_eq!(stream.stats().invalid_records, 0);
}

#[test]
fn serial_binary_stream_try_read_resynchronises_and_loses_no_whole_record() {
    let (mut stream, mut master) = serial_stream(serial_config().binary(Checksum::Sum8));
    let mut bytes = Vec::new();
    for k in 1..=7 {
        if k == 6 {
            bytes.extend_from_slice(&[0x55, 0xAA, 0x13]);
        }
        let (b, n) = encode_binary_record(&record(k), Checksum::Sum8);
        bytes.extend_from_slice(&b[..n]);
    }
    master.write_all(&bytes).unwrap();
    // Records 6 and 7 come after the garbage; the framer realigns on 6 by checking 7,
    // and 7, the last bytes on the line, is returned without waiting for more bytes.
    let got = gather(&mut stream, 7);
    let fx: Vec<i64> = got
        .iter()
        .map(|s| {
            (s.wrench.force.x / Calibration::serial_simulator_default().newtons_per_count()).round()
                as i64
        })
        .collect();
    assert_eq!(fx, (1..=7).collect::<Vec<_>>());
    std::thread::sleep(Duration::from_millis(50));
    assert!(stream.try_read().unwrap().is_none());
    assert_eq!(
        stream.stats().checksum_errors + stream.stats().invalid_records,
        1
    );
}
