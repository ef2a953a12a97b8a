//! The deburring task of section 5.4.2: the trapezoidal motion plan (eq. 5-24, 5-25), the
//! burr zones (eq. 5-26) and the noisy external torque (eq. 5-27).
//!
//! **Sign of the external torque.** Eq. 5-13 writes `I q̈ + … = τ + τ_ext`, which would make
//! the burr *drive* the link, while eq. 5-21..5-23 subtract it (`… = K'_M v − τ_ext`) and the
//! text has the burr resist the feed. fmc takes eq. 5-23's sign: `τ_ext = B(q) q̇ + η` is the
//! torque the burr exerts *against* the motion, so the link equation is
//! `I q̈ + F(q̇) + G(q) = τ − τ_ext`, and the burr does positive work `∫ τ_ext q̇ dt` on the
//! environment (the "burr work" of the energy balance).

use serde::Serialize;

use crate::error::{FmaError, non_negative, positive};

/// A point of the motion plan.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PlanPoint {
    /// Desired position, rad.
    pub q: f64,
    /// Desired velocity, rad/s.
    pub qd: f64,
    /// Desired acceleration, rad/s².
    pub qdd: f64,
}

/// A burr zone of eq. 5-26: viscous coefficient `b` for `lo < q < hi`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BurrZone {
    /// Lower position bound, rad.
    pub lo: f64,
    /// Upper position bound, rad.
    pub hi: f64,
    /// Viscous coefficient of the contact, N·m·s/rad.
    pub b: f64,
}

/// Where the sensor noise `η` of eq. 5-27 enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum NoiseEntry {
    /// As eq. 5-27 and 5-23 are written: `η` is part of `τ_ext`, so it acts on the plant and
    /// is what the sensor reports (the thesis's reading; the default).
    PlantAndSensor,
    /// Only the force sensor's reading is noisy (the reading the text's "the force sensor
    /// signal usually has some noise" suggests): the weighting rule sees `η`, the plant does
    /// not.
    SensorOnly,
    /// No noise.
    None,
}

/// The deburring task: plan, burr zones and disturbance noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DeburringTask {
    /// Plan duration `T`, s (eq. 5-25: 10 s).
    pub period: f64,
    /// Peak output velocity `ω_o^peak`, rad/s (eq. 5-25: `2π/T`).
    pub peak_velocity: f64,
    /// The burr zones (eq. 5-26).
    pub zones: [BurrZone; 2],
    /// Standard deviation of `η`, N·m (eq. 5-27: 2).
    pub noise_std: f64,
    /// Where `η` enters.
    pub noise: NoiseEntry,
}

impl DeburringTask {
    /// The thesis's task: `T = 10 s`, `ω_peak = 2π/T`, zones `1 < q < 2` (5 N·m·s/rad) and
    /// `3 < q < 4` (25 N·m·s/rad), `η = N(0, 2)` entering plant and sensor.
    pub fn thesis() -> DeburringTask {
        let period = 10.0;
        DeburringTask {
            period,
            peak_velocity: std::f64::consts::TAU / period,
            zones: [
                BurrZone {
                    lo: 1.0,
                    hi: 2.0,
                    b: 5.0,
                },
                BurrZone {
                    lo: 3.0,
                    hi: 4.0,
                    b: 25.0,
                },
            ],
            noise_std: 2.0,
            noise: NoiseEntry::PlantAndSensor,
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), FmaError> {
        positive("period", self.period)?;
        if !self.peak_velocity.is_finite() {
            return Err(FmaError::NotFinite {
                what: "peak_velocity",
            });
        }
        non_negative("noise_std", self.noise_std)?;
        for z in &self.zones {
            non_negative("zone b", z.b)?;
            if !(z.lo.is_finite() && z.hi.is_finite() && z.lo < z.hi) {
                return Err(FmaError::InvalidParameter {
                    name: "zone",
                    reason: "bounds must be finite with lo < hi",
                });
            }
        }
        Ok(())
    }

    /// The plan of eq. 5-24 at time `t` (velocity), with its integral (position, from
    /// `q = 0` at `t = 0`) and derivative. Before 0 and after `T` the plan is at rest at
    /// its end points; the final position is `0.75 ω_peak T` (= 3π/2 ≈ 4.712 rad).
    pub fn plan(&self, t: f64) -> PlanPoint {
        let tt = self.period;
        let w = self.peak_velocity;
        let ramp = tt / 4.0;
        let a = w / ramp;
        if t <= 0.0 {
            PlanPoint::default()
        } else if t <= ramp {
            PlanPoint {
                q: 0.5 * a * t * t,
                qd: a * t,
                qdd: a,
            }
        } else if t < 3.0 * ramp {
            PlanPoint {
                q: 0.5 * w * ramp + w * (t - ramp),
                qd: w,
                qdd: 0.0,
            }
        } else if t < tt {
            let r = tt - t;
            PlanPoint {
                q: 0.75 * w * tt - 0.5 * a * r * r,
                qd: a * r,
                qdd: -a,
            }
        } else {
            PlanPoint {
                q: 0.75 * w * tt,
                qd: 0.0,
                qdd: 0.0,
            }
        }
    }

    /// `B_friction(q)` of eq. 5-26, N·m·s/rad.
    pub fn burr_coefficient(&self, q: f64) -> f64 {
        self.zones
            .iter()
            .find(|z| z.lo < q && q < z.hi)
            .map_or(0.0, |z| z.b)
    }

    /// The noiseless burr torque `B(q) q̇`, N·m (opposing the motion).
    pub fn burr_torque(&self, q: f64, qd: f64) -> f64 {
        self.burr_coefficient(q) * qd
    }

    /// The noise `η` that acts on the plant for a drawn deviate `η`.
    pub fn plant_noise(&self, eta: f64) -> f64 {
        match self.noise {
            NoiseEntry::PlantAndSensor => eta,
            NoiseEntry::SensorOnly | NoiseEntry::None => 0.0,
        }
    }

    /// The noise in the sensor reading for a drawn deviate `η`.
    pub fn sensor_noise(&self, eta: f64) -> f64 {
        match self.noise {
            NoiseEntry::PlantAndSensor | NoiseEntry::SensorOnly => eta,
            NoiseEntry::None => 0.0,
        }
    }

    /// The time interval during which the *plan* is inside each burr zone: when a perfectly
    /// tracking link would meet the burrs (the thesis's figure shows 3.0–4.7 s and 6.0–8.1 s).
    pub fn planned_zone_times(&self) -> [(f64, f64); 2] {
        self.zones.map(|z| (self.time_at(z.lo), self.time_at(z.hi)))
    }

    /// The first time the plan reaches position `q` (bisection on the monotone plan).
    pub fn time_at(&self, q: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, self.period);
        if q <= 0.0 {
            return 0.0;
        }
        if q >= self.plan(self.period).q {
            return self.period;
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if self.plan(mid).q < q {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_is_continuous_and_consistent() {
        let t = DeburringTask::thesis();
        assert!((t.plan(10.0).q - 1.5 * std::f64::consts::PI).abs() < 1e-12);
        assert!((t.plan(5.0).qd - std::f64::consts::TAU / 10.0).abs() < 1e-12);
        // Position is the integral of velocity, velocity of acceleration.
        let h = 1e-6;
        for &s in &[0.7, 2.5 - 1e-3, 4.0, 7.6, 9.9] {
            let d = (t.plan(s + h).q - t.plan(s - h).q) / (2.0 * h);
            assert!((d - t.plan(s).qd).abs() < 1e-6, "t = {s}");
            let dd = (t.plan(s + h).qd - t.plan(s - h).qd) / (2.0 * h);
            assert!((dd - t.plan(s).qdd).abs() < 1e-5, "t = {s}");
        }
        for &s in &[2.5, 7.5, 10.0] {
            assert!((t.plan(s - 1e-9).q - t.plan(s + 1e-9).q).abs() < 1e-8);
        }
    }

    #[test]
    fn burr_zones_and_times() {
        let t = DeburringTask::thesis();
        assert_eq!(t.burr_coefficient(0.5), 0.0);
        assert_eq!(t.burr_coefficient(1.5), 5.0);
        assert_eq!(t.burr_coefficient(3.5), 25.0);
        assert_eq!(t.burr_coefficient(2.0), 0.0);
        let z = t.planned_zone_times();
        assert!(
            (z[0].0 - 2.84).abs() < 0.01 && (z[1].1 - 7.62).abs() < 0.01,
            "{z:?}"
        );
        assert!(t.validate().is_ok());
        let mut bad = t;
        bad.zones[0].hi = 0.5;
        assert!(bad.validate().is_err());
    }
}
