//! The M5 frame codec: every host command and module reply of the PowerCube CAN protocol
//! (reference `powercube-can.md` §2–§8), pure and allocation-free.
//!
//! * [`HostMessage`] — host → module frames: per-module [`Request`]s on `0x0E0+id` (PUT)
//!   and `0x0C0+id` (GET), and [`BroadcastCommand`]s on `0x100`.
//! * [`ModuleMessage`] — module → host frames: [`Reply`]s on `0x0A0+id` and the state
//!   message on `0x060+id`.
//!
//! Encoding and decoding are exact inverses: `decode(encode(m)) == m` for every message,
//! and `encode(decode(f)) == f` for every frame that decodes (bytes the reference leaves
//! open, such as the tail of an acknowledge, are kept in a [`Tail`]). A frame that is not
//! a valid message gives a typed [`CodecError`], never a panic (fuzzed:
//! `fuzz/fuzz_targets/powercube_frame.rs`).
//!
//! ```
//! use fmc_powercube::codec::{HostMessage, Motion, MotionValue, ModuleId, Request};
//! // Module 3, FRAMP to 0.5 rad (reference §5): ID 0x0E3, [0x0B, 0x04, f32 LE].
//! let m = HostMessage::To(ModuleId::new(3)?, Request::Motion(Motion::plain(MotionValue::ramp(0.5)?)));
//! let f = m.encode()?;
//! assert_eq!(f.id().raw(), 0x0e3);
//! assert_eq!(f.data(), &[0x0b, 0x04, 0x00, 0x00, 0x00, 0x3f]);
//! assert_eq!(HostMessage::decode(&f)?, m);
//! # Ok::<(), fmc_powercube::codec::CodecError>(())
//! ```

mod params;
mod state;

use core::fmt;

use fmc_can::BitRate;
use fmc_devices::{CanFrame, CanId, Error, ErrorKind};
use thiserror::Error;

pub use params::{Access, DataType, ParamId, ParamValue};
pub use state::{ConfigWord, CubeState, Fault, ShortState};

/// Base identifier of PUT frames (commands and parameter writes), `0x0E0 + id` (§2 \[H\]).
pub const PUT_BASE: u16 = 0x0e0;
/// Base identifier of GET frames (parameter reads), `0x0C0 + id` (§2 \[H\]).
pub const GET_BASE: u16 = 0x0c0;
/// Base identifier of module replies, `0x0A0 + id` (§2 \[H\]).
pub const ACK_BASE: u16 = 0x0a0;
/// Base identifier of the module state message, `0x060 + id` (§2 \[L\]).
pub const STATE_BASE: u16 = 0x060;
/// The broadcast identifier (§2 \[H\]).
pub const BROADCAST_ID: u16 = 0x100;

/// Command code of SET EXTENDED (§4).
pub const CMD_SET_EXTENDED: u8 = 0x08;
/// Command code of GET EXTENDED (§4).
pub const CMD_GET_EXTENDED: u8 = 0x0a;
/// Command code of SET MOTION (§4).
pub const CMD_SET_MOTION: u8 = 0x0b;

/// What went wrong decoding or encoding a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum CodecError {
    /// The identifier is not PowerCube traffic in this direction.
    #[error("CAN id 0x{0:03x} is not a PowerCube identifier for this direction")]
    ForeignId(u16),
    /// A frame without data.
    #[error("frame without data")]
    Empty,
    /// A command code the protocol does not have (in this position).
    #[error("unknown command code 0x{0:02x}")]
    UnknownCommand(u8),
    /// A command the reference lists but whose layout is unknown (`0x03`, `0x04`, `0x0D`).
    #[error("command 0x{0:02x} has no documented layout and is not supported")]
    UnsupportedCommand(u8),
    /// A parameter ID this crate does not know.
    #[error("unknown parameter 0x{0:02x}")]
    UnknownParam(u8),
    /// A motion sub-ID the protocol does not have.
    #[error("unknown motion sub-ID 0x{0:02x}")]
    UnknownMotion(u8),
    /// The data length does not fit the message.
    #[error("{what}: {got} data bytes, expected {expected}")]
    BadLength {
        /// The message.
        what: &'static str,
        /// Expected length(s), as text.
        expected: &'static str,
        /// Data length received.
        got: usize,
    },
    /// A payload byte has a value the message does not allow.
    #[error("{what}: invalid payload byte 0x{value:02x}")]
    BadPayload {
        /// The message.
        what: &'static str,
        /// The byte.
        value: u8,
    },
    /// A parameter value of the wrong type was given to the encoder.
    #[error("parameter 0x{param:02x} takes {expected:?}, got {got:?}")]
    TypeMismatch {
        /// The parameter ID.
        param: u8,
        /// Its type.
        expected: DataType,
        /// The value's type.
        got: DataType,
    },
    /// A module address outside 1..=31.
    #[error("module id {0} is outside 1..=31")]
    BadModuleId(u8),
    /// A float a host frame would carry is NaN or infinite as a 32-bit float (every
    /// float on the wire is IEEE-754 single precision, §7 \[H\]; an `f64` beyond
    /// ±3.4e38 becomes infinite there). See [`WireF32`].
    #[error("{what} is not a finite 32-bit float")]
    NonFinite {
        /// The value, e.g. `"velocity"`.
        what: &'static str,
    },
}

impl Error for CodecError {
    fn kind(&self) -> ErrorKind {
        match self {
            CodecError::TypeMismatch { .. }
            | CodecError::BadModuleId(_)
            | CodecError::NonFinite { .. } => ErrorKind::InvalidCommand,
            _ => ErrorKind::Protocol,
        }
    }
}

/// A module address, 1..=31 (§2 \[H\]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ModuleId(u8);

impl ModuleId {
    /// Module `id` (1..=31).
    ///
    /// # Errors
    /// [`CodecError::BadModuleId`] otherwise.
    pub const fn new(id: u8) -> Result<ModuleId, CodecError> {
        if id >= 1 && id <= 31 {
            Ok(ModuleId(id))
        } else {
            Err(CodecError::BadModuleId(id))
        }
    }

    /// Every valid address, 1..=31 (the scan range of LIBM5).
    pub fn all() -> impl Iterator<Item = ModuleId> {
        (1..=31).map(ModuleId)
    }

    /// The address.
    pub const fn get(self) -> u8 {
        self.0
    }

    /// `0x0E0 + id`.
    pub fn put_id(self) -> CanId {
        can_id(PUT_BASE + u16::from(self.0))
    }
    /// `0x0C0 + id`.
    pub fn get_id(self) -> CanId {
        can_id(GET_BASE + u16::from(self.0))
    }
    /// `0x0A0 + id`.
    pub fn ack_id(self) -> CanId {
        can_id(ACK_BASE + u16::from(self.0))
    }
    /// `0x060 + id`.
    pub fn state_id(self) -> CanId {
        can_id(STATE_BASE + u16::from(self.0))
    }
}

impl fmt::Display for ModuleId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "module {}", self.0)
    }
}

#[allow(clippy::panic)] // only evaluated in constants: a bad one fails the build, never a run
const fn const_id(raw: u16) -> CanId {
    match CanId::new(raw) {
        Ok(id) => id,
        Err(_) => panic!("CAN identifier constant out of range"),
    }
}

/// The broadcast identifier as a [`CanId`].
pub const BROADCAST_CAN_ID: CanId = const_id(BROADCAST_ID);

fn can_id(raw: u16) -> CanId {
    // Every base + 31 is at most 0x11f, far below 0x7ff: the fallback is never taken.
    CanId::new(raw).unwrap_or(BROADCAST_CAN_ID)
}

/// The address part of `raw` if it is `base + 1..=31`.
fn split(raw: u16, base: u16) -> Option<ModuleId> {
    if raw > base && raw <= base + 31 {
        ModuleId::new((raw - base) as u8).ok()
    } else {
        None
    }
}

/// The CAN bit-rate codes of parameter `0x22` and the broadcast SET BAUD RATE (§1: 0 =
/// 125k \[M\], 1 = 250k, 2 = 500k, 3 = 1M \[H\]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BaudCode {
    /// 125 kbit/s (code 0).
    K125,
    /// 250 kbit/s (code 1, LIBM5's default).
    K250,
    /// 500 kbit/s (code 2).
    K500,
    /// 1 Mbit/s (code 3).
    M1,
}

impl BaudCode {
    /// The wire code.
    pub const fn code(self) -> u8 {
        match self {
            BaudCode::K125 => 0,
            BaudCode::K250 => 1,
            BaudCode::K500 => 2,
            BaudCode::M1 => 3,
        }
    }
    /// The code's bit rate.
    pub const fn from_code(code: u8) -> Option<BaudCode> {
        match code {
            0 => Some(BaudCode::K125),
            1 => Some(BaudCode::K250),
            2 => Some(BaudCode::K500),
            3 => Some(BaudCode::M1),
            _ => None,
        }
    }
    /// Bits per second.
    pub const fn bits_per_second(self) -> u32 {
        self.rate().bits_per_second()
    }

    /// The bus bit rate of this code.
    pub const fn rate(self) -> BitRate {
        match self {
            BaudCode::K125 => BitRate::K125,
            BaudCode::K250 => BitRate::K250,
            BaudCode::K500 => BitRate::K500,
            BaudCode::M1 => BitRate::M1,
        }
    }

    /// The code of a bus bit rate (parameter `0x22`, broadcast SET BAUD RATE).
    ///
    /// ```
    /// use fmc_powercube::bus::BitRate;
    /// use fmc_powercube::codec::BaudCode;
    /// assert_eq!(BaudCode::of(BitRate::M1).code(), 3);
    /// assert_eq!(BaudCode::of(BitRate::K250).rate(), BitRate::K250);
    /// ```
    pub const fn of(rate: BitRate) -> BaudCode {
        match rate {
            BitRate::K125 => BaudCode::K125,
            BitRate::K250 => BaudCode::K250,
            BitRate::K500 => BaudCode::K500,
            BitRate::M1 => BaudCode::M1,
        }
    }
}

impl From<BitRate> for BaudCode {
    fn from(rate: BitRate) -> Self {
        BaudCode::of(rate)
    }
}

impl From<BaudCode> for BitRate {
    fn from(code: BaudCode) -> Self {
        code.rate()
    }
}

/// A per-module command without payload (§4), sent on `0x0E0+id` with DLC 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// `0x00` RESET: clear the error / halt state.
    Reset,
    /// `0x01` HOME: start homing.
    Home,
    /// `0x02` HALT: emergency stop.
    Halt,
    /// `0x09` RECALC PID parameters.
    RecalcPid,
    /// `0x10` SAVE PARAMETERS to flash (\[M\], LIBM5 only).
    SaveParameters,
}

impl Command {
    /// The command code.
    pub const fn code(self) -> u8 {
        match self {
            Command::Reset => 0x00,
            Command::Home => 0x01,
            Command::Halt => 0x02,
            Command::RecalcPid => 0x09,
            Command::SaveParameters => 0x10,
        }
    }
    /// The command with this code.
    pub const fn from_code(code: u8) -> Option<Command> {
        match code {
            0x00 => Some(Command::Reset),
            0x01 => Some(Command::Home),
            0x02 => Some(Command::Halt),
            0x09 => Some(Command::RecalcPid),
            0x10 => Some(Command::SaveParameters),
            _ => None,
        }
    }
}

/// A command on the broadcast identifier `0x100` (§4; no module answers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BroadcastCommand {
    /// `0x00` RESET all modules.
    Reset,
    /// `0x01` HOME all modules.
    Home,
    /// `0x02` HALT all modules.
    Halt,
    /// `0x07` WATCHDOG refresh.
    Watchdog,
    /// `0x0E` SAVE POSITION (read back with parameter `0x63`).
    SavePosition,
    /// `0x0F` START MOTION: start every buffered (sync-motion) command.
    StartMotion,
    /// `0x09` SET BAUD RATE, always 2 bytes `[0x09, code]`.
    SetBaudRate(BaudCode),
}

impl BroadcastCommand {
    /// The command code.
    pub const fn code(self) -> u8 {
        match self {
            BroadcastCommand::Reset => 0x00,
            BroadcastCommand::Home => 0x01,
            BroadcastCommand::Halt => 0x02,
            BroadcastCommand::Watchdog => 0x07,
            BroadcastCommand::SavePosition => 0x0e,
            BroadcastCommand::StartMotion => 0x0f,
            BroadcastCommand::SetBaudRate(_) => 0x09,
        }
    }
}

/// The ICUR current value: KTH sends it as int16 (DLC 4), LIBM5 as int32 (DLC 6); §5 \[M\].
/// Both are accepted and re-encoded as received.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RawCurrent {
    /// Two bytes (DLC 4).
    I16(i16),
    /// Four bytes (DLC 6).
    I32(i32),
}

impl RawCurrent {
    /// The value in digits.
    pub fn digits(self) -> i32 {
        match self {
            RawCurrent::I16(v) => i32::from(v),
            RawCurrent::I32(v) => v,
        }
    }
}

/// The kind of a SET MOTION command, without its value (§5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionKind {
    /// Ramp move to a float position.
    FRamp,
    /// Float position in a given time.
    FStep,
    /// Float velocity.
    FVel,
    /// Float current.
    FCur,
    /// Ramp move to a tick position.
    IRamp,
    /// Tick position in a given time.
    IStep,
    /// Tick velocity.
    IVel,
    /// Raw current (digits).
    ICur,
}

impl MotionKind {
    /// The plain sub-ID (simple acknowledge); the extended-ack sub-ID is this + 10.
    pub const fn plain_sub_id(self) -> u8 {
        match self {
            MotionKind::FRamp => 4,
            MotionKind::FStep => 6,
            MotionKind::FVel => 7,
            MotionKind::FCur => 8,
            MotionKind::IRamp => 9,
            MotionKind::IStep => 11,
            MotionKind::IVel => 12,
            MotionKind::ICur => 13,
        }
    }

    /// The kind and ack mode of a sub-ID: `(kind, extended)`.
    pub const fn from_sub_id(sub: u8) -> Option<(MotionKind, bool)> {
        let (plain, ext) = if sub >= 14 {
            (sub - 10, true)
        } else {
            (sub, false)
        };
        let k = match plain {
            4 => MotionKind::FRamp,
            6 => MotionKind::FStep,
            7 => MotionKind::FVel,
            8 => MotionKind::FCur,
            9 => MotionKind::IRamp,
            11 => MotionKind::IStep,
            12 => MotionKind::IVel,
            13 => MotionKind::ICur,
            _ => return None,
        };
        Some((k, ext))
    }

    /// Whether the extended acknowledge carries an int32 tick position (I-variants).
    pub const fn is_integer(self) -> bool {
        matches!(
            self,
            MotionKind::IRamp | MotionKind::IStep | MotionKind::IVel | MotionKind::ICur
        )
    }
}

/// A float as a host frame carries it: IEEE-754 single precision (§7 \[H\]) and
/// finite. The value is private and checked at construction, so a motion command can
/// never put NaN or an infinity on the bus (as `fmc_devices::JointCommand` never holds
/// one): [`WireF32::from_f64`] checks *after* the conversion, where `1e300` becomes
/// infinite, and decoding a frame whose float is not finite is a
/// [`CodecError::NonFinite`].
///
/// ```
/// use fmc_powercube::codec::WireF32;
/// assert_eq!(WireF32::from_f64("velocity", 0.5)?.get(), 0.5);
/// assert!(WireF32::from_f64("velocity", 1e300).is_err()); // +inf as f32
/// assert!(WireF32::from_f64("velocity", f64::NAN).is_err());
/// assert!(WireF32::new("current", f32::INFINITY).is_err());
/// # Ok::<(), fmc_powercube::codec::CodecError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct WireF32(f32);

impl WireF32 {
    /// Zero.
    pub const ZERO: WireF32 = WireF32(0.0);

    /// `v` if it is finite.
    ///
    /// # Errors
    /// [`CodecError::NonFinite`] naming `what` otherwise.
    pub const fn new(what: &'static str, v: f32) -> Result<WireF32, CodecError> {
        if v.is_finite() {
            Ok(WireF32(v))
        } else {
            Err(CodecError::NonFinite { what })
        }
    }

    /// `v` rounded to single precision, if that is finite (`|v|` up to about 3.4e38).
    ///
    /// # Errors
    /// [`CodecError::NonFinite`] naming `what` for NaN, an infinity, or a value that
    /// overflows `f32`.
    pub fn from_f64(what: &'static str, v: f64) -> Result<WireF32, CodecError> {
        WireF32::new(what, v as f32)
    }

    /// The value.
    pub const fn get(self) -> f32 {
        self.0
    }

    /// The value as `f64` (exact).
    pub fn to_f64(self) -> f64 {
        f64::from(self.0)
    }

    fn at(what: &'static str, b: &[u8], i: usize) -> Result<WireF32, CodecError> {
        WireF32::new(what, f32_at(b, i))
    }
}

impl From<WireF32> for f32 {
    fn from(w: WireF32) -> f32 {
        w.0
    }
}

impl From<WireF32> for f64 {
    fn from(w: WireF32) -> f64 {
        f64::from(w.0)
    }
}

/// The value of a SET MOTION command (§5; units rad, rad/s, A, ms, ticks, digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionValue {
    /// FRAMP: trapezoidal move to this position (rad), with the ramp velocity and
    /// acceleration of parameters `0x4F` / `0x50`.
    FRamp(WireF32),
    /// FSTEP: reach `position` (rad) in `time_ms`.
    FStep {
        /// Target, rad.
        position: WireF32,
        /// Time, ms.
        time_ms: u16,
    },
    /// FVEL: velocity mode, rad/s.
    FVel(WireF32),
    /// FCUR: current mode, A.
    FCur(WireF32),
    /// IRAMP: ramp move to a tick position.
    IRamp(i32),
    /// ISTEP: tick position in `time_ms`.
    IStep {
        /// Target, ticks.
        position: i32,
        /// Time, ms.
        time_ms: u16,
    },
    /// IVEL: ticks/s.
    IVel(i32),
    /// ICUR: raw current, digits (±500 per RW).
    ICur(RawCurrent),
}

impl MotionValue {
    /// FRAMP to `position` (rad), checked for the wire ([`WireF32::from_f64`]).
    ///
    /// # Errors
    /// [`CodecError::NonFinite`].
    pub fn ramp(position: f64) -> Result<MotionValue, CodecError> {
        Ok(MotionValue::FRamp(WireF32::from_f64(
            "ramp position",
            position,
        )?))
    }

    /// FSTEP to `position` (rad) in `time_ms`, checked for the wire.
    ///
    /// # Errors
    /// [`CodecError::NonFinite`].
    pub fn step(position: f64, time_ms: u16) -> Result<MotionValue, CodecError> {
        Ok(MotionValue::FStep {
            position: WireF32::from_f64("step position", position)?,
            time_ms,
        })
    }

    /// FVEL at `velocity` (rad/s), checked for the wire.
    ///
    /// # Errors
    /// [`CodecError::NonFinite`].
    pub fn velocity(velocity: f64) -> Result<MotionValue, CodecError> {
        Ok(MotionValue::FVel(WireF32::from_f64("velocity", velocity)?))
    }

    /// FCUR at `amps` (A), checked for the wire.
    ///
    /// # Errors
    /// [`CodecError::NonFinite`].
    pub fn current(amps: f64) -> Result<MotionValue, CodecError> {
        Ok(MotionValue::FCur(WireF32::from_f64("current", amps)?))
    }

    /// The kind of this value.
    pub const fn kind(&self) -> MotionKind {
        match self {
            MotionValue::FRamp(_) => MotionKind::FRamp,
            MotionValue::FStep { .. } => MotionKind::FStep,
            MotionValue::FVel(_) => MotionKind::FVel,
            MotionValue::FCur(_) => MotionKind::FCur,
            MotionValue::IRamp(_) => MotionKind::IRamp,
            MotionValue::IStep { .. } => MotionKind::IStep,
            MotionValue::IVel(_) => MotionKind::IVel,
            MotionValue::ICur(_) => MotionKind::ICur,
        }
    }
}

/// A SET MOTION command: a value and whether the module answers with the extended
/// acknowledge (position, short state, DIO; sub-ID + 10, the "_ACK/_EXT" variants).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The motion value.
    pub value: MotionValue,
    /// Extended acknowledge requested.
    pub extended_ack: bool,
}

impl Motion {
    /// With the simple acknowledge.
    pub const fn plain(value: MotionValue) -> Motion {
        Motion {
            value,
            extended_ack: false,
        }
    }
    /// With the extended acknowledge (position + short state + DIO).
    pub const fn extended(value: MotionValue) -> Motion {
        Motion {
            value,
            extended_ack: true,
        }
    }
    /// The sub-ID on the wire.
    pub const fn sub_id(&self) -> u8 {
        let p = self.value.kind().plain_sub_id();
        if self.extended_ack { p + 10 } else { p }
    }
}

/// A request to one module.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    /// A command without payload (on `0x0E0+id`, DLC 1).
    Simple(Command),
    /// GET EXTENDED (on `0x0C0+id`, `[0x0A, param]`).
    Get(ParamId),
    /// SET EXTENDED (on `0x0E0+id`, `[0x08, param, value LE]`, DLC by type).
    Set {
        /// The parameter.
        param: ParamId,
        /// Its value; must have the parameter's [`DataType`].
        value: ParamValue,
    },
    /// SET MOTION (on `0x0E0+id`, `[0x0B, sub, values]`).
    Motion(Motion),
}

/// A host → module frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HostMessage {
    /// A request to one module.
    To(ModuleId, Request),
    /// A broadcast command on `0x100`. `padded` is LIBM5's two-byte form `[cmd, 0]`
    /// (KTH and RW send one byte); SET BAUD RATE is always two bytes and has
    /// `padded = false`.
    Broadcast {
        /// The command.
        command: BroadcastCommand,
        /// Two-byte `[cmd, 0]` form.
        padded: bool,
    },
}

fn frame(id: CanId, data: &[u8]) -> Result<CanFrame, CodecError> {
    // Every message built here has at most 8 bytes; the error cannot happen.
    CanFrame::new(id, data).map_err(|_| CodecError::BadLength {
        what: "encoded frame",
        expected: "at most 8",
        got: data.len(),
    })
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}
fn i32_at(b: &[u8], i: usize) -> i32 {
    i32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}
fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

fn need(
    what: &'static str,
    expected: &'static str,
    ok: bool,
    got: usize,
) -> Result<(), CodecError> {
    if ok {
        Ok(())
    } else {
        Err(CodecError::BadLength {
            what,
            expected,
            got,
        })
    }
}

impl Request {
    /// The data bytes of this request into `buf`; returns the length.
    fn write(&self, buf: &mut [u8; 8]) -> Result<usize, CodecError> {
        Ok(match *self {
            Request::Simple(c) => {
                buf[0] = c.code();
                1
            }
            Request::Get(p) => {
                buf[0] = CMD_GET_EXTENDED;
                buf[1] = p.id();
                2
            }
            Request::Set { param, value } => {
                if value.data_type() != param.data_type() {
                    return Err(CodecError::TypeMismatch {
                        param: param.id(),
                        expected: param.data_type(),
                        got: value.data_type(),
                    });
                }
                if let ParamValue::F32(x) = value
                    && !x.is_finite()
                {
                    return Err(CodecError::NonFinite {
                        what: "parameter value",
                    });
                }
                buf[0] = CMD_SET_EXTENDED;
                buf[1] = param.id();
                2 + value.write_le(&mut buf[2..])
            }
            Request::Motion(m) => {
                buf[0] = CMD_SET_MOTION;
                buf[1] = m.sub_id();
                match m.value {
                    MotionValue::FRamp(v) | MotionValue::FVel(v) | MotionValue::FCur(v) => {
                        buf[2..6].copy_from_slice(&v.get().to_le_bytes());
                        6
                    }
                    MotionValue::IRamp(v) | MotionValue::IVel(v) => {
                        buf[2..6].copy_from_slice(&v.to_le_bytes());
                        6
                    }
                    MotionValue::FStep { position, time_ms } => {
                        buf[2..6].copy_from_slice(&position.get().to_le_bytes());
                        buf[6..8].copy_from_slice(&time_ms.to_le_bytes());
                        8
                    }
                    MotionValue::IStep { position, time_ms } => {
                        buf[2..6].copy_from_slice(&position.to_le_bytes());
                        buf[6..8].copy_from_slice(&time_ms.to_le_bytes());
                        8
                    }
                    MotionValue::ICur(RawCurrent::I16(v)) => {
                        buf[2..4].copy_from_slice(&v.to_le_bytes());
                        4
                    }
                    MotionValue::ICur(RawCurrent::I32(v)) => {
                        buf[2..6].copy_from_slice(&v.to_le_bytes());
                        6
                    }
                }
            }
        })
    }

    /// Whether this request goes on the GET identifier `0x0C0+id`.
    pub const fn is_get(&self) -> bool {
        matches!(self, Request::Get(_))
    }

    fn decode_put(d: &[u8]) -> Result<Request, CodecError> {
        let code = d[0];
        if let Some(c) = Command::from_code(code) {
            need("simple command", "1", d.len() == 1, d.len())?;
            return Ok(Request::Simple(c));
        }
        match code {
            CMD_SET_EXTENDED => {
                need("set extended", "3, 4 or 6", d.len() >= 2, d.len())?;
                let param = ParamId::from_u8(d[1]).ok_or(CodecError::UnknownParam(d[1]))?;
                let ty = param.data_type();
                if ty == DataType::PosStateDio {
                    return Err(CodecError::BadPayload {
                        what: "set extended of PosStateDio",
                        value: d[1],
                    });
                }
                let value = ParamValue::read_le(ty, &d[2..]).ok_or(CodecError::BadLength {
                    what: "set extended",
                    expected: "2 + the parameter's size",
                    got: d.len(),
                })?;
                if let ParamValue::F32(x) = value
                    && !x.is_finite()
                {
                    return Err(CodecError::NonFinite {
                        what: "parameter value",
                    });
                }
                Ok(Request::Set { param, value })
            }
            CMD_SET_MOTION => {
                need("set motion", "4, 6 or 8", d.len() >= 2, d.len())?;
                let (kind, ext) =
                    MotionKind::from_sub_id(d[1]).ok_or(CodecError::UnknownMotion(d[1]))?;
                let value = match kind {
                    MotionKind::FStep | MotionKind::IStep => {
                        need("set motion (step)", "8", d.len() == 8, d.len())?;
                        let t = u16_at(d, 6);
                        if kind == MotionKind::FStep {
                            MotionValue::FStep {
                                position: WireF32::at("step position", d, 2)?,
                                time_ms: t,
                            }
                        } else {
                            MotionValue::IStep {
                                position: i32_at(d, 2),
                                time_ms: t,
                            }
                        }
                    }
                    MotionKind::ICur => match d.len() {
                        4 => MotionValue::ICur(RawCurrent::I16(i16::from_le_bytes([d[2], d[3]]))),
                        6 => MotionValue::ICur(RawCurrent::I32(i32_at(d, 2))),
                        n => {
                            return Err(CodecError::BadLength {
                                what: "set motion (ICUR)",
                                expected: "4 or 6",
                                got: n,
                            });
                        }
                    },
                    _ => {
                        need("set motion", "6", d.len() == 6, d.len())?;
                        match kind {
                            MotionKind::FRamp => {
                                MotionValue::FRamp(WireF32::at("ramp position", d, 2)?)
                            }
                            MotionKind::FVel => MotionValue::FVel(WireF32::at("velocity", d, 2)?),
                            MotionKind::FCur => MotionValue::FCur(WireF32::at("current", d, 2)?),
                            MotionKind::IRamp => MotionValue::IRamp(i32_at(d, 2)),
                            _ => MotionValue::IVel(i32_at(d, 2)),
                        }
                    }
                };
                Ok(Request::Motion(Motion {
                    value,
                    extended_ack: ext,
                }))
            }
            CMD_GET_EXTENDED => Err(CodecError::BadPayload {
                what: "GET EXTENDED on the PUT identifier",
                value: code,
            }),
            0x03 | 0x04 | 0x0d => Err(CodecError::UnsupportedCommand(code)),
            _ => Err(CodecError::UnknownCommand(code)),
        }
    }
}

impl HostMessage {
    /// The CAN frame of this message.
    ///
    /// # Errors
    /// [`CodecError::TypeMismatch`] for a SET whose value type is not the parameter's,
    /// or a SET of the read-only composite `PosStateDio`.
    pub fn encode(&self) -> Result<CanFrame, CodecError> {
        let mut buf = [0u8; 8];
        match *self {
            HostMessage::To(id, req) => {
                if let Request::Set {
                    param: ParamId::PosStateDio,
                    value,
                } = req
                {
                    return Err(CodecError::TypeMismatch {
                        param: ParamId::PosStateDio.id(),
                        expected: DataType::PosStateDio,
                        got: value.data_type(),
                    });
                }
                let n = req.write(&mut buf)?;
                let can = if req.is_get() {
                    id.get_id()
                } else {
                    id.put_id()
                };
                frame(can, &buf[..n])
            }
            HostMessage::Broadcast { command, padded } => {
                buf[0] = command.code();
                let n = match command {
                    BroadcastCommand::SetBaudRate(b) => {
                        buf[1] = b.code();
                        2
                    }
                    _ if padded => 2,
                    _ => 1,
                };
                frame(BROADCAST_CAN_ID, &buf[..n])
            }
        }
    }

    /// Decodes a host → module frame.
    ///
    /// # Errors
    /// A [`CodecError`] naming what is wrong; never panics.
    pub fn decode(f: &CanFrame) -> Result<HostMessage, CodecError> {
        let raw = f.id().raw();
        let d = f.data();
        if d.is_empty() {
            return Err(if is_powercube_host_id(raw) {
                CodecError::Empty
            } else {
                CodecError::ForeignId(raw)
            });
        }
        if raw == BROADCAST_ID {
            let code = d[0];
            let command = match code {
                0x00 => BroadcastCommand::Reset,
                0x01 => BroadcastCommand::Home,
                0x02 => BroadcastCommand::Halt,
                0x07 => BroadcastCommand::Watchdog,
                0x0e => BroadcastCommand::SavePosition,
                0x0f => BroadcastCommand::StartMotion,
                0x09 => {
                    need("set baud rate", "2", d.len() == 2, d.len())?;
                    let b = BaudCode::from_code(d[1]).ok_or(CodecError::BadPayload {
                        what: "baud-rate code",
                        value: d[1],
                    })?;
                    return Ok(HostMessage::Broadcast {
                        command: BroadcastCommand::SetBaudRate(b),
                        padded: false,
                    });
                }
                _ => return Err(CodecError::UnknownCommand(code)),
            };
            return match d.len() {
                1 => Ok(HostMessage::Broadcast {
                    command,
                    padded: false,
                }),
                2 if d[1] == 0 => Ok(HostMessage::Broadcast {
                    command,
                    padded: true,
                }),
                2 => Err(CodecError::BadPayload {
                    what: "broadcast padding",
                    value: d[1],
                }),
                n => Err(CodecError::BadLength {
                    what: "broadcast",
                    expected: "1 or 2",
                    got: n,
                }),
            };
        }
        if let Some(id) = split(raw, PUT_BASE) {
            return Ok(HostMessage::To(id, Request::decode_put(d)?));
        }
        if let Some(id) = split(raw, GET_BASE) {
            if d[0] != CMD_GET_EXTENDED {
                return Err(CodecError::BadPayload {
                    what: "GET identifier carries only GET EXTENDED",
                    value: d[0],
                });
            }
            need("get extended", "2", d.len() == 2, d.len())?;
            let p = ParamId::from_u8(d[1]).ok_or(CodecError::UnknownParam(d[1]))?;
            return Ok(HostMessage::To(id, Request::Get(p)));
        }
        Err(CodecError::ForeignId(raw))
    }
}

fn is_powercube_host_id(raw: u16) -> bool {
    raw == BROADCAST_ID || split(raw, PUT_BASE).is_some() || split(raw, GET_BASE).is_some()
}

/// Bytes after the echoed header of an acknowledge, which the reference leaves open (§3:
/// hosts check only bytes 0–1). Kept so that re-encoding a decoded frame gives the same
/// bytes. The simulator sends `[0x64]` after SET EXTENDED and plain SET MOTION (RW's doc
/// comment, \[M\]) and nothing after simple commands.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Tail {
    len: u8,
    bytes: [u8; 7],
}

impl Tail {
    /// No trailing bytes.
    pub const EMPTY: Tail = Tail {
        len: 0,
        bytes: [0; 7],
    };
    /// RW's `0x64` ("d", done) byte.
    pub const DONE: Tail = Tail {
        len: 1,
        bytes: [0x64, 0, 0, 0, 0, 0, 0],
    };

    /// Up to 7 bytes (longer input is cut).
    pub fn new(b: &[u8]) -> Tail {
        let n = b.len().min(7);
        let mut bytes = [0u8; 7];
        bytes[..n].copy_from_slice(&b[..n]);
        Tail {
            len: n as u8,
            bytes,
        }
    }

    /// The bytes.
    pub fn as_slice(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }
}

impl fmt::Debug for Tail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Tail({:02x?})", self.as_slice())
    }
}

/// The position in an extended motion acknowledge: float for F-variants, int32 ticks for
/// I-variants (§3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AckPosition {
    /// rad (m).
    Float(f32),
    /// Encoder ticks.
    Ticks(i32),
}

/// A module's reply on `0x0A0+id` (§3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reply {
    /// Echo of a simple command, `[cmd, tail…]`.
    Simple {
        /// The command echoed.
        command: Command,
        /// Open trailing bytes.
        tail: Tail,
    },
    /// Reply to GET EXTENDED, `[0x0A, param, value LE]`, sized by the parameter's type.
    Param {
        /// The parameter.
        param: ParamId,
        /// The value, of the parameter's type.
        value: ParamValue,
    },
    /// Acknowledge of SET EXTENDED, `[0x08, param, tail…]`.
    SetAck {
        /// The parameter written.
        param: ParamId,
        /// Open trailing bytes.
        tail: Tail,
    },
    /// Plain motion acknowledge, `[0x0B, sub, tail…]`.
    MotionAck {
        /// The motion kind (plain sub-ID).
        kind: MotionKind,
        /// Open trailing bytes (`[0x64]` per RW).
        tail: Tail,
    },
    /// Extended motion acknowledge, `[0x0B, sub+10, pos ×4, short state, dio]`.
    MotionExtAck {
        /// The motion kind.
        kind: MotionKind,
        /// Actual position when the command arrived.
        position: AckPosition,
        /// Short state byte.
        state: ShortState,
        /// DIO byte.
        dio: u8,
    },
}

/// A module → host frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModuleMessage {
    /// A reply on `0x0A0+id`.
    Reply(ModuleId, Reply),
    /// The STATE message on `0x060+id`: a 32-bit word in bytes 0–3 (§2 \[L\]; LIBM5's
    /// diagnostic call); the frame must have exactly 4 bytes.
    State(ModuleId, CubeState),
}

impl ModuleMessage {
    /// The CAN frame of this message.
    ///
    /// # Errors
    /// [`CodecError::TypeMismatch`] if a [`Reply::Param`] value does not have its
    /// parameter's type, [`CodecError::BadPayload`] for an extended acknowledge whose
    /// position variant does not match the motion kind.
    pub fn encode(&self) -> Result<CanFrame, CodecError> {
        let mut b = [0u8; 8];
        let (id, n) = match *self {
            ModuleMessage::State(id, s) => {
                b[..4].copy_from_slice(&s.0.to_le_bytes());
                (id.state_id(), 4)
            }
            ModuleMessage::Reply(id, r) => {
                let n = match r {
                    Reply::Simple { command, tail } => {
                        b[0] = command.code();
                        let t = tail.as_slice();
                        b[1..1 + t.len()].copy_from_slice(t);
                        1 + t.len()
                    }
                    Reply::Param { param, value } => {
                        if value.data_type() != param.data_type() {
                            return Err(CodecError::TypeMismatch {
                                param: param.id(),
                                expected: param.data_type(),
                                got: value.data_type(),
                            });
                        }
                        b[0] = CMD_GET_EXTENDED;
                        b[1] = param.id();
                        2 + value.write_le(&mut b[2..])
                    }
                    Reply::SetAck { param, tail } => {
                        b[0] = CMD_SET_EXTENDED;
                        b[1] = param.id();
                        let t = &tail.as_slice()[..tail.as_slice().len().min(6)];
                        b[2..2 + t.len()].copy_from_slice(t);
                        2 + t.len()
                    }
                    Reply::MotionAck { kind, tail } => {
                        b[0] = CMD_SET_MOTION;
                        b[1] = kind.plain_sub_id();
                        let t = &tail.as_slice()[..tail.as_slice().len().min(6)];
                        b[2..2 + t.len()].copy_from_slice(t);
                        2 + t.len()
                    }
                    Reply::MotionExtAck {
                        kind,
                        position,
                        state,
                        dio,
                    } => {
                        b[0] = CMD_SET_MOTION;
                        b[1] = kind.plain_sub_id() + 10;
                        match (position, kind.is_integer()) {
                            (AckPosition::Float(p), false) => {
                                b[2..6].copy_from_slice(&p.to_le_bytes())
                            }
                            (AckPosition::Ticks(p), true) => {
                                b[2..6].copy_from_slice(&p.to_le_bytes())
                            }
                            _ => {
                                return Err(CodecError::BadPayload {
                                    what: "extended ack position type vs motion kind",
                                    value: b[1],
                                });
                            }
                        }
                        b[6] = state.0;
                        b[7] = dio;
                        8
                    }
                };
                (id.ack_id(), n)
            }
        };
        frame(id, &b[..n])
    }

    /// Decodes a module → host frame.
    ///
    /// # Errors
    /// A [`CodecError`] naming what is wrong; never panics.
    pub fn decode(f: &CanFrame) -> Result<ModuleMessage, CodecError> {
        let raw = f.id().raw();
        let d = f.data();
        if let Some(id) = split(raw, STATE_BASE) {
            need("state message", "4", d.len() == 4, d.len())?;
            return Ok(ModuleMessage::State(
                id,
                CubeState(u32::from_le_bytes([d[0], d[1], d[2], d[3]])),
            ));
        }
        let Some(id) = split(raw, ACK_BASE) else {
            return Err(CodecError::ForeignId(raw));
        };
        Ok(ModuleMessage::Reply(id, decode_reply(d)?))
    }
}

fn decode_reply(d: &[u8]) -> Result<Reply, CodecError> {
    let Some(&code) = d.first() else {
        return Err(CodecError::Empty);
    };
    if let Some(command) = Command::from_code(code) {
        return Ok(Reply::Simple {
            command,
            tail: Tail::new(&d[1..]),
        });
    }
    match code {
        CMD_GET_EXTENDED => {
            need("get extended reply", "3 or more", d.len() >= 3, d.len())?;
            let param = ParamId::from_u8(d[1]).ok_or(CodecError::UnknownParam(d[1]))?;
            let value =
                ParamValue::read_le(param.data_type(), &d[2..]).ok_or(CodecError::BadLength {
                    what: "get extended reply",
                    expected: "2 + the parameter's size",
                    got: d.len(),
                })?;
            Ok(Reply::Param { param, value })
        }
        CMD_SET_EXTENDED => {
            need("set extended ack", "2 or more", d.len() >= 2, d.len())?;
            let param = ParamId::from_u8(d[1]).ok_or(CodecError::UnknownParam(d[1]))?;
            Ok(Reply::SetAck {
                param,
                tail: Tail::new(&d[2..]),
            })
        }
        CMD_SET_MOTION => {
            need("motion ack", "2 or more", d.len() >= 2, d.len())?;
            let (kind, ext) =
                MotionKind::from_sub_id(d[1]).ok_or(CodecError::UnknownMotion(d[1]))?;
            if !ext {
                return Ok(Reply::MotionAck {
                    kind,
                    tail: Tail::new(&d[2..]),
                });
            }
            need("extended motion ack", "8", d.len() == 8, d.len())?;
            let position = if kind.is_integer() {
                AckPosition::Ticks(i32_at(d, 2))
            } else {
                AckPosition::Float(f32_at(d, 2))
            };
            Ok(Reply::MotionExtAck {
                kind,
                position,
                state: ShortState(d[6]),
                dio: d[7],
            })
        }
        0x03 | 0x04 | 0x0d => Err(CodecError::UnsupportedCommand(code)),
        _ => Err(CodecError::UnknownCommand(code)),
    }
}

impl Reply {
    /// Whether this reply answers `req` (LIBM5's rule: byte 0 echoed, and byte 1 for
    /// GET/SET EXTENDED and SET MOTION, §3 \[H\]).
    pub fn answers(&self, req: &Request) -> bool {
        match (self, req) {
            (Reply::Simple { command, .. }, Request::Simple(c)) => command == c,
            (Reply::Param { param, .. }, Request::Get(p)) => param == p,
            (Reply::SetAck { param, .. }, Request::Set { param: p, .. }) => param == p,
            (Reply::MotionAck { kind, .. }, Request::Motion(m)) => {
                !m.extended_ack && *kind == m.value.kind()
            }
            (Reply::MotionExtAck { kind, .. }, Request::Motion(m)) => {
                m.extended_ack && *kind == m.value.kind()
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(n: u8) -> ModuleId {
        ModuleId::new(n).unwrap()
    }

    fn w(x: f32) -> WireF32 {
        WireF32::new("test", x).unwrap()
    }

    #[test]
    fn baud_codes_map_to_bus_rates_both_ways() {
        for (k, r) in BitRate::ALL.into_iter().enumerate() {
            let c = BaudCode::of(r);
            assert_eq!(usize::from(c.code()), k, "{r}");
            assert_eq!(BaudCode::from_code(c.code()), Some(c));
            assert_eq!(BitRate::from(c), r);
            assert_eq!(BaudCode::from(r), c);
            assert_eq!(c.bits_per_second(), r.bits_per_second());
        }
        assert_eq!(BaudCode::from_code(4), None);
    }

    fn round_trip_host(m: HostMessage) {
        let f = m.encode().unwrap();
        let back = HostMessage::decode(&f).unwrap();
        assert_eq!(back.encode().unwrap(), f, "{m:?}");
        // Bitwise equality (NaN-safe) through the frame.
        assert_eq!(format!("{back:?}"), format!("{m:?}"));
    }

    #[test]
    fn every_request_round_trips_with_the_reference_layout() {
        let m = id(3);
        let cases: &[(Request, &[u8], u16)] = &[
            (Request::Simple(Command::Reset), &[0x00], 0x0e3),
            (Request::Simple(Command::Home), &[0x01], 0x0e3),
            (Request::Simple(Command::Halt), &[0x02], 0x0e3),
            (Request::Simple(Command::RecalcPid), &[0x09], 0x0e3),
            (Request::Simple(Command::SaveParameters), &[0x10], 0x0e3),
            (Request::Get(ParamId::DefVersion), &[0x0a, 0x1d], 0x0c3),
            (
                Request::Set {
                    param: ParamId::DefCanBaudRate,
                    value: ParamValue::U8(3),
                },
                &[0x08, 0x22, 3],
                0x0e3,
            ),
            (
                Request::Set {
                    param: ParamId::SyncTime,
                    value: ParamValue::I16(-2),
                },
                &[0x08, 0x66, 0xfe, 0xff],
                0x0e3,
            ),
            (
                Request::Set {
                    param: ParamId::MaxVel,
                    value: ParamValue::F32(1.0),
                },
                &[0x08, 0x48, 0, 0, 0x80, 0x3f],
                0x0e3,
            ),
            (
                Request::Set {
                    param: ParamId::Config,
                    value: ParamValue::U32(0x0800_0000),
                },
                &[0x08, 0x39, 0, 0, 0, 0x08],
                0x0e3,
            ),
            (
                Request::Motion(Motion::extended(MotionValue::FStep {
                    position: w(1.0),
                    time_ms: 300,
                })),
                &[0x0b, 0x10, 0, 0, 0x80, 0x3f, 0x2c, 0x01],
                0x0e3,
            ),
            (
                Request::Motion(Motion::plain(MotionValue::ICur(RawCurrent::I16(-500)))),
                &[0x0b, 0x0d, 0x0c, 0xfe],
                0x0e3,
            ),
            (
                Request::Motion(Motion::extended(MotionValue::ICur(RawCurrent::I32(100)))),
                &[0x0b, 0x17, 100, 0, 0, 0],
                0x0e3,
            ),
        ];
        for (req, bytes, can) in cases {
            let f = HostMessage::To(m, *req).encode().unwrap();
            assert_eq!(f.id().raw(), *can, "{req:?}");
            assert_eq!(f.data(), *bytes, "{req:?}");
            round_trip_host(HostMessage::To(m, *req));
        }
        let motions = [
            MotionValue::FRamp(w(-0.25)),
            MotionValue::FStep {
                position: w(2.0),
                time_ms: 7,
            },
            MotionValue::FVel(w(0.1)),
            MotionValue::FCur(w(1.5)),
            MotionValue::IRamp(-1000),
            MotionValue::IStep {
                position: 5,
                time_ms: 65535,
            },
            MotionValue::IVel(42),
            MotionValue::ICur(RawCurrent::I32(-3)),
        ];
        let subs = [4u8, 6, 7, 8, 9, 11, 12, 13];
        for (v, sub) in motions.iter().zip(subs) {
            for ext in [false, true] {
                let mo = Motion {
                    value: *v,
                    extended_ack: ext,
                };
                assert_eq!(mo.sub_id(), if ext { sub + 10 } else { sub });
                round_trip_host(HostMessage::To(m, Request::Motion(mo)));
            }
        }
        for p in ParamId::ALL {
            round_trip_host(HostMessage::To(m, Request::Get(*p)));
        }
    }

    #[test]
    fn broadcasts_accept_both_forms() {
        for c in [
            BroadcastCommand::Reset,
            BroadcastCommand::Home,
            BroadcastCommand::Halt,
            BroadcastCommand::Watchdog,
            BroadcastCommand::SavePosition,
            BroadcastCommand::StartMotion,
        ] {
            for padded in [false, true] {
                let m = HostMessage::Broadcast { command: c, padded };
                let f = m.encode().unwrap();
                assert_eq!(f.id().raw(), 0x100);
                assert_eq!(f.dlc(), if padded { 2 } else { 1 });
                round_trip_host(m);
            }
        }
        let m = HostMessage::Broadcast {
            command: BroadcastCommand::SetBaudRate(BaudCode::M1),
            padded: false,
        };
        assert_eq!(m.encode().unwrap().data(), &[0x09, 3]);
        round_trip_host(m);
        let bad = CanFrame::new(CanId::new(0x100).unwrap(), &[0x09, 7]).unwrap();
        assert!(matches!(
            HostMessage::decode(&bad),
            Err(CodecError::BadPayload { .. })
        ));
    }

    #[test]
    fn replies_round_trip() {
        let m = id(31);
        let replies = [
            Reply::Simple {
                command: Command::Home,
                tail: Tail::EMPTY,
            },
            Reply::Param {
                param: ParamId::DefVersion,
                value: ParamValue::U16(0x4638),
            },
            Reply::Param {
                param: ParamId::PosStateDio,
                value: ParamValue::PosStateDio {
                    position: 0.5,
                    state: ShortState::RAMP_END,
                    dio: 0x10,
                },
            },
            Reply::SetAck {
                param: ParamId::MaxAcc,
                tail: Tail::DONE,
            },
            Reply::MotionAck {
                kind: MotionKind::FVel,
                tail: Tail::DONE,
            },
            Reply::MotionExtAck {
                kind: MotionKind::FStep,
                position: AckPosition::Float(-1.0),
                state: ShortState::MOTION | ShortState::INPROGRESS,
                dio: 0,
            },
            Reply::MotionExtAck {
                kind: MotionKind::IVel,
                position: AckPosition::Ticks(-77),
                state: ShortState::NOT_OK,
                dio: 3,
            },
        ];
        for r in replies {
            let msg = ModuleMessage::Reply(m, r);
            let f = msg.encode().unwrap();
            assert_eq!(f.id().raw(), 0x0bf);
            assert_eq!(ModuleMessage::decode(&f).unwrap(), msg);
        }
        let s = ModuleMessage::State(m, CubeState(0x0800_0001));
        assert_eq!(ModuleMessage::decode(&s.encode().unwrap()).unwrap(), s);
        // Version reply as in §9: [0x0A, 0x1D, ver_lo, ver_hi].
        let f = ModuleMessage::Reply(m, replies[1]).encode().unwrap();
        assert_eq!(f.data(), &[0x0a, 0x1d, 0x38, 0x46]);
    }

    #[test]
    fn type_mismatches_and_garbage_are_typed_errors() {
        let bad = HostMessage::To(
            id(1),
            Request::Set {
                param: ParamId::MaxVel,
                value: ParamValue::U8(1),
            },
        );
        assert!(matches!(bad.encode(), Err(CodecError::TypeMismatch { .. })));
        let f = |raw: u16, d: &[u8]| CanFrame::new(CanId::new(raw).unwrap(), d).unwrap();
        assert_eq!(HostMessage::decode(&f(0x0e1, &[])), Err(CodecError::Empty));
        assert_eq!(
            HostMessage::decode(&f(0x0e0, &[0])),
            Err(CodecError::ForeignId(0x0e0))
        );
        assert_eq!(
            HostMessage::decode(&f(0x0e1, &[0x0d, 1, 2])),
            Err(CodecError::UnsupportedCommand(0x0d))
        );
        assert_eq!(
            HostMessage::decode(&f(0x0e1, &[0x0b, 0x05, 0, 0, 0, 0])),
            Err(CodecError::UnknownMotion(0x05))
        );
        assert!(matches!(
            HostMessage::decode(&f(0x0e1, &[0x08, 0x48, 0, 0])),
            Err(CodecError::BadLength { .. })
        ));
        assert_eq!(
            ModuleMessage::decode(&f(0x0a1, &[0x0a, 0x11, 0])),
            Err(CodecError::UnknownParam(0x11))
        );
        assert!(ModuleMessage::decode(&f(0x0a1, &[0x0b, 0x0e, 0, 0])).is_err());
        assert_eq!(CodecError::Empty.kind(), ErrorKind::Protocol);
        assert!(ModuleId::new(0).is_err() && ModuleId::new(32).is_err());
        assert_eq!(ModuleId::all().count(), 31);
    }

    #[test]
    fn non_finite_wire_floats_cannot_be_built_encoded_or_decoded() {
        // After the f64 -> f32 conversion: 1e300 and 1e39 are infinite as f32.
        for v in [1e300, -1e300, 1e39, f64::NAN, f64::INFINITY] {
            assert_eq!(
                MotionValue::velocity(v),
                Err(CodecError::NonFinite { what: "velocity" })
            );
            assert!(MotionValue::current(v).is_err());
            assert!(MotionValue::ramp(v).is_err());
            assert!(MotionValue::step(v, 10).is_err());
        }
        assert_eq!(
            MotionValue::velocity(3.0e38).map(|m| m.kind()),
            Ok(MotionKind::FVel)
        );
        assert_eq!(
            CodecError::NonFinite { what: "x" }.kind(),
            ErrorKind::InvalidCommand
        );
        // A parameter write of a non-finite float does not encode.
        let set = HostMessage::To(
            id(2),
            Request::Set {
                param: ParamId::MaxVel,
                value: ParamValue::F32(f32::INFINITY),
            },
        );
        assert!(matches!(set.encode(), Err(CodecError::NonFinite { .. })));
        // Frames carrying them do not decode (so decode/encode stay exact inverses).
        let f = |d: &[u8]| CanFrame::new(CanId::new(0x0e2).unwrap(), d).unwrap();
        let inf = f32::INFINITY.to_le_bytes();
        let nan = f32::NAN.to_le_bytes();
        for sub in [0x04, 0x07, 0x08, 0x0e, 0x11, 0x12] {
            for b in [inf, nan] {
                let frame = f(&[0x0b, sub, b[0], b[1], b[2], b[3]]);
                assert!(
                    matches!(
                        HostMessage::decode(&frame),
                        Err(CodecError::NonFinite { .. })
                    ),
                    "sub 0x{sub:02x}"
                );
            }
        }
        let step = f(&[0x0b, 0x06, inf[0], inf[1], inf[2], inf[3], 10, 0]);
        assert!(HostMessage::decode(&step).is_err());
        let set = f(&[0x08, 0x48, nan[0], nan[1], nan[2], nan[3]]);
        assert!(matches!(
            HostMessage::decode(&set),
            Err(CodecError::NonFinite { .. })
        ));
    }

    #[test]
    fn reply_matching_follows_libm5() {
        let get = Request::Get(ParamId::ActPos);
        let r = Reply::Param {
            param: ParamId::ActPos,
            value: ParamValue::F32(0.0),
        };
        assert!(r.answers(&get));
        assert!(!r.answers(&Request::Get(ParamId::ActVel)));
        let mv = Request::Motion(Motion::extended(MotionValue::FVel(w(1.0))));
        let ack = Reply::MotionExtAck {
            kind: MotionKind::FVel,
            position: AckPosition::Float(0.0),
            state: ShortState(0),
            dio: 0,
        };
        assert!(ack.answers(&mv));
        assert!(!ack.answers(&Request::Motion(Motion::plain(MotionValue::FVel(w(1.0))))));
    }
}
