//! `cargo xtask rt-jitter [--seconds S] [--rounds R]`: the wake-up lateness of a 1 kHz loop
//! in three forms, interleaved over `R` rounds so that the machine's own noise falls on all
//! of them alike:
//!
//! * `std-sleep`: fmc's default wall-clock pacer (`std::thread::sleep` to each deadline);
//! * `fmc-rt`: `fmc_rt::DeadlinePacer` (absolute-deadline `clock_nanosleep`, 100 µs spin)
//!   with `SCHED_FIFO` 80, locked memory and CPU 1 (`fmc_rt::apply`, policy ignore: what
//!   could not be applied is reported);
//! * `c-floor`: the same sleep, spin and settings in a minimal C program
//!   (`xtask/c/jitter_floor.c`), the floor this machine allows.
//!
//! Writes `target/rt-jitter.json`; `docs/performance.md` records a run. Not part of `ci`
//! (it takes `3 × S × R` seconds and measures the machine, not the code).

use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::root;

fn arg(args: &[String], name: &str, default: f64) -> f64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Runs the measurement.
///
/// # Errors
/// When a build or a run fails.
pub fn run(args: &[String]) -> Result<()> {
    let seconds = arg(args, "--seconds", 60.0);
    let rounds = arg(args, "--rounds", 1.0).max(1.0) as usize;
    let target = root().join("target");
    let status = Command::new(env!("CARGO"))
        .current_dir(root())
        .args([
            "build",
            "--quiet",
            "--release",
            "--locked",
            "-p",
            "fmc-rt",
            "--example",
            "jitter",
        ])
        .status()
        .context("building the jitter example")?;
    if !status.success() {
        bail!("building fmc-rt's jitter example failed");
    }
    let floor = target.join("jitter_floor");
    let status = Command::new("gcc")
        .args(["-O2", "-o"])
        .arg(&floor)
        .arg(root().join("xtask/c/jitter_floor.c"))
        .status()
        .map_err(|e| {
            anyhow::anyhow!("gcc not found ({e}): install gcc (Debian: apt-get install gcc)")
        })?;
    if !status.success() {
        bail!("compiling xtask/c/jitter_floor.c failed");
    }
    let example = target.join("release/examples/jitter");
    let s = seconds.to_string();
    let mut lines = Vec::new();
    for round in 1..=rounds {
        for (name, mut cmd) in [
            ("std-sleep", {
                let mut c = Command::new(&example);
                c.args(["--seconds", &s]);
                c
            }),
            ("fmc-rt", {
                let mut c = Command::new(&example);
                c.args([
                    "--seconds",
                    &s,
                    "--rt",
                    "--priority",
                    "80",
                    "--lock",
                    "--cpu",
                    "1",
                    "--spin-us",
                    "100",
                ]);
                c
            }),
            ("c-floor", {
                let mut c = Command::new(&floor);
                c.args([&s, "1000", "100", "80", "1", "1"]);
                c
            }),
        ] {
            eprintln!("xtask: rt-jitter round {round}/{rounds}: {name}, {seconds} s at 1 kHz");
            let out = cmd.output().with_context(|| format!("running {name}"))?;
            if !out.status.success() {
                bail!("{name} failed: {}", String::from_utf8_lossy(&out.stderr));
            }
            let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
            eprintln!("  {line}");
            lines.push(line);
        }
    }
    let json = format!("[{}]\n", lines.join(",\n"));
    let path = target.join("rt-jitter.json");
    let tmp = target.join(".rt-jitter.json.partial");
    std::fs::write(&tmp, &json).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("xtask: wrote {}", path.display());
    Ok(())
}
