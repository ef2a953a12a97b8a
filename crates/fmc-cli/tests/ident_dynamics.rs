//! `fmc ident dynamics` end to end: the simulated arm without noise gives back the robot
//! file (its `fmc dynamics` torques are the original's), a recorded run (CSV) is fitted and
//! validated on its held-out end, an inconsistent estimate fails without writing, the
//! 7-DOF arm's runs are physically consistent (completed when a noisy one needs it) with
//! their base parameters kept, the 7-joint gripper arm's noisy default run fits to the
//! sensor noise, the reported standard deviations are calibrated,
//! simulated friction is recovered and written beside the robot file, and the header of a
//! file made from a URDF records the tip and the locked joints.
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
    let run = simulate_run(&arm, &trajectory, 20.0, 1e-3, 400.0, 40.0, noise, 5).unwrap();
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
    // The simulated arm is frictionless (no --sim-friction): fitted friction columns come
    // out slightly negative on some joints.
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

/// The base parameters of a written robot file (the regrouping of `fmc ident dynamics`
/// with the same seed), against the JSON's estimates: the largest relative difference.
fn base_parameter_change(
    robot: &std::path::Path,
    written: &std::path::Path,
    v: &serde_json::Value,
) -> f64 {
    use fmc_ident::{BaseParameters, FrictionTerms, chain_parameters};
    let prior = fmc_model::load(robot).unwrap();
    let chain = fmc_kinematics::Chain::from_model(&prior);
    let base = BaseParameters::find(&chain, FrictionTerms::none(), 200, 1).unwrap();
    let model = fmc_model::load(written).unwrap();
    let theta = chain_parameters(
        &fmc_kinematics::Chain::from_model(&model),
        &FrictionTerms::none(),
        &[],
    );
    let beta = base.project(&theta);
    let est = v["base_parameters"].as_array().unwrap();
    assert_eq!(est.len(), beta.len());
    est.iter()
        .zip(beta.iter())
        .map(|(e, b)| {
            let e = e["value"].as_f64().unwrap();
            (e - b).abs() / e.abs().max(1.0)
        })
        .fold(0.0, f64::max)
}

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn seven_dof_default_run_is_made_physical_and_keeps_its_base_parameters() {
    let dir = temp_dir("seven");
    let robot = "fixtures/robots/redundant7.urdf";
    // The default run, whose closest full parameters are physical, and a noisier one
    // (0.5 N·m) whose closest full parameters are not (links 5 and 7), so the completion
    // is applied.
    for (tag, extra, completed) in [
        ("default", &[][..], false),
        ("noisy", &["--noise-nm", "0.5", "--seed", "8"][..], true),
    ] {
        let out = dir.join(format!("{tag}.toml"));
        let mut args = vec![
            "ident",
            "dynamics",
            robot,
            "--out",
            out.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        let (ok, stdout, err) = fmc(&args);
        assert!(ok, "{tag}: {err}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_keys(&v);
        assert_eq!(v["written"], true);
        assert_eq!(v["inconsistent_links"].as_array().unwrap().len(), 0);
        let closest = v["closest_inconsistent_links"].as_array().unwrap();
        assert_eq!(!closest.is_empty(), completed, "{tag}: {closest:?}");
        let c = &v["physical_completion"];
        assert_eq!(c["applied"], completed, "{c}");
        let held = v["validation"]["relative_rms"].as_f64().unwrap();
        let before = v["validation_closest"]["relative_rms"].as_f64().unwrap();
        eprintln!(
            "7-DOF {tag}: closest inconsistent {closest:?}; completion {c}; held-out relative \
             RMS {before:.4e} before, {held:.4e} after"
        );
        assert!(held < 0.02, "{tag}: held-out relative RMS {held}");
        assert!(
            (held - before).abs() <= 1e-9 * before,
            "{tag}: {held} vs {before}"
        );
        // The written file has the estimated base parameters (to 1e-9 relative), so its
        // inverse dynamics are the identified torques.
        let change = base_parameter_change(&root().join(robot), &out, &v);
        eprintln!("7-DOF {tag}: written file's base parameters off by {change:.2e}");
        assert!(change < 1e-9, "{tag}: base parameters moved by {change:e}");
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text.starts_with("# Identified by `fmc ident dynamics`"),
            "{text}"
        );
        assert!(
            text.contains("# Tip: tool0 (chain from the root link base_link)."),
            "{text}"
        );
        assert!(text.contains("# Locked joints: none."), "{text}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The noisy default run of `robot` (extra arguments `extra`) with `--seed seed`: its
/// JSON, after checking it succeeded.
fn noisy_default_run(
    robot: &str,
    extra: &[&str],
    seed: u64,
    out: &std::path::Path,
) -> serde_json::Value {
    let seed = seed.to_string();
    let mut args = vec!["ident", "dynamics", robot];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--seed", &seed, "--out", out.to_str().unwrap(), "--json"]);
    let (ok, stdout, err) = fmc(&args);
    assert!(ok, "{robot} seed {seed}: {err}");
    serde_json::from_str(&stdout).unwrap()
}

/// The 7-joint arm with the gripper (tip at the tool centre point), noisy default run:
/// seeds 1 and 4 used to end without a physical model (the simulated arm fell away from
/// its excitation, residuals up to 0.5 N·m); every joint's residual is now the filtered
/// sensor noise (0.02 N·m white, ~0.0035 N·m after the 30 Hz filter), and the held-out
/// error far below 2 %.
#[test]
fn gripper_arm_noisy_default_run_fits_to_the_noise() {
    let dir = temp_dir("gripper7");
    for seed in [1, 4] {
        let out = dir.join(format!("g7-{seed}.toml"));
        let started = std::time::Instant::now();
        let v = noisy_default_run(
            "fixtures/robots/gripper7.urdf",
            &["--tip", "tcp"],
            seed,
            &out,
        );
        let residual: Vec<f64> = v["residual_rms_Nm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let held = v["validation"]["relative_rms"].as_f64().unwrap();
        eprintln!(
            "gripper7 seed {seed}: residual {residual:.4?} N*m, held-out relative RMS \
             {held:.3e}, {:.2} s",
            started.elapsed().as_secs_f64()
        );
        assert_eq!(residual.len(), 7);
        assert!(
            residual.iter().all(|&r| r < 0.01),
            "seed {seed}: residual {residual:?}"
        );
        assert!(held < 0.02, "seed {seed}: held-out relative RMS {held}");
        assert_eq!(v["written"], true, "seed {seed}");
        assert!(out.exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The reported standard deviations are honest 1σ: over the base parameters of seeded
/// simulated runs, the median of |estimate − true| / std_dev is near 0.67 (the median of
/// |N(0, 1)|); white-noise standard deviations gave 2.3–3.8 on filtered, decimated
/// torques.
#[test]
fn base_parameter_standard_deviations_are_calibrated() {
    let dir = temp_dir("calibration");
    for (robot, extra) in [
        ("fixtures/robots/powercube.toml", &[][..]),
        ("fixtures/robots/gripper7.urdf", &["--tip", "tcp"][..]),
    ] {
        let mut z = Vec::new();
        for seed in 1..=3 {
            let v = noisy_default_run(robot, extra, seed, &dir.join("c.toml"));
            for p in v["base_parameters"].as_array().unwrap() {
                let e = (p["value"].as_f64().unwrap() - p["true_value"].as_f64().unwrap()).abs();
                z.push(e / p["std_dev"].as_f64().unwrap());
            }
        }
        z.sort_by(f64::total_cmp);
        let median = z[z.len() / 2];
        eprintln!(
            "{robot}: median |estimate - true| / std_dev {median:.3} over {} base parameters \
             (3 seeds)",
            z.len()
        );
        assert!(
            (0.4..=1.2).contains(&median),
            "{robot}: median |error|/std_dev {median}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn urdf_header_records_the_tip_and_the_locked_joints() {
    // The 7-DOF arm with a finger on the flange: two leaves, so the tip must be chosen,
    // and the finger is locked off the chain.
    let dir = temp_dir("lock");
    let urdf = std::fs::read_to_string(root().join("fixtures/robots/redundant7.urdf")).unwrap();
    let finger = r#"  <joint name="finger_joint" type="prismatic">
    <parent link="flange"/>
    <child link="finger"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <link name="finger">
    <inertial>
      <mass value="0.1"/>
      <origin xyz="0 0 0.01"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
</robot>"#;
    let robot = dir.join("gripper7.urdf");
    std::fs::write(&robot, urdf.replace("</robot>", finger)).unwrap();
    let out = dir.join("identified.toml");
    let (ok, stdout, err) = fmc(&[
        "ident",
        "dynamics",
        robot.to_str().unwrap(),
        "--tip",
        "tool0",
        "--lock",
        "finger_joint=0.01",
        "--noise-nm",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["tip"], "tool0");
    assert_eq!(v["locked_joints"][0]["name"], "finger_joint");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("# Tip: tool0 (chain from the root link base_link)."),
        "{text}"
    );
    assert!(
        text.contains("# Locked joints: finger_joint = 0.01 m (--lock)."),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulated_friction_is_recovered_and_written_beside_the_robot_file() {
    use fmc_ident::JointFrictionFile;
    let dir = temp_dir("friction");
    let out = dir.join("identified.toml");
    let (ok, stdout, err) = fmc(&[
        "ident",
        "dynamics",
        ROBOT,
        "--friction",
        "eq529",
        "--sim-friction",
        "coulomb=0.3,viscous=0.5,drop=0.1",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_keys(&v);
    assert_eq!(v["written"], true);
    assert_eq!(v["truth_representable"], true);
    let held = v["validation"]["relative_rms"].as_f64().unwrap();
    assert!(held < 0.02, "held-out relative RMS {held}");
    // Each coefficient within 0.02 (N·m, N·m·s/rad) of the truth's.
    let mut worst = 0.0_f64;
    for j in v["friction"].as_array().unwrap() {
        for (k, want) in [("Fc_Nm", 0.3), ("Fv_Nm_s_per_rad", 0.5), ("Fdrop_Nm", 0.1)] {
            assert_eq!(j[format!("true_{k}")].as_f64().unwrap(), want);
            worst = worst.max((j[k].as_f64().unwrap() - want).abs());
        }
    }
    eprintln!(
        "simulated friction: held-out relative RMS {held:.3e}, largest coefficient error {worst:.3e}"
    );
    assert!(worst < 0.02, "friction off by {worst}");
    // The friction file beside the robot file reads back with the JSON's coefficients.
    let path = dir.join("identified.friction.toml");
    assert_eq!(v["friction_out"], path.to_str().unwrap());
    let text = std::fs::read_to_string(&path).unwrap();
    let file = JointFrictionFile::from_toml_str(&text, "identified.friction.toml").unwrap();
    assert_eq!(file.robot, "identified.toml");
    assert_eq!(file.law, "exponential_drop");
    assert_eq!(file.rate_s_per_rad, Some(2.0));
    assert_eq!(file.joints.len(), 6);
    // (serde_json parses floats to within an ulp or two.)
    let near = |a: f64, b: Option<f64>| (a - b.unwrap()).abs() <= 1e-14 * a.abs().max(1e-3);
    for (e, j) in file.joints.iter().zip(v["friction"].as_array().unwrap()) {
        assert_eq!(e.name, j["joint"].as_str().unwrap());
        assert!(near(e.coulomb_nm, j["Fc_Nm"].as_f64()), "{e:?} {j}");
        assert!(
            near(e.viscous_nm_s_per_rad, j["Fv_Nm_s_per_rad"].as_f64()),
            "{e:?} {j}"
        );
        assert!(
            near(e.drop_nm.unwrap(), j["Fdrop_Nm"].as_f64()),
            "{e:?} {j}"
        );
    }
    assert_eq!(file.frictions().unwrap().len(), 6);
    // The robot file itself still loads (friction is not in it).
    fmc_model::load(&out).unwrap();

    // A bad --sim-friction is a usage error naming the key.
    let (ok, _, err) = fmc(&[
        "ident",
        "dynamics",
        ROBOT,
        "--sim-friction",
        "coulomb=0.3,visc=1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("unknown key `visc`"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
