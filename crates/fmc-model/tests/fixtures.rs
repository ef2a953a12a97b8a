//! The robot fixtures in `fixtures/robots/` load and hold the values they document.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code"
)]

use std::f64::consts::FRAC_PI_2;
use std::path::PathBuf;

use fmc_math::{Pose, units};
use fmc_model::{JointGeometry, JointKind, RobotModel, load, load_toml, load_urdf};
use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/robots")
        .join(name)
}

fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(a, b, c))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

// ----------------------------------------------------------------------------------------
// PowerCube

/// The PowerCube's values as `data/powercube-6dof.toml` (the SI transcription of the
/// thesis's appendices A, C and E) lists them: alpha (deg), a (m), d (m), offset (deg),
/// limits (deg), module.
type JointRow = (f64, f64, f64, f64, [f64; 2], &'static str);
const POWERCUBE_JOINTS: [JointRow; 6] = [
    (0.0, 0.0, 0.0, 0.0, [-180.0, 180.0], "PR 110"),
    (90.0, 0.0, 0.0, -90.0, [-120.0, 120.0], "PR 110"),
    (0.0, 0.265, 0.0, 90.0, [-140.0, 140.0], "PR 090"),
    (-90.0, 0.0, 0.4125, 0.0, [-180.0, 180.0], "PR 090"),
    (90.0, 0.0, 0.0, 0.0, [-120.0, 120.0], "PW 090 (axis 1)"),
    (90.0, 0.0, 0.0, 0.0, [-180.0, 180.0], "PW 090 (axis 2)"),
];

/// mass (kg), com (m), principal inertia (kg m^2; the tensors are diagonal).
const POWERCUBE_LINKS: [(f64, [f64; 3], [f64; 3]); 6] = [
    (4.5, [0.0, 0.0, 0.06], [0.0308097, 0.0164736, 0.0164736]),
    (4.0, [0.1325, 0.0, 0.0], [0.0174408, 0.0264540, 0.0264540]),
    (3.0, [0.0, 0.15, 0.0], [0.0157712, 0.0102628, 0.0102628]),
    (2.0, [0.0, 0.0, -0.06], [0.0165356, 0.0114032, 0.0136139]),
    (1.8, [0.0, 0.0, 0.0], [0.0084538, 0.0094853, 0.0076280]),
    (1.2, [0.0, 0.0, 0.08], [0.0040, 0.0040, 0.0015]),
];

fn powercube() -> RobotModel {
    load_toml(&fixture("powercube.toml")).unwrap()
}

#[test]
fn powercube_loads_with_six_joints_and_16_5_kg() {
    let m = powercube();
    assert_eq!(m.name, "powercube-6dof");
    assert_eq!(m.dof(), 6);
    assert_eq!(m.links.len(), 6);
    assert!(close(m.total_mass(), 16.5, 1e-12), "{}", m.total_mass());
    assert_eq!(m.gravity, Vector3::new(0.0, 0.0, -9.81));
    // The source has no tool offset, so the fixture has no tool.
    assert!(m.tool.is_none());
    // `load` dispatches on the extension to the same loader.
    assert_eq!(load(&fixture("powercube.toml")).unwrap(), m);
}

#[test]
fn powercube_joints_match_the_source() {
    let m = powercube();
    let names = [
        "shoulder_roll",
        "shoulder_pitch",
        "elbow_pitch",
        "forearm_roll",
        "wrist_pitch",
        "wrist_roll",
    ];
    for ((j, &(alpha_deg, a0, d0, offset_deg, limits_deg, module)), name) in
        m.joints.iter().zip(&POWERCUBE_JOINTS).zip(names)
    {
        assert_eq!(j.name, name);
        assert_eq!(j.kind, JointKind::Revolute);
        assert_eq!(j.module.as_deref(), Some(module));
        let JointGeometry::ModifiedDh { alpha, a, d, theta } = j.geometry else {
            panic!("{name}: modified DH expected");
        };
        assert!(close(alpha, units::deg_to_rad(alpha_deg), 1e-15), "{name}");
        assert_eq!((a, d, theta), (a0, d0, 0.0), "{name}");
        assert!(
            close(j.offset, units::deg_to_rad(offset_deg), 1e-15),
            "{name}"
        );
        let l = j.limits.unwrap();
        assert!(
            close(l.min, units::deg_to_rad(limits_deg[0]), 1e-15),
            "{name}"
        );
        assert!(
            close(l.max, units::deg_to_rad(limits_deg[1]), 1e-15),
            "{name}"
        );
        assert_eq!((l.max_velocity, l.max_effort), (None, None));
    }
    // Spot checks in plain numbers: joint 2's -90 degree offset, joint 4's d = 412.5 mm.
    assert!(close(m.joints[1].offset, -FRAC_PI_2, 1e-15));
    assert!(matches!(m.joints[3].geometry, JointGeometry::ModifiedDh { d, .. } if d == 0.4125));
}

#[test]
fn powercube_links_match_the_source() {
    let m = powercube();
    for (i, (l, &(mass, com, inertia))) in m.links.iter().zip(&POWERCUBE_LINKS).enumerate() {
        assert_eq!(l.mass, mass, "link {i}");
        assert_eq!(l.com, Vector3::from(com), "link {i}");
        assert_eq!(
            l.inertia,
            diag(inertia[0], inertia[1], inertia[2]),
            "link {i}"
        );
    }
}

#[test]
fn powercube_sensor_matches_the_source() {
    let s = powercube().ft_sensor.unwrap();
    assert_eq!(s.model, "ATI Gamma FT 30/100");
    let r = Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    assert_eq!(*s.tool_from_sensor.rotation.matrix(), r);
    assert_eq!(s.tool_from_sensor.translation, Vector3::zeros());
    // The product appendix E prints equals Rx(pi) * Rz(pi/2).
    let expected = Pose::rot_x(std::f64::consts::PI) * Pose::rot_z(FRAC_PI_2);
    assert!(s.tool_from_sensor.approx_eq(&expected, 1e-15));
    assert_eq!(
        s.stiffness,
        Some(Vector6::new(
            8.7563e6, 8.7563e6, 1.75127e7, 1.01686e4, 1.01686e4, 1.58178e4
        ))
    );
    // The stiffness in the file is eq. 3-6's lb/in and in-lb/rad values converted to SI
    // and rounded to 5 or 6 significant digits.
    let k = s.stiffness.unwrap();
    let from_thesis = [
        units::lbf_per_in_to_n_per_m(50e3),
        units::lbf_per_in_to_n_per_m(50e3),
        units::lbf_per_in_to_n_per_m(100e3),
        units::inlb_per_rad_to_nm_per_rad(90e3),
        units::inlb_per_rad_to_nm_per_rad(90e3),
        units::inlb_per_rad_to_nm_per_rad(140e3),
    ];
    for (k, t) in k.iter().zip(from_thesis) {
        assert!(close(*k, t, 1e-5 * t), "{k} vs {t}");
    }
    // Capacity is given in lb and in-lb and converted at load.
    let c = s.capacity.unwrap();
    assert!(close(c.axial_force, 300.0 * 4.448_221_615_260_5, 1e-9));
    assert!(close(c.transverse_force, units::lbf_to_n(150.0), 1e-12));
    assert!(close(c.torque, units::inlb_to_nm(600.0), 1e-12));
    assert_eq!(s.max_rate_hz, Some(600.0));
    assert_eq!(s.serial_baud, Some(38400));
    assert_eq!(s.signal_to_noise, Some(75.0));
}

// ----------------------------------------------------------------------------------------
// The synthetic 7-DOF URDF arm

fn redundant7() -> RobotModel {
    load_urdf(&fixture("redundant7.urdf"), None).unwrap()
}

#[test]
fn redundant7_has_seven_revolute_joints() {
    let m = redundant7();
    assert_eq!(m.name, "redundant7");
    assert_eq!(m.dof(), 7);
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "joint_a1", "joint_a2", "joint_a3", "joint_a4", "joint_a5", "joint_a6", "joint_a7"
        ]
    );
    let links: Vec<&str> = m.links.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        links,
        [
            "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "link_7"
        ]
    );
    let axes = [
        Vector3::z(),
        Vector3::y(),
        Vector3::z(),
        -Vector3::y(),
        Vector3::z(),
        Vector3::y(),
        Vector3::z(),
    ];
    for (j, axis) in m.joints.iter().zip(axes) {
        assert_eq!(j.kind, JointKind::Revolute);
        let JointGeometry::Fixed { axis: a, .. } = j.geometry else {
            panic!("{}: fixed geometry expected", j.name);
        };
        assert_eq!(a.into_inner(), axis, "{}", j.name);
    }
    let l = m.joints[0].limits.unwrap();
    assert_eq!(
        (l.min, l.max, l.max_velocity, l.max_effort),
        (-2.9671, 2.9671, Some(1.71), Some(176.0))
    );
    assert_eq!(m.gravity, Vector3::new(0.0, 0.0, -9.81));
    assert_eq!(load(&fixture("redundant7.urdf")).unwrap(), m);
}

#[test]
fn redundant7_mass_is_all_non_base_links() {
    // Read the masses independently of the loader, with urdf-rs directly.
    let robot = urdf_rs::read_file(fixture("redundant7.urdf")).unwrap();
    let expected: f64 = robot
        .links
        .iter()
        .filter(|l| l.name != "base_link")
        .map(|l| l.inertial.mass.value)
        .sum();
    assert!(close(expected, 18.35, 1e-12), "{expected}");
    assert!(close(redundant7().total_mass(), expected, 1e-12));
}

/// `|d|² E − d dᵀ`, the parallel-axis term per unit mass.
fn shift(d: Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * d.norm_squared() - d * d.transpose()
}

#[test]
fn redundant7_middle_fixed_joint_is_merged_by_hand() {
    // link_4 (2.7 kg, COM (0, 0.067, 0.034), I = diag(0.03, 0.01, 0.029)) receives the
    // elbow flange (0.6 kg, COM (0.01, 0, 0.02), I = diag(0.002, 0.003, 0.0015) in its own
    // frame), which elbow_flange_joint places at (0, 0, 0.1) turned 90 degrees about z.
    // By hand: Rz(90°) maps (x, y, z) to (-y, x, z), so the flange's COM in link_4 is
    // (0, 0.01, 0.02 + 0.1) and its inertia has ixx and iyy swapped: diag(0.003, 0.002,
    // 0.0015). The combined COM is the mass-weighted mean, and each inertia moves to it
    // by the parallel-axis theorem.
    let m = redundant7();
    let l4 = &m.links[3];
    let (m4, c4, i4) = (
        2.7,
        Vector3::new(0.0, 0.067, 0.034),
        diag(0.03, 0.01, 0.029),
    );
    let (mf, cf, i_f) = (
        0.6,
        Vector3::new(0.0, 0.01, 0.12),
        diag(0.003, 0.002, 0.0015),
    );
    let mass = m4 + mf;
    let com = Vector3::new(
        0.0,
        (2.7 * 0.067 + 0.6 * 0.01) / 3.3,
        (2.7 * 0.034 + 0.6 * 0.12) / 3.3,
    );
    let inertia = i4 + shift(c4 - com) * m4 + i_f + shift(cf - com) * mf;
    assert!(close(l4.mass, mass, 1e-12));
    assert!((l4.com - com).amax() < 1e-12, "{}", l4.com);
    assert!((l4.inertia - inertia).amax() < 1e-12, "{}", l4.inertia);
    // The off-diagonal term the shift creates, written out: -(m4 dy4 dz4 + mf dyf dzf).
    let (d4, df) = (c4 - com, cf - com);
    assert!(close(
        l4.inertia[(1, 2)],
        -(m4 * d4.y * d4.z + mf * df.y * df.z),
        1e-15
    ));

    // The fixed joint's origin is composed into the next joint's origin:
    // (Rz(90°), (0, 0, 0.1)) · (E, (0, 0, 0.0845)) = (Rz(90°), (0, 0, 0.1845)).
    let JointGeometry::Fixed { origin, .. } = m.joints[4].geometry else {
        panic!("fixed geometry expected");
    };
    assert!(origin.approx_eq(
        &Pose::from_fixed_angles(0.0, 0.0, 0.1845, 0.0, 0.0, FRAC_PI_2),
        1e-15
    ));
}

#[test]
fn redundant7_rotated_inertial_frame() {
    // link_6's inertial frame is turned 90 degrees about x: in the link frame iyy and izz
    // swap, and its origin gives the COM unchanged.
    let l6 = &redundant7().links[5];
    assert_eq!(l6.mass, 1.8);
    assert!((l6.com - Vector3::new(0.0, 0.0006, 0.0004)).amax() < 1e-15);
    assert!((l6.inertia - diag(0.005, 0.0047, 0.0036)).amax() < 1e-15);
}

#[test]
fn redundant7_trailing_fixed_joints_make_the_tool() {
    let m = redundant7();
    // tool = flange_joint · tool0_joint = (E, (0, 0, 0.045)) · (Rz(45°), (0, 0, 0.06)).
    let expected = Pose::from_translation(Vector3::new(0.0, 0.0, 0.045))
        * Pose::from_fixed_angles(0.0, 0.0, 0.06, 0.0, 0.0, std::f64::consts::FRAC_PI_4);
    let tool = m.tool.unwrap();
    assert!(tool.approx_eq(&expected, 1e-15));
    assert!((tool.translation - Vector3::new(0.0, 0.0, 0.105)).amax() < 1e-15);
    assert!(
        (tool.rotation.matrix()
            - Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_4).matrix())
        .amax()
            < 1e-15
    );
    // The flange plate (0.25 kg at (0, 0, 0.045 + 0.01)) merges into link_7 (0.3 kg at
    // (0, 0, 0.02)).
    let l7 = &m.links[6];
    assert!(close(l7.mass, 0.55, 1e-15));
    assert!(close(l7.com.z, (0.3 * 0.02 + 0.25 * 0.055) / 0.55, 1e-15));
    assert_eq!((l7.com.x, l7.com.y), (0.0, 0.0));
}

#[test]
fn redundant7_shorter_tips() {
    // Up to the flange: the tool is only flange_joint, the same mass.
    let m = load_urdf(&fixture("redundant7.urdf"), Some("flange")).unwrap();
    assert_eq!(m.dof(), 7);
    assert!(m.tool.unwrap().approx_eq(
        &Pose::from_translation(Vector3::new(0.0, 0.0, 0.045)),
        1e-15
    ));
    assert!(close(m.total_mass(), 18.35, 1e-12));
    // Up to link_4: four joints; the rest of the arm (behind joint_a5 .. joint_a7, locked
    // at 0) rides on link 4, as the full arm at q5 = q6 = q7 = 0.
    let m4 = load_urdf(&fixture("redundant7.urdf"), Some("link_4")).unwrap();
    assert_eq!(m4.dof(), 4);
    assert!(m4.tool.is_none());
    let full = redundant7();
    assert_eq!(m4.links[..3], full.links[..3]);
    assert!(close(m4.total_mass(), full.total_mass(), 1e-12));
    // The centre of mass of links 4..7 of the full arm at zero, in frame 4, by composing
    // the joints' fixed origins (every joint at 0 adds no motion).
    let mut frame4_from = Pose::IDENTITY;
    let (mut mass, mut moment) = (0.0, Vector3::zeros());
    for (i, (j, l)) in full.joints.iter().zip(&full.links).enumerate().skip(3) {
        if i > 3 {
            let JointGeometry::Fixed { origin, .. } = j.geometry else {
                panic!("URDF joints are fixed-transform joints");
            };
            frame4_from = frame4_from * origin;
        }
        mass += l.mass;
        moment += frame4_from.transform_point(&l.com) * l.mass;
    }
    let l4 = &m4.links[3];
    assert!(close(l4.mass, mass, 1e-12));
    assert!((l4.com - moment / mass).norm() < 1e-15, "{}", l4.com);
}
