//! `cargo xtask recording`: a run recorded by `fmc run --record` and read back with
//! Foxglove's Python `mcap` reader (`xtask/python/read_recording.py`), which is not fmc's
//! code: the topics, JSON-schema channels, keys named by their schemas, increasing log
//! times and the end-of-run message that `docs/recording.md` promises. Uses the Python
//! virtual environment of `bench --vs pinocchio` (`target/pinocchio-venv`), into which it
//! installs the `mcap` package ([`MCAP_PY_VERSION`]). Then a PowerCube command's bus,
//! logged with `--log-can` in candump `-L` format, read back by python-can's
//! `CanutilsLogReader` (`xtask/python/read_can_log.py`, [`PYTHON_CAN_VERSION`]).

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::root;

/// The Python `mcap` reader's version.
pub const MCAP_PY_VERSION: &str = "1.6.0";

/// python-can's version (its candump `-L` reader checks `--log-can`).
pub const PYTHON_CAN_VERSION: &str = "4.6.1";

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
    Ok(())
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
