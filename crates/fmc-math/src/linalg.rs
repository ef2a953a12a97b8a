//! Small linear-algebra routines of the thesis: skew matrices, generalized inverses for
//! redundancy resolution, damped least squares, Yoshikawa's manipulability of a Jacobian
//! with its gradient, and projection onto a span.
//!
//! The fixed-size (`SMatrix`) routines never allocate. The routines on a `6 × N` Jacobian
//! write into a caller-provided output and do not allocate either.

use nalgebra::storage::Storage;
use nalgebra::{
    Cholesky, Const, DVector, Dim, Matrix, Matrix3, Matrix3x2, Matrix6, Matrix6xX, SMatrix,
    SVector, U6, Vector3, Vector6,
};

use crate::LinalgError;

/// The skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

fn all_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|x| x.is_finite())
}

/// The weighted right pseudo-inverse of eq. 5-18,
/// `G⁺ = W⁻¹ Gᵀ (G W⁻¹ Gᵀ)⁻¹`, for an `M × N` matrix `G` with `M ≤ N` and full row rank,
/// and a symmetric positive definite `N × N` weight `W`.
///
/// `q̇ = G⁺ u̇` is the input velocity of least weighted norm `½ q̇ᵀ W q̇` (eq. 5-16) that
/// produces the output velocity `u̇` (eq. 5-17). It satisfies `G G⁺ = I`.
///
/// ```
/// use nalgebra::{Matrix1x2, Matrix2};
/// use fmc_math::linalg::weighted_right_pinv;
/// // The force/motion actuator's [G_p^o] = [g1 g2] (eq. 5-12).
/// let g = Matrix1x2::new(0.007341, -0.10111);
/// let w = Matrix2::new(2.0, 0.0, 0.0, 0.5);
/// let gp = weighted_right_pinv(&g, &w).unwrap();
/// assert!(((g * gp)[0] - 1.0).abs() < 1e-12);
/// ```
pub fn weighted_right_pinv<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    w: &SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, M>, LinalgError> {
    if M > N {
        return Err(LinalgError::DimensionMismatch {
            what: "a right pseudo-inverse needs no more rows than columns",
        });
    }
    if !all_finite(g) {
        return Err(LinalgError::NotFinite { what: "G" });
    }
    if !all_finite(w) {
        return Err(LinalgError::NotFinite { what: "W" });
    }
    let chol_w = Cholesky::<f64, Const<N>>::new(*w).ok_or(LinalgError::Singular { what: "W" })?;
    let w_inv_gt = chol_w.solve(&g.transpose()); // N x M
    let a = g * w_inv_gt; // M x M
    let chol_a =
        Cholesky::<f64, Const<M>>::new(a).ok_or(LinalgError::Singular { what: "G W^-1 G^T" })?;
    // G⁺ = W⁻¹Gᵀ A⁻¹ = (A⁻¹ (W⁻¹Gᵀ)ᵀ)ᵀ, A symmetric.
    Ok(chol_a.solve(&w_inv_gt.transpose()).transpose())
}

/// The unweighted right pseudo-inverse of eq. 5-19, `G⁺ = Gᵀ (G Gᵀ)⁻¹` (the case
/// `W = I` of [`weighted_right_pinv`]): the minimum-norm input velocity.
pub fn right_pinv<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
) -> Result<SMatrix<f64, N, M>, LinalgError> {
    if M > N {
        return Err(LinalgError::DimensionMismatch {
            what: "a right pseudo-inverse needs no more rows than columns",
        });
    }
    if !all_finite(g) {
        return Err(LinalgError::NotFinite { what: "G" });
    }
    let a = g * g.transpose();
    let chol = Cholesky::<f64, Const<M>>::new(a).ok_or(LinalgError::Singular { what: "G G^T" })?;
    Ok(chol.solve(g).transpose())
}

/// The null-space projector `I − G⁺ G` of eq. 5-34, for a generalized inverse `G⁺` of `G`.
///
/// When `G⁺` is a right inverse (`G G⁺ = I`), the projector is idempotent and
/// `G (I − G⁺G) = 0`: any input velocity it produces leaves the output at rest.
pub fn null_space_projector<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    g_pinv: &SMatrix<f64, N, M>,
) -> SMatrix<f64, N, N> {
    SMatrix::<f64, N, N>::identity() - g_pinv * g
}

/// Redundancy resolution with a homogeneous term, eq. 5-34:
/// `q̇ = G⁺ u̇ + (I − G⁺G) q̇₀`, with `G⁺` the weighted right pseudo-inverse of eq. 5-35.
///
/// The particular part meets the output velocity `u̇`; the homogeneous part moves the
/// inputs toward `q̇₀` (in eq. 5-36, `q̇₀ = k ∇h` for a criterion `h`) without changing the
/// output. With `W = I`, `q̇` is the solution closest to `q̇₀`.
pub fn resolve_redundancy<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    w: &SMatrix<f64, N, N>,
    u_dot: &SVector<f64, M>,
    q0_dot: &SVector<f64, N>,
) -> Result<SVector<f64, N>, LinalgError> {
    let gp = weighted_right_pinv(g, w)?;
    if !u_dot.iter().chain(q0_dot.iter()).all(|x| x.is_finite()) {
        return Err(LinalgError::NotFinite {
            what: "velocity command",
        });
    }
    Ok(gp * u_dot + null_space_projector(g, &gp) * q0_dot)
}

/// Damped least squares (Levenberg-Marquardt step) for a `6 × N` Jacobian, written into
/// `out` (length `N`) without allocating:
///
/// `Δq = W⁻¹ Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹ e`
///
/// `w_inv_diag` is the diagonal of `W⁻¹` (joint weights: larger moves that joint more) or
/// `None` for `W = I`. With `λ = 0` and full row rank this is the weighted right
/// pseudo-inverse of eq. 5-18 applied to `e`; `λ > 0` bounds the step near singularities
/// at the cost of a residual.
///
/// # Panics
/// If `out` or `w_inv_diag` do not have `J.ncols()` entries (a programming error).
pub fn damped_least_squares(
    j: &Matrix6xX<f64>,
    w_inv_diag: Option<&DVector<f64>>,
    e: &Vector6<f64>,
    lambda: f64,
    out: &mut DVector<f64>,
) -> Result<(), LinalgError> {
    let n = j.ncols();
    assert_eq!(
        out.len(),
        n,
        "DLS output length must equal the Jacobian's columns"
    );
    if let Some(w) = w_inv_diag {
        assert_eq!(
            w.len(),
            n,
            "DLS weight length must equal the Jacobian's columns"
        );
        if w.iter().any(|x| !x.is_finite() || *x <= 0.0) {
            return Err(LinalgError::Singular {
                what: "joint weight matrix W",
            });
        }
    }
    if !e.iter().all(|x| x.is_finite()) || !lambda.is_finite() {
        return Err(LinalgError::NotFinite {
            what: "DLS task error or damping",
        });
    }
    // A = J W⁻¹ Jᵀ + λ² I, accumulated column by column (rank-one updates).
    let mut a = Matrix6::<f64>::identity() * (lambda * lambda);
    for k in 0..n {
        let c = j.fixed_view::<6, 1>(0, k);
        let wk = w_inv_diag.map_or(1.0, |w| w[k]);
        for r in 0..6 {
            let cr = c[r] * wk;
            for s in 0..6 {
                a[(r, s)] += cr * c[s];
            }
        }
    }
    if !a.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NotFinite { what: "Jacobian" });
    }
    let chol = Cholesky::new(a).ok_or(LinalgError::Singular {
        what: "J W^-1 J^T + λ² I",
    })?;
    let y = chol.solve(e);
    for k in 0..n {
        let c = j.fixed_view::<6, 1>(0, k);
        let wk = w_inv_diag.map_or(1.0, |w| w[k]);
        out[k] = wk * c.dot(&y);
    }
    Ok(())
}

/// The Gram matrix of a `6 × N` Jacobian in a fixed `6 × 6` buffer: `J Jᵀ` for `N ≥ 6`,
/// and `JᵀJ` (top-left `N × N` block) padded with the identity for `N < 6`, so that its
/// determinant is `det(J Jᵀ)` or `det(JᵀJ)` and its inverse holds `(JᵀJ)⁻¹` in the same
/// block. Accumulated column by column; allocates nothing.
fn jacobian_gram<C: Dim, S: Storage<f64, U6, C>>(j: &Matrix<f64, U6, C, S>) -> Matrix6<f64> {
    let n = j.ncols();
    if n >= 6 {
        let mut a = Matrix6::<f64>::zeros();
        for k in 0..n {
            let c = j.fixed_view::<6, 1>(0, k);
            a += c * c.transpose();
        }
        a
    } else {
        let mut a = Matrix6::<f64>::identity();
        for r in 0..n {
            for c in 0..n {
                a[(r, c)] = j.column(r).dot(&j.column(c));
            }
        }
        a
    }
}

/// Yoshikawa's manipulability of a `6 × N` Jacobian: the product `σ₁ ⋯ σₘ` of its
/// `m = min(6, N)` singular values, the volume of the velocity ellipsoid (up to a
/// constant). For `N ≥ 6` it is `w = √det(J Jᵀ)` (Yoshikawa's definition); for `N < 6`,
/// where `J Jᵀ` is singular and that formula is identically zero, it is `√det(JᵀJ)`; both
/// are evaluated as `√det` of a `6 × 6` Gram matrix, so nothing allocates, and `J` may be
/// a `Matrix6xX`, a fixed-size `SMatrix<f64, 6, N>` or a view.
///
/// Zero at a singularity (rank below `m`), `1` for `N = 0` (the empty product), NaN if
/// `J` holds NaN. Units mix m and rad, so values compare only for one robot. The
/// gradient is [`manipulability_gradient`].
///
/// ```
/// use nalgebra::{Matrix6xX, SMatrix};
/// use fmc_math::linalg::manipulability;
/// // Orthogonal columns of lengths 2 and 3: the singular values are 2 and 3.
/// let mut j = SMatrix::<f64, 6, 2>::zeros();
/// j[(0, 0)] = 2.0;
/// j[(4, 1)] = 3.0;
/// assert!((manipulability(&j) - 6.0).abs() < 1e-12);
/// assert!((manipulability(&Matrix6xX::<f64>::identity(7)) - 1.0).abs() < 1e-12);
/// ```
pub fn manipulability<C: Dim, S: Storage<f64, U6, C>>(j: &Matrix<f64, U6, C, S>) -> f64 {
    jacobian_gram(j).determinant().max(0.0).sqrt()
}

/// The gradient of [`manipulability`] with respect to the joint positions, from the
/// derivatives `dj[k] = ∂J/∂q_k` (for a serial arm, the h-functions of eq. 2-10: column
/// `i` of `∂J/∂q_k` is `H(i, k)`), written into `out` (length `N`); returns `w`.
///
/// From `d ln det A = tr(A⁻¹ dA)`:
///
/// * `N ≥ 6`: `∂w/∂q_k = w · tr((J Jᵀ)⁻¹ ∂J/∂q_k Jᵀ)`;
/// * `N < 6`: `∂w/∂q_k = w · tr((JᵀJ)⁻¹ Jᵀ ∂J/∂q_k)`.
///
/// Exact (no differencing), allocation-free.
///
/// # Errors
/// [`LinalgError::DimensionMismatch`] unless there are `N` derivatives of `N` columns and
/// `N` outputs; [`LinalgError::NotFinite`] for a non-finite entry;
/// [`LinalgError::Singular`] at a singularity (the Gram matrix is not positive definite),
/// where `w = 0` is not differentiable.
pub fn manipulability_gradient<C: Dim, S: Storage<f64, U6, C>, SD: Storage<f64, U6, C>>(
    j: &Matrix<f64, U6, C, S>,
    dj: &[Matrix<f64, U6, C, SD>],
    out: &mut [f64],
) -> Result<f64, LinalgError> {
    let n = j.ncols();
    if dj.len() != n || out.len() != n || dj.iter().any(|d| d.ncols() != n) {
        return Err(LinalgError::DimensionMismatch {
            what: "one Jacobian derivative of N columns and one output entry per joint",
        });
    }
    if !j.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NotFinite { what: "Jacobian" });
    }
    if !dj.iter().all(|d| d.iter().all(|x| x.is_finite())) {
        return Err(LinalgError::NotFinite {
            what: "Jacobian derivative",
        });
    }
    let a = jacobian_gram(j);
    let w = a.determinant().max(0.0).sqrt();
    let a_inv = Cholesky::new(a)
        .ok_or(LinalgError::Singular {
            what: "the Jacobian's Gram matrix",
        })?
        .inverse();
    for (k, d) in dj.iter().enumerate() {
        let mut tr = 0.0;
        if n >= 6 {
            // tr(A⁻¹ D Jᵀ) = Σ_rs (A⁻¹)_rs (D Jᵀ)_sr, (D Jᵀ)_sr = Σ_c D_sc J_rc.
            for r in 0..6 {
                for s in 0..6 {
                    let mut djt = 0.0;
                    for c in 0..n {
                        djt += d[(s, c)] * j[(r, c)];
                    }
                    tr += a_inv[(r, s)] * djt;
                }
            }
        } else {
            // tr(B⁻¹ Jᵀ D) = Σ_pr (B⁻¹)_pr (Jᵀ D)_rp, (Jᵀ D)_rp = (column r of J) · (column p of D).
            for p in 0..n {
                for r in 0..n {
                    tr += a_inv[(p, r)] * j.column(r).dot(&d.column(p));
                }
            }
        }
        out[k] = w * tr;
    }
    Ok(w)
}

/// The orthogonal projector onto the span of the columns of `A` (eq. 4-7):
/// `Ω = A (AᵀA)⁻¹ Aᵀ`. Applied to a vector it gives its component in the span (eq. 4-8).
///
/// The columns need not be orthogonal or unit length, but must be linearly independent.
pub fn span_projector<const N: usize, const K: usize>(
    a: &SMatrix<f64, N, K>,
) -> Result<SMatrix<f64, N, N>, LinalgError> {
    if !all_finite(a) {
        return Err(LinalgError::NotFinite { what: "A" });
    }
    let ata = a.transpose() * a;
    let chol = Cholesky::<f64, Const<K>>::new(ata).ok_or(LinalgError::Degenerate {
        what: "the spanning vectors are linearly dependent",
    })?;
    Ok(a * chol.solve(&a.transpose()))
}

/// The two unit vectors `û₁ = (P₂−P₁)/‖P₂−P₁‖`, `û₂ = (P₃−P₁)/‖P₃−P₁‖` that span the plane
/// through three points, stacked as `A = [û₁ û₂]` (eq. 4-6).
///
/// Errors when two points coincide or the three are collinear (to `1e-9` m and
/// `1e-9` in the sine of the angle between the two directions).
///
/// ```
/// use nalgebra::Vector3;
/// use fmc_math::linalg::{plane_basis, span_projector};
/// let a = plane_basis(
///     &Vector3::new(0.0, 0.0, 0.1),
///     &Vector3::new(1.0, 0.0, 0.1),
///     &Vector3::new(0.0, 1.0, 0.1),
/// ).unwrap();
/// let omega = span_projector(&a).unwrap();
/// // A force along the plane normal projects to zero (eq. 4-8).
/// assert!((omega * Vector3::new(0.0, 0.0, 5.0)).norm() < 1e-12);
/// ```
pub fn plane_basis(
    p1: &Vector3<f64>,
    p2: &Vector3<f64>,
    p3: &Vector3<f64>,
) -> Result<Matrix3x2<f64>, LinalgError> {
    if !p1
        .iter()
        .chain(p2.iter())
        .chain(p3.iter())
        .all(|x| x.is_finite())
    {
        return Err(LinalgError::NotFinite {
            what: "plane points",
        });
    }
    let d1 = p2 - p1;
    let d2 = p3 - p1;
    let (n1, n2) = (d1.norm(), d2.norm());
    if n1 < 1e-9 || n2 < 1e-9 {
        return Err(LinalgError::Degenerate {
            what: "two of the plane's three points coincide",
        });
    }
    let (u1, u2) = (d1 / n1, d2 / n2);
    if u1.cross(&u2).norm() < 1e-9 {
        return Err(LinalgError::Degenerate {
            what: "the plane's three points are collinear",
        });
    }
    Ok(Matrix3x2::from_columns(&[u1, u2]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix2x3, Matrix3x6, Matrix6, Matrix6x3};
    use proptest::prelude::*;

    fn spd<const N: usize>(seed: &[f64]) -> SMatrix<f64, N, N> {
        let b = SMatrix::<f64, N, N>::from_fn(|i, j| seed[(i * N + j) % seed.len()]);
        b * b.transpose() + SMatrix::<f64, N, N>::identity() * 0.5
    }

    proptest! {
        #[test]
        fn weighted_pinv_is_a_right_inverse_and_projector_is_idempotent(
            gv in prop::array::uniform18(-1.0..1.0f64),
            wv in prop::array::uniform9(-1.0..1.0f64),
        ) {
            let g = Matrix3x6::from_row_slice(&gv);
            prop_assume!((g * g.transpose()).determinant().abs() > 1e-3);
            let w = spd::<6>(&wv);
            let gp = weighted_right_pinv(&g, &w).unwrap();
            prop_assert!((g * gp - nalgebra::Matrix3::identity()).amax() < 1e-8);
            let p = null_space_projector(&g, &gp);
            prop_assert!((p * p - p).amax() < 1e-8);
            prop_assert!((g * p).amax() < 1e-8);
            // W = I reduces to eq. 5-19.
            let gp1 = weighted_right_pinv(&g, &Matrix6::identity()).unwrap();
            prop_assert!((gp1 - right_pinv(&g).unwrap()).amax() < 1e-9);
        }

        #[test]
        fn weighted_pinv_minimises_the_weighted_norm(
            gv in prop::array::uniform2(0.05..1.0f64),
            w1 in 0.1..10.0f64, w2 in 0.1..10.0f64, z in -1.0..1.0f64,
        ) {
            // Any other solution q = G⁺u + n (with G n = 0) has a larger ½ qᵀWq (eq. 5-16).
            let g = nalgebra::Matrix1x2::new(gv[0], -gv[1]);
            let w = Matrix2::new(w1, 0.0, 0.0, w2);
            let gp = weighted_right_pinv(&g, &w).unwrap();
            let u = nalgebra::Vector1::new(0.7);
            let q = gp * u;
            let null = nalgebra::Vector2::new(gv[1], gv[0]); // G null = 0
            let other = q + null * z;
            let cost = |v: &nalgebra::Vector2<f64>| 0.5 * (v.transpose() * w * v)[0];
            prop_assert!(cost(&q) <= cost(&other) + 1e-12);
        }

        #[test]
        fn dls_without_damping_equals_the_right_pinv(
            jv in prop::array::uniform32(-1.0..1.0f64),
            ev in prop::array::uniform6(-1.0..1.0f64),
        ) {
            let j = Matrix6xX::from_fn(7, |r, c| jv[(r * 7 + c) % 32] + if r == c { 1.0 } else { 0.0 });
            let e = Vector6::from(ev);
            let mut out = DVector::zeros(7);
            damped_least_squares(&j, None, &e, 0.0, &mut out).unwrap();
            prop_assert!((&j * &out - e).amax() < 1e-8);
            // Damping shrinks the step.
            let mut damped = DVector::zeros(7);
            damped_least_squares(&j, None, &e, 0.5, &mut damped).unwrap();
            prop_assert!(damped.norm() <= out.norm() + 1e-12);
        }

        #[test]
        fn span_projector_is_symmetric_idempotent_and_fixes_the_span(
            av in prop::array::uniform6(-1.0..1.0f64),
            x in prop::array::uniform3(-1.0..1.0f64),
        ) {
            let a = nalgebra::Matrix3x2::from_row_slice(&av);
            prop_assume!(a.column(0).cross(&a.column(1)).norm() > 1e-2);
            let o = span_projector(&a).unwrap();
            prop_assert!((o * o - o).amax() < 1e-9);
            prop_assert!((o - o.transpose()).amax() < 1e-9);
            prop_assert!((o * a - a).amax() < 1e-9);
            let x = Vector3::from(x);
            let normal = a.column(0).cross(&a.column(1));
            prop_assert!((o * x).dot(&normal).abs() < 1e-9);
        }
    }

    proptest! {
        #[test]
        fn manipulability_is_the_product_of_the_singular_values(
            n in 1usize..=8,
            jv in prop::collection::vec(-1.0..1.0f64, 48),
        ) {
            // Cross-check against an independent route: nalgebra's SVD of the same matrix.
            let j = Matrix6xX::from_fn(n, |r, c| jv[r * 8 + c] + if r == c { 0.5 } else { 0.0 });
            let sv = nalgebra::DMatrix::from_fn(6, n, |r, c| j[(r, c)]).singular_values();
            let product: f64 = sv.iter().take(n.min(6)).product();
            let w = manipulability(&j);
            prop_assert!((w - product).abs() <= 1e-10 * (1.0 + product), "{w} vs {product}");
            // Transposed Gram route, N ≤ 6: √det(JᵀJ) (dynamic, off the fixed-size path).
            if n <= 6 {
                let jd = nalgebra::DMatrix::from_fn(6, n, |r, c| j[(r, c)]);
                let d = (jd.transpose() * &jd).determinant().max(0.0).sqrt();
                prop_assert!((w - d).abs() <= 1e-10 * (1.0 + d));
            }
        }
    }

    #[test]
    fn manipulability_of_fixed_and_dynamic_jacobians_agree_and_vanish_at_a_singularity() {
        let fixed = SMatrix::<f64, 6, 4>::from_fn(|r, c| {
            f64::from(u8::from(r == c)) + 0.3 * ((r * 4 + c) as f64).sin()
        });
        let dynamic = Matrix6xX::from_fn(4, |r, c| fixed[(r, c)]);
        assert_eq!(manipulability(&fixed), manipulability(&dynamic));
        assert!(manipulability(&fixed) > 1e-3);
        // Two equal columns: rank 3 of 4.
        let mut singular = fixed;
        singular.set_column(3, &fixed.column(0));
        assert!(manipulability(&singular) < 1e-7);
        let mut out = [0.0; 4];
        let dj = [SMatrix::<f64, 6, 4>::zeros(); 4];
        assert!(matches!(
            manipulability_gradient(&singular, &dj, &mut out),
            Err(LinalgError::Singular { .. })
        ));
        assert!(matches!(
            manipulability_gradient(&fixed, &dj[..3], &mut out),
            Err(LinalgError::DimensionMismatch { .. })
        ));
        assert_eq!(manipulability(&Matrix6xX::<f64>::zeros(0)), 1.0);
    }

    #[test]
    fn weighted_dls_moves_heavily_weighted_joints_more() {
        let j = Matrix6xX::from_fn(7, |r, c| {
            if r == c || (c == 6 && r == 0) {
                1.0
            } else {
                0.0
            }
        });
        let e = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut plain = DVector::zeros(7);
        damped_least_squares(&j, None, &e, 0.0, &mut plain).unwrap();
        assert!((plain[0] - plain[6]).abs() < 1e-12);
        let w = DVector::from_fn(7, |i, _| if i == 6 { 9.0 } else { 1.0 });
        let mut weighted = DVector::zeros(7);
        damped_least_squares(&j, Some(&w), &e, 0.0, &mut weighted).unwrap();
        assert!(weighted[6] > 8.0 * weighted[0]);
        assert!((&j * &weighted - e).amax() < 1e-12);
    }

    #[test]
    fn errors_are_typed() {
        let g = Matrix2x3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0);
        assert!(matches!(right_pinv(&g), Err(LinalgError::Singular { .. })));
        let tall = Matrix6x3::<f64>::zeros();
        assert!(matches!(
            right_pinv(&tall),
            Err(LinalgError::DimensionMismatch { .. })
        ));
        let mut nan = Matrix2x3::<f64>::identity();
        nan[(0, 2)] = f64::NAN;
        assert!(matches!(
            right_pinv(&nan),
            Err(LinalgError::NotFinite { .. })
        ));
        let w_bad = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(matches!(
            weighted_right_pinv(&Matrix2x3::identity(), &w_bad),
            Err(LinalgError::Singular { what: "W" })
        ));
        let p = Vector3::new(1.0, 1.0, 1.0);
        assert!(plane_basis(&p, &p, &Vector3::zeros()).is_err());
        assert!(plane_basis(&Vector3::zeros(), &p, &(p * 2.0)).is_err());
    }
}
