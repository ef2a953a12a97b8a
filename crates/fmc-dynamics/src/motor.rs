//! The armature-controlled DC motor (thesis eq. 5-14, after Lewis, Abdallah and Dawson
//! 1993), with an optional gear reduction.
//!
//! Electrical: `L di/dt = v − R i − K_b ω`; mechanical (at the motor shaft):
//! `J ω̇ + B ω + F(ω) + τ_load / n = K_m i`, where `n` is the gear ratio (motor turns per
//! output turn) and `τ_load` the torque at the gear output. With the inductance neglected
//! (as the thesis does), `i = (v − K_b ω)/R` and the shaft equation becomes
//! `J ω̇ + (B + K_b K_m / R) ω + F(ω) + τ_load / n = (K_m / R) v`: the thesis's
//! `B_M = B + K_b K_m / R_a`. Eq. 5-14 writes the input term as `K_M v` with `K_M` the torque
//! constants; dimensionally that is `(K_m / R_a) v`, which is what this model uses.

use crate::error::DynamicsError;
use crate::friction::Friction;

/// Parameters of an armature-controlled DC motor and its gear, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcMotor {
    /// Rotor inertia `J`, kg·m² (at the motor shaft).
    pub rotor_inertia: f64,
    /// Viscous damping `B`, N·m·s/rad (at the motor shaft).
    pub damping: f64,
    /// Torque constant `K_m`, N·m/A.
    pub torque_constant: f64,
    /// Back-EMF constant `K_b`, V·s/rad.
    pub back_emf_constant: f64,
    /// Armature resistance `R_a`, Ω.
    pub resistance: f64,
    /// Armature inductance `L`, H; `0` neglects it (the thesis's choice).
    pub inductance: f64,
    /// Gear ratio `n` (motor shaft turns per output turn, `≥ 1` for a reduction).
    pub gear_ratio: f64,
    /// Friction at the motor shaft.
    pub friction: Friction,
}

/// The state of a motor: shaft angle and speed at the motor (before the gear), current.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorState {
    /// Motor shaft angle, rad.
    pub angle: f64,
    /// Motor shaft speed, rad/s.
    pub speed: f64,
    /// Armature current, A (used only when the inductance is non-zero).
    pub current: f64,
}

impl DcMotor {
    /// Checks the parameters: inertia, resistance, torque and back-EMF constants and gear
    /// ratio positive, damping and inductance non-negative, all finite.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let pos = [
            ("rotor_inertia", self.rotor_inertia),
            ("torque_constant", self.torque_constant),
            ("back_emf_constant", self.back_emf_constant),
            ("resistance", self.resistance),
            ("gear_ratio", self.gear_ratio),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(DynamicsError::InvalidParameter {
                    name,
                    reason: "must be finite and positive",
                });
            }
        }
        for (name, v) in [("damping", self.damping), ("inductance", self.inductance)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DynamicsError::InvalidParameter {
                    name,
                    reason: "must be finite and non-negative",
                });
            }
        }
        Ok(())
    }

    /// The effective viscous damping with the back-EMF term, `B + K_b K_m / R_a`
    /// (N·m·s/rad, the diagonal of eq. 5-14's `B_M`).
    pub fn effective_damping(&self) -> f64 {
        self.damping + self.back_emf_constant * self.torque_constant / self.resistance
    }

    /// Voltage-to-torque gain `K_m / R_a` at stall, N·m/V (eq. 5-14's `K_M`).
    pub fn voltage_gain(&self) -> f64 {
        self.torque_constant / self.resistance
    }

    /// The quasi-static current (inductance neglected) at voltage `v` and shaft speed
    /// `ω`, A.
    pub fn current(&self, voltage: f64, speed: f64) -> f64 {
        (voltage - self.back_emf_constant * speed) / self.resistance
    }

    /// The electromagnetic torque at the motor shaft for a current, N·m.
    pub fn torque_from_current(&self, current: f64) -> f64 {
        self.torque_constant * current
    }

    /// Motor inertia reflected to the gear output, `n² J` (kg·m²).
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.rotor_inertia
    }

    /// Effective damping reflected to the gear output, `n² (B + K_b K_m / R_a)`
    /// (N·m·s/rad).
    pub fn reflected_damping(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.effective_damping()
    }

    /// The derivative of the state for an applied voltage (V) and a load torque at the
    /// gear output (N·m, opposing the motor): `(ω, ω̇, di/dt)`. With zero inductance the
    /// current is quasi-static and its derivative is reported as 0.
    pub fn derivative(&self, s: &MotorState, voltage: f64, load_torque: f64) -> MotorState {
        let i = if self.inductance > 0.0 {
            s.current
        } else {
            self.current(voltage, s.speed)
        };
        let di = if self.inductance > 0.0 {
            (voltage - self.resistance * i - self.back_emf_constant * s.speed) / self.inductance
        } else {
            0.0
        };
        let shaft = self.torque_from_current(i)
            - self.damping * s.speed
            - self.friction.torque(s.speed)
            - load_torque / self.gear_ratio;
        MotorState {
            angle: s.speed,
            speed: shaft / self.rotor_inertia,
            current: di,
        }
    }

    /// The electrical power drawn at voltage `v` and current `i`, W.
    pub fn electrical_power(voltage: f64, current: f64) -> f64 {
        voltage * current
    }

    /// The copper (Joule) loss `R i²`, W.
    pub fn copper_loss(&self, current: f64) -> f64 {
        self.resistance * current * current
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn motor() -> DcMotor {
        DcMotor {
            rotor_inertia: 1e-5,
            damping: 1e-6,
            torque_constant: 0.05,
            back_emf_constant: 0.05,
            resistance: 2.0,
            inductance: 0.0,
            gear_ratio: 100.0,
            friction: Friction::none(),
        }
    }

    #[test]
    fn no_load_speed_and_stall_torque() {
        let m = motor();
        // At steady state without load: K_m (v − K_b ω)/R = B ω.
        let v = 12.0;
        let w = m.voltage_gain() * v / m.effective_damping();
        let d = m.derivative(
            &MotorState {
                angle: 0.0,
                speed: w,
                current: 0.0,
            },
            v,
            0.0,
        );
        assert!(d.speed.abs() < 1e-6);
        // Stall: all of K_m v / R goes into the load (through the gear).
        let stall = m.voltage_gain() * v * m.gear_ratio;
        let d = m.derivative(&MotorState::default(), v, stall);
        assert!(d.speed.abs() < 1e-9);
    }

    #[test]
    fn power_balance_at_any_state() {
        // v i = R i² + K_b ω i (electrical), and K_m i ω = J ω ω̇ + B ω² + load ω / n.
        let m = motor();
        let s = MotorState {
            angle: 0.0,
            speed: 30.0,
            current: 0.0,
        };
        let (v, load) = (10.0, 2.0);
        let i = m.current(v, s.speed);
        let d = m.derivative(&s, v, load);
        let electrical = DcMotor::electrical_power(v, i);
        let mech = m.rotor_inertia * s.speed * d.speed
            + m.damping * s.speed * s.speed
            + load / m.gear_ratio * s.speed;
        assert!((electrical - m.copper_loss(i) - mech).abs() < 1e-9);
        assert!((m.effective_damping() - (1e-6 + 0.05 * 0.05 / 2.0)).abs() < 1e-15);
    }

    #[test]
    fn inductance_gives_a_current_state() {
        let mut m = motor();
        m.inductance = 1e-3;
        let d = m.derivative(&MotorState::default(), 5.0, 0.0);
        assert!((d.current - 5.0 / 1e-3).abs() < 1e-9);
        assert!(m.validate().is_ok());
        m.resistance = 0.0;
        assert!(m.validate().is_err());
    }
}
