//! The serial F/T controller's bytes, without I/O (reference part 1): commands, ASCII and
//! binary records, and a resynchronising stream framer. Every function here is pure and
//! total: any input gives a value or a typed error, never a panic (they are fuzz targets).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Carriage return, the command terminator (reference 1.2 \[H\]).
pub const CR: u8 = 0x0d;
/// Line feed, sent after CR under `CL 1` (the default).
pub const LF: u8 = 0x0a;
/// The prompt the controller sends when a command has finished (reference 1.2 \[M\]).
pub const PROMPT: u8 = b'>';
/// ^T: output one record with minimal handshaking (reference 1.2 \[H\], decimal 20).
pub const CTRL_T: u8 = 0x14;
/// ^W: warm start (reference 1.2 \[H\], decimal 23).
pub const CTRL_W: u8 = 0x17;
/// ASCII ACK, seen after binary records in a capture (reference 1.4 \[L\]); framing noise.
pub const ACK: u8 = 0x06;

/// Longest ASCII record line accepted (a healthy one is 43 characters).
pub const MAX_ASCII_LINE: usize = 96;

/// Output mode of the controller (`CD A` / `CD B`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RecordMode {
    /// ASCII lines `status,Fx,Fy,Fz,Tx,Ty,Tz` (the controller's default).
    #[default]
    Ascii,
    /// 13-byte binary records (14 with a checksum).
    Binary,
}

/// The checksum after a binary record (`CD E` appends one, `CD U` omits it). The
/// algorithm is unknown in the reference (\[?\]); `Sum8` is this project's assumption (the
/// low byte of the sum of the 13 record bytes), and `Unverified` reads the 14-byte
/// records of `CD E` without checking the byte, for a controller whose algorithm differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Checksum {
    /// No checksum byte (`CD U`, the controller's default).
    Off,
    /// A checksum byte, verified as the 8-bit sum of the record (`CD E`).
    #[default]
    Sum8,
    /// A checksum byte, not verified (`CD E`).
    Unverified,
}

impl Checksum {
    /// Bytes of a binary record in this setting: 13 or 14.
    pub const fn record_len(self) -> usize {
        match self {
            Self::Off => BINARY_BODY_LEN,
            Self::Sum8 | Self::Unverified => BINARY_BODY_LEN + 1,
        }
    }
}

/// Bytes of a binary record body: status byte and six big-endian i16 (reference 1.4 \[L\]).
pub const BINARY_BODY_LEN: usize = 13;

/// One decoded record, in counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawRecord {
    /// The status field: 0 when healthy.
    pub status: u16,
    /// `[Fx Fy Fz Tx Ty Tz]` in counts.
    pub counts: [i32; 6],
}

/// Why bytes are not a valid record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum RecordError {
    /// An empty line.
    #[error("empty record")]
    Empty,
    /// Not seven comma-separated fields.
    #[error("{found} fields, expected 7 (status and six values)")]
    FieldCount {
        /// Fields found (8 means "more than 7").
        found: usize,
    },
    /// The status field is not 1..4 hexadecimal digits.
    #[error("status field is not a hexadecimal number")]
    BadStatus,
    /// A value field is not a signed decimal integer.
    #[error("field {field} is not a signed integer")]
    BadNumber {
        /// Field index 1..=6 (0 is the status).
        field: usize,
    },
    /// A value does not fit the record's 16 bits.
    #[error("field {field} is outside -32768..=32767")]
    OutOfRange {
        /// Field index 1..=6.
        field: usize,
    },
    /// The line is longer than [`MAX_ASCII_LINE`].
    #[error("line longer than {MAX_ASCII_LINE} bytes")]
    TooLong,
    /// A binary record of the wrong length.
    #[error("binary record of {found} bytes, expected {expected}")]
    Length {
        /// Bytes expected.
        expected: usize,
        /// Bytes given.
        found: usize,
    },
    /// The checksum byte does not match.
    #[error("checksum 0x{found:02x}, computed 0x{expected:02x}")]
    Checksum {
        /// Computed.
        expected: u8,
        /// Received.
        found: u8,
    },
}

/// A command of the controller's command set (reference 1.3), as the host sends it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Command {
    /// `CD A` / `CD B`: output mode.
    OutputMode(RecordMode),
    /// `CD E` (true) / `CD U` (false): checksum after binary records.
    ChecksumByte(bool),
    /// `CD R`: output resolved F/T values.
    Resolved,
    /// `CL 1` / `CL 0`: send LF after CR.
    LineFeed(bool),
    /// `CV h`: component mask (hex); `CV 3F` selects the six Cartesian components.
    Components(u8),
    /// `SA d`: device moving average over d samples (0 = off).
    Average(u16),
    /// `SM 1` / `SM 0`: sensor monitoring.
    Monitor(bool),
    /// `SB`: bias now (push on the 3-deep bias stack).
    Bias,
    /// `SU`: drop the last bias.
    Unbias,
    /// `SZ`: clear every bias.
    ClearBias,
    /// `QR`: output one record.
    QueryRecord,
    /// `QS`: stream records until any character arrives.
    Stream,
    /// `CB d`: change the baud rate.
    Baud(u32),
}

impl Command {
    /// Writes the command and its CR terminator into `out`; returns the bytes written, or
    /// `None` if `out` is too small (16 bytes always suffice).
    pub fn encode(&self, out: &mut [u8]) -> Option<usize> {
        use std::io::Write;
        let cap = out.len();
        let mut w = std::io::Cursor::new(out);
        let r = match *self {
            Self::OutputMode(RecordMode::Ascii) => w.write_all(b"CD A"),
            Self::OutputMode(RecordMode::Binary) => w.write_all(b"CD B"),
            Self::ChecksumByte(true) => w.write_all(b"CD E"),
            Self::ChecksumByte(false) => w.write_all(b"CD U"),
            Self::Resolved => w.write_all(b"CD R"),
            Self::LineFeed(on) => write!(w, "CL {}", u8::from(on)),
            Self::Components(mask) => write!(w, "CV {mask:X}"),
            Self::Average(n) => write!(w, "SA {n}"),
            Self::Monitor(on) => write!(w, "SM {}", u8::from(on)),
            Self::Bias => w.write_all(b"SB"),
            Self::Unbias => w.write_all(b"SU"),
            Self::ClearBias => w.write_all(b"SZ"),
            Self::QueryRecord => w.write_all(b"QR"),
            Self::Stream => w.write_all(b"QS"),
            Self::Baud(b) => write!(w, "CB {b}"),
        };
        r.and_then(|()| w.write_all(&[CR])).ok()?;
        let n = usize::try_from(w.position()).ok()?;
        (n <= cap).then_some(n)
    }
}

fn trim(bytes: &[u8]) -> &[u8] {
    let start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    let end = bytes
        .iter()
        .rposition(|b| !b.is_ascii_whitespace())
        .map_or(start, |e| e + 1);
    &bytes[start..end.max(start)]
}

fn parse_status(field: &[u8]) -> Result<u16, RecordError> {
    let f = trim(field);
    if f.is_empty() || f.len() > 4 {
        return Err(RecordError::BadStatus);
    }
    let mut v: u16 = 0;
    for &b in f {
        let d = (b as char).to_digit(16).ok_or(RecordError::BadStatus)?;
        v = (v << 4) | d as u16;
    }
    Ok(v)
}

fn parse_count(field: &[u8], index: usize) -> Result<i32, RecordError> {
    let f = trim(field);
    let (neg, digits) = match f.first() {
        Some(b'-') => (true, &f[1..]),
        Some(b'+') => (false, &f[1..]),
        _ => (false, f),
    };
    if digits.is_empty() || digits.len() > 6 || !digits.iter().all(u8::is_ascii_digit) {
        return Err(RecordError::BadNumber { field: index });
    }
    let mut v: i32 = 0;
    for &d in digits {
        v = v * 10 + i32::from(d - b'0');
    }
    let v = if neg { -v } else { v };
    if !(i32::from(i16::MIN)..=i32::from(i16::MAX)).contains(&v) {
        return Err(RecordError::OutOfRange { field: index });
    }
    Ok(v)
}

/// Parses one ASCII resolved record, `status,Fx,Fy,Fz,Tx,Ty,Tz`, with or without its
/// CR/LF, splitting on commas and trimming spaces (reference 1.4 \[M\]; fixed columns are
/// not relied on). The status is read as hexadecimal (its encoding beyond "0 = OK" is
/// \[?\]); values must fit 16 bits.
///
/// ```
/// use fmc_ati::serial::codec::parse_ascii_record;
/// let r = parse_ascii_record(b"0,    17,   -40,  -311,     5,    -2,    60\r\n")?;
/// assert_eq!(r.status, 0);
/// assert_eq!(r.counts, [17, -40, -311, 5, -2, 60]);
/// assert!(parse_ascii_record(b"0,1,2,3").is_err());
/// # Ok::<(), fmc_ati::serial::codec::RecordError>(())
/// ```
///
/// # Errors
/// [`RecordError`] naming the first bad field.
pub fn parse_ascii_record(line: &[u8]) -> Result<RawRecord, RecordError> {
    let line = trim(line);
    if line.is_empty() {
        return Err(RecordError::Empty);
    }
    if line.len() > MAX_ASCII_LINE {
        return Err(RecordError::TooLong);
    }
    let mut fields = line.split(|&b| b == b',');
    let status = parse_status(fields.next().unwrap_or_default())?;
    let mut counts = [0i32; 6];
    for (i, c) in counts.iter_mut().enumerate() {
        let f = fields
            .next()
            .ok_or(RecordError::FieldCount { found: i + 1 })?;
        *c = parse_count(f, i + 1)?;
    }
    if fields.next().is_some() {
        return Err(RecordError::FieldCount { found: 8 });
    }
    Ok(RawRecord { status, counts })
}

/// Writes an ASCII record the way the controller does (status, then six values
/// right-justified in 6 columns after each comma, then CR and, under `CL 1`, LF).
/// Returns the bytes written into `out` (at most 64 are needed).
pub fn encode_ascii_record(rec: &RawRecord, line_feed: bool, out: &mut [u8; 64]) -> usize {
    use std::io::Write;
    let mut w = std::io::Cursor::new(&mut out[..]);
    let c = rec
        .counts
        .map(|v| v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)));
    // 4 + 6·7 + 2 = 48 bytes at most: the writes cannot fail.
    let _ = write!(
        w,
        "{:X},{:6},{:6},{:6},{:6},{:6},{:6}\r",
        rec.status, c[0], c[1], c[2], c[3], c[4], c[5]
    );
    if line_feed {
        let _ = w.write_all(&[LF]);
    }
    usize::try_from(w.position()).unwrap_or(0)
}

/// The 8-bit sum of `bytes` (this project's reading of the `CD E` checksum, see
/// [`Checksum`]).
pub fn sum8(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0u8, |a, b| a.wrapping_add(*b))
}

/// Parses one binary record: status byte, then Fx..Tz as big-endian i16 (reference 1.4
/// \[L\]), then the checksum byte if `checksum` is not [`Checksum::Off`].
///
/// ```
/// use fmc_ati::serial::codec::{Checksum, RawRecord, encode_binary_record, parse_binary_record};
/// let rec = RawRecord { status: 0, counts: [-109, -104, -407, -69, 6, -37] };
/// let (bytes, n) = encode_binary_record(&rec, Checksum::Sum8);
/// assert_eq!(n, 14);
/// assert_eq!(parse_binary_record(&bytes[..n], Checksum::Sum8)?, rec);
/// let mut bad = bytes;
/// bad[13] ^= 1;
/// assert!(parse_binary_record(&bad[..n], Checksum::Sum8).is_err());
/// # Ok::<(), fmc_ati::serial::codec::RecordError>(())
/// ```
///
/// # Errors
/// [`RecordError::Length`], [`RecordError::Checksum`].
pub fn parse_binary_record(bytes: &[u8], checksum: Checksum) -> Result<RawRecord, RecordError> {
    let expected = checksum.record_len();
    if bytes.len() != expected {
        return Err(RecordError::Length {
            expected,
            found: bytes.len(),
        });
    }
    if checksum == Checksum::Sum8 {
        let computed = sum8(&bytes[..BINARY_BODY_LEN]);
        let found = bytes[BINARY_BODY_LEN];
        if computed != found {
            return Err(RecordError::Checksum {
                expected: computed,
                found,
            });
        }
    }
    let mut counts = [0i32; 6];
    for (i, c) in counts.iter_mut().enumerate() {
        *c = i32::from(i16::from_be_bytes([bytes[1 + 2 * i], bytes[2 + 2 * i]]));
    }
    Ok(RawRecord {
        status: u16::from(bytes[0]),
        counts,
    })
}

/// Encodes a binary record (values clamped to 16 bits, status to 8); returns the buffer
/// and the length used (13 or 14).
pub fn encode_binary_record(rec: &RawRecord, checksum: Checksum) -> ([u8; 14], usize) {
    let mut b = [0u8; 14];
    b[0] = u8::try_from(rec.status).unwrap_or(u8::MAX);
    for (i, c) in rec.counts.iter().enumerate() {
        let v = (*c).clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16;
        b[1 + 2 * i..3 + 2 * i].copy_from_slice(&v.to_be_bytes());
    }
    let n = checksum.record_len();
    if n == 14 {
        b[13] = sum8(&b[..13]);
    }
    (b, n)
}

/// One event out of the [`RecordFramer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Framed {
    /// A valid record.
    Record(RawRecord),
    /// Bytes that are not a record (a bad line, a failed binary record): the framer has
    /// dropped them and is resynchronising.
    Invalid(RecordError),
    /// A text line that is not a record (an echo, a message); ASCII mode only.
    Text,
}

/// Counters of a [`RecordFramer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FramerStats {
    /// Valid records.
    pub records: u64,
    /// Invalid records or lines reported.
    pub invalid: u64,
    /// Bytes skipped while resynchronising (binary) or discarded as noise.
    pub skipped_bytes: u64,
}

/// Splits a byte stream from the controller into records, resynchronising after garbage.
///
/// * **ASCII**: a record ends at CR or LF; empty lines, the prompt `>` and ACK are noise;
///   a line that starts with a letter is [`Framed::Text`]; a line that fails to parse is
///   [`Framed::Invalid`] and the framer resumes at the next line. A line longer than
///   [`MAX_ASCII_LINE`] is reported once and skipped up to its end.
/// * **Binary**: records are back to back; a record that fails its checksum is reported
///   once, then the framer slides one byte at a time until a record verifies and the
///   record after it verifies too (reference 1.4: resynchronise on a status byte followed
///   by 12 bytes; the second record guards against chance checksum matches). Without a checksum
///   ([`Checksum::Off`]) misalignment cannot be detected at all.
///
/// No allocation: the buffers are fixed arrays.
#[derive(Debug, Clone)]
pub struct RecordFramer {
    mode: RecordMode,
    checksum: Checksum,
    buf: [u8; MAX_ASCII_LINE],
    len: usize,
    overflow: bool,
    resyncing: bool,
    ready: bool,
    stats: FramerStats,
}

impl RecordFramer {
    /// A framer for the given output format.
    pub fn new(mode: RecordMode, checksum: Checksum) -> Self {
        Self {
            mode,
            checksum,
            buf: [0; MAX_ASCII_LINE],
            len: 0,
            overflow: false,
            resyncing: false,
            ready: false,
            stats: FramerStats::default(),
        }
    }

    /// Discards any partial record.
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflow = false;
        self.resyncing = false;
        self.ready = false;
    }

    /// The counters.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Feeds one byte; returns an event when a record (or a bad one) completes.
    pub fn push(&mut self, byte: u8) -> Option<Framed> {
        match self.mode {
            RecordMode::Ascii => self.push_ascii(byte),
            RecordMode::Binary => self.push_binary(byte),
        }
    }

    fn push_ascii(&mut self, byte: u8) -> Option<Framed> {
        if byte == CR || byte == LF {
            let overflow = core::mem::take(&mut self.overflow);
            let n = core::mem::take(&mut self.len);
            if overflow {
                return None;
            }
            let line = trim(&self.buf[..n]);
            // The prompt may prefix the next line; ACK is framing noise.
            let start = line
                .iter()
                .position(|&b| b != PROMPT && b != ACK)
                .unwrap_or(line.len());
            let line = &line[start..];
            self.stats.skipped_bytes += start as u64;
            if line.is_empty() {
                return None;
            }
            if line[0].is_ascii_alphabetic() && !line.contains(&b',') {
                return Some(Framed::Text);
            }
            return Some(match parse_ascii_record(line) {
                Ok(r) => {
                    self.stats.records += 1;
                    Framed::Record(r)
                }
                Err(e) => {
                    self.stats.invalid += 1;
                    Framed::Invalid(e)
                }
            });
        }
        if self.overflow {
            self.stats.skipped_bytes += 1;
            return None;
        }
        if self.len == self.buf.len() {
            self.overflow = true;
            self.stats.skipped_bytes += self.len as u64 + 1;
            self.len = 0;
            self.stats.invalid += 1;
            return Some(Framed::Invalid(RecordError::TooLong));
        }
        self.buf[self.len] = byte;
        self.len += 1;
        None
    }

    /// A whole record the framer already holds, without feeding a byte: after binary
    /// resynchronisation the record that verified the realignment waits in the buffer
    /// (it is returned by the next [`RecordFramer::push`] otherwise). `None` in ASCII mode
    /// and whenever no such record waits.
    pub fn take_ready(&mut self) -> Option<RawRecord> {
        if !self.ready {
            return None;
        }
        self.ready = false;
        let n = self.checksum.record_len();
        // It verified when it was set aside; parsing again cannot fail.
        let r = parse_binary_record(&self.buf[..n], self.checksum).ok();
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
        if r.is_some() {
            self.stats.records += 1;
        }
        r
    }

    fn push_binary(&mut self, byte: u8) -> Option<Framed> {
        let n = self.checksum.record_len();
        // A record verified during resynchronisation waits at the front of the buffer.
        let ready = self.take_ready();
        self.buf[self.len] = byte;
        self.len += 1;
        if let Some(r) = ready {
            return Some(Framed::Record(r));
        }
        if !self.resyncing {
            if self.len < n {
                return None;
            }
            return match parse_binary_record(&self.buf[..n], self.checksum) {
                Ok(r) => {
                    self.len = 0;
                    self.stats.records += 1;
                    Some(Framed::Record(r))
                }
                Err(e) => {
                    self.resyncing = true;
                    self.slide();
                    self.stats.invalid += 1;
                    Some(Framed::Invalid(e))
                }
            };
        }
        // Resynchronising: accept a window only if the record after it verifies too, so a
        // misaligned window that passes the 8-bit checksum by chance (1 in 256) is not
        // taken for a record.
        if self.len < 2 * n {
            return None;
        }
        let first = parse_binary_record(&self.buf[..n], self.checksum);
        let second = parse_binary_record(&self.buf[n..2 * n], self.checksum);
        match (first, second) {
            (Ok(r), Ok(_)) => {
                self.resyncing = false;
                self.buf.copy_within(n..2 * n, 0);
                self.len = n;
                self.ready = true;
                self.stats.records += 1;
                Some(Framed::Record(r))
            }
            _ => {
                self.slide();
                None
            }
        }
    }

    fn slide(&mut self) {
        self.buf.copy_within(1..self.len, 0);
        self.len -= 1;
        self.stats.skipped_bytes += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_records_parse_and_fail_typed() {
        let r = parse_ascii_record(b"  0,   -1,32767,-32768,0,+5,  9 ").unwrap();
        assert_eq!(r.counts, [-1, 32767, -32768, 0, 5, 9]);
        assert_eq!(parse_ascii_record(b"\r\n"), Err(RecordError::Empty));
        assert_eq!(
            parse_ascii_record(b"0,1,2,3,4,5"),
            Err(RecordError::FieldCount { found: 6 })
        );
        assert_eq!(
            parse_ascii_record(b"0,1,2,3,4,5,6,7"),
            Err(RecordError::FieldCount { found: 8 })
        );
        assert_eq!(
            parse_ascii_record(b"0,1,2,x3,4,5,6"),
            Err(RecordError::BadNumber { field: 3 })
        );
        assert_eq!(
            parse_ascii_record(b"0,1,2,3,4,5,40000"),
            Err(RecordError::OutOfRange { field: 6 })
        );
        assert_eq!(
            parse_ascii_record(b"Z,1,2,3,4,5,6"),
            Err(RecordError::BadStatus)
        );
        assert_eq!(parse_ascii_record(b"1F,1,2,3,4,5,6").unwrap().status, 0x1f);
        assert_eq!(
            parse_ascii_record(b"0,1,2,-,4,5,6"),
            Err(RecordError::BadNumber { field: 3 })
        );
        assert_eq!(
            parse_ascii_record(b"0,1,2,99999999999,4,5,6"),
            Err(RecordError::BadNumber { field: 3 })
        );
    }

    #[test]
    fn ascii_encoding_matches_the_reference_layout() {
        let rec = RawRecord {
            status: 0,
            counts: [17, -40, -311, 5, -2, 60],
        };
        let mut out = [0u8; 64];
        let n = encode_ascii_record(&rec, true, &mut out);
        assert_eq!(
            &out[..n],
            b"0,    17,   -40,  -311,     5,    -2,    60\r\n"
        );
        assert_eq!(n, 45);
        assert_eq!(parse_ascii_record(&out[..n]).unwrap(), rec);
    }

    #[test]
    fn commands_encode_with_cr() {
        let mut b = [0u8; 16];
        let n = Command::Average(16).encode(&mut b).unwrap();
        assert_eq!(&b[..n], b"SA 16\r");
        let n = Command::Components(0x3f).encode(&mut b).unwrap();
        assert_eq!(&b[..n], b"CV 3F\r");
        let n = Command::Baud(38400).encode(&mut b).unwrap();
        assert_eq!(&b[..n], b"CB 38400\r");
        assert_eq!(Command::Baud(38400).encode(&mut [0u8; 4]), None);
    }

    #[test]
    fn ascii_framer_skips_echo_prompt_and_garbage() {
        let mut f = RecordFramer::new(RecordMode::Ascii, Checksum::Off);
        let mut events = Vec::new();
        let stream = b"QS\r\n0,1,2,3,4,5,6\r\n#$%^\r\n>0,7,8,9,10,11,12\r\n";
        for &b in stream {
            events.extend(f.push(b));
        }
        assert_eq!(events.len(), 4);
        assert_eq!(events[0], Framed::Text);
        assert!(matches!(events[1], Framed::Record(r) if r.counts[0] == 1));
        assert!(matches!(events[2], Framed::Invalid(_)));
        assert!(matches!(events[3], Framed::Record(r) if r.counts[5] == 12));
        // A runaway line is reported once, then the next line parses.
        let mut events = Vec::new();
        for &b in [b'7'; 300].iter().chain(b"\r\n0,1,1,1,1,1,1\r\n") {
            events.extend(f.push(b));
        }
        assert_eq!(
            events,
            vec![
                Framed::Invalid(RecordError::TooLong),
                Framed::Record(RawRecord {
                    status: 0,
                    counts: [1; 6]
                })
            ]
        );
    }

    #[test]
    fn binary_framer_resynchronises_after_garbage() {
        let mut f = RecordFramer::new(RecordMode::Binary, Checksum::Sum8);
        let a = RawRecord {
            status: 0,
            counts: [1, -2, 3, -4, 5, -6],
        };
        let b = RawRecord {
            status: 0,
            counts: [100, 200, 300, 400, 500, 600],
        };
        let (ea, n) = encode_binary_record(&a, Checksum::Sum8);
        let (eb, _) = encode_binary_record(&b, Checksum::Sum8);
        let mut stream = Vec::new();
        stream.extend_from_slice(&ea[..n]);
        stream.extend_from_slice(&[0x55, 0xAA, 0x13]);
        stream.extend_from_slice(&eb[..n]);
        stream.extend_from_slice(&ea[..n]);
        stream.extend_from_slice(&eb[..n]);
        let events: Vec<Framed> = stream.iter().filter_map(|&x| f.push(x)).collect();
        let records: Vec<RawRecord> = events
            .iter()
            .filter_map(|e| {
                if let Framed::Record(r) = e {
                    Some(*r)
                } else {
                    None
                }
            })
            .collect();
        assert_eq!(records, vec![a, b, a, b]);
        assert_eq!(
            events
                .iter()
                .filter(|e| matches!(e, Framed::Invalid(_)))
                .count(),
            1
        );
        assert_eq!(f.stats().skipped_bytes, 3);
    }

    #[test]
    fn a_record_held_after_resynchronisation_is_taken_without_another_byte() {
        let mut f = RecordFramer::new(RecordMode::Binary, Checksum::Sum8);
        let a = RawRecord {
            status: 0,
            counts: [7, 6, 5, 4, 3, 2],
        };
        let b = RawRecord {
            status: 0,
            counts: [-7, -6, -5, -4, -3, -2],
        };
        let (ea, n) = encode_binary_record(&a, Checksum::Sum8);
        let (eb, _) = encode_binary_record(&b, Checksum::Sum8);
        let mut stream = vec![0x55];
        stream.extend_from_slice(&ea[..n]);
        stream.extend_from_slice(&eb[..n]);
        let records: Vec<RawRecord> = stream
            .iter()
            .filter_map(|&x| match f.push(x) {
                Some(Framed::Record(r)) => Some(r),
                _ => None,
            })
            .collect();
        // The realignment verified `a` against `b`; `b` waits for the next byte ...
        assert_eq!(records, vec![a]);
        // ... or for take_ready, which gives it at once, once.
        assert_eq!(f.take_ready(), Some(b));
        assert_eq!(f.take_ready(), None);
        assert_eq!(f.stats().records, 2);
        // The framer is aligned afterwards: the next record comes whole.
        let got: Vec<Framed> = ea[..n].iter().filter_map(|&x| f.push(x)).collect();
        assert_eq!(got, vec![Framed::Record(a)]);
        assert_eq!(
            RecordFramer::new(RecordMode::Ascii, Checksum::Off).take_ready(),
            None
        );
    }
}
