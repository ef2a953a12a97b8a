//! What a task is, in SI: the robot and its start pose, the limits, and a list of phases,
//! each a control law over the task frame with its exit conditions (figure 4-17 and the
//! task frame formalism of section 2.2.2). [`crate::Task`] files are read into these
//! types (`docs/task-format.md`).
//!
//! **Gains are per control cycle** here, at the task's rate: the position-based laws of
//! chapter 4 are delta controllers (section 4.8). Task files give them rate-independent
//! (`kp_m_per_s_per_n`) unless a key says per cycle; the file reader converts with the
//! task's period `T` (`K_cycle = K T` for a proportional gain, `K T²` for an integral one,
//! `K` for a derivative one).

use fmc_math::Pose;
use fmc_math::nalgebra::{Rotation3, Vector3, Vector6};

use crate::profile::Profile;

/// The force law of the force-controlled axes (per cycle, SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawSpec {
    /// Pure force PID (eq. 4-10), per-cycle (delta) form:
    /// `Δu = K_P e + K_V Δe + K_I Σe`.
    Pid {
        /// Proportional gain, m/N (rad/(N·m) on moment axes) per cycle.
        kp: f64,
        /// Derivative gain on the per-cycle error difference, m/N.
        kv: f64,
        /// Integral gain on the per-cycle sum, m/N per cycle.
        ki: f64,
    },
    /// Compliant control (eq. 4-11): `Δu = K_P e`.
    Compliant {
        /// Compliance gain, m/N per cycle.
        kp: f64,
    },
}

impl LawSpec {
    /// The gains `(K_P, K_V, K_I)` (zero for the terms a law does not have).
    pub fn gains(&self) -> (f64, f64, f64) {
        match *self {
            Self::Pid { kp, kv, ki } => (kp, kv, ki),
            Self::Compliant { kp } => (kp, 0.0, 0.0),
        }
    }

    /// The law with every gain multiplied by `k`.
    pub fn scaled(&self, k: f64) -> Self {
        match *self {
            Self::Pid { kp, kv, ki } => Self::Pid {
                kp: kp * k,
                kv: kv * k,
                ki: ki * k,
            },
            Self::Compliant { kp } => Self::Compliant { kp: kp * k },
        }
    }

    /// Short name (`pid`, `compliant`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pid { .. } => "pid",
            Self::Compliant { .. } => "compliant",
        }
    }
}

/// How one task-frame direction is controlled in a phase (section 2.2.2: an artificial
/// constraint on force or on motion, the other being natural).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum AxisSpec {
    /// The contact force (N) or moment (N·m) that the environment applies to the tool along
    /// this axis follows the profile (time since contact, eq. 4-12), by the phase's force
    /// law.
    Force(Profile),
    /// The tool moves at this velocity (m/s, rad/s; time since the phase began).
    Velocity(Profile),
    /// The tool is at this offset (m, rad) from where the phase began.
    Position(Profile),
    /// The tool holds where the phase began.
    #[default]
    Hold,
}

impl AxisSpec {
    /// Whether force-controlled.
    pub fn is_force(&self) -> bool {
        matches!(self, Self::Force(_))
    }
}

/// The six axes `[x, y, z, rx, ry, rz]` of a task frame.
pub const AXIS_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// A plane or line of a virtual fixture (eq. 4-6..4-8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FixtureGeometry {
    /// The plane through three points (m, base frame).
    PlanePoints([Vector3<f64>; 3]),
    /// The plane through the tool point at the phase's start, with this unit normal.
    PlaneNormal(Vector3<f64>),
    /// The line through two points (m, base frame).
    LinePoints([Vector3<f64>; 2]),
    /// The line through the tool point at the phase's start, along this unit direction.
    LineDirection(Vector3<f64>),
}

/// The control law of one phase.
#[derive(Debug, Clone, PartialEq)]
pub enum PhaseLaw {
    /// Hybrid force/motion control in the task frame (section 2.2.2; Raibert-Craig): each
    /// axis force-, velocity- or position-controlled, or held. Pure force PID (eq. 4-10)
    /// and compliant control (eq. 4-11) are this with one force axis; an approach or a
    /// retract is this with no force axis.
    TaskFrame {
        /// The law on the force axes (`None`: no force axis).
        force: Option<LawSpec>,
        /// The law on the moment axes (`None`: no moment axis).
        moment: Option<LawSpec>,
        /// The axes.
        axes: [AxisSpec; 6],
        /// Dead band on the force error, N (force axes) and N·m (moment axes).
        dead_band: (f64, f64),
        /// The force reference's floor, N (the thesis's 0.45 lbf of section 4.5 read as a
        /// floor: the tool does not leave the surface at the zeros of `|sin|`).
        reference_floor: f64,
    },
    /// Accommodation (eq. 4-2): `Δu = K W` after a dead band.
    Accommodation {
        /// Per-axis gains, m/N and rad/(N·m) per cycle.
        gain: Vector6<f64>,
        /// Dead band half-widths, N and N·m.
        dead_band: Vector6<f64>,
    },
    /// The virtual spring (eq. 4-4): `u = u* + K W`.
    Spring {
        /// Compliance, m/N and rad/(N·m).
        compliance: Vector6<f64>,
        /// Dead band half-widths.
        dead_band: Vector6<f64>,
        /// The equilibrium `u*` (`None`: the pose the phase began with).
        equilibrium: Option<Pose>,
    },
    /// A virtual fixture (section 4.2.1.2): accommodation projected on a plane or a line.
    Fixture {
        /// Where the tool may move.
        geometry: FixtureGeometry,
        /// Force gains per axis, m/N per cycle.
        gain: Vector3<f64>,
        /// Force dead band, N.
        dead_band: f64,
    },
    /// Admittance: `M ẍ + D ẋ + K x = W − W_ref` per axis about the pose the phase began
    /// with. Axes with zero damping are held.
    Admittance {
        /// Target inertia, kg and kg·m².
        mass: Vector6<f64>,
        /// Damping, N·s/m and N·m·s/rad (`0`: the axis is held).
        damping: Vector6<f64>,
        /// Stiffness, N/m and N·m/rad.
        stiffness: Vector6<f64>,
        /// Reference wrench, N and N·m.
        reference: Vector6<f64>,
    },
    /// Cartesian impedance at the torque level (`fmc_control::Impedance`): the tool
    /// renders `F = K (P₀ ⊖ x) − D ẋ` about the pose the phase began with, `τ = Jᵀ F + g(q)`.
    /// Needs an arm that takes joint torques.
    Impedance {
        /// Stiffness, N/m and N·m/rad.
        stiffness: Vector6<f64>,
        /// Damping, N·s/m and N·m·s/rad.
        damping: Vector6<f64>,
    },
    /// Active stiffness (Salisbury; `fmc_control::ActiveStiffness`):
    /// `τ = Jᵀ K J (q₀ − q) − D_q q̇ + g(q)` about the joints the phase began with. Needs an
    /// arm that takes joint torques.
    ActiveStiffness {
        /// Cartesian stiffness, N/m and N·m/rad.
        stiffness: Vector6<f64>,
        /// Joint damping `D_q`, N·m·s/rad: one value for every joint, or one per joint.
        joint_damping: Vec<f64>,
    },
}

impl PhaseLaw {
    /// Whether the law commands joint torques (the others command displacements of a
    /// position-servoed arm).
    pub fn is_torque_level(&self) -> bool {
        matches!(self, Self::Impedance { .. } | Self::ActiveStiffness { .. })
    }

    /// Short name of the law fmc runs (a file's `guarded-approach` runs as `move`, its
    /// `hybrid` as `pid`; [`PhaseSpec::kind`] is the kind as written).
    pub fn name(&self) -> &'static str {
        match self {
            Self::TaskFrame { force: Some(l), .. } => l.name(),
            Self::TaskFrame {
                force: None,
                moment: Some(l),
                ..
            } => l.name(),
            Self::TaskFrame { .. } => "move",
            Self::Accommodation { .. } => "accommodation",
            Self::Spring { .. } => "spring",
            Self::Fixture {
                geometry: FixtureGeometry::PlanePoints(_) | FixtureGeometry::PlaneNormal(_),
                ..
            } => "plane-fixture",
            Self::Fixture { .. } => "line-fixture",
            Self::Admittance { .. } => "admittance",
            Self::Impedance { .. } => "impedance",
            Self::ActiveStiffness { .. } => "active-stiffness",
        }
    }
}

/// When a phase ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Condition {
    /// The force along the task's contact normal exceeds this, N: contact (its first
    /// occurrence is the task's contact time `t_c`).
    Contact(f64),
    /// The phase has lasted this long, s.
    After(f64),
    /// The commanded tool point has moved this far from where the phase began, m.
    Moved(f64),
    /// The force along the contact normal has fallen below this, N (contact lost).
    ForceBelow(f64),
}

/// Where a phase goes when a condition holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exit {
    /// The condition.
    pub when: Condition,
    /// The index of the next phase; `phases.len()` ends the task.
    pub goto: usize,
}

/// One phase of a task.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSpec {
    /// Name (unique in the task).
    pub name: String,
    /// The phase's `kind` as the task file writes it (`guarded-approach`, `hybrid`, ...;
    /// the contact form's phases: `move` for the approach and the retract, the law's kind
    /// for the transition and the contact). fmc may run it as another law: a guarded
    /// approach is a `move` with a contact exit, `hybrid` is `pid` with motion axes
    /// ([`PhaseLaw::name`] says which).
    pub kind: String,
    /// The law.
    pub law: PhaseLaw,
    /// Orientation of the task frame in the base.
    pub frame: Rotation3<f64>,
    /// Factor on the law's output (`(0, 1]`; the thesis's impact damping in the contact
    /// transition).
    pub gain_scale: f64,
    /// Keep the previous phase's law state (integrator, previous error) when its law is
    /// the same kind.
    pub carry_state: bool,
    /// Exit conditions, checked in order each cycle.
    pub exits: Vec<Exit>,
}

/// The start pose of a task.
#[derive(Debug, Clone, PartialEq)]
pub enum StartPose {
    /// Joint values, rad (m for prismatic joints).
    Joints(Vec<f64>),
    /// A tool position (m, base frame) and, optionally, orientation, solved by inverse
    /// kinematics from the cell's start pose.
    Tool {
        /// Position, m.
        position: Vector3<f64>,
        /// Orientation (`None`: the orientation at the cell's start pose).
        orientation: Option<Rotation3<f64>>,
    },
}

/// The arm plant of a simulated cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantFidelity {
    /// Joint position servos (the PowerCube's own loops): the thesis's set-up.
    PositionServo,
    /// The rigid-body dynamics of the robot under computed-torque position servos.
    RigidBody,
}

/// Redundancy resolution for arms with more than six joints (eq. 5-18, 5-34).
#[derive(Debug, Clone, PartialEq)]
pub struct Redundancy {
    /// The null-space criterion.
    pub criterion: NullSpaceCriterion,
    /// Null-space step gain, rad per unit gradient per cycle.
    pub gain: f64,
    /// Diagonal of `W⁻¹`, one per joint (`None`: all 1).
    pub weights: Option<Vec<f64>>,
}

/// A table 5-5 criterion for the null space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NullSpaceCriterion {
    /// None: the minimum-norm solution.
    None,
    /// Minimise the joint-range criterion (stay mid-range).
    JointRange,
    /// Maximise the manipulability.
    Manipulability,
}

/// Safety limits a task sets (tighter than the cell's; `None`: the cell's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskLimits {
    /// Largest contact force on each base axis, N.
    pub max_force_n: Option<[f64; 3]>,
    /// Largest moment on each base axis, N·m.
    pub max_moment_nm: Option<[f64; 3]>,
    /// Largest tool speed, m/s.
    pub max_speed_m_per_s: Option<f64>,
    /// The box the tool point must stay in, m, base frame.
    pub workspace_m: Option<([f64; 3], [f64; 3])>,
    /// Largest following error of any joint, rad (m for a prismatic joint).
    pub following_error_rad: Option<f64>,
    /// Longest time out of contact in a contact phase before a stop (the contact
    /// time-out), s.
    pub contact_timeout_s: Option<f64>,
}

/// The single-law contact task of the thesis's chapter 4 (figure 4-17): approach along
/// `approach_direction`, contact transition at reduced gain, controlled contact under one
/// force law, retract. [`crate::Task::from_contact`] makes it a [`crate::Task`].
#[derive(Debug, Clone, PartialEq)]
pub struct ContactTask {
    /// Name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// The robot file.
    pub robot: std::path::PathBuf,
    /// The environment file, if any.
    pub environment: Option<std::path::PathBuf>,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Length of the run, s.
    pub duration: f64,
    /// Noise seed.
    pub seed: u64,
    /// Unit approach direction (base frame).
    pub approach_direction: Vector3<f64>,
    /// Approach speed, m/s.
    pub approach_speed: f64,
    /// Contact threshold, N.
    pub contact_threshold: f64,
    /// Transition length, s (0: none).
    pub transition_time: f64,
    /// Gain factor in the transition, `(0, 1]`.
    pub transition_gain_scale: f64,
    /// Time in controlled contact before the retract, s (`INFINITY`: never).
    pub contact_time: f64,
    /// The force law (per cycle).
    pub law: LawSpec,
    /// Floor of the force reference, N.
    pub dead_band: f64,
    /// Force reference along the contact normal, N, over the time since contact.
    pub reference: Profile,
    /// Retract distance, m.
    pub retract_distance: f64,
    /// Retract speed, m/s.
    pub retract_speed: f64,
}

/// The rotation whose z axis is `z` (unit): the task frame of a contact along `z`.
pub fn frame_with_z(z: &Vector3<f64>) -> Rotation3<f64> {
    let z = z.normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper - z * helper.dot(&z);
    let x = x.normalize();
    let y = z.cross(&x);
    Rotation3::from_matrix_unchecked(fmc_math::nalgebra::Matrix3::from_columns(&[x, y, z]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_with_z_is_a_rotation_with_that_z() {
        for z in [
            Vector3::z(),
            -Vector3::z(),
            Vector3::new(1.0, 2.0, -0.5),
            Vector3::x(),
        ] {
            let r = frame_with_z(&z);
            let m = r.matrix();
            assert!((m.transpose() * m - fmc_math::nalgebra::Matrix3::identity()).amax() < 1e-12);
            assert!((m.determinant() - 1.0).abs() < 1e-12);
            assert!((m.column(2) - z.normalize()).amax() < 1e-12);
        }
        assert_eq!(frame_with_z(&Vector3::z()), Rotation3::identity());
    }
}
