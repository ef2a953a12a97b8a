//! A task file's `tip` and `lock` (docs/task-format.md; "Your robot's URDF" in
//! docs/model-format.md): both forms of the lock table read into `Task::tip` and
//! `Task::lock` as written, in SI, and a bad key is an error naming the file, the line and
//! the key. That they reach the model is checked where the model is loaded
//! (crates/fmc-cli/tests/tip_lock.rs runs such a task).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use fmc_task::{Task, TaskError};

const HEAD: &str = "name = 'x'\nrobot = 'robots/gripper7.urdf'\nrate_hz = 50\nduration_s = 1\n";

const PHASE: &str = "\n[[phase]]\nname = 'guide'\nkind = 'accommodation'\n\
                     gain_m_per_s_per_n = 0.002\n";

fn parse(robot_keys: &str) -> Result<Task, TaskError> {
    Task::parse_named(
        &format!("{HEAD}{robot_keys}{PHASE}"),
        Path::new("/tasks"),
        "t.toml",
    )
}

#[test]
fn tip_and_a_lock_section_are_read() {
    let t = parse("tip = 'tcp'\n\n[lock]\nfinger_left_joint = 0.02\ncamera_pan = -0.5\n").unwrap();
    assert_eq!(t.robot, Path::new("/tasks/robots/gripper7.urdf"));
    assert_eq!(t.tip.as_deref(), Some("tcp"));
    let mut lock = t.lock.clone();
    lock.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(
        lock,
        [
            ("camera_pan".to_string(), -0.5),
            ("finger_left_joint".to_string(), 0.02)
        ]
    );
}

#[test]
fn the_inline_lock_table_reads_the_same() {
    let inline =
        parse("tip = 'tcp'\nlock = { finger_left_joint = 0.02, camera_pan = -0.5 }\n").unwrap();
    let section =
        parse("tip = 'tcp'\n[lock]\nfinger_left_joint = 0.02\ncamera_pan = -0.5\n").unwrap();
    let sorted = |t: &Task| {
        let mut l = t.lock.clone();
        l.sort_by(|a, b| a.0.cmp(&b.0));
        l
    };
    assert_eq!(sorted(&inline), sorted(&section));
    assert_eq!(inline.tip, section.tip);
}

#[test]
fn without_tip_and_lock_the_model_keeps_its_defaults() {
    let t = parse("").unwrap();
    assert!(t.tip.is_none());
    assert!(t.lock.is_empty());
    // A lock without a tip is kept: the default tip may be the one candidate.
    let t = parse("[lock]\ncamera_pan = 0.25\n").unwrap();
    assert!(t.tip.is_none());
    assert_eq!(t.lock, [("camera_pan".to_string(), 0.25)]);
}

#[test]
fn bad_tip_and_lock_keys_name_file_line_and_key() {
    // Values are numbers in rad or m: a string, a table or an array is refused at its line.
    for (keys, line, key) in [
        (
            "tip = 'tcp'\n[lock]\nfinger_left_joint = 'open'\n",
            7,
            "finger_left_joint",
        ),
        (
            "tip = 'tcp'\nlock = { camera_pan = [0.1] }\n",
            6,
            "camera_pan",
        ),
        ("tip = 3\n", 5, "tip"),
        ("lock = 0.02\n", 5, "lock"),
    ] {
        let e = parse(keys).unwrap_err().to_string();
        assert!(e.contains(&format!("t.toml:{line}: ")), "{keys:?}: {e}");
        assert!(e.contains(key), "{keys:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}
