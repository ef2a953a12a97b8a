//! Motion range (table 5-5, motion criteria).

use nalgebra::SVector;

use crate::criterion::{Criterion, Domain};
use crate::error::{CriteriaError, all_finite};

/// Motion-range availability: `h(x) = Σ ((xᵢ − cᵢ) / (uᵢ − lᵢ))²` with `cᵢ` the middle of
/// the range `[lᵢ, uᵢ]` of each coordinate (joint positions, or prime-mover velocities
/// against their speed limits). Minimising it keeps every coordinate away from its limits,
/// keeping motion range in reserve; `h < 0.25 N` means every coordinate is inside its range
/// and `h` reaches `0.25` per coordinate at a limit. Gradient: `2 (xᵢ − cᵢ)/(uᵢ − lᵢ)²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionRange<const N: usize> {
    lower: SVector<f64, N>,
    upper: SVector<f64, N>,
}

impl<const N: usize> MotionRange<N> {
    /// A motion-range criterion; every `lower < upper`, all finite.
    pub fn new(lower: SVector<f64, N>, upper: SVector<f64, N>) -> Result<Self, CriteriaError> {
        all_finite("lower", lower.iter())?;
        all_finite("upper", upper.iter())?;
        if lower.iter().zip(upper.iter()).any(|(l, u)| l >= u) {
            return Err(CriteriaError::InvalidParameter {
                name: "lower",
                reason: "every lower limit must be below its upper limit",
            });
        }
        Ok(MotionRange { lower, upper })
    }

    /// The fraction of its half-range each coordinate uses, `|x − c| / ((u − l)/2)`: 1 at
    /// a limit, above 1 outside.
    pub fn usage(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| {
            let c = 0.5 * (self.lower[i] + self.upper[i]);
            (x[i] - c).abs() / (0.5 * (self.upper[i] - self.lower[i]))
        })
    }
}

impl<const N: usize> Criterion<N> for MotionRange<N> {
    fn name(&self) -> &'static str {
        "motion-range"
    }
    fn domain(&self) -> Domain {
        Domain::Motion
    }
    fn value(&self, x: &SVector<f64, N>) -> f64 {
        (0..N)
            .map(|i| {
                let c = 0.5 * (self.lower[i] + self.upper[i]);
                let r = (x[i] - c) / (self.upper[i] - self.lower[i]);
                r * r
            })
            .sum()
    }
    fn gradient(&self, x: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| {
            let c = 0.5 * (self.lower[i] + self.upper[i]);
            let d = self.upper[i] - self.lower[i];
            2.0 * (x[i] - c) / (d * d)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criterion::finite_difference_gradient;
    use nalgebra::Vector2;

    #[test]
    fn range_is_quarter_at_a_limit_and_gradient_is_exact() {
        let m = MotionRange::new(Vector2::new(-1.0, 0.0), Vector2::new(1.0, 10.0)).unwrap();
        assert!((m.value(&Vector2::new(1.0, 5.0)) - 0.25).abs() < 1e-12);
        assert!((m.usage(&Vector2::new(0.5, 10.0)) - Vector2::new(0.5, 1.0)).amax() < 1e-12);
        let x = Vector2::new(0.3, 7.0);
        assert!((finite_difference_gradient(&m, &x, 1e-5) - m.gradient(&x)).amax() < 1e-8);
        assert!(MotionRange::new(Vector2::new(1.0, 0.0), Vector2::new(1.0, 1.0)).is_err());
    }
}
