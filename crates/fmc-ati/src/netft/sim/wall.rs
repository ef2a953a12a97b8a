//! The wall-clock simulated Net F/T: RDT on UDP, `netftapi2.xml` / `comm.cgi` on HTTP and
//! READCALINFO on TCP (reference 2.7's checklist), fed by any [`WrenchSource`].

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{NetFtSimConfig, RecordMaker};
use crate::error::AtiError;
use crate::netft::codec::{
    CALINFO_REQUEST_LEN, CalInfo, RDT_RECORD_LEN, RdtCommand, RdtRequest, encode_calinfo,
};
use crate::sim::{WireFaults, WrenchSource};

#[derive(Debug)]
struct Shared {
    stop: AtomicBool,
    rate_hz: AtomicU32,
}

/// A running simulated Net F/T on the wall clock. One thread streams RDT on UDP, one
/// serves HTTP, one READCALINFO. Dropping it stops them. (For simulated time, see
/// [`super::SimTimeNetFtSimulator`].)
///
/// Pacing: the RDT thread sends the records due by the host's monotonic clock since the
/// start command (record k at k / rate), in bursts, sleeping in between; each record's
/// wrench is the source at the time it is made, in seconds since the simulator was spawned.
///
/// RDT behaviour: answers the address of the last valid request (header 0x1234); start
/// real-time (0x0002) or buffered (0x0003) with count N (then stops) or 0 (unlimited); stop
/// (0x0000); bias (0x0042, subtracts the current reading); latch reset (0x0041). The
/// simulated threshold monitor latches on any saturation: later healthy records carry
/// 0x80010000 (bit 31 + bit 16, a warning) until 0x0041.
/// `rdt_sequence` starts at 1 after each start and counts datagrams; `ft_sequence` counts
/// records and never restarts. HTTP: `GET /netftapi2.xml`, `GET /netftcalapi.xml`,
/// `GET /comm.cgi?comrdtrate=N` (302 Found).
///
/// ```
/// use fmc_ati::{NetFt, NetFtConfig, NetFtSimConfig, NetFtSimulator, sim::ConstantWrench};
/// use fmc_devices::ForceTorqueSensor;
/// use fmc_math::Wrench;
/// use fmc_math::nalgebra::Vector3;
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// // A noiseless simulated box on loopback, with its HTTP side channel.
/// let mut sim_cfg = NetFtSimConfig::new("127.0.0.1:0".parse()?);
/// sim_cfg.http_bind = Some("127.0.0.1:0".parse()?);
/// sim_cfg.snr = f64::INFINITY;
/// let load = Wrench::new(Vector3::new(1.0, -2.0, 30.0), Vector3::new(0.1, 0.0, -0.2));
/// let sim = NetFtSimulator::spawn(sim_cfg, ConstantWrench(load))?;
///
/// let mut cfg = NetFtConfig::new(sim.addr());
/// cfg.side_channel = fmc_ati::netft::SideChannel::Http { port: sim.http_addr().ok_or("no http")?.port() };
/// let mut ft = NetFt::connect(cfg)?; // reads counts per unit from netftapi2.xml
/// let s = ft.read()?;
/// assert!((s.wrench.force - load.force).norm() < 1e-5);
/// # Ok(())
/// # }
/// ```
pub struct NetFtSimulator {
    addr: SocketAddr,
    http_addr: Option<SocketAddr>,
    calinfo_addr: Option<SocketAddr>,
    shared: Arc<Shared>,
    faults: WireFaults,
    threads: Vec<JoinHandle<()>>,
}

impl core::fmt::Debug for NetFtSimulator {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("NetFtSimulator")
            .field("addr", &self.addr)
            .field("http_addr", &self.http_addr)
            .field("calinfo_addr", &self.calinfo_addr)
            .finish()
    }
}

fn io(context: &'static str, e: std::io::Error) -> AtiError {
    AtiError::Io { context, source: e }
}

impl NetFtSimulator {
    /// Binds the sockets and starts the threads.
    ///
    /// # Errors
    /// [`AtiError::Io`] if a socket cannot be bound; [`AtiError::Config`] for a rate
    /// outside 1..=7000 or a buffer size of 0.
    pub fn spawn(
        config: NetFtSimConfig,
        source: impl WrenchSource + 'static,
    ) -> Result<Self, AtiError> {
        config.validate()?;
        let udp = UdpSocket::bind(config.bind).map_err(|e| io("binding the RDT socket", e))?;
        let addr = udp.local_addr().map_err(|e| io("RDT address", e))?;
        udp.set_read_timeout(Some(Duration::from_millis(2)))
            .map_err(|e| io("RDT socket timeout", e))?;
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            rate_hz: AtomicU32::new(config.rate_hz),
        });
        let faults = WireFaults::new();
        let mut threads = Vec::new();
        let mut http_addr = None;
        if let Some(b) = config.http_bind {
            let l = TcpListener::bind(b).map_err(|e| io("binding the HTTP socket", e))?;
            http_addr = Some(l.local_addr().map_err(|e| io("HTTP address", e))?);
            let sh = shared.clone();
            threads.push(spawn("netft-sim-http", move || {
                serve_tcp(&l, &sh, |s, sh| http(s, sh, &config))
            })?);
        }
        let mut calinfo_addr = None;
        if let Some(b) = config.calinfo_bind {
            let l = TcpListener::bind(b).map_err(|e| io("binding the READCALINFO socket", e))?;
            calinfo_addr = Some(l.local_addr().map_err(|e| io("READCALINFO address", e))?);
            let sh = shared.clone();
            threads.push(spawn("netft-sim-calinfo", move || {
                serve_tcp(&l, &sh, |s, _| calinfo(s, &config))
            })?);
        }
        let mut rdt = Rdt::new(config, Box::new(source), faults.clone(), shared.clone());
        threads.push(spawn("netft-sim-rdt", move || rdt.run(&udp))?);
        Ok(Self {
            addr,
            http_addr,
            calinfo_addr,
            shared,
            faults,
            threads,
        })
    }

    /// The RDT address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The HTTP address, if serving.
    pub fn http_addr(&self) -> Option<SocketAddr> {
        self.http_addr
    }

    /// The READCALINFO address, if serving.
    pub fn calinfo_addr(&self) -> Option<SocketAddr> {
        self.calinfo_addr
    }

    /// The fault injector.
    pub fn faults(&self) -> WireFaults {
        self.faults.clone()
    }

    /// The current RDT rate, Hz.
    pub fn rate_hz(&self) -> u32 {
        self.shared.rate_hz.load(Ordering::Acquire)
    }
}

impl Drop for NetFtSimulator {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, AtiError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|e| io("starting a simulator thread", e))
}

fn serve_tcp(l: &TcpListener, shared: &Shared, handle: impl Fn(&mut TcpStream, &Shared)) {
    let _ = l.set_nonblocking(true);
    while !shared.stop.load(Ordering::Acquire) {
        match l.accept() {
            Ok((mut s, _)) => {
                let _ = s.set_nonblocking(false);
                let _ = s.set_read_timeout(Some(Duration::from_secs(1)));
                let _ = s.set_write_timeout(Some(Duration::from_secs(1)));
                handle(&mut s, shared);
            }
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

fn http(s: &mut TcpStream, shared: &Shared, config: &NetFtSimConfig) {
    let mut req = Vec::new();
    let mut buf = [0u8; 1024];
    while !req.windows(4).any(|w| w == b"\r\n\r\n") && req.len() < 8192 {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => req.extend_from_slice(&buf[..n]),
        }
    }
    let text = String::from_utf8_lossy(&req);
    let path = text
        .lines()
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .unwrap_or("");
    let c = &config.calibration;
    let rate = shared.rate_hz.load(Ordering::Acquire);
    let (status, body) = if path == "/netftapi2.xml" || path.starts_with("/netftapi2.xml?") {
        let body = format!(
            "<?xml version=\"1.0\" encoding=\"utf-8\"?>\r\n<netft>\r\n<prodname>fmc Net F/T simulator</prodname>\r\n\
             <cfgcpf>{}</cfgcpf>\r\n<cfgcpt>{}</cfgcpt>\r\n<cfgfu>{}</cfgfu>\r\n<cfgtu>{}</cfgtu>\r\n\
             <scfgfu>{}</scfgfu>\r\n<scfgtu>{}</scfgtu>\r\n<comrdtrate>{rate}</comrdtrate>\r\n\
             <setbias>0;0;0;0;0;0</setbias>\r\n</netft>\r\n",
            c.counts_per_force,
            c.counts_per_torque,
            c.force_unit.netft_code(),
            c.torque_unit.netft_code(),
            c.force_unit.text(),
            c.torque_unit.text()
        );
        ("200 OK", body)
    } else if path == "/netftcalapi.xml" {
        let body = format!(
            "<?xml version=\"1.0\"?>\r\n<netftCalibration>\r\n<calcpf>{}</calcpf>\r\n<calcpt>{}</calcpt>\r\n</netftCalibration>\r\n",
            c.counts_per_force, c.counts_per_torque
        );
        ("200 OK", body)
    } else if let Some(q) = path.strip_prefix("/comm.cgi?comrdtrate=") {
        match q.parse::<u32>() {
            Ok(r) if (1..=7000).contains(&r) => {
                shared.rate_hz.store(r, Ordering::Release);
                ("302 Found", String::new())
            }
            _ => ("400 Bad Request", String::new()),
        }
    } else {
        ("404 Not Found", String::new())
    };
    let location = if status.starts_with("302") {
        "Location: /comm.htm\r\n"
    } else {
        ""
    };
    let reply = format!(
        "HTTP/1.0 {status}\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n{location}Connection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = s.write_all(reply.as_bytes());
}

fn calinfo(s: &mut TcpStream, config: &NetFtSimConfig) {
    let mut req = [0u8; CALINFO_REQUEST_LEN];
    if s.read_exact(&mut req).is_ok() && req[0] == 1 {
        let info = CalInfo {
            calibration: config.calibration,
            scale_factors: [1; 6],
        };
        let _ = s.write_all(&encode_calinfo(&info));
    }
}

struct Rdt {
    config: NetFtSimConfig,
    maker: RecordMaker,
    faults: WireFaults,
    shared: Arc<Shared>,
    start: Instant,
    client: Option<SocketAddr>,
    mode: Option<RdtCommand>,
    remaining: Option<u32>,
    rdt_sequence: u32,
    stream_start: Instant,
    sent_records: u64,
}

impl Rdt {
    fn new(
        config: NetFtSimConfig,
        source: Box<dyn WrenchSource>,
        faults: WireFaults,
        shared: Arc<Shared>,
    ) -> Self {
        let now = Instant::now();
        Self {
            maker: RecordMaker::new(&config, source, faults.clone()),
            config,
            faults,
            shared,
            start: now,
            client: None,
            mode: None,
            remaining: None,
            rdt_sequence: 0,
            stream_start: now,
            sent_records: 0,
        }
    }

    fn run(&mut self, udp: &UdpSocket) {
        let mut buf = [0u8; 64];
        let mut out = Vec::with_capacity(250 * RDT_RECORD_LEN);
        while !self.shared.stop.load(Ordering::Acquire) {
            // Requests: blocking briefly when idle, polling when streaming.
            let _ = udp.set_nonblocking(self.mode.is_some());
            while let Ok((n, from)) = udp.recv_from(&mut buf) {
                self.on_request(&buf[..n], from);
                if self.mode.is_none() {
                    break;
                }
            }
            let (Some(mode), Some(client)) = (self.mode, self.client) else {
                continue;
            };
            if let Some(d) = self.faults.take_stall() {
                WireFaults::wait_stall(d, &self.shared.stop);
                // The box's clock runs on: the samples of the stall are never sent.
                self.sent_records = self.due_records();
            }
            let per_packet = if mode == RdtCommand::StartBuffered {
                self.config.buffer_records
            } else {
                1
            };
            let due = self.due_records();
            // Send what is due, in bursts of at most 64 datagrams.
            let mut bursts = 0;
            while self.sent_records + u64::from(per_packet) <= due
                && bursts < 64
                && self.mode.is_some()
            {
                out.clear();
                self.datagram(per_packet, &mut out);
                self.send(udp, client, &out);
                bursts += 1;
            }
            let rate = f64::from(self.shared.rate_hz.load(Ordering::Acquire).max(1));
            let next = self.stream_start
                + Duration::from_secs_f64(
                    (self.sent_records + u64::from(per_packet)) as f64 / rate,
                );
            let now = Instant::now();
            if next > now {
                std::thread::sleep((next - now).min(Duration::from_millis(2)));
            }
        }
    }

    fn due_records(&self) -> u64 {
        let rate = f64::from(self.shared.rate_hz.load(Ordering::Acquire).max(1));
        (self.stream_start.elapsed().as_secs_f64() * rate) as u64
    }

    fn on_request(&mut self, bytes: &[u8], from: SocketAddr) {
        let Ok(req) = RdtRequest::decode(bytes) else {
            return;
        };
        match req.command {
            RdtCommand::Stop => {
                self.mode = None;
            }
            RdtCommand::StartRealtime | RdtCommand::StartBuffered | RdtCommand::StartMultiUnit => {
                self.client = Some(from);
                self.mode = Some(if req.command == RdtCommand::StartBuffered {
                    RdtCommand::StartBuffered
                } else {
                    RdtCommand::StartRealtime
                });
                self.remaining = (req.sample_count > 0).then_some(req.sample_count);
                self.rdt_sequence = 0;
                self.stream_start = Instant::now();
                self.sent_records = 0;
            }
            RdtCommand::Bias => self.maker.bias_at(self.start.elapsed().as_secs_f64()),
            RdtCommand::ResetLatch => self.maker.reset_latch(),
        }
    }

    fn datagram(&mut self, records: u32, out: &mut Vec<u8>) {
        self.rdt_sequence = self.rdt_sequence.wrapping_add(1);
        for _ in 0..records {
            if let Some(r) = self.remaining.as_mut() {
                if *r == 0 {
                    self.mode = None;
                    break;
                }
                *r -= 1;
            }
            self.sent_records += 1;
            let t = self.start.elapsed().as_secs_f64();
            let rec = self.maker.record(t, self.rdt_sequence);
            out.extend_from_slice(&rec.encode());
        }
        if self.remaining == Some(0) {
            self.mode = None;
        }
    }

    fn send(&mut self, udp: &UdpSocket, client: SocketAddr, out: &[u8]) {
        if out.is_empty() {
            return;
        }
        if self.faults.take_drop() {
            return;
        }
        if self.faults.take_garble() {
            // A datagram of the wrong length (truncated by 1..35 bytes).
            let cut = self.maker.garble_cut();
            let _ = udp.send_to(&out[..out.len().saturating_sub(cut)], client);
            return;
        }
        let _ = udp.send_to(out, client);
        if self.faults.take_duplicate() {
            let _ = udp.send_to(out, client);
        }
    }
}
