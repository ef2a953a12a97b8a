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

/// Yoshikawa's manipulability of a Jacobian, the product of its `min(6, N)` singular values
/// (`√det(J Jᵀ)` for `N ≥ 6`, `√det(JᵀJ)` for `N < 6`), re-exported from
/// `fmc_math::linalg` (where `fmc-criteria` and the resolvers of `fmc-control` take it
/// too); its gradient from the h-functions is [`fmc_math::linalg::manipulability_gradient`].
pub use fmc_math::linalg::manipulability;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manipulability_is_the_product_of_the_singular_values_for_any_column_count() {
        for n in [3usize, 4, 6, 7] {
            let j = Matrix6xX::from_fn(n, |r, c| {
                f64::from(u8::from(r == c)) + 0.2 * ((r * n + c) as f64 * 1.3).cos()
            });
            let product: f64 = singular_values(&j).iter().take(n.min(6)).product();
            let w = manipulability(&j);
            assert!(w > 0.1, "n = {n}: {w}");
            assert!((w - product).abs() < 1e-9, "n = {n}: {w} vs {product}");
        }
    }
}
