//! The error type of fmc-task.

use std::path::Path;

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

impl TaskError {
    pub(crate) fn in_file(self, path: &Path) -> Self {
        let p = path.display();
        match self {
            Self::Io(m) => Self::Io(m),
            Self::Parse(m) => Self::Parse(format!("{p}: {m}")),
            Self::Invalid(m) => Self::Invalid(format!("{p}: {m}")),
        }
    }
}
