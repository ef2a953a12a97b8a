//! `fmc fma ...` and `fmc reproduce fma` end to end.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] functions

use std::path::PathBuf;
use std::process::{Command, Output};

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .output()
        .expect("run fmc")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "fmc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON output")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fmc-cli-fma-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn gear_train_gives_the_thesis_coefficients() {
    let v = json(&fmc(&["fma", "gear-train", "--json"]));
    assert_eq!(v["schema"], "fmc/fma-gear-train/v1");
    let g = |k: &str| v[k].as_f64().unwrap();
    assert!((g("g1") - 0.007341).abs() < 5e-7);
    assert!((g("g2") + 0.10111).abs() < 5e-6);
    assert!((g("rho") - 13.77).abs() < 5e-3);
    let other = json(&fmc(&[
        "fma",
        "gear-train",
        "--r10",
        "3",
        "--hypo",
        "100",
        "--json",
    ]));
    assert!((other["g2"].as_f64().unwrap() + 1.0 / 15.0).abs() < 1e-12);
    let bad = fmc(&["fma", "gear-train", "--r9", "0"]);
    assert!(!bad.status.success());
    assert_eq!(
        String::from_utf8_lossy(&bad.stderr)
            .trim_end()
            .lines()
            .count(),
        1
    );
}

#[test]
fn simulate_writes_the_csv_and_reports_json() {
    let dir = scratch("sim");
    let csv = dir.join("run.csv");
    let v = json(&fmc(&[
        "fma",
        "simulate",
        "--model",
        "coupled",
        "--duration",
        "1",
        "--seed",
        "3",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["schema"], "fmc/fma-simulate/v1");
    assert_eq!(v["model"], "coupled");
    assert!(v["summary"]["all"]["pos_max_rad"].as_f64().unwrap() < 0.01);
    assert!(v["energy_residual_J"].as_f64().unwrap().abs() < 1e-3);
    assert!(v["energy"]["electrical_in_J"].as_f64().unwrap() > 0.0);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with(
            "t_s,q_rad,qd_rad_per_s,q_des_rad,qd_des_rad_per_s,v1_V,v2_V,i1_A,i2_A,\
             qd_m1_rad_per_s,qd_m2_rad_per_s,tau_m1_Nm,tau_m2_Nm,tau_ext_Nm"
        ),
        "{header}"
    );
    assert_eq!(text.lines().count(), 1002);
    let bad = fmc(&["fma", "simulate", "--criterion", "fastest"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown criterion"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_lists_every_class_and_envelope_regions_nest() {
    let v = json(&fmc(&["fma", "compare", "--json"]));
    assert_eq!(v["schema"], "fmc/fma-compare/v1");
    let rows = v["classes"].as_array().unwrap();
    assert_eq!(rows.len(), 7);
    assert!(rows.iter().any(|r| r["class"] == "FfA"));
    let e = json(&fmc(&[
        "fma", "envelope", "--class", "FVA", "--nodes", "120", "--json",
    ]));
    let a = |k: &str| e["area_Nm_rad_per_s"][k].as_f64().unwrap();
    assert!(a("C") < a("E") && a("E") < a("R"));
    let bad = fmc(&["fma", "envelope", "--class", "XYZ"]);
    assert!(!bad.status.success());
}

#[test]
fn reproduce_fma_writes_the_report_and_figures() {
    let dir = scratch("repro");
    let out = fmc(&[
        "reproduce",
        "fma",
        "--out",
        dir.to_str().unwrap(),
        "--docs",
        "-",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("fma/report.md")).unwrap();
    assert!(report.contains("Table 6-2 side by side"));
    assert!(report.contains("Readings of the thesis"));
    for f in [
        "fig5-7-position.svg",
        "fig5-8-velocity.svg",
        "fig5-9-voltage.svg",
        "fig5-10-speed.svg",
        "fig5-11-torque.svg",
        "fig5-13-envelope.svg",
    ] {
        let p = dir.join("fma").join(f);
        assert!(
            std::fs::read_to_string(&p).unwrap().starts_with("<svg"),
            "{f}"
        );
        assert!(report.contains(f));
    }
    std::fs::remove_dir_all(&dir).ok();
}
