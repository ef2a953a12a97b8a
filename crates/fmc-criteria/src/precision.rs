//! Precision (table 5-5, mixed criteria): how input resolution maps to output error
//! through the g-functions, `δu = G δq`.

use nalgebra::{SMatrix, SVector};

use crate::error::{CriteriaError, all_finite};

fn check<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    resolution: &SVector<f64, N>,
) -> Result<(), CriteriaError> {
    all_finite("G", g.iter())?;
    all_finite("resolution", resolution.iter())?;
    if resolution.iter().any(|r| *r < 0.0) {
        return Err(CriteriaError::InvalidParameter {
            name: "resolution",
            reason: "must be non-negative",
        });
    }
    Ok(())
}

/// The worst-case output error per output coordinate when every input is off by up to its
/// resolution `δᵢ` (encoder step, backlash): `eᵣ = Σᵢ |Gᵣᵢ| δᵢ`. Smaller is more precise.
/// Its derivative with respect to an entry is `∂eᵣ/∂Gᵣᵢ = sgn(Gᵣᵢ) δᵢ` (see
/// [`worst_case_gradient`]).
///
/// ```
/// use fmc_criteria::precision::worst_case;
/// use nalgebra::{Matrix1x2, Vector2};
/// // The FMA with a 2π/4096 encoder on each prime mover: the force motor's coarse scale
/// // (g2) dominates the output error.
/// let d = std::f64::consts::TAU / 4096.0;
/// let e = worst_case(&Matrix1x2::new(0.007341, -0.10111), &Vector2::new(d, d))?;
/// assert!((e[0] - (0.007341 + 0.10111) * d).abs() < 1e-15);
/// # Ok::<(), fmc_criteria::CriteriaError>(())
/// ```
pub fn worst_case<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    resolution: &SVector<f64, N>,
) -> Result<SVector<f64, M>, CriteriaError> {
    check(g, resolution)?;
    Ok(g.abs() * resolution)
}

/// The gradient of output coordinate `row` of [`worst_case`] with respect to the entries
/// of `G` (an `M × N` matrix that is zero outside row `row`).
pub fn worst_case_gradient<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    resolution: &SVector<f64, N>,
    row: usize,
) -> Result<SMatrix<f64, M, N>, CriteriaError> {
    check(g, resolution)?;
    if row >= M {
        return Err(CriteriaError::DimensionMismatch {
            what: "row outside G",
        });
    }
    Ok(SMatrix::<f64, M, N>::from_fn(|r, i| {
        if r == row {
            g[(r, i)].signum() * resolution[i]
        } else {
            0.0
        }
    }))
}

/// The RMS output error when each input's error is independent and uniform over one
/// resolution step (standard deviation `δᵢ/√12`): `σᵣ = √(Σᵢ (Gᵣᵢ δᵢ)²/12)`.
pub fn rms<const M: usize, const N: usize>(
    g: &SMatrix<f64, M, N>,
    resolution: &SVector<f64, N>,
) -> Result<SVector<f64, M>, CriteriaError> {
    check(g, resolution)?;
    Ok(SVector::<f64, M>::from_fn(|r, _| {
        ((0..N)
            .map(|i| (g[(r, i)] * resolution[i]).powi(2))
            .sum::<f64>()
            / 12.0)
            .sqrt()
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2x3, Vector3};

    #[test]
    fn worst_case_bounds_every_sign_combination_and_rms_is_below_it() {
        let g = Matrix2x3::new(0.5, -0.2, 0.1, 0.0, 1.0, -2.0);
        let d = Vector3::new(0.01, 0.02, 0.005);
        let w = worst_case(&g, &d).unwrap();
        for s in 0..8u32 {
            let dq = Vector3::from_fn(|i, _| if s & (1 << i) != 0 { d[i] } else { -d[i] });
            let e = g * dq;
            assert!(e[0].abs() <= w[0] + 1e-15 && e[1].abs() <= w[1] + 1e-15);
        }
        let r = rms(&g, &d).unwrap();
        assert!(r[0] < w[0] && r[1] < w[1]);
        let gr = worst_case_gradient(&g, &d, 1).unwrap();
        let h = 1e-7;
        let mut gp = g;
        gp[(1, 2)] += h;
        let fd = (worst_case(&gp, &d).unwrap()[1] - w[1]) / h;
        assert!((fd - gr[(1, 2)]).abs() < 1e-6);
        assert!(worst_case(&g, &Vector3::new(-1.0, 0.0, 0.0)).is_err());
        assert!(worst_case_gradient(&g, &d, 2).is_err());
    }
}
