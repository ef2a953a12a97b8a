//! Task description for fmc (thesis sections 2.2, 4.5, 4.7, 5.4.2):
//!
//! * [`Task`]: a task in SI — robot, start pose ([`StartPose`]), limits ([`TaskLimits`]),
//!   redundancy resolution ([`Redundancy`]) and phases ([`PhaseSpec`]), each a law
//!   ([`PhaseLaw`]) over the six axes of a task frame (the task frame formalism of section
//!   2.2.2: each axis force-, velocity- or position-controlled or held, [`AxisSpec`]) with
//!   exit conditions ([`Exit`]). Read from TOML task files (`docs/task-format.md`): SI keys
//!   with the unit in the key name, the thesis's units as named alternatives, gains
//!   rate-independent unless a key says per cycle, every error naming file, line and key.
//! * [`Profile`]: reference profiles — constant, step, the trapezoid of eq. 5-24, the
//!   rectified sine of eq. 4-12, the quintic PCB-insertion force of eq. 4-15.
//! * [`PhaseMachine`]: the four phases of figure 4-17 (approach, contact transition,
//!   controlled contact, retract) with contact detection.
//! * [`ContactTask`]: the single-law contact task of chapter 4, made a [`Task`] by
//!   [`Task::from_contact`].
//!
//! ```
//! use fmc_task::Profile;
//! // Eq. 4-12: 3 lbf amplitude, 50 s period, peaks a quarter period after contact.
//! let p = Profile::RectifiedSine { amplitude: 3.0, period: 50.0 };
//! assert!((p.value(12.5) - 3.0).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

mod describe;
mod doc;
mod error;
mod file;
mod phases;
mod profile;
mod spec;

pub use describe::{Si, TaskDescription, lexically_normal};
pub use error::{KeyPlaces, Place, Reason, TaskError, TaskWarning};
pub use file::Task;
pub use phases::{Phase, PhaseMachine, PhasePlan};
pub use profile::{Profile, pcb_insertion};
pub use spec::{
    AXIS_NAMES, AxisSpec, Condition, ContactTask, Exit, FixtureGeometry, LawSpec,
    NullSpaceCriterion, PhaseLaw, PhaseSpec, PlantFidelity, Redundancy, StartPose, TaskLimits,
    frame_with_z,
};
