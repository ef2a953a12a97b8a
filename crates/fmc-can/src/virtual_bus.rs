//! The in-process virtual CAN bus: several nodes, a bit-timing model, arbitration by
//! identifier, statistics; in simulated or paced time.
//!
//! **Timing model.** Every frame occupies the bus for its worst-case length
//! ([`super::frame_bits`]: standard frame, worst-case stuffing, 3-bit intermission) at
//! the bus's [`BitRate`]. Each node has a FIFO transmit queue; when the bus is idle, the
//! heads of all queues arbitrate and the lowest identifier wins (as on a real bus; two
//! nodes sending the same identifier, a protocol error on real CAN, go in node order). A
//! frame is delivered to every other node whose acceptance filters pass, at the instant
//! its transmission ends; the sender does not receive its own frames (the SocketCAN
//! default). Receive queues hold up to [`RX_QUEUE_LEN`] frames (older ones are dropped
//! and counted as overruns).
//!
//! **Time.** [`ClockMode::Simulated`]: bus time advances only when every *clocked* node
//! is blocked in `recv` — then it jumps to the next event (the end of the frame on the
//! bus, or the earliest receive deadline). Processing takes no bus time, results are
//! deterministic and independent of machine load, and rates measured in bus time are
//! exact. A clocked node that is neither in `recv` nor dropped holds time still (that is
//! the point: nothing happens while a participant computes) — except a node last used by
//! a thread that is now blocked in `recv` on another clocked node, which cannot act, so
//! one thread may drive several clocked nodes. Simulated bus time is kept in a
//! [`SimClock`] ([`VirtualBus::simulated`] takes one, [`VirtualBus::new`] makes one):
//! the bus moves the clock forward to every event time, so a plant, a force/torque
//! simulator or a control loop reading the same clock sees bus time; if something else
//! moves the clock ahead, the bus catches up at its next operation (frames in flight
//! complete at their own end times). [`ClockMode::Paced`]: bus time is the wall clock
//! since the bus was made ([`VirtualBus::clock`] gives that [`WallClock`]); frames still
//! take their bit time, so a paced bus is as fast as a real one, never faster. Use it when
//! outside programs join (the socketcand server). Unclocked nodes
//! ([`VirtualBus::unclocked_node`]) never hold simulated time and wait in wall-clock time.
//!
//! **Pacing.** Every node is a [`Pacer`]: `wait_until(t)` blocks in `recv` until bus time
//! reaches `t` (frames received meanwhile are dropped), which on a simulated bus is what
//! lets time move while the caller has nothing to do. [`VirtualBus::pacer`] gives a node
//! for exactly that: it receives nothing and never holds simulated time, so a control
//! loop can keep one next to the nodes its drivers own.
//!
//! **Devices.** A [`BusDevice`] ([`VirtualBus::device`]) is a participant without a
//! thread: the bus runs it, on the thread that moves bus time, when a frame for it ends
//! and at the wake-up times it asks for, and its frames arbitrate at once. At one bus
//! instant the frame ends first, then the due wake-ups, in attachment order; devices never
//! run concurrently, so a simulator built of devices (simulated modules, a plant sampled
//! at fixed instants) gives the same frames at the same times under any load.
//!
//! ```
//! use std::time::Duration;
//! use fmc_devices::{CanBus, CanFrame, CanId, Clock, Timestamp};
//! use fmc_can::{BitRate, ClockMode, VirtualBus};
//!
//! let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
//! // One thread here: the sender must not hold simulated time while `b` waits.
//! let mut a = bus.unclocked_node();
//! let mut b = bus.node();
//! a.send(&CanFrame::new(CanId::new(0x0e1)?, &[0x0a, 0x1d])?)?;
//! let f = b.recv(Duration::from_millis(1))?.expect("delivered");
//! assert_eq!(f.data(), &[0x0a, 0x1d]);
//! // A 2-byte frame is 75 bits worst case: 75 µs at 1 Mbit/s, in bus time.
//! assert_eq!(b.now(), Timestamp::from_micros(75));
//! assert_eq!(bus.clock().now(), Timestamp::from_micros(75));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::ThreadId;
use std::time::{Duration, Instant, SystemTime};

use fmc_devices::{
    AnyClock, CanBus, CanFrame, Clock, Error, ErrorKind, ErrorType, Pacer, SimClock, Timestamp,
    WallClock,
};
use thiserror::Error;

use crate::{AcceptanceFilter, BitRate, CanFilter, Timestamped, frame_bits};

/// Frames a node's receive queue holds before the oldest is dropped.
pub const RX_QUEUE_LEN: usize = 4096;
/// Frames a node's transmit queue holds before `send` fails.
pub const TX_QUEUE_LEN: usize = 256;

/// How the bus keeps time (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ClockMode {
    /// Discrete-event simulated time: advances only when every clocked node waits.
    Simulated,
    /// Wall-clock time since the bus was made.
    Paced,
}

/// An error of a virtual-bus node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum VirtualBusError {
    /// The node was closed ([`NodeCloser::close`]).
    #[error("virtual bus node closed")]
    Closed,
    /// The transmit queue is full.
    #[error("virtual bus transmit queue full ({TX_QUEUE_LEN} frames)")]
    TxFull,
}

impl Error for VirtualBusError {
    fn kind(&self) -> ErrorKind {
        match self {
            VirtualBusError::Closed => ErrorKind::Disconnected,
            VirtualBusError::TxFull => ErrorKind::Other,
        }
    }
}

/// Bus statistics since the bus was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BusStats {
    /// Frames transmitted (completed).
    pub frames: u64,
    /// Bits transmitted (worst-case lengths).
    pub bits: u64,
    /// Time the bus was busy.
    pub busy: Duration,
    /// Bus time elapsed.
    pub elapsed: Duration,
    /// Frames dropped because a receive queue was full.
    pub overruns: u64,
}

impl BusStats {
    /// Bus load: busy time / elapsed time (0 before any time passed).
    pub fn load(&self) -> f64 {
        if self.elapsed.is_zero() {
            0.0
        } else {
            self.busy.as_secs_f64() / self.elapsed.as_secs_f64()
        }
    }
}

/// Bus use over a run of cycles, in bus time ([`VirtualBus::measure`]): what a cycle
/// costs on the wire and how close it comes to the bus-limited rate (the bit time of
/// exactly the frames it put on the bus, back to back).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleUsage {
    /// Cycles run.
    pub cycles: u64,
    /// Frames on the bus during the run (every node's).
    pub frames: u64,
    /// Their bits (worst-case lengths, [`frame_bits`]).
    pub bits: u64,
    /// Bus time the run took.
    pub elapsed: Duration,
    /// The bus's bit rate.
    pub rate: BitRate,
}

impl CycleUsage {
    fn per_cycle(&self, x: f64) -> f64 {
        if self.cycles == 0 {
            0.0
        } else {
            x / self.cycles as f64
        }
    }

    /// Frames per cycle.
    pub fn frames_per_cycle(&self) -> f64 {
        self.per_cycle(self.frames as f64)
    }

    /// Bits per cycle.
    pub fn bits_per_cycle(&self) -> f64 {
        self.per_cycle(self.bits as f64)
    }

    /// Bus time per cycle.
    pub fn time_per_cycle(&self) -> Duration {
        Duration::from_secs_f64(self.per_cycle(self.elapsed.as_secs_f64()))
    }

    /// The bit time of one cycle's frames back to back: the least time a cycle can take.
    pub fn bus_limited_time_per_cycle(&self) -> Duration {
        Duration::from_secs_f64(self.bits_per_cycle() / f64::from(self.rate.bits_per_second()))
    }

    /// Cycles per second the run sustained, Hz (1 / [`CycleUsage::time_per_cycle`]).
    pub fn cycle_rate(&self) -> f64 {
        1.0 / self.time_per_cycle().as_secs_f64()
    }

    /// Cycles per second the bus allows for these frames, Hz.
    pub fn bus_limited_rate(&self) -> f64 {
        1.0 / self.bus_limited_time_per_cycle().as_secs_f64()
    }

    /// [`CycleUsage::cycle_rate`] / [`CycleUsage::bus_limited_rate`]: 1 when nothing but
    /// the frames' bit time costs time (0 for an empty run).
    pub fn fraction_of_bus_limit(&self) -> f64 {
        if self.elapsed.is_zero() {
            0.0
        } else {
            (self.bits as f64 / f64::from(self.rate.bits_per_second())) / self.elapsed.as_secs_f64()
        }
    }
}

/// A participant the bus runs itself, in lock step with bus time ([`VirtualBus::device`]):
/// no thread of its own, so nothing about it depends on scheduling. The bus calls it
/// while it holds its own lock, on whichever thread moves bus time (on a simulated bus,
/// the thread whose `recv` or `wait_until` made time move): frames that pass its filters
/// as their last bit arrives, and a wake-up at the time it asks for. It must not call
/// back into the bus (that would deadlock); it sends through its [`Outbox`], and those
/// frames arbitrate at once, as a reply queued the instant the request ended.
pub trait BusDevice: Send {
    /// Handles `frame`, delivered at bus time `now` (the end of its transmission).
    fn on_frame(&mut self, now: Timestamp, frame: &CanFrame, out: &mut Outbox<'_>);

    /// The bus time at which the device next wants to run without a frame (`None`:
    /// only when a frame comes). Polled after every event; a time already passed runs it
    /// at once.
    fn next_wake(&self) -> Option<Timestamp> {
        None
    }

    /// Runs the device at bus time `now` (at or after [`BusDevice::next_wake`]). It is
    /// woken at most once per bus instant, so a wake-up it does not move on waits for the
    /// next event.
    fn on_wake(&mut self, now: Timestamp, out: &mut Outbox<'_>) {
        let _ = (now, out);
    }
}

/// Where a [`BusDevice`] puts the frames it sends: its transmit queue on the bus.
pub struct Outbox<'a> {
    tx: &'a mut VecDeque<CanFrame>,
}

impl Outbox<'_> {
    /// Queues `frame` for transmission (it arbitrates like any node's frame).
    ///
    /// # Errors
    /// [`VirtualBusError::TxFull`] when [`TX_QUEUE_LEN`] frames are queued.
    pub fn send(&mut self, frame: &CanFrame) -> Result<(), VirtualBusError> {
        if self.tx.len() >= TX_QUEUE_LEN {
            return Err(VirtualBusError::TxFull);
        }
        self.tx.push_back(*frame);
        Ok(())
    }
}

impl core::fmt::Debug for Outbox<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Outbox")
            .field("queued", &self.tx.len())
            .finish()
    }
}

struct Slot {
    rx: VecDeque<(CanFrame, u64)>,
    tx: VecDeque<CanFrame>,
    filters: Vec<CanFilter>,
    /// Waits in bus time (simulated mode) rather than wall-clock time.
    clocked: bool,
    /// Holds simulated time while not waiting (every clocked node but a pacer).
    holds: bool,
    /// `Some(deadline ns)` while blocked in `recv`.
    waiting: Option<u64>,
    cv: Arc<Condvar>,
    closed: bool,
    /// Frames are not delivered to nodes of the sender's group (a node and its
    /// siblings).
    group: usize,
    /// The thread that last sent or received on this node.
    user: Option<ThreadId>,
    /// A device run by the bus itself ([`VirtualBus::device`]); `None` for a node.
    device: Option<Box<dyn BusDevice>>,
    /// The bus time the device last woke at (it is woken at most once per instant).
    woken_at: Option<u64>,
}

struct InFlight {
    frame: CanFrame,
    group: usize,
    end: u64,
}

/// A flooding ("babbling") node ([`VirtualBus::flood`]): it has a frame queued at every
/// arbitration until `until` (bus time, ns).
struct Flood {
    frame: CanFrame,
    until: u64,
}

/// The group of a flooding node's frames: no node belongs to it, so every node whose
/// filters pass receives them.
const FLOOD_GROUP: usize = usize::MAX;

struct State {
    now: u64,
    slots: Vec<Option<Slot>>,
    inflight: Option<InFlight>,
    stats: BusStats,
    next_group: usize,
    flood: Option<Flood>,
}

struct Shared {
    state: Mutex<State>,
    rate: BitRate,
    mode: ClockMode,
    /// Simulated mode: where bus time is kept.
    sim: Option<SimClock>,
    /// Paced mode's clock (origin: when the bus was made).
    wall: WallClock,
    epoch: SystemTime,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic while holding the lock cannot leave the state inconsistent in a way
        // that matters to a simulator; keep going.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn wall_ns(&self) -> u64 {
        self.wall.now().as_nanos()
    }

    /// Moves bus time forward to `t` (never back), and the shared clock with it.
    fn set_now(&self, st: &mut State, t: u64) {
        if t > st.now {
            st.now = t;
            if let Some(c) = &self.sim {
                c.advance_to(Timestamp::from_nanos(t));
            }
        }
    }

    /// Brings the bus up to its clock: the wall clock (paced), or a shared simulated
    /// clock that something else moved ahead (simulated).
    fn catch_up(&self, st: &mut State) {
        let t = match (&self.sim, self.mode) {
            (_, ClockMode::Paced) => self.wall_ns(),
            (Some(c), ClockMode::Simulated) => c.now().as_nanos(),
            (None, ClockMode::Simulated) => return,
        };
        if t > st.now || self.mode == ClockMode::Paced {
            self.advance_to(st, t);
        }
    }

    fn frame_ns(&self, f: &CanFrame) -> u64 {
        u64::from(frame_bits(f.dlc())) * self.rate.bit_time_ns()
    }

    /// Starts the next frame at `st.now` if the bus is idle (arbitration: the lowest
    /// identifier among the queue heads, a flooding node's frame included; it wins a tie).
    fn start_next(&self, st: &mut State) {
        if st.inflight.is_some() {
            return;
        }
        let winner = st
            .slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.as_ref().and_then(|s| s.tx.front()).map(|f| (f.id(), i)))
            .min();
        if st.flood.as_ref().is_some_and(|f| st.now >= f.until) {
            st.flood = None;
        }
        if let Some(flood) = &st.flood
            && winner.is_none_or(|(id, _)| flood.frame.id() <= id)
        {
            let frame = flood.frame;
            let end = st.now.saturating_add(self.frame_ns(&frame));
            st.inflight = Some(InFlight {
                frame,
                group: FLOOD_GROUP,
                end,
            });
            return;
        }
        if let Some((_, i)) = winner
            && let Some(slot) = st.slots[i].as_mut()
            && let Some(frame) = slot.tx.pop_front()
        {
            let group = slot.group;
            let end = st.now.saturating_add(self.frame_ns(&frame));
            st.inflight = Some(InFlight { frame, group, end });
        }
    }

    /// Completes the frame in flight (at its end time) and delivers it.
    fn complete(&self, st: &mut State) {
        let Some(f) = st.inflight.take() else {
            return;
        };
        let dur = self.frame_ns(&f.frame);
        self.set_now(st, f.end);
        st.stats.frames += 1;
        st.stats.bits += u64::from(frame_bits(f.frame.dlc()));
        st.stats.busy += Duration::from_nanos(dur);
        let raw = f.frame.id().raw();
        let now = st.now;
        let mut overruns = 0;
        for s in st.slots.iter_mut().flatten() {
            if s.group == f.group || s.closed || !CanFilter::any_matches(&s.filters, raw) {
                continue;
            }
            if let Some(d) = s.device.as_mut() {
                d.on_frame(
                    Timestamp::from_nanos(now),
                    &f.frame,
                    &mut Outbox { tx: &mut s.tx },
                );
                continue;
            }
            if s.rx.len() >= RX_QUEUE_LEN {
                s.rx.pop_front();
                overruns += 1;
            }
            s.rx.push_back((f.frame, now));
            if s.waiting.take().is_some() {
                s.cv.notify_one();
            }
        }
        st.stats.overruns += overruns;
    }

    /// Processes every event up to time `t` (the wall clock, or a shared clock moved
    /// ahead).
    fn advance_to(&self, st: &mut State, t: u64) {
        loop {
            self.start_next(st);
            let frame_end = st.inflight.as_ref().map(|f| f.end);
            let wake = Self::next_wake(st);
            match frame_end.into_iter().chain(wake).min() {
                Some(e) if e <= t => self.event(st, e, frame_end),
                _ => break,
            }
        }
        self.set_now(st, t);
    }

    /// The event at bus time `at`: the frame in flight ends (`frame_end == Some(at)`) or
    /// time moves there; then the devices due wake, and the next frame starts.
    fn event(&self, st: &mut State, at: u64, frame_end: Option<u64>) {
        if frame_end.is_some_and(|e| e <= at) {
            self.complete(st);
        } else {
            self.set_now(st, at);
        }
        Self::wake_devices(st);
        self.start_next(st);
    }

    /// The earliest wake-up a device asks for, in bus time (ns); a device already woken
    /// at this instant is not due again before time moves.
    fn next_wake(st: &State) -> Option<u64> {
        let now = st.now;
        st.slots
            .iter()
            .flatten()
            .filter(|s| !s.closed)
            .filter_map(|s| {
                let w = s.device.as_ref()?.next_wake()?.as_nanos();
                (w > now || s.woken_at != Some(now)).then_some(w)
            })
            .min()
    }

    /// Wakes every device whose wake-up is due by now, in attachment order.
    fn wake_devices(st: &mut State) {
        let now = st.now;
        for s in st.slots.iter_mut().flatten() {
            if s.closed || s.woken_at == Some(now) {
                continue;
            }
            if let Some(d) = s.device.as_mut()
                && d.next_wake().is_some_and(|w| w.as_nanos() <= now)
            {
                s.woken_at = Some(now);
                d.on_wake(Timestamp::from_nanos(now), &mut Outbox { tx: &mut s.tx });
            }
        }
    }

    /// Whether every node that holds simulated time waits. A node last used by a thread
    /// that is now blocked in `recv` on another clocked node counts as waiting: that
    /// thread cannot act on it (so one thread may drive several clocked nodes, e.g. a
    /// driver's node and a pacer).
    fn all_clocked_waiting(st: &State) -> bool {
        let blocked = |thread: ThreadId| {
            st.slots
                .iter()
                .flatten()
                .any(|t| t.clocked && t.waiting.is_some() && t.user == Some(thread))
        };
        st.slots.iter().flatten().all(|s| {
            !s.clocked || !s.holds || s.closed || s.waiting.is_some() || s.user.is_some_and(blocked)
        })
    }

    /// One simulated-time step: to the end of the next frame or the earliest deadline.
    fn sim_step(&self, st: &mut State) {
        self.start_next(st);
        let frame_end = st.inflight.as_ref().map(|f| f.end);
        let wake = Self::next_wake(st);
        let deadline = st
            .slots
            .iter()
            .flatten()
            .filter(|s| s.clocked && !s.closed)
            .filter_map(|s| s.waiting)
            .min();
        let Some(t) = frame_end.into_iter().chain(wake).chain(deadline).min() else {
            return;
        };
        self.event(st, t, frame_end);
        let now = st.now;
        for s in st.slots.iter_mut().flatten() {
            if s.clocked && s.waiting.is_some_and(|d| d <= now) {
                s.waiting = None;
                s.cv.notify_one();
            }
        }
    }

    fn notify_waiting(st: &mut State) {
        for s in st.slots.iter_mut().flatten() {
            if s.waiting.is_some() {
                s.cv.notify_one();
            }
        }
    }

    fn now_ns(&self, st: &State) -> u64 {
        match (&self.sim, self.mode) {
            (_, ClockMode::Paced) => st.now.max(self.wall_ns()),
            (Some(c), ClockMode::Simulated) => st.now.max(c.now().as_nanos()),
            (None, ClockMode::Simulated) => st.now,
        }
    }
}

/// A virtual CAN bus (module documentation). Cheap to clone: clones share the bus.
#[derive(Clone)]
pub struct VirtualBus {
    shared: Arc<Shared>,
}

impl core::fmt::Debug for VirtualBus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("VirtualBus")
            .field("rate", &self.shared.rate)
            .field("mode", &self.shared.mode)
            .finish_non_exhaustive()
    }
}

impl VirtualBus {
    /// A bus at `rate` keeping time by `mode` (simulated: in a [`SimClock`] of its own,
    /// starting at zero; [`VirtualBus::clock`] gives it).
    pub fn new(rate: BitRate, mode: ClockMode) -> VirtualBus {
        let sim = (mode == ClockMode::Simulated).then(SimClock::new);
        VirtualBus::make(rate, mode, sim)
    }

    /// A bus at `rate` in simulated time kept in `clock`: bus time starts at the clock's
    /// time now, and the bus moves the clock forward to every event (module
    /// documentation), so everything else reading `clock` — a plant, a sensor simulator,
    /// a control loop — sees bus time.
    pub fn simulated(rate: BitRate, clock: SimClock) -> VirtualBus {
        VirtualBus::make(rate, ClockMode::Simulated, Some(clock))
    }

    fn make(rate: BitRate, mode: ClockMode, sim: Option<SimClock>) -> VirtualBus {
        let start = sim.as_ref().map_or(0, |c| c.now().as_nanos());
        let now_wall = SystemTime::now();
        let epoch = now_wall
            .checked_sub(Duration::from_nanos(start))
            .unwrap_or(now_wall);
        VirtualBus {
            shared: Arc::new(Shared {
                state: Mutex::new(State {
                    now: start,
                    slots: Vec::new(),
                    inflight: None,
                    stats: BusStats::default(),
                    next_group: 0,
                    flood: None,
                }),
                rate,
                mode,
                sim,
                wall: WallClock::with_origin(Instant::now()),
                epoch,
            }),
        }
    }

    fn attach(
        &self,
        clocked: bool,
        holds: bool,
        group: Option<usize>,
        filters: Vec<CanFilter>,
    ) -> VirtualNode {
        self.attach_device(clocked, holds, group, filters, None)
    }

    fn attach_device(
        &self,
        clocked: bool,
        holds: bool,
        group: Option<usize>,
        filters: Vec<CanFilter>,
        device: Option<Box<dyn BusDevice>>,
    ) -> VirtualNode {
        let mut st = self.shared.lock();
        let mut slot = Slot {
            rx: VecDeque::new(),
            tx: VecDeque::new(),
            filters,
            clocked,
            holds,
            waiting: None,
            cv: Arc::new(Condvar::new()),
            closed: false,
            group: 0,
            user: None,
            device,
            woken_at: None,
        };
        let idx = st
            .slots
            .iter()
            .position(Option::is_none)
            .unwrap_or(st.slots.len());
        slot.group = match group {
            Some(g) => g,
            None => {
                st.next_group += 1;
                st.next_group
            }
        };
        if idx == st.slots.len() {
            st.slots.push(Some(slot));
        } else {
            st.slots[idx] = Some(slot);
        }
        VirtualNode {
            shared: Arc::clone(&self.shared),
            idx,
        }
    }

    /// A new node that takes part in simulated time (it must be in `recv` or dropped
    /// for bus time to advance).
    pub fn node(&self) -> VirtualNode {
        self.attach(true, true, None, Vec::new())
    }

    /// A new node that never holds simulated time; its `recv` timeouts are wall-clock.
    /// For bridges to the outside (the socketcand server) and observers.
    pub fn unclocked_node(&self) -> VirtualNode {
        self.attach(false, true, None, Vec::new())
    }

    /// A new node for pacing a loop ([`Pacer::wait_until`]): it receives nothing
    /// ([`CanFilter::NONE`]), waits in bus time, and holds simulated time only while it
    /// waits — never while its thread works elsewhere or has not used it yet — so it can
    /// sit beside the nodes a driver owns without stalling the bus.
    pub fn pacer(&self) -> VirtualNode {
        self.attach(true, false, None, vec![CanFilter::NONE])
    }

    /// Attaches `device`, run by the bus itself in lock step with bus time ([`BusDevice`]):
    /// it gets every frame of other nodes that passes `filters` (none: every frame) at the
    /// end of its transmission, and its wake-ups at their times, and its frames arbitrate
    /// as a node's. It never holds simulated time, so on a simulated bus some clocked node
    /// must wait for time to move — and as the device has no thread, everything it does
    /// happens at the same bus times and in the same order however loaded the machine is.
    /// It runs until the handle is dropped.
    pub fn device(&self, filters: &[CanFilter], device: impl BusDevice + 'static) -> DeviceHandle {
        let node = self.attach_device(false, false, None, filters.to_vec(), Some(Box::new(device)));
        {
            // Due wake-ups run at the next event.
            let mut st = self.shared.lock();
            Shared::notify_waiting(&mut st);
        }
        DeviceHandle { node }
    }

    /// The bit rate.
    pub fn rate(&self) -> BitRate {
        self.shared.rate
    }

    /// The clock mode.
    pub fn mode(&self) -> ClockMode {
        self.shared.mode
    }

    /// Bus time now.
    pub fn now(&self) -> Timestamp {
        let st = self.shared.lock();
        Timestamp::from_nanos(self.shared.now_ns(&st))
    }

    /// The bus's clock: the [`SimClock`] bus time is kept in (simulated), or the wall
    /// clock whose origin is when the bus was made (paced). Every clone reads bus time.
    pub fn clock(&self) -> AnyClock {
        match &self.shared.sim {
            Some(c) => AnyClock::Sim(c.clone()),
            None => AnyClock::Wall(self.shared.wall),
        }
    }

    /// Wall-clock time of bus time zero (for timestamps shown to outside programs).
    pub fn epoch(&self) -> SystemTime {
        self.shared.epoch
    }

    /// Statistics so far.
    pub fn stats(&self) -> BusStats {
        let mut st = self.shared.lock();
        self.shared.catch_up(&mut st);
        let mut s = st.stats;
        s.elapsed = Duration::from_nanos(self.shared.now_ns(&st));
        s
    }

    /// Runs `cycle(k)` for `k` in `0..cycles` and reports the bus use of the run, in bus
    /// time ([`CycleUsage`]). On a simulated bus the figures are exact and do not depend
    /// on machine load.
    ///
    /// # Errors
    /// The first error of `cycle` (the run stops there).
    pub fn measure<E>(
        &self,
        cycles: u64,
        mut cycle: impl FnMut(u64) -> Result<(), E>,
    ) -> Result<CycleUsage, E> {
        let s0 = self.stats();
        let t0 = self.now();
        for k in 0..cycles {
            cycle(k)?;
        }
        let s1 = self.stats();
        Ok(CycleUsage {
            cycles,
            frames: s1.frames - s0.frames,
            bits: s1.bits - s0.bits,
            elapsed: self.now() - t0,
            rate: self.shared.rate,
        })
    }

    /// Floods the bus (a "babbling" node, a fault to inject): from bus time now until
    /// `duration` later (`None`: until [`VirtualBus::stop_flood`]), `frame` is queued again
    /// at every arbitration, so it takes the bus back to back and every frame with a
    /// higher identifier waits — with identifier 0, every other frame waits for the whole
    /// flood. Its frames take their bit time, count in [`BusStats`] and are delivered to
    /// every node whose filters pass, as any other frame.
    pub fn flood(&self, frame: CanFrame, duration: Option<Duration>) {
        let mut st = self.shared.lock();
        self.shared.catch_up(&mut st);
        let now = self.shared.now_ns(&st);
        let until = duration.map_or(u64::MAX, |d| {
            now.saturating_add(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        });
        st.flood = Some(Flood { frame, until });
        self.shared.start_next(&mut st);
        Shared::notify_waiting(&mut st);
    }

    /// Ends a flood ([`VirtualBus::flood`]); the frame on the bus completes.
    pub fn stop_flood(&self) {
        let mut st = self.shared.lock();
        st.flood = None;
        Shared::notify_waiting(&mut st);
    }

    /// Whether the bus is being flooded ([`VirtualBus::flood`]).
    pub fn is_flooded(&self) -> bool {
        let st = self.shared.lock();
        st.flood
            .as_ref()
            .is_some_and(|f| self.shared.now_ns(&st) < f.until)
    }

    /// Number of attached nodes.
    pub fn node_count(&self) -> usize {
        self.shared.lock().slots.iter().flatten().count()
    }
}

/// One node on a [`VirtualBus`]: a [`CanBus`] with filters and the bus clock.
pub struct VirtualNode {
    shared: Arc<Shared>,
    idx: usize,
}

impl core::fmt::Debug for VirtualNode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("VirtualNode")
            .field("index", &self.idx)
            .finish()
    }
}

/// A device attached to a [`VirtualBus`] ([`VirtualBus::device`]); dropping it detaches
/// the device (its queued frames are dropped with it).
pub struct DeviceHandle {
    node: VirtualNode,
}

impl core::fmt::Debug for DeviceHandle {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("DeviceHandle")
            .field("index", &self.node.idx)
            .finish()
    }
}

impl DeviceHandle {
    /// The bus the device is on.
    pub fn bus(&self) -> VirtualBus {
        self.node.bus()
    }
}

/// Closes a node from another thread: its pending and later `recv`/`send` calls fail with
/// [`VirtualBusError::Closed`]. Used to stop simulator threads.
#[derive(Clone)]
pub struct NodeCloser {
    shared: Arc<Shared>,
    idx: usize,
}

impl core::fmt::Debug for NodeCloser {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("NodeCloser")
            .field("index", &self.idx)
            .finish()
    }
}

impl NodeCloser {
    /// Closes the node (idempotent).
    pub fn close(&self) {
        let mut st = self.shared.lock();
        if let Some(Some(s)) = st.slots.get_mut(self.idx) {
            s.closed = true;
            s.cv.notify_all();
        }
        Shared::notify_waiting(&mut st);
    }
}

impl VirtualNode {
    /// The bus this node is on.
    pub fn bus(&self) -> VirtualBus {
        VirtualBus {
            shared: Arc::clone(&self.shared),
        }
    }

    /// A new unclocked node in this node's group: frames one sends are not delivered to
    /// the other (a socketcand session uses a pair, one to send and one to receive, so
    /// a client never gets its own frames back).
    pub fn sibling(&self) -> VirtualNode {
        let group = {
            let st = self.shared.lock();
            st.slots
                .get(self.idx)
                .and_then(Option::as_ref)
                .map_or(self.idx, |s| s.group)
        };
        self.bus().attach(false, true, Some(group), Vec::new())
    }

    /// A handle that closes this node from another thread.
    pub fn closer(&self) -> NodeCloser {
        NodeCloser {
            shared: Arc::clone(&self.shared),
            idx: self.idx,
        }
    }

    /// Frames waiting in this node's receive queue.
    pub fn pending(&self) -> usize {
        let st = self.shared.lock();
        st.slots
            .get(self.idx)
            .and_then(Option::as_ref)
            .map_or(0, |s| s.rx.len())
    }

    /// The next frame with its bus time of reception, or `None` after `timeout` (bus
    /// time for a clocked node on a simulated bus, wall-clock otherwise).
    ///
    /// # Errors
    /// [`VirtualBusError::Closed`] if the node was closed.
    pub fn recv_timestamped(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<Timestamped>, VirtualBusError> {
        let sh = Arc::clone(&self.shared);
        let mut st = sh.lock();
        let Some(cv) = st
            .slots
            .get(self.idx)
            .and_then(Option::as_ref)
            .map(|s| Arc::clone(&s.cv))
        else {
            return Err(VirtualBusError::Closed);
        };
        let me = std::thread::current().id();
        if let Some(Some(s)) = st.slots.get_mut(self.idx) {
            s.user = Some(me);
        }
        let clocked_sim = sh.mode == ClockMode::Simulated
            && st.slots[self.idx].as_ref().is_some_and(|s| s.clocked);
        let timeout_ns = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
        let wall_deadline = Instant::now().checked_add(timeout);
        sh.catch_up(&mut st);
        let sim_deadline = st.now.saturating_add(timeout_ns);
        loop {
            sh.catch_up(&mut st);
            let now = sh.now_ns(&st);
            let Some(slot) = st.slots.get_mut(self.idx).and_then(Option::as_mut) else {
                return Err(VirtualBusError::Closed);
            };
            if slot.closed {
                slot.waiting = None;
                return Err(VirtualBusError::Closed);
            }
            if let Some((frame, at)) = slot.rx.pop_front() {
                slot.waiting = None;
                return Ok(Some(Timestamped {
                    frame,
                    at: Timestamp::from_nanos(at),
                }));
            }
            if clocked_sim {
                if now >= sim_deadline {
                    slot.waiting = None;
                    return Ok(None);
                }
                slot.waiting = Some(sim_deadline);
                if Shared::all_clocked_waiting(&st) {
                    sh.sim_step(&mut st);
                    continue;
                }
                st = cv.wait(st).unwrap_or_else(|e| e.into_inner());
            } else {
                let wall_now = Instant::now();
                let remaining = match wall_deadline {
                    Some(d) if d <= wall_now => {
                        slot.waiting = None;
                        return Ok(None);
                    }
                    Some(d) => d - wall_now,
                    None => Duration::from_secs(3600),
                };
                slot.waiting = Some(u64::MAX);
                // Paced: wake for the end of the frame in flight and for a device's
                // wake-up (someone must run them).
                let next = st
                    .inflight
                    .as_ref()
                    .map(|f| f.end)
                    .into_iter()
                    .chain(Shared::next_wake(&st))
                    .min();
                let wait = match (next, sh.mode) {
                    (Some(e), ClockMode::Paced) => {
                        remaining.min(Duration::from_nanos(e.saturating_sub(now)))
                    }
                    _ => remaining,
                };
                let (g, _) = cv
                    .wait_timeout(st, wait.max(Duration::from_micros(1)))
                    .unwrap_or_else(|e| e.into_inner());
                st = g;
                if let Some(Some(s)) = st.slots.get_mut(self.idx) {
                    s.waiting = None;
                }
            }
        }
    }
}

impl Drop for VirtualNode {
    fn drop(&mut self) {
        let mut st = self.shared.lock();
        if let Some(slot) = st.slots.get_mut(self.idx) {
            *slot = None;
        }
        // The dropped node may have been the last one holding simulated time.
        Shared::notify_waiting(&mut st);
    }
}

impl ErrorType for VirtualNode {
    type Error = VirtualBusError;
}

impl CanBus for VirtualNode {
    fn send(&mut self, frame: &CanFrame) -> Result<(), VirtualBusError> {
        let sh = Arc::clone(&self.shared);
        let mut st = sh.lock();
        sh.catch_up(&mut st);
        let Some(slot) = st.slots.get_mut(self.idx).and_then(Option::as_mut) else {
            return Err(VirtualBusError::Closed);
        };
        if slot.closed {
            return Err(VirtualBusError::Closed);
        }
        slot.user = Some(std::thread::current().id());
        if slot.tx.len() >= TX_QUEUE_LEN {
            return Err(VirtualBusError::TxFull);
        }
        slot.tx.push_back(*frame);
        if sh.mode == ClockMode::Paced {
            sh.start_next(&mut st);
        }
        // Waiting nodes recompute their wake-up (paced) or may now step (simulated).
        Shared::notify_waiting(&mut st);
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, VirtualBusError> {
        Ok(self.recv_timestamped(timeout)?.map(|t| t.frame))
    }
}

impl AcceptanceFilter for VirtualNode {
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<(), VirtualBusError> {
        let mut st = self.shared.lock();
        let slot = st
            .slots
            .get_mut(self.idx)
            .and_then(Option::as_mut)
            .ok_or(VirtualBusError::Closed)?;
        slot.filters = filters.to_vec();
        Ok(())
    }
}

impl Clock for VirtualNode {
    /// Bus time.
    fn now(&self) -> Timestamp {
        let st = self.shared.lock();
        Timestamp::from_nanos(self.shared.now_ns(&st))
    }
}

impl Clock for VirtualBus {
    /// Bus time.
    fn now(&self) -> Timestamp {
        VirtualBus::now(self)
    }
}

impl Pacer for VirtualNode {
    /// Blocks in `recv` until bus time reaches `deadline`, dropping whatever this node
    /// receives meanwhile (a [`VirtualBus::pacer`] node receives nothing). On a simulated
    /// bus a clocked node waits in bus time, so time moves to the deadline as soon as
    /// every other participant waits too; an unclocked node waits in wall-clock time for
    /// the others to move bus time there.
    ///
    /// # Errors
    /// [`VirtualBusError::Closed`] if the node was closed.
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), VirtualBusError> {
        loop {
            let now = Clock::now(self);
            if now >= deadline {
                return Ok(());
            }
            // A received frame is dropped: pacing, not listening.
            let _ = self.recv_timestamped(deadline - now)?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_devices::CanId;

    fn f(id: u16, n: usize) -> CanFrame {
        CanFrame::new(CanId::new(id).unwrap(), &[0u8; 8][..n]).unwrap()
    }

    #[test]
    fn arbitration_picks_the_lowest_identifier_and_time_is_bit_exact() {
        let bus = VirtualBus::new(BitRate::K500, ClockMode::Simulated);
        // Unclocked senders: only `rx` holds simulated time.
        let mut a = bus.unclocked_node();
        let mut b = bus.unclocked_node();
        let mut rx = bus.node();
        a.send(&f(0x0e3, 8)).unwrap();
        b.send(&f(0x0a1, 8)).unwrap();
        a.send(&f(0x010, 1)).unwrap(); // behind 0x0e3 in a's FIFO
        let first = rx
            .recv_timestamped(Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(first.frame.id().raw(), 0x0a1);
        assert_eq!(first.at, Timestamp::from_micros(270)); // 135 bits at 2 µs
        let second = rx
            .recv_timestamped(Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(second.frame.id().raw(), 0x0e3);
        assert_eq!(second.at, Timestamp::from_micros(540));
        let third = rx
            .recv_timestamped(Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(third.frame.id().raw(), 0x010);
        assert_eq!(third.at, Timestamp::from_micros(540 + 130));
        // Nothing more: the timeout elapses in bus time.
        assert!(rx.recv(Duration::from_millis(5)).unwrap().is_none());
        assert_eq!(rx.now(), Timestamp::from_micros(670 + 5000));
        let s = bus.stats();
        assert_eq!(s.frames, 3);
        assert_eq!(s.bits, 135 + 135 + 65);
        assert!((s.load() - 670.0 / 5670.0).abs() < 1e-9);
    }

    #[test]
    fn a_flooding_node_takes_the_bus_until_it_stops() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        let mut a = bus.unclocked_node();
        let mut rx = bus.node();
        rx.set_filters(&[CanFilter::new(0x0a0, 0x7ff)]).unwrap();
        bus.flood(f(0x000, 8), Some(Duration::from_millis(10)));
        assert!(bus.is_flooded());
        a.send(&f(0x0a0, 2)).unwrap();
        // The frame waits for the whole flood: it ends within a frame of 10 ms.
        let got = rx
            .recv_timestamped(Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(got.frame.id().raw(), 0x0a0);
        let at = got.at.as_nanos();
        assert!(
            (10_000_000..10_000_000 + 135_000 + 75_000).contains(&at),
            "{at}"
        );
        assert!(!bus.is_flooded());
        // 135-bit frames back to back at 1 µs a bit, then the 75-bit one.
        let s = bus.stats();
        assert_eq!(s.frames, 10_000 / 135 + 1 + 1, "{s:?}");
        // Until stopped.
        bus.flood(f(0x000, 0), None);
        a.send(&f(0x0a0, 2)).unwrap();
        assert!(rx.recv(Duration::from_millis(50)).unwrap().is_none());
        bus.stop_flood();
        assert!(rx.recv(Duration::from_millis(1)).unwrap().is_some());
    }

    #[test]
    fn filters_and_no_echo_to_sender() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        // One thread: the sender must not hold simulated time while `b` waits.
        let mut a = bus.unclocked_node();
        let mut b = bus.node();
        b.set_filters(&[CanFilter::new(0x0a0, 0x7e0)]).unwrap();
        a.send(&f(0x0e1, 2)).unwrap();
        a.send(&f(0x0a1, 2)).unwrap();
        let got = b.recv(Duration::from_millis(1)).unwrap().unwrap();
        assert_eq!(got.id().raw(), 0x0a1);
        assert!(a.recv(Duration::from_millis(1)).unwrap().is_none());
        let closer = b.closer();
        closer.close();
        assert_eq!(b.recv(Duration::ZERO), Err(VirtualBusError::Closed));
        assert_eq!(VirtualBusError::Closed.kind(), ErrorKind::Disconnected);
    }

    #[test]
    fn simulated_time_waits_for_every_clocked_node() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        let mut echo = bus.node();
        let mut host = bus.node();
        let t = std::thread::spawn(move || {
            // Echo with id + 1 until closed.
            while let Ok(r) = echo.recv(Duration::from_secs(10)) {
                if let Some(fr) = r {
                    let reply =
                        CanFrame::new(CanId::new(fr.id().raw() + 1).unwrap(), fr.data()).unwrap();
                    if echo.send(&reply).is_err() {
                        break;
                    }
                } else {
                    break;
                }
            }
        });
        for _ in 0..100 {
            host.send(&f(0x100, 6)).unwrap();
            let r = host.recv(Duration::from_secs(1)).unwrap().unwrap();
            assert_eq!(r.id().raw(), 0x101);
        }
        // 100 × (115 + 115) bits at 1 µs, exactly.
        assert_eq!(host.now(), Timestamp::from_micros(23_000));
        drop(host);
        t.join().unwrap();
    }

    #[test]
    fn one_thread_may_drive_several_clocked_nodes() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        let mut a = bus.node();
        let mut b = bus.node();
        a.send(&f(0x123, 0)).unwrap();
        assert!(b.recv(Duration::from_millis(1)).unwrap().is_some());
        assert!(a.recv(Duration::from_millis(1)).unwrap().is_none());
        assert_eq!(bus.now(), Timestamp::from_micros(55 + 1000));
    }

    #[test]
    fn paced_bus_delivers_in_wall_clock_time() {
        let bus = VirtualBus::new(BitRate::K125, ClockMode::Paced);
        let mut a = bus.node();
        let mut b = bus.node();
        let t0 = Instant::now();
        for _ in 0..10 {
            a.send(&f(0x123, 8)).unwrap();
        }
        let mut n = 0;
        while n < 10 {
            if b.recv(Duration::from_secs(5)).unwrap().is_some() {
                n += 1;
            }
        }
        // 10 × 135 bits at 8 µs = 10.8 ms, never faster than the bit timing.
        assert!(t0.elapsed() >= Duration::from_micros(10_800));
        assert_eq!(bus.stats().frames, 10);
    }

    #[test]
    fn a_simulated_bus_keeps_its_time_in_the_shared_clock() {
        let clock = SimClock::new();
        clock.advance_to(Timestamp::from_millis(2));
        let bus = VirtualBus::simulated(BitRate::M1, clock.clone());
        assert_eq!(bus.now(), Timestamp::from_millis(2));
        assert!(matches!(bus.clock(), AnyClock::Sim(c) if c.same_as(&clock)));
        let mut a = bus.unclocked_node();
        let mut b = bus.node();
        a.send(&f(0x0e1, 8)).unwrap();
        let got = b.recv_timestamped(Duration::from_secs(1)).unwrap().unwrap();
        // Delivered at the end of its 135 bits; the shared clock moved with the bus.
        assert_eq!(got.at, Timestamp::from_micros(2135));
        assert_eq!(clock.now(), Timestamp::from_micros(2135));
        // A receive timeout passes in bus time and moves the clock too.
        assert!(b.recv(Duration::from_micros(865)).unwrap().is_none());
        assert_eq!(clock.now(), Timestamp::from_millis(3));
        // Someone else moves the clock ahead: the bus catches up, and a frame queued
        // before the jump is on the wire at its own time.
        a.send(&f(0x0e1, 0)).unwrap();
        clock.advance_to(Timestamp::from_millis(10));
        assert_eq!(bus.now(), Timestamp::from_millis(10));
        let got = b.recv_timestamped(Duration::from_secs(1)).unwrap().unwrap();
        assert_eq!(got.at, Timestamp::from_micros(3055));
        assert_eq!(bus.stats().frames, 2);
        assert_eq!(clock.now(), Timestamp::from_millis(10));
    }

    #[test]
    fn a_pacer_node_paces_a_loop_in_bus_time_without_stalling_the_bus() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        // Every clocked node exists before the echo thread may wait alone (which would
        // let time run to its deadline).
        let mut host = bus.node();
        // Made before the host first uses its node, never used until it waits: it must
        // not hold time while the host exchanges frames.
        let mut pacer = bus.pacer();
        // An echo node in its own thread: it holds time while it works.
        let mut echo = bus.node();
        let t = std::thread::spawn(move || {
            while let Ok(Some(fr)) = echo.recv(Duration::from_secs(10)) {
                let reply =
                    CanFrame::new(CanId::new(fr.id().raw() + 1).unwrap(), fr.data()).unwrap();
                if echo.send(&reply).is_err() {
                    break;
                }
            }
        });
        // An observer that sees every frame and then works a while (wall-clock time):
        // woken with the host by each reply, it is still busy when the host blocks on
        // the pacer, so when it comes back to `recv` it must see the host's node as
        // waiting (its thread is blocked on the pacer) and move time on.
        let mut observer = bus.node();
        let o = std::thread::spawn(move || {
            while let Ok(Some(_)) = observer.recv(Duration::from_secs(10)) {
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        let period = Duration::from_millis(1);
        let mut next = bus.now();
        for _ in 0..50 {
            host.send(&f(0x100, 6)).unwrap();
            let r = host.recv(Duration::from_secs(1)).unwrap().unwrap();
            assert_eq!(r.id().raw(), 0x101);
            next += period;
            pacer.wait_until(next).unwrap();
            assert_eq!(pacer.now(), next);
        }
        // Each period: 230 µs of frames, then the pacer's wait to the period's end.
        assert_eq!(bus.now(), Timestamp::from_millis(50));
        assert_eq!(bus.stats().frames, 100);
        // A deadline in the past returns at once.
        pacer.wait_until(Timestamp::ZERO).unwrap();
        assert_eq!(bus.now(), Timestamp::from_millis(50));
        drop(host);
        drop(pacer);
        t.join().unwrap();
        o.join().unwrap();
    }

    /// Answers 0x100 with 0x101 and, at each wake-up (1 ms apart until 3 ms), sends 0x300.
    struct Echo {
        wakes: Arc<Mutex<Vec<Timestamp>>>,
        next: Option<Timestamp>,
    }

    impl BusDevice for Echo {
        fn on_frame(&mut self, _: Timestamp, frame: &CanFrame, out: &mut Outbox<'_>) {
            out.send(
                &CanFrame::new(CanId::new(frame.id().raw() + 1).unwrap(), frame.data()).unwrap(),
            )
            .unwrap();
        }
        fn next_wake(&self) -> Option<Timestamp> {
            self.next
        }
        fn on_wake(&mut self, now: Timestamp, out: &mut Outbox<'_>) {
            self.wakes.lock().unwrap().push(now);
            self.next = self
                .next
                .map(|t| t + Duration::from_millis(1))
                .filter(|t| *t <= Timestamp::from_millis(3));
            out.send(&f(0x300, 0)).unwrap();
        }
    }

    #[test]
    fn a_device_answers_the_instant_a_frame_ends_and_wakes_on_time() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        let mut host = bus.node();
        let wakes = Arc::new(Mutex::new(Vec::new()));
        let device = bus.device(
            &[CanFilter::new(0x100, 0x7ff)],
            Echo {
                wakes: Arc::clone(&wakes),
                next: Some(Timestamp::from_millis(1)),
            },
        );
        // No thread: the host's wait runs the device. 115 bits out, 115 back, no gap.
        host.send(&f(0x100, 6)).unwrap();
        let r = host
            .recv_timestamped(Duration::from_secs(1))
            .unwrap()
            .unwrap();
        assert_eq!(r.frame.id().raw(), 0x101);
        assert_eq!(r.at, Timestamp::from_micros(230));
        // Woken at 1, 2 and 3 ms, each wake-up's 55-bit frame at once on the bus.
        for k in 1..=3 {
            let r = host
                .recv_timestamped(Duration::from_secs(1))
                .unwrap()
                .unwrap();
            assert_eq!(r.frame.id().raw(), 0x300);
            assert_eq!(r.at, Timestamp::from_micros(1000 * k + 55));
        }
        assert_eq!(
            *wakes.lock().unwrap(),
            [1, 2, 3].map(Timestamp::from_millis).to_vec()
        );
        // Its own frames and frames its filter refuses do not reach it.
        host.send(&f(0x200, 0)).unwrap();
        assert!(host.recv(Duration::from_millis(5)).unwrap().is_none());
        assert_eq!(bus.now(), Timestamp::from_micros(3055 + 5000));
        // Detached: nothing answers.
        assert_eq!(bus.node_count(), 2);
        drop(device);
        host.send(&f(0x100, 6)).unwrap();
        assert!(host.recv(Duration::from_millis(1)).unwrap().is_none());
        assert_eq!(bus.node_count(), 1);
        assert_eq!(bus.stats().frames, 1 + 1 + 3 + 1 + 1);
    }

    #[test]
    fn a_paced_bus_clock_is_the_wall_clock_from_its_start() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
        let AnyClock::Wall(w) = bus.clock() else {
            panic!("a paced bus runs on the wall clock")
        };
        let mut n = bus.node();
        let t0 = n.now();
        n.wait_until(t0 + Duration::from_millis(3)).unwrap();
        assert!(w.now() >= t0 + Duration::from_millis(3));
        assert!(bus.now() >= t0 + Duration::from_millis(3));
    }

    #[test]
    fn measure_reports_frames_bits_and_the_fraction_of_the_bus_limit() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
        let mut a = bus.unclocked_node();
        let mut b = bus.node();
        // Back to back: exactly the bus limit.
        let u = bus
            .measure(10, |_| {
                a.send(&f(0x0e1, 8))?;
                b.recv(Duration::from_secs(1)).map(|_| ())
            })
            .unwrap();
        assert_eq!((u.cycles, u.frames, u.bits), (10, 10, 1350));
        assert_eq!(u.time_per_cycle(), Duration::from_micros(135));
        assert_eq!(u.bus_limited_time_per_cycle(), Duration::from_micros(135));
        assert!((u.fraction_of_bus_limit() - 1.0).abs() < 1e-12);
        assert!((u.cycle_rate() - 1e6 / 135.0).abs() < 1e-6);
        // With 65 µs idle per cycle: 135 / 200 of the limit.
        let u = bus
            .measure(4, |_| {
                a.send(&f(0x0e1, 8))?;
                b.recv(Duration::from_secs(1))?;
                b.recv(Duration::from_micros(65)).map(|_| ())
            })
            .unwrap();
        assert_eq!(u.frames_per_cycle(), 1.0);
        assert_eq!(u.time_per_cycle(), Duration::from_micros(200));
        assert!((u.fraction_of_bus_limit() - 0.675).abs() < 1e-12);
        assert!((u.bus_limited_rate() - 1e6 / 135.0).abs() < 1e-6);
        // Errors stop the run.
        let e = bus.measure(3, |k| if k == 1 { Err(k) } else { Ok(()) });
        assert_eq!(e, Err(1));
    }
}
