//! Power, energy and kinetic-energy partition (table 5-5, mixed criteria; section 5.4.5
//! suggests "minimizing the power input (voltage × current)").

use nalgebra::SVector;

use crate::criterion::{Criterion, Domain};
use crate::error::{CriteriaError, all_finite, finite};

/// The electrical and viscous parameters of one armature-controlled DC prime mover, as the
/// power criterion needs them (SI; the motor model of eq. 5-14 with the inductance
/// neglected).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorElectrical {
    /// Armature resistance `R_a`, Ω.
    pub resistance: f64,
    /// Torque constant `K_m`, N·m/A.
    pub torque_constant: f64,
    /// Back-EMF constant `K_b`, V·s/rad.
    pub back_emf_constant: f64,
    /// Mechanical viscous damping `B` at the shaft, N·m·s/rad (without the back-EMF term).
    pub damping: f64,
}

impl MotorElectrical {
    fn check(&self) -> Result<(), CriteriaError> {
        for (name, v) in [
            ("resistance", self.resistance),
            ("torque_constant", self.torque_constant),
            ("back_emf_constant", self.back_emf_constant),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CriteriaError::InvalidParameter {
                    name,
                    reason: "must be finite and positive",
                });
            }
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(CriteriaError::InvalidParameter {
                name: "damping",
                reason: "must be finite and non-negative",
            });
        }
        Ok(())
    }

    /// The steady current for a load torque `τ` at the shaft and speed `ω`:
    /// `i = (τ + B ω) / K_m`.
    pub fn current(&self, torque: f64, speed: f64) -> f64 {
        (torque + self.damping * speed) / self.torque_constant
    }

    /// The voltage that sustains current `i` at speed `ω`: `v = R i + K_b ω`.
    pub fn voltage(&self, current: f64, speed: f64) -> f64 {
        self.resistance * current + self.back_emf_constant * speed
    }
}

/// The electrical power drawn by `N` prime movers, `P = Σ vᵢ iᵢ` (voltage × current), at
/// given shaft load torques `τᵢ`, as a function of the prime-mover speeds `ω` (steady
/// state: `iᵢ = (τᵢ + Bᵢωᵢ)/K_mᵢ`, `vᵢ = Rᵢiᵢ + K_bᵢωᵢ`). In a velocity-summing actuator
/// the load torques are fixed by the output torque (`τ_M = Gᵀτ`) and the speeds are free in
/// the null space of `G`, so this is the criterion to minimise for "minimum power input".
///
/// Gradient: `∂P/∂ωᵢ = (RᵢBᵢ/K_mᵢ + K_bᵢ) iᵢ + vᵢ Bᵢ/K_mᵢ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElectricalPower<const N: usize> {
    motors: [MotorElectrical; N],
    torques: SVector<f64, N>,
}

impl<const N: usize> ElectricalPower<N> {
    /// The criterion for the given motors and shaft load torques.
    pub fn new(
        motors: [MotorElectrical; N],
        torques: SVector<f64, N>,
    ) -> Result<Self, CriteriaError> {
        for m in &motors {
            m.check()?;
        }
        all_finite("torques", torques.iter())?;
        Ok(ElectricalPower { motors, torques })
    }

    /// Changes the shaft load torques (each control cycle).
    pub fn set_torques(&mut self, torques: SVector<f64, N>) -> Result<(), CriteriaError> {
        all_finite("torques", torques.iter())?;
        self.torques = torques;
        Ok(())
    }

    /// The copper loss `Σ Rᵢ iᵢ²` at speeds `ω`, W.
    pub fn copper_loss(&self, speeds: &SVector<f64, N>) -> f64 {
        (0..N)
            .map(|k| {
                let m = &self.motors[k];
                let i = m.current(self.torques[k], speeds[k]);
                m.resistance * i * i
            })
            .sum()
    }
}

impl<const N: usize> Criterion<N> for ElectricalPower<N> {
    fn name(&self) -> &'static str {
        "electrical-power"
    }
    fn domain(&self) -> Domain {
        Domain::Mixed
    }
    fn value(&self, speeds: &SVector<f64, N>) -> f64 {
        (0..N)
            .map(|k| {
                let m = &self.motors[k];
                let i = m.current(self.torques[k], speeds[k]);
                m.voltage(i, speeds[k]) * i
            })
            .sum()
    }
    fn gradient(&self, speeds: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|k, _| {
            let m = &self.motors[k];
            let w = speeds[k];
            let i = m.current(self.torques[k], w);
            let v = m.voltage(i, w);
            let di = m.damping / m.torque_constant;
            let dv = m.resistance * di + m.back_emf_constant;
            dv * i + v * di
        })
    }
}

/// The rotor kinetic energy `½ Σ Jᵢ ωᵢ²` of `N` prime movers (gradient `Jᵢ ωᵢ`): the
/// weighted norm of eq. 5-16 with `W` the rotor inertia matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KineticEnergy<const N: usize> {
    inertia: SVector<f64, N>,
}

impl<const N: usize> KineticEnergy<N> {
    /// The criterion for positive rotor inertias (kg·m²).
    pub fn new(inertia: SVector<f64, N>) -> Result<Self, CriteriaError> {
        all_finite("inertia", inertia.iter())?;
        if inertia.iter().any(|j| *j <= 0.0) {
            return Err(CriteriaError::InvalidParameter {
                name: "inertia",
                reason: "must be positive",
            });
        }
        Ok(KineticEnergy { inertia })
    }

    /// The kinetic energy of each rotor, J.
    pub fn parts(&self, speeds: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| 0.5 * self.inertia[i] * speeds[i] * speeds[i])
    }
}

impl<const N: usize> Criterion<N> for KineticEnergy<N> {
    fn name(&self) -> &'static str {
        "kinetic-energy"
    }
    fn domain(&self) -> Domain {
        Domain::Mixed
    }
    fn value(&self, speeds: &SVector<f64, N>) -> f64 {
        self.parts(speeds).sum()
    }
    fn gradient(&self, speeds: &SVector<f64, N>) -> SVector<f64, N> {
        self.inertia.component_mul(speeds)
    }
}

/// The partition value of kinetic energies (PVKE, section 5.4.4, table 6-2): the share
/// `pᵢ = Tᵢ / Σ Tⱼ` of the total rotor kinetic energy held by each prime mover, with
/// `Tᵢ = ½ Jᵢ ωᵢ²`. `None` when every rotor is at rest (the partition is undefined).
pub fn pvke<const N: usize>(
    inertia: &SVector<f64, N>,
    speeds: &SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    let t = SVector::<f64, N>::from_fn(|i, _| 0.5 * inertia[i] * speeds[i] * speeds[i]);
    let s = t.sum();
    if !(s.is_finite() && s > 0.0) {
        return None;
    }
    Some(t / s)
}

/// The gradient of the partition share `p_index` with respect to the speeds:
/// `∂pᵢ/∂ωⱼ = (δᵢⱼ Jᵢωᵢ S − Tᵢ Jⱼωⱼ) / S²`, `S = Σ T`. `None` at rest.
pub fn pvke_gradient<const N: usize>(
    inertia: &SVector<f64, N>,
    speeds: &SVector<f64, N>,
    index: usize,
) -> Option<SVector<f64, N>> {
    if index >= N {
        return None;
    }
    let t = SVector::<f64, N>::from_fn(|i, _| 0.5 * inertia[i] * speeds[i] * speeds[i]);
    let s = t.sum();
    if !(s.is_finite() && s > 0.0) {
        return None;
    }
    Some(SVector::<f64, N>::from_fn(|j, _| {
        let dj = inertia[j] * speeds[j];
        let own = if j == index { dj * s } else { 0.0 };
        (own - t[index] * dj) / (s * s)
    }))
}

/// A criterion that holds the kinetic-energy partition at a target:
/// `h(ω) = ½ (p_index(ω) − p*)²`, zero (with zero gradient) at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartitionTarget<const N: usize> {
    inertia: SVector<f64, N>,
    index: usize,
    target: f64,
}

impl<const N: usize> PartitionTarget<N> {
    /// The criterion for rotor inertias, the prime mover whose share is controlled, and the
    /// target share in `[0, 1]`.
    pub fn new(inertia: SVector<f64, N>, index: usize, target: f64) -> Result<Self, CriteriaError> {
        KineticEnergy::new(inertia)?;
        finite("target", target)?;
        if index >= N || !(0.0..=1.0).contains(&target) {
            return Err(CriteriaError::InvalidParameter {
                name: "target",
                reason: "the index must name a prime mover and the target lie in [0, 1]",
            });
        }
        Ok(PartitionTarget {
            inertia,
            index,
            target,
        })
    }
}

impl<const N: usize> Criterion<N> for PartitionTarget<N> {
    fn name(&self) -> &'static str {
        "kinetic-energy-partition"
    }
    fn domain(&self) -> Domain {
        Domain::Mixed
    }
    fn value(&self, speeds: &SVector<f64, N>) -> f64 {
        match pvke(&self.inertia, speeds) {
            Some(p) => 0.5 * (p[self.index] - self.target).powi(2),
            None => 0.0,
        }
    }
    fn gradient(&self, speeds: &SVector<f64, N>) -> SVector<f64, N> {
        match (
            pvke(&self.inertia, speeds),
            pvke_gradient(&self.inertia, speeds, self.index),
        ) {
            (Some(p), Some(g)) => g * (p[self.index] - self.target),
            _ => SVector::<f64, N>::zeros(),
        }
    }
}

/// Accumulates energy from a sampled power signal by the trapezoidal rule, keeping the
/// energy drawn (positive power) and returned (negative power) apart.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyMeter {
    last: Option<(f64, f64)>,
    drawn: f64,
    returned: f64,
}

impl EnergyMeter {
    /// An empty meter.
    pub fn new() -> EnergyMeter {
        EnergyMeter::default()
    }

    /// Adds the sample `(t, p)`; times must increase.
    pub fn push(&mut self, t: f64, power: f64) -> Result<(), CriteriaError> {
        finite("time", t)?;
        finite("power", power)?;
        if let Some((t0, p0)) = self.last {
            if t <= t0 {
                return Err(CriteriaError::InvalidParameter {
                    name: "time",
                    reason: "samples must be in increasing time",
                });
            }
            let e = 0.5 * (p0 + power) * (t - t0);
            if e >= 0.0 {
                self.drawn += e;
            } else {
                self.returned -= e;
            }
        }
        self.last = Some((t, power));
        Ok(())
    }

    /// Net energy `∫ p dt`, J.
    pub fn net(&self) -> f64 {
        self.drawn - self.returned
    }

    /// Energy of the intervals with positive mean power, J.
    pub fn drawn(&self) -> f64 {
        self.drawn
    }

    /// Energy of the intervals with negative mean power (returned, e.g. regenerated), J.
    pub fn returned(&self) -> f64 {
        self.returned
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criterion::finite_difference_gradient;
    use nalgebra::Vector2;
    use proptest::prelude::*;

    fn motors() -> [MotorElectrical; 2] {
        [
            MotorElectrical {
                resistance: 2.23,
                torque_constant: 0.039,
                back_emf_constant: 0.04,
                damping: 2.2e-6,
            },
            MotorElectrical {
                resistance: 2.23,
                torque_constant: 0.36,
                back_emf_constant: 0.36,
                damping: 3.0e-4,
            },
        ]
    }

    proptest! {
        #[test]
        fn power_gradient_matches_finite_differences(
            t1 in -0.5..0.5f64, t2 in -5.0..5.0f64, w in prop::array::uniform2(-100.0..100.0f64),
        ) {
            let p = ElectricalPower::new(motors(), Vector2::new(t1, t2)).unwrap();
            let w = Vector2::from(w);
            let fd = finite_difference_gradient(&p, &w, 1e-4);
            prop_assert!((fd - p.gradient(&w)).amax() < 1e-6 * (1.0 + p.gradient(&w).amax()));
        }

        #[test]
        fn partition_shares_sum_to_one_and_gradient_is_exact(
            w in prop::array::uniform2(0.5..80.0f64), target in 0.0..1.0f64,
        ) {
            let j = Vector2::new(5.4e-6, 8.9e-5);
            let w = Vector2::from(w);
            let p = pvke(&j, &w).unwrap();
            prop_assert!((p.sum() - 1.0).abs() < 1e-12);
            let h = PartitionTarget::new(j, 0, target).unwrap();
            let fd = finite_difference_gradient(&h, &w, 1e-6);
            prop_assert!((fd - h.gradient(&w)).amax() < 1e-6);
            let g = pvke_gradient(&j, &w, 0).unwrap();
            // Scaling every speed leaves the partition unchanged: ∇p · ω = 0.
            prop_assert!(g.dot(&w).abs() < 1e-9);
        }
    }

    #[test]
    fn power_is_copper_loss_plus_mechanical_power() {
        // v i = R i² + K_b ω i; with K_b = K_m the second term is (τ + B ω) ω.
        let m = [MotorElectrical {
            resistance: 2.0,
            torque_constant: 0.1,
            back_emf_constant: 0.1,
            damping: 0.01,
        }];
        let p = ElectricalPower::new(m, nalgebra::Vector1::new(0.3)).unwrap();
        let w = nalgebra::Vector1::new(20.0);
        let mech = (0.3 + 0.01 * 20.0) * 20.0;
        assert!((p.value(&w) - p.copper_loss(&w) - mech).abs() < 1e-12);
        assert!(ElectricalPower::new(m, nalgebra::Vector1::new(f64::NAN)).is_err());
    }

    #[test]
    fn kinetic_energy_and_rest() {
        let j = Vector2::new(1.0, 3.0);
        let k = KineticEnergy::new(j).unwrap();
        assert!((k.value(&Vector2::new(2.0, 1.0)) - 3.5).abs() < 1e-12);
        assert!(pvke(&j, &Vector2::zeros()).is_none());
        let h = PartitionTarget::new(j, 1, 0.2).unwrap();
        assert_eq!(h.value(&Vector2::zeros()), 0.0);
        assert!(PartitionTarget::new(j, 2, 0.2).is_err());
        assert!(KineticEnergy::new(Vector2::new(1.0, 0.0)).is_err());
    }

    #[test]
    fn meter_integrates_and_splits_signs() {
        let mut m = EnergyMeter::new();
        m.push(0.0, 2.0).unwrap();
        m.push(1.0, 2.0).unwrap();
        m.push(2.0, -4.0).unwrap(); // mean -1 over [1, 2]
        assert!((m.drawn() - 2.0).abs() < 1e-12);
        assert!((m.returned() - 1.0).abs() < 1e-12);
        assert!((m.net() - 1.0).abs() < 1e-12);
        assert!(m.push(1.5, 0.0).is_err());
    }
}
