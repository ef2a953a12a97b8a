//! Filters and estimators on sample streams.
//!
//! This crate knows signals, not robots: every filter works on a scalar `f64` or on a
//! fixed-size vector `nalgebra::SVector<f64, N>` through the [`Sample`] trait, and the
//! six-axis aliases ([`MovingAverage6`], [`LowPass6`], ...) are the `Vector6<f64>` wrench
//! `[Fx Fy Fz τx τy τz]` versions (the `Wrench` of `fmc-math` converts to and from
//! `Vector6`). It depends on no other fmc crate.
//!
//! * [`BiasEstimator`]: per-axis mean and standard deviation of the first N readings — the
//!   F/T sensor bias of thesis section 3.1.2.2 (about 100 readings).
//! * [`MovingAverage`]: N-point moving average — the 16-point F/T filter of section 3.1.2.2.
//! * [`DeadBand`]: per-axis dead band — the 0.25 lbf "minimum force input required to
//!   initiate motion" of section 4.2, in the thesis's discontinuous form
//!   ([`DeadBandMode::PassThrough`]) or a continuous one ([`DeadBandMode::Shifted`]).
//! * [`LowPass`]: first-order low-pass with an exactly discretised pole.
//! * [`LeastSquaresDifferentiator`] and [`FilteredDifferentiator`]: derivatives of noisy
//!   signals with stated lag and noise gain (the noisy acceleration of section 4.2).
//! * [`SplitMix64`] ([`noise`]): the seeded generator behind every simulated noise stream
//!   (uniform and Gaussian deviates), deterministic on every platform.
//!
//! Common behaviour:
//!
//! * Every constructor validates its parameters and returns [`SignalError`] naming the
//!   parameter and the value.
//! * Every `push` refuses a sample with a NaN or infinite component with
//!   [`SignalError::NonFinite`] and leaves the filter's state unchanged, so one bad sensor
//!   reading never poisons a running sum; nothing panics on data.
//! * Buffers are allocated once, in the constructor; `push` never allocates (an
//!   integration test proves it with a counting global allocator), so the filters may run
//!   in a control cycle.
//! * Filters with a single input and output implement [`Filter`], so they can be chained
//!   generically.
//!
//! The thesis's F/T pipeline (section 3.1.2.2 and 4.2): bias over 100 readings, subtract,
//! 16-point moving average, 0.25 lbf (1.112 N) dead band:
//!
//! ```
//! use fmc_signal::{thesis, BiasEstimator6, BiasProgress, DeadBand6, DeadBandMode, MovingAverage6};
//! use nalgebra::Vector6;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // Deterministic stand-in for sensor noise (±0.05 N, ±0.002 N·m).
//! let noise = |k: usize| {
//!     let s = ((k * 7919) % 101) as f64 / 100.0 - 0.5;
//!     Vector6::new(0.1 * s, -0.1 * s, 0.08 * s, 0.004 * s, 0.0, -0.004 * s)
//! };
//! // Tool weight on the unloaded sensor: 4.9 N down plus a small moment.
//! let tare = Vector6::new(0.2, -0.1, -4.9, 0.01, 0.12, 0.0);
//!
//! // 1. Bias over 100 readings with the robot still.
//! let mut bias = BiasEstimator6::new(thesis::BIAS_SAMPLES)?;
//! let mut k = 0;
//! let estimate = loop {
//!     if let BiasProgress::Complete(e) = bias.push(tare + noise(k))? {
//!         break e;
//!     }
//!     k += 1;
//! };
//! // Reject a bias taken while the sensor was moving.
//! assert!(estimate.is_steady(Vector6::new(0.1, 0.1, 0.1, 0.01, 0.01, 0.01)));
//!
//! // 2.-4. Subtract, 16-point moving average, dead band on the force axes.
//! let mut average = MovingAverage6::new(thesis::MOVING_AVERAGE_POINTS)?;
//! let dead_band = DeadBand6::wrench(thesis::DEAD_BAND_N, 0.0, DeadBandMode::PassThrough)?;
//!
//! // A person pushes 3 N along +x and 0.5 N along +z (below the band).
//! let push = Vector6::new(3.0, 0.0, 0.5, 0.0, 0.0, 0.0);
//! let mut out = Vector6::zeros();
//! for k in 0..thesis::MOVING_AVERAGE_POINTS {
//!     let reading = tare + push + noise(1000 + k);
//!     let smoothed = average.push(estimate.subtract(reading))?;
//!     out = dead_band.apply(smoothed)?;
//! }
//! assert!((out[0] - 3.0).abs() < 0.05); // passes unchanged (thesis dead band)
//! assert_eq!(out[2], 0.0); // 0.5 N < 1.112 N: no motion
//! assert!(out[1].abs() < 0.05);
//!
//! // A NaN from the sensor is refused and does not poison the average.
//! let bad = Vector6::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0);
//! assert!(average.push(bad).is_err());
//! assert!((average.value().ok_or("empty")?[0] - 3.0).abs() < 0.05);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod bias;
mod dead_band;
mod differentiator;
mod error;
mod low_pass;
mod moving_average;
pub mod noise;
mod ring;
mod sample;

use nalgebra::Vector6;

pub use bias::{BiasEstimate, BiasEstimator, BiasProgress};
pub use dead_band::{DeadBand, DeadBandMode};
pub use differentiator::{FilteredDifferentiator, LeastSquaresDifferentiator};
pub use error::SignalError;
pub use low_pass::LowPass;
pub use moving_average::MovingAverage;
pub use noise::SplitMix64;
pub use sample::Sample;

/// Re-export of the nalgebra version this crate uses, so callers name the same types.
pub use nalgebra;

/// A single-input, single-output filter on a stream of samples.
///
/// Implemented by [`MovingAverage`], [`LowPass`], [`DeadBand`],
/// [`LeastSquaresDifferentiator`] and [`FilteredDifferentiator`]; each type also has the
/// same methods inherently, so the trait need only be imported for generic code.
pub trait Filter<T: Sample> {
    /// Feeds one sample and returns the output.
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] for a sample with a NaN or infinite component; the
    /// filter's state is then unchanged.
    fn push(&mut self, x: T) -> Result<T, SignalError>;

    /// Returns the filter to its just-constructed state (no allocation).
    fn reset(&mut self);
}

/// Six-axis (wrench) [`MovingAverage`].
pub type MovingAverage6 = MovingAverage<Vector6<f64>>;
/// Six-axis (wrench) [`LowPass`].
pub type LowPass6 = LowPass<Vector6<f64>>;
/// Six-axis (wrench) [`DeadBand`]; see [`DeadBand::wrench`].
pub type DeadBand6 = DeadBand<Vector6<f64>>;
/// Six-axis [`LeastSquaresDifferentiator`].
pub type LeastSquaresDifferentiator6 = LeastSquaresDifferentiator<Vector6<f64>>;
/// Six-axis [`FilteredDifferentiator`].
pub type FilteredDifferentiator6 = FilteredDifferentiator<Vector6<f64>>;
/// Six-axis (wrench) [`BiasEstimator`].
pub type BiasEstimator6 = BiasEstimator<Vector6<f64>>;
/// Six-axis [`BiasEstimate`].
pub type BiasEstimate6 = BiasEstimate<Vector6<f64>>;

/// The filter parameters the thesis used on its F/T signal, in SI.
pub mod thesis {
    /// Readings averaged for the F/T sensor bias: "approximately 100" (section 3.1.2.2).
    pub const BIAS_SAMPLES: usize = 100;

    /// Points of the F/T moving average: 16 (section 3.1.2.2).
    pub const MOVING_AVERAGE_POINTS: usize = 16;

    /// The dead band on every force axis in the thesis's unit, lbf (section 4.2).
    pub const DEAD_BAND_LBF: f64 = 0.25;

    /// Newtons per pound-force (0.453 592 37 kg × 9.806 65 m/s², exact by definition; the
    /// same factor as `fmc_math::units::N_PER_LBF`, repeated here because this crate depends
    /// on no fmc crate).
    const N_PER_LBF: f64 = 0.453_592_37 * 9.806_65;

    /// The dead band on every force axis in newtons: 0.25 lbf ≈ 1.112 N, "the minimum
    /// force input required to initiate motion" (section 4.2).
    pub const DEAD_BAND_N: f64 = DEAD_BAND_LBF * N_PER_LBF;

    #[cfg(test)]
    mod tests {
        #[test]
        fn dead_band_in_newtons() {
            assert!((super::DEAD_BAND_N - 1.112_055_4).abs() < 1e-7);
        }
    }
}
