//! The current–torque map of a PowerCube module (thesis section 3.1.1.1).
//!
//! **Rig.** A bar of length `L` and mass `m_b` on the module output, a weight `m_w` at its
//! end. With `θ` the angle of the bar from the downward vertical (the reported position
//! minus [`CurrentTorquePlan::vertical_at`]), gravity holds the output with
//!
//! `τ_g(θ) = (m_b L / 2 + m_w L) g · sin θ`            (statics of the bar and weight)
//!
//! and a current `i` settles the bar quasi-statically where the motor torque balances it,
//! within the friction band (the up/down sweep shows that band as hysteresis). The map
//! fitted to the settled points is the thesis's piecewise-linear one:
//!
//! `τ(i) = k · sgn i · max(|i| − i₀, 0)`  (dead band `i₀`, slope `k`, offset `−k i₀`).
//!
//! **Interface.** The procedure runs on any [`JointModule`] whose *effort is the motor
//! current in amperes* — the trait has no current mode of its own, so the caller opens the
//! module with a unit map (a PowerCube with `CurrentTorqueMap { dead_band: 0.0,
//! torque_per_amp: 1.0 }`: an effort command of `x` is `x` A, and the effort read is the
//! current). It waits on any [`Pacer`] (the bus's simulated time or the wall clock).
//!
//! **Result.** [`CurrentTorqueFit`]: dead band, slope, r², residuals and the up/down
//! hysteresis per current level. The map file the effort path loads is
//! `fmc_powercube::CurrentTorqueMapFile` (the driver crate owns the map; this crate
//! depends on the device traits only, so the caller — `fmc ident current-torque --out` —
//! writes the fit into it).
//!
//! **Plan.** [`CurrentTorqueRig::new`] checks the rig as given (largest angle, vertical,
//! angle noise); [`CurrentTorquePlan::for_module`] makes the plan from the module's MaxCur
//! and a [`PlanRequest`], the one call a front end needs.
//!
//! **Safety.** [`StaticLimits::for_module`] caps the static current at a third of the
//! module's MaxCur; [`CurrentTorquePlan::new`] refuses a plan whose largest current is above
//! the static limit (a third of the rated current, section 3.1.1.1.3) or whose torque
//! bound would lift the bar past its largest angle, before anything moves; during the run
//! a joint past that angle is halted.

use std::time::Duration;

use fmc_devices::{JointCommand, JointModule, Pacer};
use fmc_math::units::STANDARD_GRAVITY;
use serde::{Deserialize, Serialize};

use crate::error::{IdentError, device, non_negative, positive};

/// The bar and weight on the module output (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarLoad {
    bar_length_m: f64,
    bar_mass_kg: f64,
    weight_kg: f64,
}

impl BarLoad {
    /// A bar of `bar_length_m` (> 0) and `bar_mass_kg` (≥ 0) with `weight_kg` (≥ 0) at its
    /// end; the bar and weight together must weigh something.
    ///
    /// # Errors
    /// [`IdentError::InvalidValue`] for a non-finite, negative or zero value.
    pub fn new(bar_length_m: f64, bar_mass_kg: f64, weight_kg: f64) -> Result<Self, IdentError> {
        let l = positive("bar_length_m", bar_length_m)?;
        let mb = non_negative("bar_mass_kg", bar_mass_kg)?;
        let mw = non_negative("weight_kg", weight_kg)?;
        positive("bar_mass_kg + weight_kg", mb + mw)?;
        Ok(Self {
            bar_length_m: l,
            bar_mass_kg: mb,
            weight_kg: mw,
        })
    }

    /// `(m_b L / 2 + m_w L) g`, N·m: the torque with the bar horizontal.
    pub fn moment(&self) -> f64 {
        (self.bar_mass_kg * self.bar_length_m / 2.0 + self.weight_kg * self.bar_length_m)
            * STANDARD_GRAVITY
    }

    /// The gravity torque at `angle` rad from the downward vertical, N·m.
    pub fn torque_at(&self, angle: f64) -> f64 {
        self.moment() * angle.sin()
    }

    /// Bar length, m.
    pub fn bar_length_m(&self) -> f64 {
        self.bar_length_m
    }
    /// Bar mass, kg.
    pub fn bar_mass_kg(&self) -> f64 {
        self.bar_mass_kg
    }
    /// Weight at the end, kg.
    pub fn weight_kg(&self) -> f64 {
        self.weight_kg
    }
}

/// What the module may take while it is held still (section 3.1.1.1.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticLimits {
    /// The largest current while static, A.
    pub static_current_a: f64,
    /// An upper bound of the slope `k` (N·m/A, e.g. the data sheet's torque constant × gear
    /// ratio with a margin); `None`: no torque check before the run (the angle guard still
    /// halts the joint).
    pub slope_bound_nm_per_a: Option<f64>,
    /// The largest angle of the bar from vertical, rad (0 < · < π/2).
    pub max_angle_rad: f64,
}

impl StaticLimits {
    /// A third of the rated (rotating) current, as the thesis found (section 3.1.1.1.3),
    /// with a largest angle of 70°.
    pub fn from_rated_current(rated_current_a: f64) -> Self {
        Self {
            static_current_a: rated_current_a / 3.0,
            slope_bound_nm_per_a: None,
            max_angle_rad: 70f64.to_radians(),
        }
    }

    /// The limits of a module whose rated current (MaxCur) is `rated_current_a`: the
    /// static current `static_current_a` (`None`: a third of the rated current) may be
    /// lowered but never raised above that third (section 3.1.1.1.3).
    ///
    /// # Errors
    /// [`IdentError::StaticLimitAboveRated`] for a static current above a third of the
    /// rated one; [`IdentError::InvalidValue`] for a non-positive or non-finite value.
    pub fn for_module(
        rated_current_a: f64,
        static_current_a: Option<f64>,
        slope_bound_nm_per_a: Option<f64>,
        max_angle_rad: f64,
    ) -> Result<Self, IdentError> {
        let rated = positive("rated_current_a", rated_current_a)?;
        let cap = rated / 3.0;
        let static_a = match static_current_a {
            Some(i) => positive("static_current_a", i)?,
            None => cap,
        };
        // A relative tolerance: `MaxCur / 3` given back as the flag's value is not refused.
        if static_a > cap * (1.0 + 1e-9) {
            return Err(IdentError::StaticLimitAboveRated {
                static_current_a: static_a,
                max_current_a: rated,
                cap_a: cap,
            });
        }
        Ok(Self {
            static_current_a: static_a.min(cap),
            slope_bound_nm_per_a,
            max_angle_rad,
        })
    }
}

/// The rig of a run as given: the bar and weight, the largest angle, the reported
/// position of the downward vertical and the reading error of the angle (thesis
/// section 3.1.1.1), checked before anything moves ([`CurrentTorqueRig::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentTorqueRig {
    /// The bar and weight.
    pub load: BarLoad,
    /// Largest angle of the bar from vertical, rad (0 < · < π/2).
    pub max_angle_rad: f64,
    /// Reported position at which the bar hangs straight down, rad.
    pub vertical_at: f64,
    /// Standard deviation of the angle's reading error, rad (0: exact).
    pub angle_noise_rad: f64,
}

/// Why [`CurrentTorqueRig::new`] refused a rig.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RigError {
    /// The largest angle is not strictly between 0 and 90 degrees.
    #[error("largest angle {0} deg: expected 0 < angle < 90")]
    MaxAngle(f64),
    /// The reported position of the vertical is not finite.
    #[error("vertical position {0} rad: must be finite")]
    VerticalAt(f64),
    /// The angle noise is negative or not finite.
    #[error("angle noise {0} deg: expected a standard deviation >= 0")]
    AngleNoise(f64),
}

impl CurrentTorqueRig {
    /// The rig with `load`, largest angle `max_angle_deg` (0 < · < 90), the vertical at
    /// `vertical_at` rad and an angle reading error of `angle_noise_deg` (standard
    /// deviation ≥ 0; `None`: exact).
    ///
    /// # Errors
    /// [`RigError`], checked in that order: largest angle, vertical, noise.
    pub fn new(
        load: BarLoad,
        max_angle_deg: f64,
        vertical_at: f64,
        angle_noise_deg: Option<f64>,
    ) -> Result<Self, RigError> {
        if !(max_angle_deg.is_finite() && max_angle_deg > 0.0 && max_angle_deg < 90.0) {
            return Err(RigError::MaxAngle(max_angle_deg));
        }
        if !vertical_at.is_finite() {
            return Err(RigError::VerticalAt(vertical_at));
        }
        let angle_noise_rad = match angle_noise_deg {
            Some(d) if !(d.is_finite() && d >= 0.0) => return Err(RigError::AngleNoise(d)),
            Some(d) => d.to_radians(),
            None => 0.0,
        };
        Ok(Self {
            load,
            max_angle_rad: max_angle_deg.to_radians(),
            vertical_at,
            angle_noise_rad,
        })
    }
}

/// What a plan is made of besides the rig ([`CurrentTorquePlan::for_module`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRequest {
    /// The module's rated current (MaxCur), A.
    pub module_max_current_a: f64,
    /// Static current limit, A (`None`: a third of MaxCur, which is also its cap).
    pub static_current_a: Option<f64>,
    /// Upper bound of the slope, N·m/A (`None`: see `simulated_torque_ratio`).
    pub slope_bound_nm_per_a: Option<f64>,
    /// The module's torque ratio (PowerCube parameter 0x07), N·m/A, when the module is
    /// simulated (there it is the plant's slope): without a given slope bound, the bound
    /// is 1.25 × this. `None` on a real module (0x07 is not a torque constant there).
    pub simulated_torque_ratio: Option<f64>,
    /// The plan's largest current, A (`None`: the static limit).
    pub max_current_a: Option<f64>,
    /// Current steps from 0 to the largest current (and as many back).
    pub steps: usize,
}

impl PlanRequest {
    /// The slope bound the plan checks: the given one, else 1.25 × the simulated
    /// module's torque ratio, else none.
    pub fn slope_bound(&self) -> Option<f64> {
        self.slope_bound_nm_per_a
            .or(self.simulated_torque_ratio.map(|k| 1.25 * k))
    }
}

/// Why [`CurrentTorquePlan::for_module`] made no plan, by the stage that refused it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanRefused {
    /// The static limit ([`StaticLimits::for_module`]): a static current above a third
    /// of MaxCur, or a non-positive value.
    #[error(transparent)]
    StaticLimit(IdentError),
    /// A plan the rig cannot carry out ([`CurrentTorquePlan::new`]'s
    /// [`IdentError::ExceedsStaticLimit`] and [`IdentError::LoadTooLight`]).
    #[error(transparent)]
    Unsafe(IdentError),
    /// Another setting of the plan out of its range ([`CurrentTorquePlan::new`]'s
    /// [`IdentError::InvalidValue`], e.g. fewer than 4 steps).
    #[error(transparent)]
    Setting(IdentError),
}

/// How the procedure decides that the bar has settled after a current step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// Interval between reads.
    pub poll: Duration,
    /// `|velocity|` below this counts as still, rad/s.
    pub still_velocity: f64,
    /// Consecutive still reads needed (and then averaged for the angle).
    pub still_reads: usize,
    /// Longest wait at one step.
    pub timeout: Duration,
}

impl Default for Settle {
    fn default() -> Self {
        Self {
            poll: Duration::from_millis(20),
            still_velocity: 2e-3,
            still_reads: 10,
            timeout: Duration::from_secs(20),
        }
    }
}

/// A checked current–torque plan: the current steps up, then back down.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentTorquePlan {
    load: BarLoad,
    limits: StaticLimits,
    currents: Vec<f64>,
    max_current_a: f64,
    settle: Settle,
    /// Reported position (rad) at which the bar hangs straight down.
    pub vertical_at: f64,
}

impl CurrentTorquePlan {
    /// Steps of `max_current_a / steps` from 0 up to `max_current_a` and back to 0.
    ///
    /// # Errors
    /// [`IdentError::ExceedsStaticLimit`] if `max_current_a` is above the static limit;
    /// [`IdentError::LoadTooLight`] if the slope bound × `max_current_a` is more than the
    /// bar holds at `max_angle_rad`; [`IdentError::InvalidValue`] for bad settings
    /// (`steps` < 4, non-positive values). Nothing moves before a plan exists.
    pub fn new(
        load: BarLoad,
        limits: StaticLimits,
        max_current_a: f64,
        steps: usize,
    ) -> Result<Self, IdentError> {
        let i_max = positive("max_current_a", max_current_a)?;
        let limit = positive("static_current_a", limits.static_current_a)?;
        let max_angle = positive("max_angle_rad", limits.max_angle_rad)?;
        if max_angle >= std::f64::consts::FRAC_PI_2 {
            return Err(IdentError::InvalidValue {
                what: "max_angle_rad",
                value: max_angle,
                reason: "must be below pi/2 (the bar would go over the top)",
            });
        }
        if steps < 4 {
            return Err(IdentError::InvalidValue {
                what: "steps",
                value: steps as f64,
                reason: "at least 4 steps are needed for a fit",
            });
        }
        if i_max > limit {
            return Err(IdentError::ExceedsStaticLimit {
                requested_a: i_max,
                limit_a: limit,
            });
        }
        if let Some(k) = limits.slope_bound_nm_per_a {
            let k = positive("slope_bound_nm_per_a", k)?;
            let holding = load.moment() * max_angle.sin();
            if k * i_max > holding {
                return Err(IdentError::LoadTooLight {
                    torque_nm: k * i_max,
                    holding_nm: holding,
                    max_angle_rad: max_angle,
                });
            }
        }
        let up = (0..=steps).map(|s| i_max * s as f64 / steps as f64);
        let down = (0..steps).rev().map(|s| i_max * s as f64 / steps as f64);
        Ok(Self {
            load,
            limits,
            currents: up.chain(down).collect(),
            max_current_a: i_max,
            settle: Settle::default(),
            vertical_at: 0.0,
        })
    }

    /// The plan of `request` on `rig`: the static limit of the module
    /// ([`StaticLimits::for_module`] with [`PlanRequest::slope_bound`] and the rig's
    /// largest angle), the largest current (default: that limit), the steps, and the
    /// rig's vertical.
    ///
    /// # Errors
    /// [`PlanRefused::StaticLimit`] with the errors of [`StaticLimits::for_module`],
    /// [`PlanRefused::Unsafe`] and [`PlanRefused::Setting`] with those of
    /// [`CurrentTorquePlan::new`]. Nothing moves before a plan exists.
    pub fn for_module(rig: &CurrentTorqueRig, request: &PlanRequest) -> Result<Self, PlanRefused> {
        let limits = StaticLimits::for_module(
            request.module_max_current_a,
            request.static_current_a,
            request.slope_bound(),
            rig.max_angle_rad,
        )
        .map_err(PlanRefused::StaticLimit)?;
        let max_current = request.max_current_a.unwrap_or(limits.static_current_a);
        let refused = |e| match e {
            IdentError::ExceedsStaticLimit { .. } | IdentError::LoadTooLight { .. } => {
                PlanRefused::Unsafe(e)
            }
            e => PlanRefused::Setting(e),
        };
        let mut plan = Self::new(rig.load, limits, max_current, request.steps).map_err(refused)?;
        plan.vertical_at = rig.vertical_at;
        Ok(plan)
    }

    /// The same plan with other settle criteria.
    pub fn with_settle(mut self, settle: Settle) -> Self {
        self.settle = settle;
        self
    }

    /// The currents in the order they are applied, A.
    pub fn currents(&self) -> &[f64] {
        &self.currents
    }

    /// The largest current of the plan, A (at most the static limit).
    pub fn max_current_a(&self) -> f64 {
        self.max_current_a
    }

    /// The load.
    pub fn load(&self) -> &BarLoad {
        &self.load
    }

    /// The limits.
    pub fn limits(&self) -> &StaticLimits {
        &self.limits
    }
}

/// Which way the current was going when a point was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sweep {
    /// Rising current.
    Up,
    /// Falling current.
    Down,
}

/// One settled point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurrentTorquePoint {
    /// The current applied, A.
    #[serde(rename = "current_A")]
    pub current_a: f64,
    /// The settled angle from vertical (mean of the still reads), rad.
    pub angle_rad: f64,
    /// The gravity torque at that angle, N·m.
    #[serde(rename = "torque_Nm")]
    pub torque_nm: f64,
    /// Up or down.
    pub sweep: Sweep,
}

/// Runs `plan` on `joint` (effort = current in A; see the module docs), waiting on
/// `pacer`, and returns the settled points; the joint is left at zero current.
///
/// # Errors
/// [`IdentError::AngleExceeded`] (the joint is halted), [`IdentError::NotSettled`],
/// [`IdentError::Device`].
pub fn run_current_torque<J, P>(
    joint: &mut J,
    pacer: &mut P,
    plan: &CurrentTorquePlan,
) -> Result<Vec<CurrentTorquePoint>, IdentError>
where
    J: JointModule,
    P: Pacer,
{
    let result = sweep(joint, pacer, plan);
    match &result {
        Ok(_) => {
            let zero = JointCommand::effort(0.0).map_err(|e| device("zero current", e))?;
            joint.command(zero).map_err(|e| device("zero current", e))?;
        }
        Err(_) => {
            let _ = joint.halt();
        }
    }
    result
}

fn sweep<J: JointModule, P: Pacer>(
    joint: &mut J,
    pacer: &mut P,
    plan: &CurrentTorquePlan,
) -> Result<Vec<CurrentTorquePoint>, IdentError> {
    let s = plan.settle;
    let top = plan.currents.len() / 2;
    let mut points = Vec::with_capacity(plan.currents.len());
    for (n, &i) in plan.currents.iter().enumerate() {
        let cmd = JointCommand::effort(i).map_err(|e| device("current step", e))?;
        joint.command(cmd).map_err(|e| device("current step", e))?;
        let start = pacer.now();
        let mut still = 0usize;
        let mut sum = 0.0;
        loop {
            let t = pacer.now() + s.poll;
            pacer.wait_until(t).map_err(|e| device("settle wait", e))?;
            let st = joint.state().map_err(|e| device("read angle", e))?;
            let angle = st.position - plan.vertical_at;
            if angle.abs() > plan.limits.max_angle_rad {
                return Err(IdentError::AngleExceeded {
                    angle_rad: angle,
                    current_a: i,
                    limit_rad: plan.limits.max_angle_rad,
                });
            }
            if st.velocity.abs() < s.still_velocity {
                still += 1;
                sum += angle;
            } else {
                still = 0;
                sum = 0.0;
            }
            if still >= s.still_reads {
                let angle = sum / still as f64;
                points.push(CurrentTorquePoint {
                    current_a: i,
                    angle_rad: angle,
                    torque_nm: plan.load.torque_at(angle),
                    sweep: if n <= top { Sweep::Up } else { Sweep::Down },
                });
                break;
            }
            if pacer.now().saturating_duration_since(start) > s.timeout {
                return Err(IdentError::NotSettled {
                    current_a: i,
                    timeout_s: s.timeout.as_secs_f64(),
                });
            }
        }
    }
    Ok(points)
}

/// The fitted map and its quality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurrentTorqueFit {
    /// Dead band `i₀`, A.
    #[serde(rename = "dead_band_A")]
    pub dead_band_a: f64,
    /// Slope `k`, N·m/A.
    #[serde(rename = "slope_Nm_per_A")]
    pub slope_nm_per_a: f64,
    /// Intercept of the linear part, `−k i₀`, N·m.
    #[serde(rename = "offset_Nm")]
    pub offset_nm: f64,
    /// Coefficient of determination of the piecewise-linear fit over every point.
    pub r2: f64,
    /// Root-mean-square residual, N·m.
    #[serde(rename = "rms_residual_Nm")]
    pub rms_residual_nm: f64,
    /// Residual of each point (measured − fitted), N·m, in the order of the points.
    #[serde(rename = "residuals_Nm")]
    pub residuals_nm: Vec<f64>,
    /// Mean of (down − up) torque at the currents both sweeps visited, N·m: the
    /// hysteresis (about twice the friction torque).
    #[serde(rename = "hysteresis_mean_Nm")]
    pub hysteresis_mean_nm: f64,
    /// Largest |down − up| at one current, N·m.
    #[serde(rename = "hysteresis_max_Nm")]
    pub hysteresis_max_nm: f64,
    /// The up/down difference at each current both sweeps visited, in rising current.
    #[serde(rename = "hysteresis_per_level")]
    pub hysteresis_per_level: Vec<HysteresisLevel>,
}

/// The up/down difference at one current level.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HysteresisLevel {
    /// The current, A.
    #[serde(rename = "current_A")]
    pub current_a: f64,
    /// Torque on the down sweep minus torque on the up sweep, N·m.
    #[serde(rename = "down_minus_up_Nm")]
    pub down_minus_up_nm: f64,
}

fn hinge_ssr(points: &[CurrentTorquePoint], i0: f64) -> (f64, f64) {
    let (mut hh, mut ht) = (0.0, 0.0);
    for p in points {
        let h = (p.current_a.abs() - i0).max(0.0) * p.current_a.signum();
        hh += h * h;
        ht += h * p.torque_nm;
    }
    if hh == 0.0 {
        return (0.0, f64::INFINITY);
    }
    let k = ht / hh;
    let ssr = points
        .iter()
        .map(|p| {
            let h = (p.current_a.abs() - i0).max(0.0) * p.current_a.signum();
            (p.torque_nm - k * h).powi(2)
        })
        .sum();
    (k, ssr)
}

/// Least-squares fit of `τ = k sgn i max(|i| − i₀, 0)` to `points`: for each `i₀` the
/// slope is linear least squares, and `i₀` minimises the residual (a grid over
/// [0, max |i|) refined by golden-section search).
///
/// # Errors
/// [`IdentError::Fit`] with fewer than 4 points or no torque above the dead band.
pub fn fit_current_torque(points: &[CurrentTorquePoint]) -> Result<CurrentTorqueFit, IdentError> {
    if points.len() < 4 {
        return Err(IdentError::Fit("at least 4 points are needed"));
    }
    let i_max = points.iter().map(|p| p.current_a.abs()).fold(0.0, f64::max);
    if i_max == 0.0 {
        return Err(IdentError::Fit("no current above zero"));
    }
    let n = 400;
    let mut best = (0.0, f64::INFINITY);
    for g in 0..n {
        let i0 = i_max * g as f64 / n as f64;
        let (_, ssr) = hinge_ssr(points, i0);
        if ssr < best.1 {
            best = (i0, ssr);
        }
    }
    let h = i_max / n as f64;
    let (mut a, mut b) = ((best.0 - h).max(0.0), (best.0 + h).min(i_max));
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..60 {
        let c = b - phi * (b - a);
        let d = a + phi * (b - a);
        if hinge_ssr(points, c).1 < hinge_ssr(points, d).1 {
            b = d;
        } else {
            a = c;
        }
    }
    let i0 = (a + b) / 2.0;
    let (k, ssr) = hinge_ssr(points, i0);
    if !(k.is_finite() && k > 0.0) {
        return Err(IdentError::Fit("no torque above the dead band"));
    }
    let mean = points.iter().map(|p| p.torque_nm).sum::<f64>() / points.len() as f64;
    let sst: f64 = points.iter().map(|p| (p.torque_nm - mean).powi(2)).sum();
    let residuals: Vec<f64> = points
        .iter()
        .map(|p| {
            let h = (p.current_a.abs() - i0).max(0.0) * p.current_a.signum();
            p.torque_nm - k * h
        })
        .collect();
    let (mut hsum, mut hmax, mut hn) = (0.0, 0.0f64, 0usize);
    let mut levels = Vec::new();
    for up in points.iter().filter(|p| p.sweep == Sweep::Up) {
        if let Some(down) = points
            .iter()
            .find(|p| p.sweep == Sweep::Down && (p.current_a - up.current_a).abs() < 1e-9)
        {
            let d = down.torque_nm - up.torque_nm;
            hsum += d;
            hmax = hmax.max(d.abs());
            hn += 1;
            levels.push(HysteresisLevel {
                current_a: up.current_a,
                down_minus_up_nm: d,
            });
        }
    }
    Ok(CurrentTorqueFit {
        dead_band_a: i0,
        slope_nm_per_a: k,
        offset_nm: -k * i0,
        r2: if sst > 0.0 { 1.0 - ssr / sst } else { 0.0 },
        rms_residual_nm: (ssr / points.len() as f64).sqrt(),
        residuals_nm: residuals,
        hysteresis_mean_nm: if hn > 0 { hsum / hn as f64 } else { 0.0 },
        hysteresis_max_nm: hmax,
        hysteresis_per_level: levels,
    })
}

/// A current–torque identification as a report (`fmc/ident-current-torque/v1`'s keys,
/// a unit in each numeric one): the module it ran on, the bar's moment, the plan's
/// limits, the settled points and their fit. Displays as the text report: the points
/// with their residuals, then the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurrentTorqueReport {
    /// The module's address on its bus.
    pub module: u8,
    /// The module's serial number.
    pub serial: u32,
    /// Its firmware version (four hexadecimal digits in the report).
    #[serde(serialize_with = "hex4")]
    pub firmware: u16,
    /// The module's rated current (MaxCur), A.
    #[serde(rename = "module_max_current_A")]
    pub module_max_current_a: f64,
    /// The plan's largest current, A.
    #[serde(rename = "plan_max_current_A")]
    pub plan_max_current_a: f64,
    /// The static current limit, A (thesis 3.1.1.1.3).
    #[serde(rename = "static_current_A")]
    pub static_current_a: f64,
    /// The bar and weight's moment, N·m ([`BarLoad::moment`]).
    #[serde(rename = "moment_Nm")]
    pub moment_nm: f64,
    /// The reading noise added to a simulated module's angles, degrees.
    pub sim_angle_noise_deg: Option<f64>,
    /// The settled points.
    pub points: Vec<CurrentTorquePoint>,
    /// Their fit.
    #[serde(flatten)]
    pub fit: CurrentTorqueFit,
    /// Where the fitted map was written.
    pub map_file: Option<String>,
}

fn hex4<S: serde::Serializer>(v: &u16, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{v:04x}"))
}

impl CurrentTorqueReport {
    /// The report of `plan`'s run on the module at address `module` (serial, firmware
    /// version, rated current MaxCur in A), with the fit of its settled `points`
    /// ([`fit_current_torque`]); no angle noise and no map file recorded.
    ///
    /// # Errors
    /// As [`fit_current_torque`].
    pub fn new(
        module: u8,
        serial: u32,
        firmware: u16,
        module_max_current_a: f64,
        plan: &CurrentTorquePlan,
        points: Vec<CurrentTorquePoint>,
    ) -> Result<Self, IdentError> {
        Ok(Self {
            module,
            serial,
            firmware,
            module_max_current_a,
            plan_max_current_a: plan.max_current_a(),
            static_current_a: plan.limits().static_current_a,
            moment_nm: plan.load().moment(),
            sim_angle_noise_deg: None,
            fit: fit_current_torque(&points)?,
            points,
            map_file: None,
        })
    }
}

impl std::fmt::Display for CurrentTorqueReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let fit = &self.fit;
        writeln!(
            f,
            "module {}: bar moment {:.3} N*m",
            self.module, self.moment_nm
        )?;
        writeln!(f, "  current A   angle deg   torque N*m   sweep   residual")?;
        for (p, res) in self.points.iter().zip(&fit.residuals_nm) {
            let sweep = match p.sweep {
                Sweep::Up => "up",
                Sweep::Down => "down",
            };
            writeln!(
                f,
                "  {:9.3}   {:9.3}   {:10.3}   {sweep:5}   {res:+.3}",
                p.current_a,
                p.angle_rad.to_degrees(),
                p.torque_nm,
            )?;
        }
        writeln!(
            f,
            "dead band {:.4} A, slope {:.4} N*m/A, offset {:.4} N*m, r2 {:.4}, hysteresis \
             mean {:.3} N*m (max {:.3})",
            fit.dead_band_a,
            fit.slope_nm_per_a,
            fit.offset_nm,
            fit.r2,
            fit.hysteresis_mean_nm,
            fit.hysteresis_max_nm
        )?;
        if let Some(p) = &self.map_file {
            writeln!(f, "map written to {p}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod report_tests {
    use super::*;

    fn report() -> CurrentTorqueReport {
        // A map with dead band 0.5 A and slope 4 N·m/A, swept up and down.
        let mut points = Vec::new();
        for (k, sweep) in [(0..=10).collect::<Vec<_>>(), (0..10).rev().collect()]
            .into_iter()
            .zip([Sweep::Up, Sweep::Down])
        {
            for s in k {
                let i = 0.2 * f64::from(s);
                let hyst = if sweep == Sweep::Down { 0.05 } else { 0.0 };
                let torque_nm = 4.0 * (i - 0.5).max(0.0) + hyst;
                points.push(CurrentTorquePoint {
                    current_a: i,
                    angle_rad: 0.1 * i,
                    torque_nm,
                    sweep,
                });
            }
        }
        let fit = fit_current_torque(&points).expect("fit");
        CurrentTorqueReport {
            module: 3,
            serial: 90_003,
            firmware: 0x3511,
            module_max_current_a: 6.0,
            plan_max_current_a: 2.0,
            static_current_a: 2.0,
            moment_nm: 14.1,
            sim_angle_noise_deg: None,
            points,
            fit,
            map_file: Some("map.toml".into()),
        }
    }

    #[test]
    fn the_plan_keeps_its_largest_current() {
        let load = BarLoad::new(0.6, 0.8, 2.0).expect("load");
        let limits =
            StaticLimits::for_module(6.0, None, Some(5.0), 70f64.to_radians()).expect("limits");
        let plan = CurrentTorquePlan::new(load, limits, 1.5, 10).expect("plan");
        assert_eq!(plan.max_current_a(), 1.5);
        assert_eq!(plan.limits().static_current_a, 2.0);
        let top = plan.currents().iter().copied().fold(0.0, f64::max);
        assert_eq!(top, plan.max_current_a());
    }

    fn rig() -> CurrentTorqueRig {
        let load = BarLoad::new(0.6, 0.8, 2.0).expect("load");
        CurrentTorqueRig::new(load, 70.0, 0.25, Some(0.5)).expect("rig")
    }

    fn request() -> PlanRequest {
        PlanRequest {
            module_max_current_a: 6.0,
            static_current_a: None,
            slope_bound_nm_per_a: None,
            simulated_torque_ratio: None,
            max_current_a: None,
            steps: 20,
        }
    }

    #[test]
    fn the_rig_is_checked_in_order_angle_vertical_noise() {
        let load = BarLoad::new(0.6, 0.8, 2.0).expect("load");
        let r = rig();
        assert_eq!(r.max_angle_rad, 70f64.to_radians());
        assert_eq!(r.vertical_at, 0.25);
        assert_eq!(r.angle_noise_rad, 0.5f64.to_radians());
        let exact = CurrentTorqueRig::new(load, 45.0, 0.0, None).expect("rig");
        assert_eq!(exact.angle_noise_rad, 0.0);
        for bad in [0.0, 90.0, -3.0, f64::NAN] {
            let e = CurrentTorqueRig::new(load, bad, f64::NAN, Some(-1.0));
            assert!(matches!(e, Err(RigError::MaxAngle(_))), "{bad}: {e:?}");
        }
        let e = CurrentTorqueRig::new(load, 70.0, f64::INFINITY, Some(-1.0));
        assert_eq!(e, Err(RigError::VerticalAt(f64::INFINITY)));
        let e = CurrentTorqueRig::new(load, 70.0, 0.0, Some(-1.0));
        assert_eq!(e, Err(RigError::AngleNoise(-1.0)));
        assert!(CurrentTorqueRig::new(load, 70.0, 0.0, Some(f64::NAN)).is_err());
    }

    #[test]
    fn the_slope_bound_is_the_given_one_else_a_margin_on_the_simulated_ratio() {
        let mut q = request();
        assert_eq!(q.slope_bound(), None);
        q.simulated_torque_ratio = Some(4.0);
        assert_eq!(q.slope_bound(), Some(5.0));
        q.slope_bound_nm_per_a = Some(3.0);
        assert_eq!(q.slope_bound(), Some(3.0));
    }

    #[test]
    fn the_plan_for_a_module_takes_the_static_limit_and_the_rigs_vertical() {
        let mut q = request();
        q.simulated_torque_ratio = Some(4.0);
        let plan = CurrentTorquePlan::for_module(&rig(), &q).expect("plan");
        assert_eq!(plan.max_current_a(), 2.0);
        assert_eq!(plan.limits().slope_bound_nm_per_a, Some(5.0));
        assert_eq!(plan.limits().max_angle_rad, 70f64.to_radians());
        assert_eq!(plan.vertical_at, 0.25);
        assert_eq!(plan.currents().len(), 41);
        q.max_current_a = Some(1.5);
        q.steps = 10;
        let plan = CurrentTorquePlan::for_module(&rig(), &q).expect("plan");
        assert_eq!(plan.max_current_a(), 1.5);
        assert_eq!(plan.currents().len(), 21);
    }

    #[test]
    fn a_refused_plan_names_its_stage() {
        let mut q = request();
        q.static_current_a = Some(50.0);
        let e = CurrentTorquePlan::for_module(&rig(), &q);
        assert!(
            matches!(
                e,
                Err(PlanRefused::StaticLimit(
                    IdentError::StaticLimitAboveRated { .. }
                ))
            ),
            "{e:?}"
        );
        let mut q = request();
        q.max_current_a = Some(3.0);
        let e = CurrentTorquePlan::for_module(&rig(), &q);
        assert!(
            matches!(
                e,
                Err(PlanRefused::Unsafe(IdentError::ExceedsStaticLimit { .. }))
            ),
            "{e:?}"
        );
        // 20 N*m/A x 2 A is more than the bar holds at 70 degrees.
        let mut q = request();
        q.slope_bound_nm_per_a = Some(20.0);
        let e = CurrentTorquePlan::for_module(&rig(), &q);
        assert!(
            matches!(e, Err(PlanRefused::Unsafe(IdentError::LoadTooLight { .. }))),
            "{e:?}"
        );
        let mut q = request();
        q.steps = 2;
        let e = CurrentTorquePlan::for_module(&rig(), &q);
        assert!(
            matches!(
                e,
                Err(PlanRefused::Setting(IdentError::InvalidValue {
                    what: "steps",
                    ..
                }))
            ),
            "{e:?}"
        );
        let mut q = request();
        q.module_max_current_a = 0.0;
        let e = CurrentTorquePlan::for_module(&rig(), &q);
        assert!(matches!(e, Err(PlanRefused::StaticLimit(_))), "{e:?}");
        assert!(e.is_err_and(|e| e.to_string().starts_with("rated_current_a = 0")));
    }

    #[test]
    fn the_report_of_a_run_takes_the_plan_and_fits_the_points() {
        let plan = CurrentTorquePlan::for_module(&rig(), &request()).expect("plan");
        let r = report();
        let got = CurrentTorqueReport::new(3, 90_003, 0x3511, 6.0, &plan, r.points.clone())
            .expect("report");
        assert_eq!(got.plan_max_current_a, 2.0);
        assert_eq!(got.static_current_a, 2.0);
        assert_eq!(got.moment_nm, plan.load().moment());
        assert_eq!(got.fit, r.fit);
        assert_eq!((got.sim_angle_noise_deg, got.map_file), (None, None));
        assert!(CurrentTorqueReport::new(3, 1, 1, 6.0, &plan, Vec::new()).is_err());
    }

    #[test]
    fn the_report_displays_a_line_per_point_and_the_fit() {
        let r = report();
        let text = r.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "module 3: bar moment 14.100 N*m");
        assert_eq!(lines.len(), 2 + r.points.len() + 2);
        assert!(lines[2].contains("   up      "), "{text}");
        assert!(lines[2 + 11].contains("   down    "), "{text}");
        assert!(lines[lines.len() - 2].starts_with("dead band 0."), "{text}");
        assert_eq!(lines[lines.len() - 1], "map written to map.toml");
    }

    #[test]
    fn the_report_serializes_with_a_unit_in_each_key() {
        let r = report();
        let v = serde_json::to_value(&r).expect("json");
        assert_eq!(v["firmware"], "3511");
        assert_eq!(v["module_max_current_A"], 6.0);
        assert!(v["dead_band_A"].is_number() && v["slope_Nm_per_A"].is_number());
        assert_eq!(v["points"][0]["current_A"], 0.0);
        assert_eq!(v["points"][20]["sweep"], "down");
        assert!(v["points"][1]["torque_Nm"].is_number() && v["points"][1]["angle_rad"].is_number());
        assert!(v["sim_angle_noise_deg"].is_null());
        assert_eq!(v["hysteresis_per_level"].as_array().map(Vec::len), Some(10));
    }
}
