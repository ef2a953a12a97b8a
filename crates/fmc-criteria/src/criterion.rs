//! The criterion trait, the weighted norm of eq. 5-16 / 5-33 and the homogeneous term of
//! eq. 5-36.

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use crate::error::{CriteriaError, all_finite};

/// The actuation domain a criterion belongs to (the columns of table 5-5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Domain {
    /// Force criteria: force tracking error, force ellipsoids, load capacity.
    Force,
    /// Motion criteria: motion tracking error, velocity ellipsoids, motion range.
    Motion,
    /// Mixed force/motion criteria: precision, accuracy, disturbance rejection,
    /// power/energy, kinetic-energy partition.
    Mixed,
}

/// A scalar performance criterion `h(x)` of an `N`-vector with its exact gradient, the
/// form the null-space term of eq. 5-36 needs (`q̇₀ = k ∇h`).
///
/// Implementations must return a finite value and gradient for finite `x` (they are
/// built from checked parameters) and may return NaN for non-finite `x`; callers at a
/// public boundary check their inputs.
pub trait Criterion<const N: usize> {
    /// A short identifier, e.g. `"weighted-norm"`.
    fn name(&self) -> &'static str;
    /// The column of table 5-5 the criterion belongs to.
    fn domain(&self) -> Domain;
    /// The value `h(x)`.
    fn value(&self, x: &SVector<f64, N>) -> f64;
    /// The gradient `∇h(x)`.
    fn gradient(&self, x: &SVector<f64, N>) -> SVector<f64, N>;
}

/// The homogeneous velocity of eq. 5-36, `q̇₀ = k ∇h(x)`: `k > 0` locally maximises `h`,
/// `k < 0` minimises it. Project it with `I − G⁺G` (eq. 5-34) before use.
pub fn homogeneous_velocity<const N: usize, C: Criterion<N> + ?Sized>(
    criterion: &C,
    x: &SVector<f64, N>,
    k: f64,
) -> SVector<f64, N> {
    criterion.gradient(x) * k
}

/// Central finite-difference gradient of a criterion with step `h` — the check every
/// analytic gradient in this crate is tested against, public so that users can check
/// their own criteria.
pub fn finite_difference_gradient<const N: usize, C: Criterion<N> + ?Sized>(
    criterion: &C,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let mut g = SVector::<f64, N>::zeros();
    for i in 0..N {
        let mut xp = *x;
        let mut xm = *x;
        xp[i] += h;
        xm[i] -= h;
        g[i] = (criterion.value(&xp) - criterion.value(&xm)) / (2.0 * h);
    }
    g
}

/// The weighted quadratic norm of eq. 5-16 and eq. 5-33,
/// `φ(x) = ½ (x − x₀)ᵀ W (x − x₀)`, with `W` symmetric positive definite and `x₀` an
/// arbitrary reference (`x₀ = 0` gives eq. 5-16). Its minimiser under the constraint
/// `G x = u` is the weighted right pseudo-inverse solution (eq. 5-17, 5-18, 5-34).
///
/// With `W` the rotor inertia matrix it is the rotors' kinetic energy; with the thesis's
/// `W = diag(1, w)` (eq. 5-30) a weighted norm of the prime-mover velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightedNorm<const N: usize> {
    w: SMatrix<f64, N, N>,
    x0: SVector<f64, N>,
}

impl<const N: usize> WeightedNorm<N> {
    /// A weighted norm after checking that `W` is finite, symmetric (to `1e-12`
    /// relative) and positive definite and that `x₀` is finite.
    pub fn new(w: SMatrix<f64, N, N>, x0: SVector<f64, N>) -> Result<Self, CriteriaError> {
        all_finite("W", w.iter())?;
        all_finite("x0", x0.iter())?;
        let scale = w.amax().max(f64::MIN_POSITIVE);
        if (w - w.transpose()).amax() > 1e-12 * scale {
            return Err(CriteriaError::InvalidParameter {
                name: "W",
                reason: "must be symmetric",
            });
        }
        if Cholesky::<f64, Const<N>>::new(w).is_none() {
            return Err(CriteriaError::Singular { what: "W" });
        }
        Ok(WeightedNorm { w, x0 })
    }

    /// The weight `W`.
    pub fn weight(&self) -> &SMatrix<f64, N, N> {
        &self.w
    }

    /// The reference `x₀`.
    pub fn reference(&self) -> &SVector<f64, N> {
        &self.x0
    }
}

impl<const N: usize> Criterion<N> for WeightedNorm<N> {
    fn name(&self) -> &'static str {
        "weighted-norm"
    }
    fn domain(&self) -> Domain {
        Domain::Mixed
    }
    fn value(&self, x: &SVector<f64, N>) -> f64 {
        let e = x - self.x0;
        0.5 * e.dot(&(self.w * e))
    }
    fn gradient(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        self.w * (x - self.x0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};
    use proptest::prelude::*;

    #[test]
    fn weighted_norm_rejects_bad_weights() {
        let x0 = Vector2::zeros();
        assert!(WeightedNorm::new(Matrix2::new(1.0, 0.5, 0.0, 1.0), x0).is_err());
        assert!(matches!(
            WeightedNorm::new(Matrix2::new(1.0, 0.0, 0.0, -1.0), x0),
            Err(CriteriaError::Singular { .. })
        ));
        assert!(WeightedNorm::new(Matrix2::new(f64::NAN, 0.0, 0.0, 1.0), x0).is_err());
        assert!(WeightedNorm::new(Matrix2::identity(), Vector2::new(f64::INFINITY, 0.0)).is_err());
    }

    proptest! {
        #[test]
        fn weighted_norm_gradient_matches_finite_differences(
            a in 0.1..10.0f64, b in 0.1..10.0f64, c in -0.05..0.05f64,
            x in prop::array::uniform2(-50.0..50.0f64), x0 in prop::array::uniform2(-5.0..5.0f64),
        ) {
            let w = Matrix2::new(a, c, c, b);
            let h = WeightedNorm::new(w, Vector2::from(x0)).unwrap();
            let x = Vector2::from(x);
            let fd = finite_difference_gradient(&h, &x, 1e-4);
            prop_assert!((fd - h.gradient(&x)).amax() < 1e-6 * (1.0 + x.amax() * 10.0));
            prop_assert!(h.value(&x) >= 0.0);
        }

        #[test]
        fn a_step_against_the_gradient_in_the_null_space_lowers_the_norm(
            w2 in 1.0..200.0f64, u in -1.0..1.0f64, z in -30.0..30.0f64,
        ) {
            // G = [g1 g2] of the FMA (eq. 5-12). Starting from any solution of G x = u, the
            // projected gradient step of eq. 5-34/5-36 does not increase φ.
            let g = nalgebra::Matrix1x2::new(0.007341, -0.10111);
            let w = Matrix2::new(1.0, 0.0, 0.0, w2);
            let h = WeightedNorm::new(w, Vector2::zeros()).unwrap();
            let gp = fmc_math::linalg::weighted_right_pinv(&g, &Matrix2::identity()).unwrap();
            let p = fmc_math::linalg::null_space_projector(&g, &gp);
            let x = gp * nalgebra::Vector1::new(u) + p * Vector2::new(z, z * 0.3);
            let step = p * homogeneous_velocity(&h, &x, -1e-4);
            prop_assert!((g * (x + step))[0] - u < 1e-9);
            prop_assert!(h.value(&(x + step)) <= h.value(&x) + 1e-12);
        }
    }
}
