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
use std::time::Duration;
#[cfg(feature = "sim")]
use std::time::Instant;

use anyhow::{Context, Result, bail};
#[cfg(feature = "sim")]
use fmc_powercube::bus::{ClockMode, ServerLimits, SocketcandServer, VirtualBus};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::procedure::{self, Ended, MoveEnd, MoveSpec, Profile, Run, Setpoint};
use fmc_powercube::session::{Held, HoldError, HoldPlan};
use fmc_powercube::{
    EffortReport, InfoReport, MapSpecError, ModuleStatus, ModuleTorqueMap, PositionUnit,
    PowerCubeError, RecoverOptions, RecoveryReport, StatusReport,
};
use fmc_rt::StopSignal;

use crate::output::with_schema;

mod args;
mod bus;

#[cfg(feature = "sim")]
pub use args::SimPowercubeArgs;
use args::{
    BusArgs, HomeArgs, MoveArgs, RecoverArgs, StatusArgs, TorqueArgs, positive, run_of, scale,
    secs, wire,
};
pub use args::{PowercubeCommand, parse_bus};
pub(crate) use bus::{SimArm, open_spec};
use bus::{motion_targets_named, open_bus, open_module, scan, targets};

/// The process's stop signal (installed before the bus is opened: a Ctrl-C during the
/// scan then stops the command before it moves anything).
fn stop_signal() -> Result<StopSignal> {
    fmc_rt::termination().context("installing the SIGINT / SIGTERM handlers")
}

fn not_interrupted(stop: &StopSignal) -> Result<()> {
    match stop.raised() {
        Some(cause) => bail!("interrupted by {cause} before any motion"),
        None => Ok(()),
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
            let v = wire(a.vel * scale(a.deg), "--vel")?;
            let hold = Hold::new(
                &a.bus,
                a.deg,
                a.home,
                run_of(a.duration, a.hold)?,
                "velocity",
            );
            hold_each(&hold, Setpoint::Velocity(v), out).map(|_| ())
        }
        PowercubeCommand::Cur(a) => {
            motion_targets_named(&a.bus, "cur")?;
            let amps = wire(a.amps, "--amps")?;
            let hold = Hold::new(
                &a.bus,
                false,
                a.home,
                run_of(a.duration, a.hold)?,
                "current",
            );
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
        None => {
            let report = scan(&mut bus, &a.bus)?;
            if let Some(problem) = report.problem() {
                let ids: Vec<String> = report
                    .found
                    .iter()
                    .map(|(i, _)| i.get().to_string())
                    .collect();
                bail!("{problem}; answered: [{}]", ids.join(", "));
            }
            if report.found.is_empty() {
                bail!("no PowerCube module answers on the bus");
            }
            report.found.iter().map(|(i, _)| *i).collect()
        }
    };
    let mut rows = Vec::new();
    for id in found {
        rows.push(*open_module(&mut bus, id, &a.bus)?.info());
    }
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

/// The status line (and record) of module `id` in unit `unit`.
fn line(id: ModuleId, status: ModuleStatus, unit: PositionUnit) -> StatusReport {
    StatusReport { id, status, unit }
}

/// `fmc powercube status`.
fn status(a: &StatusArgs, out: &mut dyn Write) -> Result<()> {
    let mut bus = open_bus(&a.bus)?;
    let mut rows = Vec::new();
    for id in targets(&mut bus, &a.bus)? {
        let mut m = open_module(&mut bus, id, &a.bus)?;
        let u = PositionUnit::of(m.info(), false);
        rows.push(line(id, m.status()?, u));
    }
    if a.json {
        let v = serde_json::json!({ "modules": rows });
        return write_pretty(out, with_schema("powercube-status", v));
    }
    for r in rows {
        writeln!(out, "{r}")?;
    }
    Ok(())
}

/// `fmc powercube home` ([`procedure::home_module`]).
fn home(a: &HomeArgs, out: &mut dyn Write) -> Result<()> {
    let wait = secs(a.wait, "--wait")?;
    let stop = stop_signal()?;
    let mut bus = open_bus(&a.bus)?;
    for id in targets(&mut bus, &a.bus)? {
        not_interrupted(&stop)?;
        let m = open_module(&mut bus, id, &a.bus)?;
        let u = PositionUnit::of(m.info(), false);
        match procedure::home_module(m, wait, &stop)? {
            Ended::Done(s) => writeln!(out, "{}", line(id, s, u))?,
            Ended::Stopped(_) => {
                bail!("interrupted while homing {id}: halted (reset it before the next motion)")
            }
        }
    }
    Ok(())
}

/// `fmc powercube move` ([`procedure::move_to`]).
fn move_modules(a: &MoveArgs, out: &mut dyn Write) -> Result<()> {
    motion_targets_named(&a.bus, "move")?;
    let k = scale(a.deg);
    let profile = match a.step_ms {
        Some(ms) => match u16::try_from(ms) {
            Ok(t) if t >= 1 => Profile::Step(Duration::from_millis(ms)),
            _ => crate::usage!("--step-ms {ms}: expected 1 to 65535"),
        },
        None => Profile::Ramp {
            velocity: a.vel.map(|v| positive(v * k, "--vel")).transpose()?,
            acceleration: a.acc.map(|v| positive(v * k, "--acc")).transpose()?,
        },
    };
    let spec = MoveSpec {
        position: wire(a.pos * k, "--pos")?,
        profile,
        home: a.home,
        wait: !a.no_wait,
    };
    let stop = stop_signal()?;
    let mut bus = open_bus(&a.bus)?;
    for id in targets(&mut bus, &a.bus)? {
        not_interrupted(&stop)?;
        let m = open_module(&mut bus, id, &a.bus)?;
        let u = PositionUnit::of(m.info(), a.deg);
        match procedure::move_to(m, &spec, &stop)? {
            MoveEnd::Reached(s) | MoveEnd::Released(s) => {
                writeln!(out, "{}", line(id, s, u))?;
            }
            MoveEnd::StoppedHoming(_) => bail!("interrupted while homing {id}: stopped"),
            MoveEnd::Stopped(s, cause) => {
                writeln!(out, "{}", line(id, s, u))?;
                bail!("interrupted by {cause} during the move: {id} stopped (velocity 0)");
            }
        }
    }
    Ok(())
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
        reply_timeout: Duration::from_millis(h.bus.timeout_ms),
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
    let nm = wire(a.nm, "--nm")?;
    let maps = torque_maps(&a.torque_map, a.bus.id)?;
    let hold = Hold {
        maps: Some(&maps),
        ..Hold::new(&a.bus, false, a.home, run_of(a.duration, a.hold)?, "torque")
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

/// `fmc powercube halt`.
fn halt(a: &BusArgs, out: &mut dyn Write) -> Result<()> {
    let mut bus = open_bus(a)?;
    for id in targets(&mut bus, a)? {
        let mut m = open_module(&mut bus, id, a)?;
        let u = PositionUnit::of(m.info(), false);
        m.halt_module()?;
        let s = m.status()?;
        writeln!(out, "{}", line(id, s, u))?;
    }
    Ok(())
}

/// `fmc powercube reset`.
fn reset(a: &BusArgs, out: &mut dyn Write) -> Result<()> {
    let mut bus = open_bus(a)?;
    for id in targets(&mut bus, a)? {
        let mut m = open_module(&mut bus, id, a)?;
        let u = PositionUnit::of(m.info(), false);
        // No one refreshes the watchdog after this command: a module left armed (a
        // killed `vel`) would halt again 100 ms after the RESET.
        if m.watchdog_enabled() {
            m.set_watchdog(false)?;
        }
        m.reset()?;
        let s = m.status()?;
        writeln!(out, "{}", line(id, s, u))?;
    }
    Ok(())
}

/// `fmc powercube recover` (`PowerCube::recover`).
fn recover(a: &RecoverArgs, out: &mut dyn Write) -> Result<()> {
    let velocity = a.vel.map(|v| positive(v, "--vel")).transpose()?;
    if !(a.inset.is_finite() && a.inset >= 0.0) {
        crate::usage!("--inset {}: expected a distance >= 0 rad", a.inset);
    }
    let opts = RecoverOptions {
        velocity,
        inset: a.inset,
        ..RecoverOptions::default()
    };
    let mut bus = open_bus(&a.bus)?;
    for id in targets(&mut bus, &a.bus)? {
        let mut m = open_module(&mut bus, id, &a.bus)?;
        let unit = PositionUnit::of(m.info(), false);
        let recovery = m
            .recover(opts)
            .with_context(|| format!("{id} could not be recovered"))?;
        write!(out, "{}", RecoveryReport { id, recovery, unit })?;
    }
    Ok(())
}

/// `fmc sim powercube`: a simulated arm on a paced virtual bus, served over socketcand.
#[cfg(feature = "sim")]
pub fn serve_sim(a: SimPowercubeArgs, out: &mut dyn Write) -> Result<()> {
    if !(1..=31).contains(&a.modules) {
        crate::usage!("--modules {} must be 1..=31", a.modules);
    }
    let end = match a.duration {
        Some(d) => Some(Instant::now() + secs(d, "--duration")?),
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
