//! A bus session for module commands: the bus a [`BusSpec`] names (with the simulated
//! modules of `sim[:N]` when the `sim` feature is on), optionally logged in candump
//! format, with the filter that passes module replies only ([`Session::open`]); its
//! checked scan ([`Session::scan`]), the modules a command acts on
//! ([`Session::targets`]) and each module opened with its current–torque map
//! ([`Session::open_module`]), and a setpoint held on each of them in turn
//! ([`Session::hold_each`], torque against each module's current–torque map); the other
//! module commands over a list of modules (info, status, home, move, halt, reset,
//! recover), each reporting module by module; the checks of their values ([`values`]).

use std::path::{Path, PathBuf};
use std::time::Duration;

use fmc_rt::{StopCause, StopSignal};
use thiserror::Error;

use crate::bus::{AnyBus, AnyBusError, BusSpec};
use crate::codec::ModuleId;
use crate::error::PowerCubeError;
use crate::link::{M5Link, SCAN_TIMEOUT, ScanOptions, ScanReport, install_ack_filter};
use crate::map_file::ModuleTorqueMap;
use crate::module::{CurrentTorqueMap, ModuleConfig, PowerCube};
use crate::module::{ModuleInfo, RecoverOptions};
use crate::procedure::{self, HoldEnd, Run, Setpoint, TargetScan};
use crate::procedure::{Ended, MoveEnd, MoveSpec};
use crate::report::{PositionUnit, RecoveryReport, StatusReport};

pub mod values;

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
    Sim(#[source] crate::sim::SimulatorError),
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
        crate::sim::SimulatorError::Open(e) => OpenError::Bus(e),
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
    real: bool,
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
        Ok(Session {
            bus,
            _sim: sim,
            real: is_real(spec),
        })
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

/// What [`Session::hold_each`] holds on each module, and how.
#[derive(Debug, Clone, Copy)]
pub struct HoldPlan<'a> {
    /// The setpoint.
    pub setpoint: Setpoint,
    /// Home each module first.
    pub home: bool,
    /// How long.
    pub run: Run,
    /// Each module's reply time-out.
    pub reply_timeout: Duration,
    /// Report positions in degrees (rotary modules).
    pub deg: bool,
    /// The current–torque maps (`Some` for a torque): each must name a driven module,
    /// and on a real bus every driven module needs one.
    pub maps: Option<&'a [ModuleTorqueMap]>,
}

/// One module's hold ([`Session::hold_each`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    /// The status just before the stop.
    pub report: StatusReport,
    /// The module's current–torque map.
    pub torque_map: CurrentTorqueMap,
}

/// Why [`Session::hold_each`] failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum HoldError {
    /// A map for a module the hold does not drive (nothing moved).
    #[error("{}: module {} is not driven by this command", path.display(), module.get())]
    MapNotDriven {
        /// The map's module.
        module: ModuleId,
        /// The map file.
        path: PathBuf,
    },
    /// A torque on a real bus for a module without a map (nothing moved).
    #[error("{0} has no current-torque map")]
    MapMissing(ModuleId),
    /// A map measured on another module (serial number).
    #[error("{}: {message}", path.display())]
    MapRefused {
        /// The module.
        module: ModuleId,
        /// The map file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The stop signal came before a module was moved.
    #[error("interrupted by {0} before any motion")]
    Interrupted(StopCause),
    /// A module could not be opened.
    #[error("opening {module}")]
    Open {
        /// The module.
        module: ModuleId,
        /// Why.
        #[source]
        source: PowerCubeError,
    },
    /// The hold failed on a module.
    #[error("{} on {module}", what(*setpoint))]
    Hold {
        /// The module.
        module: ModuleId,
        /// What was held.
        setpoint: Setpoint,
        /// Why.
        #[source]
        source: PowerCubeError,
    },
    /// The stop signal came while a module was homing: it was stopped.
    #[error("interrupted while homing {0}: stopped")]
    StoppedHoming(ModuleId),
    /// The stop signal ended a [`Run::For`] early: the module was stopped.
    #[error(
        "interrupted by {cause} after {:.2} s of {}: {module} stopped (velocity 0)",
        ran.as_secs_f64(),
        what(*setpoint)
    )]
    CutShort {
        /// The module.
        module: ModuleId,
        /// What was held.
        setpoint: Setpoint,
        /// How long it was held.
        ran: Duration,
        /// The stop's cause.
        cause: StopCause,
    },
    /// The report callback failed.
    #[error(transparent)]
    Report(#[from] std::io::Error),
}

/// The name of what a setpoint holds: `velocity`, `current` or `torque`.
fn what(s: Setpoint) -> &'static str {
    match s {
        Setpoint::Velocity(_) => "velocity",
        Setpoint::Current(_) => "current",
        Setpoint::Effort(_) => "torque",
    }
}

impl Session {
    /// Holds `plan`'s setpoint on each of `ids` in turn ([`procedure::hold`]), giving
    /// each module's status to `report` when it stopped; with [`Run::UntilStopped`] the
    /// stop signal ends the command (the remaining modules are not moved). Gives back
    /// each driven module's current–torque map.
    ///
    /// # Errors
    /// [`HoldError`]: the maps do not fit the modules (checked before anything moves),
    /// a module cannot be opened or held, the stop signal came before or during a
    /// motion (other than the end of [`Run::UntilStopped`]), `report` failed.
    pub fn hold_each(
        &mut self,
        ids: &[ModuleId],
        plan: &HoldPlan<'_>,
        stop: &StopSignal,
        report: &mut dyn FnMut(&Held) -> std::io::Result<()>,
    ) -> Result<Vec<(ModuleId, CurrentTorqueMap)>, HoldError> {
        if let Some(maps) = plan.maps {
            check_maps(maps, ids, self.real)?;
        }
        let mut driven = Vec::new();
        for &id in ids {
            if let Some(cause) = stop.raised() {
                return Err(HoldError::Interrupted(cause));
            }
            let map = plan.maps.and_then(|ms| ms.iter().find(|m| m.id == id));
            let m = self
                .open_module(id, plan.reply_timeout, map)
                .map_err(|source| HoldError::Open { module: id, source })?;
            if let Some(map) = map {
                map.file
                    .check_module(m.info())
                    .map_err(|message| HoldError::MapRefused {
                        module: id,
                        path: map.path.clone(),
                        message,
                    })?;
            }
            let unit = PositionUnit::of(m.info(), plan.deg);
            let torque_map = m.info().torque_map;
            driven.push((id, torque_map));
            let setpoint = plan.setpoint;
            let end =
                procedure::hold(m, setpoint, plan.home, plan.run, stop).map_err(|source| {
                    HoldError::Hold {
                        module: id,
                        setpoint,
                        source,
                    }
                })?;
            let (status, ran, stopped) = match end {
                HoldEnd::StoppedHoming(_) => return Err(HoldError::StoppedHoming(id)),
                HoldEnd::Held {
                    status,
                    ran,
                    stopped,
                } => (status, ran, stopped),
            };
            let held = Held {
                report: StatusReport { id, status, unit },
                torque_map,
            };
            report(&held)?;
            match (stopped, plan.run) {
                (Some(cause), Run::For(_)) => {
                    return Err(HoldError::CutShort {
                        module: id,
                        setpoint,
                        ran,
                        cause,
                    });
                }
                (Some(_), _) => break,
                (None, _) => {}
            }
        }
        Ok(driven)
    }
}

/// Why a module command ([`Session::statuses`], [`Session::home_each`], …) failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CommandError {
    /// The stop signal came before a module was moved.
    #[error("interrupted by {0} before any motion")]
    Interrupted(StopCause),
    /// A module could not be opened.
    #[error("opening {module}")]
    Open {
        /// The module.
        module: ModuleId,
        /// Why.
        #[source]
        source: PowerCubeError,
    },
    /// A module failed (the error names it).
    #[error(transparent)]
    Module(#[from] PowerCubeError),
    /// A module could not be recovered.
    #[error("{module} could not be recovered")]
    Recover {
        /// The module.
        module: ModuleId,
        /// Why.
        #[source]
        source: PowerCubeError,
    },
    /// The stop signal came while a module was homing: it was halted.
    #[error("interrupted while homing {0}: halted (reset it before the next motion)")]
    HomingHalted(ModuleId),
    /// The stop signal came while a module was homing before a move: it was stopped.
    #[error("interrupted while homing {0}: stopped")]
    StoppedHoming(ModuleId),
    /// The stop signal came during a move: the module was stopped (velocity 0).
    #[error("interrupted by {cause} during the move: {module} stopped (velocity 0)")]
    MoveStopped {
        /// The module.
        module: ModuleId,
        /// The stop's cause.
        cause: StopCause,
    },
    /// The scan failed.
    #[error("scanning the bus")]
    Scan(#[source] PowerCubeError),
    /// The scan cannot vouch for its list ([`ScanReport::problem`]).
    #[error("{problem}; answered: [{}]", list(answered))]
    ScanUntrusted {
        /// What is wrong with the scan.
        problem: String,
        /// The modules that answered.
        answered: Vec<ModuleId>,
    },
    /// No module answered the scan.
    #[error("no PowerCube module answers on the bus")]
    NoneAnswered,
    /// The report callback failed.
    #[error(transparent)]
    Report(#[from] std::io::Error),
}

/// `1, 2, 3`.
fn list(ids: &[ModuleId]) -> String {
    let ids: Vec<String> = ids.iter().map(|i| i.get().to_string()).collect();
    ids.join(", ")
}

/// The report callback of the module commands: one status line per module.
pub type StatusSink<'a> = &'a mut dyn FnMut(&StatusReport) -> std::io::Result<()>;

impl Session {
    /// Opens module `id` with parameter 0x07 as its map ([`Session::open_module`]).
    fn module(
        &mut self,
        id: ModuleId,
        reply_timeout: Duration,
    ) -> Result<PowerCube<&mut AnyBus>, CommandError> {
        self.open_module(id, reply_timeout, None)
            .map_err(|source| CommandError::Open { module: id, source })
    }

    /// The modules a trustworthy scan ([`Session::scan`]) finds.
    ///
    /// # Errors
    /// [`CommandError::Scan`], [`CommandError::ScanUntrusted`],
    /// [`CommandError::NoneAnswered`].
    pub fn scan_all(
        &mut self,
        timeout: Duration,
        expect: Option<usize>,
    ) -> Result<Vec<ModuleId>, CommandError> {
        let report = self.scan(timeout, expect).map_err(CommandError::Scan)?;
        let answered: Vec<ModuleId> = report.found.iter().map(|(i, _)| *i).collect();
        if let Some(problem) = report.problem() {
            return Err(CommandError::ScanUntrusted { problem, answered });
        }
        if answered.is_empty() {
            return Err(CommandError::NoneAnswered);
        }
        Ok(answered)
    }

    /// What each of `ids` says of itself (version, serial, type).
    ///
    /// # Errors
    /// [`CommandError::Open`].
    pub fn infos(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
    ) -> Result<Vec<ModuleInfo>, CommandError> {
        let mut rows = Vec::new();
        for &id in ids {
            rows.push(*self.module(id, reply_timeout)?.info());
        }
        Ok(rows)
    }

    /// The status of each of `ids` (positions in the module's own unit).
    ///
    /// # Errors
    /// [`CommandError::Open`], [`CommandError::Module`].
    pub fn statuses(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
    ) -> Result<Vec<StatusReport>, CommandError> {
        let mut rows = Vec::new();
        for &id in ids {
            let mut m = self.module(id, reply_timeout)?;
            let unit = PositionUnit::of(m.info(), false);
            rows.push(StatusReport {
                id,
                status: m.status()?,
                unit,
            });
        }
        Ok(rows)
    }

    /// Homes each of `ids` in turn ([`procedure::home_module`], up to `wait` each),
    /// giving each homed module's status to `report`.
    ///
    /// # Errors
    /// [`CommandError::Interrupted`] before a module, [`CommandError::HomingHalted`]
    /// during its homing; [`CommandError::Open`], [`CommandError::Module`],
    /// [`CommandError::Report`].
    pub fn home_each(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
        wait: Duration,
        stop: &StopSignal,
        report: StatusSink<'_>,
    ) -> Result<(), CommandError> {
        for &id in ids {
            not_interrupted(stop)?;
            let m = self.module(id, reply_timeout)?;
            let unit = PositionUnit::of(m.info(), false);
            match procedure::home_module(m, wait, stop)? {
                Ended::Done(status) => report(&StatusReport { id, status, unit })?,
                Ended::Stopped(_) => return Err(CommandError::HomingHalted(id)),
            }
        }
        Ok(())
    }

    /// Moves each of `ids` in turn ([`procedure::move_to`]), giving its status to
    /// `report` when the move ended (or was stopped); positions in degrees with `deg`.
    ///
    /// # Errors
    /// [`CommandError::Interrupted`] before a module, [`CommandError::StoppedHoming`]
    /// or [`CommandError::MoveStopped`] during its motion; [`CommandError::Open`],
    /// [`CommandError::Module`], [`CommandError::Report`].
    pub fn move_each(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
        spec: &MoveSpec,
        deg: bool,
        stop: &StopSignal,
        report: StatusSink<'_>,
    ) -> Result<(), CommandError> {
        for &id in ids {
            not_interrupted(stop)?;
            let m = self.module(id, reply_timeout)?;
            let unit = PositionUnit::of(m.info(), deg);
            match procedure::move_to(m, spec, stop)? {
                MoveEnd::Reached(status) | MoveEnd::Released(status) => {
                    report(&StatusReport { id, status, unit })?;
                }
                MoveEnd::StoppedHoming(_) => return Err(CommandError::StoppedHoming(id)),
                MoveEnd::Stopped(status, cause) => {
                    report(&StatusReport { id, status, unit })?;
                    return Err(CommandError::MoveStopped { module: id, cause });
                }
            }
        }
        Ok(())
    }

    /// Halts each of `ids` (emergency stop), giving its status after to `report`.
    ///
    /// # Errors
    /// [`CommandError::Open`], [`CommandError::Module`], [`CommandError::Report`].
    pub fn halt_each(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
        report: StatusSink<'_>,
    ) -> Result<(), CommandError> {
        for &id in ids {
            let mut m = self.module(id, reply_timeout)?;
            let unit = PositionUnit::of(m.info(), false);
            m.halt_module()?;
            let status = m.status()?;
            report(&StatusReport { id, status, unit })?;
        }
        Ok(())
    }

    /// Resets each of `ids`, its comm watchdog turned off first (no one refreshes it
    /// after the command: a module left armed would halt again 100 ms after the RESET),
    /// giving its status after to `report`.
    ///
    /// # Errors
    /// [`CommandError::Open`], [`CommandError::Module`], [`CommandError::Report`].
    pub fn reset_each(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
        report: StatusSink<'_>,
    ) -> Result<(), CommandError> {
        for &id in ids {
            let mut m = self.module(id, reply_timeout)?;
            let unit = PositionUnit::of(m.info(), false);
            if m.watchdog_enabled() {
                m.set_watchdog(false)?;
            }
            m.reset()?;
            let status = m.status()?;
            report(&StatusReport { id, status, unit })?;
        }
        Ok(())
    }

    /// Recovers each of `ids` ([`PowerCube::recover`]), giving what was done to `report`.
    ///
    /// # Errors
    /// [`CommandError::Recover`]; [`CommandError::Open`], [`CommandError::Report`].
    pub fn recover_each(
        &mut self,
        ids: &[ModuleId],
        reply_timeout: Duration,
        opts: RecoverOptions,
        report: &mut dyn FnMut(&RecoveryReport) -> std::io::Result<()>,
    ) -> Result<(), CommandError> {
        for &id in ids {
            let mut m = self.module(id, reply_timeout)?;
            let unit = PositionUnit::of(m.info(), false);
            let recovery = m
                .recover(opts)
                .map_err(|source| CommandError::Recover { module: id, source })?;
            report(&RecoveryReport { id, recovery, unit })?;
        }
        Ok(())
    }
}

/// [`CommandError::Interrupted`] once the stop signal is raised.
fn not_interrupted(stop: &StopSignal) -> Result<(), CommandError> {
    match stop.raised() {
        Some(cause) => Err(CommandError::Interrupted(cause)),
        None => Ok(()),
    }
}

/// Every map names a driven module, and with `every` every driven module has one.
fn check_maps(maps: &[ModuleTorqueMap], ids: &[ModuleId], every: bool) -> Result<(), HoldError> {
    if let Some(m) = maps.iter().find(|m| !ids.contains(&m.id)) {
        return Err(HoldError::MapNotDriven {
            module: m.id,
            path: m.path.clone(),
        });
    }
    match ids.iter().find(|id| !maps.iter().any(|m| m.id == **id)) {
        Some(id) if every => Err(HoldError::MapMissing(*id)),
        _ => Ok(()),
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

    fn map(id: u8) -> ModuleTorqueMap {
        let path = PathBuf::from(format!("m{id}.toml"));
        let text = "dead_band_A = 0.5\nslope_Nm_per_A = 4.0\n";
        ModuleTorqueMap {
            id: ModuleId::new(id).unwrap_or_else(|e| unreachable!("{e}")),
            file: crate::CurrentTorqueMapFile::from_toml(text, &path)
                .unwrap_or_else(|e| unreachable!("{e}")),
            path,
        }
    }

    #[test]
    fn a_hold_reports_each_module_and_maps_must_fit_the_driven_modules() {
        let spec: BusSpec = "sim:3".parse().expect("spec");
        let mut s = Session::open(&spec, None).expect("open");
        let ids = [ModuleId::new(2).expect("id"), ModuleId::new(3).expect("id")];
        let maps = [map(3)];
        let plan = HoldPlan {
            setpoint: Setpoint::Effort(1.0),
            home: true,
            run: Run::Momentary,
            reply_timeout: Duration::from_millis(200),
            deg: false,
            maps: Some(&maps),
        };
        let mut seen = Vec::new();
        let driven = s
            .hold_each(&ids, &plan, &StopSignal::new(), &mut |h| {
                seen.push(h.report.id);
                Ok(())
            })
            .expect("held");
        assert_eq!(seen, ids);
        assert_eq!(driven.len(), 2);
        assert_eq!(driven[1].1.dead_band, 0.5);
        let undriven = [map(1)];
        let plan = HoldPlan {
            maps: Some(&undriven),
            ..plan
        };
        let err = s.hold_each(&ids, &plan, &StopSignal::new(), &mut |_| Ok(()));
        assert!(matches!(err, Err(HoldError::MapNotDriven { .. })));
        assert!(matches!(
            check_maps(&maps, &ids, true),
            Err(HoldError::MapMissing(id)) if id == ids[0]
        ));
        assert!(check_maps(&maps, &ids, false).is_ok());
    }

    #[test]
    fn the_module_commands_report_each_module_and_a_raised_stop_moves_nothing() {
        let spec: BusSpec = "sim:2".parse().expect("spec");
        let mut s = Session::open(&spec, None).expect("open");
        let t = Duration::from_millis(200);
        let ids = s.scan_all(SCAN_TIMEOUT, Some(2)).expect("scan");
        assert_eq!(ids.len(), 2);
        assert!(matches!(
            s.scan_all(SCAN_TIMEOUT, Some(3)),
            Err(CommandError::ScanUntrusted { ref answered, .. }) if answered.len() == 2
        ));
        assert_eq!(s.infos(&ids, t).expect("infos").len(), 2);
        assert_eq!(s.statuses(&ids, t).expect("statuses")[1].id, ids[1]);
        let mut seen = Vec::new();
        let stop = StopSignal::new();
        s.home_each(&ids, t, Duration::from_secs(30), &stop, &mut |r| {
            seen.push(r.id);
            Ok(())
        })
        .expect("homed");
        let spec = MoveSpec {
            position: 0.1,
            profile: values::step(200).expect("step"),
            home: false,
            wait: true,
        };
        s.move_each(&ids[..1], t, &spec, false, &stop, &mut |r| {
            seen.push(r.id);
            Ok(())
        })
        .expect("moved");
        s.halt_each(&ids[..1], t, &mut |r| {
            seen.push(r.id);
            Ok(())
        })
        .expect("halted");
        s.reset_each(&ids[..1], t, &mut |r| {
            seen.push(r.id);
            Ok(())
        })
        .expect("reset");
        s.recover_each(&ids[..1], t, RecoverOptions::default(), &mut |r| {
            seen.push(r.id);
            Ok(())
        })
        .expect("recovered");
        assert_eq!(seen, [ids[0], ids[1], ids[0], ids[0], ids[0], ids[0]]);
        stop.raise();
        let err = s.home_each(&ids, t, Duration::from_secs(30), &stop, &mut |_| Ok(()));
        assert!(matches!(err, Err(CommandError::Interrupted(_))));
    }
}
