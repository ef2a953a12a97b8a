//! The hardware backend: PowerCube modules on a CAN bus (SocketCAN or socketcand) and an
//! ATI sensor (Net F/T over UDP or the serial controller), on the host's monotonic clock.
//! The same code serves a simulated cell served as hardware (`fmc sim cell`). Connecting
//! the devices (`connect::build`) and the guarded chain need the `hardware` feature; the
//! stop signals polled here are compiled in every build (the run loop names them).
//!
//! A hardware cell's arm is its chain with the motion guard around it ([`GuardedChain`]):
//! the chain is guarded ([`fmc_powercube::guard::MotionGuard`]) from the first frame of a
//! run's move to the start pose to its end, and again from the first cycle of the loop to
//! its last (`cell.rs`, `run.rs`): the modules' comm watchdog is armed, the joints are held at the end, the
//! modules are halted on an error, and the run is stopped on a [`StopSignal`] (SIGINT /
//! SIGTERM / SIGHUP through `fmc_rt::termination`, or [`crate::Cell::stop_signal`]).

use std::sync::OnceLock;

use fmc_rt::{StopCause, StopSignal};

#[cfg(feature = "hardware")]
pub(crate) use connect::build;
#[cfg(feature = "hardware")]
pub(crate) use guarded::GuardedChain;

/// A hardware cell's chain, guarded while it moves.
#[cfg(feature = "hardware")]
mod guarded {
    use fmc_can::AnyBus;
    use fmc_devices::{Arm, ErrorType, JointCommands, JointStates};
    use fmc_powercube::guard::{Guarded, MotionGuard};
    use fmc_powercube::{PowerCubeChain, PowerCubeError};

    type Chain = PowerCubeChain<AnyBus>;

    /// The chain, idle between runs (the watchdog off) or under its motion guard.
    #[derive(Debug)]
    enum State {
        Idle(Chain),
        Guarded(MotionGuard<Chain>),
    }

    /// A hardware cell's arm: its PowerCube chain, under a [`MotionGuard`] while a run
    /// moves it ([`GuardedChain::guard`] to [`GuardedChain::unguard`]),
    /// idle between. Every [`Arm`] call goes to the chain — through the guard, which
    /// refreshes the watchdog when it is due, while guarded.
    #[derive(Debug)]
    pub(crate) struct GuardedChain(Option<State>);

    impl GuardedChain {
        /// The idle `chain`.
        pub(crate) fn new(chain: Chain) -> GuardedChain {
            GuardedChain(Some(State::Idle(chain)))
        }

        fn state(&mut self) -> &mut State {
            match &mut self.0 {
                Some(s) => s,
                // `0` is taken only inside `guard` and `unguard`, which put it back.
                None => unreachable!("a GuardedChain's state is always put back"),
            }
        }

        /// Puts the chain under its guard (the comm watchdog armed); already guarded, it
        /// stays so.
        ///
        /// # Errors
        /// The watchdog could not be armed (the chain stays idle).
        pub(crate) fn guard(&mut self) -> Result<(), PowerCubeError> {
            let (state, armed) = match self.0.take() {
                Some(State::Idle(c)) => match MotionGuard::try_new(c) {
                    Ok(g) => (State::Guarded(g), Ok(())),
                    Err((e, c)) => (State::Idle(c), Err(e)),
                },
                Some(s @ State::Guarded(_)) => (s, Ok(())),
                None => unreachable!("a GuardedChain's state is always put back"),
            };
            self.0 = Some(state);
            armed
        }

        /// Ends the guard, if it is on: `hold` — the normal end — holds the joints still
        /// ([`MotionGuard::finish`]); else the modules are halted ([`MotionGuard::abort`],
        /// as a guard dropped unfinished). Then the watchdog is off and the chain idle.
        ///
        /// # Errors
        /// The stop or the watchdog's release failed (the chain is idle all the same; the
        /// modules were halted, or their watchdog stops them).
        pub(crate) fn unguard(&mut self, hold: bool) -> Result<(), PowerCubeError> {
            let g = match self.0.take() {
                Some(State::Guarded(g)) => g,
                idle => {
                    self.0 = idle;
                    return Ok(());
                }
            };
            if !hold {
                tracing::warn!("the run failed while the arm was guarded: halting");
            }
            let (chain, ended) = g.end(hold);
            self.0 = Some(State::Idle(chain));
            ended
        }

        /// Holds the joints still where they are (velocity 0; a module that refuses is
        /// halted), guarded or not.
        ///
        /// # Errors
        /// Bus errors, or the halt failed too.
        pub(crate) fn hold_still(&mut self) -> Result<(), PowerCubeError> {
            match self.state() {
                State::Guarded(g) => Guarded::hold_still(&mut **g),
                State::Idle(c) => Guarded::hold_still(c),
            }
        }
    }

    impl ErrorType for GuardedChain {
        type Error = PowerCubeError;
    }

    /// The chain's joints, through the guard while it is on.
    impl Arm for GuardedChain {
        fn dof(&self) -> usize {
            match &self.0 {
                Some(State::Guarded(g)) => Arm::dof(g),
                Some(State::Idle(c)) => c.dof(),
                None => unreachable!("a GuardedChain's state is always put back"),
            }
        }
        fn read(&mut self, states: &mut JointStates) -> Result<(), PowerCubeError> {
            match self.state() {
                State::Guarded(g) => g.read(states),
                State::Idle(c) => c.read(states),
            }
        }
        fn write(&mut self, commands: &JointCommands) -> Result<(), PowerCubeError> {
            match self.state() {
                State::Guarded(g) => g.write(commands),
                State::Idle(c) => c.write(commands),
            }
        }
        fn exchange(
            &mut self,
            commands: &JointCommands,
            states: &mut JointStates,
        ) -> Result<(), PowerCubeError> {
            match self.state() {
                State::Guarded(g) => g.exchange(commands, states),
                State::Idle(c) => c.exchange(commands, states),
            }
        }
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

    use fmc_ati::netft::SideChannel;
    use fmc_ati::{NetFt, NetFtConfig, SensorConfig, SerialConfig, SerialFt};
    use fmc_can::BusSpec;
    use fmc_devices::{AnyClock, ForceTorqueSensor, WallClock};
    use fmc_powercube::{ChainConfig, ModuleTorqueMap, PowerCubeChain};

    use super::GuardedChain;
    use crate::backend::{CellArm, Parts};
    use crate::cell::Backend;
    use crate::erased::{DynSensor, Erased};
    use crate::error::{BusError, CellError, Unsupported};
    use crate::file::{ArmSpec, CalibrationSource, SensorSpec};

    pub(super) fn sensor_config(path: &Path) -> Result<SensorConfig, CellError> {
        let text = std::fs::read_to_string(path).map_err(|source| CellError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        SensorConfig::from_toml(&text).map_err(|source| CellError::SensorConfig {
            path: path.to_path_buf(),
            source,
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
    /// its module reports; the others on parameter `0x07`). The arm is the chain with its
    /// motion guard ([`GuardedChain`]), idle until a run.
    pub(crate) fn build(
        arm: &ArmSpec,
        torque_maps: &[ModuleTorqueMap],
        sensor_spec: &SensorSpec,
    ) -> Result<Parts, CellError> {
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
        // Homing is not under the guard (the modules end it themselves at their home
        // switch); the runs are.
        if *home {
            chain
                .home_all(std::time::Duration::from_secs(60))
                .map_err(|e| CellError::device("homing", e))?;
        }
        let chain = GuardedChain::new(chain);
        Ok(Parts {
            backend: Backend::Hardware,
            sensor,
            arm: CellArm::PowerCube(Box::new(chain)),
            pacer: Box::new(Erased(clock)),
            clock: AnyClock::Wall(clock),
            truth: None,
            keep: Vec::new(),
            inject: None,
        })
    }
}

#[cfg(test)]
#[cfg(feature = "hardware")]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        reason = "test code"
    )]
    use crate::CellError;

    #[test]
    fn a_sensor_config_that_cannot_be_read_keeps_the_os_error_and_a_bad_one_names_its_file() {
        let missing = fmc_testkit::fixture("cells/no-such-calibration.toml");
        let e = super::connect::sensor_config(&missing).unwrap_err();
        let CellError::Io { path, source } = &e else {
            panic!("{e:?}");
        };
        assert_eq!(path, &missing);
        assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        assert_eq!(e.to_string(), format!("{}: {source}", missing.display()));
        assert!(std::error::Error::source(&e).is_some());

        // A cell file is TOML, but not a sensor's configuration.
        let not_config = fmc_testkit::fixture("cells/socketcand-netft.toml");
        let e = super::connect::sensor_config(&not_config).unwrap_err();
        let CellError::SensorConfig { path, source } = &e else {
            panic!("{e:?}");
        };
        assert_eq!(path, &not_config);
        assert!(matches!(source, fmc_ati::AtiError::Config(_)), "{source:?}");
        assert!(
            e.to_string()
                .starts_with(&format!("{}: ", not_config.display())),
            "{e}"
        );
    }
}
