//! The robot model: a serial chain of joints and the rigid links they move.

use fmc_math::Pose;
use nalgebra::{Matrix3, Unit, Vector3, Vector6};

/// A serial robot: joints from the base to the tip, the link each joint moves, an optional
/// tool frame, an optional force/torque sensor mounting, and gravity.
///
/// Units are SI throughout (m, rad, kg, kg·m², N, N·m). Link `i` is the body moved by
/// joint `i`; its frame is the joint's frame after the joint's motion (for modified-DH
/// joints, the DH frame `i` of Craig's convention, as in the thesis's appendix A).
///
/// A model built by a loader has been validated ([`RobotModel::validate`]); a model built
/// by hand should be validated before use.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// Human-readable name.
    pub name: String,
    /// Gravitational acceleration in the base frame, m/s² (e.g. `[0, 0, -9.81]`).
    pub gravity: Vector3<f64>,
    /// Joints from base to tip; `joints.len()` is the number of degrees of freedom.
    pub joints: Vec<Joint>,
    /// `links[i]` is the body moved by `joints[i]`; same length as `joints`.
    pub links: Vec<Link>,
    /// Pose of the tool frame in the last link's frame, if the model has a tool.
    pub tool: Option<Pose>,
    /// The wrist force/torque sensor, if the model has one.
    pub ft_sensor: Option<FtSensorMount>,
}

/// The kind of motion a joint allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the joint axis; the joint value is an angle in radians.
    Revolute,
    /// Translation along the joint axis; the joint value is a length in metres.
    Prismatic,
}

/// Where a joint sits on its parent link and about which axis it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointGeometry {
    /// Craig's modified Denavit-Hartenberg parameters (the thesis's appendix A): the
    /// transform from link `i−1` to link `i` is
    /// `RotX(alpha) · TransX(a) · RotZ(θ) · TransZ(d)`, the joint axis is `z_i`, and the
    /// joint variable adds to `θ` (revolute: `θ = theta + q + offset`) or to `d`
    /// (prismatic: `d = d + q + offset`).
    ModifiedDh {
        /// Link twist `α_{i−1}`, rad.
        alpha: f64,
        /// Link length `a_{i−1}`, m.
        a: f64,
        /// Link offset `d_i`, m (the constant part for a prismatic joint).
        d: f64,
        /// Joint angle `θ_i`, rad (the constant part for a revolute joint; usually 0, with
        /// the thesis's offsets in [`Joint::offset`]).
        theta: f64,
    },
    /// A general fixed transform followed by motion about an axis, as URDF joints: the
    /// transform from the parent link to this link is `origin · Motion(axis, q + offset)`.
    Fixed {
        /// Pose of the joint frame (at `q + offset = 0`) in the parent link's frame.
        origin: Pose,
        /// Unit joint axis in the joint frame.
        axis: Unit<Vector3<f64>>,
    },
}

/// One joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name (from the file, or `joint<i>` with `i` counted from 1).
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Placement on the parent link and axis.
    pub geometry: JointGeometry,
    /// Constant added to the joint value before it moves the link (rad or m): the
    /// "Offsets" column of the thesis's appendix A table.
    pub offset: f64,
    /// Limits, when the joint has them (a continuous revolute joint has none).
    pub limits: Option<JointLimits>,
    /// The actuator module driving this joint (e.g. `"PR 110"`), if known.
    pub module: Option<String>,
}

/// Joint limits. Positions are joint values `q` (before [`Joint::offset`] is added).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit, rad or m.
    pub min: f64,
    /// Upper position limit, rad or m.
    pub max: f64,
    /// Largest speed, rad/s or m/s, if given.
    pub max_velocity: Option<f64>,
    /// Largest torque (N·m) or force (N), if given.
    pub max_effort: Option<f64>,
}

impl JointLimits {
    /// Whether `q` lies within `[min, max]`.
    #[inline]
    pub fn contains(&self, q: f64) -> bool {
        q >= self.min && q <= self.max
    }

    /// `q` clamped to `[min, max]`.
    #[inline]
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.min, self.max)
    }
}

/// Inertial parameters of one rigid link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Name (from the file, or `link<i>` with `i` counted from 1).
    pub name: String,
    /// Mass, kg (zero for a massless link).
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the link frame's orientation, kg·m².
    pub inertia: Matrix3<f64>,
}

/// A wrist force/torque sensor and how it is mounted (thesis section 3.1.2, appendix E).
#[derive(Debug, Clone, PartialEq)]
pub struct FtSensorMount {
    /// Sensor model, e.g. `"ATI Gamma FT 30/100"`.
    pub model: String,
    /// Pose of the sensor frame *S* in the tool frame *T* (appendix E: `R_S^T`).
    pub tool_from_sensor: Pose,
    /// Diagonal of the sensor's stiffness (eq. 3-6): N/m for the three forces, N·m/rad
    /// for the three moments.
    pub stiffness: Option<Vector6<f64>>,
    /// Rated capacity, if known.
    pub capacity: Option<FtCapacity>,
    /// Highest output rate, Hz.
    pub max_rate_hz: Option<f64>,
    /// Serial baud rate the sensor's controller is set to.
    pub serial_baud: Option<u32>,
    /// Signal-to-noise ratio (the thesis quotes 75, i.e. noise ≈ 1/75 of full scale).
    pub signal_to_noise: Option<f64>,
}

/// Rated load capacity of a six-axis force/torque sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtCapacity {
    /// Along the sensor's z axis, N.
    pub axial_force: f64,
    /// Along the sensor's x and y axes, N.
    pub transverse_force: f64,
    /// About any axis, N·m.
    pub torque: f64,
}

impl RobotModel {
    /// The number of joints (degrees of freedom).
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The sum of the link masses, kg.
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }
}
