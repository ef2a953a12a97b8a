//! Inverse kinematics: damped least squares from random reachable poses, the closed form
//! for the PowerCube cross-checked against it, weights, limits and unreachable targets.

mod common;

use fmc_kinematics::{ChainData, IkError, IkOptions, PowerCubeIk, forward_kinematics, solve_ik};
use fmc_math::Pose;
use nalgebra::{DVector, Vector3};
use proptest::prelude::*;

fn reached_error(chain: &fmc_kinematics::Chain, q: &[f64], target: &Pose) -> (f64, f64) {
    let mut data = ChainData::new(chain);
    let t = *forward_kinematics(chain, &mut data, q);
    let e = t.error_to(target);
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

/// A pose reached with three joints near their limits (shoulder pitch 0.05 rad, forearm
/// roll 0.08 rad, wrist pitch 0.19 rad inside): damped least squares from the generic seed
/// stalls 2.7 cm away, and so did its 30 random restarts before `solve_ik` restarted from
/// the closed form; the closed form reaches it (and other solutions).
#[test]
fn near_joint_limits_the_closed_form_reaches_what_dls_may_miss() {
    let chain = common::powercube();
    let mut data = ChainData::new(&chain);
    let q = [
        -0.5317471672020605,
        -2.0398398399548268,
        -1.5944338756053773,
        -3.0638186917392534,
        -1.9009050789938875,
        0.0,
    ];
    let target = *forward_kinematics(&chain, &mut data, &q);
    let ik = PowerCubeIk::new(&chain).unwrap();
    let sol = ik
        .solve_nearest(&target, &[0.0, -0.3, 0.6, 0.0, 0.5, 0.0])
        .unwrap();
    let (ep, eo) = reached_error(&chain, &sol, &target);
    assert!(ep < 1e-9 && eo < 1e-9, "residual {ep} m {eo} rad");
    assert!(chain.within_limits(&sol));
    // `solve_ik` restarts from the closed form when its first attempt stalls: it reaches
    // the pose too, to its own tolerance.
    let seed = [0.0, -0.3, 0.6, 0.0, 0.5, 0.0];
    let dls = solve_ik(&chain, &mut data, &target, &seed, &IkOptions::default()).unwrap();
    let (ep, eo) = reached_error(&chain, dls.q.as_slice(), &target);
    assert!(ep < 1e-9 && eo < 1e-9, "residual {ep} m {eo} rad");
    assert!(dls.attempts <= 2, "{} attempts", dls.attempts);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    // Poses whose joints lie anywhere up to 0.01 rad inside their limits: the first attempt
    // may stall near several limits at once, the restart from the closed form does not.
    #[test]
    fn dls_reproduces_random_reachable_powercube_poses(q in common::joints_within_limits(&common::powercube(), 0.01)) {
        let chain = common::powercube();
        let mut data = ChainData::new(&chain);
        let target = *forward_kinematics(&chain, &mut data, &q);
        // A fixed, generic seed: not the answer.
        let seed = [0.0, -0.3, 0.6, 0.0, 0.5, 0.0];
        let sol = solve_ik(&chain, &mut data, &target, &seed, &IkOptions::default()).unwrap();
        let (ep, eo) = reached_error(&chain, sol.q.as_slice(), &target);
        prop_assert!(ep < 1e-9 && eo < 1e-9, "residual {ep} m {eo} rad");
        prop_assert!(chain.within_limits(sol.q.as_slice()));
        prop_assert!(sol.position_error <= 1e-9 && sol.orientation_error <= 1e-9);
    }

    #[test]
    fn dls_reproduces_random_reachable_redundant7_poses(q in common::joints_within_limits(&common::redundant7(), 0.05)) {
        let chain = common::redundant7();
        let mut data = ChainData::new(&chain);
        let target = *forward_kinematics(&chain, &mut data, &q);
        let seed = vec![0.1; 7];
        let sol = solve_ik(&chain, &mut data, &target, &seed, &IkOptions::default()).unwrap();
        let (ep, eo) = reached_error(&chain, sol.q.as_slice(), &target);
        prop_assert!(ep < 1e-9 && eo < 1e-9, "residual {ep} m {eo} rad");
        prop_assert!(chain.within_limits(sol.q.as_slice()));
    }

    #[test]
    fn analytic_solutions_reach_the_pose_and_include_the_original(q in common::joints_within_limits(&common::powercube(), 0.05)) {
        let chain = common::powercube();
        let ik = PowerCubeIk::new(&chain).unwrap();
        let mut data = ChainData::new(&chain);
        let target = *forward_kinematics(&chain, &mut data, &q);
        let q6: [f64; 6] = q.clone().try_into().unwrap();
        let sols = ik.solve_all(&target, &q6);
        prop_assert!(!sols.is_empty());
        for s in sols.as_slice() {
            let (ep, eo) = reached_error(&chain, s, &target);
            prop_assert!(ep < 1e-9 && eo < 1e-9);
            prop_assert!(chain.within_limits(s));
        }
        // Away from the wrist singularity the configuration we started from is among them.
        if q[4].abs() > 1e-3 {
            let nearest = ik.solve_nearest(&target, &q6).unwrap();
            let d: f64 = nearest.iter().zip(&q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            prop_assert!(d < 1e-7, "nearest analytic solution differs by {d} rad");
        }
    }

    #[test]
    fn analytic_and_dls_agree_from_a_nearby_seed(q in common::joints_within_limits(&common::powercube(), 0.05)) {
        // Both solvers, started near the same branch, land on the same joint values.
        let chain = common::powercube();
        let ik = PowerCubeIk::new(&chain).unwrap();
        let mut data = ChainData::new(&chain);
        let target = *forward_kinematics(&chain, &mut data, &q);
        let seed: Vec<f64> = q.iter().map(|x| x + 0.05).collect();
        let seed6: [f64; 6] = seed.clone().try_into().unwrap();
        let opts = IkOptions { restarts: 0, ..IkOptions::default() };
        // Away from the wrist singularity (q5 = 0) and the shoulder singularity (wrist
        // centre on axis 1), where the solutions form a continuum and both solvers may
        // legitimately pick different members of it.
        prop_assume!(q[4].abs() > 0.1);
        let wrist = data.frame(4).translation;
        prop_assume!((wrist.x * wrist.x + wrist.y * wrist.y).sqrt() > 0.05);
        if let Ok(dls) = solve_ik(&chain, &mut data, &target, &seed, &opts) {
            let closed = ik.solve_nearest(&target, &seed6).unwrap();
            let d: f64 = closed.iter().zip(dls.q.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            prop_assert!(d < 1e-6, "closed form and DLS differ by {d} rad");
        }
    }
}

#[test]
fn out_of_reach_pose_is_a_clear_error() {
    let chain = common::powercube();
    let mut data = ChainData::new(&chain);
    // The arm reaches at most a₂ + d₄ = 0.6775 m from the shoulder.
    let target = Pose::from_translation(Vector3::new(2.0, 0.0, 0.0));
    let opts = IkOptions {
        restarts: 3,
        ..IkOptions::default()
    };
    let err = solve_ik(&chain, &mut data, &target, &[0.0; 6], &opts).unwrap_err();
    match err {
        IkError::Unreachable { position_error, .. } => assert!(position_error > 1.0),
        other => panic!("unexpected {other:?}"),
    }
    assert!(err.to_string().contains("out of reach"));
    let ik = PowerCubeIk::new(&chain).unwrap();
    assert!(ik.solve_all(&target, &[0.0; 6]).is_empty());
}

#[test]
fn bad_inputs_are_typed_errors() {
    let chain = common::powercube();
    let mut data = ChainData::new(&chain);
    let target = Pose::IDENTITY;
    assert!(matches!(
        solve_ik(&chain, &mut data, &target, &[0.0; 5], &IkOptions::default()),
        Err(IkError::WrongLength {
            expected: 6,
            got: 5,
            ..
        })
    ));
    assert!(matches!(
        solve_ik(
            &chain,
            &mut data,
            &target,
            &[f64::NAN; 6],
            &IkOptions::default()
        ),
        Err(IkError::NotFinite { .. })
    ));
    let mut nan_target = Pose::IDENTITY;
    nan_target.translation.x = f64::INFINITY;
    assert!(matches!(
        solve_ik(
            &chain,
            &mut data,
            &nan_target,
            &[0.0; 6],
            &IkOptions::default()
        ),
        Err(IkError::NotFinite { .. })
    ));
    let opts = IkOptions {
        joint_weights: Some(DVector::from_element(6, -1.0)),
        ..IkOptions::default()
    };
    assert!(matches!(
        solve_ik(&chain, &mut data, &target, &[0.0; 6], &opts),
        Err(IkError::InvalidOption { .. })
    ));
}

#[test]
fn joint_weights_shift_the_redundant_motion() {
    // On the 7-DOF arm, a heavy inverse weight on joint 1 makes it take more of a small
    // move than with equal weights (eq. 5-18 with W⁻¹ = diag(w)).
    let chain = common::redundant7();
    let mut data = ChainData::new(&chain);
    let q0 = vec![0.2, 0.4, -0.1, -1.2, 0.3, 0.8, 0.1];
    let start = *forward_kinematics(&chain, &mut data, &q0);
    let target = Pose::new(
        start.rotation,
        start.translation + Vector3::new(0.0, 0.03, 0.0),
    );
    let plain = solve_ik(
        &chain,
        &mut data,
        &target,
        &q0,
        &IkOptions {
            restarts: 0,
            ..IkOptions::default()
        },
    )
    .unwrap();
    let mut w = DVector::from_element(7, 1.0);
    w[0] = 50.0;
    let weighted = solve_ik(
        &chain,
        &mut data,
        &target,
        &q0,
        &IkOptions {
            restarts: 0,
            joint_weights: Some(w),
            ..IkOptions::default()
        },
    )
    .unwrap();
    let moved = |q: &DVector<f64>| (q[0] - q0[0]).abs();
    assert!(
        moved(&weighted.q) > moved(&plain.q),
        "{} vs {}",
        moved(&weighted.q),
        moved(&plain.q)
    );
}

#[test]
fn wrist_singularity_is_solved_in_closed_form() {
    // q₅ = 0: joints 4 and 6 are aligned; the closed form keeps q₄ from the reference.
    let chain = common::powercube();
    let ik = PowerCubeIk::new(&chain).unwrap();
    let mut data = ChainData::new(&chain);
    let q = [0.4, -0.6, 1.1, 0.7, 0.0, -0.2];
    let target = *forward_kinematics(&chain, &mut data, &q);
    let sols = ik.solve_all(&target, &q);
    assert!(!sols.is_empty());
    for s in sols.as_slice() {
        let (ep, eo) = reached_error(&chain, s, &target);
        assert!(ep < 1e-9 && eo < 1e-9);
    }
}

#[test]
fn closed_form_refuses_other_geometries() {
    let chain = common::redundant7();
    assert!(PowerCubeIk::new(&chain).is_err());
}
