//! Scripting `fmc`: fixtures found from any directory, schema-tagged JSON, and progress
//! that writes nothing but a final line when standard error is not a terminal.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh empty directory, far from the repository.
fn elsewhere(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fmc-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn fmc_in(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .current_dir(dir)
        .env_remove("FMC_FIXTURES")
        .args(args)
        .output()
        .expect("run fmc")
}

fn stderr_lines(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn reproduce_finds_its_fixtures_from_any_directory() {
    let dir = elsewhere("reproduce");
    let out = fmc_in(&dir, &["reproduce", "force-control", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["schema"], "fmc/reproduce-force-control/v1");
    assert_eq!(v["experiments"].as_array().unwrap().len(), 21);
    // Standard error is a pipe here: no progress, one final line — besides the warnings
    // of the cork-pad runs' safe stops (the supervisor stops their train of impacts).
    let all = stderr_lines(&out);
    let (stops, err): (Vec<String>, Vec<String>) = all
        .into_iter()
        .partition(|l| l.contains(" WARN ") && l.contains("safe stop"));
    assert!(stops.iter().all(|l| l.contains("contact")), "{stops:?}");
    assert_eq!(err.len(), 1, "{err:?}");
    assert!(
        err[0].starts_with("reproduce force-control 21 experiments in "),
        "{err:?}"
    );
    assert!(!err[0].contains('\r'), "{err:?}");

    // --fixtures, then FMC_FIXTURES, name the one place looked in when it lacks the file.
    let out = fmc_in(
        &dir,
        &["--fixtures", "no-such-dir", "reproduce", "force-control"],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = stderr_lines(&out);
    assert_eq!(err.len(), 1, "{err:?}");
    assert!(
        err[0].contains("robots/powercube.toml") && err[0].contains("no-such-dir (--fixtures)"),
        "{err:?}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .current_dir(&dir)
        .env("FMC_FIXTURES", dir.join("nothing-here"))
        .args(["reproduce", "force-control"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("(FMC_FIXTURES)"),
        "{out:?}"
    );
    // An explicit fixtures directory works from anywhere too.
    let fixtures = root().join("fixtures");
    let out = fmc_in(
        &dir,
        &[
            "--fixtures",
            fixtures.to_str().unwrap(),
            "reproduce",
            "force-control",
            "--json",
        ],
    );
    assert!(out.status.success(), "{out:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_hil_run_in_a_pipe_writes_one_final_line_and_tagged_json() {
    let dir = elsewhere("hil");
    let task = root().join("fixtures/tasks/force-regulation.toml");
    let csv = dir.join("series.csv");
    let out = fmc_in(
        &dir,
        &[
            "run",
            task.to_str().unwrap(),
            "--backend",
            "hil",
            "--json",
            "--csv",
            csv.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["schema"], "fmc/run/v1");
    let err = stderr_lines(&out);
    assert_eq!(err.len(), 1, "{err:?}");
    assert!(
        err[0].starts_with("run ") && err[0].contains(" completed in "),
        "{err:?}"
    );
    // The series: one header convention, bounded numbers.
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("t_s,force_N,reference_N,z_m,x_m,y_m,phase_index")
    );
    for line in lines {
        for cell in line.split(',') {
            assert!(cell.len() <= 17, "{cell}");
            let x: f64 = cell.parse().unwrap();
            assert!(x.is_finite());
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_json_output_names_its_schema() {
    let dir = elsewhere("schemas");
    let pc = root().join("fixtures/robots/powercube.toml");
    let pc = pc.to_str().unwrap();
    for (args, schema) in [
        (vec!["model", "show", pc, "--json"], "fmc/model-show/v1"),
        (vec!["fk", pc, "--q", "0,0,0,0,0,0", "--json"], "fmc/fk/v1"),
        (
            vec!["jacobian", pc, "--q", "0,0,0,0,0,0", "--json"],
            "fmc/jacobian/v1",
        ),
        (
            vec!["dynamics", pc, "--q", "0,0,0,0,0,0", "--json"],
            "fmc/dynamics/v1",
        ),
        (
            vec![
                "simulate",
                pc,
                "--tau",
                "0,0,0,0,0,0",
                "--duration",
                "0.01",
                "--json",
            ],
            "fmc/simulate/v1",
        ),
        (vec!["fma", "gear-train", "--json"], "fmc/fma-gear-train/v1"),
        (
            vec!["fma", "envelope", "--nodes", "20", "--json"],
            "fmc/fma-envelope/v1",
        ),
        (
            vec!["powercube", "scan", "--bus", "sim:2", "--json"],
            "fmc/powercube-scan/v1",
        ),
        (
            vec!["powercube", "status", "--bus", "sim:2", "--json"],
            "fmc/powercube-status/v1",
        ),
    ] {
        let out = fmc_in(&dir, &args);
        assert!(out.status.success(), "{args:?}: {out:?}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["schema"], schema, "{args:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
