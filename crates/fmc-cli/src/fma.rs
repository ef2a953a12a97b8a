//! `fmc fma ...`: the force/motion actuator and the other multi-input actuator classes
//! (crate `fmc-fma`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use fmc_fma::classes::ActuatorClass;
use fmc_fma::control::{CriterionChoice, InternalMotion};
use fmc_fma::plant::Fault;
use fmc_fma::report::{
    Comparison, EnvelopeReport, GearReport, HELD_GAIN, RunSpec, task_operating_points,
};
use fmc_fma::sim::{ModelKind, SimConfig};
use fmc_fma::task::NoiseEntry;

use crate::args::finite;
use crate::output::{num, print_report};
use crate::progress::Progress;

/// Subcommands of `fmc fma`.
#[derive(Debug, Subcommand)]
pub enum FmaCommand {
    /// The 2-DOF star-compound gear train: g1, g2 and ρ (eq. 5-7, 5-8, 5-12) by the
    /// tabular method of table 5-2 and in closed form.
    GearTrain(GearArgs),
    /// Run the deburring task (eq. 5-24..5-27) on an actuator model.
    Simulate(SimulateArgs),
    /// Every actuator class (table 6-5 and the uni-domain baselines) on the same task.
    Compare(CompareArgs),
    /// The torque–speed performance envelope with its C ⊂ E ⊂ R regions (figure 5-12).
    Envelope(EnvelopeArgs),
}

/// Arguments of `fmc fma gear-train`.
#[derive(Debug, Args)]
pub struct GearArgs {
    /// Sun radius r9.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    r9: f64,
    /// Planet stage-1 radius r10.
    #[arg(long, default_value_t = 2.3, allow_negative_numbers = true)]
    r10: f64,
    /// Planet stage-2 radius r11 (the ring radius follows: r12 = r9 + r10 + r11).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    r11: f64,
    /// Reduction of the hypocyclic stage, N:1.
    #[arg(long, default_value_t = 150.0, allow_negative_numbers = true)]
    hypo: f64,
    /// Print `{"schema": "fmc/fma-gear-train/v1", "g1": .., "g2": .., "rho": ..}` (ratios,
    /// dimensionless; `r12` in the unit of the radii given).
    #[arg(long)]
    json: bool,
}

/// Actuator model of `fmc fma simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelChoice {
    /// The thesis's reduced model (eq. 5-23).
    Reduced,
    /// Both prime-mover shafts as states.
    Coupled,
}

/// Internal-motion handling of `fmc fma simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InternalChoice {
    /// Eq. 5-28's voltages only.
    Free,
    /// Null-space loop holding the criterion's split.
    Held,
}

/// Where the disturbance noise enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NoiseChoice {
    /// Plant and sensor (eq. 5-27 as written).
    Plant,
    /// Sensor reading only.
    Sensor,
    /// No noise.
    None,
}

/// Arguments of `fmc fma simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Actuator class (FVA, FFA, VVA, FfA, VvA, velocity-generator, force-generator).
    #[arg(long, default_value = "FVA")]
    class: String,
    /// Actuator model.
    #[arg(long, value_enum, default_value_t = ModelChoice::Reduced)]
    model: ModelChoice,
    /// Redundancy-resolution criterion: thesis, min-norm, kinetic-energy, power,
    /// partition, motion-range (default: the class's own; the FVA's is `thesis`).
    #[arg(long)]
    criterion: Option<String>,
    /// Internal motion (default: free for the reduced model, held for the coupled one).
    #[arg(long, value_enum)]
    internal: Option<InternalChoice>,
    /// Natural frequency of the PID outer loop (triple pole), rad/s; 0 = eq. 5-28 without
    /// feedback.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    omega_n: f64,
    /// Add the measured external torque to the computed torque.
    #[arg(long)]
    disturbance_feedforward: bool,
    /// Clamp the voltages to the supply.
    #[arg(long)]
    saturate: bool,
    /// Noise of eq. 5-27.
    #[arg(long, value_enum, default_value_t = NoiseChoice::Plant)]
    noise: NoiseChoice,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated time, s.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    duration: f64,
    /// Step and control period, s.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    dt: f64,
    /// Inject a fault: MOTOR:KIND:TIME, MOTOR the prime mover counted from 1, KIND one of
    /// locked, open, short, TIME in s (e.g. `1:locked:5`); detected after 20 ms.
    #[arg(long)]
    fault: Option<String>,
    /// Write one CSV row per step (`t_s,q_rad,qd_rad_per_s,...`; prime movers counted
    /// from 1: `v1_V`, `i1_A`, ...).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the figures (SVG) of section 5.4.4 into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Print the summary and the energy ledger as JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `fmc fma compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the table as JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `fmc fma envelope`.
#[derive(Debug, Args)]
pub struct EnvelopeArgs {
    /// Actuator class.
    #[arg(long, default_value = "FVA")]
    class: String,
    /// Grid nodes per axis (speed and torque).
    #[arg(long, default_value_t = 1000)]
    nodes: usize,
    /// Write the envelope figure (SVG), with the task's operating points, into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs an `fmc fma` subcommand.
pub fn run(cmd: FmaCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        FmaCommand::GearTrain(a) => gear(a, out),
        FmaCommand::Simulate(a) => simulate(a, out),
        FmaCommand::Compare(a) => compare(a, out),
        FmaCommand::Envelope(a) => envelope(a, out),
    }
}

fn gear(a: GearArgs, out: &mut dyn Write) -> Result<()> {
    let report = GearReport::from_radii(a.r9, a.r10, a.r11, a.hypo)?;
    finite("the gear-train ratios", &report.values())?;
    print_report(out, a.json, "fma-gear-train", &report)
}

/// The run `a` asks for: the class's controller with the flags' choices.
fn spec(class: ActuatorClass, a: &SimulateArgs) -> Result<RunSpec> {
    let mut spec = RunSpec::new(class);
    spec.criterion = a
        .criterion
        .as_deref()
        .map(CriterionChoice::parse)
        .transpose()?;
    if !(a.omega_n.is_finite() && a.omega_n >= 0.0) {
        crate::usage!("--omega-n must be finite and non-negative");
    }
    let fault = match a.fault.as_deref().map(str::parse::<Fault>).transpose() {
        Ok(f) => f,
        Err(e) => crate::usage!("--fault {e}"),
    };
    spec.model = match a.model {
        ModelChoice::Reduced => ModelKind::Reduced,
        ModelChoice::Coupled => ModelKind::Coupled,
    };
    spec.internal = a.internal.map(|i| match i {
        InternalChoice::Free => InternalMotion::Free,
        InternalChoice::Held => InternalMotion::Held { gain: HELD_GAIN },
    });
    spec.omega_n = a.omega_n;
    spec.disturbance_feedforward = a.disturbance_feedforward;
    spec.saturate = a.saturate;
    spec.noise = match a.noise {
        NoiseChoice::Plant => NoiseEntry::PlantAndSensor,
        NoiseChoice::Sensor => NoiseEntry::SensorOnly,
        NoiseChoice::None => NoiseEntry::None,
    };
    spec.sim = SimConfig {
        dt: a.dt,
        duration: a.duration,
        seed: a.seed,
        record: a.csv.is_some() || a.plots.is_some(),
        fault,
    };
    Ok(spec)
}

fn simulate(a: SimulateArgs, out: &mut dyn Write) -> Result<()> {
    let class = ActuatorClass::parse(&a.class)?;
    let report = spec(class, &a)?.run()?;
    let run = &report.run;
    finite("the energy residual", &[run.ledger.residual()])?;
    if let Some(path) = &a.csv {
        // A temporary file renamed into place: never a CSV cut off mid-line.
        fmc_math::files::write_atomic_with(path, |w| run.write_csv_with(w, num))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = &a.plots {
        fmc_repro::plot::task_figures(dir, &[(run.model.name(), run)])?;
    }
    print_report(out, a.json, "fma-simulate", &report)
}

fn compare(a: CompareArgs, out: &mut dyn Write) -> Result<()> {
    let table = Comparison::run(a.seed)?;
    print_report(out, a.json, "fma-compare", &table)
}

fn envelope(a: EnvelopeArgs, out: &mut dyn Write) -> Result<()> {
    let class = ActuatorClass::parse(&a.class)?;
    if a.nodes < 2 {
        crate::usage!("--nodes must be at least 2");
    }
    let points = a.nodes * a.nodes;
    let label = format!("envelope {} ({points} points)", class.name());
    let progress = Progress::new(&label, points);
    let (mut report, grid) = EnvelopeReport::sweep(class, a.nodes, Some(&|n| progress.add(n)))?;
    progress.finish();
    finite("the envelope areas", &report.area.as_array())?;
    finite("the envelope speeds", &report.max_speed.as_array())?;
    finite(
        "the envelope stall torques",
        &report.stall_torque.as_array(),
    )?;
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        // The demanded operating points of the deburring task on this class (figure 5-13).
        let points = task_operating_points(class)?;
        report.cover(&grid, &points)?;
        let path = dir.join(format!("envelope-{}.svg", class.name()));
        let title = format!("Torque–speed envelope, {}", class.name());
        fmc_repro::plot::envelope_chart(&path, &title, &grid, &points)?;
    }
    print_report(out, a.json, "fma-envelope", &report)
}
