//! The live view of a control run: the channels of a recording (`fmc-record`: the same
//! topics, JSON Schema schemas and JSON messages) served over the [Foxglove WebSocket
//! protocol] (subprotocol `foxglove.websocket.v1`) while the run goes on, so that
//! Foxglove, or any client of the protocol, plots force, reference and pose as they
//! happen. `docs/recording.md` ("Live view") is the user's side.
//!
//! * [`LiveServer::start`] listens and starts the server thread; every client gets
//!   `serverInfo` and `advertise` (every channel), then `messageData` frames of the
//!   channels it subscribed to. At the end ([`LiveServer::finish`]) the run's end goes
//!   out on `/fmc/run` and every client is closed.
//! * The loop's side is [`LiveServer::publish`]: a `Copy` [`fmc_record::CycleSample`]
//!   pushed into a bounded queue allocated at start, never blocking, never allocating; a
//!   full queue drops the sample and counts it. The server thread encodes the messages
//!   (only those someone subscribed to) and writes them on non-blocking sockets.
//! * Limits ([`LiveConfig`]): a cap on clients (one past it is told why with a `status`
//!   error and closed), a bounded buffer per client (a slow client's frames past it are
//!   dropped and counted), a write time-out (a client that takes nothing for that long is
//!   disconnected). A malformed client message gets a `status` error; nothing a client
//!   sends stops the server.
//!
//! [Foxglove WebSocket protocol]: https://github.com/foxglove/ws-protocol
//!
//! ```no_run
//! use fmc_live::{LiveConfig, LiveServer};
//! use fmc_record::{CycleSample, RunInfo};
//! let info = RunInfo { task: "demo".into(), backend: "sim".into(), phases: vec!["contact".into()], rate_hz: 100.0 };
//! let live = LiveServer::start(&LiveConfig::new("127.0.0.1:8765".parse()?), &info)?;
//! live.wait_for_subscriber(std::time::Duration::from_secs(10));
//! for k in 0..100 {
//!     live.publish(&CycleSample::new(k, k as f64 * 0.01));
//!     std::thread::sleep(std::time::Duration::from_millis(10));
//! }
//! let summary = live.finish(None)?;
//! assert!(summary.cycles <= 100);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod protocol;
mod server;

pub use protocol::{MESSAGE_DATA_HEADER, OP_MESSAGE_DATA, SUBPROTOCOL};
pub use server::{LiveConfig, LiveError, LiveServer, LiveSummary};
