//! Differentiators for noisy sampled signals.
//!
//! The thesis derives acceleration from the measured velocity and notes that it
//! "contained undesirable noise" (section 4.2), then fits a 16-point trend line to it. A
//! naive first difference `(x[k] − x[k−1])/T` multiplies white noise variance by `2/T²`;
//! the two differentiators here trade lag for a much smaller noise gain:
//!
//! | differentiator | lag | output variance for white input noise σ² |
//! | --- | --- | --- |
//! | first difference | T/2 | 2σ²/T² |
//! | [`LeastSquaresDifferentiator`], N points | (N−1)T/2 | 12σ²/(N(N²−1)T²) |
//! | [`FilteredDifferentiator`], time constant τ, `a = exp(−T/τ)` | (a/(1−a) + ½)T ≈ τ | 2(1−a)²σ²/((1+a)T²) |

use crate::error::{check_finite, positive_finite};
use crate::ring::Ring;
use crate::{Filter, Sample, SignalError};

/// Least-squares slope over a sliding window of N samples (the first-derivative
/// Savitzky–Golay filter of a straight-line fit; the "trend line" of thesis section 4.2
/// made causal).
///
/// With samples `x_0 … x_{N−1}` (oldest first) taken every `T` seconds and `c = (N−1)/2`,
/// the output is `Σ (j − c)·x_j / (T · N(N²−1)/12)`.
///
/// * **Exactness**: a ramp is differentiated exactly (to rounding) as soon as two samples
///   are in; a quadratic's output is its exact derivative at the window centre.
/// * **Lag**: the estimate is the derivative at the centre of the window, `(N − 1)/2`
///   samples (`(N − 1)T/2` seconds) behind the newest sample.
/// * **Noise gain**: white input noise of variance σ² gives output variance
///   `12σ²/(N(N²−1)T²)` ([`LeastSquaresDifferentiator::noise_gain`]) — for N = 16 about
///   1/2000 of the first difference's `2σ²/T²`.
/// * **Start-up**: with one sample the output is zero (no slope information); from two
///   samples until the window fills it is the least-squares slope of the samples seen
///   (exact for ramps, noisier than the full window). [`Self::is_full`] says when the
///   stated lag and noise gain apply.
/// * **Cost**: O(N) per sample (the weighted sum is recomputed, so nothing drifts); no
///   allocation after construction.
/// * **Non-finite input** is refused with [`SignalError::NonFinite`]; the state is unchanged.
///
/// ```
/// use fmc_signal::LeastSquaresDifferentiator;
/// let t = 0.01;
/// let mut d = LeastSquaresDifferentiator::<f64>::new(5, t)?;
/// let mut y = 0.0;
/// for k in 0..10 { y = d.push(3.0 + 2.0 * k as f64 * t)?; }
/// assert!((y - 2.0).abs() < 1e-9);
/// # Ok::<(), fmc_signal::SignalError>(())
/// ```
#[derive(Debug, Clone)]
pub struct LeastSquaresDifferentiator<T: Sample> {
    ring: Ring<T>,
    period: f64,
    last: Option<T>,
}

impl<T: Sample> LeastSquaresDifferentiator<T> {
    /// A least-squares differentiator over `window >= 2` samples spaced `sample_period_s`
    /// seconds apart.
    ///
    /// # Errors
    /// [`SignalError::LengthTooSmall`] for `window < 2`, [`SignalError::LengthTooLarge`] if
    /// the buffer cannot be allocated, [`SignalError::InvalidParameter`] if the period is
    /// NaN, infinite or `<= 0`.
    pub fn new(window: usize, sample_period_s: f64) -> Result<Self, SignalError> {
        let period = positive_finite("sample_period_s", sample_period_s)?;
        Ok(Self {
            ring: Ring::new("window", window, 2)?,
            period,
            last: None,
        })
    }

    /// Feeds one sample and returns the derivative estimate (units of `x` per second).
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] if `x` has a NaN or infinite component; the state is
    /// unchanged.
    pub fn push(&mut self, x: T) -> Result<T, SignalError> {
        check_finite(&x)?;
        self.ring.push(x);
        let n = self.ring.len();
        if n < 2 {
            return Ok(T::zero());
        }
        let nf = n as f64;
        let c = (nf - 1.0) / 2.0;
        let weighted = self
            .ring
            .iter()
            .enumerate()
            .fold(T::zero(), |acc, (j, v)| acc + v * (j as f64 - c));
        let denom = self.period * nf * (nf * nf - 1.0) / 12.0;
        let y = weighted * (1.0 / denom);
        self.last = Some(y);
        Ok(y)
    }

    /// The latest estimate, or `None` before two samples.
    pub fn value(&self) -> Option<T> {
        self.last
    }

    /// Whether the window holds N samples (the stated lag and noise gain apply).
    pub fn is_full(&self) -> bool {
        self.ring.is_full()
    }

    /// The window length N.
    pub fn window(&self) -> usize {
        self.ring.capacity()
    }

    /// The sample period T, seconds.
    pub fn sample_period_s(&self) -> f64 {
        self.period
    }

    /// Lag of the full-window estimate, in samples: `(N − 1)/2`.
    pub fn lag_samples(&self) -> f64 {
        (self.window() as f64 - 1.0) / 2.0
    }

    /// Lag of the full-window estimate, in seconds: `(N − 1)T/2`.
    pub fn lag_s(&self) -> f64 {
        self.lag_samples() * self.period
    }

    /// Output variance per unit variance of white input noise (full window):
    /// `12/(N(N²−1)T²)`, in 1/s².
    pub fn noise_gain(&self) -> f64 {
        let n = self.window() as f64;
        12.0 / (n * (n * n - 1.0) * self.period * self.period)
    }

    /// Forgets all samples (no allocation).
    pub fn reset(&mut self) {
        self.ring.clear();
        self.last = None;
    }
}

impl<T: Sample> Filter<T> for LeastSquaresDifferentiator<T> {
    fn push(&mut self, x: T) -> Result<T, SignalError> {
        LeastSquaresDifferentiator::push(self, x)
    }
    fn reset(&mut self) {
        LeastSquaresDifferentiator::reset(self);
    }
}

/// First-order-filtered ("dirty") derivative: the first difference passed through a
/// first-order low-pass of time constant τ, i.e. a discrete `s/(τs + 1)`.
///
/// `y[k] = a·y[k−1] + (1 − a)·(x[k] − x[k−1])/T` with the exact pole `a = exp(−T/τ)`
/// (a zero-order-hold discretisation of the low-pass, as [`crate::LowPass`]). `τ = 0` gives
/// `a = 0`: the plain first difference.
///
/// * **Exactness**: its DC gain is one, so a ramp's slope is reproduced exactly; with the
///   start-up below, from the second sample on.
/// * **Lag**: `(a/(1 − a) + ½)` samples ≈ τ for τ ≫ T ([`Self::lag_s`]).
/// * **Noise gain**: white input noise of variance σ² gives output variance
///   `2(1 − a)²σ²/((1 + a)T²)` ([`Self::noise_gain`]).
/// * **Start-up**: the first sample only records the value (output zero); the second
///   initialises the filter state to the first difference, so there is no transient from
///   zero.
/// * **Cost**: O(1), state of two samples; never allocates.
/// * **Non-finite input** is refused with [`SignalError::NonFinite`]; the state is unchanged.
///
/// ```
/// use fmc_signal::FilteredDifferentiator;
/// let mut d = FilteredDifferentiator::<f64>::new(0.05, 0.001)?;
/// assert_eq!(d.push(1.0)?, 0.0);
/// let y = d.push(1.0 + 0.5 * 0.001)?;
/// assert!((y - 0.5).abs() < 1e-9);
/// # Ok::<(), fmc_signal::SignalError>(())
/// ```
#[derive(Debug, Clone)]
pub struct FilteredDifferentiator<T: Sample> {
    a: f64,
    one_minus_a: f64,
    time_constant: f64,
    period: f64,
    prev: Option<T>,
    state: Option<T>,
}

impl<T: Sample> FilteredDifferentiator<T> {
    /// A filtered differentiator with time constant `time_constant_s >= 0` on samples
    /// spaced `sample_period_s > 0` seconds apart.
    ///
    /// # Errors
    /// [`SignalError::InvalidParameter`] if the time constant is negative, NaN or infinite,
    /// or the period is NaN, infinite or `<= 0`.
    pub fn new(time_constant_s: f64, sample_period_s: f64) -> Result<Self, SignalError> {
        let period = positive_finite("sample_period_s", sample_period_s)?;
        if !(time_constant_s.is_finite() && time_constant_s >= 0.0) {
            return Err(SignalError::InvalidParameter {
                name: "time_constant_s",
                value: time_constant_s,
                requirement: "finite and >= 0",
            });
        }
        // 1 − a = −expm1(−T/τ), accurate when T ≪ τ.
        let one_minus_a = if time_constant_s == 0.0 {
            1.0
        } else {
            -(-period / time_constant_s).exp_m1()
        };
        Ok(Self {
            a: 1.0 - one_minus_a,
            one_minus_a,
            time_constant: time_constant_s,
            period,
            prev: None,
            state: None,
        })
    }

    /// Feeds one sample and returns the derivative estimate (units of `x` per second).
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] if `x` has a NaN or infinite component; the state is
    /// unchanged.
    pub fn push(&mut self, x: T) -> Result<T, SignalError> {
        check_finite(&x)?;
        let Some(prev) = self.prev.replace(x) else {
            return Ok(T::zero());
        };
        let d = (x - prev) * (1.0 / self.period);
        let y = match self.state {
            None => d,
            Some(s) => s * self.a + d * self.one_minus_a,
        };
        self.state = Some(y);
        Ok(y)
    }

    /// The latest estimate, or `None` before two samples.
    pub fn value(&self) -> Option<T> {
        self.state
    }

    /// The pole `a = exp(−T/τ)`.
    pub fn pole(&self) -> f64 {
        self.a
    }

    /// The time constant τ, seconds.
    pub fn time_constant_s(&self) -> f64 {
        self.time_constant
    }

    /// The sample period T, seconds.
    pub fn sample_period_s(&self) -> f64 {
        self.period
    }

    /// Lag at low frequency, in samples: `a/(1 − a) + ½`.
    pub fn lag_samples(&self) -> f64 {
        // a/(1 − a) = 1/(exp(T/τ) − 1), evaluated without cancellation.
        if self.time_constant == 0.0 {
            0.5
        } else {
            1.0 / (self.period / self.time_constant).exp_m1() + 0.5
        }
    }

    /// Lag at low frequency, in seconds.
    pub fn lag_s(&self) -> f64 {
        self.lag_samples() * self.period
    }

    /// Output variance per unit variance of white input noise: `2(1 − a)²/((1 + a)T²)`,
    /// in 1/s².
    pub fn noise_gain(&self) -> f64 {
        let b = self.one_minus_a;
        2.0 * b * b / ((1.0 + self.a) * self.period * self.period)
    }

    /// Forgets the state; the next two samples re-initialise it.
    pub fn reset(&mut self) {
        self.prev = None;
        self.state = None;
    }
}

impl<T: Sample> Filter<T> for FilteredDifferentiator<T> {
    fn push(&mut self, x: T) -> Result<T, SignalError> {
        FilteredDifferentiator::push(self, x)
    }
    fn reset(&mut self) {
        FilteredDifferentiator::reset(self);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SplitMix64;
    use crate::{FilteredDifferentiator6, LeastSquaresDifferentiator6};
    use core::f64::consts::TAU;
    use nalgebra::Vector6;
    use proptest::prelude::*;

    #[test]
    fn ls_ramp_exact_after_window_fills() {
        let t = 0.002;
        let mut d = LeastSquaresDifferentiator::<f64>::new(16, t).unwrap();
        assert_eq!(d.value(), None);
        assert_eq!(d.push(5.0).unwrap(), 0.0);
        for k in 1..200 {
            let y = d.push(5.0 - 1.5 * k as f64 * t).unwrap();
            // Exact from the second sample on, in particular once the window is full.
            assert!((y + 1.5).abs() < 1e-9, "k={k}: {y}");
            assert_eq!(d.is_full(), k >= 15);
        }
    }

    #[test]
    fn ls_quadratic_gives_derivative_at_window_centre() {
        let t = 0.01;
        let n = 9;
        let mut d = LeastSquaresDifferentiator::<f64>::new(n, t).unwrap();
        let f = |s: f64| 1.0 + 2.0 * s - 4.0 * s * s;
        let df = |s: f64| 2.0 - 8.0 * s;
        for k in 0..50 {
            let y = d.push(f(k as f64 * t)).unwrap();
            if d.is_full() {
                let centre = (k as f64 - d.lag_samples()) * t;
                assert!((y - df(centre)).abs() < 1e-9, "k={k}");
            }
        }
        assert!((d.lag_s() - 0.04).abs() < 1e-15);
    }

    #[test]
    fn ls_parameters_validated() {
        assert!(matches!(
            LeastSquaresDifferentiator::<f64>::new(1, 0.01),
            Err(SignalError::LengthTooSmall {
                name: "window",
                value: 1,
                min: 2
            })
        ));
        assert!(matches!(
            LeastSquaresDifferentiator::<f64>::new(0, 0.01),
            Err(SignalError::LengthTooSmall { .. })
        ));
        for p in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                LeastSquaresDifferentiator::<f64>::new(4, p),
                Err(SignalError::InvalidParameter {
                    name: "sample_period_s",
                    ..
                })
            ));
        }
    }

    #[test]
    fn filtered_parameters_validated() {
        for tau in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                FilteredDifferentiator::<f64>::new(tau, 0.01),
                Err(SignalError::InvalidParameter {
                    name: "time_constant_s",
                    ..
                })
            ));
        }
        assert!(matches!(
            FilteredDifferentiator::<f64>::new(0.1, 0.0),
            Err(SignalError::InvalidParameter {
                name: "sample_period_s",
                ..
            })
        ));
        let naive = FilteredDifferentiator::<f64>::new(0.0, 0.01).unwrap();
        assert_eq!(naive.pole(), 0.0);
        assert!((naive.noise_gain() - 2.0 / 1e-4).abs() < 1e-6);
        assert!((naive.lag_samples() - 0.5).abs() < 1e-15);
    }

    #[test]
    fn filtered_ramp_exact_from_second_sample() {
        let t = 0.001;
        let mut d = FilteredDifferentiator::<f64>::new(0.02, t).unwrap();
        assert_eq!(d.push(2.0).unwrap(), 0.0);
        assert_eq!(d.value(), None);
        for k in 1..500 {
            let y = d.push(2.0 + 7.0 * k as f64 * t).unwrap();
            assert!((y - 7.0).abs() < 1e-9, "k={k}: {y}");
        }
    }

    #[test]
    fn filtered_lag_is_about_tau() {
        let (tau, t) = (0.05, 0.001);
        let mut d = FilteredDifferentiator::<f64>::new(tau, t).unwrap();
        // a/(1 − a) + ½ = τ/T + T/(12τ) + O(T³/τ³) samples.
        assert!((d.lag_s() - tau - t * t / (12.0 * tau)).abs() < 1e-10);
        // On a parabola c·t² (derivative 2ct) the steady-state output is exactly the
        // derivative `lag_s` seconds earlier.
        let c = 3.0;
        let mut y = 0.0;
        let n = 5000;
        for k in 0..=n {
            let s = k as f64 * t;
            y = d.push(c * s * s).unwrap();
        }
        let expect = 2.0 * c * (n as f64 * t - d.lag_s());
        assert!((y - expect).abs() < 1e-6, "{y} vs {expect}");
    }

    #[test]
    fn non_finite_refused_state_kept() {
        let mut ls = LeastSquaresDifferentiator6::new(4, 0.01).unwrap();
        let mut fd = FilteredDifferentiator6::new(0.1, 0.01).unwrap();
        for k in 0..4 {
            let x = Vector6::repeat(k as f64 * 0.01);
            ls.push(x).unwrap();
            fd.push(x).unwrap();
        }
        let mut bad = Vector6::repeat(0.04);
        bad[1] = f64::NAN;
        assert!(matches!(
            ls.push(bad),
            Err(SignalError::NonFinite { axis: 1, .. })
        ));
        assert!(matches!(
            fd.push(bad),
            Err(SignalError::NonFinite { axis: 1, .. })
        ));
        // The slope of 1 per second continues unharmed.
        let good = Vector6::repeat(0.04);
        let y_ls = ls.push(good).unwrap();
        let y_fd = fd.push(good).unwrap();
        assert!((y_ls - Vector6::repeat(1.0)).norm() < 1e-9);
        assert!((y_fd - Vector6::repeat(1.0)).norm() < 1e-9);
    }

    #[test]
    fn reset_forgets() {
        let mut ls = LeastSquaresDifferentiator::<f64>::new(4, 0.1).unwrap();
        let mut fd = FilteredDifferentiator::<f64>::new(0.1, 0.1).unwrap();
        for k in 0..10 {
            ls.push(k as f64).unwrap();
            fd.push(k as f64).unwrap();
        }
        ls.reset();
        fd.reset();
        assert_eq!(ls.value(), None);
        assert_eq!(fd.value(), None);
        assert_eq!(ls.push(100.0).unwrap(), 0.0);
        assert_eq!(fd.push(100.0).unwrap(), 0.0);
        assert!(!ls.is_full());
    }

    /// RMS error of a derivative estimate of a noisy sine, each compared with the true
    /// derivative at the instant it estimates (its lag).
    fn rms_error(mut push: impl FnMut(f64) -> f64, lag_samples: f64, skip: usize) -> f64 {
        let (t, f, sigma) = (0.001, 1.0, 0.01);
        let mut rng = SplitMix64::new(0x5eed);
        let mut acc = 0.0;
        let n = 20_000;
        for k in 0..n {
            let s = k as f64 * t;
            let y = push((TAU * f * s).sin() + sigma * rng.gaussian());
            if k >= skip {
                let s_est = s - lag_samples * t;
                let truth = TAU * f * (TAU * f * s_est).cos();
                acc += (y - truth).powi(2);
            }
        }
        (acc / (n - skip) as f64).sqrt()
    }

    #[test]
    fn ls_beats_first_difference_on_noisy_sine() {
        let t = 0.001;
        let mut ls = LeastSquaresDifferentiator::<f64>::new(31, t).unwrap();
        let ls_lag = ls.lag_samples();
        let e_ls = rms_error(|x| ls.push(x).unwrap(), ls_lag, 100);
        let mut prev: Option<f64> = None;
        let e_naive = rms_error(
            |x| {
                let y = prev.map_or(0.0, |p| (x - p) / t);
                prev = Some(x);
                y
            },
            0.5,
            100,
        );
        // Theory: naive ≈ sqrt(2)·σ/T ≈ 14.1; LS(31) ≈ σ/T·sqrt(12/(31·960)) ≈ 0.20.
        assert!(e_ls / e_naive < 0.05, "ls {e_ls} naive {e_naive}");
        assert!((e_naive / 14.142 - 1.0).abs() < 0.05, "naive {e_naive}");

        let mut fd = FilteredDifferentiator::<f64>::new(0.01, t).unwrap();
        let fd_lag = fd.lag_samples();
        let e_fd = rms_error(|x| fd.push(x).unwrap(), fd_lag, 200);
        assert!(e_fd / e_naive < 0.2, "filtered {e_fd} naive {e_naive}");
    }

    #[test]
    fn noise_gains_match_monte_carlo() {
        let t = 0.01;
        let mut ls = LeastSquaresDifferentiator::<f64>::new(16, t).unwrap();
        let mut fd = FilteredDifferentiator::<f64>::new(0.05, t).unwrap();
        let mut rng = SplitMix64::new(99);
        let n = 200_000;
        let (mut a_ls, mut a_fd) = (0.0, 0.0);
        for k in 0..n {
            let x = rng.gaussian();
            let y_ls = ls.push(x).unwrap();
            let y_fd = fd.push(x).unwrap();
            if k >= 1000 {
                a_ls += y_ls * y_ls;
                a_fd += y_fd * y_fd;
            }
        }
        let m = (n - 1000) as f64;
        assert!((a_ls / m / ls.noise_gain() - 1.0).abs() < 0.05);
        assert!((a_fd / m / fd.noise_gain() - 1.0).abs() < 0.05);
        // The documented closed form.
        let nn = 16.0_f64;
        assert!((ls.noise_gain() - 12.0 / (nn * (nn * nn - 1.0) * t * t)).abs() < 1e-9);
    }

    proptest! {
        #[test]
        fn ls_exact_on_any_line(
            n in 2usize..40, a in -1e3f64..1e3, b in -1e3f64..1e3, t in 1e-4f64..1.0,
        ) {
            let mut d = LeastSquaresDifferentiator::<f64>::new(n, t).unwrap();
            for k in 0..(2 * n + 3) {
                let y = d.push(a + b * k as f64 * t).unwrap();
                if k >= 1 {
                    // Rounding grows with the offset relative to the slope·window span.
                    let tol = 1e-9 * (1.0 + b.abs() + a.abs() / t);
                    prop_assert!((y - b).abs() < tol, "k={} y={} b={}", k, y, b);
                }
            }
        }
    }
}
