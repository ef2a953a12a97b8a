//! `fmc log info FILE` and `fmc log export FILE --topic T --csv`: recordings of runs
//! (`fmc run TASK --record FILE.mcap`; `docs/recording.md`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use fmc_record::Recording;

use crate::output::num;

/// Recordings (MCAP).
#[derive(Debug, Subcommand)]
pub enum LogCommand {
    /// Topics, message counts, duration and the run's metadata of a recording.
    Info(InfoArgs),
    /// One topic of a recording as CSV (unit-suffixed headers).
    Export(ExportArgs),
}

/// Arguments of `fmc log info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// Print JSON (`"schema": "fmc/log-info/v1"`).
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `fmc log export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// The topic (`fmc log info` lists them), e.g. `/fmc/wrench`.
    #[arg(long)]
    pub topic: String,
    /// Write CSV (the only export format).
    #[arg(long)]
    pub csv: bool,
    /// Write into this file (whole or not at all) instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The recording's CSV in the CSV convention of every command (`docs/cli.md`): an array
/// column `name_unit_K` becomes `nameK_unit` (`commanded_rad_2` → `commanded2_rad`, joints
/// counted from 1), nested keys `a.b` become `a_b`, and fractional numbers are [`num`]
/// (integers, such as counts, are left as recorded).
fn conventional_csv(csv: &str) -> String {
    let mut lines = csv.lines();
    let Some(header) = lines.next() else {
        return String::new();
    };
    let mut s: String = header
        .split(',')
        .map(conventional_name)
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for line in lines {
        let cells: Vec<String> = line
            .split(',')
            .map(|c| {
                // Integers (counts, indices) stay as they are; fractions are rounded.
                let fraction = c.contains(['.', 'e', 'E']);
                match c.parse::<f64>() {
                    Ok(x) if fraction && x.is_finite() => num(x),
                    _ => c.to_string(),
                }
            })
            .collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// One header of [`conventional_csv`].
fn conventional_name(h: &str) -> String {
    let h = h.replace('.', "_");
    if let Some((stem, k)) = h.rsplit_once('_')
        && !k.is_empty()
        && k.bytes().all(|b| b.is_ascii_digit())
        && let Some((name, unit)) = stem.rsplit_once('_')
        && !name.is_empty()
    {
        return format!("{name}{k}_{unit}");
    }
    h
}

/// Runs the command.
pub fn run(cmd: LogCommand, out: &mut impl Write) -> Result<()> {
    match cmd {
        LogCommand::Info(a) => {
            let r = Recording::open(&a.file)?;
            if a.json {
                writeln!(
                    out,
                    "{}",
                    serde_json::to_string_pretty(&r.info().to_json())?
                )?;
            } else {
                write!(out, "{}", r.info())?;
            }
            Ok(())
        }
        LogCommand::Export(a) => {
            if !a.csv {
                crate::usage!("say the format: --csv (the only one)");
            }
            let r = Recording::open(&a.file)?;
            let csv = conventional_csv(&r.csv(&a.topic)?);
            match &a.out {
                Some(p) => fmc_math::files::write_atomic(p, csv.as_bytes())
                    .with_context(|| format!("writing {}", p.display()))?,
                None => out.write_all(csv.as_bytes())?,
            }
            Ok(())
        }
    }
}
