//! `fmc ident dynamics`: the arm's dynamic parameters (base parameters by weighted least
//! squares on the joint-torque regressor), on the simulated rigid-body arm whose true
//! parameters are the robot file's (`--simulate`, optionally with true joint friction
//! `--sim-friction`) or on a recorded run (`--data RUN.csv`). The procedure is
//! `fmc_ident::identify_dynamics`; this command parses its options, prints its report and
//! writes its files. `docs/identification.md` ("Arm dynamic parameters") is the manual.

use std::io::Write;
use std::path::PathBuf;
use std::str::FromStr;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use fmc_ident::{
    CompletionOptions, CompletionOutcome, DynamicsIdentOptions, DynamicsIdentReport,
    ExcitationDesign, FileProvenance, FilterOptions, FourierTrajectory, FrictionTerms, Recording,
    RunReport, RunSource, SensorNoise, SimulatedFriction, SimulationOptions, Validation,
    base_parameter_unit, friction_path, identify_dynamics,
};
use fmc_model::{Loaded, RobotModel};
use serde_json::{Value, json};

use crate::args::{RobotArgs, write_json};
use crate::progress::Ticker;

/// The friction columns of the regressor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrictionChoice {
    /// Rigid body only.
    None,
    /// Coulomb `Fc` and viscous `Fv` on every joint.
    CoulombViscous,
    /// The thesis's eq. 5-29 form: Coulomb, viscous and the exponential drop at the
    /// known rate `--friction-rate`.
    Eq529,
}

/// `fmc ident dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsIdentArgs {
    /// The robot: its geometry and (as the prior of the regrouped parameters, and as the
    /// truth of `--simulate`) its inertial parameters.
    #[command(flatten)]
    robot: RobotArgs,
    /// Fit a recorded run: CSV `t,q1..qN,tau1..tauN` (s, rad, N·m; constant rate).
    #[arg(long, value_name = "RUN.csv", conflicts_with = "simulate")]
    data: Option<PathBuf>,
    /// Identify the simulated rigid-body arm whose true parameters are the robot file's
    /// (the default without --data).
    #[arg(long)]
    simulate: bool,
    /// Write the identified robot file here (TOML robot format), only when the estimate
    /// is (or could be made) physically consistent; with friction columns, the identified
    /// friction goes to IDENTIFIED.friction.toml beside it.
    #[arg(long, value_name = "IDENTIFIED.toml")]
    out: PathBuf,
    /// --simulate: the simulated arm's true friction on every joint,
    /// `coulomb=N·m,viscous=N·m·s/rad[,drop=N·m]` (the drop at --friction-rate; the smooth
    /// sign's speed is --friction-v-eps). Default: frictionless joints.
    #[arg(long, value_name = "coulomb=X,viscous=Y[,drop=Z]", value_parser = SimulatedFriction::from_str, conflicts_with = "data")]
    sim_friction: Option<SimulatedFriction>,
    /// Largest number of projection rounds when the closest full parameters are not
    /// physical.
    #[arg(long, default_value_t = 20_000)]
    max_projection_rounds: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Seed of the base-parameter states, the excitation search and the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// --simulate: standard deviation of the torque sensor noise, N·m. With 0 (and
    /// --noise-rad 0, its default then) the data are exact samples of the excitation.
    #[arg(long, default_value_t = 0.02)]
    noise_nm: f64,
    /// --simulate: standard deviation of the position sensor noise, rad (default 1e-5,
    /// or 0 with --noise-nm 0).
    #[arg(long)]
    noise_rad: Option<f64>,
    /// Excitation search: random starts.
    #[arg(long, default_value_t = 4)]
    starts: usize,
    /// Excitation search: evolution-strategy iterations after the starts.
    #[arg(long, default_value_t = 40)]
    iterations: usize,
    /// Excitation search: regressor samples per period for the condition number.
    #[arg(long, default_value_t = 40)]
    samples: usize,
    /// Excitation: harmonics per joint.
    #[arg(long, default_value_t = 5)]
    harmonics: usize,
    /// Excitation: fundamental frequency, Hz (the period is its inverse).
    #[arg(long, default_value_t = 0.1)]
    base_frequency_hz: f64,
    /// Excitation: margin kept from each joint limit, rad.
    #[arg(long, default_value_t = 0.1)]
    margin_rad: f64,
    /// Excitation: largest joint speed, rad/s (or the model's max_velocity if lower).
    #[arg(long, default_value_t = 1.5)]
    max_velocity_rad_s: f64,
    /// Excitation: largest joint acceleration, rad/s².
    #[arg(long, default_value_t = 4.0)]
    max_acceleration_rad_s2: f64,
    /// Friction columns of the regressor.
    #[arg(long, value_enum, default_value_t = FrictionChoice::None)]
    friction: FrictionChoice,
    /// Rate `c` of the eq. 5-29 drop, s/rad (--friction eq529).
    #[arg(long, default_value_t = 2.0)]
    friction_rate: f64,
    /// Regularisation speed of the smooth sign in the friction columns, rad/s.
    #[arg(long, default_value_t = 0.05)]
    friction_v_eps: f64,
    /// Recorded or simulated run: low-pass cut-off of the positions (before they are
    /// differentiated), Hz.
    #[arg(long, default_value_t = 5.0)]
    cutoff_hz: f64,
    /// Recorded or simulated run: low-pass cut-off of the torques, Hz (higher than
    /// --cutoff-hz so the Coulomb steps at speed reversals stay where the friction
    /// columns put them; both filters are zero-phase).
    #[arg(long, default_value_t = 30.0)]
    torque_cutoff_hz: f64,
    /// Recorded or simulated run: seconds dropped at each end after filtering.
    #[arg(long, default_value_t = 0.5)]
    trim_s: f64,
    /// Recorded or simulated run: keep every N-th sample.
    #[arg(long, default_value_t = 20)]
    decimate: usize,
    /// --data: fraction of the run (its end) held out of the fit for validation.
    #[arg(long, default_value_t = 0.25)]
    hold_out: f64,
}

fn positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        crate::usage!("{name} {v}: expected a positive number");
    }
    Ok(())
}

/// The options of the procedure from the arguments (usage errors before anything loads).
fn options(a: &DynamicsIdentArgs) -> Result<(DynamicsIdentOptions, SimulationOptions)> {
    positive("--base-frequency-hz", a.base_frequency_hz)?;
    positive("--max-velocity-rad-s", a.max_velocity_rad_s)?;
    positive("--max-acceleration-rad-s2", a.max_acceleration_rad_s2)?;
    positive("--cutoff-hz", a.cutoff_hz)?;
    positive("--torque-cutoff-hz", a.torque_cutoff_hz)?;
    positive("--friction-v-eps", a.friction_v_eps)?;
    if !(a.noise_nm.is_finite() && a.noise_nm >= 0.0) {
        crate::usage!("--noise-nm {}: expected a non-negative number", a.noise_nm);
    }
    let noise_rad = a
        .noise_rad
        .unwrap_or(if a.noise_nm == 0.0 { 0.0 } else { 1e-5 });
    if !(noise_rad.is_finite() && noise_rad >= 0.0) {
        crate::usage!("--noise-rad {noise_rad}: expected a non-negative number");
    }
    if !(a.hold_out > 0.0 && a.hold_out < 0.9) {
        crate::usage!("--hold-out {}: expected 0 < fraction < 0.9", a.hold_out);
    }
    if a.harmonics == 0 || a.samples == 0 {
        crate::usage!("--harmonics and --samples must be positive");
    }
    let terms = match a.friction {
        FrictionChoice::None => FrictionTerms::none(),
        FrictionChoice::CoulombViscous => FrictionTerms::coulomb_viscous(),
        FrictionChoice::Eq529 => {
            positive("--friction-rate", a.friction_rate)?;
            FrictionTerms::exponential_drop(a.friction_rate)
        }
    };
    if a.max_projection_rounds == 0 {
        crate::usage!("--max-projection-rounds must be positive");
    }
    let options = DynamicsIdentOptions {
        terms: FrictionTerms {
            regularisation: a.friction_v_eps,
            ..terms
        },
        seed: a.seed,
        filter: FilterOptions {
            cutoff_hz: a.cutoff_hz,
            torque_cutoff_hz: a.torque_cutoff_hz,
            trim_s: a.trim_s,
            decimate: a.decimate,
        },
        completion: CompletionOptions {
            max_iterations: a.max_projection_rounds,
            ..CompletionOptions::default()
        },
    };
    let simulation = SimulationOptions {
        excitation: ExcitationDesign {
            base_frequency_hz: a.base_frequency_hz,
            harmonics: a.harmonics,
            samples: a.samples,
            starts: a.starts,
            iterations: a.iterations,
            margin_rad: a.margin_rad,
            max_velocity_rad_s: a.max_velocity_rad_s,
            max_acceleration_rad_s2: a.max_acceleration_rad_s2,
        },
        noise: SensorNoise {
            position: noise_rad,
            torque: a.noise_nm,
        },
        friction: a.sim_friction,
        friction_rate_s_per_rad: a.friction_rate,
    };
    Ok((options, simulation))
}

/// Runs `fmc ident dynamics`.
pub fn run(a: DynamicsIdentArgs, out: &mut dyn Write) -> Result<()> {
    let (options, simulation) = options(&a)?;
    let loaded = a.robot.load_with_report()?;
    let source = match &a.data {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            RunSource::Recorded {
                recording: Recording::from_csv(&text, loaded.model.dof())
                    .with_context(|| format!("reading {}", path.display()))?,
                hold_out: a.hold_out,
                name: path.display().to_string(),
            }
        }
        None => {
            if let Some(f) = &a.sim_friction {
                f.friction(a.friction_rate, a.friction_v_eps)
                    .context("--sim-friction")?;
            }
            RunSource::Simulate(simulation)
        }
    };
    let ticker = Ticker::start("ident dynamics");
    let report = identify_dynamics(&loaded.model, &source, &options, &ticker.say())?;
    ticker.finish(&format!("{} samples", report.estimate.samples));

    // The robot file (and the friction file), only when the estimate is a physical one.
    let (prior, data) = (a.robot.file.display().to_string(), a.data.as_ref());
    let data = data.map(|p| p.display().to_string());
    let provenance = FileProvenance {
        producer: "`fmc ident dynamics`",
        prior: &prior,
        data: data.as_deref(),
        load: &loaded.report,
    };
    let written = match report.files(&a.out, &provenance) {
        Some(files) => {
            files.write()?;
            true
        }
        None => false,
    };
    if a.json {
        write_json(out, &json_report(&a, &loaded, &report, written))?;
    } else {
        text_report(&a, &loaded.model, &report, written, out)?;
    }
    if let Err(refusal) = &report.model {
        out.flush()?;
        bail!("{}", refusal.message(&a.out));
    }
    Ok(())
}

fn validation_json(v: &Validation, what: &str) -> Value {
    json!({
        "trajectory": what,
        "relative_rms": v.relative_rms,
        "relative_rms_per_joint": v.joint_relative_rms,
        "max_abs_error_Nm": v.max_abs,
    })
}

fn trajectory_json(t: &FourierTrajectory) -> Value {
    json!({
        "base_frequency_Hz": t.base_frequency,
        "period_s": t.period(),
        "offsets_rad": t.offsets,
        "sine_coefficients_rad_s": t.a,
        "cosine_coefficients_rad_s": t.b,
    })
}

/// The keys of the run: what was simulated, or the recording's samples.
fn mode_json(a: &DynamicsIdentArgs, run: &RunReport) -> Value {
    match run {
        RunReport::Recorded {
            recorded_samples,
            held_out_samples,
        } => json!({
            "mode": "data",
            "data": a.data.as_ref().map(|p| p.display().to_string()),
            "recorded_samples": recorded_samples,
            "held_out_samples": held_out_samples,
        }),
        RunReport::Simulated {
            noise,
            exact,
            duration_s,
            excitation,
            friction,
            friction_rate_s_per_rad,
            true_beta,
            ..
        } => json!({
            "mode": "simulate",
            "noise_torque_Nm": noise.torque,
            "noise_position_rad": noise.position,
            "exact_samples": exact,
            "simulated_duration_s": duration_s,
            "excitation_condition_number": excitation.condition_number,
            "excitation_initial_condition_number": excitation.initial_condition_number,
            "excitation": trajectory_json(&excitation.trajectory),
            "sim_friction": friction.map(|f| json!({
                "coulomb_Nm": f.coulomb_nm,
                "viscous_Nm_s_per_rad": f.viscous_nm_s_per_rad,
                "drop_Nm": f.drop_nm,
                "rate_s_per_rad": friction_rate_s_per_rad,
            })),
            "truth_representable": true_beta.is_some(),
        }),
    }
}

/// The base parameters and each joint's friction (with the truth when simulated).
fn parameters_json(prior: &RobotModel, r: &DynamicsIdentReport) -> (Value, Value) {
    let (true_beta, true_friction) = match &r.run {
        RunReport::Simulated {
            true_beta,
            true_friction,
            ..
        } => (true_beta.as_ref(), true_friction.as_ref()),
        RunReport::Recorded { .. } => (None, None),
    };
    let names = r.base.names();
    let parameters: Vec<Value> = (0..r.base.len())
        .map(|j| {
            let mut p = json!({
                "name": names[j],
                "unit": base_parameter_unit(&names[j]),
                "value": r.estimate.beta[j],
                "std_dev": r.estimate.std_dev[j],
            });
            if let Some(t) = true_beta {
                p["true_value"] = json!(t[j]);
            }
            p
        })
        .collect();
    let nf = r.terms.count();
    let friction: Vec<Value> = (0..prior.dof())
        .map(|i| {
            let mut o = serde_json::Map::new();
            o.insert("joint".into(), json!(prior.joints[i].name));
            for (k, (name, c)) in r.terms.names().iter().zip(r.friction_of(i)).enumerate() {
                let u = if *name == "Fv" { "Nm_s_per_rad" } else { "Nm" };
                o.insert(format!("{name}_{u}"), json!(c));
                if let Some(t) = true_friction {
                    o.insert(format!("true_{name}_{u}"), json!(t[i * nf + k]));
                }
            }
            Value::Object(o)
        })
        .collect();
    (json!(parameters), json!(friction))
}

/// The JSON output.
fn json_report(
    a: &DynamicsIdentArgs,
    loaded: &Loaded,
    r: &DynamicsIdentReport,
    written: bool,
) -> Value {
    let prior = &loaded.model;
    let est = &r.estimate;
    let friction_names = r.terms.names();
    let links = |bad: &[(usize, String)]| -> Vec<Value> {
        bad.iter()
            .map(|(j, why)| json!({"link": j + 1, "name": prior.links[*j].name, "reason": why}))
            .collect()
    };
    let completion = match &r.completion {
        CompletionOutcome::NotNeeded => json!({"applied": false}),
        CompletionOutcome::Applied {
            completion: c,
            time_s,
        } => json!({
            "applied": true,
            "rounds": c.iterations,
            "base_parameter_change_rel": c.base_change,
            "changed_links": c.changed_links.iter().map(|j| j + 1).collect::<Vec<_>>(),
            "distance": c.distance,
            "time_s": time_s,
        }),
        CompletionOutcome::Failed(e) => json!({"applied": false, "error": e}),
    };
    let what = r.validation_target();
    let (parameters, friction) = parameters_json(prior, r);
    let friction_out =
        (written && r.terms.count() > 0).then(|| friction_path(&a.out).display().to_string());
    let mut v = json!({
        "schema": "fmc/ident-dynamics/v1",
        "robot": a.robot.file.display().to_string(),
        "friction_terms": friction_names,
        "samples": est.samples,
        "base_parameter_count": r.base.len(),
        "full_parameter_count": r.base.full(),
        "base_parameters": parameters,
        "condition_number": est.condition_number,
        "noise_sigma_Nm": est.joint_sigma,
        "residual_rms_Nm": est.residual_rms,
        "covariance_lags": est.covariance_lags,
        "friction": friction,
        "validation": validation_json(&r.validation, what),
        "inconsistent_links": links(&r.inconsistent),
        "closest_inconsistent_links": links(&r.closest_inconsistent),
        "physical_completion": completion,
        "validation_closest": validation_json(&r.validation_closest, what),
        "negative_friction": r.negative_friction
            .iter()
            .map(|&(i, k)| json!({"joint": i + 1, "coefficient": friction_names[k]}))
            .collect::<Vec<_>>(),
        "physically_consistent": r.physically_consistent(),
        "out": a.out.display().to_string(),
        "written": written,
        "friction_out": friction_out,
        "tip": loaded.report.tip,
        "locked_joints": loaded.report.locked.iter().map(|l| json!({"name": l.name, "value": l.value})).collect::<Vec<_>>(),
    });
    if let Some(e) = r.largest_base_parameter_error() {
        v["largest_base_parameter_error_rel"] = json!(e);
    }
    if let (Value::Object(m), Value::Object(extra)) = (&mut v, mode_json(a, &r.run)) {
        m.extend(extra);
    }
    v
}

/// The text output: the fit and its base parameters.
fn text_report(
    a: &DynamicsIdentArgs,
    prior: &RobotModel,
    r: &DynamicsIdentReport,
    written: bool,
    out: &mut dyn Write,
) -> Result<()> {
    let (base, est) = (&r.base, &r.estimate);
    writeln!(
        out,
        "{}: {} base parameters of {}, {} samples, cond(W_B) {:.1}",
        a.robot.file.display(),
        base.len(),
        base.full(),
        est.samples,
        est.condition_number
    )?;
    if let RunReport::Simulated {
        excitation, noise, ..
    } = &r.run
    {
        writeln!(
            out,
            "excitation: {} harmonics at {} Hz, cond {:.1} (best random start {:.1}); \
             noise {} N*m, {} rad",
            a.harmonics,
            a.base_frequency_hz,
            excitation.condition_number,
            excitation.initial_condition_number,
            noise.torque,
            noise.position
        )?;
    }
    writeln!(
        out,
        "  {:<40} {:>14} {:>12}  unit",
        "base parameter", "estimate", "std dev"
    )?;
    for (j, name) in base.names().iter().enumerate() {
        writeln!(
            out,
            "  {:<40} {:>14.6e} {:>12.3e}  {}",
            name,
            est.beta[j],
            est.std_dev[j],
            base_parameter_unit(name)
        )?;
    }
    if let Some(e) = r.largest_base_parameter_error() {
        writeln!(out, "largest base-parameter error (relative) {e:.3e}")?;
    }
    let sig: Vec<String> = est.joint_sigma.iter().map(|s| format!("{s:.4}")).collect();
    writeln!(out, "noise sigma per joint, N*m: {}", sig.join(" "))?;
    text_checks(a, prior, r, written, out)
}

/// The text output's validation, completion, friction and files.
fn text_checks(
    a: &DynamicsIdentArgs,
    prior: &RobotModel,
    r: &DynamicsIdentReport,
    written: bool,
    out: &mut dyn Write,
) -> Result<()> {
    let v = &r.validation;
    let jr: Vec<String> = v
        .joint_relative_rms
        .iter()
        .map(|s| format!("{s:.3e}"))
        .collect();
    writeln!(
        out,
        "validation on {}: relative RMS {:.3e} (per joint {}), max {:.3e} N*m",
        r.validation_target(),
        v.relative_rms,
        jr.join(" "),
        v.max_abs
    )?;
    if let CompletionOutcome::Applied { completion: c, .. } = &r.completion {
        writeln!(
            out,
            "closest full parameters not physical (links {}): projected onto physical links \
             in {} rounds, base parameters changed by {:.1e} (relative); held-out relative \
             RMS {:.3e} before, {:.3e} after",
            r.closest_links(),
            c.iterations,
            c.base_change,
            r.validation_closest.relative_rms,
            v.relative_rms
        )?;
    }
    let names = r.terms.names();
    for (i, joint) in prior
        .joints
        .iter()
        .enumerate()
        .filter(|_| !names.is_empty())
    {
        let c: Vec<String> = names
            .iter()
            .zip(r.friction_of(i))
            .map(|(name, c)| format!("{name} {c:.4e}"))
            .collect();
        writeln!(out, "  friction {}: {}", joint.name, c.join(", "))?;
    }
    if written {
        writeln!(out, "identified robot written to {}", a.out.display())?;
        if r.terms.count() > 0 {
            writeln!(
                out,
                "identified friction written to {}",
                friction_path(&a.out).display()
            )?;
        }
    }
    Ok(())
}
