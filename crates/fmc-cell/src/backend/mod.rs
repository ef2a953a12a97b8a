//! The backends a cell is built on: what each gives the cell (sensor, arm, pacer,
//! clock, ground truth) and what it keeps alive.

use std::any::Any;

use fmc_devices::{AnyClock, Arm, ErrorType, JointCommands, JointStates};
use fmc_kinematics::Chain;
use fmc_model::RobotModel;

use crate::cell::{Backend, GroundTruth, SimWorld};
use crate::erased::{DeviceError, DynArm, DynPacer, DynSensor};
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
    pub arm: CellArm,
    pub pacer: DynPacer,
    pub clock: AnyClock,
    pub truth: Option<Box<dyn GroundTruth>>,
    pub keep: Vec<Box<dyn Any>>,
    /// Injects a fault into the simulated devices (`false`: this backend cannot).
    pub inject: Option<Injector>,
}

/// A cell's arm: a simulated arm of any driver, or a hardware cell's PowerCube chain with
/// its motion guard, which a run puts on and ends ([`CellArm::guard`],
/// [`CellArm::unguard`]).
pub(crate) enum CellArm {
    /// An arm that needs no guard (a simulated plant, the simulated modules of `hil`).
    #[cfg_attr(
        not(feature = "sim"),
        allow(dead_code, reason = "only the sim backends")
    )]
    Any(DynArm),
    /// A hardware cell's chain.
    #[cfg(feature = "hardware")]
    PowerCube(Box<hardware::GuardedChain>),
}

impl CellArm {
    /// Whether this arm is a hardware chain (its runs are guarded and stop on a signal).
    pub(crate) fn is_hardware(&self) -> bool {
        match self {
            CellArm::Any(_) => false,
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(_) => true,
        }
    }

    /// Puts a hardware chain under its motion guard (the modules' comm watchdog armed)
    /// and installs the process's signal handling; nothing on other arms.
    ///
    /// # Errors
    /// The watchdog could not be armed.
    pub(crate) fn guard(&mut self) -> Result<(), CellError> {
        match self {
            CellArm::Any(_) => Ok(()),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => {
                c.guard()
                    .map_err(|e| CellError::device("arming the modules' watchdog", e))?;
                hardware::termination();
                Ok(())
            }
        }
    }

    /// Ends a hardware chain's guard if it is on: `hold` holds the joints still (the
    /// normal end), else the modules are halted; then the watchdog is off.
    ///
    /// # Errors
    /// The modules could not be stopped.
    pub(crate) fn unguard(&mut self, hold: bool) -> Result<(), CellError> {
        match self {
            CellArm::Any(_) => Ok(()),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => c
                .unguard(hold)
                .map_err(|e| CellError::device("stopping the modules", e)),
        }
    }

    /// Holds a hardware chain's joints still where they are; nothing on other arms.
    ///
    /// # Errors
    /// The modules could not be held (nor halted).
    pub(crate) fn hold_still(&mut self) -> Result<(), CellError> {
        match self {
            CellArm::Any(_) => Ok(()),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => c
                .hold_still()
                .map_err(|e| CellError::device("holding the arm", e)),
        }
    }
}

impl ErrorType for CellArm {
    type Error = DeviceError;
}

impl Arm for CellArm {
    fn dof(&self) -> usize {
        match self {
            CellArm::Any(a) => a.dof(),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => c.dof(),
        }
    }
    fn read(&mut self, states: &mut JointStates) -> Result<(), DeviceError> {
        match self {
            CellArm::Any(a) => a.read(states),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => c.read(states).map_err(DeviceError::new),
        }
    }
    fn write(&mut self, commands: &JointCommands) -> Result<(), DeviceError> {
        match self {
            CellArm::Any(a) => a.write(commands),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => c.write(commands).map_err(DeviceError::new),
        }
    }
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), DeviceError> {
        match self {
            CellArm::Any(a) => a.exchange(commands, states),
            #[cfg(feature = "hardware")]
            CellArm::PowerCube(c) => c.exchange(commands, states).map_err(DeviceError::new),
        }
    }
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

/// Builds the backend of `spec`. A backend this build was compiled without is
/// [`Unsupported::NotBuilt`].
pub(crate) fn build(
    spec: &CellSpec,
    model: &RobotModel,
    chain: &Chain,
    start_q: &[f64],
    world: &SimWorld,
) -> Result<Parts, CellError> {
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
        (ArmSpec::ServoPlant, SensorSpec::Simulated { rate_hz }) => {
            sim::build(model, chain, start_q, sim::servo(), *rate_hz, world)
        }
        #[cfg(feature = "sim")]
        (ArmSpec::RigidPlant { omega_rad_per_s }, SensorSpec::Simulated { rate_hz }) => sim::build(
            model,
            chain,
            start_q,
            fmc_sim::Fidelity::RigidBody {
                omega: *omega_rad_per_s,
            },
            *rate_hz,
            world,
        ),
        #[cfg(feature = "sim")]
        (ArmSpec::SimulatedPowerCube, SensorSpec::SimulatedNetFt { rate_hz }) => {
            hil::build(model, chain, start_q, *rate_hz, world)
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
            hardware::build(&spec.arm, &spec.torque_maps, &spec.sensor)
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
