//! # Your robot's URDF
//!
//! fmc reads a URDF (the Unified Robot Description Format of ROS, parsed by the `urdf-rs`
//! crate) as one serial chain: the path through the URDF's tree of links and joints from
//! its *root* link to a *tip* link you choose. Published description files — UR5, UR10,
//! Franka Panda, Kinova, Unitree Z1, xArm, Baxter, TIAGo, ... — are trees: fingers,
//! grippers, cameras, a second arm hang off the arm. The loader keeps the chain's movable
//! joints as the model's joints and *locks* every other movable joint at a value, carrying
//! the mass of the links behind it, as Pinocchio's reduced models (`buildReducedModel`) do.
//! `cargo xtask models` checks this against Pinocchio on published URDFs
//! (`docs/performance.md`).
//!
//! ```sh
//! fmc model show panda.urdf --tip panda_hand_tcp --lock panda_finger_joint1=0.02
//! fmc dynamics panda.urdf --tip panda_hand_tcp --q 0,-0.8,0,-2.4,0,1.6,0.8 --json
//! ```
//!
//! Every command that takes a robot file takes `--tip LINK` and `--lock NAME=VALUE`
//! (repeatable; a joint named twice is refused). A task file (`docs/task-format.md`) and a
//! cell file (`docs/cell-format.md`) take `tip = "LINK"` and a `lock` table beside their
//! `robot`, as a section or inline:
//!
//! ```toml
//! robot = "robots/panda.urdf"
//! tip = "panda_hand_tcp"
//! lock = { panda_finger_joint1 = 0.02 }   # or a [lock] section: panda_finger_joint1 = 0.02
//! ```
//!
//! Lock values are SI, **rad** for a revolute or continuous joint and **m** for a prismatic
//! one, never degrees (`--deg` does not apply to them, and a `lock` key is a joint's name,
//! with no unit suffix). A movable joint off the chain that is not named is held at **0**;
//! a **mimic** joint is not named either: it follows its leader (`multiplier · leader +
//! offset`). In code they are `fmc_model::LoadOptions`, given to `fmc_model::load_with`
//! (or `load_with_report`, which also says what was merged and locked).
//!
//! `fixtures/robots/gripper7.urdf` is a small tree to try this on: a 7-joint arm with a
//! camera on a pan joint and a two-finger gripper whose second finger mimics the first
//! (`fmc model show fixtures/robots/gripper7.urdf --tip tcp --lock
//! finger_left_joint=0.02`).
//!
//! ## Choosing the tip
//!
//! The tip is the link whose frame is the end-effector: forward kinematics, the Jacobian and
//! inverse kinematics are of its origin. Pick the flange or tool-centre link the file
//! provides: `tool0` (UR), `panda_hand_tcp` (Panda), `j2s6s200_end_effector` (Kinova),
//! `link06` (Z1). Fixed joints between the last movable joint and the tip make the model's
//! tool frame (`RobotModel::tool`); a tip right after a movable joint has none.
//!
//! The *candidate tips* are the leaves (links that are no joint's parent) with at least
//! one movable joint between the root and them; a leaf on the fixed base, such as the
//! `base` frame a UR file hangs off `base_link` by a fixed joint, is no candidate. Without
//! a tip, the one candidate is the tip. When the tree branches there are several, and
//! loading fails naming them, each with the number of movable joints from the root to it,
//! e.g.
//!
//! ```text
//! panda.urdf: the kinematic tree branches and no tip link was given; candidate tips: "panda_hand_tcp" (7 movable joints), "panda_leftfinger" (8 movable joints), "panda_rightfinger" (8 movable joints)
//! ```
//!
//! `fmc model show FILE --tip LINK` prints the chain's root and tip, the candidates, the
//! merged links and the locked joints. A tip need not be a leaf: a link in the middle of the
//! tree is a tip too, and everything beyond it is locked and carried by the last link. A
//! tip with no movable joint between the root and it (the root itself, or a link on the
//! fixed base) would make a chain without joints, and is refused naming the candidates:
//!
//! ```text
//! ur5.urdf: tip "base": no movable joint between the root link "world" and it (the tip is on the fixed base, so the chain would have no joints); candidate tips: "ee_link" (6 movable joints), "tool0" (6 movable joints)
//! ```
//!
//! ## The chain's joints
//!
//! * `revolute`, `continuous` and `prismatic` joints on the chain become model joints with a
//!   fixed-transform placement: the joint's `<origin>` (with the fixed joints before it
//!   composed in) and its unit `<axis>` (default `1 0 0`, as URDF; a zero-length axis is an
//!   error). The model joint is named as the URDF joint, its link as the URDF child link.
//! * `revolute` and `prismatic` joints take their position limits from `<limit lower
//!   upper>` and, when given and positive, their speed and effort limits from `velocity` and
//!   `effort` (zero means "not given"). A revolute or prismatic joint with `lower = upper`
//!   (which is also what a missing `<limit>` reads as before URDF 1.2) is an error; a URDF 1.2
//!   joint with no position limits at all has none.
//! * **Continuous joints** are revolute joints without position limits: the joint value is
//!   the angle in radians, unbounded (Pinocchio stores such a joint as a cosine and a sine;
//!   fmc stores the angle). Their `velocity` and `effort` are dropped, since fmc's joint
//!   limits hold speed and effort only together with position limits.
//! * `mimic` joints on the chain are refused: a serial model's joints move independently.
//!   Choose a tip whose chain has none (a mimic joint is usually a finger: lock it instead).
//! * `floating`, `planar` and `spherical` joints on the chain are refused (several degrees of
//!   freedom in one joint).
//!
//! ## What is locked and merged
//!
//! * **Fixed joints** are merged away. Before the first movable joint they only move the
//!   origin of the first joint. Between movable joints, a fixed joint's origin is composed
//!   into the next movable joint's origin and its child link's mass is merged into the
//!   preceding moving link. After the last movable joint, the fixed joints' origins compose
//!   into the tool frame and their links' masses merge into the last link.
//! * **Movable joints off the chain** — side branches (fingers, a camera mount on a pan
//!   joint) and joints beyond the tip (a gripper) — are locked: held at 0, or at the value
//!   given with `--lock NAME=VALUE` (a `[lock]` entry, `LoadOptions::lock`), in **rad** for a
//!   revolute or continuous joint and **m** for a prismatic one. The links behind a locked
//!   joint are merged into the chain link that carries them, at that configuration.
//! * **Mimic joints off the chain** lock with their leader, at `multiplier · leader +
//!   offset` (URDF's `<mimic>`, default 1 and 0); their values cannot be given (lock the
//!   leader). A mimic joint off the chain whose leader is on the chain would move with the
//!   chain, and is refused.
//! * `floating`, `planar` and `spherical` joints off the chain are held at their zero
//!   configuration (the identity, as Pinocchio's neutral configuration) and take no value.
//! * Merging combines masses, centres of mass and inertias exactly: each inertia is rotated
//!   into the receiving link's frame (`I' = R I Rᵀ`, also for the rotation of the link's own
//!   `<inertial><origin rpy>`) and moved to the combined centre of mass by the
//!   parallel-axis theorem. A link may be a point mass (all-zero inertia); the merged model
//!   link is checked at the end.
//! * A lock is refused, with the reason, when it names no joint of the file, a joint on the
//!   chain (it moves there; choose another tip to take it off the chain), a fixed joint, a
//!   mimic joint, a floating, planar or spherical joint, or gives a value that is not finite
//!   or lies outside the joint's `<limit>` (a continuous joint takes any value). Joints not
//!   named are held at 0 even when 0 is outside their limits, as Pinocchio's neutral
//!   configuration.
//!
//! ## The base
//!
//! The root link is the one link that is no joint's child; the model's base frame is its
//! frame, and it is fixed. Links attached to the root before the first movable joint —
//! through fixed joints (a `world` link with a fixed `world_joint` to `base_link`, as the UR,
//! xArm and Z1 files have; a mounting plate) or through locked side branches (another arm,
//! a head, wheels) — are the fixed base: they do not move, so their inertia plays no part
//! and is not read. A `floating` joint from the root (a mobile or legged robot's base) is on
//! the chain and refused: fmc models fixed-base arms. Several root links, a link with two
//! parents, or a cycle are errors. Gravity is `[0, 0, -9.81]` m/s² in the base frame.
//!
//! ## Units
//!
//! URDF's own units, SI: lengths in m, angles in rad (`<origin rpy>` as fixed X-Y-Z angles
//! `R = Rz(y) · Ry(p) · Rx(r)`), masses in kg, inertias in kg·m² about the link's
//! `<inertial><origin>`, efforts in N·m or N, speeds in rad/s or m/s. Lock values are rad or
//! m; unlike joint values on the command line they are never in degrees (`--deg` does not
//! apply to them).
//!
//! ## What is refused, and why
//!
//! Errors name the file and the joint or link (URDF has no line numbers), in one line:
//!
//! * text that is not XML or not URDF (the `urdf-rs` parser's message);
//! * links and joints that are not one tree: no root or several roots, a link with two
//!   parent joints, a cycle, a link or joint defined twice, a joint naming a link that does
//!   not exist;
//! * an ambiguous tip (the tree branches and no tip was given) or a tip that is no link,
//!   with the candidates;
//! * a chain without movable joints (the tip is the root or on the fixed base, or the file
//!   has no movable joint at all), with the candidate tips;
//! * on the chain: `floating`, `planar`, `spherical` and `mimic` joints, a revolute or
//!   prismatic joint with `lower = upper` or a one-sided limit, a zero-length axis;
//! * off the chain: a mimic joint following a joint on the chain or a joint that does not
//!   exist, or mimic joints that follow each other in a cycle;
//! * locks that do not fit (above);
//! * on the links that move (the chain's and those merged into them): NaN or infinite
//!   values, a negative mass, an inertia that is not symmetric, not positive definite for a
//!   positive mass, or whose principal moments violate the triangle inequality, as no
//!   physical body's do.
//!
//! ## Limits
//!
//! Every loader refuses, with an error naming the file and the limit:
//!
//! | limit | value | why |
//! | --- | --- | --- |
//! | file size (`fmc_model::MAX_FILE_BYTES`) | 16 MiB | the largest published URDF in `cargo xtask models` is well under 1 MiB; read through `fmc_math::files::read_bounded`, so an endless file (a FIFO, `/dev/zero`) stops at the limit too |
//! | joints on the chain (`fmc_model::MAX_JOINTS`) | 64 | real serial arms have 6–7 joints, a humanoid read as one chain from the root to a hand stays under 20, snake robots a few dozen; at 64 the dynamics workspace is about 0.5 MB (it grows as N²; the N³ influence-coefficient arrays are built only by `DynamicsData::with_influence_coefficients`, 13 MB at 64) |
//! | XML nesting of a URDF (`fmc_model::MAX_URDF_DEPTH`) | 64 elements | a URDF nests five or six levels; checked before the recursive XML parser runs, so a deeply nested file is an error, not a stack overflow |
//! | `<link>` and `<joint>` elements of a URDF (`fmc_model::MAX_URDF_ELEMENTS`) | 1024 each | the largest published descriptions have a few hundred |
//!
//! Joint names and link names must each be unique in a TOML model (as in URDF): a second
//! use is an error at its line, naming the line of the first (a default name such as
//! `joint2` counts). Task, cell and environment files are limited to 1 MiB, PowerCube
//! module files and ATI sensor configurations to 64 KiB.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use fmc_math::Pose;
use nalgebra::{Matrix3, Unit, Vector3};

use crate::error::{Item, ModelError, Problem, TipCandidate};
use crate::model::{Joint, JointGeometry, JointKind, JointLimits, Link, RobotModel};
use crate::options::{
    LoadOptions, LoadReport, Loaded, LockSource, LockedJoint, MergePlace, MergedLink, option_error,
};
use crate::validate;

/// The default gravity, m/s², in the base frame.
const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

impl RobotModel {
    /// Reads the serial chain from the root link to `tip` (by default the one leaf with
    /// movable joints between the root and it) out of URDF text, as described in the [`urdf`](crate::urdf) module.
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
        let options = LoadOptions {
            tip: tip.map(str::to_owned),
            ..LoadOptions::default()
        };
        from_str_with(text, file, &options).map(|l| l.model)
    }
}

/// Reads the serial chain from the root link to the tip out of URDF text, with the
/// movable joints off the chain locked, as described in the [module](self) documentation;
/// `options` give the tip and the locked values. Returns the model and what was chosen,
/// merged and locked.
///
/// `file` is only used to name the file in errors. The model is validated.
///
/// ```
/// use fmc_model::{LoadOptions, urdf};
/// let text = r#"<robot name="arm">
///   <link name="base"/>
///   <link name="arm"><inertial><mass value="1"/>
///     <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
///   <link name="finger"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>
///     <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
///   <joint name="shoulder" type="continuous">
///     <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/></joint>
///   <joint name="finger_joint" type="prismatic">
///     <parent link="arm"/><child link="finger"/><axis xyz="1 0 0"/>
///     <limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
/// </robot>"#;
/// let options = LoadOptions::default().with_tip("arm").with_lock("finger_joint", 0.04);
/// let loaded = urdf::from_str_with(text, None, &options)?;
/// assert_eq!(loaded.model.dof(), 1);
/// // The finger is carried by the arm, 4 cm out along x.
/// assert_eq!(loaded.model.links[0].mass, 1.5);
/// assert!((loaded.model.links[0].com.x - 0.5 * 0.04 / 1.5).abs() < 1e-15);
/// assert_eq!(loaded.report.locked[0].name, "finger_joint");
/// assert_eq!(loaded.report.locked[0].value, 0.04);
/// # Ok::<(), fmc_model::ModelError>(())
/// ```
///
/// # Errors
/// [`ModelError`] naming the joint or link: malformed URDF, a tree that is not one tree,
/// an ambiguous or unknown tip, locks that do not fit ([`ModelError::Option`]),
/// unsupported joints on the chain, invalid values.
pub fn from_str_with(
    text: &str,
    file: Option<&Path>,
    options: &LoadOptions,
) -> Result<Loaded, ModelError> {
    let robot = check_nesting(text)
        .and_then(|()| {
            urdf_rs::read_from_string(text).map_err(|e| ModelError::Urdf {
                file: None,
                joint: None,
                link: None,
                message: one_line(&e.to_string()),
            })
        })
        .and_then(|r| check_counts(&r).map(|()| r));
    robot
        .and_then(|r| chain(&r, options))
        .and_then(|l| l.model.validate().map(|()| l))
        .map_err(|e| e.in_file(file))
}

/// Reads the serial chain from the root link to `tip` (by default the one leaf with
/// movable joints between the root and it) out of a URDF file; see [`RobotModel::from_urdf_str`].
///
/// ```no_run
/// let arm = fmc_model::load_urdf("fixtures/robots/redundant7.urdf".as_ref(), Some("tool0"))?;
/// assert_eq!(arm.dof(), 7);
/// # Ok::<(), fmc_model::ModelError>(())
/// ```
pub fn load_urdf(path: &Path, tip: Option<&str>) -> Result<RobotModel, ModelError> {
    let text = crate::read_model_file(path)?;
    RobotModel::from_urdf_str(&text, Some(path), tip)
}

/// Refuses XML nested deeper than [`MAX_URDF_DEPTH`](crate::MAX_URDF_DEPTH) elements
/// before the (recursive) XML parser sees it, naming the line where the limit is passed.
/// A scan of tags only: comments, CDATA, processing instructions and declarations are
/// skipped, quoted attribute values may hold `>` and `/`; malformed XML is left to the
/// parser to report.
fn check_nesting(text: &str) -> Result<(), ModelError> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    let skip_to = |from: usize, end: &[u8]| {
        bytes[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(bytes.len(), |p| from + p + end.len())
    };
    while let Some(p) = bytes[i..].iter().position(|&b| b == b'<') {
        let start = i + p;
        let rest = &bytes[start..];
        if rest.starts_with(b"<!--") {
            i = skip_to(start + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_to(start + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = skip_to(start + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            i = skip_to(start + 2, b">");
        } else {
            // A start, end or empty-element tag: find its `>` outside quotes.
            let mut j = start + 1;
            let mut quote = None;
            while j < bytes.len() {
                match (quote, bytes[j]) {
                    (None, b'"' | b'\'') => quote = Some(bytes[j]),
                    (Some(q), b) if b == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            let closing = rest.get(1) == Some(&b'/');
            let empty = j > start + 1 && bytes.get(j - 1) == Some(&b'/');
            if closing {
                depth = depth.saturating_sub(1);
            } else if !empty {
                depth += 1;
                if depth > crate::MAX_URDF_DEPTH {
                    let line = crate::toml_format::line_col(text, start).0;
                    return Err(urdf_error(
                        None,
                        None,
                        format!(
                            "line {line}: XML elements nested more than {} deep, the limit \
                             (docs/model-format.md, Limits)",
                            crate::MAX_URDF_DEPTH
                        ),
                    ));
                }
            }
            i = (j + 1).min(bytes.len());
        }
    }
    Ok(())
}

/// Refuses more than [`MAX_URDF_ELEMENTS`](crate::MAX_URDF_ELEMENTS) links or joints.
fn check_counts(robot: &urdf_rs::Robot) -> Result<(), ModelError> {
    for (what, count) in [("links", robot.links.len()), ("joints", robot.joints.len())] {
        if count > crate::MAX_URDF_ELEMENTS {
            return Err(invalid(
                Item::Robot,
                what,
                Problem::TooMany {
                    what: format!("URDF {what}"),
                    count,
                    limit: crate::MAX_URDF_ELEMENTS,
                },
            ));
        }
    }
    Ok(())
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
    /// Links by name.
    link_names: HashMap<&'r str, usize>,
    /// Joints by name.
    joint_names: HashMap<&'r str, usize>,
}

impl<'r> Tree<'r> {
    fn new(robot: &'r urdf_rs::Robot) -> Result<Self, ModelError> {
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if index.insert(l.name.as_str(), i).is_some() {
                return Err(urdf_error(None, Some(&l.name), "defined twice".into()));
            }
        }
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        let n = robot.links.len();
        let mut parent = vec![None; n];
        let mut children = vec![Vec::new(); n];
        let mut child_of = Vec::with_capacity(robot.joints.len());
        let mut parent_of = Vec::with_capacity(robot.joints.len());
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), ji).is_some() {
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
            link_names: index,
            joint_names,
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

    /// The link named `name`.
    fn link_index(&self, name: &str) -> Option<usize> {
        self.link_names.get(name).copied()
    }

    /// The joint named `name`.
    fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.get(name).copied()
    }

    /// The candidate tips: the leaves with at least one movable joint on their path (a
    /// leaf on the fixed base makes no chain), each with the number of those joints.
    fn candidates(&self) -> Result<Vec<TipCandidate>, ModelError> {
        let mut out = Vec::new();
        for leaf in self.leaves() {
            let movable = self.movable_on_path(leaf)?;
            if movable > 0 {
                out.push(TipCandidate {
                    link: self.link_name(leaf).to_owned(),
                    movable_joints: movable,
                });
            }
        }
        Ok(out)
    }

    /// The revolute, continuous and prismatic joints from the root to `link`.
    fn movable_on_path(&self, link: usize) -> Result<usize, ModelError> {
        use urdf_rs::JointType as T;
        let mut movable = 0;
        for j in self.path_to(link)? {
            if matches!(
                self.joint(j)?.joint_type,
                T::Revolute | T::Continuous | T::Prismatic
            ) {
                movable += 1;
            }
        }
        Ok(movable)
    }

    /// Whether every joint from the root to `link` is fixed (true for the root itself).
    fn on_fixed_base(&self, link: usize) -> Result<bool, ModelError> {
        for j in self.path_to(link)? {
            if self.joint(j)?.joint_type != urdf_rs::JointType::Fixed {
                return Ok(false);
            }
        }
        Ok(true)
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

/// The model as it is being assembled, and the report of what went into it.
struct Assembly {
    joints: Vec<Joint>,
    /// The model links so far; empty while the loader is still in the fixed base.
    bodies: Vec<(String, Body)>,
    merged: Vec<MergedLink>,
    locked: Vec<LockedJoint>,
}

impl Assembly {
    /// Merges URDF link `link` at pose `owner_from_link` into the current moving link
    /// (or into the fixed base, whose inertia plays no part), and notes it in the report.
    fn merge(
        &mut self,
        link: &urdf_rs::Link,
        owner_from_link: &Pose,
        place: MergePlace,
    ) -> Result<(), ModelError> {
        let (into, mass) = match self.bodies.last_mut() {
            Some((name, owner)) => {
                let body = link_body(link)?;
                *owner = owner.merged(&body, owner_from_link);
                (Some(name.clone()), body.mass)
            }
            // The base's inertia is not read (nor checked): it never moves.
            None => (None, link.inertial.mass.value),
        };
        self.merged.push(MergedLink {
            link: link.name.clone(),
            into,
            mass,
            place,
        });
        Ok(())
    }
}

/// The serial chain from the root to the tip as a model (not yet validated), with the
/// report of what was merged and locked.
fn chain(robot: &urdf_rs::Robot, options: &LoadOptions) -> Result<Loaded, ModelError> {
    let tree = Tree::new(robot)?;
    let candidates = tree.candidates()?;
    let tip = match &options.tip {
        Some(name) => tree.link_index(name).ok_or_else(|| {
            option_error(
                format!("tip {name:?}"),
                format!(
                    "no link of that name in the URDF; {}",
                    crate::error::Choices(&candidates)
                ),
            )
        })?,
        // The one candidate; with none, the first leaf (which then has no joint to move).
        None => match candidates.as_slice() {
            [only] => tree
                .link_index(&only.link)
                .ok_or_else(|| internal("candidate tip"))?,
            [] => tree
                .leaves()
                .first()
                .copied()
                .ok_or_else(|| internal("no leaf"))?,
            _ => {
                return Err(ModelError::AmbiguousTip {
                    file: None,
                    candidates,
                });
            }
        },
    };
    if tree.on_fixed_base(tip)? {
        return Err(ModelError::TipWithoutJoints {
            file: None,
            root: tree.link_name(tree.root).to_owned(),
            tip: tree.link_name(tip).to_owned(),
            candidates,
        });
    }
    let path = tree.path_to(tip)?;
    let mut on_chain = vec![false; robot.joints.len()];
    for &j in &path {
        if let Some(c) = on_chain.get_mut(j) {
            *c = true;
        }
    }
    let locks = Locks::new(&tree, &options.lock, &on_chain, tree.link_name(tip))?;

    let mut asm = Assembly {
        joints: Vec::new(),
        bodies: Vec::new(),
        merged: Vec::new(),
        locked: Vec::new(),
    };
    // Pose of the current URDF link in the frame of the current model link (or base).
    let mut pending = Pose::IDENTITY;
    let mut trailing_fixed = false;
    let first_place = if path.is_empty() {
        MergePlace::BeyondTip
    } else {
        MergePlace::SideBranch
    };
    branches(
        &tree,
        &locks,
        &mut asm,
        tree.root,
        &pending,
        path.first().copied(),
        first_place,
    )?;
    for (step, &ji) in path.iter().enumerate() {
        let j = tree.joint(ji)?;
        let item = || Item::named_joint(&j.name);
        if let Some(m) = &j.mimic {
            return Err(unsupported(
                item(),
                &format!(
                    "mimic joint on the chain from the root to the tip (it follows joint \
                     {:?}; a serial model's joints move independently): choose a tip whose \
                     chain has no mimic joint",
                    m.joint
                ),
            ));
        }
        let origin = origin_pose(&j.origin).map_err(|p| invalid(item(), "origin", p))?;
        let child = tree.link(tree.child(ji)?)?;
        match motion(j)? {
            Motion::Fixed => {
                pending = pending * origin;
                trailing_fixed = true;
                asm.merge(child, &pending, MergePlace::Chain)?;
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
                asm.bodies.push((
                    child.name.clone(),
                    Body::EMPTY.merged(&link_body(child)?, &Pose::IDENTITY),
                ));
                pending = Pose::IDENTITY;
                trailing_fixed = false;
            }
        }
        let place = if step + 1 == path.len() {
            MergePlace::BeyondTip
        } else {
            MergePlace::SideBranch
        };
        branches(
            &tree,
            &locks,
            &mut asm,
            tree.child(ji)?,
            &pending,
            path.get(step + 1).copied(),
            place,
        )?;
    }
    if asm.joints.is_empty() {
        return Err(invalid(Item::Robot, "joint", Problem::NoJoints));
    }
    let model = RobotModel {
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
    };
    let report = LoadReport {
        root: Some(tree.link_name(tree.root).to_owned()),
        tip: tree.link_name(tip).to_owned(),
        candidate_tips: candidates,
        merged: asm.merged,
        locked: asm.locked,
    };
    Ok(Loaded { model, report })
}

/// Merges every link hanging off URDF link `link` (at `owner_from_link` in the current
/// model link) through joints other than `next` (the chain's next joint): fixed joints as
/// they are, movable joints locked at their values ([`Locks`]).
fn branches(
    tree: &Tree<'_>,
    locks: &Locks<'_, '_>,
    asm: &mut Assembly,
    link: usize,
    owner_from_link: &Pose,
    next: Option<usize>,
    place: MergePlace,
) -> Result<(), ModelError> {
    // Depth first, in file order.
    let mut stack: Vec<(usize, Pose)> = tree
        .children_of(link)
        .iter()
        .rev()
        .filter(|&&j| Some(j) != next)
        .map(|&j| (j, *owner_from_link))
        .collect();
    while let Some((ji, owner_from_parent)) = stack.pop() {
        let j = tree.joint(ji)?;
        let item = || Item::named_joint(&j.name);
        let origin = origin_pose(&j.origin).map_err(|p| invalid(item(), "origin", p))?;
        let held = match locks.held(ji)? {
            None => Pose::IDENTITY,
            Some(locked) => {
                let at = match locked.kind {
                    None => Pose::IDENTITY,
                    Some(kind) => {
                        let axis = validate::axis(&Vector3::from(j.axis.xyz.0))
                            .map_err(|p| invalid(item(), "axis", p))?;
                        joint_motion(kind, &axis, locked.value)
                    }
                };
                asm.locked.push(locked);
                at
            }
        };
        let owner_from_child = owner_from_parent * origin * held;
        let child = tree.child(ji)?;
        asm.merge(tree.link(child)?, &owner_from_child, place)?;
        stack.extend(
            tree.children_of(child)
                .iter()
                .rev()
                .map(|&cj| (cj, owner_from_child)),
        );
    }
    Ok(())
}

/// The motion of a one-degree-of-freedom joint at value `q`: a rotation by `q` rad about
/// `axis`, or a translation by `q` m along it.
fn joint_motion(kind: JointKind, axis: &Unit<Vector3<f64>>, q: f64) -> Pose {
    match kind {
        JointKind::Revolute => Pose::rot_axis(axis, q),
        JointKind::Prismatic => Pose::from_translation(axis.into_inner() * q),
    }
}

/// The values at which the joints off the chain are held: the given locks (checked
/// against the tree), 0 for the others, and `multiplier · leader + offset` for mimic
/// joints.
struct Locks<'t, 'r> {
    tree: &'t Tree<'r>,
    /// Given values by joint index.
    given: HashMap<usize, f64>,
    on_chain: &'t [bool],
}

impl<'t, 'r> Locks<'t, 'r> {
    /// Checks the given locks: each names a movable, non-mimic joint off the chain, with a
    /// finite value within the joint's limits.
    fn new(
        tree: &'t Tree<'r>,
        lock: &BTreeMap<String, f64>,
        on_chain: &'t [bool],
        tip: &str,
    ) -> Result<Self, ModelError> {
        use urdf_rs::JointType as T;
        let mut given = HashMap::new();
        for (name, &value) in lock {
            let bad = |message: String| option_error(format!("lock {name:?}"), message);
            let ji = tree.joint_index(name).ok_or_else(|| {
                bad("no joint of that name in the URDF (a lock names a URDF joint)".into())
            })?;
            let j = tree.joint(ji)?;
            let unit = match j.joint_type {
                T::Revolute | T::Continuous => "rad",
                T::Prismatic => "m",
                T::Fixed => return Err(bad("a fixed joint has nothing to lock".into())),
                T::Floating | T::Planar | T::Spherical => {
                    return Err(bad(
                        "a floating, planar or spherical joint has several degrees of \
                         freedom; it is held at its zero configuration and takes no value"
                            .into(),
                    ));
                }
            };
            if on_chain.get(ji).copied().unwrap_or(false) {
                return Err(bad(format!(
                    "the joint is on the chain from the root to the tip {tip:?}, where it \
                     moves; only joints off the chain are locked"
                )));
            }
            if let Some(m) = &j.mimic {
                return Err(bad(format!(
                    "a mimic joint follows its leader {:?}; lock the leader instead",
                    m.joint
                )));
            }
            if !value.is_finite() {
                return Err(bad(format!("{value} is not a finite number")));
            }
            let l = &j.limit;
            let limited = j.joint_type != T::Continuous
                && l.lower.is_finite()
                && l.upper.is_finite()
                && l.lower < l.upper;
            if limited && !(l.lower..=l.upper).contains(&value) {
                return Err(bad(format!(
                    "{value} {unit} is outside the joint's limits [{}, {}] {unit}",
                    l.lower, l.upper
                )));
            }
            given.insert(ji, value);
        }
        Ok(Locks {
            tree,
            given,
            on_chain,
        })
    }

    /// How joint `ji` (off the chain) is held: `None` for a fixed joint.
    fn held(&self, ji: usize) -> Result<Option<LockedJoint>, ModelError> {
        use urdf_rs::JointType as T;
        let j = self.tree.joint(ji)?;
        let kind = match j.joint_type {
            T::Fixed => return Ok(None),
            T::Revolute | T::Continuous => Some(JointKind::Revolute),
            T::Prismatic => Some(JointKind::Prismatic),
            T::Floating | T::Planar | T::Spherical => None,
        };
        let (value, source) = match (&j.mimic, kind) {
            (Some(m), Some(_)) => {
                let multiplier = m.multiplier.unwrap_or(1.0);
                let offset = m.offset.unwrap_or(0.0);
                (
                    self.value(ji, 0)?,
                    LockSource::Mimic {
                        leader: m.joint.clone(),
                        multiplier,
                        offset,
                    },
                )
            }
            _ => match self.given.get(&ji) {
                Some(&v) if kind.is_some() => (v, LockSource::Given),
                _ => (0.0, LockSource::Default),
            },
        };
        Ok(Some(LockedJoint {
            name: j.name.clone(),
            kind,
            value,
            source,
        }))
    }

    /// The value of one-degree-of-freedom joint `ji` off the chain, following mimic
    /// joints to their leaders (`depth` counts the steps, to stop on a cycle).
    fn value(&self, ji: usize, depth: usize) -> Result<f64, ModelError> {
        use urdf_rs::JointType as T;
        let j = self.tree.joint(ji)?;
        let Some(m) = &j.mimic else {
            return Ok(self.given.get(&ji).copied().unwrap_or(0.0));
        };
        let item = || Item::named_joint(&j.name);
        if depth > self.tree.robot.joints.len() {
            return Err(unsupported(
                item(),
                "mimic joints that follow each other in a cycle",
            ));
        }
        let leader = self.tree.joint_index(&m.joint).ok_or_else(|| {
            invalid(
                item(),
                "mimic/joint",
                Problem::Format {
                    message: format!("the joint it mimics, {:?}, does not exist", m.joint),
                },
            )
        })?;
        let lj = self.tree.joint(leader)?;
        if self.on_chain.get(leader).copied().unwrap_or(false) {
            return Err(unsupported(
                item(),
                &format!(
                    "mimic joint off the chain following {:?}, a joint on the chain: it \
                     moves with the chain, so it cannot be locked (choose a tip that puts \
                     both on the chain, or neither)",
                    m.joint
                ),
            ));
        }
        if !matches!(lj.joint_type, T::Revolute | T::Continuous | T::Prismatic) {
            return Err(unsupported(
                item(),
                &format!(
                    "mimic joint following {:?}, which is not a revolute, continuous or \
                     prismatic joint",
                    m.joint
                ),
            ));
        }
        let (multiplier, offset) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        for (field, x) in [("mimic/multiplier", multiplier), ("mimic/offset", offset)] {
            if !x.is_finite() {
                return Err(invalid(item(), field, Problem::NotFinite { value: x }));
            }
        }
        Ok(multiplier * self.value(leader, depth + 1)? + offset)
    }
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
                "tip \"b\": no movable joint between the root link \"a\" and it (the tip is \
                 on the fixed base, so the chain would have no joints); the URDF has no \
                 revolute, continuous or prismatic joint",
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
        assert_eq!(
            e,
            "tip \"nope\": no link of that name in the URDF; the URDF has no revolute, \
             continuous or prismatic joint, so no tip makes a chain that moves"
        );
    }

    #[test]
    fn side_branches_are_merged_fixed_and_locked() {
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
        // The camera (fixed) and the finger (locked at 0) ride on the arm; the plate is
        // base.
        assert!((m.total_mass() - 1.7).abs() < 1e-15);
        assert!((m.links[0].com - Vector3::new(0.0, 0.0, 0.5 / 1.7)).norm() < 1e-15);
        // Without a tip the tree has three leaves.
        match load(&body, None).unwrap_err() {
            ModelError::AmbiguousTip { candidates, .. } => {
                let names: Vec<(&str, usize)> = candidates
                    .iter()
                    .map(|c| (c.link.as_str(), c.movable_joints))
                    .collect();
                // The plate, on the fixed base, is no candidate.
                assert_eq!(names, [("camera", 1), ("finger", 2)]);
            }
            e => panic!("{e}"),
        }
        // Nor a tip: it would make a chain without joints.
        for tip in ["plate", "base"] {
            match load(&body, Some(tip)).unwrap_err() {
                ModelError::TipWithoutJoints {
                    root,
                    tip: t,
                    candidates,
                    ..
                } => {
                    assert_eq!((root.as_str(), t.as_str()), ("base", tip));
                    assert_eq!(candidates.len(), 2);
                }
                e => panic!("{e}"),
            }
        }
    }

    #[test]
    fn a_leaf_on_the_fixed_base_is_no_candidate_and_not_the_default() {
        // A UR-style file: `world` -> `base_link` (fixed), a `base` frame fixed on it, and
        // one arm joint to `tool0`.
        let body = [
            link("world", 0.0),
            link("base_link", 4.0),
            link("base", 0.0),
            link("tool0", 1.0),
            joint("world_joint", "fixed", "world", "base_link", ""),
            joint("base_frame", "fixed", "base_link", "base", ""),
            joint("j", "revolute", "base_link", "tool0", LIMIT),
        ]
        .concat();
        // The one candidate is the default tip, though the tree has two leaves.
        let m = load(&body, None).unwrap();
        assert_eq!((m.dof(), m.links[0].name.as_str()), (1, "tool0"));
        let e = load(&body, Some("base")).unwrap_err().to_string();
        assert_eq!(
            e,
            "tip \"base\": no movable joint between the root link \"world\" and it (the tip \
             is on the fixed base, so the chain would have no joints); candidate tips: \
             \"tool0\" (1 movable joint)"
        );
        // The root itself is on the fixed base too.
        assert!(matches!(
            load(&body, Some("world")),
            Err(ModelError::TipWithoutJoints { .. })
        ));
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
