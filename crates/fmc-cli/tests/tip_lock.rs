//! `--tip LINK` and `--lock NAME=VALUE` on the commands that take a robot file: a branching
//! URDF written here loads only with a tip, `model show` says what it merged and locked,
//! and the dynamics with a joint locked at a value are those of the same file with that
//! joint made fixed at that value.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] functions

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Two revolute joints to `link2` and the tip `tcp` fixed on it; a side branch `side`
/// (revolute, x) off link 1; beyond the tip a jaw `grip` (prismatic) and `grip_b` mimicking
/// it (−1, +0.01 m). `JOINTS` is replaced by the three off-chain joints.
const URDF: &str = r#"<robot name="branching">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0 0 0.1"/><mass value="2"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.2 0 0" rpy="0.1 0.2 0.3"/><mass value="1.5"/>
    <inertia ixx="0.001" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tcp"/>
  <link name="side_link"><inertial><origin xyz="0 0.1 0.05"/><mass value="1"/>
    <inertia ixx="0.001" iyy="0.002" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="jaw"><inertial><origin xyz="0 0.01 0"/><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="2e-4" izz="2e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="jaw_b"><inertial><origin xyz="0 -0.01 0"/><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="2e-4" izz="2e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="tcp_joint" type="fixed"><parent link="link2"/><child link="tcp"/>
    <origin xyz="0.4 0 0"/></joint>
  JOINTS
</robot>"#;

/// The off-chain joints as URDF has them.
const MOVABLE: &str = r#"
  <joint name="side" type="revolute"><parent link="link1"/><child link="side_link"/>
    <origin xyz="0 0.1 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="grip" type="prismatic"><parent link="tcp"/><child link="jaw"/>
    <origin xyz="0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="grip_b" type="prismatic"><parent link="tcp"/><child link="jaw_b"/>
    <origin xyz="0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.04" upper="0.04" effort="1" velocity="1"/>
    <mimic joint="grip" multiplier="-1" offset="0.01"/></joint>"#;

/// The same joints fixed at side = 0.7 rad (a rotation about x is `rpy="0.7 0 0"`),
/// grip = 0.02 m and grip_b = −0.02 + 0.01 m.
const FIXED: &str = r#"
  <joint name="side" type="fixed"><parent link="link1"/><child link="side_link"/>
    <origin xyz="0 0.1 0" rpy="0.7 0 0"/></joint>
  <joint name="grip" type="fixed"><parent link="tcp"/><child link="jaw"/>
    <origin xyz="0.07 0 0"/></joint>
  <joint name="grip_b" type="fixed"><parent link="tcp"/><child link="jaw_b"/>
    <origin xyz="0.04 0 0"/></joint>"#;

struct Files {
    dir: PathBuf,
    movable: String,
    fixed: String,
}

impl Files {
    fn new(tag: &str) -> Files {
        let dir = std::env::temp_dir().join(format!("fmc-cli-tip-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, joints: &str| {
            let path = dir.join(name);
            std::fs::write(&path, URDF.replace("JOINTS", joints)).unwrap();
            path.to_string_lossy().into_owned()
        };
        Files {
            movable: write("movable.urdf", MOVABLE),
            fixed: write("fixed.urdf", FIXED),
            dir: dir.clone(),
        }
    }
}

impl Drop for Files {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.dir).ok();
    }
}

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .output()
        .expect("run fmc")
}

fn stdout(out: &Output) -> String {
    assert!(
        out.status.success(),
        "fmc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(out)).expect("JSON output")
}

/// A one-line error with exit status `code`.
fn error(out: &Output, code: i32) -> String {
    assert_eq!(out.status.code(), Some(code), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err:?}");
    assert!(!err.contains("panicked"), "panic: {err}");
    err
}

/// Every number in a JSON value, in order.
fn numbers(v: &serde_json::Value, out: &mut Vec<f64>) {
    match v {
        serde_json::Value::Number(n) => out.push(n.as_f64().unwrap()),
        serde_json::Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        serde_json::Value::Object(o) => o.values().for_each(|x| numbers(x, out)),
        _ => {}
    }
}

fn assert_close(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    numbers(a, &mut x);
    numbers(b, &mut y);
    assert_eq!(x.len(), y.len(), "{what}");
    for (p, q) in x.iter().zip(&y) {
        assert!((p - q).abs() < 1e-13, "{what}: {p} vs {q}\n{a}\n{b}");
    }
}

const LOCKS: [&str; 6] = ["--tip", "tcp", "--lock", "side=0.7", "--lock", "grip=0.02"];

#[test]
fn a_branching_urdf_needs_a_tip_and_names_the_candidates() {
    let f = Files::new("candidates");
    for cmd in [
        vec!["model", "show", &f.movable],
        vec!["fk", &f.movable, "--q", "0,0"],
        vec!["dynamics", &f.movable, "--q", "0,0"],
    ] {
        let e = error(&fmc(&cmd), 1);
        assert!(
            e.contains(
                "the kinematic tree branches and no tip link was given; candidate tips: \
                 \"side_link\" (2 movable joints), \"jaw\" (3 movable joints), \"jaw_b\" (3 \
                 movable joints); choose one with --tip LINK"
            ),
            "{e}"
        );
    }
    let e = error(&fmc(&["model", "show", &f.movable, "--tip", "nowhere"]), 2);
    assert!(
        e.contains("tip \"nowhere\": no link of that name in the URDF; candidate tips:"),
        "{e}"
    );
}

#[test]
fn model_show_lists_candidates_merged_links_and_locks() {
    let f = Files::new("show");
    let mut args = vec!["model", "show", &f.movable];
    args.extend(LOCKS);
    let text = stdout(&fmc(&args));
    for line in [
        "model `branching`: 2 joints",
        "chain: root link `base` -> tip link `tcp`",
        "the tree branches; candidate tips (--tip): \"side_link\" (2 movable joints)",
        "side_link",
        "into `link1` (side branch)",
        "into `link2` (beyond the tip)",
        "locked joints (off the chain; --lock NAME=VALUE in rad or m, default 0):",
        "side",
        "revolute  0.700000 rad (--lock)",
        "prismatic 0.020000 m (--lock)",
        "prismatic -0.010000 m (mimics `grip`: -1 x + 0.01)",
    ] {
        assert!(text.contains(line), "missing {line:?} in\n{text}");
    }
    // Without locks, the joints off the chain are held at 0.
    let text = stdout(&fmc(&["model", "show", &f.movable, "--tip", "tcp"]));
    assert!(text.contains("revolute  0.000000 rad (default)"), "{text}");
    assert!(text.contains("prismatic 0.010000 m (mimics"), "{text}");
    // A TOML file shows what it showed before: no chain section.
    let pc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/powercube.toml");
    let text = stdout(&fmc(&["model", "show", pc.to_str().unwrap()]));
    assert!(
        !text.contains("chain:") && !text.contains("locked"),
        "{text}"
    );
}

#[test]
fn locked_joints_move_as_the_same_joints_made_fixed() {
    let f = Files::new("dynamics");
    let state = [
        "--q", "0.4,-1.1", "--qd", "0.7,-0.3", "--qdd", "-0.5,1.2", "--json",
    ];
    let run = |file: &str, locks: &[&str], cmd: &str, state: &[&str]| {
        let mut args = vec![cmd, file];
        args.extend(locks);
        args.extend(state);
        json(&fmc(&args))
    };
    let tip = ["--tip", "tcp"];
    for (cmd, state) in [
        ("dynamics", &state[..]),
        ("fk", &[state[0], state[1], "--json"][..]),
        ("jacobian", &[state[0], state[1], "--json"][..]),
    ] {
        let locked = run(&f.movable, &LOCKS, cmd, state);
        let fixed = run(&f.fixed, &tip, cmd, state);
        assert_close(&locked, &fixed, cmd);
    }
    // The locks matter: at 0 the dynamics differ.
    let at_zero = run(&f.movable, &tip, "dynamics", &state);
    let locked = run(&f.movable, &LOCKS, "dynamics", &state);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    numbers(&at_zero["tau_Nm"], &mut a);
    numbers(&locked["tau_Nm"], &mut b);
    assert!(a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-6));
    // The integrator sees the same model.
    let sim = ["--tau", "0,0", "--duration", "0.05", "--json"];
    let locked = run(&f.movable, &LOCKS, "simulate", &sim);
    let fixed = run(&f.fixed, &tip, "simulate", &sim);
    assert_close(&locked, &fixed, "simulate");
    // And inverse kinematics, to the pose FK gives at q = (0.3, -0.6).
    let t = run(&f.movable, &LOCKS, "fk", &["--q", "0.3,-0.6", "--json"]);
    let at = |r: usize, c: usize| t["T_si"][r][c].as_f64().unwrap();
    let (rx, ry, rz) = (
        at(2, 1).atan2(at(2, 2)),
        (-at(2, 0)).atan2(at(0, 0).hypot(at(1, 0))),
        at(1, 0).atan2(at(0, 0)),
    );
    let target = format!("{},{},{},{rx},{ry},{rz}", at(0, 3), at(1, 3), at(2, 3));
    let pose = [
        "--pose",
        target.as_str(),
        "--seed",
        "0,0",
        "--solver",
        "dls",
        "--json",
    ];
    let a = run(&f.movable, &LOCKS, "ik", &pose);
    let b = run(&f.fixed, &tip, "ik", &pose);
    assert_close(&a["q_rad"], &b["q_rad"], "ik");
    assert!((a["q_rad"][0].as_f64().unwrap() - 0.3).abs() < 1e-6, "{a}");
    assert!((a["q_rad"][1].as_f64().unwrap() + 0.6).abs() < 1e-6, "{a}");
}

#[test]
fn bad_tips_and_locks_are_one_line_errors() {
    let f = Files::new("errors");
    let show = |extra: &[&str]| {
        let mut args = vec!["model", "show", &f.movable, "--tip", "tcp"];
        args.extend(extra);
        fmc(&args)
    };
    // Argument syntax: exit status 2.
    let e = error(&show(&["--lock", "side"]), 2);
    assert!(e.contains("`side` is not NAME=VALUE"), "{e}");
    let e = error(&show(&["--lock", "side=open"]), 2);
    assert!(e.contains("`open` in `side=open` is not a number"), "{e}");
    let e = error(&show(&["--lock", "side=inf"]), 2);
    assert!(e.contains("not finite"), "{e}");
    let e = error(&show(&["--lock", "=1"]), 2);
    assert!(e.contains("no joint name"), "{e}");
    // Locks that do not fit the file: values the command cannot accept, exit status 2,
    // naming the lock and why.
    let e = error(&show(&["--lock", "nope=0"]), 2);
    assert!(
        e.contains("lock \"nope\": no joint of that name in the URDF"),
        "{e}"
    );
    let e = error(&show(&["--lock", "j2=0.1"]), 2);
    assert!(e.contains("lock \"j2\": the joint is on the chain"), "{e}");
    let e = error(&show(&["--lock", "grip_b=0.01"]), 2);
    assert!(e.contains("lock the leader instead"), "{e}");
    let e = error(&show(&["--lock", "grip=0.5"]), 2);
    assert!(
        e.contains("0.5 m is outside the joint's limits [0, 0.04] m"),
        "{e}"
    );
    let e = error(&show(&["--lock", "side=0.1", "--lock", "side=0.2"]), 2);
    assert!(e.contains("--lock side=... is given twice"), "{e}");
    // A TOML robot is one chain.
    let pc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/powercube.toml");
    let pc = pc.to_str().unwrap();
    let e = error(&fmc(&["fk", pc, "--q", "0,0,0,0,0,0", "--lock", "x=0"]), 2);
    assert!(e.contains("lock \"x\": no joint of that name"), "{e}");
    let e = error(&fmc(&["fk", pc, "--q", "0,0,0,0,0,0", "--tip", "x"]), 2);
    assert!(
        e.contains("tip \"x\": a TOML robot is one serial chain"),
        "{e}"
    );
}

#[test]
fn the_tip_chooses_the_end_effector() {
    let r7 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/redundant7.urdf");
    let r7 = r7.to_str().unwrap();
    let q = ["--q", "0.1,0.2,0.3,-1.2,0.4,0.5,0.6", "--json"];
    let fk = |tip: Option<&str>| {
        let mut args = vec!["fk", r7];
        if let Some(t) = tip {
            args.extend(["--tip", t]);
        }
        args.extend(q);
        json(&fmc(&args))
    };
    // The default tip is the single leaf, tool0; naming it changes nothing.
    assert_eq!(fk(None), fk(Some("tool0")));
    // The flange sits behind the tool: another pose.
    assert_ne!(fk(None), fk(Some("flange")));
}

#[test]
fn model_show_json_counts_from_one_and_names_units() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots");
    for (file, dof) in [("powercube.toml", 6), ("redundant7.urdf", 7)] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_fmc"))
            .args(["model", "show", "--json"])
            .arg(root.join(file))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["schema"], "fmc/model-show/v1");
        assert_eq!(v["dof"], dof);
        let joints = v["joints"].as_array().unwrap();
        assert_eq!(joints.len(), dof);
        assert_eq!(joints[0]["joint"], 1, "joints are counted from 1");
        assert!(joints[0]["min_rad"].is_number() && joints[0]["max_rad"].is_number());
        assert!(v["links"][0]["mass_kg"].is_number());
        assert!(v["total_mass_kg"].as_f64().unwrap() > 0.0);
        assert!(v["chain"]["tip"].is_string());
    }
}

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/robots")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn model_show_json_tags_places_and_sources() {
    let f = Files::new("json");
    let mut args = vec!["model", "show", &f.movable, "--json"];
    args.extend(LOCKS);
    let v = json(&fmc(&args));
    assert_eq!(v["schema"], "fmc/model-show/v1");
    let chain = &v["chain"];
    assert_eq!(chain["root"], "base");
    assert_eq!(chain["tip"], "tcp");
    let place = |link: &str| {
        chain["merged"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["link"] == link)
            .unwrap_or_else(|| panic!("{link} not merged: {chain}"))
            .clone()
    };
    assert_eq!(place("tcp")["place"], "fixed-on-chain");
    assert_eq!(place("side_link")["place"], "side-branch");
    assert_eq!(place("side_link")["into"], "link1");
    assert_eq!(place("side_link")["mass_kg"], 1.0);
    assert_eq!(place("jaw")["place"], "beyond-tip");
    let locked = |joint: &str| {
        chain["locked"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["joint"] == joint)
            .unwrap_or_else(|| panic!("{joint} not locked: {chain}"))
            .clone()
    };
    assert_eq!(
        locked("side"),
        serde_json::json!({"joint": "side", "kind": "revolute", "value_rad": 0.7, "source": "given"})
    );
    assert_eq!(
        locked("grip"),
        serde_json::json!({"joint": "grip", "kind": "prismatic", "value_m": 0.02, "source": "given"})
    );
    let b = locked("grip_b");
    assert_eq!(b["source"], "mimic");
    assert_eq!(b["leader"], "grip");
    assert_eq!(b["multiplier"], -1.0);
    assert_eq!(b["offset_m"], 0.01);
    assert!((b["value_m"].as_f64().unwrap() + 0.01).abs() < 1e-15, "{b}");
    // No Rust debug text anywhere.
    assert!(!chain.to_string().contains("Mimic"), "{chain}");
    // Without --lock the values are the default, 0.
    let v = json(&fmc(&[
        "model", "show", &f.movable, "--tip", "tcp", "--json",
    ]));
    let side = v["chain"]["locked"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["joint"] == "side")
        .unwrap()
        .clone();
    assert_eq!(side["source"], "default");
    assert_eq!(side["value_rad"], 0.0);
}

#[test]
fn a_floating_joint_off_the_chain_has_no_value_in_json() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-tip-float-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("float.urdf");
    // The side branch on a floating joint instead of a revolute one.
    let floating = MOVABLE.replace(
        r#"<joint name="side" type="revolute">"#,
        r#"<joint name="side" type="floating">"#,
    );
    let text = URDF.replace("JOINTS", &floating);
    std::fs::write(&path, text).unwrap();
    let p = path.to_str().unwrap();
    let v = json(&fmc(&["model", "show", p, "--tip", "tcp", "--json"]));
    let side = v["chain"]["locked"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["joint"] == "side")
        .unwrap()
        .clone();
    assert_eq!(side["joint"], "side");
    assert_eq!(side["kind"], "multi-dof");
    assert_eq!(side["held_at"], "zero configuration");
    assert!(
        side.get("value_rad").is_none() && side.get("value_m").is_none(),
        "{side}"
    );
    let text = stdout(&fmc(&["model", "show", p, "--tip", "tcp"]));
    assert!(
        text.contains("multi-DOF zero configuration (default)"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A UR-style file: `world` -> `base_link` fixed, a `base` frame fixed on `base_link`,
/// and two revolute joints to `tool0`, with a revolute side branch to `sensor`.
const UR_LIKE: &str = r#"<robot name="ur-like">
  <link name="world"/>
  <link name="base_link"><inertial><mass value="4"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0 0 0.1"/><mass value="2"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool0"><inertial><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/></joint>
  <joint name="base_frame" type="fixed"><parent link="base_link"/><child link="base"/></joint>
  <joint name="j1" type="continuous"><parent link="base_link"/><child link="link1"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="tool0"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  SENSOR
</robot>"#;

const SENSOR: &str = r#"<link name="sensor"><inertial><mass value="0.1"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="s" type="revolute"><parent link="link1"/><child link="sensor"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;

#[test]
fn leaves_on_the_fixed_base_are_no_candidates_and_no_tips() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-tip-base-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let branching = dir.join("branching.urdf");
    std::fs::write(&branching, UR_LIKE.replace("SENSOR", SENSOR)).unwrap();
    let single = dir.join("single.urdf");
    std::fs::write(&single, UR_LIKE.replace("SENSOR", "")).unwrap();
    let (branching, single) = (branching.to_str().unwrap(), single.to_str().unwrap());

    // `base` (0 movable joints) is not among the candidates.
    let e = error(&fmc(&["model", "show", branching]), 1);
    assert!(
        e.contains(
            "candidate tips: \"tool0\" (2 movable joints), \"sensor\" (2 movable joints); \
             choose one with --tip LINK"
        ),
        "{e}"
    );
    // With one arm and the `base` leaf, the arm's end is the default tip.
    let v = json(&fmc(&["model", "show", single, "--json"]));
    assert_eq!(v["dof"], 2);
    assert_eq!(v["chain"]["tip"], "tool0");
    assert_eq!(
        v["chain"]["candidate_tips"],
        serde_json::json!([{"link": "tool0", "movable_joints": 2}])
    );
    // Choosing a tip on the fixed base is a value the command cannot accept: exit 2, with
    // the reason and the candidates.
    for (file, tip) in [(branching, "base"), (single, "base"), (single, "world")] {
        let e = error(&fmc(&["fk", file, "--tip", tip, "--q", "0,0"]), 2);
        assert!(
            e.contains(&format!(
                "tip \"{tip}\": no movable joint between the root link \"world\" and it (the \
                 tip is on the fixed base, so the chain would have no joints); candidate tips: \
                 \"tool0\" (2 movable joints)"
            )),
            "{e}"
        );
        assert!(!e.contains("the model has no joints"), "{e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sim_cell_reads_its_robot_with_tip_and_locks() {
    let g7 = fixture("gripper7.urdf");
    let serve = |extra: &[&str]| {
        let mut args = vec![
            "sim",
            "cell",
            "--robot",
            &g7,
            "--can",
            "127.0.0.1:0",
            "--netft",
            "127.0.0.1:0",
            "--http",
            "127.0.0.1:0",
            "--duration",
            "0.2",
        ];
        args.extend(extra);
        fmc(&args)
    };
    // Six modules: the arm to link_6, the rest locked (the seventh joint at 0.3 rad).
    let out = stdout(&serve(&[
        "--tip",
        "link_6",
        "--lock",
        "joint_a7=0.3",
        "--lock",
        "finger_left_joint=0.02",
    ]));
    assert!(out.starts_with("socketcand 127.0.0.1:"), "{out}");
    // Without a tip the branching file is refused, naming the candidates.
    let e = error(&serve(&[]), 1);
    assert!(e.contains("choose one with --tip LINK"), "{e}");
    // Options that do not fit: exit 2, before anything is served.
    let e = error(
        &serve(&["--tip", "link_6", "--lock", "finger_left_joint=0.5"]),
        2,
    );
    assert!(
        e.contains("lock \"finger_left_joint\": 0.5 m is outside"),
        "{e}"
    );
    let e = error(&serve(&["--tip", "base_link"]), 2);
    assert!(e.contains("tip \"base_link\": no movable joint"), "{e}");
    let e = error(
        &serve(&[
            "--tip",
            "link_6",
            "--lock",
            "camera_pan=0.1",
            "--lock",
            "camera_pan=0.2",
        ]),
        2,
    );
    assert!(e.contains("--lock camera_pan=... is given twice"), "{e}");
}

#[test]
fn reproduce_prints_a_robot_error_once() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-tip-repro-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n").unwrap();
    let e = error(
        &fmc(&[
            "reproduce",
            "force-control",
            "--robot",
            bad.to_str().unwrap(),
        ]),
        1,
    );
    assert_eq!(e.matches("the model has no joints").count(), 1, "{e}");
    assert!(e.contains("bad.toml"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
    // The tip and locks of a branching URDF: needed, and checked before any experiment.
    let gripper = fixture("gripper7.urdf");
    let repro = |extra: &[&str]| {
        let mut a = vec!["reproduce", "force-control", "--robot", gripper.as_str()];
        a.extend_from_slice(extra);
        fmc(&a)
    };
    let e = error(&repro(&[]), 1);
    assert!(e.contains("choose one with --tip LINK"), "{e}");
    let e = error(&repro(&["--tip", "nosuch"]), 2);
    assert!(e.contains("nosuch"), "{e}");
    let e = error(
        &repro(&["--tip", "link_6", "--lock", "finger_left_joint=0.5"]),
        2,
    );
    assert!(e.contains("0.5 m is outside"), "{e}");
}

#[test]
fn a_task_files_tip_and_lock_reach_the_model() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-tip-task-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let env =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/environments/hand-push.toml");
    let task = |name: &str, keys: &str| {
        let path = dir.join(name);
        std::fs::write(
            &path,
            format!(
                "name = \"guide\"\nrobot = {:?}\nenvironment = {:?}\nrate_hz = 50.0\n\
                 duration_s = 0.5\nseed = 7\n{keys}\n[start]\ntool_position_m = [0.28, 0.0, -0.2295]\n\
                 tool_rpy_deg = [180.0, 0.0, 0.0]\n\n[[phase]]\nname = \"guide\"\n\
                 kind = \"accommodation\"\ngain_m_per_s_per_n = 0.002\n",
                fixture("gripper7.urdf"),
                env.to_string_lossy()
            ),
        )
        .unwrap();
        path.to_string_lossy().into_owned()
    };
    // With the tip, the branching file makes a 7-joint arm and the task runs.
    let ok = task(
        "ok.toml",
        "tip = \"tcp\"\nlock = { finger_left_joint = 0.02, camera_pan = -0.5 }\n",
    );
    let v = json(&fmc(&["run", &ok, "--json"]));
    assert_eq!(v["metrics"]["stopped"], "completed", "{v}");
    // Without it, the model cannot be made: the tip is what made it.
    let e = error(&fmc(&["run", &task("no-tip.toml", ""), "--json"]), 1);
    assert!(e.contains("no tip link was given"), "{e}");
    // A lock the joint cannot take is refused by the loader: the lock reached it too.
    let bad = task(
        "bad-lock.toml",
        "tip = \"tcp\"\n\n[lock]\nfinger_left_joint = 0.5\n",
    );
    let e = error(&fmc(&["run", &bad, "--json"]), 1);
    assert!(
        e.contains("lock \"finger_left_joint\": 0.5 m is outside the joint's limits [0, 0.04] m"),
        "{e}"
    );
    // The error names the task file's line and key.
    assert!(e.contains("bad-lock.toml:9: lock: "), "{e}");
    // And a tip on the fixed base, with the dedicated reason.
    let e = error(
        &fmc(&["run", &task("base.toml", "tip = \"base_link\"\n"), "--json"]),
        1,
    );
    assert!(e.contains("tip \"base_link\": no movable joint"), "{e}");
    assert!(e.contains("base.toml:7: tip"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
