//! The TOML robot description format: the format of the robot fixtures
//! (`fixtures/robots/*.toml`).
//!
//! A file describes one serial robot: its joints from the base to the tip, the link each
//! joint moves, and optionally a tool frame and a wrist force/torque sensor.
//!
//! **Units.** SI throughout (m, rad, kg, kg·m², N, N·m, s), except where a key says
//! otherwise: keys ending in `_deg` hold degrees (and `max_velocity_deg` degrees per
//! second), and the sensor capacity may be given in pound-force (`_lb`) and inch-pounds
//! (`_inlb`). The loader converts those with `fmc_math::units`, so the model holds SI
//! only. Giving both forms of one quantity (`alpha` and `alpha_deg`) is an error.
//!
//! **Strictness.** Unknown keys are errors. Every number must be finite (TOML's `nan` and
//! `inf` are rejected). Integers are accepted where a number is expected. Errors name the
//! file, the 1-based line, the item and the key, in one line:
//!
//! ```text
//! fixtures/robots/bad.toml:17: link 2 field `mass`: negative mass -1.5 kg
//! ```
//!
//! **Friction** is not part of the format: a robot file holds the rigid bodies only. The
//! friction `fmc ident dynamics` identifies is written beside the robot file it writes, as
//! `NAME.friction.toml` (docs/identification.md).
//!
//! # Top level
//!
//! | key         | value                  | default          | meaning |
//! |-------------|------------------------|------------------|---------|
//! | `name`      | string                 | required         | the robot's name |
//! | `gravity`   | `[x, y, z]`, m/s²      | `[0, 0, -9.81]`  | gravitational acceleration in the base frame |
//! | `[[joint]]` | tables                 | at least one     | the joints, from the base to the tip |
//! | `[[link]]`  | tables                 | one per joint    | `[[link]]` number *i* is the body moved by `[[joint]]` number *i* |
//! | `[tool]`    | table                  | no tool          | the tool frame |
//! | `[ft_sensor]` | table                | no sensor        | the wrist force/torque sensor |
//!
//! # `[[joint]]`
//!
//! | key          | value                                  | default        |
//! |--------------|----------------------------------------|----------------|
//! | `name`       | string                                 | `joint<i>`, *i* counted from 1 |
//! | `type`       | `"revolute"` or `"prismatic"`          | `"revolute"`   |
//! | `alpha` / `alpha_deg` | link twist α<sub>i−1</sub>, rad / degrees | 0 |
//! | `a`          | link length a<sub>i−1</sub>, m          | 0              |
//! | `d`          | link offset d<sub>i</sub>, m            | 0              |
//! | `theta` / `theta_deg` | joint angle θ<sub>i</sub> (constant part), rad / degrees | 0 |
//! | `origin`     | `{ xyz = [x, y, z], rpy = [r, p, y] }` (m, rad) or `{ xyz = [..], rpy_deg = [..] }` | — |
//! | `axis`       | `[x, y, z]`, any non-zero length (normalised) | — |
//! | `offset` / `offset_deg` | rad or m / degrees (revolute only) | 0  |
//! | `limits` / `limits_deg` | `[min, max]`, rad or m / degrees (revolute only) | no limits |
//! | `max_velocity` / `max_velocity_deg` | rad/s or m/s / degrees per second (revolute only) | none |
//! | `max_effort` | N·m (revolute) or N (prismatic)        | none           |
//! | `module`     | string, the actuator module (e.g. `"PR 110"`) | none    |
//!
//! A joint's placement is given in one of two ways, never both (mixing the keys of the
//! two is an error):
//!
//! * **Modified Denavit-Hartenberg** (Craig's convention, as in the thesis's appendix A):
//!   `alpha`, `a`, `d`, `theta`. The transform from link *i−1* to link *i* is
//!   `RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d)`; the joint axis is z<sub>i</sub>;
//!   the joint value `q` adds to `theta` for a revolute joint (`theta + q + offset`) and
//!   to `d` for a prismatic one. A joint without any placement key is the DH joint with
//!   all four parameters zero.
//! * **Fixed transform** (as URDF): `origin` is the pose of the joint frame in the parent
//!   link's frame at `q + offset = 0`, with fixed X-Y-Z angles `rpy = [r, p, y]`, i.e.
//!   `R = Rz(y) · Ry(p) · Rx(r)`; both parts default to zero. `axis` is the direction of
//!   motion in the joint frame; it is required with `origin` and may be given alone
//!   (identity origin). A zero-length axis is an error. The transform from the parent link
//!   to this link is `origin · Motion(axis, q + offset)`.
//!
//! `offset` is added to the joint value before it moves the link (the "Offsets" column of
//! the thesis's table). `limits` bound the joint value `q` (before the offset) and need
//! `min <= max`; `max_velocity` and `max_effort` must be positive and need `limits`. A
//! joint without `limits` is unlimited (a continuous revolute joint). Degree forms are
//! for revolute joints only; on a prismatic joint they are an error (its values are
//! lengths).
//!
//! # `[[link]]`
//!
//! | key            | value                                   | default |
//! |----------------|-----------------------------------------|---------|
//! | `name`         | string                                  | `link<i>`, *i* counted from 1 |
//! | `mass`         | kg, `>= 0`                              | required |
//! | `com`          | `[x, y, z]`, m, centre of mass in the link frame | `[0, 0, 0]` |
//! | `inertia`      | `[[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]`, kg·m² | required if `mass > 0`, else zero |
//! | `inertia_diag` | `[ixx, iyy, izz]`, kg·m², instead of `inertia` | — |
//!
//! The link frame is the frame of the joint that moves the link (DH frame *i*, or the
//! joint frame after its motion). The inertia is about the centre of mass, in the link
//! frame's orientation. It must be symmetric (to 1e-9 relative), positive definite when
//! the mass is positive (positive semi-definite, e.g. all zero, for a massless link), and
//! its principal moments must satisfy the triangle inequality (each at most the sum of
//! the other two, to 1e-9 relative), as every physical body's do.
//!
//! # `[tool]`
//!
//! The pose of the tool frame in the last link's frame.
//!
//! | key        | value                                       | default |
//! |------------|---------------------------------------------|---------|
//! | `xyz`      | `[x, y, z]`, m                              | `[0, 0, 0]` |
//! | `rpy` / `rpy_deg` | fixed X-Y-Z angles, rad / degrees    | `[0, 0, 0]` |
//! | `rotation` | `[[3 x 3]]` rotation matrix (rows), instead of `rpy` | — |
//!
//! A `rotation` must be orthonormal with determinant +1 (to 1e-6).
//!
//! # `[ft_sensor]`
//!
//! The wrist force/torque sensor (thesis section 3.1.2, eq. 3-6, appendix E).
//!
//! | key               | value                                              | default |
//! |-------------------|----------------------------------------------------|---------|
//! | `model`           | string, e.g. `"ATI Gamma FT 30/100"`              | required |
//! | `rotation_sensor_in_tool` | `[[3 x 3]]` rotation `R_S^T` (rows): the sensor frame's axes in the tool frame | required |
//! | `xyz`             | `[x, y, z]`, m, the sensor origin in the tool frame | `[0, 0, 0]` |
//! | `stiffness_diag`  | `[kx, ky, kz, krx, kry, krz]`, N/m and N·m/rad, each `> 0` | none |
//! | `capacity`        | `{ axial_n, transverse_n, torque_nm }` (N, N, N·m) or `{ axial_lb, transverse_lb, torque_inlb }` (lbf, lbf, in·lbf), all three of one form, each `> 0` | none |
//! | `max_rate_hz`     | Hz, `> 0`                                          | none |
//! | `serial_baud`     | integer, `> 0`                                     | none |
//! | `signal_to_noise` | ratio, `> 0`                                       | none |
//!
//! `rotation_sensor_in_tool` must be orthonormal with determinant +1 (to 1e-6).
//!
//! # Example
//!
//! ```toml
//! name = "two-link"
//! gravity = [0.0, 0.0, -9.81]
//!
//! [[joint]]
//! name = "shoulder"
//! alpha_deg = 0.0
//! limits_deg = [-170.0, 170.0]
//! max_velocity = 2.0
//!
//! [[joint]]
//! name = "elbow"
//! origin = { xyz = [0.3, 0.0, 0.0], rpy_deg = [90.0, 0.0, 0.0] }
//! axis = [0.0, 0.0, 1.0]
//! offset_deg = 90.0
//!
//! [[link]]
//! mass = 2.0
//! com = [0.15, 0.0, 0.0]
//! inertia_diag = [0.002, 0.016, 0.016]
//!
//! [[link]]
//! mass = 1.0
//! com = [0.1, 0.0, 0.0]
//! inertia = [[0.001, 0.0, 0.0], [0.0, 0.004, 0.0], [0.0, 0.0, 0.004]]
//!
//! [tool]
//! xyz = [0.2, 0.0, 0.0]
//! rpy_deg = [0.0, 90.0, 0.0]
//!
//! [ft_sensor]
//! model = "ATI Gamma FT 30/100"
//! rotation_sensor_in_tool = [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
//! capacity = { axial_lb = 300.0, transverse_lb = 150.0, torque_inlb = 600.0 }
//! ```

use std::ops::Range;
use std::path::Path;

use fmc_math::{Pose, units};
use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};
use serde::Deserialize;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::error::{Item, ModelError, Problem};
use crate::model::{
    FtCapacity, FtSensorMount, Joint, JointGeometry, JointKind, JointLimits, Link, RobotModel,
};
use crate::validate;

/// The default gravity, m/s², in the base frame.
const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

impl RobotModel {
    /// Reads a robot from TOML text in the [fixture format](crate::toml_format).
    ///
    /// `file` is only used to name the file in errors. The model is validated
    /// ([`RobotModel::validate`]); errors name the line, item and key.
    ///
    /// ```
    /// use fmc_model::RobotModel;
    /// let text = "name = 'slide'\n\
    ///             [[joint]]\ntype = 'prismatic'\nlimits = [0.0, 0.5]\n\
    ///             [[link]]\nmass = -1.5\n";
    /// let err = RobotModel::from_toml_str(text, None).unwrap_err();
    /// assert_eq!(err.to_string(), "line 6: link 1 field `mass`: negative mass -1.5 kg");
    /// ```
    pub fn from_toml_str(text: &str, file: Option<&Path>) -> Result<RobotModel, ModelError> {
        let raw: RawRobot = toml::from_str(text).map_err(|e| toml_error(text, file, &e))?;
        let model = Cx { text, file }.robot(&raw)?;
        model.validate().map_err(|e| e.in_file(file))?;
        Ok(model)
    }
}

/// Reads a robot from a TOML file in the [fixture format](crate::toml_format).
///
/// ```no_run
/// let model = fmc_model::load_toml("fixtures/robots/powercube.toml".as_ref())?;
/// assert_eq!(model.dof(), 6);
/// # Ok::<(), fmc_model::ModelError>(())
/// ```
pub fn load_toml(path: &Path) -> Result<RobotModel, ModelError> {
    let text = crate::read_model_file(path)?;
    RobotModel::from_toml_str(&text, Some(path))
}

// ---------------------------------------------------------------------------------------
// The file as written: every value spanned so that errors can name its line.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    name: Option<Spanned<String>>,
    gravity: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    joint: Vec<Spanned<RawJoint>>,
    #[serde(default)]
    link: Vec<Spanned<RawLink>>,
    tool: Option<Spanned<RawTool>>,
    ft_sensor: Option<Spanned<RawFtSensor>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawKind {
    Revolute,
    Prismatic,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    name: Option<Spanned<String>>,
    #[serde(rename = "type")]
    kind: Option<Spanned<RawKind>>,
    alpha: Option<Spanned<f64>>,
    alpha_deg: Option<Spanned<f64>>,
    a: Option<Spanned<f64>>,
    d: Option<Spanned<f64>>,
    theta: Option<Spanned<f64>>,
    theta_deg: Option<Spanned<f64>>,
    origin: Option<Spanned<RawOrigin>>,
    axis: Option<Spanned<[f64; 3]>>,
    offset: Option<Spanned<f64>>,
    offset_deg: Option<Spanned<f64>>,
    limits: Option<Spanned<[f64; 2]>>,
    limits_deg: Option<Spanned<[f64; 2]>>,
    max_velocity: Option<Spanned<f64>>,
    max_velocity_deg: Option<Spanned<f64>>,
    max_effort: Option<Spanned<f64>>,
    module: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOrigin {
    xyz: Option<Spanned<[f64; 3]>>,
    rpy: Option<Spanned<[f64; 3]>>,
    rpy_deg: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLink {
    name: Option<Spanned<String>>,
    mass: Option<Spanned<f64>>,
    com: Option<Spanned<[f64; 3]>>,
    inertia: Option<Spanned<[[f64; 3]; 3]>>,
    inertia_diag: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTool {
    xyz: Option<Spanned<[f64; 3]>>,
    rpy: Option<Spanned<[f64; 3]>>,
    rpy_deg: Option<Spanned<[f64; 3]>>,
    rotation: Option<Spanned<[[f64; 3]; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFtSensor {
    model: Option<Spanned<String>>,
    rotation_sensor_in_tool: Option<Spanned<[[f64; 3]; 3]>>,
    xyz: Option<Spanned<[f64; 3]>>,
    stiffness_diag: Option<Spanned<[f64; 6]>>,
    capacity: Option<Spanned<RawCapacity>>,
    max_rate_hz: Option<Spanned<f64>>,
    serial_baud: Option<Spanned<u32>>,
    signal_to_noise: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCapacity {
    axial_n: Option<Spanned<f64>>,
    transverse_n: Option<Spanned<f64>>,
    torque_nm: Option<Spanned<f64>>,
    axial_lb: Option<Spanned<f64>>,
    transverse_lb: Option<Spanned<f64>>,
    torque_inlb: Option<Spanned<f64>>,
}

// ---------------------------------------------------------------------------------------
// From the file as written to the model, checking each value where its line is known.

/// A key and its value, as the loader looks at pairs of alternatives.
type Keyed<'r, T> = (&'static str, &'r Option<Spanned<T>>);

/// The chosen one of two alternative keys: its name, its value, and whether it is the
/// second (degree) form.
type Chosen<'r, T> = Option<(&'static str, &'r Spanned<T>, bool)>;

/// The span of an optional value.
fn span_of<T>(v: &Option<Spanned<T>>) -> Option<Range<usize>> {
    v.as_ref().map(Spanned::span)
}

/// Where a joint's or link's name is written: its `name` value, or the table itself.
fn name_span<T: HasName>(t: &Spanned<T>) -> Range<usize> {
    t.get_ref().name().map_or_else(|| t.span(), Spanned::span)
}

/// The tables with an optional `name`.
trait HasName {
    fn name(&self) -> Option<&Spanned<String>>;
}

impl HasName for RawJoint {
    fn name(&self) -> Option<&Spanned<String>> {
        self.name.as_ref()
    }
}

impl HasName for RawLink {
    fn name(&self) -> Option<&Spanned<String>> {
        self.name.as_ref()
    }
}

/// A 3x3 matrix from its rows.
fn mat3(rows: &[[f64; 3]; 3]) -> Matrix3<f64> {
    let [[a, b, c], [d, e, f], [g, h, i]] = *rows;
    Matrix3::new(a, b, c, d, e, f, g, h, i)
}

/// The conversion context: the text (to turn spans into lines) and the file name.
struct Cx<'a> {
    text: &'a str,
    file: Option<&'a Path>,
}

impl Cx<'_> {
    fn invalid(
        &self,
        span: Option<Range<usize>>,
        item: &Item,
        field: &str,
        problem: Problem,
    ) -> ModelError {
        ModelError::Invalid {
            file: self.file.map(Path::to_path_buf),
            line: span.map(|s| line_col(self.text, s.start).0),
            item: item.clone(),
            field: field.to_owned(),
            problem,
        }
    }

    /// A check's result, located at `span`.
    fn check<T>(
        &self,
        span: Range<usize>,
        item: &Item,
        field: &str,
        result: Result<T, Problem>,
    ) -> Result<T, ModelError> {
        result.map_err(|p| self.invalid(Some(span), item, field, p))
    }

    fn number(&self, v: &Spanned<f64>, item: &Item, field: &str) -> Result<f64, ModelError> {
        self.check(v.span(), item, field, validate::finite(*v.get_ref()))
    }

    fn opt_number(
        &self,
        v: &Option<Spanned<f64>>,
        item: &Item,
        field: &str,
    ) -> Result<Option<f64>, ModelError> {
        v.as_ref().map(|v| self.number(v, item, field)).transpose()
    }

    fn array<const N: usize>(
        &self,
        v: &Spanned<[f64; N]>,
        item: &Item,
        field: &str,
    ) -> Result<[f64; N], ModelError> {
        let a = *v.get_ref();
        self.check(v.span(), item, field, validate::all_finite(a.iter()))?;
        Ok(a)
    }

    fn vec3(
        &self,
        v: &Spanned<[f64; 3]>,
        item: &Item,
        field: &str,
    ) -> Result<Vector3<f64>, ModelError> {
        self.array(v, item, field).map(Vector3::from)
    }

    fn matrix(
        &self,
        v: &Spanned<[[f64; 3]; 3]>,
        item: &Item,
        field: &str,
    ) -> Result<Matrix3<f64>, ModelError> {
        let m = mat3(v.get_ref());
        self.check(v.span(), item, field, validate::all_finite(m.iter()))?;
        Ok(m)
    }

    /// The error for keys `a` and `b` that exclude each other, at whichever comes later
    /// in the file.
    fn conflict(
        &self,
        item: &Item,
        (a, sa): (&str, Range<usize>),
        (b, sb): (&str, Range<usize>),
    ) -> ModelError {
        let (field, span, other) = if sb.start >= sa.start {
            (b, sb, a)
        } else {
            (a, sa, b)
        };
        self.invalid(
            Some(span),
            item,
            field,
            Problem::Conflict {
                other: other.to_owned(),
            },
        )
    }

    /// An error if both `a` and `b` are given.
    fn exclusive(
        &self,
        item: &Item,
        (a, sa): (&str, Option<Range<usize>>),
        (b, sb): (&str, Option<Range<usize>>),
    ) -> Result<(), ModelError> {
        match (sa, sb) {
            (Some(sa), Some(sb)) => Err(self.conflict(item, (a, sa), (b, sb))),
            _ => Ok(()),
        }
    }

    /// The one of the two forms `a` (SI) and `b` (degrees) that is given, if any, and
    /// whether it is `b`.
    fn one_of<'r, T>(
        &self,
        item: &Item,
        a: Keyed<'r, T>,
        b: Keyed<'r, T>,
    ) -> Result<Chosen<'r, T>, ModelError> {
        self.exclusive(item, (a.0, span_of(a.1)), (b.0, span_of(b.1)))?;
        Ok(match (a.1, b.1) {
            (Some(v), _) => Some((a.0, v, false)),
            (None, Some(v)) => Some((b.0, v, true)),
            (None, None) => None,
        })
    }

    /// An angle (or length) given in SI as `si` or in degrees as `deg`, in SI.
    fn angle(
        &self,
        item: &Item,
        si: Keyed<'_, f64>,
        deg: Keyed<'_, f64>,
    ) -> Result<Option<f64>, ModelError> {
        let Some((field, v, is_deg)) = self.one_of(item, si, deg)? else {
            return Ok(None);
        };
        let x = self.number(v, item, field)?;
        Ok(Some(if is_deg { units::deg_to_rad(x) } else { x }))
    }

    /// Fixed X-Y-Z angles given in radians as `rad` or in degrees as `deg`, in radians.
    fn rpy(
        &self,
        item: &Item,
        rad: Keyed<'_, [f64; 3]>,
        deg: Keyed<'_, [f64; 3]>,
    ) -> Result<Option<[f64; 3]>, ModelError> {
        let Some((field, v, is_deg)) = self.one_of(item, rad, deg)? else {
            return Ok(None);
        };
        let a = self.array(v, item, field)?;
        Ok(Some(if is_deg { a.map(units::deg_to_rad) } else { a }))
    }

    fn robot(&self, raw: &RawRobot) -> Result<RobotModel, ModelError> {
        let top = Item::Robot;
        let name = raw
            .name
            .as_ref()
            .ok_or_else(|| self.invalid(None, &top, "name", Problem::Missing))?
            .get_ref()
            .clone();
        let gravity = match &raw.gravity {
            Some(g) => self.vec3(g, &top, "gravity")?,
            None => Vector3::from(DEFAULT_GRAVITY),
        };
        if let Some(extra) = raw.joint.get(crate::MAX_JOINTS) {
            return Err(self.invalid(
                Some(extra.span()),
                &top,
                "joint",
                Problem::TooMany {
                    what: "joints".into(),
                    count: raw.joint.len(),
                    limit: crate::MAX_JOINTS,
                },
            ));
        }
        let joints = raw
            .joint
            .iter()
            .enumerate()
            .map(|(i, j)| self.joint(i + 1, j))
            .collect::<Result<Vec<_>, _>>()?;
        let links = raw
            .link
            .iter()
            .enumerate()
            .map(|(i, l)| self.link(i + 1, l))
            .collect::<Result<Vec<_>, _>>()?;
        if joints.is_empty() {
            return Err(self.invalid(None, &top, "joint", Problem::NoJoints));
        }
        if links.len() != joints.len() {
            // Point at the first link too many, or at the last link when there are too few.
            let span = raw
                .link
                .get(joints.len())
                .or(raw.link.last())
                .map(Spanned::span);
            return Err(self.invalid(
                span,
                &top,
                "link",
                Problem::CountMismatch {
                    joints: joints.len(),
                    links: links.len(),
                },
            ));
        }
        self.unique(
            raw.joint.iter().map(name_span),
            joints.iter().map(|j| j.name.as_str()),
            Item::joint,
        )?;
        self.unique(
            raw.link.iter().map(name_span),
            links.iter().map(|l| l.name.as_str()),
            Item::link,
        )?;
        let tool = raw.tool.as_ref().map(|t| self.tool(t)).transpose()?;
        let ft_sensor = raw
            .ft_sensor
            .as_ref()
            .map(|s| self.ft_sensor(s))
            .transpose()?;
        Ok(RobotModel {
            name,
            gravity,
            joints,
            links,
            tool,
            ft_sensor,
        })
    }

    /// An error at the second use of a name among joints (or links): `spans` locate each
    /// item's name (or its table, for a default name), `names` are the names in the model
    /// (a default `joint<i>` counts too, so `name = "joint2"` on joint 1 clashes with
    /// joint 2).
    fn unique<'r>(
        &self,
        spans: impl Iterator<Item = Range<usize>>,
        names: impl Iterator<Item = &'r str>,
        item: fn(usize, Option<String>) -> Item,
    ) -> Result<(), ModelError> {
        let spans: Vec<_> = spans.collect();
        let mut seen: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
        for (i, name) in names.enumerate() {
            if let Some(&first) = seen.get(name) {
                return Err(self.invalid(
                    spans.get(i).cloned(),
                    &item(i + 1, Some(name.to_owned())),
                    "name",
                    Problem::Duplicate {
                        name: name.to_owned(),
                        first_line: spans.get(first).map(|s| line_col(self.text, s.start).0),
                    },
                ));
            }
            seen.insert(name, i);
        }
        Ok(())
    }

    fn joint(&self, index: usize, raw: &Spanned<RawJoint>) -> Result<Joint, ModelError> {
        let r = raw.get_ref();
        let given_name = r.name.as_ref().map(|n| n.get_ref().clone());
        let item = Item::joint(index, given_name.clone());
        let kind = match r.kind.as_ref().map(|k| *k.get_ref()) {
            None | Some(RawKind::Revolute) => JointKind::Revolute,
            Some(RawKind::Prismatic) => JointKind::Prismatic,
        };
        if kind == JointKind::Prismatic {
            for (field, span) in [
                ("offset_deg", span_of(&r.offset_deg)),
                ("limits_deg", span_of(&r.limits_deg)),
                ("max_velocity_deg", span_of(&r.max_velocity_deg)),
            ] {
                if let Some(span) = span {
                    return Err(self.invalid(
                        Some(span),
                        &item,
                        field,
                        Problem::DegreesOnPrismatic,
                    ));
                }
            }
        }

        let dh_key = [
            ("alpha", span_of(&r.alpha)),
            ("alpha_deg", span_of(&r.alpha_deg)),
            ("a", span_of(&r.a)),
            ("d", span_of(&r.d)),
            ("theta", span_of(&r.theta)),
            ("theta_deg", span_of(&r.theta_deg)),
        ]
        .into_iter()
        .find(|(_, s)| s.is_some());
        let fixed_key = [("origin", span_of(&r.origin)), ("axis", span_of(&r.axis))]
            .into_iter()
            .find(|(_, s)| s.is_some());
        let geometry = match (dh_key, fixed_key) {
            (Some((dh, Some(sd))), Some((fixed, Some(sf)))) => {
                return Err(self.conflict(&item, (dh, sd), (fixed, sf)));
            }
            (_, Some(_)) => {
                let origin = match &r.origin {
                    Some(o) => self.origin(&item, o)?,
                    None => Pose::IDENTITY,
                };
                let axis = match &r.axis {
                    Some(a) => {
                        let v = self.vec3(a, &item, "axis")?;
                        self.check(a.span(), &item, "axis", validate::axis(&v))?
                    }
                    None => {
                        return Err(self.invalid(
                            span_of(&r.origin),
                            &item,
                            "origin",
                            Problem::Requires {
                                other: "axis".into(),
                            },
                        ));
                    }
                };
                JointGeometry::Fixed { origin, axis }
            }
            _ => JointGeometry::ModifiedDh {
                alpha: self
                    .angle(&item, ("alpha", &r.alpha), ("alpha_deg", &r.alpha_deg))?
                    .unwrap_or(0.0),
                a: self.opt_number(&r.a, &item, "a")?.unwrap_or(0.0),
                d: self.opt_number(&r.d, &item, "d")?.unwrap_or(0.0),
                theta: self
                    .angle(&item, ("theta", &r.theta), ("theta_deg", &r.theta_deg))?
                    .unwrap_or(0.0),
            },
        };

        let offset = self
            .angle(&item, ("offset", &r.offset), ("offset_deg", &r.offset_deg))?
            .unwrap_or(0.0);

        let position =
            match self.one_of(&item, ("limits", &r.limits), ("limits_deg", &r.limits_deg))? {
                None => None,
                Some((field, v, is_deg)) => {
                    let [min, max] = self.array(v, &item, field)?;
                    self.check(v.span(), &item, field, validate::limits(min, max))?;
                    Some(if is_deg {
                        [units::deg_to_rad(min), units::deg_to_rad(max)]
                    } else {
                        [min, max]
                    })
                }
            };
        let max_velocity = match self.one_of(
            &item,
            ("max_velocity", &r.max_velocity),
            ("max_velocity_deg", &r.max_velocity_deg),
        )? {
            None => None,
            Some((field, v, is_deg)) => {
                let x = self.check(v.span(), &item, field, validate::positive(*v.get_ref()))?;
                Some((
                    field,
                    v.span(),
                    if is_deg { units::deg_to_rad(x) } else { x },
                ))
            }
        };
        let max_effort = match &r.max_effort {
            None => None,
            Some(v) => {
                let x = self.check(
                    v.span(),
                    &item,
                    "max_effort",
                    validate::positive(*v.get_ref()),
                )?;
                Some(("max_effort", v.span(), x))
            }
        };
        let limits = match position {
            Some([min, max]) => Some(JointLimits {
                min,
                max,
                max_velocity: max_velocity.map(|(_, _, x)| x),
                max_effort: max_effort.map(|(_, _, x)| x),
            }),
            None => {
                if let Some((field, span, _)) = max_velocity.or(max_effort) {
                    return Err(self.invalid(
                        Some(span),
                        &item,
                        field,
                        Problem::Requires {
                            other: "limits".into(),
                        },
                    ));
                }
                None
            }
        };

        Ok(Joint {
            name: given_name.unwrap_or_else(|| format!("joint{index}")),
            kind,
            geometry,
            offset,
            limits,
            module: r.module.as_ref().map(|m| m.get_ref().clone()),
        })
    }

    fn origin(&self, item: &Item, o: &Spanned<RawOrigin>) -> Result<Pose, ModelError> {
        let r = o.get_ref();
        let xyz = match &r.xyz {
            Some(v) => self.vec3(v, item, "origin.xyz")?,
            None => Vector3::zeros(),
        };
        let [rx, ry, rz] = self
            .rpy(item, ("origin.rpy", &r.rpy), ("origin.rpy_deg", &r.rpy_deg))?
            .unwrap_or([0.0; 3]);
        Ok(Pose::from_fixed_angles(xyz.x, xyz.y, xyz.z, rx, ry, rz))
    }

    fn link(&self, index: usize, raw: &Spanned<RawLink>) -> Result<Link, ModelError> {
        let r = raw.get_ref();
        let given_name = r.name.as_ref().map(|n| n.get_ref().clone());
        let item = Item::link(index, given_name.clone());
        let mass = match &r.mass {
            Some(m) => self.check(m.span(), &item, "mass", validate::mass(*m.get_ref()))?,
            None => return Err(self.invalid(Some(raw.span()), &item, "mass", Problem::Missing)),
        };
        let com = match &r.com {
            Some(c) => self.vec3(c, &item, "com")?,
            None => Vector3::zeros(),
        };
        self.exclusive(
            &item,
            ("inertia", span_of(&r.inertia)),
            ("inertia_diag", span_of(&r.inertia_diag)),
        )?;
        let (inertia, field, span) = match (&r.inertia, &r.inertia_diag) {
            (Some(i), _) => (self.matrix(i, &item, "inertia")?, "inertia", i.span()),
            (None, Some(d)) => (
                Matrix3::from_diagonal(&self.vec3(d, &item, "inertia_diag")?),
                "inertia_diag",
                d.span(),
            ),
            (None, None) if mass == 0.0 => (Matrix3::zeros(), "inertia", raw.span()),
            (None, None) => {
                return Err(self.invalid(Some(raw.span()), &item, "inertia", Problem::Missing));
            }
        };
        self.check(span, &item, field, validate::inertia(mass, &inertia))?;
        Ok(Link {
            name: given_name.unwrap_or_else(|| format!("link{index}")),
            mass,
            com,
            inertia,
        })
    }

    fn tool(&self, raw: &Spanned<RawTool>) -> Result<Pose, ModelError> {
        let item = Item::Tool;
        let r = raw.get_ref();
        self.exclusive(
            &item,
            ("rotation", span_of(&r.rotation)),
            ("rpy", span_of(&r.rpy)),
        )?;
        self.exclusive(
            &item,
            ("rotation", span_of(&r.rotation)),
            ("rpy_deg", span_of(&r.rpy_deg)),
        )?;
        let xyz = match &r.xyz {
            Some(v) => self.vec3(v, &item, "xyz")?,
            None => Vector3::zeros(),
        };
        let rotation = match &r.rotation {
            Some(m) => {
                let m3 = self.matrix(m, &item, "rotation")?;
                self.check(m.span(), &item, "rotation", validate::rotation(&m3))?
            }
            None => {
                let [rx, ry, rz] = self
                    .rpy(&item, ("rpy", &r.rpy), ("rpy_deg", &r.rpy_deg))?
                    .unwrap_or([0.0; 3]);
                Pose::from_fixed_angles(0.0, 0.0, 0.0, rx, ry, rz).rotation
            }
        };
        Ok(Pose::new(rotation, xyz))
    }

    fn ft_sensor(&self, raw: &Spanned<RawFtSensor>) -> Result<FtSensorMount, ModelError> {
        let item = Item::FtSensor;
        let r = raw.get_ref();
        let header = Some(raw.span());
        let model = r
            .model
            .as_ref()
            .ok_or_else(|| self.invalid(header.clone(), &item, "model", Problem::Missing))?
            .get_ref()
            .clone();
        let field = "rotation_sensor_in_tool";
        let rotation: Rotation3<f64> = match &r.rotation_sensor_in_tool {
            Some(m) => {
                let m3 = self.matrix(m, &item, field)?;
                self.check(m.span(), &item, field, validate::rotation(&m3))?
            }
            None => return Err(self.invalid(header, &item, field, Problem::Missing)),
        };
        let xyz = match &r.xyz {
            Some(v) => self.vec3(v, &item, "xyz")?,
            None => Vector3::zeros(),
        };
        let stiffness = match &r.stiffness_diag {
            Some(v) => {
                let k = *v.get_ref();
                for x in k {
                    self.check(v.span(), &item, "stiffness_diag", validate::positive(x))?;
                }
                Some(Vector6::from(k))
            }
            None => None,
        };
        let capacity = r.capacity.as_ref().map(|c| self.capacity(c)).transpose()?;
        let positive = |v: &Option<Spanned<f64>>, field: &str| {
            v.as_ref()
                .map(|v| self.check(v.span(), &item, field, validate::positive(*v.get_ref())))
                .transpose()
        };
        let max_rate_hz = positive(&r.max_rate_hz, "max_rate_hz")?;
        let signal_to_noise = positive(&r.signal_to_noise, "signal_to_noise")?;
        let serial_baud = match &r.serial_baud {
            Some(b) if *b.get_ref() == 0 => {
                return Err(self.invalid(
                    Some(b.span()),
                    &item,
                    "serial_baud",
                    Problem::NotPositive { value: 0.0 },
                ));
            }
            Some(b) => Some(*b.get_ref()),
            None => None,
        };
        Ok(FtSensorMount {
            model,
            tool_from_sensor: Pose::new(rotation, xyz),
            stiffness,
            capacity,
            max_rate_hz,
            serial_baud,
            signal_to_noise,
        })
    }

    fn capacity(&self, raw: &Spanned<RawCapacity>) -> Result<FtCapacity, ModelError> {
        let item = Item::FtSensor;
        let r = raw.get_ref();
        let si: [Keyed<'_, f64>; 3] = [
            ("capacity.axial_n", &r.axial_n),
            ("capacity.transverse_n", &r.transverse_n),
            ("capacity.torque_nm", &r.torque_nm),
        ];
        let imperial: [Keyed<'_, f64>; 3] = [
            ("capacity.axial_lb", &r.axial_lb),
            ("capacity.transverse_lb", &r.transverse_lb),
            ("capacity.torque_inlb", &r.torque_inlb),
        ];
        let first = |keys: &[Keyed<'_, f64>; 3]| {
            keys.iter()
                .find_map(|(k, v)| v.as_ref().map(|v| (*k, Some(v.span()))))
                .unwrap_or(("", None))
        };
        self.exclusive(&item, first(&si), first(&imperial))?;
        type Convert = fn(f64) -> f64;
        let (keys, convert): (_, [Convert; 3]) = if first(&imperial).1.is_some() {
            (
                imperial,
                [units::lbf_to_n, units::lbf_to_n, units::inlb_to_nm],
            )
        } else {
            (si, [std::convert::identity; 3])
        };
        let mut out = [0.0; 3];
        for ((o, (field, v)), convert) in out.iter_mut().zip(keys).zip(convert) {
            let v = v
                .as_ref()
                .ok_or_else(|| self.invalid(Some(raw.span()), &item, field, Problem::Missing))?;
            *o = convert(self.check(v.span(), &item, field, validate::positive(*v.get_ref()))?);
        }
        let [axial_force, transverse_force, torque] = out;
        Ok(FtCapacity {
            axial_force,
            transverse_force,
            torque,
        })
    }
}

// ---------------------------------------------------------------------------------------
// Errors the TOML parser reports: syntax errors, and schema errors (unknown key, wrong
// type or length) located by walking the parsed document to the item and key at the
// error's position.

/// 1-based line and column (in characters) of byte offset `pos`.
pub(crate) fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    let pos = pos.min(bytes.len());
    let before = bytes.get(..pos).unwrap_or(bytes);
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let column = text
        .get(start..pos)
        .map_or(pos - start, |s| s.chars().count())
        + 1;
    (line, column)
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

fn toml_error(text: &str, file: Option<&Path>, e: &toml::de::Error) -> ModelError {
    let file_buf = file.map(Path::to_path_buf);
    match DeTable::parse(text) {
        Err(syntax) => {
            let (line, column) = line_col(text, syntax.span().map_or(0, |s| s.start));
            ModelError::TomlSyntax {
                file: file_buf,
                line,
                column,
                message: one_line(syntax.message()),
            }
        }
        Ok(doc) => {
            let pos = e.span().map(|s| s.start);
            let (item, field) = match pos {
                Some(pos) => locate(doc.get_ref(), pos),
                None => (Item::Robot, String::from("(document)")),
            };
            ModelError::Invalid {
                file: file_buf,
                line: pos.map(|p| line_col(text, p).0),
                item,
                field,
                problem: Problem::Format {
                    message: one_line(e.message()),
                },
            }
        }
    }
}

fn contains(span: &Range<usize>, pos: usize) -> bool {
    span.contains(&pos) || (span.is_empty() && span.start == pos)
}

/// Whether the table or array at `span` was written inline (`{ ... }`, `[ ... ]` after a
/// key) rather than opened by `[header]` lines (its keys then follow the header).
fn is_inline(span: &Range<usize>, key_span: &Range<usize>) -> bool {
    // An inline value starts after its key; a header's (or an implicitly created
    // table's) span starts at or before the key's.
    span.start > key_span.start
}

/// The latest start, not after `pos`, of `table` (spanning `span`) or of a table nested
/// in it by a header of its own (`[ft_sensor.capacity]`).
fn last_header_start(span: &Range<usize>, table: &DeTable<'_>, pos: usize) -> Option<usize> {
    let mut best = (span.start <= pos).then_some(span.start);
    for (k, v) in table.iter() {
        if let DeValue::Table(sub) = v.get_ref()
            && !is_inline(&v.span(), &k.span())
            && let Some(s) = last_header_start(&v.span(), sub, pos)
        {
            best = best.max(Some(s));
        }
    }
    best
}

/// The item and key at byte `pos` of the document `root`.
fn locate<'d, 't>(root: &'d DeTable<'t>, pos: usize) -> (Item, String) {
    // The table whose header comes last before `pos`: (header start, key, index, table).
    let mut last: Option<(usize, &'d str, Option<usize>, &'d DeTable<'t>)> = None;
    let mut consider =
        |start: Option<usize>, key: &'d str, index: Option<usize>, table: &'d DeTable<'t>| {
            if let Some(start) = start
                && last.is_none_or(|(s, ..)| start >= s)
            {
                last = Some((start, key, index, table));
            }
        };
    for (k, v) in root.iter() {
        let key: &str = k.get_ref();
        match v.get_ref() {
            DeValue::Table(t) => {
                if !is_inline(&v.span(), &k.span()) {
                    consider(last_header_start(&v.span(), t, pos), key, None, t);
                } else if contains(&v.span(), pos) || contains(&k.span(), pos) {
                    return within(key, None, t, pos);
                }
            }
            DeValue::Array(a) if !is_inline(&v.span(), &k.span()) => {
                // An array of tables, `[[key]]`: each element spans its header.
                for (i, e) in a.iter().enumerate() {
                    if let DeValue::Table(t) = e.get_ref() {
                        consider(last_header_start(&e.span(), t, pos), key, Some(i), t);
                    }
                }
            }
            DeValue::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    if let DeValue::Table(t) = e.get_ref()
                        && contains(&e.span(), pos)
                    {
                        return within(key, Some(i), t, pos);
                    }
                }
                if contains(&v.span(), pos) || contains(&k.span(), pos) {
                    return (Item::Robot, key.to_owned());
                }
            }
            _ => {
                if contains(&v.span(), pos) || contains(&k.span(), pos) {
                    return (Item::Robot, key.to_owned());
                }
            }
        }
    }
    match last {
        Some((_, key, index, table)) => within(key, index, table, pos),
        None => (Item::Robot, String::from("(document)")),
    }
}

/// The item for top-level key `key` (element `index` of an array), and the key at `pos`
/// inside its `table` (dotted for nested tables), or `key` itself.
fn within(key: &str, index: Option<usize>, table: &DeTable<'_>, pos: usize) -> (Item, String) {
    let name = table
        .get("name")
        .and_then(|n| n.get_ref().as_str())
        .map(str::to_owned);
    let item = match key {
        "joint" => Item::Joint {
            index: index.map(|i| i + 1),
            name,
        },
        "link" => Item::Link {
            index: index.map(|i| i + 1),
            name,
        },
        "tool" => Item::Tool,
        "ft_sensor" => Item::FtSensor,
        _ => return (Item::Robot, key.to_owned()),
    };
    (item, find_key(table, pos).unwrap_or_else(|| key.to_owned()))
}

/// The key (dotted through nested tables) whose name or value holds byte `pos`.
fn find_key(table: &DeTable<'_>, pos: usize) -> Option<String> {
    for (k, v) in table.iter() {
        let key: &str = k.get_ref();
        if let DeValue::Table(sub) = v.get_ref()
            && let Some(inner) = find_key(sub, pos)
        {
            return Some(format!("{key}.{inner}"));
        }
        if contains(&k.span(), pos) || contains(&v.span(), pos) {
            return Some(key.to_owned());
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "name = 'm'\n[[joint]]\n[[link]]\nmass = 0.0\n";

    fn err(text: &str) -> String {
        let e = RobotModel::from_toml_str(text, Some(Path::new("t.toml"))).unwrap_err();
        let s = e.to_string();
        assert!(!s.contains('\n'), "{s}");
        s
    }

    #[test]
    fn minimal_model_defaults() {
        let m = RobotModel::from_toml_str(MINIMAL, None).unwrap();
        assert_eq!(m.name, "m");
        assert_eq!(m.gravity, Vector3::new(0.0, 0.0, -9.81));
        assert_eq!(m.joints[0].name, "joint1");
        assert_eq!(m.links[0].name, "link1");
        assert_eq!(m.joints[0].kind, JointKind::Revolute);
        assert_eq!(
            m.joints[0].geometry,
            JointGeometry::ModifiedDh {
                alpha: 0.0,
                a: 0.0,
                d: 0.0,
                theta: 0.0
            }
        );
        assert_eq!(m.links[0].inertia, Matrix3::zeros());
        assert!(m.tool.is_none() && m.ft_sensor.is_none());
    }

    #[test]
    fn line_and_column() {
        let t = "a\nbc\néd";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 3), (2, 2));
        assert_eq!(line_col(t, 7), (3, 2)); // after the two-byte é
        assert_eq!(line_col(t, 100), (3, 3));
    }

    #[test]
    fn degrees_convert_and_fixed_geometry() {
        let text = "name = 'x'\n\
            [[joint]]\nalpha_deg = 90\ntheta_deg = -45\noffset_deg = 180\nlimits_deg = [-90, 90]\nmax_velocity_deg = 180\n\
            [[joint]]\norigin = { xyz = [1, 2, 3], rpy_deg = [0, 0, 90] }\naxis = [0, 0, 2]\n\
            [[link]]\nmass = 0\n[[link]]\nmass = 0\n";
        let m = RobotModel::from_toml_str(text, None).unwrap();
        let JointGeometry::ModifiedDh { alpha, theta, .. } = m.joints[0].geometry else {
            panic!("DH expected");
        };
        assert!((alpha - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((theta + std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert!((m.joints[0].offset - std::f64::consts::PI).abs() < 1e-15);
        let l = m.joints[0].limits.unwrap();
        assert!((l.max - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((l.max_velocity.unwrap() - std::f64::consts::PI).abs() < 1e-15);
        let JointGeometry::Fixed { origin, axis } = m.joints[1].geometry else {
            panic!("fixed expected");
        };
        assert_eq!(axis.into_inner(), Vector3::z());
        assert_eq!(origin.translation, Vector3::new(1.0, 2.0, 3.0));
        assert!((origin.rotation * Vector3::x() - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn sensor_capacity_in_pounds_is_converted() {
        let text = format!(
            "{MINIMAL}[ft_sensor]\nmodel = 's'\nrotation_sensor_in_tool = [[1,0,0],[0,1,0],[0,0,1]]\n\
             capacity = {{ axial_lb = 1, transverse_lb = 2, torque_inlb = 3 }}\nserial_baud = 38400\n"
        );
        let m = RobotModel::from_toml_str(&text, None).unwrap();
        let c = m.ft_sensor.unwrap().capacity.unwrap();
        assert_eq!(c.axial_force, units::lbf_to_n(1.0));
        assert_eq!(c.transverse_force, units::lbf_to_n(2.0));
        assert_eq!(c.torque, units::inlb_to_nm(3.0));
    }

    #[test]
    fn errors_locate_item_and_field() {
        let cases = [
            (
                "name = 'x'\n[[joint]]\n[[joint]]\nname = 'elbow'\nalpah = 1\n",
                "t.toml:5: joint 2 \"elbow\" field `alpah`: unknown field `alpah`",
            ),
            (
                "name = 'x'\nfoo = 1\n[[joint]]\n",
                "t.toml:2: robot field `foo`: unknown field `foo`",
            ),
            (
                "name = 'x'\n[[joint]]\norigin = { xyz = [0, 0], rpy = [0, 0, 0] }\naxis = [1, 0, 0]\n",
                "t.toml:3: joint 1 field `origin.xyz`: invalid length 2",
            ),
            (
                "name = 'x'\n[[joint]]\ntype = 'screw'\n",
                "t.toml:3: joint 1 field `type`: unknown variant `screw`",
            ),
            (
                &format!("{MINIMAL}[ft_sensor]\ncapacity = {{ axial = 3 }}\n"),
                "t.toml:6: ft_sensor field `capacity.axial`: unknown field `axial`",
            ),
            (
                "name = 'x'\n[[joint]]\n[[link]]\nmass = 'heavy'\n",
                "t.toml:4: link 1 field `mass`: invalid type: string \"heavy\", expected f64",
            ),
            (
                &format!("{MINIMAL}[ft_sensor]\nserial_baud = -1\n"),
                "t.toml:6: ft_sensor field `serial_baud`: invalid value",
            ),
            (
                "name = 'x'\n[[joint]]\nalpha = 1\norigin = {}\n",
                "t.toml:4: joint 1 field `origin`: cannot be given together with `alpha`",
            ),
            (
                "name = 'x'\n[[joint]]\norigin = {}\n",
                "t.toml:3: joint 1 field `origin`: needs `axis` to be given too",
            ),
            (
                "name = 'x'\n[[joint]]\naxis = [0, 0, 0]\n[[link]]\nmass = 0\n",
                "t.toml:3: joint 1 field `axis`: zero-length axis",
            ),
            (
                "name = 'x'\n[[joint]]\ntype = 'prismatic'\nlimits_deg = [0, 1]\n",
                "t.toml:4: joint 1 field `limits_deg`: degrees given for a prismatic joint",
            ),
            (
                "name = 'x'\n[[joint]]\nmax_effort = 3\n",
                "t.toml:3: joint 1 field `max_effort`: needs `limits` to be given too",
            ),
            (
                "name = 'x'\n[[joint]]\n[[link]]\nmass = 1\n",
                "t.toml:3: link 1 field `inertia`: required but not given",
            ),
            (
                "name = 'x'\n[[joint]]\n[[link]]\nmass = 0\n[[link]]\nmass = 0\n",
                "t.toml:5: robot field `link`: 1 joint but 2 links",
            ),
            (
                "name = 'x'\n",
                "t.toml: robot field `joint`: the model has no joints",
            ),
            (
                "[[joint]]\n",
                "t.toml: robot field `name`: required but not given",
            ),
            (
                &format!(
                    "{MINIMAL}[tool]\nrpy = [0, 0, 0]\nrotation = [[1,0,0],[0,1,0],[0,0,1]]\n"
                ),
                "t.toml:7: tool field `rotation`: cannot be given together with `rpy`",
            ),
            (
                &format!("{MINIMAL}[tool]\nrotation = [[1,0,0],[0,1,0],[0,0,-1]]\n"),
                "t.toml:6: tool field `rotation`: not a rotation matrix",
            ),
            (
                &format!(
                    "{MINIMAL}[ft_sensor]\nmodel = 's'\nrotation_sensor_in_tool = [[1,0,0],[0,1,0],[0,0,1]]\n\
                     capacity = {{ axial_n = 1, transverse_lb = 2 }}\n"
                ),
                "t.toml:8: ft_sensor field `capacity.transverse_lb`: cannot be given together with `capacity.axial_n`",
            ),
            (
                &format!(
                    "{MINIMAL}[ft_sensor]\nmodel = 's'\nrotation_sensor_in_tool = [[1,0,0],[0,1,0],[0,0,1]]\n\
                     capacity = {{ axial_n = 1, transverse_n = 2 }}\n"
                ),
                "t.toml:8: ft_sensor field `capacity.torque_nm`: required but not given",
            ),
            (
                &format!("{MINIMAL}[ft_sensor]\nmodel = 's'\n"),
                "t.toml:5: ft_sensor field `rotation_sensor_in_tool`: required but not given",
            ),
            (
                "name = 'x'\n[[joint]]\nlimits = [0, inf]\n",
                "t.toml:3: joint 1 field `limits`: not a finite number (inf)",
            ),
        ];
        for (text, expected) in cases {
            let s = err(text);
            assert!(s.starts_with(expected), "\n got: {s}\nwant: {expected}");
        }
    }

    #[test]
    fn nested_and_late_headers_are_located() {
        // A sub-table header without its parent's header, after other tables.
        let text = format!("{MINIMAL}[ft_sensor.capacity]\naxial_n = 'x'\n");
        let s = err(&text);
        assert!(
            s.starts_with("t.toml:6: ft_sensor field `capacity.axial_n`: invalid type"),
            "{s}"
        );
        // A sub-table defined after a later table.
        let text =
            "name = 'x'\n[ft_sensor]\nmodel = 's'\n[[joint]]\n[ft_sensor.capacity]\nfoo = 1\n";
        let s = err(text);
        assert!(
            s.starts_with("t.toml:6: ft_sensor field `capacity.foo`: unknown field"),
            "{s}"
        );
        // Back in a [[joint]] after it.
        let text = "name = 'x'\n[ft_sensor]\nmodel = 's'\n[[joint]]\nbar = 2\n";
        let s = err(text);
        assert!(
            s.starts_with("t.toml:5: joint 1 field `bar`: unknown field"),
            "{s}"
        );
    }

    #[test]
    fn inline_array_of_joint_tables_is_located() {
        let text = "name = 'x'\njoint = [{ a = 1 }, { b = 2 }]\n";
        let s = err(text);
        assert!(
            s.starts_with("t.toml:2: joint 2 field `b`: unknown field `b`"),
            "{s}"
        );
    }

    #[test]
    fn syntax_error_has_line_and_column() {
        let e = RobotModel::from_toml_str("name = 'x'\n[[joint]]\nalpha = \n", None).unwrap_err();
        match e {
            ModelError::TomlSyntax { line, column, .. } => assert_eq!((line, column), (3, 9)),
            other => panic!("{other}"),
        }
    }
}
