//! The error type of fmc-repro.

use std::path::PathBuf;

use thiserror::Error;

/// A reproduction could not be run or written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ReproError {
    /// The simulated testbed refused a setting or failed to advance.
    #[error("simulation: {0}")]
    Sim(#[from] fmc_sim::SimError),
    /// The simulated cell could not be built, prepared or run.
    #[error("cell: {0}")]
    Cell(#[from] fmc_cell::CellError),
    /// A controller or supervisor refused its parameters.
    #[error("control: {0}")]
    Control(#[from] fmc_control::ControlError),
    /// The multi-input actuator models failed (chapter 5).
    #[error("fma: {0}")]
    Fma(#[from] fmc_fma::FmaError),
    /// A file or folder could not be made or written.
    #[error("{action} {}: {message}", path.display())]
    Io {
        /// What was being done (`creating`, `writing`).
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The OS's message.
        message: String,
    },
    /// A figure could not be drawn or written.
    #[error("plotting {}: {message}", path.display())]
    Plot {
        /// The figure (or the folder of a figure set).
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A summary could not be serialised.
    #[error("JSON: {0}")]
    Json(String),
}

impl From<serde_json::Error> for ReproError {
    fn from(e: serde_json::Error) -> Self {
        ReproError::Json(e.to_string())
    }
}
