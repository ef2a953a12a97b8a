//! One full position-based force-control cycle on the 6-DOF PowerCube: read the arm, FK and
//! Jacobian, read the wrench through the pipeline (bias, 16-point moving average, eq. 4-1
//! transform), compliant law (eq. 4-11), supervisor, DLS resolution, position command.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

fn cycle(c: &mut Criterion) {
    let (mut ctl, mut ft, mut arm) = common::compliant_cycle(
        15.0,
        Wrench::new(Vector3::new(0.0, 0.0, 22.0), Vector3::zeros()),
    );
    c.bench_function("position_force_cycle_6dof", |b| {
        b.iter(|| {
            // Keep the arm in a fixed neighbourhood so every iteration does the same work.
            arm.q.copy_from_slice(&common::CYCLE_POSE);
            std::hint::black_box(ctl.step(&mut ft, &mut arm).unwrap());
        })
    });
}

criterion_group!(benches, cycle);
criterion_main!(benches);
