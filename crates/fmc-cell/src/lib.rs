//! Cells: a robot, its tool, force/torque sensor and arm, at a rate, with safety limits,
//! on any backend (simulated plants, simulated devices over the wire, hardware), built
//! from a cell file; the one place where a sensor, a pipeline, a controller, a resolver, a
//! supervisor and an arm are wired together.
//!
//! * [`CellSpec`]: what a cell is made of — a cell file (`docs/cell-format.md`, errors
//!   naming file, line and key) or a preset (`sim`, `hil`).
//! * [`Cell`]: a built cell on its backend ([`Backend`]): the sensor pipeline over the
//!   cell's sensor, the arm, the pacer and the clock (simulated time on simulated cells,
//!   the wall clock on hardware), and the ground truth of a simulated world.
//! * [`Cell::run`]: a task on a cell — start pose, bias, then the task's law in the
//!   position-based controller with the cell's supervisor, one [`fmc_devices::Arm::exchange`]
//!   per cycle, paced on the cell's clock — with its metrics ([`CellRun`]).
//! * [`SimulatedCell`]: a simulated cell served as hardware (socketcand + Net F/T on UDP,
//!   one contact world), for the hardware path without hardware (`fmc sim cell`).
//! * [`Cell::run_controller`]: the one closed loop under every run — any
//!   [`fmc_control::TaskController`] on any backend, with [`RunObserver`] hooks (start,
//!   before and after each cycle, stop) that the recorder, the live view, the fault
//!   schedule, the hardware motion guard and an experiment's actions plug into.
//!
//! ```no_run
//! use fmc_cell::{Cell, CellSpec, SimWorld};
//! use fmc_task::Task;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let task = Task::load("fixtures/tasks/force-regulation.toml".as_ref())?;
//! let spec = CellSpec::load("fixtures/cells/socketcand-netft.toml".as_ref())?;
//! let mut cell = Cell::build(&spec, &task.robot, &SimWorld::default())?;
//! let run = cell.run(&task)?;
//! println!("final force {:.2} N ({})", run.metrics.final_force_n, run.metrics.stopped);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod backend;
mod cell;
mod check;
mod erased;
mod error;
mod file;
mod metrics;
mod observe;
mod run;
#[cfg(feature = "sim")]
mod serve;
mod session;
mod summary;

#[cfg(feature = "sim")]
pub use backend::hil::ModuleWorld;
#[cfg(feature = "sim")]
pub use backend::sim::PlantPacer;
pub use cell::{
    BIAS_LOAD_FRACTION, Backend, Cell, GroundTruth, InjectedFault, NOMINAL_TOOL_POSITION_M,
    SimWorld, nominal_tool_pose,
};
pub use check::{
    CheckWarning, Refusal, Refused, TaskCheck, TaskControl, TaskKey, check_references,
};
pub use erased::{DeviceError, DynArm, DynPacer, DynSensor, Erased};
pub use error::{
    BiasError, BusError, CellError, FileReason, StartError, StartOrigin, TaskMismatch, Unsupported,
};
pub use file::{ArmSpec, CalibrationSource, CellSpec, PRESETS, Processing, SafetySpec, SensorSpec};
/// A contact environment file (`fixtures/environments/*.toml`) of a simulated world
/// ([`SimWorld::environment`]).
#[cfg(feature = "sim")]
pub use fmc_sim::EnvironmentFile;
pub use metrics::{
    ContactMetrics, Ending, MotionMetrics, contact_metrics, force_phases, motion_metrics,
    run_metrics, task_metrics,
};
pub use observe::{
    AfterCycle, BeforeCycle, HandPush, RunEnd, RunObserver, RunStart, StopOnRequest,
};
pub use run::{CSV_HEADER, CellRun, CycleRecord, LoopPlan, LoopRun, RunOptions, RunQuantity};
#[cfg(feature = "sim")]
pub use serve::{ServeConfig, SimulatedCell};
pub use session::{CellChoice, Session, SessionOptions};
pub use summary::RunSummary;
