//! `Cell::check`: what a run refuses, refused before it, named by the key of the task
//! file it is about; `Cell::run` refuses the same; a `Session` opens a task on a cell as
//! the command line does.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;

use fmc_cell::{
    ArmSpec, Cell, CellChoice, CellError, CellSpec, CheckWarning, Refusal, Refused, Session,
    SessionOptions, SimWorld, TaskKey,
};
use fmc_task::Task;

/// Writes a task file of one phase on the PowerCube, with `keys` at its top level and
/// `phase` as its phase's keys, and loads it.
fn task_file(name: &str, keys: &str, phase: &str) -> (Task, PathBuf) {
    let dir = std::env::temp_dir().join(format!("fmc-cell-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    let robot = fmc_testkit::fixture("robots/powercube.toml");
    std::fs::write(
        &path,
        format!(
            "name = '{name}'\nrate_hz = 50\nduration_s = 2\nrobot = '{}'\n{keys}\n[[phase]]\nname = 'press'\n{phase}",
            robot.display()
        ),
    )
    .unwrap();
    (Task::load(&path).unwrap(), path)
}

fn sim_cell(task: &Task) -> Cell {
    Cell::build(
        &CellSpec::preset("sim").unwrap(),
        &task.robot,
        &SimWorld::default(),
    )
    .unwrap()
}

fn refusal(e: &CellError) -> &Refusal {
    match e {
        CellError::Refused(r) => r,
        other => panic!("not a refusal: {other:?}"),
    }
}

const PRESS_25: &str =
    "kind = 'pid'\nkp_m_per_s_per_n = 1e-4\n[phase.axes]\nz = { force_n = 25 }\n";

#[test]
fn a_reference_above_the_force_limit_is_refused_by_the_check_and_the_run() {
    let (t, path) = task_file("press", "[limits]\nmax_force_n = 20", PRESS_25);
    let mut cell = sim_cell(&t);
    let e = cell.check(&t).unwrap_err();
    let r = refusal(&e);
    let Refused::ReferenceAboveLimit {
        phase,
        moment,
        value,
        axis,
        limit,
    } = &r.error
    else {
        panic!("{e:?}");
    };
    assert_eq!(
        (phase.as_str(), *moment, *value, *axis, *limit),
        ("press", false, 25.0, 2, 20.0)
    );
    assert_eq!(r.key, TaskKey::task("phase[1].axes.z", &["force"]));
    // The key as the loader placed it: file, line and the key as written.
    assert_eq!(
        r.key.in_task(&t.places).unwrap(),
        format!("{}:12: phase[1].axes.z.force_n", path.display())
    );
    assert!(
        e.to_string().starts_with(
            "phase `press` asks up to 25 N along base z, above the force limit of 20 N that applies"
        ),
        "{e}"
    );
    // The run refuses it the same way, before anything moves.
    let e = cell.run(&t).unwrap_err();
    let r = refusal(&e);
    assert!(
        matches!(
            r.error,
            Refused::ReferenceAboveLimit {
                value: 25.0,
                limit: 20.0,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(r.key, TaskKey::task("phase[1].axes.z", &["force"]));
    // Within the limit, the task checks, and the limits it reports are the task's.
    let (t, _) = task_file("press-ok", "[limits]\nmax_force_n = 30", PRESS_25);
    let c = sim_cell(&t).check(&t).unwrap();
    assert_eq!(&c.limits.wrench.as_slice()[..3], &[30.0, 30.0, 30.0]);
    assert!(c.warnings.is_empty());
}

#[test]
fn a_start_outside_the_workspace_is_refused_by_the_check_and_the_run() {
    let (t, _) = task_file(
        "box",
        "[limits]\nworkspace_min_m = [0.5, 0.5, 0.5]\nworkspace_max_m = [0.6, 0.6, 0.6]",
        "kind = 'accommodation'\ngain_m_per_s_per_n = 0.001\n",
    );
    let mut cell = sim_cell(&t);
    for e in [cell.check(&t).unwrap_err(), cell.run(&t).unwrap_err()] {
        let r = refusal(&e);
        let Refused::StartOutsideWorkspace {
            point,
            axis,
            min,
            max,
        } = &r.error
        else {
            panic!("{e:?}");
        };
        // The PowerCube's start tool point is (0.28, 0, -0.2295) m: below the box on x.
        assert_eq!((*axis, *min, *max), (0, 0.5, 0.6));
        assert!((point.x - 0.28).abs() < 1e-9, "{point}");
        assert_eq!(
            r.key,
            TaskKey::task("limits", &["workspace_min", "workspace_max"])
        );
        assert!(
            r.key
                .in_task(&t.places)
                .unwrap()
                .ends_with(":6: limits.workspace_min_m"),
            "{:?}",
            r.key.in_task(&t.places)
        );
    }
}

#[test]
fn a_task_limit_the_cell_overrides_is_a_warning_and_the_check_reports_the_start() {
    let (t, _) = task_file(
        "loose",
        "[limits]\nfollowing_error_deg = 3",
        "kind = 'accommodation'\ngain_m_per_s_per_n = 0.001\n",
    );
    let c = sim_cell(&t).check(&t).unwrap();
    let [w] = c.warnings.as_slice() else {
        panic!("{:?}", c.warnings);
    };
    assert!(
        matches!(w, CheckWarning::FollowingErrorTighter { cell_rad } if (*cell_rad - 2f64.to_radians()).abs() < 1e-12),
        "{w:?}"
    );
    assert_eq!(w.key(), TaskKey::task("limits", &["following_error"]));
    // The cell's start pose (the thesis's experiment pose) and its tool point.
    assert!(!c.start_from_task);
    assert_eq!(c.joints, 6);
    assert!((c.start_tool.translation.x - 0.28).abs() < 1e-9);
    let text = c.to_string();
    assert!(
        text.contains("  start q      [0, -30, -60, 0, 90, 0] deg (the cell's); tool at (0.28, 0, -0.229497) m\n"),
        "{text}"
    );
    assert!(
        text.starts_with("  cell         sim (position-servo plant); robot "),
        "{text}"
    );
}

#[test]
fn a_session_opens_a_task_on_a_preset_or_on_a_hardware_cells_twin() {
    let file = fmc_testkit::fixture("tasks/surface-following.toml");
    let options = SessionOptions::new(CellChoice::parse("sim"));
    let (t, w) = options.load_task(&file).unwrap();
    let mut s = Session::open(t, w, &options).unwrap();
    assert_eq!(s.spec.name, "sim");
    assert!(s.check().is_ok());

    // A hardware cell, checked on its simulated twin: no device is opened, and the cell
    // keeps its own arm and limits.
    let cell = fmc_testkit::fixture("cells/socketcand-netft.toml");
    let mut options = SessionOptions::new(CellChoice::parse(cell.to_str().unwrap()));
    assert_eq!(options.cell, CellChoice::File(cell.clone()));
    assert_eq!(options.cell.to_string(), cell.display().to_string());
    assert_eq!(CellChoice::parse("hil").to_string(), "hil");
    options.twin = true;
    let (t, w) = options.load_task(&file).unwrap();
    let mut s = Session::open(t, w, &options).unwrap();
    let c = s.check().unwrap();
    assert!(matches!(c.arm, ArmSpec::PowerCube { .. }), "{:?}", c.arm);
    assert!(c.to_string().contains("checked on a simulated twin"));

    // Another robot: the hil preset's six modules do not drive seven joints, and the
    // refusal names the robot given.
    let mut options = SessionOptions::new(CellChoice::parse("hil"));
    options.robot = Some(fmc_testkit::fixture("robots/redundant7.urdf"));
    options.twin = true;
    let (t, w) = options
        .load_task(&fmc_testkit::fixture("tasks/hand-guiding.toml"))
        .unwrap();
    let e = Session::open(t, w, &options).unwrap_err();
    let r = refusal(&e);
    assert_eq!(r.key, TaskKey::RobotOverride);
    assert!(matches!(r.error, Refused::Build { .. }), "{e:?}");
    assert!(e.to_string().starts_with("cell `hil`: "), "{e}");
}
