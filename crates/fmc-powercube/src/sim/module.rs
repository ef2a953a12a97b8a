//! One simulated PowerCube module: the M5 protocol as a module speaks it (reference §12)
//! over a motor + harmonic-drive plant with internal position, velocity and current loops.
//!
//! **Plant** (output side, SI): inertia `J = J_load + n² J_rotor`; output torque
//! `τ = n K_t · dz(i)` where `dz` is the thesis's current–torque dead band (section
//! 3.1.1.1: no torque below 0.8 A for the PR 110, 0.55 A for the PR 090); harmonic-drive
//! friction from fmc-dynamics ([`Friction::with_stiction`], so the joint sticks below the
//! breakaway torque); reflected motor damping; an optional external load torque. The
//! current is limited by MaxCur and by the supply voltage at speed
//! ([`DcMotor::current`]); the current loop is a first-order lag. Integration by
//! fmc-dynamics' [`SemiImplicitEuler`] at [`SIM_STEP`].
//!
//! **Control**: a trajectory generator (trapezoidal ramps with the ramp velocity and
//! acceleration of `0x4F`/`0x50`, else MaxVel/MaxAcc; linear steps in the commanded time
//! with a one-deep buffer; velocity with MaxAcc; homing) feeds a position loop (P, with
//! velocity feed-forward), a velocity loop (PI with dead-band feed-forward and
//! anti-windup) and the current loop. Current mode bypasses the outer loops.
//!
//! **Protocol behaviour** (choices where the reference is open are marked in
//! `docs/devices/powercube.md`): motion is refused until HOME_OK and while ERROR or
//! HALTED (still acknowledged; NOT_OK shows it); HALT engages the brake; RESET clears
//! ERROR, HALTED, following-error, limit, current-limit, comm and injected power faults;
//! soft limits: ramp and step targets are clamped into [MinPos, MaxPos], velocity mode
//! stops at a limit (BEYOND_SOFT), and a joint more than [`SOFT_LIMIT_MARGIN`] past a
//! limit is stopped (BEYOND_SOFT) if it moves further out — after RESET it may hold
//! there and move back toward the range, while velocity or current pointing further out
//! is refused (BEYOND_SOFT again); with SYNC_MOTION the last motion command is latched
//! until broadcast START MOTION; with WATCHDOG_ENABLE (config bit `0x01000000`) only the
//! broadcast WATCHDOG (`0x07`) refreshes the comm watchdog, and `watchdog_timeout_ms`
//! without one sets ERROR | HALTED | COMM_ERROR and stops the joint (brake on) at that
//! time, checked every integration step; DISABLE_ACK suppresses acknowledges of PUT
//! frames.

use std::f64::consts::TAU;

use fmc_devices::{CanFrame, Timestamp};
use fmc_dynamics::{DcMotor, DynamicsError, Friction, MechanicalSystem, SemiImplicitEuler};

use super::spec::{ModuleKind, ModuleSpec, SpecError};
use crate::codec::{
    AckPosition, BaudCode, BroadcastCommand, Command, ConfigWord, CubeState, HostMessage, ModuleId,
    ModuleMessage, Motion, MotionValue, ParamId, ParamValue, Reply, Request, Tail,
};

/// Integration step of the plant and loops, s.
pub const SIM_STEP: f64 = 0.25e-3;

/// Velocity window of the stick-slip friction, rad/s.
const STICTION_WINDOW: f64 = 1e-3;

/// Raw current digits for MaxCur (RW: "raw current range ±500").
pub const RAW_CURRENT_FULL_SCALE: f64 = 500.0;

/// How far past a soft limit a joint may be before the module stops it (BEYOND_SOFT), rad.
pub const SOFT_LIMIT_MARGIN: f64 = 0.02;

/// Speed away from the range above which a joint past a soft limit counts as moving
/// further out, rad/s.
const OUTWARD_SPEED: f64 = 1e-3;

/// A fault or disturbance to inject into a simulated module.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Injection {
    /// Motor winding over-temperature: ERROR | POWERFAULT | POW_WDG_TEMP, brake on,
    /// temperature (`0x72`) reads 95 °C until RESET.
    OverTemperature,
    /// Following error (as an encoder slip would give): ERROR | TOW_ERROR, brake on.
    FollowingError,
    /// Supply voltage drop: ERROR | POWERFAULT | POW_VOLT_ERR, motor supply (`0x71`)
    /// reads 15 V until RESET.
    PowerFault,
    /// The comm watchdog expires now: ERROR | HALTED | COMM_ERROR.
    WatchdogTimeout,
    /// Handle the next `n` requests but send no reply.
    LoseReplies(u32),
    /// The joint is mechanically blocked (`true`) or free again (`false`); a move then
    /// builds a following error.
    Jam(bool),
    /// A constant external torque on the output, N·m (opposing positive motion if
    /// positive).
    LoadTorque(f64),
    /// A pendulum-like gravity load on the output, added to any [`Injection::LoadTorque`]:
    /// `moment · sin(θ − vertical_at)` N·m, opposing positive motion for
    /// `θ > vertical_at`, with `θ` the reported position (rad, after homing) and
    /// `vertical_at` the reported position at which the load hangs straight down. A bar
    /// of length `L` and mass `m_b` with a weight `m_w` at its end has
    /// `moment = (m_b L / 2 + m_w L) g` (the rig of thesis section 3.1.1.1). The load's
    /// own inertia is not added to the plant (the procedure it serves is quasi-static).
    /// `moment = 0` removes it; non-finite values are ignored.
    GravityLoad {
        /// `m g l` of the load, N·m (≥ 0).
        moment: f64,
        /// Reported position at which the load hangs straight down, rad.
        vertical_at: f64,
    },
    /// Gaussian noise on every reported actual position (`ActPos` / `ActPosPrev`), as a
    /// reading of the angle by eye would have (thesis section 3.1.1.1); the servo and
    /// the soft limits keep to the true position. Seeded: the same seed, the same
    /// noise. `sigma_rad = 0` (or a non-finite or negative value) removes it.
    AngleNoise {
        /// Standard deviation, rad.
        sigma_rad: f64,
        /// Seed of the noise generator.
        seed: u64,
    },
}

/// Seeded standard normal draws (the workspace's SplitMix64, Box–Muller) for
/// [`Injection::AngleNoise`].
#[derive(Debug, Clone, Copy)]
struct AngleNoise {
    sigma_rad: f64,
    rng: fmc_signal::SplitMix64,
}

impl AngleNoise {
    /// A uniform draw in (0, 1] (the top 53 bits of the generator's next word, plus one,
    /// over 2⁵³).
    fn uniform(&mut self) -> f64 {
        ((self.rng.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// One draw of the noise, rad.
    fn draw(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        self.sigma_rad * (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Servo off (brake on if fitted): power-on, error, halted.
    Idle,
    /// Servo holds the reference.
    Hold,
    Ramp {
        target: f64,
    },
    Step {
        target: f64,
        velocity: f64,
    },
    Velocity {
        target: f64,
    },
    Current {
        amps: f64,
    },
    Homing {
        direction: f64,
        found: bool,
    },
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum RampPhase {
    #[default]
    None,
    Acc,
    Steady,
    Dec,
    End,
}

struct Plant {
    inertia: f64,
    applied: f64,
    damping: f64,
    friction: Friction,
}

impl MechanicalSystem for Plant {
    fn dof(&self) -> usize {
        1
    }
    fn acceleration(
        &mut self,
        _t: f64,
        _q: &[f64],
        qd: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), DynamicsError> {
        let f = self
            .friction
            .with_stiction(qd[0], self.applied, STICTION_WINDOW);
        qdd[0] = (self.applied - f - self.damping * qd[0]) / self.inertia;
        Ok(())
    }
}

/// Live parameters (reference §6).
#[derive(Debug, Clone)]
struct Params {
    min_pos: f64,
    max_pos: f64,
    max_vel: f64,
    max_acc: f64,
    max_cur: f64,
    max_delta_pos: f64,
    ramp_vel: Option<f64>,
    ramp_acc: Option<f64>,
    home_offset: f64,
    home_vel: f64,
    dio: u32,
    gains: [i16; 3],
    can_baud: u8,
    rs_baud: u8,
    sync_time: i16,
    burn_count: u8,
    load: [i32; 2],
    load_dt: u16,
    volt_limits: [f32; 4],
    motor_currents: [f32; 2],
    times: [i32; 6],
    pwm: [i32; 2],
    current_limit: f32,
}

/// A simulated PowerCube module (module documentation).
///
/// ```
/// use fmc_devices::Timestamp;
/// use fmc_powercube::codec::{HostMessage, ModuleId, ModuleMessage, ParamId, ParamValue, Reply, Request};
/// use fmc_powercube::sim::{ModuleSpec, SimModule};
///
/// let id = ModuleId::new(1)?;
/// let mut m = SimModule::new(id, ModuleSpec::pr110()?)?;
/// let get = HostMessage::To(id, Request::Get(ParamId::DefVersion)).encode()?;
/// let reply = m.handle(Timestamp::ZERO, &get).expect("a reply");
/// assert_eq!(reply.data(), &[0x0a, 0x1d, 0x38, 0x46]); // version 0x4638
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct SimModule {
    id: ModuleId,
    spec: ModuleSpec,
    motor: DcMotor,
    friction: Friction,
    integrator: SemiImplicitEuler,
    inertia: f64,
    kv: f64,
    ki: f64,
    theta: f64,
    omega: f64,
    current: f64,
    zero: f64,
    p_ref: f64,
    v_ref: f64,
    integ: f64,
    mode: Mode,
    phase: RampPhase,
    step_queue: Option<(f64, f64)>,
    latched: CubeState,
    home_ok: bool,
    cur_limit: bool,
    config: ConfigWord,
    params: Params,
    pending_sync: Option<Motion>,
    t: f64,
    last_watchdog: f64,
    watchdog_expired: Option<f64>,
    jammed: bool,
    load_torque: f64,
    /// `(moment, vertical_at)` of [`Injection::GravityLoad`].
    gravity_load: (f64, f64),
    angle_noise: Option<AngleNoise>,
    lose_replies: u32,
    temperature: f64,
    supply: f64,
    saved_pos: f64,
    handled: u64,
}

impl core::fmt::Debug for SimModule {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SimModule")
            .field("id", &self.id)
            .field("type", &self.spec.name)
            .field("position", &self.position())
            .field("state", &self.state())
            .finish_non_exhaustive()
    }
}

fn approach(x: f64, target: f64, step: f64) -> f64 {
    if (target - x).abs() <= step {
        target
    } else {
        x + step * (target - x).signum()
    }
}

impl SimModule {
    /// A module at address `id` of type `spec`, powered on: not homed, brake on, at
    /// reported position 0.
    ///
    /// # Errors
    /// [`SpecError`] if the spec does not validate.
    pub fn new(id: ModuleId, spec: ModuleSpec) -> Result<SimModule, SpecError> {
        let friction = spec.output_friction().map_err(|_| SpecError::Invalid {
            path: spec.name.clone(),
            field: "friction",
            reason: "has an invalid parameter",
        })?;
        let motor = spec.dc_motor();
        let inertia = spec.output_inertia();
        let kt = spec.torque_per_amp();
        let wv = spec.control.velocity_bandwidth;
        let kv = wv * inertia / kt;
        let mut config = ConfigWord::HOME_SWITCH_ENABLED;
        if spec.brake {
            config = config | ConfigWord::BRAKE_PRESENT | ConfigWord::BRAKE_AT_POWER_ON;
        }
        if spec.kind == ModuleKind::Linear {
            config = config | ConfigWord::LINEAR;
        }
        let params = Params {
            min_pos: spec.limits.min_position,
            max_pos: spec.limits.max_position,
            max_vel: spec.limits.max_velocity,
            max_acc: spec.limits.max_acceleration,
            max_cur: spec.limits.max_current,
            max_delta_pos: spec.limits.max_following_error,
            ramp_vel: None,
            ramp_acc: None,
            home_offset: spec.homing.offset,
            home_vel: spec.homing.velocity,
            dio: 0,
            gains: [100, 50, 20],
            can_baud: BaudCode::M1.code(),
            rs_baud: 7,
            sync_time: 0,
            burn_count: 0,
            load: [0, 0],
            load_dt: 0,
            volt_limits: [18.0, 30.0, 18.0, 30.0],
            motor_currents: [
                spec.limits.max_current as f32 / 2.0,
                spec.limits.max_current as f32,
            ],
            times: [0; 6],
            pwm: [0, 0],
            current_limit: spec.limits.max_current as f32,
        };
        Ok(SimModule {
            id,
            motor,
            friction,
            integrator: SemiImplicitEuler::new(1),
            inertia,
            kv,
            ki: kv * wv / 5.0,
            theta: 0.0,
            omega: 0.0,
            current: 0.0,
            zero: 0.0,
            p_ref: 0.0,
            v_ref: 0.0,
            integ: 0.0,
            mode: Mode::Idle,
            phase: RampPhase::None,
            step_queue: None,
            latched: CubeState::default(),
            home_ok: false,
            cur_limit: false,
            config,
            params,
            pending_sync: None,
            t: 0.0,
            last_watchdog: 0.0,
            watchdog_expired: None,
            jammed: false,
            load_torque: 0.0,
            gravity_load: (0.0, 0.0),
            angle_noise: None,
            lose_replies: 0,
            temperature: 35.0,
            supply: spec.motor.supply_voltage,
            saved_pos: 0.0,
            handled: 0,
            spec,
        })
    }

    /// The module's address.
    pub fn id(&self) -> ModuleId {
        self.id
    }

    /// The serial number this module answers on `0x1A`: the module file's number plus
    /// its address minus one, so that two modules of one type (the thesis arm's two PR 110)
    /// have serial numbers of their own, as real modules do.
    pub fn serial_number(&self) -> u32 {
        self.spec
            .serial_number
            .wrapping_add(u32::from(self.id.get()) - 1)
    }

    /// The module's type.
    pub fn spec(&self) -> &ModuleSpec {
        &self.spec
    }

    /// Reported position (rad): the true angle relative to the homed zero.
    pub fn position(&self) -> f64 {
        self.theta - self.zero
    }

    /// The true joint angle relative to the power-on angle, rad.
    pub fn true_angle(&self) -> f64 {
        self.theta
    }

    /// Output velocity, rad/s.
    pub fn velocity(&self) -> f64 {
        self.omega
    }

    /// Motor current, A.
    pub fn current(&self) -> f64 {
        self.current
    }

    /// Output torque the motor produces now, N·m (after the dead band).
    pub fn motor_torque(&self) -> f64 {
        self.spec.torque_per_amp() * self.dead_zone(self.current)
    }

    /// Requests handled so far.
    pub fn handled(&self) -> u64 {
        self.handled
    }

    /// The module's time (last advance), s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The CubeState word now.
    pub fn state(&self) -> CubeState {
        let mut s = self.latched;
        s.set(CubeState::HOME_OK, self.home_ok);
        s.set(CubeState::CURLIMIT, self.cur_limit);
        let braked = self.brake_engaged();
        s.set(CubeState::BRAKEACTIVE, braked);
        let moving = self.omega.abs() > 1e-3 || self.v_ref != 0.0;
        s.set(CubeState::MOTION, moving && !braked);
        s.set(CubeState::RAMP_ACC, self.phase == RampPhase::Acc);
        s.set(CubeState::RAMP_STEADY, self.phase == RampPhase::Steady);
        s.set(CubeState::RAMP_DEC, self.phase == RampPhase::Dec);
        let ended = !matches!(
            self.mode,
            Mode::Ramp { .. } | Mode::Homing { .. } | Mode::Step { .. }
        ) && !moving;
        s.set(CubeState::RAMP_END, ended);
        s.set(
            CubeState::INPROGRESS,
            matches!(self.mode, Mode::Step { .. }),
        );
        s.set(CubeState::FULLBUFFER, self.step_queue.is_some());
        s.set(
            CubeState::SWR,
            (self.theta - self.spec.homing.switch_position).abs() < 0.01,
        );
        s
    }

    fn brake_engaged(&self) -> bool {
        self.spec.brake && self.mode == Mode::Idle
    }

    fn dead_zone(&self, i: f64) -> f64 {
        let db = self.spec.dead_band;
        i.signum() * (i.abs() - db).max(0.0)
    }

    fn inc_ratio(&self) -> f64 {
        f64::from(self.spec.increments_per_turn) / TAU
    }

    fn ticks(&self, x: f64) -> i32 {
        (x * self.inc_ratio())
            .round()
            .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }

    /// Applies an injected fault or disturbance now.
    pub fn inject(&mut self, what: Injection) {
        tracing::debug!(module = self.id.get(), ?what, "fault injected");
        match what {
            Injection::OverTemperature => {
                self.temperature = 95.0;
                self.fault(CubeState::POWERFAULT | CubeState::POW_WDG_TEMP);
            }
            Injection::FollowingError => self.fault(CubeState::TOW_ERROR),
            Injection::PowerFault => {
                self.supply = 15.0;
                self.fault(CubeState::POWERFAULT | CubeState::POW_VOLT_ERR);
            }
            Injection::WatchdogTimeout => self.comm_timeout(),
            Injection::LoseReplies(n) => self.lose_replies = n,
            Injection::Jam(on) => self.jammed = on,
            Injection::LoadTorque(t) => {
                if t.is_finite() {
                    self.load_torque = t;
                }
            }
            Injection::GravityLoad {
                moment,
                vertical_at,
            } => {
                if moment.is_finite() && moment >= 0.0 && vertical_at.is_finite() {
                    self.gravity_load = (moment, vertical_at);
                }
            }
            Injection::AngleNoise { sigma_rad, seed } => {
                self.angle_noise =
                    (sigma_rad.is_finite() && sigma_rad > 0.0).then_some(AngleNoise {
                        sigma_rad,
                        rng: fmc_signal::SplitMix64::new(seed),
                    });
            }
        }
    }

    fn stop_servo(&mut self) {
        self.mode = Mode::Idle;
        self.phase = RampPhase::None;
        self.step_queue = None;
        self.pending_sync = None;
        self.v_ref = 0.0;
        self.integ = 0.0;
        if self.spec.brake {
            self.omega = 0.0;
        }
    }

    fn fault(&mut self, bits: CubeState) {
        self.latched = self.latched | CubeState::ERROR | bits;
        self.stop_servo();
    }

    fn comm_timeout(&mut self) {
        self.latched = self.latched | CubeState::ERROR | CubeState::HALTED | CubeState::COMM_ERROR;
        self.watchdog_expired = Some(self.t);
        self.stop_servo();
    }

    fn reset(&mut self) {
        self.latched = CubeState::default();
        self.watchdog_expired = None;
        self.cur_limit = false;
        self.temperature = 35.0;
        self.supply = self.spec.motor.supply_voltage;
        self.last_watchdog = self.t;
        // Servo on at the current position if homed; else stay passive.
        self.stop_servo();
        if self.home_ok {
            self.hold_here();
        }
    }

    fn hold_here(&mut self) {
        self.mode = Mode::Hold;
        self.p_ref = self.theta;
        self.v_ref = 0.0;
        self.integ = 0.0;
        self.phase = RampPhase::None;
    }

    fn can_move(&self) -> bool {
        self.home_ok
            && !self
                .latched
                .intersects(CubeState::ERROR | CubeState::HALTED)
    }

    fn start_home(&mut self) {
        if self
            .latched
            .intersects(CubeState::ERROR | CubeState::HALTED)
        {
            return;
        }
        let to_switch = self.spec.homing.switch_position - self.theta;
        let direction = if to_switch.abs() < 1e-9 {
            self.params.home_vel.signum()
        } else {
            to_switch.signum()
        };
        self.home_ok = false;
        if self.mode == Mode::Idle {
            self.p_ref = self.theta;
            self.v_ref = 0.0;
        }
        self.step_queue = None;
        self.mode = Mode::Homing {
            direction,
            found: false,
        };
    }

    fn clamp_target(&self, reported: f64) -> f64 {
        reported.clamp(self.params.min_pos, self.params.max_pos) + self.zero
    }

    /// `+1` if the joint is past MaxPos by more than [`SOFT_LIMIT_MARGIN`], `-1` past
    /// MinPos, `0` otherwise (only meaningful when homed).
    fn beyond_soft(&self) -> f64 {
        let p = self.position();
        if p > self.params.max_pos + SOFT_LIMIT_MARGIN {
            1.0
        } else if p < self.params.min_pos - SOFT_LIMIT_MARGIN {
            -1.0
        } else {
            0.0
        }
    }

    /// A velocity or current command that points further out of the range while the
    /// joint is past a soft limit is refused as the module refuses it: BEYOND_SOFT and
    /// ERROR again, stopped.
    fn refuse_outward(&mut self, direction: f64) -> bool {
        if self.home_ok && direction * self.beyond_soft() > 0.0 {
            tracing::debug!(module = self.id.get(), "motion further out refused");
            self.fault(CubeState::BEYOND_SOFT);
            true
        } else {
            false
        }
    }

    fn start_motion(&mut self, m: Motion) {
        if !self.can_move() {
            tracing::debug!(
                module = self.id.get(),
                "motion refused (not homed, error or halted)"
            );
            return;
        }
        let r = self.inc_ratio();
        match m.value {
            MotionValue::FRamp(p) => self.start_ramp(f64::from(p)),
            MotionValue::IRamp(p) => self.start_ramp(f64::from(p) / r),
            MotionValue::FStep { position, time_ms } => {
                self.start_step(f64::from(position), f64::from(time_ms) / 1000.0);
            }
            MotionValue::IStep { position, time_ms } => {
                self.start_step(f64::from(position) / r, f64::from(time_ms) / 1000.0);
            }
            MotionValue::FVel(v) => self.start_velocity(f64::from(v)),
            MotionValue::IVel(v) => self.start_velocity(f64::from(v) / r),
            MotionValue::FCur(i) => self.start_current(f64::from(i)),
            MotionValue::ICur(raw) => self.start_current(
                f64::from(raw.digits()) * self.params.max_cur / RAW_CURRENT_FULL_SCALE,
            ),
        }
    }

    fn leave_idle(&mut self) {
        if matches!(self.mode, Mode::Idle | Mode::Current { .. }) {
            self.p_ref = self.theta;
            self.v_ref = 0.0;
            self.integ = 0.0;
        }
    }

    fn start_ramp(&mut self, reported: f64) {
        if !reported.is_finite() {
            return;
        }
        self.leave_idle();
        self.step_queue = None;
        self.mode = Mode::Ramp {
            target: self.clamp_target(reported),
        };
    }

    fn start_step(&mut self, reported: f64, time: f64) {
        if !reported.is_finite() {
            return;
        }
        let target = self.clamp_target(reported);
        if let Mode::Step { .. } = self.mode {
            // One-deep buffer; a newer step replaces a queued one.
            self.step_queue = Some((target, time));
            return;
        }
        self.leave_idle();
        self.begin_step(target, time);
    }

    fn begin_step(&mut self, target: f64, time: f64) {
        let d = target - self.p_ref;
        let v = if time > 0.0 {
            d / time
        } else {
            d.signum() * self.params.max_vel
        };
        self.mode = Mode::Step {
            target,
            velocity: v.clamp(-self.params.max_vel, self.params.max_vel),
        };
    }

    fn start_velocity(&mut self, v: f64) {
        if !v.is_finite() || self.refuse_outward(v) {
            return;
        }
        self.leave_idle();
        self.step_queue = None;
        self.phase = RampPhase::None;
        self.mode = Mode::Velocity {
            target: v.clamp(-self.params.max_vel, self.params.max_vel),
        };
    }

    fn start_current(&mut self, i: f64) {
        if !i.is_finite() || self.refuse_outward(i) {
            return;
        }
        self.step_queue = None;
        self.phase = RampPhase::None;
        self.v_ref = 0.0;
        self.mode = Mode::Current {
            amps: i.clamp(-self.params.max_cur, self.params.max_cur),
        };
    }

    /// Advances the plant and loops to bus time `now` (nothing happens if `now` is not
    /// later than the module's time).
    pub fn advance_to(&mut self, now: Timestamp) {
        let target = now.as_secs_f64();
        while self.t + SIM_STEP <= target + 1e-12 {
            // The watchdog is checked every step, so an expiry stops the joint at its
            // time, however late the next frame or tick comes.
            self.check_watchdog();
            if self.mode == Mode::Idle && (self.spec.brake || self.omega == 0.0) {
                // Nothing moves with the brake on; jump ahead.
                self.current = 0.0;
                self.omega = 0.0;
                self.t = target;
                break;
            }
            self.step();
            self.t += SIM_STEP;
        }
        if self.t < target && self.mode == Mode::Idle {
            self.t = target;
        }
        self.check_watchdog();
    }

    fn watchdog_armed(&self) -> bool {
        self.config.contains(ConfigWord::WATCHDOG_ENABLE)
            && !self.latched.contains(CubeState::COMM_ERROR)
    }

    fn watchdog_timeout(&self) -> f64 {
        f64::from(self.spec.watchdog_timeout_ms) / 1000.0
    }

    fn check_watchdog(&mut self) {
        if self.watchdog_armed() && self.t - self.last_watchdog > self.watchdog_timeout() {
            tracing::debug!(module = self.id.get(), "comm watchdog expired");
            self.comm_timeout();
        }
    }

    /// The module time at which the comm watchdog expired (and the joint was stopped),
    /// until the next RESET.
    pub fn watchdog_expired_at(&self) -> Option<Timestamp> {
        self.watchdog_expired.and_then(Timestamp::from_secs_f64)
    }

    /// When the comm watchdog expires unless refreshed first (`None` while it is off or
    /// has already expired). A runner wakes the module then ([`crate::sim::SimRunner`]),
    /// so the joint stops at the time-out even on a quiet bus.
    pub fn watchdog_deadline(&self) -> Option<Timestamp> {
        if !self.watchdog_armed() {
            return None;
        }
        Timestamp::from_secs_f64(self.last_watchdog + self.watchdog_timeout())
    }

    fn trajectory(&mut self, dt: f64) {
        let amax_cfg = self.params.max_acc;
        match self.mode {
            Mode::Ramp { target } => {
                let vmax = self
                    .params
                    .ramp_vel
                    .unwrap_or(self.params.max_vel)
                    .min(self.params.max_vel);
                let amax = self.params.ramp_acc.unwrap_or(amax_cfg).min(amax_cfg);
                let d = target - self.p_ref;
                let v_des = d.signum() * vmax.min((2.0 * amax * d.abs()).sqrt());
                let before = self.v_ref.abs();
                self.v_ref = approach(self.v_ref, v_des, amax * dt);
                let next = self.p_ref + self.v_ref * dt;
                if (target - next) * d <= 0.0 || (d.abs() < 1e-7 && self.v_ref.abs() <= amax * dt) {
                    self.p_ref = target;
                    self.v_ref = 0.0;
                    self.mode = Mode::Hold;
                    self.phase = RampPhase::End;
                } else {
                    self.p_ref = next;
                    self.phase = if self.v_ref.abs() > before + 1e-12 {
                        RampPhase::Acc
                    } else if (self.v_ref.abs() - vmax).abs() < 1e-9 {
                        RampPhase::Steady
                    } else {
                        RampPhase::Dec
                    };
                }
            }
            Mode::Step { target, velocity } => {
                self.v_ref = velocity;
                let next = self.p_ref + velocity * dt;
                if (target - next) * velocity <= 0.0 || velocity == 0.0 {
                    self.p_ref = target;
                    self.v_ref = 0.0;
                    match self.step_queue.take() {
                        Some((t, time)) => self.begin_step(t, time),
                        None => self.mode = Mode::Hold,
                    }
                } else {
                    self.p_ref = next;
                }
            }
            Mode::Velocity { target } => {
                // Decelerate so as to stop at a soft limit.
                let (lo, hi) = (
                    self.params.min_pos + self.zero,
                    self.params.max_pos + self.zero,
                );
                let room = if target > 0.0 {
                    hi - self.p_ref
                } else {
                    self.p_ref - lo
                };
                let cap = (2.0 * amax_cfg * room.max(0.0)).sqrt();
                let want = target.clamp(-cap, cap);
                self.v_ref = approach(self.v_ref, want, amax_cfg * dt);
                self.p_ref += self.v_ref * dt;
                if room <= 1e-6 && target != 0.0 {
                    self.p_ref = self.p_ref.clamp(lo, hi);
                    self.fault(CubeState::BEYOND_SOFT);
                }
            }
            Mode::Homing { direction, found } => {
                let speed = self.params.home_vel.abs();
                let acc = self.spec.homing.acceleration;
                if !found {
                    self.v_ref = approach(self.v_ref, direction * speed, acc * dt);
                    self.p_ref += self.v_ref * dt;
                    let sw = self.spec.homing.switch_position;
                    if (self.theta - sw) * direction >= 0.0 {
                        self.zero = sw + self.params.home_offset;
                        self.mode = Mode::Homing {
                            direction,
                            found: true,
                        };
                    }
                } else {
                    self.v_ref = approach(self.v_ref, 0.0, acc * dt);
                    self.p_ref += self.v_ref * dt;
                    if self.v_ref == 0.0 {
                        self.home_ok = true;
                        self.mode = Mode::Hold;
                        if self.config.contains(ConfigWord::ZERO_MOVE_AFTER_HOME) {
                            self.start_ramp(0.0);
                        }
                    }
                }
            }
            Mode::Hold | Mode::Idle | Mode::Current { .. } => {}
        }
    }

    fn step(&mut self) {
        let dt = SIM_STEP;
        self.trajectory(dt);
        let kt = self.spec.torque_per_amp();
        let db = self.spec.dead_band;
        let (i_cmd, servo) = match self.mode {
            Mode::Idle => (0.0, false),
            Mode::Current { amps } => (amps, false),
            _ => {
                let v_cmd =
                    self.v_ref + self.spec.control.position_gain * (self.p_ref - self.theta);
                let e = v_cmd - self.omega;
                let ff = if v_cmd.abs() > 1e-4 {
                    db * v_cmd.signum()
                } else {
                    0.0
                };
                let raw = self.kv * e + self.ki * self.integ + ff;
                if raw.abs() < self.params.max_cur {
                    self.integ += e * dt;
                }
                (raw, true)
            }
        };
        // Current limits: MaxCur, and what the supply can drive at this speed.
        let w_motor = self.omega * self.spec.gear_ratio;
        let i_hi = self
            .motor
            .current(self.supply, w_motor)
            .min(self.params.max_cur);
        let i_lo = self
            .motor
            .current(-self.supply, w_motor)
            .max(-self.params.max_cur);
        let i_set = i_cmd.clamp(i_lo.min(i_hi), i_hi.max(i_lo));
        if (i_set - i_cmd).abs() > 1e-9 && (i_cmd.abs() >= self.params.max_cur) {
            self.cur_limit = true;
        }
        let alpha = 1.0 - (-self.spec.control.current_bandwidth * dt).exp();
        self.current += (i_set - self.current) * alpha;
        // Plant.
        if self.brake_engaged() || self.jammed {
            self.omega = 0.0;
        } else {
            let (moment, vertical_at) = self.gravity_load;
            let gravity = moment * (self.theta - self.zero - vertical_at).sin();
            let applied = kt * self.dead_zone(self.current) - self.load_torque - gravity;
            if self.omega.abs() < STICTION_WINDOW && applied.abs() <= self.friction.breakaway() {
                self.omega = 0.0;
            } else {
                let mut plant = Plant {
                    inertia: self.inertia,
                    applied,
                    // Mechanical damping only: the current loop cancels the back-EMF.
                    damping: self.spec.gear_ratio.powi(2) * self.motor.damping,
                    friction: self.friction,
                };
                let mut q = [self.theta];
                let mut qd = [self.omega];
                if self
                    .integrator
                    .step(&mut plant, self.t, &mut q, &mut qd, dt)
                    .is_ok()
                {
                    self.theta = q[0];
                    self.omega = qd[0];
                }
            }
        }
        // Supervision.
        if servo && (self.p_ref - self.theta).abs() > self.params.max_delta_pos {
            tracing::debug!(module = self.id.get(), "following error");
            self.fault(CubeState::TOW_ERROR);
        } else if self.home_ok && !matches!(self.mode, Mode::Homing { .. } | Mode::Idle) {
            // Past a soft limit by more than the margin: only moving further out stops
            // the joint; holding there and moving back are allowed (recovery).
            let out = self.beyond_soft();
            if out != 0.0 && self.omega * out > OUTWARD_SPEED {
                tracing::debug!(module = self.id.get(), "beyond a soft limit, moving out");
                self.fault(CubeState::BEYOND_SOFT);
            }
        }
    }

    fn short_state(&self) -> crate::codec::ShortState {
        self.state().short()
    }

    fn get(&self, p: ParamId) -> Option<ParamValue> {
        use ParamValue as V;
        let f = |x: f64| V::F32(x as f32);
        let s = &self.spec;
        let pr = &self.params;
        Some(match p {
            ParamId::DefHomeOffset => f(s.homing.offset),
            ParamId::DefGearRatio => f(s.gear_ratio),
            ParamId::DefLinRatio => f(1.0),
            ParamId::DefMinPos => f(s.limits.min_position),
            ParamId::DefMaxPos => f(s.limits.max_position),
            ParamId::DefMaxDeltaPos => f(s.limits.max_following_error),
            ParamId::DefMaxDeltaVel => f(s.limits.max_velocity),
            ParamId::DefTorqueRatio => f(s.torque_per_amp()),
            ParamId::DefCurRatio => f(1.0),
            ParamId::DefMinVel => f(0.0),
            ParamId::DefMaxVel => f(s.limits.max_velocity),
            ParamId::DefMinAcc => f(0.0),
            ParamId::DefMaxAcc => f(s.limits.max_acceleration),
            ParamId::DefMinCur => f(-s.limits.max_current),
            ParamId::DefMaxCur => f(s.limits.max_current),
            ParamId::DefHomeVel => f(s.homing.velocity),
            ParamId::DefHomeAcc => f(s.homing.acceleration),
            ParamId::DefDioData => V::U32(0),
            ParamId::DefSerialNo => V::U32(self.serial_number()),
            ParamId::DefConfig => V::U32(self.default_config().0),
            ParamId::DefIncPerTurn => V::U32(s.increments_per_turn),
            ParamId::DefVersion => V::U16(s.firmware),
            ParamId::DefServiceInterval => V::U16(0),
            ParamId::DefBrakeTimeOut => V::U16(200),
            ParamId::DefAddress => V::U8(self.id.get()),
            ParamId::DefCanBaudRate => V::U8(pr.can_baud),
            ParamId::DefRsBaudRate => V::U8(pr.rs_baud),
            ParamId::PosCount | ParamId::ActPosInc => V::I32(self.ticks(self.position())),
            ParamId::RefPosCount | ParamId::TargetPosInc => {
                V::I32(self.ticks(self.p_ref - self.zero))
            }
            ParamId::DioData => V::U32(pr.dio),
            ParamId::CubeState => V::U32(self.state().0),
            ParamId::TargetVelInc => V::I32(self.ticks(pr.ramp_vel.unwrap_or(pr.max_vel))),
            ParamId::TargetAccInc => V::I32(self.ticks(pr.ramp_acc.unwrap_or(pr.max_acc))),
            ParamId::StepInc => V::I32(0),
            ParamId::HomeOffsetInc => V::I32(self.ticks(pr.home_offset)),
            ParamId::RawCur => V::I16(
                (self.current / pr.max_cur * RAW_CURRENT_FULL_SCALE)
                    .round()
                    .clamp(-32768.0, 32767.0) as i16,
            ),
            ParamId::HomeToZeroInc => V::I32(self.ticks(pr.home_offset)),
            ParamId::Config => V::U32(self.config.0),
            ParamId::MoveMode => V::U8(match self.mode {
                Mode::Idle | Mode::Hold => 0,
                Mode::Ramp { .. } => 1,
                Mode::Step { .. } => 2,
                Mode::Velocity { .. } => 3,
                Mode::Current { .. } => 4,
                Mode::Homing { .. } => 5,
            }),
            ParamId::IncRatio => f(self.inc_ratio()),
            ParamId::ActPos | ParamId::ActPosPrev => f(self.position()),
            ParamId::IPolPos | ParamId::TargetPos => f(self.p_ref - self.zero),
            ParamId::DeltaPos => f(self.p_ref - self.theta),
            ParamId::MaxDeltaPos => f(pr.max_delta_pos),
            ParamId::ActVel => f(self.omega),
            ParamId::IPolVel => f(self.v_ref),
            ParamId::MinPos => f(pr.min_pos),
            ParamId::MaxPos => f(pr.max_pos),
            ParamId::MaxVel => f(pr.max_vel),
            ParamId::MaxAcc => f(pr.max_acc),
            ParamId::MaxCur => f(pr.max_cur),
            ParamId::Cur | ParamId::MotorCurrent => f(self.current),
            ParamId::TargetVel => f(pr.ramp_vel.unwrap_or(pr.max_vel)),
            ParamId::TargetAcc => f(pr.ramp_acc.unwrap_or(pr.max_acc)),
            ParamId::DefC0 | ParamId::ActC0 => V::I16(pr.gains[0]),
            ParamId::DefDamp | ParamId::ActDamp => V::I16(pr.gains[1]),
            ParamId::DefA0 | ParamId::ActA0 => V::I16(pr.gains[2]),
            ParamId::DefBurnCount => V::U8(pr.burn_count),
            ParamId::DefSetup => V::U32(0x0000_0201), // encoder + CAN
            ParamId::HomeOffset => f(pr.home_offset),
            ParamId::MaxDeltaPosInc => V::I32(self.ticks(pr.max_delta_pos)),
            ParamId::MinPosInc => V::I32(self.ticks(pr.min_pos)),
            ParamId::MaxPosInc => V::I32(self.ticks(pr.max_pos)),
            ParamId::MaxVelInc => V::I32(self.ticks(pr.max_vel)),
            ParamId::MaxAccInc => V::I32(self.ticks(pr.max_acc)),
            ParamId::ActVelInc => V::I32(self.ticks(self.omega)),
            ParamId::DeltaPosInc => V::I32(self.ticks(self.p_ref - self.theta)),
            ParamId::PosStateDio => V::PosStateDio {
                position: self.position() as f32,
                state: self.short_state(),
                dio: (pr.dio & 0xff) as u8,
            },
            ParamId::SavePos => f(self.saved_pos),
            ParamId::HomeVel => f(pr.home_vel),
            ParamId::HomeVelInc => V::I32(self.ticks(pr.home_vel)),
            ParamId::SyncTime => V::I16(pr.sync_time),
            ParamId::LoadLimit => V::I32(pr.load[0]),
            ParamId::MaxLoadGradient => V::I32(pr.load[1]),
            ParamId::LoadDeltaTime => V::U16(pr.load_dt),
            ParamId::MotorCurrentRaw => V::I16((self.current * 100.0).round() as i16),
            ParamId::MotorSupplyRaw => V::I16((self.supply * 100.0).round() as i16),
            ParamId::TemperatureRaw => V::I16((self.temperature * 10.0).round() as i16),
            ParamId::LogicSupplyRaw => V::I16(2400),
            ParamId::MotorSupply => f(self.supply),
            ParamId::Temperature => f(self.temperature),
            ParamId::LogicSupply => f(24.0),
            ParamId::MinLogicVoltage => V::F32(pr.volt_limits[0]),
            ParamId::MaxLogicVoltage => V::F32(pr.volt_limits[1]),
            ParamId::MinMotorVoltage => V::F32(pr.volt_limits[2]),
            ParamId::MaxMotorVoltage => V::F32(pr.volt_limits[3]),
            ParamId::NominalMotorCurrent => V::F32(pr.motor_currents[0]),
            ParamId::MaximumMotorCurrent => V::F32(pr.motor_currents[1]),
            ParamId::LogicUndershootTime => V::I32(pr.times[0]),
            ParamId::LogicOvershootTime => V::I32(pr.times[1]),
            ParamId::MotorUndershootTime => V::I32(pr.times[2]),
            ParamId::MotorOvershootTime => V::I32(pr.times[3]),
            ParamId::NomCurOvershootTime => V::I32(pr.times[4]),
            ParamId::HmaxCurOvershootTime => V::I32(pr.times[5]),
            ParamId::KpPwmLimit => V::I32(pr.pwm[0]),
            ParamId::CurrentLimit => V::F32(pr.current_limit),
            ParamId::MaxPwmOutput => V::I32(pr.pwm[1]),
        })
    }

    fn default_config(&self) -> ConfigWord {
        let mut c = ConfigWord::HOME_SWITCH_ENABLED;
        if self.spec.brake {
            c = c | ConfigWord::BRAKE_PRESENT | ConfigWord::BRAKE_AT_POWER_ON;
        }
        if self.spec.kind == ModuleKind::Linear {
            c = c | ConfigWord::LINEAR;
        }
        c
    }

    /// Writes a parameter; read-only ones are ignored (still acknowledged).
    fn set(&mut self, p: ParamId, v: ParamValue) {
        let x = v.as_f64();
        let r = self.inc_ratio();
        let finite_pos = |x: f64| x.is_finite() && x > 0.0;
        let pr = &mut self.params;
        match (p, v) {
            (ParamId::MinPos, _) if x.is_finite() && x < pr.max_pos => pr.min_pos = x,
            (ParamId::MaxPos, _) if x.is_finite() && x > pr.min_pos => pr.max_pos = x,
            (ParamId::MinPosInc, _) if x / r < pr.max_pos => pr.min_pos = x / r,
            (ParamId::MaxPosInc, _) if x / r > pr.min_pos => pr.max_pos = x / r,
            (ParamId::MaxVel, _) if finite_pos(x) => pr.max_vel = x,
            (ParamId::MaxVelInc, _) if x > 0.0 => pr.max_vel = x / r,
            (ParamId::MaxAcc, _) if finite_pos(x) => pr.max_acc = x,
            (ParamId::MaxAccInc, _) if x > 0.0 => pr.max_acc = x / r,
            (ParamId::MaxCur, _) if finite_pos(x) => pr.max_cur = x,
            (ParamId::MaxDeltaPos, _) if finite_pos(x) => pr.max_delta_pos = x,
            (ParamId::MaxDeltaPosInc, _) if x > 0.0 => pr.max_delta_pos = x / r,
            (ParamId::TargetVel, _) if finite_pos(x) => pr.ramp_vel = Some(x),
            (ParamId::TargetVelInc, _) if x > 0.0 => pr.ramp_vel = Some(x / r),
            (ParamId::TargetAcc, _) if finite_pos(x) => pr.ramp_acc = Some(x),
            (ParamId::TargetAccInc, _) if x > 0.0 => pr.ramp_acc = Some(x / r),
            (ParamId::HomeOffset, _) if x.is_finite() => pr.home_offset = x,
            (ParamId::HomeOffsetInc, _) => pr.home_offset = x / r,
            (ParamId::HomeVel, _) if x.is_finite() && x != 0.0 => pr.home_vel = x,
            (ParamId::HomeVelInc, _) if x != 0.0 => pr.home_vel = x / r,
            (ParamId::DioData, ParamValue::U32(d)) => pr.dio = d,
            (ParamId::ActC0, ParamValue::I16(g)) => pr.gains[0] = g,
            (ParamId::ActDamp, ParamValue::I16(g)) => pr.gains[1] = g,
            (ParamId::ActA0, ParamValue::I16(g)) => pr.gains[2] = g,
            (ParamId::DefCanBaudRate, ParamValue::U8(c)) if BaudCode::from_code(c).is_some() => {
                pr.can_baud = c;
            }
            (ParamId::DefRsBaudRate, ParamValue::U8(c)) if c <= 7 => pr.rs_baud = c,
            (ParamId::SyncTime, ParamValue::I16(t)) => pr.sync_time = t,
            (ParamId::LoadLimit, ParamValue::I32(l)) => pr.load[0] = l,
            (ParamId::MaxLoadGradient, ParamValue::I32(l)) => pr.load[1] = l,
            (ParamId::LoadDeltaTime, ParamValue::U16(t)) => pr.load_dt = t,
            (ParamId::MinLogicVoltage, ParamValue::F32(u)) => pr.volt_limits[0] = u,
            (ParamId::MaxLogicVoltage, ParamValue::F32(u)) => pr.volt_limits[1] = u,
            (ParamId::MinMotorVoltage, ParamValue::F32(u)) => pr.volt_limits[2] = u,
            (ParamId::MaxMotorVoltage, ParamValue::F32(u)) => pr.volt_limits[3] = u,
            (ParamId::NominalMotorCurrent, ParamValue::F32(i)) => pr.motor_currents[0] = i,
            (ParamId::MaximumMotorCurrent, ParamValue::F32(i)) => pr.motor_currents[1] = i,
            (ParamId::LogicUndershootTime, ParamValue::I32(t)) => pr.times[0] = t,
            (ParamId::LogicOvershootTime, ParamValue::I32(t)) => pr.times[1] = t,
            (ParamId::MotorUndershootTime, ParamValue::I32(t)) => pr.times[2] = t,
            (ParamId::MotorOvershootTime, ParamValue::I32(t)) => pr.times[3] = t,
            (ParamId::NomCurOvershootTime, ParamValue::I32(t)) => pr.times[4] = t,
            (ParamId::HmaxCurOvershootTime, ParamValue::I32(t)) => pr.times[5] = t,
            (ParamId::KpPwmLimit, ParamValue::I32(k)) => pr.pwm[0] = k,
            (ParamId::MaxPwmOutput, ParamValue::I32(k)) => pr.pwm[1] = k,
            (ParamId::CurrentLimit, ParamValue::F32(i)) => pr.current_limit = i,
            (ParamId::TargetPosInc, ParamValue::I32(t)) => {
                let target = f64::from(t) / r;
                if self.can_move() {
                    self.start_ramp(target);
                }
            }
            (ParamId::Config, ParamValue::U32(c)) => {
                let new = ConfigWord(c);
                if new.contains(ConfigWord::WATCHDOG_ENABLE)
                    && !self.config.contains(ConfigWord::WATCHDOG_ENABLE)
                {
                    self.last_watchdog = self.t;
                }
                self.config = new;
            }
            _ => tracing::debug!(module = self.id.get(), param = %p, "write ignored"),
        }
    }

    /// Handles one frame received at bus time `now` (the plant is advanced to `now`
    /// first) and returns the reply to send, if any. Frames that are not for this module
    /// or do not decode are ignored (logged). The reply is ready at once: the model has
    /// no processing latency, so on a simulated bus it is queued at the instant the
    /// request's last bit arrives.
    pub fn handle(&mut self, now: Timestamp, frame: &CanFrame) -> Option<CanFrame> {
        self.advance_to(now);
        let msg = match HostMessage::decode(frame) {
            Ok(m) => m,
            Err(e) => {
                tracing::trace!(module = self.id.get(), error = %e, "frame ignored");
                return None;
            }
        };
        match msg {
            HostMessage::Broadcast { command, .. } => {
                self.broadcast(command);
                None
            }
            HostMessage::To(id, req) if id == self.id => {
                self.handled += 1;
                let reply = self.request(req)?;
                if self.lose_replies > 0 {
                    self.lose_replies -= 1;
                    tracing::debug!(module = self.id.get(), "reply lost (injected)");
                    return None;
                }
                match ModuleMessage::Reply(self.id, reply).encode() {
                    Ok(f) => Some(f),
                    Err(e) => {
                        tracing::warn!(module = self.id.get(), error = %e, "reply not encodable");
                        None
                    }
                }
            }
            HostMessage::To(..) => None,
        }
    }

    fn broadcast(&mut self, c: BroadcastCommand) {
        match c {
            BroadcastCommand::Reset => self.reset(),
            BroadcastCommand::Home => self.start_home(),
            BroadcastCommand::Halt => self.halt(),
            BroadcastCommand::Watchdog => self.last_watchdog = self.t,
            BroadcastCommand::SavePosition => self.saved_pos = self.position(),
            BroadcastCommand::StartMotion => {
                if let Some(m) = self.pending_sync.take() {
                    self.start_motion(m);
                }
            }
            BroadcastCommand::SetBaudRate(b) => self.params.can_baud = b.code(),
        }
    }

    fn halt(&mut self) {
        self.latched = self.latched | CubeState::HALTED;
        self.stop_servo();
    }

    fn request(&mut self, req: Request) -> Option<Reply> {
        let ack = !self.config.contains(ConfigWord::DISABLE_ACK);
        match req {
            Request::Get(p) => self.get(p).map(|value| {
                let value = match (p, value, self.angle_noise.as_mut()) {
                    (ParamId::ActPos | ParamId::ActPosPrev, ParamValue::F32(x), Some(n)) => {
                        ParamValue::F32((f64::from(x) + n.draw()) as f32)
                    }
                    (_, v, _) => v,
                };
                Reply::Param { param: p, value }
            }),
            Request::Set { param, value } => {
                self.set(param, value);
                ack.then_some(Reply::SetAck {
                    param,
                    tail: Tail::DONE,
                })
            }
            Request::Simple(c) => {
                match c {
                    Command::Reset => self.reset(),
                    Command::Home => self.start_home(),
                    Command::Halt => self.halt(),
                    Command::RecalcPid => {}
                    Command::SaveParameters => {
                        self.params.burn_count = self.params.burn_count.saturating_add(1);
                    }
                }
                ack.then_some(Reply::Simple {
                    command: c,
                    tail: Tail::EMPTY,
                })
            }
            Request::Motion(m) => {
                // The extended ack carries the position when the command arrived.
                let position = self.position();
                if self.config.contains(ConfigWord::SYNC_MOTION) {
                    self.pending_sync = Some(m);
                } else {
                    self.start_motion(m);
                }
                if !ack {
                    return None;
                }
                let kind = m.value.kind();
                Some(if m.extended_ack {
                    Reply::MotionExtAck {
                        kind,
                        position: if kind.is_integer() {
                            AckPosition::Ticks(self.ticks(position))
                        } else {
                            AckPosition::Float(position as f32)
                        },
                        state: self.short_state(),
                        dio: (self.params.dio & 0xff) as u8,
                    }
                } else {
                    Reply::MotionAck {
                        kind,
                        tail: Tail::DONE,
                    }
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::RawCurrent;

    /// Bus time `t` seconds.
    fn at(t: f64) -> Timestamp {
        Timestamp::from_secs_f64(t).unwrap()
    }

    fn module() -> SimModule {
        SimModule::new(ModuleId::new(1).unwrap(), ModuleSpec::pr110().unwrap()).unwrap()
    }

    fn send(m: &mut SimModule, t: f64, req: Request) -> Option<Reply> {
        let f = HostMessage::To(m.id(), req).encode().unwrap();
        let r = m.handle(at(t), &f)?;
        match ModuleMessage::decode(&r).unwrap() {
            ModuleMessage::Reply(_, r) => Some(r),
            ModuleMessage::State(..) => None,
        }
    }

    fn homed() -> (SimModule, f64) {
        let mut m = module();
        send(&mut m, 0.0, Request::Simple(Command::Home));
        let mut t = 0.0;
        while !m.state().contains(CubeState::HOME_OK) {
            t += 0.01;
            m.advance_to(at(t));
            assert!(t < 10.0, "homing did not finish: {:?}", m.state());
        }
        (m, t)
    }

    fn reported_positions(m: &mut SimModule, t: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| match send(m, t, Request::Get(ParamId::ActPos)) {
                Some(Reply::Param {
                    value: ParamValue::F32(x),
                    ..
                }) => f64::from(x),
                r => panic!("{r:?}"),
            })
            .collect()
    }

    #[test]
    fn angle_noise_is_seeded_gaussian_on_the_reported_position_only() {
        let (mut m, t) = homed();
        let truth = m.position();
        let clean = reported_positions(&mut m, t, 3);
        assert!(clean.iter().all(|x| (x - truth).abs() < 1e-6), "{clean:?}");
        let sigma = 0.5f64.to_radians();
        let noise = Injection::AngleNoise {
            sigma_rad: sigma,
            seed: 7,
        };
        m.inject(noise);
        let a = reported_positions(&mut m, t, 4000);
        m.inject(noise);
        let b = reported_positions(&mut m, t, 4000);
        assert_eq!(a, b, "the same seed, the same noise");
        let n = a.len() as f64;
        let mean = a.iter().map(|x| x - truth).sum::<f64>() / n;
        let sd = (a.iter().map(|x| (x - truth - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 4.0 * sigma / n.sqrt(), "mean {mean}");
        assert!((sd - sigma).abs() < 0.05 * sigma, "sd {sd} for {sigma}");
        assert!(
            (m.position() - truth).abs() < 1e-9,
            "the plant is untouched"
        );
        m.inject(Injection::AngleNoise {
            sigma_rad: 0.0,
            seed: 7,
        });
        let off = reported_positions(&mut m, t, 3);
        assert!(off.iter().all(|x| (x - truth).abs() < 1e-6), "{off:?}");
    }

    #[test]
    fn homing_finds_the_switch_and_sets_zero() {
        let (m, t) = homed();
        // 0.3 rad at 0.2 rad/s plus ramps: 1.5 s and a little more.
        assert!(t > 1.4 && t < 2.5, "{t}");
        assert!(m.position().abs() < 0.05, "{}", m.position());
        assert!((m.true_angle() - (-0.3)).abs() < 0.05);
        assert!(m.state().contains(CubeState::RAMP_END));
    }

    #[test]
    fn motion_is_refused_until_homed() {
        let mut m = module();
        let r = send(
            &mut m,
            0.0,
            Request::Motion(Motion::extended(MotionValue::velocity(0.5).unwrap())),
        )
        .unwrap();
        let Reply::MotionExtAck { state, .. } = r else {
            panic!("{r:?}")
        };
        assert!(state.contains(crate::codec::ShortState::NOT_OK));
        m.advance_to(Timestamp::from_millis(1000));
        assert_eq!(m.velocity(), 0.0);
        assert!(m.state().contains(CubeState::BRAKEACTIVE));
    }

    #[test]
    fn ramp_reaches_the_target_with_trapezoid_flags() {
        let (mut m, mut t) = homed();
        send(
            &mut m,
            t,
            Request::Set {
                param: ParamId::TargetVel,
                value: ParamValue::F32(0.5),
            },
        );
        send(
            &mut m,
            t,
            Request::Set {
                param: ParamId::TargetAcc,
                value: ParamValue::F32(1.0),
            },
        );
        send(
            &mut m,
            t,
            Request::Motion(Motion::plain(MotionValue::ramp(1.0).unwrap())),
        );
        let mut seen = CubeState::default();
        let mut vmax: f64 = 0.0;
        for _ in 0..400 {
            t += 0.01;
            m.advance_to(at(t));
            seen = seen | m.state();
            vmax = vmax.max(m.velocity());
        }
        assert!((m.position() - 1.0).abs() < 1e-3, "{}", m.position());
        for b in [
            CubeState::RAMP_ACC,
            CubeState::RAMP_STEADY,
            CubeState::RAMP_DEC,
        ] {
            assert!(seen.contains(b), "{b}");
        }
        assert!(m.state().contains(CubeState::RAMP_END));
        assert!(vmax < 0.55 && vmax > 0.45, "{vmax}");
    }

    #[test]
    fn current_below_the_dead_band_makes_no_torque() {
        let (mut m, t) = homed();
        send(
            &mut m,
            t,
            Request::Motion(Motion::plain(MotionValue::current(0.7).unwrap())),
        );
        m.advance_to(at(t + 0.5));
        assert!((m.current() - 0.7).abs() < 1e-3);
        assert_eq!(m.motor_torque(), 0.0);
        assert_eq!(m.velocity(), 0.0);
        // Above it the joint accelerates: 2.0 A - 0.8 A = 1.2 A * 9.6 N·m/A = 11.5 N·m.
        send(
            &mut m,
            t + 0.5,
            Request::Motion(Motion::plain(MotionValue::ICur(RawCurrent::I32(100)))),
        );
        m.advance_to(at(t + 0.6));
        assert!(
            (m.motor_torque() - 1.2 * 9.6).abs() < 0.1,
            "{}",
            m.motor_torque()
        );
        assert!(m.velocity() > 0.1);
    }

    #[test]
    fn sync_motion_waits_for_the_broadcast_start() {
        let (mut m, t) = homed();
        let cfg = (ConfigWord::SYNC_MOTION | m.config).0;
        send(
            &mut m,
            t,
            Request::Set {
                param: ParamId::Config,
                value: ParamValue::U32(cfg),
            },
        );
        send(
            &mut m,
            t,
            Request::Motion(Motion::plain(MotionValue::velocity(0.3).unwrap())),
        );
        m.advance_to(at(t + 0.5));
        assert!(m.velocity().abs() < 1e-6);
        let start = HostMessage::Broadcast {
            command: BroadcastCommand::StartMotion,
            padded: false,
        };
        assert!(m.handle(at(t + 0.5), &start.encode().unwrap()).is_none());
        m.advance_to(at(t + 1.5));
        assert!((m.velocity() - 0.3).abs() < 0.01, "{}", m.velocity());
    }

    #[test]
    fn faults_latch_and_reset_clears_them() {
        let (mut m, t) = homed();
        m.inject(Injection::OverTemperature);
        let s = m.state();
        assert!(s.contains(CubeState::ERROR | CubeState::POW_WDG_TEMP));
        send(&mut m, t, Request::Simple(Command::Reset));
        assert_eq!(m.state().fault(), None);
        // Jam: a velocity command builds a following error.
        m.inject(Injection::Jam(true));
        send(
            &mut m,
            t,
            Request::Motion(Motion::plain(MotionValue::velocity(1.0).unwrap())),
        );
        m.advance_to(at(t + 1.0));
        assert!(m.state().contains(CubeState::TOW_ERROR));
        // Watchdog: enabled and not refreshed.
        m.inject(Injection::Jam(false));
        send(&mut m, t + 1.0, Request::Simple(Command::Reset));
        let cfg = (ConfigWord::WATCHDOG_ENABLE | m.config).0;
        send(
            &mut m,
            t + 1.0,
            Request::Set {
                param: ParamId::Config,
                value: ParamValue::U32(cfg),
            },
        );
        m.advance_to(at(t + 1.05));
        assert!(!m.state().contains(CubeState::COMM_ERROR));
        m.advance_to(at(t + 1.2));
        assert!(
            m.state()
                .contains(CubeState::COMM_ERROR | CubeState::HALTED)
        );
        // Lost replies.
        m.inject(Injection::LoseReplies(1));
        assert!(send(&mut m, t + 1.2, Request::Get(ParamId::ActPos)).is_none());
        assert!(send(&mut m, t + 1.2, Request::Get(ParamId::ActPos)).is_some());
    }

    #[test]
    fn an_expired_watchdog_stops_the_joint_at_its_time_out_however_late_the_module_runs() {
        let (mut m, t) = homed();
        let cfg = (ConfigWord::WATCHDOG_ENABLE | m.config).0;
        send(
            &mut m,
            t,
            Request::Set {
                param: ParamId::Config,
                value: ParamValue::U32(cfg),
            },
        );
        send(
            &mut m,
            t,
            Request::Motion(Motion::plain(MotionValue::velocity(0.5).unwrap())),
        );
        let refresh = HostMessage::Broadcast {
            command: BroadcastCommand::Watchdog,
            padded: true,
        }
        .encode()
        .unwrap();
        // Refreshed for a second (the padded form counts too): it keeps running.
        let mut k = 0.0;
        while k < 1.0 {
            k += 0.04;
            assert!(m.handle(at(t + k), &refresh).is_none());
        }
        assert!((m.velocity() - 0.5).abs() < 0.01 && !m.state().contains(CubeState::ERROR));
        // A per-module frame does not refresh it.
        let p_at_last = m.position();
        let last = t + k;
        assert_eq!(
            m.watchdog_deadline(),
            Timestamp::from_secs_f64(last + 0.1),
            "deadline"
        );
        send(&mut m, last + 0.05, Request::Get(ParamId::ActPos));
        // Nothing for a whole second, then one late advance: the joint stopped at the
        // time-out, 100 ms after the last refresh (0.05 rad at 0.5 rad/s), not 1 s later.
        m.advance_to(at(last + 1.0));
        let s = m.state();
        assert!(
            s.contains(CubeState::ERROR | CubeState::HALTED | CubeState::COMM_ERROR),
            "{s}"
        );
        let moved = m.position() - p_at_last;
        assert!((moved - 0.05).abs() < 0.002, "moved {moved}");
        assert_eq!(m.watchdog_deadline(), None);
        let at = m.watchdog_expired_at().unwrap().as_secs_f64();
        assert!(
            at > last + 0.1 && at <= last + 0.1 + SIM_STEP + 1e-9,
            "{at} vs {last}"
        );
    }

    #[test]
    fn every_parameter_answers_with_its_type() {
        let m = module();
        for p in ParamId::ALL {
            let v = m.get(*p).unwrap();
            assert_eq!(v.data_type(), p.data_type(), "{p}");
        }
    }
}
