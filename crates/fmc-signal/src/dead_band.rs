//! Per-axis dead band (thesis section 4.2: "a dead band of 0.25 lbs, which corresponds to
//! the minimum force input required to initiate motion, is purposefully introduced on all
//! axes ... to prevent jittering of the EEF in response to F/T sensor noise").

use nalgebra::Vector6;

use crate::error::check_finite;
use crate::{Filter, Sample, SignalError};

/// What a [`DeadBand`] does to a component outside the band. Inside the band
/// (`|x| <= width`) both modes output zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DeadBandMode {
    /// Outside the band the input passes unchanged: `y = x` for `|x| > w`. This is the
    /// thesis's dead band (section 4.2). The output jumps from 0 to ±w at the edge, a
    /// discontinuity a controller sees as a force step of the band's width.
    #[default]
    PassThrough,
    /// Outside the band the input is moved toward zero by the width:
    /// `y = sign(x)·(|x| − w)` for `|x| > w`. Continuous (and 1-Lipschitz), so a force
    /// crossing the threshold starts the motion smoothly; the price is a constant
    /// under-report of `w` above the band.
    Shifted,
}

/// A dead band with its own width on every axis; stateless.
///
/// For the six-axis wrench version ([`crate::DeadBand6`]) the widths are a `Vector6` in the
/// wrench's units (N on the force axes, N·m on the torque axes); [`DeadBand::wrench`]
/// builds one from a force width and a torque width, and
/// [`crate::thesis::DEAD_BAND_N`] is the thesis's 0.25 lbf.
///
/// * **Widths** must be `>= 0` and not NaN; zero disables the band on that axis, `+∞`
///   zeroes the axis entirely (e.g. the torques, which the thesis's section 4.2
///   experiments disregard).
/// * **Boundary**: `|x| == w` counts as inside (output zero).
/// * **Non-finite input** is refused with [`SignalError::NonFinite`].
///
/// ```
/// use fmc_signal::{DeadBand, DeadBandMode};
/// let thesis = DeadBand::<f64>::new(1.0, DeadBandMode::PassThrough)?;
/// let smooth = DeadBand::<f64>::new(1.0, DeadBandMode::Shifted)?;
/// assert_eq!(thesis.apply(0.9)?, 0.0);
/// assert_eq!(thesis.apply(1.5)?, 1.5);
/// assert_eq!(smooth.apply(1.5)?, 0.5);
/// assert_eq!(smooth.apply(-1.5)?, -0.5);
/// # Ok::<(), fmc_signal::SignalError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadBand<T: Sample> {
    width: T,
    mode: DeadBandMode,
}

impl<T: Sample> DeadBand<T> {
    /// A dead band with per-axis half-widths `width` (the band is `[-w, w]` on each axis).
    ///
    /// # Errors
    /// [`SignalError::InvalidAxisParameter`] naming the first axis whose width is negative
    /// or NaN.
    pub fn new(width: T, mode: DeadBandMode) -> Result<Self, SignalError> {
        if let Some((axis, value)) = width.find_component(|w| w.is_nan() || w < 0.0) {
            return Err(SignalError::InvalidAxisParameter {
                name: "width",
                axis,
                value,
                requirement: ">= 0 and not NaN",
            });
        }
        Ok(Self { width, mode })
    }

    /// The same width `width` on every axis.
    ///
    /// # Errors
    /// As [`DeadBand::new`].
    pub fn uniform(width: f64, mode: DeadBandMode) -> Result<Self, SignalError> {
        Self::new(T::splat(width), mode)
    }

    /// Applies the band to `x`, per axis.
    ///
    /// # Errors
    /// [`SignalError::NonFinite`] if `x` has a NaN or infinite component.
    pub fn apply(&self, x: T) -> Result<T, SignalError> {
        check_finite(&x)?;
        Ok(match self.mode {
            DeadBandMode::PassThrough => {
                x.zip_map(self.width, |v, w| if v.abs() <= w { 0.0 } else { v })
            }
            DeadBandMode::Shifted => x.zip_map(self.width, |v, w| {
                if v.abs() <= w { 0.0 } else { v - w.copysign(v) }
            }),
        })
    }

    /// The per-axis half-widths.
    pub fn width(&self) -> T {
        self.width
    }

    /// The behaviour outside the band.
    pub fn mode(&self) -> DeadBandMode {
        self.mode
    }
}

/// No dead band: zero width on every axis, so every sample passes unchanged.
impl<T: Sample> Default for DeadBand<T> {
    fn default() -> Self {
        Self {
            width: T::zero(),
            mode: DeadBandMode::PassThrough,
        }
    }
}

impl DeadBand<Vector6<f64>> {
    /// The thesis's dead band (section 4.2): [`crate::thesis::DEAD_BAND_N`] (0.25 lbf) on
    /// the three force axes, none on the torque axes, [`DeadBandMode::PassThrough`].
    pub fn thesis() -> Self {
        let f = crate::thesis::DEAD_BAND_N;
        Self {
            width: Vector6::new(f, f, f, 0.0, 0.0, 0.0),
            mode: DeadBandMode::PassThrough,
        }
    }

    /// A six-axis wrench dead band: `force_width` (N) on the three force axes and
    /// `torque_width` (N·m) on the three torque axes, in the `[f; τ]` order.
    ///
    /// # Errors
    /// As [`DeadBand::new`].
    pub fn wrench(
        force_width: f64,
        torque_width: f64,
        mode: DeadBandMode,
    ) -> Result<Self, SignalError> {
        Self::new(
            Vector6::new(
                force_width,
                force_width,
                force_width,
                torque_width,
                torque_width,
                torque_width,
            ),
            mode,
        )
    }
}

impl<T: Sample> Filter<T> for DeadBand<T> {
    fn push(&mut self, x: T) -> Result<T, SignalError> {
        self.apply(x)
    }
    /// Stateless: nothing to reset.
    fn reset(&mut self) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DeadBand6;
    use crate::thesis::DEAD_BAND_N;
    use proptest::prelude::*;

    #[test]
    fn pass_through_is_thesis_behaviour() {
        let db = DeadBand::<f64>::new(DEAD_BAND_N, DeadBandMode::PassThrough).unwrap();
        assert_eq!(db.apply(0.0).unwrap(), 0.0);
        assert_eq!(db.apply(1.0).unwrap(), 0.0);
        assert_eq!(db.apply(-1.1).unwrap(), 0.0);
        assert_eq!(db.apply(DEAD_BAND_N).unwrap(), 0.0);
        assert_eq!(db.apply(-DEAD_BAND_N).unwrap(), 0.0);
        assert_eq!(db.apply(1.2).unwrap(), 1.2);
        assert_eq!(db.apply(-5.0).unwrap(), -5.0);
        // The discontinuity: just outside the edge the output is ~w, not ~0.
        let just_out = DEAD_BAND_N + 1e-9;
        assert!((db.apply(just_out).unwrap() - DEAD_BAND_N).abs() < 1e-8);
    }

    #[test]
    fn thesis_and_default_bands() {
        let t = DeadBand6::thesis();
        assert_eq!(
            t,
            DeadBand6::wrench(DEAD_BAND_N, 0.0, DeadBandMode::PassThrough).unwrap()
        );
        let x = Vector6::new(1.0, -1.2, 0.3, 0.01, -0.02, 0.0);
        assert_eq!(
            t.apply(x).unwrap(),
            Vector6::new(0.0, -1.2, 0.0, 0.01, -0.02, 0.0)
        );
        assert_eq!(DeadBand6::default().apply(x).unwrap(), x);
        assert_eq!(DeadBand::<f64>::default().width(), 0.0);
    }

    #[test]
    fn shifted_is_continuous() {
        let db = DeadBand::<f64>::new(1.0, DeadBandMode::Shifted).unwrap();
        assert_eq!(db.apply(0.5).unwrap(), 0.0);
        assert_eq!(db.apply(1.0).unwrap(), 0.0);
        assert_eq!(db.apply(3.0).unwrap(), 2.0);
        assert_eq!(db.apply(-3.0).unwrap(), -2.0);
        assert!(db.apply(1.0 + 1e-9).unwrap() < 2e-9);
    }

    #[test]
    fn per_axis_widths() {
        let db = DeadBand6::new(
            Vector6::new(1.0, 2.0, 0.0, 0.1, f64::INFINITY, 0.5),
            DeadBandMode::PassThrough,
        )
        .unwrap();
        let y = db
            .apply(Vector6::new(1.5, 1.5, 0.01, -0.2, 100.0, 0.5))
            .unwrap();
        assert_eq!(y, Vector6::new(1.5, 0.0, 0.01, -0.2, 0.0, 0.0));
        let wb = DeadBand6::wrench(DEAD_BAND_N, 0.05, DeadBandMode::Shifted).unwrap();
        assert_eq!(wb.width()[2], DEAD_BAND_N);
        assert_eq!(wb.width()[3], 0.05);
        assert_eq!(wb.mode(), DeadBandMode::Shifted);
    }

    #[test]
    fn bad_widths_rejected() {
        assert_eq!(
            DeadBand::<f64>::new(-0.1, DeadBandMode::PassThrough).unwrap_err(),
            SignalError::InvalidAxisParameter {
                name: "width",
                axis: 0,
                value: -0.1,
                requirement: ">= 0 and not NaN"
            }
        );
        let mut w = Vector6::repeat(1.0);
        w[4] = f64::NAN;
        assert!(matches!(
            DeadBand6::new(w, DeadBandMode::Shifted),
            Err(SignalError::InvalidAxisParameter { axis: 4, .. })
        ));
        assert!(DeadBand6::uniform(-1.0, DeadBandMode::Shifted).is_err());
        assert!(DeadBand6::uniform(0.0, DeadBandMode::Shifted).is_ok());
    }

    #[test]
    fn non_finite_input_refused() {
        let db = DeadBand::<f64>::new(1.0, DeadBandMode::PassThrough).unwrap();
        assert!(matches!(
            db.apply(f64::NAN),
            Err(SignalError::NonFinite { .. })
        ));
        assert!(matches!(
            db.apply(f64::INFINITY),
            Err(SignalError::NonFinite { .. })
        ));
    }

    proptest! {
        #[test]
        fn shifted_is_one_lipschitz_and_odd(
            w in 0.0f64..10.0, a in -100.0f64..100.0, b in -100.0f64..100.0,
        ) {
            let db = DeadBand::<f64>::new(w, DeadBandMode::Shifted).unwrap();
            let (ya, yb) = (db.apply(a).unwrap(), db.apply(b).unwrap());
            prop_assert!((ya - yb).abs() <= (a - b).abs() + 1e-12);
            prop_assert_eq!(db.apply(-a).unwrap(), -ya);
            prop_assert!(ya.abs() <= a.abs());
        }

        #[test]
        fn modes_agree_inside_and_differ_by_width_outside(
            w in 0.0f64..10.0, x in -100.0f64..100.0,
        ) {
            let p = DeadBand::<f64>::new(w, DeadBandMode::PassThrough).unwrap().apply(x).unwrap();
            let s = DeadBand::<f64>::new(w, DeadBandMode::Shifted).unwrap().apply(x).unwrap();
            if x.abs() <= w {
                prop_assert_eq!(p, 0.0);
                prop_assert_eq!(s, 0.0);
            } else {
                prop_assert_eq!(p, x);
                prop_assert!(((p - s).abs() - w).abs() < 1e-12);
            }
        }
    }
}
