//! The error type of fmc-record.

use thiserror::Error;

/// A recording could not be written or read.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The file could not be created, written, renamed or read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// The MCAP layer refused a record, or the file is not MCAP.
    #[error("{path}: {message}")]
    Mcap {
        /// The file.
        path: String,
        /// What the MCAP layer said.
        message: String,
    },
    /// The writer thread stopped (it panicked or its file failed); nothing was renamed.
    #[error("{path}: the recording's writer stopped: {message}")]
    Writer {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// A message on a topic is not the JSON its schema says.
    #[error("{path}: topic {topic}: {message}")]
    Message {
        /// The file.
        path: String,
        /// The topic.
        topic: String,
        /// What is wrong.
        message: String,
    },
}
