//! Robot descriptions for fmc: the [`RobotModel`] of a serial robot (modified-DH joints as
//! in the thesis's appendix A, or general fixed-transform joints as in URDF), joint limits,
//! link inertial parameters, the tool frame and the wrist force/torque sensor mounting;
//! loaders from the TOML fixture format ([`toml_format`]) and from URDF ([`urdf`]: the chain
//! from the root to a chosen tip, joints off it locked and merged), both behind one
//! function with the tip and the locks as [`LoadOptions`] ([`load_with`]); and
//! validation ([`RobotModel::validate`]) with errors that name the file, the line, the
//! item and the field ([`ModelError`]).
//!
//! Everything is SI inside (m, rad, kg, kg·m², N, N·m). Degrees and the thesis's pound and
//! inch units are accepted only by the TOML loader, at the file edge, and converted with
//! [`fmc_math::units`].
//!
//! ```
//! use fmc_model::{JointGeometry, RobotModel};
//!
//! let text = r#"
//! name = "planar-2r"
//!
//! [[joint]]
//! name = "shoulder"
//! limits_deg = [-170.0, 170.0]
//!
//! [[joint]]
//! name = "elbow"
//! a = 0.4
//! limits_deg = [-150.0, 150.0]
//!
//! [[link]]
//! mass = 2.0
//! com = [0.2, 0.0, 0.0]
//! inertia_diag = [0.002, 0.03, 0.03]
//!
//! [[link]]
//! mass = 1.0
//! com = [0.15, 0.0, 0.0]
//! inertia_diag = [0.001, 0.01, 0.01]
//! "#;
//!
//! let model = RobotModel::from_toml_str(text, None)?;
//! assert_eq!(model.dof(), 2);
//! assert_eq!(model.total_mass(), 3.0);
//! assert!(matches!(model.joints[1].geometry, JointGeometry::ModifiedDh { a, .. } if a == 0.4));
//! let limits = model.joints[0].limits.expect("limits were given");
//! assert!((limits.max - 170f64.to_radians()).abs() < 1e-15);
//!
//! // A bad value is reported with its line, item and key.
//! let bad = text.replace("mass = 1.0", "mass = -1.0");
//! let err = RobotModel::from_toml_str(&bad, Some("arm.toml".as_ref())).unwrap_err();
//! assert_eq!(err.to_string(), "arm.toml:19: link 2 field `mass`: negative mass -1 kg");
//! # Ok::<(), fmc_model::ModelError>(())
//! ```
#![warn(missing_docs)]
#![allow(
    clippy::result_large_err,
    reason = "ModelError carries file, line, item, field and problem by value; loading and \
              validating models is off the control loop, where its size costs nothing"
)]

mod error;
mod model;
pub mod options;
mod summary;
pub mod toml_format;
pub mod urdf;
mod validate;

use std::path::Path;

pub use error::{Item, ModelError, Problem, TipCandidate};
pub use model::{
    FtCapacity, FtSensorMount, Joint, JointGeometry, JointKind, JointLimits, Link, RobotModel,
};
pub use options::{
    LoadOptions, LoadReport, Loaded, LockSource, LockedJoint, MergePlace, MergedLink, load_with,
    load_with_report,
};
pub use summary::ModelSummary;
pub use toml_format::load_toml;
pub use urdf::load_urdf;

/// The most joints a model may have: 64. Every real serial arm has at most a dozen (the
/// thesis's PowerCube 6, redundant arms 7, the longest published descriptions in
/// `cargo xtask models` — humanoids read as one chain from the root to a hand or a foot —
/// stay below 20), and snake or continuum robots modelled joint by joint reach a few
/// dozen; 64 covers all of them with room to spare. The bound keeps every algorithm a
/// command can reach small: the dynamics workspace grows as N² (about 0.5 MB at 64
/// joints), and the opt-in N³ influence-coefficient arrays stay below 13 MB. A longer
/// description is refused at load with an error naming the file and this limit.
pub const MAX_JOINTS: usize = 64;

/// The largest robot file the loaders read: 16 MiB ([`fmc_math::files::MAX_INPUT_BYTES`]);
/// the largest published URDF in `cargo xtask models` is well under 1 MiB.
pub const MAX_FILE_BYTES: u64 = fmc_math::files::MAX_INPUT_BYTES;

/// The deepest XML element nesting a URDF may have: 64. A URDF nests at most five or six
/// levels (`robot` / `link` / `visual` / `geometry` / `mesh`, vendor extensions a few
/// more); the limit keeps the recursive XML parser far from the end of the stack.
pub const MAX_URDF_DEPTH: usize = 64;

/// The most `<link>` and the most `<joint>` elements a URDF may have: 1024 each. The
/// largest published descriptions (humanoids with hands and sensors) have a few hundred;
/// the limit bounds the work of building the kinematic tree and following mimic joints.
pub const MAX_URDF_ELEMENTS: usize = 1024;

/// Reads a robot file through the one bounded reader: at most [`MAX_FILE_BYTES`], UTF-8.
pub(crate) fn read_model_file(path: &Path) -> Result<String, ModelError> {
    fmc_math::files::read_to_string_bounded(path, MAX_FILE_BYTES).map_err(|error| ModelError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// Loads a robot model from a file, choosing the loader by the file's extension:
/// `.toml` ([`load_toml`]) or `.urdf` ([`load_urdf`], with the default tip: the one
/// leaf with movable joints between the root and it, and every movable joint off the
/// chain locked at 0). Any other extension
/// is [`ModelError::UnknownFormat`]. To choose the tip or the locked values, use
/// [`load_with`].
///
/// ```no_run
/// let model = fmc_model::load("fixtures/robots/powercube.toml".as_ref())?;
/// println!("{}: {} joints", model.name, model.dof());
/// # Ok::<(), fmc_model::ModelError>(())
/// ```
pub fn load(path: &Path) -> Result<RobotModel, ModelError> {
    load_with(path, &LoadOptions::default())
}
