//! The socketcand text protocol (reference `socketcand.md` §1–§4, §8): a stream framer
//! and a parser/formatter for the messages a RAW-mode client and server exchange. Pure,
//! allocation-free after construction, never panics on any input (fuzzed:
//! `fuzz/fuzz_targets/socketcand_parser.rs`).
//!
//! ```
//! use fmc_can::socketcand::proto::{Message, WireTimestamp, WireFrame, format_frame, parse};
//! let f = WireFrame::standard(0x0a3, &[0x0a, 0x1d, 0x38, 0x46]).unwrap();
//! let mut buf = [0u8; 64];
//! let n = format_frame(&f, WireTimestamp { secs: 1_700_000_000, micros: 42 }, &mut buf);
//! assert_eq!(&buf[..n], b"< frame 0A3 1700000000.000042 0A1D3846 >");
//! assert_eq!(parse(&buf[..n]), Ok(Message::Frame { frame: f, timestamp: WireTimestamp { secs: 1_700_000_000, micros: 42 } }));
//! // python-can's send form: lowercase, unpadded, space-separated.
//! assert_eq!(parse(b"< send 50B 4 1 95 a ff >"), Ok(Message::Send(WireFrame::standard(0x50b, &[1, 0x95, 0x0a, 0xff]).unwrap())));
//! ```

use core::fmt;
use std::io::Write;

use thiserror::Error;

/// The longest element socketcand accepts (§1: about 8 KiB); longer partial messages are
/// dropped.
pub const MAX_ELEMENT: usize = 8192;

/// A message could not be parsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum ParseError {
    /// Not `< … >`.
    #[error("not a `< ... >` message")]
    NotAMessage,
    /// The message is not ASCII text.
    #[error("message is not ASCII")]
    NotAscii,
    /// No command word.
    #[error("empty message")]
    Empty,
    /// A field is missing or malformed.
    #[error("bad `{field}` field")]
    BadField {
        /// The field.
        field: &'static str,
    },
}

/// A classic CAN frame as the text protocol carries it: standard or extended identifier,
/// 0..=8 data bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct WireFrame {
    /// The identifier (11 or 29 bits).
    pub id: u32,
    /// Extended (29-bit) identifier.
    pub extended: bool,
    len: u8,
    data: [u8; 8],
}

impl WireFrame {
    /// A standard frame; `None` if `id > 0x7ff` or more than 8 bytes.
    pub fn standard(id: u32, data: &[u8]) -> Option<WireFrame> {
        WireFrame::new(id, false, data)
    }

    /// A frame; `None` if the identifier does not fit or more than 8 bytes.
    pub fn new(id: u32, extended: bool, data: &[u8]) -> Option<WireFrame> {
        let max = if extended { 0x1fff_ffff } else { 0x7ff };
        if id > max || data.len() > 8 {
            return None;
        }
        let mut d = [0u8; 8];
        d[..data.len()].copy_from_slice(data);
        Some(WireFrame {
            id,
            extended,
            len: data.len() as u8,
            data: d,
        })
    }

    /// The data bytes.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }
}

/// A timestamp as `< frame >` prints it: seconds and microseconds (6 digits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct WireTimestamp {
    /// Whole seconds (Unix time for socketcand).
    pub secs: u64,
    /// Microseconds, 0..=999 999.
    pub micros: u32,
}

/// A parsed message. Mode switches and simple words are recognised by their command
/// word (more leniently than socketcand's exact-string match: extra spaces are accepted).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message<'a> {
    /// `< hi >`, the server's greeting.
    Hi,
    /// `< ok >`.
    Ok,
    /// `< echo >`.
    Echo,
    /// `< open NAME >`.
    Open(&'a str),
    /// `< rawmode >`.
    RawMode,
    /// `< bcmmode >`.
    BcmMode,
    /// `< controlmode >`.
    ControlMode,
    /// `< isotpmode >`.
    IsotpMode,
    /// `< send ID DLC B0 … >` (client → server).
    Send(WireFrame),
    /// `< frame ID SECS.USECS DATA >` (server → client, RAW layout; the BCM layout with
    /// space-separated bytes is accepted too).
    Frame {
        /// The frame.
        frame: WireFrame,
        /// Server timestamp.
        timestamp: WireTimestamp,
    },
    /// `< error … >`, with the text after `error`.
    Error(&'a str),
    /// Any other command, with its word (e.g. `add`, `subscribe`, `statistics`).
    Other(&'a str),
}

/// Cuts `< … >` messages out of a byte stream (§1: bytes before a `<` are dropped, a
/// partial message is kept until its `>`, one element holds at most [`MAX_ELEMENT`]
/// bytes). Allocates its buffer once.
#[derive(Debug, Clone)]
pub struct Framer {
    buf: Vec<u8>,
    start: usize,
    dropped: u64,
}

impl Default for Framer {
    fn default() -> Self {
        Framer::new()
    }
}

impl Framer {
    /// An empty framer.
    pub fn new() -> Framer {
        Framer {
            buf: Vec::with_capacity(2 * MAX_ELEMENT),
            start: 0,
            dropped: 0,
        }
    }

    /// Appends received bytes.
    pub fn extend(&mut self, data: &[u8]) {
        if self.start > 0 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(data);
    }

    /// Bytes dropped so far (outside messages, or in over-long partial messages).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Bytes held (a partial message).
    pub fn buffered(&self) -> usize {
        self.buf.len() - self.start
    }

    /// The next complete message `< … >`, if one is buffered.
    pub fn next_message(&mut self) -> Option<&[u8]> {
        let rest = &self.buf[self.start..];
        let Some(open) = rest.iter().position(|&b| b == b'<') else {
            self.dropped += rest.len() as u64;
            self.start = self.buf.len();
            return None;
        };
        self.dropped += open as u64;
        self.start += open;
        let rest = &self.buf[self.start..];
        match rest.iter().position(|&b| b == b'>') {
            Some(close) => {
                let s = self.start;
                self.start += close + 1;
                Some(&self.buf[s..=s + close])
            }
            None => {
                if rest.len() > MAX_ELEMENT {
                    self.dropped += rest.len() as u64;
                    self.start = self.buf.len();
                }
                None
            }
        }
    }
}

fn hex_val(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

fn parse_hex_u32(s: &str) -> Option<u32> {
    if s.is_empty() || s.len() > 8 {
        return None;
    }
    s.bytes()
        .try_fold(0u32, |acc, b| Some((acc << 4) | u32::from(hex_val(b)?)))
}

fn parse_id(tok: &str, field: &'static str) -> Result<(u32, bool), ParseError> {
    let id = parse_hex_u32(tok).ok_or(ParseError::BadField { field })?;
    let extended = tok.len() == 8;
    let max = if extended { 0x1fff_ffff } else { 0x7ff };
    if id > max {
        return Err(ParseError::BadField { field });
    }
    Ok((id, extended))
}

fn parse_timestamp(tok: &str) -> Option<WireTimestamp> {
    let (s, us) = match tok.split_once('.') {
        Some((s, us)) => (s, us),
        None => (tok, ""),
    };
    if s.is_empty() || s.len() > 19 || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    if !us.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let secs: u64 = s.parse().ok()?;
    let mut micros = 0u32;
    for (i, b) in us.bytes().take(6).enumerate() {
        micros += u32::from(b - b'0') * 10u32.pow(5 - i as u32);
    }
    Some(WireTimestamp { secs, micros })
}

/// Parses one message (with its `<` and `>`).
///
/// # Errors
/// A [`ParseError`]; never panics.
pub fn parse(msg: &[u8]) -> Result<Message<'_>, ParseError> {
    let inner = msg
        .strip_prefix(b"<")
        .and_then(|m| m.strip_suffix(b">"))
        .ok_or(ParseError::NotAMessage)?;
    if !inner.is_ascii() {
        return Err(ParseError::NotAscii);
    }
    let text = core::str::from_utf8(inner).map_err(|_| ParseError::NotAscii)?;
    let mut toks = text.split_ascii_whitespace();
    let word = toks.next().ok_or(ParseError::Empty)?;
    let rest_count = toks.clone().count();
    let simple = |m: Message<'static>| {
        if rest_count == 0 {
            Ok(m)
        } else {
            Err(ParseError::BadField { field: "arguments" })
        }
    };
    match word {
        "hi" => simple(Message::Hi),
        "ok" => simple(Message::Ok),
        "echo" => simple(Message::Echo),
        "rawmode" => simple(Message::RawMode),
        "bcmmode" => simple(Message::BcmMode),
        "controlmode" => simple(Message::ControlMode),
        "isotpmode" => simple(Message::IsotpMode),
        "open" => {
            let name = toks.next().ok_or(ParseError::BadField { field: "bus" })?;
            if toks.next().is_some() || name.len() > 16 {
                return Err(ParseError::BadField { field: "bus" });
            }
            Ok(Message::Open(name))
        }
        "error" => {
            let after = text.trim_start();
            Ok(Message::Error(after.get(5..).unwrap_or("").trim()))
        }
        "send" => {
            let (id, extended) = parse_id(toks.next().unwrap_or(""), "id")?;
            let dlc_tok = toks.next().ok_or(ParseError::BadField { field: "dlc" })?;
            let dlc: usize = if dlc_tok.len() == 1 {
                usize::from(dlc_tok.as_bytes()[0].wrapping_sub(b'0'))
            } else {
                usize::MAX
            };
            if dlc > 8 {
                return Err(ParseError::BadField { field: "dlc" });
            }
            let mut data = [0u8; 8];
            let mut n = 0;
            for t in toks {
                if n == dlc || t.is_empty() || t.len() > 2 {
                    return Err(ParseError::BadField { field: "data" });
                }
                data[n] = parse_hex_u32(t).ok_or(ParseError::BadField { field: "data" })? as u8;
                n += 1;
            }
            if n != dlc {
                return Err(ParseError::BadField { field: "data" });
            }
            WireFrame::new(id, extended, &data[..n])
                .map(Message::Send)
                .ok_or(ParseError::BadField { field: "id" })
        }
        "frame" => {
            let id_tok = toks.next().unwrap_or("");
            if id_tok.len() != 3 && id_tok.len() != 8 {
                return Err(ParseError::BadField { field: "id" });
            }
            let (id, extended) = parse_id(id_tok, "id")?;
            let timestamp = toks
                .next()
                .and_then(parse_timestamp)
                .ok_or(ParseError::BadField { field: "timestamp" })?;
            let mut data = [0u8; 8];
            let mut n = 0;
            for t in toks {
                let b = t.as_bytes();
                if b.len() % 2 != 0 {
                    return Err(ParseError::BadField { field: "data" });
                }
                for pair in b.chunks(2) {
                    let (Some(h), Some(l)) = (hex_val(pair[0]), hex_val(pair[1])) else {
                        return Err(ParseError::BadField { field: "data" });
                    };
                    if n == 8 {
                        return Err(ParseError::BadField { field: "data" });
                    }
                    data[n] = (h << 4) | l;
                    n += 1;
                }
            }
            let frame = WireFrame::new(id, extended, &data[..n])
                .ok_or(ParseError::BadField { field: "id" })?;
            Ok(Message::Frame { frame, timestamp })
        }
        other => Ok(Message::Other(other)),
    }
}

struct Cursor<'a> {
    buf: &'a mut [u8],
    n: usize,
}

impl Write for Cursor<'_> {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        let room = self.buf.len() - self.n;
        let k = b.len().min(room);
        self.buf[self.n..self.n + k].copy_from_slice(&b[..k]);
        self.n += k;
        Ok(k)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn write_id(c: &mut Cursor<'_>, f: &WireFrame) {
    let _ = if f.extended {
        write!(c, "{:08X}", f.id)
    } else {
        write!(c, "{:03X}", f.id)
    };
}

/// Formats `< frame ID SECS.USECS DATA >` exactly as socketcand's RAW mode (§3.1: `%03X`
/// or `%08X`, 6-digit microseconds, contiguous uppercase data, two spaces before `>` for
/// an empty payload) into `out` (64 bytes suffice); returns the length.
pub fn format_frame(f: &WireFrame, ts: WireTimestamp, out: &mut [u8]) -> usize {
    let mut c = Cursor { buf: out, n: 0 };
    let _ = c.write_all(b"< frame ");
    write_id(&mut c, f);
    let _ = write!(c, " {}.{:06} ", ts.secs, ts.micros.min(999_999));
    for b in f.data() {
        let _ = write!(c, "{b:02X}");
    }
    let _ = c.write_all(b" >");
    c.n
}

/// Formats `< send ID DLC B0 … >` (uppercase, two digits per byte, space-separated:
/// accepted by socketcand and this crate's server) into `out` (64 bytes suffice).
pub fn format_send(f: &WireFrame, out: &mut [u8]) -> usize {
    let mut c = Cursor { buf: out, n: 0 };
    let _ = c.write_all(b"< send ");
    write_id(&mut c, f);
    let _ = write!(c, " {}", f.data().len());
    for b in f.data() {
        let _ = write!(c, " {b:02X}");
    }
    let _ = c.write_all(b" >");
    c.n
}

/// A simple message `< word >` or `< word arg >`.
pub struct Simple<'a>(pub &'a str, pub Option<&'a str>);

impl fmt::Display for Simple<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.1 {
            Some(a) => write!(f, "< {} {} >", self.0, a),
            None => write!(f, "< {} >", self.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framer_handles_split_joined_and_junk_input() {
        let mut fr = Framer::new();
        fr.extend(b"junk< hi >< ok");
        assert_eq!(fr.next_message(), Some(&b"< hi >"[..]));
        assert_eq!(fr.next_message(), None);
        fr.extend(b" >\n< frame 123 23.424242 1A220344 >");
        assert_eq!(fr.next_message(), Some(&b"< ok >"[..]));
        let m = fr.next_message().unwrap().to_vec();
        assert_eq!(
            parse(&m),
            Ok(Message::Frame {
                frame: WireFrame::standard(0x123, &[0x1a, 0x22, 0x03, 0x44]).unwrap(),
                timestamp: WireTimestamp {
                    secs: 23,
                    micros: 424_242
                }
            })
        );
        assert_eq!(fr.dropped(), 5);
        fr.extend(&[b'<'; MAX_ELEMENT + 10]);
        assert_eq!(fr.next_message(), None);
        assert_eq!(fr.buffered(), 0);
    }

    #[test]
    fn parses_the_reference_examples() {
        assert_eq!(parse(b"< hi >"), Ok(Message::Hi));
        assert_eq!(parse(b"< open can0 >"), Ok(Message::Open("can0")));
        assert_eq!(
            parse(b"< send 123 0 >"),
            Ok(Message::Send(WireFrame::standard(0x123, &[]).unwrap()))
        );
        assert_eq!(
            parse(b"< send 1AAAAAAA 2 1 f1 >"),
            Ok(Message::Send(
                WireFrame::new(0x1aaa_aaaa, true, &[1, 0xf1]).unwrap()
            ))
        );
        // python-can: DLC then no data: two spaces.
        assert_eq!(
            parse(b"< send 1ABCDEF0 0  >"),
            Ok(Message::Send(
                WireFrame::new(0x1abc_def0, true, &[]).unwrap()
            ))
        );
        // Zero-length frame and BCM layout.
        assert!(
            matches!(parse(b"< frame 123 1700000000.000042  >"), Ok(Message::Frame { frame, .. }) if frame.data().is_empty())
        );
        assert!(
            matches!(parse(b"< frame 123 23.424242 1A 22 03 44  >"), Ok(Message::Frame { frame, .. }) if frame.data().len() == 4)
        );
        assert_eq!(
            parse(b"< error could not open bus >"),
            Ok(Message::Error("could not open bus"))
        );
        assert_eq!(
            parse(b"< subscribe 0 0 123 >"),
            Ok(Message::Other("subscribe"))
        );
        for bad in [
            &b"< send 123 9 >"[..],
            b"< send 123 2 1 >",
            b"< send 123 1 1 2 >",
            b"< send 800 0 >",
            b"< send 123 1 100 >",
            b"< frame 12 1.0 00 >",
            b"< frame 123 x 00 >",
            b"< frame 123 1.0 0 >",
            b"< frame 123 1.0 000000000000000000 >",
            b"< >",
            b"hi",
            b"< hi there >",
            b"< \xff >",
        ] {
            assert!(parse(bad).is_err(), "{}", String::from_utf8_lossy(bad));
        }
    }

    #[test]
    fn formatting_inverts_parsing() {
        let mut buf = [0u8; 64];
        for (id, ext, data) in [
            (0x7ffu32, false, &[0xffu8; 8][..]),
            (0, false, &[][..]),
            (0x1fff_ffff, true, &[1, 2, 3][..]),
        ] {
            let f = WireFrame::new(id, ext, data).unwrap();
            let n = format_send(&f, &mut buf);
            assert_eq!(parse(&buf[..n]), Ok(Message::Send(f)));
            let ts = WireTimestamp {
                secs: u64::from(id),
                micros: 999_999,
            };
            let n = format_frame(&f, ts, &mut buf);
            assert_eq!(
                parse(&buf[..n]),
                Ok(Message::Frame {
                    frame: f,
                    timestamp: ts
                })
            );
        }
        let n = format_frame(
            &WireFrame::standard(0x123, &[]).unwrap(),
            WireTimestamp::default(),
            &mut buf,
        );
        assert_eq!(&buf[..n], b"< frame 123 0.000000  >");
        assert_eq!(Simple("open", Some("can0")).to_string(), "< open can0 >");
    }
}
