//! The error type of the PowerCube drivers.

use std::time::Duration;

use fmc_devices::{Error, ErrorKind};
use thiserror::Error;

use crate::codec::{CodecError, CubeState, Fault, ModuleId, ParamId, WireF32};

/// What went wrong driving PowerCube modules. Every variant maps to an [`ErrorKind`]
/// ([`Error::kind`]; the table is in `docs/devices/powercube.md`).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PowerCubeError {
    /// The bus backend failed (its own error kind is kept).
    #[error("CAN bus: {source}")]
    Bus {
        /// The backend's error kind.
        kind: ErrorKind,
        /// The backend's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A module did not answer a request in time.
    #[error("{module}: no reply to {what} within {after:?}")]
    Timeout {
        /// The module.
        module: ModuleId,
        /// The request.
        what: &'static str,
        /// The time-out.
        after: Duration,
    },
    /// A chain cycle's deadline passed before this module answered.
    #[error("{module} missed the cycle deadline of {deadline:?}")]
    DeadlineMissed {
        /// The first module without a reply.
        module: ModuleId,
        /// The per-cycle deadline.
        deadline: Duration,
    },
    /// The module reports a fault in its state word.
    #[error("{module}: {fault} (state {state})")]
    Fault {
        /// The module.
        module: ModuleId,
        /// The fault.
        fault: Fault,
        /// The full state word.
        state: CubeState,
    },
    /// The module is halted and refuses motion until RESET.
    #[error("{module} is halted; reset it first")]
    Halted {
        /// The module.
        module: ModuleId,
    },
    /// The module is not homed and refuses motion.
    #[error("{module} is not homed")]
    NotHomed {
        /// The module.
        module: ModuleId,
    },
    /// A target outside the module's soft limits.
    #[error("{module}: {value} is outside the limits [{min}, {max}]")]
    OutOfLimits {
        /// The module.
        module: ModuleId,
        /// The target.
        value: f64,
        /// MinPos.
        min: f64,
        /// MaxPos.
        max: f64,
    },
    /// A parameter that cannot be written (or read).
    #[error("parameter {param} cannot be {}", if *.write { "written" } else { "read" })]
    Access {
        /// The parameter.
        param: ParamId,
        /// Whether a write was refused (else a read).
        write: bool,
    },
    /// A reply that does not fit the request.
    #[error("{module}: unexpected reply ({detail})")]
    UnexpectedReply {
        /// The module.
        module: ModuleId,
        /// What was wrong.
        detail: &'static str,
    },
    /// A frame could not be encoded.
    #[error(transparent)]
    Codec(#[from] CodecError),
    /// A command the driver cannot send (non-finite value, effort without a
    /// current–torque map, step time out of range, wrong slice length).
    #[error("invalid command: {0}")]
    InvalidCommand(&'static str),
    /// A value that cannot go on the wire: every float a command carries is a finite
    /// IEEE-754 single (reference §7 \[H\]), so NaN, infinities and magnitudes beyond
    /// about 3.4e38 (infinite once converted) are refused before anything is sent.
    #[error(
        "{what} {value:?} cannot be sent: the wire carries finite 32-bit floats only (|x| <= 3.4e38)"
    )]
    NotWireValue {
        /// Which value, e.g. `"velocity"`.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// Commands or states sized for another number of joints.
    #[error("expected {expected} joints, got {got}")]
    WrongLength {
        /// The chain's number of modules.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// No module answered at an address (or no module at all in a scan).
    #[error("no PowerCube module answers at {0}")]
    NotFound(ModuleId),
    /// The configuration is invalid.
    #[error("configuration: {0}")]
    Config(&'static str),
    /// A stop was requested (SIGINT / SIGTERM / SIGHUP, or by hand) while a guarded
    /// module or chain moved ([`crate::guard::MotionGuard::stop_on`]).
    #[error("interrupted by {0}")]
    Stopped(fmc_rt::StopCause),
    /// A guarded wait ([`crate::procedure`]) did not see its motion end in time.
    #[error("{module}: {what} did not finish within {within:?}")]
    NotFinished {
        /// The module.
        module: ModuleId,
        /// What was waited for (`homing`, `the move`).
        what: &'static str,
        /// How long the wait was (bus time).
        within: Duration,
    },
    /// A scan found no module at all.
    #[error("no PowerCube module answers on the bus")]
    NoModules,
    /// A scan cannot vouch for its list of modules ([`crate::link::ScanReport::problem`]).
    #[error("{0}")]
    ScanUntrusted(String),
    /// A current–torque map that cannot be used for a module (it names an address no
    /// module answers at, or was measured on a module with another serial number).
    #[error("{module}: current-torque map {path}: {message}")]
    TorqueMap {
        /// The module.
        module: ModuleId,
        /// The map file (or how the map was given).
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl PowerCubeError {
    /// `v` as the wire's finite 32-bit float, or [`PowerCubeError::NotWireValue`].
    pub(crate) fn wire(what: &'static str, v: f64) -> Result<WireF32, PowerCubeError> {
        WireF32::from_f64(what, v).map_err(|_| PowerCubeError::NotWireValue { what, value: v })
    }

    pub(crate) fn bus<E: Error + Send + Sync + 'static>(e: E) -> PowerCubeError {
        PowerCubeError::Bus {
            kind: e.kind(),
            source: Box::new(e),
        }
    }

    /// The module this error is about, if it names one.
    pub fn module(&self) -> Option<ModuleId> {
        match self {
            PowerCubeError::Timeout { module, .. }
            | PowerCubeError::DeadlineMissed { module, .. }
            | PowerCubeError::Fault { module, .. }
            | PowerCubeError::Halted { module }
            | PowerCubeError::NotHomed { module }
            | PowerCubeError::OutOfLimits { module, .. }
            | PowerCubeError::UnexpectedReply { module, .. }
            | PowerCubeError::NotFinished { module, .. }
            | PowerCubeError::TorqueMap { module, .. } => Some(*module),
            PowerCubeError::NotFound(m) => Some(*m),
            _ => None,
        }
    }
}

impl Error for PowerCubeError {
    fn kind(&self) -> ErrorKind {
        match self {
            PowerCubeError::Bus { kind, .. } => *kind,
            PowerCubeError::Timeout { .. }
            | PowerCubeError::DeadlineMissed { .. }
            | PowerCubeError::NotFinished { .. } => ErrorKind::Timeout,
            PowerCubeError::Fault { fault, .. } => fault.kind(),
            PowerCubeError::Halted { .. }
            | PowerCubeError::NotHomed { .. }
            | PowerCubeError::OutOfLimits { .. }
            | PowerCubeError::Access { .. }
            | PowerCubeError::InvalidCommand(_)
            | PowerCubeError::NotWireValue { .. }
            | PowerCubeError::WrongLength { .. } => ErrorKind::InvalidCommand,
            PowerCubeError::UnexpectedReply { .. } => ErrorKind::Protocol,
            PowerCubeError::Codec(c) => c.kind(),
            PowerCubeError::NotFound(_) | PowerCubeError::NoModules => ErrorKind::Disconnected,
            PowerCubeError::ScanUntrusted(_) | PowerCubeError::Stopped(_) => ErrorKind::Other,
            PowerCubeError::Config(_) | PowerCubeError::TorqueMap { .. } => {
                ErrorKind::Configuration
            }
        }
    }
}
