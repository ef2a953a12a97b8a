//! `fmc powercube scan|status|home|move|vel|cur|torque|halt|reset|recover --bus …` (PowerCube
//! modules over SocketCAN, socketcand or an in-process simulated bus) and
//! `fmc sim powercube` (a simulated arm served over socketcand).
//!
//! Motion safety (`docs/devices/powercube.md`, "Motion safety"): every argument is checked
//! before the bus is opened; every command that moves a module runs it inside a
//! `fmc_powercube::guard::MotionGuard`, which keeps the module's comm watchdog armed (so
//! even SIGKILL stops the joint within the watchdog time-out), holds the joint still on
//! the normal end and on SIGINT / SIGTERM, and halts it on an error or a panic.

use std::io::Write;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use fmc_powercube::bus::{
    AnyBus, BitRate, BusSpec, ClockMode, ServerLimits, SocketcandServer, VirtualBus,
};
use fmc_powercube::codec::{ModuleId, WireF32};
use fmc_powercube::guard::{MotionGuard, StopSignal, Supervised};
use fmc_powercube::link::{M5Link, SCAN_TIMEOUT, ScanOptions, ScanReport, install_ack_filter};
use fmc_powercube::sim::{SimArm, SimError};
use fmc_powercube::{
    ModuleConfig, ModuleStatus, ModuleTorqueMap, PowerCube, PowerCubeError, RecoverOptions,
};

/// The longest `--duration` / `--wait` accepted, s (a day).
const MAX_SECONDS: f64 = 86_400.0;

/// How long `--home` may take, s.
const HOME_WAIT: Duration = Duration::from_secs(60);

/// How long a move may take before it counts as failed, s.
const MOVE_WAIT: Duration = Duration::from_secs(120);

/// Parses a `--bus` value: `socketcan:IFACE`, `socketcand:HOST:PORT/BUS`, `virtual`, or
/// `sim[:N]` (N simulated modules, 1..=31).
pub fn parse_bus(s: &str) -> Result<BusSpec, String> {
    let spec: BusSpec = s.parse().map_err(|e| format!("{e}"))?;
    if let BusSpec::Sim { devices: Some(n) } = spec
        && !(1..=31).contains(&n)
    {
        return Err("sim:N needs 1 <= N <= 31".into());
    }
    Ok(spec)
}

/// The bus and module selection every command takes.
#[derive(Debug, Args)]
pub struct BusArgs {
    /// `socketcan:can0`, `socketcand:HOST:PORT/can0`, or `sim[:N]` (N simulated modules,
    /// default 6, in simulated time; a fresh arm for each command; `virtual`: an empty
    /// simulated bus).
    #[arg(long, value_parser = parse_bus, default_value = "sim")]
    bus: BusSpec,
    /// Module address 1..31 (default: every module found by a scan).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=31))]
    id: Option<u8>,
    /// Without --id: the number of modules the scan must find (default: the scan must
    /// see a quiet bus to be sure it found every module).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=31))]
    expect: Option<u8>,
    /// Reply time-out, ms (1..=60000; also each scan round's, at least 50).
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..=60_000))]
    timeout_ms: u64,
    /// Act on every module a scan finds. On a real bus (`socketcan:`, `socketcand:`)
    /// `move`, `vel` and `cur` need `--id N` or `--all`: a motion command never reaches
    /// every module by default.
    #[arg(long, conflicts_with = "id")]
    all: bool,
    /// Log every frame sent and received to this file in candump `-L` format (what
    /// `canplayer` and python-can read); whole lines, renamed into place at the end.
    #[arg(long, value_name = "FILE")]
    log_can: Option<std::path::PathBuf>,
}

/// `fmc powercube status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Print JSON (`"schema": "fmc/powercube-scan/v1"` or `fmc/powercube-status/v1`, the
    /// modules under `modules`).
    #[arg(long)]
    json: bool,
}

/// `fmc powercube home`.
#[derive(Debug, Args)]
pub struct HomeArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Give up after this many seconds (0..=86400; the module is then halted).
    #[arg(long, default_value_t = 30.0, allow_hyphen_values = true)]
    wait: f64,
}

/// `fmc powercube move`.
#[derive(Debug, Args)]
pub struct MoveArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Target position (rad; degrees with --deg), inside the module's soft limits.
    #[arg(long, allow_hyphen_values = true)]
    pos: f64,
    /// Ramp velocity (rad/s, or deg/s with --deg).
    #[arg(long)]
    vel: Option<f64>,
    /// Ramp acceleration (rad/s², or deg/s² with --deg).
    #[arg(long)]
    acc: Option<f64>,
    /// Step mode: reach the target in this many ms (1..=65535) instead of a ramp.
    #[arg(long)]
    step_ms: Option<u64>,
    /// Values in degrees, and the printed position and velocity too.
    #[arg(long)]
    deg: bool,
    /// Home first (needed on a fresh `sim` bus).
    #[arg(long)]
    home: bool,
    /// Do not wait for the end of the move: the module finishes the ramp on its own
    /// (the one motion that outlives the command: a ramp to a target checked against the
    /// soft limits; the watchdog is not left armed).
    #[arg(long)]
    no_wait: bool,
}

/// `fmc powercube vel`.
#[derive(Debug, Args)]
pub struct VelArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Velocity (rad/s; deg/s with --deg).
    #[arg(long, allow_hyphen_values = true)]
    vel: f64,
    /// Values in degrees, and the printed position and velocity too.
    #[arg(long)]
    deg: bool,
    /// Run for this many seconds (0..=86400), then velocity 0. Without --duration or
    /// --hold: one status line at the velocity, then velocity 0.
    #[arg(long, conflicts_with = "hold", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Run until SIGINT (Ctrl-C) or SIGTERM, then velocity 0.
    #[arg(long)]
    hold: bool,
    /// Home first.
    #[arg(long)]
    home: bool,
}

/// `fmc powercube cur`.
#[derive(Debug, Args)]
pub struct CurArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Motor current, A.
    #[arg(long, allow_hyphen_values = true)]
    amps: f64,
    /// Hold the current for this many seconds (0..=86400), then velocity 0 (the servo
    /// holds the joint). Without --duration or --hold: one status line, then stop.
    #[arg(long, conflicts_with = "hold", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Hold the current until SIGINT (Ctrl-C) or SIGTERM, then stop.
    #[arg(long)]
    hold: bool,
    /// Home first.
    #[arg(long)]
    home: bool,
}

/// `fmc powercube torque`.
#[derive(Debug, Args)]
pub struct TorqueArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Output torque, N·m, sent as the current of the module's current–torque map
    /// (`sgn τ (i₀ + |τ| / k)`).
    #[arg(long, allow_hyphen_values = true)]
    nm: f64,
    /// A current–torque map file (what `fmc ident current-torque --out` writes):
    /// `ID=FILE` for module ID, or `FILE` for the module the file records (or the one
    /// `--id` names); repeatable. On a real bus every module the command drives needs
    /// one; on `sim` a module without one takes parameter 0x07 with no dead band.
    #[arg(long = "torque-map", value_name = "[ID=]FILE")]
    torque_map: Vec<String>,
    /// Hold the torque for this many seconds (0..=86400), then velocity 0 (the servo
    /// holds the joint). Without --duration or --hold: one status line, then stop.
    #[arg(long, conflicts_with = "hold", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Hold the torque until SIGINT (Ctrl-C) or SIGTERM, then stop.
    #[arg(long)]
    hold: bool,
    /// Home first.
    #[arg(long)]
    home: bool,
}

/// Reads the `--torque-map [ID=]FILE` values (before the bus is opened).
pub fn torque_maps(values: &[String], id: Option<u8>) -> Result<Vec<ModuleTorqueMap>> {
    let mut maps: Vec<ModuleTorqueMap> = Vec::new();
    for v in values {
        let (given, path) = match v.split_once('=') {
            Some((n, f)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => {
                let n: u8 = match n.parse() {
                    Ok(n) => n,
                    Err(_) => crate::usage!("--torque-map {v}: expected ID 1..31 before `=`"),
                };
                (Some(n), std::path::PathBuf::from(f))
            }
            _ => (None, std::path::PathBuf::from(v)),
        };
        let file = fmc_powercube::CurrentTorqueMapFile::load(&path)?;
        let n = match (given, file.module_id, id) {
            (Some(n), _, _) => n,
            (None, Some(n), _) => n,
            (None, None, Some(n)) => n,
            (None, None, None) => crate::usage!(
                "--torque-map {v}: the file records no module id: write `ID={v}` or give --id"
            ),
        };
        let module = match ModuleId::new(n) {
            Ok(m) => m,
            Err(e) => crate::usage!("--torque-map {v}: {e}"),
        };
        let m = ModuleTorqueMap::load(module, &path)?;
        if maps.iter().any(|o| o.id == m.id) {
            crate::usage!("--torque-map: two maps for module {n}");
        }
        maps.push(m);
    }
    Ok(maps)
}

/// `fmc powercube recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Ramp velocity of the move back inside the soft limits, rad/s (default: a tenth
    /// of MaxVel).
    #[arg(long)]
    vel: Option<f64>,
    /// How far inside the nearest soft limit the move back ends, rad.
    #[arg(long, default_value_t = 0.02)]
    inset: f64,
}

/// `fmc powercube …`
#[derive(Debug, Subcommand)]
pub enum PowercubeCommand {
    /// List the modules on the bus (addresses 1..31): version, serial, type. Fails if it
    /// cannot be sure it found every module (give --expect N on a busy bus).
    Scan(StatusArgs),
    /// Position, velocity, current and state word of each module.
    Status(StatusArgs),
    /// Home and wait until homed.
    Home(HomeArgs),
    /// Ramp (or step) to a position and wait.
    Move(MoveArgs),
    /// Velocity mode, stopped (velocity 0) when the command ends, however it ends.
    Vel(VelArgs),
    /// Current mode, stopped when the command ends, however it ends.
    Cur(CurArgs),
    /// Torque (N·m) through each module's current–torque map (`--torque-map`), stopped
    /// when the command ends, however it ends.
    Torque(TorqueArgs),
    /// Emergency stop (the module refuses motion until reset).
    Halt(BusArgs),
    /// Clear errors and the halt state (and turn the comm watchdog off).
    Reset(BusArgs),
    /// Bring a stopped module back: watchdog off, RESET, and a slow move back inside
    /// the soft limits if it overran one.
    Recover(RecoverArgs),
}

/// A bus opened from `--bus`, with the simulated arm a `sim[:N]` spec starts (held so its
/// modules keep answering while the bus is used).
pub struct OpenBus {
    bus: AnyBus,
    _sim: Option<SimArm>,
}

/// Refuses a motion command on a real bus that names neither `--id` nor `--all`.
fn motion_targets_named(args: &BusArgs, what: &str) -> Result<()> {
    let real = matches!(
        args.bus,
        BusSpec::SocketCan { .. } | BusSpec::Socketcand { .. }
    );
    if real && args.id.is_none() && !args.all {
        crate::usage!(
            "`{what}` on {} moves modules: say which with --id N, or --all for every module",
            args.bus
        );
    }
    Ok(())
}

/// Opens the bus of `--bus` (the library's `fmc_powercube::sim::open_bus`), logging its
/// frames when `--log-can` says so, and installs the filter that passes module replies
/// only.
pub fn open_bus(args: &BusArgs) -> Result<OpenBus> {
    let spec = &args.bus;
    let (bus, sim) = fmc_powercube::sim::open_bus(spec).map_err(|e| match e {
        // Names the interface or server already.
        SimError::Open(e) => anyhow::Error::new(e),
        e => anyhow::Error::new(e).context("starting the simulated modules"),
    })?;
    let mut bus = match &args.log_can {
        Some(path) => {
            let iface = match spec {
                BusSpec::SocketCan { interface } => interface.clone(),
                BusSpec::Socketcand { bus, .. } => bus.clone(),
                _ => "vcan0".to_string(),
            };
            bus.logged(path, &iface)
                .with_context(|| format!("creating the CAN log {}", path.display()))?
        }
        None => bus,
    };
    install_ack_filter(&mut bus).context("setting CAN filters")?;
    Ok(OpenBus { bus, _sim: sim })
}

/// The scan of `args` (a checked scan: it says when it cannot vouch for its list).
fn scan(bus: &mut OpenBus, args: &BusArgs) -> Result<ScanReport> {
    let mut link = M5Link::new(&mut bus.bus);
    let mut opts = ScanOptions::new(Duration::from_millis(args.timeout_ms).max(SCAN_TIMEOUT));
    opts.expect = args.expect.map(usize::from);
    link.scan_checked(opts).context("scanning the bus")
}

/// The modules a command acts on: `--id`, or every module a trustworthy scan finds.
fn targets(bus: &mut OpenBus, args: &BusArgs) -> Result<Vec<ModuleId>> {
    if let Some(id) = args.id {
        return Ok(vec![
            ModuleId::new(id).map_err(|e| anyhow::anyhow!("--id: {e}"))?,
        ]);
    }
    let report = scan(bus, args)?;
    if report.found.is_empty() {
        bail!("no PowerCube module answers on the bus");
    }
    if let Some(problem) = report.problem() {
        bail!("{problem}");
    }
    Ok(report.found.iter().map(|(i, _)| *i).collect())
}

fn open_module<'a>(
    bus: &'a mut OpenBus,
    id: ModuleId,
    args: &BusArgs,
) -> Result<PowerCube<&'a mut AnyBus>> {
    open_mapped(bus, id, args, None)
}

/// Opens module `id` with the current–torque map `map` (checked against the serial
/// number the module reports) or, without one, parameter 0x07.
fn open_mapped<'a>(
    bus: &'a mut OpenBus,
    id: ModuleId,
    args: &BusArgs,
    map: Option<&ModuleTorqueMap>,
) -> Result<PowerCube<&'a mut AnyBus>> {
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_millis(args.timeout_ms),
        torque_map: map.map(|m| m.file.map()),
        ..ModuleConfig::default()
    };
    let m = PowerCube::open(&mut bus.bus, id, cfg).with_context(|| format!("opening {id}"))?;
    if let Some(map) = map {
        map.file
            .check_module(m.info())
            .map_err(|e| anyhow::anyhow!("--torque-map {}: {e}", map.path.display()))?;
    }
    Ok(m)
}

/// The units a module's positions print in: m for a linear module, rad or (with
/// `--deg`) degrees for a rotary one.
#[derive(Debug, Clone, Copy)]
struct Units {
    linear: bool,
    deg: bool,
}

impl Units {
    /// The units of `m`'s positions, in degrees when `deg` says so (rotary modules).
    fn of(m: &PowerCube<&mut AnyBus>, deg: bool) -> Units {
        Units {
            linear: m.info().is_linear(),
            deg,
        }
    }

    /// A position (rad or m) in these units.
    fn show(self, x: f64) -> f64 {
        if self.deg && !self.linear {
            x.to_degrees()
        } else {
            x
        }
    }

    /// The position unit's name in text.
    fn text(self) -> &'static str {
        match (self.linear, self.deg) {
            (true, _) => "m",
            (false, true) => "deg",
            (false, false) => "rad",
        }
    }
}

fn status_line(id: ModuleId, s: &ModuleStatus, u: Units) -> String {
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

fn status_json(id: ModuleId, s: &ModuleStatus, u: Units) -> serde_json::Value {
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

fn scale(deg: bool) -> f64 {
    if deg {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    }
}

/// A time argument: finite, 0..=[`MAX_SECONDS`].
fn secs(s: f64, what: &str) -> Result<Duration> {
    if !(s.is_finite() && (0.0..=MAX_SECONDS).contains(&s)) {
        crate::usage!("{what} {s:?}: expected a number of seconds from 0 to {MAX_SECONDS}");
    }
    Duration::try_from_secs_f64(s).map_err(|e| anyhow::anyhow!("{what} {s}: {e}"))
}

/// A value that goes on the wire as a 32-bit float: finite after the conversion.
fn wire(v: f64, what: &str) -> Result<f64> {
    match WireF32::from_f64("value", v) {
        Ok(_) => Ok(v),
        Err(_) => crate::usage!(
            "{what} {v:?}: not a finite 32-bit float (the modules take |x| <= 3.4e38); nothing sent"
        ),
    }
}

/// A positive wire value (ramp velocity / acceleration).
fn positive(v: f64, what: &str) -> Result<f64> {
    let v = wire(v, what)?;
    if v <= 0.0 {
        crate::usage!("{what} {v:?}: must be positive");
    }
    Ok(v)
}

/// How long a streaming command runs.
#[derive(Debug, Clone, Copy)]
enum Run {
    /// One status line at the value, then stop.
    Momentary,
    /// For this long, then stop.
    For(Duration),
    /// Until SIGINT / SIGTERM.
    UntilStopped,
}

fn run_of(duration: Option<f64>, hold: bool) -> Result<Run> {
    Ok(match (duration, hold) {
        (Some(d), _) => Run::For(secs(d, "--duration")?),
        (None, true) => Run::UntilStopped,
        (None, false) => Run::Momentary,
    })
}

/// Signals that stop the motion (installed before the bus is opened: a Ctrl-C during the
/// scan then stops the command before it moves anything).
fn stop_signal() -> Result<StopSignal> {
    StopSignal::on_termination().context("installing the SIGINT / SIGTERM handlers")
}

fn not_interrupted(stop: &StopSignal) -> Result<()> {
    match stop.raised() {
        Some(cause) => bail!("interrupted by {cause} before any motion"),
        None => Ok(()),
    }
}

type Guard<'a> = MotionGuard<PowerCube<&'a mut AnyBus>>;

/// Homes the guarded module, waiting up to `wait`; interrupted: the guard is finished
/// (an unhomed module is halted) and the interruption is the error.
fn home_guarded(
    g: &mut Guard<'_>,
    wait: Duration,
    stop: &StopSignal,
) -> Result<Option<ModuleStatus>> {
    let id = g.id();
    g.home()?;
    let ended = g.supervise(Some(wait), stop, |m| {
        Ok(PowerCube::<&mut AnyBus>::homing_ended(
            m.checked_status()?.state,
        ))
    })?;
    match ended {
        Supervised::Done => Ok(Some(g.status()?)),
        Supervised::Elapsed => bail!("{id}: homing did not finish within {wait:?}"),
        Supervised::Stopped(_) => Ok(None),
    }
}

/// Runs a velocity or current command on each target: `start` sets the value; the
/// guard keeps the watchdog fed and stops the module at the end.
#[allow(clippy::too_many_arguments)] // one private helper behind three commands
fn stream(
    bus_args: &BusArgs,
    deg: bool,
    home: bool,
    run: Run,
    out: &mut dyn Write,
    what: &str,
    maps: Option<&[ModuleTorqueMap]>,
    mut start: impl FnMut(&mut Guard<'_>) -> Result<()>,
) -> Result<()> {
    let stop = stop_signal()?;
    let mut bus = open_bus(bus_args)?;
    let ids = targets(&mut bus, bus_args)?;
    if let Some(maps) = maps {
        // Every map and every target's map checked before anything moves.
        if let Some(m) = maps.iter().find(|m| !ids.contains(&m.id)) {
            bail!(
                "--torque-map {}: module {} is not driven by this command",
                m.path.display(),
                m.id.get()
            );
        }
        let real = matches!(
            bus_args.bus,
            BusSpec::SocketCan { .. } | BusSpec::Socketcand { .. }
        );
        if real && let Some(id) = ids.iter().find(|id| !maps.iter().any(|m| m.id == **id)) {
            crate::usage!(
                "`{what}` on {}: {id} has no current-torque map; give --torque-map {}=FILE \
                 (fmc ident current-torque --out FILE writes one; parameter 0x07 is not a \
                 torque constant on real modules)",
                bus_args.bus,
                id.get()
            );
        }
    }
    for id in ids {
        not_interrupted(&stop)?;
        let map = maps.and_then(|ms| ms.iter().find(|m| m.id == id));
        let m = open_mapped(&mut bus, id, bus_args, map)?;
        let u = Units::of(&m, deg);
        let mut g = MotionGuard::new(m).with_context(|| format!("arming {id}'s watchdog"))?;
        if home && home_guarded(&mut g, HOME_WAIT, &stop)?.is_none() {
            g.finish()?;
            bail!("interrupted while homing {id}: stopped");
        }
        let t0 = g.link().now();
        start(&mut g)?;
        let ended = match run {
            Run::Momentary => Supervised::Done,
            Run::For(d) => g.supervise(Some(d), &stop, |m| m.check_moving().map(|_| false))?,
            Run::UntilStopped => g.supervise(None, &stop, |m| m.check_moving().map(|_| false))?,
        };
        let s = g.status()?;
        writeln!(out, "{}", status_line(id, &s, u))?;
        let ran = g.link().now().saturating_duration_since(t0);
        g.finish()
            .with_context(|| format!("stopping {id} (it was sent HALT)"))?;
        if let (Supervised::Stopped(cause), Run::For(_)) = (ended, run) {
            bail!(
                "interrupted by {cause} after {:.2} s of {what}: {id} stopped (velocity 0)",
                ran.as_secs_f64()
            );
        }
        if matches!(ended, Supervised::Stopped(_)) {
            // --hold: the signal is the normal end; the remaining modules are not moved.
            break;
        }
    }
    Ok(())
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
        PowercubeCommand::Scan(a) => {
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
                let m = open_module(&mut bus, id, &a.bus)?;
                rows.push(*m.info());
            }
            if a.json {
                let v: Vec<_> = rows
                    .iter()
                    .map(|i| {
                        let k = if i.is_linear() { "m" } else { "rad" };
                        serde_json::json!({
                            "id": i.id.get(), "version": format!("{:04x}", i.version),
                            "serial": i.serial, "gear_ratio": i.gear_ratio,
                            "linear": i.is_linear(), format!("min_position_{k}"): i.limits.0,
                            format!("max_position_{k}"): i.limits.1,
                            format!("max_velocity_{k}_per_s"): i.max_velocity,
                            "max_current_A": i.max_current,
                        })
                    })
                    .collect();
                let v = serde_json::json!({
                    "schema": "fmc/powercube-scan/v1",
                    "modules": v,
                });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                for i in rows {
                    writeln!(
                        out,
                        "{:>2}  version {:04x}  serial {:>8}  {}  gear {:.0}  limits [{:+.3}, {:+.3}] {}",
                        i.id.get(),
                        i.version,
                        i.serial,
                        if i.is_linear() { "linear" } else { "rotary" },
                        i.gear_ratio,
                        i.limits.0,
                        i.limits.1,
                        if i.is_linear() { "m" } else { "rad" }
                    )?;
                }
            }
        }
        PowercubeCommand::Status(a) => {
            let mut bus = open_bus(&a.bus)?;
            let mut rows = Vec::new();
            for id in targets(&mut bus, &a.bus)? {
                let mut m = open_module(&mut bus, id, &a.bus)?;
                let u = Units::of(&m, false);
                rows.push((id, m.status()?, u));
            }
            if a.json {
                let v: Vec<_> = rows
                    .iter()
                    .map(|(i, s, u)| status_json(*i, s, *u))
                    .collect();
                let v = serde_json::json!({
                    "schema": "fmc/powercube-status/v1",
                    "modules": v,
                });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                for (i, s, u) in rows {
                    writeln!(out, "{}", status_line(i, &s, u))?;
                }
            }
        }
        PowercubeCommand::Home(a) => {
            let wait = secs(a.wait, "--wait")?;
            let stop = stop_signal()?;
            let mut bus = open_bus(&a.bus)?;
            for id in targets(&mut bus, &a.bus)? {
                not_interrupted(&stop)?;
                let m = open_module(&mut bus, id, &a.bus)?;
                let u = Units::of(&m, false);
                let mut g = MotionGuard::new(m)?;
                match home_guarded(&mut g, wait, &stop)? {
                    Some(s) => {
                        g.finish()?;
                        writeln!(out, "{}", status_line(id, &s, u))?;
                    }
                    None => {
                        g.finish()?;
                        bail!(
                            "interrupted while homing {id}: halted (reset it before the next motion)"
                        );
                    }
                }
            }
        }
        PowercubeCommand::Move(a) => {
            motion_targets_named(&a.bus, "move")?;
            let k = scale(a.deg);
            let pos = wire(a.pos * k, "--pos")?;
            let vel = a.vel.map(|v| positive(v * k, "--vel")).transpose()?;
            let acc = a.acc.map(|v| positive(v * k, "--acc")).transpose()?;
            let step = a
                .step_ms
                .map(|ms| match u16::try_from(ms) {
                    Ok(t) if t >= 1 => Ok(Duration::from_millis(ms)),
                    _ => crate::usage!("--step-ms {ms}: expected 1 to 65535"),
                })
                .transpose()?;
            let stop = stop_signal()?;
            let mut bus = open_bus(&a.bus)?;
            for id in targets(&mut bus, &a.bus)? {
                not_interrupted(&stop)?;
                let m = open_module(&mut bus, id, &a.bus)?;
                // The target against this module's limits before anything moves.
                m.check_position(pos)?;
                let u = Units::of(&m, a.deg);
                let mut g = MotionGuard::new(m)?;
                if a.home && home_guarded(&mut g, HOME_WAIT, &stop)?.is_none() {
                    g.finish()?;
                    bail!("interrupted while homing {id}: stopped");
                }
                match step {
                    Some(t) => g.move_step(pos, t)?,
                    None => g.move_ramp(pos, vel, acc)?,
                };
                if a.no_wait {
                    let s = g.status()?;
                    g.release()?;
                    writeln!(out, "{}", status_line(id, &s, u))?;
                    continue;
                }
                let ended = g.supervise(Some(MOVE_WAIT), &stop, |m| {
                    Ok(PowerCube::<&mut AnyBus>::move_ended(
                        m.checked_status()?.state,
                    ))
                })?;
                match ended {
                    Supervised::Done => {
                        let s = g.status()?;
                        g.finish()?;
                        writeln!(out, "{}", status_line(id, &s, u))?;
                    }
                    Supervised::Elapsed => {
                        bail!("{id}: the move did not end within {MOVE_WAIT:?}; halted")
                    }
                    Supervised::Stopped(cause) => {
                        let s = g.status()?;
                        g.finish()?;
                        writeln!(out, "{}", status_line(id, &s, u))?;
                        bail!("interrupted by {cause} during the move: {id} stopped (velocity 0)");
                    }
                }
            }
        }
        PowercubeCommand::Vel(a) => {
            motion_targets_named(&a.bus, "vel")?;
            let v = wire(a.vel * scale(a.deg), "--vel")?;
            let run = run_of(a.duration, a.hold)?;
            stream(&a.bus, a.deg, a.home, run, out, "velocity", None, |g| {
                g.set_velocity(v)?;
                Ok(())
            })?;
        }
        PowercubeCommand::Cur(a) => {
            motion_targets_named(&a.bus, "cur")?;
            let amps = wire(a.amps, "--amps")?;
            let run = run_of(a.duration, a.hold)?;
            stream(&a.bus, false, a.home, run, out, "current", None, |g| {
                g.set_current(amps)?;
                Ok(())
            })?;
        }
        PowercubeCommand::Torque(a) => {
            motion_targets_named(&a.bus, "torque")?;
            let nm = wire(a.nm, "--nm")?;
            let run = run_of(a.duration, a.hold)?;
            let maps = torque_maps(&a.torque_map, a.bus.id)?;
            let mut sent = Vec::new();
            stream(
                &a.bus,
                false,
                a.home,
                run,
                out,
                "torque",
                Some(&maps),
                |g| {
                    let map = g.info().torque_map;
                    let amps = map.current_for(nm);
                    g.set_effort(nm)?;
                    sent.push((g.id(), amps, map));
                    Ok(())
                },
            )?;
            for (id, amps, map) in sent {
                writeln!(
                    out,
                    "{:>2}  torque {nm:+.4} N*m sent as {amps:+.4} A (dead band {:.4} A, slope \
                     {:.4} N*m/A{})",
                    id.get(),
                    map.dead_band,
                    map.torque_per_amp,
                    match maps.iter().find(|m| m.id == id) {
                        Some(m) => format!(", map {}", m.path.display()),
                        None => ", parameter 0x07".into(),
                    }
                )?;
            }
        }
        PowercubeCommand::Halt(a) => {
            let mut bus = open_bus(&a)?;
            for id in targets(&mut bus, &a)? {
                let mut m = open_module(&mut bus, id, &a)?;
                let u = Units::of(&m, false);
                m.halt_module()?;
                let s = m.status()?;
                writeln!(out, "{}", status_line(id, &s, u))?;
            }
        }
        PowercubeCommand::Reset(a) => {
            let mut bus = open_bus(&a)?;
            for id in targets(&mut bus, &a)? {
                let mut m = open_module(&mut bus, id, &a)?;
                let u = Units::of(&m, false);
                // No one refreshes the watchdog after this command: a module left armed
                // (a killed `vel`) would halt again 100 ms after the RESET.
                if m.watchdog_enabled() {
                    m.set_watchdog(false)?;
                }
                m.reset()?;
                let s = m.status()?;
                writeln!(out, "{}", status_line(id, &s, u))?;
            }
        }
        PowercubeCommand::Recover(a) => {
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
                let u = Units::of(&m, false);
                let r = m
                    .recover(opts)
                    .with_context(|| format!("{id} could not be recovered"))?;
                writeln!(out, "{}  (before)", status_line(id, &r.before, u))?;
                if r.watchdog_disarmed {
                    writeln!(out, "{:>2}  comm watchdog turned off", id.get())?;
                }
                if let Some(t) = r.moved_back_to {
                    writeln!(
                        out,
                        "{:>2}  moved back inside the soft limits to {t:+.5} {}",
                        id.get(),
                        u.text()
                    )?;
                }
                writeln!(out, "{}", status_line(id, &r.after, u))?;
                if !r.ready() {
                    writeln!(
                        out,
                        "{:>2}  reset, not homed: home it next (fmc powercube home --id {})",
                        id.get(),
                        id.get()
                    )?;
                }
            }
        }
    }
    Ok(())
}

/// Arguments of `fmc sim powercube`.
#[derive(Debug, Args)]
pub struct SimPowercubeArgs {
    /// Number of modules at addresses 1..N (the thesis's arm for the first six: PR 110,
    /// PR 110, PR 090, PR 090, PW 090 ×2; PR 090 beyond).
    #[arg(long, default_value_t = 6)]
    modules: usize,
    /// Bus bit rate: 125k, 250k, 500k or 1M.
    #[arg(long, default_value = "1M", value_parser = parse_rate)]
    bitrate: BitRate,
    /// Serve the bus over socketcand on this TCP address (port 0 picks one).
    #[arg(long, default_value = "127.0.0.1:29536")]
    serve: SocketAddr,
    /// Bus name clients `open`.
    #[arg(long, default_value = "can0")]
    bus_name: String,
    /// socketcand sessions served at once (more clients are refused with
    /// `< error too many sessions >`).
    #[arg(long, default_value_t = fmc_powercube::bus::DEFAULT_MAX_SESSIONS as u16, value_parser = clap::value_parser!(u16).range(1..=1024))]
    max_sessions: u16,
    /// Stop after this many seconds (0..=86400; default: until interrupted).
    #[arg(long)]
    duration: Option<f64>,
}

fn parse_rate(s: &str) -> Result<BitRate, String> {
    BitRate::parse(s).ok_or_else(|| format!("`{s}`: expected 125k, 250k, 500k or 1M"))
}

/// `fmc sim powercube`: a simulated arm on a paced virtual bus, served over socketcand.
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
    while end.is_none_or(|e| Instant::now() < e) {
        if !arm.is_running() {
            bail!("a simulated module stopped");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(())
}
