use thiserror::Error;

/// Why a filter could not be built, or why an input sample was refused.
///
/// Every constructor in this crate validates its parameters and returns one of the
/// parameter variants naming the parameter and the offending value; every `push` refuses
/// non-finite input with [`SignalError::NonFinite`] and leaves the filter's state exactly
/// as it was, so one NaN from a sensor never poisons a running sum.
///
/// The values are small and `Copy` (no heap data), so returning one from a control-cycle
/// `push` does not allocate.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum SignalError {
    /// A length parameter (window, sample count) is below its minimum.
    #[error("`{name}` = {value} is too small: it must be at least {min}")]
    LengthTooSmall {
        /// Name of the parameter, e.g. `"window"`.
        name: &'static str,
        /// The value given.
        value: usize,
        /// The smallest accepted value.
        min: usize,
    },
    /// A length parameter is so large that its buffer cannot be allocated.
    #[error("`{name}` = {value} is too large: its buffer cannot be allocated")]
    LengthTooLarge {
        /// Name of the parameter, e.g. `"window"`.
        name: &'static str,
        /// The value given.
        value: usize,
    },
    /// A real-valued parameter is out of its domain (NaN, infinite, non-positive, ...).
    #[error("`{name}` = {value} is invalid: it must be {requirement}")]
    InvalidParameter {
        /// Name of the parameter, e.g. `"cutoff_hz"`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What the parameter must satisfy, e.g. `"finite and > 0"`.
        requirement: &'static str,
    },
    /// One axis of a per-axis parameter (e.g. a dead-band width) is out of its domain.
    #[error(
        "`{name}` axis {} = {value} is invalid: it must be {requirement} (axes counted from 1)",
        .axis + 1
    )]
    InvalidAxisParameter {
        /// Name of the parameter, e.g. `"width"`.
        name: &'static str,
        /// Index of the first offending component (0 for a scalar).
        axis: usize,
        /// The value of that component.
        value: f64,
        /// What each component must satisfy.
        requirement: &'static str,
    },
    /// An input sample holds NaN or an infinity; it was refused and the state is unchanged.
    #[error(
        "input sample axis {} is not finite ({value}; axes counted from 1)",
        .axis + 1
    )]
    NonFinite {
        /// Index of the first non-finite component (0 for a scalar).
        axis: usize,
        /// The value of that component.
        value: f64,
    },
}

/// Accepts a finite, strictly positive parameter.
pub(crate) fn positive_finite(name: &'static str, value: f64) -> Result<f64, SignalError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SignalError::InvalidParameter {
            name,
            value,
            requirement: "finite and > 0",
        })
    }
}

/// Refuses a sample with a NaN or infinite component.
pub(crate) fn check_finite<T: crate::Sample>(x: &T) -> Result<(), SignalError> {
    match x.find_component(|v| !v.is_finite()) {
        Some((axis, value)) => Err(SignalError::NonFinite { axis, value }),
        None => Ok(()),
    }
}
