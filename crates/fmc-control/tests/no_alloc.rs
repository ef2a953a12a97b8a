//! One full position-based force-control cycle allocates nothing (counting allocator).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn one_control_cycle_allocates_nothing() {
    fmc_testkit::assert_counting();
    let (mut ctl, mut ft, mut arm) = common::compliant_cycle(
        15.0,
        Wrench::new(Vector3::new(1.0, -2.0, 3.0), Vector3::zeros()),
    );
    ctl.step(&mut ft, &mut arm).unwrap();
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..200 {
            ctl.step(&mut ft, &mut arm).unwrap();
        }
    });
    assert_eq!(n, 0, "a control cycle allocated");
}
