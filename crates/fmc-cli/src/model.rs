//! `fmc model ...`.

use std::io::Write;

use anyhow::Result;
use clap::Subcommand;
use fmc_model::ModelSummary;

use crate::args::RobotArgs;
use crate::output::with_schema;

/// Subcommands of `fmc model`.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Load, validate and describe a model: joints, links, limits, total mass; for a URDF
    /// also the chain's root and tip, the candidate tips when the tree branches, and the
    /// links merged and joints locked.
    Show {
        #[command(flatten)]
        robot: RobotArgs,
        /// Print JSON (`"schema": "fmc/model-show/v1"`; joints and links counted from 1,
        /// every number's unit in its key).
        #[arg(long)]
        json: bool,
    },
}

/// Runs an `fmc model` subcommand.
pub fn run(cmd: ModelCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        ModelCommand::Show { robot, json } => {
            let loaded = robot.load_with_report()?;
            let summary = ModelSummary {
                model: &loaded.model,
                report: &loaded.report,
            };
            if json {
                let v = with_schema("model-show", serde_json::to_value(summary)?);
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
                return Ok(());
            }
            write!(out, "{summary}")?;
            Ok(())
        }
    }
}
