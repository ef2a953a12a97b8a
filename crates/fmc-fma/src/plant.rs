//! What the two actuator models share: the plant interface the simulation loop drives, the
//! prime-mover fault states, and the energy ledger.

use nalgebra::SVector;
use serde::Serialize;

use crate::error::FmaError;

/// The state of one prime mover.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MotorStatus {
    /// Working.
    Healthy,
    /// Seized or braked: its shaft no longer turns (the transmission loses a degree of
    /// freedom; a force-summing actuator jams).
    Locked,
    /// Open circuit (free-wheeling): no current, no torque, no back-EMF braking; the rotor
    /// turns freely against its inertia and mechanical damping.
    OpenCircuit,
    /// Shorted winding: the drive gives 0 V, the back-EMF drives a braking current.
    ShortCircuit,
}

/// A prime-mover failure injected into a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fault {
    /// Which prime mover (0-based).
    pub motor: usize,
    /// What happens to it.
    pub kind: MotorStatus,
    /// When, s.
    pub at: f64,
    /// How long until the controller knows and reconfigures, s.
    pub detection_delay: f64,
}

impl Fault {
    /// The detection delay of a parsed fault (`Fault`'s `FromStr`), s: 20 ms.
    pub const DETECTION_DELAY: f64 = 0.02;
}

/// Why a fault text (`Fault`'s `FromStr`) was refused; each message reads after the
/// name of the setting it came from (e.g. `--fault`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FaultParseError {
    /// Not three fields separated by `:`.
    #[error("expects MOTOR:KIND:TIME, e.g. 1:locked:5")]
    Shape,
    /// The prime mover is not a number counted from 1.
    #[error("motor `{0}`: expected a prime mover counted from 1")]
    Motor(String),
    /// The kind is not `locked`, `open` or `short`.
    #[error("kind `{0}` (expected locked, open or short)")]
    Kind(String),
    /// The time is not a finite number.
    #[error("time `{0}`: expected a finite time, s")]
    Time(String),
}

impl std::str::FromStr for Fault {
    type Err = FaultParseError;

    /// `MOTOR:KIND:TIME`: the prime mover counted from 1 (as every output counts them),
    /// `locked`, `open` or `short` ([`MotorStatus`]), the time in s; detected after
    /// [`Fault::DETECTION_DELAY`].
    ///
    /// ```
    /// use fmc_fma::plant::{Fault, MotorStatus};
    /// let f: Fault = "2:open:5.5".parse()?;
    /// assert_eq!((f.motor, f.kind, f.at), (1, MotorStatus::OpenCircuit, 5.5));
    /// assert!("0:open:1".parse::<Fault>().is_err());
    /// # Ok::<(), fmc_fma::plant::FaultParseError>(())
    /// ```
    fn from_str(s: &str) -> Result<Fault, FaultParseError> {
        let parts: Vec<&str> = s.split(':').collect();
        let [motor, kind, at] = parts[..] else {
            return Err(FaultParseError::Shape);
        };
        let motor = match motor.parse::<usize>() {
            Ok(m) if m >= 1 => m - 1,
            _ => return Err(FaultParseError::Motor(motor.to_string())),
        };
        let kind = match kind {
            "locked" => MotorStatus::Locked,
            "open" => MotorStatus::OpenCircuit,
            "short" => MotorStatus::ShortCircuit,
            k => return Err(FaultParseError::Kind(k.to_string())),
        };
        let at = match at.parse::<f64>() {
            Ok(t) if t.is_finite() => t,
            _ => return Err(FaultParseError::Time(at.to_string())),
        };
        Ok(Fault {
            motor,
            kind,
            at,
            detection_delay: Fault::DETECTION_DELAY,
        })
    }
}

/// The plant's measurable state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState<const N: usize> {
    /// Output position `q`, rad.
    pub q: f64,
    /// Output velocity `q̇`, rad/s.
    pub qd: f64,
    /// Prime-mover angles, rad.
    pub q_m: SVector<f64, N>,
    /// Prime-mover speeds, rad/s.
    pub qd_m: SVector<f64, N>,
}

/// The inputs held over one integration step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInputs<const N: usize> {
    /// Terminal voltages, V.
    pub voltages: SVector<f64, N>,
    /// Noise torque `η` acting on the plant (eq. 5-27), N·m.
    pub eta: f64,
    /// The diagonal of the weighting `W` the controller resolves with (eq. 5-30): the
    /// reduced model assumes the prime movers move as `G⁺_W q̇` (eq. 5-17).
    pub weights: SVector<f64, N>,
    /// The homogeneous (null-space) prime-mover velocity the controller commands
    /// (eq. 5-34), which the reduced model adds to `G⁺ q̇`.
    pub null_velocity: SVector<f64, N>,
}

impl<const N: usize> StepInputs<N> {
    /// Zero voltages and noise, unit weights, no null-space motion.
    pub fn idle() -> StepInputs<N> {
        StepInputs {
            voltages: SVector::<f64, N>::zeros(),
            eta: 0.0,
            weights: SVector::<f64, N>::repeat(1.0),
            null_velocity: SVector::<f64, N>::zeros(),
        }
    }
}

/// Energy flows over a run, J. Electrical energy in balances the rest:
/// `electrical_in = copper + motor_damping + motor_friction + conversion_defect +
/// joint_friction + burr + Δkinetic + Δpotential + constraint_loss` (see
/// [`EnergyLedger::residual`]). Serialized with the unit in every key (`copper_J`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EnergyLedger {
    /// `∫ Σ vᵢ iᵢ dt`: electrical energy drawn from the drives (net of regeneration).
    #[serde(rename = "electrical_in_J")]
    pub electrical_in: f64,
    /// `∫ Σ Rᵢ iᵢ² dt`: copper (Joule) losses.
    #[serde(rename = "copper_J")]
    pub copper: f64,
    /// `∫ Σ Bᵢ ωᵢ² dt`: mechanical viscous damping in the motors.
    #[serde(rename = "motor_damping_J")]
    pub motor_damping: f64,
    /// `∫ Σ F_Mᵢ(ωᵢ) ωᵢ dt`: motor friction (zero for the thesis's motors).
    #[serde(rename = "motor_friction_J")]
    pub motor_friction: f64,
    /// `∫ Σ (K_bᵢ − K_mᵢ) iᵢ ωᵢ dt`: the power the motor model loses (or makes) because its
    /// back-EMF and torque constants differ. Table 5-4 gives `K_b = 0.040 V·s/rad` but
    /// `K_m = 0.039 N·m/A` for the motion prime mover, which an ideal machine cannot have;
    /// this term keeps the books honest.
    #[serde(rename = "conversion_defect_J")]
    pub conversion_defect: f64,
    /// `∫ F(q̇) q̇ dt`: joint (transmission) friction at the output (eq. 5-29).
    #[serde(rename = "joint_friction_J")]
    pub joint_friction: f64,
    /// `∫ τ_ext q̇ dt`: work done against the burr (and the plant noise `η`).
    #[serde(rename = "burr_J")]
    pub burr: f64,
    /// Energy removed by ideal constraints: in the reduced model, minus the work its
    /// kinematic constraint `q̇_M = G⁺q̇ + q̇_N` does (the rotor energy that appears or
    /// vanishes when the weighting switches); in the coupled model, the kinetic energy lost
    /// when a prime mover locks.
    #[serde(rename = "constraint_loss_J")]
    pub constraint_loss: f64,
    /// Kinetic energy (rotors and link) at the start.
    #[serde(rename = "kinetic_start_J")]
    pub kinetic_start: f64,
    /// Kinetic energy at the end.
    #[serde(rename = "kinetic_end_J")]
    pub kinetic_end: f64,
    /// Potential energy at the start.
    #[serde(rename = "potential_start_J")]
    pub potential_start: f64,
    /// Potential energy at the end.
    #[serde(rename = "potential_end_J")]
    pub potential_end: f64,
}

impl EnergyLedger {
    /// Everything the electrical energy should account for.
    pub fn accounted(&self) -> f64 {
        self.copper
            + self.motor_damping
            + self.motor_friction
            + self.conversion_defect
            + self.joint_friction
            + self.burr
            + (self.kinetic_end - self.kinetic_start)
            + (self.potential_end - self.potential_start)
            + self.constraint_loss
    }

    /// `electrical_in − accounted()`, J: zero up to integration error for a closed balance.
    pub fn residual(&self) -> f64 {
        self.electrical_in - self.accounted()
    }

    /// The residual relative to the gross energy flow (the largest of the electrical
    /// energy in and the sum of the magnitudes of every term).
    pub fn relative_residual(&self) -> f64 {
        let gross = self.copper.abs()
            + self.motor_damping.abs()
            + self.motor_friction.abs()
            + self.conversion_defect.abs()
            + self.joint_friction.abs()
            + self.burr.abs()
            + (self.kinetic_end - self.kinetic_start).abs()
            + (self.potential_end - self.potential_start).abs()
            + self.constraint_loss.abs();
        let scale = self.electrical_in.abs().max(gross).max(f64::MIN_POSITIVE);
        self.residual() / scale
    }
}

/// Indices of the energy quadratures in a plant's state vector.
pub(crate) mod q {
    pub const IN: usize = 0;
    pub const COPPER: usize = 1;
    pub const DAMPING: usize = 2;
    pub const MOTOR_FRICTION: usize = 3;
    pub const DEFECT: usize = 4;
    pub const JOINT_FRICTION: usize = 5;
    pub const BURR: usize = 6;
    pub const CONSTRAINT: usize = 7;
    pub const COUNT: usize = 8;
}

/// An actuator model the simulation loop can drive: the reduced model of eq. 5-23 or the
/// coupled model with both prime-mover shafts as states.
pub trait ActuatorPlant<const N: usize> {
    /// The measurable state.
    fn state(&self) -> PlantState<N>;
    /// The armature currents at the current state for the given voltages, A.
    fn currents(&self, voltages: &SVector<f64, N>) -> SVector<f64, N>;
    /// Advances by `dt` with the inputs held (zero-order hold).
    fn step(&mut self, t: f64, dt: f64, inputs: &StepInputs<N>) -> Result<(), FmaError>;
    /// The output acceleration `q̈` at the current state for the inputs.
    fn output_acceleration(&mut self, t: f64, inputs: &StepInputs<N>) -> Result<f64, FmaError>;
    /// The energy flows so far.
    fn ledger(&self) -> EnergyLedger;
    /// Injects a prime-mover failure now.
    fn set_status(&mut self, motor: usize, status: MotorStatus) -> Result<(), FmaError>;
    /// The prime movers' states.
    fn statuses(&self) -> [MotorStatus; N];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_balanced_ledger_has_no_residual() {
        let l = EnergyLedger {
            electrical_in: 10.0,
            copper: 4.0,
            motor_damping: 1.0,
            joint_friction: 2.0,
            burr: 1.0,
            kinetic_end: 0.5,
            potential_start: 1.0,
            potential_end: 2.5,
            ..Default::default()
        };
        assert!(l.residual().abs() < 1e-12);
        let mut off = l;
        off.copper += 0.1;
        assert!((off.relative_residual() + 0.1 / 10.1).abs() < 1e-3);
    }

    #[test]
    fn faults_parse_counted_from_one() {
        let f: Fault = "1:locked:5".parse().unwrap();
        assert_eq!(
            f,
            Fault {
                motor: 0,
                kind: MotorStatus::Locked,
                at: 5.0,
                detection_delay: Fault::DETECTION_DELAY,
            }
        );
        assert_eq!(
            "2:short:0.5".parse::<Fault>().unwrap().kind,
            MotorStatus::ShortCircuit
        );
        assert_eq!("1:locked".parse::<Fault>(), Err(FaultParseError::Shape));
        assert_eq!(
            "0:open:1".parse::<Fault>(),
            Err(FaultParseError::Motor("0".into()))
        );
        assert_eq!(
            "1:stuck:1".parse::<Fault>(),
            Err(FaultParseError::Kind("stuck".into()))
        );
        assert_eq!(
            "1:open:inf".parse::<Fault>(),
            Err(FaultParseError::Time("inf".into()))
        );
        assert_eq!(
            FaultParseError::Kind("stuck".into()).to_string(),
            "kind `stuck` (expected locked, open or short)"
        );
    }

    #[test]
    fn the_ledger_serializes_with_units() {
        let l = EnergyLedger {
            copper: 2.5,
            ..Default::default()
        };
        let v = serde_json::to_value(l).unwrap();
        assert_eq!(v["copper_J"], 2.5);
        assert_eq!(v.as_object().map(|o| o.len()), Some(12));
        assert!(v.as_object().unwrap().keys().all(|k| k.ends_with("_J")));
    }
}
