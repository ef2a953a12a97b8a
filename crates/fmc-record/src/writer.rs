//! [`Recorder`]: a bounded queue in front of a writer thread that writes MCAP.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use crate::error::RecordError;
use crate::sample::CycleSample;
use crate::schema::{ALL, messages};

/// What a recording says about its run (written as MCAP metadata `fmc.run`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// The task's name.
    pub task: String,
    /// The backend (`sim`, `hil`, `hardware`).
    pub backend: String,
    /// The task's phase names, indexed by [`CycleSample::phase`].
    pub phases: Vec<String>,
    /// The control rate, Hz.
    pub rate_hz: f64,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSummary {
    /// The file, in place.
    pub path: PathBuf,
    /// Cycles recorded.
    pub cycles: u64,
    /// Samples dropped because the queue was full (the writer fell behind).
    pub dropped: u64,
    /// Messages written.
    pub messages: u64,
}

#[allow(clippy::large_enum_variant)] // the queue's slots hold samples by value: no allocation
enum Msg {
    Sample(CycleSample),
    End(Option<String>),
}

/// Records a run's cycles to an MCAP file (module doc of the crate).
///
/// The loop's side is [`Recorder::record`]: a non-blocking push of a copy of the sample
/// into a bounded queue whose `capacity` slots are allocated when the recorder is created,
/// so the loop's thread never allocates and never waits. The file is written as `.NAME.partial` beside the target and renamed by
/// [`Recorder::finish`]; a recorder dropped without `finish` (an error, a panic) removes
/// its partial file.
#[derive(Debug)]
pub struct Recorder {
    tx: Option<SyncSender<Msg>>,
    dropped: Arc<AtomicU64>,
    handle: Option<JoinHandle<Result<(u64, u64), RecordError>>>,
    tmp: PathBuf,
    path: PathBuf,
}

fn io(path: &Path, e: impl std::fmt::Display) -> RecordError {
    RecordError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn mcap_err(path: &Path, e: mcap::McapError) -> RecordError {
    RecordError::Mcap {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl Recorder {
    /// Starts a recording into `path` with a queue of `capacity` samples (at least 1; 1024
    /// holds about a second at 1 kHz).
    ///
    /// # Errors
    /// [`RecordError::Io`] when the partial file cannot be created.
    pub fn create(path: &Path, info: &RunInfo, capacity: usize) -> Result<Recorder, RecordError> {
        let capacity = capacity.max(1);
        let name = path
            .file_name()
            .map_or_else(|| "recording".into(), |n| n.to_string_lossy().into_owned());
        let tmp = path.with_file_name(format!(".{name}.partial"));
        let file = File::create(&tmp).map_err(|e| io(&tmp, e))?;
        let (tx, rx) = sync_channel::<Msg>(capacity);
        let dropped = Arc::new(AtomicU64::new(0));
        let info = info.clone();
        let d = dropped.clone();
        let tmp2 = tmp.clone();
        let handle = std::thread::Builder::new()
            .name("fmc-record".into())
            .spawn(move || write_all(file, &tmp2, &info, &rx, &d))
            .map_err(|e| io(&tmp, e))?;
        Ok(Recorder {
            tx: Some(tx),
            dropped,
            handle: Some(handle),
            tmp,
            path: path.to_path_buf(),
        })
    }

    /// Queues one cycle. Never blocks and never allocates: when the queue is full (or the
    /// writer has stopped) the sample is dropped and counted.
    pub fn record(&self, sample: &CycleSample) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(Msg::Sample(*sample)) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Samples dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Ends the recording: the queue drained, the run's end written (`stopped`: the stop
    /// code, `None` for a completed run), the file closed and renamed into place.
    ///
    /// # Errors
    /// [`RecordError`] from the writer; the partial file is then removed.
    pub fn finish(mut self, stopped: Option<&str>) -> Result<RecordingSummary, RecordError> {
        let tx = self.tx.take();
        if let Some(tx) = &tx {
            let _ = tx.send(Msg::End(stopped.map(str::to_string)));
        }
        drop(tx);
        let joined = match self.handle.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(RecordError::Writer {
                path: self.path.display().to_string(),
                message: "the writer thread panicked".into(),
            }),
            None => Err(RecordError::Writer {
                path: self.path.display().to_string(),
                message: "already finished".into(),
            }),
        };
        match joined {
            Ok((cycles, messages)) => {
                std::fs::rename(&self.tmp, &self.path).map_err(|e| io(&self.path, e))?;
                Ok(RecordingSummary {
                    path: self.path.clone(),
                    cycles,
                    dropped: self.dropped(),
                    messages,
                })
            }
            Err(e) => {
                let _ = std::fs::remove_file(&self.tmp);
                Err(e)
            }
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.tx.take().is_some() {
            if let Some(h) = self.handle.take() {
                let _ = h.join();
            }
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

fn write_all(
    file: File,
    tmp: &Path,
    info: &RunInfo,
    rx: &Receiver<Msg>,
    dropped: &AtomicU64,
) -> Result<(u64, u64), RecordError> {
    let m = |e| mcap_err(tmp, e);
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("fmc")
        .create(BufWriter::new(file))
        .map_err(m)?;
    let mut ids = [0u16; ALL.len()];
    let mut schemas: BTreeMap<&str, u16> = BTreeMap::new();
    for (i, t) in ALL.iter().enumerate() {
        let sid = match schemas.get(t.schema_name) {
            Some(id) => *id,
            None => {
                let id = w
                    .add_schema(t.schema_name, "jsonschema", t.schema.as_bytes())
                    .map_err(m)?;
                schemas.insert(t.schema_name, id);
                id
            }
        };
        ids[i] = w
            .add_channel(sid, t.topic, "json", &BTreeMap::new())
            .map_err(m)?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("task".to_string(), info.task.clone());
    meta.insert("backend".to_string(), info.backend.clone());
    meta.insert("rate_hz".to_string(), info.rate_hz.to_string());
    meta.insert("phases".to_string(), info.phases.join(","));
    meta.insert(
        "time".to_string(),
        "log times are ns from the start of the run, on the cell's clock".to_string(),
    );
    w.write_metadata(&mcap::records::Metadata {
        name: "fmc.run".into(),
        metadata: meta,
    })
    .map_err(m)?;
    let mut seq = [0u32; ALL.len()];
    let mut cycles = 0u64;
    let mut written = 0u64;
    let mut last_t = 0u64;
    let mut put =
        |w: &mut mcap::Writer<BufWriter<File>>, i: usize, t_ns: u64, v: &serde_json::Value| {
            let data = serde_json::to_vec(v).map_err(|e| io(tmp, e))?;
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ids[i],
                    sequence: seq[i],
                    log_time: t_ns,
                    publish_time: t_ns,
                },
                &data,
            )
            .map_err(m)?;
            seq[i] += 1;
            written += 1;
            Ok::<(), RecordError>(())
        };
    let stopped = loop {
        match rx.recv() {
            Ok(Msg::Sample(s)) => {
                let t_ns = if s.t_s.is_finite() && s.t_s > 0.0 {
                    (s.t_s * 1e9).round() as u64
                } else {
                    0
                };
                last_t = last_t.max(t_ns);
                let d = dropped.load(Ordering::Relaxed);
                for (i, v) in messages(&s, &info.phases, d) {
                    put(&mut w, i, t_ns, &v)?;
                }
                cycles += 1;
            }
            Ok(Msg::End(stopped)) => break stopped,
            // The recorder was dropped without finish: stop, the file is removed.
            Err(_) => {
                return Err(RecordError::Writer {
                    path: tmp.display().to_string(),
                    message: "the recording was abandoned".into(),
                });
            }
        }
    };
    let end = serde_json::json!({
        "cycles": cycles,
        "dropped": dropped.load(Ordering::Relaxed),
        "stopped": stopped,
    });
    put(&mut w, ALL.len() - 1, last_t, &end)?;
    w.finish().map_err(m)?;
    Ok((cycles, written))
}
