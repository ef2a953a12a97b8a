//! Chapter 5: the reproduction of section 5.4 and table 6-2 on the models of `fmc-fma` —
//! the runs, the comparisons, the written report (markdown) with a reading of every
//! difference from the thesis, and [`write_into`], which writes the report, its figures
//! (figures 5-7..5-11, 5-13, through [`crate::plot`]) and the runs' CSV into a folder.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use fmc_criteria::envelope::{EnvelopeGrid, OperatingPoint, Region};
use fmc_fma::FmaError;
use fmc_fma::classes::{ActuatorClass, AnyActuator};
use fmc_fma::compare::{Agreement, agreement, operating_points};
use fmc_fma::control::{ControlConfig, DesignModel, Gains, Weighting};
use fmc_fma::gear::{Coefficients, StarCompound};
use fmc_fma::params::{GRAVITY, Link, PrimeMover, Ratings};
use fmc_fma::plant::{Fault, MotorStatus};
use fmc_fma::sim::{AsBuilt, ModelKind, Run, SimConfig, Window};
use fmc_fma::task::{DeburringTask, NoiseEntry};
use serde::Serialize;

use crate::error::ReproError;
use crate::{Progress, plot, write_file};

/// What the thesis reports (section 5.4.4, 5.4.5, table 6-2), for the side-by-side table.
pub mod thesis {
    /// `g₁` (eq. 5-10).
    pub const G1: f64 = 0.007341;
    /// `g₂` (eq. 5-11).
    pub const G2: f64 = -0.10111;
    /// `ρ` (eq. 5-12).
    pub const RHO: f64 = 13.773;
    /// PVKE, motion share (section 5.4.4: "83% to 17% between the motion and force").
    pub const PVKE_MOTION: f64 = 0.83;
    /// Tracking performance, small disturbance.
    pub const TRACKING_SMALL: f64 = 0.95;
    /// Tracking performance, large disturbance.
    pub const TRACKING_LARGE: f64 = 0.84;
    /// Position error, small disturbance, rad.
    pub const POS_ERROR_SMALL: f64 = 0.005;
    /// Position error, large disturbance, rad.
    pub const POS_ERROR_LARGE: f64 = 0.025;
    /// Average velocity ratio motion/force.
    pub const VELOCITY_RATIO: f64 = 7.5;
    /// Average torque ratio force/motion ("at least 20").
    pub const TORQUE_RATIO: f64 = 20.0;
    /// Duration of the degraded tracking, s.
    pub const DEGRADED_TIME: f64 = 0.7;
}

/// Options of the reproduction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReproduceOptions {
    /// Noise seed.
    pub seed: u64,
    /// Envelope grid nodes `(speed, torque)` per class.
    pub envelope_nodes: (usize, usize),
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        ReproduceOptions {
            seed: 1,
            envelope_nodes: (300, 300),
        }
    }
}

/// One actuator class on the task.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassRow {
    /// The class.
    pub class: ActuatorClass,
    /// The run (not recorded).
    pub run: Run,
    /// Whether every voltage and current stayed within the supply and the peak current.
    pub within_ratings: bool,
    /// Envelope areas `[C, E, R]`, rad/s·N·m.
    pub areas: [f64; 3],
    /// Largest output speed in E, rad/s.
    pub max_speed_e: f64,
    /// Largest stall torque in R, N·m.
    pub stall_torque_r: f64,
}

/// One fault case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultRow {
    /// The class.
    pub class: ActuatorClass,
    /// The failed prime mover's label.
    pub motor: &'static str,
    /// What failed.
    pub kind: MotorStatus,
    /// Errors from 0.5 s after the fault to the end of the task.
    pub after: Window,
    /// Final output position, rad.
    pub final_q: f64,
    /// Whether tracking survived (position error below 0.05 rad after the fault).
    pub survived: bool,
}

/// Everything the report shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reproduction {
    /// Options used.
    pub options: ReproduceOptions,
    /// Gear coefficients, closed form.
    pub gear: Coefficients,
    /// Gear coefficients, tabular method.
    pub gear_tabular: Coefficients,
    /// The reduced model with eq. 5-28 (+ PID).
    pub reduced: Run,
    /// The coupled model, internal motion held.
    pub coupled_held: Run,
    /// The coupled model with eq. 5-28's voltages only (internal motion free).
    pub coupled_free: Run,
    /// Reduced vs coupled (held), the thesis's task.
    pub agreement_held: Agreement,
    /// Reduced vs coupled (free).
    pub agreement_free: Agreement,
    /// Reduced vs coupled (held) on the task without noise (the weight switches only at
    /// the high-burr zone).
    pub agreement_clean: Agreement,
    /// Reduced model with eq. 5-28 exactly as written (no feedback): its worst error.
    pub feedforward_only: Window,
    /// Reduced model with the noise in the sensor only.
    pub sensor_noise_only: Run,
    /// The classes on the same task (coupled model).
    pub classes: Vec<ClassRow>,
    /// Fault cases (coupled model, voltage-limited).
    pub faults: Vec<FaultRow>,
    /// The FMA's envelope.
    #[serde(skip)]
    pub envelope: EnvelopeGrid,
    /// The task's operating points (reduced run) by region `[C, E, R]` and outside.
    pub coverage: ([f64; 3], f64),
}

impl Reproduction {
    /// The task's output torque–speed operating points of the reduced run (figure 5-13).
    pub fn operating_points(&self) -> Vec<OperatingPoint> {
        operating_points(&self.reduced)
    }
}

fn within(run: &Run, movers: &[PrimeMover]) -> bool {
    (0..run.n_motors).all(|i| {
        run.summary.peak_voltage[i] <= movers[i].ratings.voltage + 1e-9
            && run.summary.peak_current[i] <= movers[i].ratings.peak_current + 1e-9
    })
}

fn movers_of(a: &AnyActuator) -> Vec<PrimeMover> {
    match a {
        AnyActuator::Series(m) => m.movers().to_vec(),
        AnyActuator::Parallel(m) => m.movers().to_vec(),
        AnyActuator::Single(m) => m.movers().to_vec(),
    }
}

/// Runs every experiment of the report. `progress` is told what is running.
///
/// # Errors
/// [`FmaError`] when a model, a controller or an envelope fails.
pub fn reproduce(
    opts: &ReproduceOptions,
    progress: Progress<'_>,
) -> Result<Reproduction, FmaError> {
    let say = |s: &str| {
        if let Some(p) = progress {
            p(s);
        }
        tracing::info!(step = s, "fma reproduction");
    };
    let train = StarCompound::thesis();
    let fma = ActuatorClass::Fva.build()?;
    let task = DeburringTask::thesis();
    let built = AsBuilt::thesis();
    let design = DesignModel::thesis();
    let cfg = SimConfig {
        seed: opts.seed,
        ..SimConfig::default()
    };
    say("reduced model");
    let reduced = fma.simulate(
        ModelKind::Reduced,
        &built,
        &design,
        &ControlConfig::thesis(),
        &task,
        &cfg,
    )?;
    say("coupled model, internal motion held");
    let coupled_held = fma.simulate(
        ModelKind::Coupled,
        &built,
        &design,
        &ControlConfig::thesis_held(),
        &task,
        &cfg,
    )?;
    say("coupled model, eq. 5-28 voltages only");
    let coupled_free = fma.simulate(
        ModelKind::Coupled,
        &built,
        &design,
        &ControlConfig::thesis(),
        &task,
        &cfg,
    )?;
    let agreement_held = agreement(&reduced, &coupled_held)?;
    let agreement_free = agreement(&reduced, &coupled_free)?;
    say("clean agreement check");
    let mut clean_task = task;
    clean_task.noise = NoiseEntry::None;
    let a = fma.simulate(
        ModelKind::Reduced,
        &built,
        &design,
        &ControlConfig::thesis(),
        &clean_task,
        &cfg,
    )?;
    let b = fma.simulate(
        ModelKind::Coupled,
        &built,
        &design,
        &ControlConfig::thesis_held(),
        &clean_task,
        &cfg,
    )?;
    let agreement_clean = agreement(&a, &b)?;
    say("eq. 5-28 without feedback");
    let mut ff = ControlConfig::thesis();
    ff.gains = Gains::none();
    let quiet = SimConfig {
        record: false,
        ..cfg
    };
    let feedforward_only = fma
        .simulate(ModelKind::Reduced, &built, &design, &ff, &task, &quiet)?
        .summary
        .all;
    let mut sensor_task = task;
    sensor_task.noise = NoiseEntry::SensorOnly;
    let sensor_noise_only = fma.simulate(
        ModelKind::Reduced,
        &built,
        &design,
        &ControlConfig::thesis(),
        &sensor_task,
        &quiet,
    )?;
    say("actuator classes");
    let mut classes = Vec::new();
    for class in ActuatorClass::ALL {
        let act = class.build()?;
        let run = act.simulate(
            ModelKind::Coupled,
            &built,
            &design,
            &class.default_control(),
            &task,
            &quiet,
        )?;
        let spec = act.envelope_spec(opts.envelope_nodes.0, opts.envelope_nodes.1)?;
        let grid = act.envelope(&spec, &class.default_control().weighting, None)?;
        let movers = movers_of(&act);
        classes.push(ClassRow {
            class,
            within_ratings: within(&run, &movers),
            areas: Region::ATTAINABLE.map(|r| grid.area(r)),
            max_speed_e: grid.max_speed(Region::Enhanced).unwrap_or(0.0),
            stall_torque_r: grid.max_torque_at_rest(Region::Reserve).unwrap_or(0.0),
            run,
        });
    }
    say("faults");
    let mut faults = Vec::new();
    for class in [ActuatorClass::Vva, ActuatorClass::Ffa, ActuatorClass::Fva] {
        let act = class.build()?;
        let labels = movers_of(&act);
        let mut ctl = class.default_control();
        ctl.saturate = true;
        for kind in [MotorStatus::Locked, MotorStatus::OpenCircuit] {
            for motor in 0..2 {
                if class != ActuatorClass::Fva && motor == 1 {
                    continue; // the two prime movers are equal
                }
                let fcfg = SimConfig {
                    fault: Some(Fault {
                        motor,
                        kind,
                        at: 5.0,
                        detection_delay: 0.02,
                    }),
                    ..quiet
                };
                let run = act.simulate(ModelKind::Coupled, &built, &design, &ctl, &task, &fcfg)?;
                faults.push(FaultRow {
                    class,
                    motor: labels[motor].label,
                    kind,
                    after: run.summary.after_fault,
                    final_q: run.summary.final_q,
                    survived: run.summary.after_fault.pos_max < 0.05,
                });
            }
        }
    }
    say("envelope");
    let spec = fma.envelope_spec(opts.envelope_nodes.0, opts.envelope_nodes.1)?;
    let envelope = fma.envelope(&spec, &Weighting::thesis(), None)?;
    let coverage = envelope.coverage(&operating_points(&reduced))?;
    Ok(Reproduction {
        options: *opts,
        gear: train.closed_form(),
        gear_tabular: train.tabular(),
        reduced,
        coupled_held,
        coupled_free,
        agreement_held,
        agreement_free,
        agreement_clean,
        feedforward_only,
        sensor_noise_only,
        classes,
        faults,
        envelope,
        coverage,
    })
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

impl Reproduction {
    /// The report as markdown. `figures` are file names inside `figure_dir` (a path
    /// relative to where the markdown is written).
    pub fn markdown(&self, figures: &[String], figure_dir: &str) -> String {
        let mut m = String::new();
        let r = &self.reduced.summary;
        let h = &self.coupled_held.summary;
        let f = &self.coupled_free.summary;
        let task = DeburringTask::thesis();
        let zones = task.planned_zone_times();
        let _ = writeln!(m, "# FMA reproduction (thesis chapter 5, table 6-2)\n");
        let _ = writeln!(
            m,
            "Generated by `fmc reproduce fma` (crate `fmc-fma`); every number below comes from that run \
             (noise seed {}, 1 kHz, RK4, 10 s). Models: the thesis's *reduced* model (eq. 5-23, internal \
             motion eliminated by `G⁺`), and the *coupled* model with both prime-mover shafts as states, \
             once with the controller holding the internal motion on the criterion (*held*) and once with \
             eq. 5-28's voltages alone (*free*). Plant: as-built link (table 5-3); controller: as-designed.\n",
            self.options.seed
        );
        let _ = writeln!(m, "## Gear train (eq. 5-10..5-12)\n");
        let _ = writeln!(
            m,
            "| | thesis | closed form (eq. 5-7, 5-8) | tabular (table 5-2) |"
        );
        let _ = writeln!(m, "| --- | --- | --- | --- |");
        let _ = writeln!(
            m,
            "| g1 | {} | {:.6} | {:.6} |",
            thesis::G1,
            self.gear.g1,
            self.gear_tabular.g1
        );
        let _ = writeln!(
            m,
            "| g2 | {} | {:.6} | {:.6} |",
            thesis::G2,
            self.gear.g2,
            self.gear_tabular.g2
        );
        let _ = writeln!(
            m,
            "| ρ | {} | {:.4} | {:.4} |\n",
            thesis::RHO,
            self.gear.rho,
            self.gear_tabular.rho
        );
        let _ = writeln!(
            m,
            "ρ is exactly 150/10.89 = {:.4}; the thesis's 13.773 is 0.10111/0.007341, the ratio of the \
             rounded coefficients. To four significant figures both are 13.77.\n",
            self.gear.rho
        );
        let _ = writeln!(m, "## Table 6-2 side by side\n");
        let _ = writeln!(
            m,
            "| | thesis | reduced | coupled, held | coupled, free (eq. 5-28 only) |"
        );
        let _ = writeln!(m, "| --- | --- | --- | --- | --- |");
        let _ = writeln!(
            m,
            "| kinematic scaling ρ | 13.773 | {:.3} | {:.3} | {:.3} |",
            self.gear.rho, self.gear.rho, self.gear.rho
        );
        let _ = writeln!(
            m,
            "| PVKE motion : force (energy-weighted) | 83 : 17 | {:.0} : {:.0} | {:.0} : {:.0} | {:.0} : {:.0} |",
            100.0 * r.pvke,
            100.0 * (1.0 - r.pvke),
            100.0 * h.pvke,
            100.0 * (1.0 - h.pvke),
            100.0 * f.pvke,
            100.0 * (1.0 - f.pvke)
        );
        let _ = writeln!(
            m,
            "| PVKE range over the run (motion share) | \"constant\" | {:.2}–{:.2} | {:.2}–{:.2} | {:.2}–{:.2} |",
            r.pvke_min, r.pvke_max, h.pvke_min, h.pvke_max, f.pvke_min, f.pvke_max
        );
        let _ = writeln!(
            m,
            "| criterion | weighted norm (eq. 5-16, 5-30, 5-31) | same | same | same W; internal motion not steered |"
        );
        let _ = writeln!(
            m,
            "| tracking performance, small disturbance (1 − max abs(ė)/ω_peak) | 95 % | {} | {} | {} |",
            pct(r.tracking_performance_small),
            pct(h.tracking_performance_small),
            pct(f.tracking_performance_small)
        );
        let _ = writeln!(
            m,
            "| tracking performance, large disturbance | 84 % | {} | {} | {} |",
            pct(r.tracking_performance_large),
            pct(h.tracking_performance_large),
            pct(f.tracking_performance_large)
        );
        let _ = writeln!(
            m,
            "| max position error, small / large, rad | 0.005 / 0.025 | {:.4} / {:.4} | {:.4} / {:.4} | {:.4} / {:.4} |",
            r.small.pos_max,
            r.large.pos_max,
            h.small.pos_max,
            h.large.pos_max,
            f.small.pos_max,
            f.large.pos_max
        );
        let _ = writeln!(
            m,
            "| position reading (1 − max abs(e)/0.1 rad), small / large | 95 % / 84 % | {} / {} | {} / {} | {} / {} |",
            pct(r.position_performance_small),
            pct(r.position_performance_large),
            pct(h.position_performance_small),
            pct(h.position_performance_large),
            pct(f.position_performance_small),
            pct(f.position_performance_large)
        );
        let _ = writeln!(
            m,
            "| mean speed ratio motion/force | ~7.5 | {:.2} | {:.2} | {:.2} |",
            r.velocity_ratio, h.velocity_ratio, f.velocity_ratio
        );
        let _ = writeln!(
            m,
            "| mean torque ratio force/motion (K_m i) | ≥ 20 | {:.2} | {:.2} | {:.2} |",
            r.torque_ratio, h.torque_ratio, f.torque_ratio
        );
        let _ = writeln!(
            m,
            "| mean torque ratio (K_m v / R_a, eq. 5-14's K_M v) | | {:.2} | {:.2} | {:.2} |",
            r.drive_torque_ratio, h.drive_torque_ratio, f.drive_torque_ratio
        );
        let _ = writeln!(
            m,
            "| time with velocity error > 5 % of peak, s | 0.7 (per burr) | {:.2} | {:.2} | {:.2} |",
            r.degraded_time, h.degraded_time, f.degraded_time
        );
        let _ = writeln!(
            m,
            "| peak voltage motion / force, V | (figure 5-9) | {:.1} / {:.1} | {:.1} / {:.1} | {:.1} / {:.1} |",
            r.peak_voltage[0],
            r.peak_voltage[1],
            h.peak_voltage[0],
            h.peak_voltage[1],
            f.peak_voltage[0],
            f.peak_voltage[1]
        );
        let _ = writeln!(
            m,
            "| final position, rad; final voltages, V | 4.71; non-zero | {:.3}; {:.1} / {:.1} | {:.3}; {:.1} / {:.1} | {:.3}; {:.1} / {:.1} |",
            r.final_q,
            r.final_voltage[0],
            r.final_voltage[1],
            h.final_q,
            h.final_voltage[0],
            h.final_voltage[1],
            f.final_q,
            f.final_voltage[0],
            f.final_voltage[1]
        );
        let _ = writeln!(
            m,
            "| weight switches (eq. 5-31) | | {} | {} | {} |\n",
            r.weight_switches, h.weight_switches, f.weight_switches
        );
        // Agreement.
        let ah = &self.agreement_held;
        let af = &self.agreement_free;
        let ac = &self.agreement_clean;
        let _ = writeln!(m, "## Reduced vs coupled\n");
        let _ = writeln!(
            m,
            "| comparison | max Δq, rad | max Δq̇, rad/s | RMS Δq̇_M / RMS q̇_M (motion, force) | same, 50 ms after switches left out | speed vector, settled | max Δv / max v |"
        );
        let _ = writeln!(m, "| --- | --- | --- | --- | --- | --- | --- |");
        for (name, a) in [
            ("no noise; coupled held", ac),
            ("thesis task; coupled held", ah),
            ("thesis task; coupled free", af),
        ] {
            let _ = writeln!(
                m,
                "| {name} | {:.2e} | {:.2e} | {} / {} | {} / {} | {} | {} / {} |",
                a.max_dq,
                a.max_dqd,
                pct(a.rel_rms_dqd_m[0]),
                pct(a.rel_rms_dqd_m[1]),
                pct(a.rel_rms_dqd_m_settled[0]),
                pct(a.rel_rms_dqd_m_settled[1]),
                pct(a.rel_rms_speed_settled),
                pct(a.rel_max_dv[0]),
                pct(a.rel_max_dv[1])
            );
        }
        let _ = writeln!(
            m,
            "\nWith the internal motion held the output trajectories agree to {:.1e} rad without noise and to \
             {:.1e} rad on the thesis's task; away from weight switches the prime-mover speed vectors agree to \
             {} and {} (RMS). The residue is the as-designed/as-built mismatch: the load error reaches the \
             rotors through M⁻¹g, which has a null-space component unless W ∝ J, and the internal PI loop \
             takes it out with a lag. The prime-mover speeds differ most right after the weight of eq. 5-31 \
             switches: the reduced model jumps to the new split instantly (the rotors' kinetic energy jumps \
             with it; the constraint's work nets {:.3} J over the run), the coupled model gets there through \
             its null-space loop in a few time constants (2/k_n = 10 ms). The noise makes the measured τ_ext \
             cross 4 N·m {} times, so these transients are everywhere in the low-burr zone.\n",
            ac.max_dq,
            ah.max_dq,
            pct(ac.rel_rms_speed_settled),
            pct(ah.rel_rms_speed_settled),
            self.reduced.ledger.constraint_loss,
            r.weight_switches
        );
        let _ = writeln!(
            m,
            "With eq. 5-28's voltages alone (all along Gᵀ) nothing steers the internal motion of the coupled \
             gear train: the prime movers settle where their damping puts them, the B_M-weighted split \
             (motion/force speed ratio g1 B_M2 / (g2 B_M1) ≈ {:.2} in magnitude), whatever W says. The speed \
             ratio drops to {:.2} and the PVKE to {:.0} %: the thesis's criterion is then not what the \
             hardware does. Output tracking hardly changes (max Δq {:.1e} rad) because the output sees the \
             same torque either way.\n",
            (self.gear.g1 * PrimeMover::force().effective_damping()
                / (self.gear.g2 * PrimeMover::motion().effective_damping()))
            .abs(),
            f.velocity_ratio,
            100.0 * f.pvke,
            af.max_dq
        );
        // Energy.
        let l = &self.coupled_held.ledger;
        let _ = writeln!(m, "## Energy balance, coupled model (held)\n");
        let _ = writeln!(m, "| term | J |");
        let _ = writeln!(m, "| --- | --- |");
        for (name, v) in [
            ("electrical energy in ∫Σ v i dt", l.electrical_in),
            ("copper losses ∫Σ R i² dt", l.copper),
            ("motor damping ∫Σ B ω² dt", l.motor_damping),
            ("motor friction", l.motor_friction),
            (
                "K_b ≠ K_m defect ∫Σ (K_b − K_m) i ω dt",
                l.conversion_defect,
            ),
            ("joint friction ∫F(q̇) q̇ dt (eq. 5-29)", l.joint_friction),
            ("burr work ∫τ_ext q̇ dt", l.burr),
            ("Δ kinetic energy", l.kinetic_end - l.kinetic_start),
            ("Δ potential energy", l.potential_end - l.potential_start),
            ("residual", l.residual()),
        ] {
            let _ = writeln!(m, "| {name} | {v:.4} |");
        }
        let _ = writeln!(
            m,
            "\nThe balance closes to {:.1e} of the gross flow (the energies are quadrature states of the same \
             RK4 integration). Holding the 13 kg link against gravity makes copper loss {:.0} % of the input. \
             Table 5-4's motion prime mover has K_b = 0.040 V·s/rad but K_m = 0.039 N·m/A, which no real \
             machine has (in SI they are one constant); the model then loses {:.2} J that no mechanism \
             dissipates, shown as its own term.\n",
            l.relative_residual().abs(),
            100.0 * l.copper / l.electrical_in,
            l.conversion_defect
        );
        // Classes.
        let _ = writeln!(m, "## Actuator classes on the same task (coupled model)\n");
        let _ = writeln!(
            m,
            "Ratings (not in the thesis, assumed for every prime mover): {} V supply, {} A continuous, {} A peak. \
             Envelope areas are over the first and fourth quadrants of the torque–speed plane (speed ≥ 0).\n",
            Ratings::assumed().voltage,
            Ratings::assumed().continuous_current,
            Ratings::assumed().peak_current
        );
        let _ = writeln!(
            m,
            "| class | arrangement | max \\|e\\|, rad | perf. small / large | energy in, J | peak V | peak A | within ratings | \\|C\\| | \\|E\\| | \\|R\\| | max speed in E, rad/s | stall torque in R, N·m |"
        );
        let _ = writeln!(
            m,
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for c in &self.classes {
            let s = &c.run.summary;
            let n = c.run.n_motors;
            let _ = writeln!(
                m,
                "| {} | {} | {:.4} | {} / {} | {:.0} | {} | {} | {} | {:.0} | {:.0} | {:.0} | {:.1} | {:.1} |",
                c.class.name(),
                c.class.description(),
                s.all.pos_max,
                pct(s.tracking_performance_small),
                pct(s.tracking_performance_large),
                c.run.ledger.electrical_in,
                s.peak_voltage[..n]
                    .iter()
                    .map(|v| format!("{v:.1}"))
                    .collect::<Vec<_>>()
                    .join(" / "),
                s.peak_current[..n]
                    .iter()
                    .map(|v| format!("{v:.1}"))
                    .collect::<Vec<_>>()
                    .join(" / "),
                if c.within_ratings { "yes" } else { "no" },
                c.areas[0],
                c.areas[1],
                c.areas[2],
                c.max_speed_e,
                c.stall_torque_r
            );
        }
        let _ = writeln!(
            m,
            "\nEvery class tracks the task about equally well: the outer loop is the same and the task asks \
             for little speed. What differs is what it costs and what is left: energy (copper loss of the \
             gravity load), peak current, and the envelope. Classes whose two inputs differ (FVA, FfA, VvA) \
             gain from the redundancy (|E| > |C|): a free split moves speed (series) or torque (parallel) to \
             the input with voltage headroom. Two equal inputs with the equal nominal split (FFA, VVA) gain \
             nothing (E = C): by symmetry the nominal split is already the best one. Energy shows the \
             duality of section 6.4.2: in series summing every input carries the whole output torque (scaled \
             by its g), so holding the link costs each prime mover its full copper loss and VVA draws about \
             twice what one velocity generator does; in parallel the inputs share the torque and FFA draws \
             about half of one force generator. The layered classes behave like their macro stage: the mini \
             or micro stage delivers 1/ρ² of the macro stage's power (its torque share in FfA, its speed share in VvA, under the nominal splits).\n"
        );
        // Faults.
        let _ = writeln!(
            m,
            "## Fault tolerance (coupled model, voltages limited to the supply, fault at 5 s, detected after 20 ms)\n"
        );
        let _ = writeln!(
            m,
            "| class | failed prime mover | failure | max \\|e\\| after, rad | RMS e after, rad | final q, rad | tracking survives |"
        );
        let _ = writeln!(m, "| --- | --- | --- | --- | --- | --- | --- |");
        for fr in &self.faults {
            let _ = writeln!(
                m,
                "| {} | {} | {:?} | {:.4} | {:.4} | {:.3} | {} |",
                fr.class.name(),
                fr.motor,
                fr.kind,
                fr.after.pos_max,
                fr.after.pos_rms,
                fr.final_q,
                if fr.survived { "yes" } else { "no" }
            );
        }
        let _ = writeln!(
            m,
            "\nThe duality of section 6.4.2 shows up as a duality of failure modes. In velocity summing every \
             input carries the output torque (τ_M = Gᵀτ), so an input that stops reacting torque (open circuit) \
             lets the load run away through it, while a locked input is harmless: the other input drives the \
             output at its own scale. In force summing every input turns with the output, so a locked input \
             jams the actuator, while an open one just stops contributing torque. A dual fault-tolerant \
             actuator therefore needs the matching fail-safe: brakes for series (VVA), clutches for parallel \
             (FFA). The FMA, being velocity summing, survives a locked prime mover of either kind.\n"
        );
        // Envelope.
        let (cov, outside) = self.coverage;
        let _ = writeln!(
            m,
            "## Performance envelope (eq. 5-32, figures 5-12, 5-13)\n"
        );
        let _ = writeln!(
            m,
            "The FMA's torque–speed envelope under the assumed ratings, classified exactly at every node of a \
             {}×{} grid: C = continuous current with the nominal split of W = diag(1, 164.5); E = continuous \
             current with any split; R = peak current with any split. Of the task's operating points (output \
             speed, output torque I q̈ + F + G + τ_ext of the reduced run: figure 5-13's data) {} lie in C, \
             {} in E and {} in R ({} outside the grid). The high holding torque near the end of the plan \
             (the link horizontal, {:.1} N·m of gravity) is what leaves C.\n",
            self.envelope.shape().0,
            self.envelope.shape().1,
            pct(cov[0]),
            pct(cov[1]),
            pct(cov[2]),
            pct(outside),
            Link::as_built().mass_moment() * GRAVITY
        );
        // Readings.
        let _ = writeln!(m, "## Readings of the thesis and differences\n");
        let readings = [
            String::from(
                "**Sign of τ_ext.** Eq. 5-13 adds τ_ext to the drive torque, eq. 5-23 subtracts it. fmc takes eq. 5-23: \
                 the burr torque B q̇ + η opposes the motion (section 5.4.2's \"bumping into a burr\").",
            ),
            String::from(
                "**K_M.** Eq. 5-14 writes the input as K_M v with K_M the torque constants; dimensionally it must be \
                 K_m/R_a (a voltage-to-torque gain). fmc uses K_m/R_a everywhere, including in eq. 5-28.",
            ),
            format!(
                "**Eq. 5-28 has no feedback.** Run exactly as written (feed-forward of the plan, as-designed model) the \
                 reduced model's error reaches {:.3} rad. fmc adds a PID outer loop (triple pole at −20 rad/s, chosen \
                 from the 1 kHz rate, not fitted) and, for the coupled model, the null-space loop above.",
                self.feedforward_only.pos_max
            ),
            format!(
                "**Tracking performance.** The thesis pairs 95 % with 0.005 rad and 84 % with 0.025 rad; no single \
                 linear map of position error gives both (0.005 rad → 95 % means a 0.1 rad scale, which would make \
                 0.025 rad 75 %). fmc reports the feed-rate reading 1 − max|ė|/ω_peak, and the position reading with \
                 the 0.1 rad scale beside it. Our errors are smaller than the thesis's (max {:.4} rad in the small and \
                 {:.4} rad in the large window) because the added PID has integral action; the percentages are \
                 therefore not comparable one to one.",
                r.small.pos_max, r.large.pos_max
            ),
            format!(
                "**Disturbance intervals.** A tracking plan meets the burr zones (eq. 5-26) at {:.2}–{:.2} s and \
                 {:.2}–{:.2} s; the thesis's 3.0–4.7 s and 6.0–8.1 s are later and longer, which its larger tracking \
                 lag would explain. The low burr gives 5 × 0.63 ≈ 3.1 N·m, below the 4 N·m threshold: only noise \
                 makes it switch W (hence {} switches).",
                zones[0].0, zones[0].1, zones[1].0, zones[1].1, r.weight_switches
            ),
            format!(
                "**Noise.** Eq. 5-27 puts η inside τ_ext, so it acts on the plant as well as on the sensor; the text \
                 calls it sensor noise. fmc defaults to the equation (both); with noise in the sensor only the reduced \
                 model's worst error is {:.4} rad (vs {:.4} rad) and W still switches {} times.",
                self.sensor_noise_only.summary.all.pos_max,
                r.all.pos_max,
                self.sensor_noise_only.summary.weight_switches
            ),
            format!(
                "**PVKE.** Table 6-2 labels 83:17 \"Force:Motion\", the text says motion:force; the weighting makes the \
                 motion prime mover the fast one, so fmc reads motion:force. The partition is not constant in fmc's \
                 runs: with w = 164.5 it is {:.0} % motion, with w = 16.45 about 8 %, and the switching of eq. 5-31 \
                 moves it between the two; the energy-weighted value over the run is {:.0} %. Table 6-2 also names the \
                 criterion \"minimizing weighted norm of kinetic energies\", but eq. 5-30 weights the velocities with \
                 W = diag(1, w), not the inertias (`--criterion kinetic-energy` runs W = diag(J)).",
                100.0 * r.pvke_max,
                100.0 * r.pvke
            ),
            format!(
                "**Torque ratio.** In a 2-DOF differential both prime movers carry the output torque through the gear \
                 statics, τ_M = Gᵀτ, so their torque ratio is |g2/g1| = ρ = {:.2} for any split and any weighting; \
                 rotor inertia and damping move it only to {:.2} (reduced) / {:.2} (coupled). The thesis's \"at least \
                 20\" cannot come from this model.",
                self.gear.rho, r.torque_ratio, h.torque_ratio
            ),
            format!(
                "**Velocity ratio.** The mean speed ratio {:.2} (reduced) / {:.2} (coupled, held) is close to the \
                 thesis's 7.5; it is not tuned — it follows from W = diag(1, 164.5) / diag(1, 16.45) and the share of \
                 time each is in force.",
                r.velocity_ratio, h.velocity_ratio
            ),
            String::from(
                "**Weights.** Eq. 5-31 says 16.45 is the rotor-inertia ratio I_M2/I_M1; table 5-4 gives 8.9e-5/5.4e-6 \
                 = 16.48. fmc uses the printed 16.45 and 164.5.",
            ),
            String::from(
                "**Damping units.** Table 5-4 gives the motor damping in N·m/RPM; converted (× 60/2π) it is 2.196e-6 and \
                 2.960e-4 N·m·s/rad, negligible beside the back-EMF damping K_b K_m/R_a (7.0e-4 and 5.8e-2).",
            ),
            format!(
                "**Gravity.** The thesis does not state the angle convention. fmc takes q = 0 hanging down, so the end \
                 of the plan (3π/2 ≈ 4.71 rad) is horizontal and needs {:.1} / {:.1} V to hold, as figure 5-9's \
                 non-zero final voltages require.",
                r.final_voltage[0], r.final_voltage[1]
            ),
            String::from(
                "**Parallel or series.** Section 5.1 and table 6-5 call the FMA's inputs parallel; its differential sums \
                 velocities (eq. 5-5 is eq. 6-3 with scales), which section 6.4.2 calls series. fmc models the gear \
                 train; it builds FfA in parallel although table 6-5 says serial (see `fmc_fma::classes`).",
            ),
            format!(
                "**Dynamic coupling.** Section 5.4.5 expects the coupling between the prime movers to be significant. \
                 Through the link the coupled mass matrix has the off-diagonal I g1 g2 = {:.2e} kg·m², larger than the \
                 motion rotor's own inertia (5.4e-6): the coupling is strong, but it acts along g (the output), so a \
                 controller that commands the output through G⁺ and holds the internal motion sees the reduced model's \
                 output dynamics; what the reduced model hides is the internal motion and its energy.",
                Link::as_built().inertia() * self.gear.g1 * self.gear.g2
            ),
        ];
        for t in readings {
            let _ = writeln!(m, "- {t}");
        }
        if !figures.is_empty() {
            let _ = writeln!(m, "\n## Figures\n");
            for f in figures {
                let _ = writeln!(m, "![{f}]({figure_dir}/{f})\n");
            }
        }
        m
    }
}

/// Where [`write_into`] put the copy of the report for the documentation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DocsCopy {
    /// No copy was asked for.
    NotAsked,
    /// Written to this file, its figures in a folder `fma/` beside it.
    Written(PathBuf),
    /// Not written: the folder it would go in does not exist.
    MissingFolder {
        /// The folder that does not exist.
        folder: PathBuf,
        /// The file that was not written.
        file: PathBuf,
    },
}

/// What [`write_into`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// A one-line summary: the gear coefficients, the reduced model's worst error, speed
    /// and torque ratios and PVKE, the coupled model's energy residual, where the report is.
    pub summary: String,
    /// The copy for the documentation.
    pub docs: DocsCopy,
}

/// Runs the reproduction ([`reproduce`] with `options`) and writes into `dir`
/// (made if missing) `report.md`, its figures ([`plot::reproduction_figures`]) and the
/// reduced and coupled runs as `reduced.csv` and `coupled.csv`. If `docs` is given, the
/// report is written there too, with its figures in a folder `fma/` beside it, when the
/// folder holding `docs` exists.
///
/// # Errors
/// [`ReproError::Fma`] when the reproduction fails; [`ReproError::Io`] or
/// [`ReproError::Plot`] when something cannot be written.
pub fn write_into(
    dir: &Path,
    options: &ReproduceOptions,
    docs: Option<&Path>,
    progress: Progress<'_>,
) -> Result<Written, ReproError> {
    crate::create_dir(dir)?;
    let r = reproduce(options, progress)?;
    let names = plot::reproduction_figures(dir, &r)?;
    write_file(&dir.join("report.md"), &r.markdown(&names, "."))?;
    for (file, run) in [
        ("reduced.csv", &r.reduced),
        ("coupled.csv", &r.coupled_held),
    ] {
        let path = dir.join(file);
        let mut csv = Vec::new();
        run.write_csv(&mut csv)
            .map_err(|e| crate::io_error("writing", &path, &e))?;
        let csv = String::from_utf8(csv).map_err(|e| {
            crate::io_error("writing", &path, &std::io::Error::other(e.to_string()))
        })?;
        crate::write_file(&path, &csv)?;
    }
    let docs = match docs {
        None => DocsCopy::NotAsked,
        Some(doc) => {
            let parent = doc
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            if parent.is_dir() {
                plot::reproduction_figures(&parent.join("fma"), &r)?;
                write_file(doc, &r.markdown(&names, "fma"))?;
                DocsCopy::Written(doc.to_path_buf())
            } else {
                DocsCopy::MissingFolder {
                    folder: parent.to_path_buf(),
                    file: doc.to_path_buf(),
                }
            }
        }
    };
    let s = &r.reduced.summary;
    let summary = format!(
        "fma: g1 {:.6} g2 {:.6} rho {:.3}; reduced model: max |e| {:.4} rad, speed ratio {:.2}, torque ratio {:.2}, PVKE {:.0}:{:.0}; coupled energy residual {:.1e}; report in {}",
        r.gear.g1,
        r.gear.g2,
        r.gear.rho,
        s.all.pos_max,
        s.velocity_ratio,
        s.torque_ratio,
        100.0 * s.pvke,
        100.0 * (1.0 - s.pvke),
        r.coupled_held.ledger.relative_residual(),
        dir.join("report.md").display()
    );
    Ok(Written { summary, docs })
}
