//! Sensor bias (tare) estimation (thesis section 3.1.2.2: "the bias is calculated
//! automatically by averaging the tool weight over approximately 100 readings and
//! subtracting this value from the F/T reading every time").

use crate::error::check_finite;
use crate::{Sample, SignalError};

/// A finished bias estimate: the per-axis mean and sample standard deviation of the
/// readings it was taken from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasEstimate<T: Sample> {
    /// The bias: the mean of the readings, per axis. Subtract it from later readings.
    pub mean: T,
    /// The sample standard deviation (denominator `n − 1`) of the readings, per axis.
    pub std_dev: T,
    /// How many readings were averaged.
    pub samples: usize,
}

impl<T: Sample> BiasEstimate<T> {
    /// Whether the readings were steady: every axis's standard deviation is at most the
    /// matching component of `max_std_dev`. A bias taken while the sensor was moving or
    /// being touched fails this and should be retaken.
    pub fn is_steady(&self, max_std_dev: T) -> bool {
        self.std_dev.all_with(&max_std_dev, |s, m| s <= m)
    }

    /// `x` with the bias removed, `x − mean`.
    pub fn subtract(&self, x: T) -> T {
        x - self.mean
    }
}

/// Where a [`BiasEstimator`] stands after a `push`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BiasProgress<T: Sample> {
    /// Still collecting: `seen` of `required` readings so far.
    Collecting {
        /// Readings accepted so far.
        seen: usize,
        /// Readings needed for the estimate.
        required: usize,
    },
    /// The estimate is complete (returned on the completing push and on every later one).
    Complete(BiasEstimate<T>),
}

impl<T: Sample> BiasProgress<T> {
    /// Whether the estimate is complete.
    pub fn is_complete(&self) -> bool {
        matches!(self, Self::Complete(_))
    }
}

/// Mean and standard deviation of the first N readings, per axis — the thesis's F/T sensor
/// bias over about 100 readings (section 3.1.2.2, [`crate::thesis::BIAS_SAMPLES`]).
///
/// * **Algorithm**: Welford's one-pass update of the mean and the sum of squared
///   deviations, so no buffer is kept and no cancellation occurs for a large offset
///   with small noise.
/// * **Completion**: [`BiasEstimator::push`] returns [`BiasProgress::Collecting`] until N
///   readings have been accepted, then [`BiasProgress::Complete`]; readings pushed after
///   completion are ignored (the bias is frozen) until [`BiasEstimator::reset`].
///   [`BiasEstimator::bias`] is `None` until complete.
/// * **Steadiness**: the estimate carries the per-axis sample standard deviation so a
///   caller can reject a bias taken while the sensor was moving
///   ([`BiasEstimate::is_steady`]).
/// * **N >= 2**, so the sample standard deviation is defined.
/// * **Non-finite input** is refused with [`SignalError::NonFinite`] and not counted.
///
/// ```
/// use fmc_signal::{BiasEstimator, BiasProgress};
/// let mut b = BiasEstimator::<f64>::new(4)?;
/// for x in [9.0, 11.0, 10.0] {
///     assert!(!b.push(x)?.is_complete());
/// }
/// let BiasProgress::Complete(est) = b.push(10.0)? else { unreachable!() };
/// assert_eq!(est.mean, 10.0);
/// assert!(est.is_steady(1.0));
/// assert_eq!(b.bias(), Some(10.0));
/// # Ok::<(), fmc_signal::SignalError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BiasEstimator<T: Sample> {
    required: usize,
    seen: usize,
    mean: T,
    /// Sum of squared deviations from the mean, per axis.
    m2: T,
}

impl<T: Sample> BiasEstimator<T> {
    /// An estimator over the first `samples >= 2` readings (the thesis uses about 100).
    ///
    /// # Errors
    /// [`SignalError::LengthTooSmall`] for `samples < 2`.
    pub fn new(samples: usize) -> Result<Self, SignalError> {
        if samples < 2 {
            return Err(SignalError::LengthTooSmall {
                name: "samples",
                value: samples,
                min: 2,
            });
        }
        Ok(Self {
            required: samples,
            seen: 0,
            mean: T::zero(),
            m2: T::zero(),
        })
    }

    /// Accepts one reading (ignored once complete) and reports progress.
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] if `x` has a NaN or infinite component; it is not counted
    /// and the state is unchanged.
    pub fn push(&mut self, x: T) -> Result<BiasProgress<T>, SignalError> {
        check_finite(&x)?;
        if self.seen < self.required {
            self.seen += 1;
            let delta = x - self.mean;
            self.mean = self.mean + delta * (1.0 / self.seen as f64);
            self.m2 = self.m2 + delta.component_mul(x - self.mean);
        }
        Ok(self.progress())
    }

    /// Current progress, without pushing.
    pub fn progress(&self) -> BiasProgress<T> {
        match self.estimate() {
            Some(e) => BiasProgress::Complete(e),
            None => BiasProgress::Collecting {
                seen: self.seen,
                required: self.required,
            },
        }
    }

    /// The completed estimate, or `None` while collecting.
    pub fn estimate(&self) -> Option<BiasEstimate<T>> {
        self.is_complete().then(|| BiasEstimate {
            mean: self.mean,
            std_dev: self.current_std_dev(),
            samples: self.seen,
        })
    }

    /// The bias (mean), only once N readings have been seen.
    pub fn bias(&self) -> Option<T> {
        self.is_complete().then_some(self.mean)
    }

    /// The per-axis sample standard deviation, only once N readings have been seen.
    pub fn std_dev(&self) -> Option<T> {
        self.is_complete().then(|| self.current_std_dev())
    }

    /// Whether N readings have been seen.
    pub fn is_complete(&self) -> bool {
        self.seen >= self.required
    }

    /// Readings accepted so far.
    pub fn seen(&self) -> usize {
        self.seen
    }

    /// Readings required, N.
    pub fn required(&self) -> usize {
        self.required
    }

    /// Starts over (e.g. to retake a bias that was not steady).
    pub fn reset(&mut self) {
        self.seen = 0;
        self.mean = T::zero();
        self.m2 = T::zero();
    }

    fn current_std_dev(&self) -> T {
        let denom = (self.seen.max(2) - 1) as f64;
        self.m2.map(|v| (v.max(0.0) / denom).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BiasEstimator6;
    use crate::SplitMix64;
    use nalgebra::Vector6;

    #[test]
    fn needs_two_samples() {
        for n in [0, 1] {
            assert_eq!(
                BiasEstimator::<f64>::new(n).unwrap_err(),
                SignalError::LengthTooSmall {
                    name: "samples",
                    value: n,
                    min: 2
                }
            );
        }
    }

    #[test]
    fn progress_then_complete_then_frozen() {
        let mut b = BiasEstimator::<f64>::new(3).unwrap();
        assert_eq!(b.bias(), None);
        assert_eq!(
            b.push(1.0).unwrap(),
            BiasProgress::Collecting {
                seen: 1,
                required: 3
            }
        );
        assert_eq!(
            b.push(2.0).unwrap(),
            BiasProgress::Collecting {
                seen: 2,
                required: 3
            }
        );
        assert_eq!(b.bias(), None);
        assert_eq!(b.std_dev(), None);
        let p = b.push(3.0).unwrap();
        let BiasProgress::Complete(e) = p else {
            panic!("not complete: {p:?}")
        };
        assert_eq!(e.samples, 3);
        assert!((e.mean - 2.0).abs() < 1e-15);
        assert!((e.std_dev - 1.0).abs() < 1e-15);
        // Later readings are ignored.
        assert_eq!(b.push(1000.0).unwrap(), p);
        assert_eq!(b.bias(), Some(e.mean));
        assert_eq!(b.seen(), 3);
        assert_eq!(b.required(), 3);
        b.reset();
        assert!(!b.is_complete());
        assert_eq!(b.seen(), 0);
    }

    #[test]
    fn six_axis_bias_of_noisy_tare() {
        let tare = Vector6::new(0.3, -0.2, -4.9, 0.01, 0.12, -0.003);
        let sigma = Vector6::new(0.05, 0.05, 0.08, 0.002, 0.002, 0.001);
        let mut b = BiasEstimator6::new(100).unwrap();
        let mut rng = SplitMix64::new(3);
        for k in 0..100 {
            let noise = Vector6::from_fn(|i, _| sigma[i] * rng.gaussian());
            let p = b.push(tare + noise).unwrap();
            assert_eq!(p.is_complete(), k == 99);
        }
        let e = b.estimate().unwrap();
        for i in 0..6 {
            // Mean within 4 standard errors; std dev within 30 %.
            assert!(
                (e.mean[i] - tare[i]).abs() < 4.0 * sigma[i] / 10.0,
                "axis {i}"
            );
            assert!((e.std_dev[i] / sigma[i] - 1.0).abs() < 0.3, "axis {i}");
        }
        assert!(e.is_steady(sigma * 2.0));
        let reading = tare + Vector6::new(0.0, 0.0, 2.0, 0.0, 0.0, 0.0);
        let corrected = e.subtract(reading);
        assert!((corrected[2] - 2.0).abs() < 0.05);
    }

    #[test]
    fn moving_sensor_is_not_steady() {
        let mut b = BiasEstimator6::new(100).unwrap();
        for k in 0..100 {
            // The tool swings: Fx ramps through 2 N during the bias.
            let mut x = Vector6::zeros();
            x[0] = 2.0 * k as f64 / 99.0;
            b.push(x).unwrap();
        }
        let e = b.estimate().unwrap();
        assert!(!e.is_steady(Vector6::repeat(0.1)));
        assert!((e.std_dev[0] - 0.5860).abs() < 1e-3, "{}", e.std_dev[0]);
        assert_eq!(e.std_dev[1], 0.0);
    }

    #[test]
    fn large_offset_small_noise_is_stable() {
        let mut b = BiasEstimator::<f64>::new(1000).unwrap();
        for k in 0..1000 {
            b.push(1.0e9 + if k % 2 == 0 { 1e-3 } else { -1e-3 })
                .unwrap();
        }
        let e = b.estimate().unwrap();
        assert!((e.mean - 1.0e9).abs() < 1e-6);
        assert!((e.std_dev - 1e-3).abs() < 1e-5, "{}", e.std_dev);
    }

    #[test]
    fn nan_not_counted() {
        let mut b = BiasEstimator6::new(2).unwrap();
        b.push(Vector6::repeat(1.0)).unwrap();
        let mut bad = Vector6::repeat(1.0);
        bad[2] = f64::NAN;
        assert!(matches!(
            b.push(bad),
            Err(SignalError::NonFinite { axis: 2, .. })
        ));
        assert_eq!(b.seen(), 1);
        assert!(b.push(Vector6::repeat(3.0)).unwrap().is_complete());
        assert_eq!(b.bias(), Some(Vector6::repeat(2.0)));
    }
}
