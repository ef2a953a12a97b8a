//! The g- and h-functions against central finite differences of forward kinematics, on the
//! PowerCube and on the 7-DOF URDF arm, at random joint values.

mod common;

use fmc_kinematics::{
    Chain, ChainData, Frame, Hessian, compute_hessian, compute_jacobian, forward_kinematics,
    point_hessian, point_jacobian, point_translational_jacobian,
};
use nalgebra::{Matrix3xX, Matrix6xX, Vector3, Vector6};
use proptest::prelude::*;

const H: f64 = 1e-6;

/// Central difference of the pose of a point on `body` w.r.t. joint `j`: linear velocity of
/// the point and the angular velocity (from the rotation log), base frame.
fn fd_point_column(
    chain: &Chain,
    q: &[f64],
    body: usize,
    point: &Vector3<f64>,
    j: usize,
) -> Vector6<f64> {
    let mut data = ChainData::new(chain);
    let mut qp = q.to_vec();
    let mut qm = q.to_vec();
    qp[j] += H;
    qm[j] -= H;
    forward_kinematics(chain, &mut data, &qp);
    let fp = *data.frame(body);
    forward_kinematics(chain, &mut data, &qm);
    let fm = *data.frame(body);
    let dp = (fp.transform_point(point) - fm.transform_point(point)) / (2.0 * H);
    // Angular part: log(R₊ R₋ᵀ) / 2h.
    let e = fm.error_to(&fp);
    let w = Vector3::new(e[3], e[4], e[5]) / (2.0 * H);
    Vector6::new(dp.x, dp.y, dp.z, w.x, w.y, w.z)
}

fn check_jacobian(chain: &Chain, q: &[f64]) -> Result<(), TestCaseError> {
    let mut data = ChainData::new(chain);
    let j = compute_jacobian(chain, &mut data, q).clone();
    let n = chain.dof();
    // Tool point: frame N with the tool offset.
    let tool_point = chain.tool().translation;
    for c in 0..n {
        let fd = fd_point_column(chain, q, n, &tool_point, c);
        let err = (j.column(c) - fd).amax();
        prop_assert!(err < 1e-7, "tool Jacobian column {c}: error {err}");
    }
    Ok(())
}

fn check_point_jacobians(
    chain: &Chain,
    q: &[f64],
    point: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let mut data = ChainData::new(chain);
    forward_kinematics(chain, &mut data, q);
    let mut jb = Matrix6xX::zeros(n);
    let mut jl = Matrix6xX::zeros(n);
    let mut jt = Matrix3xX::zeros(n);
    for body in 0..=n {
        point_jacobian(chain, &data, body, point, Frame::Base, &mut jb);
        point_jacobian(chain, &data, body, point, Frame::Local, &mut jl);
        point_translational_jacobian(chain, &data, body, point, &mut jt);
        let r = data.frame(body).rotation;
        for c in 0..n {
            let fd = fd_point_column(chain, q, body, point, c);
            prop_assert!((jb.column(c) - fd).amax() < 1e-7, "body {body} col {c}");
            prop_assert!((jt.column(c) - fd.fixed_rows::<3>(0)).amax() < 1e-7);
            // Local components rotate back to base components.
            let lin = r * jl.fixed_view::<3, 1>(0, c);
            let ang = r * jl.fixed_view::<3, 1>(3, c);
            prop_assert!((lin - fd.fixed_rows::<3>(0)).amax() < 1e-7);
            prop_assert!((ang - fd.fixed_rows::<3>(3)).amax() < 1e-7);
        }
    }
    Ok(())
}

/// H(i, j) against the central difference of Jacobian column i w.r.t. joint j, for a point
/// on `body` (the tool point when `body == N` and `point` is the tool offset).
fn check_hessian(
    chain: &Chain,
    q: &[f64],
    body: usize,
    point: &Vector3<f64>,
) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let mut data = ChainData::new(chain);
    forward_kinematics(chain, &mut data, q);
    let mut h = Hessian::zeros(n);
    point_hessian(chain, &data, body, point, &mut h);
    let mut jp = Matrix6xX::zeros(n);
    let mut jm = Matrix6xX::zeros(n);
    for j in 0..n {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[j] += H;
        qm[j] -= H;
        forward_kinematics(chain, &mut data, &qp);
        point_jacobian(chain, &data, body, point, Frame::Base, &mut jp);
        forward_kinematics(chain, &mut data, &qm);
        point_jacobian(chain, &data, body, point, Frame::Base, &mut jm);
        for i in 0..n {
            let fd = (jp.column(i) - jm.column(i)) / (2.0 * H);
            let err = (h.get(i, j) - fd).amax();
            prop_assert!(err < 1e-7, "body {body}: H({i}, {j}) error {err}");
        }
    }
    Ok(())
}

/// q̇ᵀHq̇ is the acceleration of the point for q̈ = 0: compare with the second central
/// difference of the point's position along q(t) = q + q̇ t.
fn check_contraction(chain: &Chain, q: &[f64], qd: &[f64]) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let mut data = ChainData::new(chain);
    let hq = compute_hessian(chain, &mut data, q).contract(qd);
    let h = 1e-4;
    let at = |t: f64, data: &mut ChainData| {
        let qt: Vec<f64> = (0..n).map(|i| q[i] + qd[i] * t).collect();
        forward_kinematics(chain, data, &qt).translation
    };
    let p0 = at(0.0, &mut data);
    let pp = at(h, &mut data);
    let pm = at(-h, &mut data);
    let acc = (pp - 2.0 * p0 + pm) / (h * h);
    prop_assert!(
        (hq.fixed_rows::<3>(0) - acc).amax() < 1e-5,
        "q̇ᵀHq̇ {} vs {}",
        hq,
        acc
    );
    Ok(())
}

fn small_point() -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-0.2..0.2f64).prop_map(Vector3::from)
}

fn velocities(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-2.0..2.0f64, n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn powercube_jacobian_matches_fd(q in common::joints_within_limits(&common::powercube(), 1e-3)) {
        check_jacobian(&common::powercube(), &q)?;
    }

    #[test]
    fn redundant7_jacobian_matches_fd(q in common::joints_within_limits(&common::redundant7(), 1e-3)) {
        check_jacobian(&common::redundant7(), &q)?;
    }

    #[test]
    fn powercube_point_jacobians_match_fd(q in common::joints_within_limits(&common::powercube(), 1e-3), p in small_point()) {
        check_point_jacobians(&common::powercube(), &q, &p)?;
    }

    #[test]
    fn redundant7_point_jacobians_match_fd(q in common::joints_within_limits(&common::redundant7(), 1e-3), p in small_point()) {
        check_point_jacobians(&common::redundant7(), &q, &p)?;
    }

    #[test]
    fn powercube_hessian_matches_fd(q in common::joints_within_limits(&common::powercube(), 1e-3), p in small_point(), body in 1usize..=6) {
        let chain = common::powercube();
        check_hessian(&chain, &q, body, &p)?;
        check_hessian(&chain, &q, 6, &chain.tool().translation)?;
    }

    #[test]
    fn redundant7_hessian_matches_fd(q in common::joints_within_limits(&common::redundant7(), 1e-3), p in small_point(), body in 1usize..=7) {
        let chain = common::redundant7();
        check_hessian(&chain, &q, body, &p)?;
        check_hessian(&chain, &q, 7, &chain.tool().translation)?;
    }

    #[test]
    fn hessian_product_is_the_velocity_product_acceleration(
        q in common::joints_within_limits(&common::powercube(), 1e-3),
        qd in velocities(6),
        q7 in common::joints_within_limits(&common::redundant7(), 1e-3),
        qd7 in velocities(7),
    ) {
        check_contraction(&common::powercube(), &q, &qd)?;
        check_contraction(&common::redundant7(), &q7, &qd7)?;
    }

    #[test]
    fn joint_torques_and_twist_power_agree(
        q in common::joints_within_limits(&common::redundant7(), 1e-3),
        qd in velocities(7),
        f in prop::array::uniform6(-10.0..10.0f64),
    ) {
        // Eq. 2-6 is the dual of eq. 2-5: τ·q̇ = F·u̇ for τ = Gᵀ F and u̇ = G q̇.
        let chain = common::redundant7();
        let mut data = ChainData::new(&chain);
        let j = compute_jacobian(&chain, &mut data, &q).clone();
        let f = Vector6::from(f);
        let qd = nalgebra::DVector::from_vec(qd);
        let tau = j.transpose() * f;
        let u = &j * &qd;
        prop_assert!((tau.dot(&qd) - f.dot(&u)).abs() < 1e-9);
    }
}
