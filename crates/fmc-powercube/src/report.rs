//! How a module reads: its status line and status record ([`StatusReport`], in the
//! module's [`PositionUnit`]) and its identification ([`InfoReport`]), each a `Display`
//! (one line) and a `Serialize` (a unit in every numeric key).

use std::fmt;

use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use crate::codec::{CubeState, ModuleId};
use crate::module::{ModuleInfo, ModuleStatus};

/// The unit a module's positions are reported in: m for a linear module, rad or degrees
/// for a rotary one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PositionUnit {
    /// Metres (a linear module).
    Metre,
    /// Radians.
    Radian,
    /// Degrees.
    Degree,
}

impl PositionUnit {
    /// The unit of `info`'s positions: m when it is linear, otherwise degrees when `deg`
    /// says so, or rad.
    pub fn of(info: &ModuleInfo, deg: bool) -> PositionUnit {
        match (info.is_linear(), deg) {
            (true, _) => PositionUnit::Metre,
            (false, true) => PositionUnit::Degree,
            (false, false) => PositionUnit::Radian,
        }
    }

    /// A position (rad or m, as the driver gives it) in this unit.
    pub fn show(self, x: f64) -> f64 {
        match self {
            PositionUnit::Degree => x.to_degrees(),
            PositionUnit::Metre | PositionUnit::Radian => x,
        }
    }

    /// The unit's name: `m`, `rad` or `deg`.
    pub fn symbol(self) -> &'static str {
        match self {
            PositionUnit::Metre => "m",
            PositionUnit::Radian => "rad",
            PositionUnit::Degree => "deg",
        }
    }
}

/// A module's status in a unit. Displays as the status line
/// (`ID  pos … vel … cur … A  state 0x… NAMES`); serializes with `id`,
/// `position_UNIT`, `velocity_UNIT_per_s`, `current_A`, `state`, the named `flags` set
/// and the `fault` (or `null`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatusReport {
    /// The module.
    pub id: ModuleId,
    /// Its status.
    pub status: ModuleStatus,
    /// The unit of its positions.
    pub unit: PositionUnit,
}

impl fmt::Display for StatusReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (s, u) = (&self.status, self.unit);
        write!(
            f,
            "{:>2}  pos {:+.5} {p}  vel {:+.5} {p}/s  cur {:+.3} A  state 0x{:08x} {}",
            self.id.get(),
            u.show(s.position),
            u.show(s.velocity),
            s.current,
            s.state.0,
            s.state,
            p = u.symbol()
        )
    }
}

impl Serialize for StatusReport {
    fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        let (s, u) = (&self.status, self.unit);
        let flags: Vec<&str> = (CubeState::NAMED.iter())
            .filter(|(_, f)| s.state.contains(*f))
            .map(|(n, _)| *n)
            .collect();
        let k = u.symbol();
        let mut m = ser.serialize_map(Some(7))?;
        m.serialize_entry("id", &self.id.get())?;
        m.serialize_entry(&format!("position_{k}"), &u.show(s.position))?;
        m.serialize_entry(&format!("velocity_{k}_per_s"), &u.show(s.velocity))?;
        m.serialize_entry("current_A", &s.current)?;
        m.serialize_entry("state", &s.state.0)?;
        m.serialize_entry("flags", &flags)?;
        m.serialize_entry("fault", &s.state.fault().map(|f| f.to_string()))?;
        m.end()
    }
}

/// A module's identification as a scan lists it. Displays as one line (address,
/// version, serial, type, gear ratio, soft limits); serializes with `id`, `version`
/// (hex), `serial`, `gear_ratio`, `linear`, the limits `min_position_UNIT` /
/// `max_position_UNIT`, `max_velocity_UNIT_per_s` and `max_current_A` (UNIT: m or rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InfoReport<'a>(pub &'a ModuleInfo);

impl InfoReport<'_> {
    fn unit(&self) -> &'static str {
        PositionUnit::of(self.0, false).symbol()
    }
}

impl fmt::Display for InfoReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let i = self.0;
        let kind = if i.is_linear() { "linear" } else { "rotary" };
        write!(
            f,
            "{:>2}  version {:04x}  serial {:>8}  {kind}  gear {:.0}  limits [{:+.3}, {:+.3}] {}",
            i.id.get(),
            i.version,
            i.serial,
            i.gear_ratio,
            i.limits.0,
            i.limits.1,
            self.unit(),
        )
    }
}

impl Serialize for InfoReport<'_> {
    fn serialize<S: Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        let (i, k) = (self.0, self.unit());
        let mut m = ser.serialize_map(Some(9))?;
        m.serialize_entry("id", &i.id.get())?;
        m.serialize_entry("version", &format!("{:04x}", i.version))?;
        m.serialize_entry("serial", &i.serial)?;
        m.serialize_entry("gear_ratio", &i.gear_ratio)?;
        m.serialize_entry("linear", &i.is_linear())?;
        m.serialize_entry(&format!("min_position_{k}"), &i.limits.0)?;
        m.serialize_entry(&format!("max_position_{k}"), &i.limits.1)?;
        m.serialize_entry(&format!("max_velocity_{k}_per_s"), &i.max_velocity)?;
        m.serialize_entry("max_current_A", &i.max_current)?;
        m.end()
    }
}
