//! How a module reads: its status line and status record ([`StatusReport`], in the
//! module's [`PositionUnit`]) and its identification ([`InfoReport`]), each a `Display`
//! (one line) and a `Serialize` (a unit in every numeric key), and a recovery
//! ([`RecoveryReport`]).

use std::fmt;

use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use crate::codec::{CubeState, ModuleId};
use crate::module::{CurrentTorqueMap, ModuleInfo, ModuleStatus, Recovery};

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

/// What [`crate::PowerCube::recover`] did to a module, in a unit. Displays as the status
/// before, the watchdog turned off, the move back inside the soft limits (each when it
/// happened), the status after and, when the module is not ready, the next step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoveryReport {
    /// The module.
    pub id: ModuleId,
    /// What was done.
    pub recovery: Recovery,
    /// The unit of its positions.
    pub unit: PositionUnit,
}

impl fmt::Display for RecoveryReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (r, n) = (&self.recovery, self.id.get());
        let line = |status| StatusReport {
            id: self.id,
            status,
            unit: self.unit,
        };
        writeln!(f, "{}  (before)", line(r.before))?;
        if r.watchdog_disarmed {
            writeln!(f, "{n:>2}  comm watchdog turned off")?;
        }
        if let Some(t) = r.moved_back_to {
            let u = self.unit.symbol();
            writeln!(
                f,
                "{n:>2}  moved back inside the soft limits to {t:+.5} {u}"
            )?;
        }
        writeln!(f, "{}", line(r.after))?;
        if !r.ready() {
            writeln!(
                f,
                "{n:>2}  reset, not homed: home it next (fmc powercube home --id {n})"
            )?;
        }
        Ok(())
    }
}

/// The current a torque was sent as on one module, through its current–torque map
/// (`sgn τ (i₀ + |τ| / k)`, [`CurrentTorqueMap::current_for`]). Displays as one line:
/// `ID  torque … N*m sent as … A (dead band … A, slope … N*m/A, map FILE)`, or
/// `parameter 0x07` when no map file was given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffortReport<'a> {
    /// The module.
    pub id: ModuleId,
    /// The torque held, N·m.
    pub torque: f64,
    /// The module's current–torque map.
    pub map: CurrentTorqueMap,
    /// The map file it came from (`None`: parameter 0x07).
    pub file: Option<&'a std::path::Path>,
}

impl fmt::Display for EffortReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (nm, map) = (self.torque, self.map);
        write!(
            f,
            "{:>2}  torque {nm:+.4} N*m sent as {:+.4} A (dead band {:.4} A, slope {:.4} N*m/A",
            self.id.get(),
            map.current_for(nm),
            map.dead_band,
            map.torque_per_amp,
        )?;
        match self.file {
            Some(p) => write!(f, ", map {})", p.display()),
            None => write!(f, ", parameter 0x07)"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::ConfigWord;
    use crate::module::CurrentTorqueMap;

    fn info(config: ConfigWord) -> ModuleInfo {
        ModuleInfo {
            id: ModuleId::new(3).unwrap_or_else(|_| unreachable!()),
            version: 0x3511,
            serial: 90_003,
            gear_ratio: 100.0,
            default_config: config,
            config,
            setup: 0,
            limits: (-1.5, 2.0),
            max_velocity: 1.2,
            max_acceleration: 4.0,
            max_current: 6.0,
            inc_ratio: 1.0,
            torque_map: CurrentTorqueMap {
                dead_band: 0.0,
                torque_per_amp: 4.0,
            },
        }
    }

    fn status(state: CubeState) -> ModuleStatus {
        ModuleStatus {
            position: std::f64::consts::FRAC_PI_2,
            velocity: -0.5,
            current: 0.25,
            state,
        }
    }

    #[test]
    fn positions_print_in_the_modules_unit() {
        let rotary = info(ConfigWord::default());
        let linear = info(ConfigWord::LINEAR);
        assert_eq!(PositionUnit::of(&rotary, false), PositionUnit::Radian);
        assert_eq!(PositionUnit::of(&rotary, true), PositionUnit::Degree);
        assert_eq!(PositionUnit::of(&linear, true), PositionUnit::Metre);
        let r = StatusReport {
            id: rotary.id,
            status: status(CubeState::HOME_OK),
            unit: PositionUnit::Degree,
        };
        assert_eq!(
            r.to_string(),
            " 3  pos +90.00000 deg  vel -28.64789 deg/s  cur +0.250 A  state 0x00000002 HOME_OK"
        );
        let v = serde_json::to_value(r).unwrap_or_default();
        assert_eq!(v["position_deg"], 90.0);
        assert!(v["velocity_deg_per_s"].is_number());
        assert_eq!(v["flags"], serde_json::json!(["HOME_OK"]));
        assert!(v["fault"].is_null());
    }

    #[test]
    fn a_scan_line_and_record_name_the_limits_in_rad_or_m() {
        let rotary = info(ConfigWord::default());
        assert_eq!(
            InfoReport(&rotary).to_string(),
            " 3  version 3511  serial    90003  rotary  gear 100  limits [-1.500, +2.000] rad"
        );
        let v = serde_json::to_value(InfoReport(&info(ConfigWord::LINEAR))).unwrap_or_default();
        assert_eq!(v["version"], "3511");
        assert_eq!(v["linear"], true);
        assert_eq!(v["min_position_m"], -1.5);
        assert_eq!(v["max_velocity_m_per_s"], 1.2);
    }

    #[test]
    fn a_recovery_says_what_was_done_and_what_is_next() {
        let id = info(ConfigWord::default()).id;
        let recovery = Recovery {
            before: status(CubeState::HALTED),
            after: status(CubeState::default()),
            watchdog_disarmed: true,
            moved_back_to: Some(1.98),
        };
        let unit = PositionUnit::Radian;
        let text = RecoveryReport { id, recovery, unit }.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5, "{text}");
        assert!(lines[0].ends_with("HALTED  (before)"), "{text}");
        assert_eq!(lines[1], " 3  comm watchdog turned off");
        assert_eq!(
            lines[2],
            " 3  moved back inside the soft limits to +1.98000 rad"
        );
        assert_eq!(
            lines[4],
            " 3  reset, not homed: home it next (fmc powercube home --id 3)"
        );
    }

    #[test]
    fn an_effort_report_names_the_current_and_where_its_map_came_from() {
        let map = CurrentTorqueMap {
            dead_band: 0.5,
            torque_per_amp: 4.0,
        };
        let id = ModuleId::new(3).unwrap_or_else(|_| unreachable!());
        let file = std::path::Path::new("m3.toml");
        let r = EffortReport {
            id,
            torque: 2.0,
            map,
            file: Some(file),
        };
        assert_eq!(
            r.to_string(),
            " 3  torque +2.0000 N*m sent as +1.0000 A (dead band 0.5000 A, slope 4.0000 N*m/A, map m3.toml)"
        );
        let plain = EffortReport { file: None, ..r };
        assert!(plain.to_string().ends_with("N*m/A, parameter 0x07)"));
    }
}
