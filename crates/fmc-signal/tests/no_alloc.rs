//! Proves that `push` on every filter, scalar and six-axis, allocates nothing after
//! construction (DESIGN.md "Conventions": nothing allocates on the hot path).
//!
//! A counting global allocator counts allocations made by the current thread while a
//! thread-local flag is armed, so the test harness's other threads cannot interfere.

use fmc_signal::{
    BiasEstimator, BiasEstimator6, DeadBand, DeadBand6, DeadBandMode, FilteredDifferentiator,
    FilteredDifferentiator6, LeastSquaresDifferentiator, LeastSquaresDifferentiator6, LowPass,
    LowPass6, MovingAverage, MovingAverage6, Sample, thesis,
};
use nalgebra::Vector6;

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

const SAMPLES: usize = 10_000;

fn scalar(k: usize) -> f64 {
    ((k * 7919) % 1009) as f64 * 1e-3 - 0.5 + (k as f64 * 1e-3).sin()
}

fn six(k: usize) -> Vector6<f64> {
    Vector6::from_fn(|i, _| scalar(k + 31 * i))
}

/// Pushes `SAMPLES` finite samples, plus a NaN every 1000 (the error path), through
/// `push`, and returns the number of allocations made.
fn run<T: Sample>(sample: fn(usize) -> T, mut push: impl FnMut(T) -> bool) -> usize {
    let nan = T::splat(f64::NAN);
    let mut ok = 0usize;
    let n = fmc_testkit::allocations_in(|| {
        for k in 0..SAMPLES {
            if push(sample(k)) {
                ok += 1;
            }
            if k % 1000 == 0 && push(nan) {
                ok += 1_000_000; // a NaN must be refused
            }
        }
    });
    assert_eq!(
        ok, SAMPLES,
        "every finite sample accepted, every NaN refused"
    );
    n
}

#[test]
fn counter_sees_allocations() {
    // Sanity check of the harness itself.
    let n = fmc_testkit::allocations_in(|| {
        let v: Vec<u8> = Vec::with_capacity(std::hint::black_box(64));
        std::hint::black_box(&v);
    });
    assert!(n >= 1);
}

#[test]
fn moving_average_push_does_not_allocate() {
    let mut f = MovingAverage::<f64>::new(thesis::MOVING_AVERAGE_POINTS).unwrap();
    assert_eq!(run(scalar, |x| f.push(x).is_ok()), 0);
    let mut f6 = MovingAverage6::new(thesis::MOVING_AVERAGE_POINTS).unwrap();
    assert_eq!(run(six, |x| f6.push(x).is_ok()), 0);
    assert_eq!(
        fmc_testkit::allocations_in(|| {
            f.reset();
            f6.reset();
        }),
        0
    );
}

#[test]
fn low_pass_push_does_not_allocate() {
    let mut f = LowPass::<f64>::new(10.0, 1000.0).unwrap();
    assert_eq!(run(scalar, |x| f.push(x).is_ok()), 0);
    let mut f6 = LowPass6::new(10.0, 1000.0).unwrap();
    assert_eq!(run(six, |x| f6.push(x).is_ok()), 0);
}

#[test]
fn dead_band_apply_does_not_allocate() {
    for mode in [DeadBandMode::PassThrough, DeadBandMode::Shifted] {
        let f = DeadBand::<f64>::new(thesis::DEAD_BAND_N, mode).unwrap();
        assert_eq!(run(scalar, |x| f.apply(x).is_ok()), 0);
        let f6 = DeadBand6::wrench(thesis::DEAD_BAND_N, 0.05, mode).unwrap();
        assert_eq!(run(six, |x| f6.apply(x).is_ok()), 0);
    }
}

#[test]
fn differentiators_push_does_not_allocate() {
    let mut f = LeastSquaresDifferentiator::<f64>::new(16, 0.001).unwrap();
    assert_eq!(run(scalar, |x| f.push(x).is_ok()), 0);
    let mut f6 = LeastSquaresDifferentiator6::new(16, 0.001).unwrap();
    assert_eq!(run(six, |x| f6.push(x).is_ok()), 0);
    let mut g = FilteredDifferentiator::<f64>::new(0.01, 0.001).unwrap();
    assert_eq!(run(scalar, |x| g.push(x).is_ok()), 0);
    let mut g6 = FilteredDifferentiator6::new(0.01, 0.001).unwrap();
    assert_eq!(run(six, |x| g6.push(x).is_ok()), 0);
}

#[test]
fn bias_estimator_push_does_not_allocate() {
    // Larger than SAMPLES so every push does work; then a completed one, which ignores.
    let mut f = BiasEstimator::<f64>::new(2 * SAMPLES).unwrap();
    assert_eq!(run(scalar, |x| f.push(x).is_ok()), 0);
    let mut f6 = BiasEstimator6::new(thesis::BIAS_SAMPLES).unwrap();
    assert_eq!(run(six, |x| f6.push(x).is_ok()), 0);
    assert!(f6.is_complete());
    assert_eq!(
        fmc_testkit::allocations_in(|| {
            std::hint::black_box(f6.estimate());
            f6.reset();
        }),
        0
    );
}
