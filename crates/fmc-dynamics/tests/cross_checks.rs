//! RNEA, CRBA + bias and the influence-coefficient (GKIC) form agree at random states, on
//! the PowerCube and on the 7-DOF URDF arm; the structural properties of M and C hold.
#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

mod common;

use fmc_dynamics::{
    DynamicsData, PointLoad, coriolis_centrifugal, coriolis_matrix, effective_inertia,
    forward_dynamics, gkic_torque, gravity_torques, inertia_power, mass_matrix, rnea,
    rnea_with_tool_load,
};
use fmc_kinematics::{Chain, compute_jacobian};
use fmc_math::Wrench;
use nalgebra::{DVector, Vector3};
use proptest::prelude::*;

fn tol(x: f64) -> f64 {
    1e-9 * (1.0 + x.abs())
}

fn check_all(chain: &Chain, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let mut data = DynamicsData::with_influence_coefficients(chain);
    let tau = rnea(chain, &mut data, q, qd, qdd).clone();
    let m = mass_matrix(chain, &mut data, q).clone();
    let c = coriolis_centrifugal(chain, &mut data, q, qd).clone();
    let g = gravity_torques(chain, &mut data, q).clone();
    let qdd_v = DVector::from_row_slice(qdd);
    let qd_v = DVector::from_row_slice(qd);

    // RNEA = M q̈ + c + g
    let rhs = &m * &qdd_v + &c + &g;
    prop_assert!(
        (&tau - &rhs).amax() < tol(tau.amax()),
        "RNEA vs M q̈ + c + g: {}",
        (&tau - &rhs).amax()
    );

    // CRBA M = GKIC I*
    let istar = effective_inertia(chain, &mut data, q).clone();
    prop_assert!(
        (&m - &istar).amax() < tol(m.amax()),
        "CRBA vs I*: {}",
        (&m - &istar).amax()
    );

    // M symmetric positive definite
    prop_assert!((&m - m.transpose()).amax() < 1e-12);
    prop_assert!(m.clone().cholesky().is_some(), "M is not positive definite");

    // q̇ᵀ P* q̇ = c
    inertia_power(chain, &mut data, q);
    for i in 0..n {
        let mut ci = 0.0;
        for j in 0..n {
            for k in 0..n {
                ci += data.inertia_power(i, j, k) * qd[j] * qd[k];
            }
        }
        prop_assert!(
            (ci - c[i]).abs() < tol(c.amax()),
            "q̇ᵀP*q̇ vs c at {i}: {ci} vs {}",
            c[i]
        );
    }

    // C q̇ = c, and Ṁ − 2C skew with Ṁ by central differences along q̇.
    let cm = coriolis_matrix(chain, &mut data, q, qd).clone();
    prop_assert!((&cm * &qd_v - &c).amax() < tol(c.amax()));
    let h = 1e-6;
    let qp: Vec<f64> = (0..n).map(|i| q[i] + h * qd[i]).collect();
    let qm: Vec<f64> = (0..n).map(|i| q[i] - h * qd[i]).collect();
    let mp = mass_matrix(chain, &mut data, &qp).clone();
    let mm = mass_matrix(chain, &mut data, &qm).clone();
    let mdot = (mp - mm) / (2.0 * h);
    let s = &mdot - 2.0 * &cm;
    prop_assert!(
        (&s + s.transpose()).amax() < 1e-6 * (1.0 + mdot.amax()),
        "Ṁ − 2C not skew: {}",
        (&s + s.transpose()).amax()
    );

    // forward(inverse(q̈)) = q̈
    let back = forward_dynamics(chain, &mut data, q, qd, tau.as_slice())
        .unwrap()
        .clone();
    prop_assert!(
        (&back - &qdd_v).amax() < 1e-8 * (1.0 + qdd_v.amax()),
        "forward(inverse) {}",
        (&back - &qdd_v).amax()
    );

    // GKIC joint torque (eq. 2-15) with gravity = RNEA.
    let mut tau_gkic = DVector::zeros(n);
    gkic_torque(chain, &mut data, q, qd, qdd, &[], &mut tau_gkic);
    prop_assert!(
        (&tau_gkic - &tau).amax() < tol(tau.amax()),
        "GKIC vs RNEA: {}",
        (&tau_gkic - &tau).amax()
    );
    Ok(())
}

fn check_loads(
    chain: &Chain,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    w: [f64; 6],
) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let mut data = DynamicsData::with_influence_coefficients(chain);
    let wrench = Wrench::new(
        Vector3::new(w[0], w[1], w[2]),
        Vector3::new(w[3], w[4], w[5]),
    );
    let plain = rnea(chain, &mut data, q, qd, qdd).clone();
    let loaded = rnea_with_tool_load(chain, &mut data, q, qd, qdd, &wrench).clone();
    // Jᵀ W of the tool point.
    let mut kin = fmc_kinematics::ChainData::new(chain);
    let j = compute_jacobian(chain, &mut kin, q).clone();
    let jt_w = j.transpose() * wrench.to_vector();
    prop_assert!((&loaded - &plain - &jt_w).amax() < tol(loaded.amax()));
    // The same load through eq. 2-15's external-load term at the tool point.
    let load = PointLoad {
        body: n,
        point: chain.tool().translation,
        wrench,
    };
    let mut tau_gkic = DVector::zeros(n);
    gkic_torque(chain, &mut data, q, qd, qdd, &[load], &mut tau_gkic);
    prop_assert!((&tau_gkic - &loaded).amax() < tol(loaded.amax()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn powercube_three_routes_agree(
        q in common::joints_within_limits(&common::powercube(), 1e-3),
        qd in common::velocities(6, 3.0),
        qdd in common::velocities(6, 5.0),
    ) {
        check_all(&common::powercube(), &q, &qd, &qdd)?;
    }

    #[test]
    fn redundant7_three_routes_agree(
        q in common::joints_within_limits(&common::redundant7(), 1e-3),
        qd in common::velocities(7, 3.0),
        qdd in common::velocities(7, 5.0),
    ) {
        check_all(&common::redundant7(), &q, &qd, &qdd)?;
    }

    #[test]
    fn tool_loads_agree_with_the_jacobian_transpose(
        q in common::joints_within_limits(&common::redundant7(), 1e-3),
        qd in common::velocities(7, 2.0),
        qdd in common::velocities(7, 2.0),
        w in prop::array::uniform6(-20.0..20.0f64),
        q6 in common::joints_within_limits(&common::powercube(), 1e-3),
    ) {
        check_loads(&common::redundant7(), &q, &qd, &qdd, w)?;
        check_loads(&common::powercube(), &q6, &qd[..6], &qdd[..6], w)?;
    }
}

#[test]
fn a_single_pendulum_matches_its_textbook_equation() {
    // A one-link arm: mass m with its centre at distance l along x, on a revolute joint
    // about the base y axis, gravity along −z. A positive turn about +y moves x toward −z,
    // so the mass sits at (l cos q, 0, −l sin q) and gravity's moment about +y is
    // (r × F)_y = −x·(−m g) = +m g l cos q. Holding it takes the opposite torque:
    // τ = (I_yy + m l²) q̈ − m g l cos q (no velocity terms for a single axis).
    let text = r#"
        name = "pendulum"
        gravity = [0.0, 0.0, -9.81]
        [[joint]]
        origin = { xyz = [0.0, 0.0, 0.0], rpy = [0.0, 0.0, 0.0] }
        axis = [0.0, 1.0, 0.0]
        [[link]]
        mass = 2.0
        com = [0.5, 0.0, 0.0]
        inertia_diag = [0.001, 0.01, 0.01]
    "#;
    let model = fmc_model::RobotModel::from_toml_str(text, None).unwrap();
    let chain = Chain::from_model(&model);
    let mut data = DynamicsData::new(&chain);
    for (q, qdd) in [(0.0, 0.0), (0.3, 1.0), (-1.0, -2.0)] {
        let tau = rnea(&chain, &mut data, &[q], &[0.7], &[qdd])[0];
        let expected = (0.01 + 2.0 * 0.25) * qdd - 2.0 * 9.81 * 0.5 * q.cos();
        assert!(
            (tau - expected).abs() < 1e-12,
            "q = {q}: {tau} vs {expected}"
        );
    }
    let m = mass_matrix(&chain, &mut data, &[0.4]);
    assert!((m[(0, 0)] - 0.51).abs() < 1e-12);
}

#[test]
fn singular_mass_matrix_and_nan_inputs_are_errors() {
    let text = r#"
        name = "massless"
        [[joint]]
        alpha = 0.0
        [[link]]
        mass = 0.0
    "#;
    let chain = Chain::from_model(&fmc_model::RobotModel::from_toml_str(text, None).unwrap());
    let mut data = DynamicsData::new(&chain);
    assert!(matches!(
        forward_dynamics(&chain, &mut data, &[0.0], &[0.0], &[1.0]),
        Err(fmc_dynamics::DynamicsError::SingularMassMatrix { joint: 0 })
    ));
    let chain = common::powercube();
    let mut data = DynamicsData::new(&chain);
    let mut tau = [0.0; 6];
    tau[3] = f64::NAN;
    assert!(matches!(
        forward_dynamics(&chain, &mut data, &[0.0; 6], &[0.0; 6], &tau),
        Err(fmc_dynamics::DynamicsError::NotFinite {
            what: "tau",
            index: 3
        })
    ));
}
