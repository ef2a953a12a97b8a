//! `fmc task check` and `fmc run --robot`: a task file checked and printed in SI, a bad one
//! refused in one line naming file, line and key; a task run on the 7-DOF arm.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run fmc")
}

#[test]
fn task_check_prints_every_fixture_in_si() {
    for name in [
        "force-regulation",
        "force-tracking",
        "compliant-retract",
        "surface-following",
        "deburring-pass",
        "pcb-insertion",
        "hand-guiding",
        "fixture-hand-push",
    ] {
        let out = fmc(&["task", "check", &format!("fixtures/tasks/{name}.toml")]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            text.starts_with(&format!("task {name}")) || text.contains("task "),
            "{text}"
        );
        assert!(text.contains("phase 1 `"), "{name}: {text}");
    }
    // The thesis's per-cycle gains, read at 15 Hz: 0.1 mm/lbf per cycle is
    // 2.248e-5 m/N per cycle, 3.372e-4 m/s per N; 0.01 mm/lbf per cycle of integral gain
    // is 5.058e-4 m/s² per N.
    let out = fmc(&["task", "check", "fixtures/tasks/force-regulation.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("K_P 3.3721e-4 m/s per N (2.2481e-5 m/N per cycle)"),
        "{text}"
    );
    assert!(
        text.contains("K_I 5.0582e-4 m/s² per N (2.2481e-6 m/N per cycle)"),
        "{text}"
    );
    assert!(
        text.contains("until    normal force > 1.112055 N (contact) -> contact"),
        "{text}"
    );
}

#[test]
fn a_bad_task_is_one_line_naming_file_line_and_key() {
    let dir = std::env::temp_dir().join(format!("fmc-task-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.toml");
    std::fs::write(
        &p,
        "name = 'bad'\nrobot = 'r.toml'\nrate_hz = 50\nduration_s = 5\n\n[[phase]]\nname = 'p'\nkind = 'pid'\nkp_m_per_s_per_n = 1e-3\n[phase.axes]\nz = { force_n = 5, force_lbf = 1 }\n",
    )
    .unwrap();
    let out = fmc(&["task", "check", p.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.toml:11: phase[1].axes.z.force_lbf: give `force` in one unit only"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn run_takes_another_robot() {
    let out = fmc(&[
        "run",
        "fixtures/tasks/hand-guiding.toml",
        "--robot",
        "fixtures/robots/redundant7.urdf",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["metrics"]["stopped"], "completed");
    assert_eq!(v["task"], "hand-guiding");
}
