//! The coupled model: every prime-mover shaft is a state (the real multi-DOF transmission,
//! without the thesis's decoupling assumption — its own stated next step, section 5.4.5 and
//! table 6-6 item 3), so the internal motion, its energy and the dynamic coupling between
//! the prime movers are visible.
//!
//! With `q̇_M = S ξ̇`, `q̇ = cᵀ ξ̇` (see [`crate::actuator`]):
//!
//! `(Sᵀ J S + I c cᵀ) ξ̈ = Sᵀ (K_m i − B q̇_M − F_M(q̇_M)) − c (F(q̇) + G(q) + τ_ext)`,
//! `i = (v − K_b q̇_M) / R_a` (inductance neglected).
//!
//! For the FMA (`S = I`, `c = g`) the output equation of eq. 5-13 and the motor equations
//! of eq. 5-14 are both in here, with the gear-train reaction eliminated rather than the
//! internal motion. A locked prime mover adds the constraint `Sᵢ ξ̇ = 0`, solved by
//! projection; the lock itself is a plastic impact whose kinetic-energy loss is booked.

use fmc_dynamics::{DynamicsError, Friction, OdeSystem, Rk4};
use nalgebra::{Cholesky, Const, SMatrix, SVector};

use crate::actuator::MultiInput;
use crate::error::FmaError;
use crate::params::Link;
use crate::plant::{ActuatorPlant, EnergyLedger, MotorStatus, PlantState, StepInputs, q as quad};
use crate::task::DeburringTask;

struct Dynamics<const N: usize, const K: usize> {
    act: MultiInput<N, K>,
    link: Link,
    friction: Friction,
    task: DeburringTask,
    status: [MotorStatus; N],
    /// Projector onto the motions the locks allow (identity when nothing is locked).
    allowed: SMatrix<f64, K, K>,
    inputs: StepInputs<N>,
}

/// Currents and electromagnetic torques for a status.
fn electrical<const N: usize, const K: usize>(
    d: &Dynamics<N, K>,
    v: &SVector<f64, N>,
    w: &SVector<f64, N>,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let mut i = SVector::<f64, N>::zeros();
    let mut tau = SVector::<f64, N>::zeros();
    for k in 0..N {
        let m = &d.act.movers()[k].motor;
        let cur = match d.status[k] {
            MotorStatus::Healthy | MotorStatus::Locked => {
                (v[k] - m.back_emf_constant * w[k]) / m.resistance
            }
            MotorStatus::OpenCircuit => 0.0,
            MotorStatus::ShortCircuit => -m.back_emf_constant * w[k] / m.resistance,
        };
        i[k] = cur;
        tau[k] = m.torque_constant * cur;
    }
    (i, tau)
}

/// The effective terminal voltage for a status (0 V for open and short circuits).
fn terminal<const N: usize, const K: usize>(
    d: &Dynamics<N, K>,
    v: &SVector<f64, N>,
) -> SVector<f64, N> {
    SVector::<f64, N>::from_fn(|k, _| match d.status[k] {
        MotorStatus::Healthy | MotorStatus::Locked => v[k],
        MotorStatus::OpenCircuit | MotorStatus::ShortCircuit => 0.0,
    })
}

impl<const N: usize, const K: usize> Dynamics<N, K> {
    fn accel(
        &self,
        xi: &SVector<f64, K>,
        xid: &SVector<f64, K>,
    ) -> Result<(SVector<f64, K>, [f64; quad::COUNT]), DynamicsError> {
        let c = self.act.c();
        let s = self.act.s();
        let q = c.dot(xi);
        let qd = c.dot(xid);
        let w = s * xid;
        let v = terminal(self, &self.inputs.voltages);
        let (i, tau_em) = electrical(self, &v, &w);
        let mut shaft = SVector::<f64, N>::zeros();
        let mut pq = [0.0; quad::COUNT];
        for k in 0..N {
            let m = &self.act.movers()[k].motor;
            let fm = m.friction.torque(w[k]);
            shaft[k] = tau_em[k] - m.damping * w[k] - fm;
            pq[quad::IN] += v[k] * i[k];
            pq[quad::COPPER] += m.resistance * i[k] * i[k];
            pq[quad::DAMPING] += m.damping * w[k] * w[k];
            pq[quad::MOTOR_FRICTION] += fm * w[k];
            pq[quad::DEFECT] += (m.back_emf_constant - m.torque_constant) * i[k] * w[k];
        }
        let fj = self.friction.torque(qd);
        let tau_ext = self.task.burr_torque(q, qd) + self.inputs.eta;
        pq[quad::JOINT_FRICTION] = fj * qd;
        pq[quad::BURR] = tau_ext * qd;
        let load = fj + self.link.gravity_torque(q) + tau_ext;
        let f = s.transpose() * shaft - c * load;
        let m = self.act.mass_matrix(self.link.inertia());
        let p = &self.allowed;
        let a = p * m * p + SMatrix::<f64, K, K>::identity() - p;
        let chol = Cholesky::<f64, Const<K>>::new(a)
            .ok_or(DynamicsError::SingularMassMatrix { joint: 0 })?;
        Ok((chol.solve(&(p * f)), pq))
    }
}

struct System<'a, const N: usize, const K: usize>(&'a Dynamics<N, K>);

impl<const N: usize, const K: usize> OdeSystem for System<'_, N, K> {
    fn dim(&self) -> usize {
        2 * K + quad::COUNT
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), DynamicsError> {
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::NotFinite {
                what: "state",
                index,
            });
        }
        let xi = SVector::<f64, K>::from_column_slice(&x[..K]);
        let xid = SVector::<f64, K>::from_column_slice(&x[K..2 * K]);
        let (xidd, pq) = self.0.accel(&xi, &xid)?;
        dxdt[..K].copy_from_slice(xid.as_slice());
        dxdt[K..2 * K].copy_from_slice(xidd.as_slice());
        dxdt[2 * K..].copy_from_slice(&pq);
        Ok(())
    }
}

/// The coupled model of a multi-input actuator driving the output link, integrated by
/// fixed-step RK4 with the energy flows as extra quadrature states (so the balance closes
/// to the integrator's accuracy).
pub struct CoupledPlant<const N: usize, const K: usize> {
    dynamics: Dynamics<N, K>,
    x: Vec<f64>,
    rk: Rk4,
    ledger_start: (f64, f64),
    impact_loss: f64,
}

impl<const N: usize, const K: usize> CoupledPlant<N, K> {
    /// The plant at rest at output position `q0` (prime movers in the least-squares split),
    /// with the as-built link, the output joint friction and the task's burrs.
    pub fn new(
        act: MultiInput<N, K>,
        link: Link,
        friction: Friction,
        task: DeburringTask,
        q0: f64,
    ) -> Result<Self, FmaError> {
        link.validate()?;
        task.validate()?;
        let xi0 = act.xi_for_output(q0)?;
        let mut x = vec![0.0; 2 * K + quad::COUNT];
        x[..K].copy_from_slice(xi0.as_slice());
        let dynamics = Dynamics {
            act,
            link,
            friction,
            task,
            status: [MotorStatus::Healthy; N],
            allowed: SMatrix::<f64, K, K>::identity(),
            inputs: StepInputs::idle(),
        };
        let mut plant = CoupledPlant {
            dynamics,
            rk: Rk4::new(2 * K + quad::COUNT),
            x,
            ledger_start: (0.0, 0.0),
            impact_loss: 0.0,
        };
        plant.ledger_start = (plant.kinetic_energy(), plant.potential_energy());
        Ok(plant)
    }

    fn xi(&self) -> SVector<f64, K> {
        SVector::<f64, K>::from_column_slice(&self.x[..K])
    }

    fn xid(&self) -> SVector<f64, K> {
        SVector::<f64, K>::from_column_slice(&self.x[K..2 * K])
    }

    /// The actuator model.
    pub fn actuator(&self) -> &MultiInput<N, K> {
        &self.dynamics.act
    }

    /// Kinetic energy of rotors and link, `½ ξ̇ᵀ M ξ̇`, J.
    pub fn kinetic_energy(&self) -> f64 {
        let xid = self.xid();
        0.5 * xid.dot(&(self.dynamics.act.mass_matrix(self.dynamics.link.inertia()) * xid))
    }

    /// Kinetic energy of each rotor, J.
    pub fn rotor_kinetic_energies(&self) -> SVector<f64, N> {
        let w = self.dynamics.act.s() * self.xid();
        SVector::<f64, N>::from_fn(|k, _| {
            0.5 * self.dynamics.act.movers()[k].motor.rotor_inertia * w[k] * w[k]
        })
    }

    /// Potential energy of the link, J.
    pub fn potential_energy(&self) -> f64 {
        self.dynamics
            .link
            .potential_energy(self.dynamics.act.c().dot(&self.xi()))
    }

    fn rebuild_projector(&mut self) {
        let mut p = SMatrix::<f64, K, K>::identity();
        for k in 0..N {
            if self.dynamics.status[k] == MotorStatus::Locked {
                let a = p * self.dynamics.act.s().row(k).transpose();
                let n2 = a.norm_squared();
                if n2 > 1e-24 {
                    p -= a * a.transpose() / n2;
                }
            }
        }
        self.dynamics.allowed = p;
    }
}

impl<const N: usize, const K: usize> ActuatorPlant<N> for CoupledPlant<N, K> {
    fn state(&self) -> PlantState<N> {
        let xi = self.xi();
        let xid = self.xid();
        let c = self.dynamics.act.c();
        PlantState {
            q: c.dot(&xi),
            qd: c.dot(&xid),
            q_m: self.dynamics.act.s() * xi,
            qd_m: self.dynamics.act.s() * xid,
        }
    }

    fn currents(&self, voltages: &SVector<f64, N>) -> SVector<f64, N> {
        let w = self.dynamics.act.s() * self.xid();
        let v = terminal(&self.dynamics, voltages);
        electrical(&self.dynamics, &v, &w).0
    }

    fn step(&mut self, t: f64, dt: f64, inputs: &StepInputs<N>) -> Result<(), FmaError> {
        if !inputs.voltages.iter().all(|v| v.is_finite()) || !inputs.eta.is_finite() {
            return Err(FmaError::NotFinite {
                what: "plant inputs",
            });
        }
        self.dynamics.inputs = *inputs;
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
        self.dynamics.inputs = *inputs;
        let (xidd, _) = self.dynamics.accel(&self.xi(), &self.xid())?;
        Ok(self.dynamics.act.c().dot(&xidd))
    }

    fn ledger(&self) -> EnergyLedger {
        let qv = &self.x[2 * K..];
        EnergyLedger {
            electrical_in: qv[quad::IN],
            copper: qv[quad::COPPER],
            motor_damping: qv[quad::DAMPING],
            motor_friction: qv[quad::MOTOR_FRICTION],
            conversion_defect: qv[quad::DEFECT],
            joint_friction: qv[quad::JOINT_FRICTION],
            burr: qv[quad::BURR],
            constraint_loss: self.impact_loss,
            kinetic_start: self.ledger_start.0,
            kinetic_end: self.kinetic_energy(),
            potential_start: self.ledger_start.1,
            potential_end: self.potential_energy(),
        }
    }

    fn set_status(&mut self, motor: usize, status: MotorStatus) -> Result<(), FmaError> {
        if motor >= N {
            return Err(FmaError::InvalidParameter {
                name: "motor",
                reason: "no such prime mover",
            });
        }
        let before = self.kinetic_energy();
        self.dynamics.status[motor] = status;
        self.rebuild_projector();
        // A lock is a plastic impact: ξ̇⁺ = argmin ½(ξ̇⁺ − ξ̇⁻)ᵀM(ξ̇⁺ − ξ̇⁻) over the allowed
        // motions, i.e. (P M P + I − P) ξ̇⁺ = P M ξ̇⁻.
        let m = self.dynamics.act.mass_matrix(self.dynamics.link.inertia());
        let p = self.dynamics.allowed;
        let a = p * m * p + SMatrix::<f64, K, K>::identity() - p;
        let chol = Cholesky::<f64, Const<K>>::new(a).ok_or(FmaError::Dynamics(
            DynamicsError::SingularMassMatrix { joint: 0 },
        ))?;
        let xid = chol.solve(&(p * m * self.xid()));
        self.x[K..2 * K].copy_from_slice(xid.as_slice());
        self.impact_loss += before - self.kinetic_energy();
        Ok(())
    }

    fn statuses(&self) -> [MotorStatus; N] {
        self.dynamics.status
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear::StarCompound;
    use crate::params::PrimeMover;

    fn fma() -> MultiInput<2, 2> {
        let g = StarCompound::thesis().closed_form();
        MultiInput::velocity_summing([PrimeMover::motion(), PrimeMover::force()], [g.g1, g.g2])
            .unwrap()
    }

    #[test]
    fn unloaded_prime_movers_settle_at_their_no_load_speeds() {
        // Without an output load the differential carries no torque (τ_M = Gᵀτ = 0), so
        // each prime mover runs up to K_M v / B_M on its own while the link coasts along.
        let mut link = Link::as_built();
        link.gravity = 0.0;
        let mut p = CoupledPlant::new(
            fma(),
            link,
            Friction::none(),
            {
                let mut t = DeburringTask::thesis();
                t.zones[0].b = 0.0;
                t.zones[1].b = 0.0;
                t
            },
            0.0,
        )
        .unwrap();
        let mut inputs = StepInputs::idle();
        inputs.voltages = SVector::<f64, 2>::new(6.0, -3.0);
        for k in 0..20_000 {
            p.step(k as f64 * 1e-3, 1e-3, &inputs).unwrap();
        }
        let s = p.state();
        let a = p.actuator();
        let b = SVector::<f64, 2>::new(
            a.movers()[0].effective_damping(),
            a.movers()[1].effective_damping(),
        );
        let kv = SVector::<f64, 2>::new(
            a.movers()[0].voltage_gain() * 6.0,
            a.movers()[1].voltage_gain() * -3.0,
        );
        // Steady state: K_M v = B_M q̇_M + G^T τ with τ = 0 (no load) ⇒ q̇_M = B_M⁻¹ K_M v.
        let expect = kv.component_div(&b);
        assert!(
            (s.qd_m - expect).amax() < 1e-3 * expect.amax(),
            "{} vs {}",
            s.qd_m,
            expect
        );
        assert!((s.qd - a.scales()[0] * s.qd_m[0] - a.scales()[1] * s.qd_m[1]).abs() < 1e-12);
        let l = p.ledger();
        assert!(l.relative_residual().abs() < 1e-6, "{l:?}");
    }

    #[test]
    fn locking_one_input_keeps_the_other_driving_and_books_the_impact() {
        let mut link = Link::as_built();
        link.gravity = 0.0;
        let mut p =
            CoupledPlant::new(fma(), link, Friction::none(), DeburringTask::thesis(), 0.0).unwrap();
        let mut inputs = StepInputs::idle();
        inputs.voltages = SVector::<f64, 2>::new(10.0, 2.0);
        for k in 0..500 {
            p.step(k as f64 * 1e-3, 1e-3, &inputs).unwrap();
        }
        p.set_status(1, MotorStatus::Locked).unwrap();
        assert_eq!(p.state().qd_m[1], 0.0);
        for k in 500..1000 {
            p.step(k as f64 * 1e-3, 1e-3, &inputs).unwrap();
        }
        let s = p.state();
        assert!(s.qd_m[1].abs() < 1e-12 && s.qd_m[0] > 1.0);
        assert!((s.qd - fma().scales()[0] * s.qd_m[0]).abs() < 1e-9);
        let l = p.ledger();
        assert!(l.constraint_loss >= 0.0);
        assert!(l.relative_residual().abs() < 1e-6, "{l:?}");
        assert!(p.set_status(2, MotorStatus::Locked).is_err());
    }
}
