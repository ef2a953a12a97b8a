//! The one time model of fmc (DESIGN.md "Time"): a [`Timestamp`] type, the [`Clock`]
//! that gives it, and the [`Pacer`] that waits on it.
//!
//! Every sample, every staleness check, every bus deadline and every loop schedule is a
//! [`Timestamp`] on a [`Clock`]. Two clocks exist:
//!
//! * [`WallClock`] — the host's monotonic clock (`std::time::Instant`) from an origin.
//!   Hardware runs on it.
//! * [`SimClock`] — simulated time, a shared counter of nanoseconds that only moves when
//!   the simulation moves it. Every simulated device of a cell (the virtual CAN bus, the
//!   Net F/T simulator's record stream, the plant, the control loop) reads the same
//!   `SimClock`, so a whole simulated cell — wire protocols included — runs as fast as the
//!   CPU allows and gives the same result on a loaded machine.
//!
//! [`AnyClock`] holds either, for drivers and pipelines whose clock is chosen at run time
//! (a cell file says `sim` or hardware). Cloning a clock is cheap and every clone reads
//! the same time.
//!
//! ```
//! use std::time::Duration;
//! use fmc_devices::{AnyClock, Clock, Pacer, SimClock, Timestamp};
//!
//! let sim = SimClock::new();
//! let clock = AnyClock::from(sim.clone()); // a driver's view of the same time
//! assert_eq!(clock.now(), Timestamp::ZERO);
//! let mut pacer = sim.clone();
//! pacer.wait_until(Timestamp::from_millis(5))?; // simulated: time jumps, nobody sleeps
//! assert_eq!(clock.now().as_duration(), Duration::from_millis(5));
//! # Ok::<(), fmc_devices::ErrorKind>(())
//! ```

use core::fmt;
use core::ops::{Add, AddAssign, Sub};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use crate::error::{ErrorKind, ErrorType};

/// A point in time: nanoseconds since the origin of the [`Clock`] that gave it.
///
/// Timestamps of different clocks are not comparable; a cell gives all of its devices one
/// clock. `u64` nanoseconds cover 584 years, so arithmetic saturates rather than wraps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp(u64);

impl Timestamp {
    /// The clock's origin.
    pub const ZERO: Timestamp = Timestamp(0);
    /// The latest representable time.
    pub const MAX: Timestamp = Timestamp(u64::MAX);

    /// `ns` nanoseconds after the origin.
    pub const fn from_nanos(ns: u64) -> Timestamp {
        Timestamp(ns)
    }

    /// `us` microseconds after the origin (saturating).
    pub const fn from_micros(us: u64) -> Timestamp {
        Timestamp(us.saturating_mul(1_000))
    }

    /// `ms` milliseconds after the origin (saturating).
    pub const fn from_millis(ms: u64) -> Timestamp {
        Timestamp(ms.saturating_mul(1_000_000))
    }

    /// `d` after the origin (saturating at [`Timestamp::MAX`]).
    pub fn from_duration(d: Duration) -> Timestamp {
        Timestamp(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
    }

    /// `s` seconds after the origin, or `None` if `s` is negative, NaN or too large.
    pub fn from_secs_f64(s: f64) -> Option<Timestamp> {
        let ns = s * 1e9;
        (ns.is_finite() && ns >= 0.0 && ns < u64::MAX as f64).then(|| Timestamp(ns.round() as u64))
    }

    /// Nanoseconds since the origin.
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// Time since the origin.
    pub const fn as_duration(self) -> Duration {
        Duration::from_nanos(self.0)
    }

    /// Seconds since the origin.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// Time from `earlier` to `self`, zero if `earlier` is later.
    pub fn saturating_duration_since(self, earlier: Timestamp) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    /// `self + d`, saturating at [`Timestamp::MAX`].
    #[must_use]
    pub fn saturating_add(self, d: Duration) -> Timestamp {
        self.0
            .checked_add(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
            .map_or(Timestamp::MAX, Timestamp)
    }

    /// `self − d`, saturating at [`Timestamp::ZERO`].
    #[must_use]
    pub fn saturating_sub(self, d: Duration) -> Timestamp {
        Timestamp(
            self.0
                .saturating_sub(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)),
        )
    }
}

impl Add<Duration> for Timestamp {
    type Output = Timestamp;
    /// Saturating.
    fn add(self, d: Duration) -> Timestamp {
        self.saturating_add(d)
    }
}

impl AddAssign<Duration> for Timestamp {
    fn add_assign(&mut self, d: Duration) {
        *self = self.saturating_add(d);
    }
}

impl Sub<Duration> for Timestamp {
    type Output = Timestamp;
    /// Saturating.
    fn sub(self, d: Duration) -> Timestamp {
        self.saturating_sub(d)
    }
}

impl Sub<Timestamp> for Timestamp {
    type Output = Duration;
    /// Saturating: zero if `rhs` is later.
    fn sub(self, rhs: Timestamp) -> Duration {
        self.saturating_duration_since(rhs)
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.6} s", self.as_secs_f64())
    }
}

/// A source of [`Timestamp`]s: monotonic, from an origin of its own.
pub trait Clock {
    /// The time now.
    fn now(&self) -> Timestamp;
}

/// A clock that can wait: the loop runner's schedule (wall-clock sleep on hardware; on a
/// simulated cell, advancing the simulation to the deadline).
pub trait Pacer: Clock + ErrorType {
    /// Returns once [`Clock::now`] has reached `deadline` (at once if it already has).
    ///
    /// # Errors
    /// Whatever stops time from advancing: a simulated plant that fails, a simulated bus
    /// that was closed.
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), Self::Error>;
}

impl<T: Clock + ?Sized> Clock for &T {
    fn now(&self) -> Timestamp {
        T::now(self)
    }
}

impl<T: Clock + ?Sized> Clock for &mut T {
    fn now(&self) -> Timestamp {
        T::now(self)
    }
}

impl<T: Clock + ?Sized> Clock for Arc<T> {
    fn now(&self) -> Timestamp {
        T::now(self)
    }
}

impl<T: Clock + ?Sized> Clock for Box<T> {
    fn now(&self) -> Timestamp {
        T::now(self)
    }
}

impl<T: Pacer + ?Sized> Pacer for &mut T {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), Self::Error> {
        T::wait_until(self, deadline)
    }
}

impl<T: Pacer + ?Sized> Pacer for Box<T> {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), Self::Error> {
        T::wait_until(self, deadline)
    }
}

/// The host's monotonic clock, from an origin (`Copy`; copies share the origin).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WallClock {
    origin: Instant,
}

impl WallClock {
    /// A clock whose origin is now.
    pub fn new() -> WallClock {
        WallClock {
            origin: Instant::now(),
        }
    }

    /// A clock with the given origin.
    pub fn with_origin(origin: Instant) -> WallClock {
        WallClock { origin }
    }

    /// The origin.
    pub fn origin(&self) -> Instant {
        self.origin
    }

    /// The [`Instant`] of a timestamp of this clock (for OS timeouts).
    pub fn instant_of(&self, t: Timestamp) -> Instant {
        self.origin + t.as_duration()
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Timestamp {
        Timestamp::from_duration(self.origin.elapsed())
    }
}

impl ErrorType for WallClock {
    type Error = ErrorKind;
}

impl Pacer for WallClock {
    /// Sleeps the thread until the deadline (never returns early; the OS may wake it
    /// late, which the loop runner measures as jitter).
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), ErrorKind> {
        loop {
            let now = self.now();
            if now >= deadline {
                return Ok(());
            }
            std::thread::sleep(deadline - now);
        }
    }
}

/// Simulated time shared by every part of a simulated cell: a counter of nanoseconds that
/// moves only forward and only when the simulation moves it ([`SimClock::advance_to`]).
/// Clones share the counter.
///
/// As a [`Pacer`] it is the clock of a lock-step simulation driven by one thread:
/// `wait_until` moves time to the deadline at once. Simulations with their own event
/// scheduling (the virtual CAN bus) move it themselves and pace through their own
/// [`Pacer`].
#[derive(Debug, Clone, Default)]
pub struct SimClock {
    ns: Arc<AtomicU64>,
}

impl SimClock {
    /// A clock at [`Timestamp::ZERO`].
    pub fn new() -> SimClock {
        SimClock::default()
    }

    /// Moves time forward to `t` (no effect if time is already at or past `t`); returns
    /// the time now.
    pub fn advance_to(&self, t: Timestamp) -> Timestamp {
        let prev = self.ns.fetch_max(t.as_nanos(), Ordering::AcqRel);
        Timestamp(prev.max(t.as_nanos()))
    }

    /// Moves time forward by `d`; returns the time now.
    pub fn advance_by(&self, d: Duration) -> Timestamp {
        let d = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        let prev = self
            .ns
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |x| {
                Some(x.saturating_add(d))
            })
            .unwrap_or_else(|x| x);
        Timestamp(prev.saturating_add(d))
    }

    /// Whether `other` is a handle on the same counter.
    pub fn same_as(&self, other: &SimClock) -> bool {
        Arc::ptr_eq(&self.ns, &other.ns)
    }
}

impl Clock for SimClock {
    fn now(&self) -> Timestamp {
        Timestamp(self.ns.load(Ordering::Acquire))
    }
}

impl ErrorType for SimClock {
    type Error = ErrorKind;
}

impl Pacer for SimClock {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), ErrorKind> {
        self.advance_to(deadline);
        Ok(())
    }
}

/// Either clock, chosen at run time (a driver's or a pipeline's clock). Cheap to clone;
/// clones read the same time.
#[derive(Debug, Clone)]
pub enum AnyClock {
    /// The host's monotonic clock.
    Wall(WallClock),
    /// Simulated time.
    Sim(SimClock),
}

impl AnyClock {
    /// A wall clock whose origin is now.
    pub fn wall() -> AnyClock {
        AnyClock::Wall(WallClock::new())
    }

    /// Whether this is simulated time.
    pub fn is_simulated(&self) -> bool {
        matches!(self, AnyClock::Sim(_))
    }
}

impl Default for AnyClock {
    /// [`AnyClock::wall`].
    fn default() -> Self {
        AnyClock::wall()
    }
}

impl From<WallClock> for AnyClock {
    fn from(c: WallClock) -> Self {
        AnyClock::Wall(c)
    }
}

impl From<SimClock> for AnyClock {
    fn from(c: SimClock) -> Self {
        AnyClock::Sim(c)
    }
}

impl Clock for AnyClock {
    fn now(&self) -> Timestamp {
        match self {
            AnyClock::Wall(c) => c.now(),
            AnyClock::Sim(c) => c.now(),
        }
    }
}

impl ErrorType for AnyClock {
    type Error = ErrorKind;
}

impl Pacer for AnyClock {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), ErrorKind> {
        match self {
            AnyClock::Wall(c) => c.wait_until(deadline),
            AnyClock::Sim(c) => c.wait_until(deadline),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_saturate_and_convert() {
        let t = Timestamp::from_millis(1500);
        assert_eq!(t.as_secs_f64(), 1.5);
        assert_eq!(t - Timestamp::from_millis(500), Duration::from_secs(1));
        assert_eq!(Timestamp::from_millis(1) - t, Duration::ZERO);
        assert_eq!(Timestamp::MAX + Duration::from_secs(1), Timestamp::MAX);
        assert_eq!(Timestamp::ZERO - Duration::from_secs(1), Timestamp::ZERO);
        assert_eq!(
            Timestamp::from_secs_f64(0.25),
            Some(Timestamp::from_millis(250))
        );
        assert_eq!(Timestamp::from_secs_f64(-1.0), None);
        assert_eq!(Timestamp::from_secs_f64(f64::NAN), None);
        assert_eq!(Timestamp::from_secs_f64(1e300), None);
        assert_eq!(t.to_string(), "1.500000 s");
    }

    #[test]
    fn sim_clock_is_shared_and_monotonic() {
        let a = SimClock::new();
        let b = a.clone();
        assert!(a.same_as(&b));
        assert_eq!(
            b.advance_to(Timestamp::from_millis(3)),
            Timestamp::from_millis(3)
        );
        assert_eq!(a.now(), Timestamp::from_millis(3));
        // Never backwards.
        assert_eq!(
            a.advance_to(Timestamp::from_millis(1)),
            Timestamp::from_millis(3)
        );
        assert_eq!(
            a.advance_by(Duration::from_millis(2)),
            Timestamp::from_millis(5)
        );
        assert!(!a.same_as(&SimClock::new()));
    }

    #[test]
    fn wall_clock_waits_until_the_deadline() {
        let mut c = WallClock::new();
        let d = c.now() + Duration::from_millis(3);
        c.wait_until(d).unwrap();
        assert!(c.now() >= d);
        assert!(c.instant_of(d) <= Instant::now());
    }
}
