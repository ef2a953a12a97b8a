//! `cargo xtask fuzz [--seconds N] [TARGET...]`: runs the fuzz targets of `fuzz/` with
//! cargo-fuzz (libFuzzer with coverage feedback and AddressSanitizer, nightly toolchain)
//! for a short time each (default 30 s), printing the executions, the coverage reached and
//! how far the corpus grew, and whether a crash was found.
//!
//! cargo-fuzz is used from `PATH` when installed; otherwise it is installed from crates.io
//! (`cargo install cargo-fuzz --locked`) into `target/tools`, once. Each target's corpus
//! (`fuzz/corpus/TARGET`, not committed) is seeded from the repository's fixtures of that
//! format, so the fuzzer starts from valid robots, tasks and cells. Not part of `ci` (it
//! needs nightly and takes minutes). Results are recorded in `docs/reliability.md`,
//! section Fuzzing.

use std::path::{Path, PathBuf};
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

/// The fixtures a target's corpus starts from: (directory under `fixtures/`, extension).
fn seeds(target: &str) -> &'static [(&'static str, &'static str)] {
    match target {
        "model_toml" => &[("robots", "toml")],
        "model_urdf" => &[("robots", "urdf")],
        "task_file" => &[("tasks", "toml")],
        "cell_file" => &[("cells", "toml")],
        _ => &[],
    }
}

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
    let root = crate::root();
    let dir = root.join("fuzz");
    let cargo_fuzz = cargo_fuzz()?;
    let mut crashed = Vec::new();
    for t in &targets {
        let corpus = dir.join("corpus").join(t);
        std::fs::create_dir_all(&corpus)?;
        let seeded = seed(&root, &corpus, seeds(t))?;
        let before = count_files(&corpus)?;
        let max_time = format!("-max_total_time={seconds}");
        let output = Command::new(&cargo_fuzz)
            .current_dir(&dir)
            // cargo-fuzz runs cargo itself; rustup's proxy picks the toolchain from this.
            .env("RUSTUP_TOOLCHAIN", "nightly")
            .args(["fuzz", "run", t])
            .arg(&corpus)
            .args(["--", &max_time, "-rss_limit_mb=2048", "-max_len=65536"])
            .output()
            .with_context(|| format!("running fuzz target {t}"))?;
        let log = String::from_utf8_lossy(&output.stderr);
        let executions = executions(&log).unwrap_or_default();
        let coverage = coverage(&log).unwrap_or_default();
        let after = count_files(&corpus)?;
        let ok = output.status.success();
        println!(
            "{t}: {seconds} s, {executions} executions, cov {coverage}, corpus {before} -> {after} \
             ({seeded} seeds), {}",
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

/// The cargo-fuzz binary: from `PATH`, or installed into `target/tools` when missing.
fn cargo_fuzz() -> Result<PathBuf> {
    let works = |p: &Path| {
        Command::new(p)
            .args(["fuzz", "--version"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let on_path = PathBuf::from("cargo-fuzz");
    if works(&on_path) {
        return Ok(on_path);
    }
    let tools = crate::target_dir().join("tools");
    let local = tools.join("bin").join("cargo-fuzz");
    if !works(&local) {
        eprintln!("xtask: installing cargo-fuzz into {}", tools.display());
        let status = Command::new("cargo")
            .args(["install", "cargo-fuzz", "--locked", "--root"])
            .arg(&tools)
            .status()
            .context("running cargo install cargo-fuzz")?;
        if !status.success() || !works(&local) {
            bail!("installing cargo-fuzz failed");
        }
    }
    Ok(local)
}

/// Copies the fixtures named by `from` into the corpus (once; existing entries are kept)
/// and returns how many seeds the corpus holds.
fn seed(root: &Path, corpus: &Path, from: &[(&str, &str)]) -> Result<usize> {
    let mut n = 0;
    for (sub, ext) in from {
        let fixtures = root.join("fixtures").join(sub);
        for entry in std::fs::read_dir(&fixtures)
            .with_context(|| format!("reading {}", fixtures.display()))?
        {
            let path = entry?.path();
            if path.extension().and_then(|e| e.to_str()) != Some(*ext) {
                continue;
            }
            let name = format!(
                "seed-{}",
                path.file_name()
                    .and_then(|f| f.to_str())
                    .unwrap_or("fixture")
            );
            let dest = corpus.join(name);
            if !dest.exists() {
                std::fs::copy(&path, &dest)
                    .with_context(|| format!("seeding {}", dest.display()))?;
            }
            n += 1;
        }
    }
    Ok(n)
}

fn count_files(dir: &Path) -> Result<usize> {
    Ok(std::fs::read_dir(dir)?.filter(|e| e.is_ok()).count())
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

/// The coverage (`cov: N`, edges) of libFuzzer's last status line that reports it.
fn coverage(log: &str) -> Option<u64> {
    log.lines().rev().find_map(|l| {
        let rest = &l[l.find("cov: ")? + 5..];
        rest.split_whitespace().next()?.parse().ok()
    })
}
