//! Manipulability of an arm (Yoshikawa's measure) on a 6 × N Jacobian, with its gradient
//! from the Jacobian's derivatives (the h-functions): checked forms of
//! `fmc_math::linalg::manipulability` and `fmc_math::linalg::manipulability_gradient`, the
//! one implementation that kinematics and control use too.

use nalgebra::Matrix6xX;

use crate::error::{CriteriaError, all_finite};

/// Manipulability of a 6 × N Jacobian: the product of its `min(6, N)` singular values, the
/// volume of the velocity ellipsoid up to a constant — `√det(J Jᵀ)` for `N ≥ 6`
/// (Yoshikawa), `√det(JᵀJ)` for `N < 6` (where `J Jᵀ` is singular). Zero at a
/// singularity. Allocates nothing.
///
/// # Errors
/// [`CriteriaError::NotFinite`] on a non-finite entry, [`CriteriaError::DimensionMismatch`]
/// for a Jacobian without columns.
pub fn manipulability(j: &Matrix6xX<f64>) -> Result<f64, CriteriaError> {
    check(j)?;
    Ok(fmc_math::linalg::manipulability(j))
}

fn check(j: &Matrix6xX<f64>) -> Result<(), CriteriaError> {
    all_finite("Jacobian", j.iter())?;
    if j.ncols() == 0 {
        return Err(CriteriaError::DimensionMismatch {
            what: "manipulability needs at least one column",
        });
    }
    Ok(())
}

/// The gradient of [`manipulability`] with respect to the joint positions, from the
/// derivatives `dj[k] = ∂J/∂q_k` (for a serial arm, the h-functions / Hessian slices of
/// `fmc-kinematics`: column `i` of `∂J/∂q_k` is `H(i, k)`):
///
/// `∂w/∂q_k = w · tr((J Jᵀ)⁻¹ ∂J/∂q_k Jᵀ)` for `N ≥ 6`,
/// `∂w/∂q_k = w · tr((JᵀJ)⁻¹ Jᵀ ∂J/∂q_k)` for `N < 6`.
///
/// Writes into `out` (length N) without allocating.
///
/// # Errors
/// At a singularity (the Gram matrix `J Jᵀ` or `JᵀJ` not positive definite), on
/// mismatched sizes or non-finite entries.
pub fn manipulability_gradient(
    j: &Matrix6xX<f64>,
    dj: &[Matrix6xX<f64>],
    out: &mut [f64],
) -> Result<(), CriteriaError> {
    check(j)?;
    fmc_math::linalg::manipulability_gradient(j, dj, out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// An `n`-joint "arm" whose Jacobian is a smooth, generic analytic function of q:
    /// `J_rc = δ_rc + 0.3 sin((r + 1) q_c + 0.2 c) + 0.1 cos((c + ½) q_m)`, `m = (c + r) mod n`.
    fn jac(q: &[f64]) -> Matrix6xX<f64> {
        let n = q.len();
        Matrix6xX::from_fn(n, |r, c| {
            let base = if r == c { 1.0 } else { 0.0 };
            base + 0.3 * ((r + 1) as f64 * q[c] + 0.2 * c as f64).sin()
                + 0.1 * (q[(c + r) % n] * (c as f64 + 0.5)).cos()
        })
    }

    /// `∂J/∂q_k`, analytically.
    fn djac(q: &[f64], k: usize) -> Matrix6xX<f64> {
        let n = q.len();
        Matrix6xX::from_fn(n, |r, c| {
            let mut d = 0.0;
            if k == c {
                d += 0.3 * (r + 1) as f64 * ((r + 1) as f64 * q[c] + 0.2 * c as f64).cos();
            }
            let m = (c + r) % n;
            if k == m {
                d -= 0.1 * (c as f64 + 0.5) * (q[m] * (c as f64 + 0.5)).sin();
            }
            d
        })
    }

    fn check_gradient(q: &[f64]) -> Result<(), TestCaseError> {
        let n = q.len();
        let j = jac(q);
        prop_assume!(manipulability(&j).unwrap() > 1e-3);
        let dj: Vec<Matrix6xX<f64>> = (0..n).map(|k| djac(q, k)).collect();
        let mut g = vec![0.0; n];
        manipulability_gradient(&j, &dj, &mut g).unwrap();
        let h = 1e-6;
        for k in 0..n {
            let mut qp = q.to_vec();
            let mut qm = q.to_vec();
            qp[k] += h;
            qm[k] -= h;
            let fd = (manipulability(&jac(&qp)).unwrap() - manipulability(&jac(&qm)).unwrap())
                / (2.0 * h);
            prop_assert!(
                (fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()),
                "n={n} k={k}: {fd} vs {}",
                g[k]
            );
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn gradient_matches_finite_differences_of_the_measure_for_4_6_and_7_joints(
            q in prop::collection::vec(-1.5..1.5f64, 7),
        ) {
            for n in [4, 6, 7] {
                check_gradient(&q[..n])?;
            }
        }
    }

    #[test]
    fn the_measure_is_the_singular_value_product_below_at_and_above_six_columns() {
        let q = [0.1, -0.4, 0.7, 1.1, -0.3, 0.5, 0.2];
        for n in [4, 6, 7] {
            let j = jac(&q[..n]);
            let sv = fmc_math::dense::singular_values(&nalgebra::DMatrix::from_fn(6, n, |r, c| {
                j[(r, c)]
            }))
            .unwrap();
            let product: f64 = sv.iter().take(n.min(6)).product();
            let w = manipulability(&j).unwrap();
            assert!(w > 0.1, "n={n}: {w}");
            assert!((w - product).abs() < 1e-10, "n={n}: {w} vs {product}");
        }
    }

    #[test]
    fn singular_and_malformed_jacobians() {
        let mut j = Matrix6xX::<f64>::identity(6);
        assert!((manipulability(&j).unwrap() - 1.0).abs() < 1e-12);
        j[(5, 5)] = 0.0;
        assert_eq!(manipulability(&j).unwrap(), 0.0);
        let dj = vec![Matrix6xX::zeros(6); 6];
        let mut out = [0.0; 6];
        assert!(manipulability_gradient(&j, &dj, &mut out).is_err());
        // Fewer than six columns: the product of the N singular values, not zero.
        assert_eq!(manipulability(&Matrix6xX::zeros(5)).unwrap(), 0.0);
        assert!((manipulability(&Matrix6xX::identity(5)).unwrap() - 1.0).abs() < 1e-12);
        assert!(manipulability(&Matrix6xX::zeros(0)).is_err());
        let mut nan = Matrix6xX::<f64>::identity(6);
        nan[(0, 0)] = f64::NAN;
        assert!(matches!(
            manipulability(&nan),
            Err(CriteriaError::NotFinite { .. })
        ));
        let mut out5 = [0.0; 5];
        assert!(manipulability_gradient(&Matrix6xX::identity(6), &dj, &mut out5).is_err());
    }
}
