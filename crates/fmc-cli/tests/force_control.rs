//! `fmc run` and `fmc reproduce force-control` end to end.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("run fmc")
}

#[test]
fn run_prints_metrics_as_json() {
    let out = fmc(&["run", "fixtures/tasks/force-regulation.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["metrics"];
    assert_eq!(m["stopped"], "completed");
    let f = m["final_force_N"].as_f64().unwrap();
    assert!((f - 22.24).abs() < 0.5, "{f}");
    for k in [
        "settling_time_s",
        "overshoot_pct",
        "contact_impulse_Ns",
        "rms_error_N",
        "peak_force_N",
    ] {
        assert!(m.get(k).is_some(), "missing {k}");
    }
}

#[test]
fn hil_writes_the_series_and_a_bad_cell_is_one_line() {
    let csv = root().join("target/fmc-cli-hil-series.csv");
    let _ = std::fs::remove_file(&csv);
    let out = fmc(&[
        "run",
        "fixtures/tasks/force-regulation.toml",
        "--backend",
        "hil",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_s,force_N,reference_N,z_m"));
    // 25 s at 15 Hz: one row per cycle.
    assert_eq!(lines.count(), 375);

    // A cell file with an unknown key: one line naming file, line and key.
    let bad = root().join("target/fmc-cli-bad-cell.toml");
    std::fs::write(
        &bad,
        "[sensor]\nkind = \"sim\"\nrate = 240\n[arm]\nkind = \"servo-plant\"\n",
    )
    .unwrap();
    let out = fmc(&[
        "run",
        "fixtures/tasks/force-regulation.toml",
        "--cell",
        bad.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("fmc-cli-bad-cell.toml:3:") && err.contains("rate"),
        "{err}"
    );
}

#[test]
fn reproduce_force_control_json_names_every_experiment() {
    let out = fmc(&["reproduce", "force-control", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = v["experiments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    // The ten chapter-4 experiments, the nine contact ones again with the gains read as
    // mm/N per cycle, and two variations.
    assert_eq!(names.len(), 21);
    assert!(names.contains(&"force-tracking-compliant"));
    assert!(names.contains(&"force-regulation-compliant-mm-per-n"));
    let reg = &v["experiments"][3]["metrics"];
    assert!(reg["final_force_N"].as_f64().is_some());
    assert!(reg.get("settling_time_s").is_some());
}
