//! The host side of the M5 protocol on one bus: requests, reply matching (LIBM5's rule:
//! the ACK identifier of the module and the echoed bytes 0/1, reference §3 \[H\]), time-outs
//! on the bus's [`Clock`], pipelined exchanges with several modules, and the scan.

use std::time::Duration;

use fmc_devices::{CanBus, Clock, Timestamp};

use crate::bus::{AcceptanceFilter, CanFilter};
use crate::codec::{
    ACK_BASE, BroadcastCommand, HostMessage, ModuleId, ModuleMessage, ParamId, ParamValue, Reply,
    Request,
};
use crate::error::PowerCubeError;

/// Default time-out for one reply. LIBM5's SocketCAN backend waits 100 ms (reference
/// §11 \[H\]); real modules answer within a few ms.
pub const DEFAULT_REPLY_TIMEOUT: Duration = Duration::from_millis(100);

/// Time-out of each address during a scan (all 31 requests are sent at once).
pub const SCAN_TIMEOUT: Duration = Duration::from_millis(50);

/// Rounds a checked scan ([`M5Link::scan_checked`]) makes at most by default.
pub const SCAN_ROUNDS: u32 = 4;

/// Frames per second of M5 traffic from other hosts (requests to modules and their
/// replies) up to which a checked scan still counts the bus as quiet: about a quarter of
/// a 1 Mbit/s bus in 8-byte frames — another host polling or streaming, not a flood.
pub const QUIET_M5_RATE: u64 = 2000;

/// Whether identifier `raw` is M5 traffic (reference §2: requests `0x0C0+id` and
/// `0x0E0+id`, replies `0x0A0+id`, state messages `0x060+id`, broadcasts `0x100`).
pub fn is_m5_id(raw: u16) -> bool {
    let in_range = |base: u16| raw > base && raw <= base + 31;
    raw == crate::codec::BROADCAST_ID
        || in_range(crate::codec::ACK_BASE)
        || in_range(crate::codec::GET_BASE)
        || in_range(crate::codec::PUT_BASE)
        || in_range(crate::codec::STATE_BASE)
}

/// How [`M5Link::scan_checked`] decides it has found every module.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanOptions {
    /// How long each round waits for answers (bus time; at least [`SCAN_TIMEOUT`]).
    pub timeout: Duration,
    /// Rounds at most: the first probes every address, later ones the silent ones.
    pub max_rounds: u32,
    /// The number of modules expected, if known: the scan is complete when exactly that
    /// many answer. `None`: complete only after a round on a quiet bus (below).
    pub expect: Option<usize>,
}

impl ScanOptions {
    /// `timeout` per round, [`SCAN_ROUNDS`] rounds, no expected count.
    pub fn new(timeout: Duration) -> ScanOptions {
        ScanOptions {
            timeout,
            max_rounds: SCAN_ROUNDS,
            expect: None,
        }
    }
}

/// Whether a checked scan can vouch for its list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanVerdict {
    /// Every module that answers was found: the expected number answered, or (no number
    /// expected) the last round ran on a quiet bus — no other traffic, no late reply —
    /// and found nothing new.
    Complete,
    /// An expected count was given and a different number of modules answered within
    /// the rounds.
    CountMismatch {
        /// Modules expected.
        expected: usize,
        /// Modules found.
        found: usize,
    },
    /// No count was expected and no round ran on a quiet bus (no foreign frame, M5
    /// traffic of other hosts at most [`QUIET_M5_RATE`], no late answer): replies may
    /// have been lost or delayed past the time-out (a busy or flooded bus).
    Unreliable,
}

/// What [`M5Link::scan_checked`] found and how sure it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanReport {
    /// The modules that answered, with their firmware versions, in address order.
    pub found: Vec<(ModuleId, u16)>,
    /// Rounds made.
    pub rounds: u32,
    /// Frames received during the scan that were not answers to it (other traffic).
    pub other_frames: u64,
    /// Of those, frames that are not M5 traffic at all ([`is_m5_id`]).
    pub foreign_frames: u64,
    /// Answers that came in the second half of their round's time-out.
    pub late_replies: u32,
    /// Rounds after the first that found a module an earlier round had missed.
    pub recovered_rounds: u32,
    /// The verdict.
    pub verdict: ScanVerdict,
}

impl ScanReport {
    /// Whether the list can be trusted ([`ScanVerdict::Complete`]).
    pub fn is_complete(&self) -> bool {
        self.verdict == ScanVerdict::Complete
    }

    /// One line saying why the list cannot be trusted, `None` if it can.
    pub fn problem(&self) -> Option<String> {
        match self.verdict {
            ScanVerdict::Complete => None,
            ScanVerdict::CountMismatch { expected, found } => Some(format!(
                "{found} module(s) answered, {expected} expected ({} round(s), {} frame(s) of other traffic)",
                self.rounds, self.other_frames
            )),
            ScanVerdict::Unreliable => Some(format!(
                "the scan could not make sure it found every module: {} frame(s) of other traffic ({} not PowerCube traffic) and {} late answer(s) in {} round(s), so answers may have been lost (give --expect N, or --id)",
                self.other_frames, self.foreign_frames, self.late_replies, self.rounds
            )),
        }
    }
}

/// The filter that passes every module reply, `0x0A0..=0x0BF`.
pub const ACK_FILTER: CanFilter = CanFilter::new(ACK_BASE, 0x7e0);

/// Installs [`ACK_FILTER`] on a bus that filters (so the host never sees other
/// modules' request traffic, e.g. another host on the bus).
///
/// # Errors
/// The backend's error.
pub fn install_ack_filter<B: AcceptanceFilter>(bus: &mut B) -> Result<(), B::Error> {
    bus.set_filters(&[ACK_FILTER])
}

fn what(req: &Request) -> &'static str {
    match req {
        Request::Simple(_) => "a command",
        Request::Get(_) => "a parameter read",
        Request::Set { .. } => "a parameter write",
        Request::Motion(_) => "a motion command",
    }
}

/// A bus with the M5 request/reply discipline on it. Every time-out and deadline is on
/// the bus's [`Clock`] (bus time on a simulated [`crate::bus::VirtualBus`], so results do
/// not depend on machine load).
#[derive(Debug)]
pub struct M5Link<B> {
    bus: B,
    reply_timeout: Duration,
    stray: u64,
}

impl<B> M5Link<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    /// A link with the [`DEFAULT_REPLY_TIMEOUT`].
    pub fn new(bus: B) -> M5Link<B> {
        M5Link {
            bus,
            reply_timeout: DEFAULT_REPLY_TIMEOUT,
            stray: 0,
        }
    }

    /// Sets the reply time-out.
    pub fn set_reply_timeout(&mut self, t: Duration) {
        self.reply_timeout = t;
    }

    /// The reply time-out.
    pub fn reply_timeout(&self) -> Duration {
        self.reply_timeout
    }

    /// Frames received that answered nothing outstanding (other traffic, late replies).
    pub fn stray(&self) -> u64 {
        self.stray
    }

    /// The bus's time.
    pub fn now(&self) -> Timestamp {
        self.bus.now()
    }

    /// The bus.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// Gives the bus back.
    pub fn into_bus(self) -> B {
        self.bus
    }

    /// Sends one message.
    ///
    /// # Errors
    /// Encoding or bus errors.
    pub fn send(&mut self, msg: HostMessage) -> Result<(), PowerCubeError> {
        let f = msg.encode()?;
        self.bus.send(&f).map_err(PowerCubeError::bus)
    }

    /// Broadcasts a command (no reply).
    ///
    /// # Errors
    /// Bus errors.
    pub fn broadcast(&mut self, command: BroadcastCommand) -> Result<(), PowerCubeError> {
        self.send(HostMessage::Broadcast {
            command,
            padded: false,
        })
    }

    /// Receives until `deadline` (bus time); `None` at the deadline.
    fn recv_until(&mut self, deadline: Timestamp) -> Result<Option<ModuleMessage>, PowerCubeError> {
        loop {
            let now = self.bus.now();
            if now >= deadline {
                return Ok(None);
            }
            match self.bus.recv(deadline - now).map_err(PowerCubeError::bus)? {
                None => return Ok(None),
                Some(f) => match ModuleMessage::decode(&f) {
                    Ok(m) => return Ok(Some(m)),
                    Err(e) => {
                        self.stray += 1;
                        tracing::trace!(error = %e, id = f.id().raw(), "frame skipped");
                    }
                },
            }
        }
    }

    /// Sends `req` to module `id` and waits for its reply.
    ///
    /// # Errors
    /// [`PowerCubeError::Timeout`] naming the module, or bus / encoding errors.
    pub fn request(&mut self, id: ModuleId, req: Request) -> Result<Reply, PowerCubeError> {
        self.send(HostMessage::To(id, req))?;
        let deadline = self.bus.now() + self.reply_timeout;
        loop {
            match self.recv_until(deadline)? {
                Some(ModuleMessage::Reply(m, r)) if m == id && r.answers(&req) => return Ok(r),
                Some(_) => self.stray += 1,
                None => {
                    return Err(PowerCubeError::Timeout {
                        module: id,
                        what: what(&req),
                        after: self.reply_timeout,
                    });
                }
            }
        }
    }

    /// Reads a parameter.
    ///
    /// # Errors
    /// As [`M5Link::request`]; [`PowerCubeError::Access`] for a write-only parameter.
    pub fn get(&mut self, id: ModuleId, p: ParamId) -> Result<ParamValue, PowerCubeError> {
        if !p.access().readable() {
            return Err(PowerCubeError::Access {
                param: p,
                write: false,
            });
        }
        match self.request(id, Request::Get(p))? {
            Reply::Param { value, .. } => Ok(value),
            _ => Err(PowerCubeError::UnexpectedReply {
                module: id,
                detail: "not a parameter reply",
            }),
        }
    }

    /// Reads a float parameter as `f64`.
    ///
    /// # Errors
    /// As [`M5Link::get`].
    pub fn get_f64(&mut self, id: ModuleId, p: ParamId) -> Result<f64, PowerCubeError> {
        Ok(self.get(id, p)?.as_f64())
    }

    /// Writes a parameter (value of the parameter's type).
    ///
    /// # Errors
    /// [`PowerCubeError::Access`] for a read-only parameter, encoding errors for a value
    /// of the wrong type, as [`M5Link::request`] otherwise.
    pub fn set(&mut self, id: ModuleId, p: ParamId, v: ParamValue) -> Result<(), PowerCubeError> {
        if !p.access().writable() {
            return Err(PowerCubeError::Access {
                param: p,
                write: true,
            });
        }
        if let ParamValue::F32(x) = v
            && !x.is_finite()
        {
            return Err(PowerCubeError::InvalidCommand("non-finite parameter value"));
        }
        self.request(id, Request::Set { param: p, value: v })
            .map(|_| ())
    }

    /// Waits `d` on the bus clock, discarding anything received.
    ///
    /// # Errors
    /// Bus errors.
    pub fn sleep(&mut self, d: Duration) -> Result<(), PowerCubeError> {
        let deadline = self.bus.now() + d;
        while self.recv_until(deadline)?.is_some() {
            self.stray += 1;
        }
        Ok(())
    }

    /// Sends one request to each module that has one (`reqs[i]` to `ids[i]`), all at
    /// once, and collects the replies into `replies` until every module answered or the
    /// `deadline` (bus time) passed. Returns the index of the first module without a
    /// reply, if any. Allocation-free.
    ///
    /// # Errors
    /// Bus or encoding errors.
    pub fn exchange(
        &mut self,
        ids: &[ModuleId],
        reqs: &[Option<Request>],
        replies: &mut [Option<Reply>],
        deadline: Timestamp,
    ) -> Result<Option<usize>, PowerCubeError> {
        let mut outstanding = 0usize;
        for (i, r) in reqs.iter().enumerate() {
            replies[i] = None;
            if let Some(req) = r {
                self.send(HostMessage::To(ids[i], *req))?;
                outstanding += 1;
            }
        }
        while outstanding > 0 {
            match self.recv_until(deadline)? {
                Some(ModuleMessage::Reply(m, rep)) => {
                    let slot = ids.iter().position(|x| *x == m);
                    match slot {
                        Some(i)
                            if replies[i].is_none()
                                && reqs[i].as_ref().is_some_and(|q| rep.answers(q)) =>
                        {
                            replies[i] = Some(rep);
                            outstanding -= 1;
                        }
                        _ => self.stray += 1,
                    }
                }
                Some(_) => self.stray += 1,
                None => break,
            }
        }
        Ok((0..ids.len()).find(|&i| reqs[i].is_some() && replies[i].is_none()))
    }

    /// Finds the modules on the bus: sends GET DefVersion (`0x1D`) to every address
    /// 1..=31 at once and collects the answers for `timeout` (reference §9 \[H\]).
    ///
    /// # Errors
    /// Bus errors.
    pub fn scan(&mut self, timeout: Duration) -> Result<Vec<(ModuleId, u16)>, PowerCubeError> {
        let req = Request::Get(ParamId::DefVersion);
        for id in ModuleId::all() {
            self.send(HostMessage::To(id, req))?;
        }
        let deadline = self.bus.now() + timeout;
        let mut found: Vec<(ModuleId, u16)> = Vec::new();
        while let Some(m) = self.recv_until(deadline)? {
            if let ModuleMessage::Reply(
                id,
                Reply::Param {
                    param: ParamId::DefVersion,
                    value: ParamValue::U16(v),
                },
            ) = m
            {
                if !found.iter().any(|(i, _)| *i == id) {
                    found.push((id, v));
                }
                if found.len() == 31 {
                    break;
                }
            } else {
                self.stray += 1;
            }
        }
        found.sort_by_key(|(i, _)| *i);
        tracing::debug!(modules = found.len(), "scan done");
        Ok(found)
    }
}

impl<B> M5Link<B>
where
    B: AcceptanceFilter + Clock,
    B::Error: Send + Sync + 'static,
{
    /// A scan that says whether it can be trusted. It opens the bus's filters for its
    /// duration (to see all traffic) and leaves [`ACK_FILTER`] installed after. Round 1
    /// sends GET DefVersion to every address; each later round re-probes the addresses
    /// that have not answered. It stops when the expected number has answered
    /// (`opts.expect`), or — with no number expected — after a round on a quiet bus (no
    /// frame that is not M5 traffic, M5 traffic of other hosts at most
    /// [`QUIET_M5_RATE`] frames/s, no answer in the second half of the time-out) that
    /// found nothing new; else after `opts.max_rounds`, with a verdict saying why the list
    /// is not to be trusted. On a quiet bus with every module healthy that is one round, as
    /// [`M5Link::scan`].
    ///
    /// # Errors
    /// Bus errors (including the filter calls).
    pub fn scan_checked(&mut self, opts: ScanOptions) -> Result<ScanReport, PowerCubeError> {
        self.bus.set_filters(&[]).map_err(PowerCubeError::bus)?;
        let result = self.scan_rounds(opts);
        let restored = install_ack_filter(&mut self.bus).map_err(PowerCubeError::bus);
        let report = result?;
        restored?;
        tracing::debug!(?report, "checked scan done");
        Ok(report)
    }

    fn scan_rounds(&mut self, opts: ScanOptions) -> Result<ScanReport, PowerCubeError> {
        let timeout = opts.timeout.max(SCAN_TIMEOUT);
        let req = Request::Get(ParamId::DefVersion);
        // Whatever was queued before the scan is not part of it.
        while self
            .bus
            .recv(Duration::ZERO)
            .map_err(PowerCubeError::bus)?
            .is_some()
        {}
        let mut found: Vec<(ModuleId, u16)> = Vec::new();
        let mut report = ScanReport {
            found: Vec::new(),
            rounds: 0,
            other_frames: 0,
            foreign_frames: 0,
            late_replies: 0,
            recovered_rounds: 0,
            verdict: ScanVerdict::Unreliable,
        };
        let enough = |n: usize| opts.expect.is_some_and(|e| n >= e);
        while report.rounds < opts.max_rounds.max(1) && found.len() < 31 && !enough(found.len()) {
            report.rounds += 1;
            let before = found.len();
            for id in ModuleId::all() {
                if !found.iter().any(|(i, _)| *i == id) {
                    self.send(HostMessage::To(id, req))?;
                }
            }
            let start = self.bus.now();
            let deadline = start + timeout;
            let (mut other, mut foreign, mut late) = (0u64, 0u64, 0u32);
            loop {
                let now = self.bus.now();
                // The whole round is waited out even with `expect` reached: a module
                // beyond the expected number must get its chance to answer.
                if now >= deadline || found.len() == 31 {
                    break;
                }
                let Some(f) = self.bus.recv(deadline - now).map_err(PowerCubeError::bus)? else {
                    break;
                };
                match ModuleMessage::decode(&f) {
                    Ok(ModuleMessage::Reply(
                        id,
                        Reply::Param {
                            param: ParamId::DefVersion,
                            value: ParamValue::U16(v),
                        },
                    )) => {
                        if !found.iter().any(|(i, _)| *i == id) {
                            found.push((id, v));
                            if self.bus.now().saturating_duration_since(start) > timeout / 2 {
                                late += 1;
                            }
                        }
                    }
                    _ => {
                        other += 1;
                        if !is_m5_id(f.id().raw()) {
                            foreign += 1;
                        }
                    }
                }
            }
            report.other_frames += other;
            report.foreign_frames += foreign;
            report.late_replies += late;
            let new = found.len() > before;
            if new && report.rounds > 1 {
                report.recovered_rounds += 1;
            }
            // M5 traffic of other hosts up to QUIET_M5_RATE over the round is sharing,
            // not interference; anything else, or an answer that came late, is not quiet.
            let round_ms = self
                .bus
                .now()
                .saturating_duration_since(start)
                .as_millis()
                .max(1);
            let m5_rate = u128::from(other - foreign) * 1000 / round_ms;
            let quiet = foreign == 0 && late == 0 && m5_rate <= u128::from(QUIET_M5_RATE);
            if opts.expect.is_none() && quiet && (report.rounds == 1 || !new) {
                report.verdict = ScanVerdict::Complete;
                break;
            }
        }
        found.sort_by_key(|(i, _)| *i);
        if let Some(expected) = opts.expect {
            report.verdict = if found.len() == expected {
                ScanVerdict::Complete
            } else {
                ScanVerdict::CountMismatch {
                    expected,
                    found: found.len(),
                }
            };
        }
        report.found = found;
        Ok(report)
    }
}
