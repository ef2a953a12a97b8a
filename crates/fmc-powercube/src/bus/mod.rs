//! CAN bus backends for the PowerCube drivers and simulators, all implementing
//! [`fmc_devices::CanBus`] (send a frame; receive with a timeout) plus this crate's
//! [`AcceptanceFilter`] (optional identifier filters) and [`BusClock`] (the bus's time,
//! which the drivers use for every deadline so they run unchanged on simulated time):
//!
//! * [`virtual_bus`] — the in-process [`VirtualBus`] with a bit-timing model
//!   (125k–1M, standard-frame bit length with worst-case stuffing), any number of nodes,
//!   arbitration by identifier and bus-load statistics, in simulated or paced time.
//! * [`socketcand`] — the socketcand text protocol: a pure parser/formatter, a
//!   [`SocketcandClient`] (a bus on another machine, or a simulator, over TCP) and a
//!   [`SocketcandServer`] that serves a virtual bus to third-party CAN tools.
//! * `socketcan` — Linux SocketCAN through the `socketcan` crate (feature `socketcan`,
//!   on by default; Linux only).

use std::time::Duration;

use fmc_devices::{CanBus, CanFrame};

#[cfg(all(target_os = "linux", feature = "socketcan"))]
pub mod socketcan;
pub mod socketcand;
pub mod timing;
pub mod virtual_bus;

#[cfg(all(target_os = "linux", feature = "socketcan"))]
pub use socketcan::{SocketCanBus, SocketCanError};
pub use socketcand::{SocketcandClient, SocketcandError, SocketcandServer};
pub use timing::{BitRate, frame_bits, frame_time};
pub use virtual_bus::{BusStats, ClockMode, VirtualBus, VirtualBusError, VirtualNode};

/// An identifier acceptance filter: a frame with identifier `id` passes when
/// `id & mask == self.id & mask` (the SocketCAN `can_filter` rule, standard IDs only).
///
/// ```
/// use fmc_powercube::bus::CanFilter;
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

/// The time of a bus: monotonic, from an arbitrary origin. The drivers take every
/// deadline from it, so they work the same on a real bus (wall clock) and on a
/// [`VirtualBus`] in simulated time.
pub trait BusClock {
    /// Time since the bus's origin.
    fn now(&self) -> Duration;
}

impl<T: BusClock + ?Sized> BusClock for &mut T {
    fn now(&self) -> Duration {
        T::now(self)
    }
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
    /// When it was received (end of frame), on the bus's clock.
    pub at: Duration,
}
