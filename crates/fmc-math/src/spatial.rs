//! Spatial velocities and forces, and the 6x6 transforms between frames.

use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};

use crate::linalg::skew;
use crate::pose::Pose;

/// A spatial velocity `[v; ω]`: the linear velocity `v` (m/s) of a reference point and the
/// angular velocity `ω` (rad/s) of the body, linear part first as in the Jacobian rows of
/// eq. 2-9.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity of the reference point, m/s.
    pub linear: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular: Vector3<f64>,
}

/// A spatial force `[f; τ]`: force (N) and moment (N·m) about a reference point, the
/// wrench `W = [Fx Fy Fz τx τy τz]ᵀ` of eq. 2-8 and section 3.1.2.1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Moment about the reference point, N·m.
    pub torque: Vector3<f64>,
}

macro_rules! spatial_vector {
    ($t:ident, $a:ident, $b:ident) => {
        impl $t {
            /// The zero value.
            pub const ZERO: $t = $t {
                $a: Vector3::new(0.0, 0.0, 0.0),
                $b: Vector3::new(0.0, 0.0, 0.0),
            };

            /// A value from its two parts.
            #[inline]
            pub fn new($a: Vector3<f64>, $b: Vector3<f64>) -> Self {
                Self { $a, $b }
            }

            /// A value from a 6-vector laid out as in this type's doc (linear part first).
            #[inline]
            pub fn from_vector(v: &Vector6<f64>) -> Self {
                Self {
                    $a: Vector3::new(v[0], v[1], v[2]),
                    $b: Vector3::new(v[3], v[4], v[5]),
                }
            }

            /// The 6-vector, linear part first.
            #[inline]
            pub fn to_vector(&self) -> Vector6<f64> {
                Vector6::new(
                    self.$a.x, self.$a.y, self.$a.z, self.$b.x, self.$b.y, self.$b.z,
                )
            }

            /// Whether every component is finite.
            #[inline]
            pub fn is_finite(&self) -> bool {
                self.$a.iter().chain(self.$b.iter()).all(|x| x.is_finite())
            }

            /// Both parts rotated by `r` (a change of the frame the components are written
            /// in, keeping the same reference point).
            #[inline]
            pub fn rotated(&self, r: &Rotation3<f64>) -> Self {
                Self {
                    $a: r * self.$a,
                    $b: r * self.$b,
                }
            }
        }

        impl Add for $t {
            type Output = $t;
            #[inline]
            fn add(self, o: $t) -> $t {
                $t::new(self.$a + o.$a, self.$b + o.$b)
            }
        }
        impl Sub for $t {
            type Output = $t;
            #[inline]
            fn sub(self, o: $t) -> $t {
                $t::new(self.$a - o.$a, self.$b - o.$b)
            }
        }
        impl AddAssign for $t {
            #[inline]
            fn add_assign(&mut self, o: $t) {
                self.$a += o.$a;
                self.$b += o.$b;
            }
        }
        impl SubAssign for $t {
            #[inline]
            fn sub_assign(&mut self, o: $t) {
                self.$a -= o.$a;
                self.$b -= o.$b;
            }
        }
        impl Neg for $t {
            type Output = $t;
            #[inline]
            fn neg(self) -> $t {
                $t::new(-self.$a, -self.$b)
            }
        }
        impl Mul<f64> for $t {
            type Output = $t;
            #[inline]
            fn mul(self, k: f64) -> $t {
                $t::new(self.$a * k, self.$b * k)
            }
        }
        impl From<Vector6<f64>> for $t {
            #[inline]
            fn from(v: Vector6<f64>) -> $t {
                $t::from_vector(&v)
            }
        }
        impl From<$t> for Vector6<f64> {
            #[inline]
            fn from(v: $t) -> Vector6<f64> {
                v.to_vector()
            }
        }
    };
}

spatial_vector!(Twist, linear, angular);
spatial_vector!(Wrench, force, torque);

impl Twist {
    /// The power `v·f + ω·τ` (W) this twist develops against `w`. Both must be written in
    /// the same frame about the same reference point; the value is then frame-invariant.
    #[inline]
    pub fn power(&self, w: &Wrench) -> f64 {
        self.linear.dot(&w.force) + self.angular.dot(&w.torque)
    }

    /// The same rigid-body motion described at a reference point displaced by `r`
    /// (metres, same frame): `v' = v + ω × r`.
    #[inline]
    pub fn shifted(&self, r: &Vector3<f64>) -> Twist {
        Twist::new(self.linear + self.angular.cross(r), self.angular)
    }
}

impl Wrench {
    /// The same force system described about a reference point displaced by `r` (metres,
    /// same frame): `τ' = τ − r × f`.
    #[inline]
    pub fn shifted(&self, r: &Vector3<f64>) -> Wrench {
        Wrench::new(self.force, self.torque - r.cross(&self.force))
    }
}

/// The spatial force transform `X` of eq. 3-8, mapping a wrench written in frame *F1*
/// (about *F1*'s origin) to frame *F0* (about *F0*'s origin), where `f0_from_f1` is the
/// pose of *F1* in *F0*:
///
/// ```text
/// X = [ R      0 ]
///     [ p×R    R ]
/// ```
///
/// Applying the matrix equals [`Pose::transform_wrench`], which is cheaper; the matrix is
/// for composing chains (eq. 3-7) and for analysis.
///
/// ```
/// use fmc_math::{Pose, Wrench, force_transform};
/// use nalgebra::Vector3;
/// let t = Pose::from_fixed_angles(0.1, -0.2, 0.3, 0.5, 0.1, -0.7);
/// let w = Wrench::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 0.2));
/// let by_matrix = force_transform(&t) * w.to_vector();
/// assert!((by_matrix - t.transform_wrench(&w).to_vector()).norm() < 1e-12);
/// ```
pub fn force_transform(f0_from_f1: &Pose) -> Matrix6<f64> {
    let r = f0_from_f1.rotation.matrix();
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    x.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(skew(&f0_from_f1.translation) * r));
    x
}

/// The spatial motion transform for twists `[v; ω]`, the dual of [`force_transform`]:
/// `[R  p×R; 0  R]`. It satisfies `Xmᵀ · Xf = I` for rotations-plus-translation, which is
/// the power invariance of twist·wrench.
pub fn motion_transform(f0_from_f1: &Pose) -> Matrix6<f64> {
    let r = f0_from_f1.rotation.matrix();
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    x.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(skew(&f0_from_f1.translation) * r));
    x
}

/// The sensor-to-base chain of eq. 3-7 with the base-aligned frame of eq. 4-1:
/// `W_B = X_T^B · X_S^T · W_S`.
///
/// *S* is the sensor frame, *T* the tool frame and *B* a frame parallel to the robot's
/// base (world) frame but with its origin at the tool frame's origin, so that moments
/// stay about the tool point while components read in world directions.
///
/// * `tool_rotation_in_base`: orientation of *T* in the base frame (from forward
///   kinematics, time-varying).
/// * `tool_from_sensor`: the static pose of *S* in *T* (appendix E: a rotation only,
///   `R_S^T = Rz(π/2)·Rx(π)` in the thesis's own reading; any offset is allowed).
/// * `w_sensor`: the wrench in *S*, about the sensor origin.
#[inline]
pub fn wrench_sensor_to_base_aligned(
    tool_rotation_in_base: &Rotation3<f64>,
    tool_from_sensor: &Pose,
    w_sensor: &Wrench,
) -> Wrench {
    tool_from_sensor
        .transform_wrench(w_sensor)
        .rotated(tool_rotation_in_base)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;
    use proptest::prelude::*;

    fn pose() -> impl Strategy<Value = Pose> {
        (
            prop::array::uniform3(-2.0..2.0f64),
            prop::array::uniform3(-PI..PI),
        )
            .prop_map(|(p, a)| Pose::from_fixed_angles(p[0], p[1], p[2], a[0], a[1], a[2]))
    }
    fn vec6() -> impl Strategy<Value = Vector6<f64>> {
        prop::array::uniform6(-10.0..10.0f64).prop_map(Vector6::from)
    }

    #[test]
    fn appendix_e_sensor_rotation() {
        // Appendix E: R_S^T has the matrix [[0 -1 0] [-1 0 0] [0 0 -1]]. The thesis calls the
        // first factor "R_{Z,π/2}" but prints the matrix of a −π/2 rotation; the product it
        // prints equals Rz(−π/2)·Rx(π), which is what the fixtures store.
        let r = Pose::rot_z(-PI / 2.0) * Pose::rot_x(PI);
        let expected = nalgebra::Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
        assert!((r.rotation.matrix() - expected).amax() < 1e-15);
        // With no offset, X_S^T is block-diagonal (appendix E).
        let x = force_transform(&r);
        assert!(x.fixed_view::<3, 3>(3, 0).amax() < 1e-15);
    }

    #[test]
    fn base_aligned_chain_matches_matrix_product() {
        let tool_in_base = Pose::from_fixed_angles(0.3, 0.1, 0.9, 0.2, -0.4, 1.2);
        let sensor_in_tool = Pose::new(
            (Pose::rot_z(-PI / 2.0) * Pose::rot_x(PI)).rotation,
            Vector3::new(0.0, 0.0, 0.05),
        );
        let w = Wrench::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.1, 0.2, 0.3));
        // X_T^B of eq. 4-1 has R = R_T^0 and p = 0 (B sits at the tool origin).
        let xb = force_transform(&Pose::from_rotation(tool_in_base.rotation));
        let expected = xb * force_transform(&sensor_in_tool) * w.to_vector();
        let got = wrench_sensor_to_base_aligned(&tool_in_base.rotation, &sensor_in_tool, &w);
        assert!((got.to_vector() - expected).norm() < 1e-12);
    }

    proptest! {
        #[test]
        fn power_is_invariant_under_frame_change(t in pose(), v in vec6(), f in vec6()) {
            let tw = Twist::from_vector(&v);
            let wr = Wrench::from_vector(&f);
            let p0 = tw.power(&wr);
            let p1 = t.transform_twist(&tw).power(&t.transform_wrench(&wr));
            prop_assert!((p0 - p1).abs() < 1e-9 * (1.0 + p0.abs()));
            // Matrix form: (Xm t)ᵀ (Xf w) = tᵀ w.
            let p2 = (motion_transform(&t) * v).dot(&(force_transform(&t) * f));
            prop_assert!((p0 - p2).abs() < 1e-9 * (1.0 + p0.abs()));
        }

        #[test]
        fn transforms_compose_like_poses(a in pose(), b in pose(), f in vec6()) {
            let lhs = force_transform(&(a * b)) * f;
            let rhs = force_transform(&a) * (force_transform(&b) * f);
            prop_assert!((lhs - rhs).norm() < 1e-9);
            let w = Wrench::from_vector(&f);
            prop_assert!((a.transform_wrench(&w).to_vector() - force_transform(&a) * f).norm() < 1e-9);
            let tw = Twist::from_vector(&f);
            prop_assert!((a.transform_twist(&tw).to_vector() - motion_transform(&a) * f).norm() < 1e-9);
        }

        #[test]
        fn shifting_preserves_power(v in vec6(), f in vec6(), r in prop::array::uniform3(-1.0..1.0f64)) {
            let r = Vector3::from(r);
            let tw = Twist::from_vector(&v);
            let wr = Wrench::from_vector(&f);
            let p = tw.shifted(&r).power(&wr.shifted(&r));
            prop_assert!((p - tw.power(&wr)).abs() < 1e-9 * (1.0 + p.abs()));
        }
    }
}
