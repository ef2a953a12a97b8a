//! Rigid transforms (SE(3)).

use core::ops::Mul;

use nalgebra::{Matrix3, Matrix4, Rotation3, Unit, UnitQuaternion, Vector3, Vector6};

use crate::spatial::{Twist, Wrench};

/// A rigid transform: a rotation followed by a translation.
///
/// `a_from_b: Pose` maps coordinates in frame *b* to coordinates in frame *a*:
/// `x_a = R x_b + p`, where `R` is the orientation of *b* in *a* and `p` the position of
/// *b*'s origin in *a* (metres). This is the homogeneous transform `ᵃT_b` of Craig's
/// notation, which the thesis follows (appendix A).
///
/// The rotation is kept as a matrix: forward kinematics composes many transforms and reads
/// joint axes straight out of the third column, which a matrix makes cheap.
///
/// ```
/// use fmc_math::Pose;
/// use nalgebra::Vector3;
///
/// let a = Pose::from_fixed_angles(1.0, 2.0, 3.0, 0.1, 0.2, 0.3);
/// let identity = a * a.inverse();
/// assert!(identity.approx_eq(&Pose::IDENTITY, 1e-12));
/// let p = Vector3::new(0.5, -0.5, 2.0);
/// assert!((a.inverse().transform_point(&a.transform_point(&p)) - p).norm() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Orientation of the moving frame in the reference frame.
    pub rotation: Rotation3<f64>,
    /// Position of the moving frame's origin in the reference frame, metres.
    pub translation: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        rotation: Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0,
        )),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    /// A pose from its rotation and translation (metres).
    #[inline]
    pub fn new(rotation: Rotation3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pure translation (metres).
    #[inline]
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self::new(Rotation3::identity(), translation)
    }

    /// A pure rotation.
    #[inline]
    pub fn from_rotation(rotation: Rotation3<f64>) -> Self {
        Self::new(rotation, Vector3::zeros())
    }

    /// Rotation about the x axis by `angle` radians.
    #[inline]
    pub fn rot_x(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Self::from_rotation(Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c,
        )))
    }

    /// Rotation about the y axis by `angle` radians.
    #[inline]
    pub fn rot_y(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Self::from_rotation(Rotation3::from_matrix_unchecked(Matrix3::new(
            c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c,
        )))
    }

    /// Rotation about the z axis by `angle` radians.
    #[inline]
    pub fn rot_z(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Self::from_rotation(Rotation3::from_matrix_unchecked(Matrix3::new(
            c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0,
        )))
    }

    /// Rotation by `angle` radians about a unit `axis`.
    #[inline]
    pub fn rot_axis(axis: &Unit<Vector3<f64>>, angle: f64) -> Self {
        Self::from_rotation(Rotation3::from_axis_angle(axis, angle))
    }

    /// The transform of one modified Denavit-Hartenberg link (Craig's convention, used by
    /// the thesis's appendix A): `RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d)`,
    /// angles in radians, lengths in metres.
    pub fn modified_dh(alpha: f64, a: f64, theta: f64, d: f64) -> Self {
        let (sa, ca) = alpha.sin_cos();
        let (st, ct) = theta.sin_cos();
        // Closed form of the product (Craig, eq. 3.6).
        let rotation = Matrix3::new(ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca);
        Self::new(
            Rotation3::from_matrix_unchecked(rotation),
            Vector3::new(a, -sa * d, ca * d),
        )
    }

    /// A pose from a position (metres) and fixed X-Y-Z angles (radians): the
    /// end-effector pose notation `u = [x y z φx φy φz]` of eq. 2-1 and section 4.2.
    ///
    /// Fixed angles rotate about the axes of the *reference* frame, first by `rx` about
    /// x, then `ry` about y, then `rz` about z, so `R = Rz(rz) · Ry(ry) · Rx(rx)`
    /// (Craig's X-Y-Z fixed angles, equal to Z-Y-X Euler angles).
    pub fn from_fixed_angles(x: f64, y: f64, z: f64, rx: f64, ry: f64, rz: f64) -> Self {
        Self::new(
            Rotation3::from_euler_angles(rx, ry, rz),
            Vector3::new(x, y, z),
        )
    }

    /// The pose as `[x, y, z, φx, φy, φz]` (metres, radians) in fixed X-Y-Z angles, the
    /// inverse of [`Pose::from_fixed_angles`].
    ///
    /// `φy` lies in `[-π/2, π/2]`. At the representation's singularity `φy = ±π/2`
    /// (where `φx` and `φz` rotate about the same axis) the angle is reported with
    /// `φx = 0` and the whole rotation about that axis in `φz`.
    pub fn to_fixed_angles(&self) -> [f64; 6] {
        let (rx, ry, rz) = fixed_angles_of(&self.rotation);
        [
            self.translation.x,
            self.translation.y,
            self.translation.z,
            rx,
            ry,
            rz,
        ]
    }

    /// Composition `self · other` (apply `other` first). Also available as `*`.
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// The inverse transform: `b_from_a` for `self = a_from_b`.
    #[inline]
    pub fn inverse(&self) -> Pose {
        let rt = self.rotation.inverse();
        Pose {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// `self⁻¹ · other`, computed without forming the inverse.
    #[inline]
    pub fn inverse_compose(&self, other: &Pose) -> Pose {
        let rt = self.rotation.inverse();
        Pose {
            rotation: rt * other.rotation,
            translation: rt * (other.translation - self.translation),
        }
    }

    /// Maps a point given in the moving frame to the reference frame.
    #[inline]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// Maps a free vector (direction, velocity, force) to the reference frame: rotation
    /// only.
    #[inline]
    pub fn transform_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * v
    }

    /// Maps a point given in the reference frame to the moving frame.
    #[inline]
    pub fn inverse_transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse() * (p - self.translation)
    }

    /// Re-expresses a wrench given in the moving frame *b* (about *b*'s origin) in the
    /// reference frame *a* (about *a*'s origin): the spatial force transform of eq. 3-8,
    /// `f_a = R f_b`, `τ_a = p × (R f_b) + R τ_b`.
    #[inline]
    pub fn transform_wrench(&self, w: &Wrench) -> Wrench {
        let f = self.rotation * w.force;
        Wrench {
            force: f,
            torque: self.translation.cross(&f) + self.rotation * w.torque,
        }
    }

    /// Re-expresses a twist given in the moving frame *b* (velocity of *b*'s origin) in
    /// the reference frame *a* (velocity of the body point at *a*'s origin):
    /// `ω_a = R ω_b`, `v_a = R v_b + p × ω_a`. The dual of [`Pose::transform_wrench`]:
    /// the power `v·f + ω·τ` is the same in both frames.
    #[inline]
    pub fn transform_twist(&self, t: &Twist) -> Twist {
        let w = self.rotation * t.angular;
        Twist {
            linear: self.rotation * t.linear + self.translation.cross(&w),
            angular: w,
        }
    }

    /// Interpolation between `self` (at `t = 0`) and `other` (at `t = 1`): linear in
    /// position, spherical-linear (constant angular velocity) in orientation. `t` outside
    /// `[0, 1]` extrapolates.
    pub fn interpolate(&self, other: &Pose, t: f64) -> Pose {
        let qa = UnitQuaternion::from_rotation_matrix(&self.rotation);
        let qb = UnitQuaternion::from_rotation_matrix(&other.rotation);
        // `slerp` on nearly opposite or equal quaternions is handled by nalgebra; the
        // shortest arc is taken.
        let q = qa.slerp(&qb, t);
        Pose {
            rotation: q.to_rotation_matrix(),
            translation: self.translation.lerp(&other.translation, t),
        }
    }

    /// The 4x4 homogeneous matrix `[R p; 0 1]`.
    pub fn to_homogeneous(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(self.rotation.matrix());
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// A pose from a 4x4 homogeneous matrix, or `None` when its rotation block is not
    /// orthonormal with determinant +1 (to `tol`), its last row is not `[0 0 0 1]`, or an
    /// entry is not finite.
    pub fn from_homogeneous(m: &Matrix4<f64>, tol: f64) -> Option<Pose> {
        if m.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let last = m.fixed_view::<1, 4>(3, 0);
        if (last[0].abs() + last[1].abs() + last[2].abs() + (last[3] - 1.0).abs()) > tol {
            return None;
        }
        let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        if (r.transpose() * r - Matrix3::identity()).norm() > tol || r.determinant() < 0.0 {
            return None;
        }
        Some(Pose::new(
            Rotation3::from_matrix_unchecked(r),
            m.fixed_view::<3, 1>(0, 3).into_owned(),
        ))
    }

    /// The error twist that takes `self` to `target`, both in the reference frame:
    /// `[p_target − p_self; log(R_target R_selfᵀ)]` (metres, radians). The angular part is
    /// the rotation vector of the orientation error, expressed in the reference frame;
    /// for small errors it equals `ω·dt` of the motion from `self` to `target`.
    pub fn error_to(&self, target: &Pose) -> Vector6<f64> {
        let dr = target.rotation * self.rotation.inverse();
        let w = rotation_log(&dr);
        let dp = target.translation - self.translation;
        Vector6::new(dp.x, dp.y, dp.z, w.x, w.y, w.z)
    }

    /// The pose reached by moving `self` along the twist increment `delta`
    /// (`[dp; dθ]`, metres and radians in the reference frame): the position moves by
    /// `dp`, the orientation is rotated by `exp(dθ)` on the left. Inverse of
    /// [`Pose::error_to`]: `a.integrate(&a.error_to(&b)) == b`.
    pub fn integrate(&self, delta: &Vector6<f64>) -> Pose {
        let dp = Vector3::new(delta[0], delta[1], delta[2]);
        let dth = Vector3::new(delta[3], delta[4], delta[5]);
        Pose {
            rotation: Rotation3::new(dth) * self.rotation,
            translation: self.translation + dp,
        }
    }

    /// Whether both poses agree to `tol` in every rotation-matrix entry and every
    /// translation component (metres).
    pub fn approx_eq(&self, other: &Pose, tol: f64) -> bool {
        (self.rotation.matrix() - other.rotation.matrix()).amax() <= tol
            && (self.translation - other.translation).amax() <= tol
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.rotation.matrix().iter().all(|x| x.is_finite())
            && self.translation.iter().all(|x| x.is_finite())
    }
}

impl Mul for Pose {
    type Output = Pose;
    #[inline]
    fn mul(self, rhs: Pose) -> Pose {
        self.compose(&rhs)
    }
}

impl Mul<&Pose> for &Pose {
    type Output = Pose;
    #[inline]
    fn mul(self, rhs: &Pose) -> Pose {
        self.compose(rhs)
    }
}

/// The rotation vector (axis × angle, radians, angle in `[0, π]`) of a rotation matrix,
/// accurate near zero and near π.
pub(crate) fn rotation_log(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let cos = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let v = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    );
    let sin2 = v.norm(); // = 2 sin(angle)
    let angle = (sin2 * 0.5).atan2(cos);
    if angle < 1e-6 {
        // log(R) ≈ vee(R - Rᵀ)/2 · (1 + θ²/6)
        return v * (0.5 * (1.0 + angle * angle / 6.0));
    }
    if core::f64::consts::PI - angle > 1e-3 {
        return v * (angle / sin2);
    }
    // Near π the antisymmetric part vanishes; read the axis from the symmetric part,
    // (R + Rᵀ)/2 − cos θ · I = (1 − cos θ) a aᵀ, at its largest diagonal entry.
    let b = (m + m.transpose()) * 0.5 - Matrix3::identity() * cos;
    let (mut k, mut best) = (0, b[(0, 0)]);
    for i in 1..3 {
        if b[(i, i)] > best {
            k = i;
            best = b[(i, i)];
        }
    }
    let mut axis = b.column(k).into_owned();
    axis /= axis.norm();
    // The sign comes from the small antisymmetric part, 2 sin θ · a.
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * angle
}

/// Fixed X-Y-Z angles `(rx, ry, rz)` of `R = Rz(rz) Ry(ry) Rx(rx)`.
fn fixed_angles_of(r: &Rotation3<f64>) -> (f64, f64, f64) {
    let m = r.matrix();
    let sy = (-m[(2, 0)]).clamp(-1.0, 1.0);
    let cy = (m[(0, 0)] * m[(0, 0)] + m[(1, 0)] * m[(1, 0)]).sqrt();
    if cy > 1e-10 {
        let rx = m[(2, 1)].atan2(m[(2, 2)]);
        let ry = sy.atan2(cy);
        let rz = m[(1, 0)].atan2(m[(0, 0)]);
        (rx, ry, rz)
    } else if sy > 0.0 {
        // ry = +π/2: R = Rz(rz) Ry(π/2) Rx(rx) depends on rz − rx only.
        (
            0.0,
            core::f64::consts::FRAC_PI_2,
            (-m[(0, 1)]).atan2(m[(1, 1)]),
        )
    } else {
        // ry = −π/2: depends on rz + rx only.
        (
            0.0,
            -core::f64::consts::FRAC_PI_2,
            (-m[(0, 1)]).atan2(m[(1, 1)]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};
    use proptest::prelude::*;

    fn pose_strategy() -> impl Strategy<Value = Pose> {
        (
            prop::array::uniform3(-2.0..2.0f64),
            prop::array::uniform3(-PI..PI),
        )
            .prop_map(|(p, a)| Pose::from_fixed_angles(p[0], p[1], p[2], a[0], a[1], a[2]))
    }

    #[test]
    fn modified_dh_equals_product_of_elementary_transforms() {
        let (alpha, a, theta, d) = (0.7, 0.3, -1.2, 0.45);
        let product = Pose::rot_x(alpha)
            * Pose::from_translation(Vector3::new(a, 0.0, 0.0))
            * Pose::rot_z(theta)
            * Pose::from_translation(Vector3::new(0.0, 0.0, d));
        assert!(Pose::modified_dh(alpha, a, theta, d).approx_eq(&product, 1e-15));
    }

    #[test]
    fn fixed_angles_at_the_gimbal_singularity_reproduce_the_rotation() {
        // The thesis's virtual-spring equilibrium pose (section 4.2) has φy = π/2.
        let u = Pose::from_fixed_angles(0.0, -0.944, -0.007, 0.0, FRAC_PI_2, FRAC_PI_2);
        let a = u.to_fixed_angles();
        let back = Pose::from_fixed_angles(a[0], a[1], a[2], a[3], a[4], a[5]);
        assert!(back.approx_eq(&u, 1e-12));
        assert_eq!(a[3], 0.0);
        for neg in [
            Pose::from_fixed_angles(0.0, 0.0, 0.0, 0.3, -FRAC_PI_2, 1.1),
            Pose::from_fixed_angles(0.0, 0.0, 0.0, -0.4, FRAC_PI_2, 0.2),
        ] {
            let a = neg.to_fixed_angles();
            let back = Pose::from_fixed_angles(a[0], a[1], a[2], a[3], a[4], a[5]);
            assert!(back.approx_eq(&neg, 1e-12));
        }
    }

    #[test]
    fn rotation_log_is_accurate_near_pi_and_zero() {
        let axis = Unit::new_normalize(Vector3::new(1.0, -2.0, 0.5));
        for angle in [0.0, 1e-9, 1e-4, 0.5, PI - 1e-4, PI - 1e-9, PI] {
            let r = Rotation3::from_axis_angle(&axis, angle);
            let w = rotation_log(&r);
            assert!(
                (Rotation3::new(w).matrix() - r.matrix()).amax() < 1e-12,
                "angle {angle}"
            );
        }
    }

    #[test]
    fn homogeneous_round_trip_and_rejection() {
        let p = Pose::from_fixed_angles(0.1, 0.2, 0.3, 0.4, 0.5, 0.6);
        let m = p.to_homogeneous();
        assert!(
            Pose::from_homogeneous(&m, 1e-12)
                .unwrap()
                .approx_eq(&p, 1e-15)
        );
        let mut bad = m;
        bad[(0, 0)] = 2.0;
        assert!(Pose::from_homogeneous(&bad, 1e-9).is_none());
        let mut nan = m;
        nan[(1, 3)] = f64::NAN;
        assert!(Pose::from_homogeneous(&nan, 1e-9).is_none());
    }

    proptest! {
        #[test]
        fn fixed_angles_round_trip(p in pose_strategy()) {
            let a = p.to_fixed_angles();
            let back = Pose::from_fixed_angles(a[0], a[1], a[2], a[3], a[4], a[5]);
            prop_assert!(back.approx_eq(&p, 1e-10));
        }

        #[test]
        fn composition_is_associative_and_inverse_cancels(a in pose_strategy(), b in pose_strategy(), c in pose_strategy()) {
            prop_assert!(((a * b) * c).approx_eq(&(a * (b * c)), 1e-12));
            prop_assert!((a.inverse() * a).approx_eq(&Pose::IDENTITY, 1e-12));
            prop_assert!(a.inverse_compose(&b).approx_eq(&(a.inverse() * b), 1e-12));
        }

        #[test]
        fn error_and_integrate_are_inverse(a in pose_strategy(), b in pose_strategy()) {
            let e = a.error_to(&b);
            prop_assert!(a.integrate(&e).approx_eq(&b, 1e-9));
        }

        #[test]
        fn interpolation_hits_its_ends_and_midpoint_is_halfway(a in pose_strategy(), b in pose_strategy()) {
            prop_assert!(a.interpolate(&b, 0.0).approx_eq(&a, 1e-12));
            prop_assert!(a.interpolate(&b, 1.0).approx_eq(&b, 1e-12));
            let m = a.interpolate(&b, 0.5);
            let e1 = a.error_to(&m);
            let e2 = m.error_to(&b);
            // Equal angular steps on both halves (constant angular velocity).
            let w1 = nalgebra::Vector3::new(e1[3], e1[4], e1[5]).norm();
            let w2 = nalgebra::Vector3::new(e2[3], e2[4], e2[5]).norm();
            prop_assert!((w1 - w2).abs() < 1e-9);
        }
    }
}
