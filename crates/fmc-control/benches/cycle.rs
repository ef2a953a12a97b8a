//! One full position-based force-control cycle on the 6-DOF PowerCube: read the arm, FK and
//! Jacobian, read the wrench through the pipeline (bias, 16-point moving average, eq. 4-1
//! transform), compliant law (eq. 4-11), supervisor, DLS resolution, position command.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_control::{
    CompliantControl, PositionForceController, Resolver, SafetyLimits, Supervisor, gains_mm_per_lbf,
};
use fmc_devices::{FtPipeline, Smoothing};
use fmc_math::Wrench;
use fmc_math::nalgebra::{Vector3, Vector6};

fn cycle(c: &mut Criterion) {
    let chain = common::powercube();
    let limits: Vec<_> = (0..6).map(|i| chain.limits_of(i)).collect();
    let law = CompliantControl::new(
        gains_mm_per_lbf([0.01, 0.01, 0.01]),
        Vector6::new(0.0, 0.0, 22.0, 0.0, 0.0, 0.0),
    )
    .unwrap();
    let sup = Supervisor::new(SafetyLimits::thesis_defaults(limits)).unwrap();
    let mut ctl =
        PositionForceController::new(chain, law, Resolver::dls_default(6), sup, 1.0 / 15.0)
            .unwrap();
    let mut ft = FtPipeline::new(common::ConstSensor {
        seq: 0,
        wrench: Wrench::new(Vector3::new(0.0, 0.0, 22.0), Vector3::zeros()),
        fail: None,
        freeze: false,
    });
    ft.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    let mut arm = common::PerfectArm {
        q: vec![0.1, -0.5, 1.0, 0.2, 0.8, -0.3],
        writes: 0,
        fail: None,
    };
    c.bench_function("position_force_cycle_6dof", |b| {
        b.iter(|| {
            // Keep the arm in a fixed neighbourhood so every iteration does the same work.
            arm.q.copy_from_slice(&[0.1, -0.5, 1.0, 0.2, 0.8, -0.3]);
            std::hint::black_box(ctl.step(&mut ft, &mut arm).unwrap());
        })
    });
}

criterion_group!(benches, cycle);
criterion_main!(benches);
