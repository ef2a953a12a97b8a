//! Manipulability and conditioning of a Jacobian.

use nalgebra::{Matrix6, Matrix6xX, SymmetricEigen, Vector6};

/// The singular values of a 6 × N Jacobian, largest first; for `N < 6` the last `6 − N`
/// are zero. Computed from the eigenvalues of `J Jᵀ` (a fixed 6 × 6 problem, no
/// allocation), so values far below `σ_max` carry an absolute error of about
/// `1e-8 · σ_max`.
pub fn singular_values(j: &Matrix6xX<f64>) -> Vector6<f64> {
    let mut a = Matrix6::<f64>::zeros();
    for k in 0..j.ncols() {
        let c = j.fixed_view::<6, 1>(0, k);
        a += c * c.transpose();
    }
    let eig = SymmetricEigen::new(a);
    let mut s = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    s.as_mut_slice().sort_by(|x, y| y.total_cmp(x));
    for i in j.ncols().min(6)..6 {
        s[i] = 0.0;
    }
    s
}

/// Yoshikawa's manipulability `w = √det(J Jᵀ)` for `N ≥ 6`, and the product of the `N`
/// singular values (`√det(JᵀJ)`) for `N < 6`: the volume of the velocity ellipsoid. It is
/// zero at a singularity. Units mix m and rad, so values compare only for one robot.
pub fn manipulability(j: &Matrix6xX<f64>) -> f64 {
    let s = singular_values(j);
    s.iter().take(j.ncols().min(6)).product()
}

/// The 2-norm condition number `σ_max / σ_min` over the `min(6, N)` singular values of
/// `J`; infinite at a singularity.
pub fn condition_number(j: &Matrix6xX<f64>) -> f64 {
    let k = j.ncols().min(6);
    if k == 0 {
        return f64::INFINITY;
    }
    let s = singular_values(j);
    let smin = s[k - 1];
    if smin <= s[0] * 1e-12 || smin == 0.0 {
        f64::INFINITY
    } else {
        s[0] / smin
    }
}
