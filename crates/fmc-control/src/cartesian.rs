//! The position-based Cartesian force-control laws of the thesis's chapter 4, each its own
//! type implementing [`CartesianLaw`].
//!
//! **Convention.** Every law reads the wrench `W = [F; τ]` (N, N·m) that the environment
//! (a hand, a surface) applies to the tool, written in the base-aligned frame *B* of
//! eq. 4-1 (parallel to the base, origin at the tool point) — what the
//! [`fmc_devices::FtPipeline`] delivers with [`fmc_devices::WrenchFrame::BaseAligned`]. Every
//! law returns the accommodative displacement `Δu = [Δp; Δθ]` (m, rad, base frame) to add to
//! the commanded pose **in this control cycle**: the thesis's laws are "delta controllers"
//! (section 4.8), so gains are per cycle (m/N per cycle), and the resulting velocity is
//! `Δu / T` with `T` the control period.
//!
//! **Sign.** The thesis's force error `e_f = W_ref − W` (eq. 4-9) is written with its
//! sensor's reactive sign (its reference force is −3 lbf for a push *into* the surface,
//! eq. 4-12). In fmc's environment-on-tool convention a push into a horizontal surface reads
//! `+Fz`, and the same law is `Δu = K (W − W_ref)`: the arm yields to whatever force
//! exceeds the reference. With `W_ref = 0` this is accommodation (eq. 4-2) exactly, so all
//! the laws below share one sign.

use fmc_math::Pose;
use fmc_math::linalg::{plane_basis, span_projector};
use fmc_math::nalgebra::{Matrix3, Rotation3, Vector3, Vector6};
use fmc_math::units::M_PER_N_PER_MM_PER_LBF;
use fmc_signal::{DeadBand, DeadBand6, DeadBandMode};

use crate::error::{ControlError, check_finite6, check_gain6};

/// What a Cartesian law sees each cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianState {
    /// Environment-on-tool wrench in the base-aligned frame (N, N·m).
    pub wrench: Vector6<f64>,
    /// The commanded tool pose in the base frame (the position-based controller's state).
    pub pose: Pose,
    /// The control period, s (`> 0`).
    pub dt: f64,
}

/// A position-based Cartesian law: wrench and pose in, displacement increment out.
pub trait CartesianLaw {
    /// The displacement `Δu = [Δp; Δθ]` (m, rad, base frame) to command this cycle.
    ///
    /// # Errors
    /// [`ControlError::NotFinite`] for a non-finite input (state is then unchanged).
    fn step(&mut self, state: &CartesianState) -> Result<Vector6<f64>, ControlError>;
    /// Forgets internal state (integrators, previous errors).
    fn reset(&mut self) {}
    /// The index of the task phase the law is in (a law of one phase: always 0).
    fn phase(&self) -> usize {
        0
    }
    /// The force reference along the contact normal in the last cycle, N (0: the law
    /// regulates no force along a contact normal).
    fn force_reference(&self) -> f64 {
        0.0
    }
    /// The law's main force reference along the contact normal at time `t` (s from the
    /// start of the run), as the run's metrics compare the force with it (0: none).
    fn force_reference_at(&self, _t: f64) -> f64 {
        0.0
    }
    /// When the law detected contact, s from the start (`None`: not yet, or a law that
    /// detects none). While it is `Some` and the reference positive, the controller's
    /// supervisor counts losses of contact ([`crate::Supervisor::set_contact_phase`]).
    fn contact_time(&self) -> Option<f64> {
        None
    }
}

impl<L: CartesianLaw + ?Sized> CartesianLaw for Box<L> {
    fn step(&mut self, state: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        L::step(self, state)
    }
    fn reset(&mut self) {
        L::reset(self);
    }
    fn phase(&self) -> usize {
        L::phase(self)
    }
    fn force_reference(&self) -> f64 {
        L::force_reference(self)
    }
    fn force_reference_at(&self, t: f64) -> f64 {
        L::force_reference_at(self, t)
    }
    fn contact_time(&self) -> Option<f64> {
        L::contact_time(self)
    }
}

/// The thesis's dead band, 0.25 lbf on the force axes (section 4.2), in N.
pub const THESIS_DEAD_BAND_N: f64 = fmc_signal::thesis::DEAD_BAND_N;

/// A per-axis gain vector from the thesis's mm/lbf on the three force axes (zero on the
/// moment axes, which the chapter-4 experiments disregard).
pub fn gains_mm_per_lbf(k: [f64; 3]) -> Vector6<f64> {
    Vector6::new(
        k[0] * M_PER_N_PER_MM_PER_LBF,
        k[1] * M_PER_N_PER_MM_PER_LBF,
        k[2] * M_PER_N_PER_MM_PER_LBF,
        0.0,
        0.0,
        0.0,
    )
}

/// The thesis's pass-through dead band (section 4.2, `fmc_signal`'s [`DeadBand`] in
/// [`DeadBandMode::PassThrough`]) with per-axis half-widths `width` (checked `>= 0` and
/// finite as a gain).
fn pass_through(width: &Vector6<f64>) -> Result<DeadBand6, ControlError> {
    check_gain6(width, "dead band")?;
    DeadBand6::new(*width, DeadBandMode::PassThrough).map_err(|_| ControlError::InvalidParameter {
        what: "dead band",
        reason: "widths must be >= 0",
    })
}

/// Applies a dead band to a (checked finite) wrench or wrench error.
fn banded<T: fmc_signal::Sample>(band: &DeadBand<T>, x: T) -> Result<T, ControlError> {
    band.apply(x).map_err(|_| ControlError::NotFinite {
        what: "dead-banded wrench",
    })
}

fn check_state(s: &CartesianState) -> Result<(), ControlError> {
    check_finite6(&s.wrench, "wrench")?;
    if !s.pose.is_finite() {
        return Err(ControlError::NotFinite { what: "pose" });
    }
    if !(s.dt.is_finite() && s.dt > 0.0) {
        return Err(ControlError::NotFinite { what: "dt" });
    }
    Ok(())
}

/// Accommodation, the virtual inertia-damper of eq. 4-2 / 4-3: `Δu = K W_B` each cycle,
/// after a dead band (0.25 lbf in the thesis, against jitter from sensor noise).
///
/// The steady velocity is `K W / T`: a damper of damping `T / K` (N·s/m); the thesis calls
/// the response "an inertial mass with damping" because the position servo and the sensor
/// filter add lag. Thesis gains: `K = diag(3.5, 3.5, 5.25, 0, 0, 0)` mm/lbf
/// ([`Accommodation::thesis`]).
///
/// ```
/// use fmc_control::{Accommodation, CartesianLaw, CartesianState};
/// use fmc_math::{Pose, nalgebra::Vector6};
/// let mut law = Accommodation::thesis();
/// let w = Vector6::new(10.0, 0.0, 0.0, 0.0, 0.0, 0.0); // 10 N push along x
/// let du = law.step(&CartesianState { wrench: w, pose: Pose::IDENTITY, dt: 1.0 / 15.0 })?;
/// assert!((du[0] - 10.0 * 3.5e-3 / 4.448_221_615_260_5).abs() < 1e-9); // 3.5 mm/lbf
/// # Ok::<(), fmc_control::ControlError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Accommodation {
    gain: Vector6<f64>,
    dead_band: DeadBand6,
}

impl Accommodation {
    /// Per-axis gains `K` (m/N and rad/(N·m) per cycle, `>= 0`) and dead-band half-widths
    /// (N, N·m, `>= 0`).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] / [`ControlError::NotFinite`].
    pub fn new(gain: Vector6<f64>, dead_band: Vector6<f64>) -> Result<Self, ControlError> {
        check_gain6(&gain, "accommodation gain")?;
        Ok(Self {
            gain,
            dead_band: pass_through(&dead_band)?,
        })
    }

    /// The thesis's section 4.2 law: `K = diag(3.5, 3.5, 5.25, 0, 0, 0)` mm/lbf, 0.25 lbf
    /// dead band.
    pub fn thesis() -> Self {
        Self {
            gain: gains_mm_per_lbf([3.5, 3.5, 5.25]),
            dead_band: DeadBand6::thesis(),
        }
    }

    /// The gains.
    pub fn gain(&self) -> Vector6<f64> {
        self.gain
    }
}

impl CartesianLaw for Accommodation {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        Ok(self.gain.component_mul(&banded(&self.dead_band, s.wrench)?))
    }
}

/// The virtual spring of eq. 4-4 / 4-5: the pose is commanded to `u = u* + K W_B`, i.e. the
/// displacement from the equilibrium pose `u*` is proportional to the (dead-banded) wrench;
/// `Δu` is what takes the current command there.
///
/// Thesis: `K = diag(10, 3, 7, 0, 0, 0)` mm/lbf, `u* = [0, −944, −7 mm, 0, π/2, π/2]`
/// (fixed angles).
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualSpring {
    gain: Vector6<f64>,
    dead_band: DeadBand6,
    equilibrium: Pose,
}

impl VirtualSpring {
    /// Compliance `K` (m/N, rad/(N·m)), dead band, equilibrium pose `u*`.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] / [`ControlError::NotFinite`].
    pub fn new(
        gain: Vector6<f64>,
        dead_band: Vector6<f64>,
        equilibrium: Pose,
    ) -> Result<Self, ControlError> {
        check_gain6(&gain, "spring compliance")?;
        let dead_band = pass_through(&dead_band)?;
        if !equilibrium.is_finite() {
            return Err(ControlError::NotFinite {
                what: "equilibrium",
            });
        }
        Ok(Self {
            gain,
            dead_band,
            equilibrium,
        })
    }

    /// The thesis's gains (`diag(10, 3, 7)` mm/lbf, 0.25 lbf dead band) about `equilibrium`.
    pub fn thesis(equilibrium: Pose) -> Self {
        Self {
            gain: gains_mm_per_lbf([10.0, 3.0, 7.0]),
            dead_band: DeadBand6::thesis(),
            equilibrium,
        }
    }

    /// The equilibrium pose `u*`.
    pub fn equilibrium(&self) -> Pose {
        self.equilibrium
    }
}

impl CartesianLaw for VirtualSpring {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        let offset = self.gain.component_mul(&banded(&self.dead_band, s.wrench)?);
        let target = self.equilibrium.integrate(&offset);
        Ok(s.pose.error_to(&target))
    }
}

/// A virtual fixture (section 4.2.1.2): accommodation whose force is first projected on the
/// allowed subspace, `F_Π = Ω F_T` with `Ω = A (AᵀA)⁻¹ Aᵀ` (eq. 4-6..4-8), so the tool moves
/// only within a plane (from three points) or along a line (from two). The displacement
/// is projected again after the (possibly anisotropic) gain, and any drift off the
/// subspace is removed at `correction` per cycle (1 = at once). Orientation is held.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualFixture {
    gain: Vector3<f64>,
    dead_band: DeadBand<Vector3<f64>>,
    omega: Matrix3<f64>,
    origin: Vector3<f64>,
    correction: f64,
}

impl VirtualFixture {
    /// The plane through `p1, p2, p3` (m, base frame), with per-axis force gains (m/N per
    /// cycle) and a force dead band (N).
    ///
    /// # Errors
    /// [`ControlError::Linalg`] for coincident or collinear points; invalid gains.
    pub fn plane(
        p: [Vector3<f64>; 3],
        gain: Vector3<f64>,
        dead_band: f64,
    ) -> Result<Self, ControlError> {
        let a = plane_basis(&p[0], &p[1], &p[2])?;
        let omega = span_projector(&a)?;
        Self::build(omega, p[0], gain, dead_band)
    }

    /// The line through `p1, p2` (m, base frame).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] when the points coincide; invalid gains.
    pub fn line(
        p1: Vector3<f64>,
        p2: Vector3<f64>,
        gain: Vector3<f64>,
        dead_band: f64,
    ) -> Result<Self, ControlError> {
        let d = p2 - p1;
        if !d.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NotFinite {
                what: "line points",
            });
        }
        if d.norm() < 1e-9 {
            return Err(ControlError::InvalidParameter {
                what: "line points",
                reason: "the two points coincide",
            });
        }
        let omega = span_projector(&fmc_math::nalgebra::Matrix3x1::from_column_slice(
            d.as_slice(),
        ))?;
        Self::build(omega, p1, gain, dead_band)
    }

    fn build(
        omega: Matrix3<f64>,
        origin: Vector3<f64>,
        gain: Vector3<f64>,
        dead_band: f64,
    ) -> Result<Self, ControlError> {
        if !gain.iter().all(|x| x.is_finite() && *x >= 0.0) {
            return Err(ControlError::InvalidParameter {
                what: "fixture gain",
                reason: "gains must be finite and >= 0",
            });
        }
        let band = DeadBand::uniform(dead_band, DeadBandMode::PassThrough);
        let dead_band = match band {
            Ok(b) if dead_band.is_finite() => b,
            _ => {
                return Err(ControlError::InvalidParameter {
                    what: "dead band",
                    reason: "must be finite and >= 0",
                });
            }
        };
        Ok(Self {
            gain,
            dead_band,
            omega,
            origin,
            correction: 1.0,
        })
    }

    /// Sets the fraction (0..=1) of the off-fixture drift removed each cycle.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] outside `[0, 1]`.
    pub fn set_correction(&mut self, c: f64) -> Result<(), ControlError> {
        if !(0.0..=1.0).contains(&c) {
            return Err(ControlError::InvalidParameter {
                what: "correction",
                reason: "must be in [0, 1]",
            });
        }
        self.correction = c;
        Ok(())
    }

    /// The projector `Ω` (eq. 4-7).
    pub fn projector(&self) -> Matrix3<f64> {
        self.omega
    }

    /// Distance (m) of `p` from the fixture.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        let r = p - self.origin;
        (r - self.omega * r).norm()
    }
}

impl CartesianLaw for VirtualFixture {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        let f = Vector3::new(s.wrench[0], s.wrench[1], s.wrench[2]);
        let f = banded(&self.dead_band, f)?;
        let f_pi = self.omega * f; // eq. 4-8
        let dp = self.omega * self.gain.component_mul(&f_pi);
        let r = s.pose.translation - self.origin;
        let drift = r - self.omega * r;
        let dp = dp - drift * self.correction;
        Ok(Vector6::new(dp.x, dp.y, dp.z, 0.0, 0.0, 0.0))
    }
}

/// Pure force control, the PID of eq. 4-10 in its per-cycle (delta) form:
///
/// `Δu_k = K_P e_k + K_V (e_k − e_{k−1}) + K_I Σ_{j≤k} e_j`, with `e = W − W_ref`
///
/// (the thesis's `e_f` in fmc's sign, see the module doc). Dividing by the period gives
/// eq. 4-10's `u̇ = K_P e + K_V ė + K_I ∫e` with the gains scaled by `T`. The Jacobian
/// inverse of eq. 4-10 is the [`crate::Resolver`]'s job. The integral is clamped to
/// `±integral_limit` (anti-windup). Thesis gains on the force axis: `(0.1, 0.1, 0.01)`,
/// read as mm/lbf per cycle ([`gains_mm_per_lbf`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ForcePid {
    kp: Vector6<f64>,
    kv: Vector6<f64>,
    ki: Vector6<f64>,
    reference: Vector6<f64>,
    dead_band: DeadBand6,
    integral: Vector6<f64>,
    integral_limit: f64,
    previous: Option<Vector6<f64>>,
}

impl ForcePid {
    /// Per-axis gains (m/N per cycle, `>= 0`), reference wrench `W_ref` (N, N·m).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] / [`ControlError::NotFinite`].
    pub fn new(
        kp: Vector6<f64>,
        kv: Vector6<f64>,
        ki: Vector6<f64>,
        reference: Vector6<f64>,
    ) -> Result<Self, ControlError> {
        check_gain6(&kp, "K_P")?;
        check_gain6(&kv, "K_V")?;
        check_gain6(&ki, "K_I")?;
        check_finite6(&reference, "reference wrench")?;
        Ok(Self {
            kp,
            kv,
            ki,
            reference,
            dead_band: DeadBand6::default(),
            integral: Vector6::zeros(),
            integral_limit: 1.0e4,
            previous: None,
        })
    }

    /// Sets the reference wrench (force tracking).
    ///
    /// # Errors
    /// [`ControlError::NotFinite`].
    pub fn set_reference(&mut self, reference: Vector6<f64>) -> Result<(), ControlError> {
        check_finite6(&reference, "reference wrench")?;
        self.reference = reference;
        Ok(())
    }

    /// The reference wrench.
    pub fn reference(&self) -> Vector6<f64> {
        self.reference
    }

    /// A dead band on the force error (section 4.5 uses 0.45 lbf).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`].
    pub fn set_dead_band(&mut self, width: Vector6<f64>) -> Result<(), ControlError> {
        self.dead_band = pass_through(&width)?;
        Ok(())
    }

    /// Takes the gains and dead band of `other`, keeping this law's state (its integral
    /// and previous error): a law carried from one task phase into the next. (The gains
    /// were checked when `other` was built.)
    pub fn set_gains_from(&mut self, other: &ForcePid) {
        self.kp = other.kp;
        self.kv = other.kv;
        self.ki = other.ki;
        self.dead_band = other.dead_band;
    }

    /// The anti-windup bound on each component of `Σ e` (N·cycles).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for a bound that is not `> 0`.
    pub fn set_integral_limit(&mut self, limit: f64) -> Result<(), ControlError> {
        if limit.is_nan() || limit <= 0.0 {
            return Err(ControlError::InvalidParameter {
                what: "integral limit",
                reason: "must be > 0",
            });
        }
        self.integral_limit = limit;
        Ok(())
    }
}

impl CartesianLaw for ForcePid {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        let e = banded(&self.dead_band, s.wrench - self.reference)?;
        let de = self.previous.map_or(Vector6::zeros(), |p| e - p);
        self.previous = Some(e);
        let lim = self.integral_limit;
        self.integral = (self.integral + e).map(|x| x.clamp(-lim, lim));
        Ok(self.kp.component_mul(&e)
            + self.kv.component_mul(&de)
            + self.ki.component_mul(&self.integral))
    }

    fn reset(&mut self) {
        self.integral = Vector6::zeros();
        self.previous = None;
    }
}

/// Compliant control, eq. 4-11: the accommodative displacement is proportional to the force
/// error, `Δu = K_P (W − W_ref)` each cycle (fmc's sign, see the module doc). Thesis gains
/// `K_P = 0.003, 0.01, 0.03`, read as mm/lbf per cycle on the force axis.
#[derive(Debug, Clone, PartialEq)]
pub struct CompliantControl {
    kp: Vector6<f64>,
    reference: Vector6<f64>,
    dead_band: DeadBand6,
}

impl CompliantControl {
    /// Per-axis compliance `K_P` (m/N per cycle) and reference wrench.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] / [`ControlError::NotFinite`].
    pub fn new(kp: Vector6<f64>, reference: Vector6<f64>) -> Result<Self, ControlError> {
        check_gain6(&kp, "K_P")?;
        check_finite6(&reference, "reference wrench")?;
        Ok(Self {
            kp,
            reference,
            dead_band: DeadBand6::default(),
        })
    }

    /// Sets the reference wrench.
    ///
    /// # Errors
    /// [`ControlError::NotFinite`].
    pub fn set_reference(&mut self, reference: Vector6<f64>) -> Result<(), ControlError> {
        check_finite6(&reference, "reference wrench")?;
        self.reference = reference;
        Ok(())
    }

    /// A dead band on the force error.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`].
    pub fn set_dead_band(&mut self, width: Vector6<f64>) -> Result<(), ControlError> {
        self.dead_band = pass_through(&width)?;
        Ok(())
    }
}

impl CartesianLaw for CompliantControl {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        let e = banded(&self.dead_band, s.wrench - self.reference)?;
        Ok(self.kp.component_mul(&e))
    }
}

/// Hybrid position/force control (Raibert-Craig) in a task frame: a diagonal selection
/// matrix `S` (true = force-controlled axis) in the task frame `R_task` splits the six
/// directions; force axes run the [`ForcePid`] law on the task-frame wrench, motion axes
/// close a proportional loop on the pose error to the desired pose:
///
/// `Δu = R [ S Δu_f(Rᵀ W) + (I − S) K_x Rᵀ (u_d ⊖ u) ]`, `R = diag(R_task, R_task)`.
#[derive(Debug, Clone, PartialEq)]
pub struct HybridControl {
    task: Rotation3<f64>,
    selection: [bool; 6],
    force: ForcePid,
    kx: Vector6<f64>,
    desired: Pose,
}

impl HybridControl {
    /// Task-frame orientation in the base, selection (true = force), the force law (in task
    /// axes), per-cycle position gains `K_x` in `[0, 1]`, and the desired pose.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for position gains outside `[0, 1]`.
    pub fn new(
        task: Rotation3<f64>,
        selection: [bool; 6],
        force: ForcePid,
        kx: Vector6<f64>,
        desired: Pose,
    ) -> Result<Self, ControlError> {
        check_gain6(&kx, "K_x")?;
        if kx.iter().any(|x| *x > 1.0) {
            return Err(ControlError::InvalidParameter {
                what: "K_x",
                reason: "per-cycle position gains must be <= 1",
            });
        }
        if !desired.is_finite() || !task.matrix().iter().all(|x| x.is_finite()) {
            return Err(ControlError::NotFinite { what: "task frame" });
        }
        Ok(Self {
            task,
            selection,
            force,
            kx,
            desired,
        })
    }

    /// Sets the desired pose of the motion-controlled axes.
    pub fn set_desired(&mut self, desired: Pose) {
        self.desired = desired;
    }

    /// The force law (to change its reference).
    pub fn force_law_mut(&mut self) -> &mut ForcePid {
        &mut self.force
    }
}

fn rotate6(r: &Rotation3<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    let a = r * Vector3::new(v[0], v[1], v[2]);
    let b = r * Vector3::new(v[3], v[4], v[5]);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

impl CartesianLaw for HybridControl {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        let rt = self.task.inverse();
        let w_task = rotate6(&rt, &s.wrench);
        let du_f = self.force.step(&CartesianState {
            wrench: w_task,
            ..*s
        })?;
        let e_task = rotate6(&rt, &s.pose.error_to(&self.desired));
        let du_x = self.kx.component_mul(&e_task);
        let du = Vector6::from_fn(|i, _| if self.selection[i] { du_f[i] } else { du_x[i] });
        Ok(rotate6(&self.task, &du))
    }

    fn reset(&mut self) {
        self.force.reset();
    }
}

/// Admittance control: the commanded pose is the nominal pose plus an offset `x` that obeys
/// the target mass-damper-spring `M ẍ + D ẋ + K x = W − W_ref` per axis, integrated with
/// semi-implicit Euler at the control period. With `M = 0` it is a first-order
/// damper-spring (`ẋ = (W − W_ref − K x) / D`). The natural admittance for position-servoed
/// arms like the PowerCube; the thesis's inertia-damper and spring (eq. 4-2, 4-4) are its
/// special cases.
#[derive(Debug, Clone, PartialEq)]
pub struct Admittance {
    m: Vector6<f64>,
    d: Vector6<f64>,
    k: Vector6<f64>,
    reference: Vector6<f64>,
    nominal: Pose,
    x: Vector6<f64>,
    v: Vector6<f64>,
}

impl Admittance {
    /// Target inertia `M` (kg, kg·m²), damping `D` (N·s/m, `> 0`), stiffness `K` (N/m),
    /// per axis; reference wrench and nominal pose.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] unless `M, K >= 0` and `D > 0` on every axis.
    pub fn new(
        m: Vector6<f64>,
        d: Vector6<f64>,
        k: Vector6<f64>,
        reference: Vector6<f64>,
        nominal: Pose,
    ) -> Result<Self, ControlError> {
        check_gain6(&m, "M")?;
        check_gain6(&k, "K")?;
        check_gain6(&d, "D")?;
        if d.iter().any(|x| *x <= 0.0) {
            return Err(ControlError::InvalidParameter {
                what: "D",
                reason: "damping must be > 0 on every axis",
            });
        }
        check_finite6(&reference, "reference wrench")?;
        Ok(Self {
            m,
            d,
            k,
            reference,
            nominal,
            x: Vector6::zeros(),
            v: Vector6::zeros(),
        })
    }

    /// The current offset `x` from the nominal pose.
    pub fn offset(&self) -> Vector6<f64> {
        self.x
    }

    /// Sets the nominal pose (a moving reference).
    pub fn set_nominal(&mut self, nominal: Pose) {
        self.nominal = nominal;
    }
}

impl CartesianLaw for Admittance {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        check_state(s)?;
        let f = s.wrench - self.reference;
        for i in 0..6 {
            let rhs = f[i] - self.k[i] * self.x[i];
            if self.m[i] > 0.0 {
                // Semi-implicit Euler, implicit in the damping for stability at any D.
                self.v[i] = (self.m[i] * self.v[i] + s.dt * rhs) / (self.m[i] + s.dt * self.d[i]);
            } else {
                // First order: implicit in the stiffness.
                self.v[i] = (f[i] - self.k[i] * self.x[i]) / (self.d[i] + s.dt * self.k[i]);
            }
            self.x[i] += s.dt * self.v[i];
        }
        Ok(s.pose.error_to(&self.nominal.integrate(&self.x)))
    }

    fn reset(&mut self) {
        self.x = Vector6::zeros();
        self.v = Vector6::zeros();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_math::units::lbf_to_n;

    fn st(w: Vector6<f64>, pose: Pose) -> CartesianState {
        CartesianState {
            wrench: w,
            pose,
            dt: 1.0 / 15.0,
        }
    }

    #[test]
    fn accommodation_is_k_times_w_with_dead_band_eq_4_2() {
        let mut a = Accommodation::thesis();
        let w = Vector6::new(lbf_to_n(2.0), lbf_to_n(0.2), lbf_to_n(-4.0), 1.0, 1.0, 1.0);
        let du = a.step(&st(w, Pose::IDENTITY)).unwrap();
        assert!((du[0] - 7.0e-3).abs() < 1e-12); // 3.5 mm/lbf * 2 lbf
        assert_eq!(du[1], 0.0); // inside the 0.25 lbf band
        assert!((du[2] + 21.0e-3).abs() < 1e-12); // 5.25 * -4
        assert_eq!(du.fixed_rows::<3>(3).norm(), 0.0);
        let bad = Vector6::repeat(f64::NAN);
        assert!(a.step(&st(bad, Pose::IDENTITY)).is_err());
        assert!(Accommodation::new(Vector6::repeat(-1.0), Vector6::zeros()).is_err());
    }

    #[test]
    fn virtual_spring_displacement_is_k_w_about_equilibrium_eq_4_4() {
        let eq = Pose::from_translation(Vector3::new(0.0, -0.944, -0.007));
        let mut s = VirtualSpring::thesis(eq);
        let w = Vector6::new(lbf_to_n(1.0), lbf_to_n(1.0), lbf_to_n(1.0), 0.0, 0.0, 0.0);
        let du = s.step(&st(w, eq)).unwrap();
        assert!((du[0] - 0.010).abs() < 1e-12);
        assert!((du[1] - 0.003).abs() < 1e-12);
        assert!((du[2] - 0.007).abs() < 1e-12);
        // Released: it returns to the equilibrium.
        let away = eq.integrate(&Vector6::new(0.02, 0.0, 0.0, 0.0, 0.0, 0.0));
        let du = s.step(&st(Vector6::zeros(), away)).unwrap();
        assert!((away.integrate(&du).translation - eq.translation).norm() < 1e-12);
    }

    #[test]
    fn plane_fixture_moves_only_in_plane_eq_4_6_to_4_8() {
        let p = [
            Vector3::new(0.0, 0.0, 0.5),
            Vector3::new(1.0, 0.0, 0.5 + 1.0),
            Vector3::new(0.0, 1.0, 0.5),
        ];
        let mut f = VirtualFixture::plane(p, Vector3::new(1e-3, 2e-3, 3e-3), 0.0).unwrap();
        let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
        let pose = Pose::from_translation(p[0]);
        let du = f
            .step(&st(Vector6::new(3.0, -2.0, 7.0, 0.0, 0.0, 0.0), pose))
            .unwrap();
        let dp = Vector3::new(du[0], du[1], du[2]);
        assert!(dp.dot(&n).abs() < 1e-12);
        assert!(dp.norm() > 1e-4);
        // A drifted pose is pulled back onto the plane.
        let off = Pose::from_translation(p[0] + n * 0.01);
        let du = f.step(&st(Vector6::zeros(), off)).unwrap();
        let back = off.translation + Vector3::new(du[0], du[1], du[2]);
        assert!(f.distance(&back) < 1e-12);
        let proj = f.projector();
        assert!((proj * proj - proj).amax() < 1e-12);
        // Line fixture.
        let mut l =
            VirtualFixture::line(Vector3::zeros(), Vector3::x(), Vector3::repeat(1e-3), 0.0)
                .unwrap();
        let du = l
            .step(&st(
                Vector6::new(1.0, 1.0, 1.0, 0.0, 0.0, 0.0),
                Pose::IDENTITY,
            ))
            .unwrap();
        assert!((du[0] - 1e-3).abs() < 1e-12 && du[1].abs() < 1e-15 && du[2].abs() < 1e-15);
        assert!(VirtualFixture::plane([p[0], p[0], p[2]], Vector3::zeros(), 0.0).is_err());
    }

    #[test]
    fn force_pid_is_the_delta_form_of_eq_4_10() {
        let kp = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        let kv = Vector6::new(0.0, 0.0, 2.0, 0.0, 0.0, 0.0);
        let ki = Vector6::new(0.0, 0.0, 0.5, 0.0, 0.0, 0.0);
        let r = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
        let mut pid = ForcePid::new(kp, kv, ki, r).unwrap();
        let w1 = Vector6::new(0.0, 0.0, 4.0, 0.0, 0.0, 0.0); // e = -6
        let du1 = pid.step(&st(w1, Pose::IDENTITY)).unwrap();
        assert!((du1[2] - (-6.0 + 0.0 + 0.5 * -6.0)).abs() < 1e-12);
        let w2 = Vector6::new(0.0, 0.0, 8.0, 0.0, 0.0, 0.0); // e = -2, de = 4, sum = -8
        let du2 = pid.step(&st(w2, Pose::IDENTITY)).unwrap();
        assert!((du2[2] - (-2.0 + 2.0 * 4.0 + 0.5 * -8.0)).abs() < 1e-12);
        pid.reset();
        let du3 = pid.step(&st(w2, Pose::IDENTITY)).unwrap();
        assert!((du3[2] - (-2.0 - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn compliant_control_is_proportional_eq_4_11() {
        let kp = gains_mm_per_lbf([0.0, 0.0, 0.01]);
        let r = Vector6::new(0.0, 0.0, lbf_to_n(5.0), 0.0, 0.0, 0.0);
        let mut c = CompliantControl::new(kp, r).unwrap();
        let du = c.step(&st(Vector6::zeros(), Pose::IDENTITY)).unwrap();
        // No contact: moves down (into the surface) by 0.01 mm/lbf * 5 lbf.
        assert!((du[2] + 0.05e-3).abs() < 1e-12);
        let du = c.step(&st(r, Pose::IDENTITY)).unwrap();
        assert_eq!(du, Vector6::zeros());
    }

    #[test]
    fn hybrid_separates_force_and_motion_axes() {
        let task = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3);
        let mut sel = [false; 6];
        sel[2] = true;
        let pid = ForcePid::new(
            Vector6::repeat(1e-3),
            Vector6::zeros(),
            Vector6::zeros(),
            Vector6::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0),
        )
        .unwrap();
        let desired = Pose::from_translation(Vector3::new(0.1, 0.0, 0.0));
        let mut h = HybridControl::new(task, sel, pid, Vector6::repeat(0.5), desired).unwrap();
        // A large x force does not move the motion axes; the z force error moves z.
        let w = Vector6::new(100.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let du = h.step(&st(w, Pose::IDENTITY)).unwrap();
        assert!((du[0] - 0.05).abs() < 1e-12 && du[1].abs() < 1e-12);
        assert!((du[2] + 5e-3).abs() < 1e-12);
    }

    #[test]
    fn admittance_settles_to_w_over_k() {
        let k = Vector6::repeat(1000.0);
        let mut a = Admittance::new(
            Vector6::repeat(1.0),
            Vector6::repeat(100.0),
            k,
            Vector6::zeros(),
            Pose::IDENTITY,
        )
        .unwrap();
        let w = Vector6::new(10.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut pose = Pose::IDENTITY;
        // One step: v = dt F / (M + dt D)
        let du = a
            .step(&CartesianState {
                wrench: w,
                pose,
                dt: 0.01,
            })
            .unwrap();
        assert!((du[0] - 0.01 * (0.01 * 10.0 / (1.0 + 0.01 * 100.0))).abs() < 1e-12);
        pose = pose.integrate(&du);
        for _ in 0..5000 {
            let du = a
                .step(&CartesianState {
                    wrench: w,
                    pose,
                    dt: 0.01,
                })
                .unwrap();
            pose = pose.integrate(&du);
        }
        assert!((pose.translation.x - 0.01).abs() < 1e-9);
    }
}
