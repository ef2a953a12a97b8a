//! A task opened on a cell ([`Session`]): the task file read (another robot and how to
//! read it, when asked), the cell chosen (a preset or a cell file) and built for the task
//! — its robot, tip and locks, plant and simulated world — as `fmc run` and
//! `fmc task check` both open one.

use std::path::{Path, PathBuf};

use fmc_task::{Task, TaskError, TaskWarning};

use crate::cell::{Cell, SimWorld};
use crate::check::{Refusal, Refused, TaskKey};
use crate::error::CellError;
use crate::file::{ArmSpec, CellSpec, PRESETS, SensorSpec};

/// The cell a task is opened on: a built-in preset or a cell file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CellChoice {
    /// A preset ([`PRESETS`]: `sim`, `hil`).
    Preset(String),
    /// A cell file (`docs/cell-format.md`).
    File(PathBuf),
}

impl CellChoice {
    /// A preset's name names the preset; anything else is a cell file.
    pub fn parse(s: &str) -> CellChoice {
        if PRESETS.contains(&s) {
            CellChoice::Preset(s.to_string())
        } else {
            CellChoice::File(PathBuf::from(s))
        }
    }

    /// The cell's description.
    ///
    /// # Errors
    /// The cell file's error ([`CellError::File`], [`CellError::Io`]), or no such preset.
    pub fn spec(&self) -> Result<CellSpec, CellError> {
        match self {
            CellChoice::Preset(name) => CellSpec::preset(name),
            CellChoice::File(path) => CellSpec::load(path),
        }
    }
}

/// The preset's name, or the cell file's path as given.
impl core::fmt::Display for CellChoice {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            CellChoice::Preset(name) => f.write_str(name),
            CellChoice::File(path) => write!(f, "{}", path.display()),
        }
    }
}

/// How to open a task ([`Session::open`]): on which cell, on which robot.
#[derive(Debug, Clone)]
pub struct SessionOptions {
    /// The cell.
    pub cell: CellChoice,
    /// Another robot than the task's (a cell file's robot still comes first); the task's
    /// `tip` and `lock` name the task's own robot and are dropped.
    pub robot: Option<PathBuf>,
    /// The tip and locks to read the robot with, replacing the task's (`None`: the
    /// task's).
    pub load: Option<fmc_model::LoadOptions>,
    /// Build a hardware cell as its simulated twin (its robot, start pose and limits; no
    /// device opened), as a check does.
    pub twin: bool,
}

impl SessionOptions {
    /// Options for `cell` with the task's own robot.
    pub fn new(cell: CellChoice) -> SessionOptions {
        SessionOptions {
            cell,
            robot: None,
            load: None,
            twin: false,
        }
    }

    /// Reads the task file, and applies the robot and the load options asked for.
    ///
    /// # Errors
    /// The task file's error, naming file, line and key.
    pub fn load_task(&self, file: &Path) -> Result<(Task, Vec<TaskWarning>), TaskError> {
        let (mut task, warnings) = Task::load_with_warnings(file)?;
        self.apply(&mut task);
        Ok((task, warnings))
    }

    /// Applies the robot and the load options asked for to `task`: another robot drops
    /// the task's `tip` and `lock` (they name the task's own robot); load options replace
    /// them.
    pub fn apply(&self, task: &mut Task) {
        if let Some(r) = &self.robot {
            task.robot = r.clone();
            task.tip = None;
            task.lock.clear();
        }
        if let Some(o) = &self.load {
            task.tip = o.tip.clone();
            task.lock = o.lock.iter().map(|(k, v)| (k.clone(), *v)).collect();
        }
    }

    /// The key a robot that does not load (or a cell that cannot be built around it) is
    /// about: the cell's own robot, the robot given instead of the task's, else the task
    /// file's `tip`, `lock` or `robot` (of `tip` and `lock` the one that does not fit).
    fn robot_key(&self, spec: &CellSpec, task: &Task, model_error: bool) -> TaskKey {
        if spec.robot.is_some() {
            return TaskKey::Cell { key: Some("robot") };
        }
        if self.robot.is_some() {
            return TaskKey::RobotOverride;
        }
        let key = match (&task.tip, task.lock.is_empty()) {
            (None, true) => "robot",
            (None, false) => "lock",
            (Some(_), true) => "tip",
            (Some(tip), false) => {
                let tip_alone = fmc_model::LoadOptions {
                    tip: Some(tip.clone()),
                    lock: Default::default(),
                };
                if model_error && fmc_model::load_with(&task.robot, &tip_alone).is_ok() {
                    "lock"
                } else {
                    "tip"
                }
            }
        };
        TaskKey::task(
            "",
            match key {
                "lock" => &["lock"],
                "tip" => &["tip"],
                _ => &["robot"],
            },
        )
    }
}

/// A task opened on a cell built for it ([`Session::open`]).
#[derive(Debug)]
pub struct Session {
    /// The task, with the robot and load options asked for.
    pub task: Task,
    /// The task file's warnings (legacy spellings), for the caller to show.
    pub warnings: Vec<TaskWarning>,
    /// The cell's description, with the task's robot options and plant applied.
    pub spec: CellSpec,
    /// The cell, built (on its simulated twin when [`SessionOptions::twin`] asks and the
    /// cell is hardware).
    pub cell: Cell,
}

impl SimWorld {
    /// A simulated world of the environment file `environment` (`None`: free space) and
    /// noise seed `seed`.
    ///
    /// # Errors
    /// [`CellError::Sim`] if the environment file cannot be read.
    /// A build without the `sim` feature has no simulated environments: a file given is
    /// ignored, as a hardware cell ignores it.
    pub fn load(environment: Option<&Path>, seed: u64) -> Result<SimWorld, CellError> {
        #[cfg(not(feature = "sim"))]
        let _ = environment;
        Ok(SimWorld {
            #[cfg(feature = "sim")]
            environment: environment
                .map(fmc_sim::EnvironmentFile::load)
                .transpose()?,
            seed,
        })
    }
}

impl Session {
    /// Opens `task` (read by [`SessionOptions::load_task`], `warnings` its file's) on the
    /// cell `options` chooses: the cell adopts the task's tip, locks and plant
    /// ([`CellSpec::apply_task`]); a simulated cell's world has the environment (the
    /// cell's, else the task's) and the task's seed; the cell is built for the task's
    /// robot.
    ///
    /// # Errors
    /// The cell file's error; [`CellError::Refused`] for an environment that cannot be
    /// read or a robot (or a cell around it) that cannot be built, naming the key (the
    /// robot's — the cell's, the override, the task's `tip`, `lock` or `robot` — for a
    /// model that does not load or any error of a twin; else the cell's).
    pub fn open(
        task: Task,
        warnings: Vec<TaskWarning>,
        options: &SessionOptions,
    ) -> Result<Session, CellError> {
        let mut spec = options.cell.spec()?;
        spec.apply_task(&task);
        let environment = match spec.environment.as_ref().or(task.environment.as_ref()) {
            Some(p) if spec.is_simulated() => Some(p.clone()),
            _ => None,
        };
        let world = SimWorld::load(environment.as_deref(), task.seed).map_err(|e| {
            let key = if spec.environment.is_some() {
                TaskKey::Cell { key: None }
            } else {
                TaskKey::task("", &["environment"])
            };
            match e {
                #[cfg(feature = "sim")]
                CellError::Sim(e) => Refusal::error(key, Refused::Environment(e)),
                other => {
                    let _ = key;
                    other
                }
            }
        })?;
        let mut build = spec.clone();
        let twin = options.twin && !build.is_simulated();
        if twin {
            build.arm = ArmSpec::ServoPlant;
            build.sensor = SensorSpec::Simulated { rate_hz: 240.0 };
            build.realtime = None;
        }
        let mut cell = Cell::build(&build, &task.robot, &world).map_err(|e| {
            let model = matches!(e, CellError::Model(_));
            // A check (on a twin) is about the robot; a run's devices are the cell's.
            let key = if options.twin || model {
                options.robot_key(&spec, &task, model)
            } else {
                TaskKey::Cell { key: None }
            };
            Refusal::error(
                key,
                Refused::Build {
                    cell: spec.name.clone(),
                    source: Box::new(e),
                },
            )
        })?;
        if twin {
            // The twin checks as the cell: its arm, rate, limits and name.
            cell.spec = spec.clone();
        }
        Ok(Session {
            task,
            warnings,
            spec,
            cell,
        })
    }

    /// Checks the task on the cell ([`Cell::check`]).
    ///
    /// # Errors
    /// As [`Cell::check`].
    pub fn check(&mut self) -> Result<crate::TaskCheck, CellError> {
        self.cell.check(&self.task)
    }
}
