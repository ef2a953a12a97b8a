//! The error type of fmc-control.

use fmc_math::LinalgError;
use thiserror::Error;

/// A control law, resolver or runner could not be built or evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A parameter is out of its valid range (negative gain, zero rate, ...).
    #[error("invalid parameter {what}: {reason}")]
    InvalidParameter {
        /// The parameter.
        what: &'static str,
        /// Why it is refused.
        reason: &'static str,
    },
    /// An input holds NaN or an infinity.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
    },
    /// Sizes disagree (Jacobian columns vs joints, ...).
    #[error("dimension mismatch: {what}")]
    Dimension {
        /// Which sizes.
        what: &'static str,
    },
    /// The arm is at (or too near) a singularity for an exact inverse.
    #[error("singular configuration: manipulability {manipulability:.3e} below {threshold:.3e}")]
    Singular {
        /// Yoshikawa's manipulability `sqrt(det(J Jᵀ))` at the configuration.
        manipulability: f64,
        /// The resolver's threshold.
        threshold: f64,
    },
    /// A linear-algebra routine failed.
    #[error(transparent)]
    Linalg(#[from] LinalgError),
    /// A performance criterion (`fmc-criteria`) could not be evaluated.
    #[error(transparent)]
    Criterion(#[from] fmc_criteria::CriteriaError),
}

pub(crate) fn check_finite6(
    v: &nalgebra::Vector6<f64>,
    what: &'static str,
) -> Result<(), ControlError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NotFinite { what })
    }
}

pub(crate) fn check_gain6(
    v: &nalgebra::Vector6<f64>,
    what: &'static str,
) -> Result<(), ControlError> {
    check_finite6(v, what)?;
    if v.iter().any(|x| *x < 0.0) {
        return Err(ControlError::InvalidParameter {
            what,
            reason: "gains must be >= 0",
        });
    }
    Ok(())
}
