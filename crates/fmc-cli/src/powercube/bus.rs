//! The bus and the modules a `fmc powercube` command acts on: the library's
//! [`Session`] on the bus of `--bus` (with its `--log-can` log), the targets
//! ([`Session::targets`]) and each module opened.

use anyhow::Result;
use fmc_powercube::bus::{AnyBus, BusSpec};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::procedure::TargetScan;
pub(crate) use fmc_powercube::session::SessionArm as SimArm;
use fmc_powercube::session::{self, OpenError, Session, is_real};

use super::args::BusArgs;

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

/// `e` as the CLI reports it: `sim[:N]` in a build without the `sim` feature is a usage
/// error.
fn open_error(e: OpenError, spec: &BusSpec) -> anyhow::Error {
    #[cfg(not(feature = "sim"))]
    if let OpenError::NoSimulator(_) = e {
        let usage = format!("--bus {spec}: this fmc was built without the `sim` feature");
        return anyhow::Error::new(crate::output::Usage(usage));
    }
    let _ = spec;
    anyhow::Error::new(e)
}

/// Opens the bus `spec` names, with the simulated modules of `sim[:N]`
/// ([`session::open_spec`]).
pub(crate) fn open_spec(spec: &BusSpec) -> Result<(AnyBus, Option<SimArm>)> {
    session::open_spec(spec).map_err(|e| open_error(e, spec))
}

/// Opens the bus of `--bus` with the `--log-can` log ([`Session::open`]).
pub(super) fn open_bus(args: &BusArgs) -> Result<Session> {
    Session::open(&args.bus, args.log_can.as_deref()).map_err(|e| open_error(e, &args.bus))
}

/// The modules a command acts on ([`Session::targets`]): `--id`, or every module a
/// trustworthy scan finds.
pub(super) fn targets(bus: &mut Session, args: &BusArgs) -> Result<Vec<ModuleId>> {
    let id = match args.id {
        Some(n) => Some(ModuleId::new(n).map_err(|e| anyhow::anyhow!("--id: {e}"))?),
        None => None,
    };
    let scan = TargetScan {
        timeout: args.reply_timeout(),
        expect: args.expect.map(usize::from),
    };
    Ok(bus.targets(id, scan)?)
}

/// The session on the bus of `--bus` and the modules the command acts on ([`targets`]).
pub(super) fn session(args: &BusArgs) -> Result<(Session, Vec<ModuleId>)> {
    let mut bus = open_bus(args)?;
    let ids = targets(&mut bus, args)?;
    Ok((bus, ids))
}
