//! Shared fixtures of the kinematics tests.
#![allow(dead_code, clippy::expect_used)]

use std::path::PathBuf;

use fmc_kinematics::Chain;
use proptest::prelude::*;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/robots")
        .join(name)
}

pub fn powercube() -> Chain {
    Chain::from_model(&fmc_model::load(&fixture("powercube.toml")).expect("PowerCube fixture"))
}

pub fn redundant7() -> Chain {
    Chain::from_model(&fmc_model::load(&fixture("redundant7.urdf")).expect("7-DOF fixture"))
}

/// Joint values drawn uniformly within the limits (or ±π for unlimited joints), with a
/// margin so finite differences stay inside.
pub fn joints_within_limits(chain: &Chain, margin: f64) -> impl Strategy<Value = Vec<f64>> {
    let ranges: Vec<_> = (0..chain.dof())
        .map(|i| {
            let (lo, hi) = chain.limits_of(i);
            let lo = lo.max(-std::f64::consts::PI) + margin;
            let hi = hi.min(std::f64::consts::PI) - margin;
            lo..hi
        })
        .collect();
    ranges
}

/// The model of a fixture with gravity switched off.
pub fn without_gravity(name: &str) -> Chain {
    let mut m = fmc_model::load(&fixture(name)).expect("fixture");
    m.gravity = nalgebra::Vector3::zeros();
    Chain::from_model(&m)
}

pub fn velocities(n: usize, max: f64) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-max..max, n)
}

pub fn fixture_chain(name: &str) -> Chain {
    Chain::from_model(&fmc_model::load(&fixture(name)).expect("fixture"))
}
