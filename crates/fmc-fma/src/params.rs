//! System parameters of section 5.4.1: the prime movers of table 5-4, the output link and
//! tool of table 5-3 ("as-designed" and "as-built"), gravity, and the motors' ratings
//! (which the thesis does not give: see [`Ratings::assumed`]).

use fmc_dynamics::{DcMotor, Friction};
use fmc_math::units::nm_per_rpm_to_nm_s_per_rad;
use serde::Serialize;

use crate::error::{FmaError, non_negative, positive};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

/// Electrical ratings of a prime mover, for the performance envelopes (section 5.5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ratings {
    /// Supply (largest terminal) voltage, V.
    pub voltage: f64,
    /// Continuous (thermal) current, A: the limit of nominal operation (region C, E).
    pub continuous_current: f64,
    /// Peak current, A: the limit of a surge into the reserve (region R).
    pub peak_current: f64,
}

impl Ratings {
    /// The ratings fmc assumes for both of the thesis's prime movers, which table 5-4 does
    /// not give: a 48 V supply; a peak current of 21 A, about the stall current
    /// `48 V / 2.23 Ω` that the supply can drive through either winding; a continuous
    /// current of 7 A, a third of the peak (a common continuous-to-peak ratio). These are
    /// assumptions, stated in every report that uses them.
    pub fn assumed() -> Ratings {
        Ratings {
            voltage: 48.0,
            continuous_current: 7.0,
            peak_current: 21.0,
        }
    }

    /// Checks positivity and `continuous ≤ peak`.
    pub fn validate(&self) -> Result<(), FmaError> {
        positive("voltage", self.voltage)?;
        positive("continuous_current", self.continuous_current)?;
        positive("peak_current", self.peak_current)?;
        if self.continuous_current > self.peak_current {
            return Err(FmaError::InvalidParameter {
                name: "continuous_current",
                reason: "must not exceed the peak current",
            });
        }
        Ok(())
    }
}

/// One prime mover: its DC-motor model (at its own shaft, `gear_ratio = 1`: the gearing is
/// the actuator's transmission) and its ratings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrimeMover {
    /// A short label (`"motion"`, `"force"`).
    pub label: &'static str,
    /// The armature-controlled DC motor (eq. 5-14).
    pub motor: DcMotor,
    /// Electrical ratings.
    pub ratings: Ratings,
}

impl PrimeMover {
    /// The motion prime mover of table 5-4 (Emoteq BH02300): `J = 5.4e-6 kg·m²`,
    /// `B = 2.3e-7 N·m/RPM` (= 2.196e-6 N·m·s/rad), `K_m = 0.039 N·m/A`,
    /// `K_b = 0.04 V·s/rad`, `R_a = 2.23 Ω`; no motor friction (the thesis gives none),
    /// inductance neglected (as the thesis).
    pub fn motion() -> PrimeMover {
        PrimeMover {
            label: "motion",
            motor: DcMotor {
                rotor_inertia: 5.4e-6,
                damping: nm_per_rpm_to_nm_s_per_rad(2.3e-7),
                torque_constant: 0.039,
                back_emf_constant: 0.04,
                resistance: 2.23,
                inductance: 0.0,
                gear_ratio: 1.0,
                friction: Friction::none(),
            },
            ratings: Ratings::assumed(),
        }
    }

    /// The force prime mover of table 5-4 (Emoteq HT02305): `J = 8.9e-5 kg·m²`,
    /// `B = 3.1e-5 N·m/RPM` (= 2.960e-4 N·m·s/rad), `K_m = K_b = 0.36`, `R_a = 2.23 Ω`.
    pub fn force() -> PrimeMover {
        PrimeMover {
            label: "force",
            motor: DcMotor {
                rotor_inertia: 8.9e-5,
                damping: nm_per_rpm_to_nm_s_per_rad(3.1e-5),
                torque_constant: 0.36,
                back_emf_constant: 0.36,
                resistance: 2.23,
                inductance: 0.0,
                gear_ratio: 1.0,
                friction: Friction::none(),
            },
            ratings: Ratings::assumed(),
        }
    }

    /// The same prime mover with another label.
    pub fn labelled(mut self, label: &'static str) -> PrimeMover {
        self.label = label;
        self
    }

    /// Checks the motor and the ratings; the motor must be at its own shaft
    /// (`gear_ratio = 1`) and without inductance (the models here are second order, as the
    /// thesis's footnote 8 says).
    pub fn validate(&self) -> Result<(), FmaError> {
        self.motor.validate()?;
        self.ratings.validate()?;
        if self.motor.gear_ratio != 1.0 {
            return Err(FmaError::InvalidParameter {
                name: "gear_ratio",
                reason: "a prime mover is modelled at its own shaft; put the gearing in the transmission",
            });
        }
        if self.motor.inductance != 0.0 {
            return Err(FmaError::Unsupported(
                "armature inductance (the actuator models are second order, inductance neglected)",
            ));
        }
        Ok(())
    }

    /// `B_Mᵢᵢ = B + K_b K_m / R_a` (eq. 5-14), N·m·s/rad.
    pub fn effective_damping(&self) -> f64 {
        self.motor.effective_damping()
    }

    /// `K_m / R_a`, N·m/V: the reading of eq. 5-14's `K_M` that makes it dimensionally a
    /// voltage-to-torque gain (see `fmc_dynamics::motor`).
    pub fn voltage_gain(&self) -> f64 {
        self.motor.voltage_gain()
    }

    /// No-load speed at the supply voltage, `V K_m / (R_a B_M)`, rad/s.
    pub fn no_load_speed(&self) -> f64 {
        self.ratings.voltage * self.voltage_gain() / self.effective_damping()
    }
}

/// The output link with its tool (table 5-3): a rigid link with a point mass at its centre
/// of mass (section 5.4.1), the tool a point mass at the tip ("negligible" length).
///
/// Angle convention (not stated in the thesis; chosen so that the text holds): `q = 0` with
/// the link hanging straight down, so gravity gives `G(q) = (m_l L/2 + m_t L) g sin q`. With
/// this convention the end of the plan, `q = 3π/2 ≈ 4.71 rad`, is horizontal and carries the
/// largest static gravity torque, as the thesis says of figure 5-9.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Link {
    /// Link mass `m_l`, kg.
    pub link_mass: f64,
    /// Link length `L`, m.
    pub link_length: f64,
    /// Tool mass `m_t`, kg (at the tip).
    pub tool_mass: f64,
    /// Gravitational acceleration, m/s² (0 for a horizontal axis).
    pub gravity: f64,
}

impl Link {
    /// Table 5-3, "as-designed": link 10 kg, 0.40 m; tool 5 kg.
    pub fn as_designed() -> Link {
        Link {
            link_mass: 10.0,
            link_length: 0.40,
            tool_mass: 5.0,
            gravity: GRAVITY,
        }
    }

    /// Table 5-3, "as-built": link 13 kg, 0.40 m; tool 4.9 kg.
    pub fn as_built() -> Link {
        Link {
            link_mass: 13.0,
            link_length: 0.40,
            tool_mass: 4.9,
            gravity: GRAVITY,
        }
    }

    /// Checks that the masses and gravity are non-negative and the length positive.
    pub fn validate(&self) -> Result<(), FmaError> {
        non_negative("link_mass", self.link_mass)?;
        positive("link_length", self.link_length)?;
        non_negative("tool_mass", self.tool_mass)?;
        non_negative("gravity", self.gravity)?;
        if self.link_mass + self.tool_mass <= 0.0 {
            return Err(FmaError::InvalidParameter {
                name: "link_mass",
                reason: "link and tool cannot both be massless",
            });
        }
        Ok(())
    }

    /// `I(q)` of eq. 5-13: `m_l (L/2)² + m_t L²`, kg·m² (constant for one link).
    pub fn inertia(&self) -> f64 {
        let l = self.link_length;
        self.link_mass * 0.25 * l * l + self.tool_mass * l * l
    }

    /// The first mass moment `m_l L/2 + m_t L`, kg·m.
    pub fn mass_moment(&self) -> f64 {
        (0.5 * self.link_mass + self.tool_mass) * self.link_length
    }

    /// `G(q)` of eq. 5-13, N·m.
    pub fn gravity_torque(&self, q: f64) -> f64 {
        self.mass_moment() * self.gravity * q.sin()
    }

    /// Potential energy relative to hanging down, `(m_l L/2 + m_t L) g (1 − cos q)`, J
    /// (`dU/dq = G(q)`).
    pub fn potential_energy(&self, q: f64) -> f64 {
        self.mass_moment() * self.gravity * (1.0 - q.cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_5_4_with_the_damping_converted_from_nm_per_rpm() {
        let m = PrimeMover::motion();
        let f = PrimeMover::force();
        assert!((m.motor.damping - 2.3e-7 * 60.0 / std::f64::consts::TAU).abs() < 1e-18);
        assert!((f.motor.damping - 2.960e-4).abs() < 1e-7);
        assert!((m.effective_damping() - (2.196e-6 + 0.04 * 0.039 / 2.23)).abs() < 1e-9);
        assert!((f.effective_damping() - (2.960e-4 + 0.36 * 0.36 / 2.23)).abs() < 1e-7);
        // Eq. 5-31's 16.45 is the inertia ratio; table 5-4 gives 16.48.
        assert!((f.motor.rotor_inertia / m.motor.rotor_inertia - 16.48).abs() < 0.01);
        assert!(m.validate().is_ok() && f.validate().is_ok());
    }

    #[test]
    fn link_inertia_gravity_and_potential_agree() {
        let b = Link::as_built();
        assert!((b.inertia() - (13.0 * 0.04 + 4.9 * 0.16)).abs() < 1e-12);
        assert!((Link::as_designed().inertia() - 1.2).abs() < 1e-12);
        let q = 0.7;
        let h = 1e-6;
        let du = (b.potential_energy(q + h) - b.potential_energy(q - h)) / (2.0 * h);
        assert!((du - b.gravity_torque(q)).abs() < 1e-6);
        // Horizontal at the end of the plan.
        assert!(
            (b.gravity_torque(1.5 * std::f64::consts::PI).abs() - b.mass_moment() * GRAVITY).abs()
                < 1e-9
        );
        let mut bad = b;
        bad.link_length = 0.0;
        assert!(bad.validate().is_err());
    }
}
