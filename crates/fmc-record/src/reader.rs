//! [`Recording`]: reading a recording back — its topics, counts and duration, and a topic
//! as CSV.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::error::RecordError;

/// The largest recording [`Recording::open`] reads, bytes (4 GiB).
pub const MAX_RECORDING_BYTES: u64 = 4 << 30;

/// One topic of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    /// The topic.
    pub topic: String,
    /// Its schema's name.
    pub schema: String,
    /// Its messages' encoding.
    pub encoding: String,
    /// How many messages it has.
    pub messages: u64,
    /// Log time of the first and the last, ns.
    pub first_ns: u64,
    /// See `first_ns`.
    pub last_ns: u64,
}

/// A recording read into memory.
#[derive(Debug, Clone)]
pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
    topics: Vec<TopicInfo>,
    metadata: BTreeMap<String, String>,
}

impl Recording {
    /// Reads and indexes the recording at `path`.
    ///
    /// # Errors
    /// [`RecordError::Io`] (missing, unreadable, larger than [`MAX_RECORDING_BYTES`]),
    /// [`RecordError::Mcap`] (not MCAP, truncated).
    pub fn open(path: &Path) -> Result<Recording, RecordError> {
        let io = |m: String| RecordError::Io {
            path: path.display().to_string(),
            message: m,
        };
        let len = std::fs::metadata(path)
            .map_err(|e| io(e.to_string()))?
            .len();
        if len > MAX_RECORDING_BYTES {
            return Err(io(format!(
                "{len} bytes is more than the {MAX_RECORDING_BYTES} this reader takes"
            )));
        }
        let bytes = std::fs::read(path).map_err(|e| io(e.to_string()))?;
        let mcap_err = |e: mcap::McapError| RecordError::Mcap {
            path: path.display().to_string(),
            message: e.to_string(),
        };
        let mut by_topic: BTreeMap<String, TopicInfo> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).map_err(mcap_err)? {
            let m = m.map_err(mcap_err)?;
            let e = by_topic
                .entry(m.channel.topic.clone())
                .or_insert_with(|| TopicInfo {
                    topic: m.channel.topic.clone(),
                    schema: m
                        .channel
                        .schema
                        .as_ref()
                        .map_or(String::new(), |s| s.name.clone()),
                    encoding: m.channel.message_encoding.clone(),
                    messages: 0,
                    first_ns: m.log_time,
                    last_ns: m.log_time,
                });
            e.messages += 1;
            e.first_ns = e.first_ns.min(m.log_time);
            e.last_ns = e.last_ns.max(m.log_time);
        }
        let mut metadata = BTreeMap::new();
        if let Ok(Some(s)) = mcap::Summary::read(&bytes) {
            for idx in &s.metadata_indexes {
                if let Ok(md) = mcap::read::metadata(&bytes, idx) {
                    for (k, v) in md.metadata {
                        metadata.insert(format!("{}.{k}", md.name), v);
                    }
                }
            }
        }
        Ok(Recording {
            path: path.to_path_buf(),
            bytes,
            topics: by_topic.into_values().collect(),
            metadata,
        })
    }

    /// The topics, by name.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// One topic.
    pub fn topic(&self, topic: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.topic == topic)
    }

    /// The run's metadata (`fmc.run.task`, `fmc.run.backend`, ...).
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// From the first message to the last, s.
    pub fn duration_s(&self) -> f64 {
        let first = self.topics.iter().map(|t| t.first_ns).min().unwrap_or(0);
        let last = self.topics.iter().map(|t| t.last_ns).max().unwrap_or(0);
        (last - first) as f64 * 1e-9
    }

    /// The messages of `topic` as JSON, in log-time order.
    ///
    /// # Errors
    /// [`RecordError::Message`] for a message that is not JSON; [`RecordError::Mcap`].
    pub fn messages(&self, topic: &str) -> Result<Vec<(u64, Value)>, RecordError> {
        let mcap_err = |e: mcap::McapError| RecordError::Mcap {
            path: self.path.display().to_string(),
            message: e.to_string(),
        };
        let mut out = Vec::new();
        for m in mcap::MessageStream::new(&self.bytes).map_err(mcap_err)? {
            let m = m.map_err(mcap_err)?;
            if m.channel.topic != topic {
                continue;
            }
            let v: Value = serde_json::from_slice(&m.data).map_err(|e| RecordError::Message {
                path: self.path.display().to_string(),
                topic: topic.to_string(),
                message: e.to_string(),
            })?;
            out.push((m.log_time, v));
        }
        out.sort_by_key(|(t, _)| *t);
        Ok(out)
    }

    /// `topic` as CSV: a `log_time_s` column, then one column per JSON field (nested
    /// objects as `a.b`, arrays as `name_1`, `name_2`, … counted from 1), the field names
    /// as recorded (each ends in its unit); empty cells for `null`.
    ///
    /// # Errors
    /// As [`Recording::messages`]; [`RecordError::Message`] for an unknown topic.
    pub fn csv(&self, topic: &str) -> Result<String, RecordError> {
        if self.topic(topic).is_none() {
            return Err(RecordError::Message {
                path: self.path.display().to_string(),
                topic: topic.to_string(),
                message: format!(
                    "no such topic (topics: {})",
                    self.topics
                        .iter()
                        .map(|t| t.topic.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        let rows = self.messages(topic)?;
        let mut header: Vec<String> = Vec::new();
        let mut flat_rows = Vec::with_capacity(rows.len());
        for (t, v) in &rows {
            let mut flat = Vec::new();
            flatten("", v, &mut flat);
            for (k, _) in &flat {
                if !header.contains(k) {
                    header.push(k.clone());
                }
            }
            flat_rows.push((*t, flat));
        }
        let mut s = String::from("log_time_s");
        for h in &header {
            s.push(',');
            s.push_str(h);
        }
        s.push('\n');
        for (t, flat) in flat_rows {
            s.push_str(&format!("{:.9}", t as f64 * 1e-9));
            for h in &header {
                s.push(',');
                if let Some((_, v)) = flat.iter().find(|(k, _)| k == h) {
                    s.push_str(v);
                }
            }
            s.push('\n');
        }
        Ok(s)
    }
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                flatten(&key(k), x, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}_{}", i + 1), x, out);
            }
        }
        Value::Null => out.push((prefix.to_string(), String::new())),
        Value::String(s) => out.push((prefix.to_string(), s.replace([',', '\n'], " "))),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

/// What `fmc log info` shows of a recording ([`Recording::info`]): its file, duration,
/// metadata and topics, as text ([`std::fmt::Display`]) or as the JSON document
/// `fmc/log-info/v1` ([`RecordingInfo::to_json`]).
#[derive(Debug, Clone, Copy)]
pub struct RecordingInfo<'a>(&'a Recording);

impl Recording {
    /// The recording's [`RecordingInfo`].
    pub fn info(&self) -> RecordingInfo<'_> {
        RecordingInfo(self)
    }
}

impl RecordingInfo<'_> {
    /// The JSON document `fmc/log-info/v1`: `file`, `duration_s`, `metadata` and per
    /// topic its name, schema, encoding, message count and first/last log time, s.
    pub fn to_json(&self) -> Value {
        let r = self.0;
        let topics: Vec<Value> = r
            .topics()
            .iter()
            .map(|t| {
                serde_json::json!({
                    "topic": t.topic, "schema": t.schema, "encoding": t.encoding,
                    "messages": t.messages,
                    "first_s": t.first_ns as f64 * 1e-9, "last_s": t.last_ns as f64 * 1e-9,
                })
            })
            .collect();
        serde_json::json!({
            "schema": "fmc/log-info/v1",
            "file": r.path.display().to_string(),
            "duration_s": r.duration_s(),
            "metadata": r.metadata(),
            "topics": topics,
        })
    }
}

impl std::fmt::Display for RecordingInfo<'_> {
    /// The file and duration, the metadata one key a line, then one line a topic.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = self.0;
        writeln!(f, "{}: {:.3} s", r.path.display(), r.duration_s())?;
        for (k, v) in r.metadata() {
            writeln!(f, "  {k:<22} {v}")?;
        }
        writeln!(
            f,
            "  {:<22} {:>9}  {:<22} schema",
            "topic", "messages", "first .. last (s)"
        )?;
        for t in r.topics() {
            let span = format!(
                "{:.3} .. {:.3}",
                t.first_ns as f64 * 1e-9,
                t.last_ns as f64 * 1e-9
            );
            writeln!(
                f,
                "  {:<22} {:>9}  {:<22} {}",
                t.topic, t.messages, span, t.schema
            )?;
        }
        Ok(())
    }
}
