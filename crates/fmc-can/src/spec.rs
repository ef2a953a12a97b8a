//! Bus specs: the text that names a bus (a `--bus` flag, a cell file) and
//! [`BusSpec::open`], which opens it as an [`AnyBus`].

use core::fmt;
use core::str::FromStr;
use std::time::Duration;

use fmc_devices::{Error, ErrorKind, SimClock};
use thiserror::Error;

use crate::any::AnyBus;
#[cfg(all(target_os = "linux", feature = "socketcan"))]
use crate::socketcan::{SocketCanBus, SocketCanError};
use crate::socketcand::{SocketcandClient, SocketcandError};
use crate::timing::BitRate;
use crate::virtual_bus::VirtualBus;

/// How long [`BusSpec::open`] gives each step of the socketcand handshake.
pub const SOCKETCAND_CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// Where a CAN bus is, as text:
///
/// | spec | bus |
/// | --- | --- |
/// | `socketcan:IFACE` | a Linux SocketCAN interface (`socketcan:can0`, `socketcan:vcan0`) |
/// | `socketcand:HOST:PORT/BUS` | bus `BUS` of a socketcand server (`socketcand:192.0.2.7:29536/can0`) |
/// | `virtual` | an in-process [`VirtualBus`] at 1 Mbit/s in simulated time, with nothing on it yet |
/// | `sim`, `sim:N` | the same, for `N` simulated devices that the device crate's simulator attaches (`sim`: its default number) |
///
/// [`Display`](fmt::Display) gives the spec back exactly as [`FromStr`] takes it.
///
/// ```
/// use fmc_can::BusSpec;
/// let spec: BusSpec = "socketcand:192.0.2.7:29536/can0".parse()?;
/// assert_eq!(
///     spec,
///     BusSpec::Socketcand { addr: "192.0.2.7:29536".into(), bus: "can0".into() }
/// );
/// assert_eq!(spec.to_string(), "socketcand:192.0.2.7:29536/can0");
/// assert_eq!("sim:3".parse::<BusSpec>()?, BusSpec::Sim { devices: Some(3) });
/// assert!("socketcan:".parse::<BusSpec>().is_err());
/// # Ok::<(), fmc_can::BusSpecError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum BusSpec {
    /// A SocketCAN interface (Linux).
    SocketCan {
        /// Interface name (`can0`).
        interface: String,
    },
    /// A socketcand server and the bus it serves.
    Socketcand {
        /// `HOST:PORT`.
        addr: String,
        /// Bus name (`can0`).
        bus: String,
    },
    /// An empty in-process virtual bus in simulated time.
    Virtual,
    /// An in-process virtual bus in simulated time carrying simulated devices, which the
    /// device crate attaches (this crate knows no device).
    Sim {
        /// How many (`sim:N`); `None` for plain `sim` (the device crate's default).
        devices: Option<usize>,
    },
}

/// A malformed bus spec.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum BusSpecError {
    /// Not one of the forms.
    #[error("`{0}`: expected socketcan:IFACE, socketcand:HOST:PORT/BUS, virtual or sim[:N]")]
    Unknown(String),
    /// `socketcan:` without an interface.
    #[error("socketcan:IFACE needs an interface name")]
    NoInterface,
    /// `socketcand:` without `/BUS`.
    #[error("socketcand:HOST:PORT/BUS needs a bus name after `/`")]
    NoBusName,
    /// `socketcand:` whose address is not `HOST:PORT`.
    #[error("socketcand:HOST:PORT/BUS needs HOST:PORT (a port 0..=65535) before `/`, got `{0}`")]
    BadAddress(String),
    /// `sim:` with something other than a positive count.
    #[error("sim:N needs a device count N >= 1, got `{0}`")]
    BadCount(String),
}

impl Error for BusSpecError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Configuration
    }
}

impl FromStr for BusSpec {
    type Err = BusSpecError;

    fn from_str(s: &str) -> Result<BusSpec, BusSpecError> {
        match s {
            "virtual" => return Ok(BusSpec::Virtual),
            "sim" => return Ok(BusSpec::Sim { devices: None }),
            _ => {}
        }
        if let Some(n) = s.strip_prefix("sim:") {
            return match n.parse::<usize>() {
                Ok(k) if k >= 1 => Ok(BusSpec::Sim { devices: Some(k) }),
                _ => Err(BusSpecError::BadCount(n.to_string())),
            };
        }
        if let Some(i) = s.strip_prefix("socketcan:") {
            if i.is_empty() {
                return Err(BusSpecError::NoInterface);
            }
            return Ok(BusSpec::SocketCan {
                interface: i.to_string(),
            });
        }
        if let Some(rest) = s.strip_prefix("socketcand:") {
            let (addr, bus) = rest.rsplit_once('/').ok_or(BusSpecError::NoBusName)?;
            if bus.is_empty() {
                return Err(BusSpecError::NoBusName);
            }
            let valid = addr
                .rsplit_once(':')
                .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
            if !valid {
                return Err(BusSpecError::BadAddress(addr.to_string()));
            }
            return Ok(BusSpec::Socketcand {
                addr: addr.to_string(),
                bus: bus.to_string(),
            });
        }
        Err(BusSpecError::Unknown(s.to_string()))
    }
}

impl fmt::Display for BusSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusSpec::SocketCan { interface } => write!(f, "socketcan:{interface}"),
            BusSpec::Socketcand { addr, bus } => write!(f, "socketcand:{addr}/{bus}"),
            BusSpec::Virtual => f.write_str("virtual"),
            BusSpec::Sim { devices: None } => f.write_str("sim"),
            BusSpec::Sim { devices: Some(n) } => write!(f, "sim:{n}"),
        }
    }
}

/// A bus spec that is well formed could not be opened.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OpenError {
    /// The SocketCAN interface could not be opened.
    #[cfg(all(target_os = "linux", feature = "socketcan"))]
    #[error("opening SocketCAN interface {interface}")]
    SocketCan {
        /// The interface.
        interface: String,
        /// Why.
        #[source]
        source: SocketCanError,
    },
    /// This build has no SocketCAN backend (not Linux, or the `socketcan` feature is off).
    #[error(
        "SocketCAN interface {interface}: this build has no SocketCAN backend (Linux with the `socketcan` feature only)"
    )]
    SocketCanUnavailable {
        /// The interface.
        interface: String,
    },
    /// The socketcand server could not be reached, or refused the bus.
    #[error("connecting to socketcand at {addr}, bus {bus}")]
    Socketcand {
        /// `HOST:PORT`.
        addr: String,
        /// The bus name.
        bus: String,
        /// Why.
        #[source]
        source: SocketcandError,
    },
}

impl Error for OpenError {
    fn kind(&self) -> ErrorKind {
        match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            OpenError::SocketCan { source, .. } => source.kind(),
            OpenError::SocketCanUnavailable { .. } => ErrorKind::Configuration,
            OpenError::Socketcand { source, .. } => source.kind(),
        }
    }
}

impl BusSpec {
    /// Whether the spec names an in-process virtual bus (`virtual`, `sim[:N]`).
    pub fn is_virtual(&self) -> bool {
        matches!(self, BusSpec::Virtual | BusSpec::Sim { .. })
    }

    /// Opens the bus: a SocketCAN socket, a socketcand client in RAW mode (each
    /// handshake step within [`SOCKETCAND_CONNECT_TIMEOUT`]), or a node on a new
    /// [`VirtualBus`] at 1 Mbit/s in simulated time with a clock of its own (attach
    /// simulated devices through [`AnyBus::virtual_bus`]). No acceptance filter is set.
    ///
    /// # Errors
    /// [`OpenError`] naming the interface or server.
    pub fn open(&self) -> Result<AnyBus, OpenError> {
        self.open_with_clock(SimClock::new())
    }

    /// As [`BusSpec::open`], but a virtual bus keeps its time in `clock`, shared with the
    /// rest of a simulated cell ([`VirtualBus::simulated`]). Hardware buses run on the
    /// wall clock whatever `clock` is.
    ///
    /// # Errors
    /// [`OpenError`] naming the interface or server.
    pub fn open_with_clock(&self, clock: SimClock) -> Result<AnyBus, OpenError> {
        Ok(match self {
            #[cfg(all(target_os = "linux", feature = "socketcan"))]
            BusSpec::SocketCan { interface } => {
                AnyBus::SocketCan(SocketCanBus::open(interface).map_err(|source| {
                    OpenError::SocketCan {
                        interface: interface.clone(),
                        source,
                    }
                })?)
            }
            #[cfg(not(all(target_os = "linux", feature = "socketcan")))]
            BusSpec::SocketCan { interface } => {
                return Err(OpenError::SocketCanUnavailable {
                    interface: interface.clone(),
                });
            }
            BusSpec::Socketcand { addr, bus } => AnyBus::Socketcand(
                SocketcandClient::connect(addr.as_str(), bus, SOCKETCAND_CONNECT_TIMEOUT).map_err(
                    |source| OpenError::Socketcand {
                        addr: addr.clone(),
                        bus: bus.clone(),
                        source,
                    },
                )?,
            ),
            BusSpec::Virtual | BusSpec::Sim { .. } => {
                AnyBus::Virtual(VirtualBus::simulated(BitRate::M1, clock).node())
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_parses_and_prints_back() {
        for s in [
            "socketcan:can0",
            "socketcan:vcan0",
            "socketcand:127.0.0.1:29536/can0",
            "socketcand:[::1]:29536/vcan1",
            "socketcand:host.example:1/x",
            "virtual",
            "sim",
            "sim:1",
            "sim:31",
        ] {
            let spec: BusSpec = s.parse().unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(spec.to_string(), s);
        }
        assert_eq!(
            "socketcan:can0".parse::<BusSpec>(),
            Ok(BusSpec::SocketCan {
                interface: "can0".into()
            })
        );
        assert_eq!("sim".parse(), Ok(BusSpec::Sim { devices: None }));
        assert!(BusSpec::Virtual.is_virtual());
        assert!(
            !BusSpec::SocketCan {
                interface: "can0".into()
            }
            .is_virtual()
        );
    }

    #[test]
    fn malformed_specs_say_what_is_wrong() {
        let err = |s: &str| s.parse::<BusSpec>().unwrap_err();
        assert_eq!(err("can0"), BusSpecError::Unknown("can0".into()));
        assert_eq!(err(""), BusSpecError::Unknown(String::new()));
        assert_eq!(err("socketcan:"), BusSpecError::NoInterface);
        assert_eq!(err("socketcand:127.0.0.1:29536"), BusSpecError::NoBusName);
        assert_eq!(err("socketcand:127.0.0.1:29536/"), BusSpecError::NoBusName);
        assert_eq!(
            err("socketcand:localhost/can0"),
            BusSpecError::BadAddress("localhost".into())
        );
        assert_eq!(
            err("socketcand:localhost:http/can0"),
            BusSpecError::BadAddress("localhost:http".into())
        );
        assert_eq!(
            err("socketcand::29536/can0"),
            BusSpecError::BadAddress(":29536".into())
        );
        assert_eq!(err("sim:0"), BusSpecError::BadCount("0".into()));
        assert_eq!(err("sim:x"), BusSpecError::BadCount("x".into()));
        assert_eq!(err("sim:"), BusSpecError::BadCount(String::new()));
        assert!(err("sim:-1").to_string().contains("N >= 1"));
        assert!(err("can0").to_string().contains("socketcan:IFACE"));
        assert_eq!(err("virtual:2").kind(), ErrorKind::Configuration);
    }
}
