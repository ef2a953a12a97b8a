//! The typed errors of the testbed procedures (current–torque map, trifilar pendulum).

use fmc_devices::ErrorKind;
use thiserror::Error;

/// Why a testbed identification could not be planned, run or evaluated.
///
/// Plan errors (`InvalidValue`, `ExceedsStaticLimit`, `LoadTooLight`) are returned before
/// anything moves; run errors name the step that failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum IdentError {
    /// A measured quantity or a plan setting is NaN, infinite or out of its range.
    #[error("{what} = {value}: {reason}")]
    InvalidValue {
        /// Which value, e.g. `"bar_length_m"`.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
    /// The plan's largest current is above the module's static limit (thesis section
    /// 3.1.1.1.3: the static motor takes about a third of the rotating motor's current).
    #[error(
        "the plan's largest current {requested_a} A exceeds the static limit {limit_a} A \
         (a third of the rated current, thesis 3.1.1.1.3); nothing was moved"
    )]
    ExceedsStaticLimit {
        /// The plan's largest current, A.
        requested_a: f64,
        /// The static current limit, A.
        limit_a: f64,
    },
    /// A static current limit above a third of the module's rated (MaxCur) current: the
    /// static limit of thesis section 3.1.1.1.3 cannot be raised past it.
    #[error(
        "a static current limit of {static_current_a} A is above a third of the module's \
         MaxCur ({max_current_a} A / 3 = {cap_a} A, thesis 3.1.1.1.3); nothing was moved"
    )]
    StaticLimitAboveRated {
        /// The static limit asked for, A.
        static_current_a: f64,
        /// The module's rated current (MaxCur), A.
        max_current_a: f64,
        /// A third of it, A.
        cap_a: f64,
    },
    /// The torque the plan may produce (slope bound × largest current) would lift the bar
    /// past the plan's largest angle (or over the top): a heavier weight or a longer bar is
    /// needed.
    #[error(
        "the plan may produce {torque_nm} N·m but the bar and weight hold at most \
         {holding_nm} N·m within {max_angle_rad} rad of vertical; nothing was moved"
    )]
    LoadTooLight {
        /// Slope bound × largest current, N·m.
        torque_nm: f64,
        /// `moment · sin(max_angle)`, N·m.
        holding_nm: f64,
        /// The largest angle from vertical the plan allows, rad.
        max_angle_rad: f64,
    },
    /// The joint went past the plan's largest angle during the run; it was halted.
    #[error(
        "the joint reached {angle_rad} rad from vertical at {current_a} A (limit {limit_rad} rad); halted"
    )]
    AngleExceeded {
        /// The angle read, rad from vertical.
        angle_rad: f64,
        /// The current commanded, A.
        current_a: f64,
        /// The plan's limit, rad.
        limit_rad: f64,
    },
    /// The joint did not settle within the plan's time-out at a current step.
    #[error("the joint did not settle within {timeout_s} s at {current_a} A")]
    NotSettled {
        /// The current commanded, A.
        current_a: f64,
        /// The settle time-out, s.
        timeout_s: f64,
    },
    /// The device or the pacer failed.
    #[error("{step}: {kind}: {message}")]
    Device {
        /// What the procedure was doing.
        step: &'static str,
        /// The driver-independent kind.
        kind: ErrorKind,
        /// The driver's message.
        message: String,
    },
    /// The data do not determine the fit (too few points, no spread).
    #[error("fit: {0}")]
    Fit(&'static str),
    /// A data file could not be read, parsed or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong (with the line for a parse error).
        message: String,
    },
}

impl fmc_devices::Error for IdentError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Device { kind, .. } => *kind,
            Self::AngleExceeded { .. } => ErrorKind::Saturated,
            Self::NotSettled { .. } => ErrorKind::Timeout,
            Self::InvalidValue { .. }
            | Self::ExceedsStaticLimit { .. }
            | Self::StaticLimitAboveRated { .. }
            | Self::LoadTooLight { .. } => ErrorKind::InvalidCommand,
            Self::File { .. } => ErrorKind::Configuration,
            Self::Fit(_) => ErrorKind::Other,
        }
    }
}

/// `value` if finite and `> 0`.
pub(crate) fn positive(what: &'static str, value: f64) -> Result<f64, IdentError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(IdentError::InvalidValue {
            what,
            value,
            reason: "must be finite and positive",
        })
    }
}

/// `value` if finite and `>= 0`.
pub(crate) fn non_negative(what: &'static str, value: f64) -> Result<f64, IdentError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(IdentError::InvalidValue {
            what,
            value,
            reason: "must be finite and not negative",
        })
    }
}

pub(crate) fn device<E: fmc_devices::Error>(step: &'static str, e: E) -> IdentError {
    IdentError::Device {
        step,
        kind: e.kind(),
        message: e.to_string(),
    }
}
