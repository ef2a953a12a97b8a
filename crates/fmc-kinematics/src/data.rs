//! The preallocated workspace the kinematic algorithms write into.

use fmc_math::Pose;
use nalgebra::{DVector, Matrix6xX, Vector3, Vector6};

use crate::chain::Chain;

/// Second-order kinematic influence coefficients (h-functions, eq. 2-10 / 2-11) of one
/// reference point: the `6 × N × N` array `H` with `H(i, j) = ∂G_i / ∂q_j`, the derivative
/// of the Jacobian's column `i` with respect to joint `j`.
///
/// Each entry is a 6-vector, linear part first, in the base frame. The array is not
/// symmetrised (`H(i, j) ≠ H(j, i)` in general, e.g. for the angular part); its quadratic
/// form `q̇ᵀ H q̇` ([`Hessian::contract`]), which is what eq. 2-11 uses, is the same either
/// way: the velocity-product acceleration `Ġ q̇` of the point.
#[derive(Debug, Clone, PartialEq)]
pub struct Hessian {
    n: usize,
    entries: Vec<Vector6<f64>>,
}

impl Hessian {
    /// A zero array for `n` joints (allocates once).
    pub fn zeros(n: usize) -> Hessian {
        Hessian {
            n,
            entries: vec![Vector6::zeros(); n * n],
        }
    }

    /// Number of joints `N`.
    #[inline]
    pub fn dof(&self) -> usize {
        self.n
    }

    /// `H(i, j) = ∂G_i / ∂q_j` (0-based joint indices), linear part first.
    ///
    /// # Panics
    /// If `i` or `j` is not below [`Hessian::dof`].
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> &Vector6<f64> {
        assert!(i < self.n && j < self.n, "Hessian index out of range");
        &self.entries[i * self.n + j]
    }

    #[inline]
    pub(crate) fn set(&mut self, i: usize, j: usize, v: Vector6<f64>) {
        self.entries[i * self.n + j] = v;
    }

    /// The translational part of `H(i, j)`, the 3 × N × N h-function of a point.
    #[inline]
    pub fn translational(&self, i: usize, j: usize) -> Vector3<f64> {
        self.get(i, j).fixed_rows::<3>(0).into_owned()
    }

    /// The quadratic product `q̇ᵀ H q̇ = Σᵢⱼ H(i, j) q̇ᵢ q̇ⱼ` of eq. 2-11: the point's
    /// acceleration (linear part, m/s²) and the body's angular acceleration (rad/s²) when
    /// `q̈ = 0`.
    ///
    /// # Panics
    /// If `qd.len()` differs from [`Hessian::dof`].
    pub fn contract(&self, qd: &[f64]) -> Vector6<f64> {
        assert_eq!(qd.len(), self.n, "joint velocity length must equal the DOF");
        let mut acc = Vector6::zeros();
        for i in 0..self.n {
            if qd[i] == 0.0 {
                continue;
            }
            let row = &self.entries[i * self.n..(i + 1) * self.n];
            let mut col = Vector6::zeros();
            for (h, &qj) in row.iter().zip(qd) {
                col += h * qj;
            }
            acc += col * qd[i];
        }
        acc
    }
}

/// The mutable workspace of a [`Chain`]: poses of every frame, joint axes, the tool
/// Jacobian and Hessian, and scratch space for inverse kinematics. Sized once by
/// [`ChainData::new`]; no algorithm allocates after that.
///
/// Values are those of the last call that computed them (`forward_kinematics` and the
/// functions built on it); reading a field before computing it gives the identity / zero.
#[derive(Debug, Clone)]
pub struct ChainData {
    pub(crate) n: usize,
    /// `frames[i]` = pose of frame `i` in the base frame, `0 ≤ i ≤ N`; `frames[0]` is the
    /// identity.
    pub(crate) frames: Vec<Pose>,
    /// Pose of the tool frame in the base frame.
    pub(crate) tool: Pose,
    /// `axes[j]` = unit axis of joint `j` (0-based) in the base frame.
    pub(crate) axes: Vec<Vector3<f64>>,
    /// Tool-point Jacobian, 6 × N, base frame.
    pub(crate) jacobian: Matrix6xX<f64>,
    /// Tool-point Hessian.
    pub(crate) hessian: Hessian,
    /// Scratch for inverse kinematics: the step.
    pub(crate) dq: DVector<f64>,
    /// Scratch for inverse kinematics: the effective joint weights of a step.
    pub(crate) w_eff: DVector<f64>,
}

impl ChainData {
    /// A workspace sized for `chain`.
    pub fn new(chain: &Chain) -> ChainData {
        let n = chain.dof();
        ChainData {
            n,
            frames: vec![Pose::IDENTITY; n + 1],
            tool: Pose::IDENTITY,
            axes: vec![Vector3::z(); n],
            jacobian: Matrix6xX::zeros(n),
            hessian: Hessian::zeros(n),
            dq: DVector::zeros(n),
            w_eff: DVector::zeros(n),
        }
    }

    /// Number of joints this workspace is sized for.
    #[inline]
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Pose of frame `i` (0 = base, `i` = link `i`) in the base frame, from the last
    /// forward kinematics.
    #[inline]
    pub fn frame(&self, i: usize) -> &Pose {
        &self.frames[i]
    }

    /// Poses of frames `0..=N` in the base frame.
    #[inline]
    pub fn frames(&self) -> &[Pose] {
        &self.frames
    }

    /// Pose of the tool frame in the base frame (frame `N` when the model has no tool).
    #[inline]
    pub fn tool_pose(&self) -> &Pose {
        &self.tool
    }

    /// Unit axis of joint `j` (0-based) in the base frame.
    #[inline]
    pub fn joint_axis(&self, j: usize) -> &Vector3<f64> {
        &self.axes[j]
    }

    /// The tool-point Jacobian from the last [`crate::compute_jacobian`] (6 × N, linear
    /// rows first, base frame).
    #[inline]
    pub fn jacobian(&self) -> &Matrix6xX<f64> {
        &self.jacobian
    }

    /// The tool-point Hessian from the last [`crate::compute_hessian`].
    #[inline]
    pub fn hessian(&self) -> &Hessian {
        &self.hessian
    }

    #[track_caller]
    pub(crate) fn check(&self, chain: &Chain) {
        assert_eq!(
            self.n,
            chain.dof(),
            "ChainData was made for a chain with a different number of joints"
        );
    }
}
