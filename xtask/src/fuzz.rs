//! `cargo xtask fuzz [--seconds N] [TARGET...]`: builds the fuzz targets in `fuzz/` with
//! the nightly toolchain and runs each for a short time (default 30 s), printing the
//! executions and whether a crash was found. With `cargo-fuzz` installed it uses
//! `cargo +nightly fuzz run`; without it, it builds the targets itself with the
//! sanitizer-coverage flags cargo-fuzz passes and runs the libFuzzer binaries directly.
//! Not part of `ci` (it needs nightly and takes minutes). Results are recorded in
//! `docs/reliability.md`, section Fuzzing.

use std::process::Command;

use anyhow::{Context, Result, bail};

/// Every target in `fuzz/Cargo.toml`.
pub const TARGETS: &[&str] = &[
    "model_toml",
    "model_urdf",
    "task_file",
    "cell_file",
    "serial_record",
    "rdt_datagram",
    "powercube_frame",
    "socketcand_parser",
];

/// The flags cargo-fuzz gives rustc for libFuzzer's coverage feedback.
const COVERAGE_FLAGS: &str = "-Cpasses=sancov-module \
    -Cllvm-args=-sanitizer-coverage-level=4 \
    -Cllvm-args=-sanitizer-coverage-inline-8bit-counters \
    -Cllvm-args=-sanitizer-coverage-pc-table \
    -Cllvm-args=-sanitizer-coverage-trace-compares \
    --cfg fuzzing -Cdebug-assertions -Coverflow-checks";

/// Runs the subcommand.
pub fn run(args: &[String]) -> Result<()> {
    let mut seconds = 30u64;
    let mut targets: Vec<String> = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => {
                seconds = it
                    .next()
                    .context("--seconds needs a value")?
                    .parse()
                    .context("--seconds must be a whole number")?;
            }
            t if TARGETS.contains(&t) => targets.push(t.to_string()),
            other => bail!("unknown fuzz argument or target `{other}` (targets: {TARGETS:?})"),
        }
    }
    if targets.is_empty() {
        targets = TARGETS.iter().map(|t| (*t).to_string()).collect();
    }
    let dir = crate::root().join("fuzz");
    let cargo_fuzz = Command::new("cargo")
        .args(["+nightly", "fuzz", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !cargo_fuzz {
        let mut build = Command::new("cargo");
        build
            .current_dir(&dir)
            .args(["+nightly", "build", "--release"])
            .env("RUSTFLAGS", COVERAGE_FLAGS);
        for t in &targets {
            build.args(["--bin", t]);
        }
        let status = build
            .status()
            .context("running cargo +nightly build in fuzz/")?;
        if !status.success() {
            bail!("building the fuzz targets failed");
        }
    }
    let mut crashed = Vec::new();
    for t in &targets {
        let corpus = dir.join("corpus").join(t);
        std::fs::create_dir_all(&corpus)?;
        let max_time = format!("-max_total_time={seconds}");
        let output = if cargo_fuzz {
            Command::new("cargo")
                .current_dir(&dir)
                .args(["+nightly", "fuzz", "run", t, "--", &max_time])
                .output()
        } else {
            Command::new(dir.join("target/release").join(t))
                .current_dir(&dir)
                .arg(&corpus)
                .args([&max_time, "-rss_limit_mb=2048", "-max_len=65536"])
                .output()
        }
        .with_context(|| format!("running fuzz target {t}"))?;
        let log = String::from_utf8_lossy(&output.stderr);
        let executions = executions(&log).unwrap_or_default();
        let ok = output.status.success();
        println!(
            "{t}: {seconds} s, {executions} executions, {}",
            if ok {
                "no crash"
            } else {
                "CRASH (see fuzz/artifacts)"
            }
        );
        if !ok {
            crashed.push(t.clone());
            let tail: Vec<&str> = log.lines().rev().take(30).collect();
            for l in tail.iter().rev() {
                eprintln!("  {l}");
            }
        }
    }
    if !crashed.is_empty() {
        bail!("fuzz targets crashed: {crashed:?}");
    }
    Ok(())
}

/// The executions libFuzzer reports in its last status line (`Done N runs` or `#N`).
fn executions(log: &str) -> Option<u64> {
    log.lines().rev().find_map(|l| {
        let l = l.trim();
        if let Some(rest) = l.strip_prefix("Done ") {
            return rest.split_whitespace().next()?.parse().ok();
        }
        let rest = l.strip_prefix('#')?;
        rest.split_whitespace().next()?.parse().ok()
    })
}
