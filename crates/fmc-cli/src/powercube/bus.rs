//! The bus and the modules a `fmc powercube` command acts on: the bus of `--bus` (with
//! its `--log-can` log and reply filter), the scan, the targets
//! ([`procedure::select_targets`]) and each module opened with its current–torque map.

use std::time::Duration;

use anyhow::{Context, Result};
use fmc_powercube::bus::{AnyBus, BusSpec};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::link::{M5Link, SCAN_TIMEOUT, ScanOptions, ScanReport, install_ack_filter};
use fmc_powercube::procedure::{self, TargetScan};
#[cfg(feature = "sim")]
pub(crate) use fmc_powercube::sim::SimArm;
#[cfg(feature = "sim")]
use fmc_powercube::sim::SimError;
use fmc_powercube::{ModuleConfig, ModuleTorqueMap, PowerCube};

use super::args::BusArgs;

/// A bus opened from `--bus`, with the simulated arm a `sim[:N]` spec starts (held so its
/// modules keep answering while the bus is used).
pub(super) struct OpenBus {
    bus: AnyBus,
    _sim: Option<SimArm>,
}

/// Refuses a motion command on a real bus that names neither `--id` nor `--all`.
pub(super) fn motion_targets_named(args: &BusArgs, what: &str) -> Result<()> {
    if is_real(&args.bus) && args.id.is_none() && !args.all {
        crate::usage!(
            "`{what}` on {} moves modules: say which with --id N, or --all for every module",
            args.bus
        );
    }
    Ok(())
}

pub(super) fn is_real(spec: &BusSpec) -> bool {
    matches!(spec, BusSpec::SocketCan { .. } | BusSpec::Socketcand { .. })
}

/// A simulated arm: none in a build without the `sim` feature.
#[cfg(not(feature = "sim"))]
pub(crate) type SimArm = std::convert::Infallible;

/// Opens the bus `spec` names, with the simulated modules of `sim[:N]` (the library's
/// `fmc_powercube::sim::open_bus`).
#[cfg(feature = "sim")]
pub(crate) fn open_spec(spec: &BusSpec) -> Result<(AnyBus, Option<SimArm>), SimError> {
    fmc_powercube::sim::open_bus(spec)
}

/// Opens the bus `spec` names; a build without the `sim` feature has no simulated
/// modules and refuses `sim[:N]` (a bus nothing would answer on).
#[cfg(not(feature = "sim"))]
pub(crate) fn open_spec(spec: &BusSpec) -> Result<(AnyBus, Option<SimArm>)> {
    if matches!(spec, BusSpec::Sim { .. }) {
        crate::usage!("--bus {spec}: this fmc was built without the `sim` feature");
    }
    Ok((spec.open()?, None))
}

/// Opens the bus of `--bus` ([`open_spec`]), logging its frames when `--log-can` says
/// so, and installs the filter that passes module replies only.
pub(super) fn open_bus(args: &BusArgs) -> Result<OpenBus> {
    let spec = &args.bus;
    #[cfg(feature = "sim")]
    let (bus, sim) = open_spec(spec).map_err(|e| match e {
        // Names the interface or server already.
        SimError::Open(e) => anyhow::Error::new(e),
        e => anyhow::Error::new(e).context("starting the simulated modules"),
    })?;
    #[cfg(not(feature = "sim"))]
    let (bus, sim) = open_spec(spec)?;
    let mut bus = match &args.log_can {
        Some(path) => {
            let iface = match spec {
                BusSpec::SocketCan { interface } => interface.clone(),
                BusSpec::Socketcand { bus, .. } => bus.clone(),
                _ => "vcan0".to_string(),
            };
            bus.logged(path, &iface)
                .with_context(|| format!("creating the CAN log {}", path.display()))?
        }
        None => bus,
    };
    install_ack_filter(&mut bus).context("setting CAN filters")?;
    Ok(OpenBus { bus, _sim: sim })
}

/// The scan of `args` (a checked scan: it says when it cannot vouch for its list).
pub(super) fn scan(bus: &mut OpenBus, args: &BusArgs) -> Result<ScanReport> {
    let mut link = M5Link::new(&mut bus.bus);
    let mut opts = ScanOptions::new(Duration::from_millis(args.timeout_ms).max(SCAN_TIMEOUT));
    opts.expect = args.expect.map(usize::from);
    link.scan_checked(opts).context("scanning the bus")
}

/// The modules a command acts on ([`procedure::select_targets`]): `--id`, or every
/// module a trustworthy scan finds.
pub(super) fn targets(bus: &mut OpenBus, args: &BusArgs) -> Result<Vec<ModuleId>> {
    let id = match args.id {
        Some(n) => Some(ModuleId::new(n).map_err(|e| anyhow::anyhow!("--id: {e}"))?),
        None => None,
    };
    let scan = TargetScan {
        timeout: Duration::from_millis(args.timeout_ms),
        expect: args.expect.map(usize::from),
    };
    Ok(procedure::select_targets(&mut bus.bus, id, scan)?)
}

/// Opens module `id` with the current–torque map `map` (checked against the serial
/// number the module reports) or, without one, parameter 0x07.
pub(super) fn open_module<'a>(
    bus: &'a mut OpenBus,
    id: ModuleId,
    args: &BusArgs,
    map: Option<&ModuleTorqueMap>,
) -> Result<PowerCube<&'a mut AnyBus>> {
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_millis(args.timeout_ms),
        torque_map: map.map(|m| m.file.map()),
        ..ModuleConfig::default()
    };
    let m = PowerCube::open(&mut bus.bus, id, cfg).with_context(|| format!("opening {id}"))?;
    if let Some(map) = map {
        map.file
            .check_module(m.info())
            .map_err(|e| anyhow::anyhow!("--torque-map {}: {e}", map.path.display()))?;
    }
    Ok(m)
}
