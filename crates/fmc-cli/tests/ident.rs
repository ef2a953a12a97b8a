//! `fmc ident ...` end to end: the current–torque map of a simulated PR 090 on `--bus sim`,
//! the plan refusal, the trifilar pendulum of appendix B, the payload front end.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::process::Command;

fn fmc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn current_torque_on_the_simulated_pr090_finds_the_module_files_map() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-ident-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("map.toml");
    let (ok, out, err) = fmc(&[
        "ident",
        "current-torque",
        "--bus",
        "sim",
        "--id",
        "3",
        "--bar-length-m",
        "0.6",
        "--bar-mass-kg",
        "0.8",
        "--weight-kg",
        "2.0",
        "--json",
        "--out",
        map.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // Module 3 of the simulated arm is a PR 090: dead band 0.55 A, 100 x 0.04 = 4 N*m/A.
    let db = v["dead_band_A"].as_f64().unwrap();
    let k = v["slope_Nm_per_A"].as_f64().unwrap();
    let r2 = v["r2"].as_f64().unwrap();
    assert!((db - 0.55).abs() / 0.55 < 0.05, "dead band {db}");
    assert!((k - 4.0).abs() / 4.0 < 0.05, "slope {k}");
    assert!(r2 > 0.97 && r2 < 1.0, "r2 {r2}");
    assert_eq!(v["points"].as_array().unwrap().len(), 41);
    assert_eq!(v["schema"], "fmc/ident-current-torque/v1");
    assert!(v["points"][0]["current_A"].is_number(), "{v}");
    assert!(v["points"][0]["torque_Nm"].is_number(), "{v}");
    // Standard error is a pipe: the procedure's progress is one final line.
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("ident current-torque module 3 41 points in "),
        "{err}"
    );
    // Up/down difference per level, 20 levels below the top.
    let h = v["hysteresis_per_level"].as_array().unwrap();
    assert_eq!(h.len(), 20, "{v}");
    assert!(h[0]["current_A"].is_number() && h[0]["down_minus_up_Nm"].is_number());
    // The map records the module it was measured on.
    let text = std::fs::read_to_string(&map).unwrap();
    assert!(text.contains("dead_band_A = ") && text.contains("slope_Nm_per_A = "));
    assert!(text.contains("module_id = 3\n"), "{text}");
    let serial = v["serial"].as_u64().unwrap();
    assert!(text.contains(&format!("serial = {serial}\n")), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The exit status of `fmc` with `args`, and its standard error.
fn status(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const RIG: [&str; 9] = [
    "ident",
    "current-torque",
    "--id",
    "3",
    "--bar-length-m",
    "0.6",
    "--bar-mass-kg",
    "0.8",
    "--weight-kg",
];

#[test]
fn a_static_limit_above_a_third_of_maxcur_is_refused_before_anything_moves() {
    // Module 3 (PR 090) has MaxCur 6 A: the static limit is at most 2 A.
    let mut args = RIG.to_vec();
    args.extend([
        "2.0",
        "--bus",
        "sim",
        "--static-current-a",
        "50",
        "--max-current-a",
        "15",
    ]);
    let (code, err) = status(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--static-current-a") && err.contains("MaxCur") && err.contains("= 2 A"),
        "{err}"
    );
    assert!(!err.contains("homing"), "{err}");
}

#[test]
fn a_real_bus_needs_a_slope_bound_and_the_noise_option_is_for_sim_only() {
    let mut args = RIG.to_vec();
    args.extend(["2.0", "--bus", "socketcan:fmcnone0"]);
    let (code, err) = status(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--slope-bound-nm-per-a"), "{err}");
    let mut args = RIG.to_vec();
    args.extend([
        "2.0",
        "--bus",
        "socketcan:fmcnone0",
        "--slope-bound-nm-per-a",
        "5",
        "--sim-angle-noise-deg",
        "0.5",
    ]);
    let (code, err) = status(&args);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--sim-angle-noise-deg is for a simulated bus"),
        "{err}"
    );
}

#[test]
fn the_thesis_angle_noise_on_the_sim_bus_is_seeded_and_lowers_r2() {
    let run = |seed: &str| {
        let mut args = RIG.to_vec();
        args.extend([
            "2.0",
            "--bus",
            "sim",
            "--sim-angle-noise-deg",
            "0.5",
            "--sim-seed",
            seed,
            "--json",
        ]);
        let (ok, out, err) = fmc(&args);
        assert!(ok, "{err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    let a = run("7");
    let b = run("7");
    assert_eq!(a["r2"], b["r2"]);
    assert_eq!(a["sim_angle_noise_deg"], 0.5);
    let r2 = a["r2"].as_f64().unwrap();
    let db = a["dead_band_A"].as_f64().unwrap();
    let k = a["slope_Nm_per_A"].as_f64().unwrap();
    // The thesis's r2 order (0.9806, 0.9948), and the map still within 5 %.
    assert!(r2 > 0.97 && r2 < 0.999, "r2 {r2}");
    assert!((db - 0.55).abs() / 0.55 < 0.05, "dead band {db}");
    assert!((k - 4.0).abs() / 4.0 < 0.05, "slope {k}");
}

#[test]
fn a_plan_above_the_static_limit_is_refused() {
    let (ok, _, err) = fmc(&[
        "ident",
        "current-torque",
        "--bus",
        "sim",
        "--id",
        "3",
        "--bar-length-m",
        "0.6",
        "--bar-mass-kg",
        "0.8",
        "--weight-kg",
        "2.0",
        "--max-current-a",
        "3.0",
    ]);
    assert!(!ok);
    assert!(err.contains("exceeds the static limit 2 A"), "{err}");
    // A plan the command cannot accept: exit status 2, as every such value.
    let code = |extra: &[&str]| {
        let mut args = vec![
            "ident",
            "current-torque",
            "--bus",
            "sim",
            "--id",
            "3",
            "--bar-length-m",
            "0.6",
            "--bar-mass-kg",
            "0.8",
            "--weight-kg",
            "2.0",
        ];
        args.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_fmc"))
            .args(&args)
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .output()
            .unwrap()
            .status
            .code()
    };
    assert_eq!(code(&["--max-current-a", "3.0"]), Some(2));
}

#[test]
fn trifilar_with_appendix_b_and_the_calibration_runs() {
    let (ok, out, err) = fmc(&[
        "ident",
        "trifilar",
        "--pendulum",
        "fixtures/ident/trifilar-appendix-b.toml",
        "--calibration",
        "fixtures/ident/trifilar-calibration.toml",
        "--mass-kg",
        "5",
        "--period-s",
        "1.9",
        "--cycles",
        "10",
        "--knife-edge",
        "0.05,0.055,0.04",
        "--knife-edge",
        "0.052,0.055,0.042",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let m = &v["measurement"];
    // J = M g r^2 T^2 / (4 pi^2 L) with M = 8.671 kg, r = 0.3571 m, T = 1.9 s, L = 1.8288 m.
    let want = 8.671 * 9.80665 * 0.3571f64.powi(2) * 1.9f64.powi(2)
        / (4.0 * std::f64::consts::PI.powi(2) * 1.8288);
    assert!((m["total_kgm2"].as_f64().unwrap() - want).abs() < 1e-9);
    assert!(m["corrected_kgm2"].as_f64().unwrap() < m["object_kgm2"].as_f64().unwrap());
    assert!((v["knife_edge"]["com_m"][0].as_f64().unwrap() - 0.051).abs() < 1e-12);
}

#[test]
fn payload_is_the_tool_identification() {
    let (ok, out, _) = fmc(&["ident", "payload", "--help"]);
    assert!(ok);
    assert!(out.contains("--observations"));
}
