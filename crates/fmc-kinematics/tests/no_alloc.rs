//! Forward kinematics, the Jacobian, the Hessian, point g-/h-functions and an IK step on a
//! prepared `ChainData` allocate nothing: a counting global allocator proves it.

mod common;

use fmc_kinematics::{
    ChainData, Frame, Hessian, IkOptions, PowerCubeIk, compute_hessian, compute_jacobian,
    condition_number, forward_kinematics, ik_step, manipulability, point_hessian, point_jacobian,
    point_translational_jacobian,
};
use nalgebra::{Matrix3xX, Matrix6xX, Vector3};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn kinematics_hot_path_allocates_nothing() {
    fmc_testkit::assert_counting();
    for chain in [common::powercube(), common::redundant7()] {
        let n = chain.dof();
        let mut data = ChainData::new(&chain);
        let mut jb = Matrix6xX::zeros(n);
        let mut jt = Matrix3xX::zeros(n);
        let mut h = Hessian::zeros(n);
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.05 * i as f64).collect();
        let mut qi = q.clone();
        let target = *forward_kinematics(&chain, &mut data, &vec![0.05; n]);
        let options = IkOptions::default();
        let p = Vector3::new(0.01, 0.02, 0.03);
        let allocations = fmc_testkit::allocations_in(|| {
            for _ in 0..100 {
                forward_kinematics(&chain, &mut data, &q);
                compute_jacobian(&chain, &mut data, &q);
                let _ = manipulability(data.jacobian());
                let _ = condition_number(data.jacobian());
                compute_hessian(&chain, &mut data, &q);
                let _ = data.hessian().contract(&qd);
                point_jacobian(&chain, &data, n, &p, Frame::Base, &mut jb);
                point_jacobian(&chain, &data, 2, &p, Frame::Local, &mut jb);
                point_translational_jacobian(&chain, &data, 3, &p, &mut jt);
                point_hessian(&chain, &data, n - 1, &p, &mut h);
                let _ = ik_step(&chain, &mut data, &mut qi, &target, &options);
            }
        });
        assert_eq!(allocations, 0, "{}: kinematics allocated", chain.name());
    }
    let chain = common::powercube();
    let ik = PowerCubeIk::new(&chain).unwrap();
    let mut data = ChainData::new(&chain);
    let target = *forward_kinematics(&chain, &mut data, &[0.1, -0.2, 0.3, 0.4, 0.5, 0.6]);
    let allocations = fmc_testkit::allocations_in(|| {
        for _ in 0..100 {
            let _ = ik.solve_all(&target, &[0.0; 6]);
        }
    });
    assert_eq!(allocations, 0, "closed-form IK allocated");
}
