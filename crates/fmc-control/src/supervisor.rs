//! The safety supervisor around any controller: every check either passes, limits the
//! command (documented per check) or latches a safe stop with a typed [`StopReason`].

use core::fmt;

use fmc_devices::{ErrorKind, StatusFlags, WrenchSample};
use fmc_math::Pose;
use fmc_math::nalgebra::{Vector3, Vector6};

use crate::error::ControlError;

/// Why the supervisor stopped the arm. Once stopped, it stays stopped until
/// [`Supervisor::reset`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum StopReason {
    /// A force or moment on the sensor exceeded its limit (sensor capacity or the task's).
    ForceLimit {
        /// Axis 0..6 (`Fx Fy Fz τx τy τz`).
        axis: usize,
        /// The value read (N or N·m).
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// The sensor reported saturation (its status word, or a reading at its rated
    /// capacity): the value is not a measurement, the true load is at least `value`.
    SensorSaturated {
        /// Axis 0..6 (`Fx Fy Fz τx τy τz`, sensor frame); 6 when the device did not say.
        axis: usize,
        /// The reading on that axis (N or N·m; NaN when the device did not say).
        value: f64,
        /// The rated capacity of that axis (NaN when not configured).
        limit: f64,
    },
    /// The force or the tool position oscillates with a growing amplitude (divergence):
    /// `swings` consecutive half-swings each at least [`StabilityLimits::growth`] times the
    /// one before, the last of `value`.
    Oscillation {
        /// Axis 0..3 of the tool position (`x y z`, m), or 6 for the force magnitude (N).
        axis: usize,
        /// The last half-swing, peak to peak (m or N).
        value: f64,
        /// The smallest last half-swing that stops ([`StabilityLimits::min_position_swing_m`]
        /// or [`StabilityLimits::min_force_swing_n`]).
        limit: f64,
        /// Consecutive growing half-swings.
        swings: u32,
    },
    /// Contact was lost and regained repeatedly in the contact phase (a limit cycle of
    /// impacts): the force fell below [`StabilityLimits::release_n`] after exceeding
    /// [`StabilityLimits::touch_n`] `losses` times.
    ContactLost {
        /// Losses of contact in the contact phase.
        losses: u32,
        /// The allowed number ([`StabilityLimits::max_contact_losses`]).
        limit: u32,
        /// The largest force magnitude seen in contact, N.
        peak: f64,
    },
    /// Contact was lost in the contact phase and not regained within
    /// [`StabilityLimits::regain_contact_s`] (the work piece taken away, a tool that
    /// slipped off the edge): the force stayed below [`StabilityLimits::release_n`] for
    /// `after_s`. Its code is `contact-lost`, as [`StopReason::ContactLost`]'s.
    ContactNotRegained {
        /// Time out of contact at the stop, s.
        after_s: f64,
        /// The allowed time ([`StabilityLimits::regain_contact_s`]), s.
        limit_s: f64,
        /// The largest force magnitude seen in contact, N.
        peak: f64,
    },
    /// The sensor was loaded when it was to be biased (the arm started in contact, or
    /// something leans on the tool): the bias would hide that load.
    LoadedAtBias {
        /// Axis 0..6 (`Fx Fy Fz τx τy τz`, sensor frame).
        axis: usize,
        /// The mean reading beyond the tool's weight on that axis (N or N·m).
        value: f64,
        /// The threshold (a fraction of the rated capacity).
        limit: f64,
    },
    /// A value that must be finite was not.
    NonFinite {
        /// Which value (`"wrench"`, `"Δu"`, `"Δq"`, `"joint state"`).
        what: &'static str,
    },
    /// No fresh sensor sample for this many consecutive cycles.
    StaleSensor {
        /// Consecutive stale cycles.
        cycles: u32,
    },
    /// The sensor failed (fault, disconnection, protocol).
    SensorFault(ErrorKind),
    /// The arm failed (fault, disconnection, refusal).
    ArmFault(ErrorKind),
    /// The commanded tool position left the workspace box.
    Workspace {
        /// The commanded position, m.
        position: [f64; 3],
        /// The first base axis (0 = x) on which it is outside the box.
        axis: usize,
        /// The box's face it crossed on that axis, m.
        limit: f64,
    },
    /// A joint command reached its limit and the policy is [`JointLimitPolicy::Refuse`].
    JointLimit {
        /// Joint index (0-based; messages and [`StopReason::detail`] count from 1).
        joint: usize,
        /// The commanded value, rad.
        value: f64,
        /// The limit it passed (lower or upper, less the margin), rad.
        limit: f64,
    },
    /// Measured and commanded joints differ by more than the following-error limit.
    FollowingError {
        /// Joint index (0-based; messages and [`StopReason::detail`] count from 1).
        joint: usize,
        /// The error, rad.
        error: f64,
        /// The limit, rad.
        limit: f64,
    },
    /// The Cartesian-to-joint resolution failed (singularity with an exact inverse).
    Resolution(ControlError),
    /// The operator or the task asked for a stop.
    Requested,
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ForceLimit { axis, value, limit } => {
                write!(
                    f,
                    "force limit: axis {axis} read {value:.3} (limit {limit:.3})"
                )
            }
            Self::SensorSaturated { axis, value, limit } => write!(
                f,
                "sensor saturated: axis {} read {value:.3} (capacity {limit:.3})",
                axis_name(*axis)
            ),
            Self::Oscillation {
                axis,
                value,
                limit,
                swings,
            } => write!(
                f,
                "growing oscillation of {}: {swings} growing half-swings, the last {value:.4} (stops from {limit:.4})",
                if *axis == 6 {
                    "the force"
                } else {
                    ["x", "y", "z"][(*axis).min(2)]
                }
            ),
            Self::ContactLost {
                losses,
                limit,
                peak,
            } => write!(
                f,
                "contact lost {losses} times in the contact phase (limit {limit}; impacts up to {peak:.1} N)"
            ),
            Self::ContactNotRegained {
                after_s,
                limit_s,
                peak,
            } => write!(
                f,
                "contact lost in the contact phase and not regained for {after_s:.2} s (limit {limit_s:.2} s; contact up to {peak:.1} N)"
            ),
            Self::LoadedAtBias { axis, value, limit } => write!(
                f,
                "sensor loaded at bias: axis {} read {value:.3} beyond the tool's weight (limit {limit:.3}); the arm may have started in contact",
                axis_name(*axis)
            ),
            Self::NonFinite { what } => write!(f, "non-finite {what}"),
            Self::StaleSensor { cycles } => write!(f, "stale sensor for {cycles} cycles"),
            Self::SensorFault(k) => write!(f, "sensor fault: {k}"),
            Self::ArmFault(k) => write!(f, "arm fault: {k}"),
            Self::Workspace {
                position,
                axis,
                limit,
            } => write!(
                f,
                "workspace limit at {position:?} m ({} = {limit} m is the box's face)",
                ["x", "y", "z"][(*axis).min(2)]
            ),
            Self::JointLimit {
                joint,
                value,
                limit,
            } => {
                write!(
                    f,
                    "joint {} limit (commanded {value:.4} rad, limit {limit:.4} rad)",
                    joint + 1
                )
            }
            Self::FollowingError {
                joint,
                error,
                limit,
            } => {
                write!(
                    f,
                    "following error on joint {}: {error:.4} rad (limit {limit:.4} rad)",
                    joint + 1
                )
            }
            Self::Resolution(e) => write!(f, "resolution: {e}"),
            Self::Requested => f.write_str("stop requested"),
        }
    }
}

/// The name of wrench axis `i` (`Fx Fy Fz τx τy τz`; `-` for any other index).
fn axis_name(i: usize) -> &'static str {
    ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
        .get(i)
        .copied()
        .unwrap_or("-")
}

/// What a stop names: the axis (or joint, or quantity), the value read and the limit it
/// passed (`NaN` where there is no number: a device fault, a request).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopDetail {
    /// The axis, joint or quantity (`Fz`, `joint 2`, `z`, `force`, `wrench`, `sensor`, ...).
    pub axis: &'static str,
    /// The value read (N, N·m, m, rad, cycles, count).
    pub value: f64,
    /// The limit it passed, in the same unit.
    pub limit: f64,
}

impl StopReason {
    /// The axis, value and limit of the stop ([`StopDetail`]).
    pub fn detail(&self) -> StopDetail {
        // Joints counted from 1, up to the model limit (fmc_model::MAX_JOINTS = 64).
        const JOINT: [&str; 64] = [
            "joint 1", "joint 2", "joint 3", "joint 4", "joint 5", "joint 6", "joint 7", "joint 8",
            "joint 9", "joint 10", "joint 11", "joint 12", "joint 13", "joint 14", "joint 15",
            "joint 16", "joint 17", "joint 18", "joint 19", "joint 20", "joint 21", "joint 22",
            "joint 23", "joint 24", "joint 25", "joint 26", "joint 27", "joint 28", "joint 29",
            "joint 30", "joint 31", "joint 32", "joint 33", "joint 34", "joint 35", "joint 36",
            "joint 37", "joint 38", "joint 39", "joint 40", "joint 41", "joint 42", "joint 43",
            "joint 44", "joint 45", "joint 46", "joint 47", "joint 48", "joint 49", "joint 50",
            "joint 51", "joint 52", "joint 53", "joint 54", "joint 55", "joint 56", "joint 57",
            "joint 58", "joint 59", "joint 60", "joint 61", "joint 62", "joint 63", "joint 64",
        ];
        let joint = |j: usize| JOINT.get(j).copied().unwrap_or("joint");
        let d = |axis, value, limit| StopDetail { axis, value, limit };
        match *self {
            Self::ForceLimit { axis, value, limit } => d(axis_name(axis), value, limit),
            Self::SensorSaturated { axis, value, limit } => d(axis_name(axis), value, limit),
            Self::Oscillation {
                axis, value, limit, ..
            } => d(
                ["x", "y", "z", "-", "-", "-", "force"][axis.min(6)],
                value,
                limit,
            ),
            Self::ContactLost { losses, limit, .. } => {
                d("contact", f64::from(losses), f64::from(limit))
            }
            Self::ContactNotRegained {
                after_s, limit_s, ..
            } => d("contact", after_s, limit_s),
            Self::LoadedAtBias { axis, value, limit } => d(axis_name(axis), value, limit),
            Self::NonFinite { what } => d(what, f64::NAN, f64::NAN),
            Self::StaleSensor { cycles } => d("sensor", f64::from(cycles), f64::from(cycles)),
            Self::SensorFault(_) => d("sensor", f64::NAN, f64::NAN),
            Self::ArmFault(_) => d("arm", f64::NAN, f64::NAN),
            Self::Workspace {
                position,
                axis,
                limit,
            } => d(["x", "y", "z"][axis.min(2)], position[axis.min(2)], limit),
            Self::JointLimit {
                joint: j,
                value,
                limit,
            } => d(joint(j), value, limit),
            Self::FollowingError {
                joint: j,
                error,
                limit,
            } => d(joint(j), error, limit),
            Self::Resolution(_) => d("resolution", f64::NAN, f64::NAN),
            Self::Requested => d("operator", f64::NAN, f64::NAN),
        }
    }

    /// Whether the stop is the supervisor's judgement on the motion or the load (a force,
    /// an oscillation, a limit) rather than a device that failed or a request.
    pub fn is_safety(&self) -> bool {
        !matches!(self, Self::Requested)
    }

    /// A short stable identifier (`force-limit`, `stale-sensor`, ...) for reports.
    pub fn code(&self) -> &'static str {
        match self {
            Self::ForceLimit { .. } => "force-limit",
            Self::SensorSaturated { .. } => "sensor-saturated",
            Self::Oscillation { .. } => "oscillation",
            Self::ContactLost { .. } | Self::ContactNotRegained { .. } => "contact-lost",
            Self::LoadedAtBias { .. } => "loaded-at-bias",
            Self::NonFinite { .. } => "non-finite",
            Self::StaleSensor { .. } => "stale-sensor",
            Self::SensorFault(_) => "sensor-fault",
            Self::ArmFault(_) => "arm-fault",
            Self::Workspace { .. } => "workspace",
            Self::JointLimit { .. } => "joint-limit",
            Self::FollowingError { .. } => "following-error",
            Self::Resolution(_) => "resolution",
            Self::Requested => "requested",
        }
    }
}

/// The supervisor's view of the motion (what a person watching would call unstable):
/// thresholds of [`Supervisor::observe`]. All forces are the magnitude of the processed
/// force (N), positions the commanded tool position (m, base frame).
///
/// * **Contact lost** (only while [`Supervisor::set_contact_phase`] says the task is in its
///   contact phase): contact is made when the force exceeds `touch_n` and lost when it
///   falls below `release_n`; the `max_contact_losses`-th loss stops. A force law that
///   keeps contact loses it never; a limit cycle of impacts loses it every period.
/// * **Contact not regained** (in the contact phase, while the task's force reference is at
///   least `touch_n` — [`Supervisor::set_contact_reference`] — and once the supervisor has
///   seen contact there): out of contact (below `release_n`) for longer than
///   `regain_contact_s` stops — the work piece is gone and the force law would drive the
///   tool on at its speed limit. Counted in fresh cycles of the controller's period
///   ([`Supervisor::set_period`]; no period: not checked). Cycles outside the contact
///   phase (an approach, a retract) or at a smaller reference (the trough of a tracked
///   profile) do not count, and contact must be seen again before the time runs.
/// * **Growing oscillation** (any phase): the force magnitude and each position axis are
///   followed by a reversal detector with a hysteresis band (`force_band_n`,
///   `position_band_m`: smaller reversals are noise); `growing_swings` consecutive
///   half-swings (peak to peak), each at least `growth` times the one before, the last of
///   at least `min_force_swing_n` / `min_position_swing_m`, stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityLimits {
    /// Contact is made above this force, N.
    pub touch_n: f64,
    /// Contact is lost below this force, N (`< touch_n`).
    pub release_n: f64,
    /// Losses of contact in the contact phase that stop (`>= 1`).
    pub max_contact_losses: u32,
    /// Hysteresis of the force reversal detector, N.
    pub force_band_n: f64,
    /// Hysteresis of the position reversal detector, m.
    pub position_band_m: f64,
    /// Consecutive growing half-swings that stop (`>= 2`).
    pub growing_swings: u32,
    /// Growth factor of a half-swing over the one before (`> 1`).
    pub growth: f64,
    /// Smallest last force half-swing that stops, N.
    pub min_force_swing_n: f64,
    /// Smallest last position half-swing that stops, m.
    pub min_position_swing_m: f64,
    /// Longest time out of contact in the contact phase before a stop, s (`> 0`;
    /// infinite: never).
    pub regain_contact_s: f64,
}

impl Default for StabilityLimits {
    /// 5 N touch, 1 N release (above the processed noise of the thesis's sensor, 0.2 N),
    /// the 3rd loss of contact stops; reversals beyond 5 N and 5 mm; 4 consecutive
    /// half-swings each 1.25 times the one before, the last at least 40 N or 20 mm;
    /// contact not regained within 0.5 s stops (the tool travels at most 25 mm at the
    /// default 50 mm/s speed limit meanwhile, and a bounce on touching, or a limit cycle
    /// of impacts, regains contact well within it).
    fn default() -> Self {
        Self {
            touch_n: 5.0,
            release_n: 1.0,
            max_contact_losses: 3,
            force_band_n: 5.0,
            position_band_m: 5e-3,
            growing_swings: 4,
            growth: 1.25,
            min_force_swing_n: 40.0,
            min_position_swing_m: 0.02,
            regain_contact_s: 0.5,
        }
    }
}

/// A reversal detector with hysteresis that counts consecutive growing half-swings.
#[derive(Debug, Clone, Copy, Default)]
struct SwingMonitor {
    /// The running extreme since the last reversal, and the direction (+1 rising, −1
    /// falling, 0 unknown).
    extreme: f64,
    dir: i8,
    /// The value at the last reversal.
    last_turn: Option<f64>,
    /// The last half-swing, peak to peak.
    last_swing: f64,
    growing: u32,
    started: bool,
}

impl SwingMonitor {
    /// Feeds one value; returns the last half-swing and the count of consecutive growing
    /// ones when a reversal happened.
    fn push(&mut self, x: f64, band: f64, growth: f64) -> Option<(f64, u32)> {
        if !self.started {
            self.started = true;
            self.extreme = x;
            self.last_turn = Some(x);
            return None;
        }
        let turned = match self.dir {
            1 if x > self.extreme => {
                self.extreme = x;
                false
            }
            -1 if x < self.extreme => {
                self.extreme = x;
                false
            }
            1 => x < self.extreme - band,
            -1 => x > self.extreme + band,
            _ => {
                let from = self.last_turn.unwrap_or(x);
                if (x - from).abs() > band {
                    self.dir = if x > from { 1 } else { -1 };
                    self.extreme = x;
                }
                false
            }
        };
        if !turned {
            return None;
        }
        let turn = self.extreme;
        let swing = (turn - self.last_turn.unwrap_or(turn)).abs();
        if self.last_swing > 0.0 && swing >= growth * self.last_swing {
            self.growing += 1;
        } else {
            self.growing = 0;
        }
        self.last_swing = swing;
        self.last_turn = Some(turn);
        self.dir = -self.dir;
        self.extreme = x;
        Some((swing, self.growing + 1))
    }
}

/// What to do with a joint command beyond a limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointLimitPolicy {
    /// Clamp the command to `[lower + margin, upper − margin]` and carry on (the arm slides
    /// along the limit; counted in [`Supervisor::clamped_joint_commands`]).
    Clamp,
    /// Latch a safe stop with [`StopReason::JointLimit`].
    Refuse,
}

/// The supervisor's limits (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyLimits {
    /// Per-axis wrench limit (N, N·m); `|W_i| > limit_i` stops. Default: the thesis's
    /// Gamma 30/100 transverse / axial / torque capacities.
    pub wrench: Vector6<f64>,
    /// Largest tool speed (m/s); faster commands are scaled down (rate limit).
    pub max_linear_speed: f64,
    /// Largest tool angular speed (rad/s); faster commands are scaled down.
    pub max_angular_speed: f64,
    /// Workspace box (min, max corners, m, base frame); leaving it stops.
    pub workspace: Option<(Vector3<f64>, Vector3<f64>)>,
    /// Joint limits (lower, upper), rad.
    pub joint_limits: Vec<(f64, f64)>,
    /// Margin inside the joint limits, rad.
    pub joint_margin: f64,
    /// What to do at a joint limit.
    pub joint_policy: JointLimitPolicy,
    /// Largest joint speed (rad/s); faster joint commands are scaled down together.
    pub max_joint_speed: f64,
    /// Consecutive stale cycles that stop the arm (`>= 1`).
    pub stale_cycles: u32,
    /// Largest |measured − commanded| joint error, rad (`None`: unchecked). Default
    /// [`DEFAULT_FOLLOWING_ERROR_RAD`].
    pub following_error: Option<f64>,
    /// Divergence and limit-cycle detection ([`Supervisor::observe`]; `None`: off).
    pub stability: Option<StabilityLimits>,
}

impl SafetyLimits {
    /// Defaults for the thesis's testbed: the Gamma 30/100 capacity (150 / 150 / 300 lbf,
    /// 600 in-lb), 50 mm/s, 0.5 rad/s, no workspace box, the given joint limits with a
    /// 1° margin and [`JointLimitPolicy::Clamp`], 1 rad/s per joint, stop after 3 stale
    /// cycles, a following error beyond [`DEFAULT_FOLLOWING_ERROR_RAD`] (2°) stops, the
    /// default [`StabilityLimits`].
    pub fn thesis_defaults(joint_limits: Vec<(f64, f64)>) -> Self {
        use fmc_math::units::{inlb_to_nm, lbf_to_n};
        let (t, a, m) = (lbf_to_n(150.0), lbf_to_n(300.0), inlb_to_nm(600.0));
        Self {
            wrench: Vector6::new(t, t, a, m, m, m),
            max_linear_speed: 0.05,
            max_angular_speed: 0.5,
            workspace: None,
            joint_limits,
            joint_margin: 1f64.to_radians(),
            joint_policy: JointLimitPolicy::Clamp,
            max_joint_speed: 1.0,
            stale_cycles: 3,
            following_error: Some(DEFAULT_FOLLOWING_ERROR_RAD),
            stability: Some(StabilityLimits::default()),
        }
    }
}

/// The default following-error limit of [`SafetyLimits::thesis_defaults`], rad: 2°.
///
/// The joints are checked against the command they had one period to follow. A servo
/// that follows is a fraction of a degree behind it: the tasks of `fixtures/tasks/` stay
/// below 0.6° on every simulated arm (the servo plant, the simulated PowerCube modules,
/// the 7-joint arm), so 2° leaves a margin of more than three. It is a quarter of what a
/// PowerCube itself allows (its `MaxDeltaPos`, 0.15 rad in `fixtures/modules/`), so a
/// blocked joint stops the cell, with the joint and its error named, before the module
/// faults. A blocked joint is found once the command has moved 2° past it: at once in a
/// fast move, after a few seconds in steady contact (`docs/reliability.md`). A cell
/// file's `[safety] following_error_deg` replaces it.
pub const DEFAULT_FOLLOWING_ERROR_RAD: f64 = 2.0 * core::f64::consts::PI / 180.0;

/// The verdict on one sensor reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorVerdict {
    /// A fresh, finite, in-limit wrench.
    Fresh(Vector6<f64>),
    /// No fresh sample this cycle (below the stale limit): command no motion.
    Hold,
}

/// The saturation stop of a sample whose status says saturated: the axis with the largest
/// reading relative to `capacity` (or in absolute value when there is none).
pub fn saturated(s: &WrenchSample, capacity: Option<&Vector6<f64>>) -> StopReason {
    let v = s.wrench.to_vector();
    let score = |i: usize| match capacity {
        Some(c) if c[i] > 0.0 => v[i].abs() / c[i],
        _ => v[i].abs(),
    };
    let axis = (0..6).fold(0, |b, i| if score(i) > score(b) { i } else { b });
    StopReason::SensorSaturated {
        axis,
        value: v[axis],
        limit: capacity.map_or(f64::NAN, |c| c[axis]),
    }
}

/// The safety supervisor. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct Supervisor {
    limits: SafetyLimits,
    stopped: Option<StopReason>,
    last_sequence: Option<u64>,
    stale: u32,
    clamped_cartesian: u64,
    clamped_joint: u64,
    contact_phase: bool,
    in_contact: bool,
    contact_losses: u32,
    contact_peak: f64,
    /// Contact seen in the current contact phase (the time-out runs only after it).
    contact_seen: bool,
    /// Fresh cycles out of contact in the contact phase since contact was seen.
    out_of_contact: u32,
    /// The controller's period, s ([`Supervisor::set_period`]).
    period_s: Option<f64>,
    /// The task's force reference along the normal ([`Supervisor::set_contact_reference`]).
    contact_reference: Option<f64>,
    force_swings: SwingMonitor,
    position_swings: [SwingMonitor; 3],
}

impl Supervisor {
    /// A running supervisor.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for non-positive speeds or `stale_cycles == 0`.
    pub fn new(limits: SafetyLimits) -> Result<Self, ControlError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let valid = pos(limits.max_linear_speed)
            && pos(limits.max_angular_speed)
            && pos(limits.max_joint_speed)
            && limits.stale_cycles > 0
            && limits.wrench.iter().all(|x| *x > 0.0)
            && limits.joint_margin >= 0.0
            && limits.stability.is_none_or(|s| {
                pos(s.touch_n)
                    && s.release_n >= 0.0
                    && s.release_n < s.touch_n
                    && s.max_contact_losses >= 1
                    && pos(s.force_band_n)
                    && pos(s.position_band_m)
                    && s.growing_swings >= 2
                    && s.growth > 1.0
                    && pos(s.min_force_swing_n)
                    && pos(s.min_position_swing_m)
                    && s.regain_contact_s > 0.0
            })
            && limits
                .following_error
                .is_none_or(|e| e > 0.0 && !e.is_nan());
        if !valid {
            return Err(ControlError::InvalidParameter {
                what: "safety limits",
                reason: "speeds and wrench limits must be > 0, stale_cycles >= 1, stability thresholds > 0 (release < touch, growth > 1, regain time > 0), following error > 0",
            });
        }
        Ok(Self {
            limits,
            stopped: None,
            last_sequence: None,
            stale: 0,
            clamped_cartesian: 0,
            clamped_joint: 0,
            contact_phase: false,
            in_contact: false,
            contact_losses: 0,
            contact_peak: 0.0,
            contact_seen: false,
            out_of_contact: 0,
            period_s: None,
            contact_reference: None,
            force_swings: SwingMonitor::default(),
            position_swings: [SwingMonitor::default(); 3],
        })
    }

    /// The limits.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// Why the supervisor stopped, if it did.
    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }

    /// Latches a stop (the first reason is kept) and returns the latched reason.
    pub fn stop(&mut self, reason: StopReason) -> StopReason {
        if self.stopped.is_none() {
            tracing::warn!(reason = %reason, "safe stop");
            self.stopped = Some(reason);
        }
        self.stopped.unwrap_or(reason)
    }

    /// Clears a stop (after the operator acknowledged it).
    pub fn reset(&mut self) {
        self.stopped = None;
        self.stale = 0;
        self.last_sequence = None;
        self.in_contact = false;
        self.contact_losses = 0;
        self.contact_peak = 0.0;
        self.contact_seen = false;
        self.out_of_contact = 0;
        self.force_swings = SwingMonitor::default();
        self.position_swings = [SwingMonitor::default(); 3];
    }

    /// Says whether the task is in its contact phase (a force-controlled axis along the
    /// contact normal, after the first contact): losses of contact count only then.
    pub fn set_contact_phase(&mut self, on: bool) {
        if !on {
            self.contact_seen = false;
            self.out_of_contact = 0;
        }
        self.contact_phase = on;
    }

    /// Says what force the task asks for along the contact normal now, N (the force
    /// law's reference): the contact time-out ([`StabilityLimits::regain_contact_s`]) runs
    /// only while it is at least [`StabilityLimits::touch_n`] — at a smaller reference (the
    /// trough of a tracked profile, a phase that lets go) being out of contact is what the
    /// task asks for. Never set: every contact phase counts.
    pub fn set_contact_reference(&mut self, reference_n: f64) {
        self.contact_reference = Some(reference_n);
    }

    /// Sets the period of the cycles [`Supervisor::observe`] sees, s (the controllers set
    /// their own): the contact time-out ([`StabilityLimits::regain_contact_s`]) counts
    /// cycles of it. A non-positive or non-finite period switches the time-out off.
    pub fn set_period(&mut self, dt: f64) {
        self.period_s = (dt.is_finite() && dt > 0.0).then_some(dt);
    }

    /// Losses of contact counted in the contact phase so far.
    pub fn contact_losses(&self) -> u32 {
        self.contact_losses
    }

    /// Watches the motion of one fresh cycle ([`StabilityLimits`]): the processed wrench
    /// and the commanded tool position. Does nothing when [`SafetyLimits::stability`] is
    /// `None`.
    ///
    /// # Errors
    /// [`StopReason::ContactLost`], [`StopReason::Oscillation`] (latched).
    pub fn observe(
        &mut self,
        wrench: &Vector6<f64>,
        position: &Vector3<f64>,
    ) -> Result<(), StopReason> {
        if let Some(r) = self.stopped {
            return Err(r);
        }
        let Some(st) = self.limits.stability else {
            return Ok(());
        };
        let f = wrench.fixed_rows::<3>(0).norm();
        if !f.is_finite() {
            return Err(self.stop(StopReason::NonFinite { what: "wrench" }));
        }
        if self.in_contact {
            self.contact_peak = self.contact_peak.max(f);
            if f < st.release_n {
                self.in_contact = false;
                if self.contact_phase {
                    self.contact_losses += 1;
                    if self.contact_losses >= st.max_contact_losses {
                        return Err(self.stop(StopReason::ContactLost {
                            losses: self.contact_losses,
                            limit: st.max_contact_losses,
                            peak: self.contact_peak,
                        }));
                    }
                }
            }
        } else if f > st.touch_n {
            self.in_contact = true;
            self.contact_peak = self.contact_peak.max(f);
        }
        let demanded = self.contact_phase && self.contact_reference.is_none_or(|r| r >= st.touch_n);
        if !demanded {
            self.contact_seen = false;
            self.out_of_contact = 0;
        } else if self.in_contact {
            self.contact_seen = true;
            self.out_of_contact = 0;
        } else if self.contact_seen {
            self.out_of_contact = self.out_of_contact.saturating_add(1);
            if let Some(dt) = self.period_s {
                let after_s = f64::from(self.out_of_contact) * dt;
                if after_s > st.regain_contact_s {
                    return Err(self.stop(StopReason::ContactNotRegained {
                        after_s,
                        limit_s: st.regain_contact_s,
                        peak: self.contact_peak,
                    }));
                }
            }
        }
        if let Some((swing, n)) = self.force_swings.push(f, st.force_band_n, st.growth)
            && n >= st.growing_swings
            && swing >= st.min_force_swing_n
        {
            return Err(self.stop(StopReason::Oscillation {
                axis: 6,
                value: swing,
                limit: st.min_force_swing_n,
                swings: n,
            }));
        }
        for axis in 0..3 {
            if let Some((swing, n)) =
                self.position_swings[axis].push(position[axis], st.position_band_m, st.growth)
                && n >= st.growing_swings
                && swing >= st.min_position_swing_m
            {
                return Err(self.stop(StopReason::Oscillation {
                    axis,
                    value: swing,
                    limit: st.min_position_swing_m,
                    swings: n,
                }));
            }
        }
        Ok(())
    }

    /// Cartesian commands scaled down by the speed limits so far.
    pub fn clamped_cartesian_commands(&self) -> u64 {
        self.clamped_cartesian
    }

    /// Joint commands clamped at a limit or scaled by the joint speed limit so far.
    pub fn clamped_joint_commands(&self) -> u64 {
        self.clamped_joint
    }

    fn stale_tick(&mut self) -> Result<SensorVerdict, StopReason> {
        self.stale += 1;
        if self.stale >= self.limits.stale_cycles {
            return Err(self.stop(StopReason::StaleSensor { cycles: self.stale }));
        }
        Ok(SensorVerdict::Hold)
    }

    /// Judges one **raw** sensor reading (before any processing): a driver error, a
    /// repeated sequence number (stale), a non-finite component, or a wrench beyond the
    /// limits. Timeouts and stale reads count toward [`SafetyLimits::stale_cycles`]; any
    /// other error stops at once.
    ///
    /// # Errors
    /// The latched [`StopReason`].
    pub fn check_raw(&mut self, raw: Result<&WrenchSample, ErrorKind>) -> Result<(), StopReason> {
        if let Some(r) = self.stopped {
            return Err(r);
        }
        match raw {
            Err(ErrorKind::Timeout | ErrorKind::Stale) => self.stale_tick().map(|_| ()),
            Err(ErrorKind::Saturated) => Err(self.stop(StopReason::SensorSaturated {
                axis: 6,
                value: f64::NAN,
                limit: f64::NAN,
            })),
            Err(k) => Err(self.stop(StopReason::SensorFault(k))),
            Ok(s) => {
                if !s.wrench.to_vector().iter().all(|x| x.is_finite()) {
                    return Err(self.stop(StopReason::NonFinite { what: "wrench" }));
                }
                if s.status.contains(StatusFlags::SATURATED) {
                    return Err(self.stop(saturated(s, None)));
                }
                if s.status.is_error() {
                    return Err(self.stop(StopReason::SensorFault(ErrorKind::DeviceFault)));
                }
                Ok(())
            }
        }
    }

    /// Judges the processed wrench of a sample that passed [`Supervisor::check_raw`]:
    /// staleness by sequence number and the wrench limits.
    ///
    /// # Errors
    /// The latched [`StopReason`].
    pub fn check_wrench(
        &mut self,
        sequence: u64,
        wrench: &Vector6<f64>,
    ) -> Result<SensorVerdict, StopReason> {
        if let Some(r) = self.stopped {
            return Err(r);
        }
        if !wrench.iter().all(|x| x.is_finite()) {
            return Err(self.stop(StopReason::NonFinite { what: "wrench" }));
        }
        for axis in 0..6 {
            if wrench[axis].abs() > self.limits.wrench[axis] {
                return Err(self.stop(StopReason::ForceLimit {
                    axis,
                    value: wrench[axis],
                    limit: self.limits.wrench[axis],
                }));
            }
        }
        if self.last_sequence.is_some_and(|l| sequence <= l) {
            return self.stale_tick();
        }
        self.last_sequence = Some(sequence);
        self.stale = 0;
        Ok(SensorVerdict::Fresh(*wrench))
    }

    /// Applies the Cartesian limits to `du` (this cycle's displacement at period `dt`)
    /// from the commanded `pose`: scales it down to the speed limits (a rate limit, not a
    /// stop), and stops if the resulting position leaves the workspace box.
    ///
    /// # Errors
    /// [`StopReason::NonFinite`], [`StopReason::Workspace`].
    pub fn limit_cartesian(
        &mut self,
        du: &mut Vector6<f64>,
        pose: &Pose,
        dt: f64,
    ) -> Result<(), StopReason> {
        if let Some(r) = self.stopped {
            return Err(r);
        }
        if !du.iter().all(|x| x.is_finite()) {
            return Err(self.stop(StopReason::NonFinite { what: "Δu" }));
        }
        let lin = du.fixed_rows::<3>(0).norm();
        let ang = du.fixed_rows::<3>(3).norm();
        let s_lin = (self.limits.max_linear_speed * dt / lin).min(1.0);
        let s_ang = (self.limits.max_angular_speed * dt / ang).min(1.0);
        let s = if lin > 0.0 { s_lin } else { 1.0 }.min(if ang > 0.0 { s_ang } else { 1.0 });
        if s < 1.0 {
            *du *= s;
            self.clamped_cartesian += 1;
        }
        if let Some((lo, hi)) = self.limits.workspace {
            let p = pose.translation + Vector3::new(du[0], du[1], du[2]);
            if let Some(reason) = outside_workspace(&p, &lo, &hi) {
                return Err(self.stop(reason));
            }
        }
        Ok(())
    }

    /// Applies the joint limits to the next joint command `q_next` (from `q_now`, at period
    /// `dt`): the step is scaled down to the joint speed limit, then each joint beyond
    /// `[lower + margin, upper − margin]` is clamped ([`JointLimitPolicy::Clamp`]) or
    /// stops the arm ([`JointLimitPolicy::Refuse`]).
    ///
    /// # Errors
    /// [`StopReason::NonFinite`], [`StopReason::JointLimit`].
    pub fn limit_joints(
        &mut self,
        q_now: &[f64],
        q_next: &mut [f64],
        dt: f64,
    ) -> Result<(), StopReason> {
        if let Some(r) = self.stopped {
            return Err(r);
        }
        if !q_next.iter().all(|x| x.is_finite()) {
            return Err(self.stop(StopReason::NonFinite { what: "Δq" }));
        }
        let max_step = self.limits.max_joint_speed * dt;
        let worst = q_now
            .iter()
            .zip(q_next.iter())
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, f64::max);
        if worst > max_step {
            let s = max_step / worst;
            for (b, a) in q_next.iter_mut().zip(q_now) {
                *b = a + (*b - a) * s;
            }
            self.clamped_joint += 1;
        }
        let m = self.limits.joint_margin;
        for (i, v) in q_next.iter_mut().enumerate() {
            let Some(&(lo, hi)) = self.limits.joint_limits.get(i) else {
                continue;
            };
            let (lo, hi) = (lo + m, hi - m);
            if *v < lo || *v > hi {
                match self.limits.joint_policy {
                    JointLimitPolicy::Clamp => {
                        *v = v.clamp(lo, hi);
                        self.clamped_joint += 1;
                    }
                    JointLimitPolicy::Refuse => {
                        let limit = if *v < lo { lo } else { hi };
                        return Err(self.stop(StopReason::JointLimit {
                            joint: i,
                            value: *v,
                            limit,
                        }));
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks the measured joints against the last command (following error) and for
    /// finiteness.
    ///
    /// # Errors
    /// [`StopReason::NonFinite`], [`StopReason::FollowingError`].
    pub fn check_joints(&mut self, measured: &[f64], commanded: &[f64]) -> Result<(), StopReason> {
        if let Some(r) = self.stopped {
            return Err(r);
        }
        if !measured.iter().all(|x| x.is_finite()) {
            return Err(self.stop(StopReason::NonFinite {
                what: "joint state",
            }));
        }
        if let Some(limit) = self.limits.following_error {
            for (i, (m, c)) in measured.iter().zip(commanded).enumerate() {
                if (m - c).abs() > limit {
                    return Err(self.stop(StopReason::FollowingError {
                        joint: i,
                        error: m - c,
                        limit,
                    }));
                }
            }
        }
        Ok(())
    }
}

/// [`StopReason::Workspace`] when `p` is outside the box `lo..hi` (m, base frame): the
/// first axis out and the face it crossed.
pub(crate) fn outside_workspace(
    p: &Vector3<f64>,
    lo: &Vector3<f64>,
    hi: &Vector3<f64>,
) -> Option<StopReason> {
    (0..3).find_map(|k| {
        let limit = if p[k] < lo[k] {
            lo[k]
        } else if p[k] > hi[k] {
            hi[k]
        } else {
            return None;
        };
        Some(StopReason::Workspace {
            position: [p.x, p.y, p.z],
            axis: k,
            limit,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_math::Wrench;

    fn sup() -> Supervisor {
        let mut l = SafetyLimits::thesis_defaults(vec![(-1.0, 1.0); 2]);
        l.stale_cycles = 2;
        Supervisor::new(l).unwrap()
    }

    #[test]
    fn stale_samples_stop_after_the_configured_cycles() {
        let mut s = sup();
        let w = Vector6::zeros();
        assert!(matches!(s.check_wrench(1, &w), Ok(SensorVerdict::Fresh(_))));
        assert_eq!(s.check_wrench(1, &w), Ok(SensorVerdict::Hold));
        assert_eq!(
            s.check_wrench(1, &w),
            Err(StopReason::StaleSensor { cycles: 2 })
        );
        // Latched.
        assert!(s.check_wrench(5, &w).is_err());
        s.reset();
        assert!(s.check_wrench(6, &w).is_ok());
    }

    #[test]
    fn force_nan_and_faults_stop_with_their_reason() {
        let mut s = sup();
        let big = Vector6::new(0.0, 0.0, 2000.0, 0.0, 0.0, 0.0);
        assert!(matches!(
            s.check_wrench(1, &big),
            Err(StopReason::ForceLimit { axis: 2, .. })
        ));
        let mut s = sup();
        let nan = WrenchSample::new(Wrench::from_vector(&Vector6::repeat(f64::NAN)), 1);
        assert_eq!(
            s.check_raw(Ok(&nan)),
            Err(StopReason::NonFinite { what: "wrench" })
        );
        let mut s = sup();
        assert_eq!(
            s.check_raw(Err(ErrorKind::DeviceFault)),
            Err(StopReason::SensorFault(ErrorKind::DeviceFault))
        );
        assert_eq!(s.stopped().map(|r| r.code()), Some("sensor-fault"));
    }

    #[test]
    fn contact_not_regained_in_time_stops_and_other_phases_do_not_count() {
        let p = Vector3::zeros();
        let w = |f: f64| Vector6::new(0.0, 0.0, f, 0.0, 0.0, 0.0);
        let run = |s: &mut Supervisor, f: f64, n: u32| -> Result<(), StopReason> {
            for _ in 0..n {
                s.observe(&w(f), &p)?;
            }
            Ok(())
        };
        // Many losses allowed: only the time-out stops here.
        let sup = || {
            let mut l = SafetyLimits::thesis_defaults(vec![]);
            if let Some(st) = l.stability.as_mut() {
                st.max_contact_losses = 100;
            }
            Supervisor::new(l).unwrap()
        };
        let mut s = sup();
        s.set_period(0.1);
        s.set_contact_phase(true);
        s.set_contact_reference(20.0);
        run(&mut s, 20.0, 5).unwrap();
        // Out of contact for 0.5 s: still allowed; the 6th cycle (0.6 s) stops.
        run(&mut s, 0.0, 5).unwrap();
        let r = run(&mut s, 0.0, 1).unwrap_err();
        assert_eq!(r.code(), "contact-lost");
        let d = r.detail();
        assert_eq!(d.axis, "contact");
        assert!(
            (d.value - 0.6).abs() < 1e-9 && (d.limit - 0.5).abs() < 1e-12,
            "{d:?}"
        );

        // Regained in time: the time restarts.
        let mut s = sup();
        s.set_period(0.1);
        s.set_contact_phase(true);
        run(&mut s, 20.0, 2).unwrap();
        run(&mut s, 0.0, 4).unwrap();
        run(&mut s, 20.0, 1).unwrap();
        run(&mut s, 0.0, 4).unwrap();
        // Outside the contact phase, or at a reference below the touch force, out of
        // contact is what the task asks for.
        s.set_contact_phase(false);
        run(&mut s, 0.0, 20).unwrap();
        s.set_contact_phase(true);
        run(&mut s, 20.0, 1).unwrap();
        s.set_contact_reference(2.0);
        run(&mut s, 0.0, 20).unwrap();
        // Contact must be seen again before the time runs.
        s.set_contact_reference(20.0);
        run(&mut s, 0.0, 20).unwrap();
        // Without a period the time-out is off (losses still count).
        let mut s = sup();
        s.set_contact_phase(true);
        run(&mut s, 20.0, 1).unwrap();
        run(&mut s, 0.0, 50).unwrap();
    }

    #[test]
    fn the_default_following_error_limit_stops_a_joint_that_does_not_follow() {
        let mut s = sup();
        assert_eq!(
            s.limits().following_error,
            Some(DEFAULT_FOLLOWING_ERROR_RAD)
        );
        let lim = DEFAULT_FOLLOWING_ERROR_RAD;
        s.check_joints(&[0.0, 0.5 * lim], &[0.0, 0.0]).unwrap();
        assert_eq!(
            s.check_joints(&[0.0, 0.0], &[0.0, 1.5 * lim]),
            Err(StopReason::FollowingError {
                joint: 1,
                error: -1.5 * lim,
                limit: lim
            })
        );
        let mut l = SafetyLimits::thesis_defaults(vec![]);
        l.following_error = Some(0.0);
        assert!(Supervisor::new(l).is_err());
    }

    #[test]
    fn joint_limits_clamp_or_refuse() {
        let mut s = sup();
        let mut q = [0.5, 2.0];
        s.limit_joints(&[0.5, 0.99], &mut q, 1.0).unwrap();
        assert!((q[1] - (1.0 - 1f64.to_radians())).abs() < 1e-12);
        let mut l = SafetyLimits::thesis_defaults(vec![(-1.0, 1.0); 2]);
        l.joint_policy = JointLimitPolicy::Refuse;
        let mut s = Supervisor::new(l).unwrap();
        let mut q = [0.5, 1.2];
        assert!(matches!(
            s.limit_joints(&[0.5, 0.99], &mut q, 1.0),
            Err(StopReason::JointLimit { joint: 1, .. })
        ));
    }

    #[test]
    fn cartesian_speed_is_rate_limited_and_workspace_stops() {
        let mut s = sup();
        let mut du = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        s.limit_cartesian(&mut du, &Pose::IDENTITY, 0.01).unwrap();
        assert!((du[0] - 0.05 * 0.01).abs() < 1e-15);
        let mut l = SafetyLimits::thesis_defaults(vec![]);
        l.workspace = Some((Vector3::repeat(-0.1), Vector3::repeat(0.1)));
        let mut s = Supervisor::new(l).unwrap();
        let mut du = Vector6::new(1e-4, 0.0, 0.0, 0.0, 0.0, 0.0);
        let edge = Pose::from_translation(Vector3::new(0.1, 0.0, 0.0));
        let r = s.limit_cartesian(&mut du, &edge, 0.01).unwrap_err();
        assert!(matches!(r, StopReason::Workspace { axis: 0, .. }), "{r:?}");
        // The stop names the axis, the commanded position and the face it crossed.
        let d = r.detail();
        assert_eq!(d.axis, "x");
        assert!(
            (d.value - (0.1 + 1e-4)).abs() < 1e-12 && d.limit == 0.1,
            "{d:?}"
        );
    }
}
