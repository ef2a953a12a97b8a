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
    CompletionOptions, DynamicsIdentOptions, DynamicsIdentSummary, ExcitationDesign,
    FileProvenance, FilterOptions, FrictionTerms, RecordedRun, Rule, RunSource, SensorNoise,
    Setting, SimulatedFriction, SimulationOptions, check_hold_out, identify_dynamics,
};

use crate::args::{RobotArgs, write_json};
use crate::output::with_schema;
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

/// The flag of each checked setting, for the usage errors.
fn flag(setting: Setting) -> &'static str {
    match setting {
        Setting::BaseFrequencyHz => "--base-frequency-hz",
        Setting::MaxVelocityRadS => "--max-velocity-rad-s",
        Setting::MaxAccelerationRadS2 => "--max-acceleration-rad-s2",
        Setting::MarginRad => "--margin-rad",
        Setting::Harmonics | Setting::Samples => "--harmonics and --samples",
        Setting::CutoffHz => "--cutoff-hz",
        Setting::TorqueCutoffHz => "--torque-cutoff-hz",
        Setting::TrimS => "--trim-s",
        Setting::Regularisation => "--friction-v-eps",
        Setting::FrictionRate => "--friction-rate",
        Setting::NoiseTorque => "--noise-nm",
        Setting::NoisePosition => "--noise-rad",
        Setting::MaxProjectionRounds => "--max-projection-rounds",
        Setting::HoldOut => "--hold-out",
    }
}

/// The options of the procedure from the arguments, checked by fmc-ident (usage errors
/// naming the flag, before anything loads).
fn options(a: &DynamicsIdentArgs) -> Result<(DynamicsIdentOptions, SimulationOptions)> {
    let noise_rad = a
        .noise_rad
        .unwrap_or(if a.noise_nm == 0.0 { 0.0 } else { 1e-5 });
    let terms = match a.friction {
        FrictionChoice::None => FrictionTerms::none(),
        FrictionChoice::CoulombViscous => FrictionTerms::coulomb_viscous(),
        FrictionChoice::Eq529 => FrictionTerms::exponential_drop(a.friction_rate),
    };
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
    let checked = (simulation.validate())
        .and_then(|()| check_hold_out(a.hold_out))
        .and_then(|()| options.validate());
    if let Err(e) = checked {
        match e.rule {
            Rule::PositiveCount => crate::usage!("{} {}", flag(e.setting), e.rule),
            _ => crate::usage!("{} {}: {}", flag(e.setting), e.value, e.rule),
        }
    }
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
                recording: RecordedRun::from_csv(&text, loaded.model.dof())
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
    let summary = DynamicsIdentSummary {
        report: &report,
        prior: &loaded.model,
        provenance: &provenance,
        out: &a.out,
        written,
    };
    if a.json {
        let v = serde_json::to_value(summary).context("the report as JSON")?;
        write_json(out, &with_schema("ident-dynamics", v))?;
    } else {
        write!(out, "{summary}")?;
    }
    if let Err(refusal) = &report.model {
        out.flush()?;
        bail!("{}", refusal.message(&a.out));
    }
    Ok(())
}
