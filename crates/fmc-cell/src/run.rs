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
use fmc_devices::{Clock as _, ErrorKind, PipelineStats};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_task::Task;

use crate::cell::Cell;
use crate::error::CellError;
use crate::metrics::{
    ContactMetrics, MotionMetrics, force_phases, motion_metrics, run_metrics, task_metrics,
};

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
    /// The commanded tool position before this cycle's step, m (where the command stood
    /// when the cycle began; the servo follows it with a lag).
    pub commanded: Vector3<f64>,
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
    /// The force metrics: the contact transition and the peak over the whole record, the
    /// rest over the force-controlled phases ([`CellRun::force_phases`]).
    pub metrics: ContactMetrics,
    /// The motion metrics (every task): displacement, speed, path error, displacement
    /// under a push.
    pub motion: MotionMetrics,
    /// The names of the phases that control force, over which the force metrics are
    /// taken (empty: the task controls no force, and the metrics span the whole run).
    pub force_phases: Vec<String>,
    /// Whether the run made contact, for a task with a force phase (`None`: a task without
    /// one): `Some(false)` when the contact it is written for never came (the phase
    /// machine never detected it), which no force measure of the run can describe.
    pub contact_made: Option<bool>,
    /// The measured joint values at the end of the run, rad (m for a prismatic joint).
    pub final_joints: Vec<f64>,
    /// Why it stopped early, if it did ([`StopReason::detail`]: the axis, the value and
    /// the limit).
    pub stop: Option<StopReason>,
    /// The control cycle (0-based) in which it stopped: `Some(0)` with no records for a
    /// stop at the bias, before the first cycle.
    pub stop_cycle: Option<u64>,

    /// Why the safe-stop hold failed, if it did (the arm may not be holding).
    pub hold_failed: Option<ErrorKind>,
    /// Loop statistics on the cell's clock.
    pub loop_stats: CycleStats,
    /// The sensor pipeline's counters.
    pub sensor_stats: PipelineStats,
    /// Wall time the run took, s.
    pub wall_s: f64,
    /// The recording, when the run was recorded ([`RunOptions::record`]).
    pub recording: Option<fmc_record::RecordingSummary>,
    /// What the real-time settings did, when asked for ([`RunOptions::realtime`]).
    pub realtime: Option<fmc_rt::RtReport>,
    /// What the live view served, when the run was live ([`RunOptions::live`]).
    pub live: Option<fmc_live::LiveSummary>,
}

/// How to run a task beyond the task and the cell ([`Cell::run_with`]).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Record every cycle to this MCAP file (`docs/recording.md`).
    pub record: Option<std::path::PathBuf>,
    /// The recorder's queue, cycles (0: 4096).
    pub record_queue: usize,
    /// Real-time settings for the loop's thread and its pacer (`fmc_rt`): on a hardware
    /// cell, applied before the first cycle, and the cell's wall-clock pacer replaced by
    /// [`fmc_rt::DeadlinePacer`]; on a simulated cell (simulated time) noted and ignored.
    pub realtime: Option<fmc_rt::RtConfig>,
    /// Serve the run live over the Foxglove WebSocket protocol (`fmc_live`; the
    /// recording's channels as they happen, `docs/recording.md`). The run first waits up
    /// to [`fmc_live::LiveConfig::wait_for_client`] for a client to subscribe; a simulated
    /// cell (sim, hil) is then paced in wall-clock time, one cycle per period, so that a
    /// viewer sees it at its real speed.
    pub live: Option<fmc_live::LiveConfig>,
}

impl Cell {
    /// Runs `task` on this cell: prepares the cell (start pose, bias), then runs the
    /// task's law at the task's rate for its duration or until a safe stop.
    ///
    /// # Errors
    /// [`CellError`] if the cell cannot be prepared, the task does not fit the cell, or
    /// time cannot advance; a safe stop is not an error (it is in [`CellRun::stop`]).
    pub fn run(&mut self, task: &Task) -> Result<CellRun, CellError> {
        run_task(self, task, &RunOptions::default())
    }

    /// As [`Cell::run`], recorded and paced as `options` says.
    ///
    /// # Errors
    /// As [`Cell::run`]; [`CellError::Task`] when the recording cannot be written or a
    /// real-time setting fails under [`fmc_rt::RtPolicy::Enforce`]. A run that fails
    /// leaves no recording.
    pub fn run_with(&mut self, task: &Task, options: &RunOptions) -> Result<CellRun, CellError> {
        run_task(self, task, options)
    }
}

/// One cycle as the recorder takes it.
#[allow(clippy::too_many_arguments)]
fn sample(
    k: u64,
    t: f64,
    rep: &fmc_control::CycleReport,
    raw: Option<&fmc_devices::WrenchSample>,
    ctl: &Controller,
    normal_force: f64,
    truth: Option<Vector3<f64>>,
    dt: f64,
    busy_s: f64,
) -> fmc_record::CycleSample {
    let mut s = fmc_record::CycleSample::new(k, t);
    s.phase = u16::try_from(ctl.phase()).unwrap_or(u16::MAX);
    s.wrench = core::array::from_fn(|i| rep.wrench[i]);
    if let Some(r) = raw {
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
    s.reference_n = ctl.reference_now();
    s.normal_force_n = normal_force;
    if let Some(tp) = truth {
        s.true_position_m = [tp.x, tp.y, tp.z];
    }
    s.set_joints(ctl.commanded(), ctl.measured());
    s.held = rep.held;
    s.busy_s = busy_s;
    s
}

fn run_task(cell: &mut Cell, task: &Task, options: &RunOptions) -> Result<CellRun, CellError> {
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
    let mut phases: Vec<String> = task.phases.iter().map(|p| p.name.clone()).collect();
    phases.push("done".into());
    let d = task.approach_direction;
    if let Some(r) = cell.prepare_checked(Duration::from_secs(60))? {
        // A stop before the first cycle (loaded at bias, or a stop requested during the
        // move to the start pose): nothing moves. The peak is the true load (simulated
        // worlds) or the reading the stop names.
        tracing::warn!(reason = %r, "safe stop before the first cycle");
        let peak = match &cell.truth {
            Some(w) => w.contact_force().norm().max(w.contact_force().dot(&-d)),
            None => r.detail().value.abs(),
        };
        let mut metrics = task_metrics(task, &[], None, Some(r));
        metrics.peak_force_n = metrics.peak_force_n.max(peak);
        let forcing = force_phases(task);
        return Ok(CellRun {
            backend: cell.backend.name(),
            contact_made: (!forcing.is_empty()).then_some(peak > 0.0),
            force_phases: forcing.iter().map(|&i| phases[i].clone()).collect(),
            final_joints: cell.start_q().to_vec(),
            phases,
            limits,
            records: Vec::new(),
            metrics,
            motion: MotionMetrics::default(),
            stop: Some(r),
            stop_cycle: Some(0),
            hold_failed: None,
            loop_stats: CycleStats::default(),
            sensor_stats: cell.ft.stats(),
            wall_s: wall.elapsed().as_secs_f64(),
            recording: None,
            realtime: None,
            live: None,
        });
    }
    if let Some(t) = cell.truth.as_mut() {
        t.begin_run();
    }
    let realtime = match options.realtime.as_ref().or(cell.spec.realtime.as_ref()) {
        None => None,
        Some(_) if cell.backend != crate::cell::Backend::Hardware => {
            tracing::info!(
                backend = cell.backend.name(),
                "real-time settings apply to hardware cells; a simulated cell runs on simulated time"
            );
            None
        }
        Some(cfg) => {
            let report = fmc_rt::apply(cfg).map_err(|e| CellError::Task(e.to_string()))?;
            // The deadline pacer keeps the cell's wall clock (its origin), so the sensor's
            // staleness and the loop's timestamps stay on one time base.
            let wall = match &cell.clock {
                fmc_devices::AnyClock::Wall(w) => *w,
                other => fmc_devices::WallClock::with_origin(
                    std::time::Instant::now() - other.now().as_duration(),
                ),
            };
            cell.pacer = Box::new(crate::erased::Erased(fmc_rt::DeadlinePacer::new(
                wall,
                cfg.spin_margin,
            )));
            tracing::info!(?report, "real-time settings");
            Some(report)
        }
    };
    let recorder = match &options.record {
        None => None,
        Some(path) => Some(
            fmc_record::Recorder::create(
                path,
                &fmc_record::RunInfo {
                    task: task.name.clone(),
                    backend: cell.backend.name().into(),
                    phases: phases.clone(),
                    rate_hz: task.rate_hz,
                },
                if options.record_queue == 0 {
                    4096
                } else {
                    options.record_queue
                },
            )
            .map_err(|e| CellError::Task(e.to_string()))?,
        ),
    };
    let live = match &options.live {
        None => None,
        Some(cfg) => Some(start_live(
            cfg,
            &fmc_record::RunInfo {
                task: task.name.clone(),
                backend: cell.backend.name().into(),
                phases: phases.clone(),
                rate_hz: task.rate_hz,
            },
        )?),
    };
    // A simulated cell served live keeps to the wall clock: cycle k no earlier than k
    // periods after the first.
    let wall_start = (live.is_some() && cell.backend != crate::cell::Backend::Hardware)
        .then(std::time::Instant::now);
    let mut runner = LoopRunner::new(task.rate_hz)?;
    let cycles = (task.duration * task.rate_hz).round() as u64;
    let mut records = Vec::with_capacity(cycles as usize);
    let mut stop = None;
    let mut stop_cycle = None;
    let mut stop_force: f64 = 0.0;
    // A hardware cell's loop runs under a motion guard: the modules' comm watchdog armed
    // (the loop's exchanges refresh it), a stop signal polled each cycle, the joints held
    // at the end, halted if the loop fails or panics (the guard dropped unfinished).
    let mut guard = match &cell.guarded {
        Some(chain) => Some(
            fmc_powercube::guard::MotionGuard::new(chain.clone())
                .map_err(|e| CellError::device("arming the modules' watchdog", e))?,
        ),
        None => None,
    };
    if guard.is_some() {
        crate::backend::hardware::termination();
    }
    let Cell {
        ft,
        arm,
        pacer,
        truth,
        inject,
        scheduled,
        clock,
        stop: stop_signal,
        ..
    } = cell;
    let ran = runner.run(pacer, cycles, |k, t| {
        if let Some(w) = wall_start {
            let due = w + Duration::from_secs_f64(t);
            let now = std::time::Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        if let Some(g) = guard.as_mut() {
            if let Some(cause) = crate::backend::hardware::stop_requested(stop_signal) {
                tracing::warn!(%cause, "stop requested");
                ctl.request_stop();
            }
            // Between exchanges (a cycle longer than the refresh period).
            if let Err(e) = g.keep_alive() {
                tracing::warn!(error = %e, "watchdog refresh failed");
            }
        }
        for (_, f) in scheduled.iter().filter(|(c, _)| *c == k) {
            if let Some(inj) = inject.as_mut()
                && !inj(*f)
            {
                tracing::warn!(fault = f.name(), "this backend cannot inject the fault");
            }
        }
        // Losses of contact count in the contact phase: after the first contact, while a
        // force axis lies along the normal.
        ctl.set_contact_phase();
        let before = clock.now();
        let stepped = ctl.step(ft, arm);
        let busy_s = clock.now().saturating_duration_since(before).as_secs_f64();
        match stepped {
            Ok(rep) => {
                let (normal_force, position) = match truth {
                    Some(w) => (-w.contact_force().dot(&d), w.tool_position()),
                    None => (
                        -Vector3::new(rep.wrench[0], rep.wrench[1], rep.wrench[2]).dot(&d),
                        rep.pose.translation,
                    ),
                };
                if recorder.is_some() || live.is_some() {
                    let truth_p = truth.as_ref().map(|w| w.tool_position());
                    let s = sample(
                        k,
                        t,
                        &rep,
                        ft.last_raw(),
                        &ctl,
                        normal_force,
                        truth_p,
                        dt,
                        busy_s,
                    );
                    if let Some(rec) = &recorder {
                        rec.record(&s);
                    }
                    if let Some(l) = &live {
                        l.publish(&s);
                    }
                }
                records.push(CycleRecord {
                    t,
                    measured: rep.wrench,
                    normal_force,
                    reference: ctl.reference_now(),
                    position,
                    commanded: rep.pose.translation,
                    du: rep.du,
                    phase: ctl.phase(),
                });
                ControlFlow::Continue(())
            }
            Err(r) => {
                stop = Some(r);
                stop_cycle = Some(k);
                // The true normal force at the stop (the value that made it, on a simulated
                // world), for the peak.
                if let Some(w) = truth.as_ref() {
                    stop_force = -w.contact_force().dot(&d);
                }
                ControlFlow::Break(())
            }
        }
    });
    ran.map_err(|e| CellError::Device {
        what: "pacing the loop".into(),
        source: e,
    })?;
    if let Some(g) = guard.take() {
        // Velocity 0 (the servos hold), then the watchdog off; a module that refuses is
        // halted, and a run that completed then fails.
        if let Err(e) = g.finish() {
            tracing::error!(error = %e, "stopping the modules at the end of the run");
            if stop.is_none() {
                return Err(CellError::device("stopping the modules", e));
            }
        }
    }
    // The reference as the law defines it at each cycle's time (known only once the
    // contact time is).
    for r in &mut records {
        r.reference = ctl.reference_at(r.t);
    }
    let recording = match recorder {
        Some(rec) => Some(
            rec.finish(stop.map(|r| r.code()))
                .map_err(|e| CellError::Task(e.to_string()))?,
        ),
        None => None,
    };
    let live = match live {
        Some(l) => Some(
            l.finish(stop.map(|r| r.code()))
                .map_err(|e| CellError::Task(e.to_string()))?,
        ),
        None => None,
    };
    let mut metrics = run_metrics(task, &records, ctl.contact_time(), stop);
    metrics.peak_force_n = metrics.peak_force_n.max(stop_force);
    let motion = motion_metrics(task, &records);
    let forcing = force_phases(task);
    let contact_made = (!forcing.is_empty()).then_some(ctl.contact_time().is_some());
    if let Some(r) = stop {
        tracing::warn!(reason = %r.code(), "safe stop");
    }
    Ok(CellRun {
        backend: cell.backend.name(),
        force_phases: forcing.iter().map(|&i| phases[i].clone()).collect(),
        contact_made,
        final_joints: ctl.measured().to_vec(),
        phases,
        limits,
        records,
        metrics,
        motion,
        stop,
        stop_cycle,
        hold_failed: ctl.safe_stop_error(),
        loop_stats: runner.stats(),
        sensor_stats: cell.ft.stats(),
        wall_s: wall.elapsed().as_secs_f64(),
        recording,
        realtime,
        live,
    })
}

/// Starts the live view of a run and waits for a first subscriber as `config` says (a
/// run with none still starts).
fn start_live(
    config: &fmc_live::LiveConfig,
    info: &fmc_record::RunInfo,
) -> Result<fmc_live::LiveServer, CellError> {
    let live =
        fmc_live::LiveServer::start(config, info).map_err(|e| CellError::Task(e.to_string()))?;
    if !config.wait_for_client.is_zero() {
        tracing::info!(url = %live.url(), wait = ?config.wait_for_client, "waiting for a live client");
        if !live.wait_for_subscriber(config.wait_for_client) {
            tracing::warn!(url = %live.url(), "no live client subscribed; the run starts");
        }
    }
    Ok(live)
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
    /// Latches [`StopReason::Requested`]: the next step holds the arm and returns it.
    fn request_stop(&mut self) {
        match self {
            Self::Position(c) => {
                c.supervisor_mut().stop(StopReason::Requested);
            }
            // Torque-level tasks run on simulated plants only, which are not guarded.
            Self::Torque(_) => {}
        }
    }
    fn set_contact_phase(&mut self) {
        if let Self::Position(c) = self {
            let reference = c.law().reference_now();
            let on = c.law().contact_time().is_some() && reference > 0.0;
            c.supervisor_mut().set_contact_phase(on);
            c.supervisor_mut().set_contact_reference(reference);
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
    fn commanded(&self) -> &[f64] {
        match self {
            Self::Position(c) => c.commanded(),
            Self::Torque(c) => c.measured(),
        }
    }
    fn measured(&self) -> &[f64] {
        match self {
            Self::Position(c) => c.measured(),
            Self::Torque(c) => c.measured(),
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
