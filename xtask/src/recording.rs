//! `cargo xtask recording`: a run recorded by `fmc run --record` and read back with
//! Foxglove's Python `mcap` reader (`xtask/python/read_recording.py`), which is not fmc's
//! code: the topics, JSON-schema channels, keys named by their schemas, increasing log
//! times and the end-of-run message that `docs/recording.md` promises. Uses the Python
//! virtual environment of `bench --vs pinocchio` (`target/pinocchio-venv`), into which it
//! installs the `mcap` package ([`MCAP_PY_VERSION`]).

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::root;

/// The Python `mcap` reader's version.
pub const MCAP_PY_VERSION: &str = "1.6.0";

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
    let have = crate::pinocchio::site_packages(venv).is_some_and(|sp| {
        sp.join(format!("mcap-{MCAP_PY_VERSION}.dist-info"))
            .is_dir()
    });
    if !have {
        let spec = format!("mcap=={MCAP_PY_VERSION}");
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
    eprintln!(
        "xtask: fmc run {} --record {}",
        task.display(),
        file.display()
    );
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
            "run",
        ])
        .arg(&task)
        .arg("--record")
        .arg(&file)
        .status()
        .context("running fmc")?;
    if !status.success() {
        bail!("fmc run --record failed ({status})");
    }
    let out = Command::new(&python)
        .arg(root().join("xtask/python/read_recording.py"))
        .arg(&file)
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("xtask: Python's mcap reader: {}", text.trim());
    if !out.status.success() {
        bail!(
            "the recording did not read back as docs/recording.md says: {}{}",
            text.trim(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(())
}
