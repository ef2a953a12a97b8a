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
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use fmc_devices::WallClock;
use fmc_ident::{
    BarLoad, CurrentTorquePlan, CurrentTorqueReport, CurrentTorqueRig, InertiaCorrection,
    PlanRefused, PlanRequest, RigError, TimedObject, TrifilarPendulum, TrifilarReport,
    run_current_torque,
};
use fmc_powercube::bus::BusSpec;
use fmc_powercube::codec::{ModuleId, ParamId};
use fmc_powercube::link::install_ack_filter;
use fmc_powercube::procedure;
use fmc_powercube::{CurrentTorqueMap, CurrentTorqueMapFile};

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

/// The rig and the options that depend on the bus, checked before the bus is opened
/// (usage errors naming the flags).
fn checked_rig(a: &CurrentTorqueArgs) -> Result<CurrentTorqueRig> {
    let load = BarLoad::new(a.bar_length_m, a.bar_mass_kg, a.weight_kg)?;
    let is_sim = matches!(a.bus, BusSpec::Sim { .. });
    let noise = a.sim_angle_noise_deg;
    let rig = match CurrentTorqueRig::new(load, a.max_angle_deg, a.vertical_at, noise) {
        Err(RigError::MaxAngle(v)) => crate::usage!("--max-angle-deg {v}: expected 0 < angle < 90"),
        Err(RigError::VerticalAt(_)) => crate::usage!("--vertical-at must be finite"),
        _ if noise.is_some() && !is_sim => crate::usage!(
            "--sim-angle-noise-deg is for a simulated bus only (`--bus sim`), not {}",
            a.bus
        ),
        Err(RigError::AngleNoise(d)) => {
            crate::usage!("--sim-angle-noise-deg {d}: expected a standard deviation >= 0")
        }
        Ok(rig) => rig,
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
    Ok(rig)
}

fn current_torque(a: CurrentTorqueArgs, out: &mut dyn Write) -> Result<()> {
    let rig = checked_rig(&a)?;
    let id = ModuleId::new(a.id).map_err(|e| anyhow::anyhow!("--id: {e}"))?;
    let (mut bus, sim): (_, Option<crate::powercube::SimArm>) =
        crate::powercube::open_spec(&a.bus).context("opening the bus")?;
    install_ack_filter(&mut bus).context("setting CAN filters")?;
    let vb = bus.virtual_bus();
    let mut m = procedure::open_current_driven(&mut bus, id, Duration::from_millis(a.timeout_ms))
        .with_context(|| format!("opening {id}"))?;
    let ratio = m.get_param(ParamId::DefTorqueRatio).ok();
    let info = *m.info();
    let request = PlanRequest {
        module_max_current_a: info.max_current,
        static_current_a: a.static_current_a,
        slope_bound_nm_per_a: a.slope_bound_nm_per_a,
        simulated_torque_ratio: ratio.filter(|_| sim.is_some()).map(|v| v.as_f64()),
        max_current_a: a.max_current_a,
        steps: a.steps,
    };
    // A plan the rig cannot carry out (a static limit above MaxCur / 3, a plan above it,
    // a bar too light to hold it): exit status 2 before anything moves.
    let plan = match CurrentTorquePlan::for_module(&rig, &request) {
        Ok(p) => p,
        Err(PlanRefused::StaticLimit(e)) => crate::usage!("--static-current-a: {e}"),
        Err(PlanRefused::Unsafe(e)) => crate::usage!("{e}"),
        Err(PlanRefused::Setting(e)) => return Err(e.into()),
    };
    let ticker = Ticker::start(&format!("ident current-torque module {}", a.id));
    // On SIGINT / SIGTERM / SIGHUP the procedure's next read or command through the guard
    // fails and the module is halted; a simulated module is always homed first.
    let stop = fmc_rt::termination().context("installing the SIGINT / SIGTERM handlers")?;
    let home = a.home || sim.is_some();
    if home {
        ticker.stage("homing");
    }
    let points = procedure::guarded(m, home, &stop, |guard| {
        ticker.stage(&format!("{} current steps up and down", a.steps));
        // The simulated rig: the bar and weight hung on the module after homing, and the
        // angle read with the thesis's reading error if asked.
        #[cfg(feature = "sim")]
        if let Some(arm) = &sim {
            let noise = rig.angle_noise_rad;
            arm.hang_bar(id, rig.load.moment(), a.vertical_at, noise, a.sim_seed);
        }
        match vb {
            Some(vb) => run_current_torque(guard, &mut vb.pacer(), &plan),
            None => run_current_torque(guard, &mut WallClock::new(), &plan),
        }
    })?;
    let (serial, version) = (info.serial, info.version);
    let mut report =
        CurrentTorqueReport::new(a.id, serial, version, info.max_current, &plan, points)?;
    ticker.finish(&format!("{} points", report.points.len()));
    if let Some(path) = &a.out {
        let fit = &report.fit;
        let made_by = "fmc ident current-torque (thesis section 3.1.1.1)";
        let map = CurrentTorqueMap {
            dead_band: fit.dead_band_a,
            torque_per_amp: fit.slope_nm_per_a,
        };
        CurrentTorqueMapFile::new(map, Some(&info), Some(fit.r2), made_by).write_atomic(path)?;
    }
    report.sim_angle_noise_deg = a.sim_angle_noise_deg;
    report.map_file = a.out.as_ref().map(|p| p.display().to_string());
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
