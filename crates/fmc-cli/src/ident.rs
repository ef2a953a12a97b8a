//! `fmc ident ...`: identification of the testbed (thesis section 3.1.1) through
//! `fmc-ident`: the PowerCube current–torque map, trifilar-pendulum inertias with the
//! knife-edge centre of mass, and the payload (`identify_tool`). `docs/identification.md`
//! is the manual.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use crate::args::{Numbers, number_list};
use crate::output::with_schema;
use crate::progress::Ticker;
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use fmc_devices::WallClock;
use fmc_ident::{
    BarLoad, CurrentTorquePlan, CurrentTorquePoint, CurrentTorqueReport, IdentError,
    InertiaCorrection, StaticLimits, TimedObject, TrifilarPendulum, TrifilarReport,
    fit_current_torque, run_current_torque,
};
use fmc_powercube::bus::BusSpec;
use fmc_powercube::codec::{ModuleId, ParamId};
use fmc_powercube::guard::MotionGuard;
use fmc_powercube::link::install_ack_filter;
use fmc_powercube::procedure::{self, Ended};
#[cfg(feature = "sim")]
use fmc_powercube::sim::Injection;
use fmc_powercube::{CurrentTorqueMap, CurrentTorqueMapFile, ModuleConfig, PowerCube};

/// `fmc ident ...`
#[derive(Debug, Subcommand)]
pub enum IdentCommand {
    /// The current–torque map of one PowerCube module (thesis 3.1.1.1): quasi-static
    /// current steps up and down against a bar and weight, a piecewise-linear fit.
    CurrentTorque(CurrentTorqueArgs),
    /// Inertia by trifilar pendulum (thesis 3.1.1.2, appendix B, D) and the knife-edge
    /// centre of mass.
    Trifilar(TrifilarArgs),
    /// A tool's mass, centre of mass and the F/T sensor offset (the same procedure as
    /// `fmc ft calibrate-tool`: fmc_devices::identify_tool).
    Payload(crate::ft::CalibrateArgs),
    /// The arm's dynamic parameters (base parameters by weighted least squares on the
    /// joint-torque regressor) from a recorded run or a simulated one; writes the
    /// identified robot file when the estimate is physically consistent.
    Dynamics(Box<crate::ident_dynamics::DynamicsIdentArgs>),
}

/// `fmc ident current-torque`.
#[derive(Debug, Args)]
pub struct CurrentTorqueArgs {
    /// `socketcan:can0`, `socketcand:HOST:PORT/can0`, or `sim[:N]` (simulated modules in
    /// simulated time, with the bar and weight below hung on the module).
    #[arg(long, value_parser = crate::powercube::parse_bus, default_value = "sim")]
    bus: BusSpec,
    /// Module address 1..31.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=31))]
    id: u8,
    /// Bar length, m (module axis to the weight).
    #[arg(long)]
    bar_length_m: f64,
    /// Bar mass, kg.
    #[arg(long)]
    bar_mass_kg: f64,
    /// Weight at the bar's end, kg.
    #[arg(long)]
    weight_kg: f64,
    /// Largest current, A (default: the static limit).
    #[arg(long)]
    max_current_a: Option<f64>,
    /// Static current limit, A (default and upper cap: a third of the module's MaxCur,
    /// thesis 3.1.1.1.3; a larger value is refused before anything moves).
    #[arg(long)]
    static_current_a: Option<f64>,
    /// Upper bound of the slope, N·m/A, for the check that the bar can hold the plan's
    /// torque: required on a real bus (the data sheet's torque constant × gear ratio
    /// with a margin); on a simulated bus the default is 1.25 × the module's parameter
    /// 0x07.
    #[arg(long)]
    slope_bound_nm_per_a: Option<f64>,
    /// Only with a `sim` bus: Gaussian noise of this standard deviation, degrees, added
    /// to every angle the procedure reads (seeded by --sim-seed), as the thesis's reading
    /// by eye; 0.5 gives an r² of the thesis's order.
    #[arg(long)]
    sim_angle_noise_deg: Option<f64>,
    /// Seed of the --sim-angle-noise-deg generator.
    #[arg(long, default_value_t = 1)]
    sim_seed: u64,
    /// Largest angle of the bar from vertical, degrees (below 90).
    #[arg(long, default_value_t = 70.0)]
    max_angle_deg: f64,
    /// Current steps from 0 to the largest current (and as many back).
    #[arg(long, default_value_t = 20)]
    steps: usize,
    /// Reported position at which the bar hangs straight down, rad.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    vertical_at: f64,
    /// Home the module first (always done on a simulated bus).
    #[arg(long)]
    home: bool,
    /// Write the fitted map here (TOML; temporary file, then rename).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Reply time-out, ms.
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(1..=60_000))]
    timeout_ms: u64,
    /// Print JSON (`"schema": "fmc/ident-current-torque/v1"`).
    #[arg(long)]
    json: bool,
}

/// `fmc ident trifilar`.
#[derive(Debug, Args)]
pub struct TrifilarArgs {
    /// Pendulum file (TOML; e.g. fixtures/ident/trifilar-appendix-b.toml).
    #[arg(long)]
    pendulum: PathBuf,
    /// Mass of the object on the plate, kg.
    #[arg(long)]
    mass_kg: Option<f64>,
    /// Its measured period, s.
    #[arg(long)]
    period_s: Option<f64>,
    /// Oscillations timed for that period.
    #[arg(long, default_value_t = 1)]
    cycles: u32,
    /// Period of the empty plate, s: replaces the file's plate inertia by the measured one
    /// (and its uncertainty by the period's, eq. 3-5).
    #[arg(long)]
    plate_period_s: Option<f64>,
    /// Oscillations timed for --plate-period-s.
    #[arg(long, default_value_t = 1, requires = "plate_period_s")]
    plate_cycles: u32,
    /// Calibration runs on standard shapes (TOML `[[run]]`s), for the appendix-D
    /// correction.
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Knife-edge balance point `x,y,z` (m), once per trial.
    #[arg(long = "knife-edge", value_parser = number_list, allow_hyphen_values = true)]
    knife_edge: Vec<Numbers>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Runs an `fmc ident` command.
pub fn run(cmd: IdentCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        IdentCommand::CurrentTorque(a) => current_torque(a, out),
        IdentCommand::Trifilar(a) => trifilar(a, out),
        IdentCommand::Payload(mut a) => {
            a.schema = "ident-payload";
            crate::ft::run(crate::ft::FtCommand::CalibrateTool(a), out)
        }
        IdentCommand::Dynamics(a) => crate::ident_dynamics::run(*a, out),
    }
}

fn current_torque(a: CurrentTorqueArgs, out: &mut dyn Write) -> Result<()> {
    let rig = checked_rig(&a)?;
    let load = rig.0;
    let id = ModuleId::new(a.id).map_err(|e| anyhow::anyhow!("--id: {e}"))?;
    let (mut bus, sim) = crate::powercube::open_spec(&a.bus).context("opening the bus")?;
    install_ack_filter(&mut bus).context("setting CAN filters")?;
    let vb = bus.virtual_bus();
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_millis(a.timeout_ms),
        // The procedure's efforts are currents: the unit map (effort = current, A).
        torque_map: Some(CurrentTorqueMap {
            dead_band: 0.0,
            torque_per_amp: 1.0,
        }),
        ..ModuleConfig::default()
    };
    let mut m = PowerCube::open(&mut bus, id, cfg).with_context(|| format!("opening {id}"))?;
    let (plan, info) = plan_for(&a, load, &mut m, sim.is_some())?;
    let ticker = Ticker::start(&format!("ident current-torque module {}", a.id));
    let points = sweep_guarded(&a, m, sim.as_ref(), vb, &plan, rig, &ticker)?;
    let fit = fit_current_torque(&points)?;
    ticker.finish(&format!("{} points", points.len()));
    if let Some(path) = &a.out {
        let map = CurrentTorqueMap {
            dead_band: fit.dead_band_a,
            torque_per_amp: fit.slope_nm_per_a,
        };
        let made_by = "fmc ident current-torque (thesis section 3.1.1.1)";
        CurrentTorqueMapFile::new(map, Some(&info), Some(fit.r2), made_by).write_atomic(path)?;
    }
    let report = CurrentTorqueReport {
        module: a.id,
        serial: info.serial,
        firmware: info.version,
        module_max_current_a: info.max_current,
        plan_max_current_a: plan.max_current_a(),
        static_current_a: plan.limits().static_current_a,
        moment_nm: load.moment(),
        sim_angle_noise_deg: a.sim_angle_noise_deg,
        points,
        fit,
        map_file: a.out.as_ref().map(|p| p.display().to_string()),
    };
    print(out, a.json.then_some("ident-current-torque"), &report)
}

/// `report` as indented JSON under `"schema": "fmc/<schema>/v1"`, or as its text.
fn print<T: serde::Serialize + std::fmt::Display>(
    out: &mut dyn Write,
    json_schema: Option<&str>,
    report: &T,
) -> Result<()> {
    match json_schema {
        Some(schema) => {
            let v = with_schema(schema, serde_json::to_value(report)?);
            writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        }
        None => write!(out, "{report}")?,
    }
    Ok(())
}

/// The bar and weight, the angle limits and the noise option, checked before the bus is
/// opened; gives the load and the angle noise, rad.
fn checked_rig(a: &CurrentTorqueArgs) -> Result<(BarLoad, f64)> {
    let load = BarLoad::new(a.bar_length_m, a.bar_mass_kg, a.weight_kg)?;
    if !(a.max_angle_deg.is_finite() && a.max_angle_deg > 0.0 && a.max_angle_deg < 90.0) {
        crate::usage!(
            "--max-angle-deg {}: expected 0 < angle < 90",
            a.max_angle_deg
        );
    }
    if !a.vertical_at.is_finite() {
        crate::usage!("--vertical-at must be finite");
    }
    let is_sim = matches!(a.bus, BusSpec::Sim { .. });
    let noise_rad = match a.sim_angle_noise_deg {
        Some(_) if !is_sim => crate::usage!(
            "--sim-angle-noise-deg is for a simulated bus only (`--bus sim`), not {}",
            a.bus
        ),
        Some(d) if !(d.is_finite() && d >= 0.0) => {
            crate::usage!("--sim-angle-noise-deg {d}: expected a standard deviation >= 0")
        }
        Some(d) => d.to_radians(),
        None => 0.0,
    };
    if !is_sim && a.slope_bound_nm_per_a.is_none() {
        crate::usage!(
            "on {} give --slope-bound-nm-per-a K (the data sheet's torque constant x gear \
             ratio, with a margin): without it nothing checks before the run that the bar \
             can hold the largest current's torque (parameter 0x07 is not a torque \
             constant on real modules)",
            a.bus
        );
    }
    Ok((load, noise_rad))
}

/// The plan of current steps for module `m`, its static limit checked before anything
/// moves; gives the plan and the module's identification.
fn plan_for(
    a: &CurrentTorqueArgs,
    load: BarLoad,
    m: &mut PowerCube<&mut fmc_powercube::bus::AnyBus>,
    is_sim: bool,
) -> Result<(CurrentTorquePlan, fmc_powercube::ModuleInfo)> {
    let name_slope = m.get_param(ParamId::DefTorqueRatio).ok();
    let info = *m.info();
    let slope_bound = match (a.slope_bound_nm_per_a, is_sim, name_slope) {
        (Some(k), _, _) => Some(k),
        (None, true, Some(v)) => Some(1.25 * v.as_f64()),
        _ => None,
    };
    // The static limit: a third of MaxCur at most (thesis 3.1.1.1.3), before anything
    // moves.
    let limits = match StaticLimits::for_module(
        info.max_current,
        a.static_current_a,
        slope_bound,
        a.max_angle_deg.to_radians(),
    ) {
        Ok(l) => l,
        Err(e) => crate::usage!("--static-current-a: {e}"),
    };
    // A plan the rig cannot carry out (above the static limit, a bar too light to hold
    // it) is a value the command cannot accept: exit status 2, before anything moves.
    let max_current = a.max_current_a.unwrap_or(limits.static_current_a);
    let mut plan = match CurrentTorquePlan::new(load, limits, max_current, a.steps) {
        Ok(p) => p,
        Err(e @ (IdentError::ExceedsStaticLimit { .. } | IdentError::LoadTooLight { .. })) => {
            crate::usage!("{e}")
        }
        Err(e) => return Err(e.into()),
    };
    plan.vertical_at = a.vertical_at;
    Ok((plan, info))
}

/// The sweep of [`run_current_torque`] on the module inside a motion guard (homed first
/// on a simulated bus or with `--home`), stopped on SIGINT / SIGTERM / SIGHUP: the
/// procedure's next read or command through the guard fails and the module is halted.
#[cfg_attr(not(feature = "sim"), allow(unused_variables))]
fn sweep_guarded(
    a: &CurrentTorqueArgs,
    m: PowerCube<&mut fmc_powercube::bus::AnyBus>,
    sim: Option<&crate::powercube::SimArm>,
    vb: Option<fmc_powercube::bus::VirtualBus>,
    plan: &CurrentTorquePlan,
    (load, noise_rad): (BarLoad, f64),
    ticker: &Ticker,
) -> Result<Vec<CurrentTorquePoint>> {
    let id = m.id();
    let stop = fmc_rt::termination().context("installing the SIGINT / SIGTERM handlers")?;
    let mut guard = MotionGuard::new(m)
        .context("arming the watchdog")?
        .stop_on(stop.clone());
    if a.home || sim.is_some() {
        ticker.stage("homing");
        let wait = procedure::HOME_WAIT;
        if let Ended::Stopped(cause) = procedure::home(&mut guard, wait, &stop).context("homing")? {
            guard.finish().context("stopping the module")?;
            bail!(
                "interrupted by {cause} while homing module {}: stopped",
                a.id
            );
        }
    }
    ticker.stage(&format!("{} current steps up and down", a.steps));
    #[cfg(feature = "sim")]
    if let Some(arm) = sim {
        // The simulated rig: the bar and weight hung on the module after homing, and the
        // angle read with the thesis's reading error if asked.
        let moment = load.moment();
        let vertical_at = a.vertical_at;
        arm.inject(
            id,
            Injection::GravityLoad {
                moment,
                vertical_at,
            },
        );
        let seed = a.sim_seed;
        arm.inject(
            id,
            Injection::AngleNoise {
                sigma_rad: noise_rad,
                seed,
            },
        );
    }
    let points = match vb {
        Some(vb) => run_current_torque(&mut guard, &mut vb.pacer(), plan)?,
        None => run_current_torque(&mut guard, &mut WallClock::new(), plan)?,
    };
    guard.finish().context("stopping the module")?;
    Ok(points)
}

fn trifilar(a: TrifilarArgs, out: &mut dyn Write) -> Result<()> {
    let mut p = TrifilarPendulum::load(&a.pendulum)?;
    if let Some(t0) = a.plate_period_s {
        if !(t0.is_finite() && t0 > 0.0) {
            crate::usage!("--plate-period-s {t0}: expected a positive period");
        }
        p = p.with_plate_period(t0, a.plate_cycles)?;
    }
    let runs = match &a.calibration {
        Some(path) => Some(InertiaCorrection::load_runs(path)?),
        None => None,
    };
    let object = match (a.mass_kg, a.period_s) {
        (Some(mass_kg), Some(period_s)) => Some(TimedObject {
            mass_kg,
            period_s,
            cycles: a.cycles,
        }),
        (None, None) => None,
        _ => crate::usage!("--mass-kg and --period-s go together"),
    };
    let mut trials = Vec::new();
    for k in &a.knife_edge {
        match k.0[..] {
            [x, y, z] => trials.push([x, y, z]),
            _ => crate::usage!("--knife-edge takes x,y,z"),
        }
    }
    let report = TrifilarReport::evaluate(p, runs.as_deref(), object, &trials)?;
    print(out, a.json.then_some("ident-trifilar"), &report)
}
