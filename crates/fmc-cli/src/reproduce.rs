//! `fmc reproduce ...`: reproductions of the thesis's experiments, each written into its
//! own folder of the report directory.
//!
//! * `fmc reproduce force-control` — the chapter-4 experiments of `fmc_repro::experiments`
//!   (sections 4.2..4.5, table 6-3), the contact experiments under both readings of the
//!   gain unit (mm/lbf and mm/N per cycle);
//! * `fmc reproduce fma` — the force/motion actuator of chapter 5 (`fmc_repro::fma`).
//!
//! Reproductions are registered in `fmc_repro::ALL`; `fmc reproduce all` runs every one of
//! them into `--out`. Adding one is a new entry there and a new [`ReproduceCommand`] variant.
//! This module only parses arguments and prints.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use fmc_repro::fma::{DocsCopy, ReproduceOptions};
use fmc_repro::force_control;

use crate::output::with_schema;
use crate::progress::Ticker;

/// Default report directory.
pub const DEFAULT_OUT: &str = fmc_repro::DEFAULT_OUT;

/// `fmc reproduce [SUBCOMMAND]`: without a subcommand, every registered experiment is
/// written into `--out` (the same as `fmc reproduce all`).
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ReproduceArgs {
    /// Which reproduction; all of them when omitted.
    #[command(subcommand)]
    command: Option<ReproduceCommand>,
    /// Report directory when no subcommand is given.
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
}

/// Subcommands of `fmc reproduce`.
#[derive(Debug, Subcommand)]
pub enum ReproduceCommand {
    /// The chapter-4 force-control experiments on the simulated testbed (table 6-3).
    ForceControl(ForceControlArgs),
    /// The force/motion actuator (chapter 5, table 6-2): report, figures 5-7..5-11 and 5-13.
    Fma(FmaArgs),
    /// Every registered experiment into `--out`.
    All(AllArgs),
}

/// Arguments of `fmc reproduce force-control`.
#[derive(Debug, Args)]
pub struct ForceControlArgs {
    /// The robot model (default: `robots/powercube.toml` of the fixtures directory, found
    /// from any directory: see `fmc --help`). Another arm starts where the PowerCube does:
    /// its tool at the experiments' nominal tool pose, by inverse kinematics.
    #[arg(long)]
    robot: Option<PathBuf>,
    #[command(flatten)]
    load: crate::args::LoadArgs,
    /// The folder with `compliant-scale.toml` and `cork-pad.toml` (default:
    /// `environments` of the fixtures directory).
    #[arg(long)]
    environments: Option<PathBuf>,
    /// Also write the report (`report.md`, with table 6-3 under both readings and the
    /// figures), every experiment's series as CSV and `summary.json` into
    /// `<out>/force-control/`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the experiments and their metrics as JSON (`"schema":
    /// "fmc/reproduce-force-control/v1"`).
    #[arg(long)]
    json: bool,
}

/// Arguments of `fmc reproduce fma`.
#[derive(Debug, Args)]
pub struct FmaArgs {
    /// Report directory (the experiment writes into `<out>/fma/`).
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
    /// Also write the report here (figures beside it in `fma/`), e.g. `docs/fma.md` to
    /// refresh the project's copy. Without it, only `--out` is written.
    #[arg(long, value_name = "FILE")]
    docs: Option<String>,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Arguments of `fmc reproduce all`.
#[derive(Debug, Args)]
pub struct AllArgs {
    /// Report directory.
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
}

/// The robot and test surfaces of the chapter-4 experiments, the defaults from the
/// fixtures directory when not given.
fn force_control_inputs(
    robot: Option<&std::path::Path>,
    environments: Option<&std::path::Path>,
) -> Result<force_control::Inputs> {
    force_control::Inputs::resolve(robot, environments, crate::fixtures::find)
}

/// `context: error` as one error, without the error's sources: a [`ReproError`]'s message
/// already holds its source's (`simulation: ...`), which `{:#}` would print a second time.
///
/// [`ReproError`]: fmc_repro::ReproError
fn one_error(context: &str, e: &dyn std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{context}: {e}")
}

/// Runs `fmc reproduce`.
pub fn run(args: ReproduceArgs, out: &mut dyn Write) -> Result<()> {
    let cmd = args
        .command
        .unwrap_or(ReproduceCommand::All(AllArgs { out: args.out }));
    match cmd {
        ReproduceCommand::ForceControl(a) => force_control(a, out)?,
        ReproduceCommand::Fma(a) => {
            let docs = a.docs.as_deref().filter(|d| *d != "-").map(PathBuf::from);
            let ticker = Ticker::start("reproduce fma");
            let options = ReproduceOptions {
                seed: a.seed,
                ..ReproduceOptions::default()
            };
            let written = fmc_repro::fma::write_into(
                &a.out.join("fma"),
                &options,
                docs.as_deref(),
                Some(&ticker.say()),
            )?;
            ticker.finish(&format!("written to {}", a.out.join("fma").display()));
            if let DocsCopy::MissingFolder { folder, file } = &written.docs {
                crate::note!(
                    "warning: {} does not exist; not writing {}",
                    folder.display(),
                    file.display()
                );
            }
            writeln!(out, "{}", written.summary)?;
        }
        ReproduceCommand::All(a) => {
            // The chapter-4 inputs found from any directory before anything runs.
            let inputs = force_control_inputs(None, None)?;
            let ticker = Ticker::start("reproduce");
            for e in fmc_repro::ALL {
                ticker.stage(e.name);
                let say = |s: &str| ticker.stage(&format!("{}: {s}", e.name));
                let summary = e
                    .run_on(&a.out.join(e.name), &inputs, Some(&say))
                    .map_err(|err| one_error(&format!("experiment `{}`", e.name), &err))?;
                writeln!(out, "{summary}")?;
            }
            ticker.finish(&format!(
                "{} experiments written to {}",
                fmc_repro::ALL.len(),
                a.out.display()
            ));
            writeln!(out, "report written to {}", a.out.display())?;
        }
    }
    Ok(())
}

fn force_control(a: ForceControlArgs, out: &mut dyn Write) -> Result<()> {
    let inputs = force_control_inputs(a.robot.as_deref(), a.environments.as_deref())?;
    let robot = &inputs.robot;
    // A `--tip`/`--lock` that does not fit the robot file is a usage error (exit 2),
    // found before any experiment runs.
    let options = a.load.options()?;
    crate::args::load_robot(robot, &options)?;
    let ticker = Ticker::start("reproduce force-control");
    ticker.stage("the chapter-4 experiments");
    let exps = force_control::run_with(robot, &options, &inputs.environments).map_err(|e| {
        one_error(
            &format!("running the chapter-4 experiments on {}", robot.display()),
            &e,
        )
    })?;
    if let Some(o) = &a.out {
        ticker.stage("writing the report");
        force_control::write_into(&o.join("force-control"), &exps)
            .map_err(|e| one_error("writing the report", &e))?;
    }
    ticker.finish(&format!("{} experiments", exps.len()));
    if a.json {
        let v = with_schema(
            "reproduce-force-control",
            force_control::summary_json(&exps),
        );
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    write!(out, "{}", force_control::Listing(&exps))?;
    Ok(())
}
