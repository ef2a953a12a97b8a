//! The hooks of the one closed loop ([`crate::Cell::run_controller`]): a [`RunObserver`]
//! sees the run start, every cycle before and after the controller's step, and the run
//! stop. What is not the control law itself is an observer: the recorder, the live view,
//! the fault schedule, wall-clock pacing of a simulated cell, the hardware motion guard —
//! and an experiment's per-cycle action (a hand push, a reference change), a Python
//! callback or a ROS topic.
//!
//! Observers run in a fixed order: the loop's own (wall pacing, the motion guard, the
//! fault schedule, the recorder, the live view), then the caller's in the order given.

use std::time::{Duration, Instant};

use fmc_control::{CycleReport, StopReason, TaskController};
use fmc_devices::WrenchSample;
use fmc_math::Pose;
use fmc_math::nalgebra::Vector6;

use crate::cell::{Backend, GroundTruth, InjectedFault};
use crate::error::CellError;
use crate::run::CycleRecord;

/// What an observer is told when a run starts (after the start pose and the bias, before
/// the first cycle).
pub struct RunStart<'a> {
    /// What the run is: its task's name, backend, phases and rate (the recording's header).
    pub info: &'a fmc_record::RunInfo,
    /// The backend.
    pub backend: Backend,
    /// The number of cycles the run lasts unless it stops first.
    pub cycles: u64,
    /// The ground truth of a simulated world (`None` on hardware): an experiment sets its
    /// hand pushes here ([`GroundTruth::set_hand`]).
    pub truth: Option<&'a mut dyn GroundTruth>,
}

/// What an observer may do before a cycle: read and steer the controller (its
/// references, a stop request), inject a fault, act on a simulated world.
pub struct BeforeCycle<'a> {
    /// The cycle, from 0.
    pub k: u64,
    /// Its time from the start of the run, s.
    pub t: f64,
    /// The controller about to step.
    pub controller: &'a mut dyn TaskController,
    /// The ground truth of a simulated world (`None` on hardware).
    pub truth: Option<&'a mut dyn GroundTruth>,
    pub(crate) inject: Option<&'a mut crate::backend::Injector>,
}

impl BeforeCycle<'_> {
    /// Injects `fault` into the cell's simulated devices now; `false` when this backend
    /// cannot inject it (or the cell is hardware).
    pub fn inject(&mut self, fault: InjectedFault) -> bool {
        self.inject.as_mut().is_some_and(|f| f(fault))
    }

    /// Requests a safe stop: the controller's supervisor latches `reason` and this cycle
    /// sends the hold.
    pub fn request_stop(&mut self, reason: StopReason) -> StopReason {
        self.controller.request_stop(reason)
    }
}

/// What an observer sees after a completed cycle.
pub struct AfterCycle<'a> {
    /// The cycle, from 0.
    pub k: u64,
    /// Its time from the start of the run, s.
    pub t: f64,
    /// What the controller's step did.
    pub report: &'a CycleReport,
    /// The cycle's record (as [`crate::CellRun::records`] keeps it).
    pub record: &'a CycleRecord,
    /// The newest raw sensor sample (sensor frame, unbiased), if the pipeline has one.
    pub raw: Option<&'a WrenchSample>,
    /// The controller after its step.
    pub controller: &'a dyn TaskController,
    /// The ground truth of a simulated world (`None` on hardware).
    pub truth: Option<&'a dyn GroundTruth>,
    /// How long the step took on the cell's clock, s.
    pub busy_s: f64,
}

/// What an observer is told when the run ends (the loop has ended; the arm holds).
pub struct RunEnd<'a> {
    /// Why it stopped early, if it did.
    pub stop: Option<StopReason>,
    /// The cycle in which it stopped.
    pub stop_cycle: Option<u64>,
    /// Every completed cycle.
    pub records: &'a [CycleRecord],
}

/// A hook into the one closed loop. Every method has a default that does nothing.
pub trait RunObserver {
    /// The run starts.
    ///
    /// # Errors
    /// A [`CellError`] refuses the run: nothing has moved in the loop yet; the observers
    /// started before this one are dropped unfinished.
    fn on_start(&mut self, _start: &mut RunStart<'_>) -> Result<(), CellError> {
        Ok(())
    }
    /// Before cycle `cycle.k` (the controller has not stepped yet).
    fn before_cycle(&mut self, _cycle: &mut BeforeCycle<'_>) {}
    /// After a completed cycle (not called for the cycle that stops).
    fn after_cycle(&mut self, _cycle: &AfterCycle<'_>) {}
    /// The run has ended (completed or stopped).
    ///
    /// # Errors
    /// A [`CellError`] fails the run (a recording that cannot be finished, modules that
    /// refuse to stop).
    fn on_stop(&mut self, _end: &RunEnd<'_>) -> Result<(), CellError> {
        Ok(())
    }
}

/// A closure is an observer of the cycles before they step (an experiment's action).
impl<F: FnMut(&mut BeforeCycle<'_>)> RunObserver for F {
    fn before_cycle(&mut self, cycle: &mut BeforeCycle<'_>) {
        self(cycle);
    }
}

/// The faults scheduled on a simulated cell ([`crate::Cell::schedule_fault`]), injected at
/// the start of their cycle.
pub(crate) struct FaultSchedule<'a>(pub &'a [(u64, InjectedFault)]);

impl RunObserver for FaultSchedule<'_> {
    fn before_cycle(&mut self, cycle: &mut BeforeCycle<'_>) {
        let k = cycle.k;
        for (_, f) in self.0.iter().filter(|(c, _)| *c == k) {
            if !cycle.inject(*f) {
                tracing::warn!(fault = f.name(), "this backend cannot inject the fault");
            }
        }
    }
}

/// Keeps a simulated cell to the wall clock (a live view sees it at its real speed):
/// cycle `k` starts no earlier than `k` periods after the first.
#[derive(Default)]
pub(crate) struct WallPacing {
    start: Option<Instant>,
}

impl RunObserver for WallPacing {
    fn on_start(&mut self, _: &mut RunStart<'_>) -> Result<(), CellError> {
        self.start = Some(Instant::now());
        Ok(())
    }
    fn before_cycle(&mut self, cycle: &mut BeforeCycle<'_>) {
        if let Some(w) = self.start {
            let due = w + Duration::from_secs_f64(cycle.t);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
    }
}

/// One cycle as the recorder and the live view take it.
pub(crate) fn sample(c: &AfterCycle<'_>, dt: f64) -> fmc_record::CycleSample {
    let rep = c.report;
    let mut s = fmc_record::CycleSample::new(c.k, c.t);
    s.phase = u16::try_from(c.record.phase).unwrap_or(u16::MAX);
    s.wrench = core::array::from_fn(|i| rep.wrench[i]);
    if let Some(r) = c.raw {
        let w = r.wrench.to_vector();
        s.wrench_sensor = core::array::from_fn(|i| w[i]);
    }
    let p = rep.pose.translation;
    s.position_m = [p.x, p.y, p.z];
    let q = fmc_math::nalgebra::UnitQuaternion::from_rotation_matrix(&rep.pose.rotation);
    s.orientation = [q.i, q.j, q.k, q.w];
    s.du = core::array::from_fn(|i| rep.du[i]);
    let tw = rep.du / dt;
    s.twist = core::array::from_fn(|i| tw[i]);
    s.reference_n = c.record.reference;
    s.normal_force_n = c.record.normal_force;
    if let Some(tp) = c.truth.map(GroundTruth::tool_position) {
        s.true_position_m = [tp.x, tp.y, tp.z];
    }
    s.set_joints(c.controller.commanded(), c.controller.measured());
    s.held = rep.held;
    s.busy_s = c.busy_s;
    s
}

/// Every cycle to an MCAP file (`docs/recording.md`); the summary once finished.
pub(crate) struct Recording {
    pub(crate) recorder: Option<fmc_record::Recorder>,
    pub(crate) dt: f64,
    pub(crate) summary: Option<fmc_record::RecordingSummary>,
}

impl RunObserver for Recording {
    fn after_cycle(&mut self, c: &AfterCycle<'_>) {
        if let Some(r) = &self.recorder {
            r.record(&sample(c, self.dt));
        }
    }
    fn on_stop(&mut self, end: &RunEnd<'_>) -> Result<(), CellError> {
        if let Some(r) = self.recorder.take() {
            self.summary = Some(
                r.finish(end.stop.map(|r| r.code()))
                    .map_err(CellError::Record)?,
            );
        }
        Ok(())
    }
}

/// Every cycle served over the Foxglove WebSocket protocol; the summary once finished.
pub(crate) struct Live {
    pub(crate) server: Option<fmc_live::LiveServer>,
    pub(crate) dt: f64,
    pub(crate) summary: Option<fmc_live::LiveSummary>,
}

impl RunObserver for Live {
    fn after_cycle(&mut self, c: &AfterCycle<'_>) {
        if let Some(l) = &self.server {
            l.publish(&sample(c, self.dt));
        }
    }
    fn on_stop(&mut self, end: &RunEnd<'_>) -> Result<(), CellError> {
        if let Some(l) = self.server.take() {
            self.summary = Some(
                l.finish(end.stop.map(|r| r.code()))
                    .map_err(CellError::Live)?,
            );
        }
        Ok(())
    }
}

/// A hand push on a simulated world: the wrench on the tool (base frame, N / N·m) at time
/// `t`, s from the start of the run, and the tool pose.
pub type HandPush = Box<dyn FnMut(f64, &Pose) -> Vector6<f64> + Send>;

/// An observer that stops the run as soon as `signal` is raised: a requested stop
/// ([`StopReason::Requested`]: the controller holds its last safe command and the loop
/// ends, the recording and the live view closed whole), on every backend. With
/// `fmc_rt::termination()` it gives SIGINT / SIGTERM / SIGHUP that meaning, as `fmc run`
/// does; with a `StopSignal` raised by hand it is another thread's stop button.
#[derive(Debug, Clone)]
pub struct StopOnRequest {
    signal: fmc_rt::StopSignal,
}

impl StopOnRequest {
    /// Polls `signal` before every cycle.
    pub fn new(signal: fmc_rt::StopSignal) -> StopOnRequest {
        StopOnRequest { signal }
    }

    /// Why the signal was raised, if it was.
    pub fn raised(&self) -> Option<fmc_rt::StopCause> {
        self.signal.raised()
    }
}

impl RunObserver for StopOnRequest {
    fn before_cycle(&mut self, cycle: &mut BeforeCycle<'_>) {
        if self.signal.raised().is_some() {
            cycle.request_stop(StopReason::Requested);
        }
    }
}

/// The stop requests of a hardware cell's loop: the cell's and the process's stop signals
/// polled before every cycle; a raised one stops the run ([`StopReason::Requested`]: the
/// controller holds, and the loop ends the arm's motion guard holding).
pub(crate) struct StopOnSignal {
    signal: fmc_rt::StopSignal,
}

impl StopOnSignal {
    /// Polls `signal` (the cell's) and the process's (installed by the arm's guard).
    pub(crate) fn new(signal: fmc_rt::StopSignal) -> StopOnSignal {
        StopOnSignal { signal }
    }
}

impl RunObserver for StopOnSignal {
    fn before_cycle(&mut self, cycle: &mut BeforeCycle<'_>) {
        if let Some(cause) = crate::backend::hardware::stop_requested(&self.signal) {
            tracing::warn!(%cause, "stop requested");
            cycle.request_stop(StopReason::Requested);
        }
    }
}
