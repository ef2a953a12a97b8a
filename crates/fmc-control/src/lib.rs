//! Control systems of fmc (the thesis's OSCAR `RRControl` family, section 3.2 and
//! chapter 4).
//!
//! * Joint and torque-level control: [`ComputedTorquePd`] (figure 3-13), [`Impedance`],
//!   [`ActiveStiffness`].
//! * The position-based Cartesian laws of chapter 4, each a [`CartesianLaw`]:
//!   [`Accommodation`] (eq. 4-2 / 4-3), [`VirtualSpring`] (eq. 4-4 / 4-5),
//!   [`VirtualFixture`] (plane eq. 4-6..4-8, and line), [`ForcePid`] (eq. 4-10),
//!   [`CompliantControl`] (eq. 4-11), [`HybridControl`] (selection matrix in a task frame),
//!   [`Admittance`] (mass-damper-spring target); [`GuardedApproach`] puts the approach
//!   and contact detection of figure 4-17 in front of any of them.
//! * Resolution of Cartesian displacements to joints: [`Resolver`] with the g-function
//!   inverse, damped least squares, or a weighted pseudo-inverse with a null-space
//!   [`ArmCriterion`]: any table 5-5 criterion of `fmc-criteria` on the joints
//!   ([`JointCriterion`], e.g. motion range) or the arm's [`Manipulability`].
//! * The [`Supervisor`]: wrench, speed, workspace, joint and following-error limits, NaN
//!   guards, a stale-sensor watchdog; every stop is a typed [`StopReason`].
//! * [`PositionForceController`]: one full position-based cycle over any
//!   [`fmc_devices::ForceTorqueSensor`] and [`fmc_devices::Arm`], allocation-free.
//! * [`LoopRunner`]: fixed rate on any [`fmc_devices::Pacer`] (wall clock, simulated time)
//!   with [`CycleStats`].
//!
//! Units are SI throughout; the thesis's mm/lbf gains enter through
//! [`gains_mm_per_lbf`]. See `docs/control.md` for each law's equation and use.
//!
//! ```
//! use fmc_control::{CartesianLaw, CartesianState, CompliantControl, gains_mm_per_lbf};
//! use fmc_math::{Pose, nalgebra::Vector6, units::lbf_to_n};
//! // Eq. 4-11 with K_P = 0.01 mm/lbf per cycle and a 5 lbf reference.
//! let mut law = CompliantControl::new(
//!     gains_mm_per_lbf([0.0, 0.0, 0.01]),
//!     Vector6::new(0.0, 0.0, lbf_to_n(5.0), 0.0, 0.0, 0.0),
//! )?;
//! let du = law.step(&CartesianState { wrench: Vector6::zeros(), pose: Pose::IDENTITY, dt: 1.0 / 15.0 })?;
//! assert!((du[2] + 0.05e-3).abs() < 1e-12); // 0.05 mm toward the surface this cycle
//! # Ok::<(), fmc_control::ControlError>(())
//! ```
#![warn(missing_docs)]

mod cartesian;
mod controller;
mod error;
mod guarded;
mod joint;
mod null_space;
mod resolve;
mod runner;
mod supervisor;
mod task_controller;
mod task_law;
mod torque;

pub use cartesian::{
    Accommodation, Admittance, CartesianLaw, CartesianState, CompliantControl, ForcePid,
    HybridControl, THESIS_DEAD_BAND_N, VirtualFixture, VirtualSpring, gains_mm_per_lbf,
};
pub use controller::{CycleReport, PositionForceController};
pub use error::ControlError;
pub use guarded::{ApproachPhase, GuardedApproach};
pub use joint::{ActiveStiffness, ComputedTorquePd, Impedance};
pub use null_space::{ArmCriterion, Goal, JointCriterion, Manipulability, joint_range_boxed};
pub use resolve::{Resolution, Resolver};
pub use runner::{CycleStats, LoopRunner, RATE_RANGE_HZ};
pub use supervisor::{
    DEFAULT_FOLLOWING_ERROR_RAD, JointLimitPolicy, SafetyLimits, SensorVerdict, StabilityLimits,
    StopDetail, StopReason, Supervisor, saturated,
};
pub use task_controller::TaskController;
pub use task_law::TaskLaw;
pub use torque::TorqueTaskController;
