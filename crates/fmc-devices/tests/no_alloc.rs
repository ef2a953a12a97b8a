//! Per-sample processing allocates nothing after configuration (DESIGN.md: nothing
//! allocates on the hot path): a counting global allocator armed around `process`.
#![allow(clippy::unwrap_used)]

use fmc_devices::{
    SensorCapacity, Smoothing, ToolLoad, WrenchFrame, WrenchProcessor, WrenchSample,
};
use fmc_math::nalgebra::Vector3;
use fmc_math::{Pose, Wrench};
use fmc_signal::{DeadBand6, DeadBandMode};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn processing_a_sample_does_not_allocate() {
    fmc_testkit::assert_counting();
    let mut p = WrenchProcessor::new();
    p.set_bias(Wrench::new(Vector3::new(0.1, 0.2, 0.3), Vector3::zeros()))
        .unwrap();
    p.set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    p.set_capacity(Some(SensorCapacity::thesis_gamma()));
    p.set_spatial_transform(
        Pose::rot_z(-std::f64::consts::FRAC_PI_2) * Pose::rot_x(std::f64::consts::PI),
    )
    .unwrap();
    p.set_tool_orientation(Pose::from_fixed_angles(0.0, 0.0, 0.0, 0.3, 0.2, 0.1).rotation)
        .unwrap();
    p.set_tool_load(Some(
        ToolLoad::new(1.0, Vector3::new(0.0, 0.0, 0.05)).unwrap(),
    ));
    p.set_dead_band(Some(
        DeadBand6::wrench(1.112, 0.0, DeadBandMode::PassThrough).unwrap(),
    ));
    p.apply_transform(WrenchFrame::BaseAligned);
    let s = WrenchSample::new(
        Wrench::new(Vector3::new(1.0, 2.0, 30.0), Vector3::new(0.1, 0.2, 0.3)),
        1,
    );
    let mut sum = 0.0;
    let allocations = fmc_testkit::allocations_in(|| {
        for _ in 0..1000 {
            sum += p.process(&s).unwrap().wrench.force.z;
        }
    });
    assert!(sum.is_finite());
    assert_eq!(allocations, 0);
}
