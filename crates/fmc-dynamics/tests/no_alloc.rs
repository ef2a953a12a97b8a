//! RNEA (and its outward pass), CRBA, forward dynamics, the GKIC arrays, energies and
//! integrator steps allocate nothing on a prepared `DynamicsData`: a counting global
//! allocator proves it.

mod common;

use fmc_dynamics::{
    ArmPlant, DynamicsData, Friction, Rk4, SemiImplicitEuler, coriolis_centrifugal,
    coriolis_matrix, effective_inertia, forward_dynamics, gkic_torque, gravity_torques,
    inertia_power, kinetic_energy, mass_matrix, outward_pass, potential_energy, rnea,
    rnea_with_tool_load,
};
use fmc_math::Wrench;
use nalgebra::DVector;

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn dynamics_hot_path_allocates_nothing() {
    fmc_testkit::assert_counting();
    for chain in [common::powercube(), common::redundant7()] {
        let n = chain.dof();
        let mut data = DynamicsData::with_influence_coefficients(&chain);
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.3 - 0.05 * i as f64).collect();
        let qdd: Vec<f64> = (0..n).map(|i| 0.2 * i as f64).collect();
        let tau = vec![0.5; n];
        let w = Wrench::from_vector(&nalgebra::Vector6::new(1.0, 2.0, 3.0, 0.1, 0.2, 0.3));
        let mut out = DVector::zeros(n);
        let mut plant = ArmPlant::new(&chain);
        plant.set_friction(&vec![Friction::thesis_eq_5_29(); n]);
        let mut rk = Rk4::new(2 * n);
        let mut eu = SemiImplicitEuler::new(n);
        let (mut qs, mut qds) = (q.clone(), qd.clone());
        let mut kin = fmc_kinematics::ChainData::new(&chain);
        fmc_kinematics::forward_kinematics(&chain, &mut kin, &q);
        let mut motion = vec![fmc_dynamics::LinkMotion::default(); n];
        let g = -chain.gravity();
        let allocations = fmc_testkit::allocations_in(|| {
            for _ in 0..50 {
                rnea(&chain, &mut data, &q, &qd, &qdd);
                outward_pass(&chain, &kin, &qd, &qdd, &g, &mut motion);
                rnea_with_tool_load(&chain, &mut data, &q, &qd, &qdd, &w);
                gravity_torques(&chain, &mut data, &q);
                coriolis_centrifugal(&chain, &mut data, &q, &qd);
                mass_matrix(&chain, &mut data, &q);
                let _ = forward_dynamics(&chain, &mut data, &q, &qd, &tau);
                effective_inertia(&chain, &mut data, &q);
                inertia_power(&chain, &mut data, &q);
                coriolis_matrix(&chain, &mut data, &q, &qd);
                gkic_torque(&chain, &mut data, &q, &qd, &qdd, &[], &mut out);
                let _ = kinetic_energy(&chain, &mut data, &q, &qd);
                let _ = potential_energy(&chain, &mut data, &q);
                let _ = plant.set_torques(&tau);
                let _ = rk.step_mechanical(&mut plant, 0.0, &mut qs, &mut qds, 1e-3);
                let _ = eu.step(&mut plant, 0.0, &mut qs, &mut qds, 1e-3);
            }
        });
        assert_eq!(allocations, 0, "{}: dynamics allocated", chain.name());
    }
}
