//! Load capacity (table 5-5, force criteria): the largest output force or torque the
//! prime movers' torque limits allow.

use nalgebra::{SMatrix, SVector};

use crate::error::{CriteriaError, all_finite};

fn check_limits<const N: usize>(tau_max: &SVector<f64, N>) -> Result<(), CriteriaError> {
    all_finite("torque limits", tau_max.iter())?;
    if tau_max.iter().any(|t| *t <= 0.0) {
        return Err(CriteriaError::InvalidParameter {
            name: "torque limits",
            reason: "must be positive",
        });
    }
    Ok(())
}

/// Load capacity along the output direction `u` when the input torques are fixed by
/// statics, `τ_M = Gᵀ f` (velocity summing — the FMA's differential, where every input
/// carries the output torque scaled by its g-function — or an arm's joint torques
/// `τ = Jᵀ f`): the largest `α` with `|(Gᵀ α û)ᵢ| ≤ τ_maxᵢ` for all `i`,
/// `α = minᵢ τ_maxᵢ / |(Gᵀû)ᵢ|`. Returns `(α, i)` with `i` the limiting input.
///
/// ```
/// use fmc_criteria::load::statics_capacity;
/// use nalgebra::{Matrix1x2, Vector1, Vector2};
/// // FMA with 0.5 N·m on the motion motor and 5 N·m on the force motor.
/// let (alpha, i) = statics_capacity(
///     &Matrix1x2::new(0.007341, -0.10111), &Vector2::new(0.5, 5.0), &Vector1::new(1.0))?;
/// assert_eq!(i, 1); // the force motor limits: 5 / 0.10111 < 0.5 / 0.007341
/// assert!((alpha - 5.0 / 0.10111).abs() < 1e-9);
/// # Ok::<(), fmc_criteria::CriteriaError>(())
/// ```
pub fn statics_capacity<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    tau_max: &SVector<f64, N>,
    u: &SVector<f64, M>,
) -> Result<(f64, usize), CriteriaError> {
    all_finite("G", g.iter())?;
    all_finite("direction", u.iter())?;
    check_limits(tau_max)?;
    let n = u.norm();
    if n == 0.0 {
        return Err(CriteriaError::InvalidParameter {
            name: "direction",
            reason: "must not be zero",
        });
    }
    let t = g.transpose() * (u / n);
    let mut best = (f64::INFINITY, usize::MAX);
    for i in 0..N {
        if t[i] != 0.0 {
            let a = tau_max[i] / t[i].abs();
            if a < best.0 {
                best = (a, i);
            }
        }
    }
    if best.1 == usize::MAX {
        return Err(CriteriaError::Singular {
            what: "Gᵀ u (no input carries the output load)",
        });
    }
    Ok(best)
}

/// The derivative of [`statics_capacity`] with respect to a configuration variable, given
/// `dg = ∂G/∂q_k` (for an arm, a Hessian slice): `∂α/∂q_k = −τ_maxᵢ sgn(tᵢ) ∂tᵢ / tᵢ²`
/// at the limiting input `i`, `t = Gᵀû` (a one-sided derivative where two inputs tie).
pub fn statics_capacity_derivative<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    dg: &SMatrix<f64, M, N>,
    tau_max: &SVector<f64, N>,
    u: &SVector<f64, M>,
) -> Result<f64, CriteriaError> {
    all_finite("dG", dg.iter())?;
    let (_, i) = statics_capacity(g, tau_max, u)?;
    let u = u / u.norm();
    let t = (g.transpose() * u)[i];
    let dt = (dg.transpose() * u)[i];
    Ok(-tau_max[i] * t.signum() * dt / (t * t))
}

/// Load capacity of force summing (parallel inputs, eq. 6-5): with `τ = Σ τ_Mᵢ / gᵢ` the
/// inputs can all push together, so the capacity is `Σ τ_maxᵢ / |gᵢ|`; the gradient with
/// respect to the scales is `−τ_maxᵢ sgn(gᵢ) / gᵢ²`.
pub fn summing_capacity<const N: usize>(
    g: &SVector<f64, N>,
    tau_max: &SVector<f64, N>,
) -> Result<(f64, SVector<f64, N>), CriteriaError> {
    all_finite("g", g.iter())?;
    check_limits(tau_max)?;
    if g.iter().any(|x| *x == 0.0) {
        return Err(CriteriaError::InvalidParameter {
            name: "g",
            reason: "every scale must be non-zero",
        });
    }
    let value = (0..N).map(|i| tau_max[i] / g[i].abs()).sum();
    let grad = SVector::<f64, N>::from_fn(|i, _| -tau_max[i] * g[i].signum() / (g[i] * g[i]));
    Ok((value, grad))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2x3, Vector2, Vector3};
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn capacity_saturates_exactly_one_input(gv in prop::array::uniform6(-1.0..1.0f64), a in 0.0..std::f64::consts::TAU) {
            let g = Matrix2x3::from_row_slice(&gv);
            let tmax = Vector3::new(1.0, 2.0, 0.5);
            let u = Vector2::new(a.cos(), a.sin());
            prop_assume!((g.transpose() * u).amax() > 1e-3);
            let (alpha, i) = statics_capacity(&g, &tmax, &u).unwrap();
            let tau = g.transpose() * u * alpha;
            prop_assert!((tau[i].abs() - tmax[i]).abs() < 1e-9);
            for k in 0..3 { prop_assert!(tau[k].abs() <= tmax[k] + 1e-9); }
        }

        #[test]
        fn capacity_derivative_matches_finite_differences(gv in prop::array::uniform6(-1.0..1.0f64), dv in prop::array::uniform6(-1.0..1.0f64)) {
            let g = Matrix2x3::from_row_slice(&gv);
            let dg = Matrix2x3::from_row_slice(&dv);
            let tmax = Vector3::new(1.0, 2.0, 0.5);
            let u = Vector2::new(0.6, 0.8);
            let t = g.transpose() * u;
            // Stay away from ties and from inputs that carry almost nothing.
            let mut r: Vec<f64> = (0..3).map(|i| tmax[i] / t[i].abs()).collect();
            r.sort_by(f64::total_cmp);
            prop_assume!(t.amin() > 0.05 && r[1] - r[0] > 0.05 * r[0]);
            let h = 1e-7;
            let c = |m: &Matrix2x3<f64>| statics_capacity(m, &tmax, &u).unwrap().0;
            let fd = (c(&(g + dg * h)) - c(&(g - dg * h))) / (2.0 * h);
            let an = statics_capacity_derivative(&g, &dg, &tmax, &u).unwrap();
            prop_assert!((fd - an).abs() < 1e-4 * (1.0 + an.abs()));
        }
    }

    #[test]
    fn parallel_inputs_add() {
        let (c, g) = summing_capacity(&Vector2::new(0.1, 0.1), &Vector2::new(1.0, 1.0)).unwrap();
        assert!((c - 20.0).abs() < 1e-12);
        assert!((g[0] + 100.0).abs() < 1e-9);
        assert!(summing_capacity(&Vector2::new(0.0, 0.1), &Vector2::new(1.0, 1.0)).is_err());
        assert!(
            statics_capacity(
                &Matrix2x3::zeros(),
                &Vector3::new(1.0, 1.0, 1.0),
                &Vector2::new(1.0, 0.0)
            )
            .is_err()
        );
    }
}
