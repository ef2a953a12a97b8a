//! The arm as a plant, at two fidelities.

use std::sync::Arc;

use fmc_dynamics::{ArmPlant, DynamicsData, Rk4, rnea};
use fmc_kinematics::Chain;

use crate::error::SimError;

/// Per-joint parameters of the modules' own position servo (fidelity (a)).
///
/// The PowerCube's controller is not documented in the thesis; the defaults are a
/// critically damped loop at 25 rad/s, 1.5 rad/s and 5 rad/s² — a plausible reading of the
/// PR 090/110 data sheets, documented as a choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoParams {
    /// Natural frequency of the position loop, rad/s.
    pub omega: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Velocity limit, rad/s.
    pub max_velocity: f64,
    /// Acceleration limit, rad/s².
    pub max_acceleration: f64,
}

impl Default for ServoParams {
    fn default() -> Self {
        Self {
            omega: 25.0,
            zeta: 1.0,
            max_velocity: 1.5,
            max_acceleration: 5.0,
        }
    }
}

/// What a joint is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointTarget {
    /// Go to this position (optionally at most at this speed).
    Position(f64, Option<f64>),
    /// Run at this velocity.
    Velocity(f64),
    /// Apply this torque (rigid-body plant only; the servo plant holds position).
    Effort(f64),
}

/// Fidelity (a): every joint follows its target through a second-order loop
/// `q̈ = ω² (q_ref − q) − 2ζω q̇` with velocity and acceleration limits (the thesis's
/// position-based control: the modules close their own position loops, section 4.1).
/// Contact forces do not move it (a stiff, position-controlled arm).
#[derive(Debug, Clone)]
pub struct ServoPlant {
    params: Vec<ServoParams>,
    /// Joint positions, rad.
    pub q: Vec<f64>,
    /// Joint velocities, rad/s.
    pub qd: Vec<f64>,
    target: Vec<JointTarget>,
}

impl ServoPlant {
    /// At rest at `q0`, holding it.
    pub fn new(q0: &[f64], params: ServoParams) -> Self {
        Self {
            params: vec![params; q0.len()],
            q: q0.to_vec(),
            qd: vec![0.0; q0.len()],
            target: q0.iter().map(|q| JointTarget::Position(*q, None)).collect(),
        }
    }

    /// Sets joint `i`'s target.
    pub fn set_target(&mut self, i: usize, t: JointTarget) {
        if let Some(s) = self.target.get_mut(i) {
            *s = t;
        }
    }

    /// Advances by `dt`.
    pub fn step(&mut self, dt: f64) {
        for i in 0..self.q.len() {
            let p = self.params[i];
            let (a, vmax) = match self.target[i] {
                JointTarget::Position(r, v) => (
                    p.omega * p.omega * (r - self.q[i]) - 2.0 * p.zeta * p.omega * self.qd[i],
                    v.map_or(p.max_velocity, |v| v.min(p.max_velocity)),
                ),
                JointTarget::Velocity(v) => {
                    let v = v.clamp(-p.max_velocity, p.max_velocity);
                    ((v - self.qd[i]) / dt, p.max_velocity)
                }
                JointTarget::Effort(_) => (-self.qd[i] / dt, p.max_velocity),
            };
            let a = a.clamp(-p.max_acceleration, p.max_acceleration);
            self.qd[i] = (self.qd[i] + a * dt).clamp(-vmax, vmax);
            self.q[i] += self.qd[i] * dt;
        }
    }
}

/// The modules' inner loop of fidelity (b), run at the simulation step: computed-torque PD
/// (figure 3-13) with critically damped gains at `omega` on every joint,
/// `τ = M(q) a + C(q, q̇) q̇ + g(q)` with `a = q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q)`,
/// `K_p = ω²`, `K_d = 2ω`; the torque is the inverse dynamics of `a` by recursive
/// Newton-Euler (eq. 2-15). It stands for the drive electronics, not for a controller of
/// the cell, so the plant needs no control crate.
struct InnerLoop {
    kp: f64,
    kd: f64,
    data: DynamicsData,
    a: Vec<f64>,
}

impl InnerLoop {
    fn new(chain: &Chain, omega: f64) -> Result<Self, SimError> {
        if !omega.is_finite() || omega < 0.0 {
            return Err(SimError::Invalid {
                setting: "inner-loop frequency",
                requirement: "finite and >= 0 rad/s",
            });
        }
        Ok(Self {
            kp: omega * omega,
            kd: 2.0 * omega,
            data: DynamicsData::new(chain),
            a: vec![0.0; chain.dof()],
        })
    }

    fn torques(
        &mut self,
        chain: &Chain,
        q: &[f64],
        qd: &[f64],
        q_des: &[f64],
        qd_des: &[f64],
    ) -> Result<&[f64], SimError> {
        if q.iter()
            .chain(qd)
            .chain(q_des)
            .chain(qd_des)
            .any(|x| !x.is_finite())
        {
            return Err(SimError::Invalid {
                setting: "inner-loop joint state and reference",
                requirement: "finite",
            });
        }
        for i in 0..self.a.len() {
            self.a[i] = self.kd * (qd_des[i] - qd[i]) + self.kp * (q_des[i] - q[i]);
        }
        Ok(rnea(chain, &mut self.data, q, qd, &self.a).as_slice())
    }
}

/// Fidelity (b): full rigid-body dynamics (fmc-dynamics' [`ArmPlant`]: forward dynamics,
/// RK4) driven by joint torques. Position and velocity targets are turned into torques by an inner
/// computed-torque PD loop (figure 3-13) at the simulation step; effort targets are applied
/// directly. External (contact) torques `Jᵀ W` are added by the world.
pub struct RigidPlant {
    rigid: ArmPlant<Arc<Chain>>,
    tau: Vec<f64>,
    rk4: Rk4,
    ct: InnerLoop,
    /// Joint positions, rad.
    pub q: Vec<f64>,
    /// Joint velocities, rad/s.
    pub qd: Vec<f64>,
    target: Vec<JointTarget>,
    external: Vec<f64>,
    qdes: Vec<f64>,
    qddes: Vec<f64>,
    t: f64,
}

impl core::fmt::Debug for RigidPlant {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("RigidPlant")
            .field("q", &self.q)
            .field("qd", &self.qd)
            .finish()
    }
}

impl RigidPlant {
    /// At rest at `q0`, holding it with an inner computed-torque loop at `omega` rad/s.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for bad gains.
    pub fn new(chain: Arc<Chain>, q0: &[f64], omega: f64) -> Result<Self, SimError> {
        let n = chain.dof();
        let ct = InnerLoop::new(&chain, omega)?;
        Ok(Self {
            rigid: ArmPlant::new(chain),
            tau: vec![0.0; n],
            rk4: Rk4::new(2 * n),
            ct,
            q: q0.to_vec(),
            qd: vec![0.0; n],
            target: q0.iter().map(|q| JointTarget::Position(*q, None)).collect(),
            external: vec![0.0; n],
            qdes: q0.to_vec(),
            qddes: vec![0.0; n],
            t: 0.0,
        })
    }

    /// Sets joint `i`'s target.
    pub fn set_target(&mut self, i: usize, t: JointTarget) {
        if let Some(s) = self.target.get_mut(i) {
            *s = t;
        }
    }

    /// Sets the external joint torques (from contact), N·m.
    pub fn set_external(&mut self, tau: &[f64]) {
        self.external.copy_from_slice(tau);
    }

    /// Advances by `dt`.
    ///
    /// # Errors
    /// [`SimError::Dynamics`] when the dynamics fail (non-finite state).
    pub fn step(&mut self, dt: f64) -> Result<(), SimError> {
        let n = self.q.len();
        let mut direct = false;
        for i in 0..n {
            match self.target[i] {
                JointTarget::Position(r, _) => {
                    self.qdes[i] = r;
                    self.qddes[i] = 0.0;
                }
                JointTarget::Velocity(v) => {
                    self.qdes[i] = self.q[i];
                    self.qddes[i] = v;
                }
                JointTarget::Effort(_) => direct = true,
            }
        }
        let tau = self.ct.torques(
            self.rigid.chain(),
            &self.q,
            &self.qd,
            &self.qdes,
            &self.qddes,
        )?;
        for i in 0..n {
            let t = if direct {
                match self.target[i] {
                    JointTarget::Effort(e) => e,
                    _ => tau[i],
                }
            } else {
                tau[i]
            };
            self.tau[i] = t + self.external[i];
        }
        self.rigid.set_torques(&self.tau)?;
        self.rk4
            .step_mechanical(&mut self.rigid, self.t, &mut self.q, &mut self.qd, dt)?;
        self.t += dt;
        Ok(())
    }
}

/// The plant of a world.
#[derive(Debug)]
pub enum Plant {
    /// Fidelity (a).
    Servo(ServoPlant),
    /// Fidelity (b).
    Rigid(Box<RigidPlant>),
}

impl Plant {
    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        match self {
            Self::Servo(p) => &p.q,
            Self::Rigid(p) => &p.q,
        }
    }

    /// Joint velocities.
    pub fn qd(&self) -> &[f64] {
        match self {
            Self::Servo(p) => &p.qd,
            Self::Rigid(p) => &p.qd,
        }
    }

    /// Sets joint `i`'s target.
    pub fn set_target(&mut self, i: usize, t: JointTarget) {
        match self {
            Self::Servo(p) => p.set_target(i, t),
            Self::Rigid(p) => p.set_target(i, t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn servo_follows_a_step_within_its_limits() {
        let mut p = ServoPlant::new(&[0.0], ServoParams::default());
        p.set_target(0, JointTarget::Position(0.01, None));
        let mut vmax: f64 = 0.0;
        for _ in 0..1000 {
            p.step(1e-3);
            vmax = vmax.max(p.qd[0].abs());
        }
        assert!((p.q[0] - 0.01).abs() < 1e-6);
        assert!(vmax <= 1.5);
        p.set_target(0, JointTarget::Position(10.0, None));
        for _ in 0..3000 {
            p.step(1e-3);
        }
        assert!((p.qd[0] - 1.5).abs() < 1e-9, "velocity limit");
    }

    #[test]
    fn rigid_plant_holds_its_pose_under_gravity() {
        let model =
            fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml")).unwrap();
        let chain = Arc::new(Chain::from_model(&model));
        let q0 = [0.0, -0.5, -1.0, 0.0, 1.5, 0.0];
        let mut p = RigidPlant::new(chain, &q0, 30.0).unwrap();
        for _ in 0..500 {
            p.step(1e-3).unwrap();
        }
        for i in 0..6 {
            assert!((p.q[i] - q0[i]).abs() < 1e-9);
        }
    }
}
