//! The error type of the ATI drivers.

use std::io;
use std::time::Duration;

use fmc_devices::{Error, ErrorKind, StatusFlags, WrenchSample};
use thiserror::Error;

use crate::netft::codec::RdtError;
use crate::serial::codec::RecordError;

/// What went wrong talking to an ATI controller or Net F/T box.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AtiError {
    /// The serial port or socket failed (closed, unplugged, refused).
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: &'static str,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// Nothing (valid) arrived within the deadline.
    #[error("timeout after {after:?} waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: &'static str,
        /// The deadline.
        after: Duration,
    },
    /// A serial record failed validation.
    #[error("serial record: {0}")]
    Record(#[from] RecordError),
    /// An RDT datagram or side-channel reply failed validation.
    #[error("RDT: {0}")]
    Rdt(#[from] RdtError),
    /// The stream no longer decodes: this many datagrams in a row were undecodable, at or
    /// beyond the driver's limit (`NetFtConfig::max_garbled`).
    #[error("{datagrams} undecodable RDT datagrams in a row (limit {limit})")]
    Garbled {
        /// Undecodable datagrams in a row.
        datagrams: u32,
        /// The limit.
        limit: u32,
    },
    /// The controller answered a command with text other than its echo and prompt.
    #[error("controller answered `{command}` with `{reply}`")]
    Reply {
        /// The command sent.
        command: String,
        /// The unexpected text.
        reply: String,
    },
    /// A well-formed record whose status word reports an error; the decoded sample is
    /// attached (its values may still be informative).
    #[error("device status 0x{:08x} ({})", sample.device_status, sample.status)]
    Status {
        /// The sample, with [`WrenchSample::status`] and [`WrenchSample::device_status`].
        sample: Box<WrenchSample>,
    },
    /// The configuration is invalid.
    #[error("configuration: {0}")]
    Config(String),
    /// A side-channel (HTTP or TCP) request for calibration data failed.
    #[error("side channel {what}: {detail}")]
    SideChannel {
        /// Which request.
        what: &'static str,
        /// Why.
        detail: String,
    },
}

impl AtiError {
    /// An I/O error, mapped to [`AtiError::Timeout`] when the OS reports a timeout.
    pub(crate) fn io(context: &'static str, source: io::Error, timeout: Duration) -> Self {
        match source.kind() {
            io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock => Self::Timeout {
                what: context,
                after: timeout,
            },
            _ => Self::Io { context, source },
        }
    }
}

impl Error for AtiError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Io { .. } => ErrorKind::Disconnected,
            Self::Timeout { .. } => ErrorKind::Timeout,
            Self::Record(_)
            | Self::Rdt(_)
            | Self::Garbled { .. }
            | Self::Reply { .. }
            | Self::SideChannel { .. } => ErrorKind::Protocol,
            Self::Status { sample } => {
                if sample.status.contains(StatusFlags::SATURATED) {
                    ErrorKind::Saturated
                } else {
                    ErrorKind::DeviceFault
                }
            }
            Self::Config(_) => ErrorKind::Configuration,
        }
    }
}
