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

    /// Noise of `capacity / snr` per axis (`snr = ∞` gives none), seeded.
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
