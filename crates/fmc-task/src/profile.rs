//! Reference profiles: functions of time for force or velocity references.

use serde::Deserialize;

/// A reference profile `r(t)` (SI: N or m/s; `t` in s from the profile's own start).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Profile {
    /// `r = value`.
    Constant {
        /// The value.
        value: f64,
    },
    /// `before` until `at`, then `after`.
    Step {
        /// Switch time, s.
        at: f64,
        /// Value before.
        before: f64,
        /// Value after.
        after: f64,
    },
    /// The trapezoid of eq. 5-24 over a total time `total` (ramps of `total/4`):
    /// `peak·t/(T/4)` for `t ≤ T/4`, `peak` until `3T/4`, `peak·(T−t)/(T/4)` after, 0 past `T`.
    Trapezoid {
        /// Peak value.
        peak: f64,
        /// Total time `T`, s.
        total: f64,
    },
    /// The rectified sine of eq. 4-12: `amplitude · |sin(2π t / period)|` (`t` = time since
    /// contact, `t_c`). Thesis: 3 lbf, 50 s.
    RectifiedSine {
        /// Amplitude.
        amplitude: f64,
        /// Period of the underlying sine, s.
        period: f64,
    },
    /// The PCB-insertion force profile of eq. 4-15 (Chan and Liaw), N, quintic segments
    /// over 0..2.22 s (held at 28 N after).
    PcbInsertion,
}

impl Profile {
    /// The value at `t`.
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            Self::Constant { value } => value,
            Self::Step { at, before, after } => {
                if t < at {
                    before
                } else {
                    after
                }
            }
            Self::Trapezoid { peak, total } => {
                let q = total / 4.0;
                if t <= 0.0 || t >= total {
                    0.0
                } else if t <= q {
                    peak * t / q
                } else if t < 3.0 * q {
                    peak
                } else {
                    peak * (total - t) / q
                }
            }
            Self::RectifiedSine { amplitude, period } => {
                amplitude * (core::f64::consts::TAU * t / period).sin().abs()
            }
            Self::PcbInsertion => pcb_insertion(t),
        }
    }

    /// The largest magnitude the profile takes at any time (its unit): what a limit on
    /// the quantity must allow. For eq. 4-15, the largest of its values sampled every
    /// 0.1 ms over its 2.22 s (65 N).
    pub fn peak_abs(&self) -> f64 {
        match *self {
            Self::Constant { value } => value.abs(),
            Self::Step { before, after, .. } => before.abs().max(after.abs()),
            Self::Trapezoid { peak, .. } => peak.abs(),
            Self::RectifiedSine { amplitude, .. } => amplitude.abs(),
            Self::PcbInsertion => (0..=22_300)
                .map(|k| pcb_insertion(f64::from(k) * 1e-4).abs())
                .fold(0.0, f64::max),
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// A message naming the bad parameter.
    pub fn validate(&self) -> Result<(), String> {
        let fin = |x: f64, n: &str| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(format!("{n} must be finite"))
            }
        };
        match *self {
            Self::Constant { value } => fin(value, "value"),
            Self::Step { at, before, after } => {
                fin(at, "at")?;
                fin(before, "before")?;
                fin(after, "after")
            }
            Self::Trapezoid { peak, total } => {
                fin(peak, "peak")?;
                if total.is_finite() && total > 0.0 {
                    Ok(())
                } else {
                    Err("total must be > 0".into())
                }
            }
            Self::RectifiedSine { amplitude, period } => {
                fin(amplitude, "amplitude")?;
                if period.is_finite() && period > 0.0 {
                    Ok(())
                } else {
                    Err("period must be > 0".into())
                }
            }
            Self::PcbInsertion => Ok(()),
        }
    }
}

/// Eq. 4-15, N. The thesis prints the third segment's quintic coefficient as
/// `+1174871.72`, which takes the force to 472 N at 1.86 s instead of joining the 28 N hold;
/// with `−1174871.72` the segment ends at 28.000 N (as the first two segments join at 30 and
/// 65 N to 1e-3 N). fmc reads it as a sign typo and uses `−1174871.72`.
pub fn pcb_insertion(t: f64) -> f64 {
    if t < 1.23 {
        0.0
    } else if t < 1.485 {
        let s = t - 1.23;
        5789.63 * s.powi(3) - 21994.91 * s.powi(4) + 25041.65 * s.powi(5)
    } else if t < 1.68 {
        let s = t - 1.485;
        30.0 + 200.0 * s + 15644.23 * s.powi(3) - 147313.65 * s.powi(4) + 329844.99 * s.powi(5)
    } else if t < 1.86 {
        let s = t - 1.68;
        65.0 - 63443.07 * s.powi(3) + 528692.27 * s.powi(4) - 1174871.72 * s.powi(5)
    } else {
        28.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_match_their_equations() {
        let t = Profile::Trapezoid {
            peak: 0.6,
            total: 10.0,
        };
        assert!((t.value(1.25) - 0.3).abs() < 1e-12);
        assert_eq!(t.value(5.0), 0.6);
        assert!((t.value(8.75) - 0.3).abs() < 1e-12);
        let s = Profile::RectifiedSine {
            amplitude: 3.0,
            period: 50.0,
        };
        assert!((s.value(12.5) - 3.0).abs() < 1e-12);
        assert!((s.value(37.5) - 3.0).abs() < 1e-12);
        assert!(s.value(25.0).abs() < 1e-12);
        assert!(s.value(30.0) > 0.0);
        assert_eq!(pcb_insertion(1.0), 0.0);
        // The first two segments join (≈ 30 N at 1.485 s).
        assert!(
            (pcb_insertion(1.48499) - 30.0).abs() < 0.5,
            "{}",
            pcb_insertion(1.48499)
        );
        assert!(
            (pcb_insertion(1.67999) - 65.0).abs() < 1.0,
            "{}",
            pcb_insertion(1.67999)
        );
        assert!(
            (pcb_insertion(1.85999) - 28.0).abs() < 0.05,
            "{}",
            pcb_insertion(1.85999)
        );
        assert_eq!(pcb_insertion(2.0), 28.0);
        assert!(
            Profile::RectifiedSine {
                amplitude: 1.0,
                period: 0.0
            }
            .validate()
            .is_err()
        );
    }
}
