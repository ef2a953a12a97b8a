//! The simulated fmc testbed (thesis chapter 3): the PowerCube arm as a plant, its F/T
//! sensor and the test surfaces, implementing the `fmc-devices` traits so the same control
//! code runs on simulation or hardware. It holds plants, contacts and simulated devices
//! only: it knows no controller and no task (the experiment rig and the task runner are in
//! `fmc-cell`, the thesis's experiments and their metrics in `fmc-repro`).
//!
//! * Plants ([`Fidelity`]): (a) [`ServoPlant`], the modules' own position servo (a
//!   second-order loop per joint with velocity and acceleration limits: the thesis's
//!   position-based control), (b) [`RigidPlant`], rigid-body dynamics from `fmc-dynamics`
//!   driven by joint torques (an inner computed-torque loop turns position targets into
//!   torques; contact wrenches enter through `Jᵀ W`).
//! * Contacts: [`ContactPlane`] of any pose with the series stiffness of eq. 3-9
//!   ([`series_stiffness`]), normal damping and Coulomb friction; presets
//!   [`COMPLIANT_SCALE_N_PER_M`] (eq. 4-13) and [`CORK_PAD_N_PER_M`] (fmc's documented
//!   choice); environment files ([`EnvironmentFile`], `fixtures/environments/*.toml`).
//! * An external hand force ([`ExternalForce`]) for the accommodation experiments.
//! * Devices: [`SimFtSensor`] (sensor-frame readings with the appendix-E mount, tool
//!   weight, bias and seeded noise at SNR 75) and [`WorldArm`]; scheduled [`FaultPlan`]
//!   (stale stream, NaN, device faults).
//!
//! Everything runs on simulated time and is deterministic for a given seed.
//!
//! ```
//! use std::sync::Arc;
//! use fmc_devices::{Arm, ForceTorqueSensor, JointStates};
//! use fmc_sim::{Fidelity, SensorModel, ServoParams, Testbed, World, WorldConfig, nominal_q};
//! let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
//! let chain = Arc::new(fmc_kinematics::Chain::from_model(&model));
//! let world = World::new(chain, WorldConfig {
//!     q0: nominal_q().to_vec(),
//!     fidelity: Fidelity::PositionServo(ServoParams::default()),
//!     substep: 1e-3,
//!     contacts: vec![],
//!     sensor: SensorModel::ideal(fmc_math::Pose::IDENTITY),
//!     faults: Default::default(),
//! })?;
//! let bed = Testbed::new(world);
//! let (mut arm, mut ft) = (bed.arm(), bed.sensor());
//! let mut s = JointStates::new(6);
//! arm.read(&mut s)?;
//! assert!((s.as_slice()[1].position + 30f64.to_radians()).abs() < 1e-12);
//! assert_eq!(ft.read()?.wrench.force.norm(), 0.0);
//! bed.advance(0.1)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod contact;
mod error;
mod plant;
mod world;

pub use contact::{
    COMPLIANT_SCALE_N_PER_M, CORK_PAD_N_PER_M, ContactPlane, EnvironmentFile, HandPushes, HandSpec,
    PlaneSpec, series_stiffness,
};
pub use error::SimError;
/// The workspace's one seeded generator, re-exported for the callers that randomise a
/// simulated run (pushes, fault schedules) with it.
pub use fmc_signal::SplitMix64;
pub use plant::{JointTarget, Plant, RigidPlant, ServoParams, ServoPlant};
pub use world::{
    ExternalForce, FaultPlan, Fidelity, STREAM_QUEUE_LEN, SensorModel, SharedWorld, SimFtSensor,
    Testbed, World, WorldArm, WorldConfig, nominal_q,
};
