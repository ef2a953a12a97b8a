//! `fmc powercube scan|status|home|move|vel|cur|torque|halt|reset|recover --bus …` (PowerCube
//! modules over SocketCAN, socketcand or an in-process simulated bus) and
//! `fmc sim powercube` (a simulated arm served over socketcand).
//!
//! Motion safety (`docs/devices/powercube.md`, "Motion safety"): every argument is checked
//! before the bus is opened; the commands that move a module call the library's
//! procedures (`fmc_powercube::procedure`: guarded homing, move, held velocity, current
//! or torque), which run it inside a `fmc_powercube::guard::MotionGuard` — the comm
//! watchdog armed (so even SIGKILL stops the joint within the watchdog time-out), the
//! joint held still on the normal end and on SIGINT / SIGTERM / SIGHUP (the process's
//! `fmc_rt::termination` signal), halted on an error or a panic. This file parses,
//! checks and prints.

use std::io::Write;
#[cfg(feature = "sim")]
use std::time::Instant;

use anyhow::{Context, Result};
#[cfg(feature = "sim")]
use fmc_powercube::bus::{ClockMode, ServerLimits, SocketcandServer, VirtualBus};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::procedure::{MoveSpec, Profile, Run, Setpoint};
use fmc_powercube::session::values::{self, positive, run_of, scale, wire};
use fmc_powercube::session::{CommandError, Held, HoldError, HoldPlan};
use fmc_powercube::{
    EffortReport, InfoReport, MapSpecError, ModuleTorqueMap, PowerCubeError, RecoverOptions,
};
use fmc_rt::StopSignal;

use crate::output::with_schema;

mod args;
mod bus;

#[cfg(feature = "sim")]
pub use args::SimPowercubeArgs;
use args::{BusArgs, HomeArgs, MoveArgs, RecoverArgs, StatusArgs, TorqueArgs, value};
pub use args::{PowercubeCommand, parse_bus};
pub(crate) use bus::{SimArm, open_spec};
use bus::{motion_targets_named, open_bus, session, targets};

/// The process's stop signal (installed before the bus is opened: a Ctrl-C during the
/// scan then stops the command before it moves anything).
fn stop_signal() -> Result<StopSignal> {
    fmc_rt::termination().context("installing the SIGINT / SIGTERM handlers")
}

/// `e` with a module's own error as the first cause (what [`run`] looks for).
fn failed(e: CommandError) -> anyhow::Error {
    match e {
        CommandError::Module(e) => e.into(),
        CommandError::Report(e) => e.into(),
        e => e.into(),
    }
}

/// Runs a `fmc powercube` command.
pub fn run(cmd: PowercubeCommand, out: &mut dyn Write) -> Result<()> {
    run_command(cmd, out).map_err(|e| {
        let not_homed = e.chain().any(|c| {
            matches!(
                c.downcast_ref::<PowerCubeError>(),
                Some(PowerCubeError::NotHomed { .. })
            )
        });
        if not_homed {
            e.context("home the module first (`fmc powercube home`, or add --home)")
        } else {
            e
        }
    })
}

fn run_command(cmd: PowercubeCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        PowercubeCommand::Scan(a) => scan_modules(&a, out),
        PowercubeCommand::Status(a) => status(&a, out),
        PowercubeCommand::Home(a) => home(&a, out),
        PowercubeCommand::Move(a) => move_modules(&a, out),
        PowercubeCommand::Vel(a) => {
            motion_targets_named(&a.bus, "vel")?;
            let v = value(wire(a.vel * scale(a.deg)), "--vel")?;
            let run = value(run_of(a.duration, a.hold), "--duration")?;
            let hold = Hold::new(&a.bus, a.deg, a.home, run, "velocity");
            hold_each(&hold, Setpoint::Velocity(v), out).map(|_| ())
        }
        PowercubeCommand::Cur(a) => {
            motion_targets_named(&a.bus, "cur")?;
            let amps = value(wire(a.amps), "--amps")?;
            let run = value(run_of(a.duration, a.hold), "--duration")?;
            let hold = Hold::new(&a.bus, false, a.home, run, "current");
            hold_each(&hold, Setpoint::Current(amps), out).map(|_| ())
        }
        PowercubeCommand::Torque(a) => torque(&a, out),
        PowercubeCommand::Halt(a) => halt(&a, out),
        PowercubeCommand::Reset(a) => reset(&a, out),
        PowercubeCommand::Recover(a) => recover(&a, out),
    }
}

/// `fmc powercube scan`.
fn scan_modules(a: &StatusArgs, out: &mut dyn Write) -> Result<()> {
    let mut bus = open_bus(&a.bus)?;
    let found = match a.bus.id {
        Some(_) => targets(&mut bus, &a.bus)?,
        None => bus
            .scan_all(a.bus.reply_timeout(), a.bus.expect.map(usize::from))
            .map_err(failed)?,
    };
    let rows = bus.infos(&found, a.bus.reply_timeout()).map_err(failed)?;
    let infos: Vec<InfoReport<'_>> = rows.iter().map(InfoReport).collect();
    if a.json {
        let v = serde_json::json!({ "modules": infos });
        return write_pretty(out, with_schema("powercube-scan", v));
    }
    for i in infos {
        writeln!(out, "{i}")?;
    }
    Ok(())
}

/// `value` as indented JSON, one line more.
fn write_pretty(out: &mut dyn Write, value: serde_json::Value) -> Result<()> {
    writeln!(out, "{}", serde_json::to_string_pretty(&value)?)?;
    Ok(())
}

/// `fmc powercube status`.
fn status(a: &StatusArgs, out: &mut dyn Write) -> Result<()> {
    let (mut bus, ids) = session(&a.bus)?;
    let rows = bus.statuses(&ids, a.bus.reply_timeout()).map_err(failed)?;
    if a.json {
        let v = serde_json::json!({ "modules": rows });
        return write_pretty(out, with_schema("powercube-status", v));
    }
    for r in rows {
        writeln!(out, "{r}")?;
    }
    Ok(())
}

/// `fmc powercube home` (`Session::home_each`).
fn home(a: &HomeArgs, out: &mut dyn Write) -> Result<()> {
    let wait = value(values::seconds(a.wait), "--wait")?;
    let stop = stop_signal()?;
    let (mut bus, ids) = session(&a.bus)?;
    let report = &mut |r: &_| writeln!(out, "{r}");
    bus.home_each(&ids, a.bus.reply_timeout(), wait, &stop, report)
        .map_err(failed)
}

/// `fmc powercube move` (`Session::move_each`).
fn move_modules(a: &MoveArgs, out: &mut dyn Write) -> Result<()> {
    motion_targets_named(&a.bus, "move")?;
    let k = scale(a.deg);
    let ramp = |v: Option<f64>, flag| v.map(|v| value(positive(v * k), flag)).transpose();
    let profile = match a.step_ms {
        Some(ms) => value(values::step(ms), "--step-ms")?,
        None => Profile::Ramp {
            velocity: ramp(a.vel, "--vel")?,
            acceleration: ramp(a.acc, "--acc")?,
        },
    };
    let spec = MoveSpec {
        position: value(wire(a.pos * k), "--pos")?,
        profile,
        home: a.home,
        wait: !a.no_wait,
    };
    let stop = stop_signal()?;
    let (mut bus, ids) = session(&a.bus)?;
    let report = &mut |r: &_| writeln!(out, "{r}");
    bus.move_each(&ids, a.bus.reply_timeout(), &spec, a.deg, &stop, report)
        .map_err(failed)
}

/// What `vel`, `cur` and `torque` share.
struct Hold<'a> {
    bus: &'a BusArgs,
    deg: bool,
    home: bool,
    run: Run,
    what: &'static str,
    maps: Option<&'a [ModuleTorqueMap]>,
}

impl<'a> Hold<'a> {
    fn new(bus: &'a BusArgs, deg: bool, home: bool, run: Run, what: &'static str) -> Self {
        let maps = None;
        Hold {
            bus,
            deg,
            home,
            run,
            what,
            maps,
        }
    }
}

/// Holds `setpoint` on each target (`Session::hold_each`), one after the other; gives
/// back each driven module's current–torque map.
fn hold_each(
    h: &Hold<'_>,
    setpoint: Setpoint,
    out: &mut dyn Write,
) -> Result<Vec<(ModuleId, fmc_powercube::CurrentTorqueMap)>> {
    let stop = stop_signal()?;
    let mut bus = open_bus(h.bus)?;
    let ids = targets(&mut bus, h.bus)?;
    let plan = HoldPlan {
        setpoint,
        home: h.home,
        run: h.run,
        reply_timeout: h.bus.reply_timeout(),
        deg: h.deg,
        maps: h.maps,
    };
    let report = &mut |held: &Held| writeln!(out, "{}", held.report);
    bus.hold_each(&ids, &plan, &stop, report)
        .map_err(|e| match e {
            HoldError::MapNotDriven { .. } | HoldError::MapRefused { .. } => {
                anyhow::anyhow!("--torque-map {e}")
            }
            HoldError::MapMissing(id) => anyhow::Error::new(crate::output::Usage(format!(
                "`{}` on {}: {id} has no current-torque map; give --torque-map {}=FILE \
                 (fmc ident current-torque --out FILE writes one; parameter 0x07 is not a \
                 torque constant on real modules)",
                h.what,
                h.bus.bus,
                id.get()
            ))),
            e => e.into(),
        })
}

/// `fmc powercube torque`: [`hold_each`] with the torque as effort, then what each
/// module was sent.
fn torque(a: &TorqueArgs, out: &mut dyn Write) -> Result<()> {
    motion_targets_named(&a.bus, "torque")?;
    let nm = value(wire(a.nm), "--nm")?;
    let maps = torque_maps(&a.torque_map, a.bus.id)?;
    let run = value(run_of(a.duration, a.hold), "--duration")?;
    let hold = Hold {
        maps: Some(&maps),
        ..Hold::new(&a.bus, false, a.home, run, "torque")
    };
    for (id, map) in hold_each(&hold, Setpoint::Effort(nm), out)? {
        let file = maps.iter().find(|m| m.id == id).map(|m| m.path.as_path());
        let report = EffortReport {
            id,
            torque: nm,
            map,
            file,
        };
        writeln!(out, "{report}")?;
    }
    Ok(())
}

/// Reads the `--torque-map [ID=]FILE` values (before the bus is opened).
fn torque_maps(values: &[String], id: Option<u8>) -> Result<Vec<ModuleTorqueMap>> {
    match ModuleTorqueMap::from_specs(values, id) {
        Ok(maps) => Ok(maps),
        Err(MapSpecError::File(e)) => Err(e.into()),
        Err(MapSpecError::Duplicate(n)) => crate::usage!("--torque-map: two maps for module {n}"),
        Err(MapSpecError::NoModuleId(v)) => crate::usage!(
            "--torque-map {v}: the file records no module id: write `ID={v}` or give --id"
        ),
        Err(e) => crate::usage!("--torque-map {e}"),
    }
}

/// `fmc powercube halt` (`Session::halt_each`).
fn halt(a: &BusArgs, out: &mut dyn Write) -> Result<()> {
    let (mut bus, ids) = session(a)?;
    let report = &mut |r: &_| writeln!(out, "{r}");
    bus.halt_each(&ids, a.reply_timeout(), report)
        .map_err(failed)
}

/// `fmc powercube reset` (`Session::reset_each`: watchdog off, then RESET).
fn reset(a: &BusArgs, out: &mut dyn Write) -> Result<()> {
    let (mut bus, ids) = session(a)?;
    let report = &mut |r: &_| writeln!(out, "{r}");
    bus.reset_each(&ids, a.reply_timeout(), report)
        .map_err(failed)
}

/// `fmc powercube recover` (`Session::recover_each`).
fn recover(a: &RecoverArgs, out: &mut dyn Write) -> Result<()> {
    let opts = RecoverOptions {
        velocity: a.vel.map(|v| value(positive(v), "--vel")).transpose()?,
        inset: value(values::inset(a.inset), "--inset")?,
        ..RecoverOptions::default()
    };
    let (mut bus, ids) = session(&a.bus)?;
    let report = &mut |r: &_| write!(out, "{r}");
    bus.recover_each(&ids, a.bus.reply_timeout(), opts, report)
        .map_err(failed)
}

/// `fmc sim powercube`: a simulated arm on a paced virtual bus, served over socketcand.
#[cfg(feature = "sim")]
pub fn serve_sim(a: SimPowercubeArgs, out: &mut dyn Write) -> Result<()> {
    if !(1..=31).contains(&a.modules) {
        crate::usage!("--modules {} must be 1..=31", a.modules);
    }
    let end = match a.duration {
        Some(d) => Some(Instant::now() + value(values::seconds(d), "--duration")?),
        None => None,
    };
    let bus = VirtualBus::new(a.bitrate, ClockMode::Paced);
    let arm = SimArm::first_n(&bus, a.modules).context("starting the simulated modules")?;
    let limits = ServerLimits {
        max_sessions: usize::from(a.max_sessions),
        ..ServerLimits::default()
    };
    let server = SocketcandServer::spawn_with(a.serve, bus.clone(), &a.bus_name, limits)
        .with_context(|| format!("listening on {}", a.serve))?;
    writeln!(
        out,
        "socketcand {} {} ({} modules, {:?})",
        server.addr(),
        a.bus_name,
        a.modules,
        a.bitrate
    )?;
    out.flush()?;
    Ok(arm.serve_until(end)?)
}
