//! The motion procedures of `fmc powercube` as library calls, one module at a time:
//! which modules a command acts on ([`select_targets`]), guarded homing ([`home`]), a
//! move to a checked target ([`move_to`]), a held velocity, current or torque
//! ([`hold`]) and any caller's procedure on a guarded module ([`guarded`]). Each moving procedure runs the module inside a
//! [`MotionGuard`] — comm watchdog armed while it moves,
//! velocity 0 at the normal end and on a [`StopSignal`] (SIGINT / SIGTERM / SIGHUP, from
//! `fmc_rt::termination`), HALT on an error or a panic — and says how it ended; what to
//! print and which ends are failures stay with the caller.
//!
//! ```
//! # #[cfg(feature = "sim")]
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use std::time::Duration;
//! use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
//! use fmc_powercube::procedure::{self, MoveEnd, MoveSpec, Profile};
//! use fmc_powercube::sim::SimArm;
//! use fmc_powercube::{ModuleConfig, PowerCube};
//! use fmc_rt::StopSignal;
//!
//! let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
//! let _modules = SimArm::first_n(&bus, 2)?;
//! let mut node = bus.node();
//! let stop = StopSignal::new(); // a program: fmc_rt::termination()?
//! for id in procedure::select_targets(&mut node, None, Default::default())? {
//!     let m = PowerCube::open(&mut node, id, ModuleConfig::default())?;
//!     let spec = MoveSpec {
//!         position: 0.3,
//!         profile: Profile::Ramp { velocity: None, acceleration: None },
//!         home: true,
//!         wait: true,
//!     };
//!     match procedure::move_to(m, &spec, &stop)? {
//!         MoveEnd::Reached(s) => assert!((s.position - 0.3).abs() < 3e-3),
//!         other => panic!("{other:?}"),
//!     }
//! }
//! # Ok(())
//! # }
//! # #[cfg(not(feature = "sim"))]
//! # fn main() {}
//! ```

use std::time::Duration;

use fmc_devices::{CanBus, Clock};
use fmc_rt::{StopCause, StopSignal};

use crate::bus::AcceptanceFilter;
use crate::codec::ModuleId;
use crate::error::PowerCubeError;
use crate::guard::{MotionGuard, Supervised};
use crate::link::{M5Link, SCAN_TIMEOUT, ScanOptions};
use crate::module::{CurrentTorqueMap, ModuleConfig, ModuleStatus, PowerCube};

/// How long homing may take inside [`move_to`] and [`hold`] (bus time).
pub const HOME_WAIT: Duration = Duration::from_secs(60);

/// How long a waited move may take before it counts as failed (bus time).
pub const MOVE_WAIT: Duration = Duration::from_secs(120);

/// Which modules a scan is to find: the reply time-out of each round and the number
/// expected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetScan {
    /// Each scan round's time-out (raised to at least [`SCAN_TIMEOUT`]).
    pub timeout: Duration,
    /// The number of modules the scan must find (`None`: it must see a quiet bus).
    pub expect: Option<usize>,
}

impl Default for TargetScan {
    fn default() -> TargetScan {
        TargetScan {
            timeout: SCAN_TIMEOUT,
            expect: None,
        }
    }
}

/// The modules a command acts on: `id`, or every module a scan finds when it can vouch
/// for its list ([`M5Link::scan_checked`]).
///
/// # Errors
/// [`PowerCubeError::NoModules`] if no module answers, [`PowerCubeError::ScanUntrusted`]
/// if the scan cannot vouch for its list; bus errors.
pub fn select_targets<B>(
    bus: B,
    id: Option<ModuleId>,
    scan: TargetScan,
) -> Result<Vec<ModuleId>, PowerCubeError>
where
    B: CanBus + AcceptanceFilter + Clock,
    B::Error: Send + Sync + 'static,
{
    if let Some(id) = id {
        return Ok(vec![id]);
    }
    let mut opts = ScanOptions::new(scan.timeout.max(SCAN_TIMEOUT));
    opts.expect = scan.expect;
    let report = M5Link::new(bus).scan_checked(opts)?;
    if report.found.is_empty() {
        return Err(PowerCubeError::NoModules);
    }
    if let Some(problem) = report.problem() {
        return Err(PowerCubeError::ScanUntrusted(problem));
    }
    Ok(report.found.iter().map(|(i, _)| *i).collect())
}

/// How a guarded wait ended when it did not fail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ended {
    /// The motion ended; the module's status then.
    Done(ModuleStatus),
    /// The stop signal was raised first.
    Stopped(StopCause),
}

/// Homes the guarded module and waits up to `wait` (bus time) for HOME_OK and the end
/// of the ramp, keeping the watchdog fed; nothing is stopped here (the caller finishes
/// the guard: velocity 0, or HALT for a module still homing).
///
/// # Errors
/// [`PowerCubeError::NotFinished`] after `wait`; a fault during homing; bus errors.
pub fn home<B>(
    guard: &mut MotionGuard<PowerCube<B>>,
    wait: Duration,
    stop: &StopSignal,
) -> Result<Ended, PowerCubeError>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    guard.home()?;
    let ended = guard.supervise(Some(wait), stop, |m| {
        Ok(PowerCube::<B>::homing_ended(m.checked_status()?.state))
    })?;
    match ended {
        Supervised::Done => Ok(Ended::Done(guard.status()?)),
        Supervised::Elapsed => Err(PowerCubeError::NotFinished {
            module: guard.id(),
            what: "homing",
            within: wait,
        }),
        Supervised::Stopped(cause) => Ok(Ended::Stopped(cause)),
    }
}

/// Homes `module` inside a guard ([`home`]) and finishes the guard.
///
/// # Errors
/// As [`home`]; the guard's stop failed.
pub fn home_module<B>(
    module: PowerCube<B>,
    wait: Duration,
    stop: &StopSignal,
) -> Result<Ended, PowerCubeError>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    let mut guard = MotionGuard::new(module)?;
    let ended = home(&mut guard, wait, stop)?;
    guard.finish()?;
    Ok(ended)
}

/// The unit current–torque map: an effort of `x` is `x` A of motor current, and the
/// effort read is the current (for procedures that drive a module by current through
/// the device traits, e.g. the current–torque identification of thesis section 3.1.1.1).
pub const CURRENT_AS_EFFORT: CurrentTorqueMap = CurrentTorqueMap {
    dead_band: 0.0,
    torque_per_amp: 1.0,
};

/// Opens module `id` on `bus` with [`CURRENT_AS_EFFORT`] as its map and `reply_timeout`:
/// its efforts are motor currents, A.
///
/// # Errors
/// As [`PowerCube::open`].
pub fn open_current_driven<B>(
    bus: B,
    id: ModuleId,
    reply_timeout: Duration,
) -> Result<PowerCube<B>, PowerCubeError>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    let cfg = ModuleConfig {
        reply_timeout,
        torque_map: Some(CURRENT_AS_EFFORT),
        ..ModuleConfig::default()
    };
    PowerCube::open(bus, id, cfg)
}

/// Why [`guarded`] gave nothing, by its stage; on a failure the guard was dropped, which
/// halts the module.
#[derive(Debug, thiserror::Error)]
pub enum GuardedError<E> {
    /// The stop signal came during homing: the module was stopped (a module still
    /// homing is halted) and the body did not run.
    #[error("interrupted by {cause} while homing {module}: stopped")]
    StoppedHoming {
        /// The module.
        module: ModuleId,
        /// The signal's cause.
        cause: StopCause,
    },
    /// Arming the guard (the comm watchdog) failed; nothing moved.
    #[error("arming the watchdog")]
    Arm(#[source] PowerCubeError),
    /// Homing failed or did not end within [`HOME_WAIT`].
    #[error("homing")]
    Home(#[source] PowerCubeError),
    /// The body failed.
    #[error(transparent)]
    Body(E),
    /// Stopping the module at the end failed.
    #[error("stopping the module")]
    Finish(#[source] PowerCubeError),
}

/// Runs `body` on `module` inside a [`MotionGuard`] that stops on `stop` (every read or
/// command of the body through the guard fails once the signal is raised), homing the
/// module first if `home_first` (within [`HOME_WAIT`]), and finishes the guard at the
/// end: velocity 0 and the watchdog off after the body, HALT if anything failed; gives
/// what the body gave.
///
/// # Errors
/// [`GuardedError`], by stage (the stop signal during homing is
/// [`GuardedError::StoppedHoming`]).
pub fn guarded<B, T, E>(
    module: PowerCube<B>,
    home_first: bool,
    stop: &StopSignal,
    body: impl FnOnce(&mut MotionGuard<PowerCube<B>>) -> Result<T, E>,
) -> Result<T, GuardedError<E>>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    let mut g = MotionGuard::new(module)
        .map_err(GuardedError::Arm)?
        .stop_on(stop.clone());
    if home_first
        && let Ended::Stopped(cause) = home(&mut g, HOME_WAIT, stop).map_err(GuardedError::Home)?
    {
        let module = g.id();
        g.finish().map_err(GuardedError::Finish)?;
        return Err(GuardedError::StoppedHoming { module, cause });
    }
    let out = body(&mut g).map_err(GuardedError::Body)?;
    g.finish().map_err(GuardedError::Finish)?;
    Ok(out)
}

/// The motion profile of a move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// A ramp (FRAMP): velocity (rad/s or m/s) and acceleration (rad/s² or m/s²), each
    /// the module's own setting when `None`.
    Ramp {
        /// Ramp velocity.
        velocity: Option<f64>,
        /// Ramp acceleration.
        acceleration: Option<f64>,
    },
    /// A step (FSTEP): the target reached in this time (1 ms to 65.535 s).
    Step(Duration),
}

/// A move of one module.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveSpec {
    /// Target position, rad (m for a linear module), inside the module's soft limits.
    pub position: f64,
    /// Ramp or step.
    pub profile: Profile,
    /// Home first (within [`HOME_WAIT`]).
    pub home: bool,
    /// Wait for the end of the move (within [`MOVE_WAIT`]); `false`: the module finishes
    /// the ramp on its own and the watchdog is turned off (the one motion that outlives
    /// its procedure: a target checked against the soft limits).
    pub wait: bool,
}

/// How [`move_to`] ended when it did not fail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MoveEnd {
    /// The move ended; the joint is held there (velocity 0, watchdog off).
    Reached(ModuleStatus),
    /// Not waited for: the status just after the command; the module ramps on.
    Released(ModuleStatus),
    /// The stop signal came during homing: the module was stopped (a module still
    /// homing is halted) before the move.
    StoppedHoming(StopCause),
    /// The stop signal came during the move: velocity 0; the status when it stopped.
    Stopped(ModuleStatus, StopCause),
}

/// Moves `module` to `spec.position` (checked against its soft limits before anything
/// moves), homing it first if asked, inside a guard.
///
/// # Errors
/// The target outside the limits (nothing moved); [`PowerCubeError::NotFinished`] if
/// homing or the move did not end in time (the module is then halted); faults and bus
/// errors (halted).
pub fn move_to<B>(
    module: PowerCube<B>,
    spec: &MoveSpec,
    stop: &StopSignal,
) -> Result<MoveEnd, PowerCubeError>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    module.check_position(spec.position)?;
    let mut g = MotionGuard::new(module)?;
    if spec.home
        && let Ended::Stopped(cause) = home(&mut g, HOME_WAIT, stop)?
    {
        g.finish()?;
        return Ok(MoveEnd::StoppedHoming(cause));
    }
    match spec.profile {
        Profile::Step(t) => g.move_step(spec.position, t)?,
        Profile::Ramp {
            velocity,
            acceleration,
        } => g.move_ramp(spec.position, velocity, acceleration)?,
    };
    if !spec.wait {
        let s = g.status()?;
        g.release()?;
        return Ok(MoveEnd::Released(s));
    }
    let ended = g.supervise(Some(MOVE_WAIT), stop, |m| {
        Ok(PowerCube::<B>::move_ended(m.checked_status()?.state))
    })?;
    let end = match ended {
        Supervised::Done => MoveEnd::Reached(g.status()?),
        // Dropping the guard halts the module.
        Supervised::Elapsed => {
            return Err(PowerCubeError::NotFinished {
                module: g.id(),
                what: "the move",
                within: MOVE_WAIT,
            });
        }
        Supervised::Stopped(cause) => MoveEnd::Stopped(g.status()?, cause),
    };
    g.finish()?;
    Ok(end)
}

/// What [`hold`] holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Velocity, rad/s (m/s for a linear module).
    Velocity(f64),
    /// Motor current, A.
    Current(f64),
    /// Output torque, N·m (force, N, for a linear module), sent as the current of the
    /// module's current–torque map ([`crate::CurrentTorqueMap::current_for`]).
    Effort(f64),
}

/// How long [`hold`] holds its setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Run {
    /// Set it, read the status once, stop.
    Momentary,
    /// For this long (bus time), then stop.
    For(Duration),
    /// Until the stop signal is raised, then stop.
    UntilStopped,
}

/// How [`hold`] ended when it did not fail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldEnd {
    /// The stop signal came during homing: the module was stopped before the setpoint.
    StoppedHoming(StopCause),
    /// The setpoint was held and the module stopped (velocity 0, watchdog off).
    Held {
        /// The status just before the stop.
        status: ModuleStatus,
        /// How long the setpoint was held (bus time).
        ran: Duration,
        /// The stop signal's cause if it ended the hold (the normal end of
        /// [`Run::UntilStopped`], an interruption of [`Run::For`]).
        stopped: Option<StopCause>,
    },
}

/// Holds `setpoint` on `module` for `run`, homing it first if asked, inside a guard:
/// the watchdog fed and the module checked for faults and limits each
/// [`SUPERVISE_TICK`](crate::guard::SUPERVISE_TICK), velocity 0 at the end.
///
/// # Errors
/// The setpoint refused (not homed, halted, not a wire value); a fault or a limit
/// reached while holding (the module is then halted); homing not finished in
/// [`HOME_WAIT`]; bus errors.
pub fn hold<B>(
    module: PowerCube<B>,
    setpoint: Setpoint,
    home_first: bool,
    run: Run,
    stop: &StopSignal,
) -> Result<HoldEnd, PowerCubeError>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    let mut g = MotionGuard::new(module)?;
    if home_first && let Ended::Stopped(cause) = home(&mut g, HOME_WAIT, stop)? {
        g.finish()?;
        return Ok(HoldEnd::StoppedHoming(cause));
    }
    let t0 = g.link().now();
    match setpoint {
        Setpoint::Velocity(v) => g.set_velocity(v)?,
        Setpoint::Current(i) => g.set_current(i)?,
        Setpoint::Effort(e) => g.set_effort(e)?,
    };
    let limit = match run {
        Run::Momentary => None,
        Run::For(d) => Some(Some(d)),
        Run::UntilStopped => Some(None),
    };
    let ended = match limit {
        None => Supervised::Done,
        Some(l) => g.supervise(l, stop, |m| m.check_moving().map(|_| false))?,
    };
    let status = g.status()?;
    let ran = g.link().now().saturating_duration_since(t0);
    g.finish()?;
    Ok(HoldEnd::Held {
        status,
        ran,
        stopped: match ended {
            Supervised::Stopped(cause) => Some(cause),
            Supervised::Done | Supervised::Elapsed => None,
        },
    })
}
