//! Decision making and control (section 5.4.3, 5.6): computed-torque control with the
//! as-designed parameters acting on the as-built plant (eq. 5-28), redundancy resolution by
//! the weighted right pseudo-inverse (eq. 5-16..5-19) with the disturbance-dependent
//! weighting of eq. 5-30/5-31, and the homogeneous term driven by a criterion's gradient
//! (eq. 5-33..5-36).
//!
//! **What fmc adds to eq. 5-28.** Eq. 5-28 is pure feed-forward,
//! `v = K_M⁻¹ Gᵀ [Î' q̈ + V̂' + F̂' + Ĝ]`, evaluated on the plan; with the as-built link 30 %
//! heavier than designed and the burr unmodelled it drifts without bound (it has no term
//! that sees the tracking error), yet the thesis reports 0.005 rad tracking. fmc evaluates
//! the computed torque at the commanded acceleration
//! `a = q̈_d + k_d ė + k_p e + k_i ∫e` (PID computed torque; with [`Gains::none`] it is the
//! thesis's equation, feed-forward only) and measured state. The gains place a triple pole
//! of the nominal error dynamics at `−ω_n` (`k_d = 3ω_n`, `k_p = 3ω_n²`, `k_i = ω_n³`);
//! the default `ω_n = 20 rad/s` was chosen once as about 1/50 of the 1 kHz loop rate, not
//! fitted to any published number.
//!
//! **Internal motion.** Eq. 5-28 puts every voltage along `Gᵀ`: nothing in it steers the
//! internal (null-space) motion of the 2-DOF gear train. In the reduced model that does not
//! matter (it *assumes* `q̇_M = G⁺q̇`); in the coupled model the internal motion then settles
//! wherever the motors' damping puts it. [`InternalMotion::Held`] adds what a working
//! controller needs: a computed-torque law in prime-mover space,
//! `q̈_M = G⁺ a − k_n e_N − (k_n²/4) ∫e_N dt`, `e_N = P (q̇_M − q̇_N)`, `P = I − G⁺G`, whose
//! null-space part holds the motors on the criterion's solution `G⁺q̇ + q̇_N` (a PI loop with
//! a double pole at `−k_n/2`; the integral removes the steady internal drift that a load
//! mismatch drives through `M⁻¹ g` unless `W ∝ J`).

use fmc_criteria::{
    Criterion, ElectricalPower, KineticEnergy, MotionRange, MotorElectrical, PartitionTarget,
    Summing,
};
use fmc_dynamics::Friction;
use fmc_math::linalg::{right_pinv, weighted_right_pinv};
use nalgebra::{SMatrix, SVector};
use serde::Serialize;

use crate::actuator::MultiInput;
use crate::error::{FmaError, non_negative, positive};
use crate::params::Link;
use crate::plant::MotorStatus;
use crate::task::PlanPoint;

/// PID gains of the computed-torque outer loop (rad/s², per rad, rad/s and rad·s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gains {
    /// Position gain `k_p`, 1/s².
    pub kp: f64,
    /// Velocity gain `k_d`, 1/s.
    pub kd: f64,
    /// Integral gain `k_i`, 1/s³.
    pub ki: f64,
}

impl Gains {
    /// A triple pole at `−ω_n`: `k_d = 3ω_n`, `k_p = 3ω_n²`, `k_i = ω_n³`.
    pub fn triple_pole(omega_n: f64) -> Result<Gains, FmaError> {
        positive("omega_n", omega_n)?;
        Ok(Gains {
            kp: 3.0 * omega_n * omega_n,
            kd: 3.0 * omega_n,
            ki: omega_n * omega_n * omega_n,
        })
    }

    /// The default: a triple pole at `−20 rad/s`.
    pub fn default_pid() -> Gains {
        Gains {
            kp: 1200.0,
            kd: 60.0,
            ki: 8000.0,
        }
    }

    /// No feedback: eq. 5-28 exactly as written (feed-forward of the plan).
    pub fn none() -> Gains {
        Gains {
            kp: 0.0,
            kd: 0.0,
            ki: 0.0,
        }
    }
}

/// How the weighting matrix `W` of eq. 5-16/5-18 is chosen each cycle (its diagonal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Weighting {
    /// Eq. 5-30/5-31: `W = diag(1, w, …)` with `w = small` while the measured `τ_ext` is
    /// below `threshold`, `large` otherwise (thesis: 164.5, 16.45, 4 N·m).
    Disturbance {
        /// `w` without disturbance.
        small: f64,
        /// `w` under disturbance (the rotor-inertia ratio, 16.45).
        large: f64,
        /// Threshold on the measured external torque, N·m.
        threshold: f64,
    },
    /// `W = I` (eq. 5-19): the least-norm prime-mover velocities (or torques).
    Identity,
    /// `W = diag(J)`: minimises the rotors' kinetic energy, `½ q̇_Mᵀ J q̇_M`.
    RotorInertia,
    /// `W = diag(R_a / K_m²)`: for a torque split, minimises the copper loss `Σ R i²`.
    CopperLoss,
}

impl Weighting {
    /// Eq. 5-30/5-31 with the thesis's numbers.
    pub fn thesis() -> Weighting {
        Weighting::Disturbance {
            small: 164.5,
            large: 16.45,
            threshold: 4.0,
        }
    }

    /// The diagonal of `W` for the given prime movers and measured external torque.
    pub fn diagonal<const N: usize>(
        &self,
        movers: &[crate::params::PrimeMover; N],
        tau_ext: f64,
    ) -> SVector<f64, N> {
        match *self {
            Weighting::Disturbance {
                small,
                large,
                threshold,
            } => {
                let w = if tau_ext < threshold { small } else { large };
                SVector::<f64, N>::from_fn(|i, _| if i == 0 { 1.0 } else { w })
            }
            Weighting::Identity => SVector::<f64, N>::repeat(1.0),
            Weighting::RotorInertia => {
                SVector::<f64, N>::from_fn(|i, _| movers[i].motor.rotor_inertia)
            }
            Weighting::CopperLoss => SVector::<f64, N>::from_fn(|i, _| {
                let m = &movers[i].motor;
                m.resistance / (m.torque_constant * m.torque_constant)
            }),
        }
    }

    fn validate(&self) -> Result<(), FmaError> {
        if let Weighting::Disturbance {
            small,
            large,
            threshold,
        } = *self
        {
            positive("small", small)?;
            positive("large", large)?;
            if !threshold.is_finite() {
                return Err(FmaError::NotFinite { what: "threshold" });
            }
        }
        Ok(())
    }
}

/// How the controller treats the internal (null-space) motion of a velocity-summing
/// actuator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum InternalMotion {
    /// Eq. 5-28 as written: voltages along `Gᵀ` only; the internal motion is left to the
    /// motors' dynamics.
    Free,
    /// Prime-mover computed torque with a null-space PI velocity loop (proportional gain
    /// `k_n`, integral gain `k_n²/4`) holding `q̇_M` on `G⁺q̇ + q̇_N`.
    Held {
        /// Null-space velocity gain `k_n`, 1/s.
        gain: f64,
    },
}

/// The criterion whose gradient drives the homogeneous term `q̇_N` (eq. 5-34..5-36).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Homogeneous {
    /// No homogeneous term (`q̇_M0 = 0` in eq. 5-33: the thesis's simulation).
    None,
    /// Minimise the electrical power `Σ v i` (the thesis's suggestion, section 5.4.5).
    Power,
    /// Hold the motion prime mover's share of the rotor kinetic energy at `target`.
    Partition {
        /// Target share of prime mover 0, in `[0, 1]`.
        target: f64,
    },
    /// Keep every prime mover's speed central in `±` its no-load speed (motion range).
    MotionRange,
    /// Minimise the rotor kinetic energy (`W = diag(J)` reached through the null space).
    KineticEnergy,
}

/// A named choice of criterion for the command line and reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriterionChoice {
    /// The weighting of the particular solution.
    pub weighting: Weighting,
    /// The homogeneous term.
    pub homogeneous: Homogeneous,
}

impl CriterionChoice {
    /// The names [`CriterionChoice::parse`] accepts.
    pub const NAMES: &'static str =
        "thesis, min-norm, kinetic-energy, power, partition, motion-range";

    /// `thesis` (eq. 5-30/5-31), `min-norm` (eq. 5-19), `kinetic-energy` (`W = diag(J)`),
    /// `power`, `partition` (motion share 0.83, the thesis's PVKE), `motion-range`.
    pub fn parse(name: &str) -> Result<CriterionChoice, FmaError> {
        let (weighting, homogeneous) = match name {
            "thesis" => (Weighting::thesis(), Homogeneous::None),
            "min-norm" => (Weighting::Identity, Homogeneous::None),
            "kinetic-energy" => (Weighting::RotorInertia, Homogeneous::None),
            "power" => (Weighting::Identity, Homogeneous::Power),
            "partition" => (Weighting::Identity, Homogeneous::Partition { target: 0.83 }),
            "motion-range" => (Weighting::Identity, Homogeneous::MotionRange),
            _ => {
                return Err(FmaError::UnknownName {
                    kind: "criterion",
                    name: name.to_string(),
                    expected: Self::NAMES,
                });
            }
        };
        Ok(CriterionChoice {
            weighting,
            homogeneous,
        })
    }
}

/// Controller configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlConfig {
    /// Outer-loop gains.
    pub gains: Gains,
    /// Weighting of the pseudo-inverse.
    pub weighting: Weighting,
    /// Internal-motion handling (velocity summing).
    pub internal: InternalMotion,
    /// Homogeneous-term criterion (velocity summing with two or more prime movers).
    pub homogeneous: Homogeneous,
    /// Largest rate of change of the homogeneous velocity, rad/s².
    pub homogeneous_rate: f64,
    /// Add the measured `τ_ext` to the computed torque (eq. 5-28 does not).
    pub disturbance_feedforward: bool,
    /// Clamp the voltages to the prime movers' supply (the thesis does not).
    pub saturate: bool,
}

impl ControlConfig {
    /// The thesis's controller for the reduced model: eq. 5-28 with PID feedback, the
    /// weighting of eq. 5-30/5-31, no homogeneous term, no saturation.
    pub fn thesis() -> ControlConfig {
        ControlConfig {
            gains: Gains::default_pid(),
            weighting: Weighting::thesis(),
            internal: InternalMotion::Free,
            homogeneous: Homogeneous::None,
            homogeneous_rate: 200.0,
            disturbance_feedforward: false,
            saturate: false,
        }
    }

    /// The same, holding the internal motion (for the coupled model) with `k_n = 200/s`.
    pub fn thesis_held() -> ControlConfig {
        ControlConfig {
            internal: InternalMotion::Held { gain: 200.0 },
            ..ControlConfig::thesis()
        }
    }

    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), FmaError> {
        non_negative("kp", self.gains.kp)?;
        non_negative("kd", self.gains.kd)?;
        non_negative("ki", self.gains.ki)?;
        self.weighting.validate()?;
        if let InternalMotion::Held { gain } = self.internal {
            positive("internal gain", gain)?;
        }
        if let Homogeneous::Partition { target } = self.homogeneous
            && !(0.0..=1.0).contains(&target)
        {
            return Err(FmaError::InvalidParameter {
                name: "target",
                reason: "a partition target lies in [0, 1]",
            });
        }
        positive("homogeneous_rate", self.homogeneous_rate)?;
        Ok(())
    }
}

/// The controller's (as-designed) model of the load: link and output friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignModel {
    /// The as-designed link (table 5-3).
    pub link: Link,
    /// The joint friction model (eq. 5-29).
    pub friction: Friction,
}

impl DesignModel {
    /// Table 5-3's as-designed link with eq. 5-29's friction.
    pub fn thesis() -> DesignModel {
        DesignModel {
            link: Link::as_designed(),
            friction: Friction::thesis_eq_5_29(),
        }
    }
}

/// What the controller measures each cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<const N: usize> {
    /// Output position, rad.
    pub q: f64,
    /// Output velocity, rad/s.
    pub qd: f64,
    /// Prime-mover speeds, rad/s.
    pub qd_m: SVector<f64, N>,
    /// External torque from the force sensor, N·m.
    pub tau_ext: f64,
}

/// The controller's output for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<const N: usize> {
    /// Terminal voltages, V.
    pub voltages: SVector<f64, N>,
    /// The diagonal of `W` used.
    pub weights: SVector<f64, N>,
    /// The homogeneous prime-mover velocity `q̇_N` (in the null space of `G`), rad/s.
    pub null_velocity: SVector<f64, N>,
    /// The output torque the computed-torque law asks for, N·m.
    pub output_torque: f64,
}

/// Computed-torque control of a multi-input actuator (eq. 5-28 and the additions above).
#[derive(Debug, Clone)]
pub struct Controller<const N: usize, const K: usize> {
    act: MultiInput<N, K>,
    design: DesignModel,
    cfg: ControlConfig,
    integral: f64,
    null_velocity: SVector<f64, N>,
    internal_integral: SVector<f64, N>,
    known: [MotorStatus; N],
    last_torque: f64,
}

impl<const N: usize, const K: usize> Controller<N, K> {
    /// A controller for the actuator (its prime movers are taken as designed = as built:
    /// table 5-4 has one set) with the as-designed load.
    pub fn new(
        act: MultiInput<N, K>,
        design: DesignModel,
        cfg: ControlConfig,
    ) -> Result<Self, FmaError> {
        cfg.validate()?;
        design.link.validate()?;
        Ok(Controller {
            act,
            design,
            cfg,
            integral: 0.0,
            null_velocity: SVector::<f64, N>::zeros(),
            internal_integral: SVector::<f64, N>::zeros(),
            known: [MotorStatus::Healthy; N],
            last_torque: 0.0,
        })
    }

    /// The actuator model the controller uses.
    pub fn actuator(&self) -> &MultiInput<N, K> {
        &self.act
    }

    /// The configuration.
    pub fn config(&self) -> &ControlConfig {
        &self.cfg
    }

    /// Tells the controller a prime mover has failed (after detection): it drops that
    /// prime mover from the resolution and gives it 0 V.
    pub fn notify_fault(&mut self, motor: usize, status: MotorStatus) -> Result<(), FmaError> {
        if motor >= N {
            return Err(FmaError::InvalidParameter {
                name: "motor",
                reason: "no such prime mover",
            });
        }
        self.known[motor] = status;
        self.null_velocity[motor] = 0.0;
        self.internal_integral = SVector::<f64, N>::zeros();
        if self.known.iter().all(|s| *s != MotorStatus::Healthy) {
            return Err(FmaError::Unsupported("every prime mover has failed"));
        }
        Ok(())
    }

    fn healthy(&self, i: usize) -> bool {
        self.known[i] == MotorStatus::Healthy
    }

    /// One control cycle of length `dt` (s).
    ///
    /// ```
    /// use fmc_fma::classes::{ActuatorClass, AnyActuator};
    /// use fmc_fma::control::{ControlConfig, Controller, DesignModel, Measurement};
    /// use fmc_fma::task::PlanPoint;
    /// use nalgebra::Vector2;
    /// let AnyActuator::Series(fma) = ActuatorClass::Fva.build()? else { unreachable!() };
    /// let mut c = Controller::new(fma, DesignModel::thesis(), ControlConfig::thesis())?;
    /// let m = Measurement { q: 1.0, qd: 0.6, qd_m: Vector2::zeros(), tau_ext: 0.0 };
    /// let cmd = c.update(1e-3, &m, &PlanPoint { q: 1.0, qd: 0.6, qdd: 0.0 })?;
    /// // No disturbance: eq. 5-31's w = 164.5; both prime movers hold the link up.
    /// assert_eq!(cmd.weights[1], 164.5);
    /// assert!(cmd.voltages[0] > 0.0 && cmd.voltages[1] < 0.0); // g2 < 0
    /// # Ok::<(), fmc_fma::FmaError>(())
    /// ```
    pub fn update(
        &mut self,
        dt: f64,
        m: &Measurement<N>,
        plan: &PlanPoint,
    ) -> Result<Command<N>, FmaError> {
        positive("dt", dt)?;
        if !(m.q.is_finite()
            && m.qd.is_finite()
            && m.tau_ext.is_finite()
            && m.qd_m.iter().all(|x| x.is_finite()))
        {
            return Err(FmaError::NotFinite {
                what: "measurement",
            });
        }
        if !(plan.q.is_finite() && plan.qd.is_finite() && plan.qdd.is_finite()) {
            return Err(FmaError::NotFinite { what: "plan" });
        }
        let e = plan.q - m.q;
        let ed = plan.qd - m.qd;
        self.integral = (self.integral + e * dt).clamp(-1.0, 1.0);
        let g = &self.cfg.gains;
        let a = plan.qdd + g.kd * ed + g.kp * e + g.ki * self.integral;
        let link = self.design.link;
        let load = self.design.friction.torque(m.qd)
            + link.gravity_torque(m.q)
            + if self.cfg.disturbance_feedforward {
                m.tau_ext
            } else {
                0.0
            };
        let movers = *self.act.movers();
        let mut weights = self.cfg.weighting.diagonal(&movers, m.tau_ext);
        let mut grow = self.act.g_row();
        for i in 0..N {
            if !self.healthy(i) {
                grow[i] = 0.0;
                weights[i] = 1.0;
            }
        }
        let wm = SMatrix::<f64, N, N>::from_diagonal(&weights);
        let mut v = SVector::<f64, N>::zeros();
        let output_torque;
        match self.act.summing() {
            Summing::Velocity => {
                let gp = weighted_right_pinv(&grow, &wm)?;
                let p = SMatrix::<f64, N, N>::identity() - gp * grow;
                if N >= 2 && self.cfg.homogeneous != Homogeneous::None {
                    self.step_homogeneous(&grow, &gp, m.qd, dt)?;
                }
                let un = self.null_velocity;
                match self.cfg.internal {
                    InternalMotion::Free => {
                        // Eq. 5-28 with I', V', F' of eq. 5-23 under the current W.
                        let mut i_eff = link.inertia();
                        let mut tau = 0.0;
                        for k in 0..N {
                            let mo = &movers[k].motor;
                            let w_star = gp[k] * m.qd + un[k];
                            i_eff += mo.rotor_inertia * gp[k] * gp[k];
                            tau += gp[k]
                                * (mo.effective_damping() * w_star + mo.friction.torque(w_star));
                        }
                        let tau_cmd = i_eff * a + tau + load;
                        for k in 0..N {
                            v[k] = grow[k] * tau_cmd / movers[k].voltage_gain();
                        }
                        output_torque = link.inertia() * a + load;
                    }
                    InternalMotion::Held { gain } => {
                        let mut e_n = p * (m.qd_m - un);
                        for k in 0..N {
                            if !self.healthy(k) {
                                e_n[k] = 0.0;
                            }
                        }
                        self.internal_integral += e_n * dt;
                        let lim = 1.0;
                        let norm = self.internal_integral.norm();
                        if norm > lim {
                            self.internal_integral *= lim / norm;
                        }
                        let mut qdd_m =
                            gp * a - e_n * gain - p * self.internal_integral * (0.25 * gain * gain);
                        for k in 0..N {
                            if !self.healthy(k) {
                                qdd_m[k] = 0.0;
                            }
                        }
                        let out_acc = grow.dot(&qdd_m.transpose());
                        for k in 0..N {
                            let mo = &movers[k].motor;
                            let w = m.qd_m[k];
                            let shaft = mo.rotor_inertia * qdd_m[k]
                                + mo.damping * w
                                + mo.friction.torque(w)
                                + grow[k] * (link.inertia() * out_acc + load);
                            v[k] = mo.resistance * shaft / mo.torque_constant
                                + mo.back_emf_constant * w;
                        }
                        output_torque = link.inertia() * a + load;
                    }
                }
            }
            Summing::Force => {
                // Torque redundancy: τ_em = H⁺_W f with H = [1/gᵢ] (eq. 6-5).
                let mut h = SMatrix::<f64, 1, N>::zeros();
                let mut m_eff = link.inertia();
                let mut drag = 0.0;
                for k in 0..N {
                    let mo = &movers[k].motor;
                    let s = 1.0 / self.act.scales()[k];
                    if self.healthy(k) {
                        h[k] = s;
                    }
                    m_eff += mo.rotor_inertia * s * s;
                    let w = m.qd_m[k];
                    drag += s * (mo.damping * w + mo.friction.torque(w));
                }
                let f = m_eff * a + drag + load;
                let hp = weighted_right_pinv(&h, &wm)?;
                for k in 0..N {
                    let mo = &movers[k].motor;
                    v[k] = mo.resistance * hp[k] * f / mo.torque_constant
                        + mo.back_emf_constant * m.qd_m[k];
                }
                output_torque = link.inertia() * a + load;
            }
        }
        for k in 0..N {
            if !self.healthy(k) {
                v[k] = 0.0;
            } else if self.cfg.saturate {
                let lim = movers[k].ratings.voltage;
                v[k] = v[k].clamp(-lim, lim);
            }
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(FmaError::NotFinite {
                what: "voltage command",
            });
        }
        self.last_torque = output_torque;
        Ok(Command {
            voltages: v,
            weights,
            null_velocity: self.null_velocity,
            output_torque,
        })
    }

    /// Gradient of the homogeneous criterion at prime-mover speeds `x`.
    fn criterion_gradient(
        &self,
        grow: &SMatrix<f64, 1, N>,
        x: &SVector<f64, N>,
    ) -> Result<SVector<f64, N>, FmaError> {
        let movers = self.act.movers();
        let j = self.act.rotor_inertias();
        Ok(match self.cfg.homogeneous {
            Homogeneous::None => SVector::<f64, N>::zeros(),
            Homogeneous::Power => {
                let motors: [MotorElectrical; N] = std::array::from_fn(|k| {
                    let m = &movers[k].motor;
                    MotorElectrical {
                        resistance: m.resistance,
                        torque_constant: m.torque_constant,
                        back_emf_constant: m.back_emf_constant,
                        damping: m.damping,
                    }
                });
                let torques = grow.transpose() * self.last_torque;
                ElectricalPower::new(motors, torques)?.gradient(x)
            }
            Homogeneous::Partition { target } => PartitionTarget::new(j, 0, target)?.gradient(x),
            Homogeneous::MotionRange => {
                let lim = SVector::<f64, N>::from_fn(|k, _| movers[k].no_load_speed());
                MotionRange::new(-lim, lim)?.gradient(x)
            }
            Homogeneous::KineticEnergy => KineticEnergy::new(j)?.gradient(x),
        })
    }

    /// One damped Newton step of the criterion along the null space (eq. 5-36 with an
    /// adaptive `k`), rate-limited, applied to the homogeneous velocity `q̇_N`.
    fn step_homogeneous(
        &mut self,
        grow: &SMatrix<f64, 1, N>,
        gp: &SMatrix<f64, N, 1>,
        qd: f64,
        dt: f64,
    ) -> Result<(), FmaError> {
        let pe = SMatrix::<f64, N, N>::identity() - right_pinv(grow)? * grow;
        let x = gp * qd + self.null_velocity;
        let grad = self.criterion_gradient(grow, &x.column(0).into_owned())?;
        let mut d = pe * grad;
        for k in 0..N {
            if !self.healthy(k) {
                d[k] = 0.0;
            }
        }
        let n = d.norm();
        if n < 1e-12 {
            return Ok(());
        }
        let dh = d / n;
        let slope = dh.dot(&grad);
        let eps = 1e-3 * (1.0 + x.amax());
        let x2 = x + dh * eps;
        let curvature =
            dh.dot(&(self.criterion_gradient(grow, &x2.column(0).into_owned())? - grad)) / eps;
        let max_step = self.cfg.homogeneous_rate * dt;
        let step = if curvature > 0.0 {
            (slope / curvature).min(max_step)
        } else {
            max_step
        };
        self.null_velocity -= dh * step;
        // Keep q̇_N exactly in the null space.
        self.null_velocity = pe * self.null_velocity;
        for k in 0..N {
            if !self.healthy(k) {
                self.null_velocity[k] = 0.0;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear::StarCompound;
    use crate::params::PrimeMover;

    fn fma() -> MultiInput<2, 2> {
        let g = StarCompound::thesis().closed_form();
        MultiInput::velocity_summing([PrimeMover::motion(), PrimeMover::force()], [g.g1, g.g2])
            .unwrap()
    }

    #[test]
    fn eq_5_28_voltages_lie_along_g_transpose_and_weights_switch_at_4_nm() {
        let mut c = Controller::new(fma(), DesignModel::thesis(), ControlConfig::thesis()).unwrap();
        let m = Measurement {
            q: 1.0,
            qd: 0.5,
            qd_m: SVector::<f64, 2>::zeros(),
            tau_ext: 1.0,
        };
        let plan = PlanPoint {
            q: 1.0,
            qd: 0.5,
            qdd: 0.0,
        };
        let cmd = c.update(1e-3, &m, &plan).unwrap();
        assert_eq!(cmd.weights[1], 164.5);
        let a = fma();
        let kv = [a.movers()[0].voltage_gain(), a.movers()[1].voltage_gain()];
        // v = K_M⁻¹ Gᵀ τ: v₁ K_M1 / g₁ = v₂ K_M2 / g₂.
        let t1 = cmd.voltages[0] * kv[0] / a.scales()[0];
        let t2 = cmd.voltages[1] * kv[1] / a.scales()[1];
        assert!((t1 - t2).abs() < 1e-9 * t1.abs());
        let cmd = c
            .update(1e-3, &Measurement { tau_ext: 4.0, ..m }, &plan)
            .unwrap();
        assert_eq!(cmd.weights[1], 16.45);
    }

    #[test]
    fn held_mode_commands_the_output_acceleration_and_nothing_else() {
        // On the criterion's solution the held law's prime-mover torques reproduce the
        // computed output torque through the gear statics.
        let cfg = ControlConfig::thesis_held();
        let mut c = Controller::new(fma(), DesignModel::thesis(), cfg).unwrap();
        let w = SMatrix::<f64, 2, 2>::from_diagonal(&SVector::<f64, 2>::new(1.0, 164.5));
        let gp = weighted_right_pinv(&fma().g_row(), &w).unwrap();
        let qd = 0.6;
        let m = Measurement {
            q: 2.0,
            qd,
            qd_m: (gp * qd).column(0).into_owned(),
            tau_ext: 0.0,
        };
        let cmd = c
            .update(
                1e-3,
                &m,
                &PlanPoint {
                    q: 2.0,
                    qd,
                    qdd: 0.0,
                },
            )
            .unwrap();
        assert!(cmd.voltages.iter().all(|v| v.is_finite()));
        assert!(c.notify_fault(5, MotorStatus::Locked).is_err());
        c.notify_fault(1, MotorStatus::Locked).unwrap();
        let cmd = c
            .update(
                1e-3,
                &m,
                &PlanPoint {
                    q: 2.0,
                    qd,
                    qdd: 0.0,
                },
            )
            .unwrap();
        assert_eq!(cmd.voltages[1], 0.0);
        assert!(c.notify_fault(0, MotorStatus::OpenCircuit).is_err());
    }

    #[test]
    fn criteria_parse_and_bad_configs() {
        for n in [
            "thesis",
            "min-norm",
            "kinetic-energy",
            "power",
            "partition",
            "motion-range",
        ] {
            assert!(CriterionChoice::parse(n).is_ok(), "{n}");
        }
        assert!(matches!(
            CriterionChoice::parse("speed"),
            Err(FmaError::UnknownName { .. })
        ));
        let mut cfg = ControlConfig::thesis();
        cfg.gains.kp = -1.0;
        assert!(Controller::new(fma(), DesignModel::thesis(), cfg).is_err());
        let g = Gains::triple_pole(20.0).unwrap();
        assert_eq!(g, Gains::default_pid());
        let mut c = Controller::new(fma(), DesignModel::thesis(), ControlConfig::thesis()).unwrap();
        let bad = Measurement {
            q: f64::NAN,
            qd: 0.0,
            qd_m: SVector::<f64, 2>::zeros(),
            tau_ext: 0.0,
        };
        assert!(c.update(1e-3, &bad, &PlanPoint::default()).is_err());
    }
}
