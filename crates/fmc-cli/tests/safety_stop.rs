//! `fmc run` on a task whose force limit is crossed: a safety stop is a result, printed
//! with its axis, value, limit and cycle, and the exit status is 3 (0 completed, 1 error,
//! 2 usage), as `fmc run --help` says.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn a_force_limit_stop_exits_3_and_names_axis_value_limit_and_cycle() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-safety-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fixtures = root().join("fixtures");
    let text = std::fs::read_to_string(fixtures.join("tasks/deburring-pass.toml"))
        .unwrap()
        .replace(
            "robot = \"../robots/powercube.toml\"",
            &format!(
                "robot = {:?}",
                fixtures.join("robots/powercube.toml").display().to_string()
            ),
        )
        .replace(
            "environment = \"../environments/ramp.toml\"",
            &format!(
                "environment = {:?}",
                fixtures
                    .join("environments/ramp.toml")
                    .display()
                    .to_string()
            ),
        );
    assert!(text.contains("max_force_n = 25.0"));
    // A limit below the 10 N reference: refused before the arm moves, naming the key.
    let refused = dir.join("refused.toml");
    std::fs::write(
        &refused,
        text.replace("max_force_n = 25.0", "max_force_n = 6.0"),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["run", refused.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(out.stdout.is_empty());
    assert!(
        err.contains("refused.toml:") && err.contains("above the force limit of 6 N"),
        "{err}"
    );
    // A limit just above the reference: the burrs push the force past it mid-run.
    let text = text.replace("max_force_n = 25.0", "max_force_n = 10.3");
    let task = dir.join("limited.toml");
    std::fs::write(&task, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["run", task.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["metrics"]["stopped"], "force-limit");
    assert_eq!(v["stop"]["code"], "force-limit");
    assert_eq!(v["stop"]["axis"], "Fz", "{}", v["stop"]);
    assert_eq!(v["stop"]["limit"].as_f64(), Some(10.3));
    assert!(v["stop"]["value"].as_f64().unwrap().abs() > 10.3);
    assert!(v["stop"]["cycle"].as_u64().unwrap() > 0);
    // The same run completes with the fixture's own 25 N limit: exit 0.
    let ok = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .current_dir(root())
        .args(["run", "fixtures/tasks/deburring-pass.toml"])
        .output()
        .unwrap();
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
