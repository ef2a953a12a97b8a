//! Closed-form inverse kinematics for the PowerCube's geometry.
//!
//! The thesis's PowerCube arm (appendix A) is a Roll-Pitch-Pitch-Roll-Pitch-Roll chain
//! whose last three axes intersect in one point (a spherical wrist: `a₄ = a₅ = 0`,
//! `d₅ = d₆ = 0`), and whose shoulder has no lateral offset (`a₁ = d₂ = d₃ = 0`). Pieper's
//! method then applies: the wrist centre fixes joints 1–3 (a base rotation and a planar
//! two-link elbow), and the wrist orientation fixes joints 4–6 (a Z-Y-Z Euler triple).
//! This gives up to eight solutions (shoulder front/back × elbow up/down × wrist flip).
//!
//! The derivation with the modified-DH twists `α = (0, 90°, 0, −90°, 90°, 90°)`:
//!
//! * Wrist centre in frame 3: `(0, d₄, 0)`; in frame 2: `(a₂ − d₄ sin θ₃, d₄ cos θ₃, 0)`;
//!   in frame 1: `(X, 0, Y)` with `(X, Y) = RotZ(θ₂)·(a₂ − d₄ sin θ₃, d₄ cos θ₃)`; in the
//!   base: `(X cos θ₁, X sin θ₁, Y + d₁)`.
//! * Hence `θ₁ = atan2(p_y, p_x)` (or `+π` with `X < 0`), `X² + Y² = a₂² + d₄² −
//!   2 a₂ d₄ sin θ₃` gives two `θ₃`, and `θ₂ = atan2(Y, X) − atan2(d₄ cos θ₃, a₂ − d₄ sin θ₃)`.
//! * `R₃⁶ = RotX(−90°)RotZ(θ₄)RotX(90°)RotZ(θ₅)RotX(90°)RotZ(θ₆)`, which rearranges to
//!   `RotX(90°)·R₃⁶·RotX(180°) = RotZ(θ₄)·RotY(−θ₅)·RotZ(−θ₆)`: Z-Y-Z Euler angles
//!   `(θ₄, −θ₅, −θ₆)`.
//!
//! Every candidate is checked by forward kinematics before it is returned, so an error in
//! the algebra would show up as missing solutions, never as wrong ones.

use core::f64::consts::{FRAC_PI_2, PI};

use fmc_math::Pose;
use fmc_model::{JointGeometry, JointKind};
use nalgebra::{Matrix3, Rotation3};

use crate::chain::Chain;
use crate::error::{AnalyticIkError, IkError};

/// The closed-form solver for chains with the PowerCube's structure. Built once from a
/// chain with [`PowerCubeIk::new`], which checks that the structure applies.
#[derive(Debug, Clone, PartialEq)]
pub struct PowerCubeIk {
    d1: f64,
    a2: f64,
    d4: f64,
    offsets: [f64; 6],
    limits: [(f64, f64); 6],
    tool_inv: Pose,
}

/// Up to eight joint solutions of [`PowerCubeIk::solve_all`], without allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolutions {
    q: [[f64; 6]; 8],
    len: usize,
}

impl IkSolutions {
    /// The solutions found, each within the joint limits.
    pub fn as_slice(&self) -> &[[f64; 6]] {
        &self.q[..self.len]
    }

    /// Number of solutions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no solution was found.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn push(&mut self, q: [f64; 6]) {
        let dup = self
            .as_slice()
            .iter()
            .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9));
        if !dup && self.len < 8 {
            self.q[self.len] = q;
            self.len += 1;
        }
    }
}

const TOL: f64 = 1e-12;

impl PowerCubeIk {
    /// The solver for `chain`, or why the closed form does not apply to it. The chain must
    /// have six revolute modified-DH joints with twists `(0, 90°, 0, −90°, 90°, 90°)`,
    /// `a₀ = a₁ = a₃ = a₄ = a₅ = 0`, `d₂ = d₃ = d₅ = d₆ = 0` (any `d₁`, `a₂ > 0`, `d₄ > 0`
    /// and any offsets), like the PowerCube of the thesis's appendix A.
    pub fn new(chain: &Chain) -> Result<PowerCubeIk, AnalyticIkError> {
        if chain.dof() != 6 {
            return Err(AnalyticIkError::NotApplicable {
                joint: 0,
                reason: "the chain does not have six joints",
            });
        }
        let want_alpha = [0.0, FRAC_PI_2, 0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2];
        let mut dh = [(0.0, 0.0, 0.0); 6];
        for (i, j) in chain.joints().iter().enumerate() {
            let JointGeometry::ModifiedDh { alpha, a, d, .. } = j.geometry else {
                return Err(AnalyticIkError::NotApplicable {
                    joint: i + 1,
                    reason: "joint is not given by modified DH parameters",
                });
            };
            if j.kind != JointKind::Revolute {
                return Err(AnalyticIkError::NotApplicable {
                    joint: i + 1,
                    reason: "joint is not revolute",
                });
            }
            if (alpha - want_alpha[i]).abs() > TOL {
                return Err(AnalyticIkError::NotApplicable {
                    joint: i + 1,
                    reason: "link twist differs from the PowerCube's (0, 90, 0, -90, 90, 90) degrees",
                });
            }
            dh[i] = (alpha, a, d);
        }
        let zero_a = [0, 1, 3, 4, 5];
        if zero_a.iter().any(|&i| dh[i].1.abs() > TOL) {
            return Err(AnalyticIkError::NotApplicable {
                joint: 0,
                reason: "only a_2 may be non-zero (no shoulder or wrist offsets)",
            });
        }
        let zero_d = [1, 2, 4, 5];
        if zero_d.iter().any(|&i| dh[i].2.abs() > TOL) {
            return Err(AnalyticIkError::NotApplicable {
                joint: 0,
                reason: "only d_1 and d_4 may be non-zero (spherical wrist, no shoulder offset)",
            });
        }
        let (a2, d4) = (dh[2].1, dh[3].2);
        if a2 <= TOL || d4 <= TOL {
            return Err(AnalyticIkError::NotApplicable {
                joint: 3,
                reason: "a_2 and d_4 must be positive",
            });
        }
        let mut offsets = [0.0; 6];
        let mut limits = [(f64::NEG_INFINITY, f64::INFINITY); 6];
        for (i, j) in chain.joints().iter().enumerate() {
            offsets[i] = j.offset;
            limits[i] = chain.limits_of(i);
        }
        Ok(PowerCubeIk {
            d1: dh[0].2,
            a2,
            d4,
            offsets,
            limits,
            tool_inv: chain.tool().inverse(),
        })
    }

    /// Every solution within the joint limits that puts the tool frame at `target` (pose
    /// in the base frame). `reference` (joint values) supplies the free angles at
    /// singularities: the base angle when the wrist centre is on axis 1, and the split
    /// between joints 4 and 6 when joint 5 is at 0 or π.
    pub fn solve_all(&self, target: &Pose, reference: &[f64; 6]) -> IkSolutions {
        let mut out = IkSolutions {
            q: [[0.0; 6]; 8],
            len: 0,
        };
        if !target.is_finite() {
            return out;
        }
        let t06 = target.compose(&self.tool_inv);
        let p = t06.translation;
        let (a2, d4) = (self.a2, self.d4);
        let theta_ref: [f64; 6] = core::array::from_fn(|i| reference[i] + self.offsets[i]);

        let rho = (p.x * p.x + p.y * p.y).sqrt();
        let y = p.z - self.d1;
        let shoulder: [(f64, f64); 2] = if rho < 1e-12 {
            [(theta_ref[0], 0.0), (theta_ref[0], -0.0)]
        } else {
            let t1 = p.y.atan2(p.x);
            [(t1, rho), (t1 + PI, -rho)]
        };
        let s3 = (a2 * a2 + d4 * d4 - rho * rho - y * y) / (2.0 * a2 * d4);
        if s3.abs() > 1.0 + 1e-12 {
            return out;
        }
        let s3 = s3.clamp(-1.0, 1.0);
        let base3 = s3.asin();
        for &(t1, x) in &shoulder {
            for t3 in [base3, PI - base3] {
                let (s, c) = t3.sin_cos();
                let t2 = y.atan2(x) - (d4 * c).atan2(a2 - d4 * s);
                let r03 = self.rotation_03(t1, t2, t3);
                let r36 = r03.inverse() * t06.rotation;
                let b = rot_x(FRAC_PI_2) * r36.matrix() * rot_x(PI);
                for (t4, t5, t6) in zyz_solutions(&b, theta_ref[3]) {
                    let theta = [t1, t2, t3, t4, -t5, -t6];
                    if let Some(q) = self.to_joint_values(&theta)
                        && self.forward(&q).approx_eq(target, 1e-8)
                    {
                        out.push(q);
                    }
                }
            }
        }
        out
    }

    /// The solution closest to `seed` (Euclidean distance in joint space), or
    /// [`IkError::Unreachable`] when no solution lies within the limits.
    pub fn solve_nearest(&self, target: &Pose, seed: &[f64; 6]) -> Result<[f64; 6], IkError> {
        let sols = self.solve_all(target, seed);
        sols.as_slice()
            .iter()
            .min_by(|a, b| dist2(a, seed).total_cmp(&dist2(b, seed)))
            .copied()
            .ok_or(IkError::Unreachable {
                position_error: f64::NAN,
                orientation_error: f64::NAN,
                iterations: 0,
            })
    }

    fn rotation_03(&self, t1: f64, t2: f64, t3: f64) -> Rotation3<f64> {
        (Pose::modified_dh(0.0, 0.0, t1, self.d1)
            * Pose::modified_dh(FRAC_PI_2, 0.0, t2, 0.0)
            * Pose::modified_dh(0.0, self.a2, t3, 0.0))
        .rotation
    }

    /// Tool pose for joint values `q` (a private forward kinematics for verification).
    fn forward(&self, q: &[f64; 6]) -> Pose {
        let alpha = [0.0, FRAC_PI_2, 0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2];
        let a = [0.0, 0.0, self.a2, 0.0, 0.0, 0.0];
        let d = [self.d1, 0.0, 0.0, self.d4, 0.0, 0.0];
        let mut t = Pose::IDENTITY;
        for i in 0..6 {
            t = t * Pose::modified_dh(alpha[i], a[i], q[i] + self.offsets[i], d[i]);
        }
        t * self.tool_inv.inverse()
    }

    /// Joint values `q = θ − offset`, wrapped by multiples of 2π into the limits.
    fn to_joint_values(&self, theta: &[f64; 6]) -> Option<[f64; 6]> {
        let mut q = [0.0; 6];
        for i in 0..6 {
            let raw = wrap(theta[i] - self.offsets[i]);
            let (lo, hi) = self.limits[i];
            q[i] = [raw, raw - 2.0 * PI, raw + 2.0 * PI]
                .into_iter()
                .find(|v| *v >= lo - 1e-12 && *v <= hi + 1e-12)?
                .clamp(lo, hi);
        }
        Some(q)
    }
}

fn rot_x(a: f64) -> Matrix3<f64> {
    *Pose::rot_x(a).rotation.matrix()
}

/// Angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

fn dist2(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The Z-Y-Z Euler triples `(φ, β, ψ)` with `B = Rz(φ)·Ry(β)·Rz(ψ)`; at `sin β = 0` the
/// split of the combined rotation uses `phi_ref` for `φ`.
fn zyz_solutions(b: &Matrix3<f64>, phi_ref: f64) -> [(f64, f64, f64); 2] {
    let sb = (b[(0, 2)] * b[(0, 2)] + b[(1, 2)] * b[(1, 2)]).sqrt();
    if sb > 1e-10 {
        let beta = sb.atan2(b[(2, 2)]);
        let phi = b[(1, 2)].atan2(b[(0, 2)]);
        let psi = b[(2, 1)].atan2(-b[(2, 0)]);
        [(phi, beta, psi), (phi + PI, -beta, psi + PI)]
    } else if b[(2, 2)] > 0.0 {
        // β = 0: B = Rz(φ + ψ).
        let sum = b[(1, 0)].atan2(b[(0, 0)]);
        [(phi_ref, 0.0, sum - phi_ref); 2]
    } else {
        // β = π: B = Ry(π)·Rz(ψ − φ).
        let diff = b[(1, 0)].atan2(b[(1, 1)]);
        [(phi_ref, PI, diff + phi_ref); 2]
    }
}
