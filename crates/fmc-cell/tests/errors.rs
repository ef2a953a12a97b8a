//! What went wrong with a cell is a `CellError` variant a caller can branch on, its source
//! kept, and its text the one the command line prints.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::error::Error as _;
use std::path::{Path, PathBuf};

use fmc_cell::{
    Cell, CellError, CellSpec, FileReason, Refused, SimWorld, StartError, StartOrigin, TaskKey,
    TaskMismatch, Unsupported,
};
use fmc_math::nalgebra::Vector3;
use fmc_task::{StartPose, Task};

fn task(name: &str) -> Task {
    Task::load(&fmc_testkit::fixture(&format!("tasks/{name}.toml"))).unwrap()
}

fn sim_cell() -> Cell {
    let spec = CellSpec::preset("sim").unwrap();
    Cell::build(
        &spec,
        &fmc_testkit::fixture("robots/powercube.toml"),
        &SimWorld::default(),
    )
    .unwrap()
}

#[test]
fn a_robot_that_does_not_load_keeps_the_loaders_error() {
    let spec = CellSpec::preset("sim").unwrap();
    let e = Cell::build(&spec, Path::new("no-such-robot.toml"), &SimWorld::default()).unwrap_err();
    let CellError::Model(m) = &e else {
        panic!("{e:?}");
    };
    let m: &fmc_model::ModelError = m;
    let source = e.source().expect("the loader's error is the source");
    assert_eq!(source.to_string(), m.to_string());
    assert!(e.to_string().starts_with("robot model: "), "{e}");
}

#[test]
fn a_task_start_pose_names_its_count_joint_and_reach() {
    let mut cell = sim_cell();
    let e = cell
        .set_start(&StartPose::Joints(vec![0.0; 5]))
        .unwrap_err();
    assert!(
        matches!(
            e,
            CellError::Start(StartError::JointCount {
                origin: StartOrigin::Task,
                given: 5,
                expected: 6
            })
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "invalid cell: the task's start pose has 5 joint values; the robot has 6 joints"
    );

    let e = cell
        .set_start(&StartPose::Joints(vec![0.0, 0.0, 0.0, 0.0, 0.0, 100.0]))
        .unwrap_err();
    let CellError::Start(StartError::OutsideLimits {
        origin: StartOrigin::Task,
        joint,
        value_rad,
        lower_rad,
        upper_rad,
    }) = e
    else {
        panic!("{e:?}");
    };
    assert_eq!(joint, 6);
    assert_eq!(value_rad, 100.0);
    assert!(lower_rad < upper_rad && upper_rad < value_rad);
    let text = e.to_string();
    assert!(
        text.contains("joint 6 at 5729.58° is outside its limits"),
        "{text}"
    );

    let far = Vector3::new(10.0, 0.0, 0.0);
    let e = cell
        .set_start(&StartPose::Tool {
            position: far,
            orientation: None,
        })
        .unwrap_err();
    let CellError::Start(StartError::Unreachable { position_m, .. }) = &e else {
        panic!("{e:?}");
    };
    assert_eq!(*position_m, far);
    assert!(e.source().is_some_and(|s| s.source().is_some()), "{e:?}");
    assert!(
        e.to_string()
            .starts_with("invalid cell: the task's start tool pose (10.0000, 0.0000, 0.0000) m: "),
        "{e}"
    );
}

#[test]
fn an_arm_that_does_not_reach_the_start_pose_in_time_names_the_worst_joint() {
    let mut cell = sim_cell();
    let mut q = cell.start_q().to_vec();
    q[1] += 0.5;
    cell.set_start(&StartPose::Joints(q)).unwrap();
    let e = cell
        .prepare(std::time::Duration::from_millis(1))
        .unwrap_err();
    let CellError::Start(StartError::Timeout {
        timeout,
        worst_joint,
        worst_rad,
    }) = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(*timeout, std::time::Duration::from_millis(1));
    assert_eq!(*worst_joint, 2);
    assert!(*worst_rad > 0.3 && *worst_rad <= 0.5, "{worst_rad}");
    assert!(
        e.to_string().starts_with(
            "invalid cell: the arm did not reach the start pose within 1ms (worst joint "
        ),
        "{e}"
    );
}

#[test]
fn a_task_that_does_not_fit_the_cell_says_how() {
    let mut cell = sim_cell();
    let mut t = task("force-regulation");
    t.rate_hz = 5000.0;
    let e = cell.run(&t).unwrap_err();
    let CellError::Refused(r) = &e else {
        panic!("{e:?}");
    };
    let Refused::Mismatch(TaskMismatch::RateTooHigh {
        task_hz,
        cell: name,
        max_hz,
    }) = &r.error
    else {
        panic!("{e:?}");
    };
    assert_eq!((*task_hz, name.as_str(), *max_hz), (5000.0, "sim", 1000.0));
    assert_eq!(r.key, TaskKey::task("", &["rate"]));
    assert_eq!(
        e.to_string(),
        "the task runs at 5000 Hz; cell `sim` runs at most 1000 Hz"
    );

    let t = task("impedance-hand-push");
    let mut cell = Cell::build(
        &CellSpec::preset("hil").unwrap(),
        &t.robot,
        &SimWorld::default(),
    )
    .unwrap();
    let e = cell.run(&t).unwrap_err();
    let CellError::Refused(r) = &e else {
        panic!("{e:?}");
    };
    assert!(
        matches!(&r.error, Refused::Mismatch(TaskMismatch::TorqueLevel { kind, cell, own_plant: true })
            if kind == "impedance" && cell == "hil"),
        "{e:?}"
    );
    // The task asks for the rigid-body plant, which this cell's own modules are not.
    assert_eq!(r.key, TaskKey::task("", &["plant"]));
    assert_eq!(
        r.key.in_task(&t.places).unwrap(),
        t.places.find("", "plant").unwrap().to_string()
    );
}

#[test]
fn a_cell_files_bad_values_keep_a_typed_reason() {
    let file = |text: &str| CellSpec::parse(text, Path::new("c.toml")).unwrap_err();
    let e = file("[sensor]\nkind = \"sim\"\nbias_samples = 1\n[arm]\nkind = \"servo-plant\"\n");
    let CellError::File {
        file: f,
        line,
        key,
        reason,
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(
        (f.clone(), *line, key.as_str()),
        (PathBuf::from("c.toml"), Some(3), "sensor.bias_samples")
    );
    assert!(
        matches!(reason, FileReason::TooSmall { min: 2 }),
        "{reason:?}"
    );
    assert_eq!(
        e.to_string(),
        "c.toml:3: sensor.bias_samples: must be at least 2"
    );

    let e = file("[sensor]\nkind = \"sim\"\n[arm]\nkind = \"sim-powercube\"\n");
    assert!(
        matches!(&e, CellError::File { key, reason: FileReason::Pairing, .. } if key == "arm.kind"),
        "{e:?}"
    );

    let e = file(
        "[sensor]\nkind = \"netft\"\naddress = \"nowhere\"\n[arm]\nkind = \"powercube\"\nbus = \"socketcan:can0\"\n",
    );
    let CellError::File {
        reason: FileReason::NotAddress { value, .. },
        ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(value, "nowhere");
    // The reason is the message's end, not a second cause that would repeat it.
    assert!(e.source().is_none());

    let e = file("[sensor]\nkind = \"sim\"\nrate_hz = -1.0\n[arm]\nkind = \"servo-plant\"\n");
    assert!(
        matches!(&e, CellError::File { reason: FileReason::NotPositive { value }, .. } if *value == -1.0),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "c.toml:3: sensor.rate_hz: -1 must be finite and > 0"
    );

    let e = file("[sensor]\nkind = \"laser\"\n[arm]\nkind = \"servo-plant\"\n");
    assert!(
        matches!(&e, CellError::File { reason: FileReason::UnknownSensorKind { value }, .. } if value == "laser"),
        "{e:?}"
    );
}

#[test]
fn an_unknown_preset_is_unsupported() {
    let e = CellSpec::preset("lab").unwrap_err();
    assert!(
        matches!(&e, CellError::Unsupported(Unsupported::NoPreset { name }) if name == "lab"),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "invalid cell: no preset `lab` (presets: sim, hil)"
    );
}
