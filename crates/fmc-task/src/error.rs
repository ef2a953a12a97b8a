//! The error type of fmc-task: what went wrong (the variant and, for a bad value, its
//! [`Reason`]) and where ([`Place`]: file, key path, line, column and byte span), so a
//! caller branches on the error and names the place without reading the file again.

use std::fmt;
use std::ops::Range;
use std::path::PathBuf;
use std::sync::Arc;

use thiserror::Error;

/// A place in a task file: the file as the errors name it, the key with its table path
/// (`phase[2].axes.z.force_n`; empty for the file or its top level), and where the key
/// (or the value, or the table) is in the text.
///
/// Displays as `file:line: key`, `file:line` without a key, `file` without a line: the
/// form every error and warning of a task file starts with.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Place {
    /// The file, as named to the loader (a path, or `<task>` for parsed text).
    pub file: String,
    /// The key as a dotted path with 1-based array indices (`phase[2].law.kp_m_per_s_per_n`);
    /// empty when the place is the file or its top-level table.
    pub key: String,
    /// The 1-based line, when known.
    pub line: Option<usize>,
    /// The 1-based column (in characters), when known.
    pub column: Option<usize>,
    /// The byte range in the text, when known.
    pub span: Option<Range<usize>>,
}

impl Place {
    /// The place of `span` in `text` of `file`, about `key`.
    pub(crate) fn in_text(file: &str, text: &str, span: Range<usize>, key: &str) -> Place {
        Place {
            file: file.to_string(),
            key: key.to_string(),
            line: Some(fmc_math::files::line_of(text, span.start)),
            column: Some(column_of(text, span.start)),
            span: Some(span),
        }
    }
}

/// The 1-based column (in characters) of byte offset `at` in `text` (clamped to its end).
fn column_of(text: &str, at: usize) -> usize {
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    text[start..at].chars().count() + 1
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": {}", self.key)?;
        }
        Ok(())
    }
}

/// Why a value of a task file is refused: the category a caller branches on (the
/// error's message says the rest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Reason {
    /// The value has the wrong TOML type (a string where a number or a table belongs).
    WrongType,
    /// A required key is absent (the place is its table's).
    Missing,
    /// A number is NaN or infinite.
    NotFinite,
    /// A number, or the length of an array, is outside the range the key allows.
    OutOfRange,
    /// Keys that exclude each other are both given, or a key that needs another is alone.
    Conflict,
    /// A name is none of those the format knows (a law kind, a plant, a criterion, a
    /// profile) or none of the task's phases.
    UnknownName,
    /// The tables do not make a task: neither form, no phase, phases that one controller
    /// cannot run together.
    Structure,
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Reason::WrongType => "wrong type",
            Reason::Missing => "missing",
            Reason::NotFinite => "not finite",
            Reason::OutOfRange => "out of range",
            Reason::Conflict => "conflicting keys",
            Reason::UnknownName => "unknown name",
            Reason::Structure => "not a task",
        })
    }
}

/// A task could not be read or is invalid.
#[derive(Debug, Clone, Error)]
#[non_exhaustive]
pub enum TaskError {
    /// The file could not be read, or is larger than
    /// [`Task::MAX_FILE_BYTES`](crate::Task::MAX_FILE_BYTES) (the source's kind is then
    /// [`std::io::ErrorKind::FileTooLarge`]).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's (or the bounded reader's) error.
        #[source]
        source: Arc<std::io::Error>,
    },
    /// The text is not TOML: the place of the parser's error (no key) and its message.
    #[error("{at}: {message}")]
    Syntax {
        /// Where the parser stopped.
        at: Box<Place>,
        /// The parser's message.
        message: String,
    },
    /// A key the format does not have (`docs/task-format.md` lists every key).
    #[error("{at}: unknown key (docs/task-format.md lists every key)")]
    UnknownKey {
        /// The key, with its table path.
        at: Box<Place>,
    },
    /// A value is refused: where, why, and what to write instead.
    #[error("invalid task: {at}: {message}")]
    Invalid {
        /// The key (or the table) with its table path.
        at: Box<Place>,
        /// The category of the refusal.
        reason: Reason,
        /// What is wrong, for a person.
        message: String,
    },
}

impl TaskError {
    /// Where in the task file the error is (`None` for an I/O error).
    pub fn place(&self) -> Option<&Place> {
        match self {
            TaskError::Io { .. } => None,
            TaskError::Syntax { at, .. }
            | TaskError::UnknownKey { at }
            | TaskError::Invalid { at, .. } => Some(at),
        }
    }

    /// Why a value is refused ([`TaskError::Invalid`] only).
    pub fn reason(&self) -> Option<Reason> {
        match self {
            TaskError::Invalid { reason, .. } => Some(*reason),
            _ => None,
        }
    }
}

/// Something a task file says that fmc reads, but that the writer should know about: a
/// per-cycle gain whose key does not say so, a bare key without a unit. The task loads
/// as it always did; [`Task::load_with_warnings`](crate::Task::load_with_warnings) returns
/// these beside it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskWarning {
    /// Where: `file:line: key` (the key with its table path, as in errors).
    pub at: Place,
    /// The key as written (`kp_mm_per_lbf`), without the table path.
    pub key: String,
    /// What to know and what to write instead.
    pub message: String,
}

impl fmt::Display for TaskWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.at, self.message)
    }
}

/// Where the keys of a loaded task file are: every key the loader read, with its table
/// path, line, column and span. A value that only a cell can judge (a start pose out of
/// reach, a force reference above a force limit, a tip that is no link of the robot) is
/// named by it as the loader's own errors name theirs, without reading the file again.
/// Empty for a task made in code ([`Task::from_contact`](crate::Task::from_contact)).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct KeyPlaces {
    file: String,
    /// `(table path, key as written, place)`, in the order they were read.
    keys: Vec<(String, String, Place)>,
}

impl KeyPlaces {
    pub(crate) fn new(file: &str) -> KeyPlaces {
        KeyPlaces {
            file: file.to_string(),
            keys: Vec::new(),
        }
    }

    pub(crate) fn push(&mut self, table: &str, key: &str, at: Place) {
        self.keys.push((table.to_string(), key.to_string(), at));
    }

    /// The file, as the loader named it (empty for a task made in code).
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The first key read in table `table` (a dotted path as errors write it,
    /// `phase[2].axes.z`; `""` for the top level) that is `base` or `base_UNIT` (`q_deg`
    /// for `q`), or `None` when the file has none.
    pub fn find(&self, table: &str, base: &str) -> Option<&Place> {
        self.keys.iter().find_map(|(t, k, at)| {
            let named = k == base
                || k.strip_prefix(base)
                    .is_some_and(|rest| rest.starts_with('_'));
            (t == table && named).then_some(at)
        })
    }

    /// Every key read, in the order read.
    pub fn iter(&self) -> impl Iterator<Item = &Place> {
        self.keys.iter().map(|(_, _, at)| at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_display_as_file_line_key_and_count_columns_in_characters() {
        let text = "a = 1\n  bé = 2\n";
        let at = Place::in_text("f.toml", text, 12..13, "t.bé");
        assert_eq!((at.line, at.column), (Some(2), Some(6)));
        // Inside a character: the column of the character.
        assert_eq!(column_of(text, 10), 4);
        assert_eq!(at.to_string(), "f.toml:2: t.bé");
        let file = Place {
            file: "f.toml".into(),
            ..Place::default()
        };
        assert_eq!(file.to_string(), "f.toml");
        assert_eq!(column_of(text, 0), 1);
        assert_eq!(column_of(text, 999), 1);
    }
}
