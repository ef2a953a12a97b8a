//! Linux SocketCAN through the `socketcan` crate (feature `socketcan`, on by default on
//! Linux). The bit rate is set on the interface, outside this crate:
//! `ip link set can0 type can bitrate 1000000 && ip link set can0 up` (see
//! `docs/devices/powercube.md`). Filters go to the kernel (`CAN_RAW_FILTER`).

use std::io;
use std::time::{Duration, Instant};

use fmc_devices::{
    CanBus, CanFrame, CanId, Clock, Error, ErrorKind, ErrorType, Timestamp, WallClock,
};
use socketcan::{EmbeddedFrame, Socket, SocketOptions, StandardId};
use thiserror::Error;

use crate::{AcceptanceFilter, CanFilter};

/// A SocketCAN error.
#[derive(Debug, Error)]
#[error("SocketCAN {context}: {source}")]
pub struct SocketCanError {
    /// What was being done.
    pub context: &'static str,
    /// The OS error.
    #[source]
    pub source: io::Error,
}

impl Error for SocketCanError {
    fn kind(&self) -> ErrorKind {
        match self.source.kind() {
            io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock => ErrorKind::Timeout,
            io::ErrorKind::NotFound | io::ErrorKind::InvalidInput => ErrorKind::Configuration,
            _ => ErrorKind::Disconnected,
        }
    }
}

fn err(context: &'static str) -> impl FnOnce(io::Error) -> SocketCanError {
    move |source| SocketCanError { context, source }
}

/// A raw CAN socket on one interface (`can0`, `vcan0`).
///
/// Extended, remote and error frames are skipped on receive (the project's devices use
/// standard data frames; PowerCube: `shared/protocols/powercube-can.md` §1 \[H\]). Its
/// [`Clock`] is the host's monotonic clock from the moment the socket was opened.
#[derive(Debug)]
pub struct SocketCanBus {
    socket: socketcan::CanSocket,
    clock: WallClock,
    skipped: u64,
}

impl SocketCanBus {
    /// Opens interface `ifname`.
    ///
    /// # Errors
    /// [`SocketCanError`] if the interface does not exist or cannot be opened.
    pub fn open(ifname: &str) -> Result<SocketCanBus, SocketCanError> {
        let socket = socketcan::CanSocket::open(ifname).map_err(err("open"))?;
        Ok(SocketCanBus {
            socket,
            clock: WallClock::new(),
            skipped: 0,
        })
    }

    /// The bus's clock (the wall clock from when the socket was opened).
    pub fn clock(&self) -> WallClock {
        self.clock
    }

    /// Frames skipped on receive (not standard data frames).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

impl ErrorType for SocketCanBus {
    type Error = SocketCanError;
}

impl CanBus for SocketCanBus {
    fn send(&mut self, frame: &CanFrame) -> Result<(), SocketCanError> {
        let id = StandardId::new(frame.id().raw()).ok_or_else(|| SocketCanError {
            context: "send",
            source: io::Error::new(io::ErrorKind::InvalidInput, "identifier out of range"),
        })?;
        let f = socketcan::CanFrame::new(id, frame.data()).ok_or_else(|| SocketCanError {
            context: "send",
            source: io::Error::new(io::ErrorKind::InvalidInput, "frame too long"),
        })?;
        self.socket.write_frame(&f).map_err(err("write"))
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, SocketCanError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.socket.read_frame_timeout(left) {
                Ok(socketcan::CanFrame::Data(d)) if !d.is_extended() => {
                    if let socketcan::Id::Standard(sid) = d.id()
                        && let Ok(id) = CanId::new(sid.as_raw())
                        && let Ok(f) = CanFrame::new(id, d.data())
                    {
                        return Ok(Some(f));
                    }
                    self.skipped += 1;
                }
                Ok(_) => self.skipped += 1,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(err("read")(e)),
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
        }
    }
}

impl AcceptanceFilter for SocketCanBus {
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<(), SocketCanError> {
        if filters.is_empty() {
            return self
                .socket
                .set_filter_accept_all()
                .map_err(err("set filters"));
        }
        let fs: Vec<socketcan::CanFilter> = filters
            .iter()
            .map(|f| socketcan::CanFilter::new(u32::from(f.id), u32::from(f.mask)))
            .collect();
        self.socket.set_filters(&fs).map_err(err("set filters"))
    }
}

impl Clock for SocketCanBus {
    fn now(&self) -> Timestamp {
        self.clock.now()
    }
}
