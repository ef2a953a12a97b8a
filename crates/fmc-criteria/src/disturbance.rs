//! Disturbance rejection (table 5-5, mixed criteria): how a multi-input actuator's output
//! yields to a torque disturbance, and how the yielding is shared among its prime movers.

use nalgebra::{Complex, SVector};

use crate::criterion::{Criterion, Domain};
use crate::error::{CriteriaError, all_finite, finite};

/// How the prime movers are combined at the output (section 6.4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Summing {
    /// Series / velocity summing (eq. 6-2..6-4): `q̇ = Σ gᵢ q̇_Mᵢ`, every input carries
    /// the output torque scaled by its `gᵢ` (`τ_Mᵢ = gᵢ τ`). The FMA's 2-DOF gear train.
    Velocity,
    /// Parallel / force summing (eq. 6-5..6-7): `q̇_Mᵢ = q̇ / gᵢ`, `τ = Σ τ_Mᵢ / gᵢ`.
    Force,
}

/// Disturbance rejection of a multi-input actuator at a frequency `ω` (rad/s), with every
/// prime mover held at constant voltage so that it presents the mechanical impedance
/// `Zᵢ(jω) = Bᵢ + jω Jᵢ` at its shaft (`Bᵢ` including the back-EMF term `K_b K_m / R_a`).
///
/// * velocity summing: the output mobility is `Y = Σ gᵢ² / Zᵢ` and input `i` takes the share
///   `(gᵢ²/Zᵢ) / Y` of the output's disturbance motion;
/// * force summing: the output impedance is `Z = Σ Zᵢ / gᵢ²` and input `i` takes the share
///   `(Zᵢ/gᵢ²) / Z` of the disturbance torque.
///
/// The criterion value is the output impedance magnitude `|Z_out| = 1/|Y|` (N·m·s/rad):
/// larger rejects disturbances better (the output is stiffer). As a [`Criterion`] its
/// argument is the vector of scales `g`, so its gradient is the design sensitivity to the
/// gear scales.
///
/// This makes the thesis's observation of section 5.4.4 quantitative: the backdrivable
/// (mechanically soft) force sub-system takes most of the disturbance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceRejection<const N: usize> {
    inertia: SVector<f64, N>,
    damping: SVector<f64, N>,
    summing: Summing,
    frequency: f64,
}

impl<const N: usize> DisturbanceRejection<N> {
    /// The criterion for rotor inertias `J` (kg·m², positive), effective dampings `B`
    /// (N·m·s/rad, non-negative, not both zero with the frequency), the arrangement and the
    /// frequency `ω ≥ 0` (rad/s).
    pub fn new(
        inertia: SVector<f64, N>,
        damping: SVector<f64, N>,
        summing: Summing,
        frequency: f64,
    ) -> Result<Self, CriteriaError> {
        all_finite("inertia", inertia.iter())?;
        all_finite("damping", damping.iter())?;
        finite("frequency", frequency)?;
        if inertia.iter().any(|j| *j <= 0.0) || damping.iter().any(|b| *b < 0.0) || frequency < 0.0
        {
            return Err(CriteriaError::InvalidParameter {
                name: "inertia",
                reason: "inertias must be positive, dampings and the frequency non-negative",
            });
        }
        if frequency == 0.0 && damping.iter().any(|b| *b == 0.0) {
            return Err(CriteriaError::InvalidParameter {
                name: "damping",
                reason: "at zero frequency every damping must be positive",
            });
        }
        Ok(DisturbanceRejection {
            inertia,
            damping,
            summing,
            frequency,
        })
    }

    fn z(&self, i: usize) -> Complex<f64> {
        Complex::new(self.damping[i], self.frequency * self.inertia[i])
    }

    /// The output impedance `Z_out(jω)` for scales `g` (N·m·s/rad; complex).
    pub fn output_impedance(&self, g: &SVector<f64, N>) -> Complex<f64> {
        match self.summing {
            Summing::Velocity => {
                let y: Complex<f64> = (0..N).map(|i| g[i] * g[i] / self.z(i)).sum();
                Complex::new(1.0, 0.0) / y
            }
            Summing::Force => (0..N).map(|i| self.z(i) / (g[i] * g[i])).sum(),
        }
    }

    /// The share of the disturbance taken by each prime mover (motion shares for velocity
    /// summing, torque shares for force summing), as magnitudes of complex fractions that
    /// sum (as complex numbers) to one; at `ω = 0` or for proportional impedances they are
    /// real and sum to one.
    pub fn shares(&self, g: &SVector<f64, N>) -> SVector<f64, N> {
        match self.summing {
            Summing::Velocity => {
                let y: Complex<f64> = (0..N).map(|i| g[i] * g[i] / self.z(i)).sum();
                SVector::<f64, N>::from_fn(|i, _| (g[i] * g[i] / self.z(i) / y).norm())
            }
            Summing::Force => {
                let z = self.output_impedance(g);
                SVector::<f64, N>::from_fn(|i, _| (self.z(i) / (g[i] * g[i]) / z).norm())
            }
        }
    }
}

impl<const N: usize> Criterion<N> for DisturbanceRejection<N> {
    fn name(&self) -> &'static str {
        "disturbance-rejection"
    }
    fn domain(&self) -> Domain {
        Domain::Mixed
    }
    fn value(&self, g: &SVector<f64, N>) -> f64 {
        self.output_impedance(g).norm()
    }
    fn gradient(&self, g: &SVector<f64, N>) -> SVector<f64, N> {
        match self.summing {
            Summing::Velocity => {
                // h = 1/|Y|, ∂|Y|/∂gᵢ = Re(Ȳ · 2gᵢ/Zᵢ)/|Y|.
                let y: Complex<f64> = (0..N).map(|i| g[i] * g[i] / self.z(i)).sum();
                let ny = y.norm();
                SVector::<f64, N>::from_fn(|i, _| {
                    let dy = (y.conj() * (2.0 * g[i] / self.z(i))).re / ny;
                    -dy / (ny * ny)
                })
            }
            Summing::Force => {
                let z = self.output_impedance(g);
                let nz = z.norm();
                SVector::<f64, N>::from_fn(|i, _| {
                    (z.conj() * (-2.0 * self.z(i) / (g[i] * g[i] * g[i]))).re / nz
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criterion::finite_difference_gradient;
    use nalgebra::Vector2;
    use proptest::prelude::*;

    // The FMA of table 5-4: J, B + K_b K_m / R_a, g of eq. 5-10, 5-11.
    fn fma(freq: f64) -> (DisturbanceRejection<2>, Vector2<f64>) {
        let j = Vector2::new(5.4e-6, 8.9e-5);
        let b = Vector2::new(2.196e-6 + 0.04 * 0.039 / 2.23, 2.96e-4 + 0.36 * 0.36 / 2.23);
        (
            DisturbanceRejection::new(j, b, Summing::Velocity, freq).unwrap(),
            Vector2::new(0.007341, -0.10111),
        )
    }

    #[test]
    fn the_force_sub_system_takes_most_of_a_fast_disturbance() {
        // Above the force motor's corner B/J ≈ 660 rad/s its inertia is what yields.
        let (d, g) = fma(1000.0);
        let s = d.shares(&g);
        assert!(s[1] > 0.85 && s[0] < 0.15, "{s}");
        // At DC the shares are gᵢ²/Bᵢ over their sum: still mostly the force motor.
        let (d0, _) = fma(0.0);
        let s0 = d0.shares(&g);
        assert!((s0.sum() - 1.0).abs() < 1e-12);
        let a = g[0] * g[0] / d0.damping[0];
        let b = g[1] * g[1] / d0.damping[1];
        assert!((s0[1] - b / (a + b)).abs() < 1e-12 && s0[1] > 0.65, "{s0}");
        // Rejection improves with frequency (inertia adds impedance).
        assert!(d.value(&g) > d0.value(&g));
    }

    proptest! {
        #[test]
        fn gradient_matches_finite_differences(
            f in 0.0..500.0f64, g1 in 0.002..0.05f64, g2 in 0.02..0.5f64, force in any::<bool>(),
        ) {
            let (d, _) = fma(f);
            let d = if force {
                DisturbanceRejection::new(d.inertia, d.damping, Summing::Force, f).unwrap()
            } else { d };
            let g = Vector2::new(g1, -g2);
            let fd = finite_difference_gradient(&d, &g, 1e-7);
            let an = d.gradient(&g);
            prop_assert!((fd - an).amax() < 1e-4 * (1.0 + an.amax()), "{fd} vs {an}");
        }
    }

    #[test]
    fn bad_parameters() {
        let j = Vector2::new(1.0, 1.0);
        assert!(DisturbanceRejection::new(j, Vector2::new(0.0, 1.0), Summing::Force, 0.0).is_err());
        assert!(
            DisturbanceRejection::new(j, Vector2::new(1.0, 1.0), Summing::Force, -1.0).is_err()
        );
        assert!(DisturbanceRejection::new(Vector2::new(0.0, 1.0), j, Summing::Force, 1.0).is_err());
    }
}
