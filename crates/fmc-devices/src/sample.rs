//! The value a force/torque sensor delivers: [`WrenchSample`].

use core::fmt;
use fmc_math::Wrench;

use crate::time::Timestamp;

/// Driver-independent status of one sample, decoded from the device's own status word.
///
/// A small bit set (no allocation, `Copy`). The device's raw code is kept beside it in
/// [`WrenchSample::device_status`] for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StatusFlags(u16);

impl StatusFlags {
    /// No flag: a healthy sample.
    pub const OK: StatusFlags = StatusFlags(0);
    /// The transducer or its converter is saturated, or the reading exceeds the rated
    /// capacity (set by the device or by the pipeline's capacity check).
    pub const SATURATED: StatusFlags = StatusFlags(1 << 0);
    /// The device reports an error in its status word (a fault other than saturation).
    pub const DEVICE_ERROR: StatusFlags = StatusFlags(1 << 1);
    /// A threshold monitor latched on the device (Net F/T status bit 16); a warning.
    pub const MONITOR_LATCHED: StatusFlags = StatusFlags(1 << 2);
    /// The device is busy (Axia status bit 3: NVM commit, filter or rate change); a warning.
    pub const BUSY: StatusFlags = StatusFlags(1 << 3);
    /// The device reports a deliberately simulated error (Axia status bit 28); a warning.
    pub const SIMULATED_ERROR: StatusFlags = StatusFlags(1 << 4);

    /// The flags from their bit pattern (bits without a constant above are kept).
    pub const fn from_bits(bits: u16) -> Self {
        Self(bits)
    }

    /// The bit pattern.
    pub const fn bits(self) -> u16 {
        self.0
    }

    /// Whether every flag of `other` is set.
    pub const fn contains(self, other: StatusFlags) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether any flag of `other` is set.
    pub const fn intersects(self, other: StatusFlags) -> bool {
        self.0 & other.0 != 0
    }

    /// Sets the flags of `other`.
    pub fn insert(&mut self, other: StatusFlags) {
        self.0 |= other.0;
    }

    /// These flags and those of `other`.
    #[must_use]
    pub const fn union(self, other: StatusFlags) -> StatusFlags {
        StatusFlags(self.0 | other.0)
    }

    /// Whether no flag is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether a flag that makes the value unusable is set ([`Self::SATURATED`] or
    /// [`Self::DEVICE_ERROR`]); the warnings do not count.
    pub const fn is_error(self) -> bool {
        self.intersects(StatusFlags(Self::SATURATED.0 | Self::DEVICE_ERROR.0))
    }
}

impl core::ops::BitOr for StatusFlags {
    type Output = StatusFlags;
    fn bitor(self, rhs: StatusFlags) -> StatusFlags {
        self.union(rhs)
    }
}

impl fmt::Display for StatusFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("ok");
        }
        let names = [
            (Self::SATURATED, "saturated"),
            (Self::DEVICE_ERROR, "device-error"),
            (Self::MONITOR_LATCHED, "monitor-latched"),
            (Self::BUSY, "busy"),
            (Self::SIMULATED_ERROR, "simulated-error"),
        ];
        let mut first = true;
        for (flag, name) in names {
            if self.contains(flag) {
                if !first {
                    f.write_str("|")?;
                }
                f.write_str(name)?;
                first = false;
            }
        }
        let known = names.iter().fold(0u16, |a, (fl, _)| a | fl.0);
        if self.0 & !known != 0 {
            if !first {
                f.write_str("|")?;
            }
            write!(f, "0x{:04x}", self.0 & !known)?;
        }
        Ok(())
    }
}

/// The frame a sample's wrench is written in (thesis section 3.1.2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum WrenchFrame {
    /// The sensor's own frame *S*, moments about its origin: what drivers deliver.
    #[default]
    Sensor,
    /// The tool frame *T*, moments about the tool point (`X_S^T W_S`, eq. 3-7).
    Tool,
    /// The base-aligned frame *B* of eq. 4-1: world directions, moments about the tool
    /// point (`X_T^B X_S^T W_S`).
    BaseAligned,
}

/// One force/torque reading.
///
/// Drivers deliver the wrench in the sensor frame ([`WrenchFrame::Sensor`]) in SI units
/// (N, N·m about the sensor origin); the pipeline ([`crate::FtPipeline`]) may re-express
/// it and says so in [`WrenchSample::frame`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchSample {
    /// The wrench `[f; τ]`, N and N·m, in [`WrenchSample::frame`].
    pub wrench: Wrench,
    /// The frame the wrench is written in.
    pub frame: WrenchFrame,
    /// Monotonic sample number: the device's own counter widened to 64 bits where it has
    /// one (Net F/T `ft_sequence`), else the driver's count of records received.
    pub sequence: u64,
    /// When the host received the sample, on the driver's [`crate::Clock`] (the cell's
    /// clock: the wall clock on hardware, simulated time in a simulated cell).
    pub timestamp: Timestamp,
    /// Decoded status.
    pub status: StatusFlags,
    /// The device's raw status word (0 = healthy on ATI devices).
    pub device_status: u32,
}

impl WrenchSample {
    /// A healthy sensor-frame sample at [`Timestamp::ZERO`] (set the time with
    /// [`WrenchSample::at`]).
    pub fn new(wrench: Wrench, sequence: u64) -> Self {
        Self {
            wrench,
            frame: WrenchFrame::Sensor,
            sequence,
            timestamp: Timestamp::ZERO,
            status: StatusFlags::OK,
            device_status: 0,
        }
    }

    /// The same sample received at `timestamp`.
    #[must_use]
    pub fn at(mut self, timestamp: Timestamp) -> Self {
        self.timestamp = timestamp;
        self
    }

    /// Whether the status has no error flag (warnings allowed).
    pub fn is_healthy(&self) -> bool {
        !self.status.is_error()
    }
}

impl WrenchSample {
    /// The header of [`WrenchSample::csv_row`]: time (s on the reading clock), sequence,
    /// force (N), torque (N·m), status.
    pub const CSV_HEADER: &'static str = "t_s,sequence,fx_N,fy_N,fz_N,tx_Nm,ty_Nm,tz_Nm,status";

    /// The sample as a CSV row under [`WrenchSample::CSV_HEADER`] (numbers as
    /// [`fmc_math::text::num`]).
    pub fn csv_row(&self) -> String {
        let w: Vec<String> = (self.wrench.to_vector().iter())
            .map(|x| fmc_math::text::num(*x))
            .collect();
        let t = fmc_math::text::num(self.timestamp.as_secs_f64());
        format!("{t},{},{},{}", self.sequence, w.join(","), self.status)
    }
}

impl fmt::Display for WrenchSample {
    /// One line: the sequence, the force (N) and the torque (N·m), the status.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (w, t) = (self.wrench.force, self.wrench.torque);
        write!(
            f,
            "{:>8}  F [{:9.4} {:9.4} {:9.4}] N  T [{:8.5} {:8.5} {:8.5}] N·m  {}",
            self.sequence, w.x, w.y, w.z, t.x, t.y, t.z, self.status
        )
    }
}

impl serde::Serialize for WrenchSample {
    /// `t_s` (the reading clock), `sequence`, `force_N` and `torque_Nm` (`[x, y, z]`),
    /// `status` (its text) and `device_status`.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let (w, t) = (self.wrench.force, self.wrench.torque);
        let mut m = s.serialize_map(Some(6))?;
        m.serialize_entry("t_s", &self.timestamp.as_secs_f64())?;
        m.serialize_entry("sequence", &self.sequence)?;
        m.serialize_entry("force_N", &[w.x, w.y, w.z])?;
        m.serialize_entry("torque_Nm", &[t.x, t.y, t.z])?;
        m.serialize_entry("status", &self.status.to_string())?;
        m.serialize_entry("device_status", &self.device_status)?;
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_combine_and_print() {
        let f = StatusFlags::SATURATED | StatusFlags::BUSY;
        assert!(f.contains(StatusFlags::SATURATED));
        assert!(!f.contains(StatusFlags::DEVICE_ERROR));
        assert!(f.is_error());
        assert!(!StatusFlags::MONITOR_LATCHED.is_error());
        assert_eq!(f.to_string(), "saturated|busy");
        assert_eq!(
            StatusFlags::from_bits(0x8001).to_string(),
            "saturated|0x8000"
        );
        assert_eq!(StatusFlags::OK.to_string(), "ok");
    }

    #[test]
    fn new_sample_is_healthy_sensor_frame() {
        let s = WrenchSample::new(Wrench::ZERO, 7);
        assert!(s.is_healthy());
        assert_eq!(s.frame, WrenchFrame::Sensor);
        assert_eq!(s.sequence, 7);
    }

    #[test]
    fn a_sample_prints_as_a_line_a_csv_row_and_a_record() {
        let w = Wrench::new(
            fmc_math::nalgebra::Vector3::new(1.0, -2.0, 30.5),
            fmc_math::nalgebra::Vector3::new(0.1, 0.0, -0.25),
        );
        let s = WrenchSample::new(w, 42).at(Timestamp::from_nanos(1_500_000_000));
        assert_eq!(
            s.to_string(),
            "      42  F [   1.0000   -2.0000   30.5000] N  T [ 0.10000  0.00000 -0.25000] N·m  ok"
        );
        assert_eq!(s.csv_row(), "1.5,42,1,-2,30.5,0.1,0,-0.25,ok");
        assert_eq!(WrenchSample::CSV_HEADER.split(',').count(), 9);
        let v = serde_json::to_value(s).unwrap_or_default();
        assert_eq!(v["t_s"], 1.5);
        assert_eq!(v["force_N"], serde_json::json!([1.0, -2.0, 30.5]));
        assert_eq!(v["torque_Nm"][2], -0.25);
        assert_eq!(v["status"], "ok");
        assert_eq!(v["device_status"], 0);
    }
}
