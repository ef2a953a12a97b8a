//! The hardware backend: PowerCube modules on a CAN bus (SocketCAN or socketcand) and an
//! ATI sensor (Net F/T over UDP or the serial controller), on the host's monotonic clock.
//! The same code serves a simulated cell served as hardware (`fmc sim cell`). Connecting
//! the devices (`connect::build`) needs the `hardware` feature; the motion guard's plumbing here
//! is compiled in every build (the run loop names it).
//!
//! The chain is shared ([`SharedChain`]) between the arm the cell drives and the motion
//! guard ([`fmc_powercube::guard::MotionGuard`]) a run holds around its control loop
//! (`run.rs`): the modules' comm watchdog is armed for the loop, and the loop is stopped
//! on a [`StopSignal`] (SIGINT / SIGTERM / SIGHUP through `fmc_rt::termination`, or
//! [`crate::Cell::stop_signal`]).

use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use fmc_can::AnyBus;
use fmc_devices::{Arm, ErrorType, JointCommands, JointStates, Timestamp};
use fmc_powercube::guard::Guarded;
use fmc_powercube::{PowerCubeChain, PowerCubeError};
use fmc_rt::{StopCause, StopSignal};

#[cfg(feature = "hardware")]
pub(crate) use connect::build;

/// A hardware cell's PowerCube chain, shared between the cell's arm (every [`Arm`] call
/// locks it; nothing else holds the lock between calls) and the run's motion guard
/// ([`Guarded`]).
#[derive(Debug, Clone)]
pub(crate) struct SharedChain(Arc<Mutex<PowerCubeChain<AnyBus>>>);

impl SharedChain {
    fn lock(&self) -> MutexGuard<'_, PowerCubeChain<AnyBus>> {
        // A panic while the chain was locked (in a driver call) leaves it usable: the
        // guard that is dropped on that panic still needs it to stop the modules.
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl ErrorType for SharedChain {
    type Error = PowerCubeError;
}

impl Arm for SharedChain {
    fn dof(&self) -> usize {
        self.lock().dof()
    }
    fn read(&mut self, states: &mut JointStates) -> Result<(), PowerCubeError> {
        self.lock().read(states)
    }
    fn write(&mut self, commands: &JointCommands) -> Result<(), PowerCubeError> {
        self.lock().write(commands)
    }
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), PowerCubeError> {
        self.lock().exchange(commands, states)
    }
}

impl Guarded for SharedChain {
    fn arm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        Guarded::arm_watchdog(&mut *self.lock())
    }
    fn disarm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        Guarded::disarm_watchdog(&mut *self.lock())
    }
    fn keep_alive(&mut self) -> Result<(), PowerCubeError> {
        Guarded::keep_alive(&mut *self.lock())
    }
    fn hold_still(&mut self) -> Result<(), PowerCubeError> {
        Guarded::hold_still(&mut *self.lock())
    }
    fn emergency_stop(&mut self) -> Result<(), PowerCubeError> {
        Guarded::emergency_stop(&mut *self.lock())
    }
    fn pause(&mut self, d: std::time::Duration) -> Result<(), PowerCubeError> {
        Guarded::pause(&mut *self.lock(), d)
    }
    fn time(&self) -> Timestamp {
        Guarded::time(&*self.lock())
    }
}

/// The process's SIGINT / SIGTERM / SIGHUP signal ([`fmc_rt::termination`]), installed
/// by the first hardware run; `None` if the handlers could not be installed.
/// Once raised it stays raised: the runs after it stop at their first cycle, and a
/// second signal ends the process (the modules' watchdog then stops them).
pub(crate) fn termination() -> Option<&'static StopSignal> {
    static SIGNAL: OnceLock<Option<StopSignal>> = OnceLock::new();
    SIGNAL
        .get_or_init(|| match fmc_rt::termination() {
            Ok(s) => Some(s),
            Err(e) => {
                tracing::warn!(error = %e, "no SIGINT / SIGTERM handling for hardware runs");
                None
            }
        })
        .as_ref()
}

/// Why a hardware run is to stop: the cell's own signal, then the process's.
pub(crate) fn stop_requested(cell: &StopSignal) -> Option<StopCause> {
    cell.raised()
        .or_else(|| termination().and_then(StopSignal::raised))
}

/// Connecting the devices of a hardware cell.
#[cfg(feature = "hardware")]
mod connect {
    use std::path::Path;
    use std::sync::{Arc, Mutex};

    use fmc_ati::netft::SideChannel;
    use fmc_ati::{NetFt, NetFtConfig, SensorConfig, SerialConfig, SerialFt};
    use fmc_can::BusSpec;
    use fmc_devices::{AnyClock, ForceTorqueSensor, WallClock};
    use fmc_powercube::{ChainConfig, ModuleTorqueMap, PowerCubeChain};

    use super::SharedChain;
    use crate::backend::Parts;
    use crate::cell::Backend;
    use crate::erased::{DynSensor, Erased};
    use crate::error::{BusError, CellError, Unsupported};
    use crate::file::{ArmSpec, CalibrationSource, SensorSpec};

    fn sensor_config(path: &Path) -> Result<SensorConfig, CellError> {
        let text = std::fs::read_to_string(path).map_err(|e| CellError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        SensorConfig::from_toml(&text).map_err(|e| CellError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Connects the sensor of a hardware cell on `clock`.
    fn sensor(spec: &SensorSpec, clock: WallClock) -> Result<DynSensor, CellError> {
        match spec {
            SensorSpec::NetFt {
                address,
                calibration,
                timeout,
            } => {
                let mut cfg = NetFtConfig::new(*address).with_clock(clock);
                cfg.timeout = *timeout;
                match calibration {
                    CalibrationSource::Device { http_port } => {
                        cfg.side_channel = SideChannel::Http { port: *http_port };
                    }
                    CalibrationSource::File(p) => {
                        cfg.side_channel = SideChannel::None;
                        cfg.calibration = Some(sensor_config(p)?.calibration);
                    }
                }
                let ft = NetFt::connect(cfg)
                    .map_err(|e| CellError::device(format!("Net F/T at {address}"), e))?;
                Ok(Box::new(Erased(ft)))
            }
            SensorSpec::Serial { port, baud, config } => {
                let cal = sensor_config(config)?.calibration;
                let ft = SerialFt::open(port, *baud, SerialConfig::new(cal).with_clock(clock))
                    .map_err(|e| CellError::device(format!("serial F/T on {port}"), e))?;
                let stream = ft.start_stream().map_err(|e| {
                    CellError::device(format!("serial F/T on {port}: streaming"), e)
                })?;
                Ok(Box::new(Erased(stream)))
            }
            SensorSpec::Simulated { .. } | SensorSpec::SimulatedNetFt { .. } => {
                Err(Unsupported::HardwareArmNeedsHardwareSensor.into())
            }
        }
    }

    /// Builds the hardware backend with the cell file's current–torque maps
    /// ([`crate::CellSpec::torque_maps`]: by address, each checked against the serial number
    /// its module reports; the others on parameter `0x07`); the chain is also given back
    /// shared, for the run's guard.
    pub(crate) fn build(
        arm: &ArmSpec,
        torque_maps: &[ModuleTorqueMap],
        sensor_spec: &SensorSpec,
    ) -> Result<(Parts, SharedChain), CellError> {
        let ArmSpec::PowerCube {
            bus,
            home,
            cycle_deadline,
        } = arm
        else {
            return Err(Unsupported::NotHardwareArm.into());
        };
        let clock = WallClock::new();
        let spec: BusSpec = bus
            .parse()
            .map_err(|e: fmc_can::BusSpecError| BusError::Spec(e))?;
        let bus_handle = spec.open().map_err(|e| BusError::Open {
            bus: bus.clone(),
            source: e,
        })?;
        let cfg = ChainConfig {
            cycle_deadline: *cycle_deadline,
            ..ChainConfig::default()
        };
        let mut chain = PowerCubeChain::discover_with_maps(bus_handle, cfg, torque_maps)
            .map_err(|e| CellError::device(format!("PowerCube modules on {bus}"), e))?;
        // Every device is opened and read before anything moves: a sensor that does not
        // answer stops the cell here, with the arm where it was.
        let mut sensor = sensor(sensor_spec, clock)?;
        sensor.read().map_err(|e| CellError::Device {
            what: "reading the F/T sensor before homing".into(),
            source: e,
        })?;
        if *home {
            chain
                .home_all(std::time::Duration::from_secs(60))
                .map_err(|e| CellError::device("homing", e))?;
        }
        let shared = SharedChain(Arc::new(Mutex::new(chain)));
        let parts = Parts {
            backend: Backend::Hardware,
            sensor,
            arm: Box::new(Erased(shared.clone())),
            pacer: Box::new(Erased(clock)),
            clock: AnyClock::Wall(clock),
            truth: None,
            keep: Vec::new(),
            inject: None,
        };
        Ok((parts, shared))
    }
}
