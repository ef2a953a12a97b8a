//! The task format (docs/task-format.md): every fixture loads; the contact form reads the
//! chapter-4 fixtures exactly as before and accepts SI spellings of every key; gains are
//! rate-independent unless a key says per cycle; the phase form reaches every law; every
//! error names the file, the line and the key.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

use fmc_math::units::{M_PER_MM, N_PER_LBF};
use fmc_task::{
    AxisSpec, Condition, FixtureGeometry, KeyPlaces, LawSpec, PhaseLaw, Profile, Reason, StartPose,
    Task, TaskError,
};

fn tasks() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/tasks")
}

fn parse(text: &str) -> Result<Task, TaskError> {
    Task::parse_named(text, Path::new("."), "t.toml")
}

fn err(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

/// The task without the places of its keys: the same task written with other keys.
fn unplaced(mut t: Task) -> Task {
    t.places = KeyPlaces::default();
    t
}

const HEAD: &str = "name = 'x'\nrobot = 'r.toml'\nrate_hz = 15\nduration_s = 10\n";

#[test]
fn every_fixture_task_loads() {
    let mut n = 0;
    for e in std::fs::read_dir(tasks()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let t = Task::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(!t.phases.is_empty(), "{}", p.display());
            assert!(t.robot.exists(), "{}", t.robot.display());
            if let Some(env) = &t.environment {
                assert!(env.exists(), "{}", env.display());
            }
            n += 1;
        }
    }
    assert!(n >= 8, "{n} task fixtures");
}

#[test]
fn the_chapter_4_fixtures_read_as_the_thesis_states_them() {
    let t = Task::load(&tasks().join("force-regulation.toml")).unwrap();
    assert_eq!(t.rate_hz, 15.0);
    assert!((t.approach_speed().unwrap() - 2.25e-3).abs() < 1e-15);
    assert!((t.reference.value(0.0) - 5.0 * N_PER_LBF).abs() < 1e-12);
    let per_cycle = 1e-3 / N_PER_LBF; // 1 mm/lbf, per cycle
    match t.law().unwrap() {
        LawSpec::Pid { kp, kv, ki } => {
            assert!((kp - 0.1 * per_cycle).abs() < 1e-18);
            assert!((kv - 0.1 * per_cycle).abs() < 1e-18);
            assert!((ki - 0.01 * per_cycle).abs() < 1e-18);
        }
        other => panic!("{other:?}"),
    }
    let names: Vec<&str> = t.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["approach", "contact"]);
    assert_eq!(
        t.phases[0].exits[0].when,
        Condition::Contact(0.25 * N_PER_LBF)
    );
    let t = Task::load(&tasks().join("compliant-retract.toml")).unwrap();
    let names: Vec<&str> = t.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["approach", "transition", "contact", "retract"]);
    assert_eq!(t.phases[1].gain_scale, 0.5);
    assert!(t.phases[2].carry_state);
    assert_eq!(t.phases[3].exits[0].when, Condition::Moved(10.0 * M_PER_MM));
    assert_eq!(t.phases[3].exits[0].goto, 4, "the retract ends the task");
    let t = Task::load(&tasks().join("force-tracking.toml")).unwrap();
    assert_eq!(
        t.reference,
        Profile::RectifiedSine {
            amplitude: 3.0 * N_PER_LBF,
            period: 50.0
        }
    );
    assert!((t.dead_band - 0.45 * N_PER_LBF).abs() < 1e-12);
}

#[test]
fn the_contact_form_in_si_is_the_same_task() {
    let thesis = std::fs::read_to_string(tasks().join("force-regulation.toml")).unwrap();
    let thesis = Task::parse(&thesis, &tasks()).unwrap();
    let lbf = N_PER_LBF;
    let si = format!(
        "name = 'force-regulation-compliant'\n\
         description = '5 lbf on the weighing scale, pure force PID (section 4.3)'\n\
         robot = '../robots/powercube.toml'\n\
         environment = '../environments/compliant-scale.toml'\n\
         rate_hz = 15.0\nduration_s = 25.0\nseed = 1\n\
         [approach]\ndirection = [0.0, 0.0, -1.0]\nspeed_m_per_s = 0.00225\ncontact_threshold_n = {}\n\
         [law]\nkind = 'pid'\nkp_m_per_n_per_cycle = {}\nkd_m_per_n = {}\nki_m_per_n_per_cycle = {}\n\
         [reference]\nkind = 'constant'\nvalue_n = {}\n",
        0.25 * lbf,
        1e-4 / lbf,
        1e-4 / lbf,
        1e-5 / lbf,
        5.0 * lbf
    );
    let si = Task::parse(&si, &tasks()).unwrap();
    assert_eq!(si.phases.len(), thesis.phases.len());
    let (a, b) = (si.law().unwrap().gains(), thesis.law().unwrap().gains());
    for (x, y) in [(a.0, b.0), (a.1, b.1), (a.2, b.2)] {
        assert!((x - y).abs() <= 1e-15 * y.abs(), "{x} vs {y}");
    }
    assert!((si.reference.value(0.0) - thesis.reference.value(0.0)).abs() < 1e-12);
    assert_eq!(si.robot, thesis.robot);
}

#[test]
fn rate_independent_gains_scale_with_the_period_and_per_cycle_gains_do_not() {
    let task = |rate: f64, law: &str| {
        parse(&format!(
            "name='x'\nrobot='r'\nrate_hz={rate}\nduration_s=1\n[approach]\nspeed_mm_per_s=1\n\
             [law]\nkind='pid'\n{law}\n[reference]\nkind='constant'\nvalue_n=5\n"
        ))
        .unwrap()
        .law()
        .unwrap()
        .gains()
    };
    let si = "kp_m_per_s_per_n = 3e-4\nkd_m_per_n = 2e-5\nki_m_per_s2_per_n = 1e-4";
    for rate in [15.0, 100.0, 500.0] {
        let (kp, kv, ki) = task(rate, si);
        // The per-cycle gains that give v = K_P e + K_D de/dt + K_I ∫e dt at this rate.
        assert!((kp * rate - 3e-4).abs() < 1e-15);
        assert!((kv - 2e-5).abs() < 1e-18);
        assert!((ki * rate * rate - 1e-4).abs() < 1e-14);
    }
    let thesis = "kp_mm_per_lbf = 0.1\nkv_mm_per_lbf = 0.1\nki_mm_per_lbf = 0.01";
    assert_eq!(task(15.0, thesis), task(500.0, thesis));
    let named =
        "kp_mm_per_lbf_per_cycle = 0.1\nkd_mm_per_lbf = 0.1\nki_mm_per_lbf_per_cycle = 0.01";
    assert_eq!(task(15.0, thesis), task(15.0, named));
}

#[test]
fn the_phase_form_reaches_every_law() {
    let t = Task::load(&tasks().join("surface-following.toml")).unwrap();
    assert_eq!(
        t.start,
        Some(StartPose::Tool {
            position: [0.28, 0.0, -0.2295].into(),
            orientation: Some(
                fmc_math::Pose::from_fixed_angles(0.0, 0.0, 0.0, core::f64::consts::PI, 0.0, 0.0)
                    .rotation
            ),
        })
    );
    assert_eq!(t.limits.max_force_n, Some([40.0; 3]));
    let follow = &t.phases[t.phase_index("follow").unwrap()];
    match &follow.law {
        PhaseLaw::TaskFrame { axes, force, .. } => {
            assert_eq!(
                axes[0],
                AxisSpec::Velocity(Profile::Constant { value: 0.01 })
            );
            assert_eq!(axes[2], AxisSpec::Force(Profile::Constant { value: 10.0 }));
            assert_eq!(axes[1], AxisSpec::Hold);
            let (kp, _, ki) = force.unwrap().gains();
            assert!((kp - 5e-4 / 50.0).abs() < 1e-18 && ki == 0.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(t.reference, Profile::Constant { value: 10.0 });
    // Transition: back to the approach on a lost contact, before the timed exit.
    let tr = &t.phases[1];
    assert_eq!(tr.exits[0].when, Condition::ForceBelow(0.2));
    assert_eq!(tr.exits[0].goto, 0);
    let laws = format!(
        "{HEAD}\
         [[phase]]\nname='a'\nkind='accommodation'\ngain_m_per_s_per_n=[1e-3, 1e-3, 2e-3]\ngain_rad_per_s_per_nm=0.01\ndead_band_n=1.1\n[phase.until]\nafter_s=1\n\
         [[phase]]\nname='s'\nkind='spring'\ncompliance_mm_per_lbf=[10, 3, 7]\n[phase.until]\nafter_s=1\n\
         [[phase]]\nname='p'\nkind='plane-fixture'\npoints_m=[0,0,0, 1,0,0, 0,1,0]\ngain_m_per_s_per_n=1e-3\n[phase.until]\nafter_s=1\n\
         [[phase]]\nname='l'\nkind='line-fixture'\ndirection=[1,0,0]\ngain_m_per_s_per_n=1e-3\n[phase.until]\nafter_s=1\n\
         [[phase]]\nname='ad'\nkind='admittance'\nmass_kg=1\ndamping_n_s_per_m=100\nstiffness_n_per_m=500\n[phase.until]\nafter_s=1\nnext='c'\n\
         [[phase]]\nname='skipped'\nkind='move'\n[phase.axes]\nrz={{ velocity_deg_per_s = 5 }}\n\
         [[phase]]\nname='c'\nkind='compliant'\nkp_m_per_s_per_n=1e-3\nkp_rad_per_s_per_nm=0.1\n[phase.axes]\nz={{ force = {{ kind='trapezoid', peak_n=10, total_s=4 }} }}\nrx={{ moment_nm = 0.0 }}\nx={{ position_mm = 5 }}\n[phase.until]\nafter_s=5\nnext='done'\n"
    );
    let t = parse(&laws).unwrap();
    let kinds: Vec<&str> = t.phases.iter().map(|p| p.law.name()).collect();
    assert_eq!(
        kinds,
        [
            "accommodation",
            "spring",
            "plane-fixture",
            "line-fixture",
            "admittance",
            "move",
            "compliant"
        ]
    );
    match &t.phases[0].law {
        PhaseLaw::Accommodation { gain, dead_band } => {
            assert!((gain[2] - 2e-3 / 15.0).abs() < 1e-18 && (gain[3] - 0.01 / 15.0).abs() < 1e-18);
            assert_eq!(dead_band[0], 1.1);
        }
        other => panic!("{other:?}"),
    }
    match &t.phases[1].law {
        PhaseLaw::Spring { compliance, .. } => {
            assert!((compliance[0] - 10e-3 / N_PER_LBF).abs() < 1e-15)
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        t.phases[3].law,
        PhaseLaw::Fixture {
            geometry: FixtureGeometry::LineDirection(_),
            ..
        }
    ));
    assert_eq!(t.phases[4].exits[0].goto, 6, "`next` jumps over `skipped`");
    assert_eq!(t.phases[6].exits[0].goto, 7, "`done` ends the task");
    match &t.phases[5].law {
        PhaseLaw::TaskFrame { axes, .. } => {
            assert_eq!(
                axes[5],
                AxisSpec::Velocity(Profile::Constant {
                    value: 5f64.to_radians()
                })
            )
        }
        other => panic!("{other:?}"),
    }
    match &t.phases[6].law {
        PhaseLaw::TaskFrame { axes, moment, .. } => {
            assert_eq!(
                axes[0],
                AxisSpec::Position(Profile::Constant { value: 5e-3 })
            );
            assert!(matches!(
                axes[2],
                AxisSpec::Force(Profile::Trapezoid { .. })
            ));
            assert!(moment.is_some());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn errors_are_typed_with_their_place_and_reason() {
    // A bad value: the key path, the file, line, column and span, and the reason.
    let text = format!(
        "{HEAD}[[phase]]\nname='a'\nkind='pid'\nkp_m_per_s_per_n=-1\n[phase.axes]\nz = {{ force_n = 5 }}\n"
    );
    let e = parse(&text).unwrap_err();
    let TaskError::Invalid { at, reason, .. } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(*reason, Reason::OutOfRange);
    assert_eq!(at.key, "phase[1].kp_m_per_s_per_n");
    assert_eq!(
        (at.file.as_str(), at.line, at.column),
        ("t.toml", Some(8), Some(18))
    );
    assert_eq!(&text[at.span.clone().unwrap()], "-1");
    assert_eq!(e.reason(), Some(Reason::OutOfRange));
    assert_eq!(e.place(), Some(&**at));
    // A missing key, a name the format does not know, two spellings at once.
    let missing = parse(&format!("{HEAD}[[phase]]\nname='a'\nkind='impedance'\n")).unwrap_err();
    assert_eq!(missing.reason(), Some(Reason::Missing));
    assert_eq!(missing.place().unwrap().key, "phase[1]");
    let unknown = parse(&format!("{HEAD}[[phase]]\nname='a'\nkind='wobble'\n")).unwrap_err();
    assert_eq!(unknown.reason(), Some(Reason::UnknownName));
    assert_eq!(unknown.place().unwrap().key, "phase[1].kind");
    // Malformed TOML: the place of the parser's error, no key.
    let e = parse("name = 'x'\nrate_hz = [1,\n").unwrap_err();
    let TaskError::Syntax { at, .. } = &e else {
        panic!("{e:?}")
    };
    assert!(
        at.line.is_some() && at.column.is_some() && at.key.is_empty(),
        "{at:?}"
    );
    // An unknown key, with its place.
    let e = parse(&format!(
        "{HEAD}bogus = 1\n[[phase]]\nname='a'\nkind='move'\n"
    ))
    .unwrap_err();
    assert!(
        matches!(&e, TaskError::UnknownKey { at } if at.key == "bogus" && at.line == Some(5)),
        "{e:?}"
    );
    // A file that cannot be read keeps its path and the I/O error.
    let missing = tasks().join("no-such-task.toml");
    let e = Task::load(&missing).unwrap_err();
    let TaskError::Io { path, source } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(path, &missing);
    assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
    assert!(std::error::Error::source(&e).is_some());
}

#[test]
fn a_loaded_task_knows_where_its_keys_are() {
    let path = tasks().join("surface-following.toml");
    let t = Task::load(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(t.places.file(), path.display().to_string());
    let name = t.places.find("", "name").unwrap();
    assert_eq!(name.key, "name");
    assert_eq!(&text[name.span.clone().unwrap()], "name");
    assert_eq!(
        name.line,
        Some(
            text[..name.span.clone().unwrap().start]
                .matches('\n')
                .count()
                + 1
        )
    );
    // Every key read is placed, tables by their path (1-based phase indices).
    assert!(t.places.find("", "phase").is_some());
    assert!(t.places.find("phase[1]", "kind").is_some());
    assert!(t.places.find("", "no_such_key").is_none());
    for at in t.places.iter() {
        let span = at.span.clone().unwrap();
        let key = at.key.rsplit('.').next().unwrap();
        let key = key.split('[').next().unwrap();
        assert_eq!(&text[span], key, "{at:?}");
    }
}

#[test]
fn keys_are_found_by_table_path_and_base() {
    let t = parse(&format!(
        "{HEAD}[start]\nq_deg = [1, 2]\n[[phase]]\nname = 'a'\nkind = 'move'\n[[phase]]\nname = 'b'\nkind = 'pid'\nkp_m_per_s_per_n = 1e-4\n[phase.axes]\nz = {{ force_n = 5 }}\n"
    ))
    .unwrap();
    let at = |table: &str, base: &str| t.places.find(table, base).map(ToString::to_string);
    assert_eq!(at("", "name").as_deref(), Some("t.toml:1: name"));
    assert_eq!(at("start", "q").as_deref(), Some("t.toml:6: start.q_deg"));
    assert_eq!(
        at("phase[2].axes.z", "force").as_deref(),
        Some("t.toml:15: phase[2].axes.z.force_n")
    );
    assert_eq!(at("phase[1].axes", "z"), None);
    assert_eq!(at("phase[3]", "name"), None);
    assert_eq!(at("start", "q_d"), None);
    assert_eq!(t.places.file(), "t.toml");
}

#[test]
fn errors_name_the_file_the_line_and_the_key() {
    let e = err(&format!(
        "{HEAD}bogus = 1\n[[phase]]\nname='a'\nkind='move'\n"
    ));
    assert!(e.contains("t.toml:5: bogus: unknown key"), "{e}");
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='move'\n[phase.axes]\nz = {{ velocity_m_per_s = 1, velocity_mm_per_s = 2 }}\n"
    ));
    assert!(
        e.contains("t.toml:9: phase[1].axes.z.velocity_mm_per_s: give `velocity` in one unit only"),
        "{e}"
    );
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='pid'\n[phase.axes]\nz = {{ force_n = 5 }}\n"
    ));
    assert!(
        e.contains("t.toml:5: phase[1]: force axes need the gain"),
        "{e}"
    );
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='pid'\nkp_m_per_s_per_n=-1\n[phase.axes]\nz = {{ force_n = 5 }}\n"
    ));
    assert!(
        e.contains("t.toml:8: phase[1].kp_m_per_s_per_n: a gain must be >= 0"),
        "{e}"
    );
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='move'\n[phase.until]\nafter_s=1\nnext='b'\n"
    ));
    assert!(e.contains("phase[1].until.next: no phase named `b`"), "{e}");
    let e = err(&format!("{HEAD}[[phase]]\nname='a'\nkind='impedance'\n"));
    assert!(
        e.contains("t.toml:5: phase[1]: `impedance` needs `stiffness_n_per_m`"),
        "{e}"
    );
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='impedance'\nstiffness_n_per_m=100\n[[phase]]\nname='b'\nkind='move'\n"
    ));
    assert!(
        e.contains("phase[2]: a task's phases are all torque-level"),
        "{e}"
    );
    let t = parse(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='active-stiffness'\nstiffness_n_per_m=[100, 200, 300]\njoint_damping_nm_s_per_rad=[1, 2, 3, 4, 5, 6]\n"
    ))
    .unwrap();
    assert!(matches!(
        &t.phases[0].law,
        PhaseLaw::ActiveStiffness { stiffness, joint_damping }
            if stiffness[2] == 300.0 && joint_damping.len() == 6
    ));
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='active-stiffness'\nstiffness_n_per_m=1\njoint_damping_nm_s_per_rad=-1\n"
    ));
    assert!(
        e.contains("t.toml:9: phase[1].joint_damping_nm_s_per_rad: must be a number >= 0"),
        "{e}"
    );
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='move'\n[[phase]]\nname='a'\nkind='move'\n"
    ));
    assert!(
        e.contains("t.toml:9: phase[2].name: a second phase named `a`"),
        "{e}"
    );
    let e = err(
        "name = 'x'\nrobot = 'r'\nrate_hz = 5000\nduration_s = 1\n[[phase]]\nname='a'\nkind='move'\n",
    );
    assert!(
        e.contains("t.toml:3: rate_hz: must be within 10..=1000"),
        "{e}"
    );
    let e = err(
        "name = 'x'\nrobot = 'r'\nrate_hz = 15\nduration_s = 1\n[approach]\nspeed_mm_per_s = 1\n[law]\nkind='accommodation'\n",
    );
    assert!(
        e.contains(
            "t.toml:8: law.kind: `accommodation`: the contact form's law is `pid` or `compliant`"
        ),
        "{e}"
    );
    let e = err("name = 'x'\nrobot = 'r'\nrate_hz = [1\n");
    assert!(e.starts_with("t.toml:3:"), "{e}");
    let e = err(&format!(
        "{HEAD}[start]\nq_deg = [0, 1]\ntool_position_m = [0, 0, 0]\n[[phase]]\nname='a'\nkind='move'\n"
    ));
    assert!(
        e.contains("t.toml:6: start.q_deg: give the start as joints or as a tool pose, not both"),
        "{e}"
    );
    let e = err(&format!(
        "{HEAD}[limits]\nmax_force_n = 0\n[[phase]]\nname='a'\nkind='move'\n"
    ));
    assert!(
        e.contains("t.toml:6: limits.max_force_n: every limit must be > 0"),
        "{e}"
    );
    // A misspelt axis key is named, not counted.
    let e = err(&format!(
        "{HEAD}[[phase]]\nname='a'\nkind='pid'\nkp_m_per_s_per_n = 0.001\n[phase.axes]\nz = {{ forse_n = 10 }}\n"
    ));
    assert!(e.contains("phase[1].axes.z.forse_n: unknown key"), "{e}");
    let e = err(&format!(
        "{HEAD}[limits]\ncontact_timeout_s = -1\n[[phase]]\nname='a'\nkind='move'\n"
    ));
    assert!(
        e.contains("t.toml:6: limits.contact_timeout_s: must be > 0"),
        "{e}"
    );
    let t = parse(&format!(
        "{HEAD}[limits]\nfollowing_error_deg = 1\ncontact_timeout_s = 0.25\n[[phase]]\nname='a'\nkind='move'\n"
    ))
    .unwrap();
    assert!((t.limits.following_error_rad.unwrap() - 1f64.to_radians()).abs() < 1e-15);
    assert_eq!(t.limits.contact_timeout_s, Some(0.25));
    let e = Task::load(Path::new("no/such/task.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no/such/task.toml"), "{e}");
}

fn warnings(text: &str) -> Vec<String> {
    let (_, w) = Task::parse_with_warnings(text, Path::new("."), "t.toml").unwrap();
    w.iter().map(ToString::to_string).collect()
}

const CONTACT: &str =
    "name='x'\nrobot='r'\nrate_hz=15\nduration_s=1\n[approach]\nspeed_mm_per_s=1\n";

#[test]
fn per_cycle_gains_whose_keys_do_not_say_so_load_unchanged_and_are_warned_about() {
    let legacy = format!(
        "{CONTACT}[law]\nkind='pid'\nkp_mm_per_lbf = 0.1\nkv_mm_per_lbf = 0.1\nki_mm_per_lbf = 0.01\n[reference]\nkind='constant'\nvalue_lbf=5\n"
    );
    let named = format!(
        "{CONTACT}[law]\nkind='pid'\nkp_mm_per_lbf_per_cycle = 0.1\nkv_mm_per_lbf = 0.1\nki_mm_per_lbf_per_cycle = 0.01\n[reference]\nkind='constant'\nvalue_lbf=5\n"
    );
    // The same task either way.
    assert_eq!(
        unplaced(parse(&legacy).unwrap()),
        unplaced(parse(&named).unwrap())
    );
    assert_eq!(
        warnings(&legacy),
        [
            "t.toml:9: law.kp_mm_per_lbf: `kp_mm_per_lbf` is per control cycle: changing rate_hz retunes the loop; spell it `kp_mm_per_lbf_per_cycle`, or use `kp_m_per_s_per_n`",
            "t.toml:11: law.ki_mm_per_lbf: `ki_mm_per_lbf` is per control cycle: changing rate_hz retunes the loop; spell it `ki_mm_per_lbf_per_cycle`, or use `ki_m_per_s2_per_n`",
        ],
        "a derivative gain in mm/lbf does not depend on the rate: no warning for kv"
    );
    assert!(warnings(&named).is_empty(), "{:?}", warnings(&named));
    let gain = format!("{HEAD}[[phase]]\nname='g'\nkind='accommodation'\ngain_mm_per_lbf = 0.5\n");
    assert_eq!(
        warnings(&gain),
        [
            "t.toml:8: phase[1].gain_mm_per_lbf: `gain_mm_per_lbf` is per control cycle: changing rate_hz retunes the loop; spell it `gain_mm_per_lbf_per_cycle`, or use `gain_m_per_s_per_n`"
        ]
    );
}

#[test]
fn bare_keys_without_a_unit_load_unchanged_and_are_warned_about() {
    let bare = format!(
        "{CONTACT}[law]\nkind='pid'\nkp_m_per_s_per_n=1e-4\ndead_band = 0.45\n[reference]\nkind='rectified-sine'\namplitude = 3.0\nperiod = 50.0\n"
    );
    let named = format!(
        "{CONTACT}[law]\nkind='pid'\nkp_m_per_s_per_n=1e-4\ndead_band_lbf = 0.45\n[reference]\nkind='rectified-sine'\namplitude_lbf = 3.0\nperiod_s = 50.0\n"
    );
    assert_eq!(
        unplaced(parse(&bare).unwrap()),
        unplaced(parse(&named).unwrap())
    );
    assert_eq!(
        warnings(&bare),
        [
            "t.toml:10: law.dead_band: `dead_band` has no unit in its name and is read in lbf: spell it `dead_band_lbf`, or `dead_band_n` in SI",
            "t.toml:13: reference.amplitude: `amplitude` has no unit in its name and is read in lbf: spell it `amplitude_lbf`, or `amplitude_n` in SI",
            "t.toml:14: reference.period: `period` has no unit in its name and is read in s: spell it `period_s`",
        ]
    );
    assert!(warnings(&named).is_empty());
}

#[test]
fn the_fixtures_spell_every_unit_and_say_per_cycle() {
    for e in std::fs::read_dir(tasks()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let (_, w) = Task::load_with_warnings(&p).unwrap();
            assert!(w.is_empty(), "{}: {w:?}", p.display());
        }
    }
}

#[test]
fn the_chapter_4_fixtures_start_at_the_powercube_nominal_tool_pose() {
    for name in ["force-regulation", "force-tracking", "compliant-retract"] {
        let t = Task::load(&tasks().join(format!("{name}.toml"))).unwrap();
        match &t.start {
            Some(StartPose::Tool {
                position,
                orientation: Some(r),
            }) => {
                // The PowerCube's tool point at joints (0, -30, -60, 0, 90, 0) deg.
                assert_eq!(position.x, 0.28, "{name}");
                assert_eq!(position.y, 0.0, "{name}");
                assert!((position.z + 0.229_496_732).abs() < 1e-9, "{name}");
                // Pointing down.
                let z = r * fmc_math::nalgebra::Vector3::z();
                assert!((z.z + 1.0).abs() < 1e-12, "{name}: {z:?}");
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn a_phase_keeps_its_kind_as_written() {
    let t = Task::load(&tasks().join("surface-following.toml")).unwrap();
    let kinds: Vec<(&str, &str)> = t
        .phases
        .iter()
        .map(|p| (p.kind.as_str(), p.law.name()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("guarded-approach", "move"),
            ("pid", "pid"),
            ("hybrid", "pid"),
            ("move", "move")
        ]
    );
    let t = Task::load(&tasks().join("compliant-retract.toml")).unwrap();
    let kinds: Vec<&str> = t.phases.iter().map(|p| p.kind.as_str()).collect();
    assert_eq!(kinds, ["move", "compliant", "compliant", "move"]);
}

#[test]
fn a_profile_peak_is_its_largest_magnitude() {
    assert_eq!(Profile::Constant { value: -4.0 }.peak_abs(), 4.0);
    let s = Profile::Step {
        at: 1.0,
        before: 2.0,
        after: -7.0,
    };
    assert_eq!(s.peak_abs(), 7.0);
    let r = Profile::RectifiedSine {
        amplitude: 3.0,
        period: 50.0,
    };
    assert_eq!(r.peak_abs(), 3.0);
    // Eq. 4-15 peaks at 65 N.
    let pcb = Profile::PcbInsertion.peak_abs();
    assert!((pcb - 65.0).abs() < 0.05, "{pcb}");
}
