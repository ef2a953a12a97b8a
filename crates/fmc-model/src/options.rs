//! How a robot file is read: the tip and the locked joints ([`LoadOptions`]), the one
//! loading function every command, task and cell uses ([`load_with`]), and what the
//! loader made of the file ([`LoadReport`]).
//!
//! A URDF describes a tree; fmc's [`RobotModel`] is the serial chain from the tree's root
//! link to one *tip* link. Movable joints off that chain — side branches such as fingers,
//! and joints beyond the tip such as a gripper — are *locked*: held at 0 or at the value
//! given in [`LoadOptions::lock`], with their links' mass, centre of mass and inertia
//! merged into the chain link that carries them, at that configuration. The rules, and
//! what is refused, are in the [`urdf`](crate::urdf) module (`docs/model-format.md`,
//! "Your robot's URDF"). A TOML robot file is one serial chain already: its tip can only
//! be its end (the last link, or `tool` when it has a `[tool]`), and it has no joints to
//! lock.
//!
//! ```no_run
//! use fmc_model::LoadOptions;
//!
//! // The Franka Panda to its TCP, fingers held 2 cm open (panda_finger_joint2 mimics
//! // panda_finger_joint1 and follows it).
//! let options = LoadOptions::default()
//!     .with_tip("panda_hand_tcp")
//!     .with_lock("panda_finger_joint1", 0.02);
//! let loaded = fmc_model::load_with_report("panda.urdf".as_ref(), &options)?;
//! assert_eq!(loaded.model.dof(), 7);
//! for j in &loaded.report.locked {
//!     println!("{} locked at {}", j.name, j.value);
//! }
//! # Ok::<(), fmc_model::ModelError>(())
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{ModelError, TipCandidate};
use crate::model::{JointKind, RobotModel};

/// How to read a robot file: which link is the tip, and at which values the movable
/// joints off the root-to-tip chain are locked.
///
/// The default (no tip, no locks) is what [`load`](crate::load) uses: the one candidate
/// tip — the leaf with movable joints between the root and it — as the tip (an error
/// naming the candidates when the tree branches into several), every joint off the chain
/// locked at 0.
///
/// It is a plain serde struct, so a file format can take it as it is, e.g. as a table
/// `robot_options = { tip = "tool0", lock = { finger_joint = 0.01 } }` (unknown keys are
/// refused), or read the two keys itself and build it with [`LoadOptions::with_tip`] and
/// [`LoadOptions::with_lock`] (or as a struct, `LoadOptions { tip, lock:
/// pairs.into_iter().collect() }` from `(name, value)` pairs). The cell files
/// (`docs/cell-format.md`) do the latter, with `tip` and `lock` keys beside `robot`.
///
/// ```
/// let options: fmc_model::LoadOptions =
///     toml::from_str("tip = \"tool0\"\nlock = { finger_joint = 0.01 }").unwrap();
/// assert_eq!(options.tip.as_deref(), Some("tool0"));
/// assert_eq!(options.lock["finger_joint"], 0.01);
/// assert_eq!(options, fmc_model::LoadOptions::default().with_tip("tool0").with_lock("finger_joint", 0.01));
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoadOptions {
    /// The link whose frame is the end-effector (URDF: the end of the chain; TOML: the
    /// last link's name, or `tool` when the file has a `[tool]`). `None`: the one leaf
    /// with movable joints between the root and it.
    pub tip: Option<String>,
    /// Joint values, by URDF joint name, at which movable joints off the chain are held:
    /// rad for revolute and continuous joints, m for prismatic ones. Joints off the chain
    /// that are not named here are held at 0; mimic joints follow their leader. Naming a
    /// joint that does not exist, is on the chain, is fixed or is a mimic joint, or a
    /// value outside the joint's limits, is an error ([`ModelError::Option`]).
    pub lock: BTreeMap<String, f64>,
}

impl LoadOptions {
    /// These options with `tip` as the tip link.
    #[must_use]
    pub fn with_tip(mut self, tip: impl Into<String>) -> Self {
        self.tip = Some(tip.into());
        self
    }

    /// These options with joint `joint` locked at `value` (rad or m).
    #[must_use]
    pub fn with_lock(mut self, joint: impl Into<String>, value: f64) -> Self {
        self.lock.insert(joint.into(), value);
        self
    }

    /// Whether these are the default options (no tip, no locks).
    pub fn is_default(&self) -> bool {
        self.tip.is_none() && self.lock.is_empty()
    }
}

/// A model and how the loader made it from the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    /// The model (validated).
    pub model: RobotModel,
    /// What was chosen, merged and locked.
    pub report: LoadReport,
}

/// What the loader made of a file: the chain's ends, the other candidate tips, the links
/// merged into the model's links and the joints locked.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadReport {
    /// The URDF's root link (the fixed base); `None` for a TOML file.
    pub root: Option<String>,
    /// The tip: the URDF link whose frame is the end-effector; for a TOML file the last
    /// link's name, or `tool` when it has a tool frame.
    pub tip: String,
    /// Every link that could be the tip: the tree's leaves with at least one movable joint
    /// between the root and them, in file order (for a TOML file, its end); more than one
    /// when the tree branches.
    pub candidate_tips: Vec<TipCandidate>,
    /// The URDF links that are not model links, in the order the loader met them: the
    /// fixed base, links on fixed joints of the chain, and the side branches and links
    /// beyond the tip.
    pub merged: Vec<MergedLink>,
    /// The movable joints off the chain and the values they are held at.
    pub locked: Vec<LockedJoint>,
}

impl LoadReport {
    /// Whether the file's tree branches into several candidate tips.
    pub fn branches(&self) -> bool {
        self.candidate_tips.len() > 1
    }
}

/// A URDF link that became part of another body.
#[derive(Debug, Clone, PartialEq)]
pub struct MergedLink {
    /// The URDF link.
    pub link: String,
    /// The model link whose body it joined (mass, centre of mass and inertia, at the locked
    /// configuration), or `None` for the fixed base, whose inertia plays no part.
    pub into: Option<String>,
    /// The link's own mass, kg.
    pub mass: f64,
    /// Where in the tree the link sits.
    pub place: MergePlace,
}

/// Where a merged link sits in the URDF tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MergePlace {
    /// On the root-to-tip path, behind a fixed joint.
    Chain,
    /// In a branch hanging off the chain before the tip (or off the base).
    SideBranch,
    /// In a branch hanging off the tip link.
    BeyondTip,
}

impl MergePlace {
    /// A stable tag for machine-readable output: `fixed-on-chain`, `side-branch`,
    /// `beyond-tip`.
    pub fn tag(self) -> &'static str {
        match self {
            MergePlace::Chain => "fixed-on-chain",
            MergePlace::SideBranch => "side-branch",
            MergePlace::BeyondTip => "beyond-tip",
        }
    }

    /// In words: `fixed joint on the chain`, `side branch`, `beyond the tip`.
    pub fn describe(self) -> &'static str {
        match self {
            MergePlace::Chain => "fixed joint on the chain",
            MergePlace::SideBranch => "side branch",
            MergePlace::BeyondTip => "beyond the tip",
        }
    }
}

/// A movable joint off the chain, held fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct LockedJoint {
    /// The URDF joint.
    pub name: String,
    /// Revolute (also continuous) or prismatic; `None` for a floating, planar or
    /// spherical joint, which is held at its zero configuration (the identity).
    pub kind: Option<JointKind>,
    /// The value it is held at: rad (revolute) or m (prismatic); 0 (and meaningless) for
    /// a floating, planar or spherical joint (`kind` `None`), which takes no value.
    pub value: f64,
    /// Where the value comes from.
    pub source: LockSource,
}

/// Where a locked joint's value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum LockSource {
    /// Not named in [`LoadOptions::lock`]: 0.
    Default,
    /// Named in [`LoadOptions::lock`].
    Given,
    /// A mimic joint: `multiplier · leader + offset`, the leader locked itself.
    Mimic {
        /// The joint it follows.
        leader: String,
        /// URDF `<mimic multiplier>` (default 1).
        multiplier: f64,
        /// URDF `<mimic offset>`, rad or m (default 0).
        offset: f64,
    },
}

impl LockSource {
    /// A stable tag for machine-readable output: `default`, `given`, `mimic`.
    pub fn tag(&self) -> &'static str {
        match self {
            LockSource::Default => "default",
            LockSource::Given => "given",
            LockSource::Mimic { .. } => "mimic",
        }
    }
}

/// Loads a robot model from a file with the given tip and locks, choosing the loader by
/// the file's extension (`.toml` or `.urdf`, as [`load`](crate::load)).
///
/// # Errors
/// Every error of the loaders, and [`ModelError::Option`] for options that do not fit
/// the file.
pub fn load_with(path: &Path, options: &LoadOptions) -> Result<RobotModel, ModelError> {
    load_with_report(path, options).map(|l| l.model)
}

/// As [`load_with`], and also says what was chosen, merged and locked.
///
/// # Errors
/// As [`load_with`].
pub fn load_with_report(path: &Path, options: &LoadOptions) -> Result<Loaded, ModelError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("toml") => {
            let model = crate::load_toml(path)?;
            toml_report(&model, options)
                .map(|report| Loaded { model, report })
                .map_err(|e| e.in_file(Some(path)))
        }
        Some("urdf") => {
            let text = crate::read_model_file(path)?;
            crate::urdf::from_str_with(&text, Some(path), options)
        }
        _ => Err(ModelError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// The report of a TOML model, after checking `options` against it: a TOML file is one
/// serial chain, so its tip can only be its end and it has no joint to lock.
pub(crate) fn toml_report(
    model: &RobotModel,
    options: &LoadOptions,
) -> Result<LoadReport, ModelError> {
    let end = if model.tool.is_some() {
        "tool".to_string()
    } else {
        model
            .links
            .last()
            .map_or_else(|| "link1".to_string(), |l| l.name.clone())
    };
    if let Some(tip) = &options.tip
        && *tip != end
    {
        let what = if model.tool.is_some() {
            "its tool frame: the tip can only be `tool`".to_string()
        } else {
            format!("its last link: the tip can only be {end:?}")
        };
        return Err(option_error(
            format!("tip {tip:?}"),
            format!("a TOML robot is one serial chain whose end-effector is {what}"),
        ));
    }
    if let Some(name) = options.lock.keys().next() {
        let message = if model.joints.iter().any(|j| j.name == *name) {
            "the joint is on the chain: a TOML robot is one serial chain and has no joints \
             off it to lock"
        } else {
            "no joint of that name (a TOML robot is one serial chain and has no joints off \
             it to lock)"
        };
        return Err(option_error(format!("lock {name:?}"), message.into()));
    }
    Ok(LoadReport {
        root: None,
        tip: end.clone(),
        candidate_tips: vec![TipCandidate {
            link: end,
            movable_joints: model.dof(),
        }],
        merged: Vec::new(),
        locked: Vec::new(),
    })
}

/// A [`ModelError::Option`] without a file yet.
pub(crate) fn option_error(option: String, message: String) -> ModelError {
    ModelError::Option {
        file: None,
        option,
        message,
    }
}
