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
#[cfg(feature = "sim")]
pub mod hil;
#[cfg(feature = "sim")]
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
#[cfg(feature = "sim")]
pub(crate) fn overload(_: f64, _: &fmc_math::Pose) -> fmc_math::nalgebra::Vector6<f64> {
    fmc_math::nalgebra::Vector6::new(0.0, 0.0, 3200.0, 0.0, 0.0, 0.0)
}

/// Builds the backend of `spec`, with a hardware cell's chain shared for the run's
/// motion guard (`None`: a simulated backend, unguarded). A backend this build was
/// compiled without is [`Unsupported::NotBuilt`].
pub(crate) fn build(
    spec: &CellSpec,
    model: &RobotModel,
    chain: &Chain,
    start_q: &[f64],
    world: &SimWorld,
) -> Result<(Parts, Option<hardware::SharedChain>), CellError> {
    #[cfg(feature = "sim")]
    let simulated = |p: Result<Parts, CellError>| p.map(|p| (p, None));
    #[cfg(not(feature = "sim"))]
    let _ = (model, chain, start_q, world);
    #[cfg(not(all(feature = "sim", feature = "hardware")))]
    let not_built = |backend: Backend, feature: &'static str| -> CellError {
        Unsupported::NotBuilt {
            cell: spec.name.clone(),
            backend: backend.name(),
            feature,
        }
        .into()
    };
    match (&spec.arm, &spec.sensor) {
        #[cfg(feature = "sim")]
        (ArmSpec::ServoPlant, SensorSpec::Simulated { rate_hz }) => simulated(sim::build(
            model,
            chain,
            start_q,
            sim::servo(),
            *rate_hz,
            world,
        )),
        #[cfg(feature = "sim")]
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
        #[cfg(feature = "sim")]
        (ArmSpec::SimulatedPowerCube, SensorSpec::SimulatedNetFt { rate_hz }) => {
            simulated(hil::build(model, chain, start_q, *rate_hz, world))
        }
        #[cfg(not(feature = "sim"))]
        (ArmSpec::ServoPlant | ArmSpec::RigidPlant { .. }, SensorSpec::Simulated { .. }) => {
            Err(not_built(Backend::Sim, "sim"))
        }
        #[cfg(not(feature = "sim"))]
        (ArmSpec::SimulatedPowerCube, SensorSpec::SimulatedNetFt { .. }) => {
            Err(not_built(Backend::Hil, "sim"))
        }
        #[cfg(feature = "hardware")]
        (ArmSpec::PowerCube { .. }, SensorSpec::NetFt { .. } | SensorSpec::Serial { .. }) => {
            hardware::build(&spec.arm, &spec.torque_maps, &spec.sensor).map(|(p, c)| (p, Some(c)))
        }
        #[cfg(not(feature = "hardware"))]
        (ArmSpec::PowerCube { .. }, SensorSpec::NetFt { .. } | SensorSpec::Serial { .. }) => {
            Err(not_built(Backend::Hardware, "hardware"))
        }
        _ => Err(Unsupported::NoCell {
            cell: spec.name.clone(),
        }
        .into()),
    }
}

/// What a build without one of the backends says (run with `--no-default-features
/// --features hardware`, or `--features sim`).
#[cfg(test)]
#[cfg(not(all(feature = "sim", feature = "hardware")))]
mod tests {
    use crate::{Cell, CellError, CellSpec, SimWorld, Unsupported};

    fn build(spec: &CellSpec) -> Result<Cell, CellError> {
        let robot = fmc_testkit::fixture("robots/powercube.toml");
        Cell::build(spec, &robot, &SimWorld::default())
    }

    #[cfg(not(feature = "sim"))]
    #[test]
    fn a_build_without_sim_refuses_the_simulated_presets_by_name() {
        for (preset, backend) in [("sim", "sim"), ("hil", "hil")] {
            let spec = CellSpec::preset(preset).unwrap();
            let e = build(&spec).unwrap_err();
            assert!(
                matches!(
                    &e,
                    CellError::Unsupported(Unsupported::NotBuilt { backend: b, feature: "sim", .. })
                        if *b == backend
                ),
                "{e}"
            );
            assert!(e.to_string().contains("without the `sim` feature"), "{e}");
        }
    }

    #[cfg(not(feature = "hardware"))]
    #[test]
    fn a_build_without_hardware_refuses_a_hardware_cell_by_name() {
        let text = "[sensor]\nkind = \"netft\"\naddress = \"127.0.0.1:49152\"\n\
                    calibration = \"device\"\n[arm]\nkind = \"powercube\"\nbus = \"socketcan:can0\"\n";
        let spec = CellSpec::parse(text, std::path::Path::new("lab.toml")).unwrap();
        let e = build(&spec).unwrap_err();
        assert!(
            matches!(
                &e,
                CellError::Unsupported(Unsupported::NotBuilt {
                    backend: "hardware",
                    feature: "hardware",
                    ..
                })
            ),
            "{e}"
        );
    }
}
