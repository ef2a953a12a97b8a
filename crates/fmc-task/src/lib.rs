//! Task description for fmc (thesis sections 2.2, 4.5, 4.7, 5.4.2):
//!
//! * [`TaskFrame`]: the task frame formalism — each of six directions force- or
//!   velocity-controlled ([`AxisSpec`]), giving the selection matrix of hybrid control.
//! * [`Profile`]: reference profiles — constant, step, the trapezoid of eq. 5-24, the
//!   rectified sine of eq. 4-12, the quintic PCB-insertion force of eq. 4-15.
//! * [`PhaseMachine`]: the four phases of figure 4-17 (approach, contact transition,
//!   controlled contact, retract) with contact detection.
//! * [`Task`]: TOML task files (`fixtures/tasks/*.toml`) in the thesis's units at the edge,
//!   SI inside.
//!
//! ```
//! use fmc_task::Profile;
//! // Eq. 4-12: 3 lbf amplitude, 50 s period, peaks a quarter period after contact.
//! let p = Profile::RectifiedSine { amplitude: 3.0, period: 50.0 };
//! assert!((p.value(12.5) - 3.0).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

mod error;
mod file;
mod frame;
mod phases;
mod profile;

pub use error::TaskError;
pub use file::{LawSpec, Task};
pub use frame::{AxisSpec, TaskFrame};
pub use phases::{Phase, PhaseMachine, PhasePlan};
pub use profile::{Profile, pcb_insertion};
