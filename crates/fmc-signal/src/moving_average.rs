//! N-point moving average (thesis section 3.1.2.2: "a 16 point moving average filter was
//! implemented for all force control applications").

use crate::error::check_finite;
use crate::ring::Ring;
use crate::{Filter, Sample, SignalError};

/// Mean of the last `window` samples — the thesis's 16-point moving average on the F/T
/// signal (section 3.1.2.2, [`crate::thesis::MOVING_AVERAGE_POINTS`]).
///
/// * **Storage**: a ring buffer of `window` samples allocated once in [`MovingAverage::new`];
///   [`MovingAverage::push`] never allocates and costs O(1) (amortised).
/// * **Drift**: a running sum is updated by adding the new sample and subtracting the
///   evicted one; every `window` pushes it is recomputed exactly from the buffer, so
///   floating-point error cannot accumulate over a long run.
/// * **Start-up**: until `window` samples have arrived the output is the mean of the
///   samples seen so far (not a mean padded with zeros), so there is no transient from
///   zero; [`MovingAverage::is_full`] says when the output is a full-window mean.
/// * **Lag and noise**: the group delay is `(window − 1)/2` samples; white input noise of
///   variance σ² leaves σ²/`window` at the output.
/// * **Non-finite input** is refused with [`SignalError::NonFinite`] and leaves the state
///   unchanged.
///
/// ```
/// use fmc_signal::MovingAverage;
/// let mut ma = MovingAverage::<f64>::new(4)?;
/// for x in [0.0, 0.0, 0.0, 0.0] { ma.push(x)?; }
/// // A unit step reaches 1 after exactly `window` samples.
/// assert_eq!(ma.push(1.0)?, 0.25);
/// ma.push(1.0)?;
/// ma.push(1.0)?;
/// assert_eq!(ma.push(1.0)?, 1.0);
/// # Ok::<(), fmc_signal::SignalError>(())
/// ```
#[derive(Debug, Clone)]
pub struct MovingAverage<T: Sample> {
    ring: Ring<T>,
    sum: T,
    /// Pushes since the sum was last recomputed from the buffer.
    since_resum: usize,
}

impl<T: Sample> MovingAverage<T> {
    /// A moving average over `window >= 1` samples (the thesis uses 16).
    ///
    /// # Errors
    /// [`SignalError::LengthTooSmall`] for `window == 0`; [`SignalError::LengthTooLarge`] if
    /// the buffer cannot be allocated.
    pub fn new(window: usize) -> Result<Self, SignalError> {
        Ok(Self {
            ring: Ring::new("window", window, 1)?,
            sum: T::zero(),
            since_resum: 0,
        })
    }

    /// Feeds one sample and returns the new average (over the samples seen so far while
    /// the window is filling).
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] if `x` has a NaN or infinite component; the sample is
    /// discarded and the state is unchanged.
    pub fn push(&mut self, x: T) -> Result<T, SignalError> {
        check_finite(&x)?;
        match self.ring.push(x) {
            Some(old) => {
                self.sum = self.sum + x - old;
                self.since_resum += 1;
                if self.since_resum >= self.ring.capacity() {
                    self.resum();
                }
            }
            None => self.sum = self.sum + x,
        }
        Ok(self.mean())
    }

    /// The current average, or `None` before the first sample.
    pub fn value(&self) -> Option<T> {
        (self.ring.len() > 0).then(|| self.mean())
    }

    /// Whether `window` samples have been seen since construction or the last reset.
    pub fn is_full(&self) -> bool {
        self.ring.is_full()
    }

    /// Number of samples currently averaged (`<= window`).
    pub fn len(&self) -> usize {
        self.ring.len()
    }

    /// Whether no sample has been seen since construction or the last reset.
    pub fn is_empty(&self) -> bool {
        self.ring.len() == 0
    }

    /// The window length N.
    pub fn window(&self) -> usize {
        self.ring.capacity()
    }

    /// Group delay in samples, `(window − 1)/2`.
    pub fn lag_samples(&self) -> f64 {
        (self.window() as f64 - 1.0) / 2.0
    }

    /// Output variance per unit variance of white input noise (full window): `1/window`.
    pub fn noise_gain(&self) -> f64 {
        1.0 / self.window() as f64
    }

    /// Forgets all samples (no allocation).
    pub fn reset(&mut self) {
        self.ring.clear();
        self.sum = T::zero();
        self.since_resum = 0;
    }

    fn mean(&self) -> T {
        self.sum * (1.0 / self.ring.len() as f64)
    }

    fn resum(&mut self) {
        self.sum = self.ring.iter().fold(T::zero(), |acc, v| acc + v);
        self.since_resum = 0;
    }
}

impl<T: Sample> Filter<T> for MovingAverage<T> {
    fn push(&mut self, x: T) -> Result<T, SignalError> {
        MovingAverage::push(self, x)
    }
    fn reset(&mut self) {
        MovingAverage::reset(self);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MovingAverage6;
    use nalgebra::Vector6;
    use proptest::prelude::*;

    #[test]
    fn zero_window_is_an_error() {
        assert_eq!(
            MovingAverage::<f64>::new(0).unwrap_err(),
            SignalError::LengthTooSmall {
                name: "window",
                value: 0,
                min: 1
            }
        );
    }

    #[test]
    fn constant_in_constant_out() {
        let mut ma = MovingAverage::<f64>::new(16).unwrap();
        assert_eq!(ma.value(), None);
        for k in 0..100 {
            let y = ma.push(3.7).unwrap();
            assert!((y - 3.7).abs() < 1e-12, "sample {k}: {y}");
        }
        assert!(ma.is_full());
    }

    #[test]
    fn step_reaches_step_after_exactly_n_samples() {
        let n = 16;
        let mut ma = MovingAverage::<f64>::new(n).unwrap();
        for _ in 0..n {
            ma.push(0.0).unwrap();
        }
        for k in 1..=n {
            let y = ma.push(2.0).unwrap();
            if k < n {
                assert!(y < 2.0 - 1e-12, "reached the step early at {k}");
                assert!((y - 2.0 * k as f64 / n as f64).abs() < 1e-12);
            } else {
                assert!((y - 2.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn partial_window_is_mean_of_seen_samples() {
        let mut ma = MovingAverage::<f64>::new(8).unwrap();
        assert_eq!(ma.push(4.0).unwrap(), 4.0);
        assert_eq!(ma.push(2.0).unwrap(), 3.0);
        assert!(!ma.is_full());
        assert_eq!(ma.len(), 2);
    }

    #[test]
    fn nan_is_refused_and_state_kept() {
        let mut ma = MovingAverage::<f64>::new(4).unwrap();
        ma.push(1.0).unwrap();
        ma.push(3.0).unwrap();
        match ma.push(f64::NAN) {
            Err(SignalError::NonFinite { axis: 0, value }) => assert!(value.is_nan()),
            other => panic!("expected NonFinite, got {other:?}"),
        }
        assert!(matches!(
            ma.push(f64::INFINITY),
            Err(SignalError::NonFinite { axis: 0, .. })
        ));
        assert_eq!(ma.len(), 2);
        assert_eq!(ma.value(), Some(2.0));
        assert_eq!(ma.push(5.0).unwrap(), 3.0);
    }

    #[test]
    fn six_axis_nan_names_the_axis() {
        let mut ma = MovingAverage6::new(4).unwrap();
        ma.push(Vector6::repeat(1.0)).unwrap();
        let mut bad = Vector6::repeat(1.0);
        bad[3] = f64::NAN;
        assert!(matches!(
            ma.push(bad),
            Err(SignalError::NonFinite { axis: 3, .. })
        ));
        assert_eq!(ma.value(), Some(Vector6::repeat(1.0)));
    }

    #[test]
    fn reset_forgets() {
        let mut ma = MovingAverage::<f64>::new(3).unwrap();
        for x in [1.0, 2.0, 3.0, 4.0] {
            ma.push(x).unwrap();
        }
        ma.reset();
        assert!(ma.is_empty());
        assert_eq!(ma.value(), None);
        assert_eq!(ma.push(10.0).unwrap(), 10.0);
    }

    #[test]
    fn no_drift_over_a_long_run() {
        // Large offset plus small alternating part: naive running sums drift here.
        let mut ma = MovingAverage::<f64>::new(16).unwrap();
        let mut last = [0.0; 16];
        for k in 0..1_000_000usize {
            let x = 1.0e6 + if k % 3 == 0 { 0.1 } else { -0.05 } + (k as f64 * 1e-7).sin();
            last[k % 16] = x;
            ma.push(x).unwrap();
        }
        let exact = last.iter().sum::<f64>() / 16.0;
        assert!((ma.value().unwrap() - exact).abs() < 1e-9);
    }

    #[test]
    fn six_axis_average() {
        let mut ma = MovingAverage6::new(2).unwrap();
        ma.push(Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)).unwrap();
        let y = ma
            .push(Vector6::new(3.0, 2.0, 1.0, 0.0, -1.0, -2.0))
            .unwrap();
        assert_eq!(y, Vector6::new(2.0, 2.0, 2.0, 2.0, 2.0, 2.0));
    }

    proptest! {
        #[test]
        fn equals_naive_mean_of_last_n(
            n in 1usize..40,
            xs in proptest::collection::vec(-1.0e3f64..1.0e3, 1..400),
        ) {
            let mut ma = MovingAverage::<f64>::new(n).unwrap();
            for (i, &x) in xs.iter().enumerate() {
                let y = ma.push(x).unwrap();
                let lo = (i + 1).saturating_sub(n);
                let w = &xs[lo..=i];
                let naive = w.iter().sum::<f64>() / w.len() as f64;
                prop_assert!((y - naive).abs() < 1e-9, "i={} y={} naive={}", i, y, naive);
            }
        }

        #[test]
        fn six_axis_matches_per_axis_scalar(
            n in 1usize..20,
            xs in proptest::collection::vec(proptest::array::uniform6(-100.0f64..100.0), 1..100),
        ) {
            let mut ma6 = MovingAverage6::new(n).unwrap();
            let mut scalars: Vec<MovingAverage<f64>> =
                (0..6).map(|_| MovingAverage::new(n).unwrap()).collect();
            for x in &xs {
                let y6 = ma6.push(Vector6::from_column_slice(x)).unwrap();
                for a in 0..6 {
                    let y = scalars[a].push(x[a]).unwrap();
                    prop_assert!((y6[a] - y).abs() < 1e-9);
                }
            }
        }
    }
}
