//! One full position-based force-control cycle allocates nothing (counting allocator).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_control::{
    CompliantControl, PositionForceController, Resolver, SafetyLimits, Supervisor, gains_mm_per_lbf,
};
use fmc_devices::{FtPipeline, Smoothing};
use fmc_math::Wrench;
use fmc_math::nalgebra::{Vector3, Vector6};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn one_control_cycle_allocates_nothing() {
    fmc_testkit::assert_counting();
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
    let sensor = common::ConstSensor {
        seq: 0,
        wrench: Wrench::new(Vector3::new(1.0, -2.0, 3.0), Vector3::zeros()),
        fail: None,
        freeze: false,
    };
    let mut ft = FtPipeline::new(sensor);
    ft.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    let mut arm = common::PerfectArm {
        q: vec![0.1, -0.5, 1.0, 0.2, 0.8, -0.3],
        writes: 0,
        fail: None,
    };
    ctl.step(&mut ft, &mut arm).unwrap();
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..200 {
            ctl.step(&mut ft, &mut arm).unwrap();
        }
    });
    assert_eq!(n, 0, "a control cycle allocated");
}
