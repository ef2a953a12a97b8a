//! RNEA's outward pass against finite differences of forward kinematics along a
//! trajectory `q(t) = q₀ + q̇₀ t + ½ q̈ t²`: the angular velocity from the rotation's rate,
//! the angular acceleration from the angular velocity's rate, the origin acceleration from
//! the second difference of the origin; on revolute chains and on a chain with prismatic
//! joints. A base acceleration adds to every origin's acceleration unchanged.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;

use fmc_dynamics::{LinkMotion, outward_pass};
use fmc_kinematics::{Chain, ChainData, forward_kinematics};
use fmc_model::JointKind;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

/// The 7-DOF fixture with its joints 3 and 7 made prismatic (along the same axes, within
/// ±0.2 m): a chain with sliding joints between and after turning ones.
fn prismatic_chain() -> Chain {
    let mut model = fmc_model::load(&common::fixture("redundant7.urdf")).expect("fixture");
    for j in [2, 6] {
        model.joints[j].kind = JointKind::Prismatic;
        model.joints[j].offset = 0.0;
        if let Some(limits) = model.joints[j].limits.as_mut() {
            (limits.min, limits.max) = (-0.2, 0.2);
        }
    }
    Chain::from_model(&model)
}

/// `q(t)` of the trajectory.
fn at(q: &[f64], qd: &[f64], qdd: &[f64], t: f64) -> (Vec<f64>, Vec<f64>) {
    let pos = (0..q.len())
        .map(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t)
        .collect();
    let vel = (0..q.len()).map(|i| qd[i] + qdd[i] * t).collect();
    (pos, vel)
}

fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    )
}

fn check(chain: &Chain, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let h = 1e-4;
    let zero = Vector3::zeros();
    let mut kin = ChainData::new(chain);
    let run = |kin: &mut ChainData, t: f64, base: &Vector3<f64>| {
        let (qt, qdt) = at(q, qd, qdd, t);
        forward_kinematics(chain, kin, &qt);
        let mut m = vec![LinkMotion::default(); n];
        outward_pass(chain, kin, &qdt, qdd, base, &mut m);
        let frames: Vec<_> = (0..n).map(|j| *kin.frame(j + 1)).collect();
        (m, frames)
    };
    let (m0, f0) = run(&mut kin, 0.0, &zero);
    let (mp, fp) = run(&mut kin, h, &zero);
    let (mm, fm) = run(&mut kin, -h, &zero);
    for j in 0..n {
        let r0 = f0[j].rotation.matrix();
        let rdot = (fp[j].rotation.matrix() - fm[j].rotation.matrix()) / (2.0 * h);
        let omega = vee(&(rdot * r0.transpose()));
        let omega_dot = (mp[j].omega - mm[j].omega) / (2.0 * h);
        let acc = (fp[j].translation - 2.0 * f0[j].translation + fm[j].translation) / (h * h);
        let scale = 1.0 + m0[j].omega.norm() + m0[j].omega_dot.norm() + m0[j].acc_origin.norm();
        prop_assert!(
            (omega - m0[j].omega).norm() < 1e-6 * scale,
            "body {}: ω {} vs {}",
            j + 1,
            m0[j].omega,
            omega
        );
        prop_assert!(
            (omega_dot - m0[j].omega_dot).norm() < 1e-6 * scale,
            "body {}: ω̇ {} vs {}",
            j + 1,
            m0[j].omega_dot,
            omega_dot
        );
        prop_assert!(
            (acc - m0[j].acc_origin).norm() < 1e-4 * scale,
            "body {}: a {} vs {}",
            j + 1,
            m0[j].acc_origin,
            acc
        );
    }
    let g = Vector3::new(0.3, -1.2, 9.81);
    let (mg, _) = run(&mut kin, 0.0, &g);
    for j in 0..n {
        prop_assert_eq!(mg[j].omega, m0[j].omega);
        prop_assert_eq!(mg[j].omega_dot, m0[j].omega_dot);
        prop_assert!((mg[j].acc_origin - m0[j].acc_origin - g).norm() < 1e-12);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn powercube_outward_pass_is_the_rate_of_forward_kinematics(
        q in common::joints_within_limits(&common::powercube(), 0.05),
        qd in common::velocities(6, 2.0),
        qdd in common::velocities(6, 5.0),
    ) {
        check(&common::powercube(), &q, &qd, &qdd)?;
    }

    #[test]
    fn redundant7_outward_pass_is_the_rate_of_forward_kinematics(
        q in common::joints_within_limits(&common::redundant7(), 0.05),
        qd in common::velocities(7, 2.0),
        qdd in common::velocities(7, 5.0),
    ) {
        check(&common::redundant7(), &q, &qd, &qdd)?;
    }

    #[test]
    fn a_prismatic_joint_outward_pass_is_the_rate_of_forward_kinematics(
        q in common::joints_within_limits(&prismatic_chain(), 0.005),
        qd in common::velocities(7, 1.0),
        qdd in common::velocities(7, 3.0),
    ) {
        check(&prismatic_chain(), &q, &qd, &qdd)?;
    }
}
