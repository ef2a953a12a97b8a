//! Running a task on a cell: the one closed loop of fmc — the task's law (figure 4-17
//! phases around a force law) in the position-based controller, the cell's resolver and
//! supervisor, paced by the cell's clock, every cycle recorded.

use std::ops::ControlFlow;
use std::time::Duration;

use std::sync::Arc;

use fmc_control::{
    CycleStats, LoopRunner, PositionForceController, Resolver, SafetyLimits, StopReason,
    Supervisor, TaskLaw, TorqueTaskController,
};
use fmc_devices::{ErrorKind, PipelineStats};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_task::Task;

use crate::cell::Cell;
use crate::error::CellError;
use crate::metrics::{ContactMetrics, task_metrics};

/// One recorded control cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleRecord {
    /// Time of the cycle from the start of the run, s.
    pub t: f64,
    /// The processed wrench the controller saw (base-aligned, N / N·m).
    pub measured: Vector6<f64>,
    /// The normal force used for the metrics, N: the true contact force of a simulated
    /// world, the measured force on hardware (both along −d).
    pub normal_force: f64,
    /// The force reference, N.
    pub reference: f64,
    /// The tool position, m: the true one in a simulated world, the commanded one on
    /// hardware.
    pub position: Vector3<f64>,
    /// The displacement commanded this cycle.
    pub du: Vector6<f64>,
    /// The index of the task phase this cycle ran (`phases.len()`: done), see
    /// [`CellRun::phases`].
    pub phase: usize,
}

/// The result of a run on a cell ([`Cell::run`]).
#[derive(Debug, Clone)]
pub struct CellRun {
    /// The backend it ran on (`sim`, `hil`, `hardware`).
    pub backend: &'static str,
    /// The names of the task's phases (then `done`), indexed by [`CycleRecord::phase`].
    pub phases: Vec<String>,
    /// The safety limits the run was supervised with (the cell's, the sensor's rated
    /// capacity and the task's, the tightest of each).
    pub limits: SafetyLimits,
    /// One record per completed cycle.
    pub records: Vec<CycleRecord>,
    /// The metrics.
    pub metrics: ContactMetrics,
    /// Why it stopped early, if it did.
    pub stop: Option<StopReason>,
    /// Why the safe-stop hold failed, if it did (the arm may not be holding).
    pub hold_failed: Option<ErrorKind>,
    /// Loop statistics on the cell's clock.
    pub loop_stats: CycleStats,
    /// The sensor pipeline's counters.
    pub sensor_stats: PipelineStats,
    /// Wall time the run took, s.
    pub wall_s: f64,
}

impl Cell {
    /// Runs `task` on this cell: prepares the cell (start pose, bias), then runs the
    /// task's law at the task's rate for its duration or until a safe stop.
    ///
    /// # Errors
    /// [`CellError`] if the cell cannot be prepared, the task does not fit the cell, or
    /// time cannot advance; a safe stop is not an error (it is in [`CellRun::stop`]).
    pub fn run(&mut self, task: &Task) -> Result<CellRun, CellError> {
        run_task(self, task)
    }
}

fn run_task(cell: &mut Cell, task: &Task) -> Result<CellRun, CellError> {
    if task.rate_hz > cell.spec.max_rate_hz {
        return Err(CellError::Task(format!(
            "the task runs at {} Hz; cell `{}` runs at most {} Hz",
            task.rate_hz, cell.spec.name, cell.spec.max_rate_hz
        )));
    }
    let wall = std::time::Instant::now();
    if let Some(start) = &task.start {
        cell.set_start(start)?;
    }
    let dt = 1.0 / task.rate_hz;
    let limits = cell.limits_for(task);
    let supervisor = Supervisor::new(limits.clone())?;
    let torque_level = task.phases.iter().any(|p| p.law.is_torque_level());
    let mut ctl = if torque_level {
        if !matches!(cell.spec.arm, crate::file::ArmSpec::RigidPlant { .. }) {
            return Err(CellError::Task(format!(
                "task `{}` is torque-level (impedance, active stiffness): it needs an arm that takes joint torques, and cell `{}`'s arm takes positions; run it on a rigid-body plant (`plant = \"rigid-body\"` in the task, or `[arm] kind = \"rigid-plant\"` in the cell)",
                task.name, cell.spec.name
            )));
        }
        Controller::Torque(TorqueTaskController::new(
            cell.chain.clone(),
            task,
            supervisor,
        )?)
    } else {
        let law = TaskLaw::new(task)?;
        let resolver = Resolver::for_task(&Arc::new(cell.chain.clone()), task.redundancy.as_ref())?;
        Controller::Position(PositionForceController::new(
            cell.chain.clone(),
            law,
            resolver,
            supervisor,
            dt,
        )?)
    };
    cell.prepare(Duration::from_secs(60))?;
    if let Some(t) = cell.truth.as_mut() {
        t.begin_run();
    }
    let mut runner = LoopRunner::new(task.rate_hz)?;
    let cycles = (task.duration * task.rate_hz).round() as u64;
    let mut records = Vec::with_capacity(cycles as usize);
    let d = task.approach_direction;
    let mut stop = None;
    let Cell {
        ft,
        arm,
        pacer,
        truth,
        ..
    } = cell;
    let ran = runner.run(pacer, cycles, |_, t| match ctl.step(ft, arm) {
        Ok(rep) => {
            let (normal_force, position) = match truth {
                Some(w) => (-w.contact_force().dot(&d), w.tool_position()),
                None => (
                    -Vector3::new(rep.wrench[0], rep.wrench[1], rep.wrench[2]).dot(&d),
                    rep.pose.translation,
                ),
            };
            records.push(CycleRecord {
                t,
                measured: rep.wrench,
                normal_force,
                reference: ctl.reference_now(),
                position,
                du: rep.du,
                phase: ctl.phase(),
            });
            ControlFlow::Continue(())
        }
        Err(r) => {
            stop = Some(r);
            ControlFlow::Break(())
        }
    });
    ran.map_err(|e| CellError::Device {
        what: "pacing the loop".into(),
        source: e,
    })?;
    // The reference as the law defines it at each cycle's time (known only once the
    // contact time is).
    for r in &mut records {
        r.reference = ctl.reference_at(r.t);
    }
    let series: Vec<(f64, f64, f64)> = records
        .iter()
        .map(|r| (r.t, r.normal_force, r.reference))
        .collect();
    let metrics = task_metrics(task, &series, ctl.contact_time(), stop);
    if let Some(r) = stop {
        tracing::warn!(reason = %r.code(), "safe stop");
    }
    let mut phases: Vec<String> = task.phases.iter().map(|p| p.name.clone()).collect();
    phases.push("done".into());
    Ok(CellRun {
        backend: cell.backend.name(),
        phases,
        limits,
        records,
        metrics,
        stop,
        hold_failed: ctl.safe_stop_error(),
        loop_stats: runner.stats(),
        sensor_stats: cell.ft.stats(),
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// The controller a task runs in: the position-based one for displacement laws, the
/// torque-level one for impedance and active stiffness.
#[allow(clippy::large_enum_variant)] // one per run
enum Controller {
    Position(PositionForceController<TaskLaw>),
    Torque(TorqueTaskController),
}

impl Controller {
    fn step<S: fmc_devices::ForceTorqueSensor, A: fmc_devices::Arm>(
        &mut self,
        ft: &mut fmc_devices::FtPipeline<S>,
        arm: &mut A,
    ) -> Result<fmc_control::CycleReport, StopReason>
    where
        S::Error: 'static,
    {
        match self {
            Self::Position(c) => c.step(ft, arm),
            Self::Torque(c) => c.step(ft, arm),
        }
    }
    fn phase(&self) -> usize {
        match self {
            Self::Position(c) => c.law().phase(),
            Self::Torque(c) => c.phase(),
        }
    }
    fn reference_now(&self) -> f64 {
        match self {
            Self::Position(c) => c.law().reference_now(),
            Self::Torque(_) => 0.0,
        }
    }
    fn reference_at(&self, t: f64) -> f64 {
        match self {
            Self::Position(c) => c.law().reference_at(t),
            Self::Torque(_) => 0.0,
        }
    }
    fn contact_time(&self) -> Option<f64> {
        match self {
            Self::Position(c) => c.law().contact_time(),
            Self::Torque(c) => c.contact_time(),
        }
    }
    fn safe_stop_error(&self) -> Option<ErrorKind> {
        match self {
            Self::Position(c) => c.safe_stop_error(),
            Self::Torque(c) => c.safe_stop_error(),
        }
    }
}

impl crate::file::CellSpec {
    /// Adopts what a task says about the robot and the plant: the task's `tip` and `lock`
    /// when the cell names no robot of its own (the task's robot is then the cell's), and
    /// the task's `plant` ([`crate::CellSpec::apply_task_plant`]).
    pub fn apply_task(&mut self, task: &Task) {
        if self.robot.is_none() && (task.tip.is_some() || !task.lock.is_empty()) {
            self.robot_options = fmc_model::LoadOptions {
                tip: task.tip.clone(),
                lock: task.lock.iter().cloned().collect(),
            };
        }
        self.apply_task_plant(task);
    }

    /// Applies a task's `plant` to this cell: a cell whose arm is a simulated plant
    /// ([`crate::ArmSpec::ServoPlant`], [`crate::ArmSpec::RigidPlant`]) takes the task's
    /// fidelity; a cell of simulated modules or hardware has its own plant, and keeps it
    /// (the task's key is then noted in the log).
    pub fn apply_task_plant(&mut self, task: &Task) {
        use crate::file::ArmSpec;
        let Some(p) = task.plant else {
            return;
        };
        match (&self.arm, p) {
            (
                ArmSpec::ServoPlant | ArmSpec::RigidPlant { .. },
                fmc_task::PlantFidelity::PositionServo,
            ) => {
                self.arm = ArmSpec::ServoPlant;
            }
            (ArmSpec::RigidPlant { .. }, fmc_task::PlantFidelity::RigidBody) => {}
            (ArmSpec::ServoPlant, fmc_task::PlantFidelity::RigidBody) => {
                self.arm = ArmSpec::RigidPlant {
                    omega_rad_per_s: RIGID_PLANT_OMEGA_RAD_PER_S,
                };
            }
            _ => tracing::info!(
                cell = %self.name,
                "the task's `plant` applies to simulated plants; this cell's arm is its own plant"
            ),
        }
    }
}

/// The inner computed-torque loop's natural frequency of a rigid-body plant chosen by a
/// task, rad/s (the cell file's default, docs/cell-format.md).
const RIGID_PLANT_OMEGA_RAD_PER_S: f64 = 60.0;
