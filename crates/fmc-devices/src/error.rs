//! The shared error kinds of every device driver and simulator (DESIGN.md "Narrow traits").

use core::fmt;

/// What went wrong, independent of the driver: the category a controller or a supervisor
/// acts on (retry, re-initialise, stop the arm, report to the user).
///
/// The pattern is embedded-hal's: each driver has its own detailed error type and maps it
/// to one of these kinds through [`Error::kind`]. The enum is `#[non_exhaustive]`, so match
/// with a catch-all arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The device did not answer within the deadline (a read, a reply, a first packet).
    Timeout,
    /// The channel to the device is gone (port closed, socket error, cable unplugged).
    Disconnected,
    /// Bytes arrived but do not follow the protocol (bad record, bad length, checksum).
    Protocol,
    /// A reading is at or beyond the sensor's rated capacity, or the device reports
    /// saturation; the value is not a valid measurement.
    Saturated,
    /// The device reports an internal fault in its status (broken gauge, supply error, ...).
    DeviceFault,
    /// The command given is invalid: NaN or infinite value, out of range, wrong length.
    InvalidCommand,
    /// No new sample has arrived within the staleness deadline (a stalled stream).
    Stale,
    /// The driver or pipeline configuration is invalid.
    Configuration,
    /// Anything else.
    Other,
}

impl ErrorKind {
    /// Whether retrying the same operation may succeed without re-initialising the device
    /// (timeouts, stale data and single bad records are transient; faults are not).
    pub fn is_transient(self) -> bool {
        matches!(self, Self::Timeout | Self::Protocol | Self::Stale)
    }
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Timeout => "timeout",
            Self::Disconnected => "disconnected",
            Self::Protocol => "protocol error",
            Self::Saturated => "saturated",
            Self::DeviceFault => "device fault",
            Self::InvalidCommand => "invalid command",
            Self::Stale => "stale data",
            Self::Configuration => "invalid configuration",
            Self::Other => "other error",
        })
    }
}

/// A device error: any `std::error::Error` that can say which [`ErrorKind`] it is.
pub trait Error: core::fmt::Debug + std::error::Error {
    /// The driver-independent category of this error.
    fn kind(&self) -> ErrorKind;
}

impl std::error::Error for ErrorKind {}

impl Error for ErrorKind {
    fn kind(&self) -> ErrorKind {
        *self
    }
}

/// The error type shared by the traits a driver implements (embedded-hal's `ErrorType`):
/// one associated `Error` for [`crate::ForceTorqueSensor`], [`crate::JointModule`],
/// [`crate::Arm`] and [`crate::CanBus`].
pub trait ErrorType {
    /// The driver's error type.
    type Error: Error;
}

impl<T: ErrorType + ?Sized> ErrorType for &mut T {
    type Error = T::Error;
}

impl<T: ErrorType + ?Sized> ErrorType for Box<T> {
    type Error = T::Error;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_display_and_classify() {
        assert_eq!(ErrorKind::Timeout.to_string(), "timeout");
        assert!(ErrorKind::Stale.is_transient());
        assert!(!ErrorKind::DeviceFault.is_transient());
        assert_eq!(Error::kind(&ErrorKind::Saturated), ErrorKind::Saturated);
    }
}
