//! Frame logs in candump's `-L` format (`candump -L can0 > bus.log`), which `canplayer`,
//! `log2asc` and python-can's `CanutilsLogReader` read: one line per frame,
//! `(SECONDS.MICROSECONDS) IFACE ID#DATA`, the time the frame was sent or received on the
//! host's clock (seconds since the Unix epoch, as candump writes it), the identifier in
//! three hex digits (standard frames: all the PowerCube uses), the data in hex.
//!
//! [`CanLog`] writes the lines to `.NAME.partial` beside the target and renames it into
//! place when it is finished or dropped, so a log is never a half-written line; a process
//! that is killed leaves the partial file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use fmc_devices::CanFrame;

/// One candump `-L` line (without the newline) for `frame` on `iface` at `unix_s`.
pub fn format_line(unix_s: f64, iface: &str, frame: &CanFrame) -> String {
    let secs = unix_s.max(0.0).floor();
    let micros = ((unix_s.max(0.0) - secs) * 1e6).round().min(999_999.0) as u64;
    let mut s = format!(
        "({:.0}.{micros:06}) {iface} {:03X}#",
        secs,
        frame.id().raw()
    );
    for b in frame.data() {
        s.push_str(&format!("{b:02X}"));
    }
    s
}

/// A candump `-L` log being written (module doc).
#[derive(Debug)]
pub struct CanLog {
    out: Option<BufWriter<File>>,
    tmp: PathBuf,
    path: PathBuf,
    iface: String,
    frames: u64,
}

impl CanLog {
    /// Starts a log at `path` whose lines name `iface` (`can0`, or the socketcand bus).
    ///
    /// # Errors
    /// The partial file cannot be created.
    pub fn create(path: &Path, iface: &str) -> std::io::Result<CanLog> {
        let name = path
            .file_name()
            .map_or_else(|| "can.log".into(), |n| n.to_string_lossy().into_owned());
        let tmp = path.with_file_name(format!(".{name}.partial"));
        let out = BufWriter::new(File::create(&tmp)?);
        Ok(CanLog {
            out: Some(out),
            tmp,
            path: path.to_path_buf(),
            iface: iface.to_string(),
            frames: 0,
        })
    }

    /// Logs one frame at the host's time now.
    ///
    /// # Errors
    /// The write fails.
    pub fn log(&mut self, frame: &CanFrame) -> std::io::Result<()> {
        let t = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        let line = format_line(t, &self.iface, frame);
        if let Some(out) = &mut self.out {
            writeln!(out, "{line}")?;
            self.frames += 1;
        }
        Ok(())
    }

    /// Frames logged so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Flushes the log and renames it into place; returns the frames logged.
    ///
    /// # Errors
    /// The flush or the rename fails (the partial file is then left for inspection).
    pub fn finish(mut self) -> std::io::Result<u64> {
        self.close()?;
        Ok(self.frames)
    }

    fn close(&mut self) -> std::io::Result<()> {
        if let Some(mut out) = self.out.take() {
            out.flush()?;
            out.get_ref().sync_all()?;
            drop(out);
            std::fs::rename(&self.tmp, &self.path)?;
        }
        Ok(())
    }
}

impl Drop for CanLog {
    fn drop(&mut self) {
        // Every line written is a whole frame: keep what was logged.
        if let Err(e) = self.close() {
            tracing::warn!(path = %self.path.display(), error = %e, "CAN log not finished");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_devices::CanId;

    #[test]
    fn lines_are_candump_l() {
        let f = CanFrame::new(CanId::new(0x0E3).unwrap(), &[0x0A, 0xFF, 0x00]).unwrap();
        assert_eq!(
            format_line(1436509052.249713, "can0", &f),
            "(1436509052.249713) can0 0E3#0AFF00"
        );
        let empty = CanFrame::new(CanId::new(0x7FF).unwrap(), &[]).unwrap();
        assert_eq!(format_line(12.0, "vcan0", &empty), "(12.000000) vcan0 7FF#");
        let dir = std::env::temp_dir().join(format!("fmc-candump-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bus.log");
        let mut log = CanLog::create(&p, "can0").unwrap();
        log.log(&f).unwrap();
        log.log(&empty).unwrap();
        assert!(!p.exists(), "renamed only when finished");
        assert_eq!(log.finish().unwrap(), 2);
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 2);
        assert!(
            text.lines()
                .all(|l| l.starts_with('(') && l.contains(" can0 "))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
