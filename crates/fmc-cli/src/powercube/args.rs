//! The arguments of `fmc powercube …` and `fmc sim powercube`, and the checks of their
//! values (before the bus is opened).

use std::net::SocketAddr;
use std::time::Duration;

use anyhow::Result;
use clap::{Args, Subcommand};
use fmc_powercube::bus::{BitRate, BusSpec};
use fmc_powercube::session::values::ValueError;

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
    pub(super) bus: BusSpec,
    /// Module address 1..31 (default: every module found by a scan).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=31))]
    pub(super) id: Option<u8>,
    /// Without --id: the number of modules the scan must find (default: the scan must
    /// see a quiet bus to be sure it found every module).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=31))]
    pub(super) expect: Option<u8>,
    /// Reply time-out, ms (1..=60000; also each scan round's, at least 50).
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..=60_000))]
    pub(super) timeout_ms: u64,
    /// Act on every module a scan finds. On a real bus (`socketcan:`, `socketcand:`)
    /// `move`, `vel` and `cur` need `--id N` or `--all`: a motion command never reaches
    /// every module by default.
    #[arg(long, conflicts_with = "id")]
    pub(super) all: bool,
    /// Log every frame sent and received to this file in candump `-L` format (what
    /// `canplayer` and python-can read); whole lines, renamed into place at the end.
    #[arg(long, value_name = "FILE")]
    pub(super) log_can: Option<std::path::PathBuf>,
}

/// `fmc powercube status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Print JSON (`"schema": "fmc/powercube-scan/v1"` or `fmc/powercube-status/v1`, the
    /// modules under `modules`).
    #[arg(long)]
    pub(super) json: bool,
}

/// `fmc powercube home`.
#[derive(Debug, Args)]
pub struct HomeArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Give up after this many seconds (0..=86400; the module is then halted).
    #[arg(long, default_value_t = 30.0, allow_hyphen_values = true)]
    pub(super) wait: f64,
}

/// `fmc powercube move`.
#[derive(Debug, Args)]
pub struct MoveArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Target position (rad; degrees with --deg), inside the module's soft limits.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) pos: f64,
    /// Ramp velocity (rad/s, or deg/s with --deg).
    #[arg(long)]
    pub(super) vel: Option<f64>,
    /// Ramp acceleration (rad/s², or deg/s² with --deg).
    #[arg(long)]
    pub(super) acc: Option<f64>,
    /// Step mode: reach the target in this many ms (1..=65535) instead of a ramp.
    #[arg(long)]
    pub(super) step_ms: Option<u64>,
    /// Values in degrees, and the printed position and velocity too.
    #[arg(long)]
    pub(super) deg: bool,
    /// Home first (needed on a fresh `sim` bus).
    #[arg(long)]
    pub(super) home: bool,
    /// Do not wait for the end of the move: the module finishes the ramp on its own
    /// (the one motion that outlives the command: a ramp to a target checked against the
    /// soft limits; the watchdog is not left armed).
    #[arg(long)]
    pub(super) no_wait: bool,
}

/// `fmc powercube vel`.
#[derive(Debug, Args)]
pub struct VelArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Velocity (rad/s; deg/s with --deg).
    #[arg(long, allow_hyphen_values = true)]
    pub(super) vel: f64,
    /// Values in degrees, and the printed position and velocity too.
    #[arg(long)]
    pub(super) deg: bool,
    /// Run for this many seconds (0..=86400), then velocity 0. Without --duration or
    /// --hold: one status line at the velocity, then velocity 0.
    #[arg(long, conflicts_with = "hold", allow_hyphen_values = true)]
    pub(super) duration: Option<f64>,
    /// Run until SIGINT (Ctrl-C) or SIGTERM, then velocity 0.
    #[arg(long)]
    pub(super) hold: bool,
    /// Home first.
    #[arg(long)]
    pub(super) home: bool,
}

/// `fmc powercube cur`.
#[derive(Debug, Args)]
pub struct CurArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Motor current, A.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) amps: f64,
    /// Hold the current for this many seconds (0..=86400), then velocity 0 (the servo
    /// holds the joint). Without --duration or --hold: one status line, then stop.
    #[arg(long, conflicts_with = "hold", allow_hyphen_values = true)]
    pub(super) duration: Option<f64>,
    /// Hold the current until SIGINT (Ctrl-C) or SIGTERM, then stop.
    #[arg(long)]
    pub(super) hold: bool,
    /// Home first.
    #[arg(long)]
    pub(super) home: bool,
}

/// `fmc powercube torque`.
#[derive(Debug, Args)]
pub struct TorqueArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Output torque, N·m, sent as the current of the module's current–torque map
    /// (`sgn τ (i₀ + |τ| / k)`).
    #[arg(long, allow_hyphen_values = true)]
    pub(super) nm: f64,
    /// A current–torque map file (what `fmc ident current-torque --out` writes):
    /// `ID=FILE` for module ID, or `FILE` for the module the file records (or the one
    /// `--id` names); repeatable. On a real bus every module the command drives needs
    /// one; on `sim` a module without one takes parameter 0x07 with no dead band.
    #[arg(long = "torque-map", value_name = "[ID=]FILE")]
    pub(super) torque_map: Vec<String>,
    /// Hold the torque for this many seconds (0..=86400), then velocity 0 (the servo
    /// holds the joint). Without --duration or --hold: one status line, then stop.
    #[arg(long, conflicts_with = "hold", allow_hyphen_values = true)]
    pub(super) duration: Option<f64>,
    /// Hold the torque until SIGINT (Ctrl-C) or SIGTERM, then stop.
    #[arg(long)]
    pub(super) hold: bool,
    /// Home first.
    #[arg(long)]
    pub(super) home: bool,
}

/// `fmc powercube recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    #[command(flatten)]
    pub(super) bus: BusArgs,
    /// Ramp velocity of the move back inside the soft limits, rad/s (default: a tenth
    /// of MaxVel).
    #[arg(long)]
    pub(super) vel: Option<f64>,
    /// How far inside the nearest soft limit the move back ends, rad.
    #[arg(long, default_value_t = 0.02)]
    pub(super) inset: f64,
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

/// `r`, its error a usage error naming `flag`.
pub(super) fn value<T>(r: Result<T, ValueError>, flag: &str) -> Result<T> {
    r.map_err(|e| anyhow::Error::new(crate::output::Usage(format!("{flag} {e}"))))
}

impl BusArgs {
    /// The reply time-out of `--timeout-ms`.
    pub(super) fn reply_timeout(&self) -> Duration {
        Duration::from_millis(self.timeout_ms)
    }
}

/// Arguments of `fmc sim powercube`.
#[derive(Debug, Args)]
pub struct SimPowercubeArgs {
    /// Number of modules at addresses 1..N (the thesis's arm for the first six: PR 110,
    /// PR 110, PR 090, PR 090, PW 090 ×2; PR 090 beyond).
    #[arg(long, default_value_t = 6)]
    pub(super) modules: usize,
    /// Bus bit rate: 125k, 250k, 500k or 1M.
    #[arg(long, default_value = "1M", value_parser = parse_rate)]
    pub(super) bitrate: BitRate,
    /// Serve the bus over socketcand on this TCP address (port 0 picks one).
    #[arg(long, default_value = "127.0.0.1:29536")]
    pub(super) serve: SocketAddr,
    /// Bus name clients `open`.
    #[arg(long, default_value = "can0")]
    pub(super) bus_name: String,
    /// socketcand sessions served at once (more clients are refused with
    /// `< error too many sessions >`).
    #[arg(long, default_value_t = fmc_powercube::bus::DEFAULT_MAX_SESSIONS as u16, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub(super) max_sessions: u16,
    /// Stop after this many seconds (0..=86400; default: until interrupted).
    #[arg(long)]
    pub(super) duration: Option<f64>,
}

pub(super) fn parse_rate(s: &str) -> Result<BitRate, String> {
    BitRate::parse(s).ok_or_else(|| format!("`{s}`: expected 125k, 250k, 500k or 1M"))
}
