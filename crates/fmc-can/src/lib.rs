//! CAN bus backends for fmc's CAN device drivers (the PowerCube M5 driver today; a
//! CANopen or Schunk SMP driver later shares them). Every endpoint is a
//! [`fmc_devices::CanBus`] (send a frame; receive with a timeout), a
//! [`fmc_devices::Clock`] (the bus's time, which drivers take every deadline from, so they
//! run unchanged on simulated time) and an [`AcceptanceFilter`] (identifier filters):
//!
//! * [`virtual_bus`] — the in-process [`VirtualBus`] with a bit-timing model
//!   (125k–1M, standard-frame bit length with worst-case stuffing), any number of nodes,
//!   arbitration by identifier and bus-load statistics, in simulated time (kept in a
//!   [`fmc_devices::SimClock`] that the rest of a simulated cell can share) or paced
//!   (wall-clock) time. Its nodes are also [`fmc_devices::Pacer`]s, so a control loop
//!   can be paced by a simulated bus.
//! * [`socketcand`] — the socketcand text protocol: a pure parser/formatter, a
//!   [`SocketcandClient`] (a bus on another machine, or a simulator, over TCP) and a
//!   [`SocketcandServer`] that serves a virtual bus to third-party CAN tools.
//! * `socketcan` — Linux SocketCAN through the `socketcan` crate (feature `socketcan`,
//!   on by default; Linux only).
//! * [`timing`] — CAN 2.0A frame lengths with worst-case stuffing, bit rates and the
//!   bus-limited rate of a cycle of frames.
//! * [`BusSpec`] — the text form of a bus (`socketcan:can0`,
//!   `socketcand:HOST:PORT/can0`, `virtual`, `sim[:N]`) and [`BusSpec::open`], which gives
//!   an [`AnyBus`]: one type for every backend, chosen at run time.
//!
//! What a build compiles: everything here is small and pure std (plus `serde` derives,
//! `socket2` for the socketcand server's TCP keepalive and, with the `socketcan` feature on
//! Linux, the `socketcan` crate). The virtual bus and
//! the socketcand server are in every build — a hardware build uses the virtual bus for
//! nothing but costs only their code; no device simulator lives in this crate (those
//! are in the device crates, behind their `sim` features).
//!
//! ```
//! use std::time::Duration;
//! use fmc_can::{BitRate, VirtualBus};
//! use fmc_devices::{CanBus, CanFrame, CanId, Clock, SimClock, Timestamp};
//!
//! // A simulated 1 Mbit/s bus keeping its time in a clock the rest of a cell can read.
//! let clock = SimClock::new();
//! let bus = VirtualBus::simulated(BitRate::M1, clock.clone());
//! let mut a = bus.unclocked_node();
//! let mut b = bus.node();
//! a.send(&CanFrame::new(CanId::new(0x123)?, &[1, 2, 3, 4, 5, 6, 7, 8])?)?;
//! assert!(b.recv(Duration::from_millis(1))?.is_some());
//! // An 8-byte frame is 135 bits worst case: 135 µs at 1 Mbit/s, on the shared clock.
//! assert_eq!(clock.now(), Timestamp::from_micros(135));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

use fmc_devices::{CanBus, CanFrame, Timestamp};

mod any;
pub mod candump;
#[cfg(all(target_os = "linux", feature = "socketcan"))]
pub mod socketcan;
pub mod socketcand;
mod spec;
pub mod timing;
pub mod virtual_bus;

pub use any::{AnyBus, AnyBusError, LoggedBus};
pub use candump::CanLog;
#[cfg(all(target_os = "linux", feature = "socketcan"))]
pub use socketcan::{SocketCanBus, SocketCanError};
pub use socketcand::{
    DEFAULT_MAX_SESSIONS, ServerLimits, SocketcandClient, SocketcandError, SocketcandServer,
};
pub use spec::{BusSpec, BusSpecError, OpenError, SOCKETCAND_CONNECT_TIMEOUT};
pub use timing::{BitRate, frame_bits, frame_time};
pub use virtual_bus::{
    BusDevice, BusStats, ClockMode, CycleUsage, DeviceHandle, NodeCloser, Outbox, VirtualBus,
    VirtualBusError, VirtualNode,
};

/// An identifier acceptance filter: a frame with identifier `id` passes when
/// `id & mask == self.id & mask` (the SocketCAN `can_filter` rule, standard IDs only).
///
/// ```
/// use fmc_can::CanFilter;
/// // Replies of every PowerCube module: 0x0A0..=0x0BF.
/// let acks = CanFilter::new(0x0a0, 0x7e0);
/// assert!(acks.matches(0x0a3) && acks.matches(0x0bf));
/// assert!(!acks.matches(0x0e3));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFilter {
    /// Identifier bits to compare.
    pub id: u16,
    /// Which bits to compare (`0x7ff`: exact identifier).
    pub mask: u16,
}

impl CanFilter {
    /// A filter no 11-bit identifier passes (a node that only sends).
    pub const NONE: CanFilter = CanFilter {
        id: 0x800,
        mask: 0x800,
    };

    /// A filter on `id` under `mask` (both cut to 11 bits).
    pub const fn new(id: u16, mask: u16) -> CanFilter {
        CanFilter {
            id: id & 0x7ff,
            mask: mask & 0x7ff,
        }
    }

    /// Exactly one identifier.
    pub const fn exact(id: u16) -> CanFilter {
        CanFilter::new(id, 0x7ff)
    }

    /// Whether identifier `id` passes.
    pub const fn matches(&self, id: u16) -> bool {
        id & self.mask == self.id & self.mask
    }

    /// Whether `id` passes a filter list (an empty list accepts everything).
    pub fn any_matches(filters: &[CanFilter], id: u16) -> bool {
        filters.is_empty() || filters.iter().any(|f| f.matches(id))
    }
}

/// A bus endpoint that can filter received frames by identifier (in the kernel for
/// SocketCAN, in the bus for the virtual bus, in the client for socketcand).
///
/// This is a capability trait of this crate; it belongs next to
/// [`fmc_devices::CanBus`] once that crate takes it.
pub trait AcceptanceFilter: CanBus {
    /// Replaces the filters; an empty slice accepts every frame.
    ///
    /// # Errors
    /// The backend's error (e.g. the socket option failed).
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<(), Self::Error>;
}

impl<T: AcceptanceFilter + ?Sized> AcceptanceFilter for &mut T {
    fn set_filters(&mut self, filters: &[CanFilter]) -> Result<(), Self::Error> {
        T::set_filters(self, filters)
    }
}

/// A received frame with the bus's time of reception.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timestamped {
    /// The frame.
    pub frame: CanFrame,
    /// When it was received (end of frame), on the bus's [`fmc_devices::Clock`].
    pub at: Timestamp,
}
