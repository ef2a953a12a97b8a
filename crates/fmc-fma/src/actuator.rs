//! The general multi-input actuator: `N` prime movers summed at chosen scales, in series
//! (velocity summing) or in parallel (force summing), as section 6.4.2/6.4.3 and table 6-5
//! describe.
//!
//! The transmission is written in `K` generalised coordinates `ξ`: the prime-mover speeds
//! are `q̇_M = S ξ̇` and the output speed is `q̇ = cᵀ ξ̇`. Both summing types are special
//! cases:
//!
//! * **velocity summing** (series, eq. 6-2..6-4; the FMA's 2-DOF differential, eq. 5-5):
//!   `ξ = q_M` (`K = N`), `S = I`, `c = g`: `q̇ = Σ gᵢ q̇_Mᵢ`. Statics: every prime mover
//!   carries the output torque scaled by its own coefficient, `τ_M = Gᵀ τ`; the motion is
//!   redundant (an `N − 1`-dimensional internal motion in the null space of `G`).
//! * **force summing** (parallel, eq. 6-5..6-7): `ξ = q` (`K = 1`), `Sᵢ = 1/gᵢ`, `c = 1`:
//!   every prime mover turns with the output, `q̇_Mᵢ = q̇ / gᵢ`, and the torques add,
//!   `τ = Σ τ_Mᵢ / gᵢ`; the torque distribution is redundant.
//!
//! The dynamics follow from Lagrange's equations with the rotor inertias `J`, the output
//! inertia `I`: `M = Sᵀ J S + I c cᵀ`, generalised forces
//! `f = Sᵀ (τ_em − B q̇_M − F_M) − c (F(q̇) + G(q) + τ_ext)`. For the FMA this is the
//! *coupled* model: `M = diag(J) + I g gᵀ` has the off-diagonal `I g₁ g₂` that couples the
//! prime movers dynamically, which the thesis's eq. 5-14 leaves out.

use fmc_criteria::Summing;
use nalgebra::{SMatrix, SVector};

use crate::error::{FmaError, positive};
use crate::params::PrimeMover;

/// A multi-input actuator with `N` prime movers and `K` generalised coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiInput<const N: usize, const K: usize> {
    movers: [PrimeMover; N],
    scales: [f64; N],
    summing: Summing,
    s: SMatrix<f64, N, K>,
    c: SVector<f64, K>,
}

fn check_movers<const N: usize>(
    movers: &[PrimeMover; N],
    scales: &[f64; N],
) -> Result<(), FmaError> {
    if N == 0 {
        return Err(FmaError::InvalidParameter {
            name: "movers",
            reason: "an actuator needs at least one prime mover",
        });
    }
    for m in movers {
        m.validate()?;
    }
    for g in scales {
        if !(g.is_finite() && *g != 0.0) {
            return Err(FmaError::InvalidParameter {
                name: "scales",
                reason: "every scale must be finite and non-zero",
            });
        }
    }
    Ok(())
}

impl<const N: usize> MultiInput<N, N> {
    /// Velocity summing (series): `q̇ = Σ gᵢ q̇_Mᵢ`, with `gᵢ` the output speed per speed of
    /// prime mover `i` (e.g. the FMA's `[g₁, g₂]` of eq. 5-10, 5-11).
    pub fn velocity_summing(movers: [PrimeMover; N], scales: [f64; N]) -> Result<Self, FmaError> {
        check_movers(&movers, &scales)?;
        Ok(MultiInput {
            movers,
            scales,
            summing: Summing::Velocity,
            s: SMatrix::<f64, N, N>::identity(),
            c: SVector::<f64, N>::from_row_slice(&scales),
        })
    }
}

impl<const N: usize> MultiInput<N, 1> {
    /// Force summing (parallel): every prime mover geared to the output at `1/gᵢ : 1`.
    pub fn force_summing(movers: [PrimeMover; N], scales: [f64; N]) -> Result<Self, FmaError> {
        check_movers(&movers, &scales)?;
        Ok(MultiInput {
            movers,
            scales,
            summing: Summing::Force,
            s: SMatrix::<f64, N, 1>::from_fn(|i, _| 1.0 / scales[i]),
            c: SVector::<f64, 1>::new(1.0),
        })
    }
}

impl<const N: usize, const K: usize> MultiInput<N, K> {
    /// The prime movers.
    pub fn movers(&self) -> &[PrimeMover; N] {
        &self.movers
    }

    /// Mutable access to the prime movers (e.g. to change ratings or add motor friction).
    /// The transmission is unchanged.
    pub fn movers_mut(&mut self) -> &mut [PrimeMover; N] {
        &mut self.movers
    }

    /// The scales `gᵢ` (output speed per prime-mover speed).
    pub fn scales(&self) -> &[f64; N] {
        &self.scales
    }

    /// The summing type.
    pub fn summing(&self) -> Summing {
        self.summing
    }

    /// `S` of `q̇_M = S ξ̇`.
    pub fn s(&self) -> &SMatrix<f64, N, K> {
        &self.s
    }

    /// `c` of `q̇ = cᵀ ξ̇`.
    pub fn c(&self) -> &SVector<f64, K> {
        &self.c
    }

    /// The row `[G_p^o] = [g₁ … g_N]` of output speed per prime-mover speed (velocity
    /// summing) — for force summing the same numbers, each valid alone.
    pub fn g_row(&self) -> SMatrix<f64, 1, N> {
        SMatrix::<f64, 1, N>::from_row_slice(&self.scales)
    }

    /// The rotor inertias `J`.
    pub fn rotor_inertias(&self) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| self.movers[i].motor.rotor_inertia)
    }

    /// The generalised mass matrix `M = Sᵀ diag(J) S + I c cᵀ` for an output inertia `I`.
    pub fn mass_matrix(&self, output_inertia: f64) -> SMatrix<f64, K, K> {
        let j = SMatrix::<f64, N, N>::from_diagonal(&self.rotor_inertias());
        self.s.transpose() * j * self.s + self.c * self.c.transpose() * output_inertia
    }

    /// Generalised coordinates that put the output at `q` with the prime movers in the
    /// least-squares split: `ξ = c q / (cᵀc)`.
    pub fn xi_for_output(&self, q: f64) -> Result<SVector<f64, K>, FmaError> {
        let n = positive("|c|²", self.c.norm_squared())?;
        Ok(self.c * (q / n))
    }

    /// The output inertia reflected to each prime mover alone, `I gᵢ²`… and its rotor
    /// inertia, as the ratio `I gᵢ² / Jᵢ`: how much of what prime mover `i` accelerates is
    /// the load (a measure of how "soft" it is against the output).
    pub fn load_to_rotor_ratio(&self, output_inertia: f64) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| {
            output_inertia * self.scales[i] * self.scales[i] / self.movers[i].motor.rotor_inertia
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear::StarCompound;

    #[test]
    fn fma_mass_matrix_is_coupled() {
        let g = StarCompound::thesis().closed_form();
        let a =
            MultiInput::velocity_summing([PrimeMover::motion(), PrimeMover::force()], [g.g1, g.g2])
                .unwrap();
        let m = a.mass_matrix(1.304);
        assert!((m[(0, 1)] - 1.304 * g.g1 * g.g2).abs() < 1e-15);
        assert!((m[(0, 0)] - (5.4e-6 + 1.304 * g.g1 * g.g1)).abs() < 1e-15);
        // The link dominates the motion motor's inertia: it is "stiff" against the output.
        assert!(a.load_to_rotor_ratio(1.304)[0] > 10.0);
        assert!((a.xi_for_output(1.0).unwrap().dot(a.c()) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn force_summing_transmission_and_errors() {
        let f = PrimeMover::force();
        let a = MultiInput::force_summing([f, f], [0.1, 0.2]).unwrap();
        assert_eq!(a.s()[(1, 0)], 5.0);
        let m = a.mass_matrix(2.0);
        assert!((m[(0, 0)] - (2.0 + 8.9e-5 * (100.0 + 25.0))).abs() < 1e-12);
        assert!(MultiInput::force_summing([f, f], [0.1, 0.0]).is_err());
        let mut bad = f;
        bad.motor.gear_ratio = 2.0;
        assert!(MultiInput::velocity_summing([bad], [0.1]).is_err());
    }
}
