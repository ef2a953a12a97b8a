//! The immutable kinematic model of a serial chain.

use fmc_math::Pose;
use fmc_model::{JointGeometry, JointKind, JointLimits, Link, RobotModel};
use nalgebra::{Unit, Vector3};

/// One joint, normalised to "fixed transform, then motion about an axis".
///
/// The transform from link `i−1` to link `i` is `fixed · Motion(axis, q + offset)`, where
/// the motion is a rotation about `axis` (revolute) or a translation along it (prismatic).
/// Modified-DH joints are folded into this form once, when the chain is built:
/// `RotX(α)·TransX(a)·RotZ(θ)·TransZ(d)` becomes `fixed = RotX(α)·TransX(a)·TransZ(d)`
/// with motion about `z` (revolute, the constant `θ` moved into the offset), or
/// `fixed = RotX(α)·TransX(a)·RotZ(θ)·TransZ(d)` with motion along `z` (prismatic).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// Name of the joint in the model.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Pose of the joint frame at zero motion in the parent link's frame.
    pub fixed: Pose,
    /// Unit axis of motion in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Whether `axis` is exactly `+z` (every DH joint): forward kinematics takes a cheaper
    /// path then.
    pub(crate) axis_is_z: bool,
    /// For a revolute modified-DH joint, `(cos α, sin α, a, d)`: forward kinematics then
    /// applies `RotX(α)·TransX(a)·TransZ(d)·RotZ(θ)` as column mixes instead of a full
    /// transform product.
    pub(crate) dh: Option<[f64; 4]>,
    /// Constant added to the joint value, rad or m (includes a DH joint's constant `θ`).
    pub offset: f64,
    /// Position, velocity and effort limits, if any.
    pub limits: Option<JointLimits>,
    /// The model's original description of the joint (kept for analytic solvers that need
    /// the DH structure).
    pub geometry: JointGeometry,
}

/// The immutable kinematic and inertial model of a serial chain, built once from a
/// [`RobotModel`]; algorithms take it by shared reference together with a mutable
/// [`crate::ChainData`] workspace (the model/data split of Pinocchio).
///
/// Frames are numbered as in the thesis's appendix A: frame 0 is the base, frame `i`
/// (`1 ≤ i ≤ N`) is fixed to link `i`, the body moved by joint `i`; the joint values are
/// `q[0..N]`, so `q[i−1]` drives frame `i`. The tool frame is fixed to link `N`.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    name: String,
    joints: Vec<ChainJoint>,
    links: Vec<Link>,
    tool: Pose,
    has_tool: bool,
    gravity: Vector3<f64>,
}

impl Chain {
    /// Builds the chain of a model. The model must be valid ([`RobotModel::validate`]);
    /// every loader of `fmc-model` returns valid models.
    pub fn from_model(model: &RobotModel) -> Chain {
        let joints = model
            .joints
            .iter()
            .map(|j| {
                let (fixed, axis, extra_offset) = match (j.geometry, j.kind) {
                    (JointGeometry::ModifiedDh { alpha, a, d, theta }, JointKind::Revolute) => (
                        Pose::modified_dh(alpha, a, 0.0, d),
                        Vector3::z_axis(),
                        theta,
                    ),
                    (JointGeometry::ModifiedDh { alpha, a, d, theta }, JointKind::Prismatic) => (
                        Pose::modified_dh(alpha, a, theta, d),
                        Vector3::z_axis(),
                        0.0,
                    ),
                    (JointGeometry::Fixed { origin, axis }, _) => (origin, axis, 0.0),
                };
                let axis_is_z = axis.x == 0.0 && axis.y == 0.0 && axis.z == 1.0;
                let dh = match (j.geometry, j.kind) {
                    (JointGeometry::ModifiedDh { alpha, a, d, .. }, JointKind::Revolute) => {
                        let (sa, ca) = alpha.sin_cos();
                        Some([ca, sa, a, d])
                    }
                    _ => None,
                };
                ChainJoint {
                    name: j.name.clone(),
                    kind: j.kind,
                    fixed,
                    axis,
                    axis_is_z,
                    dh,
                    offset: j.offset + extra_offset,
                    limits: j.limits,
                    geometry: j.geometry,
                }
            })
            .collect();
        Chain {
            name: model.name.clone(),
            joints,
            links: model.links.clone(),
            tool: model.tool.unwrap_or(Pose::IDENTITY),
            has_tool: model.tool.is_some(),
            gravity: model.gravity,
        }
    }

    /// Name of the robot.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of joints (degrees of freedom), `N`.
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The joints, base to tip.
    #[inline]
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// Inertial parameters of link `i` (`1 ≤ i ≤ N`), as `links()[i − 1]`.
    #[inline]
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Pose of the tool frame in frame `N` (identity when the model has no tool).
    #[inline]
    pub fn tool(&self) -> &Pose {
        &self.tool
    }

    /// Whether the model defines a tool frame.
    #[inline]
    pub fn has_tool(&self) -> bool {
        self.has_tool
    }

    /// Gravitational acceleration in the base frame, m/s².
    #[inline]
    pub fn gravity(&self) -> &Vector3<f64> {
        &self.gravity
    }

    /// Whether every joint value of `q` lies within its limits (joints without limits
    /// accept any finite value).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && self
                .joints
                .iter()
                .zip(q)
                .all(|(j, &qi)| qi.is_finite() && j.limits.is_none_or(|l| l.contains(qi)))
    }

    /// The lower and upper limit of joint `i` (0-based), `(-∞, ∞)` when it has none.
    pub fn limits_of(&self, i: usize) -> (f64, f64) {
        self.joints[i]
            .limits
            .map_or((f64::NEG_INFINITY, f64::INFINITY), |l| (l.min, l.max))
    }
}
