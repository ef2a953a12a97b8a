//! How `fmc powercube` prints a module: its status line and JSON, its identification.

use fmc_powercube::bus::AnyBus;
use fmc_powercube::codec::ModuleId;
use fmc_powercube::{ModuleInfo, ModuleStatus, PowerCube};

/// The units a module's positions print in: m for a linear module, rad or (with
/// `--deg`) degrees for a rotary one.
#[derive(Debug, Clone, Copy)]
pub(super) struct Units {
    linear: bool,
    deg: bool,
}

impl Units {
    /// The units of `m`'s positions, in degrees when `deg` says so (rotary modules).
    pub(super) fn of(m: &PowerCube<&mut AnyBus>, deg: bool) -> Units {
        Units {
            linear: m.info().is_linear(),
            deg,
        }
    }

    /// A position (rad or m) in these units.
    pub(super) fn show(self, x: f64) -> f64 {
        if self.deg && !self.linear {
            x.to_degrees()
        } else {
            x
        }
    }

    /// The position unit's name in text.
    pub(super) fn text(self) -> &'static str {
        match (self.linear, self.deg) {
            (true, _) => "m",
            (false, true) => "deg",
            (false, false) => "rad",
        }
    }
}

pub(super) fn status_line(id: ModuleId, s: &ModuleStatus, u: Units) -> String {
    format!(
        "{:>2}  pos {:+.5} {p}  vel {:+.5} {p}/s  cur {:+.3} A  state 0x{:08x} {}",
        id.get(),
        u.show(s.position),
        u.show(s.velocity),
        s.current,
        s.state.0,
        s.state,
        p = u.text()
    )
}

pub(super) fn status_json(id: ModuleId, s: &ModuleStatus, u: Units) -> serde_json::Value {
    let flags: Vec<&str> = fmc_powercube::CubeState::NAMED
        .iter()
        .filter(|(_, f)| s.state.contains(*f))
        .map(|(n, _)| *n)
        .collect();
    let k = u.text();
    serde_json::json!({
        "id": id.get(),
        format!("position_{k}"): u.show(s.position),
        format!("velocity_{k}_per_s"): u.show(s.velocity),
        "current_A": s.current,
        "state": s.state.0,
        "flags": flags,
        "fault": s.state.fault().map(|f| f.to_string()),
    })
}

pub(super) fn info_json(i: &ModuleInfo) -> serde_json::Value {
    let k = if i.is_linear() { "m" } else { "rad" };
    serde_json::json!({
        "id": i.id.get(), "version": format!("{:04x}", i.version),
        "serial": i.serial, "gear_ratio": i.gear_ratio,
        "linear": i.is_linear(), format!("min_position_{k}"): i.limits.0,
        format!("max_position_{k}"): i.limits.1,
        format!("max_velocity_{k}_per_s"): i.max_velocity,
        "max_current_A": i.max_current,
    })
}
