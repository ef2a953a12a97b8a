//! `fmc powercube scan|status|home|move|vel|cur|halt|reset --bus …` (PowerCube modules over
//! SocketCAN, socketcand or an in-process simulated bus) and `fmc sim powercube` (a
//! simulated arm served over socketcand).

use std::io::Write;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use fmc_powercube::bus::{AnyBus, BitRate, BusSpec, ClockMode, SocketcandServer, VirtualBus};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::link::{M5Link, SCAN_TIMEOUT, install_ack_filter};
use fmc_powercube::sim::{SimArm, SimError};
use fmc_powercube::{ModuleConfig, ModuleStatus, PowerCube};

/// Parses a `--bus` value: `socketcan:IFACE`, `socketcand:HOST:PORT/BUS`, `virtual`, or
/// `sim[:N]` (N simulated modules, 1..=31).
pub fn parse_bus(s: &str) -> Result<BusSpec, String> {
    let spec: BusSpec = s.parse().map_err(|e| format!("{e}"))?;
    if let BusSpec::Sim { devices: Some(n) } = spec
        && n > 31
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
    #[arg(long)]
    id: Option<u8>,
    /// Reply time-out, ms.
    #[arg(long, default_value_t = 500)]
    timeout_ms: u64,
}

/// `fmc powercube status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// `fmc powercube home`.
#[derive(Debug, Args)]
pub struct HomeArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 30.0)]
    wait: f64,
}

/// `fmc powercube move`.
#[derive(Debug, Args)]
pub struct MoveArgs {
    #[command(flatten)]
    bus: BusArgs,
    /// Target position (rad; degrees with --deg).
    #[arg(long, allow_hyphen_values = true)]
    pos: f64,
    /// Ramp velocity (rad/s, or deg/s with --deg).
    #[arg(long)]
    vel: Option<f64>,
    /// Ramp acceleration (rad/s², or deg/s² with --deg).
    #[arg(long)]
    acc: Option<f64>,
    /// Step mode: reach the target in this many ms instead of a ramp.
    #[arg(long)]
    step_ms: Option<u64>,
    /// Values in degrees.
    #[arg(long)]
    deg: bool,
    /// Home first (needed on a fresh `sim` bus).
    #[arg(long)]
    home: bool,
    /// Do not wait for the end of the move.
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
    /// Values in degrees.
    #[arg(long)]
    deg: bool,
    /// Run for this many seconds, then command zero velocity (default: leave it running).
    #[arg(long)]
    duration: Option<f64>,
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
    /// Hold for this many seconds, then command zero current (default: leave it).
    #[arg(long)]
    duration: Option<f64>,
    /// Home first.
    #[arg(long)]
    home: bool,
}

/// `fmc powercube …`
#[derive(Debug, Subcommand)]
pub enum PowercubeCommand {
    /// List the modules on the bus (addresses 1..31): version, serial, type.
    Scan(StatusArgs),
    /// Position, velocity, current and state word of each module.
    Status(StatusArgs),
    /// Home and wait until homed.
    Home(HomeArgs),
    /// Ramp (or step) to a position and wait.
    Move(MoveArgs),
    /// Velocity mode.
    Vel(VelArgs),
    /// Current mode.
    Cur(CurArgs),
    /// Emergency stop (the module refuses motion until reset).
    Halt(BusArgs),
    /// Clear errors and the halt state.
    Reset(BusArgs),
}

/// A bus opened from `--bus`, with the simulated arm a `sim[:N]` spec starts (held so its
/// modules keep answering while the bus is used).
pub struct OpenBus {
    bus: AnyBus,
    _sim: Option<SimArm>,
}

/// Opens the bus of a `--bus` spec (the library's `fmc_powercube::sim::open_bus`) and
/// installs the filter that passes module replies only.
pub fn open_bus(spec: &BusSpec) -> Result<OpenBus> {
    let (mut bus, sim) = fmc_powercube::sim::open_bus(spec).map_err(|e| match e {
        // Names the interface or server already.
        SimError::Open(e) => anyhow::Error::new(e),
        e => anyhow::Error::new(e).context("starting the simulated modules"),
    })?;
    install_ack_filter(&mut bus).context("setting CAN filters")?;
    Ok(OpenBus { bus, _sim: sim })
}

fn targets(bus: &mut OpenBus, args: &BusArgs) -> Result<Vec<(ModuleId, u16)>> {
    let mut link = M5Link::new(&mut bus.bus);
    let timeout = Duration::from_millis(args.timeout_ms).max(SCAN_TIMEOUT);
    if let Some(id) = args.id {
        let id = ModuleId::new(id).map_err(|e| anyhow::anyhow!("--id: {e}"))?;
        return Ok(vec![(id, 0)]);
    }
    let found = link.scan(timeout).context("scanning the bus")?;
    if found.is_empty() {
        bail!("no PowerCube module answers on the bus");
    }
    Ok(found)
}

fn open_module<'a>(
    bus: &'a mut OpenBus,
    id: ModuleId,
    args: &BusArgs,
) -> Result<PowerCube<&'a mut AnyBus>> {
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_millis(args.timeout_ms),
        ..ModuleConfig::default()
    };
    PowerCube::open(&mut bus.bus, id, cfg).with_context(|| format!("opening {id}"))
}

fn status_line(id: ModuleId, s: &ModuleStatus) -> String {
    format!(
        "{:>2}  pos {:+.5} rad  vel {:+.5} rad/s  cur {:+.3} A  state 0x{:08x} {}",
        id.get(),
        s.position,
        s.velocity,
        s.current,
        s.state.0,
        s.state
    )
}

fn status_json(id: ModuleId, s: &ModuleStatus) -> serde_json::Value {
    let flags: Vec<&str> = fmc_powercube::CubeState::NAMED
        .iter()
        .filter(|(_, f)| s.state.contains(*f))
        .map(|(n, _)| *n)
        .collect();
    serde_json::json!({
        "id": id.get(),
        "position": s.position,
        "velocity": s.velocity,
        "current": s.current,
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

fn secs(s: f64, what: &str) -> Result<Duration> {
    if s.is_finite() && s >= 0.0 {
        Ok(Duration::from_secs_f64(s))
    } else {
        bail!("{what} {s} must be finite and >= 0")
    }
}

/// Runs a `fmc powercube` command.
pub fn run(cmd: PowercubeCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        PowercubeCommand::Scan(a) => {
            let mut bus = open_bus(&a.bus.bus)?;
            let found = targets(&mut bus, &a.bus)?;
            let mut rows = Vec::new();
            for (id, _) in found {
                let m = open_module(&mut bus, id, &a.bus)?;
                rows.push(*m.info());
            }
            if a.json {
                let v: Vec<_> = rows
                    .iter()
                    .map(|i| {
                        serde_json::json!({
                            "id": i.id.get(), "version": format!("{:04x}", i.version),
                            "serial": i.serial, "gear_ratio": i.gear_ratio,
                            "linear": i.is_linear(), "min_position": i.limits.0,
                            "max_position": i.limits.1, "max_velocity": i.max_velocity,
                            "max_current": i.max_current,
                        })
                    })
                    .collect();
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                for i in rows {
                    writeln!(
                        out,
                        "{:>2}  version {:04x}  serial {:>8}  {}  gear {:.0}  limits [{:+.3}, {:+.3}] rad",
                        i.id.get(),
                        i.version,
                        i.serial,
                        if i.is_linear() { "linear" } else { "rotary" },
                        i.gear_ratio,
                        i.limits.0,
                        i.limits.1
                    )?;
                }
            }
        }
        PowercubeCommand::Status(a) => {
            let mut bus = open_bus(&a.bus.bus)?;
            let mut rows = Vec::new();
            for (id, _) in targets(&mut bus, &a.bus)? {
                let mut m = open_module(&mut bus, id, &a.bus)?;
                rows.push((id, m.status()?));
            }
            if a.json {
                let v: Vec<_> = rows.iter().map(|(i, s)| status_json(*i, s)).collect();
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                for (i, s) in rows {
                    writeln!(out, "{}", status_line(i, &s))?;
                }
            }
        }
        PowercubeCommand::Home(a) => {
            let mut bus = open_bus(&a.bus.bus)?;
            let wait = secs(a.wait, "--wait")?;
            for (id, _) in targets(&mut bus, &a.bus)? {
                let mut m = open_module(&mut bus, id, &a.bus)?;
                let s = m.home_and_wait(wait)?;
                writeln!(out, "{}", status_line(id, &s))?;
            }
        }
        PowercubeCommand::Move(a) => {
            let k = scale(a.deg);
            if !a.pos.is_finite() {
                bail!("--pos must be finite");
            }
            let mut bus = open_bus(&a.bus.bus)?;
            for (id, _) in targets(&mut bus, &a.bus)? {
                let mut m = open_module(&mut bus, id, &a.bus)?;
                if a.home {
                    m.home_and_wait(Duration::from_secs(60))?;
                }
                match a.step_ms {
                    Some(ms) => m.move_step(a.pos * k, Duration::from_millis(ms))?,
                    None => m.move_ramp(a.pos * k, a.vel.map(|v| v * k), a.acc.map(|v| v * k))?,
                };
                let s = if a.no_wait {
                    m.status()?
                } else {
                    m.wait_motion(Duration::from_secs(120))?
                };
                writeln!(out, "{}", status_line(id, &s))?;
            }
        }
        PowercubeCommand::Vel(a) => {
            let mut bus = open_bus(&a.bus.bus)?;
            for (id, _) in targets(&mut bus, &a.bus)? {
                let mut m = open_module(&mut bus, id, &a.bus)?;
                if a.home {
                    m.home_and_wait(Duration::from_secs(60))?;
                }
                m.set_velocity(a.vel * scale(a.deg))?;
                if let Some(d) = a.duration {
                    m.link_mut().sleep(secs(d, "--duration")?)?;
                    let s = m.status()?;
                    writeln!(out, "{}", status_line(id, &s))?;
                    m.set_velocity(0.0)?;
                } else {
                    let s = m.status()?;
                    writeln!(out, "{}", status_line(id, &s))?;
                }
            }
        }
        PowercubeCommand::Cur(a) => {
            let mut bus = open_bus(&a.bus.bus)?;
            for (id, _) in targets(&mut bus, &a.bus)? {
                let mut m = open_module(&mut bus, id, &a.bus)?;
                if a.home {
                    m.home_and_wait(Duration::from_secs(60))?;
                }
                m.set_current(a.amps)?;
                if let Some(d) = a.duration {
                    m.link_mut().sleep(secs(d, "--duration")?)?;
                    let s = m.status()?;
                    writeln!(out, "{}", status_line(id, &s))?;
                    m.set_current(0.0)?;
                } else {
                    let s = m.status()?;
                    writeln!(out, "{}", status_line(id, &s))?;
                }
            }
        }
        PowercubeCommand::Halt(a) => {
            let mut bus = open_bus(&a.bus)?;
            for (id, _) in targets(&mut bus, &a)? {
                let mut m = open_module(&mut bus, id, &a)?;
                m.halt_module()?;
                let s = m.status()?;
                writeln!(out, "{}", status_line(id, &s))?;
            }
        }
        PowercubeCommand::Reset(a) => {
            let mut bus = open_bus(&a.bus)?;
            for (id, _) in targets(&mut bus, &a)? {
                let mut m = open_module(&mut bus, id, &a)?;
                m.reset()?;
                let s = m.status()?;
                writeln!(out, "{}", status_line(id, &s))?;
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
    /// Stop after this many seconds (default: until interrupted).
    #[arg(long)]
    duration: Option<f64>,
}

fn parse_rate(s: &str) -> Result<BitRate, String> {
    BitRate::parse(s).ok_or_else(|| format!("`{s}`: expected 125k, 250k, 500k or 1M"))
}

/// `fmc sim powercube`: a simulated arm on a paced virtual bus, served over socketcand.
pub fn serve_sim(a: SimPowercubeArgs, out: &mut dyn Write) -> Result<()> {
    if !(1..=31).contains(&a.modules) {
        bail!("--modules {} must be 1..=31", a.modules);
    }
    let end = match a.duration {
        Some(d) => Some(Instant::now() + secs(d, "--duration")?),
        None => None,
    };
    let bus = VirtualBus::new(a.bitrate, ClockMode::Paced);
    let arm = SimArm::first_n(&bus, a.modules).context("starting the simulated modules")?;
    let server = SocketcandServer::spawn(a.serve, bus.clone(), &a.bus_name)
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
