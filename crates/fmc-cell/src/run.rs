//! Running a task on a cell: the one closed loop of fmc — the task's law (figure 4-17
//! phases around a force law) in the position-based controller, the cell's resolver and
//! supervisor, paced by the cell's clock, every cycle recorded.

use std::ops::ControlFlow;
use std::time::Duration;

use fmc_control::{
    CycleStats, LoopRunner, PositionForceController, Resolver, StopReason, Supervisor,
};
use fmc_devices::{ErrorKind, PipelineStats};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_task::{Phase, Task};

use crate::cell::Cell;
use crate::error::CellError;
use crate::metrics::{ContactMetrics, task_metrics};
use crate::task::TaskLaw;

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
    /// The task phase after this cycle.
    pub phase: Phase,
}

/// The result of a run on a cell ([`Cell::run`]).
#[derive(Debug, Clone)]
pub struct CellRun {
    /// The backend it ran on (`sim`, `hil`, `hardware`).
    pub backend: &'static str,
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
    cell.prepare(Duration::from_secs(60))?;
    let law = TaskLaw::new(task)?;
    let dt = 1.0 / task.rate_hz;
    let limits = cell.spec.safety.limits(
        (0..cell.chain.dof())
            .map(|i| cell.chain.limits_of(i))
            .collect(),
    );
    let supervisor = Supervisor::new(limits)?;
    let mut ctl = PositionForceController::new(
        cell.chain.clone(),
        law,
        Resolver::dls_default(cell.chain.dof()),
        supervisor,
        dt,
    )?;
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
                reference: ctl.law().reference_now(),
                position,
                du: rep.du,
                phase: ctl.law().phase(),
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
    let law = ctl.law();
    // The reference as the law defines it at each cycle's time (known only once the
    // contact time is).
    for r in &mut records {
        r.reference = law.reference_at(r.t);
    }
    let series: Vec<(f64, f64, f64)> = records
        .iter()
        .map(|r| (r.t, r.normal_force, r.reference))
        .collect();
    let metrics = task_metrics(task, &series, law.contact_time(), stop);
    if let Some(r) = stop {
        tracing::warn!(reason = %r.code(), "safe stop");
    }
    Ok(CellRun {
        backend: cell.backend.name(),
        records,
        metrics,
        stop,
        hold_failed: ctl.safe_stop_error(),
        loop_stats: runner.stats(),
        sensor_stats: cell.ft.stats(),
        wall_s: wall.elapsed().as_secs_f64(),
    })
}
