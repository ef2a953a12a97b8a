//! First-order low-pass filter (exponential smoothing) with an exactly discretised pole.

use core::f64::consts::TAU;

use crate::error::{check_finite, positive_finite};
use crate::{Filter, Sample, SignalError};

/// First-order low-pass filter `y[k] = y[k−1] + α (x[k] − y[k−1])`.
///
/// An alternative to the thesis's moving average (section 3.1.2.2) for smoothing the F/T
/// signal when a longer memory at lower cost is wanted.
///
/// * **Discretisation**: the continuous filter `1/(τs + 1)` with `τ = 1/(2π f_c)` sampled at
///   `f_s` with a zero-order hold has the exact pole `a = exp(−2π f_c / f_s)`, hence
///   `α = 1 − exp(−2π f_c / f_s)` (not the forward-Euler `2π f_c / f_s`, which is wrong
///   and eventually unstable as `f_c` grows). The discrete gain at frequency `f` is
///   `α / √(1 − 2a cos(2π f/f_s) + a²)` ([`LowPass::magnitude_at`]); at `f = f_c` it is
///   `1/√2` to second order in `f_c/f_s` (relative excess ≈ 1.6·(f_c/f_s)²: 0.02 % at
///   `f_c = f_s/100`, 1.6 % at `f_s/10`).
/// * **Parameters**: `f_c` and `f_s` finite and positive, and `f_c < f_s/2`: a cut-off at or
///   above the Nyquist frequency is refused because the discrete filter then no longer
///   has a −3 dB point at `f_c` (it barely filters at all).
/// * **Start-up**: the first sample initialises the state (`y[0] = x[0]`), so there is no
///   transient from zero; after a [`LowPass::reset`] the next sample does the same.
/// * **Lag and noise**: the group delay at low frequency is `a/(1 − a)` samples (≈ τ);
///   white input noise of variance σ² leaves `α/(2 − α)·σ²` at the output.
/// * **Non-finite input** is refused with [`SignalError::NonFinite`]; the state is unchanged.
///
/// ```
/// use fmc_signal::LowPass;
/// let mut lp = LowPass::<f64>::new(5.0, 1000.0)?;
/// assert_eq!(lp.push(2.0)?, 2.0); // first sample initialises the state
/// assert_eq!(lp.push(2.0)?, 2.0);
/// # Ok::<(), fmc_signal::SignalError>(())
/// ```
#[derive(Debug, Clone)]
pub struct LowPass<T: Sample> {
    alpha: f64,
    cutoff_hz: f64,
    sample_rate_hz: f64,
    state: Option<T>,
}

impl<T: Sample> LowPass<T> {
    /// A low-pass with cut-off `cutoff_hz` at sample rate `sample_rate_hz`.
    ///
    /// # Errors
    /// [`SignalError::InvalidParameter`] if either is NaN, infinite or `<= 0`, or if
    /// `cutoff_hz >= sample_rate_hz / 2`.
    pub fn new(cutoff_hz: f64, sample_rate_hz: f64) -> Result<Self, SignalError> {
        let fc = positive_finite("cutoff_hz", cutoff_hz)?;
        let fs = positive_finite("sample_rate_hz", sample_rate_hz)?;
        if fc >= fs / 2.0 {
            return Err(SignalError::InvalidParameter {
                name: "cutoff_hz",
                value: fc,
                requirement: "below the Nyquist frequency sample_rate_hz / 2",
            });
        }
        // -expm1(-x) = 1 - exp(-x), accurate for small x.
        let alpha = -(-TAU * fc / fs).exp_m1();
        Ok(Self {
            alpha,
            cutoff_hz: fc,
            sample_rate_hz: fs,
            state: None,
        })
    }

    /// Feeds one sample and returns the filtered value.
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] if `x` has a NaN or infinite component; the state is
    /// unchanged.
    pub fn push(&mut self, x: T) -> Result<T, SignalError> {
        check_finite(&x)?;
        let y = match self.state {
            None => x,
            Some(s) => s + (x - s) * self.alpha,
        };
        self.state = Some(y);
        Ok(y)
    }

    /// The current output, or `None` before the first sample.
    pub fn value(&self) -> Option<T> {
        self.state
    }

    /// The smoothing factor `α = 1 − exp(−2π f_c / f_s)`.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The cut-off frequency, Hz.
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// The sample rate, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// The exact steady-state gain of this discrete filter for a sine of `freq_hz`:
    /// `α / √(1 − 2a cos(2π f/f_s) + a²)` with `a = 1 − α`.
    pub fn magnitude_at(&self, freq_hz: f64) -> f64 {
        let a = 1.0 - self.alpha;
        let w = TAU * freq_hz / self.sample_rate_hz;
        self.alpha / (1.0 - 2.0 * a * w.cos() + a * a).sqrt()
    }

    /// Group delay at low frequency, in samples: `a/(1 − a)`.
    pub fn lag_samples(&self) -> f64 {
        (1.0 - self.alpha) / self.alpha
    }

    /// Output variance per unit variance of white input noise: `α/(2 − α)`.
    pub fn noise_gain(&self) -> f64 {
        self.alpha / (2.0 - self.alpha)
    }

    /// Forgets the state; the next sample re-initialises it.
    pub fn reset(&mut self) {
        self.state = None;
    }
}

impl<T: Sample> Filter<T> for LowPass<T> {
    fn push(&mut self, x: T) -> Result<T, SignalError> {
        LowPass::push(self, x)
    }
    fn reset(&mut self) {
        LowPass::reset(self);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LowPass6;
    use crate::SplitMix64;
    use nalgebra::Vector6;

    /// Amplitude of the steady-state response to a unit sine at `f`, measured by
    /// projecting the output onto sin and cos over whole periods.
    fn measured_gain(lp: &mut LowPass<f64>, f: f64, fs: f64) -> f64 {
        let per_period = fs / f;
        assert!((per_period - per_period.round()).abs() < 1e-9);
        let per_period = per_period.round() as usize;
        let settle = per_period * 5000_usize.div_ceil(per_period).max(20);
        let measure = 20 * per_period;
        let (mut s, mut c) = (0.0, 0.0);
        for k in 0..settle + measure {
            let ph = TAU * f * k as f64 / fs;
            let y = lp.push(ph.sin()).unwrap();
            if k >= settle {
                s += y * ph.sin();
                c += y * ph.cos();
            }
        }
        2.0 * (s * s + c * c).sqrt() / measure as f64
    }

    #[test]
    fn gain_at_cutoff_is_inverse_sqrt2() {
        let (fc, fs) = (10.0, 1000.0);
        let mut lp = LowPass::<f64>::new(fc, fs).unwrap();
        let g = measured_gain(&mut lp, fc, fs);
        assert!(
            (g - core::f64::consts::FRAC_1_SQRT_2).abs() < 1e-3,
            "gain {g}"
        );
        assert!(
            (g - lp.magnitude_at(fc)).abs() < 1e-6,
            "gain {g} vs formula"
        );
    }

    #[test]
    fn measured_response_matches_formula_across_band() {
        let fs = 1000.0;
        let lp0 = LowPass::<f64>::new(20.0, fs).unwrap();
        for f in [1.0, 5.0, 20.0, 50.0, 100.0, 250.0] {
            let mut lp = lp0.clone();
            let g = measured_gain(&mut lp, f, fs);
            assert!(
                (g - lp.magnitude_at(f)).abs() < 1e-6,
                "f={f}: {g} vs {}",
                lp.magnitude_at(f)
            );
        }
        assert!((lp0.magnitude_at(0.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn first_sample_initialises_state() {
        let mut lp = LowPass::<f64>::new(1.0, 100.0).unwrap();
        assert_eq!(lp.value(), None);
        assert_eq!(lp.push(42.0).unwrap(), 42.0);
        for _ in 0..10 {
            assert_eq!(lp.push(42.0).unwrap(), 42.0);
        }
        lp.reset();
        assert_eq!(lp.push(-1.0).unwrap(), -1.0);
    }

    #[test]
    fn step_response_is_exact_exponential() {
        let (fc, fs) = (2.0, 500.0);
        let mut lp = LowPass::<f64>::new(fc, fs).unwrap();
        lp.push(0.0).unwrap();
        let tau = 1.0 / (TAU * fc);
        for k in 1..=200 {
            let y = lp.push(1.0).unwrap();
            let expect = 1.0 - (-(k as f64) / fs / tau).exp();
            assert!((y - expect).abs() < 1e-12, "k={k}");
        }
    }

    #[test]
    fn parameters_validated() {
        for (fc, fs) in [
            (0.0, 100.0),
            (-1.0, 100.0),
            (f64::NAN, 100.0),
            (f64::INFINITY, 100.0),
            (1.0, 0.0),
            (1.0, f64::NAN),
            (1.0, f64::INFINITY),
            (50.0, 100.0),
            (60.0, 100.0),
        ] {
            assert!(
                matches!(
                    LowPass::<f64>::new(fc, fs),
                    Err(SignalError::InvalidParameter { .. })
                ),
                "fc={fc} fs={fs}"
            );
        }
        match LowPass::<f64>::new(50.0, 100.0) {
            Err(SignalError::InvalidParameter { name, value, .. }) => {
                assert_eq!(name, "cutoff_hz");
                assert_eq!(value, 50.0);
            }
            other => panic!("{other:?}"),
        }
        assert!(LowPass::<f64>::new(49.9, 100.0).is_ok());
    }

    #[test]
    fn nan_refused_state_kept() {
        let mut lp = LowPass6::new(5.0, 100.0).unwrap();
        lp.push(Vector6::repeat(1.0)).unwrap();
        let mut bad = Vector6::repeat(1.0);
        bad[5] = f64::NEG_INFINITY;
        assert!(matches!(
            lp.push(bad),
            Err(SignalError::NonFinite { axis: 5, .. })
        ));
        assert_eq!(lp.value(), Some(Vector6::repeat(1.0)));
    }

    #[test]
    fn noise_gain_matches_monte_carlo() {
        let mut lp = LowPass::<f64>::new(20.0, 1000.0).unwrap();
        let mut rng = SplitMix64::new(7);
        let n = 200_000;
        let mut acc = 0.0;
        for k in 0..n {
            let y = lp.push(rng.gaussian()).unwrap();
            if k > 1000 {
                acc += y * y;
            }
        }
        let var = acc / (n - 1001) as f64;
        let expect = lp.noise_gain();
        assert!((var / expect - 1.0).abs() < 0.05, "{var} vs {expect}");
    }
}
