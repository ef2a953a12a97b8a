//! Generalized kinematics of serial chains (thesis chapter 2.1.1).
//!
//! * [`forward_kinematics`]: the pose of every link frame and of the tool frame.
//! * g-functions (first-order kinematic influence coefficients, eq. 2-5 / 2-9):
//!   [`compute_jacobian`] for the tool point, [`point_jacobian`] for any reference point
//!   fixed on any link (base or local components), [`point_translational_jacobian`] for the
//!   3 × N coefficients of a point (used at each centre of mass by the dynamics).
//! * h-functions (second-order coefficients, eq. 2-10 / 2-11): [`compute_hessian`],
//!   [`point_hessian`], and the product `q̇ᵀHq̇` ([`Hessian::contract`]).
//! * Inverse kinematics: damped least squares with joint limits and weights
//!   ([`solve_ik`], [`ik_step`]) and the closed form for the PowerCube's spherical-wrist
//!   geometry ([`PowerCubeIk`]).
//! * [`manipulability`], [`condition_number`] and [`singular_values`] of a Jacobian.
//! * Reports with a text form (`Display`) and a JSON form (`Serialize`): the pose
//!   ([`PoseReport`]), the Jacobian ([`JacobianReport`]) and an inverse-kinematics
//!   solution by either solver ([`IkReport::solve`]).
//!
//! The model/data split follows Pinocchio: a [`Chain`] is immutable and shared; a
//! [`ChainData`] is the preallocated workspace the algorithms write into. Nothing
//! allocates after `ChainData::new`, which `tests/no_alloc.rs` checks with a counting
//! allocator.
//!
//! ```
//! use fmc_kinematics::{Chain, ChainData, compute_jacobian, forward_kinematics};
//! let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
//! let chain = Chain::from_model(&model);
//! let mut data = ChainData::new(&chain);
//! let q = [0.1, -0.5, 1.0, 0.2, 0.8, -0.3];
//! let tool = *forward_kinematics(&chain, &mut data, &q);
//! let j = compute_jacobian(&chain, &mut data, &q);
//! assert_eq!(j.shape(), (6, 6));
//! // The end-effector velocity of eq. 2-5 for a joint-1 rate of 1 rad/s is a rotation
//! // about the base z axis.
//! assert!((j[(5, 0)] - 1.0).abs() < 1e-12);
//! assert!((j[(0, 0)] + tool.translation.y).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod analytic;
mod chain;
mod data;
mod error;
mod fk;
mod hessian;
mod ik;
mod jacobian;
mod manipulability;
mod report;

pub use analytic::{IkSolutions, PowerCubeIk};
pub use chain::{Chain, ChainJoint};
pub use data::{ChainData, Hessian};
pub use error::{AnalyticIkError, IkError};
pub use fk::forward_kinematics;
pub use hessian::{compute_hessian, point_hessian};
pub use ik::{IkOptions, IkResidual, IkSolution, ik_step, solve_ik};
pub use jacobian::{Frame, compute_jacobian, point_jacobian, point_translational_jacobian};
pub use manipulability::{condition_number, manipulability, singular_values};
pub use report::{IkMethod, IkReport, JacobianReport, PoseIkError, PoseReport, mid_range};
