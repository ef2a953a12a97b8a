//! `cargo xtask recording`: a run recorded by `fmc run --record` and read back with
//! Foxglove's Python `mcap` reader (`xtask/python/read_recording.py`), which is not fmc's
//! code: the topics, JSON-schema channels, keys named by their schemas, increasing log
//! times and the end-of-run message that `docs/recording.md` promises. Uses the Python
//! virtual environment of `bench --vs pinocchio` (`target/pinocchio-venv`), into which it
//! installs the `mcap` package ([`MCAP_PY_VERSION`]). Then a PowerCube command's bus,
//! logged with `--log-can` in candump `-L` format, read back by python-can's
//! `CanutilsLogReader` (`xtask/python/read_can_log.py`, [`PYTHON_CAN_VERSION`]). Then the
//! live view: `fmc run --live` watched by the `websockets` package
//! (`xtask/python/live_view.py`, [`WEBSOCKETS_VERSION`]) as a Foxglove WebSocket client.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

use crate::root;

/// The Python `mcap` reader's version.
pub const MCAP_PY_VERSION: &str = "1.6.0";

/// python-can's version (its candump `-L` reader checks `--log-can`).
pub const PYTHON_CAN_VERSION: &str = "4.6.1";

/// The Python `websockets` client's version (it watches `fmc run --live`).
pub const WEBSOCKETS_VERSION: &str = "17.4";

/// The task the live view is checked on (100 Hz for 8 s: served at wall-clock speed).
const LIVE_TASK: &str = "fixtures/tasks/pcb-insertion.toml";

fn venv_python(venv: &Path) -> Result<std::path::PathBuf> {
    let python = venv.join("bin").join("python");
    if !python.exists() {
        eprintln!("xtask: creating {}", venv.display());
        let status = Command::new("python3")
            .args(["-m", "venv"])
            .arg(venv)
            .status()
            .map_err(|e| anyhow::anyhow!("python3 not found ({e}): install Python 3"))?;
        if !status.success() || !python.exists() {
            bail!(
                "`python3 -m venv {}` failed ({status}): install the venv module (Debian: apt-get install python3-venv)",
                venv.display()
            );
        }
    }
    for (dist, spec) in [
        (
            format!("mcap-{MCAP_PY_VERSION}.dist-info"),
            format!("mcap=={MCAP_PY_VERSION}"),
        ),
        (
            format!("python_can-{PYTHON_CAN_VERSION}.dist-info"),
            format!("python-can=={PYTHON_CAN_VERSION}"),
        ),
        (
            format!("websockets-{WEBSOCKETS_VERSION}.dist-info"),
            format!("websockets=={WEBSOCKETS_VERSION}"),
        ),
    ] {
        let have = crate::pinocchio::site_packages(venv).is_some_and(|sp| sp.join(&dist).is_dir());
        if !have {
            eprintln!("xtask: pip install {spec}");
            let status = Command::new(&python)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "--disable-pip-version-check",
                    "-q",
                    &spec,
                ])
                .status()
                .with_context(|| format!("running {}", python.display()))?;
            if !status.success() {
                bail!("`pip install {spec}` failed ({status}): PyPI unreachable?");
            }
        }
    }
    Ok(python)
}

/// Runs the check.
///
/// # Errors
/// When the run, the install or the reader fails, or the reader finds a problem.
pub fn run(_args: &[String]) -> Result<()> {
    let target = root().join("target");
    let python = venv_python(&target.join("pinocchio-venv"))?;
    let file = target.join("recording-check.mcap");
    let task = root().join("fixtures/tasks/surface-following.toml");
    let task = task.to_string_lossy();
    let file_s = file.to_string_lossy();
    fmc(&["run", &task, "--record", &file_s])?;
    read_back(&python, "read_recording.py", &file, "Python's mcap reader")?;
    // The bus of a PowerCube command, logged in candump -L, read by python-can.
    let log = target.join("can-check.log");
    let log_s = log.to_string_lossy();
    fmc(&["powercube", "status", "--bus", "sim", "--log-can", &log_s])?;
    read_back(
        &python,
        "read_can_log.py",
        &log,
        "python-can's candump reader",
    )?;
    // The live view, watched by a Foxglove WebSocket client that is not fmc's.
    live_view(&python)?;
    Ok(())
}

/// Runs `fmc run LIVE_TASK --live 127.0.0.1:PORT --live-wait 10` (the release binary the
/// runs above built) and watches it with `xtask/python/live_view.py`; every step has a
/// time-out, and the run is killed if it outlives its own.
fn live_view(python: &Path) -> Result<()> {
    // A free port: the system's choice, released for fmc to take.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .context("finding a free port")?
        .port();
    let addr = format!("127.0.0.1:{port}");
    let bin = crate::target_dir().join("release").join("fmc");
    let task = root().join(LIVE_TASK);
    let task = task.to_string_lossy();
    eprintln!("xtask: fmc run {task} --live {addr} --live-wait 10");
    let mut run = Command::new(&bin)
        .current_dir(root())
        .args(["run", &task, "--live", &addr, "--live-wait", "10"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .with_context(|| format!("running {}", bin.display()))?;
    let watched = Command::new(python)
        .arg(root().join("xtask/python/live_view.py"))
        .arg(format!("ws://{addr}"))
        .arg("40")
        .output();
    // The run: 10 s at most waiting for the client, 8 s of task, the close.
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        match run.try_wait().context("waiting for fmc run --live")? {
            Some(status) => break Some(status),
            None if Instant::now() > deadline => {
                let _ = run.kill();
                let _ = run.wait();
                break None;
            }
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    };
    let out = watched.with_context(|| format!("running {}", python.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("xtask: Python's websockets client: {}", text.trim());
    if !out.status.success() {
        bail!(
            "the live view did not serve as docs/recording.md says: {}{}",
            text.trim(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    match status {
        Some(s) if s.success() => Ok(()),
        Some(s) => bail!("fmc run --live failed ({s})"),
        None => bail!("fmc run --live did not end within 60 s: killed"),
    }
}

/// Runs the release `fmc` with `args` (its output not shown).
fn fmc(args: &[&str]) -> Result<()> {
    eprintln!("xtask: fmc {}", args.join(" "));
    let status = Command::new(env!("CARGO"))
        .current_dir(root())
        .args([
            "run",
            "--quiet",
            "--release",
            "--locked",
            "-p",
            "fmc-cli",
            "--",
        ])
        .args(args)
        .stdout(std::process::Stdio::null())
        .status()
        .context("running fmc")?;
    if !status.success() {
        bail!("fmc {} failed ({status})", args.join(" "));
    }
    Ok(())
}

/// Reads `file` back with `xtask/python/SCRIPT` (a reader that is not fmc's code) and
/// fails with what it found wrong.
fn read_back(python: &Path, script: &str, file: &Path, reader: &str) -> Result<()> {
    let out = Command::new(python)
        .arg(root().join("xtask/python").join(script))
        .arg(file)
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("xtask: {reader}: {}", text.trim());
    if !out.status.success() {
        bail!(
            "{} did not read back as docs/recording.md says: {}{}",
            file.display(),
            text.trim(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(())
}
