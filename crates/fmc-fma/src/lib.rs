//! Multi-input actuators: the Force/Motion Actuator (FMA) of thesis chapter 5, reproduced
//! and taken further, and the classes of multi-domain-input actuators of section 6.4.
//!
//! * [`gear`] — the 2-DOF star-compound gear train of figure 5-5: the tabular method of
//!   table 5-2 and the closed form of eq. 5-1..5-8, `[G_p^o] = [g₁ g₂]`, the scale `ρ`
//!   (eq. 5-12): for the thesis's radii `g₁ = 0.007341`, `g₂ = −0.10111`, `ρ = 13.77`.
//! * [`params`] — the prime movers of table 5-4 (damping converted from N·m/RPM), the
//!   as-designed and as-built link of table 5-3, gravity, the (assumed) ratings.
//! * [`actuator`] — the general multi-input actuator: `N` prime movers in velocity summing
//!   (series) or force summing (parallel) at chosen scales.
//! * [`reduced`] — the thesis's reduced model (eq. 5-13..5-23), internal motion eliminated
//!   by the weighted pseudo-inverse.
//! * [`coupled`] — every prime-mover shaft a state: the coupled 2-DOF gear train, with the
//!   internal motion, its energy and the dynamic coupling visible; prime-mover faults.
//! * [`control`] — computed-torque control with as-designed parameters on the as-built
//!   plant (eq. 5-28) plus the feedback it needs, the weighting of eq. 5-30/5-31, the
//!   homogeneous term of eq. 5-33..5-36 from a criterion of `fmc-criteria`.
//! * [`task`] — the deburring task: trapezoid (eq. 5-24, 5-25), burr zones (5-26), noisy
//!   disturbance (5-27), with the sign of `τ_ext` fmc takes.
//! * [`sim`] — the simulation loop, metrics (tracking performance, velocity and torque
//!   ratios, PVKE) and the energy ledger.
//! * [`envelope`] — torque–speed envelopes with the C ⊂ E ⊂ R regions of figure 5-12, swept
//!   in parallel.
//! * [`classes`] — FVA, FFA, VVA, FfA, VvA and the uni-domain baselines.
//! * [`compare`] — sample-by-sample agreement of two runs and a run's operating points.
//!
//! The reproduction of section 5.4 / table 6-2 (its report and figures) is built on this
//! crate in `fmc-repro`.
//!
//! ```
//! use fmc_fma::{gear::StarCompound, classes::ActuatorClass, sim::{AsBuilt, ModelKind, SimConfig}};
//! use fmc_fma::control::{ControlConfig, DesignModel};
//! use fmc_fma::task::DeburringTask;
//!
//! let c = StarCompound::thesis().closed_form();
//! assert!((c.g1 - 0.007341).abs() < 5e-7 && (c.g2 + 0.10111).abs() < 5e-6);
//!
//! // Two seconds of the deburring task on the thesis's reduced model.
//! let fma = ActuatorClass::Fva.build()?;
//! let cfg = SimConfig { duration: 2.0, record: false, ..SimConfig::default() };
//! let run = fma.simulate(ModelKind::Reduced, &AsBuilt::thesis(), &DesignModel::thesis(),
//!                        &ControlConfig::thesis(), &DeburringTask::thesis(), &cfg)?;
//! assert!(run.summary.all.pos_max < 0.01);
//! # Ok::<(), fmc_fma::FmaError>(())
//! ```
#![warn(missing_docs)]

pub mod actuator;
pub mod classes;
pub mod compare;
pub mod control;
pub mod coupled;
pub mod envelope;
mod error;
pub mod gear;
pub mod params;
pub mod plant;
pub mod reduced;
pub mod report;
pub mod sim;
pub mod task;

pub use error::FmaError;
