//! The `fmc` binary end to end: outputs of the kinematics and dynamics commands, and
//! one-line errors with non-zero exit codes for bad input.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] functions

use std::path::PathBuf;
use std::process::{Command, Output};

fn fixture(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/robots")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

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

fn one_line_error(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "error is not one line: {err:?}"
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    err
}

#[test]
fn fk_json_at_zero_is_the_folded_pose() {
    let pc = fixture("powercube.toml");
    let v = json(&fmc(&["fk", &pc, "--q", "0,0,0,0,0,0", "--json"]));
    assert_eq!(v["schema"], "fmc/fk/v1");
    assert!(v["rpy_rad"].is_array() && v["xyz_m"].is_array(), "{v}");
    let t = v["T_si"].as_array().unwrap();
    assert_eq!(t.len(), 4);
    let at = |r: usize, c: usize| t[r][c].as_f64().unwrap();
    // Hand value (tests/fk_by_hand.rs of fmc-kinematics): R = diag(1, −1, −1), p = (0, 0, d4 − a2).
    assert!((at(0, 0) - 1.0).abs() < 1e-12 && (at(1, 1) + 1.0).abs() < 1e-12);
    assert!((at(2, 3) - 0.1475).abs() < 1e-12);
    assert_eq!(
        t[3].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect::<Vec<_>>(),
        vec![0.0, 0.0, 0.0, 1.0]
    );
}

#[test]
fn degrees_and_radians_agree() {
    let pc = fixture("powercube.toml");
    let a = json(&fmc(&[
        "fk",
        &pc,
        "--q",
        "30,-30,45,20,-50,70",
        "--deg",
        "--json",
    ]));
    let q: Vec<String> = [30.0f64, -30.0, 45.0, 20.0, -50.0, 70.0]
        .iter()
        .map(|d| d.to_radians().to_string())
        .collect();
    let b = json(&fmc(&["fk", &pc, "--q", &q.join(","), "--json"]));
    for r in 0..4 {
        for c in 0..4 {
            let (x, y) = (
                a["T_si"][r][c].as_f64().unwrap(),
                b["T_si"][r][c].as_f64().unwrap(),
            );
            assert!((x - y).abs() < 1e-12);
        }
    }
}

#[test]
fn jacobian_json_has_six_rows_of_n() {
    let arm = fixture("redundant7.urdf");
    let v = json(&fmc(&[
        "jacobian",
        &arm,
        "--q",
        "0.1,0.2,0.3,-1.2,0.4,0.5,0.6",
        "--json",
    ]));
    assert_eq!(v["schema"], "fmc/jacobian/v1");
    let j = v["J_si"].as_array().unwrap();
    assert_eq!(j.len(), 6);
    assert!(j.iter().all(|r| r.as_array().unwrap().len() == 7));
    // Joint 1 turns about the base z axis: its angular column is (0, 0, 1).
    assert!((j[5][0].as_f64().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn ik_reaches_the_pose_fk_reports() {
    let pc = fixture("powercube.toml");
    for solver in ["analytic", "dls"] {
        let v = json(&fmc(&[
            "ik",
            &pc,
            "--pose",
            "0.35,0.1,0.05,180,0,45",
            "--deg",
            "--solver",
            solver,
            "--json",
        ]));
        assert!(v["position_error_m"].as_f64().unwrap() < 1e-9);
        assert_eq!(v["schema"], "fmc/ik/v1");
        // --deg: the angles printed are degrees, and the keys say so.
        assert!(v["orientation_error_deg"].as_f64().unwrap() < 1e-9);
        let q: Vec<String> = v["q_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.to_string())
            .collect();
        let t = json(&fmc(&["fk", &pc, "--q", &q.join(","), "--deg", "--json"]));
        assert!((t["T_si"][0][3].as_f64().unwrap() - 0.35).abs() < 1e-9);
        assert!((t["T_si"][1][3].as_f64().unwrap() - 0.1).abs() < 1e-9);
        assert!((t["T_si"][2][3].as_f64().unwrap() - 0.05).abs() < 1e-9);
    }
}

#[test]
fn model_show_names_joints_and_mass() {
    let out = fmc(&["model", "show", &fixture("powercube.toml")]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("6 joints"));
    assert!(text.contains("total mass 16.500 kg"));
    assert!(text.contains("PR 110"));
}

#[test]
fn dynamics_json_keys_and_consistency() {
    let pc = fixture("powercube.toml");
    let v = json(&fmc(&[
        "dynamics",
        &pc,
        "--q",
        "0.3,-0.4,0.9,0.2,0.7,-0.5",
        "--qd",
        "0.5,-0.2,0.3,1,-0.4,0.8",
        "--qdd",
        "1,0.5,-0.5,0.2,0.1,-1",
        "--json",
    ]));
    let get = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    assert_eq!(v["schema"], "fmc/dynamics/v1");
    let (tau, g, c) = (get("tau_Nm"), get("g_Nm"), get("c_Nm"));
    let m: Vec<Vec<f64>> = v["M_si"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    let qdd = [1.0, 0.5, -0.5, 0.2, 0.1, -1.0];
    for i in 0..6 {
        let mq: f64 = (0..6).map(|j| m[i][j] * qdd[j]).sum();
        assert!((tau[i] - (mq + c[i] + g[i])).abs() < 1e-9);
    }
}

#[test]
fn simulate_writes_a_csv_trajectory_and_conserves_energy_without_torque() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("traj.csv");
    let v = json(&fmc(&[
        "simulate",
        &fixture("powercube.toml"),
        "--tau",
        "0,0,0,0,0,0",
        "--q0",
        "0,-30,45,0,30,0",
        "--deg",
        "--duration",
        "0.5",
        "--dt",
        "0.001",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(v["schema"], "fmc/simulate/v1");
    assert_eq!(v["steps"].as_u64(), Some(500));
    // --deg: the final joint values are in degrees, and the keys say so.
    assert_eq!(v["q_deg"].as_array().unwrap().len(), 6, "{v}");
    assert_eq!(v["qd_deg_per_s"].as_array().unwrap().len(), 6, "{v}");
    let (e0, e1) = (
        v["energy_start_J"].as_f64().unwrap(),
        v["energy_end_J"].as_f64().unwrap(),
    );
    assert!((e0 - e1).abs() < 1e-5, "energy {e0} -> {e1}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 502);
    assert!(lines[0].starts_with("t_s,q1_deg,q2_deg,"), "{}", lines[0]);
    assert!(lines[0].contains(",qd1_deg_per_s,"), "{}", lines[0]);
    assert!(lines[0].ends_with(",kinetic_J,potential_J,total_J"));
    assert_eq!(lines[1].split(',').count(), 1 + 12 + 3);
    // The first row is the start: q2 = -30 deg, printed without float noise.
    assert_eq!(lines[1].split(',').nth(2), Some("-30"), "{}", lines[1]);
    for cell in lines[2].split(',') {
        assert!(cell.len() <= 17, "{cell} in {}", lines[2]);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_gives_one_line_errors() {
    let pc = fixture("powercube.toml");
    let e = one_line_error(&fmc(&["fk", "no-such-file.toml", "--q", "1"]));
    assert!(e.contains("no-such-file.toml"));
    let e = one_line_error(&fmc(&["fk", &pc, "--q", "1,2"]));
    assert!(e.contains("6 joints"));
    let e = one_line_error(&fmc(&["fk", &pc, "--q", "1,x,3"]));
    assert!(e.contains("`x`"));
    let e = one_line_error(&fmc(&["fk", &pc, "--q", "nan,1,1,1,1,1"]));
    assert!(e.contains("not finite"));
    let e = one_line_error(&fmc(&["fk", &pc]));
    assert!(e.contains("--q"));
    let e = one_line_error(&fmc(&["ik", &pc, "--pose", "3,0,0,0,0,0"]));
    assert!(e.contains("out of reach"));
    let e = one_line_error(&fmc(&["ik", &pc, "--pose", "1,2,3"]));
    assert!(e.contains("6 values"));
    one_line_error(&fmc(&["no-such-command"]));
    let e = one_line_error(&fmc(&[
        "simulate",
        &pc,
        "--tau",
        "0,0,0,0,0,0",
        "--duration",
        "-1",
    ]));
    assert!(e.contains("--duration"));
    let dir = std::env::temp_dir().join(format!("fmc-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "name = \"x\"\n[[joint]]\nalpha = 0.0\n[[link]]\nmass = -1.0\n",
    )
    .unwrap();
    let e = one_line_error(&fmc(&["model", "show", bad.to_str().unwrap()]));
    assert!(e.contains("bad.toml:5") && e.contains("mass"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn exit_statuses_tell_usage_from_failure_and_keep_the_hints() {
    let pc = fixture("powercube.toml");
    let out = fmc(&["--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        help.contains("Exit status: 0 success; 1 an error") && help.contains("3 a safety stop"),
        "{help}"
    );
    // A typo: usage (2), with clap's suggestion on the one line.
    let out = fmc(&["simulat"]);
    assert_eq!(out.status.code(), Some(2));
    let e = one_line_error(&out);
    assert!(e.contains("tip:") && e.contains("'simulate'"), "{e}");
    let out = fmc(&["fk", &pc, "--q", "0,0,0,0,0,0", "--jsn"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(one_line_error(&out).contains("'--json'"));
    // A value the command cannot accept: usage (2).
    let out = fmc(&["fk", &pc, "--q", "1,2"]);
    assert_eq!(out.status.code(), Some(2));
    let out = fmc(&["simulate", &pc, "--tau", "0,0,0,0,0,0", "--duration", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    // A file that is not there, a pose out of reach: failures (1).
    assert_eq!(
        fmc(&["fk", "no-such-file.toml", "--q", "1"]).status.code(),
        Some(1)
    );
    let out = fmc(&["ik", &pc, "--pose", "3,0,0,0,0,0"]);
    assert_eq!(out.status.code(), Some(1));
}
