//! Identification of the arm's dynamic parameters on the simulated rigid-body arm with
//! known true parameters: exact recovery without noise, 2 % on a held-out trajectory with
//! sensor noise, the friction coefficients recovered, the physically consistent completion
//! (same base parameters, every link physical) on both fixture robots, and the identified
//! robot file reloads and reproduces the torques.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr,
    clippy::print_stdout,
    missing_docs
)]

use fmc_dynamics::{Friction, FrictionLaw};
use fmc_ident::{
    BaseParameters, Dataset, ExcitationLimits, ExcitationOptions, FourierTrajectory, FrictionTerms,
    IdentifiedArm, LINK_PARAMETERS, SensorNoise, chain_parameters, identify, model_to_toml,
    optimise_excitation, realise_unchecked, simulate_run, validate,
};
use fmc_kinematics::Chain;
use nalgebra::Vector3;

const RATE: f64 = 2.0;
const V_EPS: f64 = 0.05;

fn terms() -> FrictionTerms {
    FrictionTerms {
        regularisation: V_EPS,
        ..FrictionTerms::exponential_drop(RATE)
    }
}

fn prior() -> fmc_model::RobotModel {
    fmc_model::load(&fmc_testkit::fixture("robots/powercube.toml")).expect("fixture")
}

/// The "true" arm: the fixture's links with masses, centres of mass and inertias off by
/// a few to 20 %, and eq. 5-29-form friction on every joint.
fn truth() -> IdentifiedArm {
    let mut m = prior();
    for (j, link) in m.links.iter_mut().enumerate() {
        let f = 1.0 + 0.04 * (j as f64 + 1.0);
        link.mass *= f;
        link.com += Vector3::new(0.01, -0.005 * j as f64, 0.008);
        link.inertia *= 2.0 - f;
    }
    let friction = (0..6)
        .map(|i| {
            Friction::new(FrictionLaw::ExponentialDrop {
                breakaway: 0.3 + 0.05 * i as f64,
                viscous: 0.5 + 0.1 * i as f64,
                drop: 0.1,
                rate: RATE,
            })
            .and_then(|f| f.with_regularisation(V_EPS))
            .expect("friction")
        })
        .collect();
    IdentifiedArm::new(m, friction)
}

fn truth_friction_coefficients() -> Vec<f64> {
    (0..6)
        .flat_map(|i| [0.3 + 0.05 * i as f64, 0.5 + 0.1 * i as f64, 0.1])
        .collect()
}

fn limits(chain: &Chain) -> ExcitationLimits {
    ExcitationLimits::from_chain(chain, 0.1, std::f64::consts::PI, 1.5, 4.0)
}

fn setup() -> (BaseParameters, FourierTrajectory, FourierTrajectory) {
    let chain = Chain::from_model(&prior());
    let base = BaseParameters::find(&chain, terms(), 200, 7).expect("base parameters");
    let options = ExcitationOptions {
        starts: 4,
        iterations: 40,
        samples: 40,
        ..ExcitationOptions::default()
    };
    let lim = limits(&chain);
    let exc = optimise_excitation(&chain, &base, terms(), &lim, &options).expect("excitation");
    assert!(exc.trajectory.within(&lim));
    assert!(exc.condition_number <= exc.initial_condition_number);
    eprintln!(
        "base parameters: {} of {}; cond(W_B) {:.1} (best random start {:.1})",
        base.len(),
        base.full(),
        exc.condition_number,
        exc.initial_condition_number
    );
    let held_out = FourierTrajectory::random(&lim, 0.13, 4, 99);
    (base, exc.trajectory, held_out)
}

#[test]
fn base_parameters_reproduce_the_full_regressor() {
    let chain = Chain::from_model(&prior());
    let base = BaseParameters::find(&chain, terms(), 100, 3).expect("base");
    // Y θ = Y_B β for a random full θ at random states.
    let mut reg = fmc_ident::RegressorData::new(&chain, terms());
    let theta: Vec<f64> = (0..base.full())
        .map(|k| ((k * 37 % 11) as f64 - 5.0) * 0.1)
        .collect();
    let beta = base.project(&theta);
    let mut yb = nalgebra::DMatrix::zeros(6, base.len());
    for s in 0..20 {
        let q: Vec<f64> = (0..6)
            .map(|i| ((s * 7 + i * 3) % 13) as f64 * 0.4 - 2.4)
            .collect();
        let y =
            fmc_ident::joint_torque_regressor(&chain, &mut reg, &q, &[0.7; 6], &[-1.1; 6]).clone();
        base.select_into(&y, &mut yb, 0);
        let full = &y * nalgebra::DVector::from_vec(theta.clone());
        assert!((full - &yb * &beta).amax() < 1e-10);
    }
}

#[test]
fn exact_data_recovers_the_base_parameters_and_torques() {
    let (base, excitation, held_out) = setup();
    let truth = truth();
    let data = Dataset::from_model(&truth, &excitation, excitation.period(), 400);
    let prior = prior();
    let prior_friction = vec![0.0; 18];
    let want = base.project(&chain_parameters(
        &truth.chain,
        &terms(),
        &truth_friction_coefficients(),
    ));
    let id = identify(&prior, &prior_friction, base, terms(), &data).expect("identify");
    let err = (&id.estimate.beta - &want)
        .iter()
        .zip(want.iter())
        .map(|(d, w)| d.abs() / w.abs().max(1.0))
        .fold(0.0, f64::max);
    eprintln!("exact data: largest base-parameter error {err:.2e}");
    assert!(err < 1e-8, "base parameters off by {err:e}");
    let v = validate(&id.arm, &truth, &held_out, held_out.period(), 500);
    eprintln!("exact data: held-out relative RMS {:.2e}", v.relative_rms);
    assert!(v.relative_rms < 1e-8);
}

#[test]
fn noisy_simulated_run_within_two_percent_on_a_held_out_trajectory() {
    let (base, excitation, held_out) = setup();
    let truth = truth();
    let noise = SensorNoise {
        position: 1e-5,
        torque: 0.02,
    };
    let run = simulate_run(
        &truth,
        &excitation,
        2.0 * excitation.period(),
        5e-4,
        400.0,
        40.0,
        noise,
        11,
    )
    .expect("simulated run");
    // Positions at 5 Hz, torques at 30 Hz (the torque steps of Coulomb friction at speed
    // reversals kept where the friction columns put them).
    let data = run
        .to_dataset_filtered(5.0, 30.0, 0.5, 20)
        .expect("dataset");
    let prior = prior();
    let id = identify(&prior, &[0.0; 18], base, terms(), &data).expect("identify");
    let v = validate(&id.arm, &truth, &held_out, held_out.period(), 500);
    eprintln!(
        "noisy run: {} samples, cond {:.1}, joint sigma {:?}, held-out relative RMS {:.4} (per joint {:?})",
        data.len(),
        id.estimate.condition_number,
        id.estimate.joint_sigma,
        v.relative_rms,
        v.joint_relative_rms
    );
    assert!(
        v.relative_rms < 0.02,
        "held-out error {:.4}",
        v.relative_rms
    );
    // Friction: each coefficient within 0.02 N·m (N·m·s/rad) of the truth's (Fc 0.3–0.55,
    // Fv 0.5–1.0, drop 0.1).
    let off = 6 * LINK_PARAMETERS;
    let want_friction = truth_friction_coefficients();
    let friction_error = (0..18)
        .map(|k| (id.theta[off + k] - want_friction[k]).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "noisy run: friction {:?}, largest error {friction_error:.2e}",
        &id.theta.as_slice()[off..]
    );
    assert!(friction_error < 0.02, "friction off by {friction_error}");

    // Every link physical: the closest parameters, or their completion (which keeps the
    // base parameters and the torques).
    eprintln!(
        "noisy run: closest parameters' inconsistent links {:?}; completion {:?}",
        id.closest_inconsistent,
        id.completion
            .as_ref()
            .map(|c| (c.iterations, c.base_change, &c.changed_links)),
    );
    assert!(id.completion_error.is_none(), "{:?}", id.completion_error);
    assert!(id.inconsistent.is_empty(), "{:?}", id.inconsistent);
    if id.closest_inconsistent.is_empty() {
        assert!(id.completion.is_none());
        assert_eq!(id.theta, id.closest);
    } else {
        assert_completion_keeps_the_torques(&id, &prior, terms(), &truth, &held_out);
    }

    // The identified robot file reloads and its inverse dynamics are the identified ones.
    let text = model_to_toml(&id.arm.model, "identified by the test");
    let reloaded = fmc_model::RobotModel::from_toml_str(&text, None).expect("reload");
    let again = IdentifiedArm::new(reloaded, id.arm.friction.clone());
    let same = validate(&again, &id.arm, &held_out, held_out.period(), 200);
    assert!(
        same.relative_rms < 1e-12,
        "reloaded model differs: {:e}",
        same.relative_rms
    );
}

/// The completed parameters have the estimate's base parameters (to 1e-9 relative) and
/// their torques are the closest parameters' (to 1e-9 of the torques), on a held-out
/// trajectory.
fn assert_completion_keeps_the_torques(
    id: &fmc_ident::Identification,
    prior: &fmc_model::RobotModel,
    terms: FrictionTerms,
    truth: &IdentifiedArm,
    held_out: &FourierTrajectory,
) {
    let c = id.completion.as_ref().expect("a completion");
    assert!(c.iterations > 0 && !c.changed_links.is_empty());
    let beta = id.base.project(id.theta.as_slice());
    let change = (0..beta.len())
        .map(|k| (beta[k] - id.estimate.beta[k]).abs() / id.estimate.beta[k].abs().max(1.0))
        .fold(0.0, f64::max);
    assert!(change < 1e-9, "base parameters moved by {change:e}");
    assert!((change - c.base_change).abs() < 1e-12);
    let closest = realise_unchecked(prior, terms, id.closest.as_slice()).expect("closest arm");
    let same = validate(&id.arm, &closest, held_out, held_out.period(), 500);
    assert!(
        same.relative_rms < 1e-9,
        "torques moved by {:e}",
        same.relative_rms
    );
    let before = validate(&closest, truth, held_out, held_out.period(), 500);
    let after = validate(&id.arm, truth, held_out, held_out.period(), 500);
    eprintln!(
        "completion: {} rounds, links changed {:?}, base change {:.1e}; held-out relative RMS \
         {:.4e} before, {:.4e} after",
        c.iterations, c.changed_links, c.base_change, before.relative_rms, after.relative_rms
    );
}

/// The 7-DOF arm (truth = its file, frictionless) identified from a noisy run with a poor
/// prior (inertias a tenth of the truth's): the closest full parameters are not physical;
/// the completion is, with the same torques.
#[test]
fn seven_dof_noisy_run_is_completed_to_a_physical_model() {
    let prior = fmc_model::load(&fmc_testkit::fixture("robots/redundant7.urdf")).expect("fixture");
    let chain = Chain::from_model(&prior);
    let terms = FrictionTerms::none();
    let base = BaseParameters::find(&chain, terms, 200, 1).expect("base parameters");
    let lim = limits(&chain);
    let options = ExcitationOptions {
        starts: 4,
        iterations: 40,
        samples: 40,
        seed: 1,
        ..ExcitationOptions::default()
    };
    let exc = optimise_excitation(&chain, &base, terms, &lim, &options).expect("excitation");
    let frictionless = terms.friction(&[]).expect("friction");
    let truth = IdentifiedArm::new(prior.clone(), vec![frictionless; 7]);
    // A poor prior: the links' inertias a tenth of the truth's. The closest full
    // parameters keep the prior's unidentifiable part, which is then not physical.
    let mut prior = prior;
    for link in &mut prior.links {
        link.inertia *= 0.1;
    }
    let noise = SensorNoise {
        position: 1e-5,
        torque: 0.02,
    };
    let period = exc.trajectory.period();
    let run = simulate_run(
        &truth,
        &exc.trajectory,
        2.0 * period,
        5e-4,
        400.0,
        40.0,
        noise,
        11,
    )
    .expect("simulated run");
    let data = run.to_dataset(5.0, 0.5, 20).expect("dataset");
    let held_out = FourierTrajectory::random(&lim, 0.13, 4, 99);
    let started = std::time::Instant::now();
    let id = identify(&prior, &[], base, terms, &data).expect("identify");
    eprintln!(
        "7-DOF: {} base parameters, identify {:.3} s; closest inconsistent {:?}",
        id.base.len(),
        started.elapsed().as_secs_f64(),
        id.closest_inconsistent
    );
    assert!(
        !id.closest_inconsistent.is_empty(),
        "the closest parameters are physical here"
    );
    assert!(id.completion_error.is_none(), "{:?}", id.completion_error);
    assert!(id.inconsistent.is_empty(), "{:?}", id.inconsistent);
    assert_completion_keeps_the_torques(&id, &prior, terms, &truth, &held_out);
    let v = validate(&id.arm, &truth, &held_out, held_out.period(), 500);
    assert!(
        v.relative_rms < 0.02,
        "held-out error {:.4}",
        v.relative_rms
    );
    // The completed model is a valid robot file.
    let text = model_to_toml(&id.arm.model, "identified by the test");
    fmc_model::RobotModel::from_toml_str(&text, None).expect("reload");
}

/// A completion that cannot exist ends with a clear error within the cap: the flange's
/// `Izz` about its axis is a base parameter on its own (nothing regrouped onto it) and no
/// body has a negative one.
#[test]
fn impossible_base_parameters_end_with_an_error() {
    let prior = prior();
    let chain = Chain::from_model(&prior);
    let terms = FrictionTerms::none();
    let base = BaseParameters::find(&chain, terms, 100, 3).expect("base");
    let theta0 = chain_parameters(&chain, &terms, &[]);
    let izz6 = 5 * LINK_PARAMETERS + 9;
    let row = base
        .base_columns()
        .iter()
        .position(|&c| c == izz6)
        .expect("Izz of link 6 is a base column");
    assert!(!base.names()[row].contains('+'), "{}", base.names()[row]);
    let mut theta = nalgebra::DVector::from_vec(theta0.clone());
    theta[izz6] = -0.01;
    let beta = base.project(theta.as_slice());
    let start = fmc_ident::closest_full_parameters(&base, &theta0, 6, &beta).expect("closest");
    let options = fmc_ident::CompletionOptions {
        max_iterations: 500,
        ..fmc_ident::CompletionOptions::default()
    };
    let err =
        fmc_ident::physically_consistent_parameters(&base, &theta0, 6, &beta, &start, &options)
            .expect_err("no body has these base parameters");
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(msg.contains("500 projection rounds"), "{msg}");
}

/// The friction file written beside an identified robot reads back to the same models;
/// bad files are refused naming the line and the key.
#[test]
fn friction_file_round_trips_and_refuses_bad_input() {
    use fmc_ident::{JointFrictionEntry, JointFrictionFile};
    let file = JointFrictionFile {
        robot: "identified.toml".into(),
        law: "exponential_drop".into(),
        regularisation_rad_s: V_EPS,
        rate_s_per_rad: Some(RATE),
        joints: (0..6)
            .map(|i| JointFrictionEntry {
                name: format!("joint{}", i + 1),
                coulomb_nm: 0.3 + 0.05 * i as f64,
                viscous_nm_s_per_rad: 0.5 + 0.1 * i as f64,
                drop_nm: Some(0.1),
            })
            .collect(),
    };
    let text = file.to_toml("a header\nof two lines");
    let back = JointFrictionFile::from_toml_str(&text, "f.toml").expect("reads back");
    assert_eq!(back, file);
    let want = truth().friction;
    for (got, want) in back.frictions().expect("models").iter().zip(&want) {
        for v in [-2.0, -0.03, 0.0, 0.01, 1.5] {
            assert_eq!(got.torque(v), want.torque(v));
        }
    }
    let bad = text.replacen("viscous_Nm_s_per_rad", "viscous_Nm", 1);
    let err = JointFrictionFile::from_toml_str(&bad, "f.toml")
        .unwrap_err()
        .to_string();
    let line = bad
        .lines()
        .position(|l| l.starts_with("viscous_Nm ="))
        .unwrap()
        + 1;
    assert!(err.starts_with(&format!("f.toml: line {line}: ")), "{err}");
    assert!(err.contains("viscous_Nm"), "{err}");
    let negative = text.replacen("coulomb_Nm = 0.3", "coulomb_Nm = -0.3", 1);
    let err = JointFrictionFile::from_toml_str(&negative, "f.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("joint 1 (joint1)"), "{err}");
    let no_rate = text.replacen("rate_s_per_rad = 2.0\n", "", 1);
    let err = JointFrictionFile::from_toml_str(&no_rate, "f.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("rate_s_per_rad"), "{err}");
}
