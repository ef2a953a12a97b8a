//! A simulated cell served as hardware (`fmc sim cell`): simulated PowerCube modules on a
//! paced virtual CAN bus served over socketcand, and the Net F/T simulator on UDP (with its
//! HTTP side channel), sharing one contact world that follows the modules — the sensor
//! sees the contact at the pose the modules actually reach. Everything runs on the wall
//! clock; to a client it is a PowerCube arm and a Net F/T box on the network.

use std::net::SocketAddr;
use std::path::PathBuf;

use fmc_ati::{NetFtSimConfig, NetFtSimulator};
use fmc_can::{BitRate, ClockMode, SocketcandServer, VirtualBus};
use fmc_kinematics::Chain;
use fmc_model::LoadOptions;
use fmc_powercube::sim::SimArm;

use crate::backend::hil::ModuleWorld;
use crate::cell::{GroundTruth, SimWorld};
use crate::error::{BusError, CellError, Unsupported};

/// How to serve a simulated cell. The robot file is read with the default load options
/// (its one candidate tip, joints off the chain at 0); [`SimulatedCell::serve_with`] takes
/// a tip and locks.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    /// The robot file (the thesis's PowerCube: six modules, ids 1..=6).
    pub robot: PathBuf,
    /// The contact environment and the sensor noise seed.
    pub world: SimWorld,
    /// The socketcand server's address.
    pub can: SocketAddr,
    /// The bus name clients `open` (`can0`).
    pub bus_name: String,
    /// The Net F/T simulator's RDT address.
    pub netft: SocketAddr,
    /// Its HTTP side channel (`netftapi2.xml`); `None`: the RDT port + 1.
    pub http: Option<SocketAddr>,
    /// RDT stream rate, Hz (a real box: up to 7000).
    pub rdt_rate_hz: u32,
}

/// A running simulated cell; serves until dropped.
pub struct SimulatedCell {
    server: SocketcandServer,
    netft: NetFtSimulator,
    modules: SimArm,
    world: ModuleWorld,
    _bus: VirtualBus,
    /// The served bus's name (`socketcand:HOST:PORT/NAME`).
    bus_name: String,
    /// The module whose faults are injected (0-based joint).
    wrist: usize,
    /// How the robot file was read (given on to [`SimulatedCell::hardware_spec`]).
    robot_options: LoadOptions,
}

impl core::fmt::Debug for SimulatedCell {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SimulatedCell")
            .field("can", &self.server.addr())
            .field("netft", &self.netft.addr())
            .finish_non_exhaustive()
    }
}

impl SimulatedCell {
    /// Starts the modules, the socketcand server and the Net F/T simulator, the robot file
    /// read with the default load options ([`SimulatedCell::serve_with`]).
    ///
    /// # Errors
    /// [`CellError`] for a robot or environment that does not load, or an address that
    /// cannot be bound.
    pub fn serve(config: &ServeConfig) -> Result<SimulatedCell, CellError> {
        Self::serve_with(config, &LoadOptions::default())
    }

    /// As [`SimulatedCell::serve`], with the robot file read with `robot_options`: the tip
    /// link and the locked joints of a URDF (`docs/model-format.md`, "Your robot's URDF").
    ///
    /// # Errors
    /// As [`SimulatedCell::serve`]; [`CellError::Model`] also for options that do not fit
    /// the file; [`CellError::Bus`] ([`BusError::Serve`]) if the socketcand server cannot
    /// start.
    pub fn serve_with(
        config: &ServeConfig,
        robot_options: &LoadOptions,
    ) -> Result<SimulatedCell, CellError> {
        let model = fmc_model::load_with(&config.robot, robot_options)?;
        let chain = Chain::from_model(&model);
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
        let modules = SimArm::thesis(&bus)
            .map_err(|e| CellError::device("starting the simulated modules", e))?;
        let q0 = vec![0.0; chain.dof()];
        let world = ModuleWorld::new(&model, &chain, &modules, &q0, &config.world)?;
        let server =
            SocketcandServer::spawn(config.can, bus.clone(), &config.bus_name).map_err(|e| {
                BusError::Serve {
                    addr: config.can,
                    source: e,
                }
            })?;
        let mut cfg = NetFtSimConfig::new(config.netft);
        cfg.http_bind = Some(config.http.unwrap_or_else(|| {
            let mut a = config.netft;
            a.set_port(config.netft.port().wrapping_add(1));
            a
        }));
        cfg.rate_hz = config.rdt_rate_hz;
        // The world's sensor model adds the noise and the bias.
        cfg.snr = f64::INFINITY;
        let source = {
            let world = world.clone();
            let bus = bus.clone();
            move |_t: f64| world.sample(bus.now())
        };
        let netft = NetFtSimulator::spawn(cfg, source)
            .map_err(|e| CellError::device(format!("Net F/T simulator on {}", config.netft), e))?;
        Ok(SimulatedCell {
            server,
            netft,
            modules,
            world,
            _bus: bus,
            bus_name: config.bus_name.clone(),
            wrist: chain.dof().saturating_sub(1).min(2),
            robot_options: robot_options.clone(),
        })
    }

    /// The socketcand address.
    pub fn can_addr(&self) -> SocketAddr {
        self.server.addr()
    }

    /// The RDT address.
    pub fn netft_addr(&self) -> SocketAddr {
        self.netft.addr()
    }

    /// The HTTP side channel's address.
    pub fn http_addr(&self) -> Option<SocketAddr> {
        self.netft.http_addr()
    }

    /// The spec of a hardware cell that drives this served cell over the wire: the
    /// `sim` preset with `robot` as the arm's model (read with the load options the cell
    /// was served with: give the served robot file), the PowerCube chain over socketcand
    /// (homed when the cell is built; `cycle_deadline` for each read of every module) and
    /// the Net F/T over UDP (`sensor_timeout`), calibrated through the HTTP side channel.
    ///
    /// # Errors
    /// [`Unsupported::NoSideChannel`] when the cell is served without the HTTP side channel (its
    /// calibration then has to come from a file: set [`SensorSpec::NetFt`]'s yourself).
    ///
    /// [`SensorSpec::NetFt`]: crate::SensorSpec::NetFt
    pub fn hardware_spec(
        &self,
        robot: PathBuf,
        cycle_deadline: std::time::Duration,
        sensor_timeout: std::time::Duration,
    ) -> Result<crate::CellSpec, CellError> {
        let http = self.http_addr().ok_or(Unsupported::NoSideChannel)?;
        let mut spec = crate::CellSpec::preset("sim")?;
        spec.name = "served".into();
        spec.robot = Some(robot);
        spec.robot_options = self.robot_options.clone();
        spec.arm = crate::ArmSpec::PowerCube {
            bus: format!("socketcand:{}/{}", self.can_addr(), self.bus_name),
            home: true,
            cycle_deadline,
        };
        spec.sensor = crate::SensorSpec::NetFt {
            address: self.netft_addr(),
            calibration: crate::CalibrationSource::Device {
                http_port: http.port(),
            },
            timeout: sensor_timeout,
        };
        Ok(spec)
    }

    /// Whether every simulated module still runs.
    pub fn is_running(&self) -> bool {
        self.modules.is_running()
    }

    /// Injects `fault` into the served simulators now, as the `hil` backend does
    /// ([`crate::Cell::schedule_fault`], `docs/reliability.md`): the Net F/T box's fault
    /// handle, the modules (joint 3), the contact world, the bus. `false` if these devices
    /// cannot have it (`sensor-nan`: RDT records are integer counts).
    pub fn inject(&self, fault: crate::InjectedFault) -> bool {
        crate::backend::hil::inject(
            fault,
            &self.netft.faults(),
            &self.world,
            &self._bus,
            self.wrist,
        )
    }

    /// The true contact force now, N, base frame (as of the last sensor record).
    pub fn contact_force(&self) -> fmc_math::nalgebra::Vector3<f64> {
        self.world.contact_force()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

    use super::*;

    fn config(robot: &str) -> ServeConfig {
        ServeConfig {
            robot: fmc_testkit::fixture(robot),
            world: SimWorld::default(),
            can: "127.0.0.1:0".parse().unwrap(),
            bus_name: "can0".into(),
            netft: "127.0.0.1:0".parse().unwrap(),
            http: Some("127.0.0.1:0".parse().unwrap()),
            rdt_rate_hz: 100,
        }
    }

    #[test]
    fn a_branching_urdf_is_served_with_its_tip_and_locks() {
        // Six modules: the gripper7 arm to link_6, the seventh joint, the camera and the
        // fingers locked.
        let c = config("robots/gripper7.urdf");
        let e = SimulatedCell::serve(&c).unwrap_err().to_string();
        assert!(e.contains("no tip link was given"), "{e}");
        let options = LoadOptions::default()
            .with_tip("link_6")
            .with_lock("finger_left_joint", 0.02)
            .with_lock("a7", 0.3);
        let e = SimulatedCell::serve_with(&c, &options)
            .unwrap_err()
            .to_string();
        assert!(e.contains("lock \"a7\": no joint of that name"), "{e}");
        let options = LoadOptions::default()
            .with_tip("link_6")
            .with_lock("finger_left_joint", 0.02)
            .with_lock("joint_a7", 0.3);
        let cell = SimulatedCell::serve_with(&c, &options).unwrap();
        assert!(cell.is_running());
        // The spec that drives it over the wire reads the robot the same way.
        let spec = cell
            .hardware_spec(
                c.robot.clone(),
                std::time::Duration::from_millis(50),
                std::time::Duration::from_millis(50),
            )
            .unwrap();
        assert_eq!(spec.robot_options, options);
        let served = SimulatedCell::serve(&config("robots/powercube.toml")).unwrap();
        let spec = served
            .hardware_spec(
                fmc_testkit::fixture("robots/powercube.toml"),
                std::time::Duration::from_millis(50),
                std::time::Duration::from_millis(50),
            )
            .unwrap();
        assert!(spec.robot_options.is_default());
    }
}
