//! Running an `fmc-task` contact task on the simulated testbed, with its metrics.

use std::path::Path;

use fmc_control::{
    CartesianLaw, CartesianState, CompliantControl, ControlError, ForcePid,
    PositionForceController, Resolver, SafetyLimits, Supervisor,
};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_sim::{EnvironmentFile, Faults, Fidelity, ServoParams, SimError, nominal_q};
use fmc_task::{LawSpec, Phase, PhaseMachine, Profile, Task};

use crate::metrics::{ContactMetrics, task_metrics};
use crate::rig::{Rig, RigConfig, RunRecord};

/// The inner force law of a task.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per task, never moved in the loop
pub enum ForceLaw {
    /// Eq. 4-10.
    Pid(ForcePid),
    /// Eq. 4-11.
    Compliant(CompliantControl),
}

impl ForceLaw {
    fn set_reference(&mut self, r: Vector6<f64>) -> Result<(), ControlError> {
        match self {
            Self::Pid(l) => l.set_reference(r),
            Self::Compliant(l) => l.set_reference(r),
        }
    }
}

impl CartesianLaw for ForceLaw {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        match self {
            Self::Pid(l) => l.step(s),
            Self::Compliant(l) => l.step(s),
        }
    }
    fn reset(&mut self) {
        match self {
            Self::Pid(l) => l.reset(),
            Self::Compliant(l) => l.reset(),
        }
    }
}

/// A [`Task`] as a [`CartesianLaw`]: the phase machine of figure 4-17 around a force law.
///
/// * Approach: `Δu = d v T` along the approach direction `d`.
/// * Transition: the force law, its output scaled by the transition gain (impact damping).
/// * Contact: the force law with the reference `−d · max(f(t_c), floor)` (the surface pushes
///   back against `d`; `t_c` is the time since contact, eq. 4-12). The floor is the task's
///   dead band: fmc reads the thesis's 0.45 lbf "dead band" of section 4.5, which keeps the
///   tool from leaving the surface at the zeros of `|sin|`, as a floor on the reference.
/// * Retract: `Δu = −d v_r T`; Done: no motion.
///
/// Gains act on the translational axes in proportion to `|d_i|` (exact for axis-aligned
/// approach directions, the thesis's case).
#[derive(Debug, Clone)]
pub struct TaskLaw {
    machine: PhaseMachine,
    law: ForceLaw,
    d: Vector3<f64>,
    speed: f64,
    retract_speed: f64,
    scale: f64,
    reference: Profile,
    floor: f64,
    t: f64,
    retract_from: Option<Vector3<f64>>,
    last_reference: f64,
}

impl TaskLaw {
    /// Builds the law of `task`.
    ///
    /// # Errors
    /// [`ControlError`] for invalid gains.
    pub fn new(task: &Task) -> Result<Self, ControlError> {
        let d = task.approach_direction;
        let axis =
            |k: f64| Vector6::new(k * d.x.abs(), k * d.y.abs(), k * d.z.abs(), 0.0, 0.0, 0.0);
        let law = match task.law {
            LawSpec::Pid { kp, kv, ki } => ForceLaw::Pid(ForcePid::new(
                axis(kp),
                axis(kv),
                axis(ki),
                Vector6::zeros(),
            )?),
            LawSpec::Compliant { kp } => {
                ForceLaw::Compliant(CompliantControl::new(axis(kp), Vector6::zeros())?)
            }
        };
        Ok(Self {
            machine: PhaseMachine::new(task.plan),
            law,
            d,
            speed: task.approach_speed,
            retract_speed: task.retract_speed,
            scale: task.transition_gain_scale,
            reference: task.reference.clone(),
            floor: task.dead_band,
            t: 0.0,
            retract_from: None,
            last_reference: 0.0,
        })
    }

    /// The phase now.
    pub fn phase(&self) -> Phase {
        self.machine.phase()
    }

    /// When contact was detected (s from the start).
    pub fn contact_time(&self) -> Option<f64> {
        self.machine.contact_time()
    }

    /// The force reference magnitude (N) of the last cycle (0 before contact).
    pub fn reference_now(&self) -> f64 {
        self.last_reference
    }

    /// The reference magnitude (N) at time `t` (s from the start), given the contact time.
    pub fn reference_at(&self, t: f64) -> f64 {
        match self.machine.contact_time() {
            Some(c) if t >= c => self.reference.value(t - c).max(self.floor),
            _ => 0.0,
        }
    }
}

impl CartesianLaw for TaskLaw {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        let t = self.t;
        self.t += s.dt;
        let f = Vector3::new(s.wrench[0], s.wrench[1], s.wrench[2]);
        let normal = -f.dot(&self.d);
        let p = s.pose.translation;
        let retracted = self.retract_from.map_or(0.0, |p0| -(p - p0).dot(&self.d));
        let before = self.machine.phase();
        let phase = self.machine.update(t, normal, retracted);
        if phase != before && before == Phase::Approach {
            self.law.reset();
        }
        let along = |v: f64| {
            let x = self.d * v;
            Vector6::new(x.x, x.y, x.z, 0.0, 0.0, 0.0)
        };
        match phase {
            Phase::Approach => {
                self.last_reference = 0.0;
                Ok(along(self.speed * s.dt))
            }
            Phase::Transition | Phase::Contact => {
                let r = self.reference_at(t);
                self.last_reference = r;
                let w = -self.d * r;
                self.law
                    .set_reference(Vector6::new(w.x, w.y, w.z, 0.0, 0.0, 0.0))?;
                let du = self.law.step(s)?;
                Ok(if phase == Phase::Transition {
                    du * self.scale
                } else {
                    du
                })
            }
            Phase::Retract => {
                self.last_reference = 0.0;
                if self.retract_from.is_none() {
                    self.retract_from = Some(p);
                }
                Ok(along(-self.retract_speed * s.dt))
            }
            Phase::Done => {
                self.last_reference = 0.0;
                Ok(Vector6::zeros())
            }
        }
    }
}

/// The result of [`run_task`].
#[derive(Debug, Clone)]
pub struct TaskRun {
    /// The recorded cycles.
    pub record: RunRecord,
    /// (t, true normal force, reference) per cycle, N.
    pub series: Vec<(f64, f64, f64)>,
    /// The metrics.
    pub metrics: ContactMetrics,
}

/// Runs `task` on the simulated testbed (position-servo plant, the thesis's sensor set-up).
///
/// # Errors
/// [`SimError`] for unreadable files or invalid settings.
pub fn run_task(task: &Task) -> Result<TaskRun, SimError> {
    let environment = match &task.environment {
        Some(p) => Some(EnvironmentFile::load(p)?),
        None => None,
    };
    run_task_in(task, &task.robot, environment)
}

/// As [`run_task`] with the robot file and environment given.
///
/// # Errors
/// [`SimError`].
pub fn run_task_in(
    task: &Task,
    robot: &Path,
    environment: Option<EnvironmentFile>,
) -> Result<TaskRun, SimError> {
    let mut rig = Rig::new(
        robot,
        RigConfig {
            q0: nominal_q().to_vec(),
            environment,
            fidelity: Fidelity::PositionServo(ServoParams::default()),
            seed: Some(task.seed),
            faults: Faults::default(),
            moving_average: 16,
            sensor_rate_hz: 240.0,
        },
    )?;
    let inv = |e: ControlError| SimError::Invalid(e.to_string());
    let law = TaskLaw::new(task).map_err(inv)?;
    let dt = 1.0 / task.rate_hz;
    let sup = Supervisor::new(SafetyLimits::thesis_defaults(rig.joint_limits())).map_err(inv)?;
    let mut ctl = PositionForceController::new(
        (*rig.chain).clone(),
        law,
        Resolver::dls_default(rig.chain.dof()),
        sup,
        dt,
    )
    .map_err(inv)?;
    let cycles = (task.duration * task.rate_hz).round() as u64;
    let mut refs = Vec::with_capacity(cycles as usize);
    let record = rig.run(&mut ctl, cycles, |_, _, _| {})?;
    let law = ctl.law();
    for r in &record.records {
        refs.push(law.reference_at(r.t));
    }
    let d = task.approach_direction;
    let series: Vec<(f64, f64, f64)> = record
        .records
        .iter()
        .zip(&refs)
        .map(|(r, rf)| (r.t, -r.contact.dot(&d), *rf))
        .collect();
    let metrics = task_metrics(task, &series, law.contact_time(), record.stop);
    Ok(TaskRun {
        record,
        series,
        metrics,
    })
}
