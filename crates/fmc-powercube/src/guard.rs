//! Motion that never outlives its host: [`MotionGuard`] stops the modules it guards on
//! every way out of the code that moves them, and polls a [`StopSignal`] (SIGINT /
//! SIGTERM / SIGHUP as a stop request; the signal handling is `fmc-rt`'s, not this
//! crate's).
//!
//! A guard owns the device it protects (a [`PowerCube`] or a [`PowerCubeChain`], or a
//! `&mut` of either) and, from the moment it is made, keeps the modules' **comm
//! watchdog** armed (config bit `0x01000000`, refreshed by the broadcast WATCHDOG
//! `0x07`, reference §8/§9 \[M\]): if the host stops refreshing it — the process is
//! killed with SIGKILL, the machine hangs, the cable is pulled — the modules stop
//! themselves within their watchdog time-out (100 ms in the module fixtures; the
//! reference documents no value, §14.6). In-process ways out are the guard's own:
//!
//! | way out | what the guard does |
//! | --- | --- |
//! | [`MotionGuard::finish`] (normal end, or after a [`StopSignal`]) | velocity 0 on every module (the servo holds the joint where it is; a module that refuses motion — not homed, halted, faulted — is halted instead), then the watchdog off |
//! | an error (`?`) or a panic: the guard is dropped unfinished | HALT (emergency stop, brake on; RESET before the next motion), then the watchdog off |
//! | SIGKILL, a hang, a lost bus | nothing runs on the host: the watchdog expires and the module sets ERROR \| HALTED \| COMM_ERROR and stops |
//! | [`MotionGuard::release`] | the watchdog off and nothing else: for a ramp to a checked target that the module finishes on its own (`fmc powercube move --no-wait`) |
//!
//! While the guard lives, call [`MotionGuard::keep_alive`] at least every
//! [`WATCHDOG_PERIOD`](crate::WATCHDOG_PERIOD) (a chain's `cycle`, `read` and `write` do it on their own), or let
//! [`MotionGuard::supervise`] run the wait: it keeps the watchdog fed, polls the device,
//! and returns when the work is done, the time is up, or a [`StopSignal`] was raised.
//!
//! The guard is itself the device it guards: a [`JointModule`] over one module and an
//! [`Arm`] over a chain, each call refreshing the watchdog when it is due. With a stop
//! signal attached ([`MotionGuard::stop_on`]) every command and read through it fails
//! with [`PowerCubeError::Stopped`] once the signal is raised, so a procedure written for
//! any `JointModule` (`fmc_ident::run_current_torque`) or `Arm` stops on SIGINT / SIGTERM
//! without knowing of signals. The procedures of `fmc powercube` are in
//! [`crate::procedure`].
//!
//! The same guard serves a one-shot command (`fmc powercube vel`) and a hardware cell's
//! control loop around a [`PowerCubeChain`]:
//!
//! ```
//! # #[cfg(feature = "sim")]
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use std::time::Duration;
//! use fmc_devices::{Arm, JointCommand, JointCommands, JointStates};
//! use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
//! use fmc_powercube::guard::MotionGuard;
//! use fmc_rt::StopSignal;
//! use fmc_powercube::sim::SimArm;
//! use fmc_powercube::{ChainConfig, PowerCubeChain};
//!
//! let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
//! let _modules = SimArm::thesis(&bus)?;
//! let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default())?;
//! chain.home_all(Duration::from_secs(30))?;
//! // In a program: fmc_rt::termination()? (SIGINT / SIGTERM / SIGHUP).
//! let stop = StopSignal::new();
//! let mut arm = MotionGuard::new(chain)?; // the watchdog is armed from here on
//! let mut cmd = JointCommands::new(6);
//! cmd.set(0, JointCommand::velocity(0.2)?)?;
//! let mut q = JointStates::new(6);
//! for k in 0..200 {
//!     if stop.raised().is_some() {
//!         break;
//!     }
//!     arm.exchange(&cmd, &mut q)?; // an error here drops the guard: HALT
//!     if k == 100 {
//!         stop.raise(); // as a Ctrl-C would
//!     }
//! }
//! let mut chain = arm.finish()?; // velocity 0 everywhere, watchdog off
//! chain.wait_all_motion(Duration::from_secs(5))?;
//! # Ok(())
//! # }
//! # #[cfg(not(feature = "sim"))]
//! # fn main() {}
//! ```

use std::ops::{Deref, DerefMut};
use std::time::Duration;

use fmc_devices::{
    Arm, CanBus, Clock, ErrorType, JointCommand, JointCommands, JointModule, JointState,
    JointStates, Timestamp,
};
pub use fmc_rt::{StopCause, StopSignal};

use crate::chain::PowerCubeChain;
use crate::error::PowerCubeError;
use crate::module::PowerCube;

/// How long [`MotionGuard::supervise`] waits between two polls of the device (bus time).
pub const SUPERVISE_TICK: Duration = Duration::from_millis(10);

/// What a [`MotionGuard`] needs of the device it protects. Implemented for
/// [`PowerCube`] (one module), [`PowerCubeChain`] (every module of the chain) and `&mut`
/// of either.
pub trait Guarded {
    /// Turns the comm watchdog on (a refresh first, so the time-out starts now).
    ///
    /// # Errors
    /// Bus errors, time-out.
    fn arm_watchdog(&mut self) -> Result<(), PowerCubeError>;
    /// Turns the comm watchdog off.
    ///
    /// # Errors
    /// Bus errors, time-out.
    fn disarm_watchdog(&mut self) -> Result<(), PowerCubeError>;
    /// Broadcasts WATCHDOG if [`WATCHDOG_PERIOD`](crate::WATCHDOG_PERIOD) has passed since the last one.
    ///
    /// # Errors
    /// Bus errors.
    fn keep_alive(&mut self) -> Result<(), PowerCubeError>;
    /// The soft stop: velocity 0 (the servo holds the joint); a module that refuses
    /// motion is halted instead.
    ///
    /// # Errors
    /// Bus errors, or the halt failed too.
    fn hold_still(&mut self) -> Result<(), PowerCubeError>;
    /// The emergency stop: HALT.
    ///
    /// # Errors
    /// Bus errors.
    fn emergency_stop(&mut self) -> Result<(), PowerCubeError>;
    /// Waits `d` on the device's clock (discarding whatever arrives).
    ///
    /// # Errors
    /// Bus errors.
    fn pause(&mut self, d: Duration) -> Result<(), PowerCubeError>;
    /// The device's clock.
    fn time(&self) -> Timestamp;
}

impl<T: Guarded + ?Sized> Guarded for &mut T {
    fn arm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        T::arm_watchdog(self)
    }
    fn disarm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        T::disarm_watchdog(self)
    }
    fn keep_alive(&mut self) -> Result<(), PowerCubeError> {
        T::keep_alive(self)
    }
    fn hold_still(&mut self) -> Result<(), PowerCubeError> {
        T::hold_still(self)
    }
    fn emergency_stop(&mut self) -> Result<(), PowerCubeError> {
        T::emergency_stop(self)
    }
    fn pause(&mut self, d: Duration) -> Result<(), PowerCubeError> {
        T::pause(self, d)
    }
    fn time(&self) -> Timestamp {
        T::time(self)
    }
}

impl<B> Guarded for PowerCube<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    fn arm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        self.set_watchdog(true)
    }
    fn disarm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        self.set_watchdog(false)
    }
    fn keep_alive(&mut self) -> Result<(), PowerCubeError> {
        self.keep_watchdog()
    }
    fn hold_still(&mut self) -> Result<(), PowerCubeError> {
        match self.set_velocity(0.0) {
            Ok(_) => Ok(()),
            Err(e) => {
                tracing::debug!(module = self.id().get(), error = %e, "hold refused; halting");
                JointModule::halt(self)
            }
        }
    }
    fn emergency_stop(&mut self) -> Result<(), PowerCubeError> {
        JointModule::halt(self)
    }
    fn pause(&mut self, d: Duration) -> Result<(), PowerCubeError> {
        self.link_mut().sleep(d)
    }
    fn time(&self) -> Timestamp {
        self.link().now()
    }
}

impl<B> Guarded for PowerCubeChain<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    fn arm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        self.set_watchdog(true)
    }
    fn disarm_watchdog(&mut self) -> Result<(), PowerCubeError> {
        self.set_watchdog(false)
    }
    fn keep_alive(&mut self) -> Result<(), PowerCubeError> {
        self.keep_watchdog()
    }
    fn hold_still(&mut self) -> Result<(), PowerCubeError> {
        let mut cmd = JointCommands::new(self.dof());
        let zero = JointCommand::velocity(0.0)
            .map_err(|_| PowerCubeError::InvalidCommand("zero velocity"))?;
        for k in 0..self.dof() {
            cmd.set(k, zero)
                .map_err(|_| PowerCubeError::InvalidCommand("joint index"))?;
        }
        // Every module gets its command in one round, so a module that refuses does not
        // keep the others moving; if any refuses, all are halted.
        match self.write(&cmd) {
            Ok(()) => Ok(()),
            Err(e) => {
                tracing::debug!(error = %e, "hold refused; halting every module");
                self.halt_all()
            }
        }
    }
    fn emergency_stop(&mut self) -> Result<(), PowerCubeError> {
        self.halt_all()
    }
    fn pause(&mut self, d: Duration) -> Result<(), PowerCubeError> {
        self.link_mut().sleep(d)
    }
    fn time(&self) -> Timestamp {
        self.link().now()
    }
}

/// How [`MotionGuard::supervise`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Supervised {
    /// The `done` test said so.
    Done,
    /// The time limit passed.
    Elapsed,
    /// The [`StopSignal`] was raised.
    Stopped(StopCause),
}

/// Owns a device that moves and stops it on every way out (module documentation): the
/// watchdog is armed while the guard lives; [`MotionGuard::finish`] holds the joints
/// still; dropping an unfinished guard (an error, a panic) halts them. Dereferences to
/// the device, so `guard.set_velocity(0.2)` or `guard.exchange(&cmd, &mut q)` work
/// unchanged.
#[derive(Debug)]
pub struct MotionGuard<D: Guarded> {
    device: Option<D>,
    stop: Option<StopSignal>,
}

impl<D: Guarded> MotionGuard<D> {
    /// Guards `device`: arms its comm watchdog (nothing moves yet).
    ///
    /// # Errors
    /// The watchdog could not be armed (bus errors, time-out); the device is dropped.
    pub fn new(device: D) -> Result<MotionGuard<D>, PowerCubeError> {
        MotionGuard::try_new(device).map_err(|(e, _)| e)
    }

    /// As [`MotionGuard::new`], but a device whose watchdog could not be armed is given
    /// back with the error (nothing was moved), so its owner keeps it: a hardware cell
    /// that guards its chain for each run.
    ///
    /// # Errors
    /// The watchdog could not be armed (bus errors, time-out), with the device.
    pub fn try_new(mut device: D) -> Result<MotionGuard<D>, (PowerCubeError, D)> {
        if let Err(e) = device.arm_watchdog() {
            return Err((e, device));
        }
        Ok(MotionGuard {
            device: Some(device),
            stop: None,
        })
    }

    /// Attaches `stop`: once it is raised, every [`JointModule`] / [`Arm`] command and
    /// read through the guard fails with [`PowerCubeError::Stopped`] (halting still
    /// works), so the procedure driving the guard ends and the caller
    /// [`finish`](MotionGuard::finish)es or drops it.
    pub fn stop_on(mut self, stop: StopSignal) -> MotionGuard<D> {
        self.stop = Some(stop);
        self
    }

    /// Refreshes the watchdog if due; the attached signal's cause, as an error, if it
    /// was raised.
    fn go_on(&mut self) -> Result<(), PowerCubeError> {
        if let Some(cause) = self.stop.as_ref().and_then(StopSignal::raised) {
            return Err(PowerCubeError::Stopped(cause));
        }
        self.dev().keep_alive()
    }

    fn dev(&mut self) -> &mut D {
        match &mut self.device {
            Some(d) => d,
            // `device` is only taken by the methods that consume the guard.
            None => unreachable!("a MotionGuard's device is taken only when it is consumed"),
        }
    }

    /// Refreshes the watchdog if it is due (call at least every [`WATCHDOG_PERIOD`](crate::WATCHDOG_PERIOD)).
    ///
    /// # Errors
    /// Bus errors.
    pub fn keep_alive(&mut self) -> Result<(), PowerCubeError> {
        self.dev().keep_alive()
    }

    /// Waits, keeping the watchdog fed, until `done(device)` says `true`, `limit` (bus
    /// time) passes, or `stop` is raised — checked in that order each
    /// [`SUPERVISE_TICK`]. `done` is where the caller reads and checks the device; its
    /// error (a fault, say) ends the wait with that error. Nothing is stopped here: the
    /// caller then [`finish`](MotionGuard::finish)es the guard or drops it.
    ///
    /// # Errors
    /// `done`'s error; bus errors.
    pub fn supervise(
        &mut self,
        limit: Option<Duration>,
        stop: &StopSignal,
        mut done: impl FnMut(&mut D) -> Result<bool, PowerCubeError>,
    ) -> Result<Supervised, PowerCubeError> {
        let d = self.dev();
        let end = limit.map(|l| d.time() + l);
        loop {
            d.keep_alive()?;
            if done(d)? {
                return Ok(Supervised::Done);
            }
            if let Some(cause) = stop.raised() {
                return Ok(Supervised::Stopped(cause));
            }
            let now = d.time();
            let wait = match end {
                Some(e) if now >= e => return Ok(Supervised::Elapsed),
                Some(e) => SUPERVISE_TICK.min(e.saturating_duration_since(now)),
                None => SUPERVISE_TICK,
            };
            d.keep_alive()?;
            d.pause(wait)?;
        }
    }

    /// The normal end: velocity 0 on every module (those that refuse motion are halted),
    /// then the watchdog off; gives the device back.
    ///
    /// # Errors
    /// The stop failed (the modules were then sent HALT, and their watchdog stays on so
    /// they stop even if that did not arrive), or the watchdog could not be turned off.
    pub fn finish(self) -> Result<D, PowerCubeError> {
        let (d, ended) = self.end(true);
        ended.map(|()| d)
    }

    /// The emergency end: HALT, then the watchdog off; gives the device back.
    ///
    /// # Errors
    /// As [`MotionGuard::finish`].
    pub fn abort(self) -> Result<D, PowerCubeError> {
        let (d, ended) = self.end(false);
        ended.map(|()| d)
    }

    /// [`MotionGuard::finish`] (`hold`) or [`MotionGuard::abort`] (not `hold`), giving the
    /// device back whatever the outcome, with it: for an owner that keeps the device
    /// after a stop that failed (a hardware cell's chain, guarded for each of its runs).
    /// After a failed hold the watchdog stays on, as `finish` leaves it.
    pub fn end(mut self, hold: bool) -> (D, Result<(), PowerCubeError>) {
        let mut d = self.take();
        let ended = if hold {
            match d.hold_still() {
                Ok(()) => d.disarm_watchdog(),
                Err(e) => {
                    tracing::warn!(error = %e, "stopping failed; halting");
                    let _ = d.emergency_stop();
                    Err(e)
                }
            }
        } else {
            d.emergency_stop().and_then(|()| d.disarm_watchdog())
        };
        (d, ended)
    }

    /// Lets the motion go on without the guard: the watchdog off, nothing stopped. Only
    /// for motion the module ends on its own (a ramp to a target checked against the
    /// soft limits).
    ///
    /// # Errors
    /// The watchdog could not be turned off (the guard then halted the device).
    pub fn release(mut self) -> Result<D, PowerCubeError> {
        let mut d = self.take();
        if let Err(e) = d.disarm_watchdog() {
            let _ = d.emergency_stop();
            return Err(e);
        }
        Ok(d)
    }

    fn take(&mut self) -> D {
        match self.device.take() {
            Some(d) => d,
            None => unreachable!("a MotionGuard's device is taken only once"),
        }
    }
}

impl<D: Guarded> ErrorType for MotionGuard<D> {
    type Error = PowerCubeError;
}

/// One guarded module as a [`JointModule`]: every call refreshes the watchdog when it is
/// due; commands and reads fail with [`PowerCubeError::Stopped`] once an attached stop
/// signal ([`MotionGuard::stop_on`]) is raised.
impl<D> JointModule for MotionGuard<D>
where
    D: Guarded + JointModule<Error = PowerCubeError>,
{
    fn state(&mut self) -> Result<JointState, PowerCubeError> {
        self.go_on()?;
        self.dev().state()
    }
    fn command(&mut self, command: JointCommand) -> Result<(), PowerCubeError> {
        self.go_on()?;
        self.dev().command(command)
    }
    /// HALT, whatever the stop signal says.
    fn halt(&mut self) -> Result<(), PowerCubeError> {
        JointModule::halt(self.dev())
    }
}

/// A guarded chain as an [`Arm`]: as the [`JointModule`] above, joint by joint in one
/// exchange.
impl<D> Arm for MotionGuard<D>
where
    D: Guarded + Arm<Error = PowerCubeError>,
{
    fn dof(&self) -> usize {
        Arm::dof(&**self)
    }
    fn read(&mut self, states: &mut JointStates) -> Result<(), PowerCubeError> {
        self.go_on()?;
        self.dev().read(states)
    }
    fn write(&mut self, commands: &JointCommands) -> Result<(), PowerCubeError> {
        self.go_on()?;
        self.dev().write(commands)
    }
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), PowerCubeError> {
        self.go_on()?;
        self.dev().exchange(commands, states)
    }
}

impl<D: Guarded> Deref for MotionGuard<D> {
    type Target = D;
    fn deref(&self) -> &D {
        match &self.device {
            Some(d) => d,
            None => unreachable!("a MotionGuard's device is taken only when it is consumed"),
        }
    }
}

impl<D: Guarded> DerefMut for MotionGuard<D> {
    fn deref_mut(&mut self) -> &mut D {
        self.dev()
    }
}

impl<D: Guarded> Drop for MotionGuard<D> {
    /// Unfinished (an error or a panic on the way): HALT, then the watchdog off. Failures
    /// are logged; the watchdog stays armed if it could not be turned off, so the modules
    /// stop on their own.
    fn drop(&mut self) {
        let Some(mut d) = self.device.take() else {
            return;
        };
        if std::thread::panicking() {
            tracing::error!("panic while moving: halting");
        } else {
            tracing::warn!("motion guard dropped unfinished: halting");
        }
        if let Err(e) = d.emergency_stop() {
            tracing::error!(error = %e, "HALT failed; the comm watchdog stops the modules");
            return;
        }
        if let Err(e) = d.disarm_watchdog() {
            tracing::warn!(error = %e, "watchdog left armed");
        }
    }
}
