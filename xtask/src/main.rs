//! Project automation, run as `cargo xtask <command>` (the alias lives in
//! `.cargo/config.toml`).
//!
//! * `ci`: formatting check, clippy with warnings denied on all targets, clippy of the
//!   hardware build (fmc-cli and fmc-cell with `--no-default-features --features
//!   hardware`: no simulator compiled; `tidy.rs` checks its dependency graph), every test
//!   (cargo-nextest when installed, else `cargo test`), doc tests, and the API docs with
//!   warnings denied. This is what `.ci/run` calls.
//! * `bench [--quick] [FILTER]`: runs the criterion benchmarks and writes
//!   `target/bench-summary.json` with each benchmark's median time and its ratio to the
//!   baseline benchmark measured in the same run.
//! * `bench --vs pinocchio [--quick] [FILTER]`: builds the PowerCube model in Pinocchio
//!   (the `pin` wheel from PyPI, in a virtual environment under `target/`), checks that
//!   both libraries give the same kinematics and dynamics, then times both and writes
//!   `target/pinocchio-comparison.json` (see `docs/performance.md`). Not part of `ci`.
//! * `models [--states N]`: published robot descriptions (the URDFs of the
//!   `example-robot-data` package on PyPI, in the same virtual environment) loaded by fmc
//!   with a tip and locked joints and by Pinocchio with `buildReducedModel`, compared at
//!   random states (FK, tip Jacobian, RNEA, CRBA) to 1e-12; writes
//!   `target/models-comparison.json` (`models.rs`, `docs/performance.md`). Part of `ci`,
//!   after `hil` and before `recording` (about 30 s on a fresh machine, most of it pip;
//!   under a second once installed).
//! * `recording`: a run recorded with `fmc run --record` read back by Foxglove's Python
//!   `mcap` reader (same virtual environment), checked against `docs/recording.md`; a CAN
//!   log read by python-can; a live run (`fmc run --live`) watched by a Python
//!   `websockets` client speaking the Foxglove WebSocket protocol (`recording.rs`,
//!   `python/live_view.py`). Part of `ci`.
//! * `rt-jitter [--seconds S] [--rounds R]`: a 1 kHz loop's wake-up lateness with fmc's
//!   default pacer, with `fmc-rt`'s settings and pacer, and in a minimal C loop as the
//!   floor (`rt_jitter.rs`, `docs/performance.md`). Not part of `ci`.
//! * `hil [TASK]`: one contact task on the `sim` and `hil` cells (metrics compared, the
//!   wire-level run on simulated time ≥ 20× faster than real time) and over the hardware
//!   path against a served simulated cell (`hil.rs`). Part of `ci`.
//! * `fuzz [--seconds N] [TARGET...]`: the fuzz targets of `fuzz/` (robot, task and cell
//!   files, wire protocols) on the nightly toolchain, each for N seconds (default 30)
//!   (`fuzz.rs`, `docs/reliability.md`). Not part of `ci`.
#![warn(missing_docs)]
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod bench;
mod fuzz;
mod hil;
mod models;
mod pinocchio;
mod recording;
mod rt_jitter;
#[cfg(test)]
mod rust_source;
mod tidy;

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("bench") => bench::run(&args[1..]),
        Some("hil") => hil::run(&args[1..]),
        Some("fuzz") => fuzz::run(&args[1..]),
        Some("models") => models::run(&args[1..]),
        Some("recording") => recording::run(&args[1..]),
        Some("rt-jitter") => rt_jitter::run(&args[1..]),
        Some("-h" | "--help" | "help") | None => {
            println!("{}", usage());
            Ok(())
        }
        Some(other) => Err(anyhow::anyhow!("unknown command `{other}`\n{}", usage())),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn usage() -> &'static str {
    "usage: cargo xtask <command>\n\
     \n\
     commands:\n\
     \x20 ci                     fmt check, clippy -D warnings (and of the hardware build), all tests, doc tests, docs -D warnings\n\
     \x20 bench [--quick] [F]    criterion benchmarks (filter F) -> target/bench-summary.json\n\
     \x20 hil [TASK]             a task on the sim and hil cells (metrics must agree, hil on\n\
     \x20                        simulated time >= 20x real time) and over the hardware path\n\
     \x20                        against `fmc sim cell` (final force within 5 %)\n\
     \x20 bench --vs pinocchio [--quick] [F]\n\
     \x20                        the same PowerCube in Pinocchio 4.1.0 (pip wheel in\n\
     \x20                        target/pinocchio-venv, needs python3 and g++): checks both\n\
     \x20                        agree, times both (fmc: kinematics, dynamics, regressor benches,\n\
     \x20                        filter F) -> target/pinocchio-comparison.json\n\
     \x20 models [--states N]    published URDFs (example-robot-data 6.0.0, same venv) in fmc\n\
     \x20                        (tip, locked joints) and in Pinocchio (buildReducedModel):\n\
     \x20                        FK, Jacobian, RNEA, CRBA agree to 1e-12 at N random states\n\
     \x20                        per robot (default 20) -> target/models-comparison.json\n\
     \x20 recording              a run recorded by `fmc run --record`, read back by Python's\n\
     \x20                        mcap reader (same venv) as docs/recording.md says\n\
     \x20 rt-jitter [--seconds S] [--rounds R]\n\
     \x20                        1 kHz wake-up lateness: std sleep, fmc-rt (SCHED_FIFO,\n\
     \x20                        mlockall, CPU 1, deadline sleep + spin), a C floor\n\
     \x20                        -> target/rt-jitter.json (not in ci)"
}

/// The workspace root (the parent of this crate's directory).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The cargo target directory: `CARGO_TARGET_DIR` when set (relative to the workspace
/// root if not absolute), else `target/` in the workspace root.
pub fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) if !dir.is_empty() => root().join(dir),
        _ => root().join("target"),
    }
}

/// Runs `cargo` with `args` in the workspace root, failing on a non-zero exit.
pub fn cargo(args: &[&str], envs: &[(&str, &str)]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    eprintln!("xtask: cargo {}", args.join(" "));
    let status = Command::new(&cargo)
        .args(args)
        .envs(envs.iter().copied())
        .current_dir(root())
        .status()
        .with_context(|| format!("running cargo {}", args.join(" ")))?;
    if !status.success() {
        bail!("`cargo {}` failed ({status})", args.join(" "));
    }
    Ok(())
}

fn has_nextest() -> bool {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    Command::new(cargo)
        .args(["nextest", "--version"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn ci() -> Result<()> {
    cargo(&["fmt", "--all", "--", "--check"], &[])?;
    cargo(
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--locked",
            "--",
            "-D",
            "warnings",
        ],
        &[],
    )?;
    // The hardware build (docs/architecture.md, "Features"): libraries only, no test
    // targets (they run simulators), so only the crates whose features change rebuild.
    cargo(
        &[
            "clippy",
            "-p",
            "fmc-cli",
            "-p",
            "fmc-cell",
            "--no-default-features",
            "--features",
            "fmc-cli/hardware,fmc-cell/hardware",
            "--locked",
            "--",
            "-D",
            "warnings",
        ],
        &[],
    )?;
    if has_nextest() {
        cargo(
            &[
                "nextest",
                "run",
                "--workspace",
                "--locked",
                "--no-fail-fast",
            ],
            &[],
        )?;
    } else {
        eprintln!("xtask: cargo-nextest not found, using cargo test");
        cargo(
            &[
                "test",
                "--workspace",
                "--locked",
                "--lib",
                "--bins",
                "--tests",
            ],
            &[],
        )?;
    }
    cargo(&["test", "--workspace", "--locked", "--doc"], &[])?;
    cargo(
        &["doc", "--workspace", "--no-deps", "--locked"],
        &[("RUSTDOCFLAGS", "-D warnings")],
    )?;
    hil::run(&[])?;
    models::run(&[])?;
    recording::run(&[])?;
    eprintln!("xtask: ci passed");
    Ok(())
}
