//! The tip and the locked joints of a branching URDF (`LoadOptions`): the merged mass,
//! centre of mass and inertia against a hand computation, the reduced model's dynamics
//! against the full tree's at the locked configuration, and the errors.
//!
//! The robot: two revolute joints `j1` (z) and `j2` (y) from `base` to `link2`, the tip
//! `tcp` fixed on `link2`; a side branch off `link1` through the revolute joint `side`
//! with a fixed link on it; beyond the tip a prismatic jaw `grip` and a second jaw
//! `grip_b` that mimics it (multiplier −1, offset 0.01 m); a revolute camera joint on the
//! base.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::result_large_err,
    reason = "test code"
)]

use std::collections::HashMap;
use std::f64::consts::FRAC_PI_2;

use fmc_math::Pose;
use fmc_model::{
    JointGeometry, JointKind, LoadOptions, LockSource, MergePlace, ModelError, RobotModel, urdf,
};
use nalgebra::{DMatrix, DVector, Matrix3, Unit, Vector3};

const URDF: &str = r#"<robot name="branching">
  <link name="base"><inertial><mass value="5"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link1"><inertial><origin xyz="0 0 0.1"/><mass value="2"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
    <inertia ixx="0.001" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tcp"><inertial><mass value="0.1"/>
    <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="side_link"><inertial><origin xyz="0 0.1 0"/><mass value="1"/>
    <inertia ixx="0.001" iyy="0.002" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="side_tip"><inertial><mass value="0.5"/>
    <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="jaw"><inertial><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="jaw_b"><inertial><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="camera"><inertial><mass value="0.3"/>
    <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>

  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="tcp_joint" type="fixed"><parent link="link2"/><child link="tcp"/>
    <origin xyz="0.4 0 0"/></joint>
  <joint name="side" type="revolute"><parent link="link1"/><child link="side_link"/>
    <origin xyz="0 0.1 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="side_fixed" type="fixed"><parent link="side_link"/><child link="side_tip"/>
    <origin xyz="0 0.2 0"/></joint>
  <joint name="grip" type="prismatic"><parent link="tcp"/><child link="jaw"/>
    <origin xyz="0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="grip_b" type="prismatic"><parent link="tcp"/><child link="jaw_b"/>
    <origin xyz="0.05 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.04" upper="0.04" effort="1" velocity="1"/>
    <mimic joint="grip" multiplier="-1" offset="0.01"/></joint>
  <joint name="cam_pan" type="continuous"><parent link="base"/><child link="camera"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"#;

fn options() -> LoadOptions {
    LoadOptions::default()
        .with_tip("tcp")
        .with_lock("side", FRAC_PI_2)
        .with_lock("grip", 0.02)
}

fn load(text: &str, options: &LoadOptions) -> Result<fmc_model::Loaded, ModelError> {
    urdf::from_str_with(text, Some("b.urdf".as_ref()), options)
}

fn err(text: &str, options: &LoadOptions) -> String {
    load(text, options).unwrap_err().to_string()
}

fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(a, b, c))
}

/// `Σ I_b + m_b (|d|² E − d dᵀ)` about `com`, each body's inertia already in the
/// receiving frame: the parallel-axis theorem, written out here independently of the
/// loader.
fn about(com: &Vector3<f64>, bodies: &[(f64, Vector3<f64>, Matrix3<f64>)]) -> Matrix3<f64> {
    bodies.iter().fold(Matrix3::zeros(), |acc, (m, c, i)| {
        let d = c - com;
        acc + i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m
    })
}

#[test]
fn locked_branches_are_carried_exactly() {
    let loaded = load(URDF, &options()).unwrap();
    let m = &loaded.model;
    assert_eq!(m.dof(), 2);
    assert_eq!(
        m.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["j1", "j2"]
    );

    // Link 1 carries the side branch, `side` at π/2 about x: the side link's centre of
    // mass (0, 0.1, 0) in its frame is at (0, 0.1, 0) + Rx(π/2)(0, 0.1, 0) = (0, 0.1, 0.1)
    // in link 1, its inertia diag(0.001, 0.002, 0.003) becomes diag(0.001, 0.003, 0.002);
    // the side tip, 0.2 m along the side link's y, is at (0, 0.1, 0.2).
    let bodies = [
        (2.0, Vector3::new(0.0, 0.0, 0.1), diag(0.02, 0.02, 0.01)),
        (1.0, Vector3::new(0.0, 0.1, 0.1), diag(0.001, 0.003, 0.002)),
        (0.5, Vector3::new(0.0, 0.1, 0.2), Matrix3::zeros()),
    ];
    let com = Vector3::new(0.0, 0.15 / 3.5, 0.4 / 3.5);
    let l1 = &m.links[0];
    assert_eq!(l1.name, "link1");
    assert!((l1.mass - 3.5).abs() < 1e-15, "{}", l1.mass);
    assert!((l1.com - com).amax() < 1e-15, "{}", l1.com);
    assert!(
        (l1.inertia - about(&com, &bodies)).amax() < 1e-15,
        "{}",
        l1.inertia
    );

    // Link 2 carries the tcp (0.4 m), the jaw at 0.4 + 0.05 + 0.02 and the mimic jaw at
    // 0.4 + 0.05 + (−1 · 0.02 + 0.01), all on its x axis.
    let bodies = [
        (1.5, Vector3::new(0.2, 0.0, 0.0), diag(0.001, 0.02, 0.02)),
        (0.1, Vector3::new(0.4, 0.0, 0.0), Matrix3::zeros()),
        (0.2, Vector3::new(0.47, 0.0, 0.0), diag(1e-4, 1e-4, 1e-4)),
        (0.2, Vector3::new(0.44, 0.0, 0.0), diag(1e-4, 1e-4, 1e-4)),
    ];
    let x = (1.5 * 0.2 + 0.1 * 0.4 + 0.2 * 0.47 + 0.2 * 0.44) / 2.0;
    let com = Vector3::new(x, 0.0, 0.0);
    let l2 = &m.links[1];
    assert!((l2.mass - 2.0).abs() < 1e-15);
    assert!((l2.com - com).amax() < 1e-15, "{}", l2.com);
    let hand = about(&com, &bodies);
    assert!((l2.inertia - hand).amax() < 1e-15, "{}", l2.inertia);
    assert!((hand[(0, 0)] - 0.0012).abs() < 1e-15); // the jaws' own moments only
    // The tool is the tcp, 0.4 m along link 2's x.
    assert!(
        m.tool
            .unwrap()
            .approx_eq(&Pose::from_translation(Vector3::new(0.4, 0.0, 0.0)), 0.0)
    );
    // The base's mass (and the camera's, on the base) is not the chain's.
    assert!((m.total_mass() - 5.5).abs() < 1e-15);
}

#[test]
fn the_report_says_what_was_locked_and_merged() {
    let r = load(URDF, &options()).unwrap().report;
    assert_eq!(r.root.as_deref(), Some("base"));
    assert_eq!(r.tip, "tcp");
    assert!(r.branches());
    let candidates: Vec<(&str, usize)> = r
        .candidate_tips
        .iter()
        .map(|c| (c.link.as_str(), c.movable_joints))
        .collect();
    assert_eq!(
        candidates,
        [("side_tip", 2), ("jaw", 3), ("jaw_b", 3), ("camera", 1)]
    );
    let locked: Vec<(&str, Option<JointKind>, f64, &LockSource)> = r
        .locked
        .iter()
        .map(|l| (l.name.as_str(), l.kind, l.value, &l.source))
        .collect();
    let mimic = LockSource::Mimic {
        leader: "grip".into(),
        multiplier: -1.0,
        offset: 0.01,
    };
    assert_eq!(
        locked,
        [
            (
                "cam_pan",
                Some(JointKind::Revolute),
                0.0,
                &LockSource::Default
            ),
            (
                "side",
                Some(JointKind::Revolute),
                FRAC_PI_2,
                &LockSource::Given
            ),
            ("grip", Some(JointKind::Prismatic), 0.02, &LockSource::Given),
            ("grip_b", Some(JointKind::Prismatic), -0.02 + 0.01, &mimic),
        ]
    );
    let merged: Vec<(&str, Option<&str>, MergePlace)> = r
        .merged
        .iter()
        .map(|m| (m.link.as_str(), m.into.as_deref(), m.place))
        .collect();
    assert_eq!(
        merged,
        [
            ("camera", None, MergePlace::SideBranch),
            ("side_link", Some("link1"), MergePlace::SideBranch),
            ("side_tip", Some("link1"), MergePlace::SideBranch),
            ("tcp", Some("link2"), MergePlace::Chain),
            ("jaw", Some("link2"), MergePlace::BeyondTip),
            ("jaw_b", Some("link2"), MergePlace::BeyondTip),
        ]
    );
}

#[test]
fn unnamed_joints_are_held_at_zero_and_mimics_follow() {
    let loaded = load(URDF, &LoadOptions::default().with_tip("tcp")).unwrap();
    let values: HashMap<&str, f64> = loaded
        .report
        .locked
        .iter()
        .map(|l| (l.name.as_str(), l.value))
        .collect();
    assert_eq!(values["side"], 0.0);
    assert_eq!(values["grip"], 0.0);
    assert_eq!(values["grip_b"], 0.01);
    // `side` at 0: the side link's centre of mass at (0, 0.2, 0), the tip at (0, 0.3, 0).
    let l1 = &loaded.model.links[0];
    let com = (Vector3::new(0.0, 0.0, 0.1) * 2.0
        + Vector3::new(0.0, 0.2, 0.0)
        + Vector3::new(0.0, 0.3, 0.0) * 0.5)
        / 3.5;
    assert!((l1.com - com).amax() < 1e-15, "{}", l1.com);
}

// ---------------------------------------------------------------------------------------
// The reduced model against the full tree at the locked configuration.
//
// Two mechanical systems whose mass matrices M(q) and potential energies agree at every
// q have the same equations of motion (the Coriolis terms are M's Christoffel symbols,
// gravity is the potential's gradient), so the RNEA torques of the reduced model are the
// full tree's with the locked joints held. This computes M(q) and the gravity torques g(q)
// body by body, as Σ m Jvᵀ Jv + Jωᵀ I Jω and −Σ m Jvᵀ g, once over the URDF's links (by
// composing its joints with urdf-rs's values, locked joints at their values) and once over
// the reduced model's links, and compares them at random configurations.

/// A body in the base frame with the chain joints that move it: mass, centre of mass,
/// inertia about it, and per joint (by chain index) its kind, axis and a point on it.
struct WorldBody {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    movers: Vec<(usize, JointKind, Vector3<f64>, Vector3<f64>)>,
}

fn motion(kind: JointKind, axis: &Vector3<f64>, q: f64) -> Pose {
    let axis = Unit::new_normalize(*axis);
    match kind {
        JointKind::Revolute => Pose::rot_axis(&axis, q),
        JointKind::Prismatic => Pose::from_translation(axis.into_inner() * q),
    }
}

fn pose(o: &urdf_rs::Pose) -> Pose {
    Pose::from_fixed_angles(o.xyz[0], o.xyz[1], o.xyz[2], o.rpy[0], o.rpy[1], o.rpy[2])
}

/// The URDF's links in the base frame; chain joints (by name → index) at `q`, every other
/// joint at `held` (0 when absent).
fn tree_bodies(text: &str, chain: &[&str], q: &[f64], held: &HashMap<&str, f64>) -> Vec<WorldBody> {
    let robot = urdf_rs::read_from_string(text).unwrap();
    let mut out = Vec::new();
    // (link, pose, movers)
    let mut stack = vec![("base".to_string(), Pose::IDENTITY, Vec::new())];
    while let Some((link, x, movers)) = stack.pop() {
        let l = robot.links.iter().find(|l| l.name == link).unwrap();
        let frame = x * pose(&l.inertial.origin);
        let i = &l.inertial.inertia;
        let inertia = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let r = frame.rotation.matrix();
        out.push(WorldBody {
            mass: l.inertial.mass.value,
            com: frame.translation,
            inertia: r * inertia * r.transpose(),
            movers: movers.clone(),
        });
        for j in robot.joints.iter().filter(|j| j.parent.link == link) {
            let kind = match j.joint_type {
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                _ => JointKind::Revolute,
            };
            let axis = Vector3::from(j.axis.xyz.0);
            let at = x * pose(&j.origin);
            let mut movers = movers.clone();
            let value = match chain.iter().position(|c| *c == j.name) {
                Some(k) => {
                    movers.push((k, kind, at.rotation * axis, at.translation));
                    q[k]
                }
                None => held.get(j.name.as_str()).copied().unwrap_or(0.0),
            };
            let child = if j.joint_type == urdf_rs::JointType::Fixed {
                at
            } else {
                at * motion(kind, &axis, value)
            };
            stack.push((j.child.link.clone(), child, movers));
        }
    }
    out
}

/// The reduced model's links in the base frame at `q`.
fn chain_bodies(m: &RobotModel, q: &[f64]) -> Vec<WorldBody> {
    let mut x = Pose::IDENTITY;
    let mut movers = Vec::new();
    let mut out = Vec::new();
    for (k, (j, l)) in m.joints.iter().zip(&m.links).enumerate() {
        let JointGeometry::Fixed { origin, axis } = j.geometry else {
            panic!("URDF joints are fixed-transform joints");
        };
        let at = x * origin;
        movers.push((k, j.kind, at.rotation * axis.into_inner(), at.translation));
        x = at * motion(j.kind, &axis, q[k]);
        let r = x.rotation.matrix();
        out.push(WorldBody {
            mass: l.mass,
            com: x.transform_point(&l.com),
            inertia: r * l.inertia * r.transpose(),
            movers: movers.clone(),
        });
    }
    out
}

/// M(q) and the gravity torques g(q) of a set of bodies moved by `n` joints.
fn mass_and_gravity(bodies: &[WorldBody], n: usize) -> (DMatrix<f64>, DVector<f64>) {
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let mut m = DMatrix::zeros(n, n);
    let mut g = DVector::zeros(n);
    for b in bodies {
        let mut jv = DMatrix::zeros(3, n);
        let mut jw = DMatrix::zeros(3, n);
        for (k, kind, axis, point) in &b.movers {
            let (v, w) = match kind {
                JointKind::Revolute => (axis.cross(&(b.com - point)), *axis),
                JointKind::Prismatic => (*axis, Vector3::zeros()),
            };
            jv.fixed_view_mut::<3, 1>(0, *k).copy_from(&v);
            jw.fixed_view_mut::<3, 1>(0, *k).copy_from(&w);
        }
        let inertia = DMatrix::from_column_slice(3, 3, b.inertia.as_slice());
        m += jv.transpose() * &jv * b.mass + jw.transpose() * inertia * &jw;
        g -= jv.transpose() * DVector::from_column_slice(gravity.as_slice()) * b.mass;
    }
    (m, g)
}

#[test]
fn the_reduced_model_moves_as_the_full_tree_at_the_locked_configuration() {
    let loaded = load(URDF, &options()).unwrap();
    let held: HashMap<&str, f64> = [("side", FRAC_PI_2), ("grip", 0.02), ("grip_b", -0.01)]
        .into_iter()
        .collect();
    let mut rng = fmc_signal::SplitMix64::new(0x1234_5678);
    for _ in 0..50 {
        let q = [rng.uniform_in(-3.0, 3.0), rng.uniform_in(-3.0, 3.0)];
        let full = tree_bodies(URDF, &["j1", "j2"], &q, &held);
        let reduced = chain_bodies(&loaded.model, &q);
        let (m_full, g_full) = mass_and_gravity(&full, 2);
        let (m_red, g_red) = mass_and_gravity(&reduced, 2);
        assert!((&m_full - &m_red).amax() < 1e-14, "{m_full} {m_red}");
        assert!((&g_full - &g_red).amax() < 1e-13, "{g_full} {g_red}");
        // And the same gravity with nothing locked at its value would differ: the check
        // sees the locks.
        let zero = tree_bodies(URDF, &["j1", "j2"], &q, &HashMap::new());
        let (m_zero, _) = mass_and_gravity(&zero, 2);
        assert!((&m_zero - &m_red).amax() > 1e-6);
    }
}

// ---------------------------------------------------------------------------------------
// What is refused.

#[test]
fn locks_that_do_not_fit_are_refused_with_the_reason() {
    let tip = || LoadOptions::default().with_tip("tcp");
    let cases = [
        (
            tip().with_lock("nope", 0.0),
            "b.urdf: lock \"nope\": no joint of that name in the URDF",
        ),
        (
            tip().with_lock("j2", 0.1),
            "b.urdf: lock \"j2\": the joint is on the chain from the root to the tip \"tcp\"",
        ),
        (
            tip().with_lock("grip_b", 0.0),
            "b.urdf: lock \"grip_b\": a mimic joint follows its leader \"grip\"; lock the \
             leader instead",
        ),
        (
            tip().with_lock("tcp_joint", 0.0),
            "b.urdf: lock \"tcp_joint\": a fixed joint has nothing to lock",
        ),
        (
            tip().with_lock("grip", 0.05),
            "b.urdf: lock \"grip\": 0.05 m is outside the joint's limits [0, 0.04] m",
        ),
        (
            tip().with_lock("side", -2.5),
            "b.urdf: lock \"side\": -2.5 rad is outside the joint's limits [-2, 2] rad",
        ),
        (
            tip().with_lock("side", f64::NAN),
            "b.urdf: lock \"side\": NaN is not a finite number",
        ),
        (
            LoadOptions::default().with_tip("nowhere"),
            "b.urdf: tip \"nowhere\": no link of that name in the URDF; candidate tips: \
             \"side_tip\" (2 movable joints), \"jaw\" (3 movable joints), \"jaw_b\" (3 \
             movable joints), \"camera\" (1 movable joint)",
        ),
    ];
    for (options, expected) in cases {
        let e = err(URDF, &options);
        assert!(e.starts_with(expected), "\n got: {e}\nwant: {expected}");
    }
    // A continuous joint takes any value.
    assert!(load(URDF, &tip().with_lock("cam_pan", 10.0)).is_ok());
}

#[test]
fn a_branching_tree_without_a_tip_names_the_candidates() {
    match load(URDF, &LoadOptions::default()).unwrap_err() {
        ModelError::AmbiguousTip { candidates, file } => {
            assert_eq!(file.as_deref(), Some("b.urdf".as_ref()));
            assert_eq!(candidates.len(), 4);
        }
        e => panic!("{e}"),
    }
}

#[test]
fn mimic_joints_on_the_chain_or_following_it_are_refused() {
    // On the chain: j2 mimics j1.
    let text = URDF.replace(
        r#"<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>"#,
        r#"<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><mimic joint="j1"/>"#,
    );
    let e = err(&text, &options());
    assert!(
        e.starts_with(
            "b.urdf: joint \"j2\": unsupported: mimic joint on the chain from the root to \
             the tip (it follows joint \"j1\""
        ),
        "{e}"
    );
    // Off the chain, following a joint on it: it would move with the chain.
    let text = URDF.replace(r#"<mimic joint="grip""#, r#"<mimic joint="j2""#);
    let e = err(&text, &options());
    assert!(
        e.starts_with(
            "b.urdf: joint \"grip_b\": unsupported: mimic joint off the chain following \
             \"j2\", a joint on the chain"
        ),
        "{e}"
    );
    // Following a joint that does not exist.
    let text = URDF.replace(r#"<mimic joint="grip""#, r#"<mimic joint="gone""#);
    let e = err(&text, &options());
    assert!(e.contains("\"gone\", does not exist"), "{e}");
    // A tip beyond the mimic joint puts it on the chain.
    let e = err(URDF, &LoadOptions::default().with_tip("jaw_b"));
    assert!(e.contains("mimic joint on the chain"), "{e}");
}

#[test]
fn a_floating_joint_off_the_chain_is_held_at_identity_and_takes_no_value() {
    let text = URDF.replace(
        r#"<joint name="cam_pan" type="continuous">"#,
        r#"<joint name="cam_pan" type="floating">"#,
    );
    let r = load(&text, &LoadOptions::default().with_tip("tcp"))
        .unwrap()
        .report;
    let cam = r.locked.iter().find(|l| l.name == "cam_pan").unwrap();
    assert_eq!(cam.kind, None);
    let e = err(
        &text,
        &LoadOptions::default()
            .with_tip("tcp")
            .with_lock("cam_pan", 0.1),
    );
    assert!(
        e.starts_with("b.urdf: lock \"cam_pan\": a floating, planar or spherical joint"),
        "{e}"
    );
}

#[test]
fn a_toml_robot_takes_only_its_end_as_tip_and_no_locks() {
    let text = "name = \"two\"\n[[joint]]\nname = \"a\"\n[[joint]]\nname = \"b\"\na = 0.3\n\
                [[link]]\nname = \"l1\"\nmass = 0.0\n[[link]]\nname = \"l2\"\nmass = 0.0\n";
    let dir = std::env::temp_dir().join(format!("fmc-model-tip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two.toml");
    std::fs::write(&path, text).unwrap();
    let l = fmc_model::load_with_report(&path, &LoadOptions::default().with_tip("l2")).unwrap();
    assert_eq!(l.report.tip, "l2");
    assert!(!l.report.branches() && l.report.root.is_none());
    assert_eq!(l.model, fmc_model::load(&path).unwrap());
    let e = fmc_model::load_with(&path, &LoadOptions::default().with_tip("l1"))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with(
            "two.toml: tip \"l1\": a TOML robot is one serial chain whose end-effector is its \
             last link: the tip can only be \"l2\""
        ),
        "{e}"
    );
    let e = fmc_model::load_with(&path, &LoadOptions::default().with_lock("a", 0.1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("lock \"a\": the joint is on the chain"), "{e}");
    let e = fmc_model::load_with(&path, &LoadOptions::default().with_lock("zz", 0.1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("lock \"zz\": no joint of that name"), "{e}");
    // With a [tool], the tip is `tool`.
    std::fs::write(&path, format!("{text}[tool]\nxyz = [0.1, 0, 0]\n")).unwrap();
    assert!(fmc_model::load_with(&path, &LoadOptions::default().with_tip("tool")).is_ok());
    let e = fmc_model::load_with(&path, &LoadOptions::default().with_tip("l2"))
        .unwrap_err()
        .to_string();
    assert!(e.ends_with("the tip can only be `tool`"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
