//! The hardware backend: PowerCube modules on a CAN bus (SocketCAN or socketcand) and an
//! ATI sensor (Net F/T over UDP or the serial controller), on the host's monotonic clock.
//! The same code serves a simulated cell served as hardware (`fmc sim cell`).

use std::path::Path;

use fmc_ati::netft::SideChannel;
use fmc_ati::{NetFt, NetFtConfig, SensorConfig, SerialConfig, SerialFt};
use fmc_can::BusSpec;
use fmc_devices::{AnyClock, WallClock};
use fmc_powercube::{ChainConfig, PowerCubeChain};

use super::Parts;
use crate::cell::Backend;
use crate::erased::{DynSensor, Erased};
use crate::error::CellError;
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
            let stream = ft
                .start_stream()
                .map_err(|e| CellError::device(format!("serial F/T on {port}: streaming"), e))?;
            Ok(Box::new(Erased(stream)))
        }
        SensorSpec::Simulated { .. } | SensorSpec::SimulatedNetFt { .. } => Err(
            CellError::Invalid("a hardware arm needs a hardware sensor (netft or serial)".into()),
        ),
    }
}

/// Builds the hardware backend.
pub(crate) fn build(arm: &ArmSpec, sensor_spec: &SensorSpec) -> Result<Parts, CellError> {
    let ArmSpec::PowerCube {
        bus,
        home,
        cycle_deadline,
    } = arm
    else {
        return Err(CellError::Invalid("not a hardware arm".into()));
    };
    let clock = WallClock::new();
    let spec: BusSpec = bus
        .parse()
        .map_err(|e: fmc_can::BusSpecError| CellError::Invalid(e.to_string()))?;
    let bus_handle = spec
        .open()
        .map_err(|e| CellError::Invalid(format!("opening {bus}: {e}")))?;
    let cfg = ChainConfig {
        cycle_deadline: *cycle_deadline,
        ..ChainConfig::default()
    };
    let mut chain = PowerCubeChain::discover(bus_handle, cfg)
        .map_err(|e| CellError::device(format!("PowerCube modules on {bus}"), e))?;
    if *home {
        chain
            .home_all(std::time::Duration::from_secs(60))
            .map_err(|e| CellError::device("homing", e))?;
    }
    let sensor = sensor(sensor_spec, clock)?;
    Ok(Parts {
        backend: Backend::Hardware,
        sensor,
        arm: Box::new(Erased(chain)),
        pacer: Box::new(Erased(clock)),
        clock: AnyClock::Wall(clock),
        truth: None,
        keep: Vec::new(),
        inject: None,
    })
}
