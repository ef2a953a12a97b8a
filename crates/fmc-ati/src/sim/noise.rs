//! Seeded sensor noise: Gaussian noise from the workspace's seeded generator, scaled by the
//! signal-to-noise ratio of the thesis's sensor (75, section 3.1.2.2).

use fmc_devices::SensorCapacity;
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector6;

/// The workspace's seeded generator (SplitMix64), re-exported for fault randomisation.
pub use fmc_signal::SplitMix64;

/// Additive white Gaussian noise per axis with standard deviation = rated capacity /
/// signal-to-noise ratio (the thesis's sensor: SNR 75, "noise level approximately 1.33 %").
#[derive(Debug, Clone)]
pub struct NoiseModel {
    sigma: Vector6<f64>,
    rng: SplitMix64,
}

impl NoiseModel {
    /// The thesis's signal-to-noise ratio.
    pub const THESIS_SNR: f64 = 75.0;

    /// The lowest signal-to-noise ratio a simulator accepts: 3. With σ = capacity / SNR,
    /// at SNR 3 the noise alone passes the rated capacity in 0.3 % of the samples of an
    /// unloaded axis (3σ); below it the simulated sensor streams mostly saturated counts,
    /// which is a misconfiguration, not a noise level.
    pub const MIN_SNR: f64 = 3.0;

    /// Checks a signal-to-noise ratio for a simulator: finite and at least
    /// [`NoiseModel::MIN_SNR`], or `+∞` for no noise (set in code; the CLI spells it
    /// `--no-noise`). Zero, negative and NaN are refused, never read as "no noise".
    ///
    /// # Errors
    /// [`crate::AtiError::Config`] naming the value and the floor.
    pub fn check_snr(snr: f64) -> Result<(), crate::AtiError> {
        if snr == f64::INFINITY || (snr.is_finite() && snr >= Self::MIN_SNR) {
            return Ok(());
        }
        let why = if snr.is_nan() || snr <= 0.0 {
            "it must be a positive number (noise σ = rated capacity / SNR)".to_string()
        } else {
            format!(
                "below {} the noise alone saturates the simulated sensor (σ = rated capacity / \
                 SNR = {:.3} × capacity)",
                Self::MIN_SNR,
                1.0 / snr
            )
        };
        Err(crate::AtiError::Config(format!(
            "signal-to-noise ratio {snr}: {why}"
        )))
    }

    /// Noise of `capacity / snr` per axis (`snr = ∞` gives none), seeded. Check `snr`
    /// with [`NoiseModel::check_snr`] first; the simulators do. A value it refuses gives
    /// no noise here.
    pub fn from_snr(capacity: &SensorCapacity, snr: f64, seed: u64) -> Self {
        let sigma = if snr.is_finite() && snr > 0.0 {
            capacity.as_vector() / snr
        } else {
            Vector6::zeros()
        };
        Self {
            sigma,
            rng: SplitMix64::new(seed),
        }
    }

    /// Noise with the given per-axis standard deviations (N, N·m).
    pub fn with_sigma(sigma: Vector6<f64>, seed: u64) -> Self {
        Self {
            sigma: sigma.map(|s| if s.is_finite() && s > 0.0 { s } else { 0.0 }),
            rng: SplitMix64::new(seed),
        }
    }

    /// No noise.
    pub fn none() -> Self {
        Self::with_sigma(Vector6::zeros(), 0)
    }

    /// The per-axis standard deviations.
    pub fn sigma(&self) -> Vector6<f64> {
        self.sigma
    }

    /// `w` plus one draw of noise.
    pub fn apply(&mut self, w: &Wrench) -> Wrench {
        let mut v = w.to_vector();
        for i in 0..6 {
            if self.sigma[i] > 0.0 {
                v[i] += self.sigma[i] * self.rng.gaussian();
            }
        }
        Wrench::from_vector(&v)
    }

    /// The generator, for fault randomisation.
    pub fn rng(&mut self) -> &mut SplitMix64 {
        &mut self.rng
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_math::nalgebra::Vector3;

    #[test]
    fn gaussian_has_unit_variance_and_is_seeded() {
        let mut r = SplitMix64::new(42);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| r.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
        assert_eq!(SplitMix64::new(7).next_u64(), SplitMix64::new(7).next_u64());
    }

    #[test]
    fn snr_is_checked_against_its_floor() {
        assert!(NoiseModel::check_snr(75.0).is_ok());
        assert!(NoiseModel::check_snr(NoiseModel::MIN_SNR).is_ok());
        assert!(NoiseModel::check_snr(f64::INFINITY).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
            let e = NoiseModel::check_snr(bad).unwrap_err().to_string();
            assert!(e.contains("must be a positive number"), "{e}");
        }
        let e = NoiseModel::check_snr(1e-300).unwrap_err().to_string();
        assert!(e.contains("below 3 the noise alone saturates"), "{e}");
        let e = NoiseModel::check_snr(2.0).unwrap_err().to_string();
        assert!(e.contains("0.500 × capacity"), "{e}");
    }

    #[test]
    fn noise_scales_with_capacity_over_snr() {
        let cap = SensorCapacity::new(Vector3::repeat(75.0), Vector3::repeat(7.5)).unwrap();
        let n = NoiseModel::from_snr(&cap, 75.0, 1);
        assert_eq!(n.sigma(), Vector6::new(1.0, 1.0, 1.0, 0.1, 0.1, 0.1));
        assert_eq!(
            NoiseModel::from_snr(&cap, f64::INFINITY, 1).sigma(),
            Vector6::zeros()
        );
    }
}
