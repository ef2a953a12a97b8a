//! Per-sample processing allocates nothing after configuration (DESIGN.md: nothing
//! allocates on the hot path): a counting global allocator armed around `process`.
#![allow(unsafe_code)] // implementing GlobalAlloc requires `unsafe impl`
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use fmc_devices::{
    SensorCapacity, Smoothing, ToolLoad, WrenchFrame, WrenchProcessor, WrenchSample,
};
use fmc_math::nalgebra::Vector3;
use fmc_math::{Pose, Wrench};
use fmc_signal::{DeadBand6, DeadBandMode};

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    let _ = ARMED.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call forwards to `System` unchanged; the bookkeeping touches only
// const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn processing_a_sample_does_not_allocate() {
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
    ARMED.with(|a| a.set(true));
    for _ in 0..1000 {
        sum += p.process(&s).unwrap().wrench.force.z;
    }
    ARMED.with(|a| a.set(false));
    assert!(sum.is_finite());
    assert_eq!(COUNT.with(Cell::get), 0);
}
