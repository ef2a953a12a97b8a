//! The joint-torque regressor of the 6-DOF PowerCube (the row compared with Pinocchio's
//! `computeJointTorqueRegressor` by `cargo xtask bench --vs pinocchio`). Its ratio is taken
//! against the same-run baseline of the dynamics bench (six pose compositions).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr,
    clippy::print_stdout,
    missing_docs
)]

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_ident::{FrictionTerms, RegressorData, joint_torque_regressor};
use fmc_kinematics::Chain;

fn powercube() -> Chain {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/powercube.toml");
    match fmc_model::load(&path) {
        Ok(m) => Chain::from_model(&m),
        Err(e) => panic!("{e}"),
    }
}

fn benches(c: &mut Criterion) {
    let chain = powercube();
    let mut data = RegressorData::new(&chain, FrictionTerms::none());
    let q = [0.3, -0.4, 0.9, 0.2, 0.7, -0.5];
    let qd = [0.5, -0.2, 0.3, 1.0, -0.4, 0.8];
    let qdd = [1.0, 0.5, -0.5, 0.2, 0.1, -1.0];
    c.bench_function("ident/regressor_powercube", |b| {
        b.iter(|| {
            joint_torque_regressor(
                &chain,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
            )[(0, 0)]
        })
    });
}

criterion_group!(ident, benches);
criterion_main!(ident);
