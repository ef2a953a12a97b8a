//! The error type of fmc-task.

use thiserror::Error;

/// A task could not be read or is invalid.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TaskError {
    /// The file could not be read.
    #[error("{0}")]
    Io(String),
    /// The TOML is malformed or has unknown keys.
    #[error("{0}")]
    Parse(String),
    /// A value is out of range.
    #[error("invalid task: {0}")]
    Invalid(String),
}
