//! N PowerCube modules as one arm ([`Arm`]): one pipelined read of all states and one
//! write of all commands per cycle, each within a per-cycle deadline; synchronised motion
//! (config bit SYNC_MOTION and the broadcast START MOTION, reference §9 \[H\]); the comm
//! watchdog refreshed every cycle.
//!
//! Every exchange sends one request to every module at once and collects the replies
//! (one request outstanding per module, as every host does, reference §11), so a cycle
//! costs its frames' bus time and little else. Per-cycle work allocates nothing.

use std::time::Duration;

use crate::codec::{
    AckPosition, BroadcastCommand, Command, ConfigWord, CubeState, ModuleId, Motion, MotionValue,
    ParamId, ParamValue, Reply, Request, ShortState, WireF32,
};
use crate::error::PowerCubeError;
use crate::link::{M5Link, SCAN_TIMEOUT};
use crate::map_file::ModuleTorqueMap;
use crate::module::{CurrentTorqueMap, ModuleInfo, ModuleStatus, state_error};
use fmc_devices::{
    Arm, CanBus, Clock, ErrorType, JointCommand, JointCommands, JointSetpoint, JointState,
    JointStates, Timestamp,
};

/// How position commands are sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PositionMode {
    /// FRAMP_EXT: a trapezoidal move to the target (the speed limit of the command is
    /// written as ramp velocity first when it changes).
    Ramp,
    /// FSTEP_EXT: reach the target in this time (streaming set-points, as COB does).
    Step(Duration),
}

/// How [`Arm::read`] reads the states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadMode {
    /// Two rounds: PosStateDio (`0x62`: position + short state) and Cur (`0x4D`);
    /// velocity by differencing the positions of consecutive samples over bus time (an
    /// average since the previous sample: meant for streaming at a steady rate). The
    /// state word is read only when the short state says NOT_OK.
    Fast,
    /// Four rounds: ActPos, ActVel, Cur and CubeState.
    Full,
}

/// Options of the chain driver.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainConfig {
    /// Time-out of single requests (bus time).
    pub reply_timeout: Duration,
    /// Deadline of each [`Arm::read`] / [`Arm::write`] / [`PowerCubeChain::cycle`]: all
    /// replies must be in by then.
    pub cycle_deadline: Duration,
    /// Set SYNC_MOTION on every module and start each cycle's motion with one broadcast.
    pub sync_motion: bool,
    /// Enable the modules' comm watchdog and broadcast WATCHDOG every cycle.
    pub watchdog: bool,
    /// Position commands as ramps or timed steps.
    pub position_mode: PositionMode,
    /// How states are read.
    pub read_mode: ReadMode,
    /// Current–torque maps per module (index order); `None` entries take parameter
    /// `0x07` (see [`ModuleInfo::read`]).
    pub torque_maps: Vec<Option<CurrentTorqueMap>>,
    /// Poll interval while waiting for homing / moves.
    pub poll_interval: Duration,
}

impl Default for ChainConfig {
    fn default() -> Self {
        ChainConfig {
            reply_timeout: crate::link::DEFAULT_REPLY_TIMEOUT,
            cycle_deadline: Duration::from_millis(20),
            sync_motion: false,
            watchdog: false,
            position_mode: PositionMode::Ramp,
            read_mode: ReadMode::Fast,
            torque_maps: Vec::new(),
            poll_interval: Duration::from_millis(20),
        }
    }
}

/// Counters of the chain driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ChainStats {
    /// Completed reads, writes and cycles.
    pub exchanges: u64,
    /// Exchanges that missed their deadline.
    pub missed: u64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Last {
    position: f64,
    velocity: f64,
    current: f64,
    at: Option<Timestamp>,
    ramp_velocity: Option<f32>,
}

/// A chain of PowerCube modules on one bus as an [`Arm`] (joint i is `ids[i - 1]`).
///
/// ```
/// # #[cfg(feature = "sim")]
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// use std::time::Duration;
/// use fmc_devices::{Arm, JointCommand, JointCommands, JointStates};
/// use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
/// use fmc_powercube::sim::SimArm;
/// use fmc_powercube::{ChainConfig, PowerCubeChain};
///
/// let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
/// let _arm = SimArm::thesis(&bus)?;
/// let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default())?;
/// assert_eq!(chain.dof(), 6);
/// chain.home_all(Duration::from_secs(30))?;
/// let mut cmd = JointCommands::new(6);
/// cmd.set(0, JointCommand::velocity(0.2)?)?;
/// let mut states = JointStates::new(6);
/// for _ in 0..100 {
///     chain.cycle(&cmd, &mut states)?; // one command + one reply per module
/// }
/// assert!(states.as_slice()[0].velocity > 0.15);
/// # Ok(())
/// # }
/// # #[cfg(not(feature = "sim"))]
/// # fn main() {}
/// ```
#[derive(Debug)]
pub struct PowerCubeChain<B> {
    link: M5Link<B>,
    ids: Vec<ModuleId>,
    infos: Vec<ModuleInfo>,
    cfg: ChainConfig,
    last: Vec<Last>,
    reqs: Vec<Option<Request>>,
    replies: Vec<Option<Reply>>,
    stats: ChainStats,
    last_watchdog: Option<Timestamp>,
}

/// How often the chain broadcasts WATCHDOG when the watchdog is on (KTH's 40 ms period,
/// reference §9 \[M\]); every exchange and poll checks it.
pub const WATCHDOG_PERIOD: Duration = Duration::from_millis(40);

impl<B> PowerCubeChain<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    /// The modules at `ids` (joint order) on `bus`: reads every module's identification,
    /// then applies the sync-motion and watchdog settings.
    ///
    /// # Errors
    /// [`PowerCubeError::NotFound`] naming a module that does not answer;
    /// [`PowerCubeError::Config`] for no or duplicate ids.
    pub fn new(
        bus: B,
        ids: &[ModuleId],
        cfg: ChainConfig,
    ) -> Result<PowerCubeChain<B>, PowerCubeError> {
        if ids.is_empty() {
            return Err(PowerCubeError::Config("a chain needs at least one module"));
        }
        if ids.iter().enumerate().any(|(i, a)| ids[..i].contains(a)) {
            return Err(PowerCubeError::Config("duplicate module id"));
        }
        let mut link = M5Link::new(bus);
        link.set_reply_timeout(cfg.reply_timeout);
        let mut infos = Vec::with_capacity(ids.len());
        for (k, id) in ids.iter().enumerate() {
            let map = cfg.torque_maps.get(k).copied().flatten();
            infos.push(ModuleInfo::read(&mut link, *id, map)?);
        }
        let n = ids.len();
        let mut chain = PowerCubeChain {
            link,
            ids: ids.to_vec(),
            infos,
            cfg,
            last: vec![Last::default(); n],
            reqs: vec![None; n],
            replies: vec![None; n],
            stats: ChainStats::default(),
            last_watchdog: None,
        };
        chain.apply_config_bits()?;
        Ok(chain)
    }

    /// Scans the bus (addresses 1..=31, answers collected for the reply time-out, at
    /// least [`SCAN_TIMEOUT`]) and makes a chain of every module found, in address order.
    ///
    /// # Errors
    /// [`PowerCubeError::Config`] if no module answers; as [`PowerCubeChain::new`].
    pub fn discover(bus: B, cfg: ChainConfig) -> Result<PowerCubeChain<B>, PowerCubeError> {
        let (bus, ids) = Self::scan(bus, &cfg)?;
        PowerCubeChain::new(bus, &ids, cfg)
    }

    /// The addresses of the modules that answer on `bus`, in address order.
    fn scan(bus: B, cfg: &ChainConfig) -> Result<(B, Vec<ModuleId>), PowerCubeError> {
        let mut link = M5Link::new(bus);
        let found = link.scan(cfg.reply_timeout.max(SCAN_TIMEOUT))?;
        if found.is_empty() {
            return Err(PowerCubeError::Config(
                "no PowerCube module answers on the bus",
            ));
        }
        Ok((link.into_bus(), found.iter().map(|(i, _)| *i).collect()))
    }

    /// As [`PowerCubeChain::discover`], with the current–torque map of each module in
    /// `maps` (by address; modules without one take parameter `0x07`, see
    /// [`ModuleInfo::read`]). `cfg.torque_maps` is replaced.
    ///
    /// # Errors
    /// [`PowerCubeError::TorqueMap`] if a map names an address no module answers at, two
    /// maps name one address, or a map records another serial number than its module
    /// reports; as [`PowerCubeChain::discover`].
    pub fn discover_with_maps(
        bus: B,
        mut cfg: ChainConfig,
        maps: &[ModuleTorqueMap],
    ) -> Result<PowerCubeChain<B>, PowerCubeError> {
        let (bus, ids) = Self::scan(bus, &cfg)?;
        for (n, m) in maps.iter().enumerate() {
            let path = m.path.display().to_string();
            if maps[..n].iter().any(|o| o.id == m.id) {
                return Err(PowerCubeError::TorqueMap {
                    module: m.id,
                    path,
                    message: "a second map for the same module".into(),
                });
            }
            if !ids.contains(&m.id) {
                return Err(PowerCubeError::TorqueMap {
                    module: m.id,
                    path,
                    message: "no module answers at this address".into(),
                });
            }
        }
        cfg.torque_maps = ids
            .iter()
            .map(|id| maps.iter().find(|m| m.id == *id).map(|m| m.file.map()))
            .collect();
        let chain = PowerCubeChain::new(bus, &ids, cfg)?;
        for m in maps {
            if let Some(info) = chain.infos.iter().find(|i| i.id == m.id) {
                m.file
                    .check_module(info)
                    .map_err(|message| PowerCubeError::TorqueMap {
                        module: m.id,
                        path: m.path.display().to_string(),
                        message,
                    })?;
            }
        }
        Ok(chain)
    }

    fn apply_config_bits(&mut self) -> Result<(), PowerCubeError> {
        let mut set = ConfigWord::default();
        let mut clear = ConfigWord::default();
        let sync = ConfigWord::SYNC_MOTION;
        let wd = ConfigWord::WATCHDOG_ENABLE;
        if self.cfg.sync_motion {
            set = set | sync
        } else {
            clear = clear | sync
        }
        if self.cfg.watchdog {
            set = set | wd
        } else {
            clear = clear | wd
        }
        if self.cfg.watchdog {
            self.refresh_watchdog()?;
        }
        for k in 0..self.ids.len() {
            // The modules armed first stay fed while the others are (two round trips
            // each: on a slow bus, six of them outlast a watchdog's time-out).
            self.keep_watchdog()?;
            let id = self.ids[k];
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
            if new != cur {
                self.link.set(id, ParamId::Config, ParamValue::U32(new.0))?;
            }
            self.infos[k].config = new;
        }
        Ok(())
    }

    /// Turns synchronised motion on or off on every module.
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn set_sync_motion(&mut self, on: bool) -> Result<(), PowerCubeError> {
        self.cfg.sync_motion = on;
        self.apply_config_bits()
    }

    /// Turns the comm watchdog on or off on every module (refreshed every cycle).
    ///
    /// # Errors
    /// Bus errors, time-out.
    pub fn set_watchdog(&mut self, on: bool) -> Result<(), PowerCubeError> {
        self.cfg.watchdog = on;
        self.apply_config_bits()
    }

    /// Broadcasts WATCHDOG now (the cycles do it when the watchdog is on).
    ///
    /// # Errors
    /// Bus errors.
    pub fn refresh_watchdog(&mut self) -> Result<(), PowerCubeError> {
        self.last_watchdog = Some(self.link.now());
        self.link.broadcast(BroadcastCommand::Watchdog)
    }

    /// Broadcasts WATCHDOG if the watchdog is on and [`WATCHDOG_PERIOD`] has passed
    /// (every exchange and poll calls it; a loop that waits between cycles for longer
    /// than the period must call it too, or use [`crate::guard::MotionGuard`]).
    ///
    /// # Errors
    /// Bus errors.
    pub fn keep_watchdog(&mut self) -> Result<(), PowerCubeError> {
        if !self.cfg.watchdog {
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

    /// The module addresses, joint order.
    pub fn ids(&self) -> &[ModuleId] {
        &self.ids
    }

    /// The modules' identification.
    pub fn infos(&self) -> &[ModuleInfo] {
        &self.infos
    }

    /// The configuration.
    pub fn config(&self) -> &ChainConfig {
        &self.cfg
    }

    /// Sets the per-cycle deadline.
    pub fn set_cycle_deadline(&mut self, d: Duration) {
        self.cfg.cycle_deadline = d;
    }

    /// Sets how position commands are sent.
    pub fn set_position_mode(&mut self, m: PositionMode) {
        self.cfg.position_mode = m;
    }

    /// Sets how states are read.
    pub fn set_read_mode(&mut self, m: ReadMode) {
        self.cfg.read_mode = m;
    }

    /// Counters.
    pub fn stats(&self) -> ChainStats {
        self.stats
    }

    /// The link (raw requests, the bus clock).
    pub fn link_mut(&mut self) -> &mut M5Link<B> {
        &mut self.link
    }

    /// The link (its clock, counters).
    pub fn link(&self) -> &M5Link<B> {
        &self.link
    }

    /// Gives the bus back.
    pub fn into_bus(self) -> B {
        self.link.into_bus()
    }

    fn index(&self, id: ModuleId) -> Result<usize, PowerCubeError> {
        self.ids
            .iter()
            .position(|x| *x == id)
            .ok_or(PowerCubeError::NotFound(id))
    }

    /// One pipelined exchange with the requests in `self.reqs` within `deadline`.
    fn exchange_until(&mut self, deadline: Timestamp) -> Result<(), PowerCubeError> {
        self.keep_watchdog()?;
        let missing = self
            .link
            .exchange(&self.ids, &self.reqs, &mut self.replies, deadline)?;
        if let Some(i) = missing {
            self.stats.missed += 1;
            return Err(PowerCubeError::DeadlineMissed {
                module: self.ids[i],
                deadline: self.cfg.cycle_deadline,
            });
        }
        Ok(())
    }

    fn all_simple(&mut self, c: Command) -> Result<(), PowerCubeError> {
        self.reqs
            .iter_mut()
            .for_each(|r| *r = Some(Request::Simple(c)));
        let deadline = self.link.now() + self.cfg.reply_timeout;
        self.exchange_until(deadline).map_err(|e| match e {
            PowerCubeError::DeadlineMissed { module, .. } => PowerCubeError::Timeout {
                module,
                what: "a command",
                after: self.cfg.reply_timeout,
            },
            e => e,
        })
    }

    /// RESET every module (each acknowledges).
    ///
    /// # Errors
    /// [`PowerCubeError::Timeout`] naming a module that did not acknowledge.
    pub fn reset_all(&mut self) -> Result<(), PowerCubeError> {
        self.all_simple(Command::Reset)
    }

    /// HALT every module at once (broadcast, no acknowledge; reference §9).
    ///
    /// # Errors
    /// Bus errors.
    pub fn halt_all(&mut self) -> Result<(), PowerCubeError> {
        self.link.broadcast(BroadcastCommand::Halt)
    }

    /// HOME every module and wait until all are homed (HOME_OK and RAMP_END), polling
    /// the state words; a fault aborts naming the module.
    ///
    /// # Errors
    /// [`PowerCubeError::Fault`] or [`PowerCubeError::Timeout`] naming a module.
    pub fn home_all(&mut self, timeout: Duration) -> Result<(), PowerCubeError> {
        self.all_simple(Command::Home)?;
        self.wait_all(timeout, "homing", |s| {
            s.contains(CubeState::HOME_OK) && s.contains(CubeState::RAMP_END)
        })
    }

    /// Waits until every module's move has ended.
    ///
    /// # Errors
    /// [`PowerCubeError::Fault`], [`PowerCubeError::Halted`] or
    /// [`PowerCubeError::Timeout`] naming a module.
    pub fn wait_all_motion(&mut self, timeout: Duration) -> Result<(), PowerCubeError> {
        self.wait_all(timeout, "the end of the move", |s| {
            s.contains(CubeState::RAMP_END)
                && !s.intersects(CubeState::MOTION | CubeState::INPROGRESS | CubeState::FULLBUFFER)
        })
    }

    fn wait_all(
        &mut self,
        timeout: Duration,
        what: &'static str,
        done: impl Fn(CubeState) -> bool,
    ) -> Result<(), PowerCubeError> {
        let end = self.link.now() + timeout;
        loop {
            let states = self.read_states()?;
            let mut pending = None;
            for (k, s) in states.iter().enumerate() {
                let id = self.ids[k];
                if let Some(e) = state_error(id, *s, false) {
                    return Err(e);
                }
                if s.contains(CubeState::HALTED) {
                    return Err(PowerCubeError::Halted { module: id });
                }
                if pending.is_none() && !done(*s) {
                    pending = Some(id);
                }
            }
            let Some(module) = pending else { return Ok(()) };
            if self.link.now() >= end {
                return Err(PowerCubeError::Timeout {
                    module,
                    what,
                    after: timeout,
                });
            }
            let p = self.cfg.poll_interval;
            self.link.sleep(p)?;
        }
    }

    /// Every module's state word (one pipelined exchange; allocates the result).
    ///
    /// # Errors
    /// [`PowerCubeError::DeadlineMissed`] naming a module, bus errors.
    pub fn read_states(&mut self) -> Result<Vec<CubeState>, PowerCubeError> {
        self.round(
            Request::Get(ParamId::CubeState),
            self.link.now() + self.cfg.reply_timeout,
        )?;
        Ok(self
            .replies
            .iter()
            .map(|r| match r {
                Some(Reply::Param {
                    value: ParamValue::U32(s),
                    ..
                }) => CubeState(*s),
                _ => CubeState::default(),
            })
            .collect())
    }

    /// Every module's full status (four exchanges; allocates the result).
    ///
    /// # Errors
    /// As [`PowerCubeChain::read_states`].
    pub fn statuses(&mut self) -> Result<Vec<ModuleStatus>, PowerCubeError> {
        let n = self.ids.len();
        let mut out = vec![
            ModuleStatus {
                position: 0.0,
                velocity: 0.0,
                current: 0.0,
                state: CubeState::default(),
            };
            n
        ];
        for p in [ParamId::ActPos, ParamId::ActVel, ParamId::Cur] {
            self.round(Request::Get(p), self.link.now() + self.cfg.reply_timeout)?;
            for k in 0..n {
                let v = self.param_reply(k)?;
                match p {
                    ParamId::ActPos => out[k].position = v,
                    ParamId::ActVel => out[k].velocity = v,
                    _ => out[k].current = v,
                }
            }
        }
        let states = self.read_states()?;
        for (o, s) in out.iter_mut().zip(states) {
            o.state = s;
        }
        Ok(out)
    }

    fn round(&mut self, req: Request, deadline: Timestamp) -> Result<(), PowerCubeError> {
        self.reqs.iter_mut().for_each(|r| *r = Some(req));
        self.exchange_until(deadline)
    }

    fn param_reply(&self, k: usize) -> Result<f64, PowerCubeError> {
        match self.replies[k] {
            Some(Reply::Param { value, .. }) => Ok(value.as_f64()),
            _ => Err(PowerCubeError::UnexpectedReply {
                module: self.ids[k],
                detail: "not a parameter reply",
            }),
        }
    }

    /// Reads a parameter of module `id`.
    ///
    /// # Errors
    /// As [`M5Link::get`]; [`PowerCubeError::NotFound`] for an id not in the chain.
    pub fn get_param(&mut self, id: ModuleId, p: ParamId) -> Result<ParamValue, PowerCubeError> {
        self.index(id)?;
        self.link.get(id, p)
    }

    /// Writes a parameter of module `id` (limit changes are mirrored in
    /// [`PowerCubeChain::infos`]).
    ///
    /// # Errors
    /// As [`M5Link::set`]; [`PowerCubeError::NotFound`] for an id not in the chain.
    pub fn set_param(
        &mut self,
        id: ModuleId,
        p: ParamId,
        v: ParamValue,
    ) -> Result<(), PowerCubeError> {
        let k = self.index(id)?;
        self.link.set(id, p, v)?;
        let x = v.as_f64();
        let info = &mut self.infos[k];
        match p {
            ParamId::MinPos => info.limits.0 = x,
            ParamId::MaxPos => info.limits.1 = x,
            ParamId::MaxVel => info.max_velocity = x,
            ParamId::MaxAcc => info.max_acceleration = x,
            ParamId::MaxCur => info.max_current = x,
            _ => {}
        }
        Ok(())
    }

    /// Fails with the state error of module `k` if its short state says NOT_OK and its
    /// state word shows a fault (reads the state word; off the fast path).
    fn check_short(
        &mut self,
        k: usize,
        state: ShortState,
        for_motion: bool,
    ) -> Result<(), PowerCubeError> {
        if !state.contains(ShortState::NOT_OK) {
            return Ok(());
        }
        let id = self.ids[k];
        let s = match self.link.get(id, ParamId::CubeState)? {
            ParamValue::U32(s) => CubeState(s),
            _ => CubeState::ERROR,
        };
        match state_error(id, s, for_motion) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The request for joint `k`'s command, checked (limits, wire floats, maps) but not
    /// sent, and the ramp-velocity write it needs first, if any.
    fn motion_request(
        &self,
        k: usize,
        c: &JointCommand,
    ) -> Result<(Request, Option<WireF32>), PowerCubeError> {
        let info = &self.infos[k];
        let mut ramp_write = None;
        let value = match c.setpoint() {
            JointSetpoint::Position {
                position,
                max_velocity,
            } => {
                let (min, max) = info.limits;
                if position < min || position > max {
                    return Err(PowerCubeError::OutOfLimits {
                        module: info.id,
                        value: position,
                        min,
                        max,
                    });
                }
                let target = PowerCubeError::wire("position", position)?;
                match self.cfg.position_mode {
                    PositionMode::Ramp => {
                        if let Some(v) = max_velocity {
                            let v = PowerCubeError::wire("ramp velocity", v)?;
                            if self.last[k].ramp_velocity != Some(v.get()) {
                                ramp_write = Some(v);
                            }
                        }
                        MotionValue::FRamp(target)
                    }
                    PositionMode::Step(t) => MotionValue::FStep {
                        position: target,
                        time_ms: t.as_millis().clamp(1, u128::from(u16::MAX)) as u16,
                    },
                }
            }
            JointSetpoint::Velocity(v) => MotionValue::FVel(PowerCubeError::wire("velocity", v)?),
            JointSetpoint::Effort(e) => {
                if !info.torque_map.is_usable() {
                    return Err(PowerCubeError::InvalidCommand(
                        "no current-torque map for effort commands",
                    ));
                }
                MotionValue::FCur(PowerCubeError::wire(
                    "current",
                    info.torque_map.current_for(e),
                )?)
            }
        };
        Ok((Request::Motion(Motion::extended(value)), ramp_write))
    }

    /// Checks every command and fills `self.reqs` (`None` commands: `idle`), then sends
    /// the ramp-velocity writes they need: nothing is sent unless every command is valid.
    fn prepare(
        &mut self,
        commands: &JointCommands,
        idle: Option<Request>,
    ) -> Result<(), PowerCubeError> {
        let mut writes: [Option<WireF32>; 32] = [None; 32];
        for k in 0..self.ids.len() {
            self.reqs[k] = match &commands.as_slice()[k] {
                Some(c) => {
                    let (r, w) = self.motion_request(k, c)?;
                    writes[k.min(31)] = w;
                    Some(r)
                }
                None => idle,
            };
        }
        for k in 0..self.ids.len().min(32) {
            if let Some(v) = writes[k] {
                self.link
                    .set(self.ids[k], ParamId::TargetVel, ParamValue::F32(v.get()))?;
                self.last[k].ramp_velocity = Some(v.get());
            }
        }
        Ok(())
    }

    fn record(&mut self, k: usize, position: f64, at: Timestamp) {
        let l = &mut self.last[k];
        if let Some(prev) = l.at {
            let dt = at.saturating_duration_since(prev).as_secs_f64();
            if dt > 1e-4 {
                l.velocity = (position - l.position) / dt;
            }
        }
        l.position = position;
        l.at = Some(at);
    }

    fn fill(&self, states: &mut JointStates) {
        for (k, s) in states.as_mut_slice().iter_mut().enumerate() {
            let l = &self.last[k];
            *s = JointState {
                position: l.position,
                velocity: l.velocity,
                effort: self.infos[k].torque_map.effort_for(l.current),
            };
        }
    }

    fn check_len(&self, n: usize) -> Result<(), PowerCubeError> {
        if n == self.ids.len() {
            Ok(())
        } else {
            Err(PowerCubeError::WrongLength {
                expected: self.ids.len(),
                got: n,
            })
        }
    }

    /// One streaming cycle: each module gets its command with the extended acknowledge
    /// (`None` entries: a PosStateDio read instead), so one frame out and one frame back
    /// per module give every position and short state; then the broadcast START MOTION
    /// (sync motion) and, every [`WATCHDOG_PERIOD`], WATCHDOG (watchdog on). `states` gets the acknowledged
    /// positions, velocities by differencing over bus time, efforts from the last
    /// current read ([`Arm::read`]) or the commanded current.
    ///
    /// # Errors
    /// [`PowerCubeError::DeadlineMissed`] naming the first module without a reply by
    /// the cycle deadline; module faults ([`PowerCubeError::Fault`], `Halted`,
    /// `NotHomed`) naming the module; invalid commands; bus errors.
    pub fn cycle(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), PowerCubeError> {
        self.check_len(commands.len())?;
        self.check_len(states.len())?;
        let deadline = self.link.now() + self.cfg.cycle_deadline;
        self.prepare(commands, Some(Request::Get(ParamId::PosStateDio)))?;
        self.exchange_until(deadline)?;
        self.after_exchange(commands)?;
        self.stats.exchanges += 1;
        self.fill(states);
        Ok(())
    }

    /// Decodes the replies of a motion / PosStateDio exchange, checks short states, and
    /// sends the cycle's broadcasts.
    fn after_exchange(&mut self, commands: &JointCommands) -> Result<(), PowerCubeError> {
        let now = self.link.now();
        for k in 0..self.ids.len() {
            let (position, state, motion) = match self.replies[k] {
                // No request this cycle (a `None` command in `write`).
                None if self.reqs[k].is_none() => continue,
                Some(Reply::MotionExtAck {
                    position, state, ..
                }) => {
                    let p = match position {
                        AckPosition::Float(p) => f64::from(p),
                        AckPosition::Ticks(t) => f64::from(t) / self.infos[k].inc_ratio,
                    };
                    (p, state, true)
                }
                Some(Reply::Param {
                    value:
                        ParamValue::PosStateDio {
                            position, state, ..
                        },
                    ..
                }) => (f64::from(position), state, false),
                _ => {
                    return Err(PowerCubeError::UnexpectedReply {
                        module: self.ids[k],
                        detail: "not a motion ack or PosStateDio reply",
                    });
                }
            };
            self.record(k, position, now);
            if let Some(Some(c)) = commands.as_slice().get(k)
                && let JointSetpoint::Effort(e) = c.setpoint()
            {
                self.last[k].current = self.infos[k].torque_map.current_for(e);
            }
            self.check_short(k, state, motion)?;
        }
        if self.cfg.sync_motion && commands.as_slice().iter().any(Option::is_some) {
            self.link.broadcast(BroadcastCommand::StartMotion)?;
        }
        self.keep_watchdog()
    }
}

impl<B> ErrorType for PowerCubeChain<B> {
    type Error = PowerCubeError;
}

impl<B> Arm for PowerCubeChain<B>
where
    B: CanBus + Clock,
    B::Error: Send + Sync + 'static,
{
    fn dof(&self) -> usize {
        self.ids.len()
    }

    /// One read of every module within the cycle deadline ([`ReadMode`]); a fault in any
    /// module is an error naming it.
    fn read(&mut self, states: &mut JointStates) -> Result<(), PowerCubeError> {
        self.check_len(states.len())?;
        let deadline = self.link.now() + self.cfg.cycle_deadline;
        let n = self.ids.len();
        match self.cfg.read_mode {
            ReadMode::Fast => {
                self.round(Request::Get(ParamId::PosStateDio), deadline)?;
                let now = self.link.now();
                let mut short = [ShortState::default(); 32];
                for k in 0..n {
                    if let Some(Reply::Param {
                        value:
                            ParamValue::PosStateDio {
                                position, state, ..
                            },
                        ..
                    }) = self.replies[k]
                    {
                        self.record(k, f64::from(position), now);
                        short[k.min(31)] = state;
                    }
                }
                self.round(Request::Get(ParamId::Cur), deadline)?;
                for k in 0..n {
                    self.last[k].current = self.param_reply(k)?;
                }
                for k in 0..n {
                    self.check_short(k, short[k.min(31)], false)?;
                }
            }
            ReadMode::Full => {
                for p in [
                    ParamId::ActPos,
                    ParamId::ActVel,
                    ParamId::Cur,
                    ParamId::CubeState,
                ] {
                    self.round(Request::Get(p), deadline)?;
                    for k in 0..n {
                        let v = self.param_reply(k)?;
                        let l = &mut self.last[k];
                        match p {
                            ParamId::ActPos => l.position = v,
                            ParamId::ActVel => l.velocity = v,
                            ParamId::Cur => l.current = v,
                            _ => {
                                if let Some(e) =
                                    state_error(self.ids[k], CubeState(v as u32), false)
                                {
                                    return Err(e);
                                }
                            }
                        }
                    }
                }
                let now = self.link.now();
                self.last.iter_mut().for_each(|l| l.at = Some(now));
            }
        }
        self.stats.exchanges += 1;
        self.fill(states);
        Ok(())
    }

    /// One write of every command (extended acknowledges, within the cycle deadline),
    /// then START MOTION (sync) and WATCHDOG (watchdog on). `None` entries send nothing.
    fn write(&mut self, commands: &JointCommands) -> Result<(), PowerCubeError> {
        self.check_len(commands.len())?;
        let deadline = self.link.now() + self.cfg.cycle_deadline;
        self.prepare(commands, None)?;
        self.exchange_until(deadline)?;
        self.after_exchange(commands)?;
        self.stats.exchanges += 1;
        Ok(())
    }

    /// One pipelined round, exactly [`PowerCubeChain::cycle`]: each module gets its
    /// command with the extended acknowledge (`None` entries: a PosStateDio read), so one
    /// frame goes out and one comes back per module — 2N frames, plus START MOTION (sync
    /// motion) and WATCHDOG when due — where [`Arm::write`] then [`Arm::read`] take three
    /// rounds (6N frames in [`ReadMode::Fast`]). `states` gets the positions the modules
    /// acknowledged when the commands arrived, velocities by differencing them over bus
    /// time, and efforts from the commanded current (effort commands) or the last current
    /// read: no current is read on this path.
    ///
    /// # Errors
    /// As [`PowerCubeChain::cycle`].
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), PowerCubeError> {
        self.cycle(commands, states)
    }
}
