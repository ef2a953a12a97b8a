//! The error type of fmc-cell.
//!
//! [`CellError`] says what went wrong with a cell so that a caller can branch on it: a cell
//! file's invalid value ([`FileReason`]), the robot model, the start pose ([`StartError`]),
//! a combination no backend offers ([`Unsupported`]), the sensor bias ([`BiasError`]), a
//! bus ([`BusError`]), a task that does not fit the cell ([`TaskMismatch`]), and the
//! errors of the pipeline, the recorder, the live view and the real-time settings, each
//! kept as the source.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use thiserror::Error;

use crate::erased::DeviceError;

/// A cell could not be built or a run could not be made.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CellError {
    /// A cell file is malformed or a value in it is invalid: the file, the line (when
    /// known), the key and what is wrong.
    #[error("{}{}: {key}: {reason}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    File {
        /// The cell file.
        file: PathBuf,
        /// The 1-based line of the key, when known.
        line: Option<usize>,
        /// The key, as a dotted path (`sensor.address`).
        key: String,
        /// What is wrong (its text ends this error's, so it is not also the source).
        reason: FileReason,
    },
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS's error.
        #[source]
        source: std::io::Error,
    },
    /// A sensor configuration file (a calibration) is not valid: the file and the
    /// driver's error.
    #[cfg(feature = "hardware")]
    #[error("{}: {source}", path.display())]
    SensorConfig {
        /// The file.
        path: PathBuf,
        /// Why the driver refused it.
        #[source]
        source: fmc_ati::AtiError,
    },
    /// The robot model could not be loaded: the loader's error (boxed: it is large).
    #[error("robot model: {0}")]
    Model(#[source] Box<fmc_model::ModelError>),
    /// The start pose is invalid or was not reached.
    #[error("invalid cell: {0}")]
    Start(#[from] StartError),
    /// A combination of settings that no backend offers ("invalid cell: …"), or a
    /// backend this build lacks (its text alone: the cell is valid).
    #[error("{}", invalid_cell(.0, !matches!(.0, Unsupported::NotBuilt { .. })))]
    Unsupported(#[from] Unsupported),
    /// The sensor could not be biased.
    #[error("invalid cell: {0}")]
    Bias(#[from] BiasError),
    /// A setting of the sensor pipeline is invalid.
    #[error("invalid cell: {0}")]
    Pipeline(#[from] fmc_devices::ConfigError),
    /// The CAN bus of the cell could not be named ("invalid cell: …"), opened or served
    /// (the device's error alone: the cell is valid).
    #[error("{}", invalid_cell(.0, matches!(.0, BusError::Spec(_))))]
    Bus(#[from] BusError),
    /// A device failed while the cell was being brought up (connect, scan, home, bias).
    #[error("{what}: {source}")]
    Device {
        /// What the cell was doing.
        what: String,
        /// The device's error.
        #[source]
        source: DeviceError,
    },
    /// The simulation could not be built or advanced.
    #[cfg(feature = "sim")]
    #[error("simulation: {0}")]
    Sim(#[from] fmc_sim::SimError),
    /// The controller could not be built.
    #[error("controller: {0}")]
    Control(#[from] fmc_control::ControlError),
    /// The task does not fit this cell.
    #[error("task: {0}")]
    Task(#[from] TaskMismatch),
    /// The task is refused on this cell before it runs ([`crate::Cell::check`]): the key
    /// it is about and why (boxed: it is large).
    #[error("{0}")]
    Refused(Box<crate::check::Refusal>),
    /// The run's recording could not be started or finished.
    #[error("task: {0}")]
    Record(#[from] fmc_record::RecordError),
    /// The live view could not be started or finished.
    #[error("task: {0}")]
    Live(#[from] fmc_live::LiveError),
    /// The run's real-time settings could not be applied.
    #[error("task: {0}")]
    Rt(#[from] fmc_rt::RtError),
}

/// Where a start pose comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum StartOrigin {
    /// The cell file (`arm.start_deg`, or the presets' tool pose).
    Cell,
    /// The task (`[start]`).
    Task,
}

/// The start pose of a run is invalid, or the arm did not reach it.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StartError {
    /// The start pose has the wrong number of joint values.
    #[error("{}", match origin {
        StartOrigin::Cell => format!("start_deg has {given} values; the robot has {expected} joints"),
        StartOrigin::Task => format!("the task's start pose has {given} joint values; the robot has {expected} joints"),
    })]
    JointCount {
        /// Where the pose comes from.
        origin: StartOrigin,
        /// The number of values given.
        given: usize,
        /// The robot's number of joints.
        expected: usize,
    },
    /// A joint of the start pose is outside its limits (shown in degrees).
    #[error(
        "{}: joint {joint} at {:.2}° is outside its limits [{:.2}°, {:.2}°]",
        match origin { StartOrigin::Cell => "start pose", StartOrigin::Task => "the task's start pose" },
        value_rad.to_degrees(),
        lower_rad.to_degrees(),
        upper_rad.to_degrees()
    )]
    OutsideLimits {
        /// Where the pose comes from.
        origin: StartOrigin,
        /// The joint, from 1.
        joint: usize,
        /// Its value, rad.
        value_rad: f64,
        /// Its lower limit, rad.
        lower_rad: f64,
        /// Its upper limit, rad.
        upper_rad: f64,
    },
    /// The task's start tool pose is out of reach of the arm.
    #[error(
        "the task's start tool pose ({:.4}, {:.4}, {:.4}) m: {source}",
        position_m.x,
        position_m.y,
        position_m.z
    )]
    Unreachable {
        /// The tool position, m (base frame).
        position_m: nalgebra::Vector3<f64>,
        /// Why inverse kinematics found no solution.
        #[source]
        source: fmc_kinematics::IkError,
    },
    /// The start pose cannot be commanded to the arm (a non-finite joint value).
    #[error("{0}")]
    Command(#[source] fmc_devices::ErrorKind),
    /// The arm did not reach the start pose in time.
    #[error(
        "the arm did not reach the start pose within {timeout:?} (worst joint {:.2}° away)",
        worst_rad.to_degrees()
    )]
    Timeout {
        /// How long the cell waited (on its clock).
        timeout: Duration,
        /// The joint farthest from its start value then, from 1.
        worst_joint: usize,
        /// Its distance from its start value, rad (or m).
        worst_rad: f64,
    },
}

/// A combination of settings that no backend offers.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Unsupported {
    /// No preset of that name.
    #[error("no preset `{name}` (presets: {})", crate::file::PRESETS.join(", "))]
    NoPreset {
        /// The name asked for.
        name: String,
    },
    /// The cell's arm and sensor make no cell.
    #[error("cell `{cell}`: this arm and sensor do not make a cell")]
    NoCell {
        /// The cell's name.
        cell: String,
    },
    /// A hardware arm with a simulated sensor.
    #[error("a hardware arm needs a hardware sensor (netft or serial)")]
    HardwareArmNeedsHardwareSensor,
    /// The hardware backend asked for an arm that is not hardware.
    #[error("not a hardware arm")]
    NotHardwareArm,
    /// The simulated modules do not match the robot's joints.
    #[error("{modules} simulated modules for a robot of {joints} joints")]
    ModuleCount {
        /// The number of simulated modules.
        modules: usize,
        /// The robot's number of joints.
        joints: usize,
    },
    /// The cell's backend cannot inject faults.
    #[error("cell `{cell}` ({backend}) cannot inject faults")]
    NoFaultInjection {
        /// The cell's name.
        cell: String,
        /// The backend's name.
        backend: &'static str,
    },
    /// The cell needs a backend this build does not have: fmc-cell was built without
    /// the feature that compiles it (`sim` for the `sim` and `hil` backends, `hardware`
    /// for the hardware backend).
    #[error(
        "cell `{cell}` runs on the {backend} backend, and this build has none: it was built without the `{feature}` feature"
    )]
    NotBuilt {
        /// The cell's name.
        cell: String,
        /// The backend the cell needs (`sim`, `hil`, `hardware`).
        backend: &'static str,
        /// The feature that compiles it (`sim`, `hardware`).
        feature: &'static str,
    },
    /// A served cell without the HTTP side channel cannot calibrate a Net F/T driver.
    #[error("the simulated cell serves no HTTP side channel: give the sensor's calibration file")]
    NoSideChannel,
}

/// The sensor could not be biased.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BiasError {
    /// The sensor is loaded at the bias (the arm started in contact) or saturated.
    #[error("the sensor cannot be biased: {0}")]
    Loaded(fmc_control::StopReason),
    /// A reading during the bias holds NaN or an infinity.
    #[error("a sensor reading during the bias is not finite")]
    NotFinite,
    /// No bias within the time the cell gives it.
    #[error("no bias within {} s of readings", within.as_secs_f64())]
    Timeout {
        /// The time given (on the cell's clock).
        within: Duration,
    },
    /// The bias estimator's setting or a reading it refused.
    #[error("{0}")]
    Estimator(#[from] fmc_signal::SignalError),
}

/// The cell's CAN bus could not be named, opened or served.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BusError {
    /// The bus specification is malformed.
    #[error("{0}")]
    Spec(#[from] fmc_can::BusSpecError),
    /// The bus could not be opened.
    #[error("opening {bus}: {source}")]
    Open {
        /// The bus specification.
        bus: String,
        /// Why it could not be opened.
        #[source]
        source: fmc_can::OpenError,
    },
    /// The socketcand server of a served cell could not be started.
    #[error("socketcand server on {addr}: {source}")]
    Serve {
        /// The address it was to listen on.
        addr: SocketAddr,
        /// The OS's error.
        #[source]
        source: std::io::Error,
    },
}

/// A task that does not fit the cell.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TaskMismatch {
    /// The task's rate is above the cell's maximum.
    #[error("the task runs at {task_hz} Hz; cell `{cell}` runs at most {max_hz} Hz")]
    RateTooHigh {
        /// The task's rate, Hz.
        task_hz: f64,
        /// The cell's name.
        cell: String,
        /// The cell's maximum rate, Hz.
        max_hz: f64,
    },
    /// A torque-level task on an arm that takes positions.
    #[error(
        "`{kind}` is torque-level: it needs an arm that takes joint torques, and cell `{cell}`'s arm takes positions; {}",
        if *own_plant {
            "the task's `plant = \"rigid-body\"` applies to simulated plants, and this cell's arm is its own: run it on a cell whose arm is a simulated plant (`sim`)"
        } else {
            "give the task `plant = \"rigid-body\"` (on a cell whose arm is a simulated plant), or run it on a cell whose `[arm] kind = \"rigid-plant\"`"
        }
    )]
    TorqueLevel {
        /// The kind of the first torque-level phase, as the task file writes it.
        kind: String,
        /// The cell's name.
        cell: String,
        /// Whether the task asks for a rigid-body plant and the cell's arm is its own
        /// (simulated modules or hardware), which the task's `plant` does not replace.
        own_plant: bool,
    },
}

/// What is wrong with a value of a cell file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FileReason {
    /// The file is not valid TOML for a cell (a syntax error, an unknown key, a value of
    /// the wrong type): the parser's error (boxed: it is large), shown by its message
    /// alone.
    #[error("{}", .0.message().trim())]
    Syntax(Box<toml::de::Error>),
    /// A key this kind of device needs is missing; the text names it.
    #[error("{needs}")]
    Missing {
        /// What is needed, as a sentence.
        needs: &'static str,
    },
    /// An unknown `sensor.kind`.
    #[error("unknown sensor kind `{value}` (sim, sim-netft, netft, serial)")]
    UnknownSensorKind {
        /// The kind given.
        value: String,
    },
    /// An unknown `arm.kind`.
    #[error("unknown arm kind `{value}` (servo-plant, rigid-plant, sim-powercube, powercube)")]
    UnknownArmKind {
        /// The kind given.
        value: String,
    },
    /// A word that is not one of the choices.
    #[error("`{value}`: {expected}")]
    NotAChoice {
        /// The word given.
        value: String,
        /// The choices, as a phrase.
        expected: &'static str,
    },
    /// A socket address that is not `HOST:PORT`.
    #[error("`{value}` is not HOST:PORT ({error})")]
    NotAddress {
        /// The text given.
        value: String,
        /// The parser's error (quoted in the text).
        error: std::net::AddrParseError,
    },
    /// A serial controller's calibration from the device.
    #[error("a serial controller cannot report its calibration: give a file")]
    SerialCalibrationFromDevice,
    /// A bus that is not `socketcan:IF` or `socketcand:HOST:PORT/BUS`.
    #[error("`{value}`: a hardware bus is socketcan:IF or socketcand:HOST:PORT/BUS")]
    NotHardwareBus {
        /// The bus given.
        value: String,
    },
    /// An integer below its minimum.
    #[error("must be at least {min}")]
    TooSmall {
        /// The minimum.
        min: u64,
    },
    /// A duration that is not > 0.
    #[error("must be > 0")]
    NotPositiveDuration,
    /// A number that is not finite and > 0.
    #[error("{value} must be finite and > 0")]
    NotPositive {
        /// The value given.
        value: f64,
    },
    /// A list of limits with a value that is not finite and > 0.
    #[error("every limit must be finite and > 0")]
    LimitsNotPositive,
    /// A list of values with one that is not finite.
    #[error("every value must be finite")]
    NotFinite,
    /// A joint lock that is not a finite number.
    #[error("{value} is not a finite number (rad or m)")]
    LockNotFinite {
        /// The value given.
        value: f64,
    },
    /// Current-torque maps on an arm that is not a PowerCube arm.
    #[error("current-torque map files are for a `powercube` arm")]
    TorqueMapsNeedPowerCube,
    /// A torque-map key that is not a module address.
    #[error("`{key}`: the key is a module address 1..31")]
    NotModuleAddress {
        /// The key given.
        key: String,
    },
    /// A current-torque map file could not be loaded (boxed: the error is large).
    #[error("{0}")]
    TorqueMap(#[source] Box<fmc_powercube::MapFileError>),
    /// A workspace box with a corner not finite or min ≥ max on an axis.
    #[error("the workspace box needs finite corners with min < max on every axis")]
    Workspace,
    /// One corner of the workspace box without the other.
    #[error("give both workspace_min_m and workspace_max_m")]
    WorkspaceCorner,
    /// `tip` or `lock` without the cell's own `robot`.
    #[error(
        "`tip` and `lock` are for the cell's own `robot`: give `robot` too (the task's robot takes the task's)"
    )]
    NeedsRobot,
    /// A real-time priority outside `1..=99`.
    #[error("{value} is outside 1..=99 (SCHED_FIFO)")]
    Priority {
        /// The priority given.
        value: u8,
    },
    /// More than 10 ms of spin before each deadline.
    #[error("{spin_us} µs of spin is more than 10 ms")]
    Spin {
        /// The spin given, µs.
        spin_us: u64,
    },
    /// The arm and sensor make no cell.
    #[error(
        "this arm and sensor do not make a cell: servo-plant and rigid-plant take sensor kind `sim`, sim-powercube takes `sim-netft`, powercube takes `netft` or `serial` (to run hardware devices against simulators, serve them with `fmc sim cell`)"
    )]
    Pairing,
}

/// `e`'s text, after "invalid cell: " when the cell file is what is wrong.
fn invalid_cell(e: &dyn std::fmt::Display, invalid: bool) -> String {
    if invalid {
        format!("invalid cell: {e}")
    } else {
        e.to_string()
    }
}

impl From<fmc_model::ModelError> for CellError {
    fn from(e: fmc_model::ModelError) -> CellError {
        CellError::Model(Box::new(e))
    }
}

impl CellError {
    pub(crate) fn device<E>(what: impl Into<String>, e: E) -> CellError
    where
        E: fmc_devices::Error + Send + Sync + 'static,
    {
        CellError::Device {
            what: what.into(),
            source: DeviceError::new(e),
        }
    }

    pub(crate) fn in_file(
        file: &Path,
        text: &str,
        span: Option<core::ops::Range<usize>>,
        key: &str,
        reason: FileReason,
    ) -> CellError {
        CellError::File {
            file: file.to_path_buf(),
            line: span.map(|s| line_of(text, s.start)),
            key: key.to_string(),
            reason,
        }
    }
}

pub(crate) use fmc_math::files::line_of;
