//! A bus session for module commands: the bus a [`BusSpec`] names (with the simulated
//! modules of `sim[:N]` when the `sim` feature is on), optionally logged in candump
//! format, with the filter that passes module replies only ([`Session::open`]); its
//! checked scan ([`Session::scan`]), the modules a command acts on
//! ([`Session::targets`]) and each module opened with its current–torque map
//! ([`Session::open_module`]).

use std::path::{Path, PathBuf};
use std::time::Duration;

use thiserror::Error;

use crate::bus::{AnyBus, AnyBusError, BusSpec};
use crate::codec::ModuleId;
use crate::error::PowerCubeError;
use crate::link::{M5Link, SCAN_TIMEOUT, ScanOptions, ScanReport, install_ack_filter};
use crate::map_file::ModuleTorqueMap;
use crate::module::{ModuleConfig, PowerCube};
use crate::procedure::{self, TargetScan};

/// The simulated arm a `sim[:N]` bus starts (none in a build without the `sim` feature).
#[cfg(feature = "sim")]
pub type SessionArm = crate::sim::SimArm;
/// The simulated arm a `sim[:N]` bus starts (none in a build without the `sim` feature).
#[cfg(not(feature = "sim"))]
pub type SessionArm = std::convert::Infallible;

/// Why [`Session::open`] failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OpenError {
    /// The bus could not be opened (the error names the interface or server).
    #[error(transparent)]
    Bus(#[from] crate::bus::OpenError),
    /// The simulated modules of `sim[:N]` could not be started.
    #[cfg(feature = "sim")]
    #[error("starting the simulated modules")]
    Sim(#[source] crate::sim::SimError),
    /// `sim[:N]` in a build without the `sim` feature (a bus nothing would answer on).
    #[cfg(not(feature = "sim"))]
    #[error("{0}: this build has no simulated modules (feature `sim`)")]
    NoSimulator(BusSpec),
    /// The candump log could not be created.
    #[error("creating the CAN log {}", path.display())]
    Log {
        /// The log file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The reply filter could not be installed.
    #[error("setting CAN filters")]
    Filter(#[source] AnyBusError),
}

/// Opens the bus `spec` names, with the simulated modules of `sim[:N]`
/// ([`crate::sim::open_bus`]).
///
/// # Errors
/// [`OpenError::Bus`] if the bus cannot be opened, [`OpenError::Sim`] if the simulated
/// modules do not start.
#[cfg(feature = "sim")]
pub fn open_spec(spec: &BusSpec) -> Result<(AnyBus, Option<SessionArm>), OpenError> {
    crate::sim::open_bus(spec).map_err(|e| match e {
        crate::sim::SimError::Open(e) => OpenError::Bus(e),
        e => OpenError::Sim(e),
    })
}

/// Opens the bus `spec` names; a build without the `sim` feature refuses `sim[:N]`.
///
/// # Errors
/// [`OpenError::NoSimulator`] for `sim[:N]`; [`OpenError::Bus`] if the bus cannot be
/// opened.
#[cfg(not(feature = "sim"))]
pub fn open_spec(spec: &BusSpec) -> Result<(AnyBus, Option<SessionArm>), OpenError> {
    if matches!(spec, BusSpec::Sim { .. }) {
        return Err(OpenError::NoSimulator(spec.clone()));
    }
    Ok((spec.open()?, None))
}

/// Whether `spec` names real hardware (SocketCAN or a socketcand server).
pub fn is_real(spec: &BusSpec) -> bool {
    matches!(spec, BusSpec::SocketCan { .. } | BusSpec::Socketcand { .. })
}

/// An open bus and the simulated arm answering on it (held so its modules keep
/// answering while the bus is used).
#[derive(Debug)]
pub struct Session {
    bus: AnyBus,
    _sim: Option<SessionArm>,
}

impl Session {
    /// Opens the bus `spec` names ([`open_spec`]), logging every frame to `log_can`
    /// (candump `-L` format) when given, and installs the filter that passes module
    /// replies only.
    ///
    /// # Errors
    /// [`OpenError`]: the bus, the simulated modules, the log or the filter.
    pub fn open(spec: &BusSpec, log_can: Option<&Path>) -> Result<Session, OpenError> {
        let (bus, sim) = open_spec(spec)?;
        let mut bus = match log_can {
            Some(path) => {
                let iface = match spec {
                    BusSpec::SocketCan { interface } => interface.as_str(),
                    BusSpec::Socketcand { bus, .. } => bus.as_str(),
                    _ => "vcan0",
                };
                bus.logged(path, iface).map_err(|source| OpenError::Log {
                    path: path.to_path_buf(),
                    source,
                })?
            }
            None => bus,
        };
        install_ack_filter(&mut bus).map_err(OpenError::Filter)?;
        Ok(Session { bus, _sim: sim })
    }

    /// The bus.
    pub fn bus(&mut self) -> &mut AnyBus {
        &mut self.bus
    }

    /// A checked scan ([`M5Link::scan_checked`]: it says when it cannot vouch for its
    /// list), each round waiting `timeout` (at least [`SCAN_TIMEOUT`]) for `expect`
    /// modules (`None`: until the bus is quiet).
    ///
    /// # Errors
    /// Bus errors.
    pub fn scan(
        &mut self,
        timeout: Duration,
        expect: Option<usize>,
    ) -> Result<ScanReport, PowerCubeError> {
        let mut opts = ScanOptions::new(timeout.max(SCAN_TIMEOUT));
        opts.expect = expect;
        M5Link::new(&mut self.bus).scan_checked(opts)
    }

    /// The modules a command acts on ([`procedure::select_targets`]): `id`, or every
    /// module a trustworthy scan finds.
    ///
    /// # Errors
    /// As [`procedure::select_targets`].
    pub fn targets(
        &mut self,
        id: Option<ModuleId>,
        scan: TargetScan,
    ) -> Result<Vec<ModuleId>, PowerCubeError> {
        procedure::select_targets(&mut self.bus, id, scan)
    }

    /// Opens module `id` (replies awaited `reply_timeout`) with the current–torque map
    /// `map` or, without one, parameter 0x07. The map's serial number is checked
    /// afterwards by the caller ([`crate::CurrentTorqueMapFile::check_module`]).
    ///
    /// # Errors
    /// As [`PowerCube::open`].
    pub fn open_module(
        &mut self,
        id: ModuleId,
        reply_timeout: Duration,
        map: Option<&ModuleTorqueMap>,
    ) -> Result<PowerCube<&mut AnyBus>, PowerCubeError> {
        let cfg = ModuleConfig {
            reply_timeout,
            torque_map: map.map(|m| m.file.map()),
            ..ModuleConfig::default()
        };
        PowerCube::open(&mut self.bus, id, cfg)
    }
}

#[cfg(all(test, feature = "sim"))]
mod tests {
    use super::*;

    #[test]
    fn a_sim_session_finds_and_opens_its_modules() {
        let spec: BusSpec = "sim:3".parse().expect("spec");
        let mut s = Session::open(&spec, None).expect("open");
        let report = s.scan(SCAN_TIMEOUT, Some(3)).expect("scan");
        assert_eq!(report.found.len(), 3);
        assert!(report.problem().is_none());
        let ids = s.targets(None, TargetScan::default()).expect("targets");
        assert_eq!(ids.iter().map(|i| i.get()).collect::<Vec<_>>(), [1, 2, 3]);
        let mut m = s
            .open_module(ids[1], Duration::from_millis(200), None)
            .expect("module");
        assert!(m.status().is_ok());
    }

    #[test]
    fn an_empty_virtual_bus_has_no_targets_and_a_log_in_a_missing_dir_is_refused() {
        let spec: BusSpec = "virtual".parse().expect("spec");
        let mut s = Session::open(&spec, None).expect("open");
        assert!(matches!(
            s.targets(None, TargetScan::default()),
            Err(PowerCubeError::NoModules)
        ));
        let bad = Path::new("/nonexistent-dir/x.log");
        assert!(matches!(
            Session::open(&spec, Some(bad)),
            Err(OpenError::Log { .. })
        ));
        assert!(!is_real(&spec));
        assert!(is_real(&"socketcan:can0".parse().expect("spec")));
    }
}
