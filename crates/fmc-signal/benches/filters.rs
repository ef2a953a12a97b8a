//! Per-sample cost of the six-axis filters (one `push` each).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_signal::{
    BiasEstimator6, DeadBand6, DeadBandMode, FilteredDifferentiator6, LeastSquaresDifferentiator6,
    LowPass6, MovingAverage6, thesis,
};
use nalgebra::Vector6;

fn sample(k: u64) -> Vector6<f64> {
    let s = (k % 97) as f64 * 0.01;
    Vector6::new(s, -s, 0.5 * s, 0.01 * s, 0.0, -0.02 * s)
}

fn benches(c: &mut Criterion) {
    let mut k = 0u64;
    if let Ok(mut f) = MovingAverage6::new(thesis::MOVING_AVERAGE_POINTS) {
        c.bench_function("moving_average6_16/push", |b| {
            b.iter(|| {
                k += 1;
                black_box(f.push(black_box(sample(k))))
            })
        });
    }
    if let Ok(mut f) = LowPass6::new(10.0, 1000.0) {
        c.bench_function("low_pass6/push", |b| {
            b.iter(|| {
                k += 1;
                black_box(f.push(black_box(sample(k))))
            })
        });
    }
    if let Ok(f) = DeadBand6::wrench(thesis::DEAD_BAND_N, 0.0, DeadBandMode::PassThrough) {
        c.bench_function("dead_band6/apply", |b| {
            b.iter(|| {
                k += 1;
                black_box(f.apply(black_box(sample(k))))
            })
        });
    }
    if let Ok(mut f) = LeastSquaresDifferentiator6::new(16, 0.001) {
        c.bench_function("ls_differentiator6_16/push", |b| {
            b.iter(|| {
                k += 1;
                black_box(f.push(black_box(sample(k))))
            })
        });
    }
    if let Ok(mut f) = FilteredDifferentiator6::new(0.01, 0.001) {
        c.bench_function("filtered_differentiator6/push", |b| {
            b.iter(|| {
                k += 1;
                black_box(f.push(black_box(sample(k))))
            })
        });
    }
    if let Ok(mut f) = BiasEstimator6::new(usize::MAX) {
        c.bench_function("bias_estimator6/push", |b| {
            b.iter(|| {
                k += 1;
                black_box(f.push(black_box(sample(k))))
            })
        });
    }
}

criterion_group!(filters, benches);
criterion_main!(filters);
