//! `fmc sim ati-serial` and `fmc sim netft`: run the ATI simulators on their own so other
//! programs can connect.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use fmc_ati::sim::{ConstantWrench, NoiseModel};
use fmc_ati::{NetFtSimConfig, NetFtSimulator, SerialSimConfig, SerialSimulator};
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector6;

use crate::args::{LoadArgs, Numbers, number_list};

/// `fmc sim ...`
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// A simulated serial F/T controller on a pseudo-terminal; prints the path it serves.
    AtiSerial(SerialArgs),
    /// A simulated Net F/T box on UDP (RDT), with optional HTTP and READCALINFO servers.
    Netft(NetftArgs),
    // --- fmc-powercube (issue 6) ---
    /// A simulated PowerCube arm on a virtual CAN bus, served over socketcand; prints
    /// `socketcand ADDR BUS`.
    Powercube(crate::powercube::SimPowercubeArgs),
    /// A whole simulated cell served as hardware: PowerCube modules over socketcand and a
    /// Net F/T on UDP (with its HTTP side channel) sharing one contact world, wall-clock
    /// time; prints `socketcand ADDR BUS`, `rdt ADDR`, `http ADDR`.
    Cell(CellArgs),
}

/// Arguments of `fmc sim cell`.
#[derive(Debug, Args)]
pub struct CellArgs {
    /// The robot file (six PowerCube modules, ids 1..=6; default: `robots/powercube.toml`
    /// of the fixtures directory, found from any directory: see `fmc --help`).
    #[arg(long)]
    robot: Option<PathBuf>,
    /// `--tip LINK`, `--lock NAME=VALUE`: how the robot file is read.
    #[command(flatten)]
    load: LoadArgs,
    /// The contact environment (fixtures/environments/*.toml; default: free space).
    #[arg(long)]
    environment: Option<PathBuf>,
    /// The socketcand server's TCP address.
    #[arg(long, default_value = "127.0.0.1:29536")]
    can: SocketAddr,
    /// The bus name clients open.
    #[arg(long, default_value = "can0")]
    bus_name: String,
    /// The Net F/T's RDT address (UDP).
    #[arg(long, default_value = "127.0.0.1:49152")]
    netft: SocketAddr,
    /// The Net F/T's HTTP side channel (default: the RDT port + 1).
    #[arg(long)]
    http: Option<SocketAddr>,
    /// RDT stream rate, Hz (1..=7000).
    #[arg(long, default_value_t = 1000)]
    rate: u32,
    /// Sensor noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    duration: Option<f64>,
}

/// What both simulators take.
#[derive(Debug, Args)]
pub struct CommonArgs {
    /// The constant true wrench, `fx,fy,fz,tx,ty,tz` in N and N·m (sensor frame).
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    wrench: Option<Numbers>,
    /// Signal-to-noise ratio: each axis gets Gaussian noise of σ = rated capacity / SNR
    /// (the thesis's sensor: 75, 1.33 %). At least 3: below that the noise alone saturates
    /// the simulated sensor. `inf` (or `--no-noise`) for none.
    #[arg(
        long,
        default_value_t = 75.0,
        value_parser = snr_arg,
        conflicts_with = "no_noise",
        allow_negative_numbers = true
    )]
    snr: f64,
    /// No noise at all (instead of --snr).
    #[arg(long)]
    no_noise: bool,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    duration: Option<f64>,
}

/// Parses `--snr`: a number of at least [`NoiseModel::MIN_SNR`], or `inf` (no noise, as
/// `--no-noise`).
fn snr_arg(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v == f64::INFINITY {
        return Ok(v);
    }
    if !v.is_finite() {
        return Err(format!(
            "`{s}` is not finite (for a noise-free sensor give --no-noise)"
        ));
    }
    NoiseModel::check_snr(v).map_err(|e| e.to_string())?;
    Ok(v)
}

impl CommonArgs {
    /// The signal-to-noise ratio for the simulator (`∞` for `--no-noise`).
    fn snr(&self) -> f64 {
        if self.no_noise {
            f64::INFINITY
        } else {
            self.snr
        }
    }
}

/// Arguments of `fmc sim ati-serial`.
#[derive(Debug, Args)]
pub struct SerialArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// Baud rate to throttle the output to.
    #[arg(long, default_value_t = 38_400)]
    baud: u32,
}

/// Arguments of `fmc sim netft`.
#[derive(Debug, Args)]
pub struct NetftArgs {
    #[command(flatten)]
    common: CommonArgs,
    /// UDP address for RDT.
    #[arg(long, default_value = "127.0.0.1:49152")]
    bind: SocketAddr,
    /// RDT output rate, Hz (1..=7000).
    #[arg(long, default_value_t = 7000)]
    rate: u32,
    /// Records per datagram in buffered mode.
    #[arg(long, default_value_t = 40)]
    buffer: u32,
    /// Serve netftapi2.xml and comm.cgi on this TCP address.
    #[arg(long)]
    http: Option<SocketAddr>,
    /// Serve READCALINFO on this TCP address.
    #[arg(long)]
    calinfo: Option<SocketAddr>,
}

fn wrench(c: &CommonArgs) -> Result<Wrench> {
    match &c.wrench {
        None => Ok(Wrench::ZERO),
        Some(Numbers(v)) if v.len() == 6 => Ok(Wrench::from_vector(&Vector6::from_column_slice(v))),
        Some(Numbers(v)) => crate::usage!("--wrench needs 6 values, got {}", v.len()),
    }
}

fn serve(duration: Option<f64>, alive: impl Fn() -> bool) -> Result<()> {
    let end = match duration {
        Some(d) if d.is_finite() && d >= 0.0 => Some(Instant::now() + Duration::from_secs_f64(d)),
        Some(d) => crate::usage!("--duration {d} must be finite and >= 0"),
        None => None,
    };
    while end.is_none_or(|e| Instant::now() < e) {
        if !alive() {
            bail!("the simulator stopped");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(())
}

/// Runs an `fmc sim` command (until killed or `--duration`).
pub fn run(cmd: SimCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        // --- fmc-powercube (issue 6) ---
        SimCommand::Powercube(a) => crate::powercube::serve_sim(a, out),
        SimCommand::Cell(a) => {
            let world = fmc_cell::SimWorld::load(a.environment.as_deref(), a.seed)?;
            let robot = crate::fixtures::or_default(a.robot.as_deref(), "robots/powercube.toml")?;
            // Read here first, so that a tip or a lock the file does not take is a usage
            // error naming the flag, before anything is bound.
            let options = a.load.options()?;
            crate::args::load_robot(&robot, &options)?;
            let config = fmc_cell::ServeConfig {
                robot,
                world,
                can: a.can,
                bus_name: a.bus_name.clone(),
                netft: a.netft,
                http: a.http,
                rdt_rate_hz: a.rate,
            };
            let cell = fmc_cell::SimulatedCell::serve_with(&config, &options)?;
            writeln!(out, "socketcand {} {}", cell.can_addr(), a.bus_name)?;
            writeln!(out, "rdt {}", cell.netft_addr())?;
            if let Some(h) = cell.http_addr() {
                writeln!(out, "http {h}")?;
            }
            out.flush()?;
            serve(a.duration, || cell.is_running())
        }
        SimCommand::AtiSerial(a) => {
            let cfg = SerialSimConfig {
                snr: a.common.snr(),
                seed: a.common.seed,
                baud: a.baud,
                ..SerialSimConfig::thesis()
            };
            let sim = SerialSimulator::spawn(cfg, ConstantWrench(wrench(&a.common)?))?;
            writeln!(out, "{}", sim.path())?;
            out.flush()?;
            serve(a.common.duration, || sim.is_running())
        }
        SimCommand::Netft(a) => {
            let mut cfg = NetFtSimConfig::new(a.bind);
            cfg.rate_hz = a.rate;
            cfg.buffer_records = a.buffer;
            cfg.http_bind = a.http;
            cfg.calinfo_bind = a.calinfo;
            cfg.snr = a.common.snr();
            cfg.seed = a.common.seed;
            let sim = NetFtSimulator::spawn(cfg, ConstantWrench(wrench(&a.common)?))?;
            writeln!(out, "rdt {}", sim.addr())?;
            if let Some(h) = sim.http_addr() {
                writeln!(out, "http {h}")?;
            }
            if let Some(c) = sim.calinfo_addr() {
                writeln!(out, "calinfo {c}")?;
            }
            out.flush()?;
            serve(a.common.duration, || true)
        }
    }
}
