//! Seeded noise: the one pseudo-random generator of the workspace.
//!
//! Simulated sensors (the F/T noise of thesis section 3.1.2.2, signal-to-noise ratio 75),
//! the disturbance noise of the multi-input actuator task (eq. 5-27), random pushes in the
//! chapter-4 experiments, inverse-kinematics restarts and the tests of the filters in this
//! crate all draw from [`SplitMix64`], so that a seed gives the same stream on every
//! platform and dependency version. It lives beside the filters because it produces
//! sample streams, and because this crate depends on no other fmc crate, every crate
//! (this one's own tests included) can reach it.

/// SplitMix64 (Steele, Lea and Flood 2014; the reference `splitmix64.c` of Vigna): a 64-bit
/// state advanced by the golden-ratio increment and mixed by a bijective finaliser. It
/// passes BigCrush; it is for simulation, not for cryptography. `new(seed)` takes the seed
/// as the state unchanged, so the stream is the reference one (seed 0 starts
/// `0xE220_A839_7B1D_CDAF`).
///
/// Helpers: [`uniform`](Self::uniform) in `[0, 1)` from the top 53 bits,
/// [`uniform_in`](Self::uniform_in) in `[lo, hi)`, [`gaussian`](Self::gaussian) by Box-Muller (two uniforms per deviate),
/// [`normal`](Self::normal), and [`below`](Self::below) for small integer ranges. None of
/// them allocates.
///
/// ```
/// use fmc_signal::SplitMix64;
/// let mut a = SplitMix64::new(7);
/// let mut b = SplitMix64::new(7);
/// assert_eq!(a.next_u64(), b.next_u64()); // same seed, same stream
/// let u = a.uniform();
/// assert!((0.0..1.0).contains(&u));
/// assert!(a.gaussian().is_finite());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

/// The golden-ratio increment `⌊2⁶⁴ / φ⌋` of SplitMix64.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

impl SplitMix64 {
    /// A generator whose state is `seed` (any value, including 0).
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform deviate in `[0, 1)`: the top 53 bits of [`next_u64`](Self::next_u64)
    /// over `2⁵³` (every value a multiple of `2⁻⁵³`).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform deviate in `[lo, hi)`: `lo + (hi − lo) ·` [`uniform`](Self::uniform)
    /// (one draw; `lo` itself for `lo = hi`).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A standard normal deviate (mean 0, standard deviation 1) by the Box-Muller
    /// transform, `√(−2 ln u₁) cos(2π u₂)` with `u₁ = 1 − uniform ∈ (0, 1]` (so the
    /// logarithm is finite) and `u₂ = uniform`; each call draws two uniforms. The
    /// largest magnitude it can return is `√(2 · 53 ln 2) ≈ 8.57`.
    pub fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }

    /// A normal deviate `N(mean, std²)`: `mean + std ·` [`gaussian`](Self::gaussian).
    pub fn normal(&mut self, mean: f64, std: f64) -> f64 {
        mean + std * self.gaussian()
    }

    /// A uniform integer in `0..n` (`next_u64() mod n`; the modulo bias is below
    /// `n / 2⁶⁴`, negligible for the small ranges of fault injection). Returns 0 for
    /// `n = 0`.
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % n }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_is_the_reference_one() {
        // The first outputs of the reference splitmix64.c for seed 0.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
        assert_ne!(SplitMix64::new(8).next_u64(), SplitMix64::new(7).next_u64());
    }

    #[test]
    fn uniform_is_in_the_unit_interval_with_the_right_moments() {
        let mut r = SplitMix64::new(42);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "variance {var}");
    }

    #[test]
    fn uniform_in_scales_the_unit_draw() {
        let (mut a, mut b) = (SplitMix64::new(11), SplitMix64::new(11));
        for _ in 0..1000 {
            let u = a.uniform();
            let x = b.uniform_in(-2.0, 6.0);
            assert_eq!(x, -2.0 + 8.0 * u);
            assert!((-2.0..6.0).contains(&x));
        }
        assert_eq!(a.uniform_in(3.0, 3.0), 3.0);
    }

    #[test]
    fn gaussian_has_unit_variance_and_the_normal_tails() {
        let mut r = SplitMix64::new(42);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal(0.0, 2.0)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var.sqrt() - 2.0).abs() < 0.02, "std {}", var.sqrt());
        let beyond = xs.iter().filter(|x| x.abs() > 4.0).count() as f64 / n as f64;
        assert!((beyond - 0.0455).abs() < 0.003, "two-sigma tail {beyond}");
        assert!(xs.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn below_stays_in_range() {
        let mut r = SplitMix64::new(3);
        assert_eq!(r.below(0), 0);
        let mut seen = [false; 5];
        for _ in 0..1000 {
            let k = r.below(5);
            assert!(k < 5);
            seen[k as usize] = true;
        }
        assert!(seen.iter().all(|s| *s));
    }
}
