//! Identification of the arm's dynamic parameters on the simulated rigid-body arm with
//! known true parameters: exact recovery without noise, 2 % on a held-out trajectory with
//! sensor noise, and the identified robot file reloads and reproduces the torques.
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
    IdentifiedArm, SensorNoise, chain_parameters, identify, model_to_toml, optimise_excitation,
    simulate_run, validate,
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
        50.0,
        2.0,
        noise,
        11,
    )
    .expect("simulated run");
    let data = run.to_dataset(5.0, 0.5, 20).expect("dataset");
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
    eprintln!(
        "noisy run: physically inconsistent links {:?}",
        id.inconsistent
    );
    if !id.inconsistent.is_empty() {
        return;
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
