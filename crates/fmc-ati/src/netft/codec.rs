//! Net F/T and Ethernet Axia bytes, without I/O (reference part 2): RDT requests and
//! records, status words, sequence tracking, the READCALINFO exchange and the
//! `netftapi2.xml` fields. Every parser is pure and total (fuzz targets).

use fmc_devices::StatusFlags;
use thiserror::Error;

use crate::calibration::{Calibration, ForceUnit, TorqueUnit};

/// The RDT header of every request (reference 2.2 \[H\]).
pub const RDT_HEADER: u16 = 0x1234;
/// Bytes of one RDT record (reference 2.3 \[H\]).
pub const RDT_RECORD_LEN: usize = 36;
/// Bytes of an RDT request.
pub const RDT_REQUEST_LEN: usize = 8;
/// The sensor's RDT UDP port (reference 2.1 \[H\]).
pub const RDT_PORT: u16 = 49152;
/// The Net F/T binary TCP command port (reference 2.1 \[M\]).
pub const CALINFO_PORT: u16 = 49151;
/// Bytes of a READCALINFO request.
pub const CALINFO_REQUEST_LEN: usize = 20;
/// Bytes of a READCALINFO reply.
pub const CALINFO_REPLY_LEN: usize = 24;

/// Why bytes are not valid RDT (or side-channel) data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum RdtError {
    /// A datagram whose length is not a positive multiple of 36.
    #[error("datagram of {0} bytes is not a positive multiple of 36")]
    Length(usize),
    /// A request of the wrong length.
    #[error("request of {0} bytes, expected 8")]
    RequestLength(usize),
    /// A request or reply without the 0x1234 header.
    #[error("header 0x{0:04x}, expected 0x1234")]
    Header(u16),
    /// An unknown command code.
    #[error("unknown RDT command 0x{0:04x}")]
    Command(u16),
    /// A READCALINFO reply of the wrong length.
    #[error("READCALINFO reply of {0} bytes, expected 24")]
    CalInfoLength(usize),
    /// A unit code outside the Net F/T numbering (1..=6).
    #[error("unknown {what} unit code {code}")]
    UnitCode {
        /// `"force"` or `"torque"`.
        what: &'static str,
        /// The code.
        code: u8,
    },
    /// A required XML field is missing or unreadable.
    #[error("netftapi2.xml: field `{0}` missing or invalid")]
    XmlField(&'static str),
    /// Counts per unit of zero.
    #[error("calibration reports zero counts per unit")]
    ZeroCounts,
}

/// An RDT command (reference 2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RdtCommand {
    /// 0x0000: stop streaming.
    Stop,
    /// 0x0002: real-time streaming, one record per datagram.
    StartRealtime,
    /// 0x0003: buffered streaming, several records per datagram.
    StartBuffered,
    /// 0x0004: multi-unit streaming (\[M\]; defined by clients, used by none).
    StartMultiUnit,
    /// 0x0041: reset the threshold latch (status bit 16).
    ResetLatch,
    /// 0x0042: software bias on the device.
    Bias,
}

impl RdtCommand {
    /// The wire code.
    pub const fn code(self) -> u16 {
        match self {
            Self::Stop => 0x0000,
            Self::StartRealtime => 0x0002,
            Self::StartBuffered => 0x0003,
            Self::StartMultiUnit => 0x0004,
            Self::ResetLatch => 0x0041,
            Self::Bias => 0x0042,
        }
    }

    /// From the wire code.
    pub const fn from_code(code: u16) -> Option<Self> {
        Some(match code {
            0x0000 => Self::Stop,
            0x0002 => Self::StartRealtime,
            0x0003 => Self::StartBuffered,
            0x0004 => Self::StartMultiUnit,
            0x0041 => Self::ResetLatch,
            0x0042 => Self::Bias,
            _ => return None,
        })
    }
}

/// An RDT request: header, command, sample count (0 = unlimited).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RdtRequest {
    /// The command.
    pub command: RdtCommand,
    /// Records to send, then stop; 0 = unlimited.
    pub sample_count: u32,
}

impl RdtRequest {
    /// The 8 request bytes, big-endian, with the sample count as a true u32 (reference
    /// 2.2's note on drivers that write only its low 16 bits).
    ///
    /// ```
    /// use fmc_ati::netft::codec::{RdtCommand, RdtRequest};
    /// let r = RdtRequest { command: RdtCommand::StartRealtime, sample_count: 70_000 };
    /// assert_eq!(r.encode(), [0x12, 0x34, 0x00, 0x02, 0x00, 0x01, 0x11, 0x70]);
    /// assert_eq!(RdtRequest::decode(&r.encode()), Ok(r));
    /// ```
    pub fn encode(&self) -> [u8; RDT_REQUEST_LEN] {
        let mut b = [0u8; 8];
        b[0..2].copy_from_slice(&RDT_HEADER.to_be_bytes());
        b[2..4].copy_from_slice(&self.command.code().to_be_bytes());
        b[4..8].copy_from_slice(&self.sample_count.to_be_bytes());
        b
    }

    /// Parses a request (the simulator's side).
    ///
    /// # Errors
    /// [`RdtError::RequestLength`], [`RdtError::Header`], [`RdtError::Command`].
    pub fn decode(bytes: &[u8]) -> Result<Self, RdtError> {
        if bytes.len() != RDT_REQUEST_LEN {
            return Err(RdtError::RequestLength(bytes.len()));
        }
        let header = u16::from_be_bytes([bytes[0], bytes[1]]);
        if header != RDT_HEADER {
            return Err(RdtError::Header(header));
        }
        let code = u16::from_be_bytes([bytes[2], bytes[3]]);
        let command = RdtCommand::from_code(code).ok_or(RdtError::Command(code))?;
        let sample_count = u32::from_be_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
        Ok(Self {
            command,
            sample_count,
        })
    }
}

/// One RDT record (reference 2.3 \[H\]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RdtRecord {
    /// Sequence number of the datagram.
    pub rdt_sequence: u32,
    /// The sensor's internal sample number.
    pub ft_sequence: u32,
    /// Status word (0 = healthy).
    pub status: u32,
    /// `[Fx Fy Fz Tx Ty Tz]` in counts.
    pub counts: [i32; 6],
}

fn be32(b: &[u8], at: usize) -> u32 {
    u32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

impl RdtRecord {
    /// The 36 bytes, big-endian.
    pub fn encode(&self) -> [u8; RDT_RECORD_LEN] {
        let mut b = [0u8; 36];
        b[0..4].copy_from_slice(&self.rdt_sequence.to_be_bytes());
        b[4..8].copy_from_slice(&self.ft_sequence.to_be_bytes());
        b[8..12].copy_from_slice(&self.status.to_be_bytes());
        for (i, c) in self.counts.iter().enumerate() {
            b[12 + 4 * i..16 + 4 * i].copy_from_slice(&c.to_be_bytes());
        }
        b
    }

    /// Decodes 36 bytes.
    pub fn decode(b: &[u8; RDT_RECORD_LEN]) -> Self {
        let mut counts = [0i32; 6];
        for (i, c) in counts.iter_mut().enumerate() {
            *c = be32(b, 12 + 4 * i) as i32;
        }
        Self {
            rdt_sequence: be32(b, 0),
            ft_sequence: be32(b, 4),
            status: be32(b, 8),
            counts,
        }
    }
}

/// The records of one datagram: real-time mode has exactly one, buffered mode several.
///
/// ```
/// use fmc_ati::netft::codec::{RdtRecord, parse_datagram};
/// let r = RdtRecord { rdt_sequence: 1, ft_sequence: 10, status: 0, counts: [1, 2, 3, 4, 5, 6] };
/// let mut d = r.encode().to_vec();
/// d.extend_from_slice(&RdtRecord { ft_sequence: 11, ..r }.encode());
/// let recs: Vec<_> = parse_datagram(&d)?.collect();
/// assert_eq!(recs.len(), 2);
/// assert_eq!(recs[1].ft_sequence, 11);
/// assert!(parse_datagram(&d[..35]).is_err());
/// # Ok::<(), fmc_ati::netft::codec::RdtError>(())
/// ```
///
/// # Errors
/// [`RdtError::Length`] unless the length is a positive multiple of 36.
pub fn parse_datagram(
    bytes: &[u8],
) -> Result<impl ExactSizeIterator<Item = RdtRecord> + '_, RdtError> {
    if bytes.is_empty() || !bytes.len().is_multiple_of(RDT_RECORD_LEN) {
        return Err(RdtError::Length(bytes.len()));
    }
    Ok(bytes.chunks_exact(RDT_RECORD_LEN).map(|c| {
        let mut a = [0u8; RDT_RECORD_LEN];
        a.copy_from_slice(c);
        RdtRecord::decode(&a)
    }))
}

/// Which device's status-bit table applies (reference 2.6).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum StatusLayout {
    /// Net F/T (9105-NETB) \[M\].
    #[default]
    NetFt,
    /// Ethernet Axia \[H\].
    Axia,
}

/// A decoded status word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DecodedStatus {
    /// The driver-independent flags.
    pub flags: StatusFlags,
    /// Whether the word reports an error (not only warnings).
    pub is_error: bool,
}

const NETFT_NAMES: [(u32, &str); 31] = [
    (31, "error summary"),
    (30, "CPU or RAM error"),
    (29, "digital board error"),
    (28, "analog board error"),
    (27, "serial link communication error"),
    (26, "program memory verification error"),
    (25, "halted: configuration errors"),
    (24, "settings validation error"),
    (23, "configuration incompatible with calibration"),
    (22, "network communication failure"),
    (21, "CAN communication error"),
    (20, "RDT communication error"),
    (19, "EtherNet/IP protocol failure"),
    (18, "DeviceNet protocol failure"),
    (17, "transducer saturation or A/D error"),
    (16, "monitor condition latched"),
    (14, "watchdog timeout"),
    (13, "stack check error"),
    (12, "serial EEPROM failure"),
    (11, "serial flash failure"),
    (10, "analog board watchdog timeout"),
    (9, "gauge excitation current too high"),
    (8, "gauge excitation current too low"),
    (7, "artificial analog ground out of range"),
    (6, "analog board supply too high"),
    (5, "analog board supply too low"),
    (4, "serial link data unavailable"),
    (3, "reference voltage or power monitoring error"),
    (2, "internal temperature error"),
    (1, "HTTP protocol failure"),
    (0, "reserved bit 0"),
];

const AXIA_NAMES: [(u32, &str); 12] = [
    (0, "internal temperature out of range"),
    (1, "supply voltage out of range"),
    (2, "broken gauge"),
    (3, "busy"),
    (5, "other error"),
    (7, "calibration not accessible"),
    (16, "monitor condition latched"),
    (27, "gauge out of range"),
    (28, "simulated error"),
    (29, "calibration checksum error"),
    (30, "F/T out of range (saturated)"),
    (31, "any error"),
];

impl StatusLayout {
    /// Decodes a status word into flags (reference 2.6).
    ///
    /// * Net F/T: 0 is healthy; bit 17 is saturation; bit 31 plus bit 16 alone
    ///   (0x80010000) is a latched monitor, a warning; any other set bit is an error.
    /// * Axia: bits 3 (busy), 16 (monitor latched) and 28 (simulated error) are warnings;
    ///   bits 27 and 30 are saturation; the others listed are errors; bit 31 accompanies
    ///   every error and counts only with one.
    ///
    /// ```
    /// use fmc_ati::netft::codec::StatusLayout;
    /// use fmc_devices::StatusFlags;
    /// let s = StatusLayout::NetFt.decode(0x8002_0000);
    /// assert!(s.is_error && s.flags.contains(StatusFlags::SATURATED));
    /// let w = StatusLayout::NetFt.decode(0x8001_0000);
    /// assert!(!w.is_error && w.flags.contains(StatusFlags::MONITOR_LATCHED));
    /// assert!(StatusLayout::Axia.decode(0xC000_0000).flags.contains(StatusFlags::SATURATED));
    /// ```
    pub fn decode(self, word: u32) -> DecodedStatus {
        let bit = |n: u32| word & (1 << n) != 0;
        let mut flags = StatusFlags::OK;
        let is_error = match self {
            Self::NetFt => {
                if bit(16) {
                    flags.insert(StatusFlags::MONITOR_LATCHED);
                }
                if bit(17) {
                    flags.insert(StatusFlags::SATURATED);
                }
                let causes = word & !((1 << 31) | (1 << 16) | (1 << 17));
                if causes != 0 || word == 1 << 31 {
                    flags.insert(StatusFlags::DEVICE_ERROR);
                }
                flags.is_error()
            }
            Self::Axia => {
                if bit(3) {
                    flags.insert(StatusFlags::BUSY);
                }
                if bit(16) {
                    flags.insert(StatusFlags::MONITOR_LATCHED);
                }
                if bit(28) {
                    flags.insert(StatusFlags::SIMULATED_ERROR);
                }
                if bit(27) || bit(30) {
                    flags.insert(StatusFlags::SATURATED);
                }
                let warnings = (1 << 3) | (1 << 16) | (1 << 28);
                let saturation = (1 << 27) | (1 << 30);
                let errors = word & !(warnings | saturation | (1 << 31));
                if errors != 0 || (bit(31) && word & saturation == 0) {
                    flags.insert(StatusFlags::DEVICE_ERROR);
                }
                flags.is_error()
            }
        };
        DecodedStatus { flags, is_error }
    }

    /// Names of the set bits, for diagnostics (allocates; not for the hot path).
    pub fn describe(self, word: u32) -> Vec<&'static str> {
        let table: &[(u32, &str)] = match self {
            Self::NetFt => &NETFT_NAMES,
            Self::Axia => &AXIA_NAMES,
        };
        (0..32u32)
            .rev()
            .filter(|b| word & (1 << b) != 0)
            .map(|b| {
                table
                    .iter()
                    .find(|(n, _)| *n == b)
                    .map_or("reserved", |(_, s)| s)
            })
            .collect()
    }

    /// The status word a saturated sensor reports (bit 31 with bit 17 on a Net F/T,
    /// bit 30 on an Axia).
    pub const fn saturation_word(self) -> u32 {
        match self {
            Self::NetFt => 0x8002_0000,
            Self::Axia => 0xC000_0000,
        }
    }
}

/// What one sequence number means relative to the last (reference 2.3's rule: the signed
/// 32-bit difference d; d < 1 is out of order or a duplicate, d > 1 means d − 1 lost).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    /// The first packet since a reset.
    First,
    /// The next packet (d = 1).
    InOrder,
    /// `lost` packets were skipped (d = lost + 1).
    Gap {
        /// Packets lost.
        lost: u32,
    },
    /// A duplicate or late packet (−[`SequenceTracker::RESTART_THRESHOLD`] < d ≤ 0): drop it.
    OutOfOrder,
    /// A jump far backwards: the stream restarted (a new start command); re-based.
    Restart,
}

/// Tracks `rdt_sequence` across datagrams with wrap-around (signed 32-bit differences).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SequenceTracker {
    last: Option<u32>,
}

impl SequenceTracker {
    /// Backward jumps larger than this are a restart, not a late packet.
    pub const RESTART_THRESHOLD: i32 = 4096;

    /// A tracker with no history.
    pub const fn new() -> Self {
        Self { last: None }
    }

    /// Forgets the history (after a new start command).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Classifies `seq` and, unless it is out of order, makes it the last one.
    ///
    /// ```
    /// use fmc_ati::netft::codec::{SequenceEvent, SequenceTracker};
    /// let mut t = SequenceTracker::new();
    /// assert_eq!(t.observe(u32::MAX), SequenceEvent::First);
    /// assert_eq!(t.observe(0), SequenceEvent::InOrder); // wraps
    /// assert_eq!(t.observe(3), SequenceEvent::Gap { lost: 2 });
    /// assert_eq!(t.observe(3), SequenceEvent::OutOfOrder);
    /// ```
    pub fn observe(&mut self, seq: u32) -> SequenceEvent {
        let Some(last) = self.last else {
            self.last = Some(seq);
            return SequenceEvent::First;
        };
        let d = seq.wrapping_sub(last) as i32;
        let ev = match d {
            1 => SequenceEvent::InOrder,
            d if d > 1 => SequenceEvent::Gap {
                lost: (d - 1) as u32,
            },
            d if d > -Self::RESTART_THRESHOLD => return SequenceEvent::OutOfOrder,
            _ => SequenceEvent::Restart,
        };
        self.last = Some(seq);
        ev
    }
}

/// Widens a wrapping 32-bit counter into a monotonic 64-bit one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Widened {
    last_raw: Option<u32>,
    value: u64,
}

impl Widened {
    /// Feeds the next raw value; returns the widened value and whether the counter went
    /// backwards or stalled (then the widened value still advances by one).
    pub fn next(&mut self, raw: u32) -> (u64, bool) {
        let fault = match self.last_raw {
            None => {
                self.value = u64::from(raw);
                false
            }
            Some(last) => {
                let d = raw.wrapping_sub(last) as i32;
                if d >= 1 {
                    self.value += d as u64;
                    false
                } else {
                    self.value += 1;
                    true
                }
            }
        };
        self.last_raw = Some(raw);
        (self.value, fault)
    }
}

/// The READCALINFO request (TCP 49151, reference 2.5 \[M\]): command byte 1, then zeros.
pub const fn calinfo_request() -> [u8; CALINFO_REQUEST_LEN] {
    let mut b = [0u8; CALINFO_REQUEST_LEN];
    b[0] = 1;
    b
}

/// A READCALINFO reply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalInfo {
    /// The calibration it gives.
    pub calibration: Calibration,
    /// The six 16-bit scale factors (meaning not documented; kept for diagnostics).
    pub scale_factors: [u16; 6],
}

/// Parses a READCALINFO reply: u16 header 0x1234, u8 force unit, u8 torque unit, u32
/// counts per force, u32 counts per torque, six u16 scale factors (big-endian).
///
/// # Errors
/// [`RdtError::CalInfoLength`], [`RdtError::Header`], [`RdtError::UnitCode`],
/// [`RdtError::ZeroCounts`].
pub fn parse_calinfo(bytes: &[u8]) -> Result<CalInfo, RdtError> {
    if bytes.len() != CALINFO_REPLY_LEN {
        return Err(RdtError::CalInfoLength(bytes.len()));
    }
    let header = u16::from_be_bytes([bytes[0], bytes[1]]);
    if header != RDT_HEADER {
        return Err(RdtError::Header(header));
    }
    let force_unit = ForceUnit::from_netft_code(bytes[2]).ok_or(RdtError::UnitCode {
        what: "force",
        code: bytes[2],
    })?;
    let torque_unit = TorqueUnit::from_netft_code(bytes[3]).ok_or(RdtError::UnitCode {
        what: "torque",
        code: bytes[3],
    })?;
    let cpf = be32(bytes, 4);
    let cpt = be32(bytes, 8);
    if cpf == 0 || cpt == 0 {
        return Err(RdtError::ZeroCounts);
    }
    let mut scale_factors = [0u16; 6];
    for (i, s) in scale_factors.iter_mut().enumerate() {
        *s = u16::from_be_bytes([bytes[12 + 2 * i], bytes[13 + 2 * i]]);
    }
    Ok(CalInfo {
        calibration: Calibration {
            counts_per_force: f64::from(cpf),
            counts_per_torque: f64::from(cpt),
            force_unit,
            torque_unit,
        },
        scale_factors,
    })
}

/// Encodes a READCALINFO reply (the simulator's side). Counts per unit are rounded to
/// u32.
pub fn encode_calinfo(info: &CalInfo) -> [u8; CALINFO_REPLY_LEN] {
    let mut b = [0u8; CALINFO_REPLY_LEN];
    b[0..2].copy_from_slice(&RDT_HEADER.to_be_bytes());
    b[2] = info.calibration.force_unit.netft_code();
    b[3] = info.calibration.torque_unit.netft_code();
    let cpf = info
        .calibration
        .counts_per_force
        .round()
        .clamp(1.0, f64::from(u32::MAX)) as u32;
    let cpt = info
        .calibration
        .counts_per_torque
        .round()
        .clamp(1.0, f64::from(u32::MAX)) as u32;
    b[4..8].copy_from_slice(&cpf.to_be_bytes());
    b[8..12].copy_from_slice(&cpt.to_be_bytes());
    for (i, s) in info.scale_factors.iter().enumerate() {
        b[12 + 2 * i..14 + 2 * i].copy_from_slice(&s.to_be_bytes());
    }
    b
}

/// The text of the first `<tag>…</tag>` element in a flat XML document, trimmed; `None`
/// if absent. Enough for `netftapi2.xml`, which is flat (reference 2.5); no entities,
/// attributes or nesting are interpreted.
pub fn xml_field<'a>(doc: &'a str, tag: &str) -> Option<&'a str> {
    let mut rest = doc;
    loop {
        let open = rest.find('<')?;
        rest = &rest[open + 1..];
        let close = rest.find('>')?;
        let name = &rest[..close];
        rest = &rest[close + 1..];
        if name == tag {
            let end = rest.find("</")?;
            let value = &rest[..end];
            let after = &rest[end + 2..];
            return after
                .strip_prefix(tag)
                .filter(|a| a.trim_start().starts_with('>'))
                .map(|_| value.trim());
        }
    }
}

/// The fields of `netftapi2.xml` a driver uses.
#[derive(Debug, Clone, PartialEq)]
pub struct NetFtXml {
    /// Counts per unit and units (`cfgcpf`, `cfgcpt`, `scfgfu`/`cfgfu`, `scfgtu`/`cfgtu`).
    pub calibration: Calibration,
    /// The RDT output rate, Hz (`comrdtrate`), if given.
    pub rdt_rate_hz: Option<u32>,
    /// The product name (`prodname`), if given.
    pub product: Option<String>,
}

/// Parses `netftapi2.xml` (reference 2.5 \[H\]): `cfgcpf`, `cfgcpt` are required; the units
/// come from the text tags `scfgfu`/`scfgtu` or else the codes `cfgfu`/`cfgtu`.
///
/// ```
/// use fmc_ati::netft::codec::parse_netft_xml;
/// let doc = "<?xml version=\"1.0\"?><netft><cfgcpf>1000000</cfgcpf><cfgcpt>1000000</cfgcpt>\
///            <scfgfu>N</scfgfu><scfgtu>Nm</scfgtu><comrdtrate>7000</comrdtrate></netft>";
/// let x = parse_netft_xml(doc)?;
/// assert_eq!(x.calibration.counts_per_force, 1.0e6);
/// assert_eq!(x.rdt_rate_hz, Some(7000));
/// # Ok::<(), fmc_ati::netft::codec::RdtError>(())
/// ```
///
/// # Errors
/// [`RdtError::XmlField`] naming the missing or invalid field; [`RdtError::ZeroCounts`].
pub fn parse_netft_xml(doc: &str) -> Result<NetFtXml, RdtError> {
    let num = |tag: &'static str| -> Result<f64, RdtError> {
        xml_field(doc, tag)
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or(RdtError::XmlField(tag))
    };
    let cpf = num("cfgcpf")?;
    let cpt = num("cfgcpt")?;
    if cpf == 0.0 || cpt == 0.0 {
        return Err(RdtError::ZeroCounts);
    }
    let force_unit = match xml_field(doc, "scfgfu") {
        Some(t) => ForceUnit::from_text(t).ok_or(RdtError::XmlField("scfgfu"))?,
        None => xml_field(doc, "cfgfu")
            .and_then(|v| v.parse::<u8>().ok())
            .and_then(ForceUnit::from_netft_code)
            .ok_or(RdtError::XmlField("scfgfu"))?,
    };
    let torque_unit = match xml_field(doc, "scfgtu") {
        Some(t) => TorqueUnit::from_text(t).ok_or(RdtError::XmlField("scfgtu"))?,
        None => xml_field(doc, "cfgtu")
            .and_then(|v| v.parse::<u8>().ok())
            .and_then(TorqueUnit::from_netft_code)
            .ok_or(RdtError::XmlField("scfgtu"))?,
    };
    Ok(NetFtXml {
        calibration: Calibration {
            counts_per_force: cpf,
            counts_per_torque: cpt,
            force_unit,
            torque_unit,
        },
        rdt_rate_hz: xml_field(doc, "comrdtrate").and_then(|v| v.parse().ok()),
        product: xml_field(doc, "prodname").map(str::to_string),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_lengths_are_checked() {
        let r = RdtRecord {
            rdt_sequence: 0xdead_beef,
            ft_sequence: 7,
            status: 0x8000_0001,
            counts: [i32::MIN, -1, 0, 1, i32::MAX, 123_456],
        };
        assert_eq!(RdtRecord::decode(&r.encode()), r);
        assert_eq!(parse_datagram(&[]).err(), Some(RdtError::Length(0)));
        assert_eq!(parse_datagram(&[0; 37]).err(), Some(RdtError::Length(37)));
        assert_eq!(parse_datagram(&[0; 72]).map(|i| i.len()).ok(), Some(2));
    }

    #[test]
    fn requests_are_validated() {
        assert_eq!(RdtRequest::decode(&[0; 7]), Err(RdtError::RequestLength(7)));
        assert_eq!(RdtRequest::decode(&[0; 8]), Err(RdtError::Header(0)));
        assert_eq!(
            RdtRequest::decode(&[0x12, 0x34, 0, 9, 0, 0, 0, 0]),
            Err(RdtError::Command(9))
        );
        for c in [
            RdtCommand::Stop,
            RdtCommand::StartBuffered,
            RdtCommand::ResetLatch,
            RdtCommand::Bias,
            RdtCommand::StartMultiUnit,
        ] {
            let r = RdtRequest {
                command: c,
                sample_count: u32::MAX,
            };
            assert_eq!(RdtRequest::decode(&r.encode()), Ok(r));
        }
    }

    #[test]
    fn netft_status_bits() {
        let s = StatusLayout::NetFt;
        assert!(!s.decode(0).is_error);
        assert!(s.decode(0x8000_0000).is_error);
        let d = s.decode(0x8000_0200); // bit 9: excitation too high
        assert!(d.is_error && d.flags.contains(StatusFlags::DEVICE_ERROR));
        assert!(!d.flags.contains(StatusFlags::SATURATED));
        let sat = s.decode(0x8002_0000);
        assert!(sat.flags.contains(StatusFlags::SATURATED));
        assert!(!sat.flags.contains(StatusFlags::DEVICE_ERROR));
        assert_eq!(
            s.describe(0x8002_0000),
            vec!["error summary", "transducer saturation or A/D error"]
        );
    }

    #[test]
    fn axia_status_bits() {
        let a = StatusLayout::Axia;
        assert!(
            a.decode(0x8000_0001)
                .flags
                .contains(StatusFlags::DEVICE_ERROR)
        );
        assert!(a.decode(0x8800_0000).flags.contains(StatusFlags::SATURATED));
        let busy = a.decode(1 << 3);
        assert!(!busy.is_error && busy.flags.contains(StatusFlags::BUSY));
        assert!(!a.decode(1 << 28).is_error);
        assert!(
            !a.decode(0xC000_0000)
                .flags
                .contains(StatusFlags::DEVICE_ERROR)
        );
    }

    #[test]
    fn sequences_wrap_gap_and_restart() {
        let mut t = SequenceTracker::new();
        assert_eq!(t.observe(10), SequenceEvent::First);
        assert_eq!(t.observe(11), SequenceEvent::InOrder);
        assert_eq!(t.observe(9), SequenceEvent::OutOfOrder);
        assert_eq!(t.observe(15), SequenceEvent::Gap { lost: 3 });
        assert_eq!(t.observe(1_000_000), SequenceEvent::Gap { lost: 999_984 });
        assert_eq!(t.observe(1), SequenceEvent::Restart);
        assert_eq!(t.observe(2), SequenceEvent::InOrder);
        let mut w = Widened::default();
        assert_eq!(w.next(u32::MAX - 1), (u64::from(u32::MAX - 1), false));
        assert_eq!(w.next(1), (u64::from(u32::MAX) + 2, false));
        assert_eq!(w.next(1), (u64::from(u32::MAX) + 3, true));
    }

    #[test]
    fn calinfo_round_trips() {
        let info = CalInfo {
            calibration: Calibration::netft_default(),
            scale_factors: [1, 2, 3, 4, 5, 6],
        };
        let b = encode_calinfo(&info);
        assert_eq!(parse_calinfo(&b), Ok(info));
        let mut bad = b;
        bad[2] = 0;
        assert_eq!(
            parse_calinfo(&bad),
            Err(RdtError::UnitCode {
                what: "force",
                code: 0
            })
        );
        assert_eq!(parse_calinfo(&b[..23]), Err(RdtError::CalInfoLength(23)));
        assert_eq!(calinfo_request()[0], 1);
    }

    #[test]
    fn xml_fields() {
        let doc = "<a><cfgcpf> 42 </cfgcpf><cfgcpt>7</cfgcpt><cfgfu>1</cfgfu><cfgtu>1</cfgtu></a>";
        assert_eq!(xml_field(doc, "cfgcpf"), Some("42"));
        assert_eq!(xml_field(doc, "nope"), None);
        assert_eq!(xml_field("<x>1</y>", "x"), None);
        let x = parse_netft_xml(doc).unwrap();
        assert_eq!(x.calibration.force_unit, ForceUnit::PoundForce);
        assert_eq!(x.calibration.torque_unit, TorqueUnit::PoundForceInch);
        assert_eq!(
            parse_netft_xml("<cfgcpf>1</cfgcpf>"),
            Err(RdtError::XmlField("cfgcpt"))
        );
        assert_eq!(
            parse_netft_xml("<cfgcpf>0</cfgcpf><cfgcpt>1</cfgcpt>"),
            Err(RdtError::ZeroCounts)
        );
    }
}
