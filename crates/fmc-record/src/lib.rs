//! Recordings of control runs: every cycle of a run written to an [MCAP] file that
//! Foxglove, the `mcap` command-line tool and Python's `mcap` reader open, with
//! JSON-schema-encoded channels documented in `docs/recording.md`.
//!
//! * [`Recorder`]: the writer. The control loop hands it one [`CycleSample`] per cycle
//!   ([`Recorder::record`]): a `Copy` value pushed into a bounded queue, never blocking and
//!   never allocating on the loop's thread; a full queue drops the sample and counts it
//!   (the count is recorded). A writer thread turns samples into messages. The file is
//!   written under a temporary name and renamed into place by [`Recorder::finish`]: a run
//!   that dies leaves no file that looks complete.
//! * [`Recording`]: the reader behind `fmc log info` (topics, counts, duration) and
//!   `fmc log export --topic T --csv` (one row per message, unit-suffixed headers).
//! * [`CHANNELS`], [`messages`], [`run_end`]: the channels (topic, schema name, JSON
//!   Schema) and how a sample becomes their JSON messages, which the live view
//!   (`fmc-live`) serves as they are recorded.
//!
//! [MCAP]: https://mcap.dev
//!
//! ```
//! use fmc_record::{CycleSample, Recorder, RunInfo, Recording};
//! let dir = std::env::temp_dir().join(format!("fmc-record-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("run.mcap");
//! let info = RunInfo { task: "demo".into(), backend: "sim".into(), phases: vec!["contact".into()], rate_hz: 100.0 };
//! let rec = Recorder::create(&path, &info, 64)?;
//! for k in 0..10 {
//!     let mut s = CycleSample::new(k, k as f64 * 0.01);
//!     s.wrench[2] = 5.0;
//!     rec.record(&s);
//! }
//! let summary = rec.finish(None)?;
//! assert_eq!(summary.cycles, 10);
//! let r = Recording::open(&path)?;
//! assert_eq!(r.topic("/fmc/wrench").map(|t| t.messages), Some(10));
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod error;
mod reader;
mod sample;
mod schema;
mod writer;

pub use error::RecordError;
pub use reader::{MAX_RECORDING_BYTES, Recording, RecordingInfo, TopicInfo};
pub use sample::{CycleSample, MAX_JOINTS};
pub use schema::{CHANNELS, RUN_END_CHANNEL, TOPICS, Topic, messages, run_end};
pub use writer::{Recorder, RecordingSummary, RunInfo};
