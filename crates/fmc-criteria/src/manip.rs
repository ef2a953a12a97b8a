//! Manipulability of an arm (Yoshikawa's measure) on a 6 × N Jacobian, with its gradient
//! from the Jacobian's derivatives (the h-functions).

use nalgebra::{Cholesky, Matrix6, Matrix6xX};

use crate::error::{CriteriaError, all_finite};

/// Manipulability `w = √det(J Jᵀ)` of a 6 × N Jacobian (N ≥ 6; the volume of the velocity
/// ellipsoid up to a constant). Zero at a singularity. Errors on non-finite entries or
/// fewer than six columns.
pub fn manipulability(j: &Matrix6xX<f64>) -> Result<f64, CriteriaError> {
    check(j)?;
    let a: Matrix6<f64> = j * j.transpose();
    Ok(a.determinant().max(0.0).sqrt())
}

fn check(j: &Matrix6xX<f64>) -> Result<(), CriteriaError> {
    all_finite("Jacobian", j.iter())?;
    if j.ncols() < 6 {
        return Err(CriteriaError::DimensionMismatch {
            what: "manipulability needs at least six columns",
        });
    }
    Ok(())
}

/// The gradient of [`manipulability`] with respect to the joint positions, from the
/// derivatives `dj[k] = ∂J/∂q_k` (for a serial arm, the h-functions / Hessian slices of
/// `fmc-kinematics`):
///
/// `∂w/∂q_k = w · tr((J Jᵀ)⁻¹ ∂J/∂q_k Jᵀ)`.
///
/// Writes into `out` (length N) without allocating. Errors at a singularity (`J Jᵀ` not
/// positive definite), on mismatched sizes or non-finite entries.
pub fn manipulability_gradient(
    j: &Matrix6xX<f64>,
    dj: &[Matrix6xX<f64>],
    out: &mut [f64],
) -> Result<(), CriteriaError> {
    check(j)?;
    let n = j.ncols();
    if dj.len() != n || out.len() != n || dj.iter().any(|d| d.ncols() != n) {
        return Err(CriteriaError::DimensionMismatch {
            what: "one Jacobian derivative and one output entry per column are needed",
        });
    }
    for d in dj {
        all_finite("Jacobian derivative", d.iter())?;
    }
    let a: Matrix6<f64> = j * j.transpose();
    let chol = Cholesky::new(a).ok_or(CriteriaError::Singular { what: "J Jᵀ" })?;
    let w = a.determinant().max(0.0).sqrt();
    let a_inv = chol.inverse();
    for (k, d) in dj.iter().enumerate() {
        // tr(A⁻¹ D Jᵀ) = Σ_rs (A⁻¹)_rs (D Jᵀ)_sr, with (D Jᵀ)_sr = Σ_c D_sc J_rc.
        let mut tr = 0.0;
        for r in 0..6 {
            for s in 0..6 {
                let mut djt = 0.0;
                for c in 0..n {
                    djt += d[(s, c)] * j[(r, c)];
                }
                tr += a_inv[(r, s)] * djt;
            }
        }
        out[k] = w * tr;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 7-joint "arm" whose Jacobian is an analytic function of q (smooth, generic).
    fn jac(q: &[f64]) -> Matrix6xX<f64> {
        Matrix6xX::from_fn(7, |r, c| {
            let base = if r == c { 1.0 } else { 0.0 };
            base + 0.3 * ((r + 1) as f64 * q[c] + 0.2 * c as f64).sin()
                + 0.1 * (q[(c + r) % 7] * (c as f64 + 0.5)).cos()
        })
    }

    fn djac(q: &[f64], k: usize) -> Matrix6xX<f64> {
        let h = 1e-6;
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[k] += h;
        qm[k] -= h;
        (jac(&qp) - jac(&qm)) / (2.0 * h)
    }

    #[test]
    fn gradient_matches_finite_differences_of_the_measure() {
        let q = [0.1, -0.4, 0.7, 1.1, -0.3, 0.5, 0.2];
        let dj: Vec<Matrix6xX<f64>> = (0..7).map(|k| djac(&q, k)).collect();
        let mut g = [0.0; 7];
        manipulability_gradient(&jac(&q), &dj, &mut g).unwrap();
        for k in 0..7 {
            let h = 1e-6;
            let mut qp = q;
            let mut qm = q;
            qp[k] += h;
            qm[k] -= h;
            let fd = (manipulability(&jac(&qp)).unwrap() - manipulability(&jac(&qm)).unwrap())
                / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 1e-5 * (1.0 + fd.abs()),
                "k={k}: {fd} vs {}",
                g[k]
            );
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
        assert!(manipulability(&Matrix6xX::zeros(5)).is_err());
        let mut out5 = [0.0; 5];
        assert!(manipulability_gradient(&Matrix6xX::identity(6), &dj, &mut out5).is_err());
    }
}
