//! The thesis's reduced dual-actuator model (eq. 5-13..5-23): the internal motion is
//! eliminated by assuming the prime movers move as the weighted pseudo-inverse prescribes,
//! `q̇_M = G⁺ q̇` (eq. 5-17, `G⁺ = W⁻¹Gᵀ(GW⁻¹Gᵀ)⁻¹`, eq. 5-18), plus — when the controller
//! commands one — a homogeneous term `q̇_N` in the null space of `G` (eq. 5-34).
//!
//! Projecting the motor equations (5-14) on the allowed motions with `G⁺ᵀ` (a left inverse
//! of `Gᵀ`, so `τ` drops out as in eq. 5-21) and adding the link (5-13, with the burr
//! opposing the motion as eq. 5-23 has it) gives eq. 5-23:
//!
//! `I' q̈ + V' + F' + G(q) = K'_M v − τ_ext`, with
//! `I' = I + G⁺ᵀ I_M G⁺`, `V' = G⁺ᵀ B_M (G⁺ q̇ + q̇_N)`, `F' = F(q̇) + G⁺ᵀ F_M`,
//! `K'_M = G⁺ᵀ K_M` (here `K_M = diag(K_m/R_a)`, see `fmc_dynamics::motor`).
//!
//! The constraint is ideal but not passive when it changes: when `W` switches (eq. 5-31)
//! the prime-mover speeds jump and their kinetic energy appears from nowhere; the ledger
//! books it as `constraint_loss` (negative when energy is created).

use fmc_dynamics::{DynamicsError, Friction, OdeSystem, Rk4};
use fmc_math::linalg::weighted_right_pinv;
use nalgebra::{SMatrix, SVector};

use crate::actuator::MultiInput;
use crate::error::FmaError;
use crate::params::Link;
use crate::plant::{ActuatorPlant, EnergyLedger, MotorStatus, PlantState, StepInputs, q as quad};
use crate::task::DeburringTask;

struct Dynamics<const N: usize> {
    act: MultiInput<N, N>,
    link: Link,
    friction: Friction,
    task: DeburringTask,
    gp: SVector<f64, N>,
    inputs: StepInputs<N>,
}

impl<const N: usize> Dynamics<N> {
    /// `(q̈, quadrature rates)` at `(q, q̇)`.
    fn accel(&self, q: f64, qd: f64) -> (f64, [f64; quad::COUNT]) {
        let un = &self.inputs.null_velocity;
        let v = &self.inputs.voltages;
        let mut inertia = self.link.inertia();
        let mut drive = 0.0;
        let mut pq = [0.0; quad::COUNT];
        let mut shaft = [0.0; N];
        let mut w = [0.0; N];
        for k in 0..N {
            let m = &self.act.movers()[k].motor;
            w[k] = self.gp[k] * qd + un[k];
            let i = (v[k] - m.back_emf_constant * w[k]) / m.resistance;
            let fm = m.friction.torque(w[k]);
            shaft[k] = m.torque_constant * i - m.damping * w[k] - fm;
            inertia += m.rotor_inertia * self.gp[k] * self.gp[k];
            drive += self.gp[k] * shaft[k];
            pq[quad::IN] += v[k] * i;
            pq[quad::COPPER] += m.resistance * i * i;
            pq[quad::DAMPING] += m.damping * w[k] * w[k];
            pq[quad::MOTOR_FRICTION] += fm * w[k];
            pq[quad::DEFECT] += (m.back_emf_constant - m.torque_constant) * i * w[k];
        }
        let fj = self.friction.torque(qd);
        let tau_ext = self.task.burr_torque(q, qd) + self.inputs.eta;
        pq[quad::JOINT_FRICTION] = fj * qd;
        pq[quad::BURR] = tau_ext * qd;
        let qdd = (drive - fj - self.link.gravity_torque(q) - tau_ext) / inertia;
        // Work of the constraint on the rotors' homogeneous motion, taken out of the
        // mechanical system: −q̇_Nᵀ (τ_shaft − J q̈_M), with q̈_M = G⁺ q̈.
        let mut constraint_in = 0.0;
        for k in 0..N {
            let j = self.act.movers()[k].motor.rotor_inertia;
            constraint_in += un[k] * (shaft[k] - j * self.gp[k] * qdd);
        }
        pq[quad::CONSTRAINT] = -constraint_in;
        (qdd, pq)
    }
}

struct System<'a, const N: usize>(&'a Dynamics<N>);

impl<const N: usize> OdeSystem for System<'_, N> {
    fn dim(&self) -> usize {
        2 + N + quad::COUNT
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), DynamicsError> {
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::NotFinite {
                what: "state",
                index,
            });
        }
        let (qdd, pq) = self.0.accel(x[0], x[1]);
        dxdt[0] = x[1];
        dxdt[1] = qdd;
        for k in 0..N {
            dxdt[2 + k] = self.0.gp[k] * x[1] + self.0.inputs.null_velocity[k];
        }
        dxdt[2 + N..].copy_from_slice(&pq);
        Ok(())
    }
}

/// The reduced (eq. 5-23) model of a velocity-summing actuator driving the output link.
pub struct ReducedPlant<const N: usize> {
    dynamics: Dynamics<N>,
    x: Vec<f64>,
    rk: Rk4,
    started: bool,
    ledger_start: (f64, f64),
    jumps: f64,
}

impl<const N: usize> ReducedPlant<N> {
    /// The plant at rest at output position `q0`.
    pub fn new(
        act: MultiInput<N, N>,
        link: Link,
        friction: Friction,
        task: DeburringTask,
        q0: f64,
    ) -> Result<Self, FmaError> {
        link.validate()?;
        task.validate()?;
        let gp = weighted_right_pinv(&act.g_row(), &SMatrix::<f64, N, N>::identity())?;
        let mut x = vec![0.0; 2 + N + quad::COUNT];
        x[0] = q0;
        for k in 0..N {
            x[2 + k] = gp[k] * q0;
        }
        let dynamics = Dynamics {
            act,
            link,
            friction,
            task,
            gp: gp.column(0).into_owned(),
            inputs: StepInputs::idle(),
        };
        let pe = dynamics.link.potential_energy(q0);
        Ok(ReducedPlant {
            dynamics,
            rk: Rk4::new(2 + N + quad::COUNT),
            x,
            started: false,
            ledger_start: (0.0, pe),
            jumps: 0.0,
        })
    }

    fn motor_speeds(&self) -> SVector<f64, N> {
        self.dynamics.gp * self.x[1] + self.dynamics.inputs.null_velocity
    }

    /// Kinetic energy of link and rotors, J.
    pub fn kinetic_energy(&self) -> f64 {
        let w = self.motor_speeds();
        let rot: f64 = (0..N)
            .map(|k| 0.5 * self.dynamics.act.movers()[k].motor.rotor_inertia * w[k] * w[k])
            .sum();
        0.5 * self.dynamics.link.inertia() * self.x[1] * self.x[1] + rot
    }

    /// The effective inertia `I'` of eq. 5-23 under the current weighting, kg·m².
    pub fn effective_inertia(&self) -> f64 {
        self.dynamics.link.inertia()
            + (0..N)
                .map(|k| {
                    self.dynamics.act.movers()[k].motor.rotor_inertia * self.dynamics.gp[k].powi(2)
                })
                .sum::<f64>()
    }

    fn apply_inputs(&mut self, inputs: &StepInputs<N>) -> Result<(), FmaError> {
        let w = SMatrix::<f64, N, N>::from_diagonal(&inputs.weights);
        let gp = weighted_right_pinv(&self.dynamics.act.g_row(), &w)?
            .column(0)
            .into_owned();
        let before = self.kinetic_energy();
        let changed =
            gp != self.dynamics.gp || inputs.null_velocity != self.dynamics.inputs.null_velocity;
        self.dynamics.gp = gp;
        self.dynamics.inputs = *inputs;
        if changed {
            let after = self.kinetic_energy();
            if self.started {
                // The constraint changed the rotor speeds instantly: energy created is a
                // negative loss.
                self.jumps -= after - before;
            } else {
                self.ledger_start.0 = after;
            }
        }
        Ok(())
    }
}

impl<const N: usize> ActuatorPlant<N> for ReducedPlant<N> {
    fn state(&self) -> PlantState<N> {
        PlantState {
            q: self.x[0],
            qd: self.x[1],
            q_m: SVector::<f64, N>::from_column_slice(&self.x[2..2 + N]),
            qd_m: self.motor_speeds(),
        }
    }

    fn currents(&self, voltages: &SVector<f64, N>) -> SVector<f64, N> {
        let w = self.motor_speeds();
        SVector::<f64, N>::from_fn(|k, _| {
            let m = &self.dynamics.act.movers()[k].motor;
            (voltages[k] - m.back_emf_constant * w[k]) / m.resistance
        })
    }

    fn step(&mut self, t: f64, dt: f64, inputs: &StepInputs<N>) -> Result<(), FmaError> {
        if !inputs
            .voltages
            .iter()
            .chain(inputs.null_velocity.iter())
            .all(|v| v.is_finite())
            || !inputs.eta.is_finite()
        {
            return Err(FmaError::NotFinite {
                what: "plant inputs",
            });
        }
        self.apply_inputs(inputs)?;
        self.started = true;
        let mut x = std::mem::take(&mut self.x);
        let r = self.rk.step(&mut System(&self.dynamics), t, &mut x, dt);
        self.x = x;
        match r {
            Ok(()) => Ok(()),
            Err(DynamicsError::NotFinite { .. }) => Err(FmaError::Diverged { t }),
            Err(e) => Err(e.into()),
        }
    }

    fn output_acceleration(&mut self, _t: f64, inputs: &StepInputs<N>) -> Result<f64, FmaError> {
        let saved = (self.dynamics.gp, self.dynamics.inputs);
        let w = SMatrix::<f64, N, N>::from_diagonal(&inputs.weights);
        self.dynamics.gp = weighted_right_pinv(&self.dynamics.act.g_row(), &w)?
            .column(0)
            .into_owned();
        self.dynamics.inputs = *inputs;
        let (qdd, _) = self.dynamics.accel(self.x[0], self.x[1]);
        (self.dynamics.gp, self.dynamics.inputs) = saved;
        Ok(qdd)
    }

    fn ledger(&self) -> EnergyLedger {
        let qv = &self.x[2 + N..];
        EnergyLedger {
            electrical_in: qv[quad::IN],
            copper: qv[quad::COPPER],
            motor_damping: qv[quad::DAMPING],
            motor_friction: qv[quad::MOTOR_FRICTION],
            conversion_defect: qv[quad::DEFECT],
            joint_friction: qv[quad::JOINT_FRICTION],
            burr: qv[quad::BURR],
            constraint_loss: qv[quad::CONSTRAINT] + self.jumps,
            kinetic_start: self.ledger_start.0,
            kinetic_end: self.kinetic_energy(),
            potential_start: self.ledger_start.1,
            potential_end: self.dynamics.link.potential_energy(self.x[0]),
        }
    }

    fn set_status(&mut self, _motor: usize, status: MotorStatus) -> Result<(), FmaError> {
        if status == MotorStatus::Healthy {
            Ok(())
        } else {
            Err(FmaError::Unsupported(
                "faults in the reduced model (it assumes every prime mover follows G⁺; use the coupled model)",
            ))
        }
    }

    fn statuses(&self) -> [MotorStatus; N] {
        [MotorStatus::Healthy; N]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear::StarCompound;
    use crate::params::PrimeMover;

    #[test]
    fn eq_5_23_effective_inertia_and_switching_jumps_are_booked() {
        let g = StarCompound::thesis().closed_form();
        let act =
            MultiInput::velocity_summing([PrimeMover::motion(), PrimeMover::force()], [g.g1, g.g2])
                .unwrap();
        let mut p = ReducedPlant::new(
            act,
            Link::as_built(),
            Friction::thesis_eq_5_29(),
            DeburringTask::thesis(),
            0.0,
        )
        .unwrap();
        let mut inputs = StepInputs::idle();
        inputs.weights = SVector::<f64, 2>::new(1.0, 164.5);
        inputs.voltages = SVector::<f64, 2>::new(g.g1 * 40.0 / 0.0175, g.g2 * 40.0 / 0.1614);
        for k in 0..300 {
            if k == 150 {
                inputs.weights[1] = 16.45;
            }
            p.step(k as f64 * 1e-3, 1e-3, &inputs).unwrap();
        }
        let s = p.state();
        // q̇_M = G⁺ q̇ with W = diag(1, 16.45).
        let gp = weighted_right_pinv(
            &nalgebra::Matrix1x2::new(g.g1, g.g2),
            &nalgebra::Matrix2::new(1.0, 0.0, 0.0, 16.45),
        )
        .unwrap();
        assert!((s.qd_m - gp * s.qd).amax() < 1e-12);
        let i_eff = 1.304 + 5.4e-6 * gp[0].powi(2) + 8.9e-5 * gp[1].powi(2);
        assert!((p.effective_inertia() - i_eff).abs() < 1e-12);
        let l = p.ledger();
        assert!(l.constraint_loss != 0.0);
        assert!(l.relative_residual().abs() < 1e-6, "{l:?}");
        assert!(p.set_status(0, MotorStatus::Locked).is_err());
    }
}
