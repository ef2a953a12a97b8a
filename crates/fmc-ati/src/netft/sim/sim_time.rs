//! The simulated Net F/T on simulated time: the box's RDT stream on a [`SimClock`], reached
//! in process through [`InProcessLink`].

use std::io;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use fmc_devices::{AnyClock, Clock, SimClock, Timestamp};

use super::{NetFtSimConfig, RecordMaker};
use crate::calibration::Calibration;
use crate::error::AtiError;
use crate::netft::codec::{RDT_RECORD_LEN, RdtCommand, RdtRequest};
use crate::netft::driver::{MAX_DATAGRAM, NetFt, NetFtConfig, SideChannel};
use crate::netft::transport::RdtTransport;
use crate::sim::{WireFaults, WrenchSource};

/// A simulated Net F/T box on simulated time ([`SimClock`]), for simulated cells: the same
/// RDT records, sequence numbers, status words, noise, saturation, bias, latch and faults
/// as [`super::NetFtSimulator`], made at simulated times and handed to the [`NetFt`]
/// driver through an in-process datagram link ([`InProcessLink`]) instead of UDP.
///
/// **Timing.** A start command at simulated time t₀ starts a stream whose record k
/// (k = 1, 2, …) is due at t₀ + k / rate (nanoseconds, rounded down) and carries the
/// [`WrenchSource`] evaluated at that time, in seconds on the clock
/// ([`Timestamp::as_secs_f64`]); a buffered datagram of n records is due with its last
/// record. A rate change ([`SimTimeNetFtSimulator::set_rate_hz`]) takes effect at the
/// time it is made.
///
/// **Pulled by the driver.** The box has no thread: whenever the driver sends a request
/// or receives, the box first makes every datagram due up to the clock's time and queues
/// it on the link, so a record due by t is in the driver's queue before a read at t
/// returns. [`fmc_devices::ForceTorqueSensor::try_read`] never moves the clock. A blocking
/// read ([`fmc_devices::ForceTorqueSensor::read`], the start handshake) waits in simulated
/// time: when nothing is queued it advances the clock to the next datagram's due time, or
/// by its timeout if none comes (as a blocking read on hardware lets wall time pass). A
/// control loop on the same clock that must not be held up by its sensor reads with
/// [`fmc_devices::FtPipeline::read_latest`] from a stream at least as fast as the loop,
/// which always finds records queued after the first cycle.
///
/// **Deterministic.** Nothing depends on the wall clock or on thread scheduling: the same
/// configuration, source, seed, faults and clock schedule give the same records, sequence
/// numbers and values on any machine and under any load.
///
/// **The link's queue** holds [`NetFtConfig::recv_buffer`] bytes of datagrams (two bytes
/// of length each, plus the payload), allocated at connect; a datagram that does not fit
/// is dropped, as a full socket buffer drops it (the driver sees a lost datagram).
///
/// The box serves no HTTP or TCP side channel: [`SimTimeNetFtSimulator::connect`] gives
/// the driver the box's calibration when the configuration names any side channel.
/// WireFaults ([`SimTimeNetFtSimulator::faults`]) act as on the wall-clock box; a stall
/// silences the box for its duration of simulated time from the last time the driver
/// looked (records due in it are never sent).
///
/// The source runs on the driver's thread, inside the box's lock: it must not call back
/// into this simulator. Clones are handles on the same box.
///
/// ```
/// use fmc_ati::{NetFtSimConfig, SimTimeNetFtSimulator};
/// use fmc_devices::{FtPipeline, SimClock, Timestamp, WrenchProcessor};
/// use fmc_math::Wrench;
/// use fmc_math::nalgebra::Vector3;
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let clock = SimClock::new();
/// let mut cfg = NetFtSimConfig::default();
/// cfg.rate_hz = 1000;
/// cfg.snr = f64::INFINITY;
/// // Fz ramps at 1 N/s of simulated time.
/// let source = |t: f64| Wrench::new(Vector3::new(0.0, 0.0, t), Vector3::zeros());
/// let sim = SimTimeNetFtSimulator::new(cfg, clock.clone(), source)?;
/// let driver = sim.connect(sim.driver_config())?;
/// let mut ft = FtPipeline::with_clock(driver, WrenchProcessor::new(), clock.clone().into());
/// ft.sensor_mut().start_realtime(0)?; // record 1 is due at 1 ms: the handshake waits for it
/// clock.advance_to(Timestamp::from_millis(20)); // a control cycle later
/// let s = ft.read_latest()?; // records 1..=20 went through the filters
/// assert_eq!(s.sequence, 20);
/// assert!((s.wrench.force.z - 0.020).abs() < 1e-6);
/// assert_eq!(ft.stats().delivered, 20);
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone)]
pub struct SimTimeNetFtSimulator {
    core: Arc<Mutex<Core>>,
    clock: SimClock,
    faults: WireFaults,
    calibration: Calibration,
}

/// Counters of a [`SimTimeNetFtSimulator`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimTimeStats {
    /// Datagrams made (dropped, garbled and duplicated ones included, duplicates once).
    pub datagrams: u64,
    /// Records made.
    pub records: u64,
    /// Records not made because the box was stalled.
    pub stalled_records: u64,
    /// Datagrams dropped because the link's queue was full.
    pub queue_overflows: u64,
}

impl SimTimeNetFtSimulator {
    /// The nominal address of the simulated box (a real box's factory address and RDT
    /// port); the in-process link does not use it.
    pub const ADDR: SocketAddr =
        SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::new(192, 168, 1, 1), 49152));

    /// A box on `clock`, fed by `source`; idle until a start command. The socket
    /// addresses of `config` are not used.
    ///
    /// # Errors
    /// [`AtiError::Config`] for a rate outside 1..=7000 Hz, a buffer outside 1..=250
    /// records, or an invalid calibration.
    pub fn new(
        config: NetFtSimConfig,
        clock: SimClock,
        source: impl WrenchSource + 'static,
    ) -> Result<Self, AtiError> {
        config.validate()?;
        let faults = WireFaults::new();
        let core = Core {
            maker: RecordMaker::new(&config, Box::new(source), faults.clone()),
            faults: faults.clone(),
            rate_hz: config.rate_hz,
            buffer_records: config.buffer_records,
            stream: None,
            silent_until: Timestamp::ZERO,
            last_poll: clock.now(),
            links: Vec::new(),
            next_link: 0,
            scratch: vec![0u8; MAX_DATAGRAM].into_boxed_slice(),
            stats: SimTimeStats::default(),
        };
        Ok(Self {
            core: Arc::new(Mutex::new(core)),
            clock,
            faults,
            calibration: config.calibration,
        })
    }

    /// A driver configuration for this box: [`NetFtConfig::new`] on
    /// [`SimTimeNetFtSimulator::ADDR`] with the box's clock (the calibration comes from
    /// the box, as its `netftapi2.xml` would give it).
    pub fn driver_config(&self) -> NetFtConfig {
        NetFtConfig::new(Self::ADDR).with_clock(self.clock.clone())
    }

    /// A [`NetFt`] driver on a new in-process link to this box. The driver's clock is set
    /// to the box's [`SimClock`] (its samples are stamped in simulated time; its timeouts
    /// are simulated time too). The calibration is the box's when `config` names a side
    /// channel, else [`NetFtConfig::calibration`].
    ///
    /// # Errors
    /// [`AtiError::Config`] with [`SideChannel::None`] and no calibration configured.
    pub fn connect(&self, mut config: NetFtConfig) -> Result<NetFt<InProcessLink>, AtiError> {
        let calibration = match config.side_channel {
            SideChannel::None => config.calibration.ok_or_else(|| {
                AtiError::Config("no calibration: configure one or a side channel".into())
            })?,
            SideChannel::Http { .. } | SideChannel::CalInfo { .. } => self.calibration,
        };
        config.clock = AnyClock::Sim(self.clock.clone());
        let link = self.link(config.recv_buffer);
        NetFt::with_transport(link, config, calibration)
    }

    /// A new in-process link to this box whose queue holds `queue_bytes` bytes of
    /// datagrams (at least one datagram of 250 records), for a driver of one's own.
    pub fn link(&self, queue_bytes: usize) -> InProcessLink {
        let mut core = lock(&self.core);
        let id = core.next_link;
        core.next_link += 1;
        let capacity = queue_bytes.clamp(2 + MAX_DATAGRAM, 256 << 20);
        core.links.push((id, DatagramQueue::new(capacity)));
        InProcessLink {
            core: self.core.clone(),
            clock: self.clock.clone(),
            id,
        }
    }

    /// The box's clock.
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The box's calibration (what its `netftapi2.xml` would report).
    pub fn calibration(&self) -> Calibration {
        self.calibration
    }

    /// The fault injector.
    pub fn faults(&self) -> WireFaults {
        self.faults.clone()
    }

    /// The RDT rate, Hz.
    pub fn rate_hz(&self) -> u32 {
        lock(&self.core).rate_hz
    }

    /// Sets the RDT rate (`comrdtrate`) from the clock's time on: the records due before
    /// now are made at the old rate first, a running stream continues at the new one.
    ///
    /// # Errors
    /// [`AtiError::Config`] outside 1..=7000 Hz.
    pub fn set_rate_hz(&self, hz: u32) -> Result<(), AtiError> {
        if !(1..=7000).contains(&hz) {
            return Err(AtiError::Config(format!(
                "RDT rate {hz} Hz: must be 1..=7000"
            )));
        }
        let now = self.clock.now();
        let mut core = lock(&self.core);
        core.produce_until(now);
        core.rate_hz = hz;
        if let Some(s) = core.stream.as_mut() {
            s.origin = now;
            s.base = s.made;
            s.rate_hz = hz;
        }
        Ok(())
    }

    /// The counters.
    pub fn stats(&self) -> SimTimeStats {
        lock(&self.core).stats
    }
}

/// The box's settings and counters stay readable after a source panicked (the link, which
/// would make records from a half-updated state, refuses to go on: [`InProcessLink`]).
fn lock(core: &Mutex<Core>) -> MutexGuard<'_, Core> {
    core.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The in-process datagram link between a [`NetFt`] driver and a
/// [`SimTimeNetFtSimulator`]: an [`RdtTransport`] whose time base is the box's
/// [`SimClock`]. Sending delivers the request to the box at the clock's time; receiving
/// first lets the box make what is due, then takes the oldest queued datagram. Nothing is
/// allocated per datagram: the queue is a byte ring allocated when the link is made.
///
/// A blocking [`RdtTransport::recv`] with nothing queued advances the clock to the next
/// datagram's due time, or by the whole timeout if none is due within it.
#[derive(Debug)]
pub struct InProcessLink {
    core: Arc<Mutex<Core>>,
    clock: SimClock,
    id: u64,
}

impl InProcessLink {
    fn core(&self) -> io::Result<MutexGuard<'_, Core>> {
        self.core.lock().map_err(|_| {
            io::Error::other("the simulated Net F/T failed: its wrench source panicked")
        })
    }
}

impl RdtTransport for InProcessLink {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        let now = self.clock.now();
        let id = self.id;
        let mut core = self.core()?;
        core.produce_until(now);
        core.on_request(datagram, id, now);
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let deadline = self.clock.now() + timeout;
        let id = self.id;
        let mut core = self.core()?;
        loop {
            let now = self.clock.now();
            core.produce_until(now);
            if let Some(n) = core.pop(id, buf) {
                return Ok(n);
            }
            match core.next_due() {
                Some(t) if t <= deadline => {
                    self.clock.advance_to(t);
                }
                _ => {
                    self.clock.advance_to(deadline);
                    core.produce_until(self.clock.now());
                    return match core.pop(id, buf) {
                        Some(n) => Ok(n),
                        None => Err(io::Error::new(
                            io::ErrorKind::TimedOut,
                            "no RDT datagram within the timeout (simulated time)",
                        )),
                    };
                }
            }
        }
    }

    fn try_recv(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>> {
        let now = self.clock.now();
        let id = self.id;
        let mut core = self.core()?;
        core.produce_until(now);
        Ok(core.pop(id, buf))
    }

    fn now(&self) -> Timestamp {
        self.clock.now()
    }

    fn settle(&mut self) {}
}

impl Drop for InProcessLink {
    fn drop(&mut self) {
        let mut core = lock(&self.core);
        core.links.retain(|(id, _)| *id != self.id);
    }
}

/// One stream (from a start command to its end).
#[derive(Debug, Clone, Copy)]
struct Stream {
    client: u64,
    per_packet: u32,
    remaining: Option<u32>,
    rate_hz: u32,
    /// Time of the current rate segment's start.
    origin: Timestamp,
    /// Records made before the segment started.
    base: u64,
    /// Records made (or skipped by a stall) since the start command.
    made: u64,
    rdt_sequence: u32,
}

impl Stream {
    /// Due time of record `k` (1-based since the start command; `k > base`).
    fn due(&self, k: u64) -> Timestamp {
        let n = u128::from(k.saturating_sub(self.base));
        let ns = n * 1_000_000_000 / u128::from(self.rate_hz.max(1));
        self.origin
            .saturating_add(Duration::from_nanos(u64::try_from(ns).unwrap_or(u64::MAX)))
    }

    /// Records in the next datagram (0: the counted stream is over).
    fn next_count(&self) -> u32 {
        self.remaining
            .map_or(self.per_packet, |r| r.min(self.per_packet))
    }
}

struct Core {
    maker: RecordMaker,
    faults: WireFaults,
    rate_hz: u32,
    buffer_records: u32,
    stream: Option<Stream>,
    silent_until: Timestamp,
    last_poll: Timestamp,
    links: Vec<(u64, DatagramQueue)>,
    next_link: u64,
    scratch: Box<[u8]>,
    stats: SimTimeStats,
}

impl core::fmt::Debug for Core {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Core")
            .field("rate_hz", &self.rate_hz)
            .field("stream", &self.stream)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl Core {
    /// Makes every datagram due by `now`.
    fn produce_until(&mut self, now: Timestamp) {
        if self.stream.is_some()
            && let Some(d) = self.faults.take_stall()
        {
            self.silent_until = self.last_poll + d;
        }
        while let Some(s) = self.stream {
            let count = s.next_count();
            if count == 0 {
                self.stream = None;
                break;
            }
            let due = s.due(s.made + u64::from(count));
            if due > now {
                break;
            }
            if due < self.silent_until {
                // The box is stalled: these records are never sent.
                self.stats.stalled_records += u64::from(count);
                if let Some(st) = self.stream.as_mut() {
                    st.made += u64::from(count);
                }
                continue;
            }
            self.emit(s, count);
        }
        self.last_poll = self.last_poll.max(now);
    }

    /// Makes the next datagram of `s` (`count` records) and queues it for the client.
    fn emit(&mut self, mut s: Stream, count: u32) {
        s.rdt_sequence = s.rdt_sequence.wrapping_add(1);
        let mut len = 0;
        for i in 1..=u64::from(count) {
            let t = s.due(s.made + i);
            let rec = self.maker.record(t.as_secs_f64(), s.rdt_sequence);
            self.scratch[len..len + RDT_RECORD_LEN].copy_from_slice(&rec.encode());
            len += RDT_RECORD_LEN;
        }
        s.made += u64::from(count);
        if let Some(r) = s.remaining.as_mut() {
            *r -= count;
        }
        self.stats.datagrams += 1;
        self.stats.records += u64::from(count);
        self.stream = (s.remaining != Some(0)).then_some(s);
        if self.faults.take_drop() {
            return;
        }
        if self.faults.take_garble() {
            len = len.saturating_sub(self.maker.garble_cut());
        }
        let copies = if self.faults.take_duplicate() { 2 } else { 1 };
        let Some((_, q)) = self.links.iter_mut().find(|(id, _)| *id == s.client) else {
            return;
        };
        for _ in 0..copies {
            if !q.push(&self.scratch[..len]) {
                self.stats.queue_overflows += 1;
            }
        }
    }

    /// When the next datagram is due (`None`: no stream).
    fn next_due(&self) -> Option<Timestamp> {
        let s = self.stream?;
        let count = s.next_count();
        (count > 0).then(|| s.due(s.made + u64::from(count)))
    }

    fn pop(&mut self, link: u64, out: &mut [u8]) -> Option<usize> {
        self.links
            .iter_mut()
            .find(|(id, _)| *id == link)
            .and_then(|(_, q)| q.pop(out))
    }

    fn on_request(&mut self, bytes: &[u8], from: u64, now: Timestamp) {
        let Ok(req) = RdtRequest::decode(bytes) else {
            return;
        };
        match req.command {
            RdtCommand::Stop => self.stream = None,
            RdtCommand::StartRealtime | RdtCommand::StartBuffered | RdtCommand::StartMultiUnit => {
                let per_packet = if req.command == RdtCommand::StartBuffered {
                    self.buffer_records
                } else {
                    1
                };
                self.stream = Some(Stream {
                    client: from,
                    per_packet,
                    remaining: (req.sample_count > 0).then_some(req.sample_count),
                    rate_hz: self.rate_hz,
                    origin: now,
                    base: 0,
                    made: 0,
                    rdt_sequence: 0,
                });
            }
            RdtCommand::Bias => self.maker.bias_at(now.as_secs_f64()),
            RdtCommand::ResetLatch => self.maker.reset_latch(),
        }
    }
}

/// A FIFO of datagrams in a fixed byte ring: each is a big-endian u16 length and its
/// bytes. Never allocates after construction.
#[derive(Debug)]
struct DatagramQueue {
    ring: Box<[u8]>,
    head: usize,
    used: usize,
}

impl DatagramQueue {
    fn new(capacity: usize) -> Self {
        Self {
            ring: vec![0u8; capacity.max(2)].into_boxed_slice(),
            head: 0,
            used: 0,
        }
    }

    /// Appends `d` (at most 65535 bytes); `false` if it does not fit.
    fn push(&mut self, d: &[u8]) -> bool {
        let Ok(len) = u16::try_from(d.len()) else {
            return false;
        };
        let need = 2 + d.len();
        if need > self.ring.len() - self.used {
            return false;
        }
        let tail = (self.head + self.used) % self.ring.len();
        self.write_at(tail, &len.to_be_bytes());
        self.write_at((tail + 2) % self.ring.len(), d);
        self.used += need;
        true
    }

    /// Takes the oldest datagram into `out` (truncated to `out`'s length, as UDP does);
    /// its length as copied.
    fn pop(&mut self, out: &mut [u8]) -> Option<usize> {
        if self.used < 2 {
            return None;
        }
        let mut l = [0u8; 2];
        self.read_at(self.head, &mut l);
        let n = usize::from(u16::from_be_bytes(l));
        let take = n.min(out.len());
        self.read_at((self.head + 2) % self.ring.len(), &mut out[..take]);
        self.head = (self.head + 2 + n) % self.ring.len();
        self.used -= 2 + n;
        Some(take)
    }

    fn write_at(&mut self, at: usize, src: &[u8]) {
        let first = (self.ring.len() - at).min(src.len());
        self.ring[at..at + first].copy_from_slice(&src[..first]);
        self.ring[..src.len() - first].copy_from_slice(&src[first..]);
    }

    fn read_at(&self, at: usize, dst: &mut [u8]) {
        let first = (self.ring.len() - at).min(dst.len());
        dst[..first].copy_from_slice(&self.ring[at..at + first]);
        let rest = dst.len() - first;
        dst[first..].copy_from_slice(&self.ring[..rest]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_queue_wraps_truncates_and_refuses_when_full() {
        let mut q = DatagramQueue::new(20);
        let mut out = [0u8; 16];
        assert_eq!(q.pop(&mut out), None);
        for round in 0..10u8 {
            assert!(q.push(&[round; 7]));
            assert!(q.push(&[round + 100; 5]));
            // 9 + 7 = 16 of 20 bytes used: 5 more do not fit.
            assert!(!q.push(&[0; 3]));
            assert_eq!(q.pop(&mut out), Some(7));
            assert_eq!(out[..7], [round; 7]);
            let mut small = [0u8; 3];
            assert_eq!(q.pop(&mut small), Some(3));
            assert_eq!(small, [round + 100; 3]);
            assert_eq!(q.pop(&mut out), None);
        }
        assert!(!q.push(&[0; 19]));
        assert!(q.push(&[9; 18]));
        assert_eq!(q.pop(&mut [0u8; 32]), Some(18));
    }

    #[test]
    fn records_are_due_at_start_plus_k_over_rate() {
        let s = Stream {
            client: 0,
            per_packet: 1,
            remaining: None,
            rate_hz: 7000,
            origin: Timestamp::from_millis(5),
            base: 0,
            made: 0,
            rdt_sequence: 0,
        };
        assert_eq!(s.due(1), Timestamp::from_nanos(5_000_000 + 142_857));
        assert_eq!(s.due(7000), Timestamp::from_millis(1005));
        assert_eq!(s.due(70_000), Timestamp::from_millis(10_005));
    }
}
