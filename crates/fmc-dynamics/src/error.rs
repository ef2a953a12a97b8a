use thiserror::Error;

/// Why a dynamics computation did not return a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// An input holds NaN or an infinity.
    #[error("{what}[{index}] is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// The first bad entry.
        index: usize,
    },
    /// The mass matrix is not positive definite (the factorisation failed at `joint`,
    /// 0-based): the links beyond that joint carry no mass or inertia about its axis.
    #[error("mass matrix is not positive definite (pivot of joint {joint} is not positive)")]
    SingularMassMatrix {
        /// 0-based joint index of the failed pivot.
        joint: usize,
    },
    /// A parameter is out of its range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
}
