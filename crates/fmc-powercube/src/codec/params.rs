//! Parameter IDs of GET EXTENDED (`0x0A`) / SET EXTENDED (`0x08`) with their data types and
//! access (reference §6).

use core::fmt;

use super::state::ShortState;

/// The wire type of a parameter value (reference §6; little-endian, IEEE-754 single).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    /// 1 byte unsigned.
    U8,
    /// 2 bytes unsigned.
    U16,
    /// 2 bytes signed.
    I16,
    /// 4 bytes signed.
    I32,
    /// 4 bytes unsigned.
    U32,
    /// 4 bytes IEEE-754 single precision.
    F32,
    /// Parameter `0x62`: float position, short state byte, DIO byte (6 bytes).
    PosStateDio,
}

impl DataType {
    /// Bytes on the wire.
    pub const fn size(self) -> usize {
        match self {
            DataType::U8 => 1,
            DataType::U16 | DataType::I16 => 2,
            DataType::I32 | DataType::U32 | DataType::F32 => 4,
            DataType::PosStateDio => 6,
        }
    }
}

/// Read / write access of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Access {
    /// Read only.
    Read,
    /// Write only (reads are not answered by the simulator).
    Write,
    /// Read and write.
    ReadWrite,
}

impl Access {
    /// Whether GET is allowed.
    pub const fn readable(self) -> bool {
        matches!(self, Access::Read | Access::ReadWrite)
    }
    /// Whether SET is allowed.
    pub const fn writable(self) -> bool {
        matches!(self, Access::Write | Access::ReadWrite)
    }
}

macro_rules! params {
    ($($(#[$m:meta])* $name:ident = $id:expr, $ty:ident, $acc:ident;)*) => {
        /// A parameter of the M5 protocol (reference §6: the core set \[H\] and LIBM5's
        /// extended set \[M\]). Units on the wire: rad, rad/s, rad/s², A, ms (m for linear
        /// modules); "Inc" parameters are encoder ticks.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[non_exhaustive]
        pub enum ParamId {
            $($(#[$m])* $name,)*
        }

        impl ParamId {
            /// Every parameter, in ID order.
            pub const ALL: &'static [ParamId] = &[$(ParamId::$name,)*];

            /// The parameter with wire ID `id`, if this crate knows it.
            pub const fn from_u8(id: u8) -> Option<ParamId> {
                match id {
                    $($id => Some(ParamId::$name),)*
                    _ => None,
                }
            }

            /// The wire ID (byte 1 of GET/SET EXTENDED).
            pub const fn id(self) -> u8 {
                match self {
                    $(ParamId::$name => $id,)*
                }
            }

            /// The value's wire type.
            pub const fn data_type(self) -> DataType {
                match self {
                    $(ParamId::$name => DataType::$ty,)*
                }
            }

            /// Read / write access.
            pub const fn access(self) -> Access {
                match self {
                    $(ParamId::$name => Access::$acc,)*
                }
            }

            /// The name (as in the reference's tables).
            pub const fn name(self) -> &'static str {
                match self {
                    $(ParamId::$name => stringify!($name),)*
                }
            }
        }
    };
}

params! {
    /// Default home offset.
    DefHomeOffset = 0x00, F32, Read;
    /// Gear ratio.
    DefGearRatio = 0x01, F32, Read;
    /// Rotary-to-linear factor.
    DefLinRatio = 0x02, F32, Read;
    /// Default minimum position.
    DefMinPos = 0x03, F32, Read;
    /// Default maximum position.
    DefMaxPos = 0x04, F32, Read;
    /// Default maximum following error.
    DefMaxDeltaPos = 0x05, F32, Read;
    /// Default max velocity error (RW/KTH).
    DefMaxDeltaVel = 0x06, F32, Read;
    /// Torque ratio (RW/KTH name; LIBM5: DefCurOffset). This crate's simulator answers the
    /// output torque per ampere above the dead band, N·m/A.
    DefTorqueRatio = 0x07, F32, Read;
    /// Current ratio.
    DefCurRatio = 0x08, F32, Read;
    /// Default minimum velocity.
    DefMinVel = 0x09, F32, Read;
    /// Default maximum velocity.
    DefMaxVel = 0x0A, F32, Read;
    /// Default minimum acceleration.
    DefMinAcc = 0x0B, F32, Read;
    /// Default maximum acceleration.
    DefMaxAcc = 0x0C, F32, Read;
    /// Default minimum current.
    DefMinCur = 0x0D, F32, Read;
    /// Default maximum current.
    DefMaxCur = 0x0E, F32, Read;
    /// Default homing velocity (sign = direction).
    DefHomeVel = 0x0F, F32, Read;
    /// Default homing acceleration.
    DefHomeAcc = 0x10, F32, Read;
    /// Default DIO data.
    DefDioData = 0x19, U32, Read;
    /// Serial number.
    DefSerialNo = 0x1A, U32, Read;
    /// Default config word.
    DefConfig = 0x1B, U32, Read;
    /// Encoder increments per turn.
    DefIncPerTurn = 0x1C, U32, Read;
    /// Firmware version, hex-coded (the presence probe of a scan).
    DefVersion = 0x1D, U16, Read;
    /// Service interval.
    DefServiceInterval = 0x1E, U16, Read;
    /// Brake time-out, ms.
    DefBrakeTimeOut = 0x1F, U16, Read;
    /// Module address 1..31.
    DefAddress = 0x20, U8, Read;
    /// Primary (CAN) baud-rate code.
    DefCanBaudRate = 0x22, U8, ReadWrite;
    /// Secondary (RS-232) baud-rate code.
    DefRsBaudRate = 0x23, U8, ReadWrite;
    /// Absolute position counter, ticks.
    PosCount = 0x24, I32, Read;
    /// Reference position counter, ticks.
    RefPosCount = 0x25, I32, Read;
    /// DIO data / setup.
    DioData = 0x26, U32, ReadWrite;
    /// The module state word ([`crate::CubeState`]).
    CubeState = 0x27, U32, Read;
    /// Target position, ticks.
    TargetPosInc = 0x28, I32, ReadWrite;
    /// Ramp velocity, ticks/s.
    TargetVelInc = 0x29, I32, Write;
    /// Ramp acceleration, ticks/s².
    TargetAccInc = 0x2A, I32, Write;
    /// Step increment.
    StepInc = 0x2B, I32, Read;
    /// Home offset, ticks.
    HomeOffsetInc = 0x2C, I32, ReadWrite;
    /// Commanded raw current, digits.
    RawCur = 0x35, I16, Read;
    /// Home-to-zero distance, ticks.
    HomeToZeroInc = 0x36, I32, Read;
    /// The live config word ([`crate::ConfigWord`]).
    Config = 0x39, U32, ReadWrite;
    /// Move mode (encoding unknown).
    MoveMode = 0x3A, U8, Read;
    /// Ticks per unit.
    IncRatio = 0x3B, F32, ReadWrite;
    /// Actual position.
    ActPos = 0x3C, F32, Read;
    /// Previous actual position.
    ActPosPrev = 0x3D, F32, Read;
    /// Interpolated (reference) position.
    IPolPos = 0x3E, F32, Read;
    /// Following error.
    DeltaPos = 0x3F, F32, Read;
    /// Maximum following error.
    MaxDeltaPos = 0x40, F32, ReadWrite;
    /// Actual velocity.
    ActVel = 0x41, F32, Read;
    /// Interpolated (reference) velocity.
    IPolVel = 0x42, F32, Read;
    /// Soft limit, minimum position.
    MinPos = 0x45, F32, ReadWrite;
    /// Soft limit, maximum position.
    MaxPos = 0x46, F32, ReadWrite;
    /// Maximum velocity.
    MaxVel = 0x48, F32, ReadWrite;
    /// Maximum acceleration.
    MaxAcc = 0x4A, F32, ReadWrite;
    /// Maximum current.
    MaxCur = 0x4C, F32, ReadWrite;
    /// Actual current.
    Cur = 0x4D, F32, Read;
    /// Target position.
    TargetPos = 0x4E, F32, Read;
    /// Ramp velocity.
    TargetVel = 0x4F, F32, Write;
    /// Ramp acceleration.
    TargetAcc = 0x50, F32, Write;
    /// Default servo gain C0.
    DefC0 = 0x51, I16, Read;
    /// Default servo damping.
    DefDamp = 0x52, I16, Read;
    /// Default servo gain A0.
    DefA0 = 0x53, I16, Read;
    /// Servo gain C0.
    ActC0 = 0x54, I16, ReadWrite;
    /// Servo damping.
    ActDamp = 0x55, I16, ReadWrite;
    /// Servo gain A0.
    ActA0 = 0x56, I16, ReadWrite;
    /// Flash write count.
    DefBurnCount = 0x57, U8, Read;
    /// Setup word.
    DefSetup = 0x58, U32, Read;
    /// Home offset (live).
    HomeOffset = 0x59, F32, ReadWrite;
    /// Actual position, ticks.
    ActPosInc = 0x5A, I32, Read;
    /// Maximum following error, ticks.
    MaxDeltaPosInc = 0x5B, I32, ReadWrite;
    /// Soft limit min, ticks.
    MinPosInc = 0x5C, I32, ReadWrite;
    /// Soft limit max, ticks.
    MaxPosInc = 0x5D, I32, ReadWrite;
    /// Maximum velocity, ticks/s.
    MaxVelInc = 0x5E, I32, ReadWrite;
    /// Maximum acceleration, ticks/s².
    MaxAccInc = 0x5F, I32, ReadWrite;
    /// Actual velocity, ticks/s.
    ActVelInc = 0x60, I32, Read;
    /// Following error, ticks.
    DeltaPosInc = 0x61, I32, Read;
    /// Position, short state and DIO in one reply.
    PosStateDio = 0x62, PosStateDio, Read;
    /// Position stored by broadcast SAVE POSITION.
    SavePos = 0x63, F32, Read;
    /// Homing velocity.
    HomeVel = 0x64, F32, ReadWrite;
    /// Homing velocity, ticks/s.
    HomeVelInc = 0x65, I32, ReadWrite;
    /// Sync time.
    SyncTime = 0x66, I16, ReadWrite;
    /// Load limit.
    LoadLimit = 0x67, I32, ReadWrite;
    /// Max load gradient.
    MaxLoadGradient = 0x68, I32, ReadWrite;
    /// Load delta time.
    LoadDeltaTime = 0x69, U16, ReadWrite;
    /// Raw motor current.
    MotorCurrentRaw = 0x6C, I16, Read;
    /// Raw motor supply.
    MotorSupplyRaw = 0x6D, I16, Read;
    /// Raw temperature.
    TemperatureRaw = 0x6E, I16, Read;
    /// Raw logic supply.
    LogicSupplyRaw = 0x6F, I16, Read;
    /// Motor current, A.
    MotorCurrent = 0x70, F32, Read;
    /// Motor supply, V.
    MotorSupply = 0x71, F32, Read;
    /// Temperature, °C.
    Temperature = 0x72, F32, Read;
    /// Logic supply, V.
    LogicSupply = 0x73, F32, Read;
    /// Minimum logic voltage.
    MinLogicVoltage = 0x74, F32, ReadWrite;
    /// Maximum logic voltage.
    MaxLogicVoltage = 0x75, F32, ReadWrite;
    /// Minimum motor voltage.
    MinMotorVoltage = 0x76, F32, ReadWrite;
    /// Maximum motor voltage.
    MaxMotorVoltage = 0x77, F32, ReadWrite;
    /// Nominal motor current.
    NominalMotorCurrent = 0x78, F32, ReadWrite;
    /// Maximum motor current.
    MaximumMotorCurrent = 0x79, F32, ReadWrite;
    /// Logic undershoot time.
    LogicUndershootTime = 0x7A, I32, ReadWrite;
    /// Logic overshoot time.
    LogicOvershootTime = 0x7B, I32, ReadWrite;
    /// Motor undershoot time.
    MotorUndershootTime = 0x7C, I32, ReadWrite;
    /// Motor overshoot time.
    MotorOvershootTime = 0x7D, I32, ReadWrite;
    /// Nominal current overshoot time.
    NomCurOvershootTime = 0x7E, I32, ReadWrite;
    /// Maximum current overshoot time.
    HmaxCurOvershootTime = 0x7F, I32, ReadWrite;
    /// Kp PWM limit.
    KpPwmLimit = 0x80, I32, ReadWrite;
    /// Current limit, A.
    CurrentLimit = 0x81, F32, ReadWrite;
    /// Maximum PWM output.
    MaxPwmOutput = 0x82, I32, ReadWrite;
}

impl fmt::Display for ParamId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (0x{:02x})", self.name(), self.id())
    }
}

/// A typed parameter value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// 1 byte unsigned.
    U8(u8),
    /// 2 bytes unsigned.
    U16(u16),
    /// 2 bytes signed.
    I16(i16),
    /// 4 bytes signed.
    I32(i32),
    /// 4 bytes unsigned.
    U32(u32),
    /// IEEE-754 single.
    F32(f32),
    /// Parameter `0x62`.
    PosStateDio {
        /// Actual position, rad (m).
        position: f32,
        /// The short state byte.
        state: ShortState,
        /// The DIO byte (inputs 0..3 in bits 0..3, outputs in bits 4..7).
        dio: u8,
    },
}

impl ParamValue {
    /// The value's wire type.
    pub const fn data_type(&self) -> DataType {
        match self {
            ParamValue::U8(_) => DataType::U8,
            ParamValue::U16(_) => DataType::U16,
            ParamValue::I16(_) => DataType::I16,
            ParamValue::I32(_) => DataType::I32,
            ParamValue::U32(_) => DataType::U32,
            ParamValue::F32(_) => DataType::F32,
            ParamValue::PosStateDio { .. } => DataType::PosStateDio,
        }
    }

    /// Writes the little-endian bytes into `out` (which must hold
    /// [`DataType::size`] bytes); returns the count.
    pub(crate) fn write_le(&self, out: &mut [u8]) -> usize {
        match *self {
            ParamValue::U8(v) => {
                out[0] = v;
                1
            }
            ParamValue::U16(v) => put(out, &v.to_le_bytes()),
            ParamValue::I16(v) => put(out, &v.to_le_bytes()),
            ParamValue::I32(v) => put(out, &v.to_le_bytes()),
            ParamValue::U32(v) => put(out, &v.to_le_bytes()),
            ParamValue::F32(v) => put(out, &v.to_le_bytes()),
            ParamValue::PosStateDio {
                position,
                state,
                dio,
            } => {
                put(out, &position.to_le_bytes());
                out[4] = state.0;
                out[5] = dio;
                6
            }
        }
    }

    /// Reads a value of type `ty` from exactly `ty.size()` bytes.
    pub(crate) fn read_le(ty: DataType, b: &[u8]) -> Option<ParamValue> {
        if b.len() != ty.size() {
            return None;
        }
        Some(match ty {
            DataType::U8 => ParamValue::U8(b[0]),
            DataType::U16 => ParamValue::U16(u16::from_le_bytes([b[0], b[1]])),
            DataType::I16 => ParamValue::I16(i16::from_le_bytes([b[0], b[1]])),
            DataType::I32 => ParamValue::I32(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            DataType::U32 => ParamValue::U32(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            DataType::F32 => ParamValue::F32(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            DataType::PosStateDio => ParamValue::PosStateDio {
                position: f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                state: ShortState(b[4]),
                dio: b[5],
            },
        })
    }

    /// The value as `f64` for the numeric types (the position for `PosStateDio`).
    pub fn as_f64(&self) -> f64 {
        match *self {
            ParamValue::U8(v) => f64::from(v),
            ParamValue::U16(v) => f64::from(v),
            ParamValue::I16(v) => f64::from(v),
            ParamValue::I32(v) => f64::from(v),
            ParamValue::U32(v) => f64::from(v),
            ParamValue::F32(v) => f64::from(v),
            ParamValue::PosStateDio { position, .. } => f64::from(position),
        }
    }
}

fn put(out: &mut [u8], b: &[u8]) -> usize {
    out[..b.len()].copy_from_slice(b);
    b.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_round_trip() {
        for (i, p) in ParamId::ALL.iter().enumerate() {
            assert_eq!(ParamId::from_u8(p.id()), Some(*p));
            if i > 0 {
                assert!(ParamId::ALL[i - 1].id() < p.id(), "{p} out of order");
            }
        }
        assert_eq!(ParamId::from_u8(0x11), None);
        assert_eq!(ParamId::ActPos.id(), 0x3C);
        assert_eq!(ParamId::HomeOffset.id(), 0x59);
        assert_eq!(ParamId::DefVersion.data_type(), DataType::U16);
        assert_eq!(ParamId::PosStateDio.data_type().size(), 6);
        assert!(!ParamId::ActPos.access().writable());
        assert!(!ParamId::TargetVel.access().readable());
        assert_eq!(ParamId::MaxVel.to_string(), "MaxVel (0x48)");
    }
}
