//! `fmc run TASK.toml`: run a contact task (fmc-task file) and print its metrics.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use fmc_sim::{ContactMetrics, TaskRun};
use fmc_task::Task;

/// Where the task runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The simulated testbed (fmc-sim devices, simulated time).
    Sim,
    /// The wire-level simulators: PowerCube modules on a virtual CAN bus, the ATI Net F/T
    /// simulator on UDP loopback (see `hil.rs`).
    Hil,
}

/// Arguments of `fmc run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The task file (fixtures/tasks/*.toml).
    pub task: PathBuf,
    /// Backend.
    #[arg(long, value_enum, default_value_t = Backend::Sim)]
    pub backend: Backend,
    /// Write the time series (t, force, reference, z) as CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print the metrics as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The metrics as `(key, value)` with SI units in the key suffix.
pub fn metric_pairs(m: &ContactMetrics) -> Vec<(&'static str, Option<f64>)> {
    vec![
        ("contact_time_s", m.contact_time_s),
        ("final_force_N", Some(m.final_force_n)),
        ("settling_time_s", m.settling_time_s),
        ("overshoot_pct", m.overshoot_pct),
        ("contact_impulse_Ns", Some(m.contact_impulse_ns)),
        ("lag_pct_period", m.lag_pct_period),
        ("rms_error_N", Some(m.rms_error_n)),
        ("peak_force_N", Some(m.peak_force_n)),
    ]
}

/// JSON object of the metrics (plus `stopped`).
pub fn metrics_json(m: &ContactMetrics) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (k, v) in metric_pairs(m) {
        map.insert(
            k.to_string(),
            v.map_or(serde_json::Value::Null, serde_json::Value::from),
        );
    }
    map.insert("stopped".into(), serde_json::Value::from(m.stopped.clone()));
    serde_json::Value::Object(map)
}

fn write_csv(path: &PathBuf, run: &TaskRun) -> Result<()> {
    let mut s = String::from("t_s,force_N,reference_N,z_m\n");
    for (rec, (t, f, r)) in run.record.records.iter().zip(&run.series) {
        s.push_str(&format!("{t:.4},{f:.5},{r:.5},{:.6}\n", rec.position.z));
    }
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Runs the command.
pub fn run(args: RunArgs, out: &mut impl Write) -> Result<()> {
    let task = Task::load(&args.task)?;
    if args.backend == Backend::Hil {
        if args.csv.is_some() {
            bail!("--csv is not supported with --backend hil");
        }
        let m = crate::hil::run_task_hil(&task)
            .with_context(|| format!("running {} (hil)", task.name))?;
        return print_metrics(&task, &m, "hil", args.json, out);
    }
    let run = fmc_sim::run_task(&task).with_context(|| format!("running {}", task.name))?;
    if let Some(p) = &args.csv {
        write_csv(p, &run)?;
    }
    print_metrics(&task, &run.metrics, "sim", args.json, out)
}

fn print_metrics(
    task: &Task,
    m: &ContactMetrics,
    backend: &str,
    json: bool,
    out: &mut impl Write,
) -> Result<()> {
    if json {
        let v = serde_json::json!({ "task": task.name, "backend": backend, "metrics": metrics_json(m) });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "task {} ({} Hz, {} s, {backend})",
        task.name, task.rate_hz, task.duration
    )?;
    for (k, v) in metric_pairs(m) {
        match v {
            Some(v) => writeln!(out, "  {k:<20} {v:.4}")?,
            None => writeln!(out, "  {k:<20} -")?,
        }
    }
    writeln!(out, "  {:<20} {}", "stopped", m.stopped)?;
    Ok(())
}
