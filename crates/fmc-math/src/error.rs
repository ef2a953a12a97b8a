use thiserror::Error;

/// Failure of a linear-algebra routine on numerically bad input.
///
/// These are small `Copy` values: a routine that fails says which matrix could not be
/// factored, so the caller can report it without allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum LinalgError {
    /// A matrix that must be invertible (or positive definite) is singular to working
    /// precision. `what` names the matrix in the equation being evaluated.
    #[error("{what} is singular or not positive definite")]
    Singular {
        /// Name of the matrix, e.g. `"G W^-1 G^T"`.
        what: &'static str,
    },
    /// Input dimensions do not agree.
    #[error("dimension mismatch: {what}")]
    DimensionMismatch {
        /// Which dimensions disagree.
        what: &'static str,
    },
    /// An input holds NaN or an infinity.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input is not finite.
        what: &'static str,
    },
    /// Points that must span a subspace are degenerate (coincident or collinear).
    #[error("degenerate input: {what}")]
    Degenerate {
        /// What is degenerate.
        what: &'static str,
    },
}
