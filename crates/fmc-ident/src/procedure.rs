//! The arm's dynamic identification as one call: [`identify_dynamics`] designs the
//! excitation and simulates the arm along it (or takes a recorded run and holds its end
//! out), fits the base parameters by weighted least squares, completes them to a physically
//! consistent model (Dykstra's projections, [`physically_consistent_parameters`]), checks
//! the result on torques the fit has not seen, and returns a plain
//! [`DynamicsIdentReport`]. The report renders the two files of an identification (the
//! robot file and the joint-friction file beside it, [`DynamicsIdentReport::files`]), which
//! [`IdentifiedFiles::write`] writes whole or not at all.
//!
//! The steps and their equations are documented with [`estimate`],
//! [`closest_full_parameters`] and [`physically_consistent_parameters`], and in
//! `docs/identification.md` ("Arm dynamic parameters"); the thesis's eq. 5-29 is the
//! friction law of the optional friction columns.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use fmc_dynamics::{Friction, FrictionLaw};
use fmc_kinematics::Chain;
use fmc_model::{JointKind, LoadReport, LockSource, RobotModel};
use nalgebra::DVector;

use crate::base::BaseParameters;
use crate::estimate::{
    Completion, CompletionOptions, Dataset, DynamicsIdentError, Estimate, IdentifiedArm,
    Validation, closest_full_parameters, compare_torques, estimate, inconsistent_links,
    physically_consistent_parameters, realise, realise_unchecked, validate,
};
use crate::excitation::{
    Excitation, ExcitationLimits, ExcitationOptions, FourierTrajectory, optimise_excitation,
};
use crate::recording::{RecordedRun, SensorNoise, simulate_run};
use crate::regressor::{FrictionTerms, LINK_PARAMETERS, chain_parameters};
use crate::robot_toml::{JointFrictionEntry, JointFrictionFile, model_to_toml};
use crate::settings::{SettingError, check_hold_out};

/// The true joint friction of the simulated arm, the same on every joint: fmc-dynamics'
/// `FrictionLaw::CoulombViscous`, or the thesis's eq. 5-29 form
/// (`FrictionLaw::ExponentialDrop`) when `drop_nm > 0`.
///
/// It parses from `coulomb=X,viscous=Y[,drop=Z]` (any subset; a missing key is 0):
///
/// ```
/// let f: fmc_ident::SimulatedFriction = "coulomb=0.3,viscous=0.5".parse().unwrap();
/// assert_eq!((f.coulomb_nm, f.viscous_nm_s_per_rad, f.drop_nm), (0.3, 0.5, 0.0));
/// assert!("coulomb=-1".parse::<fmc_ident::SimulatedFriction>().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimulatedFriction {
    /// Coulomb (breakaway) level `F_c`, N·m.
    pub coulomb_nm: f64,
    /// Viscous coefficient `F_v`, N·m·s/rad.
    pub viscous_nm_s_per_rad: f64,
    /// Drop `a` of the eq. 5-29 form, N·m (its rate is [`SimulationOptions::friction_rate_s_per_rad`]).
    pub drop_nm: f64,
}

impl FromStr for SimulatedFriction {
    type Err = String;

    fn from_str(s: &str) -> Result<SimulatedFriction, String> {
        let mut f = SimulatedFriction::default();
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
}

impl SimulatedFriction {
    /// The fmc-dynamics model of one joint, the drop at `rate_s_per_rad`, the smooth sign
    /// regularised at `v_eps_rad_s`.
    ///
    /// # Errors
    /// [`DynamicsIdentError::Model`] when fmc-dynamics refuses a coefficient or the rate.
    pub fn friction(
        &self,
        rate_s_per_rad: f64,
        v_eps_rad_s: f64,
    ) -> Result<Friction, DynamicsIdentError> {
        let law = if self.drop_nm > 0.0 {
            FrictionLaw::ExponentialDrop {
                breakaway: self.coulomb_nm,
                viscous: self.viscous_nm_s_per_rad,
                drop: self.drop_nm,
                rate: rate_s_per_rad,
            }
        } else {
            FrictionLaw::CoulombViscous {
                coulomb: self.coulomb_nm,
                viscous: self.viscous_nm_s_per_rad,
            }
        };
        Friction::new(law)
            .and_then(|f| f.with_regularisation(v_eps_rad_s))
            .map_err(|e| DynamicsIdentError::Model(format!("simulated friction: {e}")))
    }

    /// The coefficients in the columns of `terms` (one joint's), if the law fits them
    /// (every nonzero coefficient has a column).
    pub fn coefficients(&self, terms: &FrictionTerms) -> Option<Vec<f64>> {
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

/// The design of the excitation trajectory (a finite Fourier series per joint, optimised
/// for the condition number of the base regressor, [`optimise_excitation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationDesign {
    /// Fundamental frequency, Hz (the period is its inverse).
    pub base_frequency_hz: f64,
    /// Harmonics per joint.
    pub harmonics: usize,
    /// Regressor samples per period for the condition number.
    pub samples: usize,
    /// Random starts of the search.
    pub starts: usize,
    /// Evolution-strategy iterations after the starts.
    pub iterations: usize,
    /// Margin kept from each joint limit, rad.
    pub margin_rad: f64,
    /// Largest joint speed, rad/s (or the model's `max_velocity` if lower).
    pub max_velocity_rad_s: f64,
    /// Largest joint acceleration, rad/s².
    pub max_acceleration_rad_s2: f64,
}

impl Default for ExcitationDesign {
    /// The defaults of `fmc ident dynamics`.
    fn default() -> ExcitationDesign {
        ExcitationDesign {
            base_frequency_hz: 0.1,
            harmonics: 5,
            samples: 40,
            starts: 4,
            iterations: 40,
            margin_rad: 0.1,
            max_velocity_rad_s: 1.5,
            max_acceleration_rad_s2: 4.0,
        }
    }
}

/// The simulated run: the rigid-body arm whose true parameters are the prior model's,
/// driven along the optimised excitation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationOptions {
    /// The excitation.
    pub excitation: ExcitationDesign,
    /// The sensors' noise; with both 0 the data are 400 exact samples of one period (no
    /// integration, no filter), otherwise two periods are simulated at 0.5 ms and
    /// filtered like a recording.
    pub noise: SensorNoise,
    /// The simulated arm's true friction on every joint (`None`: frictionless joints).
    pub friction: Option<SimulatedFriction>,
    /// Rate `c` of the simulated friction's eq. 5-29 drop, s/rad.
    pub friction_rate_s_per_rad: f64,
}

/// Where the identification data come from.
#[derive(Debug, Clone, PartialEq)]
pub enum RunSource {
    /// The simulated arm along the optimised excitation; validated on a random Fourier
    /// trajectory not used in the fit, against the true arm's torques.
    Simulate(SimulationOptions),
    /// A recorded run; its end is held out of the fit and validates it (measured torques).
    Recorded {
        /// The run.
        recording: RecordedRun,
        /// Fraction of the run (its end) held out, `0 < hold_out <` [`crate::MAX_HOLD_OUT`].
        hold_out: f64,
        /// The run's name (its file) in errors about it.
        name: String,
    },
}

/// How a run's positions and torques become identification data
/// ([`RecordedRun::to_dataset_filtered`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    /// Low-pass cut-off of the positions (before they are differentiated), Hz.
    pub cutoff_hz: f64,
    /// Low-pass cut-off of the torques, Hz.
    pub torque_cutoff_hz: f64,
    /// Seconds dropped at each end after filtering.
    pub trim_s: f64,
    /// Keep every N-th sample.
    pub decimate: usize,
}

impl Default for FilterOptions {
    /// The defaults of `fmc ident dynamics`.
    fn default() -> FilterOptions {
        FilterOptions {
            cutoff_hz: 5.0,
            torque_cutoff_hz: 30.0,
            trim_s: 0.5,
            decimate: 20,
        }
    }
}

/// The settings of [`identify_dynamics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsIdentOptions {
    /// The friction columns of the regressor (their `regularisation` is also the simulated
    /// friction's smooth-sign speed).
    pub terms: FrictionTerms,
    /// Seed of the base-parameter states and the excitation search; the simulated sensor
    /// noise uses `seed + 10`, the validation trajectory `seed + 98`.
    pub seed: u64,
    /// The filters of a recorded or simulated (noisy) run.
    pub filter: FilterOptions,
    /// The completion to a physically consistent model.
    pub completion: CompletionOptions,
}

impl Default for DynamicsIdentOptions {
    /// No friction columns, seed 1, the default filters and completion.
    fn default() -> DynamicsIdentOptions {
        DynamicsIdentOptions {
            terms: FrictionTerms::none(),
            seed: 1,
            filter: FilterOptions::default(),
            completion: CompletionOptions::default(),
        }
    }
}

/// What the run was, for the report.
#[derive(Debug, Clone)]
pub enum RunReport {
    /// A simulated run.
    Simulated {
        /// The sensors' noise.
        noise: SensorNoise,
        /// Whether the data were exact samples of the excitation (no noise).
        exact: bool,
        /// Simulated (or sampled) duration, s.
        duration_s: f64,
        /// The optimised excitation.
        excitation: Box<Excitation>,
        /// The simulated arm's friction.
        friction: Option<SimulatedFriction>,
        /// The rate of its drop, s/rad.
        friction_rate_s_per_rad: f64,
        /// The true base parameters, when the friction columns can represent the simulated
        /// friction.
        true_beta: Option<DVector<f64>>,
        /// The true friction coefficients, joint-major (`terms.count()` per joint), when
        /// representable.
        true_friction: Option<Vec<f64>>,
    },
    /// A recorded run.
    Recorded {
        /// Samples in the recording.
        recorded_samples: usize,
        /// Identification samples held out of the fit.
        held_out_samples: usize,
    },
}

/// The completion of the closest full parameters to a physical model.
#[derive(Debug, Clone, PartialEq)]
pub enum CompletionOutcome {
    /// The closest full parameters were physical already.
    NotNeeded,
    /// The projection found a physically consistent point.
    Applied {
        /// Its result.
        completion: Completion,
        /// Wall-clock time of the search, s.
        time_s: f64,
    },
    /// The projection gave up; the closest parameters are kept.
    Failed(String),
}

/// Why no model file can be written.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// Links not physical, negative friction coefficients or a failed completion, each
    /// described.
    Inconsistent(Vec<String>),
    /// The parameters are physical but the model does not validate.
    Invalid(String),
}

impl Refusal {
    /// The message naming the file not written.
    pub fn message(&self, out: &Path) -> String {
        match self {
            Refusal::Inconsistent(parts) => format!(
                "the estimate is not physically consistent ({}); {} not written",
                parts.join("; "),
                out.display()
            ),
            Refusal::Invalid(why) => why.clone(),
        }
    }
}

/// Everything [`identify_dynamics`] found.
#[derive(Debug, Clone)]
pub struct DynamicsIdentReport {
    /// The friction columns used.
    pub terms: FrictionTerms,
    /// The base parameters.
    pub base: BaseParameters,
    /// The weighted least-squares estimate.
    pub estimate: Estimate,
    /// The run.
    pub run: RunReport,
    /// The full parameters closest to the prior ([`closest_full_parameters`]).
    pub closest: DVector<f64>,
    /// Links of [`DynamicsIdentReport::closest`] that are not physical (0-based, why).
    pub closest_inconsistent: Vec<(usize, String)>,
    /// The completion.
    pub completion: CompletionOutcome,
    /// The full parameters of the identified arm (links, then friction joint-major).
    pub theta: DVector<f64>,
    /// Links of [`DynamicsIdentReport::theta`] that are not physical (0-based, why).
    pub inconsistent: Vec<(usize, String)>,
    /// Negative friction coefficients: (joint, column), 0-based.
    pub negative_friction: Vec<(usize, usize)>,
    /// Validation of `theta` on data the fit has not seen.
    pub validation: Validation,
    /// The same of the closest parameters.
    pub validation_closest: Validation,
    /// The identified arm, or why it is not written.
    pub model: Result<IdentifiedArm, Refusal>,
}

/// What goes into the files' headers: where the prior and the data came from.
#[derive(Debug, Clone, Copy)]
pub struct FileProvenance<'a> {
    /// What made the files, e.g. "`fmc ident dynamics`".
    pub producer: &'a str,
    /// The prior robot file, as given.
    pub prior: &'a str,
    /// The recorded run's file, or `None` for a simulated run.
    pub data: Option<&'a str>,
    /// What the loader made of the prior file (tip, locked joints).
    pub load: &'a LoadReport,
}

/// The texts of an identification's files, ready to write.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifiedFiles {
    /// The robot file's path.
    pub model_path: PathBuf,
    /// The robot file (TOML robot format).
    pub model_toml: String,
    /// The friction file's path and text (with friction columns).
    pub friction: Option<(PathBuf, String)>,
}

impl IdentifiedFiles {
    /// Writes the files, each whole or not at all (a temporary file renamed into place);
    /// the friction file first, and it is removed again if the robot file cannot be
    /// written, so no robot file is left without its friction nor a new friction file
    /// without its robot.
    ///
    /// # Errors
    /// [`DynamicsIdentError::Write`] naming the file that could not be written.
    pub fn write(&self) -> Result<(), DynamicsIdentError> {
        let written = |path: &Path, text: &str| {
            fmc_math::files::write_atomic(path, text.as_bytes()).map_err(|source| {
                DynamicsIdentError::Write {
                    path: path.to_path_buf(),
                    source,
                }
            })
        };
        if let Some((path, text)) = &self.friction {
            written(path, text)?;
        }
        written(&self.model_path, &self.model_toml).inspect_err(|_| {
            if let Some((path, _)) = &self.friction {
                let _ = std::fs::remove_file(path);
            }
        })
    }
}

/// The friction file written beside the robot file `model`: `NAME.friction.toml`.
pub fn friction_path(model: &Path) -> PathBuf {
    model.with_extension("friction.toml")
}

fn step(what: &'static str) -> impl Fn(DynamicsIdentError) -> DynamicsIdentError {
    move |e| DynamicsIdentError::Step {
        step: what.to_string(),
        source: Box::new(e),
    }
}

impl DynamicsIdentOptions {
    /// These options and the run's settings ([`crate::settings`]).
    fn check(&self, source: &RunSource) -> Result<(), SettingError> {
        self.validate()?;
        match source {
            RunSource::Simulate(s) => s.validate(),
            RunSource::Recorded { hold_out, .. } => check_hold_out(*hold_out),
        }
    }
}

/// Where the identified arm is checked.
enum Check {
    /// Measured torques of the held-out end.
    Held(Dataset),
    /// The true arm along a trajectory not used in the fit.
    Truth(Box<IdentifiedArm>, FourierTrajectory),
}

impl Check {
    fn run(&self, arm: &IdentifiedArm) -> Validation {
        match self {
            Check::Held(held) => compare_torques(arm, held),
            Check::Truth(truth, t) => validate(arm, truth, t, t.period(), 500),
        }
    }
}

/// The data of a recorded run: the fit's part and the held-out end.
fn recorded(
    rec: &RecordedRun,
    hold_out: f64,
    name: &str,
    filter: &FilterOptions,
) -> Result<(Dataset, RunReport, Check), DynamicsIdentError> {
    let named = |e: DynamicsIdentError| DynamicsIdentError::Step {
        step: name.to_string(),
        source: Box::new(e),
    };
    let all = rec
        .to_dataset_filtered(
            filter.cutoff_hz,
            filter.torque_cutoff_hz,
            filter.trim_s,
            filter.decimate,
        )
        .map_err(named)?;
    let n = rec.n;
    let fit_len = ((1.0 - hold_out) * all.len() as f64).round() as usize;
    let (mut fit, mut held) = (Dataset::new(n), Dataset::new(n));
    for k in 0..all.len() {
        let (q, qd, qdd, tau) = all.sample(k);
        let part = if k < fit_len { &mut fit } else { &mut held };
        part.push(q, qd, qdd, tau);
    }
    if held.is_empty() {
        return Err(named(DynamicsIdentError::HoldOutTooShort));
    }
    let report = RunReport::Recorded {
        recorded_samples: rec.t.len(),
        held_out_samples: held.len(),
    };
    Ok((fit, report, Check::Held(held)))
}

/// The simulated run along the optimised excitation, and its truth.
fn simulated(
    prior: &RobotModel,
    chain: &Chain,
    base: &BaseParameters,
    sim: &SimulationOptions,
    options: &DynamicsIdentOptions,
    progress: &dyn Fn(&str),
) -> Result<(Dataset, RunReport, Check), DynamicsIdentError> {
    let (terms, seed, e) = (options.terms, options.seed, &sim.excitation);
    let n = chain.dof();
    let nf = terms.count();
    let limits = ExcitationLimits::from_chain(
        chain,
        e.margin_rad,
        std::f64::consts::PI,
        e.max_velocity_rad_s,
        e.max_acceleration_rad_s2,
    );
    let search = ExcitationOptions {
        base_frequency: e.base_frequency_hz,
        harmonics: e.harmonics,
        samples: e.samples,
        starts: e.starts,
        iterations: e.iterations,
        seed,
    };
    progress("optimising the excitation");
    let exc = optimise_excitation(chain, base, terms, &limits, &search)
        .map_err(step("optimising the excitation"))?;
    let (truth_friction, true_friction) = match &sim.friction {
        Some(f) => (
            f.friction(sim.friction_rate_s_per_rad, terms.regularisation)?,
            f.coefficients(&terms)
                .map(|c| c.iter().copied().cycle().take(n * nf).collect::<Vec<f64>>()),
        ),
        None => (
            FrictionTerms::none()
                .friction(&[])
                .map_err(|e| DynamicsIdentError::Model(format!("frictionless joints: {e}")))?,
            Some(vec![0.0; n * nf]),
        ),
    };
    let truth = IdentifiedArm::new(prior.clone(), vec![truth_friction; n]);
    let true_beta = true_friction
        .as_ref()
        .map(|c| base.project(&chain_parameters(chain, &terms, c)));
    let period = exc.trajectory.period();
    let exact = sim.noise.torque == 0.0 && sim.noise.position == 0.0;
    progress("the simulated run");
    let data = if exact {
        Dataset::from_model(&truth, &exc.trajectory, period, 400)
    } else {
        // Computed-torque gains: the tracking error rings down critically damped at
        // 20 rad/s on every joint, whatever the arm.
        let run = simulate_run(
            &truth,
            &exc.trajectory,
            2.0 * period,
            5e-4,
            400.0,
            40.0,
            sim.noise,
            seed.wrapping_add(10),
        )
        .map_err(step("simulated run"))?;
        let f = &options.filter;
        run.to_dataset_filtered(f.cutoff_hz, f.torque_cutoff_hz, f.trim_s, f.decimate)
            .map_err(step("simulated run"))?
    };
    let held_out = FourierTrajectory::random(
        &limits,
        1.3 * e.base_frequency_hz,
        e.harmonics.saturating_sub(1).max(1),
        seed.wrapping_add(98),
    );
    let report = RunReport::Simulated {
        noise: sim.noise,
        exact,
        duration_s: if exact { period } else { 2.0 * period },
        excitation: Box::new(exc),
        friction: sim.friction,
        friction_rate_s_per_rad: sim.friction_rate_s_per_rad,
        true_beta,
        true_friction,
    };
    Ok((data, report, Check::Truth(Box::new(truth), held_out)))
}

/// Identifies the arm's dynamic parameters: base parameters of the prior's chain
/// ([`BaseParameters::find`], 200 random states), the data of `source` (a simulated run
/// along an optimised excitation, or a recorded run with its end held out), the weighted
/// least-squares estimate ([`estimate`]), the full parameters closest to the prior
/// ([`closest_full_parameters`]) and, when they are not physical, their completion to a
/// physically consistent model with the same base parameters
/// ([`physically_consistent_parameters`] with `options.completion`), each checked on data
/// the fit has not seen. `progress` is told each step as it starts.
///
/// A model that is not physical (or does not validate) is not an error: the report says
/// why in [`DynamicsIdentReport::model`].
///
/// # Errors
/// [`DynamicsIdentError::Options`] for a setting out of its range (nothing is run);
/// otherwise the failing step's error wrapped in [`DynamicsIdentError::Step`] naming it
/// (a recorded run's steps by its name).
///
/// # Example
///
/// The PowerCube fixture, simulated without noise: the base parameters come back exactly.
///
/// ```
/// use fmc_ident::{
///     DynamicsIdentOptions, ExcitationDesign, RunReport, RunSource, SensorNoise,
///     SimulationOptions, identify_dynamics,
/// };
/// let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/robots/powercube.toml");
/// let prior = fmc_model::load(std::path::Path::new(root)).unwrap();
/// let sim = SimulationOptions {
///     excitation: ExcitationDesign { starts: 1, iterations: 2, ..ExcitationDesign::default() },
///     noise: SensorNoise { position: 0.0, torque: 0.0 },
///     friction: None,
///     friction_rate_s_per_rad: 2.0,
/// };
/// let options = DynamicsIdentOptions::default();
/// let report = identify_dynamics(&prior, &RunSource::Simulate(sim), &options, &|_| {}).unwrap();
/// assert!(report.largest_base_parameter_error().unwrap() < 1e-9);
/// assert!(report.validation.relative_rms < 1e-9);
/// assert!(report.model.is_ok());
/// ```
pub fn identify_dynamics(
    prior: &RobotModel,
    source: &RunSource,
    options: &DynamicsIdentOptions,
    progress: &dyn Fn(&str),
) -> Result<DynamicsIdentReport, DynamicsIdentError> {
    options.check(source).map_err(DynamicsIdentError::Options)?;
    let terms = options.terms;
    let chain = Chain::from_model(prior);
    let n = chain.dof();
    let nf = terms.count();
    progress("base parameters");
    let base =
        BaseParameters::find(&chain, terms, 200, options.seed).map_err(step("base parameters"))?;
    let theta0 = chain_parameters(&chain, &terms, &vec![0.0; n * nf]);
    let (data, run, check) = match source {
        RunSource::Recorded {
            recording,
            hold_out,
            name,
        } => {
            if recording.n != n {
                return Err(DynamicsIdentError::Data(format!(
                    "{name}: the run has {} joints, the model {n}",
                    recording.n
                )));
            }
            recorded(recording, *hold_out, name, &options.filter)?
        }
        RunSource::Simulate(sim) => simulated(prior, &chain, &base, sim, options, progress)?,
    };

    progress("estimating");
    let est = estimate(&chain, &base, terms, &data).map_err(step("estimating"))?;
    let closest =
        closest_full_parameters(&base, &theta0, n, &est.beta).map_err(step("estimating"))?;
    let closest_inconsistent = inconsistent_links(closest.as_slice(), n);
    let completion = if closest_inconsistent.is_empty() {
        CompletionOutcome::NotNeeded
    } else {
        progress("physically consistent completion");
        let started = Instant::now();
        match physically_consistent_parameters(
            &base,
            &theta0,
            n,
            &est.beta,
            &closest,
            &options.completion,
        ) {
            Ok(completion) => CompletionOutcome::Applied {
                completion,
                time_s: started.elapsed().as_secs_f64(),
            },
            Err(e) => CompletionOutcome::Failed(e.to_string()),
        }
    };
    let theta = match &completion {
        CompletionOutcome::Applied { completion, .. } => completion.theta.clone(),
        _ => closest.clone(),
    };
    let inconsistent = inconsistent_links(theta.as_slice(), n);
    let off = n * LINK_PARAMETERS;
    let negative_friction: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (0..nf).map(move |k| (i, k)))
        .filter(|&(i, k)| theta[off + i * nf + k] < 0.0)
        .collect();
    let arm = realise_unchecked(prior, terms, theta.as_slice()).map_err(step("identified arm"))?;
    let closest_arm =
        realise_unchecked(prior, terms, closest.as_slice()).map_err(step("identified arm"))?;
    let validation = check.run(&arm);
    let validation_closest = check.run(&closest_arm);

    let model = if inconsistent.is_empty() && negative_friction.is_empty() {
        realise(prior, terms, theta.as_slice()).map_err(|e| Refusal::Invalid(e.to_string()))
    } else {
        let names = terms.names();
        let mut parts: Vec<String> = inconsistent
            .iter()
            .map(|(j, why)| format!("link {} ({}): {why}", j + 1, prior.links[*j].name))
            .collect();
        parts.extend(negative_friction.iter().map(|&(i, k)| {
            format!(
                "joint {} ({}): negative {}",
                i + 1,
                prior.joints[i].name,
                names[k]
            )
        }));
        if let CompletionOutcome::Failed(why) = &completion {
            parts.push(why.clone());
        }
        Err(Refusal::Inconsistent(parts))
    };
    Ok(DynamicsIdentReport {
        terms,
        base,
        estimate: est,
        run,
        closest,
        closest_inconsistent,
        completion,
        theta,
        inconsistent,
        negative_friction,
        validation,
        validation_closest,
        model,
    })
}

/// The unit of a base parameter from the name of the full parameter it keeps
/// (`kg`, `kg*m`, `kg*m^2`, `N*m`, `N*m*s/rad`).
pub fn base_parameter_unit(name: &str) -> &'static str {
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

/// The tip and locked joints of a loaded file, as the robot file's header says them.
fn origin(report: &LoadReport) -> String {
    let mut origin = format!("Tip: {}", report.tip);
    if let Some(root) = &report.root {
        origin.push_str(&format!(" (chain from the root link {root})"));
    }
    origin.push('.');
    if report.locked.is_empty() {
        origin.push_str("\nLocked joints: none.");
        return origin;
    }
    let locked: Vec<String> = report
        .locked
        .iter()
        .map(|l| {
            let unit = match l.kind {
                Some(JointKind::Prismatic) => " m",
                Some(JointKind::Revolute) => " rad",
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
    origin
}

impl DynamicsIdentReport {
    /// Whether the identified parameters are physical (every link, every friction
    /// coefficient non-negative).
    pub fn physically_consistent(&self) -> bool {
        self.inconsistent.is_empty() && self.negative_friction.is_empty()
    }

    /// The simulated run's largest base-parameter error,
    /// `max_k |β̂_k − β_k| / max(|β_k|, 1)`, when the truth is representable.
    pub fn largest_base_parameter_error(&self) -> Option<f64> {
        let RunReport::Simulated {
            true_beta: Some(t), ..
        } = &self.run
        else {
            return None;
        };
        let b = &self.estimate.beta;
        Some(
            (0..b.len())
                .map(|j| (b[j] - t[j]).abs() / t[j].abs().max(1.0))
                .fold(0.0, f64::max),
        )
    }

    /// Joint `i`'s identified friction coefficients (in the order of
    /// [`FrictionTerms::names`]).
    ///
    /// # Panics
    /// If `i` is not a joint of the chain.
    pub fn friction_of(&self, i: usize) -> &[f64] {
        let nf = self.terms.count();
        let off = self.joints() * LINK_PARAMETERS;
        &self.theta.as_slice()[off + i * nf..off + (i + 1) * nf]
    }

    /// Joints of the chain: `theta` holds ten parameters and the friction columns of each.
    pub fn joints(&self) -> usize {
        self.theta.len() / (LINK_PARAMETERS + self.terms.count())
    }

    /// What the validation compared against, in words.
    pub fn validation_target(&self) -> &'static str {
        match self.run {
            RunReport::Recorded { .. } => "the held-out end of the recorded run (measured torques)",
            RunReport::Simulated { .. } => {
                "a random Fourier trajectory not used in the fit (true torques)"
            }
        }
    }

    /// The robot file and (with friction columns) the friction file beside it
    /// ([`friction_path`]), with headers saying where they came from; `None` when
    /// [`DynamicsIdentReport::model`] is a refusal.
    pub fn files(&self, model_path: &Path, from: &FileProvenance<'_>) -> Option<IdentifiedFiles> {
        let arm = self.model.as_ref().ok()?;
        let terms = &self.terms;
        let friction_path = (terms.count() > 0).then(|| friction_path(model_path));
        let completed = match &self.completion {
            CompletionOutcome::Applied { completion, .. } => format!(
                "\nThe full parameters closest to the prior were not physical (links {}); \
                 projected onto physical links with the same base parameters \
                 (largest relative change {:.1e}).",
                self.closest_links(),
                completion.base_change
            ),
            _ => String::new(),
        };
        let friction_line = match &friction_path {
            Some(p) => format!(
                "Friction is not part of the robot format: see {}.",
                p.display()
            ),
            None => "No friction was identified (--friction none).".to_string(),
        };
        let header = format!(
            "Identified by {} from {} ({}).\n{}\n\
             Base parameters: {} of {}; cond(W_B) {:.1}; held-out relative RMS {:.3e}.{completed}\n\
             {friction_line}",
            from.producer,
            from.prior,
            from.data.unwrap_or("a simulated run"),
            origin(from.load),
            self.base.len(),
            self.base.full(),
            self.estimate.condition_number,
            self.validation.relative_rms
        );
        let model_toml = model_to_toml(&arm.model, &header);
        let friction = friction_path.map(|path| {
            let text = self.friction_file(model_path, &arm.model).to_toml(&format!(
                "Joint friction identified by {} with {}.\n\
                 F = Fc sgn(qd) + Fv qd - drop sgn(qd) (1 - exp(-rate |qd|)), \
                 sgn(qd) = tanh(qd / regularisation).",
                from.producer,
                model_path.display()
            ));
            (path, text)
        });
        Some(IdentifiedFiles {
            model_path: model_path.to_path_buf(),
            model_toml,
            friction,
        })
    }

    /// The links (1-based, comma-separated) of the closest parameters that are not physical.
    pub fn closest_links(&self) -> String {
        self.closest_inconsistent
            .iter()
            .map(|(j, _)| (j + 1).to_string())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The friction file of the identified coefficients, for the robot file `model_path`.
    fn friction_file(&self, model_path: &Path, model: &RobotModel) -> JointFrictionFile {
        let terms = &self.terms;
        JointFrictionFile {
            robot: model_path.file_name().map_or_else(
                || model_path.display().to_string(),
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
            joints: (0..model.dof())
                .map(|i| {
                    let mut c = self.friction_of(i).iter().copied();
                    let mut take = |on: bool| if on { c.next() } else { None };
                    JointFrictionEntry {
                        name: model.joints[i].name.clone(),
                        coulomb_nm: take(terms.coulomb).unwrap_or(0.0),
                        viscous_nm_s_per_rad: take(terms.viscous).unwrap_or(0.0),
                        drop_nm: take(terms.exponential_drop.is_some()),
                    }
                })
                .collect(),
        }
    }
}
