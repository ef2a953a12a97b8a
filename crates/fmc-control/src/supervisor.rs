//! The safety supervisor around any controller: every check either passes, limits the
//! command (documented per check) or latches a safe stop with a typed [`StopReason`].

use core::fmt;

use fmc_devices::{ErrorKind, WrenchSample};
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
    /// The sensor reported saturation.
    SensorSaturated,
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
    },
    /// A joint command reached its limit and the policy is [`JointLimitPolicy::Refuse`].
    JointLimit {
        /// Joint index (0-based).
        joint: usize,
        /// The commanded value, rad.
        value: f64,
    },
    /// Measured and commanded joints differ by more than the following-error limit.
    FollowingError {
        /// Joint index.
        joint: usize,
        /// The error, rad.
        error: f64,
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
            Self::SensorSaturated => f.write_str("sensor saturated"),
            Self::NonFinite { what } => write!(f, "non-finite {what}"),
            Self::StaleSensor { cycles } => write!(f, "stale sensor for {cycles} cycles"),
            Self::SensorFault(k) => write!(f, "sensor fault: {k}"),
            Self::ArmFault(k) => write!(f, "arm fault: {k}"),
            Self::Workspace { position } => write!(f, "workspace limit at {position:?}"),
            Self::JointLimit { joint, value } => {
                write!(f, "joint {joint} limit (commanded {value:.4} rad)")
            }
            Self::FollowingError { joint, error } => {
                write!(f, "following error on joint {joint}: {error:.4} rad")
            }
            Self::Resolution(e) => write!(f, "resolution: {e}"),
            Self::Requested => f.write_str("stop requested"),
        }
    }
}

impl StopReason {
    /// A short stable identifier (`force-limit`, `stale-sensor`, ...) for reports.
    pub fn code(&self) -> &'static str {
        match self {
            Self::ForceLimit { .. } => "force-limit",
            Self::SensorSaturated => "sensor-saturated",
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
    /// Largest |measured − commanded| joint error, rad (`None`: unchecked).
    pub following_error: Option<f64>,
}

impl SafetyLimits {
    /// Defaults for the thesis's testbed: the Gamma 30/100 capacity (150 / 150 / 300 lbf,
    /// 600 in-lb), 50 mm/s, 0.5 rad/s, no workspace box, the given joint limits with a
    /// 1° margin and [`JointLimitPolicy::Clamp`], 1 rad/s per joint, stop after 3 stale
    /// cycles.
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
            following_error: None,
        }
    }
}

/// The verdict on one sensor reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorVerdict {
    /// A fresh, finite, in-limit wrench.
    Fresh(Vector6<f64>),
    /// No fresh sample this cycle (below the stale limit): command no motion.
    Hold,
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
            && limits.joint_margin >= 0.0;
        if !valid {
            return Err(ControlError::InvalidParameter {
                what: "safety limits",
                reason: "speeds and wrench limits must be > 0, stale_cycles >= 1",
            });
        }
        Ok(Self {
            limits,
            stopped: None,
            last_sequence: None,
            stale: 0,
            clamped_cartesian: 0,
            clamped_joint: 0,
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
            Err(ErrorKind::Saturated) => Err(self.stop(StopReason::SensorSaturated)),
            Err(k) => Err(self.stop(StopReason::SensorFault(k))),
            Ok(s) => {
                if !s.wrench.to_vector().iter().all(|x| x.is_finite()) {
                    return Err(self.stop(StopReason::NonFinite { what: "wrench" }));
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
            if (0..3).any(|i| p[i] < lo[i] || p[i] > hi[i]) {
                return Err(self.stop(StopReason::Workspace {
                    position: [p.x, p.y, p.z],
                }));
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
                        return Err(self.stop(StopReason::JointLimit {
                            joint: i,
                            value: *v,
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
                    }));
                }
            }
        }
        Ok(())
    }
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
        assert!(matches!(
            s.limit_cartesian(&mut du, &edge, 0.01),
            Err(StopReason::Workspace { .. })
        ));
    }
}
