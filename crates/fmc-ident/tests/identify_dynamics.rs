//! The whole dynamic identification as one library call (`identify_dynamics`): a noisy
//! simulated run with eq. 5-29 friction gives back the true friction coefficients and the
//! base parameters within their standard deviations, and its two files reload; a recorded
//! run is fitted and predicts its held-out end; a noisy 7-DOF run is completed to a
//! physical model with its base parameters kept; friction columns against a frictionless
//! arm are refused with the reasons; bad settings, a run too short to hold out a part and
//! an unwritable file are typed errors, and no file is left half written.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr,
    missing_docs
)]

use std::path::{Path, PathBuf};

use fmc_ident::{
    CompletionOutcome, DynamicsIdentError, DynamicsIdentOptions, DynamicsIdentReport,
    ExcitationDesign, ExcitationLimits, FileProvenance, FourierTrajectory, FrictionTerms,
    IdentifiedArm, JointFrictionFile, Refusal, RunReport, RunSource, SensorNoise,
    SimulatedFriction, SimulationOptions, chain_parameters, friction_path, identify_dynamics,
    simulate_run,
};

const RATE: f64 = 2.0;

fn loaded(robot: &str) -> fmc_model::Loaded {
    fmc_model::load_with_report(
        &fmc_testkit::fixture(robot),
        &fmc_model::LoadOptions::default(),
    )
    .expect("fixture")
}

fn simulation(noise_nm: f64, friction: Option<SimulatedFriction>) -> RunSource {
    RunSource::Simulate(SimulationOptions {
        excitation: ExcitationDesign::default(),
        noise: SensorNoise {
            position: if noise_nm > 0.0 { 1e-5 } else { 0.0 },
            torque: noise_nm,
        },
        friction,
        friction_rate_s_per_rad: RATE,
    })
}

fn options(terms: FrictionTerms, seed: u64) -> DynamicsIdentOptions {
    DynamicsIdentOptions {
        terms: FrictionTerms {
            regularisation: 0.05,
            ..terms
        },
        seed,
        ..DynamicsIdentOptions::default()
    }
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("fmc-ident-procedure-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `|β̂_k − β_k| / σ_k` for every base parameter of a simulated run, sorted.
fn normalised_errors(r: &DynamicsIdentReport) -> Vec<f64> {
    let RunReport::Simulated {
        true_beta: Some(t), ..
    } = &r.run
    else {
        panic!("not a simulated run with a representable truth");
    };
    let mut z: Vec<f64> = (0..t.len())
        .map(|k| (r.estimate.beta[k] - t[k]).abs() / r.estimate.std_dev[k])
        .collect();
    z.sort_by(f64::total_cmp);
    z
}

#[test]
fn noisy_run_with_friction_recovers_the_truth_and_writes_both_files() {
    let l = loaded("robots/powercube.toml");
    let truth = SimulatedFriction {
        coulomb_nm: 0.3,
        viscous_nm_s_per_rad: 0.5,
        drop_nm: 0.1,
    };
    let r = identify_dynamics(
        &l.model,
        &simulation(0.02, Some(truth)),
        &options(FrictionTerms::exponential_drop(RATE), 1),
        &|_| {},
    )
    .expect("identification");
    assert!(r.physically_consistent());
    // Every joint's friction within 0.02 of the truth (F_c, F_v, drop).
    for i in 0..6 {
        let c = r.friction_of(i);
        let want = [truth.coulomb_nm, truth.viscous_nm_s_per_rad, truth.drop_nm];
        for (got, want) in c.iter().zip(want) {
            assert!((got - want).abs() < 0.02, "joint {i}: {c:?} vs {want}");
        }
    }
    // Torques on a trajectory the fit has not seen: within 0.1 % of the true arm's.
    assert!(
        r.validation.relative_rms < 1e-3,
        "held out {:e}",
        r.validation.relative_rms
    );
    // The base parameters scatter about the truth as their standard deviations say.
    let z = normalised_errors(&r);
    let median = z[z.len() / 2];
    eprintln!(
        "median |β̂ − β|/σ {median:.2}, largest {:.2}",
        z[z.len() - 1]
    );
    assert!(median < 2.0 && z[z.len() - 1] < 6.0, "{z:?}");

    // The files: the robot file reloads with the identified torques; the friction file
    // beside it holds the coefficients.
    let dir = temp_dir("friction");
    let out = dir.join("identified.toml");
    let provenance = FileProvenance {
        producer: "the test",
        prior: "fixtures/robots/powercube.toml",
        data: None,
        load: &l.report,
    };
    let files = r.files(&out, &provenance).expect("a physical model");
    files.write().expect("written");
    let reloaded = fmc_model::load(&out).expect("the written robot file loads");
    let arm = r.model.as_ref().unwrap();
    for (a, b) in reloaded.links.iter().zip(&arm.model.links) {
        assert!((a.mass - b.mass).abs() <= 1e-12 * b.mass.abs().max(1.0));
    }
    let text = std::fs::read_to_string(friction_path(&out)).unwrap();
    let f = JointFrictionFile::from_toml_str(&text, "friction").expect("friction file");
    assert_eq!(f.robot, "identified.toml");
    assert_eq!(f.rate_s_per_rad, Some(RATE));
    assert_eq!(f.joints.len(), 6);
    assert_eq!(f.joints[2].coulomb_nm, r.friction_of(2)[0]);
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("# Identified by the test")
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn recorded_run_is_fitted_and_predicts_its_held_out_end() {
    let l = loaded("robots/powercube.toml");
    let frictionless = FrictionTerms::none().friction(&[]).unwrap();
    let arm = IdentifiedArm::new(l.model.clone(), vec![frictionless; 6]);
    let limits = ExcitationLimits::from_chain(&arm.chain, 0.1, std::f64::consts::PI, 1.5, 4.0);
    let trajectory = FourierTrajectory::random(&limits, 0.1, 5, 7);
    let noise = SensorNoise {
        position: 1e-5,
        torque: 0.02,
    };
    let recording = simulate_run(&arm, &trajectory, 20.0, 1e-3, 400.0, 40.0, noise, 5).unwrap();
    let mut o = options(FrictionTerms::none(), 1);
    o.filter.decimate = 10;
    let source = RunSource::Recorded {
        recording,
        hold_out: 0.25,
        name: "run.csv".into(),
    };
    let r = identify_dynamics(&l.model, &source, &o, &|_| {}).expect("identification");
    let RunReport::Recorded {
        recorded_samples,
        held_out_samples,
    } = r.run
    else {
        panic!("a recorded run");
    };
    assert_eq!(recorded_samples, 20_001);
    assert!(held_out_samples > 300, "{held_out_samples}");
    // The measured torques of the held-out quarter, predicted to 0.5 %.
    assert!(
        r.validation.relative_rms < 5e-3,
        "held out {:e}",
        r.validation.relative_rms
    );
    // The base parameters near the true arm's (it is the prior model itself).
    let chain = fmc_kinematics::Chain::from_model(&l.model);
    let beta = r
        .base
        .project(&chain_parameters(&chain, &FrictionTerms::none(), &[]));
    let worst = (0..beta.len())
        .map(|k| (r.estimate.beta[k] - beta[k]).abs() / r.estimate.std_dev[k])
        .fold(0.0, f64::max);
    assert!(worst < 6.0, "largest |β̂ − β|/σ {worst}");
    assert!(r.model.is_ok());
}

#[test]
fn noisy_seven_dof_run_is_completed_with_its_base_parameters_kept() {
    let l = loaded("robots/redundant7.urdf");
    let r = identify_dynamics(
        &l.model,
        &simulation(0.5, None),
        // Seed 8: the noisy 7-DOF case of `fmc ident dynamics`'s own test, whose closest
        // parameters are not physical and whose completion succeeds (at 0.5 N·m of noise
        // most seeds' base parameters admit no physical body).
        &options(FrictionTerms::none(), 8),
        &|_| {},
    )
    .expect("identification");
    assert!(
        !r.closest_inconsistent.is_empty(),
        "the closest are physical"
    );
    let CompletionOutcome::Applied { completion, .. } = &r.completion else {
        panic!("no completion: {:?}", r.completion);
    };
    assert!(completion.base_change < 1e-9, "{}", completion.base_change);
    assert!(r.inconsistent.is_empty() && r.model.is_ok());
    // The completed model's torques are those of the base parameters: its held-out error
    // is the closest parameters'.
    let (after, before) = (r.validation.relative_rms, r.validation_closest.relative_rms);
    assert!(
        (after - before).abs() <= 1e-6 * before,
        "{after} vs {before}"
    );
    assert!(after < 0.02, "held out {after:e}");
}

#[test]
fn friction_columns_against_a_frictionless_arm_are_refused_with_reasons() {
    let l = loaded("robots/powercube.toml");
    let r = identify_dynamics(
        &l.model,
        &simulation(0.02, None),
        &options(FrictionTerms::coulomb_viscous(), 1),
        &|_| {},
    )
    .expect("identification");
    assert!(!r.physically_consistent());
    assert!(!r.negative_friction.is_empty());
    let Err(Refusal::Inconsistent(parts)) = &r.model else {
        panic!("not refused: {:?}", r.model.as_ref().map(|_| ()));
    };
    assert_eq!(
        parts.len(),
        r.negative_friction.len() + r.inconsistent.len()
    );
    assert!(parts.iter().any(|p| p.contains("negative")), "{parts:?}");
    let provenance = FileProvenance {
        producer: "the test",
        prior: "powercube.toml",
        data: None,
        load: &l.report,
    };
    assert!(r.files(Path::new("never.toml"), &provenance).is_none());
    let message = r.model.as_ref().err().unwrap().message(Path::new("x.toml"));
    assert!(message.ends_with("; x.toml not written"), "{message}");
}

#[test]
fn bad_settings_and_a_short_run_are_typed_errors() {
    let l = loaded("robots/powercube.toml");
    let mut sim = SimulationOptions {
        excitation: ExcitationDesign::default(),
        noise: SensorNoise {
            position: 0.0,
            torque: 0.0,
        },
        friction: None,
        friction_rate_s_per_rad: RATE,
    };
    sim.excitation.harmonics = 0;
    let o = options(FrictionTerms::none(), 1);
    let e = identify_dynamics(&l.model, &RunSource::Simulate(sim), &o, &|_| {});
    assert!(matches!(e, Err(DynamicsIdentError::Options(_))), "{e:?}");
    sim.excitation.harmonics = 5;
    sim.noise.torque = f64::NAN;
    let e = identify_dynamics(&l.model, &RunSource::Simulate(sim), &o, &|_| {});
    assert!(matches!(e, Err(DynamicsIdentError::Options(_))), "{e:?}");

    // 1.2 s at 1 kHz: after trimming 0.5 s at each end and decimating by 20, ten samples,
    // the held-out quarter of which rounds to nothing... or too few to fit.
    let recording = fmc_ident::RecordedRun {
        n: 6,
        t: (0..1200).map(|k| k as f64 * 1e-3).collect(),
        q: (0..1200 * 6).map(|k| (k as f64 * 1e-4).sin()).collect(),
        tau: vec![0.0; 1200 * 6],
    };
    let short = |hold_out: f64| RunSource::Recorded {
        recording: recording.clone(),
        hold_out,
        name: "short.csv".into(),
    };
    let e = identify_dynamics(&l.model, &short(0.01), &o, &|_| {}).unwrap_err();
    match &e {
        DynamicsIdentError::Step { step, source } => {
            assert_eq!(step, "short.csv");
            assert!(
                matches!(**source, DynamicsIdentError::HoldOutTooShort),
                "{e}"
            );
        }
        other => panic!("{other}"),
    }
    assert_eq!(e.to_string(), "short.csv: too short to hold out a part");
    let e = identify_dynamics(&l.model, &short(1.0), &o, &|_| {});
    assert!(matches!(e, Err(DynamicsIdentError::Options(_))), "{e:?}");
}

#[test]
fn files_are_written_whole_or_not_at_all() {
    let l = loaded("robots/powercube.toml");
    let r = identify_dynamics(
        &l.model,
        &simulation(0.0, Some("coulomb=0.3,viscous=0.5".parse().unwrap())),
        &options(FrictionTerms::coulomb_viscous(), 1),
        &|_| {},
    )
    .expect("identification");
    let provenance = FileProvenance {
        producer: "the test",
        prior: "powercube.toml",
        data: None,
        load: &l.report,
    };
    let dir = temp_dir("atomic");
    // The robot file's path is a directory: it cannot be renamed into place, so the
    // friction file written before it is taken back.
    let out = dir.join("taken.toml");
    std::fs::create_dir_all(out.join("inside")).unwrap();
    let files = r.files(&out, &provenance).expect("a physical model");
    let e = files.write().unwrap_err();
    assert!(
        matches!(&e, DynamicsIdentError::Write { path, .. } if path == &out),
        "{e}"
    );
    assert!(
        !friction_path(&out).exists(),
        "a friction file without its robot"
    );
    // Both written, and nothing else beside them (no temporary files).
    let out = dir.join("fine.toml");
    r.files(&out, &provenance).unwrap().write().unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["fine.friction.toml", "fine.toml", "taken.toml"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_summary_serializes_the_report_keys_and_displays_the_text_report() {
    let l = loaded("robots/powercube.toml");
    let r = identify_dynamics(
        &l.model,
        &simulation(0.0, None),
        &options(FrictionTerms::coulomb_viscous(), 1),
        &|_| {},
    )
    .expect("identification");
    let provenance = FileProvenance {
        producer: "a test",
        prior: "robots/powercube.toml",
        data: None,
        load: &l.report,
    };
    let out = Path::new("/nonexistent/identified.toml");
    let summary = fmc_ident::DynamicsIdentSummary {
        report: &r,
        prior: &l.model,
        provenance: &provenance,
        out,
        written: true,
    };
    let v = serde_json::to_value(summary).unwrap();
    assert_eq!(v["robot"], "robots/powercube.toml");
    assert_eq!(v["mode"], "simulate");
    assert_eq!(v["exact_samples"], true);
    assert_eq!(v["friction_terms"], serde_json::json!(["Fc", "Fv"]));
    assert_eq!(v["base_parameters"].as_array().unwrap().len(), r.base.len());
    assert!(v["base_parameters"][0]["true_value"].is_number(), "{v}");
    let j1 = &v["friction"][0];
    assert_eq!(j1["joint"], l.model.joints[0].name.as_str());
    assert!(
        j1["Fc_Nm"].is_number() && j1["true_Fv_Nm_s_per_rad"].is_number(),
        "{j1}"
    );
    let val = &v["validation"];
    assert_eq!(val["trajectory"], r.validation_target());
    assert_eq!(
        val["relative_rms_per_joint"].as_array().unwrap().len(),
        l.model.dof()
    );
    assert!(val["max_abs_error_Nm"].is_number());
    assert_eq!(v["excitation"]["period_s"], 10.0);
    assert_eq!(
        v["friction_out"], "/nonexistent/identified.friction.toml",
        "{v}"
    );
    assert!(v.get("largest_base_parameter_error_rel").is_some());
    let text = summary.to_string();
    let first = text.lines().next().unwrap();
    assert!(
        first.starts_with(&format!(
            "robots/powercube.toml: {} base parameters of {}",
            r.base.len(),
            r.base.full()
        )),
        "{text}"
    );
    assert!(
        text.contains("\nvalidation on a random Fourier trajectory"),
        "{text}"
    );
    assert_eq!(
        text.lines()
            .filter(|l| l.starts_with("  friction "))
            .count(),
        l.model.dof()
    );
    assert!(
        text.ends_with("identified friction written to /nonexistent/identified.friction.toml\n")
    );
}
