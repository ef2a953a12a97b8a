//! Opening a sensor from a description of where it is ([`SensorSpec`]): the serial F/T
//! controller streaming (`QS`) or the Net F/T streaming RDT records, each with its
//! calibration, as one boxed [`ForceTorqueSensor`] ready for an
//! [`fmc_devices::FtPipeline`].

use std::net::{SocketAddr, ToSocketAddrs};
use std::time::Duration;

use fmc_devices::ForceTorqueSensor;
use thiserror::Error;

use crate::netft::SideChannel;
use crate::serial::codec::Checksum;
use crate::{AtiError, NetFt, NetFtConfig, SensorConfig, SerialConfig, SerialFt};

/// The RDT port of a Net F/T, taken when a host names none.
pub const RDT_PORT: u16 = 49152;

/// Where a sensor is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SensorAddress {
    /// A serial F/T controller on this port (8N1).
    Serial {
        /// The port, e.g. `/dev/ttyUSB0`.
        port: String,
        /// Its baud rate.
        baud: u32,
        /// Binary records (`CD B`, with the `CD E` checksum) instead of ASCII.
        binary: bool,
    },
    /// A Net F/T at `HOST[:PORT]` (port [`RDT_PORT`] if not given).
    NetFt {
        /// `HOST[:PORT]`.
        host: String,
        /// The HTTP port it serves `netftapi2.xml` on, for its calibration; `None`: do
        /// not ask (the configuration's calibration is used).
        http_port: Option<u16>,
    },
}

/// A sensor to open: where it is, its configuration and the read timeout.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    /// Where.
    pub address: SensorAddress,
    /// The configuration: required for the serial controller (its counts per unit), a
    /// fallback for the Net F/T (which gives its own over HTTP).
    pub config: Option<SensorConfig>,
    /// Read timeout.
    pub timeout: Duration,
}

/// An opened sensor, streaming.
pub type BoxedSensor = Box<dyn ForceTorqueSensor<Error = AtiError>>;

/// Why a sensor could not be opened.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OpenError {
    /// The serial controller reports counts: without a calibration they cannot be forces.
    #[error("the serial F/T controller needs a configuration with its [calibration]")]
    SerialNeedsCalibration,
    /// A Net F/T not asked for its calibration, and no configuration gives one: assuming
    /// the default would turn counts into wrong forces silently.
    #[error("a Net F/T not asked for its calibration needs a configuration with it")]
    NetFtNeedsCalibration,
    /// The host name did not resolve.
    #[error("resolving `{host}`")]
    Resolve {
        /// The host as given.
        host: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The host name resolved to no address.
    #[error("`{host}` has no address")]
    NoAddress {
        /// The host as given.
        host: String,
    },
    /// The serial controller could not be opened.
    #[error("F/T controller on {port}")]
    Serial {
        /// The port.
        port: String,
        /// Why.
        #[source]
        source: AtiError,
    },
    /// The Net F/T could not be reached.
    #[error("Net F/T at {addr}")]
    NetFt {
        /// Its address.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: AtiError,
    },
    /// The stream could not be started.
    #[error(transparent)]
    Start(#[from] AtiError),
}

/// The address of a Net F/T at `HOST[:PORT]`, port [`RDT_PORT`] when none is given.
///
/// # Errors
/// [`OpenError::Resolve`] or [`OpenError::NoAddress`].
pub fn netft_address(host: &str) -> Result<SocketAddr, OpenError> {
    let with_port = if host.contains(':') {
        host.to_string()
    } else {
        format!("{host}:{RDT_PORT}")
    };
    let mut addrs = with_port
        .to_socket_addrs()
        .map_err(|source| OpenError::Resolve {
            host: host.to_string(),
            source,
        })?;
    addrs.next().ok_or_else(|| OpenError::NoAddress {
        host: host.to_string(),
    })
}

/// Opens the sensor of `spec` and starts its stream: the serial controller in `QS`
/// streaming with the configuration's calibration, or the Net F/T in real-time RDT
/// streaming with the calibration it gives over HTTP (or the configuration's).
///
/// # Errors
/// [`OpenError`]: a missing calibration (before anything is opened), an address that
/// does not resolve, a device that cannot be opened or does not start streaming.
pub fn open_sensor(spec: &SensorSpec) -> Result<BoxedSensor, OpenError> {
    let timeout = spec.timeout.max(Duration::from_millis(1));
    match &spec.address {
        SensorAddress::Serial { port, baud, binary } => {
            let cfg = spec.config.ok_or(OpenError::SerialNeedsCalibration)?;
            let mut sc = SerialConfig::new(cfg.calibration);
            if *binary {
                sc = sc.binary(Checksum::Sum8);
            }
            sc.timeout = timeout;
            let ft = SerialFt::open(port, *baud, sc).map_err(|source| OpenError::Serial {
                port: port.clone(),
                source,
            })?;
            Ok(Box::new(ft.start_stream()?))
        }
        SensorAddress::NetFt { host, http_port } => {
            let addr = netft_address(host)?;
            let mut nc = NetFtConfig::new(addr);
            nc.timeout = timeout;
            nc.side_channel = match http_port {
                Some(port) => SideChannel::Http { port: *port },
                None => SideChannel::None,
            };
            nc.calibration = spec.config.map(|c| c.calibration);
            if http_port.is_none() && nc.calibration.is_none() {
                return Err(OpenError::NetFtNeedsCalibration);
            }
            let mut ft = NetFt::connect(nc).map_err(|source| OpenError::NetFt { addr, source })?;
            ft.start_realtime(0)?;
            Ok(Box::new(ft))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_host_without_a_port_takes_the_rdt_port() {
        let a = netft_address("127.0.0.1").map_err(|e| e.to_string());
        assert_eq!(a, Ok(SocketAddr::from(([127, 0, 0, 1], RDT_PORT))));
        let a = netft_address("127.0.0.1:7000").map_err(|e| e.to_string());
        assert_eq!(a, Ok(SocketAddr::from(([127, 0, 0, 1], 7000))));
        assert!(matches!(
            netft_address("no such host name.invalid"),
            Err(OpenError::Resolve { .. })
        ));
    }

    #[test]
    fn a_missing_calibration_is_refused_before_anything_opens() {
        let serial = SensorSpec {
            address: SensorAddress::Serial {
                port: "/nonexistent/tty".into(),
                baud: 38_400,
                binary: false,
            },
            config: None,
            timeout: Duration::from_millis(10),
        };
        assert!(matches!(
            open_sensor(&serial),
            Err(OpenError::SerialNeedsCalibration)
        ));
        let netft = SensorSpec {
            address: SensorAddress::NetFt {
                host: "127.0.0.1:1".into(),
                http_port: None,
            },
            ..serial
        };
        assert!(matches!(
            open_sensor(&netft),
            Err(OpenError::NetFtNeedsCalibration)
        ));
    }
}
