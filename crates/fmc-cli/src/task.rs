//! `fmc task check FILE [--cell FILE|sim|hil] [--robot FILE]`: validate a task file as a
//! run would — the file (errors name file, line and key), then the robot loaded with the
//! task's `tip` and `[lock]`, its chain, the start pose solved on the cell, the plant a
//! torque-level task needs, the controller built, every force reference within the force
//! limit that applies — and print the task as fmc reads it, in SI, gains both
//! rate-independent and per control cycle, with the limits the run is supervised with.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use clap::{Args, Subcommand};
use fmc_cell::{CellChoice, CellError, Refused, Session, SessionOptions, TaskKey};
use fmc_task::KeyPlaces;

/// Task files.
#[derive(Debug, Subcommand)]
pub enum TaskCommand {
    /// Check a task file against a cell and print it in SI (docs/task-format.md).
    Check(CheckArgs),
}

/// Arguments of `fmc task check`.
#[derive(Debug, Args)]
#[command(
    after_help = "Exit status: 0 the task fits the cell (warnings, if any, on standard error); 1 it does not: the file, the robot, the start pose, the plant or a force reference, named as file:line: key; 2 bad arguments."
)]
pub struct CheckArgs {
    /// The task file.
    pub file: PathBuf,
    /// The cell to check against: a cell file (docs/cell-format.md) or a built-in preset
    /// (`sim`, `hil`), as `fmc run` takes it. A hardware cell is checked on a simulated
    /// twin (its robot, start pose and safety limits; no device is opened).
    #[arg(long, value_name = "FILE|sim|hil", default_value = "sim")]
    pub cell: String,
    /// Check the task on this robot instead of the task's, as `fmc run --robot` runs it
    /// (a cell file's robot still comes first).
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// `--tip LINK`, `--lock NAME=VALUE`: how to read the robot file, as `fmc run` takes
    /// them (for `--robot`, or replacing the task's own `tip` and `lock`).
    #[command(flatten)]
    pub load: crate::args::LoadArgs,
}

/// Runs the command.
pub fn run(cmd: TaskCommand, out: &mut impl Write) -> Result<()> {
    match cmd {
        TaskCommand::Check(a) => check(&a, out),
    }
}

fn check(a: &CheckArgs, out: &mut impl Write) -> Result<()> {
    let cell = CellChoice::parse(&a.cell);
    let mut s = open(&a.file, &cell, a.robot.as_ref(), &a.load, true)?;
    let checked = s.check().map_err(|e| refused(e, &s.task.places, &cell))?;
    for w in &checked.warnings {
        let at = place(&w.key(), &s.task.places, &cell);
        crate::note!("warning: {at}: {w}");
    }
    write!(out, "{}{checked}", s.task.describe())?;
    let n = s.warnings.len();
    if n > 0 {
        let plural = if n == 1 { "" } else { "s" };
        writeln!(out, "  {n} warning{plural} (on standard error)")?;
    }
    Ok(())
}

/// Opens the task file on the cell as `fmc run` and `fmc task check` do
/// ([`fmc_cell::Session`]; a hardware cell on its simulated twin when `twin`): the file's
/// warnings on standard error, `--robot`, `--tip` and `--lock` read against the robot file
/// first (a tip or a lock that does not fit it is a usage error, exit status 2, and a
/// branching file without a tip says to give one), a refusal named as [`refused`] says.
pub(crate) fn open(
    file: &Path,
    cell: &CellChoice,
    robot: Option<&PathBuf>,
    load: &crate::args::LoadArgs,
    twin: bool,
) -> Result<Session> {
    let mut options = SessionOptions::new(cell.clone());
    options.robot = robot.cloned();
    options.twin = twin;
    let (mut task, warnings) = options.load_task(file)?;
    for w in &warnings {
        crate::note!("warning: {w}");
    }
    if robot.is_some() || !load.is_empty() {
        let o = load.options()?;
        crate::args::load_robot(&task.robot, &o)?;
        options.load = Some(o);
        options.apply(&mut task);
    }
    let places = task.places.clone();
    Session::open(task, warnings, &options).map_err(|e| refused(e, &places, cell))
}

/// A cell error as one line; a refusal named where it is: `file:line: key` of the task
/// file (else the file), `CELL: key` of the cell (the preset or the file as given), or
/// `--robot`; a cell that cannot be built around its robot as the cell's.
pub(crate) fn refused(e: CellError, places: &KeyPlaces, cell: &CellChoice) -> anyhow::Error {
    match e {
        CellError::Refused(r) => match (&r.key, &r.error) {
            (TaskKey::Cell { key: None }, Refused::Build { cell, source }) => {
                anyhow!("building cell `{cell}`: {source}")
            }
            (key, error) => anyhow!("{}: {error}", place(key, places, cell)),
        },
        other => other.into(),
    }
}

fn place(key: &TaskKey, places: &KeyPlaces, cell: &CellChoice) -> String {
    key.in_task(places).unwrap_or_else(|| match key {
        TaskKey::Cell { key: Some(k) } => format!("{cell}: {k}"),
        TaskKey::RobotOverride => "--robot".into(),
        _ => cell.to_string(),
    })
}
