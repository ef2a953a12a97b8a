//! Spatial algebra for force/motion control.
//!
//! This crate is the support layer of fmc: it knows geometry and linear algebra, and
//! nothing about robots. Everything is in SI units (metres, radians, newtons, newton
//! metres); the thesis's inch-pound units enter only through [`units`].
//!
//! * [`Pose`]: a rigid transform (SE(3)) with composition, inverse, interpolation and the
//!   fixed-angle (X-Y-Z) Euler notation the thesis uses for end-effector poses
//!   (eq. 2-1, section 4.2).
//! * [`Twist`] and [`Wrench`]: spatial velocity `[v; ω]` and spatial force `[f; τ]`
//!   (eq. 2-8), always with the linear part first.
//! * [`force_transform`] and [`Pose::transform_wrench`]: the 6x6 spatial force transform
//!   **X** of eq. 3-8 and its use in the sensor-to-base chain of eq. 3-7 / 4-1
//!   ([`wrench_sensor_to_base_aligned`]).
//! * [`linalg`]: skew matrices, the weighted right pseudo-inverse (eq. 5-18) and its
//!   unweighted case (eq. 5-19), the null-space projector (eq. 5-34), damped least
//!   squares, and projection onto the span of given vectors (eq. 4-6..4-8).
//! * [`dense`]: dynamic-size decompositions (SVD, pseudo-inverse, least squares) on faer,
//!   for work off the control loop.
//! * [`files`]: the bounded read every loader uses ([`files::read_bounded`], 16 MiB by
//!   default) and the atomic write (temporary file and rename) of every report, figure,
//!   CSV and recording.
//!
//! Fixed-size routines here never allocate; the dynamic-size routines in [`linalg`] that
//! take an output argument do not allocate either, so they may run in a control cycle.
//!
//! ```
//! use fmc_math::{Pose, Wrench, Twist};
//! use nalgebra::Vector3;
//!
//! let base_from_tool = Pose::from_fixed_angles(0.1, 0.2, 0.3, 0.4, -0.2, 1.0);
//! let w_tool = Wrench::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.1, 0.0, -0.2));
//! let t_tool = Twist::new(Vector3::new(0.5, 0.0, 0.1), Vector3::new(0.0, 0.3, 0.0));
//! // Power is a scalar: it does not depend on the frame the pair is written in.
//! let p_tool = t_tool.power(&w_tool);
//! let p_base = base_from_tool.transform_twist(&t_tool).power(&base_from_tool.transform_wrench(&w_tool));
//! assert!((p_tool - p_base).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

pub mod dense;
mod error;
pub mod files;
pub mod linalg;
mod pose;
mod spatial;
pub mod text;
pub mod units;

pub use error::LinalgError;
pub use linalg::skew;
pub use pose::Pose;
pub use spatial::{
    Twist, Wrench, force_transform, motion_transform, wrench_sensor_to_base_aligned,
};

/// Re-export of the nalgebra version fmc uses, so downstream crates name the same types.
pub use nalgebra;
