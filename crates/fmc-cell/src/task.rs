//! Running a task on the thesis's simulated testbed ([`Rig`]: the position-servo plant and
//! the sensor set-up of the chapter-4 experiments), with its metrics. [`crate::Cell::run`]
//! runs a task on any cell; this is the rig the reproduction's experiments share.

use std::path::Path;

use fmc_control::{
    ControlError, PositionForceController, Resolver, SafetyLimits, Supervisor, TaskLaw,
};
use fmc_sim::{EnvironmentFile, Faults, Fidelity, ServoParams, SimError};
use fmc_task::Task;

use crate::metrics::{ContactMetrics, task_metrics};
use crate::rig::{Rig, RigConfig, RunRecord};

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

/// As [`run_task`] with the robot file and environment given; the task's `tip` and `lock`
/// apply to `robot`.
///
/// # Errors
/// [`SimError`].
pub fn run_task_in(
    task: &Task,
    robot: &Path,
    environment: Option<EnvironmentFile>,
) -> Result<TaskRun, SimError> {
    let options = fmc_model::LoadOptions {
        tip: task.tip.clone(),
        lock: task.lock.iter().cloned().collect(),
    };
    let mut rig = Rig::with_options(
        robot,
        &options,
        RigConfig {
            // The nominal tool pose: the PowerCube's nominal_q, another arm's by IK.
            q0: Vec::new(),
            environment,
            fidelity: Fidelity::PositionServo(ServoParams::default()),
            seed: Some(task.seed),
            faults: Faults::default(),
            moving_average: 16,
            sensor_rate_hz: 240.0,
        },
    )?;
    let inv = |e: ControlError| SimError::setup("controller", e);
    let law = TaskLaw::new(task).map_err(inv)?;
    let dt = 1.0 / task.rate_hz;
    let sup = Supervisor::new(SafetyLimits::thesis_defaults(rig.joint_limits())).map_err(inv)?;
    let resolver = Resolver::for_task(&rig.chain, task.redundancy.as_ref()).map_err(inv)?;
    let mut ctl =
        PositionForceController::new((*rig.chain).clone(), law, resolver, sup, dt).map_err(inv)?;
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
