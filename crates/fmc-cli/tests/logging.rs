//! The CLI's log events on stderr: warnings by default, `-v` info, `-q` errors only,
//! `--log-format json` one JSON object per line, `RUST_LOG` over the flags; stdout stays
//! the command's output.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn fmc(args: &[&str], rust_log: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fmc"));
    c.args(args)
        .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
        .env_remove("RUST_LOG");
    if let Some(l) = rust_log {
        c.env("RUST_LOG", l);
    }
    c.output().unwrap()
}

const RUN: [&str; 3] = ["run", "fixtures/tasks/pcb-insertion.toml", "--json"];

#[test]
fn verbosity_flags_and_rust_log_choose_what_reaches_stderr() {
    let quiet_default = fmc(&RUN, None);
    assert!(quiet_default.status.success());
    let stderr = String::from_utf8_lossy(&quiet_default.stderr);
    assert!(!stderr.contains("INFO"), "info events by default: {stderr}");
    serde_json::from_slice::<serde_json::Value>(&quiet_default.stdout).expect("stdout is the JSON");

    let v = fmc(&["-v", RUN[0], RUN[1], RUN[2]], None);
    let stderr = String::from_utf8_lossy(&v.stderr);
    assert!(
        stderr.contains("INFO") && stderr.contains("sensor biased"),
        "{stderr}"
    );
    serde_json::from_slice::<serde_json::Value>(&v.stdout).expect("logs stay off stdout");

    let q = fmc(&["-q", RUN[0], RUN[1], RUN[2]], None);
    assert!(
        q.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&q.stderr)
    );

    let j = fmc(
        &["-v", "--log-format", "json", RUN[0], RUN[1], RUN[2]],
        None,
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&j.stderr)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert!(
        lines
            .iter()
            .any(|e| e["level"] == "INFO" && e["target"] == "fmc_cell::cell")
    );

    let env = fmc(&RUN, Some("fmc_cell=debug"));
    let stderr = String::from_utf8_lossy(&env.stderr);
    assert!(
        stderr.contains("DEBUG"),
        "RUST_LOG over the default: {stderr}"
    );
}

#[test]
fn progress_is_one_final_line_when_stderr_is_not_a_terminal() {
    let out = fmc(&["fma", "envelope", "--nodes", "11"], None);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains('\r'), "in-place redraws into a pipe: {err:?}");
    assert_eq!(err.lines().count(), 1, "{err:?}");
    assert!(err.contains("done"), "{err:?}");
}
