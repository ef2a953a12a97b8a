//! Amtec / Schunk PowerCube modules over CAN (thesis section 3.1.1: the PR 110, PR 090 and
//! PW 090 modules of the 6-DOF testbed arm), speaking the "M5" protocol of
//! `shared/protocols/powercube-can.md` ("the reference"; sections cited as §n).
//!
//! * [`codec`] — every command and reply of the reference as typed values: reset, home,
//!   halt, watchdog, get/set extended with typed [`codec::ParamId`]s, set motion with
//!   every sub-ID (float and integer, plain and extended acknowledge), save, start
//!   motion, broadcast set-bit-rate; the 28-bit [`CubeState`] word and [`ShortState`]
//!   byte; little-endian IEEE-754. Pure; exact inverses; typed errors, never panics.
//! * [`bus`] — the CAN backends, which live in the `fmc-can` crate (shared with any other
//!   CAN device driver) and are re-exported here: SocketCAN (Linux, feature `socketcan`),
//!   a socketcand TCP client and server, the in-process [`bus::VirtualBus`] with a
//!   bit-timing model and arbitration in simulated or paced time, and [`bus::BusSpec`].
//!   Every driver here takes any `B: CanBus + Clock` ([`fmc_devices::CanBus`],
//!   [`fmc_devices::Clock`]) and takes every deadline from that clock.
//! * [`PowerCube`] — one module as a [`fmc_devices::JointModule`]: identify, reset, home
//!   and wait, halt, state; ramp, step, velocity and current (effort through the
//!   thesis's current–torque dead band, [`CurrentTorqueMap`]); parameters; faults as
//!   [`PowerCubeError::Fault`] with an [`fmc_devices::ErrorKind`].
//! * [`CurrentTorqueMapFile`] — a module's current–torque map file (what
//!   `fmc ident current-torque --out` writes; a cell file's `[arm] torque_maps` and
//!   `fmc powercube torque --torque-map` read it), checked against the module's serial.
//! * [`PowerCubeChain`] — N modules as one [`fmc_devices::Arm`]: pipelined reads and
//!   writes with a per-cycle deadline that names the late module, synchronised motion,
//!   comm watchdog, streaming [`PowerCubeChain::cycle`], which is also the chain's
//!   [`fmc_devices::Arm::exchange`] (one frame out and one back per module).
//! * [`guard`] — motion that never outlives its host: [`guard::MotionGuard`] arms the
//!   modules' comm watchdog and stops a module or a chain on a normal end (velocity 0),
//!   an error or a panic (HALT), and polls a stop signal (`fmc_rt::StopSignal`: SIGINT /
//!   SIGTERM / SIGHUP, whose handling is `fmc-rt`'s). The guard is itself a
//!   [`fmc_devices::JointModule`] (one module) and [`fmc_devices::Arm`] (a chain). For
//!   one-shot commands (`fmc powercube vel`) and a hardware cell's control loop alike.
//! * [`procedure`] — the motion procedures of `fmc powercube` as library calls: target
//!   selection, guarded homing, a guarded move, a held velocity, current or torque.
//! * `sim` (feature `sim`, on by default) — simulated modules (motor, harmonic drive,
//!   friction and dead band, internal loops, soft limits, brake, homing, injectable
//!   faults) that answer the same frames on any backend; parameters in
//!   `fixtures/modules/`. The only user of `fmc-dynamics`: a hardware build
//!   (`--no-default-features --features socketcan`) compiles neither.
//!
//! Protocol choices where the reference is uncertain, wiring, bit rates, the CLI and the
//! measured rates are in `docs/devices/powercube.md`.
//!
//! ```
//! # #[cfg(feature = "sim")]
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use std::time::Duration;
//! use fmc_devices::{Arm, JointCommand, JointCommands, JointStates};
//! use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
//! use fmc_powercube::sim::SimArm;
//! use fmc_powercube::{ChainConfig, PowerCubeChain};
//!
//! // The thesis's six-module arm on a simulated 1 Mbit/s bus.
//! let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
//! let _modules = SimArm::thesis(&bus)?;
//! let mut arm = PowerCubeChain::discover(bus.node(), ChainConfig::default())?;
//! arm.home_all(Duration::from_secs(30))?;
//! let mut cmd = JointCommands::new(arm.dof());
//! cmd.set_positions(&[0.2, -0.1, 0.3, 0.0, 0.1, 0.0])?;
//! arm.write(&cmd)?;
//! arm.wait_all_motion(Duration::from_secs(30))?;
//! let mut q = JointStates::new(arm.dof());
//! arm.read(&mut q)?;
//! assert!((q.as_slice()[2].position - 0.3).abs() < 3e-3);
//! # Ok(())
//! # }
//! # #[cfg(not(feature = "sim"))]
//! # fn main() {}
//! ```
#![warn(missing_docs)]

/// The CAN backends: the `fmc-can` crate, re-exported so `fmc_powercube::bus::…` paths
/// keep working.
pub use fmc_can as bus;

mod chain;
pub mod codec;
mod error;
pub mod guard;
pub mod link;
mod map_file;
mod module;
pub mod procedure;
mod report;
pub mod session;
#[cfg(feature = "sim")]
pub mod sim;

pub use chain::{ChainConfig, ChainStats, PositionMode, PowerCubeChain, ReadMode, WATCHDOG_PERIOD};
pub use codec::{ConfigWord, CubeState, Fault, ModuleId, ShortState};
pub use error::PowerCubeError;
pub use map_file::{CurrentTorqueMapFile, MapFileError, MapSpecError, ModuleTorqueMap};
pub use module::{
    CurrentTorqueMap, ModuleConfig, ModuleInfo, ModuleStatus, MotionFeedback, PowerCube,
    RecoverOptions, Recovery, state_error,
};
pub use report::{EffortReport, InfoReport, PositionUnit, RecoveryReport, StatusReport};
#[cfg(feature = "sim")]
pub use sim::ModuleSpec;
