//! The error type of fmc-cell.

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::erased::DeviceError;

/// A cell could not be built or a run could not be made.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CellError {
    /// A cell file is malformed or a value in it is invalid: the file, the line (when
    /// known), the key and what is wrong.
    #[error("{}{}: {key}: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    File {
        /// The cell file.
        file: PathBuf,
        /// The 1-based line of the key, when known.
        line: Option<usize>,
        /// The key, as a dotted path (`sensor.address`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS's message.
        message: String,
    },
    /// The robot model could not be loaded.
    #[error("robot model: {0}")]
    Model(String),
    /// A combination of settings that no backend offers, or a setting out of range.
    #[error("invalid cell: {0}")]
    Invalid(String),
    /// A device failed while the cell was being brought up (connect, scan, home, bias).
    #[error("{what}: {source}")]
    Device {
        /// What the cell was doing.
        what: String,
        /// The device's error.
        #[source]
        source: DeviceError,
    },
    /// The simulation could not be built or advanced.
    #[error("simulation: {0}")]
    Sim(#[from] fmc_sim::SimError),
    /// The controller could not be built.
    #[error("controller: {0}")]
    Control(#[from] fmc_control::ControlError),
    /// The task is invalid for this cell.
    #[error("task: {0}")]
    Task(String),
}

impl CellError {
    pub(crate) fn device<E>(what: impl Into<String>, e: E) -> CellError
    where
        E: fmc_devices::Error + Send + Sync + 'static,
    {
        CellError::Device {
            what: what.into(),
            source: DeviceError::new(e),
        }
    }

    pub(crate) fn in_file(
        file: &Path,
        text: &str,
        span: Option<core::ops::Range<usize>>,
        key: &str,
        message: impl Into<String>,
    ) -> CellError {
        CellError::File {
            file: file.to_path_buf(),
            line: span.map(|s| line_of(text, s.start)),
            key: key.to_string(),
            message: message.into(),
        }
    }
}

pub(crate) use fmc_math::files::line_of;
