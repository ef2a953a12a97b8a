//! Performance criteria as values with gradients, and performance envelopes.
//!
//! A *performance criterion* (thesis section 5.6) is a function of the inputs, outputs or
//! properties of a system that states a secondary task goal. In a redundant system — a
//! multi-input actuator with more prime movers than outputs, or a redundant arm — the
//! gradient of a criterion drives the homogeneous (null-space) term of the redundancy
//! resolution, `q̇₀ = k ∇h` (eq. 5-36) in `q̇ = G⁺u̇ + (I − G⁺G) q̇₀` (eq. 5-34). This crate
//! holds the criteria of table 5-5 so that actuator and arm code can share them:
//!
//! | table 5-5 column | here |
//! | --- | --- |
//! | force: force tracking error, force ellipsoids, load capacity | [`TrackingError`], [`ellipsoid::force_ellipsoid`], [`load`] |
//! | motion: motion tracking error, velocity ellipsoids, motion range | [`TrackingError`], [`ellipsoid::velocity_ellipsoid`], [`MotionRange`] |
//! | mixed: precision, disturbance rejection, power/energy, kinetic-energy partition | [`precision`], [`DisturbanceRejection`], [`ElectricalPower`], [`EnergyMeter`], [`KineticEnergy`], [`pvke`], [`PartitionTarget`] |
//! | (arms) | [`manipulability`] on a 6 × N Jacobian |
//!
//! The tracking errors of a recorded run are reported through [`TrackingStats`] (RMS,
//! largest, mean and bias of one error series) and [`response`]: settling time, overshoot,
//! contact impulse, lag by cross-correlation and RMS error, the response metrics of the
//! thesis's force-control runs (sections 4.3..4.5, table 6-3).
//!
//! Criteria that are functions of one vector (prime-mover velocities, joint positions)
//! implement [`Criterion`], whose `gradient` is exact (analytic) and checked against
//! finite differences in the tests. Criteria of a g-function matrix (ellipsoids, load
//! capacity, precision, manipulability) are free functions; where the matrix depends on a
//! configuration, their gradients take its derivatives (for an arm, the h-functions).
//!
//! [`envelope`] holds *performance envelopes* (eq. 5-32): point clouds of attainable
//! operating points, their classification into the conservative, enhanced and reserve
//! regions of figure 5-12 (`C ⊂ E ⊂ R`), boundaries, hulls and ranges.
//!
//! ```
//! use fmc_criteria::{Criterion, WeightedNorm, homogeneous_velocity};
//! use nalgebra::{Matrix2, Vector2};
//! // Eq. 5-33 with W = diag(1, 164.5) (eq. 5-30/5-31) around q̇_M0 = 0.
//! let h = WeightedNorm::new(Matrix2::new(1.0, 0.0, 0.0, 164.5), Vector2::zeros())?;
//! let qd_m = Vector2::new(40.0, -5.0);
//! assert!((h.value(&qd_m) - 0.5 * (1600.0 + 164.5 * 25.0)).abs() < 1e-9);
//! // Eq. 5-36 with k < 0: step against the gradient to minimise h.
//! let q0 = homogeneous_velocity(&h, &qd_m, -0.01);
//! assert!((q0 - h.gradient(&qd_m) * -0.01).norm() < 1e-12);
//! # Ok::<(), fmc_criteria::CriteriaError>(())
//! ```
#![warn(missing_docs)]

mod criterion;
mod disturbance;
pub mod ellipsoid;
pub mod envelope;
mod error;
pub mod load;
mod manip;
mod motion;
mod power;
pub mod precision;
pub mod response;
mod tracking;

pub use criterion::{
    Criterion, Domain, WeightedNorm, finite_difference_gradient, homogeneous_velocity,
};
pub use disturbance::{DisturbanceRejection, Summing};
pub use error::CriteriaError;
pub use manip::{manipulability, manipulability_gradient};
pub use motion::MotionRange;
pub use power::{
    ElectricalPower, EnergyMeter, KineticEnergy, MotorElectrical, PartitionTarget, pvke,
    pvke_gradient,
};
pub use tracking::{TrackingError, TrackingStats, tracking_performance};
