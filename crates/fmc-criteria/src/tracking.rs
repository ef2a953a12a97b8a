//! Force and motion tracking errors (table 5-5), as a criterion and as statistics of a
//! recorded error series.

use nalgebra::SVector;

use crate::criterion::{Criterion, Domain};
use crate::error::{CriteriaError, all_finite, finite};

/// A tracking-error criterion `h(y) = ½ Σ wᵢ (yᵢ − yᵢ*)²` against a reference `y*`:
/// the force tracking error of table 5-5 when `y` is a force or torque, the motion
/// tracking error when it is a position or velocity. Its gradient `wᵢ (yᵢ − yᵢ*)` is the
/// weighted error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingError<const N: usize> {
    reference: SVector<f64, N>,
    weights: SVector<f64, N>,
    domain: Domain,
}

impl<const N: usize> TrackingError<N> {
    /// A tracking error with positive finite weights.
    pub fn new(
        reference: SVector<f64, N>,
        weights: SVector<f64, N>,
        domain: Domain,
    ) -> Result<Self, CriteriaError> {
        all_finite("reference", reference.iter())?;
        all_finite("weights", weights.iter())?;
        if weights.iter().any(|w| *w <= 0.0) {
            return Err(CriteriaError::InvalidParameter {
                name: "weights",
                reason: "must be positive",
            });
        }
        Ok(TrackingError {
            reference,
            weights,
            domain,
        })
    }

    /// Moves the reference (e.g. to the next sample of a plan).
    pub fn set_reference(&mut self, reference: SVector<f64, N>) -> Result<(), CriteriaError> {
        all_finite("reference", reference.iter())?;
        self.reference = reference;
        Ok(())
    }
}

impl<const N: usize> Criterion<N> for TrackingError<N> {
    fn name(&self) -> &'static str {
        match self.domain {
            Domain::Force => "force-tracking-error",
            Domain::Motion => "motion-tracking-error",
            Domain::Mixed => "tracking-error",
        }
    }
    fn domain(&self) -> Domain {
        self.domain
    }
    fn value(&self, y: &SVector<f64, N>) -> f64 {
        let e = y - self.reference;
        0.5 * e.component_mul(&self.weights).dot(&e)
    }
    fn gradient(&self, y: &SVector<f64, N>) -> SVector<f64, N> {
        (y - self.reference).component_mul(&self.weights)
    }
}

/// Statistics of a recorded tracking-error series `e(t) = y(t) − y*(t)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingStats {
    /// Number of samples.
    pub samples: usize,
    /// Root mean square of the error.
    pub rms: f64,
    /// Largest absolute error.
    pub max_abs: f64,
    /// Mean absolute error.
    pub mean_abs: f64,
    /// Mean (signed) error: the bias.
    pub mean: f64,
}

impl TrackingStats {
    /// Statistics of an error series; errors on an empty or non-finite series.
    pub fn from_errors(errors: &[f64]) -> Result<TrackingStats, CriteriaError> {
        if errors.is_empty() {
            return Err(CriteriaError::Empty {
                what: "tracking-error series",
            });
        }
        let mut sum = 0.0;
        let mut sum_abs = 0.0;
        let mut sum_sq = 0.0;
        let mut max_abs: f64 = 0.0;
        for &e in errors {
            finite("tracking error", e)?;
            sum += e;
            sum_abs += e.abs();
            sum_sq += e * e;
            max_abs = max_abs.max(e.abs());
        }
        let n = errors.len() as f64;
        Ok(TrackingStats {
            samples: errors.len(),
            rms: (sum_sq / n).sqrt(),
            max_abs,
            mean_abs: sum_abs / n,
            mean: sum / n,
        })
    }

    /// Statistics of `actual − reference` over the samples where `mask` is true (all
    /// three slices of one length). Errors when the lengths differ or nothing is selected.
    pub fn from_series_masked(
        actual: &[f64],
        reference: &[f64],
        mask: &[bool],
    ) -> Result<TrackingStats, CriteriaError> {
        if actual.len() != reference.len() || actual.len() != mask.len() {
            return Err(CriteriaError::DimensionMismatch {
                what: "actual, reference and mask series differ in length",
            });
        }
        let errors: Vec<f64> = actual
            .iter()
            .zip(reference)
            .zip(mask)
            .filter(|(_, m)| **m)
            .map(|((a, r), _)| a - r)
            .collect();
        TrackingStats::from_errors(&errors)
    }
}

/// A tracking performance in `[0, 1]`: `1 − e / e_ref`, clipped at zero, for an error
/// measure `e ≥ 0` (e.g. [`TrackingStats::max_abs`]) relative to a reference scale
/// `e_ref > 0` (e.g. the plan's peak velocity). The thesis reports "tracking
/// performance" in percent without defining it (section 5.4.5); this is the map fmc
/// uses, with the scale stated wherever a percentage is reported.
pub fn tracking_performance(error: f64, scale: f64) -> Result<f64, CriteriaError> {
    finite("error", error)?;
    finite("scale", scale)?;
    if scale <= 0.0 || error < 0.0 {
        return Err(CriteriaError::InvalidParameter {
            name: "scale",
            reason: "the scale must be positive and the error non-negative",
        });
    }
    Ok((1.0 - error / scale).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criterion::finite_difference_gradient;
    use nalgebra::Vector3;

    #[test]
    fn stats_of_a_known_series() {
        let s = TrackingStats::from_errors(&[1.0, -1.0, 3.0, -3.0]).unwrap();
        assert_eq!(s.samples, 4);
        assert!((s.rms - 5.0f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.max_abs, 3.0);
        assert_eq!(s.mean_abs, 2.0);
        assert_eq!(s.mean, 0.0);
        assert!(TrackingStats::from_errors(&[]).is_err());
        assert!(TrackingStats::from_errors(&[f64::NAN]).is_err());
        let m = TrackingStats::from_series_masked(
            &[1.0, 5.0, 2.0],
            &[0.0, 0.0, 0.0],
            &[true, false, true],
        )
        .unwrap();
        assert_eq!(m.max_abs, 2.0);
        assert!(TrackingStats::from_series_masked(&[1.0], &[0.0, 1.0], &[true]).is_err());
    }

    #[test]
    fn performance_maps_error_to_a_fraction() {
        assert!((tracking_performance(0.005, 0.1).unwrap() - 0.95).abs() < 1e-12);
        assert_eq!(tracking_performance(0.3, 0.1).unwrap(), 0.0);
        assert!(tracking_performance(0.1, 0.0).is_err());
        assert!(tracking_performance(-0.1, 1.0).is_err());
    }

    #[test]
    fn tracking_error_gradient_is_the_weighted_error() {
        let t = TrackingError::new(
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(1.0, 4.0, 0.5),
            Domain::Force,
        )
        .unwrap();
        let y = Vector3::new(0.0, 3.0, 5.0);
        assert!((t.value(&y) - 0.5 * (1.0 + 4.0 + 2.0)).abs() < 1e-12);
        assert!((finite_difference_gradient(&t, &y, 1e-5) - t.gradient(&y)).amax() < 1e-8);
        assert_eq!(t.name(), "force-tracking-error");
        assert!(
            TrackingError::new(
                Vector3::zeros(),
                Vector3::new(1.0, 0.0, 1.0),
                Domain::Motion
            )
            .is_err()
        );
    }
}
