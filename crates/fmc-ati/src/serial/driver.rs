//! The serial F/T controller driver: port I/O over the pure codec of [`super::codec`].

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use fmc_devices::{
    AnyClock, Clock, ErrorType, ForceTorqueSensor, StatusFlags, WrenchFrame, WrenchSample,
};
use serialport::{ClearBuffer, DataBits, FlowControl, Parity, SerialPort, StopBits};

use super::codec::{
    self, CR, CTRL_T, CTRL_W, Checksum, Command, Framed, LF, PROMPT, RawRecord, RecordError,
    RecordFramer, RecordMode,
};
use crate::calibration::Calibration;
use crate::error::AtiError;

/// How a polled read asks for a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PollCommand {
    /// `QR<CR>`: echo, record, prompt (reference 1.3).
    #[default]
    QueryRecord,
    /// ^T: the record alone, "minimal handshaking" (reference 1.2).
    CtrlT,
}

/// Settings of the serial driver.
#[derive(Debug, Clone)]
pub struct SerialConfig {
    /// Counts per unit (from the transducer's calibration certificate).
    pub calibration: Calibration,
    /// ASCII or binary records (`CD A` / `CD B`).
    pub mode: RecordMode,
    /// Checksum of binary records (`CD E` unless [`Checksum::Off`]).
    pub checksum: Checksum,
    /// Send LF after CR (`CL 1`, the controller's default).
    pub line_feed: bool,
    /// The controller's own moving average (`SA n`, 0 = off).
    pub device_average: u16,
    /// Deadline for a reply, a record or a prompt (an OS timeout: the host's monotonic
    /// clock).
    pub timeout: Duration,
    /// How polled reads ask for a record.
    pub poll: PollCommand,
    /// The clock every sample is stamped with ([`WrenchSample::timestamp`]: when its
    /// record was complete). Default: a wall clock whose origin is the configuration's
    /// creation.
    pub clock: AnyClock,
}

impl SerialConfig {
    /// ASCII records, CL 1, no device averaging, 500 ms timeout, `QR` polling, a wall
    /// clock.
    pub fn new(calibration: Calibration) -> Self {
        Self {
            calibration,
            mode: RecordMode::Ascii,
            checksum: Checksum::Sum8,
            line_feed: true,
            device_average: 0,
            timeout: Duration::from_millis(500),
            poll: PollCommand::QueryRecord,
            clock: AnyClock::wall(),
        }
    }

    /// The same with samples stamped on `clock`.
    #[must_use]
    pub fn with_clock(mut self, clock: impl Into<AnyClock>) -> Self {
        self.clock = clock.into();
        self
    }

    /// The same with binary records.
    #[must_use]
    pub fn binary(mut self, checksum: Checksum) -> Self {
        self.mode = RecordMode::Binary;
        self.checksum = checksum;
        self
    }
}

/// Counters of the serial driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SerialStats {
    /// Valid records received.
    pub records: u64,
    /// Records dropped as malformed (bad field, bad length, runaway line).
    pub invalid_records: u64,
    /// Binary records dropped for a wrong checksum.
    pub checksum_errors: u64,
    /// Non-record text lines seen in a stream (echoes, messages).
    pub text_lines: u64,
    /// Records with a non-zero status.
    pub status_errors: u64,
    /// Reads that timed out.
    pub timeouts: u64,
}

/// The ATI stand-alone F/T controller over RS-232 (thesis section 3.1.2: 38400 baud),
/// polled: each [`ForceTorqueSensor::read`] asks for one record ([`PollCommand`]).
/// [`SerialFt::start_stream`] turns it into a [`SerialFtStream`].
///
/// The line is 8N1 without flow control (reference 1.1 \[H\]). [`SerialFt::initialize`]
/// (run by the constructors) recovers from any state: CR (stops a stream), 20 ms, flush,
/// then `CL`, `CD A|B`, `CD R`, `CD E|U` (binary), `SA n`.
pub struct SerialFt {
    port: Box<dyn SerialPort>,
    config: SerialConfig,
    buf: [u8; 512],
    pos: usize,
    len: usize,
    sequence: u64,
    stats: SerialStats,
}

impl core::fmt::Debug for SerialFt {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialFt")
            .field("port", &self.port.name())
            .field("config", &self.config)
            .field("stats", &self.stats)
            .finish()
    }
}

impl SerialFt {
    /// Opens `path` at `baud`, 8N1, and initialises the controller.
    ///
    /// # Errors
    /// [`AtiError::Io`] if the port cannot be opened; any error of
    /// [`SerialFt::initialize`].
    pub fn open(path: &str, baud: u32, config: SerialConfig) -> Result<Self, AtiError> {
        config.calibration.validate()?;
        let port = serialport::new(path, baud)
            .data_bits(DataBits::Eight)
            .parity(Parity::None)
            .stop_bits(StopBits::One)
            .flow_control(FlowControl::None)
            .timeout(config.timeout)
            .open()
            .map_err(|e| AtiError::Io {
                context: "opening the serial port",
                source: e.into(),
            })?;
        Self::from_port(port, config)
    }

    /// Wraps an open port (e.g. one end of `serialport::TTYPort::pair`) and initialises
    /// the controller.
    ///
    /// # Errors
    /// As [`SerialFt::initialize`].
    pub fn from_port(port: Box<dyn SerialPort>, config: SerialConfig) -> Result<Self, AtiError> {
        config.calibration.validate()?;
        let mut s = Self {
            port,
            config,
            buf: [0; 512],
            pos: 0,
            len: 0,
            sequence: 0,
            stats: SerialStats::default(),
        };
        s.initialize()?;
        Ok(s)
    }

    /// Brings the controller to a known state and applies the configuration.
    ///
    /// # Errors
    /// [`AtiError::Timeout`] if it does not answer; [`AtiError::Reply`] if it refuses a
    /// setup command.
    pub fn initialize(&mut self) -> Result<(), AtiError> {
        self.write_all(&[CR])?;
        std::thread::sleep(Duration::from_millis(20));
        self.drain_quiet(Duration::from_millis(30))?;
        let (line_feed, mode, checksum, average) = (
            self.config.line_feed,
            self.config.mode,
            self.config.checksum,
            self.config.device_average,
        );
        self.command(Command::LineFeed(line_feed))?;
        self.command(Command::OutputMode(mode))?;
        self.command(Command::Resolved)?;
        if mode == RecordMode::Binary {
            self.command(Command::ChecksumByte(checksum != Checksum::Off))?;
        }
        self.command(Command::Average(average))?;
        tracing::debug!(?mode, ?checksum, "F/T controller initialised");
        Ok(())
    }

    /// Warm-starts the controller (^W, like its reset button) and initialises it again.
    ///
    /// # Errors
    /// As [`SerialFt::initialize`].
    pub fn warm_start(&mut self) -> Result<(), AtiError> {
        self.write_all(&[CTRL_W])?;
        std::thread::sleep(Duration::from_millis(50));
        self.initialize()
    }

    /// The configuration.
    pub fn config(&self) -> &SerialConfig {
        &self.config
    }

    /// The counters.
    pub fn stats(&self) -> SerialStats {
        self.stats
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<(), AtiError> {
        let t = self.config.timeout;
        self.port
            .write_all(bytes)
            .and_then(|()| self.port.flush())
            .map_err(|e| AtiError::io("writing to the controller", e, t))
    }

    /// The next byte before `deadline`.
    fn next_byte(&mut self, deadline: Instant, what: &'static str) -> Result<u8, AtiError> {
        if self.pos < self.len {
            self.pos += 1;
            return Ok(self.buf[self.pos - 1]);
        }
        loop {
            let now = Instant::now();
            if now >= deadline {
                self.stats.timeouts += 1;
                return Err(AtiError::Timeout {
                    what,
                    after: self.config.timeout,
                });
            }
            let _ = self.port.set_timeout(deadline - now);
            match self.port.read(&mut self.buf) {
                Ok(0) => {
                    return Err(AtiError::Io {
                        context: "reading from the controller",
                        source: std::io::ErrorKind::UnexpectedEof.into(),
                    });
                }
                Ok(n) => {
                    self.len = n;
                    self.pos = 1;
                    return Ok(self.buf[0]);
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => {
                    return Err(AtiError::io(
                        "reading from the controller",
                        e,
                        self.config.timeout,
                    ));
                }
            }
        }
    }

    /// Refills the input buffer with what the port has now, without waiting: the number
    /// of bytes read (0: none there).
    fn fill_now(&mut self) -> Result<usize, AtiError> {
        // Ask the OS first: a read that finds nothing makes an error value, and the port's
        // timeout error allocates.
        match self.port.bytes_to_read() {
            Ok(0) => return Ok(0),
            Ok(_) => {}
            Err(e) => {
                return Err(AtiError::Io {
                    context: "reading from the controller",
                    source: e.into(),
                });
            }
        }
        let _ = self.port.set_timeout(Duration::ZERO);
        match self.port.read(&mut self.buf) {
            Ok(0) => Err(AtiError::Io {
                context: "reading from the controller",
                source: std::io::ErrorKind::UnexpectedEof.into(),
            }),
            Ok(n) => {
                self.len = n;
                self.pos = 0;
                Ok(n)
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(AtiError::io(
                "reading from the controller",
                e,
                self.config.timeout,
            )),
        }
    }

    /// Discards input until nothing arrives for `quiet`.
    fn drain_quiet(&mut self, quiet: Duration) -> Result<(), AtiError> {
        self.pos = self.len;
        let limit = Instant::now() + self.config.timeout.max(Duration::from_millis(200)) * 4;
        loop {
            match self.next_byte(Instant::now() + quiet, "quiet line") {
                Ok(_) => {
                    self.pos = self.len;
                    if Instant::now() > limit {
                        return Err(AtiError::Timeout {
                            what: "the line to go quiet",
                            after: self.config.timeout,
                        });
                    }
                }
                Err(AtiError::Timeout { .. }) => {
                    self.stats.timeouts = self.stats.timeouts.saturating_sub(1);
                    let _ = self.port.clear(ClearBuffer::Input);
                    return Ok(());
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Drops buffered input (a late reply after a failure).
    fn flush_input(&mut self) {
        self.pos = self.len;
        let _ = self.port.clear(ClearBuffer::Input);
    }

    /// Reads up to and including the prompt; returns the text before it.
    fn read_to_prompt(&mut self, deadline: Instant, out: &mut Vec<u8>) -> Result<(), AtiError> {
        loop {
            let b = self.next_byte(deadline, "the controller's prompt")?;
            if b == PROMPT {
                return Ok(());
            }
            if out.len() < 4096 {
                out.push(b);
            }
        }
    }

    /// Sends a command given as text (without CR) and returns the reply text between the
    /// echo and the prompt, trimmed (empty for most commands; the list for `TL`, ...).
    ///
    /// # Errors
    /// [`AtiError::Timeout`] without a prompt; [`AtiError::Config`] for a command with
    /// control characters.
    pub fn command_text(&mut self, command: &str) -> Result<String, AtiError> {
        if command.bytes().any(|b| b.is_ascii_control()) {
            return Err(AtiError::Config(format!(
                "command {command:?} has control characters"
            )));
        }
        self.flush_input();
        let mut line = Vec::with_capacity(command.len() + 1);
        line.extend_from_slice(command.as_bytes());
        line.push(CR);
        self.write_all(&line)?;
        let mut reply = Vec::new();
        self.read_to_prompt(Instant::now() + self.config.timeout, &mut reply)?;
        Ok(strip_echo(&reply, command.as_bytes()))
    }

    /// Sends a setup command and checks that the controller answers with nothing but its
    /// echo and the prompt.
    ///
    /// # Errors
    /// [`AtiError::Reply`] if it answers with text (an error message); timeouts.
    pub fn command(&mut self, command: Command) -> Result<(), AtiError> {
        let mut b = [0u8; 16];
        let n = command.encode(&mut b).unwrap_or(0);
        let text = String::from_utf8_lossy(&b[..n.saturating_sub(1)]).into_owned();
        let reply = self.command_text(&text)?;
        if reply.is_empty() {
            Ok(())
        } else {
            Err(AtiError::Reply {
                command: text,
                reply,
            })
        }
    }

    /// Biases the controller now (`SB`, pushed on its 3-deep bias stack).
    ///
    /// # Errors
    /// As [`SerialFt::command`].
    pub fn device_bias(&mut self) -> Result<(), AtiError> {
        self.command(Command::Bias)
    }

    /// Drops the controller's last bias (`SU`).
    ///
    /// # Errors
    /// As [`SerialFt::command`].
    pub fn device_unbias(&mut self) -> Result<(), AtiError> {
        self.command(Command::Unbias)
    }

    /// Clears the controller's biases (`SZ`).
    ///
    /// # Errors
    /// As [`SerialFt::command`].
    pub fn clear_device_bias(&mut self) -> Result<(), AtiError> {
        self.command(Command::ClearBias)
    }

    fn sample(&mut self, rec: &RawRecord) -> WrenchSample {
        self.sequence += 1;
        self.stats.records += 1;
        let mut status = StatusFlags::OK;
        if rec.status != 0 {
            status.insert(StatusFlags::DEVICE_ERROR);
            self.stats.status_errors += 1;
        }
        if rec
            .counts
            .iter()
            .any(|&c| c >= i32::from(i16::MAX) || c <= i32::from(i16::MIN))
        {
            status.insert(StatusFlags::SATURATED);
        }
        WrenchSample {
            wrench: self.config.calibration.to_si(&rec.counts),
            frame: WrenchFrame::Sensor,
            sequence: self.sequence,
            timestamp: self.config.clock.now(),
            status,
            device_status: u32::from(rec.status),
        }
    }

    fn count(&mut self, e: &RecordError) {
        match e {
            RecordError::Checksum { .. } => self.stats.checksum_errors += 1,
            _ => self.stats.invalid_records += 1,
        }
    }

    /// One polled record, whatever its status.
    ///
    /// # Errors
    /// [`AtiError::Timeout`]; [`AtiError::Record`] for a malformed or missing record (the
    /// input is flushed so the next query starts clean).
    pub fn query_raw(&mut self) -> Result<WrenchSample, AtiError> {
        self.flush_input();
        let r = self.query_record();
        match r {
            Ok(rec) => Ok(self.sample(&rec)),
            Err(e) => {
                if let AtiError::Record(re) = &e {
                    self.count(re);
                }
                self.flush_input();
                Err(e)
            }
        }
    }

    fn query_record(&mut self) -> Result<RawRecord, AtiError> {
        let deadline = Instant::now() + self.config.timeout;
        match (self.config.poll, self.config.mode) {
            (PollCommand::QueryRecord, RecordMode::Ascii) => {
                self.write_all(b"QR\r")?;
                let mut reply = Vec::with_capacity(128);
                self.read_to_prompt(deadline, &mut reply)?;
                let body = strip_echo(&reply, b"QR");
                let line = body
                    .lines()
                    .map(str::trim)
                    .find(|l| !l.is_empty())
                    .unwrap_or("");
                Ok(codec::parse_ascii_record(line.as_bytes())?)
            }
            (PollCommand::QueryRecord, RecordMode::Binary) => {
                self.write_all(b"QR\r")?;
                // Echo "QR", CR, LF (under CL 1), then the record, ACK, CR, LF, prompt.
                self.expect_echo(b"QR", deadline)?;
                let rec = self.read_binary(deadline)?;
                let mut tail = Vec::new();
                self.read_to_prompt(deadline, &mut tail)?;
                rec
            }
            (PollCommand::CtrlT, RecordMode::Ascii) => {
                self.write_all(&[CTRL_T])?;
                let mut line = Vec::with_capacity(64);
                loop {
                    let b = self.next_byte(deadline, "a record")?;
                    if b == CR || b == LF {
                        if !line.is_empty() {
                            break;
                        }
                    } else if line.len() <= codec::MAX_ASCII_LINE {
                        line.push(b);
                    }
                }
                Ok(codec::parse_ascii_record(&line)?)
            }
            (PollCommand::CtrlT, RecordMode::Binary) => {
                self.write_all(&[CTRL_T])?;
                self.read_binary(deadline)?
            }
        }
    }

    fn expect_echo(&mut self, echo: &[u8], deadline: Instant) -> Result<(), AtiError> {
        let mut seen = 0usize;
        loop {
            let b = self.next_byte(deadline, "the command echo")?;
            if b == CR {
                break;
            }
            seen += 1;
            if seen > 2 * echo.len() + 8 {
                return Err(RecordError::TooLong.into());
            }
        }
        if self.config.line_feed {
            let b = self.next_byte(deadline, "the command echo")?;
            if b != LF {
                return Err(RecordError::Empty.into());
            }
        }
        Ok(())
    }

    fn read_binary(&mut self, deadline: Instant) -> Result<Result<RawRecord, AtiError>, AtiError> {
        let n = self.config.checksum.record_len();
        let mut rec = [0u8; 14];
        for slot in rec.iter_mut().take(n) {
            *slot = self.next_byte(deadline, "a binary record")?;
        }
        Ok(codec::parse_binary_record(&rec[..n], self.config.checksum).map_err(AtiError::from))
    }

    /// Starts streaming (`QS`): records flow until [`SerialFtStream::stop`].
    ///
    /// # Errors
    /// Timeouts or I/O errors sending the command; the driver is returned in the error
    /// case only through a fresh [`SerialFt::open`].
    pub fn start_stream(mut self) -> Result<SerialFtStream, AtiError> {
        self.flush_input();
        self.write_all(b"QS\r")?;
        let deadline = Instant::now() + self.config.timeout;
        self.expect_echo(b"QS", deadline)?;
        let framer = RecordFramer::new(self.config.mode, self.config.checksum);
        tracing::debug!("F/T controller streaming");
        Ok(SerialFtStream {
            inner: Some(self),
            framer,
        })
    }
}

/// The text between the echo of `command` and the prompt, trimmed.
fn strip_echo(reply: &[u8], command: &[u8]) -> String {
    let text = String::from_utf8_lossy(reply);
    let t = text.trim_start_matches(['\r', '\n']);
    let cmd = String::from_utf8_lossy(command);
    let rest = match t.get(..cmd.len()) {
        Some(head) if head.eq_ignore_ascii_case(&cmd) => &t[cmd.len()..],
        _ => t,
    };
    rest.trim().to_string()
}

impl ErrorType for SerialFt {
    type Error = AtiError;
}

impl ForceTorqueSensor for SerialFt {
    /// One polled record; an error status is [`AtiError::Status`].
    fn read(&mut self) -> Result<WrenchSample, AtiError> {
        let s = self.query_raw()?;
        check_status(s)
    }
}

fn check_status(s: WrenchSample) -> Result<WrenchSample, AtiError> {
    if s.status.is_error() {
        Err(AtiError::Status {
            sample: Box::new(s),
        })
    } else {
        Ok(s)
    }
}

/// The controller streaming records (`QS`). Malformed records and checksum failures are
/// dropped and counted ([`SerialStats`]), and the framer resynchronises; a stall is an
/// [`AtiError::Timeout`] after the configured timeout. Dropping the stream sends CR, which
/// stops the controller; [`SerialFtStream::stop`] also waits for the prompt and gives the
/// polled driver back.
///
/// [`ForceTorqueSensor::try_read`] returns the whole records already received (buffered
/// in the driver or readable from the port without waiting), oldest first, and `Ok(None)`
/// when there is none; a partial record stays in the framer for the next call. Records
/// carry no sequence number on the wire: the driver numbers them as they arrive.
pub struct SerialFtStream {
    inner: Option<SerialFt>,
    framer: RecordFramer,
}

impl core::fmt::Debug for SerialFtStream {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialFtStream")
            .field("inner", &self.inner)
            .finish()
    }
}

impl SerialFtStream {
    /// The counters.
    pub fn stats(&self) -> SerialStats {
        self.inner.as_ref().map(SerialFt::stats).unwrap_or_default()
    }

    /// The next streamed record, whatever its status.
    ///
    /// # Errors
    /// [`AtiError::Timeout`] when no valid record arrives within the timeout (a stall);
    /// I/O errors.
    pub fn read_raw(&mut self) -> Result<WrenchSample, AtiError> {
        let Self { inner, framer } = self;
        let d = inner
            .as_mut()
            .ok_or_else(|| AtiError::Config("stream already stopped".into()))?;
        if let Some(r) = framer.take_ready() {
            return Ok(d.sample(&r));
        }
        let deadline = Instant::now() + d.config.timeout;
        loop {
            let b = d.next_byte(deadline, "a streamed record")?;
            if let Some(s) = frame(d, framer, b) {
                return Ok(s);
            }
        }
    }

    /// The next whole record already received, whatever its status, without waiting:
    /// `Ok(None)` when no whole record is buffered or readable now.
    ///
    /// # Errors
    /// I/O errors (the port closed).
    pub fn try_read_raw(&mut self) -> Result<Option<WrenchSample>, AtiError> {
        let Self { inner, framer } = self;
        let d = inner
            .as_mut()
            .ok_or_else(|| AtiError::Config("stream already stopped".into()))?;
        if let Some(r) = framer.take_ready() {
            return Ok(Some(d.sample(&r)));
        }
        loop {
            while d.pos < d.len {
                let b = d.buf[d.pos];
                d.pos += 1;
                if let Some(s) = frame(d, framer, b) {
                    return Ok(Some(s));
                }
            }
            if d.fill_now()? == 0 {
                return Ok(None);
            }
        }
    }

    /// Stops the stream (CR), waits for the controller to go quiet after its prompt, and
    /// returns the polled driver.
    ///
    /// # Errors
    /// I/O errors; [`AtiError::Timeout`] if the controller keeps sending.
    pub fn stop(mut self) -> Result<SerialFt, AtiError> {
        let mut d = self
            .inner
            .take()
            .ok_or_else(|| AtiError::Config("stream already stopped".into()))?;
        d.write_all(&[CR])?;
        d.drain_quiet(Duration::from_millis(40))?;
        tracing::debug!("F/T controller stream stopped");
        Ok(d)
    }
}

/// Feeds one byte to the framer: a sample when it completes a record; malformed records
/// and text lines are counted.
fn frame(d: &mut SerialFt, framer: &mut RecordFramer, b: u8) -> Option<WrenchSample> {
    match framer.push(b) {
        Some(Framed::Record(r)) => return Some(d.sample(&r)),
        Some(Framed::Invalid(e)) => {
            d.count(&e);
            tracing::trace!(error = %e, "dropped a malformed record");
        }
        Some(Framed::Text) => d.stats.text_lines += 1,
        None => {}
    }
    None
}

impl Drop for SerialFtStream {
    fn drop(&mut self) {
        if let Some(d) = self.inner.as_mut() {
            let _ = d.write_all(&[CR]);
        }
    }
}

impl ErrorType for SerialFtStream {
    type Error = AtiError;
}

impl ForceTorqueSensor for SerialFtStream {
    /// The next streamed record; an error status is [`AtiError::Status`].
    fn read(&mut self) -> Result<WrenchSample, AtiError> {
        let s = self.read_raw()?;
        check_status(s)
    }

    /// The next whole record already received ([`SerialFtStream::try_read_raw`]); an
    /// error status is [`AtiError::Status`].
    fn try_read(&mut self) -> Result<Option<WrenchSample>, AtiError> {
        self.try_read_raw()?.map(check_status).transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn echo_is_stripped_from_replies() {
        assert_eq!(strip_echo(b"SB\r\n", b"SB"), "");
        assert_eq!(strip_echo(b"\r\nTL\r\n0 sensor\r\n", b"TL"), "0 sensor");
        assert_eq!(strip_echo(b"xx\r\nError\r\n", b"QQ"), "xx\r\nError");
    }
}
