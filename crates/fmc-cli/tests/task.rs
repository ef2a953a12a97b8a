//! `fmc task check` and `fmc run --robot`: a task file checked against a cell and printed
//! in SI, a bad one (in the file, or on the robot and cell it would run on) refused in one
//! line naming file, line and key with exit status 1; legacy spellings warned about; the
//! chapter-4 fixtures run on the 7-DOF arm.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run fmc")
}

#[test]
fn task_check_prints_every_fixture_in_si() {
    for name in [
        "force-regulation",
        "force-tracking",
        "compliant-retract",
        "surface-following",
        "deburring-pass",
        "pcb-insertion",
        "hand-guiding",
        "fixture-hand-push",
    ] {
        let out = fmc(&["task", "check", &format!("fixtures/tasks/{name}.toml")]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            text.starts_with(&format!("task {name}")) || text.contains("task "),
            "{text}"
        );
        assert!(text.contains("phase 1 `"), "{name}: {text}");
    }
    // The thesis's per-cycle gains, read at 15 Hz: 0.1 mm/lbf per cycle is
    // 2.248e-5 m/N per cycle, 3.372e-4 m/s per N; 0.01 mm/lbf per cycle of integral gain
    // is 5.058e-4 m/s² per N.
    let out = fmc(&["task", "check", "fixtures/tasks/force-regulation.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("K_P 3.3721e-4 m/s per N (2.2481e-5 m/N per cycle)"),
        "{text}"
    );
    assert!(
        text.contains("K_I 5.0582e-4 m/s² per N (2.2481e-6 m/N per cycle)"),
        "{text}"
    );
    assert!(
        text.contains("until    normal force > 1.112055 N (contact) -> contact"),
        "{text}"
    );
    // The robot path as a reader would write it, the cell and the limits the run has: no
    // force limit in the task, so the sensor's rated capacity (150 / 300 lbf).
    assert!(
        text.contains("  robot        fixtures/robots/powercube.toml\n"),
        "{text}"
    );
    assert!(
        text.contains("cell         sim (position-servo plant); robot fixtures/robots/powercube.toml, 6 joints"),
        "{text}"
    );
    assert!(
        text.contains("run limits   |F| <= (667.233242, 667.233242, 1334.466485) N"),
        "{text}"
    );
    assert!(
        text.contains("start q      [0, -30, -60, 0, 90, 0] deg (solved)"),
        "{text}"
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A task's own force limit is the one that applies when it is tighter.
    let out = fmc(&["task", "check", "fixtures/tasks/deburring-pass.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("run limits   |F| <= (25, 25, 25) N"),
        "{text}"
    );
}

#[test]
fn task_check_prints_the_kind_as_written_and_how_fmc_runs_it() {
    let out = fmc(&["task", "check", "fixtures/tasks/surface-following.toml"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for line in [
        "phase 1 `approach`: guarded-approach (fmc runs it as `move`)\n",
        "phase 2 `transition`: pid\n",
        "phase 3 `follow`: hybrid (fmc runs it as `pid`)\n",
        "phase 4 `retract`: move\n",
    ] {
        assert!(text.contains(line), "{line}: {text}");
    }
}

#[test]
fn task_check_takes_the_robot_and_the_cell_a_run_takes() {
    let out = fmc(&[
        "task",
        "check",
        "fixtures/tasks/force-regulation.toml",
        "--robot",
        "fixtures/robots/redundant7.urdf",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("robot fixtures/robots/redundant7.urdf, 7 joints"),
        "{text}"
    );
    assert!(text.contains("tool at (0.28, 0, -0.229497) m"), "{text}");
    let out = fmc(&[
        "task",
        "check",
        "fixtures/tasks/force-regulation.toml",
        "--cell",
        "hil",
    ]);
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .contains("cell         hil (simulated PowerCube modules)")
    );
    // A hardware cell is checked without opening a device; its limits apply.
    let out = fmc(&[
        "task",
        "check",
        "fixtures/tasks/surface-following.toml",
        "--cell",
        "fixtures/cells/socketcand-netft.toml",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("checked on a simulated twin"), "{text}");
    assert!(
        text.contains("following error <= 0.174533 rad (10 deg)"),
        "{text}"
    );
    // The hil preset's modules are the thesis's six.
    let out = fmc(&[
        "task",
        "check",
        "fixtures/tasks/hand-guiding.toml",
        "--cell",
        "hil",
        "--robot",
        "fixtures/robots/redundant7.urdf",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error: --robot: cell `hil`: "), "{err}");
}

/// A folder of task files for one test, removed when dropped.
struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("fmc-task-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
    fn write(&self, name: &str, text: &str) -> String {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// Checks `file` and returns its one error line, asserting exit status 1.
fn refused(file: &str, extra: &[&str]) -> String {
    let mut args = vec!["task", "check", file];
    args.extend_from_slice(extra);
    let out = fmc(&args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(1), "{file}: {err}");
    assert!(
        out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    err
}

const HEAD: &str = "name = 'bad'\nrate_hz = 50\nduration_s = 2\n";
const GUIDE: &str = "\n[[phase]]\nname = 'p'\nkind = 'accommodation'\ngain_m_per_s_per_n = 0.001\n";

fn robots() -> String {
    root().join("fixtures/robots").display().to_string()
}

#[test]
fn task_check_refuses_what_the_run_would_refuse_naming_file_line_and_key() {
    let d = Dir::new("refused");
    let r = robots();
    // A robot file that does not exist.
    let f = d.write(
        "nofile.toml",
        &format!("{HEAD}robot = 'nowhere.toml'\n{GUIDE}"),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("nofile.toml:4: robot: robot model: "), "{e}");
    assert!(e.contains("nowhere.toml: cannot read"), "{e}");
    // Three joint values for the 7-joint arm.
    let f = d.write(
        "q3.toml",
        &format!("{HEAD}robot = '{r}/redundant7.urdf'\n[start]\nq_deg = [0, 10, 20]\n{GUIDE}"),
    );
    let e = refused(&f, &[]);
    assert!(
        e.contains("q3.toml:6: start.q_deg: the task's start pose has 3 joint values; the robot has 7 joints"),
        "{e}"
    );
    // The same count on a robot given on the command line.
    let f = d.write(
        "q6.toml",
        &format!(
            "{HEAD}robot = '{r}/powercube.toml'\n[start]\nq_deg = [0, -30, -60, 0, 90, 0]\n{GUIDE}"
        ),
    );
    let out = fmc(&["task", "check", &f]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e = refused(&f, &["--robot", "fixtures/robots/redundant7.urdf"]);
    assert!(e.contains("q6.toml:6: start.q_deg: the task's start pose has 6 joint values; the robot has 7 joints"), "{e}");
    // A joint outside its limits.
    let f = d.write(
        "limit.toml",
        &format!(
            "{HEAD}robot = '{r}/powercube.toml'\n[start]\nq_deg = [0, -30, -60, 0, 400, 0]\n{GUIDE}"
        ),
    );
    let e = refused(&f, &[]);
    assert!(
        e.contains("limit.toml:6: start.q_deg: the task's start pose: joint 5 at 400.00°"),
        "{e}"
    );
    // A tool pose out of reach.
    let f = d.write(
        "far.toml",
        &format!(
            "{HEAD}robot = '{r}/powercube.toml'\n[start]\ntool_position_m = [5, 0, 0]\n{GUIDE}"
        ),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("far.toml:6: start.tool_position_m: the task's start tool pose (5.0000, 0.0000, 0.0000) m: "), "{e}");
    // A torque-level phase without the rigid-body plant.
    let f = d.write(
        "imp.toml",
        &format!("{HEAD}robot = '{r}/powercube.toml'\n[[phase]]\nname = 'hold'\nkind = 'impedance'\nstiffness_n_per_m = 1000\n"),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("imp.toml:7: phase[1].kind: `impedance` is torque-level: it needs an arm that takes joint torques, and cell `sim`'s arm takes positions; give the task `plant = \"rigid-body\"`"), "{e}");
    // With it, the task checks.
    let f = d.write(
        "imp-rigid.toml",
        &format!("{HEAD}robot = '{r}/powercube.toml'\nplant = 'rigid-body'\n[[phase]]\nname = 'hold'\nkind = 'impedance'\nstiffness_n_per_m = 1000\n"),
    );
    let out = fmc(&["task", "check", &f]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("sim (rigid-body plant"));
    // ... but not on a cell whose arm is its own (simulated modules).
    let e = refused(&f, &["--cell", "hil"]);
    assert!(
        e.contains("imp-rigid.toml:5: plant: `impedance` is torque-level"),
        "{e}"
    );
    // A URDF tip that does not exist; a branching URDF without a tip.
    d.write("branch.urdf", BRANCH);
    let f = d.write(
        "tip.toml",
        &format!("{HEAD}robot = 'branch.urdf'\ntip = 'nolink'\n{GUIDE}"),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("tip.toml:5: tip: robot model: "), "{e}");
    assert!(e.contains("tip \"nolink\": no link of that name"), "{e}");
    let f = d.write(
        "notip.toml",
        &format!("{HEAD}robot = 'branch.urdf'\n{GUIDE}"),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("notip.toml:4: robot: robot model: "), "{e}");
    assert!(e.contains("branches and no tip link was given"), "{e}");
    let f = d.write(
        "tipped.toml",
        &format!("{HEAD}robot = 'branch.urdf'\ntip = 'a'\n{GUIDE}"),
    );
    let out = fmc(&["task", "check", &f]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("  tip          a\n"));
}

const BRANCH: &str = r#"<robot name="branch">
  <link name="base"/>
  <link name="a"/>
  <link name="b"/>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="base"/><child link="b"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"#;

#[test]
fn task_check_refuses_a_force_reference_above_the_force_limit_that_applies() {
    let d = Dir::new("force");
    let r = robots();
    let press = |limits: &str, z: &str| {
        format!(
            "{HEAD}robot = '{r}/powercube.toml'\n{limits}[[phase]]\nname = 'press'\nkind = 'pid'\nkp_m_per_s_per_n = 1e-4\n[phase.axes]\nz = {z}\n"
        )
    };
    // The task's own limit.
    let f = d.write(
        "task-limit.toml",
        &press("[limits]\nmax_force_n = 20\n", "{ force_n = 25 }"),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("task-limit.toml:12: phase[1].axes.z.force_n: phase `press` asks up to 25 N along base z, above the force limit of 20 N that applies"), "{e}");
    let f = d.write(
        "task-limit-ok.toml",
        &press("[limits]\nmax_force_n = 20\n", "{ force_n = 15 }"),
    );
    let out = fmc(&["task", "check", &f]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The sensor's rated capacity (300 lbf axial) applies without a task limit, and a
    // profile is judged by its largest value.
    let f = d.write(
        "capacity.toml",
        &press(
            "",
            "{ force = { kind = 'step', at_s = 1, before_n = 5, after_n = 2000 } }",
        ),
    );
    let e = refused(&f, &[]);
    assert!(e.contains("capacity.toml:10: phase[1].axes.z.force: phase `press` asks up to 2000 N along base z, above the force limit of 1334.466485 N"), "{e}");
    // The contact form: the thesis's 500 lbf reference of the issue.
    let text = std::fs::read_to_string(root().join("fixtures/tasks/force-regulation.toml"))
        .unwrap()
        .replace("value_lbf = 5.0", "value_lbf = 500.0")
        .replace(
            "\"../",
            &format!("\"{}/", root().join("fixtures").display()),
        );
    assert!(text.contains("value_lbf = 500.0"));
    let f = d.write("regulation-500.toml", &text);
    let e = refused(&f, &[]);
    assert!(e.contains("regulation-500.toml:"), "{e}");
    assert!(
        e.contains(": reference.value_lbf: phase `contact` asks up to 2224.11"),
        "{e}"
    );
}

#[test]
fn legacy_spellings_check_with_warnings_on_standard_error() {
    let d = Dir::new("legacy");
    let text = std::fs::read_to_string(root().join("fixtures/tasks/force-regulation.toml"))
        .unwrap()
        .replace("kp_mm_per_lbf_per_cycle", "kp_mm_per_lbf")
        .replace("ki_mm_per_lbf_per_cycle", "ki_mm_per_lbf")
        .replace("value_lbf = 5.0", "value = 5.0   # lbf")
        .replace(
            "\"../",
            &format!("\"{}/", root().join("fixtures").display()),
        );
    let f = d.write("legacy.toml", &text);
    let line = |key: &str| {
        text.lines()
            .position(|l| l.starts_with(key))
            .map(|i| i + 1)
            .unwrap()
    };
    let out = fmc(&["task", "check", &f]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines,
        [
            format!(
                "warning: {f}:{}: law.kp_mm_per_lbf: `kp_mm_per_lbf` is per control cycle: changing rate_hz retunes the loop; spell it `kp_mm_per_lbf_per_cycle`, or use `kp_m_per_s_per_n`",
                line("kp_")
            ),
            format!(
                "warning: {f}:{}: law.ki_mm_per_lbf: `ki_mm_per_lbf` is per control cycle: changing rate_hz retunes the loop; spell it `ki_mm_per_lbf_per_cycle`, or use `ki_m_per_s2_per_n`",
                line("ki_")
            ),
            format!(
                "warning: {f}:{}: reference.value: `value` has no unit in its name and is read in lbf: spell it `value_lbf`, or `value_n` in SI",
                line("value")
            ),
        ],
        "{err}"
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("  3 warnings (on standard error)"), "{text}");
    // The same task as the fixture's spelling.
    let fixture = fmc(&["task", "check", "fixtures/tasks/force-regulation.toml"]);
    let strip = |s: &str| {
        s.lines()
            .filter(|l| {
                !l.contains("warning") && !l.contains("robot") && !l.contains("environment")
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        strip(&text),
        strip(&String::from_utf8_lossy(&fixture.stdout))
    );
}

#[test]
fn a_bad_task_is_one_line_naming_file_line_and_key() {
    let dir = std::env::temp_dir().join(format!("fmc-task-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.toml");
    std::fs::write(
        &p,
        "name = 'bad'\nrobot = 'r.toml'\nrate_hz = 50\nduration_s = 5\n\n[[phase]]\nname = 'p'\nkind = 'pid'\nkp_m_per_s_per_n = 1e-3\n[phase.axes]\nz = { force_n = 5, force_lbf = 1 }\n",
    )
    .unwrap();
    let out = fmc(&["task", "check", p.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.toml:11: phase[1].axes.z.force_lbf: give `force` in one unit only"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_chapter_4_fixtures_make_contact_on_the_7_joint_arm() {
    // They start from a tool pose (the PowerCube's nominal one), so the 7-joint arm starts
    // above the scale too and regulates 5 lbf (22.24 N) on it.
    let out = fmc(&[
        "run",
        "fixtures/tasks/force-regulation.toml",
        "--robot",
        "fixtures/robots/redundant7.urdf",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["metrics"];
    assert_eq!(m["stopped"], "completed");
    let contact = m["contact_time_s"].as_f64().unwrap();
    assert!((3.5..5.0).contains(&contact), "{m}");
    let last = m["final_force_N"].as_f64().unwrap();
    assert!((last - 22.24).abs() < 2.0, "{m}");
}

#[test]
fn run_takes_another_robot() {
    let out = fmc(&[
        "run",
        "fixtures/tasks/hand-guiding.toml",
        "--robot",
        "fixtures/robots/redundant7.urdf",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["metrics"]["stopped"], "completed");
    assert_eq!(v["task"], "hand-guiding");
}

#[test]
fn task_check_takes_the_tip_and_locks_run_takes() {
    let check = |extra: &[&str]| {
        let mut a = vec![
            "task",
            "check",
            "fixtures/tasks/force-regulation.toml",
            "--robot",
            "fixtures/robots/gripper7.urdf",
        ];
        a.extend_from_slice(extra);
        fmc(&a)
    };
    let out = check(&[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tip"));
    let out = check(&["--tip", "tcp", "--lock", "camera_pan=0.2"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = check(&["--tip", "tcp", "--lock", "camera_pan=9"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn task_check_refuses_a_start_outside_the_workspace_and_warns_of_limits_the_cell_overrides() {
    let d = Dir::new("workspace");
    let r = robots();
    // The PowerCube's start tool point is (0.28, 0, -0.2295) m.
    let f = d.write(
        "box.toml",
        &format!(
            "{HEAD}robot = '{r}/powercube.toml'\n[limits]\nworkspace_min_m = [0.5, 0.5, 0.5]\nworkspace_max_m = [0.6, 0.6, 0.6]\n{GUIDE}"
        ),
    );
    let e = refused(&f, &[]);
    assert!(
        e.contains("box.toml:6: limits.workspace_min_m: the start tool point")
            && e.contains("outside the workspace box on x"),
        "{e}"
    );
    // A following-error limit looser than the cell's 2°: checked, with a warning.
    let f = d.write(
        "loose.toml",
        &format!(
            "{HEAD}robot = '{r}/powercube.toml'\n[limits]\nfollowing_error_deg = 3\ncontact_timeout_s = 0.2\n{GUIDE}"
        ),
    );
    let out = fmc(&["task", "check", &f]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("loose.toml:6: limits.following_error_deg: the cell's following-error limit")
            && !err.contains("contact time-out"),
        "{err}"
    );
}
