use thiserror::Error;

/// Errors of the multi-input actuator models, controllers and experiments.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum FmaError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// An input holds NaN or an infinity.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
    },
    /// A linear-algebra step failed (a singular weighting, a jammed transmission).
    #[error("linear algebra: {0}")]
    Linalg(#[from] fmc_math::LinalgError),
    /// A motor or friction model was rejected by `fmc-dynamics`.
    #[error("dynamics: {0}")]
    Dynamics(#[from] fmc_dynamics::DynamicsError),
    /// A criterion was rejected by `fmc-criteria`.
    #[error("criterion: {0}")]
    Criteria(#[from] fmc_criteria::CriteriaError),
    /// A result of a run holds NaN or an infinity (serialized as `null`), named by its key
    /// path (`summary.all.pos_max_rad`).
    #[error(
        "{what} is not finite: the inputs are out of the range where the computation is meaningful"
    )]
    ResultNotFinite {
        /// The result and the key path of the value.
        what: String,
    },
    /// The simulated state left the finite numbers (an unstable configuration).
    #[error("the simulation diverged at t = {t} s")]
    Diverged {
        /// Simulated time of the divergence, s.
        t: f64,
    },
    /// The requested combination is not available (named in the message).
    #[error("unsupported: {0}")]
    Unsupported(&'static str),
    /// An unknown name (criterion, class, model) was given.
    #[error("unknown {kind} `{name}` (expected one of: {expected})")]
    UnknownName {
        /// What kind of name.
        kind: &'static str,
        /// The name given.
        name: String,
        /// The accepted names.
        expected: &'static str,
    },
}

pub(crate) fn positive(name: &'static str, v: f64) -> Result<f64, FmaError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(FmaError::InvalidParameter {
            name,
            reason: "must be finite and positive",
        })
    }
}

pub(crate) fn non_negative(name: &'static str, v: f64) -> Result<f64, FmaError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(FmaError::InvalidParameter {
            name,
            reason: "must be finite and non-negative",
        })
    }
}
