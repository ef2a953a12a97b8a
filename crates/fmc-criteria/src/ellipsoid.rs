//! Velocity and force ellipsoids (table 5-5: "velocity ellipsoids", "force ellipsoids")
//! of an `M × N` g-function matrix `G` (output velocity `u̇ = G q̇`, input torques
//! `τ = Gᵀ f`): the prime-mover-to-output matrix `[G_p^o]` of an actuator (eq. 5-5) or an
//! arm's Jacobian.
//!
//! * velocity ellipsoid: `{G q̇ : q̇ᵀ W q̇ ≤ 1}` = `{u : uᵀ A⁻¹ u ≤ 1}`, `A = G W⁻¹ Gᵀ`;
//! * force ellipsoid: `{f : (Gᵀf)ᵀ W (Gᵀf) ≤ 1}` = `{f : fᵀ (G W Gᵀ) f ≤ 1}`.
//!
//! With `W = diag(1/q̇_maxᵢ²)` (resp. `diag(1/τ_maxᵢ²)`) the ellipsoids are the output
//! velocities (forces) reachable with normalised inputs. For a single output (`M = 1`,
//! every actuator) an ellipsoid is a segment of half-length [`Ellipsoid::semi_axes`]`[0]`.
//!
//! Eigen-decomposition by cyclic Jacobi rotations on the fixed-size matrix: no allocation.

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use crate::error::{CriteriaError, all_finite};

/// An ellipsoid `{x : xᵀ A⁻¹ x ≤ 1}` given by its shape matrix `A` (symmetric positive
/// definite), with principal semi-axes and directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid<const M: usize> {
    /// The shape matrix `A`.
    pub shape: SMatrix<f64, M, M>,
    /// Principal semi-axis lengths `√λᵢ(A)`, in decreasing order.
    pub semi_axes: SVector<f64, M>,
    /// Unit principal directions, column `i` for `semi_axes[i]`.
    pub axes: SMatrix<f64, M, M>,
}

impl<const M: usize> Ellipsoid<M> {
    fn from_shape(shape: SMatrix<f64, M, M>) -> Result<Self, CriteriaError> {
        let (vals, vecs) = symmetric_eigen(&shape);
        if vals.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(CriteriaError::Singular {
                what: "the ellipsoid's shape matrix",
            });
        }
        Ok(Ellipsoid {
            shape,
            semi_axes: vals.map(f64::sqrt),
            axes: vecs,
        })
    }

    /// The product of the semi-axes (the volume up to the unit ball's volume): for a
    /// velocity ellipsoid with `W = I`, Yoshikawa's manipulability.
    pub fn volume_measure(&self) -> f64 {
        self.semi_axes.iter().product()
    }

    /// The ratio of the largest to the smallest semi-axis (≥ 1): the isotropy criterion.
    pub fn condition(&self) -> f64 {
        self.semi_axes[0] / self.semi_axes[M - 1]
    }

    /// The extent of the ellipsoid along a direction `u` (need not be unit):
    /// `r = ‖u‖ / √(uᵀ A⁻¹ u)`.
    pub fn radius_along(&self, u: &SVector<f64, M>) -> Result<f64, CriteriaError> {
        all_finite("direction", u.iter())?;
        let n = u.norm();
        if n == 0.0 {
            return Err(CriteriaError::InvalidParameter {
                name: "direction",
                reason: "must not be zero",
            });
        }
        let u = u / n;
        let chol = Cholesky::<f64, Const<M>>::new(self.shape).ok_or(CriteriaError::Singular {
            what: "the ellipsoid's shape matrix",
        })?;
        Ok(1.0 / u.dot(&chol.solve(&u)).sqrt())
    }
}

fn check<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    w: &SMatrix<f64, N, N>,
) -> Result<Cholesky<f64, Const<N>>, CriteriaError> {
    all_finite("G", g.iter())?;
    all_finite("W", w.iter())?;
    if M > N {
        return Err(CriteriaError::DimensionMismatch {
            what: "an ellipsoid of G needs no more outputs than inputs",
        });
    }
    Cholesky::<f64, Const<N>>::new(*w).ok_or(CriteriaError::Singular { what: "W" })
}

/// The velocity ellipsoid of `G` under the input weight `W` (shape `A = G W⁻¹ Gᵀ`).
///
/// ```
/// use fmc_criteria::ellipsoid::velocity_ellipsoid;
/// use nalgebra::{Matrix1x2, Matrix2};
/// // The FMA: with unit prime-mover speeds the output speed reaches √(g1² + g2²).
/// let g = Matrix1x2::new(0.007341, -0.10111);
/// let e = velocity_ellipsoid(&g, &Matrix2::identity())?;
/// assert!((e.semi_axes[0] - (0.007341f64.powi(2) + 0.10111f64.powi(2)).sqrt()).abs() < 1e-12);
/// # Ok::<(), fmc_criteria::CriteriaError>(())
/// ```
pub fn velocity_ellipsoid<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    w: &SMatrix<f64, N, N>,
) -> Result<Ellipsoid<M>, CriteriaError> {
    let chol = check(g, w)?;
    let a = g * chol.solve(&g.transpose());
    Ellipsoid::from_shape(a)
}

/// The force ellipsoid of `G` under the input weight `W` (shape `A = (G W Gᵀ)⁻¹`).
pub fn force_ellipsoid<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    w: &SMatrix<f64, N, N>,
) -> Result<Ellipsoid<M>, CriteriaError> {
    check(g, w)?;
    let b = g * w * g.transpose();
    let chol =
        Cholesky::<f64, Const<M>>::new(b).ok_or(CriteriaError::Singular { what: "G W Gᵀ" })?;
    Ellipsoid::from_shape(chol.inverse())
}

/// The derivative of the velocity ellipsoid's extent along `u` with respect to a
/// configuration variable, given `dg = ∂G/∂q_k`:
/// `∂r/∂q_k = ½ r³ ûᵀ A⁻¹ (∂A) A⁻¹ û`, `∂A = dG W⁻¹ Gᵀ + G W⁻¹ dGᵀ`.
pub fn velocity_radius_derivative<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    dg: &SMatrix<f64, M, N>,
    w: &SMatrix<f64, N, N>,
    u: &SVector<f64, M>,
) -> Result<f64, CriteriaError> {
    let chol = check(g, w)?;
    all_finite("dG", dg.iter())?;
    let e = velocity_ellipsoid(g, w)?;
    let r = e.radius_along(u)?;
    let u = u / u.norm();
    let winv_gt = chol.solve(&g.transpose());
    let da = dg * winv_gt + winv_gt.transpose() * dg.transpose();
    let ca =
        Cholesky::<f64, Const<M>>::new(e.shape).ok_or(CriteriaError::Singular { what: "A" })?;
    let y = ca.solve(&u);
    Ok(0.5 * r * r * r * y.dot(&(da * y)))
}

/// Eigenvalues (decreasing) and unit eigenvectors (columns) of a symmetric matrix by
/// cyclic Jacobi rotations.
pub(crate) fn symmetric_eigen<const M: usize>(
    a: &SMatrix<f64, M, M>,
) -> (SVector<f64, M>, SMatrix<f64, M, M>) {
    let mut a = *a;
    let mut v = SMatrix::<f64, M, M>::identity();
    let scale = a.amax().max(f64::MIN_POSITIVE);
    for _sweep in 0..60 {
        let mut off = 0.0;
        for p in 0..M {
            for q in (p + 1)..M {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..M {
            for q in (p + 1)..M {
                if a[(p, q)].abs() <= f64::MIN_POSITIVE {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * a[(p, q)]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..M {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..M {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..M {
                    let vkp = v[(k, p)];
                    let vkq = v[(k, q)];
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    // Sort decreasing (selection sort on the fixed size).
    let mut vals = SVector::<f64, M>::from_fn(|i, _| a[(i, i)]);
    for i in 0..M {
        let mut best = i;
        for j in (i + 1)..M {
            if vals[j] > vals[best] {
                best = j;
            }
        }
        if best != i {
            vals.swap_rows(i, best);
            v.swap_columns(i, best);
        }
    }
    (vals, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2x3, Matrix3, Vector2};
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn jacobi_reconstructs_the_matrix(m in prop::array::uniform9(-2.0..2.0f64)) {
            let b = Matrix3::from_row_slice(&m);
            let a = b * b.transpose() + Matrix3::identity() * 0.1;
            let (l, v) = symmetric_eigen(&a);
            let rec = v * Matrix3::from_diagonal(&l) * v.transpose();
            prop_assert!((rec - a).amax() < 1e-10);
            prop_assert!((v.transpose() * v - Matrix3::identity()).amax() < 1e-10);
            prop_assert!(l[0] >= l[1] && l[1] >= l[2]);
        }

        #[test]
        fn ellipsoid_radius_is_the_constrained_maximum(
            gv in prop::array::uniform6(-1.0..1.0f64), ang in 0.0..std::f64::consts::TAU,
        ) {
            // The extent along u is the largest α with α u = G q̇, ‖q̇‖ ≤ 1 (W = I): that is
            // α = 1/‖G⁺ u‖ for the minimum-norm q̇ = G⁺(α u).
            let g = Matrix2x3::from_row_slice(&gv);
            prop_assume!((g * g.transpose()).determinant() > 1e-2);
            let e = velocity_ellipsoid(&g, &Matrix3::identity()).unwrap();
            let u = Vector2::new(ang.cos(), ang.sin());
            let gp = fmc_math::linalg::right_pinv(&g).unwrap();
            let alpha = 1.0 / (gp * u).norm();
            prop_assert!((e.radius_along(&u).unwrap() - alpha).abs() < 1e-9 * (1.0 + alpha));
            // Force and velocity ellipsoids are reciprocal (duality of g-functions).
            let f = force_ellipsoid(&g, &Matrix3::identity()).unwrap();
            for i in 0..2 {
                let a = e.axes.column(i).into_owned();
                let rf = f.radius_along(&a).unwrap();
                prop_assert!((rf * e.radius_along(&a).unwrap() - 1.0).abs() < 1e-8);
            }
        }

        #[test]
        fn radius_derivative_matches_finite_differences(
            gv in prop::array::uniform6(-1.0..1.0f64), dv in prop::array::uniform6(-1.0..1.0f64),
        ) {
            let g = Matrix2x3::from_row_slice(&gv);
            prop_assume!((g * g.transpose()).determinant() > 1e-2);
            let dg = Matrix2x3::from_row_slice(&dv);
            let w = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 2.0, 0.5));
            let u = Vector2::new(0.6, -0.8);
            let h = 1e-6;
            let r = |m: &Matrix2x3<f64>| velocity_ellipsoid(m, &w).unwrap().radius_along(&u).unwrap();
            let fd = (r(&(g + dg * h)) - r(&(g - dg * h))) / (2.0 * h);
            let an = velocity_radius_derivative(&g, &dg, &w, &u).unwrap();
            prop_assert!((fd - an).abs() < 1e-5 * (1.0 + an.abs()));
        }
    }

    #[test]
    fn single_output_segments() {
        let g = nalgebra::Matrix1x2::new(0.007341, -0.10111);
        let lim = nalgebra::Matrix2::from_diagonal(&Vector2::new(
            1.0 / 0.5f64.powi(2),
            1.0 / 5.0f64.powi(2),
        ));
        let f = force_ellipsoid(&g, &lim).unwrap();
        // Torques τ_M = Gᵀ f under ‖diag(1/τmax) τ_M‖ ≤ 1.
        let expect = 1.0 / ((0.007341f64 / 0.5).powi(2) + (0.10111f64 / 5.0).powi(2)).sqrt();
        assert!((f.semi_axes[0] - expect).abs() < 1e-9);
        assert!((f.condition() - 1.0).abs() < 1e-12);
        assert!(velocity_ellipsoid(&g, &nalgebra::Matrix2::zeros()).is_err());
        assert!(
            force_ellipsoid(
                &nalgebra::Matrix1x2::zeros(),
                &nalgebra::Matrix2::identity()
            )
            .is_err()
        );
    }
}
