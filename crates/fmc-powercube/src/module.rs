//! One PowerCube module as a [`JointModule`]: identify, reset, home and wait, halt,
//! query state; motion in position-ramp, position-step, velocity and current modes;
//! parameters (limits, maxima, home offset); faults decoded from the state word
//! (reference §4–§9).

use std::time::Duration;

use crate::chain::WATCHDOG_PERIOD;
use crate::codec::{
    AckPosition, BroadcastCommand, Command, ConfigWord, CubeState, ModuleId, Motion, MotionValue,
    ParamId, ParamValue, Reply, Request, ShortState,
};
use crate::error::PowerCubeError;
use crate::guard::MotionGuard;
use crate::link::M5Link;
use fmc_devices::{
    CanBus, Clock, ErrorType, JointCommand, JointModule, JointSetpoint, JointState, Timestamp,
};

/// The current–torque map of a module: linear above a dead band, as the thesis measured
/// (section 3.1.1.1: `τ = k (|i| − i₀) sgn i` for `|i| > i₀`, no torque below; `i₀` about
/// 0.8 A for the PR 110 and 0.55 A for the PR 090).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentTorqueMap {
    /// Dead band `i₀`, A.
    pub dead_band: f64,
    /// Slope `k`, N·m/A (output side).
    pub torque_per_amp: f64,
}

impl CurrentTorqueMap {
    /// The current that produces `effort` (N·m): `sgn τ (i₀ + |τ| / k)`, 0 for 0.
    pub fn current_for(&self, effort: f64) -> f64 {
        if effort == 0.0 || self.torque_per_amp <= 0.0 {
            0.0
        } else {
            effort.signum() * (self.dead_band + effort.abs() / self.torque_per_amp)
        }
    }

    /// The effort (N·m) a current produces.
    pub fn effort_for(&self, current: f64) -> f64 {
        current.signum() * (current.abs() - self.dead_band).max(0.0) * self.torque_per_amp
    }

    /// Whether the map can convert efforts (positive slope, finite values).
    pub fn is_usable(&self) -> bool {
        self.torque_per_amp.is_finite()
            && self.torque_per_amp > 0.0
            && self.dead_band.is_finite()
            && self.dead_band >= 0.0
    }
}

/// What the driver reads from a module when it opens it (reference §9 "scan / identify").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleInfo {
    /// Address.
    pub id: ModuleId,
    /// Firmware version (hex-coded).
    pub version: u16,
    /// Serial number.
    pub serial: u32,
    /// Gear ratio.
    pub gear_ratio: f64,
    /// Default config word (the linear bit tells the type).
    pub default_config: ConfigWord,
    /// Live config word at open.
    pub config: ConfigWord,
    /// Setup word.
    pub setup: u32,
    /// Soft limits (MinPos, MaxPos), rad.
    pub limits: (f64, f64),
    /// MaxVel, rad/s.
    pub max_velocity: f64,
    /// MaxAcc, rad/s².
    pub max_acceleration: f64,
    /// MaxCur, A.
    pub max_current: f64,
    /// Ticks per unit (IncRatio).
    pub inc_ratio: f64,
    /// The current–torque map used for effort commands and readings.
    pub torque_map: CurrentTorqueMap,
}

impl ModuleInfo {
    /// Whether the module is linear (config bit `0x00020000`).
    pub fn is_linear(&self) -> bool {
        self.default_config.contains(ConfigWord::LINEAR)
    }

    /// Reads the identification and limits of module `id`.
    ///
    /// `torque_map`: the current–torque map to use; `None` takes the slope from
    /// parameter `0x07` (RW/KTH's DefTorqueRatio; LIBM5 reads it as a current offset, so
    /// configure the map for real modules) with no dead band.
    ///
    /// # Errors
    /// [`PowerCubeError::NotFound`] if the module does not answer the version probe.
    pub fn read<B>(
        link: &mut M5Link<B>,
        id: ModuleId,
        torque_map: Option<CurrentTorqueMap>,
    ) -> Result<ModuleInfo, PowerCubeError>
    where
        B: CanBus + Clock,
        B::Error: Send + Sync + 'static,
    {
        let version = match link.get(id, ParamId::DefVersion) {
            Ok(ParamValue::U16(v)) => v,
            Ok(_) => {
                return Err(PowerCubeError::UnexpectedReply {
                    module: id,
                    detail: "version is not a u16",
                });
            }
            Err(PowerCubeError::Timeout { .. }) => return Err(PowerCubeError::NotFound(id)),
            Err(e) => return Err(e),
        };
        let u32_of = |v: ParamValue| match v {
            ParamValue::U32(x) => x,
            _ => 0,
        };
        let serial = u32_of(link.get(id, ParamId::DefSerialNo)?);
        let gear_ratio = link.get_f64(id, ParamId::DefGearRatio)?;
        let default_config = ConfigWord(u32_of(link.get(id, ParamId::DefConfig)?));
        let config = ConfigWord(u32_of(link.get(id, ParamId::Config)?));
        let setup = u32_of(link.get(id, ParamId::DefSetup)?);
        let min = link.get_f64(id, ParamId::MinPos)?;
        let max = link.get_f64(id, ParamId::MaxPos)?;
        let max_velocity = link.get_f64(id, ParamId::MaxVel)?;
        let max_acceleration = link.get_f64(id, ParamId::MaxAcc)?;
        let max_current = link.get_f64(id, ParamId::MaxCur)?;
        let inc_ratio = link.get_f64(id, ParamId::IncRatio)?;
        let torque_map = match torque_map {
            Some(m) => m,
            None => CurrentTorqueMap {
                dead_band: 0.0,
                torque_per_amp: link.get_f64(id, ParamId::DefTorqueRatio)?,
            },
        };
        Ok(ModuleInfo {
            id,
            version,
            serial,
            gear_ratio,
            default_config,
            config,
            setup,
            limits: (min, max),
            max_velocity,
            max_acceleration,
            max_current,
            inc_ratio,
            torque_map,
        })
    }
}

/// A module's state as the driver reads it (ActPos `0x3C`, ActVel `0x41`, Cur `0x4D`,
/// CubeState `0x27`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleStatus {
    /// Position, rad.
    pub position: f64,
    /// Velocity, rad/s.
    pub velocity: f64,
    /// Motor current, A.
    pub current: f64,
    /// The state word.
    pub state: CubeState,
}

/// The reply to a motion command with the extended acknowledge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionFeedback {
    /// Position when the command arrived (rad; ticks converted with IncRatio).
    pub position: f64,
    /// The short state byte.
    pub state: ShortState,
    /// The DIO byte.
    pub dio: u8,
}

/// Options of the module driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModuleConfig {
    /// Time-out of each reply (bus time).
    pub reply_timeout: Duration,
    /// Interval of state polls while waiting for homing or a move (bus time; COB polls
    /// every 100 ms, reference §9).
    pub poll_interval: Duration,
    /// The current–torque map; `None`: from parameter `0x07` (see [`ModuleInfo::read`]).
    pub torque_map: Option<CurrentTorqueMap>,
}

impl Default for ModuleConfig {
    fn default() -> Self {
        ModuleConfig {
            reply_timeout: crate::link::DEFAULT_REPLY_TIMEOUT,
            poll_interval: Duration::from_millis(20),
            torque_map: None,
        }
    }
}

/// Turns the state word into the error the driver reports: a fault, halted, or (for
/// motion) not homed. `None` if the module can move.
pub fn state_error(id: ModuleId, state: CubeState, for_motion: bool) -> Option<PowerCubeError> {
    if let Some(fault) = state.fault() {
        return Some(PowerCubeError::Fault {
            module: id,
            fault,
            state,
        });
    }
    if for_motion && state.contains(CubeState::HALTED) {
        return Some(PowerCubeError::Halted { module: id });
    }
    if for_motion && !state.contains(CubeState::HOME_OK) {
        return Some(PowerCubeError::NotHomed { module: id });
    }
    None
}

/// One PowerCube module over a CAN bus.
///
/// ```
/// # #[cfg(feature = "sim")]
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// use std::time::Duration;
/// use fmc_devices::{JointCommand, JointModule};
/// use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
/// use fmc_powercube::codec::ModuleId;
/// use fmc_powercube::sim::SimArm;
/// use fmc_powercube::{ModuleConfig, PowerCube};
///
/// let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
/// let _sim = SimArm::first_n(&bus, 1)?;
/// let mut m = PowerCube::open(bus.node(), ModuleId::new(1)?, ModuleConfig::default())?;
/// m.home_and_wait(Duration::from_secs(20))?;
/// m.command(JointCommand::position_with_speed(0.5, 0.4)?)?;
/// let s = m.wait_motion(Duration::from_secs(20))?;
/// assert!((s.position - 0.5).abs() < 1e-3);
/// # Ok(())
/// # }
/// # #[cfg(not(feature = "sim"))]
/// # fn main() {}
/// ```
#[derive(Debug)]
pub struct PowerCube<B> {
    link: M5Link<B>,
    info: ModuleInfo,
    cfg: ModuleConfig,
    /// The config word's WATCHDOG_ENABLE as this driver last saw or set it.
    watchdog: bool,
    last_watchdog: Option<Timestamp>,
}

/// Options of [`PowerCube::recover`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecoverOptions {
    /// Ramp velocity of the move back into the soft limits, rad/s; `None`: a tenth of
    /// MaxVel.
    pub velocity: Option<f64>,
    /// How far inside the nearest soft limit the move back ends, rad (at most half the
    /// range).
    pub inset: f64,
    /// How long RESET may take to clear ERROR (bus time; COB waits 500 ms, reference §9).
    pub settle: Duration,
    /// Time-out of the move back (bus time).
    pub move_timeout: Duration,
}

impl Default for RecoverOptions {
    fn default() -> Self {
        RecoverOptions {
            velocity: None,
            inset: 0.02,
            settle: Duration::from_millis(500),
            move_timeout: Duration::from_secs(60),
        }
    }
}

/// What [`PowerCube::recover`] found and did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery {
    /// The state before.
    pub before: ModuleStatus,
    /// The state after.
    pub after: ModuleStatus,
    /// Whether the comm watchdog was on and was turned off.
    pub watchdog_disarmed: bool,
    /// The target of the move back into the soft limits, if the module was outside them.
    pub moved_back_to: Option<f64>,
}

impl Recovery {
    /// Whether the module can move again: no fault, not halted, homed.
    pub fn ready(&self) -> bool {
        let s = self.after.state;
        s.fault().is_none() && !s.contains(CubeState::HALTED) && s.contains(CubeState::HOME_OK)
    }
}

impl<B> PowerCube<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    /// Opens module `id` on `bus`: probes it and reads its identification and limits.
    ///
    /// # Errors
    /// [`PowerCubeError::NotFound`] if it does not answer; bus errors.
    pub fn open(bus: B, id: ModuleId, cfg: ModuleConfig) -> Result<PowerCube<B>, PowerCubeError> {
        let mut link = M5Link::new(bus);
        link.set_reply_timeout(cfg.reply_timeout);
        let info = ModuleInfo::read(&mut link, id, cfg.torque_map)?;
        tracing::debug!(module = id.get(), version = info.version, "module opened");
        Ok(PowerCube {
            watchdog: info.config.contains(ConfigWord::WATCHDOG_ENABLE),
            last_watchdog: None,
            link,
            info,
            cfg,
        })
    }

    /// The module's identification and limits (as last read).
    pub fn info(&self) -> &ModuleInfo {
        &self.info
    }

    /// The address.
    pub fn id(&self) -> ModuleId {
        self.info.id
    }

    /// The link (for raw requests).
    pub fn link_mut(&mut self) -> &mut M5Link<B> {
        &mut self.link
    }

    /// The link (its clock, counters).
    pub fn link(&self) -> &M5Link<B> {
        &self.link
    }

    /// Turns the module's comm watchdog on or off (config bit WATCHDOG_ENABLE, reference
    /// §8). Turning it on refreshes it first; while it is on, the driver's waits
    /// ([`PowerCube::home_and_wait`], [`PowerCube::wait_motion`]) refresh it every
    /// [`WATCHDOG_PERIOD`], and anything else that waits must call
    /// [`PowerCube::keep_watchdog`] — or use a [`MotionGuard`], which does both.
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn set_watchdog(&mut self, on: bool) -> Result<(), PowerCubeError> {
        if on {
            self.refresh_watchdog()?;
            self.update_config(ConfigWord::WATCHDOG_ENABLE, ConfigWord::default())?;
        } else {
            self.update_config(ConfigWord::default(), ConfigWord::WATCHDOG_ENABLE)?;
        }
        self.watchdog = on;
        Ok(())
    }

    /// Whether the driver keeps the comm watchdog fed (it was on at open, or was turned
    /// on).
    pub fn watchdog_enabled(&self) -> bool {
        self.watchdog
    }

    /// Broadcasts WATCHDOG now (it reaches every module on the bus).
    ///
    /// # Errors
    /// Bus errors.
    pub fn refresh_watchdog(&mut self) -> Result<(), PowerCubeError> {
        self.last_watchdog = Some(self.link.now());
        self.link.broadcast(BroadcastCommand::Watchdog)
    }

    /// Broadcasts WATCHDOG if the watchdog is on and [`WATCHDOG_PERIOD`] has passed since
    /// the last refresh.
    ///
    /// # Errors
    /// Bus errors.
    pub fn keep_watchdog(&mut self) -> Result<(), PowerCubeError> {
        if !self.watchdog {
            return Ok(());
        }
        let now = self.link.now();
        if self
            .last_watchdog
            .is_none_or(|t| now.saturating_duration_since(t) >= WATCHDOG_PERIOD)
        {
            self.refresh_watchdog()?;
        }
        Ok(())
    }

    /// Gives the bus back.
    pub fn into_bus(self) -> B {
        self.link.into_bus()
    }

    fn simple(&mut self, c: Command) -> Result<(), PowerCubeError> {
        self.link
            .request(self.info.id, Request::Simple(c))
            .map(|_| ())
    }

    /// RESET (`0x00`): clears ERROR, HALTED and the soft-limit, following-error, comm
    /// and current-limit conditions (reference §4, §7 \[H\]); a module past a soft limit
    /// may then move back toward its range. See [`PowerCube::recover`] for the whole
    /// procedure.
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn reset(&mut self) -> Result<(), PowerCubeError> {
        self.simple(Command::Reset)
    }

    /// Brings a stopped module back to where it can move (COB's recovery, reference §9,
    /// and what a soft-limit overrun allows, `docs/devices/powercube.md`):
    ///
    /// 1. reads its state; turns its comm watchdog off if it is on (no host refreshes it
    ///    after this call, and a module halted by its watchdog would halt again);
    /// 2. RESET, then waits up to `opts.settle` for ERROR to clear; a fault that stays
    ///    (e.g. a power fault that needs a power cycle on real modules) is the error;
    /// 3. if the module is homed and outside its soft limits (a soft-limit overrun),
    ///    ramps it back to `opts.inset` inside the nearest limit at `opts.velocity`
    ///    under a [`MotionGuard`] (watchdog armed during the move), and waits.
    ///
    /// A module that is not homed is reset and left for homing (its limits mean nothing
    /// until then): [`Recovery::ready`] says `false`.
    ///
    /// # Errors
    /// A fault or halt that RESET did not clear; the move back failing; bus errors.
    pub fn recover(&mut self, opts: RecoverOptions) -> Result<Recovery, PowerCubeError> {
        if let Some(v) = opts.velocity {
            let w = PowerCubeError::wire("recovery velocity", v)?;
            if w.get() <= 0.0 {
                return Err(PowerCubeError::InvalidCommand(
                    "recovery velocity must be positive",
                ));
            }
        }
        if !(opts.inset.is_finite() && opts.inset >= 0.0) {
            return Err(PowerCubeError::InvalidCommand(
                "recovery inset must be finite and >= 0",
            ));
        }
        let before = self.status()?;
        let config = match self.link.get(self.info.id, ParamId::Config)? {
            ParamValue::U32(c) => ConfigWord(c),
            _ => ConfigWord::default(),
        };
        let watchdog_disarmed = config.contains(ConfigWord::WATCHDOG_ENABLE);
        if watchdog_disarmed {
            self.set_watchdog(false)?;
        }
        self.reset()?;
        let end = self.link.now() + opts.settle;
        let mut after = self.status()?;
        while after.state.contains(CubeState::ERROR) && self.link.now() < end {
            self.link.sleep(self.cfg.poll_interval)?;
            after = self.status()?;
        }
        if let Some(e) = state_error(self.info.id, after.state, false) {
            return Err(e);
        }
        if after.state.contains(CubeState::HALTED) {
            return Err(PowerCubeError::Halted {
                module: self.info.id,
            });
        }
        let mut moved_back_to = None;
        if after.state.contains(CubeState::HOME_OK) {
            let (min, max) = self.limits()?;
            let p = after.position;
            if p < min || p > max {
                let inset = opts.inset.min((max - min) / 2.0);
                let target = if p > max { max - inset } else { min + inset };
                let speed = opts.velocity.unwrap_or(self.info.max_velocity / 10.0);
                tracing::info!(
                    module = self.info.id.get(),
                    position = p,
                    target,
                    "outside the soft limits: moving back"
                );
                let mut g = MotionGuard::new(&mut *self)?;
                g.move_ramp(target, Some(speed), None)?;
                g.wait_motion(opts.move_timeout)?;
                g.finish()?;
                moved_back_to = Some(target);
                after = self.status()?;
            }
        }
        Ok(Recovery {
            before,
            after,
            watchdog_disarmed,
            moved_back_to,
        })
    }

    /// HOME (`0x01`): starts homing; see [`PowerCube::home_and_wait`].
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn home(&mut self) -> Result<(), PowerCubeError> {
        self.simple(Command::Home)
    }

    /// HALT (`0x02`): emergency stop; the module refuses motion until RESET.
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn halt_module(&mut self) -> Result<(), PowerCubeError> {
        self.simple(Command::Halt)
    }

    /// The state word (`0x27`).
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn cube_state(&mut self) -> Result<CubeState, PowerCubeError> {
        match self.link.get(self.info.id, ParamId::CubeState)? {
            ParamValue::U32(s) => Ok(CubeState(s)),
            _ => Err(PowerCubeError::UnexpectedReply {
                module: self.info.id,
                detail: "state is not a u32",
            }),
        }
    }

    /// Position, velocity, current and state word (four reads).
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn status(&mut self) -> Result<ModuleStatus, PowerCubeError> {
        let id = self.info.id;
        Ok(ModuleStatus {
            position: self.link.get_f64(id, ParamId::ActPos)?,
            velocity: self.link.get_f64(id, ParamId::ActVel)?,
            current: self.link.get_f64(id, ParamId::Cur)?,
            state: self.cube_state()?,
        })
    }

    /// Sends HOME and polls the state until HOME_OK and RAMP_END (LIBM5's wait rule),
    /// aborting on a fault (reference §9).
    ///
    /// # Errors
    /// [`PowerCubeError::Fault`] if homing fails, [`PowerCubeError::Timeout`] after
    /// `timeout` (bus time).
    pub fn home_and_wait(&mut self, timeout: Duration) -> Result<ModuleStatus, PowerCubeError> {
        self.home()?;
        self.wait_for(timeout, "homing", PowerCube::<B>::homing_ended)
    }

    /// Polls the state until the move has ended (RAMP_END, not MOTION, no step in
    /// progress), aborting on a fault or a halt.
    ///
    /// # Errors
    /// [`PowerCubeError::Fault`], [`PowerCubeError::Halted`],
    /// [`PowerCubeError::Timeout`] after `timeout` (bus time).
    pub fn wait_motion(&mut self, timeout: Duration) -> Result<ModuleStatus, PowerCubeError> {
        self.wait_for(timeout, "the end of the move", PowerCube::<B>::move_ended)
    }

    fn wait_for(
        &mut self,
        timeout: Duration,
        what: &'static str,
        done: impl Fn(CubeState) -> bool,
    ) -> Result<ModuleStatus, PowerCubeError> {
        let deadline = self.link.now() + timeout;
        loop {
            self.keep_watchdog()?;
            let s = self.checked_status()?;
            if done(s.state) {
                return Ok(s);
            }
            if self.link.now() >= deadline {
                return Err(PowerCubeError::Timeout {
                    module: self.info.id,
                    what,
                    after: timeout,
                });
            }
            self.keep_watchdog()?;
            self.link.sleep(self.cfg.poll_interval)?;
        }
    }

    /// [`PowerCube::status`], failing on a fault or a halt in the state word (not on a
    /// missing HOME_OK).
    ///
    /// # Errors
    /// [`PowerCubeError::Fault`], [`PowerCubeError::Halted`]; bus errors, time-out.
    pub fn checked_status(&mut self) -> Result<ModuleStatus, PowerCubeError> {
        let s = self.status()?;
        if let Some(e) = state_error(self.info.id, s.state, false) {
            return Err(e);
        }
        if s.state.contains(CubeState::HALTED) {
            return Err(PowerCubeError::Halted {
                module: self.info.id,
            });
        }
        Ok(s)
    }

    /// Whether the state says a move has ended (RAMP_END, not MOTION, no step in
    /// progress or queued) — [`PowerCube::wait_motion`]'s test.
    pub fn move_ended(state: CubeState) -> bool {
        state.contains(CubeState::RAMP_END)
            && !state.intersects(CubeState::MOTION | CubeState::INPROGRESS | CubeState::FULLBUFFER)
    }

    /// Whether the state says homing is done (HOME_OK and RAMP_END) —
    /// [`PowerCube::home_and_wait`]'s test.
    pub fn homing_ended(state: CubeState) -> bool {
        state.contains(CubeState::HOME_OK) && state.contains(CubeState::RAMP_END)
    }

    /// One cheap check of a module in motion: PosStateDio (one frame each way); if the
    /// short state says NOT_OK, the state word, whose fault, halt or missing homing is
    /// the error. Returns the position.
    ///
    /// # Errors
    /// As described; bus errors, time-out.
    pub fn check_moving(&mut self) -> Result<f64, PowerCubeError> {
        let id = self.info.id;
        let ParamValue::PosStateDio {
            position, state, ..
        } = self.link.get(id, ParamId::PosStateDio)?
        else {
            return Err(PowerCubeError::UnexpectedReply {
                module: id,
                detail: "not a PosStateDio reply",
            });
        };
        if state.contains(ShortState::NOT_OK) {
            let s = self.cube_state()?;
            if let Some(e) = state_error(id, s, true) {
                return Err(e);
            }
        }
        Ok(f64::from(position))
    }

    /// Checks a position target: finite, and inside the soft limits (MinPos, MaxPos as
    /// last read) — what [`PowerCube::move_ramp`] and [`PowerCube::move_step`] check
    /// before they send anything.
    ///
    /// # Errors
    /// [`PowerCubeError::NotWireValue`], [`PowerCubeError::OutOfLimits`].
    pub fn check_position(&self, p: f64) -> Result<(), PowerCubeError> {
        let (min, max) = self.info.limits;
        PowerCubeError::wire("position", p)?;
        if p < min || p > max {
            return Err(PowerCubeError::OutOfLimits {
                module: self.info.id,
                value: p,
                min,
                max,
            });
        }
        Ok(())
    }

    /// Sends a motion command with the extended acknowledge and checks the short state:
    /// if NOT_OK, reads the state word and reports the fault, halt or missing homing.
    ///
    /// # Errors
    /// As described; bus errors, time-out.
    pub fn motion(&mut self, value: MotionValue) -> Result<MotionFeedback, PowerCubeError> {
        let id = self.info.id;
        let reply = self
            .link
            .request(id, Request::Motion(Motion::extended(value)))?;
        let Reply::MotionExtAck {
            position,
            state,
            dio,
            ..
        } = reply
        else {
            return Err(PowerCubeError::UnexpectedReply {
                module: id,
                detail: "not an extended motion ack",
            });
        };
        if state.contains(ShortState::NOT_OK) {
            let s = self.cube_state()?;
            if let Some(e) = state_error(id, s, true) {
                return Err(e);
            }
        }
        let position = match position {
            AckPosition::Float(p) => f64::from(p),
            AckPosition::Ticks(t) => f64::from(t) / self.info.inc_ratio,
        };
        Ok(MotionFeedback {
            position,
            state,
            dio,
        })
    }

    /// Ramp move (FRAMP) to `position` with optional ramp velocity / acceleration
    /// (written to `0x4F` / `0x50` first, as LIBM5's "move ramp"; else the last ramp
    /// settings or MaxVel/MaxAcc).
    ///
    /// # Errors
    /// [`PowerCubeError::OutOfLimits`], non-finite or non-positive ramp values, module
    /// state errors, bus errors.
    pub fn move_ramp(
        &mut self,
        position: f64,
        velocity: Option<f64>,
        acceleration: Option<f64>,
    ) -> Result<MotionFeedback, PowerCubeError> {
        // Everything is checked before anything is sent.
        self.check_position(position)?;
        let target = PowerCubeError::wire("position", position)?;
        let mut writes = [None, None];
        for (slot, (p, v, what)) in writes.iter_mut().zip([
            (ParamId::TargetVel, velocity, "ramp velocity"),
            (ParamId::TargetAcc, acceleration, "ramp acceleration"),
        ]) {
            if let Some(v) = v {
                let w = PowerCubeError::wire(what, v)?;
                if w.get() <= 0.0 {
                    return Err(PowerCubeError::InvalidCommand(
                        "ramp velocity / acceleration must be finite and positive",
                    ));
                }
                *slot = Some((p, w));
            }
        }
        for (p, w) in writes.into_iter().flatten() {
            self.link.set(self.info.id, p, ParamValue::F32(w.get()))?;
        }
        self.motion(MotionValue::FRamp(target))
    }

    /// Step move (FSTEP): reach `position` in `time` (1 ms .. 65.535 s).
    ///
    /// # Errors
    /// [`PowerCubeError::OutOfLimits`], a time out of range, module state errors, bus
    /// errors.
    pub fn move_step(
        &mut self,
        position: f64,
        time: Duration,
    ) -> Result<MotionFeedback, PowerCubeError> {
        self.check_position(position)?;
        let ms = time.as_millis();
        if !(1..=u128::from(u16::MAX)).contains(&ms) {
            return Err(PowerCubeError::InvalidCommand(
                "step time must be 1 ms .. 65.535 s",
            ));
        }
        self.motion(MotionValue::FStep {
            position: PowerCubeError::wire("position", position)?,
            time_ms: ms as u16,
        })
    }

    /// Velocity mode (FVEL), rad/s; the module clamps to MaxVel. The module holds the
    /// velocity until told otherwise: guard it ([`MotionGuard`]).
    ///
    /// # Errors
    /// [`PowerCubeError::NotWireValue`] (NaN, infinite, or infinite as `f32`) before
    /// anything is sent; module state errors, bus errors.
    pub fn set_velocity(&mut self, velocity: f64) -> Result<MotionFeedback, PowerCubeError> {
        let v = PowerCubeError::wire("velocity", velocity)?;
        self.motion(MotionValue::FVel(v))
    }

    /// Current mode (FCUR), A; the module clamps to MaxCur. The module holds the current
    /// until told otherwise: guard it ([`MotionGuard`]).
    ///
    /// # Errors
    /// [`PowerCubeError::NotWireValue`] before anything is sent; module state errors, bus
    /// errors.
    pub fn set_current(&mut self, amps: f64) -> Result<MotionFeedback, PowerCubeError> {
        let i = PowerCubeError::wire("current", amps)?;
        self.motion(MotionValue::FCur(i))
    }

    /// Effort (N·m) through the current–torque map (dead band compensated).
    ///
    /// # Errors
    /// [`PowerCubeError::InvalidCommand`] without a usable map; as
    /// [`PowerCube::set_current`].
    pub fn set_effort(&mut self, effort: f64) -> Result<MotionFeedback, PowerCubeError> {
        let map = self.info.torque_map;
        if !map.is_usable() {
            return Err(PowerCubeError::InvalidCommand(
                "no current-torque map for effort commands",
            ));
        }
        if !effort.is_finite() {
            return Err(PowerCubeError::InvalidCommand("non-finite effort"));
        }
        self.set_current(map.current_for(effort))
    }

    /// Reads a parameter.
    ///
    /// # Errors
    /// Bus errors, time-out, a write-only parameter.
    pub fn get_param(&mut self, p: ParamId) -> Result<ParamValue, PowerCubeError> {
        self.link.get(self.info.id, p)
    }

    /// Writes a parameter.
    ///
    /// # Errors
    /// Bus errors, time-out, a read-only parameter, a value of the wrong type.
    pub fn set_param(&mut self, p: ParamId, v: ParamValue) -> Result<(), PowerCubeError> {
        self.link.set(self.info.id, p, v)
    }

    fn set_f(&mut self, p: ParamId, v: f64) -> Result<(), PowerCubeError> {
        let w = PowerCubeError::wire("parameter value", v)?;
        self.link.set(self.info.id, p, ParamValue::F32(w.get()))
    }

    /// Soft limits (MinPos `0x45`, MaxPos `0x46`), read from the module.
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn limits(&mut self) -> Result<(f64, f64), PowerCubeError> {
        let id = self.info.id;
        let l = (
            self.link.get_f64(id, ParamId::MinPos)?,
            self.link.get_f64(id, ParamId::MaxPos)?,
        );
        self.info.limits = l;
        Ok(l)
    }

    /// Sets the soft limits (`min < max`).
    ///
    /// # Errors
    /// [`PowerCubeError::InvalidCommand`] unless `min < max`; bus errors.
    pub fn set_limits(&mut self, min: f64, max: f64) -> Result<(), PowerCubeError> {
        let (lo, hi) = (
            PowerCubeError::wire("MinPos", min)?,
            PowerCubeError::wire("MaxPos", max)?,
        );
        if lo >= hi {
            return Err(PowerCubeError::InvalidCommand("limits need min < max"));
        }
        self.set_f(ParamId::MinPos, min)?;
        self.set_f(ParamId::MaxPos, max)?;
        self.info.limits = (min, max);
        Ok(())
    }

    /// MaxVel (`0x48`), rad/s.
    ///
    /// # Errors
    /// Bus errors.
    pub fn max_velocity(&mut self) -> Result<f64, PowerCubeError> {
        self.link.get_f64(self.info.id, ParamId::MaxVel)
    }

    /// Sets MaxVel (> 0).
    ///
    /// # Errors
    /// Bus errors; a non-positive value.
    pub fn set_max_velocity(&mut self, v: f64) -> Result<(), PowerCubeError> {
        positive(v)?;
        self.set_f(ParamId::MaxVel, v)?;
        self.info.max_velocity = v;
        Ok(())
    }

    /// MaxAcc (`0x4A`), rad/s².
    ///
    /// # Errors
    /// Bus errors.
    pub fn max_acceleration(&mut self) -> Result<f64, PowerCubeError> {
        self.link.get_f64(self.info.id, ParamId::MaxAcc)
    }

    /// Sets MaxAcc (> 0).
    ///
    /// # Errors
    /// Bus errors; a non-positive value.
    pub fn set_max_acceleration(&mut self, a: f64) -> Result<(), PowerCubeError> {
        positive(a)?;
        self.set_f(ParamId::MaxAcc, a)?;
        self.info.max_acceleration = a;
        Ok(())
    }

    /// MaxCur (`0x4C`), A.
    ///
    /// # Errors
    /// Bus errors.
    pub fn max_current(&mut self) -> Result<f64, PowerCubeError> {
        self.link.get_f64(self.info.id, ParamId::MaxCur)
    }

    /// Sets MaxCur (> 0).
    ///
    /// # Errors
    /// Bus errors; a non-positive value.
    pub fn set_max_current(&mut self, i: f64) -> Result<(), PowerCubeError> {
        positive(i)?;
        self.set_f(ParamId::MaxCur, i)?;
        self.info.max_current = i;
        Ok(())
    }

    /// HomeOffset (`0x59`), rad.
    ///
    /// # Errors
    /// Bus errors.
    pub fn home_offset(&mut self) -> Result<f64, PowerCubeError> {
        self.link.get_f64(self.info.id, ParamId::HomeOffset)
    }

    /// Sets HomeOffset (takes effect at the next homing).
    ///
    /// # Errors
    /// Bus errors; a non-finite value.
    pub fn set_home_offset(&mut self, offset: f64) -> Result<(), PowerCubeError> {
        self.set_f(ParamId::HomeOffset, offset)
    }

    /// Sets or clears config-word bits (read `0x39`, modify, write back; reference §9).
    ///
    /// # Errors
    /// Bus errors.
    pub fn update_config(
        &mut self,
        set: ConfigWord,
        clear: ConfigWord,
    ) -> Result<ConfigWord, PowerCubeError> {
        let id = self.info.id;
        let cur = match self.link.get(id, ParamId::Config)? {
            ParamValue::U32(c) => ConfigWord(c),
            _ => {
                return Err(PowerCubeError::UnexpectedReply {
                    module: id,
                    detail: "config is not a u32",
                });
            }
        };
        let new = cur.without(clear).with(set);
        self.link.set(id, ParamId::Config, ParamValue::U32(new.0))?;
        self.info.config = new;
        Ok(new)
    }
}

fn positive(v: f64) -> Result<(), PowerCubeError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PowerCubeError::InvalidCommand(
            "value must be finite and positive",
        ))
    }
}

impl<B> ErrorType for PowerCube<B> {
    type Error = PowerCubeError;
}

impl<B> JointModule for PowerCube<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    /// Reads position, velocity, current and the state word; a fault in the state word is
    /// an error ([`state_error`]); effort is the current through the current–torque map.
    fn state(&mut self) -> Result<JointState, PowerCubeError> {
        let s = self.status()?;
        if let Some(e) = state_error(self.info.id, s.state, false) {
            return Err(e);
        }
        Ok(JointState {
            position: s.position,
            velocity: s.velocity,
            effort: self.info.torque_map.effort_for(s.current),
        })
    }

    /// Position → ramp (FRAMP_EXT, with the speed limit as ramp velocity), velocity →
    /// FVEL_EXT, effort → FCUR_EXT through the current–torque map.
    fn command(&mut self, command: JointCommand) -> Result<(), PowerCubeError> {
        match command.setpoint() {
            JointSetpoint::Position {
                position,
                max_velocity,
            } => self.move_ramp(position, max_velocity, None).map(|_| ()),
            JointSetpoint::Velocity(v) => self.set_velocity(v).map(|_| ()),
            JointSetpoint::Effort(e) => self.set_effort(e).map(|_| ()),
        }
    }

    /// HALT.
    fn halt(&mut self) -> Result<(), PowerCubeError> {
        self.halt_module()
    }
}
