use thiserror::Error;

/// Failure to build or evaluate a criterion on bad input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum CriteriaError {
    /// An input holds NaN or an infinity.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
    },
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// A matrix that must be invertible or positive definite is not.
    #[error("{what} is singular or not positive definite")]
    Singular {
        /// The matrix.
        what: &'static str,
    },
    /// Sizes of the inputs disagree.
    #[error("dimension mismatch: {what}")]
    DimensionMismatch {
        /// What disagrees.
        what: &'static str,
    },
    /// There is nothing to evaluate (an empty series or point cloud).
    #[error("empty input: {what}")]
    Empty {
        /// What is empty.
        what: &'static str,
    },
}

impl From<fmc_math::LinalgError> for CriteriaError {
    fn from(e: fmc_math::LinalgError) -> Self {
        match e {
            fmc_math::LinalgError::Singular { what } => CriteriaError::Singular { what },
            fmc_math::LinalgError::NotFinite { what } => CriteriaError::NotFinite { what },
            fmc_math::LinalgError::DimensionMismatch { what } => {
                CriteriaError::DimensionMismatch { what }
            }
            fmc_math::LinalgError::Degenerate { what } => CriteriaError::InvalidParameter {
                name: "input",
                reason: what,
            },
            _ => CriteriaError::InvalidParameter {
                name: "input",
                reason: "linear algebra failed",
            },
        }
    }
}

pub(crate) fn finite(what: &'static str, x: f64) -> Result<f64, CriteriaError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(CriteriaError::NotFinite { what })
    }
}

pub(crate) fn all_finite<'a>(
    what: &'static str,
    xs: impl IntoIterator<Item = &'a f64>,
) -> Result<(), CriteriaError> {
    if xs.into_iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(CriteriaError::NotFinite { what })
    }
}
