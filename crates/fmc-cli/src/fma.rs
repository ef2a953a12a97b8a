//! `fmc fma ...`: the force/motion actuator and the other multi-input actuator classes
//! (crate `fmc-fma`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use fmc_criteria::envelope::Region;
use fmc_fma::classes::ActuatorClass;
use fmc_fma::control::{ControlConfig, CriterionChoice, DesignModel, Gains, InternalMotion};
use fmc_fma::gear::StarCompound;
use fmc_fma::plant::{Fault, MotorStatus};
use fmc_fma::sim::{AsBuilt, ModelKind, Run, SimConfig};
use fmc_fma::task::{DeburringTask, NoiseEntry};
use serde_json::json;

use crate::args::{finite, finite_json, write_json};
use crate::output::{num, with_schema};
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
    let t = StarCompound::from_radii(a.r9, a.r10, a.r11, a.hypo)?;
    let c = t.closed_form();
    let tab = t.tabular();
    finite(
        "the gear-train ratios",
        &[c.g1, c.g2, c.rho, tab.g1, tab.g2, tab.rho, t.r12],
    )?;
    if a.json {
        return write_json(
            out,
            &with_schema(
                "fma-gear-train",
                json!({"g1": c.g1, "g2": c.g2, "rho": c.rho, "r12": t.r12, "tabular": {"g1": tab.g1, "g2": tab.g2, "rho": tab.rho}}),
            ),
        );
    }
    writeln!(
        out,
        "star-compound gear train: r9 {} r10 {} r11 {} r12 {} (= r9 + r10 + r11), hypocyclic {}:1",
        t.r9, t.r10, t.r11, t.r12, t.hypo_reduction
    )?;
    let row = t.table(1.0, 0.0);
    writeln!(
        out,
        "table 5-2, carrier locked, sun +1: planet {:.6}, ring {:.6}",
        row.carrier_locked.planet, row.carrier_locked.ring
    )?;
    writeln!(out, "g1 = {:.6}  (tabular {:.6}, eq. 5-7)", c.g1, tab.g1)?;
    writeln!(out, "g2 = {:.6}  (tabular {:.6}, eq. 5-8)", c.g2, tab.g2)?;
    writeln!(out, "rho = |g2/g1| = {:.4}  (eq. 5-12)", c.rho)?;
    Ok(())
}

fn parse_fault(s: &str) -> Result<Fault> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        crate::usage!("--fault expects MOTOR:KIND:TIME, e.g. 1:locked:5");
    }
    // Prime movers are counted from 1 on the command line, as in every output.
    let motor = match parts[0].parse::<usize>() {
        Ok(m) if m >= 1 => m - 1,
        _ => crate::usage!(
            "--fault motor `{}`: expected a prime mover counted from 1",
            parts[0]
        ),
    };
    let kind = match parts[1] {
        "locked" => MotorStatus::Locked,
        "open" => MotorStatus::OpenCircuit,
        "short" => MotorStatus::ShortCircuit,
        k => crate::usage!("fault kind `{k}` (expected locked, open or short)"),
    };
    let at = match parts[2].parse::<f64>() {
        Ok(t) if t.is_finite() => t,
        _ => crate::usage!("--fault time `{}`: expected a finite time, s", parts[2]),
    };
    Ok(Fault {
        motor,
        kind,
        at,
        detection_delay: 0.02,
    })
}

fn control_for(class: ActuatorClass, a: &SimulateArgs) -> Result<ControlConfig> {
    let mut c = class.default_control();
    if let Some(name) = &a.criterion {
        let choice = CriterionChoice::parse(name)?;
        c.weighting = choice.weighting;
        c.homogeneous = choice.homogeneous;
    }
    c.internal = match (a.internal, a.model) {
        (Some(InternalChoice::Free), _) | (None, ModelChoice::Reduced) => InternalMotion::Free,
        (Some(InternalChoice::Held), _) | (None, ModelChoice::Coupled) => {
            InternalMotion::Held { gain: 200.0 }
        }
    };
    if !(a.omega_n.is_finite() && a.omega_n >= 0.0) {
        crate::usage!("--omega-n must be finite and non-negative");
    }
    c.gains = if a.omega_n == 0.0 {
        Gains::none()
    } else {
        Gains::triple_pole(a.omega_n)?
    };
    c.disturbance_feedforward = a.disturbance_feedforward;
    c.saturate = a.saturate;
    Ok(c)
}

fn simulate(a: SimulateArgs, out: &mut dyn Write) -> Result<()> {
    let class = ActuatorClass::parse(&a.class)?;
    let act = class.build()?;
    let control = control_for(class, &a)?;
    let mut task = DeburringTask::thesis();
    task.noise = match a.noise {
        NoiseChoice::Plant => NoiseEntry::PlantAndSensor,
        NoiseChoice::Sensor => NoiseEntry::SensorOnly,
        NoiseChoice::None => NoiseEntry::None,
    };
    let cfg = SimConfig {
        dt: a.dt,
        duration: a.duration,
        seed: a.seed,
        record: a.csv.is_some() || a.plots.is_some(),
        fault: a.fault.as_deref().map(parse_fault).transpose()?,
    };
    let model = match a.model {
        ModelChoice::Reduced => ModelKind::Reduced,
        ModelChoice::Coupled => ModelKind::Coupled,
    };
    let run = act.simulate(
        model,
        &AsBuilt::thesis(),
        &DesignModel::thesis(),
        &control,
        &task,
        &cfg,
    )?;
    finite_json("summary", &serde_json::to_value(run.summary)?)?;
    finite_json("energy", &serde_json::to_value(run.ledger)?)?;
    finite("the energy residual", &[run.ledger.residual()])?;
    if let Some(path) = &a.csv {
        // A temporary file renamed into place: never a CSV cut off mid-line.
        fmc_math::files::write_atomic_with(path, |w| write_csv(&run, w))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = &a.plots {
        let label = model.name();
        fmc_repro::plot::task_figures(dir, &[(label, &run)])?;
    }
    if a.json {
        return write_json(
            out,
            &with_schema(
                "fma-simulate",
                json!({
                    "class": class.name(),
                    "model": model.name(),
                    "summary": summary_json(&run.summary),
                    "energy": ledger_json(&run.ledger),
                    "energy_residual_J": run.ledger.residual(),
                }),
            ),
        );
    }
    print_run(class, &run, out)
}

/// The CSV of a run, one row per step: [`Run::csv_header`]'s `name_unit` columns, prime
/// movers counted from 1, numbers as [`num`].
fn write_csv(run: &Run, out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(out, "{}", run.csv_header())?;
    let mut row = Vec::new();
    for s in &run.samples {
        run.csv_row(s, &mut row);
        let text: Vec<String> = row.iter().copied().map(num).collect();
        writeln!(out, "{}", text.join(","))?;
    }
    Ok(())
}

/// An error window of a run summary, units in the keys.
fn window_json(w: &fmc_fma::sim::Window) -> serde_json::Value {
    json!({
        "samples": w.samples,
        "pos_max_rad": w.pos_max,
        "pos_rms_rad": w.pos_rms,
        "vel_max_rad_per_s": w.vel_max,
        "vel_rms_rad_per_s": w.vel_rms,
    })
}

/// A run summary, units in the keys; prime-mover arrays hold `n_motors` entries.
fn summary_json(s: &fmc_fma::sim::Summary) -> serde_json::Value {
    let n = s.n_motors;
    json!({
        "n_motors": n,
        "all": window_json(&s.all),
        "small": window_json(&s.small),
        "large": window_json(&s.large),
        "after_fault": window_json(&s.after_fault),
        "tracking_performance_small": s.tracking_performance_small,
        "tracking_performance_large": s.tracking_performance_large,
        "position_performance_small": s.position_performance_small,
        "position_performance_large": s.position_performance_large,
        "degraded_time_s": s.degraded_time,
        "mean_speed_rad_per_s": &s.mean_speed[..n],
        "velocity_ratio": s.velocity_ratio,
        "mean_torque_Nm": &s.mean_torque[..n],
        "torque_ratio": s.torque_ratio,
        "mean_drive_torque_Nm": &s.mean_drive_torque[..n],
        "drive_torque_ratio": s.drive_torque_ratio,
        "peak_voltage_V": &s.peak_voltage[..n],
        "peak_current_A": &s.peak_current[..n],
        "rms_current_A": &s.rms_current[..n],
        "pvke": s.pvke,
        "pvke_time_mean": s.pvke_time_mean,
        "pvke_min": s.pvke_min,
        "pvke_max": s.pvke_max,
        "weight_switches": s.weight_switches,
        "final_q_rad": s.final_q,
        "final_error_rad": s.final_error,
        "final_voltage_V": &s.final_voltage[..n],
    })
}

/// The energy ledger of a run, J.
fn ledger_json(l: &fmc_fma::plant::EnergyLedger) -> serde_json::Value {
    json!({
        "electrical_in_J": l.electrical_in,
        "copper_J": l.copper,
        "motor_damping_J": l.motor_damping,
        "motor_friction_J": l.motor_friction,
        "conversion_defect_J": l.conversion_defect,
        "joint_friction_J": l.joint_friction,
        "burr_J": l.burr,
        "constraint_loss_J": l.constraint_loss,
        "kinetic_start_J": l.kinetic_start,
        "kinetic_end_J": l.kinetic_end,
        "potential_start_J": l.potential_start,
        "potential_end_J": l.potential_end,
    })
}

fn print_run(class: ActuatorClass, run: &Run, out: &mut dyn Write) -> Result<()> {
    let s = &run.summary;
    let n = run.n_motors;
    writeln!(
        out,
        "{} ({}), {} model",
        class.name(),
        class.description(),
        run.model.name()
    )?;
    writeln!(
        out,
        "  position error max {:.5} rad (small disturbance {:.5}, large {:.5}), rms {:.5}",
        s.all.pos_max, s.small.pos_max, s.large.pos_max, s.all.pos_rms
    )?;
    writeln!(
        out,
        "  tracking performance (1 - max|e_v|/w_peak): small {:.1} %, large {:.1} %",
        100.0 * s.tracking_performance_small,
        100.0 * s.tracking_performance_large
    )?;
    for i in 0..n {
        writeln!(
            out,
            "  prime mover {} ({}): mean |speed| {:.2} rad/s, mean |torque| {:.4} N·m, peak {:.1} V / {:.1} A",
            i + 1,
            run.labels[i],
            s.mean_speed[i],
            s.mean_torque[i],
            s.peak_voltage[i],
            s.peak_current[i]
        )?;
    }
    if n == 2 {
        writeln!(
            out,
            "  speed ratio {:.2}, torque ratio {:.2}, PVKE (share of prime mover 1) {:.1} %, {} weight switches",
            s.velocity_ratio,
            s.torque_ratio,
            100.0 * s.pvke,
            s.weight_switches
        )?;
    }
    let l = &run.ledger;
    writeln!(
        out,
        "  energy: in {:.2} J = copper {:.2} + damping {:.3} + joint friction {:.2} + burr {:.2} + dKE {:.4} + dPE {:.2} + other {:.3} (residual {:.2e})",
        l.electrical_in,
        l.copper,
        l.motor_damping + l.motor_friction,
        l.joint_friction,
        l.burr,
        l.kinetic_end - l.kinetic_start,
        l.potential_end - l.potential_start,
        l.conversion_defect + l.constraint_loss,
        l.residual()
    )?;
    if s.after_fault.samples > 0 {
        writeln!(
            out,
            "  after the fault: max |e| {:.5} rad, rms {:.5} rad",
            s.after_fault.pos_max, s.after_fault.pos_rms
        )?;
    }
    Ok(())
}

fn compare(a: CompareArgs, out: &mut dyn Write) -> Result<()> {
    let task = DeburringTask::thesis();
    let cfg = SimConfig {
        seed: a.seed,
        record: false,
        ..SimConfig::default()
    };
    let mut rows = Vec::new();
    for class in ActuatorClass::ALL {
        let act = class.build()?;
        let run = act.simulate(
            ModelKind::Coupled,
            &AsBuilt::thesis(),
            &DesignModel::thesis(),
            &class.default_control(),
            &task,
            &cfg,
        )?;
        finite_json(
            &format!("{} summary", class.name()),
            &serde_json::to_value(run.summary)?,
        )?;
        finite_json(
            &format!("{} energy", class.name()),
            &serde_json::to_value(run.ledger)?,
        )?;
        rows.push((class, run));
    }
    if a.json {
        let v: Vec<serde_json::Value> = rows
            .iter()
            .map(|(c, r)| {
                json!({
                    "class": c.name(),
                    "description": c.description(),
                    "summary": summary_json(&r.summary),
                    "energy_in_J": r.ledger.electrical_in,
                    "copper_J": r.ledger.copper,
                })
            })
            .collect();
        return write_json(out, &with_schema("fma-compare", json!({ "classes": v })));
    }
    writeln!(
        out,
        "{:<19} {:>10} {:>10} {:>9} {:>9} {:>10} {:>16} {:>16}",
        "class", "max|e| rad", "rms e rad", "perf.sm", "perf.lg", "energy J", "peak V", "peak A"
    )?;
    for (c, r) in &rows {
        let s = &r.summary;
        let n = r.n_motors;
        let join = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.1}"))
                .collect::<Vec<_>>()
                .join("/")
        };
        writeln!(
            out,
            "{:<19} {:>10.5} {:>10.5} {:>8.1}% {:>8.1}% {:>10.1} {:>16} {:>16}",
            c.name(),
            s.all.pos_max,
            s.all.pos_rms,
            100.0 * s.tracking_performance_small,
            100.0 * s.tracking_performance_large,
            r.ledger.electrical_in,
            join(&s.peak_voltage[..n]),
            join(&s.peak_current[..n])
        )?;
    }
    Ok(())
}

fn envelope(a: EnvelopeArgs, out: &mut dyn Write) -> Result<()> {
    let class = ActuatorClass::parse(&a.class)?;
    if a.nodes < 2 {
        crate::usage!("--nodes must be at least 2");
    }
    let act = class.build()?;
    let spec = act.envelope_spec(a.nodes, a.nodes)?;
    let nominal = class.default_control().weighting;
    let progress = Progress::new(
        &format!("envelope {} ({} points)", class.name(), a.nodes * a.nodes),
        a.nodes * a.nodes,
    );
    let started = std::time::Instant::now();
    let grid = act.envelope(&spec, &nominal, Some(&|n| progress.add(n)))?;
    progress.finish();
    let elapsed = started.elapsed().as_secs_f64();
    let areas = Region::ATTAINABLE.map(|r| grid.area(r));
    let speeds = Region::ATTAINABLE.map(|r| grid.max_speed(r).unwrap_or(0.0));
    let stall = Region::ATTAINABLE.map(|r| grid.max_torque_at_rest(r).unwrap_or(0.0));
    finite("the envelope areas", &areas)?;
    finite("the envelope speeds", &speeds)?;
    finite("the envelope stall torques", &stall)?;
    let mut coverage = None;
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        // The demanded operating points of the deburring task on this class (figure 5-13).
        let run = act.simulate(
            ModelKind::Coupled,
            &AsBuilt::thesis(),
            &DesignModel::thesis(),
            &class.default_control(),
            &DeburringTask::thesis(),
            &SimConfig::default(),
        )?;
        let points = fmc_fma::compare::operating_points(&run);
        coverage = Some(grid.coverage(&points)?);
        let path = dir.join(format!("envelope-{}.svg", class.name()));
        fmc_repro::plot::envelope_chart(
            &path,
            &format!("Torque–speed envelope, {}", class.name()),
            &grid,
            &points,
        )?;
    }
    if a.json {
        return write_json(
            out,
            &with_schema(
                "fma-envelope",
                json!({
                    "class": class.name(),
                    "nodes": a.nodes * a.nodes,
                    "elapsed_s": elapsed,
                    "speed_range_rad_per_s": [spec.speed.0, spec.speed.1],
                    "torque_range_Nm": [spec.torque.0, spec.torque.1],
                    "area_Nm_rad_per_s": {"C": areas[0], "E": areas[1], "R": areas[2]},
                    "max_speed_rad_per_s": {"C": speeds[0], "E": speeds[1], "R": speeds[2]},
                    "stall_torque_Nm": {"C": stall[0], "E": stall[1], "R": stall[2]},
                    "task_coverage": coverage.map(|(c, o)| json!({"C": c[0], "E": c[1], "R": c[2], "outside": o})),
                }),
            ),
        );
    }
    writeln!(
        out,
        "{} torque–speed envelope: {} points in {:.3} s (speed 0..{:.1} rad/s, torque ±{:.1} N·m)",
        class.name(),
        a.nodes * a.nodes,
        elapsed,
        spec.speed.1,
        spec.torque.1
    )?;
    for (k, name) in ["C (conservative)", "E (enhanced)", "R (reserve)"]
        .iter()
        .enumerate()
    {
        writeln!(
            out,
            "  {name:<17} area {:8.1} rad/s·N·m, max speed {:6.2} rad/s, stall torque {:6.1} N·m",
            areas[k], speeds[k], stall[k]
        )?;
    }
    if let Some((c, o)) = coverage {
        writeln!(
            out,
            "  deburring task operating points: {:.1} % in C, {:.1} % in E, {:.1} % in R, {:.1} % outside the grid",
            100.0 * c[0],
            100.0 * c[1],
            100.0 * c[2],
            100.0 * o
        )?;
    }
    Ok(())
}
