//! The checks of the values a module command takes, before the bus is opened: times,
//! values sent as 32-bit floats, ramp settings, step times, the recovery inset. Each
//! error says what is wrong with the value; the caller names the argument.

use std::time::Duration;

use thiserror::Error;

use crate::codec::WireF32;
use crate::procedure::{Profile, Run};

/// The longest time accepted (`--duration`, `--wait`), s: a day.
pub const MAX_SECONDS: f64 = 86_400.0;

/// Why a value was refused (its `Display` follows the argument's name).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum ValueError {
    /// Not a number of seconds in 0..=[`MAX_SECONDS`].
    #[error("{0:?}: expected a number of seconds from 0 to {MAX_SECONDS}")]
    Seconds(f64),
    /// Not a finite 32-bit float once converted.
    #[error("{0:?}: not a finite 32-bit float (the modules take |x| <= 3.4e38); nothing sent")]
    NotWire(f64),
    /// Not positive (a ramp velocity or acceleration).
    #[error("{0:?}: must be positive")]
    NotPositive(f64),
    /// A step time outside 1..=65535 ms.
    #[error("{0}: expected 1 to 65535")]
    StepMs(u64),
    /// A negative or non-finite distance.
    #[error("{0}: expected a distance >= 0 rad")]
    Inset(f64),
}

/// The factor from the command's unit to the module's: π/180 with degrees, else 1.
pub fn scale(deg: bool) -> f64 {
    if deg {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    }
}

/// A time: finite, 0..=[`MAX_SECONDS`] seconds.
///
/// # Errors
/// [`ValueError::Seconds`].
pub fn seconds(s: f64) -> Result<Duration, ValueError> {
    if !(s.is_finite() && (0.0..=MAX_SECONDS).contains(&s)) {
        return Err(ValueError::Seconds(s));
    }
    Duration::try_from_secs_f64(s).map_err(|_| ValueError::Seconds(s))
}

/// A value that goes on the wire as a 32-bit float: finite after the conversion.
///
/// # Errors
/// [`ValueError::NotWire`].
pub fn wire(v: f64) -> Result<f64, ValueError> {
    match WireF32::from_f64("value", v) {
        Ok(_) => Ok(v),
        Err(_) => Err(ValueError::NotWire(v)),
    }
}

/// A positive wire value (a ramp velocity or acceleration).
///
/// # Errors
/// [`ValueError::NotWire`], [`ValueError::NotPositive`].
pub fn positive(v: f64) -> Result<f64, ValueError> {
    let v = wire(v)?;
    if v <= 0.0 {
        return Err(ValueError::NotPositive(v));
    }
    Ok(v)
}

/// How long a held setpoint runs: `duration` seconds ([`seconds`]), until stopped
/// (`hold`), or momentarily.
///
/// # Errors
/// [`ValueError::Seconds`] for the duration.
pub fn run_of(duration: Option<f64>, hold: bool) -> Result<Run, ValueError> {
    Ok(match (duration, hold) {
        (Some(d), _) => Run::For(seconds(d)?),
        (None, true) => Run::UntilStopped,
        (None, false) => Run::Momentary,
    })
}

/// A step profile reaching its target in `ms` milliseconds (1..=65535).
///
/// # Errors
/// [`ValueError::StepMs`].
pub fn step(ms: u64) -> Result<Profile, ValueError> {
    match u16::try_from(ms) {
        Ok(t) if t >= 1 => Ok(Profile::Step(Duration::from_millis(ms))),
        _ => Err(ValueError::StepMs(ms)),
    }
}

/// How far inside a soft limit a recovery ends, rad: finite and >= 0.
///
/// # Errors
/// [`ValueError::Inset`].
pub fn inset(v: f64) -> Result<f64, ValueError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(ValueError::Inset(v));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_are_bounded_and_runs_follow_the_flags() {
        assert_eq!(seconds(1.5), Ok(Duration::from_millis(1500)));
        assert_eq!(seconds(-1.0), Err(ValueError::Seconds(-1.0)));
        assert!(seconds(f64::NAN).is_err());
        assert!(seconds(MAX_SECONDS + 1.0).is_err());
        assert_eq!(
            ValueError::Seconds(-2.0).to_string(),
            "-2.0: expected a number of seconds from 0 to 86400"
        );
        assert_eq!(run_of(None, false), Ok(Run::Momentary));
        assert_eq!(run_of(None, true), Ok(Run::UntilStopped));
        assert_eq!(
            run_of(Some(0.5), false),
            Ok(Run::For(Duration::from_millis(500)))
        );
        assert!(run_of(Some(-2.0), false).is_err());
    }

    #[test]
    fn wire_values_steps_and_insets_are_checked() {
        assert_eq!(wire(0.1), Ok(0.1));
        assert_eq!(wire(1e39), Err(ValueError::NotWire(1e39)));
        assert_eq!(positive(2.0), Ok(2.0));
        assert_eq!(positive(-1.0), Err(ValueError::NotPositive(-1.0)));
        assert_eq!(
            ValueError::NotPositive(-1.0).to_string(),
            "-1.0: must be positive"
        );
        assert_eq!(step(500), Ok(Profile::Step(Duration::from_millis(500))));
        assert_eq!(step(0), Err(ValueError::StepMs(0)));
        assert_eq!(step(65_536), Err(ValueError::StepMs(65_536)));
        assert_eq!(inset(0.05), Ok(0.05));
        assert_eq!(
            inset(-1.0).map_err(|e| e.to_string()),
            Err("-1: expected a distance >= 0 rad".to_string())
        );
        assert!((scale(true) * 180.0 - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(scale(false), 1.0);
    }
}
