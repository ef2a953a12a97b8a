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
        "time_to_band_2pct_s",
        "tool_displacement_max_m",
        "tool_speed_max_m_per_s",
        "path_error_rms_m",
        "path_error_max_m",
        "push_displacement_max_m",
        "push_force_max_N",
    ] {
        assert!(m.get(k).is_some(), "missing {k}");
    }
    // The force metrics are over the contact phase; it touched.
    assert_eq!(m["force_phases"], serde_json::json!(["contact"]));
    assert_eq!(m["contact_made"], true);
    assert_eq!(v["phases"][0], "approach");
    // It pressed 9 mm into nothing but the surface: along its line, off it by nothing.
    let d = m["tool_displacement_max_m"].as_f64().unwrap();
    assert!((0.005..0.015).contains(&d), "{d}");
    assert!(m["path_error_max_m"].as_f64().unwrap() < 1e-4);
    assert!(
        m["push_displacement_max_m"].is_null(),
        "no phase yields to a push"
    );
}

/// `fixtures/tasks/NAME.toml` with its relative paths made absolute and `edit` applied,
/// written to `target/` as `file`.
fn task_copy(name: &str, file: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let dir = root().join("fixtures");
    let text = std::fs::read_to_string(dir.join(format!("tasks/{name}.toml")))
        .unwrap()
        .replace("\"../", &format!("\"{}/", dir.display()));
    let path = root().join("target").join(file);
    std::fs::write(&path, edit(text)).unwrap();
    path
}

#[test]
fn a_contact_task_that_never_touches_warns_and_exits_4() {
    // Surface following stopped after 1 s, before the approach reaches the surface.
    let task = task_copy("surface-following", "fmc-cli-no-contact.toml", |t| {
        t.replace("duration_s = 18.0", "duration_s = 1.0")
    });
    let out = fmc(&["run", task.to_str().unwrap(), "--json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(
        err.contains("warning:") && err.contains("never made contact"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["metrics"]["contact_made"], false);
    assert_eq!(v["metrics"]["stopped"], "completed");
    // A task without a force phase has no contact to make: success, `null`.
    let out = fmc(&["run", "fixtures/tasks/hand-guiding.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["metrics"];
    assert!(
        m["contact_made"].is_null() && m["rms_error_N"].is_null(),
        "{m}"
    );
    // 2 mm/s per N over the pushes: tens of millimetres, the push's 10.8 N.
    let push = m["push_displacement_max_m"].as_f64().unwrap();
    assert!((0.05..0.08).contains(&push), "{push}");
    let f = m["push_force_max_N"].as_f64().unwrap();
    assert!((10.0..12.0).contains(&f), "{f}");
}

#[test]
fn run_on_another_robot_takes_tip_and_lock() {
    let robot = "fixtures/robots/redundant7.urdf";
    let task = "fixtures/tasks/hand-guiding.toml";
    let out = fmc(&["run", task, "--robot", robot, "--tip", "tool0", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A joint that is not in the file, a link that is not: usage errors naming them.
    for (flag, value, named) in [
        ("--lock", "no_such_joint=0.1", "no_such_joint"),
        ("--tip", "no_such_link", "no_such_link"),
    ] {
        let out = fmc(&["run", task, "--robot", robot, flag, value]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(err.contains(named), "{err}");
    }
    let out = fmc(&["run", task, "--robot", robot, "--lock", "joint_a7"]);
    assert_eq!(out.status.code(), Some(2));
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
    assert_eq!(
        lines.next(),
        Some("t_s,force_N,reference_N,z_m,x_m,y_m,phase_index")
    );
    // 25 s at 15 Hz: one row per cycle, from the approach (phase 0) into contact (1).
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 375);
    assert!(rows.iter().all(|r| r.len() == 7));
    assert_eq!(rows[0][6], 0.0);
    assert_eq!(rows.last().unwrap()[6], 1.0);
    // The tool moves along z only: x and y stay at the start.
    assert!(
        rows.iter()
            .all(|r| (r[4] - rows[0][4]).abs() < 1e-4 && (r[5] - rows[0][5]).abs() < 1e-4)
    );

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
    // Every experiment names the robot it ran on.
    for e in v["experiments"].as_array().unwrap() {
        assert_eq!(e["robot"], "powercube-6dof", "{e}");
    }
    assert!(names.contains(&"force-tracking-compliant"));
    assert!(names.contains(&"force-regulation-compliant-mm-per-n"));
    let reg = &v["experiments"][3]["metrics"];
    assert!(reg["final_force_N"].as_f64().is_some());
    assert!(reg.get("settling_time_s").is_some());
}
