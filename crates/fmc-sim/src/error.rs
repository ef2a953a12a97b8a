//! The error type of fmc-sim: a variant per thing that went wrong, each with its sources
//! kept (the I/O error and path of an unreadable file, the line and column of a TOML
//! error, the dynamics' own error), mapped to a device [`ErrorKind`](fmc_devices::ErrorKind)
//! as every driver's error is (`fmc-devices/src/error.rs`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use thiserror::Error;

/// A simulation could not be built or run.
#[derive(Debug, Clone, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is out of its range: which setting, and what it must be.
    #[error("invalid simulation setting: {setting}: {requirement}")]
    Invalid {
        /// The setting (`substep`, `q0`, `plane stiffness`, ...).
        setting: &'static str,
        /// What it must be.
        requirement: &'static str,
    },
    /// A file could not be read, or is larger than its loader reads (the source's kind is
    /// then [`std::io::ErrorKind::FileTooLarge`]).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's (or the bounded reader's) error.
        #[source]
        source: Arc<std::io::Error>,
    },
    /// The text is not the TOML the file format asks for (malformed, an unknown key, a
    /// value of the wrong type).
    #[error("TOML parse error at line {line}, column {column}: {message}")]
    Parse {
        /// 1-based line (1 when the parser names no place).
        line: usize,
        /// 1-based column, in characters (1 when the parser names no place).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A file's content is refused ([`SimError::Parse`] or [`SimError::Invalid`] in
    /// `source`): the file, and what is wrong in it.
    #[error("{}: {source}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// What is wrong in it.
        #[source]
        source: Box<SimError>,
    },
    /// The robot model could not be loaded (or load options do not fit it).
    #[error("{source}")]
    Model {
        /// The loader's error.
        #[source]
        source: Arc<fmc_model::ModelError>,
    },
    /// A part built around the simulation refused its set-up (the controller, the sensor
    /// pipeline, the control loop, the start pose): what it was, and its error.
    #[error("invalid simulation setting: {what}: {source}")]
    Setup {
        /// What was being set up.
        what: String,
        /// The part's error.
        #[source]
        source: Arc<dyn std::error::Error + Send + Sync>,
    },
    /// The dynamics failed (a non-finite state, a singular mass matrix).
    #[error("dynamics: {source}")]
    Dynamics {
        /// The dynamics' error.
        #[from]
        source: fmc_dynamics::DynamicsError,
    },
}

impl SimError {
    /// A [`SimError::Setup`]: `what` was being set up when `source` refused it.
    pub fn setup(
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> SimError {
        SimError::Setup {
            what: what.into(),
            source: Arc::new(source),
        }
    }

    /// A [`SimError::Parse`] from a TOML error in `text`.
    pub(crate) fn toml(text: &str, e: &toml::de::Error) -> SimError {
        let (line, column) = e.span().map_or((1, 1), |s| {
            let at = (0..=s.start.min(text.len()))
                .rev()
                .find(|&i| text.is_char_boundary(i))
                .unwrap_or(0);
            let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
            (
                fmc_math::files::line_of(text, at),
                text[start..at].chars().count() + 1,
            )
        });
        SimError::Parse {
            line,
            column,
            message: e.message().trim().to_string(),
        }
    }

    /// The file the error is about, if it is about one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            SimError::Io { path, .. } | SimError::InFile { path, .. } => Some(path),
            SimError::Model { source } => source.file(),
            _ => None,
        }
    }
}

impl From<fmc_model::ModelError> for SimError {
    fn from(source: fmc_model::ModelError) -> Self {
        SimError::Model {
            source: Arc::new(source),
        }
    }
}

impl fmc_devices::Error for SimError {
    fn kind(&self) -> fmc_devices::ErrorKind {
        match self {
            SimError::Dynamics { .. } => fmc_devices::ErrorKind::DeviceFault,
            SimError::InFile { source, .. } => source.kind(),
            SimError::Invalid { .. }
            | SimError::Io { .. }
            | SimError::Parse { .. }
            | SimError::Model { .. }
            | SimError::Setup { .. } => fmc_devices::ErrorKind::Configuration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_devices::{Error as _, ErrorKind};

    #[test]
    fn toml_errors_keep_line_and_column_and_kinds_follow_the_variant() {
        let text = "name = 'x'\nbogus = [1,\n";
        let e = toml::from_str::<toml::Value>(text).unwrap_err();
        let SimError::Parse { line, column, .. } = SimError::toml(text, &e) else {
            panic!("a parse error")
        };
        assert!(line >= 2 && column >= 1, "{line}:{column}");
        let in_file = SimError::InFile {
            path: "env.toml".into(),
            source: Box::new(SimError::toml(text, &e)),
        };
        assert_eq!(in_file.path(), Some(Path::new("env.toml")));
        assert!(
            in_file
                .to_string()
                .starts_with("env.toml: TOML parse error at line ")
        );
        assert_eq!(in_file.kind(), ErrorKind::Configuration);
        let dynamics = SimError::from(fmc_dynamics::DynamicsError::NotFinite {
            what: "q",
            index: 0,
        });
        assert_eq!(dynamics.kind(), ErrorKind::DeviceFault);
        assert_eq!(
            dynamics.to_string(),
            "dynamics: q entry 1 is not finite (counted from 1)"
        );
        let setup = SimError::setup("auto-bias", ErrorKind::Timeout);
        assert_eq!(
            setup.to_string(),
            "invalid simulation setting: auto-bias: timeout"
        );
        assert!(std::error::Error::source(&setup).is_some());
    }
}
