//! `cargo xtask bench`: criterion benchmarks and their JSON summary.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use crate::{cargo, target_dir};

/// The benchmark every other one is divided by in the summary: a fixed piece of pose
/// algebra that runs in the same process and the same run, so the ratios stay meaningful
/// on a noisy machine.
pub const BASELINE: &str = "baseline/pose_compose_x6";

/// Runs the benchmarks and writes `target/bench-summary.json`; with `--vs pinocchio`,
/// hands over to [`crate::pinocchio::run`].
pub fn run(args: &[String]) -> Result<()> {
    let mut quick = false;
    let mut filter: Option<&str> = None;
    let mut vs: Option<&str> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--quick" => quick = true,
            "--vs" => {
                let Some(v) = it.next() else {
                    bail!("`--vs` needs a value (`--vs pinocchio`)");
                };
                vs = Some(v.as_str());
            }
            s if s.starts_with("--vs=") => vs = Some(&s["--vs=".len()..]),
            s if s.starts_with('-') => bail!("unknown bench option `{s}`"),
            s => filter = Some(s),
        }
    }
    match vs {
        None => {}
        Some("pinocchio") => return crate::pinocchio::run(quick, filter),
        Some(other) => bail!("unknown `--vs` target `{other}` (supported: pinocchio)"),
    }
    let started = SystemTime::now();
    // `--bench '*'` selects the bench targets only: `--benches` would also run each
    // library's unit-test harness, which rejects criterion's options (`--quick`).
    let mut cmd: Vec<&str> = vec!["bench", "--workspace", "--bench", "*", "--locked", "--"];
    push_criterion_args(&mut cmd, quick, filter);
    cargo(&cmd, &[])?;
    let rows = collect_fresh(started)?;
    write_summary(&rows)?;
    Ok(())
}

/// Appends the criterion options of a `--quick` run and the benchmark filter to a
/// `cargo bench ... --` command line.
pub fn push_criterion_args<'a>(cmd: &mut Vec<&'a str>, quick: bool, filter: Option<&'a str>) {
    if quick {
        cmd.extend(["--warm-up-time", "0.5", "--measurement-time", "1.5"]);
    }
    if let Some(f) = filter {
        cmd.push(f);
    }
}

/// The `(criterion id, median ns)` of every benchmark that criterion measured since
/// `started`, sorted by id.
pub fn collect_fresh(started: SystemTime) -> Result<Vec<(String, f64)>> {
    let dir = target_dir().join("criterion");
    let mut rows = Vec::new();
    collect(&dir, started, &mut rows)?;
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(rows)
}

/// Writes `target/bench-summary.json` for `rows` (with each median's ratio to
/// [`BASELINE`] when the baseline is among them) and prints it as a table.
pub fn write_summary(rows: &[(String, f64)]) -> Result<()> {
    let baseline = rows.iter().find(|r| r.0 == BASELINE).map(|r| r.1);
    let entries: Vec<Value> = rows
        .iter()
        .map(|(name, median)| {
            json!({
                "name": name,
                "median_ns": median,
                "ratio_to_baseline": baseline.map(|b| median / b),
            })
        })
        .collect();
    let summary = json!({
        "baseline": BASELINE,
        "benchmarks": entries,
    });
    let out = target_dir().join("bench-summary.json");
    std::fs::write(&out, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", out.display()))?;
    println!("{:<48} {:>14} {:>10}", "benchmark", "median", "x baseline");
    for (name, median) in rows {
        let ratio = baseline.map_or("-".to_string(), |b| format!("{:.2}", median / b));
        println!("{name:<48} {:>11.1} ns {ratio:>10}", median);
    }
    println!("wrote {}", out.display());
    Ok(())
}

/// Finds `new/benchmark.json` files written since `since` and reads their median.
fn collect(dir: &Path, since: SystemTime, rows: &mut Vec<(String, f64)>) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for entry in entries {
        let path: PathBuf = entry?.path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n == "new") {
                let bench = path.join("benchmark.json");
                let est = path.join("estimates.json");
                let fresh = std::fs::metadata(&est)
                    .and_then(|m| m.modified())
                    .map(|t| t >= since)
                    .unwrap_or(false);
                if bench.exists() && est.exists() && fresh {
                    let b: Value = serde_json::from_str(&std::fs::read_to_string(&bench)?)?;
                    let e: Value = serde_json::from_str(&std::fs::read_to_string(&est)?)?;
                    let name = b["full_id"].as_str().unwrap_or("?").to_string();
                    if let Some(m) = e["median"]["point_estimate"].as_f64() {
                        rows.push((name, m));
                    }
                }
            } else {
                collect(&path, since, rows)?;
            }
        }
    }
    Ok(())
}
