//! Energy conservation of free simulations: with no friction the kinetic energy (no
//! gravity) or the total energy (with gravity) stays constant up to the integrator's
//! error. Run with `--nocapture` to see the measured drift per second.
#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

mod common;

use fmc_dynamics::{ArmPlant, Rk4, SemiImplicitEuler, kinetic_energy, potential_energy};
use fmc_kinematics::Chain;

/// Integrates a free motion for `seconds` at step `dt` and returns the largest energy
/// deviation and the drift per second (change over the run / duration), both relative to
/// the peak kinetic energy of the run (energy is sampled every 10 steps).
fn drift(chain: &Chain, q0: &[f64], qd0: &[f64], seconds: f64, dt: f64, rk4: bool) -> (f64, f64) {
    let n = chain.dof();
    let mut plant = ArmPlant::new(chain);
    plant.set_torques(&vec![0.0; n]).unwrap();
    let (mut q, mut qd) = (q0.to_vec(), qd0.to_vec());
    let energy = |plant: &mut ArmPlant<&Chain>, q: &[f64], qd: &[f64]| {
        let d = plant.data_mut();
        kinetic_energy(chain, d, q, qd) + potential_energy(chain, d, q)
    };
    let e0 = energy(&mut plant, &q, &qd);
    let mut peak_ke = kinetic_energy(chain, plant.data_mut(), &q, &qd).max(1e-9);
    let mut rk = Rk4::new(2 * n);
    let mut eu = SemiImplicitEuler::new(n);
    let steps = (seconds / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        if rk4 {
            rk.step_mechanical(&mut plant, t, &mut q, &mut qd, dt)
                .unwrap();
        } else {
            eu.step(&mut plant, t, &mut q, &mut qd, dt).unwrap();
        }
        if k % 10 == 9 {
            peak_ke = peak_ke.max(kinetic_energy(chain, plant.data_mut(), &q, &qd));
            worst = worst.max((energy(&mut plant, &q, &qd) - e0).abs());
        }
    }
    let e1 = energy(&mut plant, &q, &qd);
    (worst / peak_ke, ((e1 - e0) / peak_ke).abs() / seconds)
}

#[test]
fn kinetic_energy_is_conserved_without_gravity_rk4_1khz() {
    for name in ["powercube.toml", "redundant7.urdf"] {
        let chain = common::without_gravity(name);
        let n = chain.dof();
        let q0: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
        let qd0: Vec<f64> = (0..n).map(|i| 1.0 - 0.25 * i as f64).collect();
        let (worst, per_s) = drift(&chain, &q0, &qd0, 2.0, 1e-3, true);
        println!(
            "{name}: RK4 1 kHz, no gravity: max |ΔKE|/KE_peak = {worst:.3e}, drift {per_s:.3e} /s"
        );
        assert!(worst < 1e-8, "{name}: kinetic energy drift {worst}");
    }
}

#[test]
fn total_energy_is_conserved_with_gravity_rk4_1khz() {
    for name in ["powercube.toml", "redundant7.urdf"] {
        let chain = common::fixture_chain(name);
        let n = chain.dof();
        let q0: Vec<f64> = (0..n).map(|i| 0.4 - 0.15 * i as f64).collect();
        let qd0: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
        let (worst, per_s) = drift(&chain, &q0, &qd0, 2.0, 1e-3, true);
        println!(
            "{name}: RK4 1 kHz, gravity: max |ΔE|/KE_peak = {worst:.3e}, drift {per_s:.3e} /s"
        );
        assert!(worst < 1e-6, "{name}: total energy drift {worst}");
    }
}

#[test]
fn semi_implicit_euler_energy_stays_bounded() {
    let chain = common::without_gravity("powercube.toml");
    let q0 = [0.3, 0.2, 0.1, 0.0, -0.1, -0.2];
    let qd0 = [1.0, 0.75, 0.5, 0.25, 0.0, -0.25];
    let (worst, per_s) = drift(&chain, &q0, &qd0, 2.0, 1e-3, false);
    println!(
        "powercube: semi-implicit Euler 1 kHz: max |ΔKE|/KE_peak = {worst:.3e}, drift {per_s:.3e} /s"
    );
    assert!(worst < 2e-2, "semi-implicit Euler energy error {worst}");
}
