//! The error type of fmc-sim.

use thiserror::Error;

/// A simulation could not be built or run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration value is invalid.
    #[error("invalid simulation setting: {0}")]
    Invalid(String),
    /// A file could not be read.
    #[error("{0}")]
    Io(String),
    /// A file could not be parsed.
    #[error("{0}")]
    Parse(String),
    /// The dynamics failed (non-finite state).
    #[error("dynamics: {0}")]
    Dynamics(String),
}

impl fmc_devices::Error for SimError {
    fn kind(&self) -> fmc_devices::ErrorKind {
        match self {
            SimError::Invalid(_) | SimError::Io(_) | SimError::Parse(_) => {
                fmc_devices::ErrorKind::Configuration
            }
            SimError::Dynamics(_) => fmc_devices::ErrorKind::DeviceFault,
        }
    }
}
