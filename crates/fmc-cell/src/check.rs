//! A task checked against a cell before it runs ([`Cell::check`]): every rule a run
//! refuses a task by — the rate, the start pose solved on the cell, the controller the run
//! builds (a torque-level task needs an arm that takes torques), every force reference
//! within the force limit that applies, the start inside the workspace — each refusal
//! naming the key it is about ([`TaskKey`]), and what the run will be supervised with
//! ([`TaskCheck`]).

use core::fmt;
use std::path::PathBuf;
use std::sync::Arc;

use fmc_control::{
    ControlError, PositionForceController, Resolver, SafetyLimits, Supervisor, TaskLaw,
    TorqueTaskController,
};
use fmc_math::Pose;
use fmc_math::nalgebra::Vector3;
use fmc_task::{AXIS_NAMES, AxisSpec, KeyPlaces, PhaseLaw, PlantFidelity, Si, StartPose, Task};
use thiserror::Error;

use crate::cell::Cell;
use crate::error::{CellError, StartError, TaskMismatch};
use crate::file::ArmSpec;

/// Where a refusal or a warning is: a key of the task file, a key of the cell file (or
/// preset), or the robot given instead of the task's.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum TaskKey {
    /// A key of the task file: its table as errors write it (`phase[1].axes.z`, `""` for
    /// the top level) and the key's names, the first the file has winning (`q` matches
    /// `q_deg`); no names: the table itself, or with `""` the file as a whole.
    Task {
        /// The table.
        table: String,
        /// The key's base names, in order of preference.
        keys: &'static [&'static str],
    },
    /// A key of the cell file (`robot`, `safety.workspace_min_m`; `None`: the cell as a
    /// whole).
    Cell {
        /// The dotted key.
        key: Option<&'static str>,
    },
    /// The robot given instead of the task's (`fmc run --robot`).
    RobotOverride,
}

impl TaskKey {
    /// A key of the task file's table `table`.
    pub fn task(table: impl Into<String>, keys: &'static [&'static str]) -> TaskKey {
        TaskKey::Task {
            table: table.into(),
            keys,
        }
    }

    /// The task file as a whole.
    pub fn task_file() -> TaskKey {
        TaskKey::task("", &[])
    }

    /// Where this key is in the task file as its loader noted it (`file:line: key`; the
    /// file, or `file: table`, when the file does not have the key); `None` for a key
    /// outside the task file.
    pub fn in_task(&self, places: &KeyPlaces) -> Option<String> {
        let TaskKey::Task { table, keys } = self else {
            return None;
        };
        let found = keys.iter().find_map(|b| places.find(table, b));
        Some(match found {
            Some(p) => p.to_string(),
            None if table.is_empty() => places.file().to_string(),
            None => format!("{}: {table}", places.file()),
        })
    }
}

/// A task refused on a cell, and where: what [`Cell::check`] (and so every run) and
/// [`crate::Session::open`] refuse.
#[derive(Debug, Error)]
#[error("{error}")]
pub struct Refusal {
    /// The key the refusal is about.
    pub key: TaskKey,
    /// Why.
    pub error: Refused,
}

/// Why a task is refused on a cell ([`Refusal`]).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Refused {
    /// The environment file of a simulated cell's world cannot be read.
    #[cfg(feature = "sim")]
    #[error("{0}")]
    Environment(fmc_sim::SimError),
    /// The cell cannot be built for the task's robot (its model, or the cell around it).
    #[error("{}", build_text(cell, source))]
    Build {
        /// The cell's name.
        cell: String,
        /// The cell's error (boxed: it is large).
        source: Box<CellError>,
    },
    /// The task does not fit the cell: its rate, or a torque-level law on an arm that
    /// takes positions.
    #[error("{0}")]
    Mismatch(TaskMismatch),
    /// The task's start pose is invalid on this robot.
    #[error("{source} (on {})", fmc_task::lexically_normal(robot).display())]
    Start {
        /// What is wrong with it.
        source: StartError,
        /// The robot file.
        robot: PathBuf,
    },
    /// The controller of the run cannot be built (the law, the resolver, the supervisor).
    #[error("{0}")]
    Controller(ControlError),
    /// A force (moment) reference above the limit that applies along a base axis: the run
    /// would stop at it.
    #[error(
        "phase `{phase}` asks up to {} {unit} along base {}, above the {word} limit of {} {unit} that applies (the smallest of the task's [limits], the cell's [safety] and the sensor's rated capacity): the run would stop at it",
        Si(*value), ["x", "y", "z"][*axis], Si(*limit),
        unit = if *moment { "N·m" } else { "N" }, word = if *moment { "moment" } else { "force" }
    )]
    ReferenceAboveLimit {
        /// The phase's name.
        phase: String,
        /// A moment (N·m) rather than a force (N).
        moment: bool,
        /// The largest reference along the axis.
        value: f64,
        /// The base axis, 0..3 (x, y, z).
        axis: usize,
        /// The limit that applies.
        limit: f64,
    },
    /// The start tool point is outside the workspace box: the run would stop at its first
    /// cycle.
    #[error(
        "the start tool point ({}, {}, {}) m is outside the workspace box on {} ([{}, {}] m): the run would stop at its first cycle",
        Si(point.x), Si(point.y), Si(point.z), ["x", "y", "z"][*axis], Si(*min), Si(*max)
    )]
    StartOutsideWorkspace {
        /// The start tool point, m (base frame).
        point: Vector3<f64>,
        /// The base axis it is outside on, 0..3.
        axis: usize,
        /// The box's lower bound on it, m.
        min: f64,
        /// Its upper bound, m.
        max: f64,
    },
}

/// A cell error as the refusal of a task on the cell: the model's error as it is, the
/// others without their "invalid cell" (what is invalid is the task on this cell).
fn build_text(cell: &str, e: &CellError) -> String {
    let bare = match e {
        CellError::Start(e) => e.to_string(),
        CellError::Unsupported(e) => e.to_string(),
        CellError::Bias(e) => e.to_string(),
        CellError::Pipeline(e) => e.to_string(),
        CellError::Bus(e) => e.to_string(),
        CellError::Model(_) => return e.to_string(),
        other => other.to_string(),
    };
    format!("cell `{cell}`: {bare}")
}

impl Refusal {
    pub(crate) fn error(key: TaskKey, error: Refused) -> CellError {
        CellError::Refused(Box::new(Refusal { key, error }))
    }
}

/// A limit of the task that the cell's tighter one overrides ([`TaskCheck::warnings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CheckWarning {
    /// The cell's following-error limit is tighter than the task's, rad.
    FollowingErrorTighter {
        /// The cell's limit, rad.
        cell_rad: f64,
    },
    /// The cell's contact time-out is shorter than the task's, s.
    ContactTimeoutShorter {
        /// The cell's time-out, s.
        cell_s: f64,
    },
}

impl CheckWarning {
    /// The key of the task file the warning is about.
    pub fn key(&self) -> TaskKey {
        match self {
            CheckWarning::FollowingErrorTighter { .. } => {
                TaskKey::task("limits", &["following_error"])
            }
            CheckWarning::ContactTimeoutShorter { .. } => {
                TaskKey::task("limits", &["contact_timeout"])
            }
        }
    }
}

impl fmt::Display for CheckWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            CheckWarning::FollowingErrorTighter { cell_rad } => write!(
                f,
                "the cell's following-error limit ({} rad) is tighter and applies",
                Si(cell_rad)
            ),
            CheckWarning::ContactTimeoutShorter { cell_s } => write!(
                f,
                "the cell's contact time-out ({} s) is shorter and applies",
                Si(cell_s)
            ),
        }
    }
}

/// What [`Cell::check`] found: the cell, its robot, the start pose solved on it and the
/// limits the run is supervised with. Its [`Display`](fmt::Display) is the cell part of
/// `fmc task check`.
#[derive(Debug, Clone)]
pub struct TaskCheck {
    /// The cell's name.
    pub cell: String,
    /// The cell's arm (a hardware cell's own, when the check ran on its simulated twin).
    pub arm: ArmSpec,
    /// The robot file.
    pub robot: PathBuf,
    /// The robot's number of joints.
    pub joints: usize,
    /// The start pose, rad (m for a prismatic joint).
    pub start_q: Vec<f64>,
    /// Whether the start pose is the task's (solved on the cell), not the cell's.
    pub start_from_task: bool,
    /// The tool pose at the start pose (base frame).
    pub start_tool: Pose,
    /// The limits the run is supervised with ([`Cell::limits_for`]).
    pub limits: SafetyLimits,
    /// The task's limits that the cell's tighter ones override.
    pub warnings: Vec<CheckWarning>,
}

/// `x`, with rounding noise below 1e-9 (of a degree, of a metre) shown as 0.
fn clean(x: f64) -> Si {
    Si(if x.abs() < 1e-9 { 0.0 } else { x })
}

/// Numbers as `a, b, c`.
fn list(xs: impl IntoIterator<Item = Si>) -> String {
    xs.into_iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for TaskCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let plant = match self.arm {
            ArmSpec::ServoPlant => "position-servo plant".to_string(),
            ArmSpec::RigidPlant { omega_rad_per_s } => {
                format!("rigid-body plant, inner loop {} rad/s", Si(omega_rad_per_s))
            }
            ArmSpec::SimulatedPowerCube => "simulated PowerCube modules".to_string(),
            ArmSpec::PowerCube { .. } => {
                "PowerCube modules, checked on a simulated twin".to_string()
            }
        };
        let robot = fmc_task::lexically_normal(&self.robot);
        writeln!(
            f,
            "  cell         {} ({plant}); robot {}, {} joints",
            self.cell,
            robot.display(),
            self.joints
        )?;
        let p = self.start_tool.translation;
        writeln!(
            f,
            "  start q      [{}] deg{}; tool at ({}, {}, {}) m",
            list(self.start_q.iter().map(|x| clean(x.to_degrees()))),
            if self.start_from_task {
                " (solved)"
            } else {
                " (the cell's)"
            },
            clean(p.x),
            clean(p.y),
            clean(p.z)
        )?;
        let l = &self.limits;
        writeln!(
            f,
            "  run limits   |F| <= ({}) N, |M| <= ({}) N·m (the smallest of the task's, the cell's and the sensor's rated capacity)",
            list(l.wrench.iter().take(3).map(|x| Si(*x))),
            list(l.wrench.iter().skip(3).map(|x| Si(*x)))
        )?;
        writeln!(
            f,
            "               tool speed <= {} m/s, {} rad/s; joint speed <= {} rad/s",
            Si(l.max_linear_speed),
            Si(l.max_angular_speed),
            Si(l.max_joint_speed)
        )?;
        if let Some(e) = l.following_error {
            writeln!(
                f,
                "               following error <= {} rad ({} deg)",
                Si(e),
                Si(e.to_degrees())
            )?;
        }
        if let Some(s) = &l.stability {
            writeln!(
                f,
                "               out of contact in a contact phase <= {} s",
                Si(s.regain_contact_s)
            )?;
        }
        if let Some((lo, hi)) = &l.workspace {
            writeln!(
                f,
                "               workspace ({}) .. ({}) m",
                list(lo.iter().map(|x| Si(*x))),
                list(hi.iter().map(|x| Si(*x)))
            )?;
        }
        Ok(())
    }
}

/// The controller a run of a task builds ([`Cell::controller_for`]).
#[derive(Debug)]
#[non_exhaustive]
pub enum TaskControl {
    /// The task's law in the position-based controller (figure 4-17 phases).
    Position(Box<PositionForceController<TaskLaw>>),
    /// A torque-level task (impedance, active stiffness) on a rigid-body plant.
    Torque(Box<TorqueTaskController>),
}

impl Cell {
    /// Checks `task` on this cell as a run would, without moving anything: the task's
    /// rate within the cell's, its start pose solved on the cell (set as the start of the
    /// next run), the controller the run builds ([`Cell::controller_for`]), every force
    /// (moment) reference within the limit that applies ([`Cell::limits_for`]) and the
    /// start tool point inside the workspace box (when the start is known: a hardware
    /// cell without a start pose starts where its arm is). Every run ([`Cell::run`])
    /// checks first.
    ///
    /// # Errors
    /// [`CellError::Refused`]: the [`Refusal`], naming the key of the task file (or of
    /// the cell) it is about.
    pub fn check(&mut self, task: &Task) -> Result<TaskCheck, CellError> {
        self.checked(task).map(|(c, _)| c)
    }

    /// [`Cell::check`], and the controller it built for the run.
    pub(crate) fn checked(&mut self, task: &Task) -> Result<(TaskCheck, TaskControl), CellError> {
        if task.rate_hz > self.spec.max_rate_hz {
            return Err(Refusal::error(
                TaskKey::task("", &["rate"]),
                Refused::Mismatch(TaskMismatch::RateTooHigh {
                    task_hz: task.rate_hz,
                    cell: self.spec.name.clone(),
                    max_hz: self.spec.max_rate_hz,
                }),
            ));
        }
        if let Some(start) = &task.start {
            self.set_start(start).map_err(|e| match e {
                CellError::Start(source) => Refusal::error(
                    match start {
                        StartPose::Joints(_) => TaskKey::task("start", &["q"]),
                        StartPose::Tool { .. } => TaskKey::task("start", &["tool_position"]),
                    },
                    Refused::Start {
                        source,
                        robot: self.robot.clone(),
                    },
                ),
                other => other,
            })?;
        }
        let control = self.controller_for(task)?;
        let limits = self.limits_for(task);
        check_references(task, &limits)?;
        let start_tool = self.start_tool_pose();
        // A hardware cell that starts where its arm is knows its start once it reads it.
        if let Some((lo, hi)) = limits.workspace.filter(|_| !self.start_from_arm) {
            let p = start_tool.translation;
            if let Some(j) = (0..3).find(|&j| p[j] < lo[j] || p[j] > hi[j]) {
                let key = if task.limits.workspace_m.is_some() {
                    TaskKey::task("limits", &["workspace_min", "workspace_max"])
                } else {
                    TaskKey::Cell {
                        key: Some("safety.workspace_min_m"),
                    }
                };
                return Err(Refusal::error(
                    key,
                    Refused::StartOutsideWorkspace {
                        point: p,
                        axis: j,
                        min: lo[j],
                        max: hi[j],
                    },
                ));
            }
        }
        let mut warnings = Vec::new();
        if let (Some(e), Some(c)) = (task.limits.following_error_rad, limits.following_error)
            && c < e
        {
            warnings.push(CheckWarning::FollowingErrorTighter { cell_rad: c });
        }
        if let (Some(t), Some(st)) = (task.limits.contact_timeout_s, limits.stability)
            && st.regain_contact_s < t
        {
            warnings.push(CheckWarning::ContactTimeoutShorter {
                cell_s: st.regain_contact_s,
            });
        }
        let check = TaskCheck {
            cell: self.spec.name.clone(),
            arm: self.spec.arm.clone(),
            robot: self.robot.clone(),
            joints: self.chain.dof(),
            start_q: self.start_q.clone(),
            start_from_task: task.start.is_some(),
            start_tool,
            limits,
            warnings,
        };
        Ok((check, control))
    }

    /// The controller a run of `task` on this cell runs, supervised with
    /// [`Cell::limits_for`]: a torque-level task's ([`TorqueTaskController`], on an arm
    /// that takes joint torques: a rigid-body plant), else the task's law in the
    /// position-based controller with the task's redundancy resolution.
    ///
    /// # Errors
    /// [`CellError::Refused`]: a torque-level task on an arm that takes positions
    /// ([`TaskMismatch::TorqueLevel`], naming the task's `plant` or the phase's `kind`), or
    /// a law, resolver or supervisor the controller refuses ([`Refused::Controller`]).
    pub fn controller_for(&self, task: &Task) -> Result<TaskControl, CellError> {
        let at_file =
            |e: ControlError| Refusal::error(TaskKey::task_file(), Refused::Controller(e));
        let supervisor = Supervisor::new(self.limits_for(task)).map_err(at_file)?;
        if let Some(i) = task.phases.iter().position(|p| p.law.is_torque_level()) {
            if !matches!(self.spec.arm, ArmSpec::RigidPlant { .. }) {
                let key = match task.plant {
                    Some(_) => TaskKey::task("", &["plant"]),
                    None => TaskKey::task(format!("phase[{}]", i + 1), &["kind"]),
                };
                let own_plant = task.plant == Some(PlantFidelity::RigidBody)
                    && matches!(
                        self.spec.arm,
                        ArmSpec::SimulatedPowerCube | ArmSpec::PowerCube { .. }
                    );
                return Err(Refusal::error(
                    key,
                    Refused::Mismatch(TaskMismatch::TorqueLevel {
                        kind: task.phases[i].kind.clone(),
                        cell: self.spec.name.clone(),
                        own_plant,
                    }),
                ));
            }
            let ctl =
                TorqueTaskController::new(self.chain.clone(), task, supervisor).map_err(at_file)?;
            return Ok(TaskControl::Torque(Box::new(ctl)));
        }
        let law = TaskLaw::new(task).map_err(at_file)?;
        let resolver = Resolver::for_task(&Arc::new(self.chain.clone()), task.redundancy.as_ref())
            .map_err(|e| {
                Refusal::error(
                    TaskKey::task("redundancy", &["weights", "criterion"]),
                    Refused::Controller(e),
                )
            })?;
        let ctl = PositionForceController::new(
            self.chain.clone(),
            law,
            resolver,
            supervisor,
            task.period(),
        )
        .map_err(at_file)?;
        Ok(TaskControl::Position(Box::new(ctl)))
    }
}

/// Refuses a force (moment) reference whose largest value exceeds the force (moment)
/// limit that applies on a base axis (`limits`, from [`Cell::limits_for`]): the run would
/// stop at it. The key is the reference's (a contact-form file's `[reference]`, a phase's
/// axis or admittance reference).
pub fn check_references(task: &Task, limits: &SafetyLimits) -> Result<(), CellError> {
    let contact_form = task.places.find("", "phase").is_none();
    for (i, p) in task.phases.iter().enumerate() {
        let mut refs: Vec<(usize, f64, Vector3<f64>)> = Vec::new();
        match &p.law {
            PhaseLaw::TaskFrame {
                axes,
                reference_floor,
                ..
            } => {
                for (k, a) in axes.iter().enumerate() {
                    if let AxisSpec::Force(pr) = a {
                        let d = p.frame * Vector3::ith(k % 3, 1.0);
                        let peak = if k < 3 {
                            pr.peak_abs().max(*reference_floor)
                        } else {
                            pr.peak_abs()
                        };
                        refs.push((k, peak, d));
                    }
                }
            }
            PhaseLaw::Admittance { reference, .. } => {
                for k in 0..3 {
                    refs.push((k, reference[k].abs(), Vector3::ith(k, 1.0)));
                }
            }
            _ => {}
        }
        for (k, peak, d) in refs {
            let moment = k >= 3;
            for j in 0..3 {
                let along = peak * d[j].abs();
                let limit = limits.wrench[if moment { 3 + j } else { j }];
                if along > limit * (1.0 + 1e-12) {
                    let key = if contact_form {
                        TaskKey::task(
                            "reference",
                            &["value", "after", "before", "peak", "amplitude"],
                        )
                    } else if let PhaseLaw::Admittance { .. } = &p.law {
                        TaskKey::task(format!("phase[{}]", i + 1), &["reference"])
                    } else {
                        TaskKey::task(
                            format!("phase[{}].axes.{}", i + 1, AXIS_NAMES[k]),
                            if moment { &["moment"] } else { &["force"] },
                        )
                    };
                    return Err(Refusal::error(
                        key,
                        Refused::ReferenceAboveLimit {
                            phase: p.name.clone(),
                            moment,
                            value: along,
                            axis: j,
                            limit,
                        },
                    ));
                }
            }
        }
    }
    Ok(())
}
