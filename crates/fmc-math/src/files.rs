//! Bounded reads and atomic writes: the one way fmc reads an input file and writes an
//! output file.
//!
//! * [`read_bounded`] / [`read_to_string_bounded`] read at most a limit's worth of bytes
//!   (by default [`MAX_INPUT_BYTES`], 16 MiB) and refuse a larger file — or an endless
//!   one such as a FIFO or `/dev/zero` — with an [`std::io::ErrorKind::FileTooLarge`]
//!   error whose message names the limit. Every loader of a robot, task, cell,
//!   environment, module or calibration file reads through them.
//! * [`write_atomic`] / [`write_atomic_with`] write to a temporary file in the target's
//!   directory, flush and sync it, and rename it over the target, so a reader sees
//!   either the old file or the whole new one — never a truncated report, figure, CSV or
//!   recording. On any error the temporary file is removed and the target is untouched.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("fmc-math-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("report.md");
//! fmc_math::files::write_atomic(&path, b"# report\n")?;
//! assert_eq!(fmc_math::files::read_to_string_bounded(&path, 1024)?, "# report\n");
//! let err = fmc_math::files::read_bounded(&path, 4).unwrap_err();
//! assert_eq!(err.kind(), std::io::ErrorKind::FileTooLarge);
//! assert!(err.to_string().contains("4 bytes"), "{err}");
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), std::io::Error>(())
//! ```

use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The largest input file fmc reads by default: 16 MiB. The largest published robot
/// description in `cargo xtask models` is well under 1 MiB, and every task, cell,
/// environment, module and calibration file is a few kilobytes; a file beyond this is a
/// mistake (or not a file, like `/dev/zero`), not an input.
pub const MAX_INPUT_BYTES: u64 = 16 * 1024 * 1024;

/// A byte count in the unit a person reads: `16 MiB`, `4 KiB`, `100 bytes`.
fn human(bytes: u64) -> String {
    const MIB: u64 = 1024 * 1024;
    if bytes >= MIB && bytes.is_multiple_of(MIB) {
        format!("{} MiB ({bytes} bytes)", bytes / MIB)
    } else if bytes >= 1024 && bytes.is_multiple_of(1024) {
        format!("{} KiB ({bytes} bytes)", bytes / 1024)
    } else {
        format!("{bytes} bytes")
    }
}

/// The 1-based line of byte offset `at` in `text` (clamped to its end): where an error
/// found at a parser's span is, for messages that name `file:line`.
///
/// ```
/// assert_eq!(fmc_math::files::line_of("a = 1\nb = ?\n", 10), 2);
/// assert_eq!(fmc_math::files::line_of("a", 99), 1);
/// ```
pub fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Reads the whole file at `path`, refusing it when it holds more than `limit` bytes.
/// Reads at most `limit + 1` bytes whatever the file is, so an endless file (a FIFO,
/// `/dev/zero`) ends in the error too.
///
/// # Errors
/// The open or read error, or [`io::ErrorKind::FileTooLarge`] with the message
/// `larger than the input limit of 16 MiB (16777216 bytes)`. The messages do not repeat
/// the path: callers put it in front, as every fmc loader does.
pub fn read_bounded(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let file = File::open(path)?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(
            io::ErrorKind::FileTooLarge,
            format!("larger than the input limit of {}", human(limit)),
        ));
    }
    Ok(bytes)
}

/// [`read_bounded`], as UTF-8 text.
///
/// # Errors
/// As [`read_bounded`], and [`io::ErrorKind::InvalidData`] when the file is not UTF-8.
pub fn read_to_string_bounded(path: &Path, limit: u64) -> io::Result<String> {
    let bytes = read_bounded(path, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// The temporary file next to `path`: `.NAME.tmp-PID-N` in the same directory, so the
/// rename stays on one file system.
fn temporary_for(path: &Path) -> io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: not a file name", path.display()),
        )
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let temp = format!(".{}.tmp-{}-{n}", name.to_string_lossy(), std::process::id());
    Ok(path.with_file_name(temp))
}

/// Writes `bytes` to `path` atomically: see [`write_atomic_with`].
///
/// # Errors
/// As [`write_atomic_with`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes a file atomically: `write` fills a buffered temporary file in `path`'s
/// directory, which is then flushed, synced to disk and renamed over `path`. Either
/// `path` ends up holding everything `write` wrote, or — on any error of `write`, the
/// flush, the sync or the rename — it is left as it was and the temporary file is
/// removed. The directory must exist.
///
/// # Errors
/// The first error of creating, writing, flushing, syncing or renaming, with the path in
/// its message.
pub fn write_atomic_with<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let temp = temporary_for(path)?;
    let with_path = |what: &str, p: &Path, e: io::Error| {
        io::Error::new(e.kind(), format!("{}: {what}: {e}", p.display()))
    };
    let file = File::create(&temp).map_err(|e| with_path("cannot create", &temp, e))?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        write(&mut w).map_err(|e| with_path("cannot write", &temp, e))?;
        let file = w
            .into_inner()
            .map_err(|e| with_path("cannot write", &temp, e.into_error()))?;
        file.sync_all()
            .map_err(|e| with_path("cannot sync", &temp, e))?;
        drop(file);
        std::fs::rename(&temp, path).map_err(|e| with_path("cannot rename into place", path, e))
    })();
    if result.is_err() {
        // Best effort: the temporary may already be gone.
        let _ = std::fs::remove_file(&temp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("fmc-math-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn bounded_read_refuses_a_file_over_the_limit_and_names_it() {
        let dir = scratch("limit");
        let path = dir.join("big.toml");
        std::fs::write(&path, vec![b'#'; 2048]).unwrap();
        assert_eq!(read_bounded(&path, 2048).unwrap().len(), 2048);
        let err = read_bounded(&path, 2047).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::FileTooLarge);
        assert_eq!(err.to_string(), "larger than the input limit of 2047 bytes");
        let err = read_bounded(&path, 1024).unwrap_err();
        assert_eq!(
            err.to_string(),
            "larger than the input limit of 1 KiB (1024 bytes)"
        );
        assert_eq!(human(MAX_INPUT_BYTES), "16 MiB (16777216 bytes)");
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        let err = read_to_string_bounded(&path, 10).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_file_ends_in_the_limit() {
        let err = read_bounded(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::FileTooLarge);
        assert!(err.to_string().contains("1 MiB"), "{err}");
    }

    #[test]
    fn atomic_write_replaces_the_whole_file() {
        let dir = scratch("replace");
        let path = dir.join("table.csv");
        write_atomic(&path, b"old\n").unwrap();
        write_atomic_with(&path, |w| {
            w.write_all(b"a,b\n")?;
            w.write_all(b"1,2\n")
        })
        .unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
        assert_eq!(entries(&dir), ["table.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_writer_error_mid_write_leaves_the_old_file_and_no_temporary() {
        let dir = scratch("writer-error");
        let path = dir.join("report.md");
        std::fs::write(&path, b"complete old report\n").unwrap();
        let err = write_atomic_with(&path, |w| {
            w.write_all(&vec![b'x'; 100_000])?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("disk full"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), b"complete old report\n");
        assert_eq!(entries(&dir), ["report.md"]);
        // No earlier file: none afterwards either.
        let fresh = dir.join("figure.svg");
        write_atomic_with(&fresh, |w| {
            w.write_all(b"<svg")?;
            Err(io::Error::other("killed"))
        })
        .unwrap_err();
        assert!(!fresh.exists());
        assert_eq!(entries(&dir), ["report.md"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_rename_leaves_no_partial_file() {
        // The temporary can be created and written, but the target is a non-empty
        // directory, so the rename fails.
        let dir = scratch("rename");
        let target = dir.join("fma.csv");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("keep"), b"x").unwrap();
        let err = write_atomic(&target, b"t,x\n0,1\n").unwrap_err();
        assert!(
            err.to_string().contains("cannot rename into place"),
            "{err}"
        );
        assert!(target.is_dir());
        assert_eq!(entries(&dir), ["fma.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_directory_is_an_error_naming_the_temporary() {
        let dir = scratch("missing");
        let path = dir.join("no-such-dir").join("x.svg");
        let err = write_atomic(&path, b"x").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::NotFound);
        assert!(err.to_string().contains("no-such-dir"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
