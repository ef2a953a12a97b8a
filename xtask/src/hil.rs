//! `cargo xtask hil [TASK.toml]`: runs one contact task on the simulated testbed
//! (`fmc run --backend sim`) and through the wire-level simulators (`--backend hil`:
//! PowerCube modules on a virtual CAN bus, the ATI Net F/T simulator on UDP loopback), and
//! checks that the metrics agree within the stated tolerances.
//!
//! Tolerances (the two backends differ on purpose: the PowerCube simulator has its own
//! module loops, friction and dead band; the hil contact force is sampled from measured
//! joints at 240 Hz): contact time within 0.5 s, final force within 5 %, peak force within
//! 20 %, contact impulse within 40 % or 1 N·s.

use std::process::Command;

use anyhow::{Context, Result, bail};

use crate::root;

fn metrics(task: &str, backend: &str) -> Result<serde_json::Value> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    eprintln!("xtask: fmc run {task} --backend {backend}");
    let out = Command::new(cargo)
        .args([
            "run",
            "--quiet",
            "--release",
            "-p",
            "fmc-cli",
            "--",
            "run",
            task,
            "--json",
            "--backend",
            backend,
        ])
        .current_dir(root())
        .output()
        .context("running fmc")?;
    if !out.status.success() {
        bail!(
            "fmc run --backend {backend} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).context("fmc's JSON")?;
    Ok(v["metrics"].clone())
}

/// A metric, its agreement test (sim, hil) and the tolerance as text.
type Check = (&'static str, fn(f64, f64) -> bool, &'static str);

/// Runs the comparison.
pub fn run(args: &[String]) -> Result<()> {
    let task = args
        .first()
        .map_or("fixtures/tasks/force-regulation.toml", String::as_str);
    let sim = metrics(task, "sim")?;
    let hil = metrics(task, "hil")?;
    let get = |v: &serde_json::Value, k: &str| v[k].as_f64();
    let mut failures = Vec::new();
    println!("{:<22} {:>12} {:>12}  tolerance", "metric", "sim", "hil");
    let checks: [Check; 4] = [
        ("contact_time_s", |a, b| (a - b).abs() <= 0.5, "±0.5 s"),
        (
            "final_force_N",
            |a, b| (a - b).abs() <= 0.05 * a.abs(),
            "±5 %",
        ),
        (
            "peak_force_N",
            |a, b| (a - b).abs() <= 0.2 * a.abs(),
            "±20 %",
        ),
        (
            "contact_impulse_Ns",
            |a, b| (a - b).abs() <= (0.4 * a.abs()).max(1.0),
            "±40 % or 1 N·s",
        ),
    ];
    for (k, ok, tol) in checks {
        match (get(&sim, k), get(&hil, k)) {
            (Some(a), Some(b)) => {
                let pass = ok(a, b);
                println!(
                    "{k:<22} {a:>12.4} {b:>12.4}  {tol} {}",
                    if pass { "ok" } else { "FAIL" }
                );
                if !pass {
                    failures.push(k);
                }
            }
            (a, b) => {
                println!("{k:<22} {a:>12?} {b:>12?}  {tol} FAIL");
                failures.push(k);
            }
        }
    }
    for k in [
        "settling_time_s",
        "overshoot_pct",
        "rms_error_N",
        "lag_pct_period",
    ] {
        println!(
            "{k:<22} {:>12?} {:>12?}  (reported)",
            get(&sim, k),
            get(&hil, k)
        );
    }
    if failures.is_empty() {
        Ok(())
    } else {
        bail!("sim and hil disagree on {}", failures.join(", "))
    }
}
