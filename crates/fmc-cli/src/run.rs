//! `fmc run TASK.toml [--cell CELL.toml | --backend sim|hil]`: run a contact task (fmc-task
//! file) on a cell and print its metrics.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use fmc_cell::{Cell, CellRun, CellSpec, SimWorld};
#[cfg(feature = "sim")]
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

/// The built-in cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The simulated testbed (fmc-sim plant and sensor, simulated time): the `sim` preset.
    Sim,
    /// The wire-level simulators on simulated time: PowerCube modules on a virtual CAN bus
    /// and the Net F/T simulator, through the real drivers: the `hil` preset.
    Hil,
}

impl Backend {
    fn preset(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
            Backend::Hil => "hil",
        }
    }
}

/// The exit status of `fmc run` after a safety stop (the run itself worked).
pub const SAFETY_STOP_EXIT: i32 = 3;

/// The exit status of `fmc run` when a task written for contact (one with a force phase)
/// never made it: the run worked and its output is printed, but none of its force
/// measures describes a contact.
pub const NO_CONTACT_EXIT: i32 = 4;

/// Arguments of `fmc run`.
#[derive(Debug, Args)]
#[command(
    after_help = "Exit status: 0 the task completed; 3 a safety stop (the stop, its axis, value, limit and cycle are printed); 4 a task with a force phase that never made contact (\"contact_made\": false, a warning on standard error); 1 an error (a file, a device, a cell that cannot be built); 2 bad arguments."
)]
pub struct RunArgs {
    /// The task file (fixtures/tasks/*.toml).
    pub task: PathBuf,
    /// The cell to run on (docs/cell-format.md; fixtures/cells/*.toml).
    #[arg(long, conflicts_with = "backend")]
    pub cell: Option<PathBuf>,
    /// A built-in cell (shorthand for the presets), when no --cell is given.
    #[arg(long, value_enum, default_value_t = Backend::Sim)]
    pub backend: Backend,
    /// Run the task on this robot instead of the task's (a cell file's robot still comes
    /// first); a task that starts from a tool pose reaches it on any arm.
    #[arg(long)]
    pub robot: Option<PathBuf>,
    /// `--tip LINK` and `--lock NAME=VALUE` for the robot: with --robot they read that
    /// file (the task's `tip` and `lock` name the task's own robot and are dropped);
    /// without it they replace the task's for its own robot (when neither is given, the
    /// task's apply).
    #[command(flatten)]
    pub load: crate::args::LoadArgs,
    /// Write the time series as CSV here (`t_s,force_N,reference_N,z_m,x_m,y_m,
    /// phase_index`: the true normal force, its reference, the tool position, the phase
    /// counted from 0 as the JSON's `phases`; numbers as docs/cli.md says).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print the metrics as JSON (`"schema": "fmc/run/v1"`).
    #[arg(long)]
    pub json: bool,
    /// Record every control cycle to this MCAP file (docs/recording.md; `fmc log info`).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// The recorder's queue in cycles: a full queue drops samples and counts them.
    #[arg(long, value_name = "N", default_value_t = 4096, requires = "record")]
    pub record_queue: usize,
    /// Real-time loop on a hardware cell: SCHED_FIFO priority 80, locked memory,
    /// absolute-deadline sleep with a 100 µs spin. `enforce` refuses to start without
    /// them, `ignore` warns and goes on (simulated cells run on simulated time and
    /// ignore it).
    #[arg(long, value_name = "POLICY")]
    pub rt: Option<RtArg>,
    /// With --rt: pin the loop to this CPU.
    #[arg(long, value_name = "CPU", requires = "rt")]
    pub rt_cpu: Option<usize>,
    /// Serve the run live on HOST:PORT over the Foxglove WebSocket protocol (subprotocol
    /// foxglove.websocket.v1; in Foxglove: Open connection, Foxglove WebSocket,
    /// ws://HOST:PORT): the recording's channels as they happen. A simulated cell then
    /// runs at wall-clock speed. At most 8 clients; a slow client's messages are dropped
    /// (docs/recording.md, "Live view").
    #[arg(long, value_name = "HOST:PORT", value_parser = crate::args::live_addr)]
    pub live: Option<std::net::SocketAddr>,
    /// With --live: wait up to this long for a client to subscribe before the run starts.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0, requires = "live", value_parser = crate::args::seconds)]
    pub live_wait: f64,
}

/// `--rt` policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RtArg {
    /// Refuse to start without every setting.
    Enforce,
    /// Warn and go on without what cannot be applied.
    Ignore,
}

/// JSON object of the metrics (plus `stopped`).
pub fn metrics_json(m: &fmc_cell::ContactMetrics) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (k, v) in m.pairs() {
        map.insert(
            k.to_string(),
            v.map_or(serde_json::Value::Null, serde_json::Value::from),
        );
    }
    map.insert("stopped".into(), serde_json::Value::from(m.stopped.clone()));
    serde_json::Value::Object(map)
}

/// JSON object of a run's metrics: [`metrics_json`] with the motion metrics, the force
/// phases the force metrics are taken over (`rms_error_N` is `null` for a task without
/// one: it has no reference to err from) and whether a contact task made contact.
fn run_metrics_json(run: &CellRun) -> serde_json::Value {
    let mut v = metrics_json(&run.metrics);
    if let Some(map) = v.as_object_mut() {
        for (k, x) in run.motion.pairs() {
            map.insert(
                k.to_string(),
                x.map_or(serde_json::Value::Null, serde_json::Value::from),
            );
        }
        if run.force_phases.is_empty() {
            map.insert("rms_error_N".into(), serde_json::Value::Null);
        }
        map.insert(
            "force_phases".into(),
            serde_json::Value::from(run.force_phases.clone()),
        );
        map.insert(
            "contact_made".into(),
            run.contact_made
                .map_or(serde_json::Value::Null, serde_json::Value::from),
        );
    }
    v
}

/// Writes `text` to `path` whole or not at all (a temporary file renamed into place).
fn write_whole(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("csv.partial");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

fn write_csv(path: &Path, run: &CellRun) -> Result<()> {
    use crate::output::num;
    let mut s = String::from("t_s,force_N,reference_N,z_m,x_m,y_m,phase_index\n");
    for r in &run.records {
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            num(r.t),
            num(r.normal_force),
            num(r.reference),
            num(r.position.z),
            num(r.position.x),
            num(r.position.y),
            r.phase
        ));
    }
    write_whole(path, &s)
}

/// Runs the command.
pub fn run(args: RunArgs, out: &mut impl Write) -> Result<()> {
    let (mut task, warnings) = Task::load_with_warnings(&args.task)?;
    for w in &warnings {
        crate::note!("warning: {w}");
    }
    if let Some(r) = &args.robot {
        // Another robot: the task's tip and locks name the task's own robot.
        task.robot = r.clone();
        task.tip = None;
        task.lock.clear();
    }
    if args.robot.is_some() || !args.load.is_empty() {
        // The flags read the robot file (a tip or a lock that does not fit it is a usage
        // error, exit status 2, and a branching file without a tip says to give one).
        let options = args.load.options()?;
        crate::args::load_robot(&task.robot, &options)?;
        task.tip = options.tip;
        task.lock = options.lock.into_iter().collect();
    }
    let mut spec = match &args.cell {
        Some(p) => CellSpec::load(p)?,
        None => CellSpec::preset(args.backend.preset())?,
    };
    spec.apply_task(&task);
    #[cfg(feature = "sim")]
    let environment = match spec.environment.as_ref().or(task.environment.as_ref()) {
        Some(p) if spec.is_simulated() => Some(EnvironmentFile::load(p)?),
        _ => None,
    };
    let world = SimWorld {
        #[cfg(feature = "sim")]
        environment,
        seed: task.seed,
    };
    let from_file = args.robot.is_none()
        && args.load.is_empty()
        && spec.robot.is_none()
        && (task.tip.is_some() || !task.lock.is_empty());
    let mut cell = match Cell::build(&spec, &task.robot, &world) {
        Ok(c) => c,
        // The task file's own `tip` or `lock` does not fit its robot: name the key (the
        // lock when the tip alone makes the model, else the tip), where the loader found it.
        Err(e @ fmc_cell::CellError::Model(_)) if from_file => {
            let key = match (&task.tip, task.lock.is_empty()) {
                (None, _) => "lock",
                (Some(_), true) => "tip",
                (Some(tip), false) => {
                    let tip_alone = fmc_model::LoadOptions {
                        tip: Some(tip.clone()),
                        lock: Default::default(),
                    };
                    if fmc_model::load_with(&task.robot, &tip_alone).is_ok() {
                        "lock"
                    } else {
                        "tip"
                    }
                }
            };
            let at = task
                .places
                .find("", key)
                .map_or_else(|| task.places.file().to_string(), ToString::to_string);
            anyhow::bail!("{at}: {e}");
        }
        Err(e) => {
            return Err(e).with_context(|| format!("building cell `{}`", spec.name));
        }
    };
    // A reference the limits would stop at is refused before the arm moves.
    crate::task::refuse_references_above_limits(&task, &cell.limits_for(&task))?;
    let options = fmc_cell::RunOptions {
        record: args.record.clone(),
        record_queue: args.record_queue,
        realtime: args.rt.map(|p| fmc_rt::RtConfig {
            priority: Some(80),
            lock_memory: true,
            cpu: args.rt_cpu,
            spin_margin: std::time::Duration::from_micros(100),
            policy: match p {
                RtArg::Enforce => fmc_rt::RtPolicy::Enforce,
                RtArg::Ignore => fmc_rt::RtPolicy::Ignore,
            },
        }),
        live: args.live.map(|addr| {
            let mut c = fmc_live::LiveConfig::new(addr);
            c.wait_for_client = std::time::Duration::from_secs_f64(args.live_wait);
            c
        }),
    };
    if let Some(addr) = args.live {
        eprintln!(
            "live view: ws://{addr} (Foxglove WebSocket, {})",
            fmc_live::SUBPROTOCOL
        );
    }
    // Progress on standard error for runs through the wire-level simulators or hardware
    // (the simulated testbed finishes in moments): redrawn on a terminal, else one line.
    let ticker = (args.cell.is_some() || args.backend != Backend::Sim)
        .then(|| crate::progress::Ticker::start(&format!("run {} on {}", task.name, spec.name)));
    let run = cell
        .run_with(&task, &options)
        .with_context(|| format!("running {} on `{}`", task.name, spec.name))?;
    if let Some(t) = ticker {
        t.finish(&run.metrics.stopped);
    }
    check_finite(&run)?;
    if let Some(r) = &run.recording {
        eprintln!(
            "recorded {} cycles ({} dropped) to {}",
            r.cycles,
            r.dropped,
            r.path.display()
        );
    }
    if let Some(l) = &run.live {
        eprintln!(
            "live view: {} clients ({} refused), {} messages sent, {} dropped for slow clients, {} cycles dropped",
            l.clients, l.refused, l.messages_sent, l.messages_dropped, l.queue_dropped
        );
    }
    if let Some(p) = &args.csv {
        write_csv(p, &run)?;
    }
    print_run(&task, &spec, &run, args.json, out)?;
    if run.stop.is_some_and(|r| r.is_safety()) {
        // A safety stop is a result, not an error: its own exit status, after the output.
        out.flush()?;
        crate::progress::flush_final_lines();
        std::process::exit(SAFETY_STOP_EXIT);
    }
    if run.contact_made == Some(false) {
        // A contact task that never touched: not a success, whatever its phases did.
        out.flush()?;
        crate::progress::flush_final_lines();
        eprintln!(
            "warning: task `{}` never made contact (force phases {}; contact_made false): its force metrics describe no contact; check the start pose and the environment",
            task.name,
            run.force_phases.join(", ")
        );
        std::process::exit(NO_CONTACT_EXIT);
    }
    Ok(())
}

/// Fails unless every number [`print_run`] prints is finite, naming the quantity (a
/// stop's value and limit are printed as `-` / `null` when they are not numbers: a device
/// fault has none).
fn check_finite(run: &CellRun) -> Result<()> {
    for (k, v) in run.metrics.pairs().into_iter().chain(run.motion.pairs()) {
        if let Some(v) = v {
            crate::args::finite(&format!("the metric {k}"), &[v])?;
        }
    }
    let l = &run.loop_stats;
    for (k, v) in [
        ("mean_period_s", l.mean_period_s),
        ("max_jitter_s", l.max_jitter_s),
        ("mean_busy_s", l.mean_busy_s),
        ("max_busy_s", l.max_busy_s),
        ("wall_s", run.wall_s),
    ] {
        crate::args::finite(&format!("the loop statistic {k}"), &[v])?;
    }
    Ok(())
}

/// A metric for a reader: four significant digits, exponent form below 1e-5 m
/// (`0.0002507`, `9.988`, `7.6e-6`).
fn significant(x: f64) -> String {
    crate::output::num(format!("{x:.3e}").parse().unwrap_or(x))
}

/// A stop's value or limit as text: `-` when it is not a number.
fn stop_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4}")
    } else {
        "-".into()
    }
}

fn print_run(
    task: &Task,
    spec: &CellSpec,
    run: &CellRun,
    json: bool,
    out: &mut impl Write,
) -> Result<()> {
    let m = &run.metrics;
    if json {
        let v = serde_json::json!({
            "schema": "fmc/run/v1",
            "task": task.name,
            "backend": run.backend,
            "cell": spec.name,
            "metrics": run_metrics_json(run),
            "phases": run.phases,
            "stop_detail": run.stop.map(|r| format!("{r:?}")),
            "stop": run.stop.map(|r| {
                let d = r.detail();
                serde_json::json!({
                    "code": r.code(),
                    "message": r.to_string(),
                    "axis": d.axis,
                    "value": d.value.is_finite().then_some(d.value),
                    "limit": d.limit.is_finite().then_some(d.limit),
                    "cycle": run.stop_cycle,
                })
            }),
            "hold_failed": run.hold_failed.map(|k| k.to_string()),
            "loop": {
                "cycles": run.loop_stats.cycles,
                "overruns": run.loop_stats.overruns,
                "mean_period_s": run.loop_stats.mean_period_s,
                "max_jitter_s": run.loop_stats.max_jitter_s,
                "mean_busy_s": run.loop_stats.mean_busy_s,
                "max_busy_s": run.loop_stats.max_busy_s,
            },
            "sensor": {
                "delivered": run.sensor_stats.delivered,
                "repeated": run.sensor_stats.repeated,
                "stale": run.sensor_stats.stale,
                "saturated": run.sensor_stats.saturated,
                "sensor_errors": run.sensor_stats.sensor_errors,
            },
            "wall_s": run.wall_s,
            "recording": run.recording.as_ref().map(|r| serde_json::json!({
                "file": r.path.display().to_string(),
                "cycles": r.cycles,
                "dropped": r.dropped,
                "messages": r.messages,
            })),
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "task {} ({} Hz, {} s, {} on cell {})",
        task.name, task.rate_hz, task.duration, run.backend, spec.name
    )?;
    let no_force = run.force_phases.is_empty();
    for (k, v) in m.pairs().into_iter().chain(run.motion.pairs()) {
        match v {
            Some(_) if no_force && k == "rms_error_N" => writeln!(out, "  {k:<24} -")?,
            Some(v) => writeln!(out, "  {k:<24} {}", significant(v))?,
            None => writeln!(out, "  {k:<24} -")?,
        }
    }
    let phases = if no_force {
        "- (none: the metrics span the run)".to_string()
    } else {
        run.force_phases.join(", ")
    };
    writeln!(out, "  {:<24} {phases}", "force_phases")?;
    if let Some(c) = run.contact_made {
        writeln!(out, "  {:<24} {c}", "contact_made")?;
    }
    writeln!(out, "  {:<24} {}", "stopped", m.stopped)?;
    if let Some(r) = run.stop {
        let d = r.detail();
        writeln!(out, "  {:<24} {r}", "stop_reason")?;
        writeln!(
            out,
            "  {:<24} axis {} value {} limit {} cycle {}",
            "stop_detail",
            d.axis,
            stop_number(d.value),
            stop_number(d.limit),
            run.stop_cycle.map_or("-".into(), |k| k.to_string())
        )?;
    }
    if let Some(k) = run.hold_failed {
        writeln!(
            out,
            "  {:<24} {k} (the arm may not be holding)",
            "hold_failed"
        )?;
    }
    Ok(())
}
