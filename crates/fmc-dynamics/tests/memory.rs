//! The dynamics workspace grows as N²; the N³ influence-coefficient arrays exist only in a
//! workspace made by `DynamicsData::with_influence_coefficients` (`DynamicsData::heap_bytes`
//! measures both).

#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

use fmc_dynamics::{DynamicsData, inertia_power, mass_matrix, rnea};
use fmc_kinematics::Chain;

fn chain(n: usize) -> Chain {
    let mut s = String::from("name = \"long\"\n");
    for i in 0..n {
        s += &format!("[[joint]]\nname = \"j{i}\"\na = 0.1\nalpha_deg = 90.0\n");
    }
    for _ in 0..n {
        s += "[[link]]\nmass = 1.0\ncom = [0.05, 0.0, 0.0]\ninertia_diag = [0.01, 0.01, 0.01]\n";
    }
    Chain::from_model(&fmc_model::RobotModel::from_toml_str(&s, None).unwrap())
}

fn bytes_of(f: impl FnOnce() -> DynamicsData) -> usize {
    f().heap_bytes()
}

#[test]
fn the_plain_workspace_grows_as_n_squared() {
    let (c32, c64) = (chain(32), chain(fmc_model::MAX_JOINTS));
    let small = bytes_of(|| DynamicsData::new(&c32));
    let large = bytes_of(|| DynamicsData::new(&c64));
    assert!(large < 2 << 20, "64 joints: {large} bytes");
    let ratio = large as f64 / small as f64;
    assert!(ratio < 4.5, "doubling N multiplied memory by {ratio}");
    let mut data = DynamicsData::new(&c64);
    assert!(!data.has_influence_coefficients());
    let q = vec![0.1; 64];
    rnea(&c64, &mut data, &q, &q, &q);
    mass_matrix(&c64, &mut data, &q);
    assert!(data.mass_matrix()[(0, 0)].is_finite());
}

#[test]
fn the_influence_coefficients_are_n_cubed_and_opt_in() {
    let c64 = chain(fmc_model::MAX_JOINTS);
    let plain = bytes_of(|| DynamicsData::new(&c64));
    let full = bytes_of(|| DynamicsData::with_influence_coefficients(&c64));
    // 6 N³ (h-functions) + N³ (P*) doubles.
    let cubed = 7 * 64 * 64 * 64 * 8;
    assert!(full >= plain + cubed, "{full} vs {plain} + {cubed}");
    assert!(full < plain + cubed + (1 << 20), "{full}");
}

#[test]
#[should_panic(expected = "DynamicsData::with_influence_coefficients")]
fn the_power_array_needs_the_opt_in() {
    let c = chain(3);
    let mut data = DynamicsData::new(&c);
    inertia_power(&c, &mut data, &[0.0; 3]);
}
