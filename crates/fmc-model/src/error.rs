//! Errors of the model loaders and of [`RobotModel::validate`](crate::RobotModel::validate).
//!
//! Every error displays as one line that names where the problem is and what it is:
//!
//! ```text
//! fixtures/robots/bad.toml:17: link 2 field `mass`: negative mass -1.5 kg
//! ```
//!
//! that is `file:line: item field `field`: problem`, leaving out the parts that are not
//! known (a model built by hand has no file and no line; URDF errors carry names, not lines).

use std::fmt;
use std::path::{Path, PathBuf};

/// Which part of a robot description an error is about.
///
/// Indices count from 1 in the order of the file, as the default names `joint<i>` and
/// `link<i>` do.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Item {
    /// The description as a whole: the top-level keys of a TOML file, the `<robot>` of a
    /// URDF, the [`RobotModel`](crate::RobotModel) itself.
    Robot,
    /// A joint, by its 1-based position in the chain and/or its name.
    Joint {
        /// Position in the chain (TOML: the `[[joint]]` table), counted from 1.
        index: Option<usize>,
        /// The joint's name, when the description gives one.
        name: Option<String>,
    },
    /// A link, by its 1-based position in the chain and/or its name.
    Link {
        /// Position in the chain (TOML: the `[[link]]` table), counted from 1.
        index: Option<usize>,
        /// The link's name, when the description gives one.
        name: Option<String>,
    },
    /// The tool frame (TOML `[tool]`).
    Tool,
    /// The force/torque sensor mounting (TOML `[ft_sensor]`).
    FtSensor,
}

impl Item {
    /// A joint known by its position (1-based) and possibly a name.
    pub(crate) fn joint(index: usize, name: Option<String>) -> Self {
        Item::Joint {
            index: Some(index),
            name,
        }
    }

    /// A link known by its position (1-based) and possibly a name.
    pub(crate) fn link(index: usize, name: Option<String>) -> Self {
        Item::Link {
            index: Some(index),
            name,
        }
    }

    /// A joint known only by its name (URDF).
    pub(crate) fn named_joint(name: &str) -> Self {
        Item::Joint {
            index: None,
            name: Some(name.to_owned()),
        }
    }

    /// A link known only by its name (URDF).
    pub(crate) fn named_link(name: &str) -> Self {
        Item::Link {
            index: None,
            name: Some(name.to_owned()),
        }
    }
}

impl fmt::Display for Item {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn indexed(
            f: &mut fmt::Formatter<'_>,
            what: &str,
            index: Option<usize>,
            name: Option<&str>,
        ) -> fmt::Result {
            f.write_str(what)?;
            if let Some(i) = index {
                write!(f, " {i}")?;
            }
            if let Some(n) = name {
                write!(f, " {n:?}")?;
            }
            Ok(())
        }
        match self {
            Item::Robot => f.write_str("robot"),
            Item::Joint { index, name } => indexed(f, "joint", *index, name.as_deref()),
            Item::Link { index, name } => indexed(f, "link", *index, name.as_deref()),
            Item::Tool => f.write_str("tool"),
            Item::FtSensor => f.write_str("ft_sensor"),
        }
    }
}

/// What is wrong with a value.
///
/// Values are shown in the units of the file where they came from a file (so a reversed
/// `limits_deg` shows degrees); see each variant for what it holds.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Problem {
    /// A required value is absent.
    Missing,
    /// NaN or ±infinity where a finite number is needed; `value` is the first offending
    /// number.
    NotFinite {
        /// The offending number.
        value: f64,
    },
    /// A mass below zero, kg.
    NegativeMass {
        /// The mass given.
        value: f64,
    },
    /// A quantity that must be strictly positive (speeds, efforts, stiffnesses, rates,
    /// capacities) is zero or negative.
    NotPositive {
        /// The value given.
        value: f64,
    },
    /// A lower limit above the upper limit.
    LimitsReversed {
        /// The lower limit given.
        min: f64,
        /// The upper limit given.
        max: f64,
    },
    /// A movable joint whose range is a single point (URDF `lower = upper`, which is also
    /// what a revolute or prismatic joint without a `<limit>` element reads as).
    EmptyRange {
        /// The value of both limits.
        value: f64,
    },
    /// A joint axis of zero length, which has no direction.
    ZeroAxis,
    /// A joint axis in a model built by hand is not of unit length.
    NotUnit {
        /// Its length.
        norm: f64,
    },
    /// An inertia tensor that is not symmetric (to 1e-9 relative to its largest entry).
    NotSymmetric {
        /// The largest entry of `|I − Iᵀ|`, kg·m².
        asymmetry: f64,
    },
    /// The inertia tensor of a body with positive mass is not positive definite.
    NotPositiveDefinite {
        /// The smallest principal moment, kg·m².
        min_moment: f64,
    },
    /// The inertia tensor of a massless body has a negative principal moment.
    NotPositiveSemiDefinite {
        /// The smallest principal moment, kg·m².
        min_moment: f64,
    },
    /// The principal moments violate the triangle inequality (each must be at most the
    /// sum of the other two), which no physical body does.
    TriangleInequality {
        /// The principal moments, ascending, kg·m².
        moments: [f64; 3],
    },
    /// A matrix that should be a rotation is not orthonormal with determinant +1 (to
    /// 1e-6).
    NotRotation {
        /// The largest entry of `|RᵀR − I|`.
        orthonormality_error: f64,
        /// The determinant.
        determinant: f64,
    },
    /// Two keys that exclude each other are both given (the radian and the degree form of
    /// one quantity, modified-DH keys and a fixed `origin`, ...).
    Conflict {
        /// The other key.
        other: String,
    },
    /// A degree-valued key on a prismatic joint, whose values are lengths.
    DegreesOnPrismatic,
    /// The value only makes sense together with another key that is absent.
    Requires {
        /// The key that is needed too.
        other: String,
    },
    /// A model without joints.
    NoJoints,
    /// More items than fmc accepts (joints on a chain: [`MAX_JOINTS`](crate::MAX_JOINTS);
    /// URDF links and joints: [`MAX_URDF_ELEMENTS`](crate::MAX_URDF_ELEMENTS)).
    TooMany {
        /// What is counted (`joints`, `links`).
        what: String,
        /// How many the description has.
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// A name given to two joints (or two links).
    Duplicate {
        /// The name.
        name: String,
        /// Line of its first use (TOML), when known.
        first_line: Option<usize>,
    },
    /// The numbers of joints and links differ.
    CountMismatch {
        /// How many joints.
        joints: usize,
        /// How many links.
        links: usize,
    },
    /// The value does not have the expected shape: an unknown key, a wrong type, an array
    /// of the wrong length (the message is the TOML parser's).
    Format {
        /// What the parser said.
        message: String,
    },
    /// A numerical routine failed on the value (should not happen for finite input).
    Numerical {
        /// What failed.
        message: String,
    },
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::Missing => f.write_str("required but not given"),
            Problem::NotFinite { value } => write!(f, "not a finite number ({value})"),
            Problem::NegativeMass { value } => write!(f, "negative mass {value} kg"),
            Problem::NotPositive { value } => write!(f, "must be positive, got {value}"),
            Problem::LimitsReversed { min, max } => {
                write!(f, "lower limit {min} is above upper limit {max}")
            }
            Problem::EmptyRange { value } => write!(
                f,
                "empty range: lower = upper = {value} (give <limit lower upper>, or use a \
                 continuous or fixed joint)"
            ),
            Problem::ZeroAxis => f.write_str("zero-length axis"),
            Problem::NotUnit { norm } => write!(f, "axis is not a unit vector (length {norm})"),
            Problem::NotSymmetric { asymmetry } => {
                write!(f, "inertia is not symmetric (|I - I^T| up to {asymmetry})")
            }
            Problem::NotPositiveDefinite { min_moment } => write!(
                f,
                "inertia is not positive definite for a positive mass (smallest principal \
                 moment {min_moment} kg m^2)"
            ),
            Problem::NotPositiveSemiDefinite { min_moment } => write!(
                f,
                "inertia has a negative principal moment {min_moment} kg m^2"
            ),
            Problem::TriangleInequality { moments } => write!(
                f,
                "principal moments [{}, {}, {}] kg m^2 violate the triangle inequality (the \
                 largest must not exceed the sum of the other two)",
                moments[0], moments[1], moments[2]
            ),
            Problem::NotRotation {
                orthonormality_error,
                determinant,
            } => write!(
                f,
                "not a rotation matrix (|R^T R - I| up to {orthonormality_error}, determinant \
                 {determinant}; tolerance 1e-6)"
            ),
            Problem::Conflict { other } => write!(f, "cannot be given together with `{other}`"),
            Problem::DegreesOnPrismatic => f.write_str(
                "degrees given for a prismatic joint, whose values are lengths (use the key \
                 without `_deg`, in metres)",
            ),
            Problem::Requires { other } => write!(f, "needs `{other}` to be given too"),
            Problem::NoJoints => f.write_str("the model has no joints"),
            Problem::TooMany { what, count, limit } => write!(
                f,
                "{count} {what}, more than the limit of {limit} (docs/model-format.md, Limits)"
            ),
            Problem::Duplicate { name, first_line } => {
                write!(f, "name {name:?} is used twice")?;
                if let Some(l) = first_line {
                    write!(f, " (first on line {l})")?;
                }
                f.write_str("; names must be unique")
            }
            Problem::CountMismatch { joints, links } => write!(
                f,
                "{joints} joint{} but {links} link{} (each joint moves exactly one link)",
                plural(*joints),
                plural(*links)
            ),
            Problem::Format { message } => f.write_str(message),
            Problem::Numerical { message } => f.write_str(message),
        }
    }
}

/// `"s"` unless `n` is one.
fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// An error loading or validating a robot model.
///
/// Displays as one line, `file:line: item field `field`: problem`, leaving out the parts
/// that are not known; e.g. `fixtures/robots/bad.toml:17: link 2 field `mass`: negative
/// mass -1.5 kg`. [`ModelError::file`] and [`ModelError::line`] give the location.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A value is present but wrong (or a required one is absent): NaN, a negative mass,
    /// reversed limits, an unknown key, ...
    #[error("{}{item} field `{field}`: {problem}", Location(file.as_deref(), *line))]
    Invalid {
        /// The file the description was read from, if any.
        file: Option<PathBuf>,
        /// The 1-based line of the offending value (TOML only).
        line: Option<usize>,
        /// The joint, link or section the value belongs to.
        item: Item,
        /// The key (TOML), attribute path (URDF) or struct field (hand-built model).
        field: String,
        /// What is wrong.
        problem: Problem,
    },
    /// The text is not TOML.
    #[error("{}TOML syntax error at column {column}: {message}", Location(file.as_deref(), Some(*line)))]
    TomlSyntax {
        /// The file, if any.
        file: Option<PathBuf>,
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// The URDF is not well-formed XML, does not follow the URDF schema, or its joints do
    /// not form a tree.
    #[error("{}URDF{}: {message}", Location(file.as_deref(), None), UrdfNames(joint.as_deref(), link.as_deref()))]
    Urdf {
        /// The file, if any.
        file: Option<PathBuf>,
        /// The joint concerned, if one is.
        joint: Option<String>,
        /// The link concerned, if one is.
        link: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The description uses something the model cannot represent (a floating URDF joint,
    /// a mimic joint, a one-sided limit, ...).
    #[error("{}{item}: unsupported: {feature}", Location(file.as_deref(), *line))]
    Unsupported {
        /// The file, if any.
        file: Option<PathBuf>,
        /// 1-based line, if known.
        line: Option<usize>,
        /// Where the feature is used.
        item: Item,
        /// What is not supported.
        feature: String,
    },
    /// The URDF tree branches and no tip link was given, so the chain is ambiguous.
    #[error(
        "{}the kinematic tree branches and no tip link was given; candidate tips: {}",
        Location(file.as_deref(), None),
        Candidates(candidates)
    )]
    AmbiguousTip {
        /// The file, if any.
        file: Option<PathBuf>,
        /// The leaf links, any of which could be the tip, in file order, each with the
        /// number of movable joints between the root and it (leaves on the fixed base, with
        /// none, are left out).
        candidates: Vec<TipCandidate>,
    },
    /// The chain from the root link to the tip has no movable joint: the tip is the root
    /// or sits on the fixed base (behind fixed joints only), or the URDF has no revolute,
    /// continuous or prismatic joint at all. A model needs at least one joint.
    #[error(
        "{}tip {tip:?}: no movable joint between the root link {root:?} and it (the tip is \
         on the fixed base, so the chain would have no joints); {}",
        Location(file.as_deref(), None),
        Choices(candidates)
    )]
    TipWithoutJoints {
        /// The file, if any.
        file: Option<PathBuf>,
        /// The URDF's root link.
        root: String,
        /// The tip link (given, or the default).
        tip: String,
        /// The links that would make a chain with movable joints (as
        /// [`ModelError::AmbiguousTip`]); empty when the URDF has none.
        candidates: Vec<TipCandidate>,
    },
    /// A load option ([`LoadOptions`](crate::LoadOptions)) does not fit the file: a tip
    /// that is no link, a lock naming no joint, a joint on the chain, a fixed or mimic
    /// joint, a value outside the joint's limits.
    #[error("{}{option}: {message}", Location(file.as_deref(), None))]
    Option {
        /// The file, if any.
        file: Option<PathBuf>,
        /// The option and what it names, e.g. `lock "finger_joint1"` or `tip "tool0"`.
        option: String,
        /// What is wrong, and what would be right.
        message: String,
    },
    /// The file could not be read.
    #[error("{}: cannot read: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        error: std::io::Error,
    },
    /// [`load`](crate::load) was given a file whose extension is neither `.toml` nor
    /// `.urdf`.
    #[error("{}: unknown model format (expected a `.toml` or `.urdf` file)", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
}

impl ModelError {
    /// The file the error is about, if known.
    pub fn file(&self) -> Option<&Path> {
        match self {
            ModelError::Invalid { file, .. }
            | ModelError::TomlSyntax { file, .. }
            | ModelError::Urdf { file, .. }
            | ModelError::Unsupported { file, .. }
            | ModelError::AmbiguousTip { file, .. }
            | ModelError::TipWithoutJoints { file, .. }
            | ModelError::Option { file, .. } => file.as_deref(),
            ModelError::Io { path, .. } | ModelError::UnknownFormat { path } => Some(path),
        }
    }

    /// The 1-based line the error is about, if known.
    pub fn line(&self) -> Option<usize> {
        match self {
            ModelError::Invalid { line, .. } | ModelError::Unsupported { line, .. } => *line,
            ModelError::TomlSyntax { line, .. } => Some(*line),
            _ => None,
        }
    }

    /// The same error, naming `path` as its file when it has none yet.
    pub(crate) fn in_file(mut self, path: Option<&Path>) -> Self {
        let Some(path) = path else { return self };
        match &mut self {
            ModelError::Invalid { file, .. }
            | ModelError::TomlSyntax { file, .. }
            | ModelError::Urdf { file, .. }
            | ModelError::Unsupported { file, .. }
            | ModelError::AmbiguousTip { file, .. }
            | ModelError::TipWithoutJoints { file, .. }
            | ModelError::Option { file, .. } => {
                if file.is_none() {
                    *file = Some(path.to_path_buf());
                }
            }
            ModelError::Io { .. } | ModelError::UnknownFormat { .. } => {}
        }
        self
    }
}

/// `file:line: `, `file: `, `line N: ` or nothing.
struct Location<'a>(Option<&'a Path>, Option<usize>);

impl fmt::Display for Location<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.0, self.1) {
            (Some(file), Some(line)) => write!(f, "{}:{line}: ", file.display()),
            (Some(file), None) => write!(f, "{}: ", file.display()),
            (None, Some(line)) => write!(f, "line {line}: "),
            (None, None) => Ok(()),
        }
    }
}

/// ` joint "j" link "l"` (each part only when known).
struct UrdfNames<'a>(Option<&'a str>, Option<&'a str>);

impl fmt::Display for UrdfNames<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(j) = self.0 {
            write!(f, " joint {j:?}")?;
        }
        if let Some(l) = self.1 {
            write!(f, " link {l:?}")?;
        }
        Ok(())
    }
}

/// A leaf link of a URDF tree that could be chosen as the tip, and how many movable
/// joints lie between the root and it (the degrees of freedom of the chain it would
/// make; at least one: a leaf on the fixed base is no candidate).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TipCandidate {
    /// The link's name.
    pub link: String,
    /// Revolute, continuous and prismatic joints from the root to the link.
    pub movable_joints: usize,
}

impl fmt::Display for TipCandidate {
    /// `"tool0" (6 movable joints)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:?} ({} movable joint{})",
            self.link,
            self.movable_joints,
            plural(self.movable_joints)
        )
    }
}

/// `"a" (6 movable joints), "b" (2 movable joints)`.
struct Candidates<'a>(&'a [TipCandidate]);

impl fmt::Display for Candidates<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, c) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{c}")?;
        }
        Ok(())
    }
}

/// `candidate tips: ...`, or that the file has no movable joint at all.
pub(crate) struct Choices<'a>(pub(crate) &'a [TipCandidate]);

impl fmt::Display for Choices<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            f.write_str(
                "the URDF has no revolute, continuous or prismatic joint, so no tip makes a \
                 chain that moves",
            )
        } else {
            write!(f, "candidate tips: {}", Candidates(self.0))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_is_one_line_with_location() {
        let e = ModelError::Invalid {
            file: Some(PathBuf::from("fixtures/robots/bad.toml")),
            line: Some(17),
            item: Item::link(2, None),
            field: "mass".into(),
            problem: Problem::NegativeMass { value: -1.5 },
        };
        assert_eq!(
            e.to_string(),
            "fixtures/robots/bad.toml:17: link 2 field `mass`: negative mass -1.5 kg"
        );
        assert_eq!(e.line(), Some(17));
        assert_eq!(e.file(), Some(Path::new("fixtures/robots/bad.toml")));
    }

    #[test]
    fn item_names() {
        assert_eq!(Item::joint(3, None).to_string(), "joint 3");
        assert_eq!(Item::named_joint("elbow").to_string(), "joint \"elbow\"");
        assert_eq!(
            Item::joint(3, Some("elbow".into())).to_string(),
            "joint 3 \"elbow\""
        );
        assert_eq!(Item::FtSensor.to_string(), "ft_sensor");
    }

    #[test]
    fn location_variants() {
        let e = ModelError::Invalid {
            file: None,
            line: None,
            item: Item::Robot,
            field: "gravity".into(),
            problem: Problem::NotFinite { value: f64::NAN },
        };
        assert_eq!(
            e.to_string(),
            "robot field `gravity`: not a finite number (NaN)"
        );
        let e = e.in_file(Some(Path::new("a.urdf")));
        assert_eq!(
            e.to_string(),
            "a.urdf: robot field `gravity`: not a finite number (NaN)"
        );
        let e = ModelError::AmbiguousTip {
            file: None,
            candidates: vec![
                TipCandidate {
                    link: "a".into(),
                    movable_joints: 6,
                },
                TipCandidate {
                    link: "b".into(),
                    movable_joints: 1,
                },
            ],
        };
        assert!(
            e.to_string()
                .ends_with("candidate tips: \"a\" (6 movable joints), \"b\" (1 movable joint)"),
            "{e}"
        );
        let e = ModelError::Option {
            file: Some(PathBuf::from("arm.urdf")),
            option: "lock \"j\"".into(),
            message: "no joint of that name".into(),
        };
        assert_eq!(e.to_string(), "arm.urdf: lock \"j\": no joint of that name");
        assert_eq!(e.file(), Some(Path::new("arm.urdf")));
        for e in [
            ModelError::TomlSyntax {
                file: None,
                line: 3,
                column: 5,
                message: "x".into(),
            },
            ModelError::Urdf {
                file: None,
                joint: Some("j".into()),
                link: None,
                message: "m".into(),
            },
        ] {
            assert!(!e.to_string().contains('\n'));
        }
    }
}
