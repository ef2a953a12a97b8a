//! `fmc ident dynamics`: the arm's dynamic parameters (base parameters by weighted least
//! squares on the joint-torque regressor, `fmc-ident`), on the simulated rigid-body arm
//! whose true parameters are the robot file's (`--simulate`) or on a recorded run
//! (`--data RUN.csv`). `docs/identification.md` ("Arm dynamic parameters") is the manual.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use fmc_ident::{
    BaseParameters, Dataset, ExcitationLimits, ExcitationOptions, FourierTrajectory, FrictionTerms,
    IdentifiedArm, LINK_PARAMETERS, Recording, SensorNoise, Validation, chain_parameters,
    closest_full_parameters, compare_torques, estimate, inconsistent_links, model_to_toml,
    optimise_excitation, realise, realise_unchecked, simulate_run, validate,
};
use fmc_kinematics::Chain;
use serde_json::{Value, json};

use crate::args::{RobotArgs, write_json};
use crate::progress::Ticker;

/// The friction columns of the regressor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrictionChoice {
    /// Rigid body only (the simulated arm of a robot file has frictionless joints).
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
    /// is physically consistent.
    #[arg(long, value_name = "IDENTIFIED.toml")]
    out: PathBuf,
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
    /// Recorded or simulated run: low-pass cut-off of positions and torques, Hz.
    #[arg(long, default_value_t = 5.0)]
    cutoff_hz: f64,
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

/// The unit of a base parameter from the name of the full parameter it keeps.
fn unit(name: &str) -> &'static str {
    let kept = name.split_whitespace().next().unwrap_or(name);
    let p = kept.rsplit('.').next().unwrap_or(kept);
    match p {
        "m" => "kg",
        "mcx" | "mcy" | "mcz" => "kg*m",
        "Fc" | "Fdrop" => "N*m",
        "Fv" => "N*m*s/rad",
        _ => "kg*m^2",
    }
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

/// Runs `fmc ident dynamics`.
pub fn run(a: DynamicsIdentArgs, out: &mut dyn Write) -> Result<()> {
    positive("--base-frequency-hz", a.base_frequency_hz)?;
    positive("--max-velocity-rad-s", a.max_velocity_rad_s)?;
    positive("--max-acceleration-rad-s2", a.max_acceleration_rad_s2)?;
    positive("--cutoff-hz", a.cutoff_hz)?;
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
    let terms = FrictionTerms {
        regularisation: a.friction_v_eps,
        ..terms
    };

    let prior = a.robot.load()?;
    let chain = Chain::from_model(&prior);
    let n = chain.dof();
    let nf = terms.count();
    let ticker = Ticker::start("ident dynamics");
    ticker.stage("base parameters");
    let base = BaseParameters::find(&chain, terms, 200, a.seed).context("base parameters")?;
    let theta0 = chain_parameters(&chain, &terms, &vec![0.0; n * nf]);

    // The data, the held-out check, and (simulated) the truth.
    let mut mode = json!({});
    let mut truth_beta = None;
    let (data, validation, excitation) = if let Some(path) = &a.data {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let rec =
            Recording::from_csv(&text, n).with_context(|| format!("reading {}", path.display()))?;
        let all = rec
            .to_dataset(a.cutoff_hz, a.trim_s, a.decimate)
            .with_context(|| format!("{}", path.display()))?;
        // The end of the run is held out of the fit.
        let fit_len = ((1.0 - a.hold_out) * all.len() as f64).round() as usize;
        let mut fit = Dataset::new(n);
        let mut held = Dataset::new(n);
        for k in 0..all.len() {
            let (q, qd, qdd, tau) = all.sample(k);
            if k < fit_len {
                fit.push(q, qd, qdd, tau);
            } else {
                held.push(q, qd, qdd, tau);
            }
        }
        if held.is_empty() {
            bail!("{}: too short to hold out a part", path.display());
        }
        mode = json!({
            "mode": "data",
            "data": path.display().to_string(),
            "recorded_samples": rec.t.len(),
            "held_out_samples": held.len(),
        });
        (fit, Some(held), None)
    } else {
        let limits = ExcitationLimits::from_chain(
            &chain,
            a.margin_rad,
            std::f64::consts::PI,
            a.max_velocity_rad_s,
            a.max_acceleration_rad_s2,
        );
        let options = ExcitationOptions {
            base_frequency: a.base_frequency_hz,
            harmonics: a.harmonics,
            samples: a.samples,
            starts: a.starts,
            iterations: a.iterations,
            seed: a.seed,
        };
        ticker.stage("optimising the excitation");
        let exc = optimise_excitation(&chain, &base, terms, &limits, &options)
            .context("optimising the excitation")?;
        let frictionless = FrictionTerms::none()
            .friction(&[])
            .context("frictionless joints")?;
        let truth = IdentifiedArm::new(prior.clone(), vec![frictionless; n]);
        truth_beta = Some(base.project(&theta0));
        let period = exc.trajectory.period();
        let exact = a.noise_nm == 0.0 && noise_rad == 0.0;
        ticker.stage("the simulated run");
        let data = if exact {
            Dataset::from_model(&truth, &exc.trajectory, period, 400)
        } else {
            let noise = SensorNoise {
                position: noise_rad,
                torque: a.noise_nm,
            };
            let run = simulate_run(
                &truth,
                &exc.trajectory,
                2.0 * period,
                5e-4,
                50.0,
                2.0,
                noise,
                a.seed.wrapping_add(10),
            )
            .context("simulated run")?;
            run.to_dataset(a.cutoff_hz, a.trim_s, a.decimate)
                .context("simulated run")?
        };
        let held_out = FourierTrajectory::random(
            &limits,
            1.3 * a.base_frequency_hz,
            a.harmonics.saturating_sub(1).max(1),
            a.seed.wrapping_add(98),
        );
        mode = json!({
            "mode": "simulate",
            "noise_torque_Nm": a.noise_nm,
            "noise_position_rad": noise_rad,
            "exact_samples": exact,
            "simulated_duration_s": if exact { period } else { 2.0 * period },
            "excitation_condition_number": exc.condition_number,
            "excitation_initial_condition_number": exc.initial_condition_number,
            "excitation": trajectory_json(&exc.trajectory),
        });
        (data, None, Some((truth, held_out, exc)))
    };

    // The fit.
    ticker.stage("estimating");
    let est = estimate(&chain, &base, terms, &data).context("estimating")?;
    let theta = closest_full_parameters(&base, &theta0, n, &est.beta).context("estimating")?;
    let bad = inconsistent_links(theta.as_slice(), n);
    let off = n * LINK_PARAMETERS;
    let negative_friction: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (0..nf).map(move |k| (i, k)))
        .filter(|&(i, k)| theta[off + i * nf + k] < 0.0)
        .collect();
    let arm = realise_unchecked(&prior, terms, theta.as_slice()).context("identified arm")?;
    let (validation, validation_what) = match (&validation, &excitation) {
        (Some(held), _) => (
            compare_torques(&arm, held),
            "the held-out end of the recorded run (measured torques)",
        ),
        (None, Some((truth, held_out, _))) => (
            validate(&arm, truth, held_out, held_out.period(), 500),
            "a random Fourier trajectory not used in the fit (true torques)",
        ),
        (None, None) => unreachable!("either data or a simulation"),
    };

    ticker.finish(&format!("{} samples", est.samples));
    let names = base.names();
    let friction_names = terms.names();
    let parameters: Vec<Value> = (0..base.len())
        .map(|j| {
            let mut p = json!({
                "name": names[j],
                "unit": unit(&names[j]),
                "value": est.beta[j],
                "std_dev": est.std_dev[j],
            });
            if let Some(t) = &truth_beta {
                p["true_value"] = json!(t[j]);
            }
            p
        })
        .collect();
    let beta_error = truth_beta.as_ref().map(|t| {
        (0..base.len())
            .map(|j| (est.beta[j] - t[j]).abs() / t[j].abs().max(1.0))
            .fold(0.0, f64::max)
    });
    let inconsistent: Vec<Value> = bad
        .iter()
        .map(|(j, why)| json!({"link": j + 1, "name": prior.links[*j].name, "reason": why}))
        .collect();
    let friction: Vec<Value> = (0..n)
        .map(|i| {
            let mut o = serde_json::Map::new();
            o.insert("joint".into(), json!(prior.joints[i].name));
            for (k, name) in friction_names.iter().enumerate() {
                let u = if *name == "Fv" { "Nm_s_per_rad" } else { "Nm" };
                o.insert(format!("{name}_{u}"), json!(theta[off + i * nf + k]));
            }
            Value::Object(o)
        })
        .collect();
    let consistent = bad.is_empty() && negative_friction.is_empty();

    // The robot file, only when the estimate is a physical one.
    let mut written = false;
    let mut failure = None;
    if consistent {
        match realise(&prior, terms, theta.as_slice()) {
            Ok(identified) => {
                let header = format!(
                    "Identified by `fmc ident dynamics` from {} ({}).\n\
                     Base parameters: {} of {}; cond(W_B) {:.1}; held-out relative RMS {:.3e}.\n\
                     Friction is not part of the robot format: see the command's output.",
                    a.robot.file.display(),
                    a.data
                        .as_ref()
                        .map_or("a simulated run".to_string(), |p| p.display().to_string()),
                    base.len(),
                    base.full(),
                    est.condition_number,
                    validation.relative_rms
                );
                let text = model_to_toml(&identified.model, &header);
                fmc_math::files::write_atomic(&a.out, text.as_bytes())
                    .with_context(|| format!("writing {}", a.out.display()))?;
                written = true;
            }
            Err(e) => failure = Some(format!("{e}")),
        }
    } else {
        let mut parts: Vec<String> = bad
            .iter()
            .map(|(j, why)| format!("link {} ({}): {why}", j + 1, prior.links[*j].name))
            .collect();
        parts.extend(negative_friction.iter().map(|&(i, k)| {
            format!(
                "joint {} ({}): negative {}",
                i + 1,
                prior.joints[i].name,
                friction_names[k]
            )
        }));
        failure = Some(format!(
            "the estimate is not physically consistent ({}); {} not written",
            parts.join("; "),
            a.out.display()
        ));
    }

    if a.json {
        let mut v = json!({
            "schema": "fmc/ident-dynamics/v1",
            "robot": a.robot.file.display().to_string(),
            "friction_terms": friction_names,
            "samples": est.samples,
            "base_parameter_count": base.len(),
            "full_parameter_count": base.full(),
            "base_parameters": parameters,
            "condition_number": est.condition_number,
            "noise_sigma_Nm": est.joint_sigma,
            "residual_rms_Nm": est.residual_rms,
            "friction": friction,
            "validation": validation_json(&validation, validation_what),
            "inconsistent_links": inconsistent,
            "negative_friction": negative_friction
                .iter()
                .map(|&(i, k)| json!({"joint": i + 1, "coefficient": friction_names[k]}))
                .collect::<Vec<_>>(),
            "physically_consistent": consistent,
            "out": a.out.display().to_string(),
            "written": written,
        });
        if let Some(e) = beta_error {
            v["largest_base_parameter_error_rel"] = json!(e);
        }
        if let (Value::Object(m), Value::Object(extra)) = (&mut v, mode) {
            m.extend(extra);
        }
        write_json(out, &v)?;
    } else {
        writeln!(
            out,
            "{}: {} base parameters of {}, {} samples, cond(W_B) {:.1}",
            a.robot.file.display(),
            base.len(),
            base.full(),
            est.samples,
            est.condition_number
        )?;
        if let Some((_, _, exc)) = &excitation {
            writeln!(
                out,
                "excitation: {} harmonics at {} Hz, cond {:.1} (best random start {:.1}); \
                 noise {} N*m, {} rad",
                a.harmonics,
                a.base_frequency_hz,
                exc.condition_number,
                exc.initial_condition_number,
                a.noise_nm,
                noise_rad
            )?;
        }
        writeln!(
            out,
            "  {:<40} {:>14} {:>12}  unit",
            "base parameter", "estimate", "std dev"
        )?;
        for j in 0..base.len() {
            writeln!(
                out,
                "  {:<40} {:>14.6e} {:>12.3e}  {}",
                names[j],
                est.beta[j],
                est.std_dev[j],
                unit(&names[j])
            )?;
        }
        if let Some(e) = beta_error {
            writeln!(out, "largest base-parameter error (relative) {e:.3e}")?;
        }
        let sig: Vec<String> = est.joint_sigma.iter().map(|s| format!("{s:.4}")).collect();
        writeln!(out, "noise sigma per joint, N*m: {}", sig.join(" "))?;
        let jr: Vec<String> = validation
            .joint_relative_rms
            .iter()
            .map(|s| format!("{s:.3e}"))
            .collect();
        writeln!(
            out,
            "validation on {validation_what}: relative RMS {:.3e} (per joint {}), max {:.3e} N*m",
            validation.relative_rms,
            jr.join(" "),
            validation.max_abs
        )?;
        if written {
            writeln!(out, "identified robot written to {}", a.out.display())?;
        }
    }
    if let Some(f) = failure {
        out.flush()?;
        bail!("{f}");
    }
    Ok(())
}
