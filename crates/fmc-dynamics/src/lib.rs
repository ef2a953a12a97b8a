//! Rigid-body dynamics of serial chains (thesis section 2.1.2), computed three independent
//! ways that must agree:
//!
//! * the recursive Newton-Euler algorithm ([`rnea`], [`gravity_torques`],
//!   [`coriolis_centrifugal`], [`rnea_with_tool_load`]), whose outward pass
//!   ([`outward_pass`]: link velocities and accelerations) also feeds the joint-torque
//!   regressor of `fmc-ident`;
//! * the composite rigid body algorithm for the mass matrix ([`mass_matrix`]) plus the RNEA
//!   bias;
//! * the Thomas-Tesar influence-coefficient (GKIC) form on the g- and h-functions of
//!   `fmc-kinematics`: effective inertia `I*` (eq. 2-13, [`effective_inertia`]), inertia
//!   power array `P*` (eq. 2-14, [`inertia_power`]), and the joint torque of eq. 2-15 with
//!   gravity and point loads ([`gkic_torque`]); plus a Coriolis matrix with `Ṁ − 2C`
//!   skew-symmetric ([`coriolis_matrix`]).
//!
//! Also: forward dynamics by CRBA and Cholesky ([`forward_dynamics`]), energies,
//! fixed-step integrators (RK4 as OSCAR's `RRRungeKutta`, semi-implicit Euler) over small
//! system traits, joint friction (Coulomb + viscous, Stribeck, the thesis's eq. 5-29), the
//! armature-controlled DC motor of eq. 5-14, and a simulated arm plant.
//!
//! Reports with a text form (`Display`) and, with the `serde` feature, a JSON form: the
//! inverse dynamics at a state with its terms ([`InverseDynamics`]) and a free-running
//! simulation under constant joint torques ([`simulate::ConstantTorque`]).
//!
//! Model/data split as in `fmc-kinematics`: an immutable `Chain` and a [`DynamicsData`]
//! workspace sized once; no algorithm allocates per call (`tests/no_alloc.rs`).
//!
//! ```
//! use fmc_dynamics::{DynamicsData, mass_matrix, rnea, coriolis_centrifugal, gravity_torques};
//! let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
//! let chain = fmc_kinematics::Chain::from_model(&model);
//! let mut data = DynamicsData::new(&chain);
//! let (q, qd, qdd) = ([0.1, -0.4, 0.8, 0.2, 0.5, -0.3], [0.5; 6], [0.2; 6]);
//! let tau = rnea(&chain, &mut data, &q, &qd, &qdd).clone();
//! let m = mass_matrix(&chain, &mut data, &q).clone();
//! let c = coriolis_centrifugal(&chain, &mut data, &q, &qd).clone();
//! let g = gravity_torques(&chain, &mut data, &q).clone();
//! // τ = M q̈ + c + g
//! let qdd = nalgebra::DVector::from_row_slice(&qdd);
//! assert!((tau - (m * qdd + c + g)).amax() < 1e-10);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod crba;
mod data;
mod energy;
mod error;
mod forward;
pub mod friction;
mod gkic;
pub mod integrate;
pub mod motor;
mod plant;
mod report;
mod rnea;
pub mod simulate;

pub use crba::mass_matrix;
pub use data::DynamicsData;
pub use energy::{kinetic_energy, potential_energy};
pub use error::DynamicsError;
pub use forward::forward_dynamics;
pub use friction::{Friction, FrictionLaw};
pub use gkic::{PointLoad, coriolis_matrix, effective_inertia, gkic_torque, inertia_power};
pub use integrate::{MechanicalSystem, OdeSystem, Rk4, SemiImplicitEuler};
pub use motor::{DcMotor, MotorState};
pub use plant::ArmPlant;
pub use report::InverseDynamics;
pub use rnea::{
    LinkMotion, coriolis_centrifugal, gravity_torques, outward_pass, rnea, rnea_with_tool_load,
};
