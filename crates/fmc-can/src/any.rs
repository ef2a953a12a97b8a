//! [`AnyBus`]: every backend behind one type, for drivers whose bus is chosen at run time
//! (a `--bus` flag, a cell file).

use std::time::Duration;

use fmc_devices::{CanBus, CanFrame, Clock, Error, ErrorKind, ErrorType, Pacer, Timestamp};
use thiserror::Error;

#[cfg(all(target_os = "linux", feature = "socketcan"))]
use crate::socketcan::{SocketCanBus, SocketCanError};
use crate::socketcand::{SocketcandClient, SocketcandError};
use crate::virtual_bus::{VirtualBus, VirtualBusError, VirtualNode};
use crate::{AcceptanceFilter, CanFilter, Timestamped};

/// The error of an [`AnyBus`]: the backend's own error, whose kind it keeps.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AnyBusError {
    /// SocketCAN.
    #[cfg(all(target_os = "linux", feature = "socketcan"))]
    #[error(transparent)]
    SocketCan(#[from] SocketCanError),
    /// socketcand.
    #[error(transparent)]
    Socketcand(#[from] SocketcandError),
    /// The virtual bus.
    #[error(transparent)]
    Virtual(#[from] VirtualBusError),
}

impl Error for AnyBusError {
    fn kind(&self) -> ErrorKind {
        match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            AnyBusError::SocketCan(e) => e.kind(),
            AnyBusError::Socketcand(e) => e.kind(),
            AnyBusError::Virtual(e) => e.kind(),
        }
    }
}

/// Any of the backends, so one driver type serves every bus a
/// [`BusSpec`](crate::BusSpec) names. A [`CanBus`], [`Clock`], [`AcceptanceFilter`] and
/// [`Pacer`] whatever is inside.
#[derive(Debug)]
#[non_exhaustive]
pub enum AnyBus {
    /// SocketCAN (Linux, feature `socketcan`).
    #[cfg(all(target_os = "linux", feature = "socketcan"))]
    SocketCan(SocketCanBus),
    /// A socketcand client.
    Socketcand(SocketcandClient),
    /// A node on an in-process virtual bus.
    Virtual(VirtualNode),
    /// Any of these with every frame sent and received logged in candump `-L` format
    /// ([`AnyBus::logged`]).
    Logged(Box<LoggedBus>),
}

/// A bus whose frames are logged ([`AnyBus::Logged`]).
#[derive(Debug)]
pub struct LoggedBus {
    inner: AnyBus,
    log: crate::candump::CanLog,
}

impl LoggedBus {
    fn note(&mut self, f: &CanFrame) {
        if let Err(e) = self.log.log(f) {
            tracing::warn!(error = %e, "CAN log write failed; the frame was not logged");
        }
    }

    /// Frames logged so far.
    pub fn frames(&self) -> u64 {
        self.log.frames()
    }
}

impl AnyBus {
    /// This bus with every frame it sends and receives logged to `path` in candump `-L`
    /// format, the lines naming `iface` ([`crate::candump`]).
    ///
    /// # Errors
    /// The log file cannot be created.
    pub fn logged(self, path: &std::path::Path, iface: &str) -> std::io::Result<AnyBus> {
        Ok(AnyBus::Logged(Box::new(LoggedBus {
            inner: self,
            log: crate::candump::CanLog::create(path, iface)?,
        })))
    }

    /// The virtual bus this endpoint is on, if it is a virtual-bus node (to attach
    /// simulated devices, read statistics or share its clock).
    pub fn virtual_bus(&self) -> Option<VirtualBus> {
        match self {
            AnyBus::Virtual(n) => Some(n.bus()),
            AnyBus::Logged(l) => l.inner.virtual_bus(),
            _ => None,
        }
    }

    /// The next frame with the bus's time of reception (for SocketCAN, the time it was
    /// read), or `None` after `timeout`.
    ///
    /// # Errors
    /// The backend's error.
    pub fn recv_timestamped(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<Timestamped>, AnyBusError> {
        Ok(match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            AnyBus::SocketCan(b) => b
                .recv(timeout)?
                .map(|frame| Timestamped { frame, at: b.now() }),
            AnyBus::Socketcand(b) => b.recv_timestamped(timeout)?,
            AnyBus::Virtual(b) => b.recv_timestamped(timeout)?,
            AnyBus::Logged(l) => {
                let r = l.inner.recv_timestamped(timeout)?;
                if let Some(t) = &r {
                    l.note(&t.frame);
                }
                r
            }
        })
    }
}

impl From<VirtualNode> for AnyBus {
    fn from(n: VirtualNode) -> Self {
        AnyBus::Virtual(n)
    }
}

impl From<SocketcandClient> for AnyBus {
    fn from(c: SocketcandClient) -> Self {
        AnyBus::Socketcand(c)
    }
}

#[cfg(all(target_os = "linux", feature = "socketcan"))]
impl From<SocketCanBus> for AnyBus {
    fn from(b: SocketCanBus) -> Self {
        AnyBus::SocketCan(b)
    }
}

impl ErrorType for AnyBus {
    type Error = AnyBusError;
}

impl CanBus for AnyBus {
    fn send(&mut self, f: &CanFrame) -> Result<(), AnyBusError> {
        match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            AnyBus::SocketCan(b) => Ok(b.send(f)?),
            AnyBus::Socketcand(b) => Ok(b.send(f)?),
            AnyBus::Virtual(b) => Ok(b.send(f)?),
            AnyBus::Logged(l) => {
                l.inner.send(f)?;
                l.note(f);
                Ok(())
            }
        }
    }

    fn recv(&mut self, t: Duration) -> Result<Option<CanFrame>, AnyBusError> {
        match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            AnyBus::SocketCan(b) => Ok(b.recv(t)?),
            AnyBus::Socketcand(b) => Ok(b.recv(t)?),
            AnyBus::Virtual(b) => Ok(b.recv(t)?),
            AnyBus::Logged(l) => {
                let r = l.inner.recv(t)?;
                if let Some(f) = &r {
                    l.note(f);
                }
                Ok(r)
            }
        }
    }
}

impl AcceptanceFilter for AnyBus {
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<(), AnyBusError> {
        match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            AnyBus::SocketCan(b) => Ok(b.set_filters(filters)?),
            AnyBus::Socketcand(b) => Ok(b.set_filters(filters)?),
            AnyBus::Virtual(b) => Ok(b.set_filters(filters)?),
            AnyBus::Logged(l) => l.inner.set_filters(filters),
        }
    }
}

impl Clock for AnyBus {
    fn now(&self) -> Timestamp {
        match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            AnyBus::SocketCan(b) => b.now(),
            AnyBus::Socketcand(b) => b.now(),
            AnyBus::Virtual(b) => b.now(),
            AnyBus::Logged(l) => l.inner.now(),
        }
    }
}

impl Pacer for AnyBus {
    /// Receives until the bus's clock reaches `deadline`, dropping the frames received
    /// meanwhile ([`VirtualNode`]'s [`Pacer`] on a virtual bus, so simulated time moves).
    ///
    /// # Errors
    /// The backend's error.
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), AnyBusError> {
        if let AnyBus::Virtual(n) = self {
            return Ok(n.wait_until(deadline)?);
        }
        // A logged virtual node paces on simulated time as the node does (the frames it
        // drops meanwhile are not logged).
        if let AnyBus::Logged(l) = self
            && matches!(l.inner, AnyBus::Virtual(_))
        {
            return l.inner.wait_until(deadline);
        }
        loop {
            let now = self.now();
            if now >= deadline {
                return Ok(());
            }
            let _ = self.recv(deadline - now)?;
        }
    }
}
