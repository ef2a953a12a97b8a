//! `fmc`: the command-line tool of the fmc force/motion control framework.
//!
//! Every command prints to standard output; errors are one line on standard error with a
//! non-zero exit status: 2 for bad command-line usage (an unknown command or flag, a value
//! that does not parse or is out of range), 1 for failures such as an invalid model file,
//! an unreachable pose or a device that does not answer, 3 for a safety stop of `fmc run`.
//! Output conventions (JSON schemas and units, CSV headers and numbers) are in
//! `docs/cli.md`. Run `fmc --help` for the list of commands.
#![warn(missing_docs)]
#![allow(clippy::print_stdout, clippy::print_stderr)]

/// Writes one line to standard error, ignoring a failure (a closed or broken stderr must
/// not turn into a panic; the exit status says what happened).
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

/// As [`note!`] without the newline (progress lines that rewrite themselves).
#[macro_export]
macro_rules! note_inline {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut e = std::io::stderr().lock();
        let _ = write!(e, $($arg)*);
        let _ = e.flush();
    }};
}

mod args;
mod dynamics;
mod fixtures;
#[cfg(feature = "sim")]
mod fma;
mod ft;
mod ident;
mod ident_dynamics;
mod kinematics;
mod log;
mod model;
mod output;
mod powercube;
mod progress;
#[cfg(feature = "sim")]
mod reproduce;
mod run;
#[cfg(feature = "sim")]
mod sim;
mod task;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// fmc: force/motion control of robots and multi-input actuators.
#[derive(Debug, Parser)]
#[command(
    name = "fmc",
    version,
    about,
    long_about = None,
    after_help = "Exit status: 0 success; 1 an error (a file that cannot be read or is invalid, \
                  a device that does not answer or reports a fault, a computation that fails); \
                  2 bad usage (an unknown command or flag, a value that does not parse or that \
                  the command cannot accept); 3 a safety stop of `fmc run` (the run's output \
                  is printed first); 4 a run of `fmc run` whose force task never made \
                  contact (its output printed first); 130 / 143 / 129 a run of `fmc run` \
                  stopped by SIGINT / SIGTERM / SIGHUP (a requested stop; output printed first).\n\nFixtures (default robot and environment files) are \
                  looked for in --fixtures DIR, else $FMC_FIXTURES, else a `fixtures` directory \
                  beside the binary or above it, else ./fixtures. JSON output carries \
                  \"schema\": \"fmc/<command>/v1\" and units in its keys; see docs/cli.md."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// More log events on stderr: -v info, -vv debug, -vvv trace (default: warnings).
    /// `RUST_LOG` (e.g. `fmc_cell=debug`) overrides both flags.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Errors only on stderr.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// The log events' format on stderr.
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
    log_format: LogFormat,
    /// The fixtures directory (default robot and environment files): overrides
    /// `FMC_FIXTURES` and the search beside the binary and in the current directory.
    #[arg(long, global = true, value_name = "DIR")]
    fixtures: Option<std::path::PathBuf>,
}

/// `--log-format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum LogFormat {
    /// One line per event.
    Text,
    /// One JSON object per event (for log collectors).
    Json,
}

/// Installs the tracing subscriber: the libraries' events (supervisor stops, dropped URDF
/// branches, device warnings) on stderr, at the level the flags or `RUST_LOG` say. A
/// stderr that cannot be written loses the events, never the command.
fn init_logging(cli: &Cli) {
    use tracing_subscriber::EnvFilter;
    let level = if cli.quiet {
        "error"
    } else {
        match cli.verbose {
            0 => "warn",
            1 => "info",
            2 => "debug",
            _ => "trace",
        }
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_target(true);
    let _ = match cli.log_format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().try_init(),
    };
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Robot model files (TOML or URDF).
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Forward kinematics: the end-effector pose at joint values.
    Fk(kinematics::FkArgs),
    /// The 6xN Jacobian of the end-effector origin (linear rows first, base frame).
    Jacobian(kinematics::JacobianArgs),
    /// Inverse kinematics: joint values that reach an end-effector pose.
    Ik(kinematics::IkArgs),
    /// Inverse dynamics: joint torques, mass matrix, gravity and Coriolis torques.
    Dynamics(dynamics::DynamicsArgs),
    /// Integrate the forward dynamics under gravity and constant joint torques.
    Simulate(dynamics::SimulateArgs),
    /// ATI force/torque sensors: read samples, calibrate a tool.
    #[command(subcommand)]
    Ft(ft::FtCommand),
    #[cfg(feature = "sim")]
    /// Run a device simulator on its own (ATI serial controller, Net F/T, PowerCube arm),
    /// or a whole simulated cell served as hardware.
    #[command(subcommand)]
    Sim(sim::SimCommand),
    /// PowerCube modules over CAN: scan, status, home, move, vel, cur, halt, reset, recover.
    #[command(subcommand)]
    Powercube(powercube::PowercubeCommand),
    /// Run a contact task file on a cell (simulated testbed, wire-level simulators or
    /// hardware) and print its metrics.
    Run(run::RunArgs),
    /// Task files: check one and print it in SI (docs/task-format.md).
    #[command(subcommand)]
    Task(task::TaskCommand),
    /// Recordings of runs (`fmc run TASK --record FILE.mcap`): topics, and a topic as CSV.
    #[command(subcommand)]
    Log(log::LogCommand),
    #[cfg(feature = "sim")]
    /// Multi-input actuators: the force/motion actuator's gear train, simulation,
    /// comparison of actuator classes, performance envelopes.
    #[command(subcommand)]
    Fma(fma::FmaCommand),
    #[cfg(feature = "sim")]
    /// Reproduce the thesis's experiments on the simulated testbed (all of them when no
    /// subcommand is given, into `--out`, default `target/fmc-report/`).
    Reproduce(reproduce::ReproduceArgs),
    /// Identify the testbed (thesis 3.1.1): a PowerCube module's current–torque map,
    /// trifilar-pendulum inertias and knife-edge centres of mass, the payload.
    #[command(subcommand)]
    Ident(ident::IdentCommand),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return refused_arguments(&e),
    };
    init_logging(&cli);
    fixtures::set_flag(cli.fixtures.clone());
    let mut out = Stdout {
        inner: std::io::stdout().lock(),
        broken: false,
    };
    let result = match cli.command {
        Command::Model(cmd) => model::run(cmd, &mut out),
        Command::Fk(a) => kinematics::fk(a, &mut out),
        Command::Jacobian(a) => kinematics::jacobian(a, &mut out),
        Command::Ik(a) => kinematics::ik(a, &mut out),
        Command::Dynamics(a) => dynamics::dynamics(a, &mut out),
        Command::Simulate(a) => dynamics::simulate(a, &mut out),
        Command::Ft(cmd) => ft::run(cmd, &mut out),
        #[cfg(feature = "sim")]
        Command::Sim(cmd) => sim::run(cmd, &mut out),
        Command::Powercube(cmd) => powercube::run(cmd, &mut out),
        Command::Run(a) => run::run(a, &mut out),
        Command::Task(cmd) => task::run(cmd, &mut out),
        Command::Log(cmd) => log::run(cmd, &mut out),
        #[cfg(feature = "sim")]
        Command::Fma(cmd) => fma::run(cmd, &mut out),
        #[cfg(feature = "sim")]
        Command::Reproduce(cmd) => reproduce::run(cmd, &mut out),
        Command::Ident(cmd) => ident::run(cmd, &mut out),
    };
    let flushed = out.flush();
    if out.broken {
        // The reader of standard output has gone (`fmc ... | head`): what it wanted it
        // has; end quietly, as the Unix tools do.
        return ExitCode::SUCCESS;
    }
    match result.and_then(|()| flushed.map_err(anyhow::Error::from)) {
        Ok(()) => {
            progress::flush_final_lines();
            ExitCode::SUCCESS
        }
        Err(e) => {
            note!("error: {}", output::one_line(&e));
            if e.chain().any(|c| c.is::<output::Usage>()) {
                ExitCode::from(output::USAGE_EXIT)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// Help, version, or arguments clap refused: help and version print as clap renders them
/// (exit 0, or 2 for help shown because an argument is missing); a refusal is one line on
/// standard error and exit 2.
fn refused_arguments(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion)
        || matches!(
            e.kind(),
            ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        )
    {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    #[cfg(not(feature = "sim"))]
    if let Some(name) = without_sim(e) {
        note!(
            "`fmc {name}` is not in this build: fmc was built without the `sim` feature (see fmc --help)"
        );
        return ExitCode::from(2);
    }
    // One line: clap's first line names the argument and what is wrong with it.
    // Some messages continue on the next lines (e.g. the list of missing
    // arguments) and a "tip:" may follow (a similar command or flag): join
    // everything before the usage block into one line.
    let text = e.render().to_string();
    let mut line = String::new();
    for l in text.lines().map(str::trim) {
        if l.starts_with("Usage:") || l.starts_with("For more information") {
            break;
        }
        if l.is_empty() {
            continue;
        }
        if !line.is_empty() {
            line.push_str(if l.starts_with("tip:") { "; " } else { " " });
        }
        line.push_str(l);
    }
    note!("{line} (see fmc --help)");
    ExitCode::from(2)
}

/// The commands of the `sim` feature.
#[cfg(not(feature = "sim"))]
const SIM_COMMANDS: [&str; 3] = ["sim", "fma", "reproduce"];

/// The command `e` says is unknown, when it is one of a build with the `sim` feature.
#[cfg(not(feature = "sim"))]
fn without_sim(e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    match (e.kind(), e.get(ContextKind::InvalidSubcommand)) {
        (ErrorKind::InvalidSubcommand, Some(ContextValue::String(name)))
            if SIM_COMMANDS.contains(&name.as_str()) =>
        {
            Some(name.clone())
        }
        _ => None,
    }
}

/// Standard output, remembering whether a write found the pipe closed (so that a broken
/// pipe on stdout — and only on stdout, not on a socket a command uses — ends quietly).
struct Stdout {
    inner: std::io::StdoutLock<'static>,
    broken: bool,
}

impl Stdout {
    fn seen<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r
            && e.kind() == std::io::ErrorKind::BrokenPipe
        {
            self.broken = true;
        }
        r
    }
}

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.seen(r)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        let r = self.inner.write_all(buf);
        self.seen(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.seen(r)
    }
}
