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
