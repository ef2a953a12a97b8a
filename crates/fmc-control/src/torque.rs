//! [`TorqueTaskController`]: a task whose phases are torque-level laws — Cartesian
//! impedance and active stiffness — on an arm that takes joint torques.
//!
//! Per cycle: one [`Arm::read`] of the joints (position, velocity), forward kinematics and
//! the tool Jacobian at the measured configuration, the tool twist `J q̇`, the newest
//! processed wrench judged by the supervisor (force limits, staleness, faults — as the
//! position-based controller does), the phase's exits, the law's torques (gravity
//! compensated with the chain's model), each torque clamped to the joint's effort limit,
//! and one [`Arm::write`] of effort commands. The workspace box and the joint limits (with
//! the supervisor's margin) are checked on the measured state: leaving them is a stop.
//!
//! **Safe stop**: every joint is commanded to hold its last measured position (the drive's
//! own position loop holds it), as in [`crate::PositionForceController`].

use fmc_devices::{
    Arm, Error as _, ErrorKind, ForceTorqueSensor, FtPipeline, JointCommand, JointCommands,
    JointStates,
};
use fmc_kinematics::{Chain, ChainData, compute_jacobian};
use fmc_math::Pose;
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_task::{Condition, PhaseLaw, PhaseSpec, Task};

use crate::controller::{CycleReport, send_hold, sense};
use crate::error::ControlError;
use crate::joint::{ActiveStiffness, Impedance};
use crate::supervisor::{StopReason, Supervisor};

#[derive(Debug, Clone)]
enum Active {
    Impedance(Impedance),
    ActiveStiffness(ActiveStiffness),
}

/// A torque-level task on any sensor and torque-controlled arm (module doc).
#[derive(Debug)]
pub struct TorqueTaskController {
    chain: Chain,
    data: ChainData,
    phases: Vec<PhaseSpec>,
    supervisor: Supervisor,
    dt: f64,
    normal: Vector3<f64>,
    current: usize,
    active: Option<Active>,
    started: bool,
    t: f64,
    entered_at: f64,
    entry_pose: Pose,
    entry_q: Vec<f64>,
    contact_at: Option<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    effort_limits: Vec<f64>,
    states: JointStates,
    commands: JointCommands,
    hold_error: Option<ErrorKind>,
    have_measure: bool,
}

impl TorqueTaskController {
    /// The controller of `task` on `chain` at the task's period.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] when a phase is not torque-level or a law refuses
    /// its parameters.
    pub fn new(chain: Chain, task: &Task, supervisor: Supervisor) -> Result<Self, ControlError> {
        if task.phases.is_empty() || task.phases.iter().any(|p| !p.law.is_torque_level()) {
            return Err(ControlError::InvalidParameter {
                what: "task",
                reason: "every phase of a torque-level task is impedance or active-stiffness",
            });
        }
        let n = chain.dof();
        for p in &task.phases {
            Self::build(&chain, &p.law)?;
        }
        let effort_limits = chain
            .joints()
            .iter()
            .map(|j| {
                j.limits
                    .and_then(|l| l.max_effort)
                    .filter(|e| e.is_finite() && *e > 0.0)
                    .unwrap_or(f64::INFINITY)
            })
            .collect();
        let mut supervisor = supervisor;
        supervisor.set_period(task.period());
        Ok(Self {
            data: ChainData::new(&chain),
            phases: task.phases.clone(),
            supervisor,
            dt: task.period(),
            normal: task.contact_normal,
            current: 0,
            active: None,
            started: false,
            t: 0.0,
            entered_at: 0.0,
            entry_pose: Pose::IDENTITY,
            entry_q: vec![0.0; n],
            contact_at: None,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            tau: vec![0.0; n],
            effort_limits,
            states: JointStates::new(n),
            commands: JointCommands::new(n),
            hold_error: None,
            have_measure: false,
            chain,
        })
    }

    fn build(chain: &Chain, law: &PhaseLaw) -> Result<Active, ControlError> {
        match law {
            PhaseLaw::Impedance { stiffness, damping } => Ok(Active::Impedance(Impedance::new(
                chain, *stiffness, *damping,
            )?)),
            PhaseLaw::ActiveStiffness {
                stiffness,
                joint_damping,
            } => {
                let dq = match joint_damping.len() {
                    1 => vec![joint_damping[0]; chain.dof()],
                    _ => joint_damping.clone(),
                };
                Ok(Active::ActiveStiffness(ActiveStiffness::new(
                    chain, *stiffness, &dq,
                )?))
            }
            _ => Err(ControlError::InvalidParameter {
                what: "task",
                reason: "not a torque-level law",
            }),
        }
    }

    /// The index of the current phase (`phases().len()` once done).
    pub fn phase(&self) -> usize {
        self.current
    }

    /// When contact was first detected, s from the start.
    pub fn contact_time(&self) -> Option<f64> {
        self.contact_at
    }

    /// The supervisor.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// The supervisor (to request a stop or reset).
    pub fn supervisor_mut(&mut self) -> &mut Supervisor {
        &mut self.supervisor
    }

    /// The control period, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The joints as last measured, rad.
    pub fn measured(&self) -> &[f64] {
        &self.q
    }

    /// The torques of the last cycle, N·m (N for prismatic joints).
    pub fn torques(&self) -> &[f64] {
        &self.tau
    }

    /// Why the safe-stop hold failed, if it did.
    pub fn safe_stop_error(&self) -> Option<ErrorKind> {
        self.hold_error
    }

    fn hold<A: Arm>(&mut self, arm: &mut A) {
        if arm.read(&mut self.states).is_ok()
            && self
                .states
                .as_slice()
                .iter()
                .all(|s| s.position.is_finite())
        {
            for (q, s) in self.q.iter_mut().zip(self.states.as_slice()) {
                *q = s.position;
            }
            self.have_measure = true;
        }
        self.hold_error = send_hold(arm, &mut self.commands, &self.q, self.have_measure);
    }

    fn fail<A: Arm>(&mut self, arm: &mut A, reason: StopReason) -> StopReason {
        let r = self.supervisor.stop(reason);
        self.hold(arm);
        r
    }

    /// Runs one cycle. Allocates nothing, except in the cycle a phase begins (its law's
    /// dynamics workspace is built then).
    ///
    /// # Errors
    /// The [`StopReason`] once the supervisor has stopped (the hold is already sent).
    pub fn step<S: ForceTorqueSensor, A: Arm>(
        &mut self,
        ft: &mut FtPipeline<S>,
        arm: &mut A,
    ) -> Result<CycleReport, StopReason>
    where
        S::Error: 'static,
    {
        if let Some(r) = self.supervisor.stopped() {
            self.hold(arm);
            return Err(r);
        }
        if let Err(e) = arm.read(&mut self.states) {
            return Err(self.fail(arm, StopReason::ArmFault(e.kind())));
        }
        let s = self.states.as_slice();
        if !s
            .iter()
            .all(|s| s.position.is_finite() && s.velocity.is_finite())
        {
            return Err(self.fail(
                arm,
                StopReason::NonFinite {
                    what: "joint state",
                },
            ));
        }
        for i in 0..self.q.len() {
            self.q[i] = s[i].position;
            self.qd[i] = s[i].velocity;
        }
        self.have_measure = true;
        let limits = self.supervisor.limits();
        let margin = limits.joint_margin;
        if let Some((i, &v)) = self.q.iter().enumerate().find(|&(i, v)| {
            let (lo, hi) = limits.joint_limits[i];
            *v < lo + margin || *v > hi - margin
        }) {
            let (lo, hi) = limits.joint_limits[i];
            let limit = if v < lo + margin {
                lo + margin
            } else {
                hi - margin
            };
            return Err(self.fail(
                arm,
                StopReason::JointLimit {
                    joint: i,
                    value: v,
                    limit,
                },
            ));
        }
        compute_jacobian(&self.chain, &mut self.data, &self.q);
        let pose = *self.data.tool_pose();
        if let Some((lo, hi)) = limits.workspace {
            let p = pose.translation;
            if let Some(reason) = crate::supervisor::outside_workspace(&p, &lo, &hi) {
                return Err(self.fail(arm, reason));
            }
        }
        let (wrench, held) = match sense(&mut self.supervisor, ft, &pose) {
            Ok(v) => v,
            Err(r) => return Err(self.fail(arm, r)),
        };
        let j = self.data.jacobian();
        let mut twist = Vector6::zeros();
        for k in 0..self.q.len() {
            twist += j.fixed_view::<6, 1>(0, k) * self.qd[k];
        }
        // Phases: the first cycle enters the first one; exits as in `TaskLaw`.
        let t = self.t;
        self.t += self.dt;
        let normal = Vector3::new(wrench[0], wrench[1], wrench[2]).dot(&self.normal);
        let mut enter = if self.started { None } else { Some(0) };
        self.started = true;
        if enter.is_none()
            && let Some(p) = self.phases.get(self.current)
        {
            for e in &p.exits {
                let holds = match e.when {
                    Condition::Contact(f) => !held && normal > f,
                    Condition::ForceBelow(f) => !held && normal < f,
                    Condition::After(d) => t - self.entered_at >= d,
                    Condition::Moved(d) => {
                        (pose.translation - self.entry_pose.translation).norm() >= d
                    }
                };
                if holds {
                    if matches!(e.when, Condition::Contact(_)) && self.contact_at.is_none() {
                        self.contact_at = Some(t);
                    }
                    enter = Some(e.goto);
                    break;
                }
            }
        }
        if let Some(next) = enter {
            self.current = next;
            self.entered_at = t;
            self.entry_pose = pose;
            self.entry_q.copy_from_slice(&self.q);
            self.active = match self.phases.get(next) {
                Some(p) => match Self::build(&self.chain, &p.law) {
                    Ok(a) => Some(a),
                    Err(_) => return Err(self.fail(arm, StopReason::NonFinite { what: "law" })),
                },
                None => None,
            };
        }
        // Torques: the phase's law, or (done) the active law's hold of where the last
        // phase began: an impedance about the entry pose with the last law's gains.
        let j = self.data.jacobian();
        let r = match &mut self.active {
            Some(Active::Impedance(l)) => l.torques(
                &self.chain,
                &self.q,
                j,
                &pose,
                &twist,
                &self.entry_pose,
                &Vector6::zeros(),
                &mut self.tau,
            ),
            Some(Active::ActiveStiffness(l)) => l.torques(
                &self.chain,
                j,
                &self.q,
                &self.qd,
                &self.entry_q,
                &mut self.tau,
            ),
            None => {
                // Done: hold position with the drives' own loops.
                self.hold(arm);
                return Ok(CycleReport {
                    wrench,
                    pose,
                    du: Vector6::zeros(),
                    held,
                });
            }
        };
        if r.is_err() || !self.tau.iter().all(|x| x.is_finite()) {
            return Err(self.fail(arm, StopReason::NonFinite { what: "torque" }));
        }
        self.commands.clear();
        for i in 0..self.tau.len() {
            let lim = self.effort_limits[i];
            let tau = self.tau[i].clamp(-lim, lim);
            let Ok(c) = JointCommand::effort(tau) else {
                return Err(self.fail(arm, StopReason::NonFinite { what: "torque" }));
            };
            if self.commands.set(i, c).is_err() {
                return Err(self.fail(arm, StopReason::NonFinite { what: "torque" }));
            }
        }
        if let Err(e) = arm.write(&self.commands) {
            return Err(self.fail(arm, StopReason::ArmFault(e.kind())));
        }
        Ok(CycleReport {
            wrench,
            pose,
            du: Vector6::zeros(),
            held,
        })
    }
}
