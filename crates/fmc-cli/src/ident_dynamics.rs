//! `fmc ident dynamics`: the arm's dynamic parameters (base parameters by weighted least
//! squares on the joint-torque regressor, `fmc-ident`), on the simulated rigid-body arm
//! whose true parameters are the robot file's (`--simulate`, optionally with true joint
//! friction `--sim-friction`) or on a recorded run (`--data RUN.csv`). `docs/identification.md` ("Arm dynamic parameters") is the manual.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use fmc_dynamics::{Friction, FrictionLaw};
use fmc_ident::{
    BaseParameters, CompletionOptions, Dataset, ExcitationLimits, ExcitationOptions,
    FourierTrajectory, FrictionTerms, IdentifiedArm, JointFrictionEntry, JointFrictionFile,
    LINK_PARAMETERS, Recording, SensorNoise, Validation, chain_parameters, closest_full_parameters,
    compare_torques, estimate, inconsistent_links, model_to_toml, optimise_excitation,
    physically_consistent_parameters, realise, realise_unchecked, simulate_run, validate,
};
use fmc_kinematics::Chain;
use fmc_model::LockSource;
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

/// The true joint friction of the simulated arm (`--sim-friction`), the same on every
/// joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimFriction {
    /// Coulomb (breakaway) level, N·m.
    coulomb_nm: f64,
    /// Viscous coefficient, N·m·s/rad.
    viscous_nm_s_per_rad: f64,
    /// Drop of the eq. 5-29 form, N·m (its rate is `--friction-rate`).
    drop_nm: f64,
}

/// Parses `coulomb=X,viscous=Y[,drop=Z]` of `--sim-friction`.
fn sim_friction_arg(s: &str) -> Result<SimFriction, String> {
    let mut f = SimFriction {
        coulomb_nm: 0.0,
        viscous_nm_s_per_rad: 0.0,
        drop_nm: 0.0,
    };
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((key, value)) = part.split_once('=') else {
            return Err(format!(
                "`{part}` is not KEY=VALUE (coulomb=N·m, viscous=N·m·s/rad, drop=N·m)"
            ));
        };
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{}` in `{part}` is not a number", value.trim()))?;
        if !(v.is_finite() && v >= 0.0) {
            return Err(format!("`{part}`: expected a finite, non-negative value"));
        }
        match key.trim() {
            "coulomb" => f.coulomb_nm = v,
            "viscous" => f.viscous_nm_s_per_rad = v,
            "drop" => f.drop_nm = v,
            other => {
                return Err(format!(
                    "unknown key `{other}` (expected coulomb, viscous or drop)"
                ));
            }
        }
    }
    Ok(f)
}

impl SimFriction {
    /// The fmc-dynamics model of one joint.
    fn friction(&self, rate: f64, v_eps: f64) -> Result<Friction> {
        let law = if self.drop_nm > 0.0 {
            FrictionLaw::ExponentialDrop {
                breakaway: self.coulomb_nm,
                viscous: self.viscous_nm_s_per_rad,
                drop: self.drop_nm,
                rate,
            }
        } else {
            FrictionLaw::CoulombViscous {
                coulomb: self.coulomb_nm,
                viscous: self.viscous_nm_s_per_rad,
            }
        };
        Friction::new(law)
            .and_then(|f| f.with_regularisation(v_eps))
            .context("--sim-friction")
    }

    /// The coefficients in the columns of `terms`, if the law fits them (every nonzero
    /// coefficient has a column).
    fn coefficients(&self, terms: &FrictionTerms) -> Option<Vec<f64>> {
        if (self.coulomb_nm > 0.0 && !terms.coulomb)
            || (self.viscous_nm_s_per_rad > 0.0 && !terms.viscous)
            || (self.drop_nm > 0.0 && terms.exponential_drop.is_none())
        {
            return None;
        }
        let mut c = Vec::new();
        if terms.coulomb {
            c.push(self.coulomb_nm);
        }
        if terms.viscous {
            c.push(self.viscous_nm_s_per_rad);
        }
        if terms.exponential_drop.is_some() {
            c.push(self.drop_nm);
        }
        Some(c)
    }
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
    #[arg(long, value_name = "coulomb=X,viscous=Y[,drop=Z]", value_parser = sim_friction_arg, conflicts_with = "data")]
    sim_friction: Option<SimFriction>,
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
    let terms = FrictionTerms {
        regularisation: a.friction_v_eps,
        ..terms
    };

    if a.max_projection_rounds == 0 {
        crate::usage!("--max-projection-rounds must be positive");
    }
    let loaded = a.robot.load_with_report()?;
    let prior = loaded.model;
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
    let mut truth_friction_theta: Option<Vec<f64>> = None;
    let (data, validation, excitation) = if let Some(path) = &a.data {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let rec =
            Recording::from_csv(&text, n).with_context(|| format!("reading {}", path.display()))?;
        let all = rec
            .to_dataset_filtered(a.cutoff_hz, a.torque_cutoff_hz, a.trim_s, a.decimate)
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
        let (truth_friction, truth_coefficients) = match &a.sim_friction {
            Some(f) => (
                f.friction(a.friction_rate, a.friction_v_eps)?,
                f.coefficients(&terms)
                    .map(|c| c.iter().copied().cycle().take(n * nf).collect::<Vec<f64>>()),
            ),
            None => (
                FrictionTerms::none()
                    .friction(&[])
                    .context("frictionless joints")?,
                Some(vec![0.0; n * nf]),
            ),
        };
        let truth = IdentifiedArm::new(prior.clone(), vec![truth_friction; n]);
        truth_friction_theta = truth_coefficients.clone();
        truth_beta =
            truth_coefficients.map(|c| base.project(&chain_parameters(&chain, &terms, &c)));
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
                // Computed-torque gains: the tracking error rings down critically damped
                // at 20 rad/s on every joint, whatever the arm.
                400.0,
                40.0,
                noise,
                a.seed.wrapping_add(10),
            )
            .context("simulated run")?;
            run.to_dataset_filtered(a.cutoff_hz, a.torque_cutoff_hz, a.trim_s, a.decimate)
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
            "sim_friction": a.sim_friction.map(|f| json!({
                "coulomb_Nm": f.coulomb_nm,
                "viscous_Nm_s_per_rad": f.viscous_nm_s_per_rad,
                "drop_Nm": f.drop_nm,
                "rate_s_per_rad": a.friction_rate,
            })),
            "truth_representable": truth_beta.is_some(),
        });
        (data, None, Some((truth, held_out, exc)))
    };

    // The fit.
    ticker.stage("estimating");
    let est = estimate(&chain, &base, terms, &data).context("estimating")?;
    let closest = closest_full_parameters(&base, &theta0, n, &est.beta).context("estimating")?;
    let closest_bad = inconsistent_links(closest.as_slice(), n);
    // Not physical: the physically consistent point of the same base parameters.
    let mut completion_json = json!({"applied": false});
    let mut completion_failure = None;
    let theta = if closest_bad.is_empty() {
        closest.clone()
    } else {
        ticker.stage("physically consistent completion");
        let options = CompletionOptions {
            max_iterations: a.max_projection_rounds,
            ..CompletionOptions::default()
        };
        let started = std::time::Instant::now();
        match physically_consistent_parameters(&base, &theta0, n, &est.beta, &closest, &options) {
            Ok(c) => {
                completion_json = json!({
                    "applied": true,
                    "rounds": c.iterations,
                    "base_parameter_change_rel": c.base_change,
                    "changed_links": c.changed_links.iter().map(|j| j + 1).collect::<Vec<_>>(),
                    "distance": c.distance,
                    "time_s": started.elapsed().as_secs_f64(),
                });
                c.theta
            }
            Err(e) => {
                completion_json = json!({"applied": false, "error": e.to_string()});
                completion_failure = Some(e.to_string());
                closest.clone()
            }
        }
    };
    let bad = inconsistent_links(theta.as_slice(), n);
    let off = n * LINK_PARAMETERS;
    let negative_friction: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (0..nf).map(move |k| (i, k)))
        .filter(|&(i, k)| theta[off + i * nf + k] < 0.0)
        .collect();
    let arm = realise_unchecked(&prior, terms, theta.as_slice()).context("identified arm")?;
    let closest_arm =
        realise_unchecked(&prior, terms, closest.as_slice()).context("identified arm")?;
    let check = |arm: &IdentifiedArm| match (&validation, &excitation) {
        (Some(held), _) => compare_torques(arm, held),
        (None, Some((truth, held_out, _))) => {
            validate(arm, truth, held_out, held_out.period(), 500)
        }
        (None, None) => unreachable!("either data or a simulation"),
    };
    let validation_what = if validation.is_some() {
        "the held-out end of the recorded run (measured torques)"
    } else {
        "a random Fourier trajectory not used in the fit (true torques)"
    };
    let validation = check(&arm);
    let validation_closest = check(&closest_arm);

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
    let links_json = |bad: &[(usize, String)]| -> Vec<Value> {
        bad.iter()
            .map(|(j, why)| json!({"link": j + 1, "name": prior.links[*j].name, "reason": why}))
            .collect()
    };
    let inconsistent = links_json(&bad);
    let closest_inconsistent = links_json(&closest_bad);
    let friction: Vec<Value> = (0..n)
        .map(|i| {
            let mut o = serde_json::Map::new();
            o.insert("joint".into(), json!(prior.joints[i].name));
            for (k, name) in friction_names.iter().enumerate() {
                let u = if *name == "Fv" { "Nm_s_per_rad" } else { "Nm" };
                o.insert(format!("{name}_{u}"), json!(theta[off + i * nf + k]));
                if let Some(t) = &truth_friction_theta {
                    o.insert(format!("true_{name}_{u}"), json!(t[i * nf + k]));
                }
            }
            Value::Object(o)
        })
        .collect();
    let consistent = bad.is_empty() && negative_friction.is_empty();
    let friction_path = (nf > 0).then(|| a.out.with_extension("friction.toml"));

    // The robot file (and the friction file), only when the estimate is a physical one.
    let mut written = false;
    let mut failure = None;
    if consistent {
        match realise(&prior, terms, theta.as_slice()) {
            Ok(identified) => {
                let report = &loaded.report;
                let mut origin = format!("Tip: {}", report.tip);
                if let Some(root) = &report.root {
                    origin.push_str(&format!(" (chain from the root link {root})"));
                }
                origin.push('.');
                if report.locked.is_empty() {
                    origin.push_str("\nLocked joints: none.");
                } else {
                    let locked: Vec<String> = report
                        .locked
                        .iter()
                        .map(|l| {
                            let unit = match l.kind {
                                Some(fmc_model::JointKind::Prismatic) => " m",
                                Some(fmc_model::JointKind::Revolute) => " rad",
                                None => "",
                            };
                            let source = match &l.source {
                                LockSource::Default => " (default)".to_string(),
                                LockSource::Given => " (--lock)".to_string(),
                                LockSource::Mimic { leader, .. } => format!(" (mimics {leader})"),
                            };
                            format!("{} = {:?}{unit}{source}", l.name, l.value)
                        })
                        .collect();
                    origin.push_str(&format!("\nLocked joints: {}.", locked.join(", ")));
                }
                let completed = if completion_json["applied"] == true {
                    format!(
                        "\nThe full parameters closest to the prior were not physical (links {}); \
                         projected onto physical links with the same base parameters \
                         (largest relative change {:.1e}).",
                        closest_bad
                            .iter()
                            .map(|(j, _)| (j + 1).to_string())
                            .collect::<Vec<_>>()
                            .join(", "),
                        completion_json["base_parameter_change_rel"]
                            .as_f64()
                            .unwrap_or(0.0)
                    )
                } else {
                    String::new()
                };
                let friction_line = match &friction_path {
                    Some(p) => format!(
                        "Friction is not part of the robot format: see {}.",
                        p.display()
                    ),
                    None => "No friction was identified (--friction none).".to_string(),
                };
                let header = format!(
                    "Identified by `fmc ident dynamics` from {} ({}).\n{origin}\n\
                     Base parameters: {} of {}; cond(W_B) {:.1}; held-out relative RMS {:.3e}.{completed}\n\
                     {friction_line}",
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
                if let Some(fp) = &friction_path {
                    let file = JointFrictionFile {
                        robot: a.out.file_name().map_or_else(
                            || a.out.display().to_string(),
                            |f| f.to_string_lossy().into_owned(),
                        ),
                        law: if terms.exponential_drop.is_some() {
                            "exponential_drop"
                        } else {
                            "coulomb_viscous"
                        }
                        .to_string(),
                        regularisation_rad_s: terms.regularisation,
                        rate_s_per_rad: terms.exponential_drop,
                        joints: (0..n)
                            .map(|i| {
                                let c = &theta.as_slice()[off + i * nf..off + (i + 1) * nf];
                                let mut k = 0;
                                let mut take = |on: bool| {
                                    on.then(|| {
                                        k += 1;
                                        c[k - 1]
                                    })
                                };
                                JointFrictionEntry {
                                    name: prior.joints[i].name.clone(),
                                    coulomb_nm: take(terms.coulomb).unwrap_or(0.0),
                                    viscous_nm_s_per_rad: take(terms.viscous).unwrap_or(0.0),
                                    drop_nm: take(terms.exponential_drop.is_some()),
                                }
                            })
                            .collect(),
                    };
                    let text = file.to_toml(&format!(
                        "Joint friction identified by `fmc ident dynamics` with {}.\n\
                         F = Fc sgn(qd) + Fv qd - drop sgn(qd) (1 - exp(-rate |qd|)), \
                         sgn(qd) = tanh(qd / regularisation).",
                        a.out.display()
                    ));
                    fmc_math::files::write_atomic(fp, text.as_bytes())
                        .with_context(|| format!("writing {}", fp.display()))?;
                }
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
        if let Some(why) = &completion_failure {
            parts.push(why.clone());
        }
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
            "covariance_lags": est.covariance_lags,
            "friction": friction,
            "validation": validation_json(&validation, validation_what),
            "inconsistent_links": inconsistent,
            "closest_inconsistent_links": closest_inconsistent,
            "physical_completion": completion_json,
            "validation_closest": validation_json(&validation_closest, validation_what),
            "negative_friction": negative_friction
                .iter()
                .map(|&(i, k)| json!({"joint": i + 1, "coefficient": friction_names[k]}))
                .collect::<Vec<_>>(),
            "physically_consistent": consistent,
            "out": a.out.display().to_string(),
            "written": written,
            "friction_out": if written { friction_path.as_ref().map(|p| p.display().to_string()) } else { None },
            "tip": loaded.report.tip,
            "locked_joints": loaded.report.locked.iter().map(|l| json!({"name": l.name, "value": l.value})).collect::<Vec<_>>(),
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
        if completion_json["applied"] == true {
            writeln!(
                out,
                "closest full parameters not physical (links {}): projected onto physical links \
                 in {} rounds, base parameters changed by {:.1e} (relative); held-out relative \
                 RMS {:.3e} before, {:.3e} after",
                closest_bad
                    .iter()
                    .map(|(j, _)| (j + 1).to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                completion_json["rounds"],
                completion_json["base_parameter_change_rel"]
                    .as_f64()
                    .unwrap_or(0.0),
                validation_closest.relative_rms,
                validation.relative_rms
            )?;
        }
        if nf > 0 {
            for i in 0..n {
                let c: Vec<String> = (0..nf)
                    .map(|k| format!("{} {:.4e}", friction_names[k], theta[off + i * nf + k]))
                    .collect();
                writeln!(out, "  friction {}: {}", prior.joints[i].name, c.join(", "))?;
            }
        }
        if written {
            writeln!(out, "identified robot written to {}", a.out.display())?;
            if let Some(fp) = &friction_path {
                writeln!(out, "identified friction written to {}", fp.display())?;
            }
        }
    }
    if let Some(f) = failure {
        out.flush()?;
        bail!("{f}");
    }
    Ok(())
}
