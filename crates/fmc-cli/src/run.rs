//! `fmc run TASK.toml [--cell CELL.toml | --backend sim|hil]`: run a contact task (fmc-task
//! file) on a cell and print its metrics.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use fmc_cell::{CellChoice, CellError, CellRun};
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
    after_help = "Exit status: 0 the task completed; 3 a safety stop (the stop, its axis, value, limit and cycle are printed); 4 a task with a force phase that never made contact (\"contact_made\": false, a warning on standard error); 1 an error (a file, a device, a cell that cannot be built); 2 bad arguments; 130, 143, 129 the run was stopped by SIGINT (Ctrl-C), SIGTERM or SIGHUP: a requested stop on every backend (the arm holds, a recording is closed whole, the output is printed first); a second signal ends fmc at once."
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

impl RunArgs {
    /// The run's options: recording, real-time settings and live view as the flags say.
    fn options(&self) -> fmc_cell::RunOptions {
        fmc_cell::RunOptions {
            record: self.record.clone(),
            record_queue: self.record_queue,
            realtime: self.rt.map(|p| fmc_rt::RtConfig {
                priority: Some(80),
                lock_memory: true,
                cpu: self.rt_cpu,
                spin_margin: std::time::Duration::from_micros(100),
                policy: match p {
                    RtArg::Enforce => fmc_rt::RtPolicy::Enforce,
                    RtArg::Ignore => fmc_rt::RtPolicy::Ignore,
                },
            }),
            live: self.live.map(|addr| {
                let mut c = fmc_live::LiveConfig::new(addr);
                c.wait_for_client = std::time::Duration::from_secs_f64(self.live_wait);
                c
            }),
        }
    }
}

/// Runs the command.
pub fn run(args: RunArgs, out: &mut impl Write) -> Result<()> {
    let choice = match &args.cell {
        Some(p) => CellChoice::File(p.clone()),
        None => CellChoice::Preset(args.backend.preset().into()),
    };
    let s = crate::task::open(&args.task, &choice, args.robot.as_ref(), &args.load, false)?;
    let (task, mut cell) = (s.task, s.cell);
    if let Some(addr) = args.live {
        eprintln!(
            "live view: ws://{addr} (Foxglove WebSocket, {})",
            fmc_live::SUBPROTOCOL
        );
    }
    // Progress on standard error for runs through the wire-level simulators or hardware
    // (the simulated testbed finishes in moments): redrawn on a terminal, else one line.
    let ticker = (args.cell.is_some() || args.backend != Backend::Sim)
        .then(|| crate::progress::Ticker::start(&format!("run {} on {}", task.name, s.spec.name)));
    // SIGINT / SIGTERM / SIGHUP from here on: a requested stop on every backend (the arm
    // holds, the recording closes whole, the output is printed), then the signal's exit
    // status; a second signal ends the process at once.
    let signal = fmc_rt::termination().context("installing the SIGINT / SIGTERM handlers")?;
    let mut on_signal = fmc_cell::StopOnRequest::new(signal);
    let run = cell.run_observed(&task, &args.options(), &mut [&mut on_signal]);
    let run = run.map_err(|e| match e {
        e @ CellError::Refused(_) => crate::task::refused(e, &task.places, &choice),
        e => anyhow::Error::from(e).context(format!("running {} on `{}`", task.name, s.spec.name)),
    })?;
    if let Some(t) = ticker {
        t.finish(run.metrics.stopped.code());
    }
    if let Some((what, v)) = run.non_finite() {
        crate::args::finite(&what.to_string(), &[v])?;
    }
    report_side_outputs(&run);
    if let Some(p) = &args.csv {
        run.write_csv(p)?;
    }
    if args.json {
        let v = crate::output::with_schema("run", serde_json::to_value(&run)?);
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        write!(out, "{}", run.summary(&task))?;
    }
    if let Some(cause) = on_signal.raised() {
        out.flush()?;
        crate::progress::flush_final_lines();
        eprintln!("stopped by {cause}: the run ended with a requested stop");
        std::process::exit(signal_exit(cause));
    }
    exit_status(&task, &run, out)
}

/// The exit status of a run stopped by a signal, as a shell reports a process the signal
/// ended: 128 + its number (130 SIGINT, 143 SIGTERM, 129 SIGHUP).
fn signal_exit(cause: fmc_rt::StopCause) -> i32 {
    match cause {
        fmc_rt::StopCause::Interrupt => 130,
        fmc_rt::StopCause::Terminate => 143,
        fmc_rt::StopCause::Hangup => 129,
        fmc_rt::StopCause::Requested => 1,
    }
}

/// The recording's and the live view's summaries, on standard error.
fn report_side_outputs(run: &CellRun) {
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
}

/// Exits with [`SAFETY_STOP_EXIT`] after a safety stop and [`NO_CONTACT_EXIT`] after a
/// contact task that never made contact (after the output, flushed); `Ok` otherwise.
fn exit_status(task: &Task, run: &CellRun, out: &mut impl Write) -> Result<()> {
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
