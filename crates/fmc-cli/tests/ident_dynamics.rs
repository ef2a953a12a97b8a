//! `fmc ident dynamics` end to end: the simulated arm without noise gives back the robot
//! file (its `fmc dynamics` torques are the original's), a recorded run (CSV) is fitted and
//! validated on its held-out end, and an inconsistent estimate fails without writing.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)] // helpers outside #[test] fns; the measured numbers on stderr

use std::path::PathBuf;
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

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fmc-cli-ident-dyn-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const ROBOT: &str = "fixtures/robots/powercube.toml";

fn torques(robot: &str) -> Vec<f64> {
    let (ok, out, err) = fmc(&[
        "dynamics",
        robot,
        "--q",
        "0.3,-0.4,0.9,0.2,0.7,-0.5",
        "--qd",
        "0.5,-0.2,0.3,1,-0.4,0.8",
        "--qdd",
        "1,0.5,-0.5,0.2,0.1,-1",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    v["tau_Nm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn assert_keys(v: &serde_json::Value) {
    for k in [
        "base_parameters",
        "condition_number",
        "noise_sigma_Nm",
        "residual_rms_Nm",
        "validation",
        "inconsistent_links",
        "physically_consistent",
        "written",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}: {v}");
    }
    let p = &v["base_parameters"][0];
    for k in ["name", "unit", "value", "std_dev"] {
        assert!(p.get(k).is_some(), "base parameter without {k}: {p}");
    }
    for k in ["relative_rms", "relative_rms_per_joint", "max_abs_error_Nm"] {
        assert!(v["validation"].get(k).is_some(), "validation without {k}");
    }
}

#[test]
fn simulated_arm_without_noise_gives_back_the_robot_file() {
    let dir = temp_dir("sim");
    let out = dir.join("identified.toml");
    let (ok, stdout, err) = fmc(&[
        "ident",
        "dynamics",
        ROBOT,
        "--simulate",
        "--noise-nm",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_keys(&v);
    assert_eq!(v["mode"], "simulate");
    assert_eq!(v["written"], true);
    assert_eq!(v["inconsistent_links"].as_array().unwrap().len(), 0);
    let n = v["base_parameter_count"].as_u64().unwrap() as usize;
    assert_eq!(v["base_parameters"].as_array().unwrap().len(), n);
    assert_eq!(v["noise_sigma_Nm"].as_array().unwrap().len(), 6);
    assert!(v["condition_number"].as_f64().unwrap() >= 1.0);
    let beta_err = v["largest_base_parameter_error_rel"].as_f64().unwrap();
    assert!(beta_err < 1e-9, "base parameters off by {beta_err:e}");
    let held = v["validation"]["relative_rms"].as_f64().unwrap();
    assert!(held < 1e-9, "held-out relative RMS {held:e}");

    // The identified robot file reloads, and its torques are the original's.
    let want = torques(ROBOT);
    let got = torques(out.to_str().unwrap());
    let scale = want.iter().map(|t| t.abs()).fold(0.0, f64::max);
    for (g, w) in got.iter().zip(&want) {
        assert!(
            (g - w).abs() <= 1e-6 * scale,
            "identified {got:?} vs original {want:?}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn recorded_run_is_fitted_and_validated_on_its_held_out_end() {
    use fmc_ident::{
        ExcitationLimits, FourierTrajectory, FrictionTerms, IdentifiedArm, SensorNoise,
        simulate_run,
    };
    let dir = temp_dir("data");
    let model = fmc_model::load(&PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/robots/powercube.toml"
    )))
    .unwrap();
    let arm = IdentifiedArm::new(model, vec![FrictionTerms::none().friction(&[]).unwrap(); 6]);
    let limits = ExcitationLimits::from_chain(&arm.chain, 0.1, std::f64::consts::PI, 1.5, 4.0);
    let trajectory = FourierTrajectory::random(&limits, 0.1, 5, 7);
    let noise = SensorNoise {
        position: 1e-5,
        torque: 0.02,
    };
    let run = simulate_run(&arm, &trajectory, 20.0, 1e-3, 50.0, 2.0, noise, 5).unwrap();
    let csv = dir.join("run.csv");
    std::fs::write(&csv, run.to_csv()).unwrap();
    let out = dir.join("identified.toml");
    let (ok, stdout, err) = fmc(&[
        "ident",
        "dynamics",
        ROBOT,
        "--data",
        csv.to_str().unwrap(),
        "--decimate",
        "10",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_keys(&v);
    assert_eq!(v["mode"], "data");
    let held = v["validation"]["relative_rms"].as_f64().unwrap();
    eprintln!(
        "recorded run: {} samples, cond {:.1}, noise sigma {}, held-out relative RMS {held:.2e}, \
         inconsistent links {}, written {}",
        v["samples"],
        v["condition_number"],
        v["noise_sigma_Nm"],
        v["inconsistent_links"],
        v["written"]
    );
    assert!(held < 0.02, "held-out relative RMS {held}");
    assert_eq!(ok, v["written"] == true, "{err}");
    assert_eq!(out.exists(), ok);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_inconsistent_estimate_is_printed_then_refused() {
    // The simulated arm is frictionless: fitted friction columns come out slightly
    // negative on some joints.
    let dir = temp_dir("bad");
    let out = dir.join("identified.toml");
    let (ok, stdout, err) = fmc(&[
        "ident",
        "dynamics",
        ROBOT,
        "--friction",
        "coulomb-viscous",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(!ok);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_keys(&v);
    assert_eq!(v["physically_consistent"], false);
    assert_eq!(v["written"], false);
    assert!(!out.exists());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("not physically consistent"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
