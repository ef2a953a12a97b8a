//! Null-space criteria of an arm: the performance criteria of thesis table 5-5
//! (`fmc-criteria`) in the form a redundant arm's resolver needs, the homogeneous term
//! `q̇₀ = k ∇h` of eq. 5-36 projected into the null space of the Jacobian (eq. 5-34).

use core::fmt;
use std::sync::Arc;

use fmc_criteria::{Criterion, Domain};
use fmc_kinematics::{Chain, ChainData, compute_hessian};
use fmc_math::nalgebra::{Matrix6xX, SVector};

use crate::error::ControlError;

/// Which way the null-space motion drives a criterion: the sign of `k` in eq. 5-36
/// (`k > 0` maximises `h`, `k < 0` minimises it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Goal {
    /// Descend `h` (motion range, weighted norms, power: smaller is better).
    Minimise,
    /// Ascend `h` (manipulability: larger is better).
    Maximise,
}

impl Goal {
    /// `−1` for [`Goal::Minimise`], `+1` for [`Goal::Maximise`]: the sign of the step
    /// along `∇h`.
    pub fn sign(self) -> f64 {
        match self {
            Self::Minimise => -1.0,
            Self::Maximise => 1.0,
        }
    }
}

/// A performance criterion `h(q)` of an arm with its exact gradient, as the weighted
/// pseudo-inverse of [`crate::Resolution::WeightedPinv`] uses it: the arm-side,
/// dyn-compatible form of [`fmc_criteria::Criterion`], taking the joint vector (any length)
/// and the tool Jacobian at it, so that criteria of the configuration
/// ([`JointCriterion`]: motion range, weighted norms, any `Criterion<N>` of the joints) and
/// of the Jacobian ([`Manipulability`]) plug into the same resolver.
///
/// Methods take `&mut self` so that a criterion may keep preallocated workspace (no
/// allocation per cycle); they are called once per control cycle.
pub trait ArmCriterion: fmt::Debug + Send + Sync {
    /// A short identifier, e.g. `"manipulability"`.
    fn name(&self) -> &'static str;
    /// The column of table 5-5 the criterion belongs to.
    fn domain(&self) -> Domain;
    /// Whether the null-space motion should descend or ascend `h`.
    fn goal(&self) -> Goal;
    /// The number of joints the criterion is built for.
    fn dof(&self) -> usize;
    /// The value `h(q)`; `j` is the tool Jacobian at `q`.
    ///
    /// # Errors
    /// [`ControlError::Dimension`] for a `q` or `j` of another size; what the criterion
    /// reports on bad input.
    fn value(&mut self, q: &[f64], j: &Matrix6xX<f64>) -> Result<f64, ControlError>;
    /// The gradient `∇h(q)` written into `out` (length [`ArmCriterion::dof`]).
    ///
    /// # Errors
    /// As [`ArmCriterion::value`]; a criterion without a gradient at `q` (manipulability at
    /// a singularity) is an error.
    fn gradient(
        &mut self,
        q: &[f64],
        j: &Matrix6xX<f64>,
        out: &mut [f64],
    ) -> Result<(), ControlError>;
}

/// Any [`fmc_criteria::Criterion<N>`] of the joint positions as an [`ArmCriterion`] of an
/// `N`-joint arm (the Jacobian is not used), with the direction it is driven in.
///
/// ```
/// use fmc_control::{ArmCriterion, Goal, JointCriterion};
/// use fmc_math::nalgebra::{Matrix6xX, SVector};
/// // Motion range (table 5-5) on the joints of a 7-DOF arm: keep every joint mid-range.
/// let mut h = JointCriterion::<_, 7>::joint_range(&[(-2.0, 2.0); 7])?;
/// assert_eq!(h.goal(), Goal::Minimise);
/// let q = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
/// let j = Matrix6xX::zeros(7);
/// assert!((h.value(&q, &j)? - 1.0 / 16.0).abs() < 1e-12);
/// # Ok::<(), fmc_control::ControlError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct JointCriterion<C, const N: usize> {
    criterion: C,
    goal: Goal,
}

impl<C: Criterion<N>, const N: usize> JointCriterion<C, N> {
    /// `criterion` of the joint positions, driven toward `goal`.
    pub fn new(criterion: C, goal: Goal) -> Self {
        Self { criterion, goal }
    }

    /// The wrapped criterion.
    pub fn criterion(&self) -> &C {
        &self.criterion
    }

    fn joints(q: &[f64]) -> Result<SVector<f64, N>, ControlError> {
        if q.len() != N {
            return Err(ControlError::Dimension {
                what: "criterion joints vs the joint vector",
            });
        }
        Ok(SVector::<f64, N>::from_column_slice(q))
    }
}

impl<const N: usize> JointCriterion<fmc_criteria::MotionRange<N>, N> {
    /// The motion-range criterion of table 5-5 on the joint ranges `(lower, upper)`,
    /// minimised: `h = Σ ((q_i − c_i) / (u_i − l_i))²`, which keeps every joint away from
    /// its limits (for example from [`fmc_kinematics::Chain::limits_of`]).
    ///
    /// # Errors
    /// [`ControlError::Dimension`] unless there are `N` ranges;
    /// [`ControlError::InvalidParameter`] for a range that is not finite with
    /// `lower < upper`.
    pub fn joint_range(limits: &[(f64, f64)]) -> Result<Self, ControlError> {
        if limits.len() != N {
            return Err(ControlError::Dimension {
                what: "one (lower, upper) range per joint",
            });
        }
        let lower = SVector::<f64, N>::from_fn(|i, _| limits[i].0);
        let upper = SVector::<f64, N>::from_fn(|i, _| limits[i].1);
        let range = fmc_criteria::MotionRange::new(lower, upper).map_err(|_| {
            ControlError::InvalidParameter {
                what: "joint range",
                reason: "every range must be finite with lower < upper",
            }
        })?;
        Ok(Self::new(range, Goal::Minimise))
    }
}

/// [`JointCriterion::joint_range`] for an arm whose joint count is known only at run time
/// (1 to 12 joints).
///
/// # Errors
/// As [`JointCriterion::joint_range`]; [`ControlError::Dimension`] beyond 12 joints.
pub fn joint_range_boxed(limits: &[(f64, f64)]) -> Result<Box<dyn ArmCriterion>, ControlError> {
    macro_rules! by_n {
        ($($n:literal)*) => {
            match limits.len() {
                $($n => Ok(Box::new(JointCriterion::<fmc_criteria::MotionRange<$n>, $n>::joint_range(limits)?)),)*
                _ => Err(ControlError::Dimension {
                    what: "the joint-range criterion is available for 1 to 12 joints",
                }),
            }
        };
    }
    by_n!(1 2 3 4 5 6 7 8 9 10 11 12)
}

impl<C, const N: usize> ArmCriterion for JointCriterion<C, N>
where
    C: Criterion<N> + fmt::Debug + Send + Sync,
{
    fn name(&self) -> &'static str {
        self.criterion.name()
    }
    fn domain(&self) -> Domain {
        self.criterion.domain()
    }
    fn goal(&self) -> Goal {
        self.goal
    }
    fn dof(&self) -> usize {
        N
    }
    fn value(&mut self, q: &[f64], _j: &Matrix6xX<f64>) -> Result<f64, ControlError> {
        Ok(self.criterion.value(&Self::joints(q)?))
    }
    fn gradient(
        &mut self,
        q: &[f64],
        _j: &Matrix6xX<f64>,
        out: &mut [f64],
    ) -> Result<(), ControlError> {
        let x = Self::joints(q)?;
        if out.len() != N {
            return Err(ControlError::Dimension {
                what: "criterion gradient output vs the joints",
            });
        }
        out.copy_from_slice(self.criterion.gradient(&x).as_slice());
        Ok(())
    }
}

/// Yoshikawa's manipulability of the arm's tool Jacobian (table 5-5's velocity ellipsoid
/// volume, [`fmc_criteria::manipulability`]), maximised: the null-space motion steers a
/// redundant arm away from singularities. The gradient comes from the h-functions of
/// eq. 2-10 (column `i` of `∂J/∂q_k` is `H(i, k)`) through
/// [`fmc_criteria::manipulability_gradient`]; the workspace for them is allocated here,
/// once.
///
/// The Jacobian passed to [`ArmCriterion::value`] / [`ArmCriterion::gradient`] must be the
/// tool Jacobian of the same chain at `q` (what [`fmc_kinematics::compute_jacobian`]
/// gives).
pub struct Manipulability {
    chain: Arc<Chain>,
    data: ChainData,
    dj: Vec<Matrix6xX<f64>>,
}

impl fmt::Debug for Manipulability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Manipulability")
            .field("chain", &self.chain.name())
            .field("dof", &self.chain.dof())
            .finish()
    }
}

impl Manipulability {
    /// The manipulability of `chain`'s tool Jacobian.
    pub fn new(chain: Arc<Chain>) -> Self {
        let n = chain.dof();
        Self {
            data: ChainData::new(&chain),
            dj: vec![Matrix6xX::zeros(n); n],
            chain,
        }
    }

    fn check(&self, q: &[f64], j: &Matrix6xX<f64>) -> Result<(), ControlError> {
        let n = self.chain.dof();
        if q.len() != n || j.ncols() != n {
            return Err(ControlError::Dimension {
                what: "manipulability: q and the Jacobian's columns vs the chain",
            });
        }
        if !q.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NotFinite { what: "q" });
        }
        Ok(())
    }
}

impl ArmCriterion for Manipulability {
    fn name(&self) -> &'static str {
        "manipulability"
    }
    fn domain(&self) -> Domain {
        Domain::Motion
    }
    fn goal(&self) -> Goal {
        Goal::Maximise
    }
    fn dof(&self) -> usize {
        self.chain.dof()
    }
    fn value(&mut self, q: &[f64], j: &Matrix6xX<f64>) -> Result<f64, ControlError> {
        self.check(q, j)?;
        Ok(fmc_criteria::manipulability(j)?)
    }
    fn gradient(
        &mut self,
        q: &[f64],
        j: &Matrix6xX<f64>,
        out: &mut [f64],
    ) -> Result<(), ControlError> {
        self.check(q, j)?;
        let n = self.chain.dof();
        let h = compute_hessian(&self.chain, &mut self.data, q);
        for (k, d) in self.dj.iter_mut().enumerate() {
            for i in 0..n {
                d.set_column(i, h.get(i, k));
            }
        }
        fmc_criteria::manipulability_gradient(j, &self.dj, out)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_criteria::WeightedNorm;
    use fmc_kinematics::compute_jacobian;
    use fmc_math::nalgebra::SMatrix;

    fn redundant7() -> Arc<Chain> {
        let model = fmc_model::load(std::path::Path::new(
            "../../fixtures/robots/redundant7.urdf",
        ));
        Arc::new(Chain::from_model(&model.unwrap()))
    }

    #[test]
    fn manipulability_gradient_matches_finite_differences_on_the_redundant_arm() {
        let chain = redundant7();
        let mut d = ChainData::new(&chain);
        let mut m = Manipulability::new(chain.clone());
        let q = [0.1, 0.2, 0.3, -1.2, 0.4, 0.5, 0.6];
        let j = compute_jacobian(&chain, &mut d, &q).clone();
        let mut g = [0.0; 7];
        m.gradient(&q, &j, &mut g).unwrap();
        let h = 1e-6;
        for k in 0..7 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let wp = fmc_math::linalg::manipulability(compute_jacobian(&chain, &mut d, &qp));
            let wm = fmc_math::linalg::manipulability(compute_jacobian(&chain, &mut d, &qm));
            let fd = (wp - wm) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()),
                "k={k}: {fd} vs {}",
                g[k]
            );
        }
        assert!((m.value(&q, &j).unwrap() - fmc_math::linalg::manipulability(&j)).abs() == 0.0);
        assert!(m.gradient(&q[..6], &j, &mut g).is_err());
    }

    #[test]
    fn joint_criteria_wrap_any_criterion_of_the_joints() {
        let w = WeightedNorm::new(SMatrix::<f64, 3, 3>::identity(), SVector::zeros()).unwrap();
        let mut c = JointCriterion::new(w, Goal::Minimise);
        let j = Matrix6xX::zeros(3);
        assert!((c.value(&[1.0, 2.0, 2.0], &j).unwrap() - 4.5).abs() < 1e-12);
        let mut g = [0.0; 3];
        c.gradient(&[1.0, 2.0, 2.0], &j, &mut g).unwrap();
        assert_eq!(g, [1.0, 2.0, 2.0]);
        assert!(c.value(&[1.0, 2.0], &j).is_err());
        assert!(c.gradient(&[1.0, 2.0, 2.0], &j, &mut [0.0; 2]).is_err());
        assert!(JointCriterion::<_, 2>::joint_range(&[(0.0, 1.0), (1.0, 1.0)]).is_err());
        assert!(JointCriterion::<_, 2>::joint_range(&[(0.0, 1.0)]).is_err());
        assert_eq!(Goal::Maximise.sign(), 1.0);
        assert_eq!(c.name(), "weighted-norm");
    }
}
