//! The backends a cell is built on: what each gives the cell (sensor, arm, pacer,
//! clock, ground truth) and what it keeps alive.

use std::any::Any;

use fmc_devices::AnyClock;
use fmc_kinematics::Chain;
use fmc_model::RobotModel;

use crate::cell::{Backend, GroundTruth, SimWorld};
use crate::erased::{DynArm, DynPacer, DynSensor};
use crate::error::{CellError, Unsupported};
use crate::file::{ArmSpec, CellSpec, SensorSpec};

pub mod hardware;
pub mod hil;
pub mod sim;

/// The parts of a built backend.
pub(crate) struct Parts {
    pub backend: Backend,
    pub sensor: DynSensor,
    pub arm: DynArm,
    pub pacer: DynPacer,
    pub clock: AnyClock,
    pub truth: Option<Box<dyn GroundTruth>>,
    pub keep: Vec<Box<dyn Any>>,
    /// Injects a fault into the simulated devices (`false`: this backend cannot).
    pub inject: Option<Injector>,
}

/// A backend's fault injector ([`crate::InjectedFault`]).
pub(crate) type Injector = Box<dyn FnMut(crate::cell::InjectedFault) -> bool>;

/// The external wrench that overloads the sensor in [`crate::InjectedFault::SensorSaturated`]:
/// 3.2 kN upward on the tool (2.4 times the Gamma's 1,334 N axial capacity), as a surface
/// above the tool would push.
pub(crate) fn overload(_: f64, _: &fmc_math::Pose) -> fmc_math::nalgebra::Vector6<f64> {
    fmc_math::nalgebra::Vector6::new(0.0, 0.0, 3200.0, 0.0, 0.0, 0.0)
}

/// Builds the backend of `spec`, with a hardware cell's chain shared for the run's
/// motion guard (`None`: a simulated backend, unguarded).
pub(crate) fn build(
    spec: &CellSpec,
    model: &RobotModel,
    chain: &Chain,
    start_q: &[f64],
    world: &SimWorld,
) -> Result<(Parts, Option<hardware::SharedChain>), CellError> {
    let simulated = |p: Result<Parts, CellError>| p.map(|p| (p, None));
    match (&spec.arm, &spec.sensor) {
        (ArmSpec::ServoPlant, SensorSpec::Simulated { rate_hz }) => simulated(sim::build(
            model,
            chain,
            start_q,
            sim::servo(),
            *rate_hz,
            world,
        )),
        (ArmSpec::RigidPlant { omega_rad_per_s }, SensorSpec::Simulated { rate_hz }) => {
            simulated(sim::build(
                model,
                chain,
                start_q,
                fmc_sim::Fidelity::RigidBody {
                    omega: *omega_rad_per_s,
                },
                *rate_hz,
                world,
            ))
        }
        (ArmSpec::SimulatedPowerCube, SensorSpec::SimulatedNetFt { rate_hz }) => {
            simulated(hil::build(model, chain, start_q, *rate_hz, world))
        }
        (ArmSpec::PowerCube { .. }, SensorSpec::NetFt { .. } | SensorSpec::Serial { .. }) => {
            hardware::build(&spec.arm, &spec.torque_maps, &spec.sensor).map(|(p, c)| (p, Some(c)))
        }
        _ => Err(Unsupported::NoCell {
            cell: spec.name.clone(),
        }
        .into()),
    }
}
