//! The 2-DOF star-compound gear train of figure 5-5 and its kinematic influence
//! coefficients (section 5.3.1).
//!
//! Members: the sun (radius `r₉`, driven directly by the force prime mover), the compound
//! planet (stage 1 radius `r₁₀` meshing with the sun, stage 2 radius `r₁₁` meshing with the
//! ring), the carrier (driven by the motion prime mover through a hypocyclic reduction
//! `g_hypo`) and the internal ring gear (radius `r₁₂`, the actuator output). The centre
//! distances close when `r₁₂ = r₉ + r₁₀ + r₁₁`.
//!
//! Two independent routes to the same coefficients, which the tests hold equal:
//! the tabular method of table 5-2 ([`StarCompound::table`]: carrier-locked row,
//! whole-assembly row, resultant) and the closed form of eq. 5-1..5-8
//! ([`StarCompound::closed_form`]).

use nalgebra::Matrix1x2;
use serde::Serialize;

use crate::error::{FmaError, positive};

/// Rotation speeds of the four members in one row of table 5-2 (any consistent unit,
/// counter-clockwise positive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MemberSpeeds {
    /// Carrier.
    pub carrier: f64,
    /// Sun gear.
    pub sun: f64,
    /// Compound planet.
    pub planet: f64,
    /// Ring gear (the output).
    pub ring: f64,
}

impl MemberSpeeds {
    fn add(self, o: MemberSpeeds) -> MemberSpeeds {
        MemberSpeeds {
            carrier: self.carrier + o.carrier,
            sun: self.sun + o.sun,
            planet: self.planet + o.planet,
            ring: self.ring + o.ring,
        }
    }
}

/// Table 5-2 for one pair of member motions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GearTable {
    /// Row 1: carrier locked, sun given `ω`.
    pub carrier_locked: MemberSpeeds,
    /// Row 2: all moving parts locked together, the assembly given `ω_v`.
    pub whole_assembly: MemberSpeeds,
    /// Row 3: the resultant (row 1 + row 2).
    pub resultant: MemberSpeeds,
}

/// The gear train's radii and hypocyclic reduction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StarCompound {
    /// Sun radius `r₉`.
    pub r9: f64,
    /// Planet stage-1 radius `r₁₀` (meshes with the sun).
    pub r10: f64,
    /// Planet stage-2 radius `r₁₁` (meshes with the ring).
    pub r11: f64,
    /// Ring radius `r₁₂ = r₉ + r₁₀ + r₁₁`.
    pub r12: f64,
    /// Reduction of the hypocyclic stage, `N:1` (the thesis's 150); `g_hypo = 1/N`.
    pub hypo_reduction: f64,
}

/// The coefficients of one gear train: `[G_p^o] = [g₁ g₂]` (eq. 5-5..5-8) and the scale
/// `ρ = |g₂/g₁|` (eq. 5-12).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coefficients {
    /// Motion prime mover to output, `g₁ = g_hypo (1 + e)` (eq. 5-7).
    pub g1: f64,
    /// Force prime mover to output, `g₂ = −e` (eq. 5-8).
    pub g2: f64,
    /// Relative scale of change `ρ = |g₂ / g₁|` (eq. 5-12).
    pub rho: f64,
}

impl StarCompound {
    /// The thesis's train: `r₉ = r₁₁ = 1`, `r₁₀ = 2.3`, `r₁₂ = 4.3`, 150:1 (eq. 5-10..5-12).
    pub fn thesis() -> StarCompound {
        StarCompound {
            r9: 1.0,
            r10: 2.3,
            r11: 1.0,
            r12: 4.3,
            hypo_reduction: 150.0,
        }
    }

    /// A train from `r₉, r₁₀, r₁₁` with the ring radius from the geometric constraint
    /// `r₁₂ = r₉ + r₁₀ + r₁₁`.
    pub fn from_radii(r9: f64, r10: f64, r11: f64, hypo_reduction: f64) -> Result<Self, FmaError> {
        StarCompound::new(r9, r10, r11, r9 + r10 + r11, hypo_reduction)
    }

    /// A train from all four radii; the constraint `r₁₂ = r₉ + r₁₀ + r₁₁` must hold to
    /// `1e-9` relative, every radius and the reduction must be positive.
    pub fn new(
        r9: f64,
        r10: f64,
        r11: f64,
        r12: f64,
        hypo_reduction: f64,
    ) -> Result<Self, FmaError> {
        positive("r9", r9)?;
        positive("r10", r10)?;
        positive("r11", r11)?;
        positive("r12", r12)?;
        positive("hypo_reduction", hypo_reduction)?;
        if (r12 - (r9 + r10 + r11)).abs() > 1e-9 * r12 {
            return Err(FmaError::InvalidParameter {
                name: "r12",
                reason: "the geometric constraint r12 = r9 + r10 + r11 does not hold",
            });
        }
        Ok(StarCompound {
            r9,
            r10,
            r11,
            r12,
            hypo_reduction,
        })
    }

    /// The hypocyclic stage's ratio `g_hypo = 1 / N` (carrier speed per motion-motor speed).
    pub fn g_hypo(&self) -> f64 {
        1.0 / self.hypo_reduction
    }

    /// The train value `e = r₉ r₁₁ / (r₁₀ r₁₂)`: the ring's speed per sun speed with the
    /// carrier locked, negated (the thesis's `1/9.89`).
    pub fn train_value(&self) -> f64 {
        self.r9 * self.r11 / (self.r10 * self.r12)
    }

    /// Table 5-2 for a carrier-locked sun rotation `ω` and an assembly rotation `ω_v`.
    pub fn table(&self, omega: f64, omega_v: f64) -> GearTable {
        let carrier_locked = MemberSpeeds {
            carrier: 0.0,
            sun: omega,
            planet: -omega * self.r9 / self.r10,
            // The planet's stage 2 drives the internal ring in its own sense.
            ring: -omega * self.r9 / self.r10 * self.r11 / self.r12,
        };
        let whole_assembly = MemberSpeeds {
            carrier: omega_v,
            sun: omega_v,
            planet: omega_v,
            ring: omega_v,
        };
        GearTable {
            carrier_locked,
            whole_assembly,
            resultant: carrier_locked.add(whole_assembly),
        }
    }

    /// The output (ring) speed for prime-mover speeds `(ω_vp, ω_fp)` by the tabular
    /// method: the carrier turns at `ω_v = g_hypo ω_vp`, the sun at `ω_f = ω_fp`, so the
    /// carrier-locked rotation is `ω = ω_f − ω_v` (eq. 5-1) and the ring's resultant is the
    /// output.
    pub fn output_speed_tabular(&self, omega_vp: f64, omega_fp: f64) -> f64 {
        let omega_v = self.g_hypo() * omega_vp;
        let omega = omega_fp - omega_v;
        self.table(omega, omega_v).resultant.ring
    }

    /// `[g₁ g₂]` by the tabular method (the output for a unit speed of each prime mover in
    /// turn; the train is linear, so this is exact) and `ρ`.
    ///
    /// ```
    /// use fmc_fma::gear::StarCompound;
    /// let t = StarCompound::from_radii(1.0, 2.3, 1.0, 150.0)?; // r12 = 4.3
    /// let (a, b) = (t.tabular(), t.closed_form());
    /// assert!((a.g1 - b.g1).abs() < 1e-15 && (a.g2 - b.g2).abs() < 1e-15);
    /// assert!((b.rho - 13.774).abs() < 1e-3);
    /// # Ok::<(), fmc_fma::FmaError>(())
    /// ```
    pub fn tabular(&self) -> Coefficients {
        let g1 = self.output_speed_tabular(1.0, 0.0);
        let g2 = self.output_speed_tabular(0.0, 1.0);
        Coefficients {
            g1,
            g2,
            rho: (g2 / g1).abs(),
        }
    }

    /// `[g₁ g₂]` and `ρ` in closed form, eq. 5-7, 5-8, 5-12.
    pub fn closed_form(&self) -> Coefficients {
        let e = self.train_value();
        let g1 = self.g_hypo() * (1.0 + e);
        let g2 = -e;
        Coefficients {
            g1,
            g2,
            rho: e / (self.g_hypo() * (1.0 + e)),
        }
    }

    /// The influence-coefficient matrix `[G_p^o] = [g₁ g₂]` (eq. 5-5): output speed per
    /// prime-mover speeds `[ω_vp; ω_fp]` (eq. 5-9).
    pub fn g_matrix(&self) -> Matrix1x2<f64> {
        let c = self.closed_form();
        Matrix1x2::new(c.g1, c.g2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sig4(x: f64) -> f64 {
        let p = 10f64.powi(3 - x.abs().log10().floor() as i32);
        (x * p).round() / p
    }

    #[test]
    fn the_thesis_numbers_to_four_significant_figures() {
        let t = StarCompound::thesis();
        let c = t.closed_form();
        assert_eq!(sig4(c.g1), 0.007341);
        assert_eq!(sig4(c.g2), -0.1011);
        assert_eq!(sig4(c.rho), 13.77);
        // The thesis prints 13.773 from the rounded g's; the exact value is 150/10.89.
        assert!((c.rho - 150.0 / 10.89).abs() < 1e-12);
        assert!((0.10111f64 / 0.007341 - 13.773).abs() < 5e-4);
        // 1/e = 9.89 and 1/g1 ≈ 136 are table 5-4's transmission ratios.
        assert!((1.0 / t.train_value() - 9.89).abs() < 1e-12);
        assert!((1.0 / c.g1 - 136.2).abs() < 0.05);
    }

    #[test]
    fn table_rows_are_as_printed() {
        let t = StarCompound::thesis();
        let tab = t.table(2.0, 0.5);
        assert_eq!(tab.carrier_locked.carrier, 0.0);
        assert!((tab.carrier_locked.planet + 2.0 / 2.3).abs() < 1e-15);
        assert!((tab.resultant.sun - 2.5).abs() < 1e-15);
        assert!((tab.resultant.ring - (0.5 - 2.0 / 9.89)).abs() < 1e-12);
    }

    #[test]
    fn bad_trains_are_rejected() {
        assert!(StarCompound::new(1.0, 2.3, 1.0, 4.0, 150.0).is_err());
        assert!(StarCompound::from_radii(-1.0, 2.3, 1.0, 150.0).is_err());
        assert!(StarCompound::from_radii(1.0, 2.3, 1.0, 0.0).is_err());
        assert!(StarCompound::from_radii(1.0, f64::NAN, 1.0, 150.0).is_err());
    }

    proptest! {
        #[test]
        fn tabular_method_equals_the_closed_form(
            r9 in 0.2..5.0f64, r10 in 0.2..5.0f64, r11 in 0.2..5.0f64, n in 1.0..500.0f64,
            wv in -100.0..100.0f64, wf in -100.0..100.0f64,
        ) {
            let t = StarCompound::from_radii(r9, r10, r11, n).unwrap();
            let a = t.tabular();
            let b = t.closed_form();
            prop_assert!((a.g1 - b.g1).abs() < 1e-12 * (1.0 + b.g1.abs()));
            prop_assert!((a.g2 - b.g2).abs() < 1e-12);
            prop_assert!((a.rho - b.rho).abs() < 1e-9 * b.rho);
            // Superposition: eq. 5-5 at any speeds equals the table's resultant.
            let out = (t.g_matrix() * nalgebra::Vector2::new(wv, wf))[0];
            prop_assert!((t.output_speed_tabular(wv, wf) - out).abs() < 1e-9 * (1.0 + out.abs()));
            // The force path always reverses the sense of rotation (eq. 5-8).
            prop_assert!(b.g2 < 0.0 && b.g1 > 0.0);
        }
    }
}
