//! Validation of a [`RobotModel`], and the value checks the loaders share.
//!
//! The checks are small functions from a value to `Result<_, Problem>`; the loaders call
//! them on each value where they still know its line (TOML) or name (URDF), and
//! [`RobotModel::validate`] calls them on a finished model.

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Unit, Vector3};

use crate::error::{Item, ModelError, Problem};
use crate::model::{FtSensorMount, Joint, JointGeometry, JointLimits, Link, RobotModel};
use fmc_math::Pose;

/// Relative tolerance of the inertia symmetry and triangle-inequality checks.
pub(crate) const INERTIA_REL_TOL: f64 = 1e-9;
/// Relative tolerance (to the largest principal moment) of the definiteness checks; it
/// only absorbs the rounding of the eigenvalue computation.
const DEFINITE_REL_TOL: f64 = 1e-12;
/// Tolerance of the rotation-matrix check (orthonormality and determinant).
pub(crate) const ROTATION_TOL: f64 = 1e-6;
/// An axis shorter than this has no usable direction.
const MIN_AXIS_NORM: f64 = 1e-12;
/// Tolerance on the length of a unit axis in a finished model.
const UNIT_AXIS_TOL: f64 = 1e-9;

/// `x` if it is finite.
pub(crate) fn finite(x: f64) -> Result<f64, Problem> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Problem::NotFinite { value: x })
    }
}

/// Ok when every number is finite; else the first one that is not.
pub(crate) fn all_finite<'a>(xs: impl IntoIterator<Item = &'a f64>) -> Result<(), Problem> {
    match xs.into_iter().find(|x| !x.is_finite()) {
        Some(&x) => Err(Problem::NotFinite { value: x }),
        None => Ok(()),
    }
}

/// A finite, non-negative mass.
pub(crate) fn mass(m: f64) -> Result<f64, Problem> {
    finite(m)?;
    if m < 0.0 {
        Err(Problem::NegativeMass { value: m })
    } else {
        Ok(m)
    }
}

/// A finite, strictly positive quantity.
pub(crate) fn positive(x: f64) -> Result<f64, Problem> {
    finite(x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(Problem::NotPositive { value: x })
    }
}

/// Finite position limits with `min <= max`.
pub(crate) fn limits(min: f64, max: f64) -> Result<(), Problem> {
    finite(min)?;
    finite(max)?;
    if min > max {
        Err(Problem::LimitsReversed { min, max })
    } else {
        Ok(())
    }
}

/// The unit vector along a raw (not yet normalised) joint axis, which must be finite and
/// of non-zero length.
pub(crate) fn axis(v: &Vector3<f64>) -> Result<Unit<Vector3<f64>>, Problem> {
    all_finite(v.iter())?;
    let norm = v.norm();
    if norm < MIN_AXIS_NORM {
        return Err(Problem::ZeroAxis);
    }
    Ok(Unit::new_unchecked(v / norm))
}

/// A unit axis of a finished model: finite and of length 1.
fn unit_axis(u: &Unit<Vector3<f64>>) -> Result<(), Problem> {
    all_finite(u.iter())?;
    let norm = u.norm();
    if (norm - 1.0).abs() > UNIT_AXIS_TOL {
        return Err(Problem::NotUnit { norm });
    }
    Ok(())
}

/// A finite matrix that is orthonormal with determinant +1 (to [`ROTATION_TOL`]), kept as
/// given (not re-orthonormalised).
pub(crate) fn rotation(m: &Matrix3<f64>) -> Result<Rotation3<f64>, Problem> {
    all_finite(m.iter())?;
    let orthonormality_error = (m.transpose() * m - Matrix3::identity()).amax();
    let determinant = m.determinant();
    if orthonormality_error > ROTATION_TOL || (determinant - 1.0).abs() > ROTATION_TOL {
        return Err(Problem::NotRotation {
            orthonormality_error,
            determinant,
        });
    }
    Ok(Rotation3::from_matrix_unchecked(*m))
}

/// A pose with finite entries and a proper rotation.
fn pose(p: &Pose) -> Result<(), Problem> {
    all_finite(p.translation.iter())?;
    rotation(p.rotation.matrix()).map(|_| ())
}

/// The inertia tensor (about the centre of mass) of a body of mass `mass` (already
/// checked): finite; symmetric to [`INERTIA_REL_TOL`] of its largest entry; positive
/// definite if `mass > 0`, positive semi-definite (all zero is fine) if `mass == 0`; and
/// its principal moments satisfying the triangle inequality `I_k <= I_i + I_j` (to
/// [`INERTIA_REL_TOL`] of their sum).
pub(crate) fn inertia(mass: f64, i: &Matrix3<f64>) -> Result<(), Problem> {
    all_finite(i.iter())?;
    let scale = i.amax();
    if scale == 0.0 {
        return if mass > 0.0 {
            Err(Problem::NotPositiveDefinite { min_moment: 0.0 })
        } else {
            Ok(())
        };
    }
    let asymmetry = (i - i.transpose()).amax();
    if asymmetry > INERTIA_REL_TOL * scale {
        return Err(Problem::NotSymmetric { asymmetry });
    }
    let m = principal_moments(i)?;
    let definite_tol = DEFINITE_REL_TOL * m[2].abs();
    if mass > 0.0 && m[0] <= definite_tol {
        return Err(Problem::NotPositiveDefinite { min_moment: m[0] });
    }
    if m[0] < -definite_tol {
        return Err(Problem::NotPositiveSemiDefinite { min_moment: m[0] });
    }
    let sum = m[0] + m[1] + m[2];
    if m[2] > m[0] + m[1] + INERTIA_REL_TOL * sum {
        return Err(Problem::TriangleInequality { moments: m });
    }
    Ok(())
}

/// The eigenvalues of the symmetric part of `i`, ascending.
pub(crate) fn principal_moments(i: &Matrix3<f64>) -> Result<[f64; 3], Problem> {
    let sym = (i + i.transpose()) * 0.5;
    let eig = SymmetricEigen::try_new(sym, f64::EPSILON, 1000).ok_or(Problem::Numerical {
        message: "inertia eigenvalues did not converge".into(),
    })?;
    let mut m = [eig.eigenvalues.x, eig.eigenvalues.y, eig.eigenvalues.z];
    m.sort_by(f64::total_cmp);
    Ok(m)
}

/// Position limits plus the optional speed and effort limits.
fn joint_limits(l: &JointLimits) -> Result<(), (&'static str, Problem)> {
    limits(l.min, l.max).map_err(|p| ("limits", p))?;
    if let Some(v) = l.max_velocity {
        positive(v).map_err(|p| ("max_velocity", p))?;
    }
    if let Some(e) = l.max_effort {
        positive(e).map_err(|p| ("max_effort", p))?;
    }
    Ok(())
}

/// Every check of one joint, naming the model field at fault.
fn joint(j: &Joint) -> Result<(), (&'static str, Problem)> {
    match &j.geometry {
        JointGeometry::ModifiedDh { alpha, a, d, theta } => {
            finite(*alpha).map_err(|p| ("alpha", p))?;
            finite(*a).map_err(|p| ("a", p))?;
            finite(*d).map_err(|p| ("d", p))?;
            finite(*theta).map_err(|p| ("theta", p))?;
        }
        JointGeometry::Fixed { origin, axis } => {
            pose(origin).map_err(|p| ("origin", p))?;
            unit_axis(axis).map_err(|p| ("axis", p))?;
        }
    }
    finite(j.offset).map_err(|p| ("offset", p))?;
    if let Some(l) = &j.limits {
        joint_limits(l)?;
    }
    Ok(())
}

/// Every check of one link, naming the model field at fault.
fn link(l: &Link) -> Result<(), (&'static str, Problem)> {
    mass(l.mass).map_err(|p| ("mass", p))?;
    all_finite(l.com.iter()).map_err(|p| ("com", p))?;
    inertia(l.mass, &l.inertia).map_err(|p| ("inertia", p))?;
    Ok(())
}

/// Every check of the sensor mounting, naming the model field at fault.
fn ft_sensor(s: &FtSensorMount) -> Result<(), (&'static str, Problem)> {
    pose(&s.tool_from_sensor).map_err(|p| ("tool_from_sensor", p))?;
    if let Some(k) = &s.stiffness {
        for &x in k.iter() {
            positive(x).map_err(|p| ("stiffness", p))?;
        }
    }
    if let Some(c) = &s.capacity {
        for x in [c.axial_force, c.transverse_force, c.torque] {
            positive(x).map_err(|p| ("capacity", p))?;
        }
    }
    if let Some(r) = s.max_rate_hz {
        positive(r).map_err(|p| ("max_rate_hz", p))?;
    }
    if s.serial_baud == Some(0) {
        return Err(("serial_baud", Problem::NotPositive { value: 0.0 }));
    }
    if let Some(r) = s.signal_to_noise {
        positive(r).map_err(|p| ("signal_to_noise", p))?;
    }
    Ok(())
}

/// The name to show for item `index` (1-based) named `name`: none when it is the default
/// `<prefix><index>`, which the index already says.
fn shown_name(prefix: &str, index: usize, name: &str) -> Option<String> {
    (name != format!("{prefix}{index}")).then(|| name.to_owned())
}

impl RobotModel {
    /// Checks that the model is physically and numerically sound.
    ///
    /// * at least one joint, and exactly one link per joint;
    /// * every number finite (gravity, DH parameters, origins, axes, offsets, limits,
    ///   masses, centres of mass, inertias, the tool pose, the sensor's values);
    /// * masses `>= 0`;
    /// * inertia tensors symmetric (to 1e-9 relative), positive definite when the mass is
    ///   positive (positive semi-definite, e.g. all zero, for a massless link), and with
    ///   principal moments satisfying the triangle inequality (to 1e-9 relative);
    /// * limits with `min <= max`, and `max_velocity`, `max_effort` `> 0` when given;
    /// * joint axes of unit length, and the rotations of origins, the tool and the sensor
    ///   orthonormal with determinant +1 (to 1e-6);
    /// * the sensor's stiffness, capacity, rate, baud rate and signal-to-noise ratio
    ///   positive when given.
    ///
    /// The loaders run these checks as they read (so their errors carry the file's line
    /// and key names) and call this at the end; a model built by hand should be checked
    /// with it before use. Errors name the item and the model's field, e.g.
    /// `link 2 field `mass`: negative mass -1.5 kg`.
    ///
    /// ```
    /// use fmc_model::RobotModel;
    /// let text = "name = 'one'\n[[joint]]\n[[link]]\nmass = 1.0\ninertia_diag = [0.1, 0.1, 0.1]\n";
    /// let mut model = RobotModel::from_toml_str(text, None)?;
    /// assert!(model.validate().is_ok());
    /// model.links[0].mass = -1.5;
    /// let err = model.validate().unwrap_err();
    /// assert_eq!(err.to_string(), "link 1 field `mass`: negative mass -1.5 kg");
    /// # Ok::<(), fmc_model::ModelError>(())
    /// ```
    pub fn validate(&self) -> Result<(), ModelError> {
        let invalid = |item: Item, field: &str, problem: Problem| ModelError::Invalid {
            file: None,
            line: None,
            item,
            field: field.to_owned(),
            problem,
        };
        if self.joints.is_empty() {
            return Err(invalid(Item::Robot, "joints", Problem::NoJoints));
        }
        if self.joints.len() > crate::MAX_JOINTS {
            return Err(invalid(
                Item::Robot,
                "joints",
                Problem::TooMany {
                    what: "joints".into(),
                    count: self.joints.len(),
                    limit: crate::MAX_JOINTS,
                },
            ));
        }
        if self.links.len() != self.joints.len() {
            return Err(invalid(
                Item::Robot,
                "links",
                Problem::CountMismatch {
                    joints: self.joints.len(),
                    links: self.links.len(),
                },
            ));
        }
        all_finite(self.gravity.iter()).map_err(|p| invalid(Item::Robot, "gravity", p))?;
        for (i, j) in self.joints.iter().enumerate() {
            joint(j).map_err(|(field, p)| {
                invalid(
                    Item::joint(i + 1, shown_name("joint", i + 1, &j.name)),
                    field,
                    p,
                )
            })?;
        }
        for (i, l) in self.links.iter().enumerate() {
            link(l).map_err(|(field, p)| {
                invalid(
                    Item::link(i + 1, shown_name("link", i + 1, &l.name)),
                    field,
                    p,
                )
            })?;
        }
        if let Some(t) = &self.tool {
            pose(t).map_err(|p| invalid(Item::Tool, "tool", p))?;
        }
        if let Some(s) = &self.ft_sensor {
            ft_sensor(s).map_err(|(field, p)| invalid(Item::FtSensor, field, p))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::JointKind;
    use nalgebra::Vector6;

    fn model() -> RobotModel {
        RobotModel {
            name: "t".into(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            joints: vec![Joint {
                name: "joint1".into(),
                kind: JointKind::Revolute,
                geometry: JointGeometry::ModifiedDh {
                    alpha: 0.0,
                    a: 0.0,
                    d: 0.0,
                    theta: 0.0,
                },
                offset: 0.0,
                limits: Some(JointLimits {
                    min: -1.0,
                    max: 1.0,
                    max_velocity: Some(1.0),
                    max_effort: None,
                }),
                module: None,
            }],
            links: vec![Link {
                name: "link1".into(),
                mass: 1.0,
                com: Vector3::zeros(),
                inertia: Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.25)),
            }],
            tool: Some(Pose::IDENTITY),
            ft_sensor: Some(FtSensorMount {
                model: "s".into(),
                tool_from_sensor: Pose::IDENTITY,
                stiffness: Some(Vector6::repeat(1e6)),
                capacity: None,
                max_rate_hz: Some(100.0),
                serial_baud: Some(9600),
                signal_to_noise: None,
            }),
        }
    }

    #[test]
    fn valid_model_passes() {
        assert!(model().validate().is_ok());
    }

    #[test]
    fn each_check_names_item_and_field() {
        type Breaker = Box<dyn Fn(&mut RobotModel)>;
        let cases: Vec<(Breaker, &str)> = vec![
            (Box::new(|m| m.joints.clear()), "robot field `joints`"),
            (Box::new(|m| m.links.clear()), "robot field `links`"),
            (
                Box::new(|m| m.gravity.x = f64::NAN),
                "robot field `gravity`",
            ),
            (Box::new(|m| m.links[0].mass = -1.0), "link 1 field `mass`"),
            (
                Box::new(|m| m.links[0].com.y = f64::INFINITY),
                "link 1 field `com`",
            ),
            (
                Box::new(|m| m.links[0].inertia[(0, 1)] = 0.01),
                "link 1 field `inertia`",
            ),
            (
                Box::new(|m| {
                    if let Some(l) = &mut m.joints[0].limits {
                        l.min = 2.0;
                    }
                }),
                "joint 1 field `limits`",
            ),
            (
                Box::new(|m| {
                    if let Some(l) = &mut m.joints[0].limits {
                        l.max_velocity = Some(0.0);
                    }
                }),
                "joint 1 field `max_velocity`",
            ),
            (
                Box::new(|m| m.joints[0].offset = f64::NAN),
                "joint 1 field `offset`",
            ),
            (
                Box::new(|m| {
                    m.joints[0].geometry = JointGeometry::Fixed {
                        origin: Pose::IDENTITY,
                        axis: Unit::new_unchecked(Vector3::new(0.0, 0.0, 2.0)),
                    }
                }),
                "joint 1 field `axis`",
            ),
            (
                Box::new(|m| {
                    if let Some(t) = &mut m.tool {
                        t.rotation = Rotation3::from_matrix_unchecked(Matrix3::identity() * 2.0);
                    }
                }),
                "tool field `tool`",
            ),
            (
                Box::new(|m| {
                    if let Some(s) = &mut m.ft_sensor {
                        s.serial_baud = Some(0);
                    }
                }),
                "ft_sensor field `serial_baud`",
            ),
            (
                Box::new(|m| m.joints[0].name = "elbow".into()),
                "", // valid: a renamed joint is fine
            ),
        ];
        for (break_it, expected) in cases {
            let mut m = model();
            break_it(&mut m);
            match m.validate() {
                Ok(()) => assert!(expected.is_empty(), "expected an error naming {expected}"),
                Err(e) => {
                    let s = e.to_string();
                    assert!(
                        s.starts_with(expected),
                        "{s:?} should start with {expected:?}"
                    );
                    assert!(!s.contains('\n'));
                }
            }
        }
    }

    #[test]
    fn named_items_show_their_names() {
        let mut m = model();
        m.joints[0].name = "elbow".into();
        m.joints[0].offset = f64::NAN;
        let s = m.validate().unwrap_err().to_string();
        assert!(s.starts_with("joint 1 \"elbow\" field `offset`"), "{s}");
    }

    #[test]
    fn inertia_checks() {
        let diag = |a, b, c| Matrix3::from_diagonal(&Vector3::new(a, b, c));
        assert!(inertia(1.0, &diag(1.0, 1.0, 1.0)).is_ok());
        // A flat plate is exactly on the triangle inequality.
        assert!(inertia(1.0, &diag(1.0, 1.0, 2.0)).is_ok());
        assert!(matches!(
            inertia(1.0, &diag(1.0, 1.0, 3.0)),
            Err(Problem::TriangleInequality { .. })
        ));
        assert!(matches!(
            inertia(1.0, &diag(0.0, 1.0, 1.0)),
            Err(Problem::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            inertia(1.0, &Matrix3::zeros()),
            Err(Problem::NotPositiveDefinite { .. })
        ));
        assert!(inertia(0.0, &Matrix3::zeros()).is_ok());
        assert!(inertia(0.0, &diag(0.0, 1.0, 1.0)).is_ok());
        assert!(matches!(
            inertia(0.0, &diag(-1.0, 1.0, 1.0)),
            Err(Problem::NotPositiveSemiDefinite { .. })
        ));
        // A rotated valid tensor stays valid.
        let r = Rotation3::from_euler_angles(0.3, -0.7, 1.1);
        let i = r.matrix() * diag(0.02, 0.03, 0.04) * r.matrix().transpose();
        assert!(inertia(2.0, &i).is_ok());
        let mut asym = diag(1.0, 1.0, 1.0);
        asym[(0, 2)] = 0.1;
        assert!(matches!(
            inertia(1.0, &asym),
            Err(Problem::NotSymmetric { .. })
        ));
        let mut nan = diag(1.0, 1.0, 1.0);
        nan[(1, 1)] = f64::NAN;
        assert!(matches!(inertia(1.0, &nan), Err(Problem::NotFinite { .. })));
    }

    #[test]
    fn axis_and_rotation_checks() {
        assert_eq!(axis(&Vector3::zeros()), Err(Problem::ZeroAxis));
        let u = axis(&Vector3::new(0.0, 3.0, 4.0)).unwrap();
        assert!((u.into_inner() - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
        assert!(matches!(
            axis(&Vector3::new(f64::NAN, 0.0, 1.0)),
            Err(Problem::NotFinite { .. })
        ));
        assert!(rotation(&Matrix3::identity()).is_ok());
        // A reflection is orthonormal but has determinant -1.
        assert!(matches!(
            rotation(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0))),
            Err(Problem::NotRotation { .. })
        ));
    }

    #[test]
    fn scalar_checks() {
        assert_eq!(mass(0.0), Ok(0.0));
        assert_eq!(mass(-1.5), Err(Problem::NegativeMass { value: -1.5 }));
        assert!(matches!(mass(f64::NAN), Err(Problem::NotFinite { .. })));
        assert_eq!(positive(0.0), Err(Problem::NotPositive { value: 0.0 }));
        assert_eq!(limits(1.0, 1.0), Ok(()));
        assert_eq!(
            limits(2.0, 1.0),
            Err(Problem::LimitsReversed { min: 2.0, max: 1.0 })
        );
    }
}
