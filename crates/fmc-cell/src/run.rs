//! Running a task on a cell, and the one closed loop of fmc ([`Cell::run_controller`]):
//! any [`TaskController`] — the task's law (figure 4-17 phases around a force law) in the
//! position-based controller, a torque-level task, or an experiment's own law — with the
//! cell's resolver and supervisor, paced by the cell's clock, every cycle recorded, with
//! observers ([`RunObserver`]) hooked into every cycle.

use std::ops::ControlFlow;
use std::time::Duration;

use fmc_control::{CycleStats, LoopRunner, SafetyLimits, StopReason, TaskController};
use fmc_devices::{Clock as _, ErrorKind, PipelineStats};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_task::Task;

use crate::cell::{Backend, Cell, GroundTruth};
use crate::check::TaskControl;
use crate::error::CellError;
use crate::metrics::{
    ContactMetrics, MotionMetrics, force_phases, motion_metrics, run_metrics, task_metrics,
};
use crate::observe::{AfterCycle, BeforeCycle, RunEnd, RunObserver, RunStart};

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
    /// The task's name.
    pub task: String,
    /// The cell's name.
    pub cell: String,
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

/// A number of a run that must be finite to be reported ([`CellRun::non_finite`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunQuantity {
    /// A metric, by its key ([`ContactMetrics::pairs`], [`MotionMetrics::pairs`]).
    Metric(&'static str),
    /// A loop statistic (`mean_period_s`, ..., `wall_s`).
    LoopStatistic(&'static str),
}

impl core::fmt::Display for RunQuantity {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RunQuantity::Metric(k) => write!(f, "the metric {k}"),
            RunQuantity::LoopStatistic(k) => write!(f, "the loop statistic {k}"),
        }
    }
}

/// The columns of [`CellRun::csv`].
pub const CSV_HEADER: &str = "t_s,force_N,reference_N,z_m,x_m,y_m,phase_index";

impl CellRun {
    /// The first number of the run's report that is not finite, and which (every metric,
    /// then the loop statistics and the wall time; a stop's value and limit are not
    /// numbers when a device fault has none, and are not counted): a run whose report
    /// would hold one is out of the range where its computation means anything.
    pub fn non_finite(&self) -> Option<(RunQuantity, f64)> {
        let metrics = self.metrics.pairs().into_iter().chain(self.motion.pairs());
        for (k, v) in metrics {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Some((RunQuantity::Metric(k), v));
            }
        }
        let l = &self.loop_stats;
        [
            ("mean_period_s", l.mean_period_s),
            ("max_jitter_s", l.max_jitter_s),
            ("mean_busy_s", l.mean_busy_s),
            ("max_busy_s", l.max_busy_s),
            ("wall_s", self.wall_s),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(k, v)| (RunQuantity::LoopStatistic(k), v))
    }

    /// The time series as CSV ([`CSV_HEADER`]: the true normal force, its reference, the
    /// tool position, the phase counted from 0 as [`CellRun::phases`]), one line per
    /// cycle, numbers as [`fmc_math::text::num`] prints them.
    pub fn csv(&self) -> String {
        use fmc_math::text::num;
        let mut s = format!("{CSV_HEADER}\n");
        for r in &self.records {
            s.push_str(&format!(
                "{},{},{},{},{},{},{}\n",
                num(r.t),
                num(r.normal_force),
                num(r.reference),
                num(r.position.z),
                num(r.position.x),
                num(r.position.y),
                r.phase
            ));
        }
        s
    }

    /// Writes [`CellRun::csv`] to `path`, whole or not at all
    /// ([`fmc_math::files::write_atomic`]).
    ///
    /// # Errors
    /// [`CellError::Io`] if the file cannot be written.
    pub fn write_csv(&self, path: &std::path::Path) -> Result<(), CellError> {
        fmc_math::files::write_atomic(path, self.csv().as_bytes()).map_err(|e| CellError::Io {
            path: path.to_path_buf(),
            source: e,
        })
    }
}

/// The run's report (`fmc run --json`, without its `schema`): the task, backend and cell,
/// the metrics ([`ContactMetrics`] and [`MotionMetrics`] in one map, with `force_phases`,
/// `contact_made`, and `rms_error_N` null for a task without a force phase: it has no
/// reference to err from), the phases, the stop (code, message, axis, value, limit and
/// cycle; null numbers where a stop has none), the loop and sensor counters, the wall
/// time and the recording.
impl serde::Serialize for CellRun {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let l = &self.loop_stats;
        let n = &self.sensor_stats;
        let mut m = s.serialize_map(Some(14))?;
        m.serialize_entry("task", &self.task)?;
        m.serialize_entry("backend", self.backend)?;
        m.serialize_entry("cell", &self.cell)?;
        m.serialize_entry("metrics", &RunMetrics(self))?;
        m.serialize_entry("phases", &self.phases)?;
        m.serialize_entry("stop_detail", &self.stop.map(|r| format!("{r:?}")))?;
        m.serialize_entry(
            "stop",
            &self.stop.map(|r| {
                let d = r.detail();
                StopJson {
                    code: r.code(),
                    message: r.to_string(),
                    axis: d.axis,
                    value: d.value.is_finite().then_some(d.value),
                    limit: d.limit.is_finite().then_some(d.limit),
                    cycle: self.stop_cycle,
                }
            }),
        )?;
        m.serialize_entry("hold_failed", &self.hold_failed.map(|k| k.to_string()))?;
        m.serialize_entry(
            "loop",
            &LoopJson {
                cycles: l.cycles,
                overruns: l.overruns,
                mean_period_s: l.mean_period_s,
                max_jitter_s: l.max_jitter_s,
                mean_busy_s: l.mean_busy_s,
                max_busy_s: l.max_busy_s,
            },
        )?;
        m.serialize_entry(
            "sensor",
            &SensorJson {
                delivered: n.delivered,
                repeated: n.repeated,
                stale: n.stale,
                saturated: n.saturated,
                sensor_errors: n.sensor_errors,
            },
        )?;
        m.serialize_entry("wall_s", &self.wall_s)?;
        m.serialize_entry(
            "recording",
            &self.recording.as_ref().map(|r| RecordingJson {
                file: r.path.display().to_string(),
                cycles: r.cycles,
                dropped: r.dropped,
                messages: r.messages,
            }),
        )?;
        m.end()
    }
}

/// The metrics map of a run's report.
struct RunMetrics<'a>(&'a CellRun);

impl serde::Serialize for RunMetrics<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let run = self.0;
        let no_force = run.force_phases.is_empty();
        let mut m = s.serialize_map(None)?;
        for (k, v) in run.metrics.pairs() {
            let v = if no_force && k == "rms_error_N" {
                None
            } else {
                v
            };
            m.serialize_entry(k, &v)?;
        }
        m.serialize_entry("stopped", &run.metrics.stopped)?;
        for (k, v) in run.motion.pairs() {
            m.serialize_entry(k, &v)?;
        }
        m.serialize_entry("force_phases", &run.force_phases)?;
        m.serialize_entry("contact_made", &run.contact_made)?;
        m.end()
    }
}

#[derive(serde::Serialize)]
struct StopJson {
    code: &'static str,
    message: String,
    axis: &'static str,
    value: Option<f64>,
    limit: Option<f64>,
    cycle: Option<u64>,
}

#[derive(serde::Serialize)]
struct LoopJson {
    cycles: u64,
    overruns: u64,
    mean_period_s: f64,
    max_jitter_s: f64,
    mean_busy_s: f64,
    max_busy_s: f64,
}

#[derive(serde::Serialize)]
struct SensorJson {
    delivered: u64,
    repeated: u64,
    stale: u64,
    saturated: u64,
    sensor_errors: u64,
}

#[derive(serde::Serialize)]
struct RecordingJson {
    file: String,
    cycles: u64,
    dropped: u64,
    messages: u64,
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
    /// Runs `task` on this cell: checks it ([`Cell::check`]: the same refusals), prepares
    /// the cell (start pose, bias), then runs the task's law at the task's rate for its
    /// duration or until a safe stop.
    ///
    /// # Errors
    /// [`CellError::Refused`] for a task the check refuses; [`CellError`] if the cell
    /// cannot be prepared or time cannot advance; a safe stop is not an error (it is in [`CellRun::stop`]).
    pub fn run(&mut self, task: &Task) -> Result<CellRun, CellError> {
        self.run_observed(task, &RunOptions::default(), &mut [])
    }

    /// As [`Cell::run`], recorded and paced as `options` says.
    ///
    /// # Errors
    /// As [`Cell::run`]; [`CellError::Record`] when the recording cannot be written or a
    /// real-time setting fails under [`fmc_rt::RtPolicy::Enforce`]. A run that fails
    /// leaves no recording.
    pub fn run_with(&mut self, task: &Task, options: &RunOptions) -> Result<CellRun, CellError> {
        self.run_observed(task, options, &mut [])
    }

    /// As [`Cell::run_with`], with `observers` hooked into the loop after the cell's own
    /// ([`RunObserver`]: they see every cycle, may change references, request a stop or
    /// act on a simulated world).
    ///
    /// # Errors
    /// As [`Cell::run_with`], and an observer's error.
    pub fn run_observed(
        &mut self,
        task: &Task,
        options: &RunOptions,
        observers: &mut [&mut dyn RunObserver],
    ) -> Result<CellRun, CellError> {
        // The check's refusals are the run's, and its controller the one that runs.
        let (check, control) = self.checked(task)?;
        let plan = LoopPlan::for_task(task);
        match control {
            TaskControl::Position(mut ctl) => {
                self.task_run(task, &mut *ctl, check.limits, &plan, options, observers)
            }
            TaskControl::Torque(mut ctl) => {
                self.task_run(task, &mut *ctl, check.limits, &plan, options, observers)
            }
        }
    }

    /// The one loop under a task's run, and the task's metrics of what it recorded.
    fn task_run<C: TaskController>(
        &mut self,
        task: &Task,
        ctl: &mut C,
        limits: SafetyLimits,
        plan: &LoopPlan,
        options: &RunOptions,
        observers: &mut [&mut dyn RunObserver],
    ) -> Result<CellRun, CellError> {
        let run = self.run_controller(ctl, plan, options, observers)?;
        let forcing = force_phases(task);
        let (mut metrics, motion, contact_made) = if run.before_first_cycle {
            // Nothing moved: the peak is the load the stop saw.
            let m = task_metrics(task, &[], None, run.stop);
            (m, MotionMetrics::default(), run.stop_force_n > 0.0)
        } else {
            let m = run_metrics(task, &run.records, ctl.contact_time(), run.stop);
            let motion = motion_metrics(task, &run.records);
            (m, motion, ctl.contact_time().is_some())
        };
        metrics.peak_force_n = metrics.peak_force_n.max(run.stop_force_n);
        Ok(CellRun {
            task: task.name.clone(),
            cell: self.spec.name.clone(),
            backend: run.backend.name(),
            force_phases: forcing.iter().map(|&i| plan.phases[i].clone()).collect(),
            contact_made: (!forcing.is_empty()).then_some(contact_made),
            final_joints: run.final_joints,
            phases: plan.phases.clone(),
            limits,
            records: run.records,
            metrics,
            motion,
            stop: run.stop,
            stop_cycle: run.stop_cycle,
            hold_failed: run.hold_failed,
            loop_stats: run.loop_stats,
            sensor_stats: run.sensor_stats,
            wall_s: run.wall_s,
            recording: run.recording,
            realtime: run.realtime,
            live: run.live,
        })
    }

    /// The one closed loop of fmc: prepares the cell (start pose, bias; a sensor loaded at
    /// the bias stops the run before its first cycle), then runs `ctl` for `plan.cycles`
    /// cycles or until a safe stop — one [`TaskController::step`] per cycle, paced by the
    /// cell's clock (simulated time on simulated cells), every cycle recorded — with the
    /// cell's own observers (the motion guard of a hardware cell, the scheduled faults,
    /// the recorder, the live view and wall-clock pacing `options` ask for) and then
    /// `observers`. Every task run ([`Cell::run`]) and every experiment of the thesis's
    /// reproduction runs here.
    ///
    /// # Errors
    /// [`CellError`] if the cell cannot be prepared, the real-time settings, the recorder
    /// or the live view cannot start, time cannot advance, an observer refuses, or the
    /// modules of a completed hardware run do not stop.
    pub fn run_controller<C: TaskController>(
        &mut self,
        ctl: &mut C,
        plan: &LoopPlan,
        options: &RunOptions,
        observers: &mut [&mut dyn RunObserver],
    ) -> Result<LoopRun, CellError> {
        // A hardware cell's arm is guarded for the move to the start pose and for the loop
        // (each ends its guard holding); an error on the way halts the modules.
        let run = self.run_guarded(ctl, plan, options, observers);
        if run.is_err()
            && let Err(e) = self.arm.unguard(false)
        {
            tracing::error!(error = %e, "halting the modules after a failed run");
        }
        run
    }

    fn run_guarded<C: TaskController>(
        &mut self,
        ctl: &mut C,
        plan: &LoopPlan,
        options: &RunOptions,
        observers: &mut [&mut dyn RunObserver],
    ) -> Result<LoopRun, CellError> {
        let wall = std::time::Instant::now();
        let d = plan.normal;
        if let Some(r) = self.prepare_checked(Duration::from_secs(60))? {
            // A stop before the first cycle (loaded at bias, or a stop requested during the
            // move to the start pose): nothing moves. The load is the true one (simulated
            // worlds) or the reading the stop names.
            tracing::warn!(reason = %r, "safe stop before the first cycle");
            let load = match &self.truth {
                Some(w) => w.contact_force().norm().max(w.contact_force().dot(&-d)),
                None => r.detail().value.abs(),
            };
            return Ok(LoopRun {
                backend: self.backend,
                records: Vec::new(),
                stop: Some(r),
                stop_cycle: Some(0),
                stop_force_n: load,
                before_first_cycle: true,
                final_joints: self.start_q.clone(),
                hold_failed: None,
                loop_stats: CycleStats::default(),
                sensor_stats: self.ft.stats(),
                wall_s: wall.elapsed().as_secs_f64(),
                recording: None,
                realtime: None,
                live: None,
            });
        }
        if let Some(t) = self.truth.as_mut() {
            t.begin_run();
        }
        let realtime = self.apply_realtime(options)?;
        let info = fmc_record::RunInfo {
            task: plan.name.clone(),
            backend: self.backend.name().into(),
            phases: plan.phases.clone(),
            rate_hz: plan.rate_hz,
        };
        let dt = 1.0 / plan.rate_hz;
        let mut recording = crate::observe::Recording {
            recorder: match &options.record {
                None => None,
                Some(path) => Some(
                    fmc_record::Recorder::create(
                        path,
                        &info,
                        if options.record_queue == 0 {
                            4096
                        } else {
                            options.record_queue
                        },
                    )
                    .map_err(CellError::Record)?,
                ),
            },
            dt,
            summary: None,
        };
        let mut live = crate::observe::Live {
            server: match &options.live {
                None => None,
                Some(cfg) => Some(start_live(cfg, &info)?),
            },
            dt,
            summary: None,
        };
        // A simulated cell served live keeps to the wall clock.
        let mut pacing = (live.server.is_some() && self.backend != Backend::Hardware)
            .then(crate::observe::WallPacing::default);
        // A hardware cell's loop runs under its arm's motion guard (the loop's exchanges
        // refresh the watchdog), a stop signal polled each cycle.
        self.arm.guard()?;
        let mut guard = self
            .arm
            .is_hardware()
            .then(|| crate::observe::StopOnSignal::new(self.stop.clone()));
        let mut runner = LoopRunner::new(plan.rate_hz)?;
        let mut records = Vec::with_capacity(usize::try_from(plan.cycles).unwrap_or(0));
        let mut stop = None;
        let mut stop_cycle = None;
        let mut stop_force: f64 = 0.0;
        let Cell {
            ft,
            arm,
            pacer,
            truth,
            inject,
            scheduled,
            clock,
            backend,
            ..
        } = self;
        let mut faults = crate::observe::FaultSchedule(scheduled);
        let mut own: Vec<&mut dyn RunObserver> = Vec::with_capacity(5);
        if let Some(p) = pacing.as_mut() {
            own.push(p);
        }
        if let Some(g) = guard.as_mut() {
            own.push(g);
        }
        own.push(&mut faults);
        own.push(&mut recording);
        own.push(&mut live);
        {
            let mut start = RunStart {
                info: &info,
                backend: *backend,
                cycles: plan.cycles,
                truth: truth.as_deref_mut().map(|t| t as &mut dyn GroundTruth),
            };
            each(&mut own, observers, |o| o.on_start(&mut start))?;
        }
        let ran = runner.run(pacer, plan.cycles, |k, t| {
            {
                let mut before = BeforeCycle {
                    k,
                    t,
                    controller: ctl,
                    truth: truth.as_deref_mut().map(|t| t as &mut dyn GroundTruth),
                    inject: inject.as_mut(),
                };
                let _ = each(&mut own, observers, |o| {
                    o.before_cycle(&mut before);
                    Ok(())
                });
            }
            let started = clock.now();
            let stepped = ctl.step(ft, arm);
            let busy_s = clock.now().saturating_duration_since(started).as_secs_f64();
            match stepped {
                Ok(rep) => {
                    let (normal_force, position) = match truth {
                        Some(w) => (-w.contact_force().dot(&d), w.tool_position()),
                        None => (
                            -Vector3::new(rep.wrench[0], rep.wrench[1], rep.wrench[2]).dot(&d),
                            rep.pose.translation,
                        ),
                    };
                    let record = CycleRecord {
                        t,
                        measured: rep.wrench,
                        normal_force,
                        reference: ctl.force_reference(),
                        position,
                        commanded: rep.pose.translation,
                        du: rep.du,
                        phase: ctl.phase(),
                    };
                    let after = AfterCycle {
                        k,
                        t,
                        report: &rep,
                        record: &record,
                        raw: ft.last_raw(),
                        controller: ctl,
                        truth: truth.as_deref().map(|t| t as &dyn GroundTruth),
                        busy_s,
                    };
                    let _ = each(&mut own, observers, |o| {
                        o.after_cycle(&after);
                        Ok(())
                    });
                    records.push(record);
                    ControlFlow::Continue(())
                }
                Err(r) => {
                    stop = Some(r);
                    stop_cycle = Some(k);
                    // The true normal force at the stop (the value that made it, on a
                    // simulated world), for the peak.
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
        // The modules are held and the watchdog off before the observers finish (a
        // recording's flush may outlast the watchdog); a completed run whose modules do
        // not stop fails.
        if let Err(e) = arm.unguard(true) {
            tracing::error!(error = %e, "stopping the modules at the end of the run");
            if stop.is_none() {
                return Err(e);
            }
        }
        if let Some(r) = stop {
            tracing::warn!(reason = %r.code(), "safe stop");
        }
        // The reference as the law defines it at each cycle's time (known only once the
        // contact time is).
        for r in &mut records {
            r.reference = ctl.force_reference_at(r.t);
        }
        let end = RunEnd {
            stop,
            stop_cycle,
            records: &records,
        };
        each(&mut own, observers, |o| o.on_stop(&end))?;
        drop(own);
        Ok(LoopRun {
            backend: self.backend,
            records,
            stop,
            stop_cycle,
            stop_force_n: stop_force,
            before_first_cycle: false,
            final_joints: ctl.measured().to_vec(),
            hold_failed: ctl.safe_stop_error(),
            loop_stats: runner.stats(),
            sensor_stats: self.ft.stats(),
            wall_s: wall.elapsed().as_secs_f64(),
            recording: recording.summary,
            realtime,
            live: live.summary,
        })
    }

    /// Applies the real-time settings `options` (or the cell file) ask for: on a hardware
    /// cell the thread's settings and the deadline pacer; a simulated cell runs on
    /// simulated time, and ignores them.
    fn apply_realtime(
        &mut self,
        options: &RunOptions,
    ) -> Result<Option<fmc_rt::RtReport>, CellError> {
        match options.realtime.as_ref().or(self.spec.realtime.as_ref()) {
            None => Ok(None),
            Some(_) if self.backend != Backend::Hardware => {
                tracing::info!(
                    backend = self.backend.name(),
                    "real-time settings apply to hardware cells; a simulated cell runs on simulated time"
                );
                Ok(None)
            }
            Some(cfg) => {
                let report = fmc_rt::apply(cfg)?;
                // The deadline pacer keeps the cell's wall clock (its origin), so the
                // sensor's staleness and the loop's timestamps stay on one time base.
                let wall = match &self.clock {
                    fmc_devices::AnyClock::Wall(w) => *w,
                    other => fmc_devices::WallClock::with_origin(
                        std::time::Instant::now() - other.now().as_duration(),
                    ),
                };
                self.pacer = Box::new(crate::erased::Erased(fmc_rt::DeadlinePacer::new(
                    wall,
                    cfg.spin_margin,
                )));
                tracing::info!(?report, "real-time settings");
                Ok(Some(report))
            }
        }
    }
}

/// What the one loop runs: the name, phases and rate a recording is headed with, how many
/// cycles, and the contact normal of its force measures.
#[derive(Debug, Clone)]
pub struct LoopPlan {
    /// The run's name (the task's).
    pub name: String,
    /// The names of the phases (then `done`), indexed by [`CycleRecord::phase`].
    pub phases: Vec<String>,
    /// The control rate, Hz.
    pub rate_hz: f64,
    /// The number of cycles, unless a safe stop ends the run first.
    pub cycles: u64,
    /// The approach direction `d` (unit, base frame): a record's normal force is the
    /// force along `−d`.
    pub normal: Vector3<f64>,
}

impl LoopPlan {
    /// The plan of a task's run: its name, phases, rate, `duration × rate` cycles and
    /// approach direction.
    pub fn for_task(task: &Task) -> LoopPlan {
        let mut phases: Vec<String> = task.phases.iter().map(|p| p.name.clone()).collect();
        phases.push("done".into());
        LoopPlan {
            name: task.name.clone(),
            phases,
            rate_hz: task.rate_hz,
            cycles: (task.duration * task.rate_hz).round() as u64,
            normal: task.approach_direction,
        }
    }
}

/// What [`Cell::run_controller`] returns: the records and how the loop ended, before any
/// task's metrics.
#[derive(Debug, Clone)]
pub struct LoopRun {
    /// The backend it ran on.
    pub backend: Backend,
    /// One record per completed cycle.
    pub records: Vec<CycleRecord>,
    /// Why it stopped early, if it did.
    pub stop: Option<StopReason>,
    /// The cycle (0-based) in which it stopped (`Some(0)` with no records for a stop
    /// before the first cycle).
    pub stop_cycle: Option<u64>,
    /// The normal force at the stop, N: the true one on a simulated world (0 on hardware);
    /// for a stop before the first cycle, the load the stop saw.
    pub stop_force_n: f64,
    /// Whether the run stopped before its first cycle (at the bias, or on a stop request
    /// during the move to the start pose).
    pub before_first_cycle: bool,
    /// The measured joints at the end, rad (m for a prismatic joint).
    pub final_joints: Vec<f64>,
    /// Why the safe-stop hold failed, if it did.
    pub hold_failed: Option<ErrorKind>,
    /// Loop statistics on the cell's clock.
    pub loop_stats: CycleStats,
    /// The sensor pipeline's counters.
    pub sensor_stats: PipelineStats,
    /// Wall time the run took, s.
    pub wall_s: f64,
    /// The recording, when the run was recorded.
    pub recording: Option<fmc_record::RecordingSummary>,
    /// What the real-time settings did, when asked for.
    pub realtime: Option<fmc_rt::RtReport>,
    /// What the live view served, when the run was live.
    pub live: Option<fmc_live::LiveSummary>,
}

/// Calls `f` on the cell's own observers, then on the caller's, stopping at the first
/// error.
fn each(
    own: &mut [&mut dyn RunObserver],
    theirs: &mut [&mut dyn RunObserver],
    mut f: impl FnMut(&mut dyn RunObserver) -> Result<(), CellError>,
) -> Result<(), CellError> {
    for o in own.iter_mut() {
        f(&mut **o)?;
    }
    for o in theirs.iter_mut() {
        f(&mut **o)?;
    }
    Ok(())
}

/// Starts the live view of a run and waits for a first subscriber as `config` says (a
/// run with none still starts).
fn start_live(
    config: &fmc_live::LiveConfig,
    info: &fmc_record::RunInfo,
) -> Result<fmc_live::LiveServer, CellError> {
    let live = fmc_live::LiveServer::start(config, info)?;
    if !config.wait_for_client.is_zero() {
        tracing::info!(url = %live.url(), wait = ?config.wait_for_client, "waiting for a live client");
        if !live.wait_for_subscriber(config.wait_for_client) {
            tracing::warn!(url = %live.url(), "no live client subscribed; the run starts");
        }
    }
    Ok(live)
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
