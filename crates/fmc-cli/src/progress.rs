//! Progress of long work on standard error: redrawn in place when standard error is a
//! terminal; otherwise (a log file, a pipe) nothing but the final line, written when the
//! command succeeds ([`flush_final_lines`]) — a command that fails writes its one error
//! line and nothing else.

#[cfg(feature = "sim")]
use std::sync::atomic::AtomicUsize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Whether standard error is a terminal (progress lines redraw only there).
pub fn live() -> bool {
    std::io::IsTerminal::is_terminal(&std::io::stderr())
}

/// The final lines of progress when standard error is not a terminal, held until the
/// command's end.
static FINAL_LINES: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Writes a final line: now on a terminal, at the command's successful end otherwise.
fn final_line(live: bool, line: String) {
    if live {
        crate::note!("{line}");
    } else if let Ok(mut l) = FINAL_LINES.lock() {
        l.push(line);
    }
}

/// Writes the held final lines (called by `main` when the command succeeded; after an
/// error they are dropped, and the error is the one line on standard error).
pub fn flush_final_lines() {
    let lines = FINAL_LINES
        .lock()
        .map(|mut l| std::mem::take(&mut *l))
        .unwrap_or_default();
    for line in lines {
        crate::note!("{line}");
    }
}

/// A progress line on standard error: `label  42 %`, redrawn in place when standard error
/// is a terminal; otherwise (a log file, a pipe) nothing but the final line (the
/// experiments of `fmc reproduce`, a `sim` feature's command).
#[cfg(feature = "sim")]
pub struct Progress {
    label: String,
    total: usize,
    done: AtomicUsize,
    shown: AtomicUsize,
    live: bool,
}

#[cfg(feature = "sim")]
impl Progress {
    /// A progress line for `total` units of work.
    pub fn new(label: &str, total: usize) -> Progress {
        Progress {
            label: label.to_string(),
            total: total.max(1),
            done: AtomicUsize::new(0),
            shown: AtomicUsize::new(usize::MAX),
            live: live(),
        }
    }

    /// Adds finished units (callable from worker threads).
    pub fn add(&self, n: usize) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        let pct = (100 * done / self.total).min(100);
        if self.live && self.shown.swap(pct, Ordering::Relaxed) != pct {
            crate::note_inline!("\r{} {:3} %", self.label, pct);
        }
    }

    /// Ends the line (the only line when standard error is not a terminal).
    pub fn finish(&self) {
        if self.live {
            final_line(true, format!("\r{} done  ", self.label));
        } else {
            final_line(false, format!("{} done", self.label));
        }
    }
}

/// Progress of work whose fraction is unknown: `label: stage  12.3 s`, redrawn a few
/// times a second on a terminal by a background thread; on a pipe or a file nothing until
/// [`Ticker::finish`] writes the one final line.
pub struct Ticker {
    label: String,
    started: Instant,
    stage: Arc<Mutex<String>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    live: bool,
}

impl Ticker {
    /// Starts the line.
    pub fn start(label: &str) -> Ticker {
        let live = live();
        let started = Instant::now();
        let stage = Arc::new(Mutex::new(String::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = live.then(|| {
            let (label, stage, stop) = (label.to_string(), stage.clone(), stop.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let s = stage.lock().map(|s| s.clone()).unwrap_or_default();
                    let sep = if s.is_empty() { "" } else { ": " };
                    crate::note_inline!(
                        "\r{label}{sep}{s}  {:.1} s\x1b[K",
                        started.elapsed().as_secs_f64()
                    );
                    std::thread::sleep(Duration::from_millis(200));
                }
            })
        });
        Ticker {
            label: label.to_string(),
            started,
            stage,
            stop,
            thread,
            live,
        }
    }

    /// Says what runs now (shown on a terminal only).
    pub fn stage(&self, what: &str) {
        if let Ok(mut s) = self.stage.lock() {
            what.clone_into(&mut s);
        }
    }

    /// A stage callback for libraries that report progress in words.
    pub fn say(&self) -> impl Fn(&str) + Sync + '_ {
        move |s: &str| self.stage(s)
    }

    fn end(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    /// Ends the line with `outcome` (the only line when standard error is not a terminal).
    pub fn finish(mut self, outcome: &str) {
        self.end();
        let secs = self.started.elapsed().as_secs_f64();
        let cr = if self.live { "\r" } else { "" };
        let clear = if self.live { "\x1b[K" } else { "" };
        final_line(
            self.live,
            format!("{cr}{} {outcome} in {secs:.1} s{clear}", self.label),
        );
    }
}

impl Drop for Ticker {
    fn drop(&mut self) {
        // An error ends the work early: the live line is cleared, the error follows.
        if self.thread.is_some() {
            self.end();
            crate::note_inline!("\r\x1b[K");
        }
    }
}
