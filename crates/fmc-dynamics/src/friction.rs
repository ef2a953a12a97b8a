//! Joint friction models.
//!
//! Every model gives the friction torque (N·m, or N for a prismatic joint) that opposes
//! motion at joint velocity `v` (rad/s or m/s). Zero velocity is treated **smoothly**: the
//! sign function of the Coulomb-like terms is replaced by `tanh(v / v_ε)` with a
//! regularisation velocity `v_ε` (default [`DEFAULT_REGULARISATION`]), so the torque is a
//! continuous, differentiable function of velocity and fixed-step integrators see no
//! chattering. This model cannot hold a joint exactly still under a load below the
//! breakaway torque: the joint creeps at a speed of order `v_ε · load / breakaway`. Where
//! true sticking matters, [`Friction::with_stiction`] gives the Karnopp-style stick-slip
//! torque instead, which balances the applied torque inside a velocity window.

use crate::error::DynamicsError;

/// Regularisation velocity of the smooth sign, rad/s (or m/s).
pub const DEFAULT_REGULARISATION: f64 = 1e-3;

/// A friction law.
///
/// With the `serde` feature it (de)serialises as a table tagged by `law` in snake case,
/// unknown keys refused — the `[friction]` table of the PowerCube module files:
/// `law = "none"`, `law = "coulomb_viscous"` (`coulomb`, `viscous`) or `law = "stribeck"`
/// (`coulomb`, `breakaway`, `stribeck_velocity`, `exponent`, `viscous`).
/// [`FrictionLaw::ExponentialDrop`] is not part of that format.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum FrictionLaw {
    /// No friction.
    None,
    /// Coulomb plus viscous: `F = F_c sgn(v) + b v`.
    CoulombViscous {
        /// Coulomb level `F_c`, N·m.
        coulomb: f64,
        /// Viscous coefficient `b`, N·m·s/rad.
        viscous: f64,
    },
    /// The classic Stribeck curve:
    /// `F = sgn(v) [F_c + (F_s − F_c) e^{−|v/v_s|^δ}] + b v`.
    Stribeck {
        /// Coulomb (kinetic) level `F_c`, N·m.
        coulomb: f64,
        /// Static (breakaway) level `F_s ≥ F_c`, N·m.
        breakaway: f64,
        /// Stribeck velocity `v_s > 0`, rad/s.
        stribeck_velocity: f64,
        /// Shape exponent `δ > 0` (2 is Gaussian, 1 exponential).
        exponent: f64,
        /// Viscous coefficient `b`, N·m·s/rad.
        viscous: f64,
    },
    /// The form of the thesis's harmonic-drive model (eq. 5-29, after Kennedy and Desai
    /// 2003): `F = sgn(v) [f₀ + b|v| − a (1 − e^{−c|v|})]`. Eq. 5-29 is
    /// `f₀ = 0.20`, `b = 1.506`, `a = 0.9602`, `c = 0.0047` ([`Friction::thesis_eq_5_29`]).
    #[cfg_attr(feature = "serde", serde(skip))]
    ExponentialDrop {
        /// Breakaway level `f₀`, N·m.
        breakaway: f64,
        /// Viscous coefficient `b`, N·m·s/rad.
        viscous: f64,
        /// Total drop `a` of the exponential term, N·m.
        drop: f64,
        /// Rate `c` of the exponential term, s/rad.
        rate: f64,
    },
}

/// A friction law with its zero-velocity regularisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    law: FrictionLaw,
    regularisation: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Friction {
            law: FrictionLaw::None,
            regularisation: DEFAULT_REGULARISATION,
        }
    }
}

fn nonneg(name: &'static str, v: f64) -> Result<(), DynamicsError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            name,
            reason: "must be finite and non-negative",
        })
    }
}

fn positive(name: &'static str, v: f64) -> Result<(), DynamicsError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            name,
            reason: "must be finite and positive",
        })
    }
}

impl Friction {
    /// A friction model after checking the law's parameters (non-negative levels and
    /// coefficients, positive velocities and exponents, `F_s ≥ F_c`).
    pub fn new(law: FrictionLaw) -> Result<Friction, DynamicsError> {
        match law {
            FrictionLaw::None => {}
            FrictionLaw::CoulombViscous { coulomb, viscous } => {
                nonneg("coulomb", coulomb)?;
                nonneg("viscous", viscous)?;
            }
            FrictionLaw::Stribeck {
                coulomb,
                breakaway,
                stribeck_velocity,
                exponent,
                viscous,
            } => {
                nonneg("coulomb", coulomb)?;
                nonneg("breakaway", breakaway)?;
                positive("stribeck_velocity", stribeck_velocity)?;
                positive("exponent", exponent)?;
                nonneg("viscous", viscous)?;
                if breakaway < coulomb {
                    return Err(DynamicsError::InvalidParameter {
                        name: "breakaway",
                        reason: "the static level must not be below the Coulomb level",
                    });
                }
            }
            FrictionLaw::ExponentialDrop {
                breakaway,
                viscous,
                drop,
                rate,
            } => {
                nonneg("breakaway", breakaway)?;
                nonneg("viscous", viscous)?;
                nonneg("drop", drop)?;
                nonneg("rate", rate)?;
            }
        }
        Ok(Friction {
            law,
            regularisation: DEFAULT_REGULARISATION,
        })
    }

    /// No friction.
    pub fn none() -> Friction {
        Friction::default()
    }

    /// The thesis's harmonic-drive friction, eq. 5-29:
    /// `F(q̇) = 0.20 + 1.506 q̇ − 0.9602 (1 − e^{−0.0047 q̇})` for `q̇ ≥ 0`, mirrored for
    /// negative velocities.
    pub fn thesis_eq_5_29() -> Friction {
        Friction {
            law: FrictionLaw::ExponentialDrop {
                breakaway: 0.20,
                viscous: 1.506,
                drop: 0.9602,
                rate: 0.0047,
            },
            regularisation: DEFAULT_REGULARISATION,
        }
    }

    /// The same law with another regularisation velocity `v_ε > 0`.
    pub fn with_regularisation(self, v_eps: f64) -> Result<Friction, DynamicsError> {
        positive("regularisation", v_eps)?;
        Ok(Friction {
            regularisation: v_eps,
            ..self
        })
    }

    /// The law.
    pub fn law(&self) -> FrictionLaw {
        self.law
    }

    /// The friction torque at velocity `v`, with the smooth sign at zero velocity. Odd in
    /// `v`; it opposes motion (`F(v)·v ≥ 0`).
    pub fn torque(&self, v: f64) -> f64 {
        let s = (v / self.regularisation).tanh();
        let a = v.abs();
        match self.law {
            FrictionLaw::None => 0.0,
            FrictionLaw::CoulombViscous { coulomb, viscous } => coulomb * s + viscous * v,
            FrictionLaw::Stribeck {
                coulomb,
                breakaway,
                stribeck_velocity,
                exponent,
                viscous,
            } => {
                let st = (-(a / stribeck_velocity).powf(exponent)).exp();
                s * (coulomb + (breakaway - coulomb) * st) + viscous * v
            }
            FrictionLaw::ExponentialDrop {
                breakaway,
                viscous,
                drop,
                rate,
            } => s * (breakaway - drop * (1.0 - (-rate * a).exp())) + viscous * v,
        }
    }

    /// The breakaway level: the largest torque friction can hold at rest.
    pub fn breakaway(&self) -> f64 {
        match self.law {
            FrictionLaw::None => 0.0,
            FrictionLaw::CoulombViscous { coulomb, .. } => coulomb,
            FrictionLaw::Stribeck { breakaway, .. } => breakaway,
            FrictionLaw::ExponentialDrop { breakaway, .. } => breakaway,
        }
    }

    /// Karnopp stick-slip friction: inside the velocity window `|v| < window` the joint is
    /// taken as stuck and friction cancels the applied (non-friction) torque up to the
    /// breakaway level; outside it, the sliding law [`Friction::torque`] applies. Returned
    /// as the torque opposing motion, like [`Friction::torque`].
    pub fn with_stiction(&self, v: f64, applied: f64, window: f64) -> f64 {
        if v.abs() < window {
            applied.clamp(-self.breakaway(), self.breakaway())
        } else {
            self.torque(v)
        }
    }

    /// The power dissipated at velocity `v`, W (never negative).
    pub fn dissipation(&self, v: f64) -> f64 {
        self.torque(v) * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn eq_5_29_at_positive_velocity_matches_the_thesis_formula() {
        let f = Friction::thesis_eq_5_29();
        for v in [0.1f64, 1.0, 5.0, 50.0] {
            let thesis = 0.20 + 1.506 * v - 0.9602 * (1.0 - (-0.0047 * v).exp());
            assert!((f.torque(v) - thesis).abs() < 1e-9, "v = {v}");
            assert!((f.torque(-v) + thesis).abs() < 1e-9);
        }
        assert_eq!(f.torque(0.0), 0.0);
    }

    #[test]
    fn stribeck_dips_below_breakaway_before_the_viscous_rise() {
        let f = Friction::new(FrictionLaw::Stribeck {
            coulomb: 1.0,
            breakaway: 1.5,
            stribeck_velocity: 0.1,
            exponent: 2.0,
            viscous: 0.5,
        })
        .unwrap();
        let near_zero = f.torque(0.01);
        let at_vs = f.torque(0.3);
        let fast = f.torque(5.0);
        assert!(near_zero > 1.4 && at_vs < near_zero && fast > at_vs);
    }

    #[test]
    fn stiction_holds_below_breakaway_and_slides_above() {
        let f = Friction::new(FrictionLaw::CoulombViscous {
            coulomb: 2.0,
            viscous: 0.1,
        })
        .unwrap();
        assert_eq!(f.with_stiction(0.0, 1.5, 1e-3), 1.5);
        assert_eq!(f.with_stiction(0.0, 3.0, 1e-3), 2.0);
        assert_eq!(f.with_stiction(1.0, 3.0, 1e-3), f.torque(1.0));
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(
            Friction::new(FrictionLaw::CoulombViscous {
                coulomb: -1.0,
                viscous: 0.0
            })
            .is_err()
        );
        assert!(
            Friction::new(FrictionLaw::Stribeck {
                coulomb: 2.0,
                breakaway: 1.0,
                stribeck_velocity: 0.1,
                exponent: 2.0,
                viscous: 0.0
            })
            .is_err()
        );
        assert!(Friction::none().with_regularisation(0.0).is_err());
        assert!(
            Friction::new(FrictionLaw::CoulombViscous {
                coulomb: f64::NAN,
                viscous: 0.0
            })
            .is_err()
        );
    }

    proptest! {
        #[test]
        fn friction_is_odd_and_dissipative(v in -100.0..100.0f64, fc in 0.0..5.0f64, b in 0.0..2.0f64) {
            for f in [
                Friction::new(FrictionLaw::CoulombViscous { coulomb: fc, viscous: b }).unwrap(),
                Friction::new(FrictionLaw::Stribeck { coulomb: fc, breakaway: fc * 1.5, stribeck_velocity: 0.2, exponent: 2.0, viscous: b }).unwrap(),
                Friction::thesis_eq_5_29(),
            ] {
                prop_assert!((f.torque(v) + f.torque(-v)).abs() < 1e-12);
                prop_assert!(f.dissipation(v) >= 0.0);
            }
        }
    }
}
