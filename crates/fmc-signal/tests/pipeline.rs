//! The thesis's F/T signal chain (sections 3.1.2.2 and 4.2) on a synthetic six-axis
//! stream, composed generically through the `Filter` trait.

use fmc_signal::{
    BiasEstimator6, DeadBand6, DeadBandMode, Filter, MovingAverage6, SignalError, SplitMix64,
    thesis,
};
use nalgebra::Vector6;

/// Deterministic pseudo-noise in [-amp, amp]: uniform deviates of the generator seeded
/// with the sample index.
fn noise(k: usize, amp: f64) -> Vector6<f64> {
    let mut rng = SplitMix64::new(k as u64);
    Vector6::from_fn(|_, _| amp * (2.0 * rng.uniform() - 1.0))
}

/// Runs `x` through each filter of `chain` in turn.
fn run_chain(
    chain: &mut [&mut dyn Filter<Vector6<f64>>],
    x: Vector6<f64>,
) -> Result<Vector6<f64>, SignalError> {
    chain.iter_mut().try_fold(x, |v, f| f.push(v))
}

#[test]
fn bias_average_dead_band_chain() {
    let tare = Vector6::new(0.4, -0.3, -9.8, 0.02, -0.15, 0.001);
    let mut bias = BiasEstimator6::new(thesis::BIAS_SAMPLES).unwrap();
    let mut k = 0;
    let est = loop {
        if let fmc_signal::BiasProgress::Complete(e) = bias.push(tare + noise(k, 0.05)).unwrap() {
            break e;
        }
        k += 1;
    };
    assert_eq!(est.samples, 100);
    assert!(est.is_steady(Vector6::repeat(0.05)));

    let mut ma = MovingAverage6::new(thesis::MOVING_AVERAGE_POINTS).unwrap();
    let mut db = DeadBand6::wrench(thesis::DEAD_BAND_N, 0.0, DeadBandMode::PassThrough).unwrap();

    // Unloaded: sensor noise alone never leaves the force dead band -> no jitter.
    for k in 0..500 {
        let out = run_chain(
            &mut [&mut ma, &mut db],
            est.subtract(tare + noise(1000 + k, 0.05)),
        )
        .unwrap();
        for i in 0..3 {
            assert_eq!(out[i], 0.0, "sample {k} axis {i}");
        }
    }

    // A 2 lbf push on z passes through the thesis dead band unchanged once averaged.
    let f = Vector6::new(
        0.0,
        0.0,
        2.0 * thesis::DEAD_BAND_N / thesis::DEAD_BAND_LBF,
        0.0,
        0.0,
        0.0,
    );
    let mut out = Vector6::zeros();
    for k in 0..thesis::MOVING_AVERAGE_POINTS {
        out = run_chain(
            &mut [&mut ma, &mut db],
            est.subtract(tare + f + noise(5000 + k, 0.05)),
        )
        .unwrap();
    }
    assert!((out[2] - f[2]).abs() < 0.05, "{}", out[2]);
    assert_eq!(out[0], 0.0);

    // A NaN reading stops the chain at the first filter and leaves it intact.
    let before = ma.value();
    let bad = Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        run_chain(&mut [&mut ma, &mut db], bad),
        Err(SignalError::NonFinite { axis: 1, .. })
    ));
    assert_eq!(ma.value(), before);

    // Reset through the trait.
    for f in [&mut ma as &mut dyn Filter<Vector6<f64>>, &mut db] {
        f.reset();
    }
    assert!(ma.is_empty());
}

#[test]
fn errors_display_parameter_and_value() {
    let e = MovingAverage6::new(0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "`window` = 0 is too small: it must be at least 1"
    );
    let e = fmc_signal::LowPass6::new(600.0, 1000.0).unwrap_err();
    assert!(
        e.to_string().contains("cutoff_hz") && e.to_string().contains("600"),
        "{e}"
    );
    let e = DeadBand6::uniform(-1.0, DeadBandMode::Shifted).unwrap_err();
    assert!(
        e.to_string().contains("width") && e.to_string().contains("-1"),
        "{e}"
    );
}
