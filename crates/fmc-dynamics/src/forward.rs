//! Forward dynamics: joint accelerations from joint torques.

use fmc_kinematics::Chain;
use nalgebra::DVector;

use crate::crba::mass_matrix_prepared;
use crate::data::DynamicsData;
use crate::error::DynamicsError;
use crate::rnea::{bias_prepared, prepare};

/// Forward dynamics: the joint accelerations `q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q))` for
/// applied joint torques `tau`, kept in `data` and returned.
///
/// Method: the mass matrix by the composite rigid body algorithm ([`crate::mass_matrix`]), the
/// bias by RNEA at `q̈ = 0`, and an in-place Cholesky factorisation `M = L Lᵀ` with two
/// triangular solves. For the small chains fmc targets (N ≤ 10) the `O(N³)` factorisation
/// costs less than the bookkeeping of the articulated-body algorithm, it reuses the one
/// mass matrix every other algorithm here is checked against, and a failing factorisation
/// detects a model whose mass matrix is not positive definite. Allocates nothing.
///
/// Errors: [`DynamicsError::NotFinite`] when an input holds NaN or an infinity,
/// [`DynamicsError::SingularMassMatrix`] when `M` is not positive definite (a link chain
/// with massless, inertia-free bodies at the tip).
///
/// # Panics
/// If a slice or `data` does not match the chain.
#[track_caller]
pub fn forward_dynamics<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<&'a DVector<f64>, DynamicsError> {
    let n = chain.dof();
    assert!(
        q.len() == n && qd.len() == n && tau.len() == n,
        "q, qd and tau must have one value per joint"
    );
    for (what, v) in [("q", q), ("qd", qd), ("tau", tau)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(DynamicsError::NotFinite { what, index: i });
        }
    }
    // One forward kinematics for both the mass matrix and the bias.
    prepare(chain, data, q);
    mass_matrix_prepared(chain, data);
    bias_prepared(chain, data, qd);
    for i in 0..n {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    data.chol.copy_from(&data.mass);
    cholesky_in_place(&mut data.chol)?;
    cholesky_solve_in_place(&data.chol, &mut data.qdd);
    Ok(&data.qdd)
}

/// Overwrites the lower triangle of a symmetric positive definite `a` with its Cholesky
/// factor `L` (`a = L Lᵀ`).
pub(crate) fn cholesky_in_place(a: &mut nalgebra::DMatrix<f64>) -> Result<(), DynamicsError> {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(DynamicsError::SingularMassMatrix { joint: j });
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place for the factor of [`cholesky_in_place`].
pub(crate) fn cholesky_solve_in_place(l: &nalgebra::DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}
