//! Reproductions of the thesis's experiments (Rabindran 2004), each written into its own
//! folder of a report directory, built on the cells of `fmc-cell` (chapter 4) and the
//! multi-input actuator models of `fmc-fma` (chapter 5).
//!
//! * [`experiments`] — the ten chapter-4 experiments on the simulated testbed (sections
//!   4.2..4.5: accommodation, virtual spring and fixture, force regulation on the compliant
//!   scale and the cork pad, compliant control, force tracking), with the thesis's
//!   parameters and their metrics (the response metrics of `fmc_criteria::response`); the
//!   nine contact experiments again with the gains read as mm/N per cycle (`-mm-per-n`),
//!   and two variations (the PID without its integral term, compliant tracking at
//!   K = 0.03): 21 runs.
//! * [`force_control`] — their report: table 6-3 beside the thesis, every metric, CSV,
//!   JSON and figures.
//! * [`fma`] — the force/motion actuator of chapter 5: the runs of section 5.4, the
//!   comparisons of table 6-2, the written report with every reading of the thesis, CSV
//!   and figures.
//! * [`plot`] — every figure of both chapters (SVG).
//! * [`ALL`] — the registry of reproductions that `fmc reproduce` runs.
//!
//! Everything here is deterministic: the simulations run on simulated time from fixed
//! seeds, so a report is the same on every machine.
//!
//! ```no_run
//! use std::path::Path;
//! let exps = fmc_repro::force_control::run(
//!     Path::new(fmc_repro::DEFAULT_ROBOT),
//!     Path::new(fmc_repro::DEFAULT_ENVIRONMENTS),
//! )?;
//! for row in fmc_repro::force_control::TABLE_6_3 {
//!     println!("{}: thesis {}, fmc {:?}", row.quantity, row.thesis, row.value(&exps));
//! }
//! fmc_repro::force_control::write_into(Path::new("target/fmc-report/force-control"), &exps)?;
//! # Ok::<(), fmc_repro::ReproError>(())
//! ```
#![warn(missing_docs)]

use std::path::Path;

mod error;
pub mod experiments;
pub mod fma;
pub mod force_control;
pub mod plot;

pub use error::ReproError;

/// A progress callback: told, in words, what a long reproduction is running now.
pub type Progress<'a> = Option<&'a (dyn Fn(&str) + Sync)>;

/// The report directory `fmc reproduce` writes into by default (relative to the
/// workspace root).
pub const DEFAULT_OUT: &str = "target/fmc-report";
/// The robot of the chapter-4 experiments (relative to the workspace root).
pub const DEFAULT_ROBOT: &str = "fixtures/robots/powercube.toml";
/// The folder of the chapter-4 test surfaces, `compliant-scale.toml` and `cork-pad.toml`
/// (relative to the workspace root).
pub const DEFAULT_ENVIRONMENTS: &str = "fixtures/environments";
/// [`DEFAULT_ROBOT`] inside the fixtures directory.
pub const ROBOT_FIXTURE: &str = "robots/powercube.toml";
/// [`DEFAULT_ENVIRONMENTS`] inside the fixtures directory.
pub const ENVIRONMENTS_FIXTURE: &str = "environments";

/// A registered reproduction: its name (the folder under the report directory and the
/// name of its `fmc reproduce` command), what it reproduces, and the function that writes
/// it into its folder and returns a one-line summary.
#[derive(Debug, Clone, Copy)]
pub struct Entry {
    /// Folder name and command name.
    pub name: &'static str,
    /// What it reproduces.
    pub about: &'static str,
    /// Runs it into the given folder (the entry's own), telling `progress` what it runs.
    pub run: fn(&Path, Progress<'_>) -> Result<String, ReproError>,
}

/// Every reproduction, in the order `fmc reproduce all` runs them. Adding one is a new
/// entry here.
pub const ALL: &[Entry] = &[
    Entry {
        name: "force-control",
        about: "chapter-4 force-control experiments, table 6-3",
        run: |dir, _| {
            force_control_into(
                dir,
                Path::new(DEFAULT_ROBOT),
                Path::new(DEFAULT_ENVIRONMENTS),
            )
        },
    },
    Entry {
        name: "fma",
        about: "force/motion actuator, chapter 5 and table 6-2",
        run: |dir, progress| {
            let options = fma::ReproduceOptions::default();
            Ok(fma::write_into(dir, &options, None, progress)?.summary)
        },
    },
];

impl Entry {
    /// Runs this reproduction into `dir` as [`Entry::run`] does, the chapter-4
    /// experiments on `inputs` instead of the files under the workspace root.
    ///
    /// # Errors
    /// The reproduction's.
    pub fn run_on(
        &self,
        dir: &Path,
        inputs: &force_control::Inputs,
        progress: Progress<'_>,
    ) -> Result<String, ReproError> {
        if self.name == "force-control" {
            force_control_into(dir, &inputs.robot, &inputs.environments)
        } else {
            (self.run)(dir, progress)
        }
    }
}

/// The chapter-4 experiments on `robot` and `environments`, written into `dir`; the
/// one-line summary.
fn force_control_into(dir: &Path, robot: &Path, environments: &Path) -> Result<String, ReproError> {
    let exps = force_control::run(robot, environments)?;
    force_control::write_into(dir, &exps)?;
    Ok(format!(
        "force-control: {} experiments, series in {}",
        exps.len(),
        dir.display()
    ))
}

fn io_error(action: &'static str, path: &Path, e: &std::io::Error) -> ReproError {
    ReproError::Io {
        action,
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn create_dir(dir: &Path) -> Result<(), ReproError> {
    std::fs::create_dir_all(dir).map_err(|e| io_error("creating", dir, &e))
}

/// Every report, table and figure is written through this: a temporary file in the same
/// directory renamed into place ([`fmc_math::files::write_atomic`]), so an interrupted or
/// failed run leaves the previous file or none, never a partial one.
fn write_file(path: &Path, text: &str) -> Result<(), ReproError> {
    fmc_math::files::write_atomic(path, text.as_bytes()).map_err(|e| io_error("writing", path, &e))
}
