//! Dynamic-size decompositions on faer: singular values, a rank-revealing
//! pseudo-inverse, and linear least squares.
//!
//! These allocate and are meant for set-up, identification and analysis, not for the
//! control cycle (use the fixed-size and output-argument routines of [`crate::linalg`]
//! there). Inputs and outputs are nalgebra matrices; the conversion to faer is internal.

use faer::Mat;
use faer::linalg::solvers::SolveLstsqCore;
use nalgebra::{DMatrix, DVector};

use crate::LinalgError;

fn to_faer(a: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

fn check_finite(a: &DMatrix<f64>, what: &'static str) -> Result<(), LinalgError> {
    if a.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(LinalgError::NotFinite { what })
    }
}

/// The singular values of `a`, largest first.
///
/// ```
/// use nalgebra::DMatrix;
/// let a = DMatrix::from_row_slice(2, 3, &[3.0, 0.0, 0.0, 0.0, 0.0, 4.0]);
/// let s = fmc_math::dense::singular_values(&a).unwrap();
/// assert!((s[0] - 4.0).abs() < 1e-12 && (s[1] - 3.0).abs() < 1e-12);
/// ```
pub fn singular_values(a: &DMatrix<f64>) -> Result<DVector<f64>, LinalgError> {
    check_finite(a, "matrix")?;
    if a.is_empty() {
        return Ok(DVector::zeros(0));
    }
    let s = to_faer(a)
        .singular_values()
        .map_err(|_| LinalgError::Singular {
            what: "SVD did not converge for the matrix",
        })?;
    Ok(DVector::from_vec(s))
}

/// The 2-norm condition number `σ_max / σ_min` of `a` (over its `min(rows, cols)`
/// singular values); infinite when `a` is rank deficient.
pub fn condition_number(a: &DMatrix<f64>) -> Result<f64, LinalgError> {
    let s = singular_values(a)?;
    match (s.iter().next(), s.iter().next_back()) {
        (Some(&max), Some(&min)) if min > 0.0 => Ok(max / min),
        (Some(_), Some(_)) => Ok(f64::INFINITY),
        _ => Err(LinalgError::DimensionMismatch {
            what: "condition number of an empty matrix",
        }),
    }
}

/// The Moore-Penrose pseudo-inverse `A⁺ = V Σ⁺ Uᵀ` by SVD. Singular values below
/// `rcond · σ_max` are treated as zero, so the result is well defined for rank-deficient
/// matrices (where the closed forms of eq. 5-18 / 5-19 fail).
///
/// ```
/// use nalgebra::DMatrix;
/// let a = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0]); // rank 1
/// let p = fmc_math::dense::pseudo_inverse(&a, 1e-12).unwrap();
/// assert!((&a * &p * &a - &a).amax() < 1e-12);
/// ```
pub fn pseudo_inverse(a: &DMatrix<f64>, rcond: f64) -> Result<DMatrix<f64>, LinalgError> {
    check_finite(a, "matrix")?;
    let (m, n) = a.shape();
    if m == 0 || n == 0 {
        return Ok(DMatrix::zeros(n, m));
    }
    let svd = to_faer(a).thin_svd().map_err(|_| LinalgError::Singular {
        what: "SVD did not converge for the matrix",
    })?;
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let k = s.nrows();
    let smax = if k > 0 { s[0] } else { 0.0 };
    let cutoff = rcond.max(0.0) * smax;
    let mut out = DMatrix::zeros(n, m);
    for r in 0..k {
        let sr = s[r];
        if sr <= cutoff || sr == 0.0 {
            continue;
        }
        let inv = 1.0 / sr;
        for i in 0..n {
            let vi = v[(i, r)] * inv;
            for j in 0..m {
                out[(i, j)] += vi * u[(j, r)];
            }
        }
    }
    Ok(out)
}

/// The least-squares solution `x = argmin ‖A x − b‖₂` for a full-column-rank `A` with at
/// least as many rows as columns, by column-pivoted QR.
///
/// Errors when the shapes disagree, when `A` has fewer rows than columns, or when `A` is
/// rank deficient (to `1e-12` relative to its largest column), since the minimiser is then
/// not unique: use [`pseudo_inverse`] for the minimum-norm one.
///
/// ```
/// use nalgebra::{DMatrix, DVector};
/// // Fit y = 2 + 3 t through four exact points.
/// let a = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0]);
/// let b = DVector::from_vec(vec![2.0, 5.0, 8.0, 11.0]);
/// let x = fmc_math::dense::least_squares(&a, &b).unwrap();
/// assert!((x[0] - 2.0).abs() < 1e-12 && (x[1] - 3.0).abs() < 1e-12);
/// ```
pub fn least_squares(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<DVector<f64>, LinalgError> {
    check_finite(a, "least-squares matrix")?;
    if !b.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NotFinite {
            what: "least-squares right-hand side",
        });
    }
    let (m, n) = a.shape();
    if b.len() != m {
        return Err(LinalgError::DimensionMismatch {
            what: "least-squares right-hand side length differs from the matrix rows",
        });
    }
    if m < n || n == 0 {
        return Err(LinalgError::DimensionMismatch {
            what: "least squares needs at least as many equations as unknowns",
        });
    }
    let s = singular_values(a)?;
    if s[n - 1] <= 1e-12 * s[0] {
        return Err(LinalgError::Singular {
            what: "least-squares matrix (rank deficient)",
        });
    }
    let qr = to_faer(a).col_piv_qr();
    let mut rhs = Mat::from_fn(m, 1, |i, _| b[i]);
    qr.solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
    Ok(DVector::from_fn(n, |i, _| rhs[(i, 0)]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_inverse_satisfies_penrose_conditions() {
        let a = DMatrix::from_fn(6, 7, |i, j| ((i * 7 + j) as f64 * 0.37).sin());
        let p = pseudo_inverse(&a, 1e-12).unwrap();
        assert!((&a * &p * &a - &a).amax() < 1e-10);
        assert!((&p * &a * &p - &p).amax() < 1e-10);
        let ap = &a * &p;
        assert!((&ap - ap.transpose()).amax() < 1e-10);
        let pa = &p * &a;
        assert!((&pa - pa.transpose()).amax() < 1e-10);
    }

    #[test]
    fn condition_number_of_a_scaled_identity_and_a_singular_matrix() {
        let a = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 10.0, 100.0]));
        assert!((condition_number(&a).unwrap() - 100.0).abs() < 1e-9);
        let s = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(condition_number(&s).unwrap() > 1e12);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let mut a = DMatrix::<f64>::identity(3, 3);
        a[(1, 1)] = f64::NAN;
        assert!(matches!(
            singular_values(&a),
            Err(LinalgError::NotFinite { .. })
        ));
        let a = DMatrix::<f64>::identity(3, 3);
        let b = DVector::zeros(2);
        assert!(matches!(
            least_squares(&a, &b),
            Err(LinalgError::DimensionMismatch { .. })
        ));
        let rank1 = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
        assert!(matches!(
            least_squares(&rank1, &DVector::zeros(3)),
            Err(LinalgError::Singular { .. })
        ));
    }
}
