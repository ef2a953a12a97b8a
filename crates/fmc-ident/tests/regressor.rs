//! The joint-torque regressor against RNEA (plus friction) at random states, random
//! physical links (full inertia tensors, randomly rotated) and random friction
//! coefficients on both fixture robots; no allocation per sample.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr,
    clippy::print_stdout,
    missing_docs
)]

use fmc_dynamics::{DynamicsData, rnea};
use fmc_ident::{
    FrictionTerms, RegressorData, chain_parameters, joint_torque_regressor, link_from_parameters,
    link_parameters,
};
use fmc_kinematics::Chain;
use nalgebra::{DVector, Matrix3, Vector3};
use proptest::prelude::*;

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

fn load(name: &str) -> fmc_model::RobotModel {
    fmc_model::load(&fmc_testkit::fixture(name)).expect("fixture")
}

/// The rotation `exp([w]×)` of a rotation vector (Rodrigues).
fn rotation(w: Vector3<f64>) -> Matrix3<f64> {
    nalgebra::Rotation3::new(w).into_inner()
}

/// The model with each link's inertial parameters replaced by a random physical body:
/// mass 0.5–4.5 kg, centre of mass within 0.2 m, and a full symmetric inertia about the
/// centre of mass `R diag(b + c, a + c, a + b) Rᵀ` (principal moments of a body with
/// second moments `a, b, c > 0`, so they obey the triangle inequality) turned by a random
/// rotation `R`, so `I_xy`, `I_xz`, `I_yz` are not zero.
fn randomised(model: &fmc_model::RobotModel, seed: &[f64]) -> fmc_model::RobotModel {
    let mut m = model.clone();
    for (j, link) in m.links.iter_mut().enumerate() {
        let s = |k: usize| seed[(j * 10 + k) % seed.len()];
        link.mass = 0.5 + 4.0 * s(0).abs();
        link.com = Vector3::new(0.2 * s(1), 0.2 * s(2), 0.2 * s(3));
        let (a, b, c) = (
            0.01 + 0.05 * s(4).abs(),
            0.01 + 0.05 * s(5).abs(),
            0.01 + 0.05 * s(6).abs(),
        );
        let r = rotation(Vector3::new(3.0 * s(7), 3.0 * s(8), 3.0 * s(9)));
        link.inertia =
            r * Matrix3::from_diagonal(&Vector3::new(b + c, a + c, a + b)) * r.transpose();
    }
    m
}

/// Random friction coefficients (Coulomb 0–1 N·m, viscous 0–2 N·m·s/rad, drop 0–0.5 N·m)
/// of every joint from `seed`.
fn random_friction(n: usize, seed: &[f64]) -> Vec<f64> {
    (0..n)
        .flat_map(|i| {
            let s = |k: usize| seed[(i * 3 + k) % seed.len()].abs();
            [s(0), 2.0 * s(1), 0.5 * s(2)]
        })
        .collect()
}

fn check(
    model: &fmc_model::RobotModel,
    friction: &[f64],
    rate: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> f64 {
    let chain = Chain::from_model(model);
    let n = chain.dof();
    let terms = FrictionTerms::exponential_drop(rate);
    let mut reg = RegressorData::new(&chain, terms);
    let theta = DVector::from_vec(chain_parameters(&chain, &terms, friction));
    let tau = joint_torque_regressor(&chain, &mut reg, q, qd, qdd) * &theta;
    let mut data = DynamicsData::new(&chain);
    let want = rnea(&chain, &mut data, q, qd, qdd).clone();
    let mut worst = 0.0_f64;
    for i in 0..n {
        let f = terms
            .friction(&friction[3 * i..3 * i + 3])
            .expect("friction")
            .torque(qd[i]);
        worst = worst.max((tau[i] - want[i] - f).abs() / want.amax().max(1.0));
    }
    worst
}

/// A random model's links really have products of inertia, and remain valid bodies.
fn assert_full_inertias(model: &fmc_model::RobotModel) {
    model.validate().expect("random bodies are physical");
    for link in &model.links {
        let off =
            link.inertia[(0, 1)].abs() + link.inertia[(0, 2)].abs() + link.inertia[(1, 2)].abs();
        assert!(off > 0.0, "{}: diagonal inertia", link.name);
    }
}

type State = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, f64);

/// Joint values, speeds, accelerations, link seeds, friction seeds and the drop's rate.
fn state(n: usize) -> impl Strategy<Value = State> {
    (
        prop::collection::vec(-3.0..3.0_f64, n),
        prop::collection::vec(-3.0..3.0_f64, n),
        prop::collection::vec(-10.0..10.0_f64, n),
        prop::collection::vec(-1.0..1.0_f64, 10 * n),
        prop::collection::vec(-1.0..1.0_f64, 3 * n),
        0.1..5.0_f64,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn regressor_times_parameters_is_rnea_on_the_powercube(
        (q, qd, qdd, p, f, rate) in state(6)
    ) {
        let model = randomised(&load("robots/powercube.toml"), &p);
        assert_full_inertias(&model);
        let friction = random_friction(6, &f);
        prop_assert!(check(&model, &friction, rate, &q, &qd, &qdd) < 1e-10);
    }

    #[test]
    fn regressor_times_parameters_is_rnea_on_the_7dof_arm((q, qd, qdd, p, f, rate) in state(7)) {
        let model = randomised(&load("robots/redundant7.urdf"), &p);
        assert_full_inertias(&model);
        let friction = random_friction(7, &f);
        prop_assert!(check(&model, &friction, rate, &q, &qd, &qdd) < 1e-10);
    }

    #[test]
    fn link_parameters_round_trip(p in prop::collection::vec(-1.0..1.0_f64, 10)) {
        for name in ["robots/powercube.toml", "robots/redundant7.urdf"] {
        let model = randomised(&load(name), &p);
        for link in &model.links {
            let back = link_from_parameters(&link.name, &link_parameters(link));
            prop_assert!((back.mass - link.mass).abs() < 1e-12);
            prop_assert!((back.com - link.com).amax() < 1e-12);
            prop_assert!((back.inertia - link.inertia).amax() < 1e-12);
        }
        }
    }
}

#[test]
fn fixture_parameters_reproduce_rnea() {
    let q = [0.3, -0.4, 0.9, 0.2, 0.7, -0.5];
    let qd = [0.5, -0.2, 0.3, 1.0, -0.4, 0.8];
    let qdd = [1.0, 0.5, -0.5, 0.2, 0.1, -1.0];
    let friction: Vec<f64> = (0..6)
        .flat_map(|i| [0.2 + 0.1 * i as f64, 0.5, 0.1])
        .collect();
    assert!(
        check(
            &load("robots/powercube.toml"),
            &friction,
            0.5,
            &q,
            &qd,
            &qdd
        ) < 1e-12
    );
}

#[test]
fn regressor_allocates_nothing_per_sample() {
    fmc_testkit::assert_counting();
    for name in ["robots/powercube.toml", "robots/redundant7.urdf"] {
        let chain = Chain::from_model(&load(name));
        let n = chain.dof();
        let mut reg = RegressorData::new(&chain, FrictionTerms::exponential_drop(0.5));
        let q = vec![0.3; n];
        let qd = vec![-0.2; n];
        let qdd = vec![1.0; n];
        let count = fmc_testkit::allocations_in(|| {
            for _ in 0..10 {
                let y = joint_torque_regressor(&chain, &mut reg, &q, &qd, &qdd);
                std::hint::black_box(y[(0, 0)]);
            }
        });
        assert_eq!(count, 0, "{name}: the regressor allocated");
    }
}
