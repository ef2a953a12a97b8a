use thiserror::Error;

/// Why inverse kinematics did not return a solution.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum IkError {
    /// No attempt met the tolerances: the pose is out of reach, or reachable only outside
    /// the joint limits. Carries the best residual found (NaN for the analytic solver).
    #[error(
        "pose out of reach: best residual {position_error:.3e} m, {orientation_error:.3e} rad after {iterations} iterations"
    )]
    Unreachable {
        /// Best remaining position error, m.
        position_error: f64,
        /// Best remaining orientation error, rad.
        orientation_error: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// An input holds NaN or an infinity.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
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
    /// An option is out of its range.
    #[error("invalid option: {what}")]
    InvalidOption {
        /// What is wrong.
        what: &'static str,
    },
    /// The damped system could not be factored (non-finite Jacobian).
    #[error("numerical failure in the damped least-squares step")]
    NumericalFailure,
}

/// Why the closed-form solver does not apply to a chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum AnalyticIkError {
    /// The chain's structure differs from the one the closed form needs.
    #[error("closed-form IK does not apply{}: {reason}", at_joint(*joint))]
    NotApplicable {
        /// The first joint (1-based; 0 for the whole chain) that breaks the structure.
        joint: usize,
        /// What differs.
        reason: &'static str,
    },
}

/// ` (joint N)` (1-based), or nothing for 0 (the whole chain).
fn at_joint(joint: usize) -> String {
    if joint == 0 {
        String::new()
    } else {
        format!(" (joint {joint})")
    }
}
