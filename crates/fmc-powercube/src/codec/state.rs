//! The module state word (reference §7, parameter `0x27`), the short state byte of extended
//! acknowledges, and the config word (reference §8).

use core::fmt;

use fmc_devices::ErrorKind;

macro_rules! flags {
    ($(#[$m:meta])* $name:ident : $t:ty { $($(#[$fm:meta])* $flag:ident = $v:expr;)* }) => {
        $(#[$m])*
        #[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $t);

        impl $name {
            $($(#[$fm])* pub const $flag: $name = $name($v);)*

            /// Every named flag with its name, in bit order.
            pub const NAMED: &'static [(&'static str, $name)] = &[$((stringify!($flag), $name($v)),)*];

            /// The raw bits.
            pub const fn bits(self) -> $t {
                self.0
            }

            /// Whether every bit of `other` is set.
            pub const fn contains(self, other: $name) -> bool {
                self.0 & other.0 == other.0
            }

            /// Whether any bit of `other` is set.
            pub const fn intersects(self, other: $name) -> bool {
                self.0 & other.0 != 0
            }

            /// `self` with the bits of `other` set.
            pub const fn with(self, other: $name) -> $name {
                $name(self.0 | other.0)
            }

            /// `self` with the bits of `other` cleared.
            pub const fn without(self, other: $name) -> $name {
                $name(self.0 & !other.0)
            }

            /// Sets or clears the bits of `other`.
            pub fn set(&mut self, other: $name, on: bool) {
                if on {
                    self.0 |= other.0;
                } else {
                    self.0 &= !other.0;
                }
            }
        }

        impl core::ops::BitOr for $name {
            type Output = $name;
            fn bitor(self, rhs: $name) -> $name {
                $name(self.0 | rhs.0)
            }
        }

        impl fmt::Debug for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}(0x{:x}: {})", stringify!($name), self.0, self)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                let mut first = true;
                let mut rest = self.0;
                for (n, v) in Self::NAMED {
                    if self.contains(*v) && v.0 != 0 {
                        if !first {
                            f.write_str("|")?;
                        }
                        f.write_str(n)?;
                        first = false;
                        rest &= !v.0;
                    }
                }
                if rest != 0 {
                    if !first {
                        f.write_str("|")?;
                    }
                    write!(f, "0x{rest:x}")?;
                    first = false;
                }
                if first {
                    f.write_str("-")?;
                }
                Ok(())
            }
        }
    };
}

flags! {
    /// The 28-bit CubeState word (reference §7, parameter `0x27`; bit values \[H\], meanings
    /// from RW's descriptions \[M\]). Bit 27 is named `POW_SETUP_ERR` as in RW/KTH (LIBM5
    /// calls it LOGIC_VOLT).
    ///
    /// ```
    /// use fmc_powercube::CubeState;
    /// let s = CubeState(0x0000_8202);
    /// assert!(s.contains(CubeState::HOME_OK) && s.contains(CubeState::RAMP_END));
    /// assert_eq!(s.to_string(), "HOME_OK|BRAKEACTIVE|RAMP_END");
    /// ```
    CubeState: u32 {
        /// Module stopped, refuses motion until RESET.
        ERROR = 0x0000_0001;
        /// Homing done, limits valid.
        HOME_OK = 0x0000_0002;
        /// Emergency-stop state (HALT command or automatic); needs RESET.
        HALTED = 0x0000_0004;
        /// Amplifier fault (set with ERROR; detail in bits 18..23).
        POWERFAULT = 0x0000_0008;
        /// Following error exceeded MaxDeltaPos.
        TOW_ERROR = 0x0000_0010;
        /// Transmission error (this crate's simulator: comm watchdog expired).
        COMM_ERROR = 0x0000_0020;
        /// Home switch active.
        SWR = 0x0000_0040;
        /// Limit switch 1 active.
        SW1 = 0x0000_0080;
        /// Limit switch 2 active.
        SW2 = 0x0000_0100;
        /// Brake engaged, servo loop open.
        BRAKEACTIVE = 0x0000_0200;
        /// Current limit reached (warning; RESET clears).
        CURLIMIT = 0x0000_0400;
        /// Drive moving.
        MOTION = 0x0000_0800;
        /// Ramp accelerating.
        RAMP_ACC = 0x0000_1000;
        /// Ramp at constant speed.
        RAMP_STEADY = 0x0000_2000;
        /// Ramp decelerating.
        RAMP_DEC = 0x0000_4000;
        /// Ramp finished, not moving.
        RAMP_END = 0x0000_8000;
        /// A step command is executing.
        INPROGRESS = 0x0001_0000;
        /// A step command is queued.
        FULLBUFFER = 0x0002_0000;
        /// Supply voltage dropped.
        POW_VOLT_ERR = 0x0004_0000;
        /// Power transistors overheated.
        POW_FET_TEMP = 0x0008_0000;
        /// Motor winding overheated.
        POW_WDG_TEMP = 0x0010_0000;
        /// Short circuit.
        POW_SHORTCUR = 0x0020_0000;
        /// Hall sensor error.
        POW_HALLERR = 0x0040_0000;
        /// Overload (integral).
        POW_INTEGRALERR = 0x0080_0000;
        /// CPU ↔ current-controller link lost (fatal).
        CPU_OVERLOAD = 0x0100_0000;
        /// Hard limit reached, automatic emergency stop.
        BEYOND_HARD = 0x0200_0000;
        /// Soft limit reached, automatic stop; RESET clears.
        BEYOND_SOFT = 0x0400_0000;
        /// Power setup error (RW/KTH name; LIBM5: LOGIC_VOLT).
        POW_SETUP_ERR = 0x0800_0000;
    }
}

/// The power-fault detail bits 18..23 and 27.
const POWER_DETAIL: u32 = 0x00fc_0000 | 0x0800_0000;

/// A fault read from a [`CubeState`], most severe first (see [`CubeState::fault`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Fault {
    /// An amplifier / power fault (`POWERFAULT`, `POW_*`, `CPU_OVERLOAD`): over-temperature,
    /// supply voltage, short circuit, hall sensor, overload.
    Power,
    /// The following error exceeded MaxDeltaPos (`TOW_ERROR`).
    FollowingError,
    /// Communication fault (`COMM_ERROR`); the simulator sets it when the comm watchdog
    /// expires.
    Communication,
    /// A hard or soft position limit was reached (`BEYOND_HARD`, `BEYOND_SOFT`).
    Limit,
    /// `ERROR` without a more specific bit.
    Other,
}

impl Fault {
    /// The shared error kind of this fault (the table in `docs/devices/powercube.md`):
    /// power and following-error faults are [`ErrorKind::DeviceFault`], a communication
    /// (watchdog) fault [`ErrorKind::Disconnected`] (the module has stopped because it lost
    /// the host), a limit [`ErrorKind::Saturated`] (the joint is at the end of its range),
    /// anything else [`ErrorKind::DeviceFault`].
    pub fn kind(self) -> ErrorKind {
        match self {
            Fault::Power | Fault::FollowingError | Fault::Other => ErrorKind::DeviceFault,
            Fault::Communication => ErrorKind::Disconnected,
            Fault::Limit => ErrorKind::Saturated,
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Fault::Power => "power fault",
            Fault::FollowingError => "following error",
            Fault::Communication => "communication fault (watchdog)",
            Fault::Limit => "position limit reached",
            Fault::Other => "module error",
        })
    }
}

impl CubeState {
    /// The fault this state reports, if any: `None` unless a fault bit (`ERROR`,
    /// `POWERFAULT`, power detail bits, `TOW_ERROR`, `COMM_ERROR`, `BEYOND_*`) is set.
    /// `HALTED` alone is not a fault (the host halted the module), nor is `CURLIMIT` (a
    /// warning).
    ///
    /// ```
    /// use fmc_powercube::{CubeState, Fault};
    /// use fmc_devices::ErrorKind;
    /// let s = CubeState::ERROR | CubeState::POWERFAULT | CubeState::POW_WDG_TEMP;
    /// assert_eq!(s.fault(), Some(Fault::Power));
    /// assert_eq!(s.fault().unwrap().kind(), ErrorKind::DeviceFault);
    /// assert_eq!((CubeState::HALTED | CubeState::HOME_OK).fault(), None);
    /// ```
    pub fn fault(self) -> Option<Fault> {
        if self.intersects(CubeState::POWERFAULT | CubeState::CPU_OVERLOAD)
            || self.0 & POWER_DETAIL != 0
        {
            Some(Fault::Power)
        } else if self.contains(CubeState::TOW_ERROR) {
            Some(Fault::FollowingError)
        } else if self.contains(CubeState::COMM_ERROR) {
            Some(Fault::Communication)
        } else if self.intersects(CubeState::BEYOND_HARD | CubeState::BEYOND_SOFT) {
            Some(Fault::Limit)
        } else if self.contains(CubeState::ERROR) {
            Some(Fault::Other)
        } else {
            None
        }
    }

    /// The short state byte a module derives from this word (reference §7; bit 0 NOT_OK
    /// with the RW/KTH meaning: ERROR, not HOME_OK, or HALTED).
    pub fn short(self) -> ShortState {
        let mut s = ShortState::default();
        s.set(
            ShortState::NOT_OK,
            self.contains(CubeState::ERROR)
                || !self.contains(CubeState::HOME_OK)
                || self.contains(CubeState::HALTED),
        );
        s.set(ShortState::SWR, self.contains(CubeState::SWR));
        s.set(ShortState::SW1, self.contains(CubeState::SW1));
        s.set(ShortState::SW2, self.contains(CubeState::SW2));
        s.set(ShortState::MOTION, self.contains(CubeState::MOTION));
        s.set(ShortState::RAMP_END, self.contains(CubeState::RAMP_END));
        s.set(ShortState::INPROGRESS, self.contains(CubeState::INPROGRESS));
        s.set(ShortState::FULLBUFFER, self.contains(CubeState::FULLBUFFER));
        s
    }
}

flags! {
    /// The short state byte: byte 6 of extended motion acknowledges and of parameter
    /// `0x62` (reference §7, bit positions \[H\]). `NOT_OK` follows RW/KTH: ERROR or not
    /// HOME_OK or HALTED (LIBM5 maps it to ERROR only) — the simulator sets it that way.
    ShortState: u8 {
        /// ERROR, or not homed, or HALTED.
        NOT_OK = 0x01;
        /// Home switch active.
        SWR = 0x02;
        /// Limit switch 1.
        SW1 = 0x04;
        /// Limit switch 2.
        SW2 = 0x08;
        /// Moving.
        MOTION = 0x10;
        /// Ramp finished.
        RAMP_END = 0x20;
        /// Step executing.
        INPROGRESS = 0x40;
        /// Step queued.
        FULLBUFFER = 0x80;
    }
}

flags! {
    /// The config word (reference §8; parameter `0x39` live, `0x1B` default). Only the
    /// bits this crate uses or reports are named; the others are kept as raw bits.
    ConfigWord: u32 {
        /// Brake present.
        BRAKE_PRESENT = 0x0000_0008;
        /// Brake engaged at power-on.
        BRAKE_AT_POWER_ON = 0x0000_0010;
        /// Home switch enabled (35xx).
        HOME_SWITCH_ENABLED = 0x0000_0100;
        /// Linear module (else rotary).
        LINEAR = 0x0002_0000;
        /// Allow full current.
        ALLOW_FULL_CURRENT = 0x0008_0000;
        /// Disable the motor on halt.
        DISABLE_ON_HALT = 0x0080_0000;
        /// Communication watchdog enabled: the host must broadcast WATCHDOG (`0x07`).
        WATCHDOG_ENABLE = 0x0100_0000;
        /// Move to position zero after homing (35xx).
        ZERO_MOVE_AFTER_HOME = 0x0200_0000;
        /// Do not acknowledge commands.
        DISABLE_ACK = 0x0400_0000;
        /// Buffer motion commands until broadcast START MOTION (`0x0F`).
        SYNC_MOTION = 0x0800_0000;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_word_bits_and_faults() {
        assert_eq!(CubeState::POW_SETUP_ERR.bits(), 1 << 27);
        assert_eq!(CubeState::NAMED.len(), 28);
        for (i, (_, v)) in CubeState::NAMED.iter().enumerate() {
            assert_eq!(v.bits(), 1 << i);
        }
        let tow = CubeState::ERROR | CubeState::TOW_ERROR;
        assert_eq!(tow.fault(), Some(Fault::FollowingError));
        assert_eq!(tow.short(), ShortState::NOT_OK);
        let ok = CubeState::HOME_OK | CubeState::RAMP_END;
        assert_eq!(ok.short(), ShortState::RAMP_END);
        assert_eq!(
            (CubeState::ERROR | CubeState::COMM_ERROR)
                .fault()
                .unwrap()
                .kind(),
            ErrorKind::Disconnected
        );
        assert_eq!(
            (CubeState::ERROR | CubeState::BEYOND_SOFT)
                .fault()
                .unwrap()
                .kind(),
            ErrorKind::Saturated
        );
        assert_eq!(CubeState::ERROR.fault(), Some(Fault::Other));
        assert_eq!(CubeState(0).to_string(), "-");
        assert_eq!(CubeState(0x1000_0000).to_string(), "0x10000000");
        assert!(format!("{:?}", ShortState(0x21)).contains("NOT_OK|RAMP_END"));
    }
}
