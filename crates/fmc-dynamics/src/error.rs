use thiserror::Error;

/// Why a dynamics computation did not return a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// An input holds NaN or an infinity.
    #[error("{what} entry {} is not finite (counted from 1)", .index + 1)]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// The first bad entry.
        index: usize,
    },
    /// The mass matrix is not positive definite (the factorisation failed at `joint`,
    /// 0-based): the links beyond that joint carry no mass or inertia about its axis.
    #[error(
        "mass matrix is not positive definite (pivot of joint {} is not positive; joints counted from 1)",
        .joint + 1
    )]
    SingularMassMatrix {
        /// 0-based joint index of the failed pivot.
        joint: usize,
    },
    /// An input has the wrong number of entries.
    #[error("{what} has {got} entries, the chain has {expected} joints")]
    WrongLength {
        /// Which input.
        what: &'static str,
        /// The chain's DOF.
        expected: usize,
        /// Entries given.
        got: usize,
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
