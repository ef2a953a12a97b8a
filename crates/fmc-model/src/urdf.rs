//! Loading a serial chain from a URDF robot description (parsed by the `urdf-rs` crate).
//!
//! The URDF's links and joints form a tree. The loader takes the path from the root link
//! (the one no joint has as its child) to a tip link (by default the tree's single leaf)
//! and turns it into a [`RobotModel`]:
//!
//! * `revolute`, `continuous` and `prismatic` joints become model joints with
//!   [`JointGeometry::Fixed`]: the joint's `<origin>` (with the fixed joints before it
//!   composed in) and its unit `<axis>` (default `1 0 0`, as URDF; a zero-length axis is an
//!   error). `revolute` and `prismatic` joints take their position limits from
//!   `<limit lower upper>` and, when given and positive, their speed and effort limits from
//!   `velocity` and `effort` (zero means "not given"); a `continuous` joint has no limits
//!   (its `velocity` and `effort` are dropped: [`JointLimits`] holds speed and effort
//!   limits only together with position limits).
//!   A revolute or prismatic joint with `lower = upper` (which is also what a missing
//!   `<limit>` reads as before URDF 1.2) is an error; a URDF 1.2 joint with no position
//!   limits at all has none. The model joint is named as the URDF joint, its link as the
//!   URDF child link.
//! * `fixed` joints are merged away. Before the first movable joint they only move the
//!   origin of the first joint (the links there are the fixed base, whose inertia is
//!   ignored). Between movable joints, a fixed joint's origin is composed into the next
//!   movable joint's origin and its child link's mass is merged into the preceding moving
//!   link. After the last movable joint, the fixed joints' origins compose into the
//!   model's [`tool`](RobotModel::tool) pose and their links' masses merge into the last
//!   link.
//! * Merging combines masses, centres of mass and inertias exactly: each inertia is
//!   rotated into the receiving link's frame (`I' = R I Rᵀ`, also for the rotation of the
//!   link's own `<inertial><origin rpy>`), and moved to the combined centre of mass by the
//!   parallel-axis theorem.
//! * Links hanging off the chain through fixed joints only (a camera bracket, say), and
//!   links fixed beyond the tip, are merged the same way. Side branches with movable joints cannot be represented by a
//!   serial model and are left out (with a `tracing` warning).
//! * `floating`, `planar` and `spherical` joints on the chain, and `mimic` joints, are
//!   unsupported (an error); elsewhere in the tree they are ignored.
//!
//! Gravity is `[0, 0, -9.81]` m/s². The model is validated at the end; URDF errors name
//! the joint or link (URDF errors have no line numbers).

use std::collections::HashMap;
use std::path::Path;

use fmc_math::Pose;
use nalgebra::{Matrix3, Vector3};

use crate::error::{Item, ModelError, Problem};
use crate::model::{Joint, JointGeometry, JointKind, JointLimits, Link, RobotModel};
use crate::validate;

/// The default gravity, m/s², in the base frame.
const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

impl RobotModel {
    /// Reads the serial chain from the root link to `tip` (by default the single leaf
    /// link) out of URDF text, as described in the [`urdf`](crate::urdf) module.
    ///
    /// `file` is only used to name the file in errors. The model is validated.
    ///
    /// ```
    /// use fmc_model::RobotModel;
    /// let urdf = r#"<robot name="pendulum">
    ///   <link name="base"/>
    ///   <link name="arm">
    ///     <inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
    ///       <inertia ixx="0.1" iyy="0.1" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    ///   </link>
    ///   <joint name="hinge" type="continuous">
    ///     <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    ///   </joint>
    /// </robot>"#;
    /// let model = RobotModel::from_urdf_str(urdf, None, None)?;
    /// assert_eq!(model.dof(), 1);
    /// assert_eq!(model.joints[0].name, "hinge");
    /// assert!(model.joints[0].limits.is_none());
    /// # Ok::<(), fmc_model::ModelError>(())
    /// ```
    pub fn from_urdf_str(
        text: &str,
        file: Option<&Path>,
        tip: Option<&str>,
    ) -> Result<RobotModel, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Urdf {
            file: None,
            joint: None,
            link: None,
            message: one_line(&e.to_string()),
        });
        robot
            .and_then(|r| chain(&r, tip))
            .and_then(|m| m.validate().map(|()| m))
            .map_err(|e| e.in_file(file))
    }
}

/// Reads the serial chain from the root link to `tip` (by default the single leaf link)
/// out of a URDF file; see [`RobotModel::from_urdf_str`].
///
/// ```no_run
/// let arm = fmc_model::load_urdf("fixtures/robots/redundant7.urdf".as_ref(), Some("tool0"))?;
/// assert_eq!(arm.dof(), 7);
/// # Ok::<(), fmc_model::ModelError>(())
/// ```
pub fn load_urdf(path: &Path, tip: Option<&str>) -> Result<RobotModel, ModelError> {
    let text = std::fs::read_to_string(path).map_err(|error| ModelError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    RobotModel::from_urdf_str(&text, Some(path), tip)
}

/// The message made one line.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

fn urdf_error(joint: Option<&str>, link: Option<&str>, message: String) -> ModelError {
    ModelError::Urdf {
        file: None,
        joint: joint.map(str::to_owned),
        link: link.map(str::to_owned),
        message,
    }
}

fn invalid(item: Item, field: &str, problem: Problem) -> ModelError {
    ModelError::Invalid {
        file: None,
        line: None,
        item,
        field: field.to_owned(),
        problem,
    }
}

fn unsupported(item: Item, feature: &str) -> ModelError {
    ModelError::Unsupported {
        file: None,
        line: None,
        item,
        feature: feature.to_owned(),
    }
}

/// A URDF `<origin xyz rpy>` as a pose, checked finite.
fn origin_pose(o: &urdf_rs::Pose) -> Result<Pose, Problem> {
    validate::all_finite(o.xyz.iter().chain(o.rpy.iter()))?;
    let ([x, y, z], [r, p, w]) = (o.xyz.0, o.rpy.0);
    Ok(Pose::from_fixed_angles(x, y, z, r, p, w))
}

/// Mass, centre of mass and inertia (about the centre of mass) of a rigid body, in the
/// frame of the link that carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Body {
    pub(crate) mass: f64,
    pub(crate) com: Vector3<f64>,
    pub(crate) inertia: Matrix3<f64>,
}

impl Body {
    pub(crate) const EMPTY: Body = Body {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// `other` (given in its own frame) added rigidly, where `self_from_other` is the
    /// pose of `other`'s frame in `self`'s frame: the inertia is rotated into `self`'s
    /// frame (`R I Rᵀ`) and both inertias are moved to the combined centre of mass by the
    /// parallel-axis theorem, `I_c = I + m (|d|² E − d dᵀ)` with `d` from the combined
    /// centre of mass to the body's.
    pub(crate) fn merged(&self, other: &Body, self_from_other: &Pose) -> Body {
        let r = self_from_other.rotation.matrix();
        let com2 = self_from_other.transform_point(&other.com);
        let inertia2 = r * other.inertia * r.transpose();
        let mass = self.mass + other.mass;
        let com = if mass > 0.0 {
            (self.com * self.mass + com2 * other.mass) / mass
        } else {
            self.com
        };
        let shift = |d: Vector3<f64>| Matrix3::identity() * d.norm_squared() - d * d.transpose();
        let inertia = self.inertia
            + shift(self.com - com) * self.mass
            + inertia2
            + shift(com2 - com) * other.mass;
        Body {
            mass,
            com,
            // Symmetric up to rounding; make it exactly so.
            inertia: (inertia + inertia.transpose()) * 0.5,
        }
    }
}

/// A URDF link's `<inertial>` as a body in the link frame, checked.
fn link_body(link: &urdf_rs::Link) -> Result<Body, ModelError> {
    let item = || Item::named_link(&link.name);
    let inertial = &link.inertial;
    let mass =
        validate::mass(inertial.mass.value).map_err(|p| invalid(item(), "inertial/mass", p))?;
    let frame = origin_pose(&inertial.origin).map_err(|p| invalid(item(), "inertial/origin", p))?;
    let i = &inertial.inertia;
    let inertia = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    // A URDF link may be a point mass (zero inertia); the merged model link is checked
    // for definiteness by `validate` at the end.
    let check_mass = if inertia == Matrix3::zeros() {
        0.0
    } else {
        mass
    };
    validate::inertia(check_mass, &inertia).map_err(|p| invalid(item(), "inertial/inertia", p))?;
    let body = Body {
        mass,
        com: Vector3::zeros(),
        inertia,
    };
    Ok(Body::EMPTY.merged(&body, &frame))
}

/// What a URDF joint becomes.
enum Motion {
    Fixed,
    Movable(JointKind),
}

fn motion(j: &urdf_rs::Joint) -> Result<Motion, ModelError> {
    use urdf_rs::JointType as T;
    let item = || Item::named_joint(&j.name);
    Ok(match j.joint_type {
        T::Fixed => Motion::Fixed,
        T::Revolute | T::Continuous => Motion::Movable(JointKind::Revolute),
        T::Prismatic => Motion::Movable(JointKind::Prismatic),
        T::Floating => return Err(unsupported(item(), "floating joint (6 degrees of freedom)")),
        T::Planar => return Err(unsupported(item(), "planar joint (3 degrees of freedom)")),
        T::Spherical => {
            return Err(unsupported(
                item(),
                "spherical joint (3 degrees of freedom)",
            ));
        }
    })
}

/// The model limits of a revolute or prismatic URDF joint.
fn joint_limits(j: &urdf_rs::Joint) -> Result<Option<JointLimits>, ModelError> {
    let item = || Item::named_joint(&j.name);
    let l = &j.limit;
    for (field, x) in [("limit/lower", l.lower), ("limit/upper", l.upper)] {
        if x.is_nan() {
            return Err(invalid(item(), field, Problem::NotFinite { value: x }));
        }
    }
    // Speed and effort: positive and finite, or "not given" (zero, or infinite in URDF 1.2).
    let rate = |field: &str, x: f64| -> Result<Option<f64>, ModelError> {
        if x.is_nan() || x < 0.0 {
            return Err(invalid(
                item(),
                field,
                validate::positive(x)
                    .err()
                    .unwrap_or(Problem::NotPositive { value: x }),
            ));
        }
        Ok((x > 0.0 && x.is_finite()).then_some(x))
    };
    let max_velocity = rate("limit/velocity", l.velocity)?;
    let max_effort = rate("limit/effort", l.effort)?;
    match (l.lower.is_finite(), l.upper.is_finite()) {
        (true, true) => {
            validate::limits(l.lower, l.upper).map_err(|p| invalid(item(), "limit", p))?;
            if l.lower == l.upper {
                return Err(invalid(
                    item(),
                    "limit",
                    Problem::EmptyRange { value: l.lower },
                ));
            }
            Ok(Some(JointLimits {
                min: l.lower,
                max: l.upper,
                max_velocity,
                max_effort,
            }))
        }
        // URDF 1.2: no position limits.
        (false, false) if l.lower == f64::NEG_INFINITY && l.upper == f64::INFINITY => Ok(None),
        (false, false) => Err(invalid(
            item(),
            "limit",
            Problem::LimitsReversed {
                min: l.lower,
                max: l.upper,
            },
        )),
        _ => Err(unsupported(
            item(),
            "one-sided position limit (give both lower and upper)",
        )),
    }
}

/// The tree's structure, by index into `robot.links` / `robot.joints`.
struct Tree<'r> {
    robot: &'r urdf_rs::Robot,
    /// The joint whose child each link is.
    parent: Vec<Option<usize>>,
    /// The joints whose parent each link is, in file order.
    children: Vec<Vec<usize>>,
    /// The index of each joint's child link.
    child_of: Vec<usize>,
    /// The index of each joint's parent link.
    parent_of: Vec<usize>,
    root: usize,
}

impl<'r> Tree<'r> {
    fn new(robot: &'r urdf_rs::Robot) -> Result<Self, ModelError> {
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if index.insert(l.name.as_str(), i).is_some() {
                return Err(urdf_error(None, Some(&l.name), "defined twice".into()));
            }
        }
        let mut joint_names: HashMap<&str, ()> = HashMap::new();
        let n = robot.links.len();
        let mut parent = vec![None; n];
        let mut children = vec![Vec::new(); n];
        let mut child_of = Vec::with_capacity(robot.joints.len());
        let mut parent_of = Vec::with_capacity(robot.joints.len());
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), ()).is_some() {
                return Err(urdf_error(Some(&j.name), None, "defined twice".into()));
            }
            let find = |link: &str, role: &str| {
                index.get(link).copied().ok_or_else(|| {
                    urdf_error(
                        Some(&j.name),
                        Some(link),
                        format!("{role} link does not exist"),
                    )
                })
            };
            let p = find(&j.parent.link, "parent")?;
            let c = find(&j.child.link, "child")?;
            let slot = parent.get_mut(c).ok_or_else(|| internal("child index"))?;
            if let Some(other) = *slot {
                let other = robot
                    .joints
                    .get(other)
                    .map_or("?", |o: &urdf_rs::Joint| o.name.as_str());
                return Err(urdf_error(
                    Some(&j.name),
                    Some(&j.child.link),
                    format!("link already has parent joint {other:?} (a link has one parent)"),
                ));
            }
            *slot = Some(ji);
            children
                .get_mut(p)
                .ok_or_else(|| internal("parent index"))?
                .push(ji);
            child_of.push(c);
            parent_of.push(p);
        }
        let roots: Vec<usize> = (0..n).filter(|&i| parent.get(i) == Some(&None)).collect();
        let root = match roots.as_slice() {
            [root] => *root,
            [] if n == 0 => return Err(urdf_error(None, None, "the robot has no links".into())),
            [] => {
                return Err(urdf_error(
                    None,
                    None,
                    "no root link: the joints form a cycle".into(),
                ));
            }
            [..] => {
                let names: Vec<String> = roots
                    .iter()
                    .filter_map(|&i| robot.links.get(i))
                    .map(|l| format!("{:?}", l.name))
                    .collect();
                return Err(urdf_error(
                    None,
                    None,
                    format!(
                        "several root links ({}); the links must form one tree",
                        names.join(", ")
                    ),
                ));
            }
        };
        let tree = Tree {
            robot,
            parent,
            children,
            child_of,
            parent_of,
            root,
        };
        // With one parent per link and a single root, any link not reachable from the
        // root lies on a cycle.
        let mut seen = vec![false; n];
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            if let Some(s) = seen.get_mut(l) {
                *s = true;
            }
            for &j in tree.children_of(l) {
                if let Some(&c) = tree.child_of.get(j)
                    && !seen.get(c).copied().unwrap_or(true)
                {
                    stack.push(c);
                }
            }
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(urdf_error(
                None,
                Some(tree.link_name(i)),
                "the joints form a cycle through this link".into(),
            ));
        }
        Ok(tree)
    }

    fn children_of(&self, link: usize) -> &[usize] {
        self.children.get(link).map_or(&[], Vec::as_slice)
    }

    fn link(&self, i: usize) -> Result<&'r urdf_rs::Link, ModelError> {
        self.robot
            .links
            .get(i)
            .ok_or_else(|| internal("link index"))
    }

    fn joint(&self, i: usize) -> Result<&'r urdf_rs::Joint, ModelError> {
        self.robot
            .joints
            .get(i)
            .ok_or_else(|| internal("joint index"))
    }

    fn link_name(&self, i: usize) -> &'r str {
        self.robot.links.get(i).map_or("?", |l| l.name.as_str())
    }

    fn child(&self, joint: usize) -> Result<usize, ModelError> {
        self.child_of
            .get(joint)
            .copied()
            .ok_or_else(|| internal("joint child"))
    }

    /// The leaf links, in file order.
    fn leaves(&self) -> Vec<usize> {
        (0..self.robot.links.len())
            .filter(|&l| self.children_of(l).is_empty())
            .collect()
    }

    /// The joints from the root to `tip`, in order.
    fn path_to(&self, tip: usize) -> Result<Vec<usize>, ModelError> {
        let mut path = Vec::new();
        let mut link = tip;
        while let Some(Some(j)) = self.parent.get(link) {
            if path.len() > self.robot.joints.len() {
                return Err(internal("path longer than the tree"));
            }
            path.push(*j);
            link = self
                .parent_of
                .get(*j)
                .copied()
                .ok_or_else(|| internal("parent link"))?;
        }
        path.reverse();
        Ok(path)
    }
}

/// An inconsistency in the loader itself; reported, never panicked on.
fn internal(what: &str) -> ModelError {
    urdf_error(
        None,
        None,
        format!("internal error in the URDF loader ({what})"),
    )
}

/// The model's links as they are being assembled: `None` is the fixed base.
struct Assembly {
    joints: Vec<Joint>,
    bodies: Vec<(String, Body)>,
}

impl Assembly {
    /// Merges URDF link `link` at pose `owner_from_link` into the current moving link
    /// (or drops it if it belongs to the fixed base).
    fn merge(&mut self, link: &urdf_rs::Link, owner_from_link: &Pose) -> Result<(), ModelError> {
        if let Some((_, body)) = self.bodies.last_mut() {
            *body = body.merged(&link_body(link)?, owner_from_link);
        }
        Ok(())
    }
}

/// The serial chain from the root to `tip` as a model (not yet validated).
fn chain(robot: &urdf_rs::Robot, tip: Option<&str>) -> Result<RobotModel, ModelError> {
    let tree = Tree::new(robot)?;
    let tip = match tip {
        Some(name) => robot
            .links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| urdf_error(None, Some(name), "tip link does not exist".into()))?,
        None => match tree.leaves().as_slice() {
            [leaf] => *leaf,
            leaves => {
                return Err(ModelError::AmbiguousTip {
                    file: None,
                    leaves: leaves
                        .iter()
                        .map(|&l| tree.link_name(l).to_owned())
                        .collect(),
                });
            }
        },
    };
    let path = tree.path_to(tip)?;

    let mut asm = Assembly {
        joints: Vec::new(),
        bodies: Vec::new(),
    };
    // Pose of the current URDF link in the frame of the current model link (or base).
    let mut pending = Pose::IDENTITY;
    let mut trailing_fixed = false;
    let mut link = tree.root;
    side_branches(&tree, &mut asm, link, &pending, path.first().copied())?;
    for (step, &ji) in path.iter().enumerate() {
        let j = tree.joint(ji)?;
        let item = || Item::named_joint(&j.name);
        if j.mimic.is_some() {
            return Err(unsupported(
                item(),
                "mimic joint (coupled to another joint)",
            ));
        }
        let origin = origin_pose(&j.origin).map_err(|p| invalid(item(), "origin", p))?;
        let child = tree.link(tree.child(ji)?)?;
        match motion(j)? {
            Motion::Fixed => {
                pending = pending * origin;
                trailing_fixed = true;
                asm.merge(child, &pending)?;
            }
            Motion::Movable(kind) => {
                let axis = validate::axis(&Vector3::from(j.axis.xyz.0))
                    .map_err(|p| invalid(item(), "axis", p))?;
                let limits = if j.joint_type == urdf_rs::JointType::Continuous {
                    None
                } else {
                    joint_limits(j)?
                };
                asm.joints.push(Joint {
                    name: j.name.clone(),
                    kind,
                    geometry: JointGeometry::Fixed {
                        origin: pending * origin,
                        axis,
                    },
                    offset: 0.0,
                    limits,
                    module: None,
                });
                asm.bodies.push((child.name.clone(), Body::EMPTY));
                pending = Pose::IDENTITY;
                trailing_fixed = false;
                asm.merge(child, &pending)?;
            }
        }
        link = tree.child(ji)?;
        side_branches(&tree, &mut asm, link, &pending, path.get(step + 1).copied())?;
    }
    if asm.joints.is_empty() {
        return Err(invalid(Item::Robot, "joint", Problem::NoJoints));
    }
    Ok(RobotModel {
        name: robot.name.clone(),
        gravity: Vector3::from(DEFAULT_GRAVITY),
        joints: asm.joints,
        links: asm
            .bodies
            .into_iter()
            .map(|(name, b)| Link {
                name,
                mass: b.mass,
                com: b.com,
                inertia: b.inertia,
            })
            .collect(),
        tool: trailing_fixed.then_some(pending),
        ft_sensor: None,
    })
}

/// Merges the links attached to URDF link `link` (at `owner_from_link` in the current
/// model link) through fixed joints other than `next` (the chain's next joint), and
/// warns about side branches with movable joints, which are left out.
fn side_branches(
    tree: &Tree<'_>,
    asm: &mut Assembly,
    link: usize,
    owner_from_link: &Pose,
    next: Option<usize>,
) -> Result<(), ModelError> {
    let mut stack: Vec<(usize, Pose)> = tree
        .children_of(link)
        .iter()
        .filter(|&&j| Some(j) != next)
        .map(|&j| (j, *owner_from_link))
        .collect();
    while let Some((ji, owner_from_parent)) = stack.pop() {
        let j = tree.joint(ji)?;
        if j.joint_type != urdf_rs::JointType::Fixed {
            tracing::warn!(
                joint = %j.name,
                "URDF side branch with a movable joint is not part of the serial chain; \
                 its links are left out of the model"
            );
            continue;
        }
        if asm.bodies.is_empty() {
            continue; // part of the fixed base
        }
        let origin =
            origin_pose(&j.origin).map_err(|p| invalid(Item::named_joint(&j.name), "origin", p))?;
        let owner_from_child = owner_from_parent * origin;
        let child = tree.child(ji)?;
        asm.merge(tree.link(child)?, &owner_from_child)?;
        stack.extend(
            tree.children_of(child)
                .iter()
                .map(|&cj| (cj, owner_from_child)),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(a, b, c))
    }

    #[test]
    fn merging_two_point_masses() {
        // Two 1 kg point masses 2 m apart along x: centre in the middle, inertia about it
        // 2 · 1 kg · (1 m)² about y and z, none about x.
        let a = Body {
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        };
        let m = a.merged(&a, &Pose::from_translation(Vector3::new(2.0, 0.0, 0.0)));
        assert_eq!(m.mass, 2.0);
        assert!((m.com - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        assert!((m.inertia - diag(0.0, 2.0, 2.0)).amax() < 1e-15);
    }

    #[test]
    fn merging_rotates_the_inertia() {
        let rod = Body {
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: diag(0.0, 1.0, 1.0),
        };
        let r = Pose::rot_z(std::f64::consts::FRAC_PI_2);
        let m = Body::EMPTY.merged(&rod, &r);
        assert!((m.inertia - diag(1.0, 0.0, 1.0)).amax() < 1e-15);
    }

    #[test]
    fn merging_into_nothing_is_identity() {
        let b = Body {
            mass: 2.0,
            com: Vector3::new(0.1, 0.2, 0.3),
            inertia: diag(0.1, 0.2, 0.25),
        };
        assert_eq!(Body::EMPTY.merged(&b, &Pose::IDENTITY), b);
        assert_eq!(b.merged(&Body::EMPTY, &Pose::rot_x(1.0)), b);
    }

    const HEAD: &str = r#"<robot name="r">"#;

    fn link(name: &str, mass: f64) -> String {
        format!(
            r#"<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
        )
    }

    fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
        format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
        )
    }

    const LIMIT: &str = r#"<limit lower="-1" upper="1" velocity="2" effort="3"/>"#;

    fn load(body: &str, tip: Option<&str>) -> Result<RobotModel, ModelError> {
        RobotModel::from_urdf_str(&format!("{HEAD}{body}</robot>"), None, tip)
    }

    #[test]
    fn limits_are_read() {
        let m = load(
            &[
                link("a", 0.0),
                link("b", 1.0),
                joint("j", "revolute", "a", "b", LIMIT),
            ]
            .concat(),
            None,
        )
        .unwrap();
        assert_eq!(
            m.joints[0].limits,
            Some(JointLimits {
                min: -1.0,
                max: 1.0,
                max_velocity: Some(2.0),
                max_effort: Some(3.0)
            })
        );
        assert_eq!(
            m.joints[0].geometry,
            JointGeometry::Fixed {
                origin: Pose::IDENTITY,
                axis: nalgebra::Unit::new_normalize(Vector3::x())
            }
        );
        assert!(m.tool.is_none());
    }

    #[test]
    fn revolute_without_limit_is_an_error() {
        let e = load(
            &[
                link("a", 0.0),
                link("b", 1.0),
                joint("j", "revolute", "a", "b", ""),
            ]
            .concat(),
            None,
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("joint \"j\" field `limit`: empty range"),
            "{e}"
        );
    }

    #[test]
    fn structural_errors_name_links_and_joints() {
        let cases = [
            (
                [link("a", 0.0), joint("j", "revolute", "a", "zz", LIMIT)].concat(),
                "URDF joint \"j\" link \"zz\": child link does not exist",
            ),
            (
                [
                    link("a", 0.0),
                    link("b", 0.0),
                    joint("j1", "fixed", "a", "b", ""),
                    joint("j2", "fixed", "b", "a", ""),
                ]
                .concat(),
                "URDF: no root link",
            ),
            (
                [link("a", 0.0), link("a", 0.0)].concat(),
                "URDF link \"a\": defined twice",
            ),
            (
                [
                    link("a", 0.0),
                    link("b", 0.0),
                    link("c", 0.0),
                    joint("j1", "fixed", "a", "c", ""),
                    joint("j2", "fixed", "b", "c", ""),
                ]
                .concat(),
                "URDF joint \"j2\" link \"c\": link already has parent joint \"j1\"",
            ),
            (
                [
                    link("a", 0.0),
                    link("b", 0.0),
                    joint("j", "fixed", "a", "b", ""),
                ]
                .concat(),
                "robot field `joint`: the model has no joints",
            ),
            (
                [
                    link("a", 0.0),
                    link("b", 1.0),
                    joint(
                        "j",
                        "prismatic",
                        "a",
                        "b",
                        &format!("{LIMIT}<axis xyz=\"0 0 0\"/>"),
                    ),
                ]
                .concat(),
                "joint \"j\" field `axis`: zero-length axis",
            ),
            (
                [
                    link("a", 0.0),
                    link("b", 1.0),
                    joint("j", "planar", "a", "b", ""),
                ]
                .concat(),
                "joint \"j\": unsupported: planar joint",
            ),
            (
                [
                    link("a", 0.0),
                    link("b", -1.0),
                    joint("j", "continuous", "a", "b", ""),
                ]
                .concat(),
                "link \"b\" field `inertial/mass`: negative mass -1 kg",
            ),
        ];
        for (body, expected) in cases {
            let e = load(&body, None).unwrap_err().to_string();
            assert!(e.starts_with(expected), "\n got: {e}\nwant: {expected}");
        }
        let e = load(&[link("a", 0.0)].concat(), Some("nope"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "URDF link \"nope\": tip link does not exist");
    }

    #[test]
    fn fixed_side_branch_is_merged_and_movable_one_left_out() {
        let body = [
            link("base", 5.0),
            link("arm", 1.0),
            link("camera", 0.5),
            link("finger", 0.2),
            joint("j", "continuous", "base", "arm", ""),
            joint("cam", "fixed", "arm", "camera", r#"<origin xyz="0 0 1"/>"#),
            joint("f", "continuous", "arm", "finger", ""),
            // A fixed branch off the base is part of the base.
            link("plate", 3.0),
            joint("p", "fixed", "base", "plate", ""),
        ]
        .concat();
        let m = load(&body, Some("arm")).unwrap();
        assert_eq!(m.dof(), 1);
        assert!((m.total_mass() - 1.5).abs() < 1e-15);
        assert!((m.links[0].com - Vector3::new(0.0, 0.0, 0.5 / 1.5)).norm() < 1e-15);
        // Without a tip the tree has three leaves.
        match load(&body, None).unwrap_err() {
            ModelError::AmbiguousTip { leaves, .. } => {
                assert_eq!(leaves, ["camera", "finger", "plate"]);
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        for text in [
            "",
            "<robot",
            "<robot name='x'><link/></robot>",
            "not xml at all",
            "<a></a>",
        ] {
            assert!(
                RobotModel::from_urdf_str(text, None, None).is_err(),
                "{text}"
            );
        }
    }
}
