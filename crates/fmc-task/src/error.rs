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

/// Something a task file says that fmc reads, but that the writer should know about: a
/// per-cycle gain whose key does not say so, a bare key without a unit. The task loads
/// as it always did; [`Task::load_with_warnings`](crate::Task::load_with_warnings) returns
/// these beside it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskWarning {
    /// Where: `file:line: key` (the key with its table path, as in errors).
    pub at: String,
    /// The key as written (`kp_mm_per_lbf`), without the table path.
    pub key: String,
    /// What to know and what to write instead.
    pub message: String,
}

impl std::fmt::Display for TaskWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.at, self.message)
    }
}
