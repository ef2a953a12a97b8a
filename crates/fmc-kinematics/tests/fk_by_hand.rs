//! Forward kinematics of the PowerCube at four configurations, checked against values
//! worked out by hand.
//!
//! How: with the appendix A parameters (a₂ = 0.265 m, d₄ = 0.4125 m, offsets
//! (0, −90°, 90°, 0, 0, 0)), write θ = q + offset. The wrist centre (= frame 6 origin,
//! since a₄ = a₅ = d₅ = d₆ = 0) is, in frame 2, `(a₂ − d₄ sin θ₃, d₄ cos θ₃, 0)`; frame 2
//! is frame 1 turned by `RotX(90°)·RotZ(θ₂)`, which maps that planar point (x, y) to
//! `(X, 0, Y)` with `X = x cos θ₂ − y sin θ₂`, `Y = x sin θ₂ + y cos θ₂`; frame 1 is the base
//! turned by θ₁ about z. The orientation is the product of the elementary rotations
//! `RotZ(θ₁)·RotX(90°)RotZ(θ₂)·RotZ(θ₃)·RotX(−90°)RotZ(θ₄)·RotX(90°)RotZ(θ₅)·RotX(90°)RotZ(θ₆)`,
//! evaluated here with single-axis rotation matrices, not with the DH code under test.

mod common;

use fmc_kinematics::{ChainData, forward_kinematics};
use fmc_math::Pose;
use nalgebra::{Matrix3, Vector3};

const A2: f64 = 0.265;
const D4: f64 = 0.4125;

fn deg(x: f64) -> f64 {
    x.to_radians()
}

fn check(q_deg: [f64; 6], expected_position: Vector3<f64>, expected_rotation: Matrix3<f64>) {
    let chain = common::powercube();
    let mut data = ChainData::new(&chain);
    let q: Vec<f64> = q_deg.iter().map(|x| deg(*x)).collect();
    let t = forward_kinematics(&chain, &mut data, &q);
    assert!(
        (t.translation - expected_position).amax() < 1e-12,
        "q = {q_deg:?}: position {} expected {}",
        t.translation,
        expected_position
    );
    assert!(
        (t.rotation.matrix() - expected_rotation).amax() < 1e-12,
        "q = {q_deg:?}: rotation {} expected {}",
        t.rotation.matrix(),
        expected_rotation
    );
}

fn elementary_product(q_deg: [f64; 6]) -> Matrix3<f64> {
    let th = [
        deg(q_deg[0]),
        deg(q_deg[1] - 90.0),
        deg(q_deg[2] + 90.0),
        deg(q_deg[3]),
        deg(q_deg[4]),
        deg(q_deg[5]),
    ];
    let r = Pose::rot_z(th[0])
        * Pose::rot_x(deg(90.0))
        * Pose::rot_z(th[1])
        * Pose::rot_z(th[2])
        * Pose::rot_x(deg(-90.0))
        * Pose::rot_z(th[3])
        * Pose::rot_x(deg(90.0))
        * Pose::rot_z(th[4])
        * Pose::rot_x(deg(90.0))
        * Pose::rot_z(th[5]);
    *r.rotation.matrix()
}

#[test]
fn zero_configuration_is_folded_on_axis_one() {
    // θ = (0, −90°, 90°, 0, 0, 0): sin θ₃ = 1, so the planar point is (a₂ − d₄, 0) =
    // (−0.1475, 0); θ₂ = −90° maps it to X = 0, Y = 0.1475. Orientation: RotX(90°)·RotX(90°)
    // = RotX(180°) = diag(1, −1, −1) (the θ₂ and θ₃ turns cancel).
    check(
        [0.0; 6],
        Vector3::new(0.0, 0.0, D4 - A2),
        Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
    );
}

#[test]
fn elbow_at_right_angle() {
    // q₃ = −90° gives θ₃ = 0: planar point (a₂, d₄); θ₂ = −90° turns it to X = d₄, Y = −a₂.
    // Orientation: RotX(90°)RotZ(−90°)·RotX(−90°)RotX(90°)RotX(90°) = [[0 0 −1] [0 −1 0] [−1 0 0]].
    check(
        [0.0, 0.0, -90.0, 0.0, 0.0, 0.0],
        Vector3::new(D4, 0.0, -A2),
        Matrix3::new(0.0, 0.0, -1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 0.0),
    );
}

#[test]
fn base_turned_a_quarter_with_wrist_bent() {
    // Same arm pose turned by θ₁ = 90°: the wrist centre moves from (d₄, 0, −a₂) to
    // (0, d₄, −a₂). Joint 5 at 90° only changes the orientation.
    let q = [90.0, 0.0, -90.0, 0.0, 90.0, 0.0];
    check(q, Vector3::new(0.0, D4, -A2), elementary_product(q));
}

#[test]
fn general_configuration() {
    // θ₂ = −120°, θ₃ = 135°: planar point x = a₂ − d₄ sin 135°, y = d₄ cos 135°.
    let q = [30.0, -30.0, 45.0, 20.0, -50.0, 70.0];
    let (t1, t2, t3) = (deg(30.0), deg(-120.0), deg(135.0));
    let (x, y) = (A2 - D4 * t3.sin(), D4 * t3.cos());
    let big_x = x * t2.cos() - y * t2.sin();
    let big_y = x * t2.sin() + y * t2.cos();
    check(
        q,
        Vector3::new(big_x * t1.cos(), big_x * t1.sin(), big_y),
        elementary_product(q),
    );
    // The numbers themselves, for the record: X ≈ −0.23926 m, Y ≈ 0.16895 m.
    assert!((big_x + 0.239264).abs() < 1e-5 && (big_y - 0.168949).abs() < 1e-5);
}
