//! A simulated F/T controller on a pseudo-terminal: the same bytes as the real one
//! (reference 1.7's checklist), fed by any [`WrenchSource`].

use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use fmc_devices::SensorCapacity;
use fmc_math::nalgebra::Vector6;
use fmc_signal::MovingAverage6;
use serialport::{SerialPort, TTYPort};

use super::codec::{
    ACK, CR, CTRL_T, CTRL_W, Checksum, LF, PROMPT, RawRecord, RecordMode, encode_ascii_record,
    encode_binary_record,
};
use crate::calibration::Calibration;
use crate::error::AtiError;
use crate::sim::{NoiseModel, WireFaults, WrenchSource};

/// Settings of the simulated controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SerialSimConfig {
    /// Counts per unit of the simulated transducer.
    pub calibration: Calibration,
    /// Rated capacity (SI): beyond it the axis saturates (full-scale counts, non-zero
    /// status).
    pub capacity: SensorCapacity,
    /// Signal-to-noise ratio: noise σ = capacity / snr per axis (thesis: 75; at least
    /// [`NoiseModel::MIN_SNR`], or `f64::INFINITY` for none).
    pub snr: f64,
    /// Noise seed.
    pub seed: u64,
    /// The line's baud rate: output is throttled to 10 bits per byte at this rate.
    pub baud: u32,
    /// The controller's internal sample rate, Hz: an upper bound on the stream rate.
    pub sample_rate_hz: f64,
    /// The status code of a saturated record (\[?\] in the reference; any non-zero value).
    pub saturation_status: u16,
    /// Print a power-up banner.
    pub banner: bool,
}

impl SerialSimConfig {
    /// The thesis's set-up: Gamma capacity, SNR 75, 38400 baud, 600 Hz internal rate
    /// (section 3.1.2), [`Calibration::serial_simulator_default`].
    pub fn thesis() -> Self {
        Self {
            calibration: Calibration::serial_simulator_default(),
            capacity: SensorCapacity::thesis_gamma(),
            snr: NoiseModel::THESIS_SNR,
            seed: 1,
            baud: 38_400,
            sample_rate_hz: 600.0,
            saturation_status: 1,
            banner: true,
        }
    }
}

/// A running simulated controller. It serves the master side of a pseudo-terminal pair
/// from its own thread; clients open [`SerialSimulator::path`] (or take the slave end with
/// [`SerialSimulator::take_port`]). Dropping it stops the thread.
///
/// Behaviour (reference 1.7): echoes every character, answers CR with CR LF (CR alone
/// under `CL 0`) and a `>` prompt; keeps `CD A/B`, `CD E/U`, `CD R`, `CL`, `SA` (moving
/// average), `SB`/`SU`/`SZ` (3-deep bias stack); `QR` and ^T give one record, `QS` streams
/// until any byte arrives and then sends CR LF `>` (ACK CR LF `>` in binary mode); ^W
/// warm-starts; `CB` changes the throttle; an unknown command gets an `Error:` line.
pub struct SerialSimulator {
    path: String,
    faults: WireFaults,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    slave: Option<TTYPort>,
}

impl core::fmt::Debug for SerialSimulator {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialSimulator")
            .field("path", &self.path)
            .finish()
    }
}

impl SerialSimulator {
    /// Opens a pseudo-terminal pair and starts serving it.
    ///
    /// # Errors
    /// [`AtiError::Io`] if the OS gives no pseudo-terminal; [`AtiError::Config`] for a
    /// signal-to-noise ratio [`NoiseModel::check_snr`] refuses.
    pub fn spawn(
        config: SerialSimConfig,
        source: impl WrenchSource + 'static,
    ) -> Result<Self, AtiError> {
        NoiseModel::check_snr(config.snr)?;
        let (mut master, slave) = TTYPort::pair().map_err(|e| AtiError::Io {
            context: "opening a pseudo-terminal",
            source: e.into(),
        })?;
        let path = slave
            .name()
            .ok_or_else(|| AtiError::Config("pseudo-terminal has no name".into()))?;
        let _ = master.set_timeout(Duration::from_millis(5));
        let faults = WireFaults::new();
        let stop = Arc::new(AtomicBool::new(false));
        let mut state = SimState::new(config, Box::new(source), faults.clone());
        let stop2 = stop.clone();
        let thread = std::thread::Builder::new()
            .name("ati-serial-sim".into())
            .spawn(move || state.run(&mut master, &stop2))
            .map_err(|e| AtiError::Io {
                context: "starting the simulator thread",
                source: e,
            })?;
        Ok(Self {
            path,
            faults,
            stop,
            thread: Some(thread),
            slave: Some(slave),
        })
    }

    /// The device path clients open (e.g. `/dev/pts/3`).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The fault injector.
    pub fn faults(&self) -> WireFaults {
        self.faults.clone()
    }

    /// The slave end, for an in-process client (`Box::new(port)` into
    /// [`super::SerialFt::from_port`]). The simulator otherwise keeps it open so the
    /// pseudo-terminal survives clients coming and going.
    pub fn take_port(&mut self) -> Option<TTYPort> {
        self.slave.take()
    }

    /// Whether the serving thread is still running.
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for SerialSimulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct SimState {
    config: SerialSimConfig,
    source: Box<dyn WrenchSource>,
    faults: WireFaults,
    noise: NoiseModel,
    start: Instant,
    mode: RecordMode,
    checksum: bool,
    line_feed: bool,
    average: Option<MovingAverage6>,
    bias: Vec<Vector6<f64>>,
    streaming: bool,
    next_record: Instant,
    line_free: Instant,
    baud: u32,
    cmd: Vec<u8>,
    out: Vec<u8>,
}

impl SimState {
    fn new(config: SerialSimConfig, source: Box<dyn WrenchSource>, faults: WireFaults) -> Self {
        let now = Instant::now();
        Self {
            noise: NoiseModel::from_snr(&config.capacity, config.snr, config.seed),
            config,
            source,
            faults,
            start: now,
            mode: RecordMode::Ascii,
            checksum: false,
            line_feed: true,
            average: None,
            bias: Vec::with_capacity(3),
            streaming: false,
            next_record: now,
            line_free: now,
            baud: config.baud.max(1),
            cmd: Vec::with_capacity(64),
            out: Vec::with_capacity(256),
        }
    }

    fn warm_start(&mut self) {
        self.mode = RecordMode::Ascii;
        self.checksum = false;
        self.line_feed = true;
        self.average = None;
        self.bias.clear();
        self.streaming = false;
        self.cmd.clear();
        if self.config.banner {
            self.out
                .extend_from_slice(b"\r\nATI F/T Controller (fmc simulator)\r\n");
            self.newline_prompt();
        }
    }

    fn run(&mut self, port: &mut TTYPort, stop: &AtomicBool) {
        self.warm_start();
        let mut inbuf = [0u8; 256];
        while !stop.load(Ordering::Acquire) {
            self.flush(port, stop);
            let wait = if self.streaming {
                self.next_record
                    .saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(5))
            } else {
                Duration::from_millis(5)
            };
            let _ = port.set_timeout(wait.max(Duration::from_micros(200)));
            match port.read(&mut inbuf) {
                Ok(n) => {
                    for &b in &inbuf[..n] {
                        self.on_byte(b);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(5)),
            }
            if self.streaming && Instant::now() >= self.next_record {
                self.record_into_out();
                let period = Duration::from_secs_f64(1.0 / self.config.sample_rate_hz.max(1.0));
                self.next_record = (self.next_record + period).max(Instant::now());
            }
        }
    }

    /// Writes pending output, throttled to the baud rate (10 bits per byte).
    fn flush(&mut self, port: &mut TTYPort, stop: &AtomicBool) {
        if self.out.is_empty() {
            return;
        }
        if let Some(d) = self.faults.take_stall() {
            WireFaults::wait_stall(d, stop);
            self.next_record = Instant::now();
        }
        let now = Instant::now();
        if self.line_free > now {
            std::thread::sleep(self.line_free - now);
        }
        let _ = port.set_timeout(Duration::from_millis(200));
        if port.write_all(&self.out).is_ok() {
            let _ = port.flush();
        }
        let secs = self.out.len() as f64 * 10.0 / f64::from(self.baud);
        self.line_free = Instant::now().max(self.line_free) + Duration::from_secs_f64(secs);
        if self.streaming {
            self.next_record = self.next_record.max(self.line_free);
        }
        self.out.clear();
    }

    fn newline(&mut self) {
        self.out.push(CR);
        if self.line_feed {
            self.out.push(LF);
        }
    }

    fn newline_prompt(&mut self) {
        self.out.push(PROMPT);
    }

    fn text_line(&mut self, text: &str) {
        self.out.extend_from_slice(text.as_bytes());
        self.newline();
    }

    fn on_byte(&mut self, b: u8) {
        if self.streaming {
            // Any character stops the stream (reference 1.5).
            self.streaming = false;
            if self.mode == RecordMode::Binary {
                self.out.push(ACK);
            }
            self.out.extend_from_slice(b"\r\n>");
            return;
        }
        match b {
            CTRL_T => self.record_into_out(),
            CTRL_W => self.warm_start(),
            0x11 | 0x13 => {} // XON / XOFF
            CR => {
                self.out.push(CR);
                if self.line_feed {
                    self.out.push(LF);
                }
                let cmd = String::from_utf8_lossy(&self.cmd).into_owned();
                self.cmd.clear();
                self.execute(cmd.trim());
            }
            LF => {}
            0x20..=0x7e => {
                self.out.push(b);
                if self.cmd.len() < 80 {
                    self.cmd.push(b);
                }
            }
            _ => {}
        }
    }

    fn execute(&mut self, cmd: &str) {
        let mut parts = cmd.split_whitespace();
        let name = parts.next().unwrap_or("").to_ascii_uppercase();
        let arg = parts.next().map(str::to_ascii_uppercase);
        let flag = |a: &Option<String>| match a.as_deref() {
            Some("0") => Some(false),
            Some("1") => Some(true),
            _ => None,
        };
        let ok = match name.as_str() {
            "" => true,
            n if n.starts_with('%') => true,
            "CD" => match arg.as_deref() {
                Some("A") => {
                    self.mode = RecordMode::Ascii;
                    true
                }
                Some("B") => {
                    self.mode = RecordMode::Binary;
                    true
                }
                Some("E") => {
                    self.checksum = true;
                    true
                }
                Some("U") => {
                    self.checksum = false;
                    true
                }
                Some("R") => true,
                Some("D" | "H") => {
                    self.text_line("Error: raw gauge output is not simulated");
                    true
                }
                _ => false,
            },
            "CL" => match flag(&arg) {
                Some(on) => {
                    self.line_feed = on;
                    true
                }
                None => false,
            },
            "CV" => arg
                .as_deref()
                .is_some_and(|a| u8::from_str_radix(a, 16).is_ok()),
            "CB" => match arg.as_deref().and_then(|a| a.parse::<u32>().ok()) {
                Some(b) if (300..=4_000_000).contains(&b) => {
                    self.baud = b;
                    true
                }
                _ => false,
            },
            "CE" | "CS" | "CR" | "CF" | "SM" | "SR" | "SP" | "MH" => {
                flag(&arg).is_some() || name == "CR"
            }
            "SF" | "SC" | "QT" | "QP" => true,
            "SA" => match arg.as_deref().and_then(|a| a.parse::<usize>().ok()) {
                Some(0) => {
                    self.average = None;
                    true
                }
                Some(n) if n <= 1024 => {
                    self.average = MovingAverage6::new(n).ok();
                    true
                }
                _ => false,
            },
            "SB" => {
                let reading = self.reading_counts().0;
                if self.bias.len() == 3 {
                    self.bias.remove(0);
                }
                self.bias.push(reading);
                true
            }
            "SU" => {
                self.bias.pop();
                true
            }
            "SZ" => {
                self.bias.clear();
                true
            }
            "QR" => {
                self.record_into_out();
                if self.mode == RecordMode::Binary {
                    self.out.extend_from_slice(&[ACK, CR, LF]);
                }
                true
            }
            "QS" => {
                self.streaming = true;
                self.next_record = Instant::now().max(self.line_free);
                return;
            }
            "TL" => {
                self.text_line("0 sensor frame (fmc simulator)");
                true
            }
            "TT" => {
                self.text_line("FT-SIM-0001");
                true
            }
            "HELP" => {
                self.text_line("CD CL CV CB SA SB SU SZ QR QS TL TT ^T ^W");
                true
            }
            _ => false,
        };
        if !ok {
            self.text_line(&format!("Error: cannot execute `{cmd}`"));
        }
        self.newline_prompt();
    }

    /// Counts after noise, saturation and the device average, before the bias stack;
    /// and whether an axis saturated.
    fn reading_counts(&mut self) -> (Vector6<f64>, bool) {
        let t = self.start.elapsed().as_secs_f64();
        let truth = self.source.wrench(t);
        let cap = self.config.capacity.as_vector();
        let measured = self.noise.apply(&truth);
        let mut counts = Vector6::from(self.config.calibration.to_counts(&measured));
        let tv = truth.to_vector();
        let mut saturated = false;
        for i in 0..6 {
            if !tv[i].is_finite() || tv[i].abs() >= cap[i] {
                saturated = true;
                counts[i] = if tv[i] < 0.0 { -32767.0 } else { 32767.0 };
            }
        }
        if let Some(avg) = self.average.as_mut()
            && let Ok(v) = avg.push(counts)
        {
            counts = v;
        }
        (counts, saturated)
    }

    /// Appends one record in the current format, with any armed fault.
    fn record_into_out(&mut self) {
        let (counts, saturated) = self.reading_counts();
        let biased = match self.bias.last() {
            Some(b) => counts - b,
            None => counts,
        };
        let mut status = 0u16;
        let mut c = [0i32; 6];
        for i in 0..6 {
            let v = biased[i].round();
            if v.abs() > 32767.0 || saturated && counts[i].abs() >= 32767.0 {
                status = self.config.saturation_status.max(1);
                c[i] = if v < 0.0 { -32767 } else { 32767 };
            } else {
                // |v| <= 32767 here, so the cast is exact.
                c[i] = v as i32;
            }
        }
        if let Some(code) = self.faults.take_status() {
            status = u16::try_from(code & 0xff).unwrap_or(1).max(1);
        }
        if self.faults.take_drop() {
            return;
        }
        let rec = RawRecord { status, counts: c };
        let garble = self.faults.take_garble();
        let start = self.out.len();
        match self.mode {
            RecordMode::Ascii => {
                let mut line = [0u8; 64];
                let n = encode_ascii_record(&rec, self.line_feed, &mut line);
                self.out.extend_from_slice(&line[..n]);
                if garble {
                    // A byte inside the value fields becomes one no field may hold.
                    let k = 3 + self.noise.rng().below(n.saturating_sub(6).max(1) as u64) as usize;
                    if let Some(b) = self.out.get_mut(start + k) {
                        *b = b'#';
                    }
                }
            }
            RecordMode::Binary => {
                let cs = if self.checksum {
                    Checksum::Sum8
                } else {
                    Checksum::Off
                };
                let (mut bytes, n) = encode_binary_record(&rec, cs);
                if garble {
                    let k = 1 + self.noise.rng().below(12) as usize;
                    bytes[k] ^= 1 + (self.noise.rng().below(255) as u8);
                }
                if self.faults.take_bad_checksum() && n == 14 {
                    bytes[13] = bytes[13].wrapping_add(1 + self.noise.rng().below(255) as u8);
                }
                self.out.extend_from_slice(&bytes[..n]);
            }
        }
    }
}
