//! The Net F/T / Ethernet Axia RDT driver: datagram I/O over any [`RdtTransport`] (UDP on
//! hardware) and the pure codec.

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::time::Duration;

use fmc_devices::{
    AnyClock, Clock, ErrorType, ForceTorqueSensor, Timestamp, WrenchFrame, WrenchSample,
};
use socket2::{Domain, Protocol, Socket, Type};

use super::codec::{
    RDT_RECORD_LEN, RdtCommand, RdtError, RdtRecord, RdtRequest, SequenceEvent, SequenceTracker,
    StatusLayout, Widened,
};
use super::side_channel;
use super::transport::{RdtTransport, UdpTransport, is_timeout};
use crate::calibration::Calibration;
use crate::error::AtiError;

/// Where the driver gets counts per unit from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SideChannel {
    /// Nothing: use the configured calibration.
    None,
    /// HTTP `GET /netftapi2.xml` on this TCP port (80 on the device).
    Http {
        /// TCP port.
        port: u16,
    },
    /// READCALINFO on this TCP port (49151 on a Net F/T).
    CalInfo {
        /// TCP port.
        port: u16,
    },
}

/// Settings of the Net F/T driver.
#[derive(Debug, Clone)]
pub struct NetFtConfig {
    /// The device's RDT address (port 49152 on the device). Unused by an in-process link.
    pub addr: SocketAddr,
    /// Side channel to read the calibration from first.
    pub side_channel: SideChannel,
    /// The calibration to use if there is no side channel or it fails.
    pub calibration: Option<Calibration>,
    /// Status-bit table.
    pub layout: StatusLayout,
    /// Receive timeout of one read, on the transport's time base (UDP: the host's
    /// monotonic clock).
    pub timeout: Duration,
    /// Wait for the first datagram after a start command, per attempt (reference 2.7:
    /// 100 ms).
    pub start_wait: Duration,
    /// Start attempts (reference 2.7: 10).
    pub start_attempts: u32,
    /// Socket receive buffer requested, bytes (the OS may cap it; an in-process link
    /// holds this many bytes of datagrams).
    pub recv_buffer: usize,
    /// Consecutive undecodable datagrams (a length that is no multiple of a record) that
    /// make the stream faulty: the one that reaches this count, and each after it until a
    /// good datagram arrives, is [`AtiError::Garbled`] from `read` and `try_read`; fewer
    /// are dropped and counted. 0: never an error. Default
    /// [`NetFtConfig::DEFAULT_MAX_GARBLED`].
    pub max_garbled: u32,
    /// The clock every sample is stamped with ([`WrenchSample::timestamp`]: when the
    /// driver took the sample's datagram off the transport). Default: a wall clock whose
    /// origin is the configuration's creation; give a cell's clock so that its samples,
    /// its pipeline and its loop share one time.
    pub clock: AnyClock,
}

impl NetFtConfig {
    /// The default of [`NetFtConfig::max_garbled`]: the third undecodable datagram in a
    /// row is an error. One or two are a lost record each (the next one is fresh); a
    /// datagram of the wrong length does not happen on a healthy link, and three in a row
    /// is a stream that no longer decodes (a few milliseconds of records at the box's
    /// rates).
    pub const DEFAULT_MAX_GARBLED: u32 = 3;

    /// HTTP side channel on port 80, no fallback, Net F/T status bits, 100 ms timeout, a
    /// wall clock, [`NetFtConfig::DEFAULT_MAX_GARBLED`].
    pub fn new(addr: SocketAddr) -> Self {
        Self {
            addr,
            side_channel: SideChannel::Http { port: 80 },
            calibration: None,
            layout: StatusLayout::NetFt,
            timeout: Duration::from_millis(100),
            start_wait: Duration::from_millis(100),
            start_attempts: 10,
            recv_buffer: 4 << 20,
            max_garbled: Self::DEFAULT_MAX_GARBLED,
            clock: AnyClock::wall(),
        }
    }

    /// The same with samples stamped on `clock`.
    #[must_use]
    pub fn with_clock(mut self, clock: impl Into<AnyClock>) -> Self {
        self.clock = clock.into();
        self
    }

    /// The same with a fixed calibration and no side channel.
    #[must_use]
    pub fn with_calibration(mut self, c: Calibration) -> Self {
        self.side_channel = SideChannel::None;
        self.calibration = Some(c);
        self
    }
}

/// Counters of the Net F/T driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NetFtStats {
    /// Datagrams accepted.
    pub packets: u64,
    /// Records delivered (error status included).
    pub records: u64,
    /// Datagrams lost, from `rdt_sequence` gaps.
    pub lost_packets: u64,
    /// Records lost (lost datagrams × records per datagram).
    pub lost_records: u64,
    /// Duplicate or late datagrams dropped.
    pub out_of_order: u64,
    /// Datagrams dropped for a bad length.
    pub bad_length: u64,
    /// Records with an error status.
    pub status_errors: u64,
    /// Times `ft_sequence` stalled or went backwards.
    pub ft_sequence_faults: u64,
    /// Stream restarts seen in `rdt_sequence`.
    pub restarts: u64,
    /// Reads that timed out.
    pub timeouts: u64,
    /// Undecodable datagrams in a row now (0 after a good one; see
    /// [`NetFtConfig::max_garbled`]).
    pub garbled_run: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Streaming {
    Idle,
    Realtime,
    Buffered,
}

/// A Net F/T or Ethernet Axia over RDT (reference part 2), on UDP ([`UdpTransport`], the
/// default) or on any other [`RdtTransport`] (the in-process link of a simulated-time
/// box, `SimTimeNetFtSimulator`).
///
/// * [`NetFt::connect`] binds a UDP socket (4 MiB receive buffer requested), connects it
///   to the device (so only its datagrams are read) and gets the calibration: from the
///   side channel if configured, else (or if it fails) from the configuration.
/// * [`NetFt::start_realtime`] / [`NetFt::start_buffered`] send the start command and
///   wait for the first datagram, retrying (100 ms × 10); [`NetFt::stop`] sends stop (also
///   on drop). [`ForceTorqueSensor::read`] starts real-time streaming if idle.
/// * [`ForceTorqueSensor::try_read`] returns the stream's queued records without waiting:
///   the rest of the current datagram first, then the next datagram already received
///   (a non-blocking receive); `Ok(None)` when there is none, or when the driver is idle
///   (it never sends a start command itself).
/// * Each datagram's length must be a positive multiple of 36 (else dropped and counted);
///   `rdt_sequence` gaps count lost datagrams, duplicates and late ones are dropped;
///   `ft_sequence` is widened to 64 bits as the sample's sequence number. The
///   [`NetFtConfig::max_garbled`]-th bad datagram in a row is [`AtiError::Garbled`] (a
///   stream that no longer decodes), and so is each further one until a good one comes.
/// * The status word is decoded ([`StatusLayout`]); an error status is
///   [`AtiError::Status`] from `read` and `try_read`, warnings are flags on an `Ok`
///   sample.
/// * Samples are stamped on [`NetFtConfig::clock`] when their datagram is taken off the
///   transport (the records of one buffered datagram share the stamp); timeouts run on
///   the transport's time base.
///
/// The receive path works in buffers allocated in `connect`: neither `read` nor
/// `try_read` allocates.
#[derive(Debug)]
pub struct NetFt<T: RdtTransport = UdpTransport> {
    transport: T,
    config: NetFtConfig,
    calibration: Calibration,
    streaming: Streaming,
    buf: Box<[u8]>,
    len: usize,
    next: usize,
    received: Timestamp,
    tracker: SequenceTracker,
    ft_seq: Widened,
    stats: NetFtStats,
}

fn io(context: &'static str, e: std::io::Error) -> AtiError {
    AtiError::Io { context, source: e }
}

/// The largest datagram read: 250 records (41 fill a 1500-byte Ethernet frame; jumbo
/// datagrams are allowed too).
pub(crate) const MAX_DATAGRAM: usize = 250 * RDT_RECORD_LEN;

impl NetFt<UdpTransport> {
    /// Binds, connects and reads the calibration (see the type's doc).
    ///
    /// # Errors
    /// [`AtiError::Io`] if the socket cannot be set up; [`AtiError::Config`] if neither the
    /// side channel nor the configuration gives a calibration (the side channel's error is
    /// then in the message).
    pub fn connect(config: NetFtConfig) -> Result<Self, AtiError> {
        let calibration = resolve_calibration(&config)?;
        calibration.validate()?;
        let domain = Domain::for_address(config.addr);
        let s = Socket::new(domain, Type::DGRAM, Some(Protocol::UDP))
            .map_err(|e| io("creating the UDP socket", e))?;
        if let Err(e) = s.set_recv_buffer_size(config.recv_buffer) {
            tracing::warn!(error = %e, "could not enlarge the UDP receive buffer");
        }
        let any: SocketAddr = match config.addr.ip() {
            IpAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, 0).into(),
            IpAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, 0).into(),
        };
        s.bind(&any.into())
            .map_err(|e| io("binding the UDP socket", e))?;
        let socket: UdpSocket = s.into();
        socket
            .connect(config.addr)
            .map_err(|e| io("connecting the UDP socket", e))?;
        Self::with_transport(UdpTransport::new(socket), config, calibration)
    }

    /// The local socket address (for diagnostics).
    ///
    /// # Errors
    /// [`AtiError::Io`].
    pub fn local_addr(&self) -> Result<SocketAddr, AtiError> {
        self.transport
            .local_addr()
            .map_err(|e| io("local address", e))
    }
}

impl<T: RdtTransport> NetFt<T> {
    /// A driver on an open transport with a known calibration (no side channel is asked;
    /// [`NetFt::connect`] is the UDP constructor that resolves one). Allocates the
    /// receive buffer.
    ///
    /// # Errors
    /// [`AtiError::Config`] for an invalid calibration.
    pub fn with_transport(
        transport: T,
        config: NetFtConfig,
        calibration: Calibration,
    ) -> Result<Self, AtiError> {
        calibration.validate()?;
        Ok(Self {
            transport,
            calibration,
            streaming: Streaming::Idle,
            buf: vec![0u8; MAX_DATAGRAM].into_boxed_slice(),
            len: 0,
            next: 0,
            received: config.clock.now(),
            config,
            tracker: SequenceTracker::new(),
            ft_seq: Widened::default(),
            stats: NetFtStats::default(),
        })
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// The counters.
    pub fn stats(&self) -> NetFtStats {
        self.stats
    }

    /// The configuration.
    pub fn config(&self) -> &NetFtConfig {
        &self.config
    }

    /// The clock samples are stamped on.
    pub fn clock(&self) -> &AnyClock {
        &self.config.clock
    }

    /// The transport.
    pub fn transport(&self) -> &T {
        &self.transport
    }

    /// The transport, mutable.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// Whether a start command is in force (real-time or buffered streaming).
    pub fn is_streaming(&self) -> bool {
        self.streaming != Streaming::Idle
    }

    fn send(&mut self, command: RdtCommand, sample_count: u32) -> Result<(), AtiError> {
        let req = RdtRequest {
            command,
            sample_count,
        };
        self.transport
            .send(&req.encode())
            .map_err(|e| io("sending an RDT request", e))
    }

    /// Discards queued datagrams.
    fn drain(&mut self) {
        while let Ok(Some(_)) = self.transport.try_recv(&mut self.buf) {}
        self.len = 0;
        self.next = 0;
    }

    fn start(&mut self, command: RdtCommand, count: u32, mode: Streaming) -> Result<(), AtiError> {
        self.drain();
        self.tracker.reset();
        self.ft_seq = Widened::default();
        let wait = self.config.start_wait;
        let mut result = Err(AtiError::Timeout {
            what: "the first RDT datagram",
            after: wait * self.config.start_attempts.max(1),
        });
        for attempt in 0..self.config.start_attempts.max(1) {
            self.send(command, count)?;
            match self.transport.recv(&mut self.buf, wait) {
                Ok(n) => {
                    self.len = n;
                    self.next = 0;
                    self.received = self.config.clock.now();
                    tracing::debug!(attempt, ?command, "RDT streaming started");
                    result = Ok(());
                    break;
                }
                Err(e) if is_timeout(&e) || e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    result = Err(io("receiving the first RDT datagram", e));
                    break;
                }
            }
        }
        if result.is_ok() {
            self.streaming = mode;
            // Validate the first datagram like any other.
            self.accept_datagram();
        }
        result
    }

    /// Starts real-time streaming (one record per datagram); `count` records then stop,
    /// 0 = unlimited.
    ///
    /// # Errors
    /// [`AtiError::Timeout`] if no datagram arrives after all attempts; I/O errors.
    pub fn start_realtime(&mut self, count: u32) -> Result<(), AtiError> {
        self.start(RdtCommand::StartRealtime, count, Streaming::Realtime)
    }

    /// Starts buffered streaming (several records per datagram); `count` as above.
    ///
    /// # Errors
    /// As [`NetFt::start_realtime`].
    pub fn start_buffered(&mut self, count: u32) -> Result<(), AtiError> {
        self.start(RdtCommand::StartBuffered, count, Streaming::Buffered)
    }

    /// Stops streaming (no reply is expected) and discards queued datagrams.
    ///
    /// # Errors
    /// I/O errors sending the request.
    pub fn stop(&mut self) -> Result<(), AtiError> {
        self.send(RdtCommand::Stop, 0)?;
        self.streaming = Streaming::Idle;
        self.transport.settle();
        self.drain();
        Ok(())
    }

    /// Software bias on the device (0x0042): it tares to the current load.
    ///
    /// # Errors
    /// I/O errors.
    pub fn bias(&mut self) -> Result<(), AtiError> {
        self.send(RdtCommand::Bias, 0)
    }

    /// Clears the latched threshold-monitor condition (0x0041, status bit 16).
    ///
    /// # Errors
    /// I/O errors.
    pub fn reset_latch(&mut self) -> Result<(), AtiError> {
        self.send(RdtCommand::ResetLatch, 0)
    }

    /// Checks the datagram in the buffer; on failure empties the buffer.
    fn accept_datagram(&mut self) -> bool {
        let n = self.len;
        if n == 0 || !n.is_multiple_of(RDT_RECORD_LEN) {
            self.stats.bad_length += 1;
            self.stats.garbled_run = self.stats.garbled_run.saturating_add(1);
            tracing::trace!(error = %RdtError::Length(n), "dropped a datagram");
            self.len = 0;
            return false;
        }
        let seq = u32::from_be_bytes([self.buf[0], self.buf[1], self.buf[2], self.buf[3]]);
        let records = (n / RDT_RECORD_LEN) as u64;
        match self.tracker.observe(seq) {
            SequenceEvent::First | SequenceEvent::InOrder => {}
            SequenceEvent::Gap { lost } => {
                self.stats.lost_packets += u64::from(lost);
                self.stats.lost_records += u64::from(lost) * records;
            }
            SequenceEvent::OutOfOrder => {
                self.stats.out_of_order += 1;
                self.len = 0;
                return false;
            }
            SequenceEvent::Restart => self.stats.restarts += 1,
        }
        self.stats.packets += 1;
        self.stats.garbled_run = 0;
        self.next = 0;
        true
    }

    /// [`AtiError::Garbled`] when the undecodable datagrams in a row have reached
    /// [`NetFtConfig::max_garbled`].
    fn garbled(&self) -> Result<(), AtiError> {
        let limit = self.config.max_garbled;
        let run = self.stats.garbled_run;
        if limit > 0 && run >= limit {
            return Err(AtiError::Garbled {
                datagrams: run,
                limit,
            });
        }
        Ok(())
    }

    /// Takes the datagram just received into the buffer.
    fn take(&mut self, n: usize) {
        self.len = n;
        self.next = 0;
        self.received = self.config.clock.now();
        self.accept_datagram();
    }

    /// The next record, whatever its status, waiting up to the timeout for it (starting
    /// real-time streaming if idle).
    ///
    /// # Errors
    /// [`AtiError::Timeout`] when no valid datagram arrives within the timeout; I/O
    /// errors; [`AtiError::Garbled`] at [`NetFtConfig::max_garbled`] bad datagrams in a
    /// row. Fewer bad datagrams are dropped and counted, not returned.
    pub fn read_raw(&mut self) -> Result<WrenchSample, AtiError> {
        if self.streaming == Streaming::Idle {
            self.start_realtime(0)?;
        }
        let timeout = self.config.timeout;
        let deadline = self.transport.now() + timeout;
        while self.next >= self.len {
            self.len = 0;
            match self.transport.recv(&mut self.buf, timeout) {
                Ok(n) => {
                    self.take(n);
                    self.garbled()?;
                }
                Err(e) if is_timeout(&e) => {
                    self.stats.timeouts += 1;
                    return Err(AtiError::Timeout {
                        what: "an RDT datagram",
                        after: timeout,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io("receiving RDT datagrams", e)),
            }
            if self.next >= self.len && self.transport.now() > deadline {
                self.stats.timeouts += 1;
                return Err(AtiError::Timeout {
                    what: "a valid RDT datagram",
                    after: timeout,
                });
            }
        }
        Ok(self.next_record())
    }

    /// The next record already received, whatever its status, without waiting: the rest
    /// of the current datagram, then the next queued datagram; `Ok(None)` when nothing is
    /// queued or the driver is idle.
    ///
    /// # Errors
    /// I/O errors; [`AtiError::Garbled`] at [`NetFtConfig::max_garbled`] bad datagrams in
    /// a row. Fewer bad datagrams are dropped and counted, not returned.
    pub fn try_read_raw(&mut self) -> Result<Option<WrenchSample>, AtiError> {
        if self.streaming == Streaming::Idle && self.next >= self.len {
            return Ok(None);
        }
        while self.next >= self.len {
            self.len = 0;
            match self.transport.try_recv(&mut self.buf) {
                Ok(Some(n)) => {
                    self.take(n);
                    self.garbled()?;
                }
                Ok(None) => return Ok(None),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io("receiving RDT datagrams", e)),
            }
        }
        Ok(Some(self.next_record()))
    }

    fn next_record(&mut self) -> WrenchSample {
        let mut rec = [0u8; RDT_RECORD_LEN];
        rec.copy_from_slice(&self.buf[self.next..self.next + RDT_RECORD_LEN]);
        self.next += RDT_RECORD_LEN;
        let r = RdtRecord::decode(&rec);
        self.sample(&r)
    }

    fn sample(&mut self, r: &RdtRecord) -> WrenchSample {
        let (sequence, fault) = self.ft_seq.next(r.ft_sequence);
        if fault {
            self.stats.ft_sequence_faults += 1;
        }
        self.stats.records += 1;
        let decoded = self.config.layout.decode(r.status);
        if decoded.is_error {
            self.stats.status_errors += 1;
        }
        WrenchSample {
            wrench: self.calibration.to_si(&r.counts),
            frame: WrenchFrame::Sensor,
            sequence,
            timestamp: self.received,
            status: decoded.flags,
            device_status: r.status,
        }
    }
}

fn resolve_calibration(config: &NetFtConfig) -> Result<Calibration, AtiError> {
    let fetched = match config.side_channel {
        SideChannel::None => None,
        SideChannel::Http { port } => {
            let addr = SocketAddr::new(config.addr.ip(), port);
            Some(side_channel::fetch_netft_xml(addr, Duration::from_secs(2)).map(|x| x.calibration))
        }
        SideChannel::CalInfo { port } => {
            let addr = SocketAddr::new(config.addr.ip(), port);
            Some(side_channel::fetch_calinfo(addr, Duration::from_secs(2)).map(|c| c.calibration))
        }
    };
    match (fetched, config.calibration) {
        (Some(Ok(c)), _) => {
            tracing::debug!(?c, "calibration read from the device");
            Ok(c)
        }
        (Some(Err(e)), Some(c)) => {
            tracing::warn!(error = %e, "side channel failed; using the configured calibration");
            Ok(c)
        }
        (Some(Err(e)), None) => Err(AtiError::Config(format!(
            "no calibration: the side channel failed ({e}) and none is configured"
        ))),
        (None, Some(c)) => Ok(c),
        (None, None) => Err(AtiError::Config(
            "no calibration: configure one or a side channel".into(),
        )),
    }
}

impl<T: RdtTransport> Drop for NetFt<T> {
    fn drop(&mut self) {
        if self.streaming != Streaming::Idle {
            let _ = self.send(RdtCommand::Stop, 0);
        }
    }
}

impl<T: RdtTransport> ErrorType for NetFt<T> {
    type Error = AtiError;
}

fn check_status(s: WrenchSample) -> Result<WrenchSample, AtiError> {
    if s.status.is_error() {
        Err(AtiError::Status {
            sample: Box::new(s),
        })
    } else {
        Ok(s)
    }
}

impl<T: RdtTransport> ForceTorqueSensor for NetFt<T> {
    /// The next record (starting real-time streaming if idle); an error status is
    /// [`AtiError::Status`].
    fn read(&mut self) -> Result<WrenchSample, AtiError> {
        check_status(self.read_raw()?)
    }

    /// The next queued record ([`NetFt::try_read_raw`]); an error status is
    /// [`AtiError::Status`].
    fn try_read(&mut self) -> Result<Option<WrenchSample>, AtiError> {
        self.try_read_raw()?.map(check_status).transpose()
    }
}
