//! Resolution of a Cartesian displacement `Δu` to joint displacements `Δq`
//! (the `[G_θ^u]⁻¹` of eq. 4-10 / 4-11).

use fmc_math::linalg::{damped_least_squares, manipulability};
use fmc_math::nalgebra::{DVector, Matrix6, Matrix6xX, Vector6};

use crate::error::{ControlError, check_finite6};
use crate::null_space::ArmCriterion;

/// How the [`Resolver`] inverts the Jacobian.
#[derive(Debug)]
pub enum Resolution {
    /// The exact g-function inverse `Δq = G⁻¹ Δu` of a square (6-DOF) arm; refuses
    /// configurations with manipulability `sqrt(det(G Gᵀ))` below `min_manipulability`.
    GInverse {
        /// Refusal threshold.
        min_manipulability: f64,
    },
    /// Damped least squares `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ Δu` with the damping raised smoothly
    /// as the manipulability `w` falls below `w0`: `λ² = λ_max² (1 − w/w0)²` (Nakamura),
    /// zero (the exact inverse) above.
    Dls {
        /// Largest damping, in the units of `Δu` (m).
        lambda_max: f64,
        /// Manipulability below which damping starts.
        w0: f64,
    },
    /// Weighted pseudo-inverse for redundant arms (eq. 5-18 with the null-space term of
    /// eq. 5-34): `Δq = z + W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹ (Δu − J z)`, which is
    /// `J#Δu + (I − J#J) z` with `J# = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹`, and `z = ±k ∇h(q)` the
    /// homogeneous term of eq. 5-36 for a table 5-5 criterion `h` ([`ArmCriterion`]):
    /// `−k ∇h` to minimise it, `+k ∇h` to maximise it ([`crate::Goal`]).
    WeightedPinv {
        /// Diagonal of `W⁻¹` (larger moves that joint more), one per joint, `> 0`.
        w_inv: Vec<f64>,
        /// Small regularising damping (0 for the exact pseudo-inverse).
        lambda: f64,
        /// Null-space step gain `k` (rad per unit gradient per cycle).
        gain: f64,
        /// The criterion (`None`: the minimum-norm solution, `z = 0`).
        criterion: Option<Box<dyn ArmCriterion>>,
    },
}

/// Resolves Cartesian displacements to joint displacements without allocating after
/// construction.
#[derive(Debug)]
pub struct Resolver {
    method: Resolution,
    out: DVector<f64>,
    w: Option<DVector<f64>>,
    z: Vec<f64>,
    last_manipulability: f64,
}

impl Resolver {
    /// A resolver for `dof` joints.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for bad weights, damping or sizes.
    pub fn new(method: Resolution, dof: usize) -> Result<Self, ControlError> {
        let mut w = None;
        match &method {
            Resolution::GInverse { min_manipulability } => {
                if dof != 6 {
                    return Err(ControlError::Dimension {
                        what: "the g-function inverse needs a square (6-DOF) arm",
                    });
                }
                if !(min_manipulability.is_finite() && *min_manipulability >= 0.0) {
                    return Err(ControlError::InvalidParameter {
                        what: "min_manipulability",
                        reason: "must be finite and >= 0",
                    });
                }
            }
            Resolution::Dls { lambda_max, w0 } => {
                if !(lambda_max.is_finite() && *lambda_max >= 0.0 && w0.is_finite() && *w0 >= 0.0) {
                    return Err(ControlError::InvalidParameter {
                        what: "DLS damping",
                        reason: "lambda_max and w0 must be finite and >= 0",
                    });
                }
            }
            Resolution::WeightedPinv {
                w_inv,
                lambda,
                gain,
                criterion,
            } => {
                if w_inv.len() != dof || w_inv.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return Err(ControlError::InvalidParameter {
                        what: "W^-1",
                        reason: "one finite weight > 0 per joint",
                    });
                }
                if !(lambda.is_finite() && *lambda >= 0.0 && gain.is_finite()) {
                    return Err(ControlError::InvalidParameter {
                        what: "lambda / gain",
                        reason: "must be finite, lambda >= 0",
                    });
                }
                if criterion.as_ref().is_some_and(|c| c.dof() != dof) {
                    return Err(ControlError::Dimension {
                        what: "the criterion's joints vs the resolver's",
                    });
                }
                w = Some(DVector::from_row_slice(w_inv));
            }
        }
        Ok(Self {
            method,
            out: DVector::zeros(dof),
            w,
            z: vec![0.0; dof],
            last_manipulability: f64::NAN,
        })
    }

    /// Damped least squares with defaults for the PowerCube (λ_max = 0.02 m, w0 = 0.01).
    pub fn dls_default(dof: usize) -> Self {
        Self {
            method: Resolution::Dls {
                lambda_max: 0.02,
                w0: 0.01,
            },
            out: DVector::zeros(dof),
            w: None,
            z: vec![0.0; dof],
            last_manipulability: f64::NAN,
        }
    }

    /// The resolver a task asks for on `chain` ([`fmc_task::Redundancy`]), or the default:
    /// [`Resolver::dls_default`] for a six-joint (or smaller) arm; for a redundant arm, the
    /// weighted pseudo-inverse (eq. 5-18) with the joint-range criterion of table 5-5
    /// minimised in the null space (eq. 5-34), gain 0.05 rad per unit gradient per cycle.
    ///
    /// # Errors
    /// [`ControlError`] for weights that do not fit the arm, or a criterion that cannot be
    /// built on it (joint-range needs finite limits on every joint; it is available for up
    /// to 12 joints).
    pub fn for_task(
        chain: &std::sync::Arc<fmc_kinematics::Chain>,
        redundancy: Option<&fmc_task::Redundancy>,
    ) -> Result<Self, ControlError> {
        use fmc_task::NullSpaceCriterion as C;
        let n = chain.dof();
        let default = fmc_task::Redundancy {
            criterion: C::JointRange,
            gain: 0.05,
            weights: None,
        };
        let r = match redundancy {
            Some(r) => r,
            None if n <= 6 => return Ok(Self::dls_default(n)),
            None => &default,
        };
        let limits: Vec<(f64, f64)> = (0..n).map(|i| chain.limits_of(i)).collect();
        let criterion: Option<Box<dyn ArmCriterion>> = match r.criterion {
            C::None => None,
            C::Manipulability => Some(Box::new(crate::null_space::Manipulability::new(
                chain.clone(),
            ))),
            C::JointRange => Some(crate::null_space::joint_range_boxed(&limits)?),
        };
        let w_inv = match &r.weights {
            Some(w) if w.len() == n => w.clone(),
            Some(_) => {
                return Err(ControlError::Dimension {
                    what: "one redundancy weight per joint",
                });
            }
            None => vec![1.0; n],
        };
        Self::new(
            Resolution::WeightedPinv {
                w_inv,
                lambda: 1e-3,
                gain: r.gain,
                criterion,
            },
            n,
        )
    }

    /// The manipulability (Yoshikawa's measure, [`fmc_math::linalg::manipulability`]: the
    /// product of the Jacobian's singular values) at the last call.
    pub fn last_manipulability(&self) -> f64 {
        self.last_manipulability
    }

    /// Writes `Δq` for `Δu` at the configuration `q` with Jacobian `j` into `dq`.
    ///
    /// # Errors
    /// [`ControlError::NotFinite`], [`ControlError::Dimension`], [`ControlError::Singular`]
    /// (g-function inverse only), [`ControlError::Linalg`], and what the null-space
    /// criterion reports (weighted pseudo-inverse only).
    pub fn resolve(
        &mut self,
        j: &Matrix6xX<f64>,
        du: &Vector6<f64>,
        q: &[f64],
        dq: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = self.out.len();
        if j.ncols() != n || q.len() != n || dq.len() != n {
            return Err(ControlError::Dimension {
                what: "Jacobian columns, q and dq must match the resolver",
            });
        }
        check_finite6(du, "Δu")?;
        if !j.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NotFinite { what: "Jacobian" });
        }
        let w = manipulability(j);
        self.last_manipulability = w;
        match &mut self.method {
            Resolution::GInverse { min_manipulability } => {
                if w < *min_manipulability {
                    return Err(ControlError::Singular {
                        manipulability: w,
                        threshold: *min_manipulability,
                    });
                }
                let g = Matrix6::from_fn(|r, c| j[(r, c)]);
                let x = g.lu().solve(du).ok_or(ControlError::Singular {
                    manipulability: w,
                    threshold: *min_manipulability,
                })?;
                dq.copy_from_slice(x.as_slice());
            }
            Resolution::Dls { lambda_max, w0 } => {
                let (lambda_max, w0) = (*lambda_max, *w0);
                let lambda = if w < w0 && w0 > 0.0 {
                    lambda_max * (1.0 - w / w0)
                } else {
                    0.0
                };
                // A tiny floor keeps the Cholesky defined at exact singularities.
                damped_least_squares(j, None, du, lambda.max(1e-9), &mut self.out)?;
                dq.copy_from_slice(self.out.as_slice());
            }
            Resolution::WeightedPinv {
                lambda,
                gain,
                criterion,
                ..
            } => {
                match criterion {
                    Some(c) => {
                        c.gradient(q, j, &mut self.z)?;
                        let k = c.goal().sign() * *gain;
                        for z in self.z.iter_mut() {
                            *z *= k;
                        }
                    }
                    None => self.z.iter_mut().for_each(|z| *z = 0.0),
                }
                let mut e = *du;
                for k in 0..n {
                    e -= j.fixed_view::<6, 1>(0, k) * self.z[k];
                }
                damped_least_squares(j, self.w.as_ref(), &e, lambda.max(1e-12), &mut self.out)?;
                for k in 0..n {
                    dq[k] = self.z[k] + self.out[k];
                }
            }
        }
        if dq.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(ControlError::NotFinite { what: "Δq" })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::null_space::{Goal, JointCriterion, Manipulability};
    use fmc_criteria::WeightedNorm;
    use fmc_kinematics::{Chain, ChainData, compute_jacobian};
    use fmc_math::nalgebra::{SMatrix, SVector};
    use std::sync::Arc;

    fn load(p: &str) -> Chain {
        Chain::from_model(&fmc_model::load(std::path::Path::new(p)).unwrap())
    }

    #[test]
    fn g_inverse_and_dls_agree_away_from_singularities() {
        let c = load("../../fixtures/robots/powercube.toml");
        let mut d = ChainData::new(&c);
        let q = [0.1, -0.5, 1.0, 0.2, 0.8, -0.3];
        let j = compute_jacobian(&c, &mut d, &q).clone();
        let du = Vector6::new(1e-3, -2e-3, 0.5e-3, 0.0, 0.001, 0.0);
        let mut a = [0.0; 6];
        let mut b = [0.0; 6];
        Resolver::new(
            Resolution::GInverse {
                min_manipulability: 1e-4,
            },
            6,
        )
        .unwrap()
        .resolve(&j, &du, &q, &mut a)
        .unwrap();
        Resolver::dls_default(6)
            .resolve(&j, &du, &q, &mut b)
            .unwrap();
        for i in 0..6 {
            assert!((a[i] - b[i]).abs() < 1e-6);
        }
        let back = &j * DVector::from_row_slice(&a);
        assert!((Vector6::from_iterator(back.iter().copied()) - du).amax() < 1e-12);
    }

    #[test]
    fn dls_is_bounded_at_the_folded_singularity_and_g_inverse_refuses() {
        let c = load("../../fixtures/robots/powercube.toml");
        let mut d = ChainData::new(&c);
        let q = [0.0; 6];
        let j = compute_jacobian(&c, &mut d, &q).clone();
        let du = Vector6::new(1e-3, 1e-3, 1e-3, 0.0, 0.0, 0.0);
        let mut dq = [0.0; 6];
        let mut g = Resolver::new(
            Resolution::GInverse {
                min_manipulability: 1e-4,
            },
            6,
        )
        .unwrap();
        assert!(matches!(
            g.resolve(&j, &du, &q, &mut dq),
            Err(ControlError::Singular { .. })
        ));
        Resolver::dls_default(6)
            .resolve(&j, &du, &q, &mut dq)
            .unwrap();
        assert!(dq.iter().all(|x| x.abs() < 1.0));
    }

    #[test]
    fn null_space_motion_keeps_the_task_and_descends_the_criterion() {
        let c = load("../../fixtures/robots/redundant7.urdf");
        let n = c.dof();
        assert_eq!(n, 7);
        let mut d = ChainData::new(&c);
        let q = [0.1, 0.2, 0.3, -1.2, 0.4, 0.5, 0.6];
        let j = compute_jacobian(&c, &mut d, &q).clone();
        let limits: Vec<(f64, f64)> = (0..n).map(|i| c.limits_of(i)).collect();
        // Joint centring `½ Σ ((q_i − mid_i) / half_i)²` as the weighted norm of eq. 5-33
        // with `W = diag(1 / half²)` about the range midpoints.
        let w = SMatrix::<f64, 7, 7>::from_diagonal(&SVector::from_fn(|i, _| {
            let (l, u) = limits[i];
            (0.5 * (u - l)).powi(-2)
        }));
        let mid = SVector::<f64, 7>::from_fn(|i, _| 0.5 * (limits[i].0 + limits[i].1));
        let crit = JointCriterion::new(WeightedNorm::new(w, mid).unwrap(), Goal::Minimise);
        let mut r = Resolver::new(
            Resolution::WeightedPinv {
                w_inv: vec![1.0; n],
                lambda: 0.0,
                gain: 0.01,
                criterion: Some(Box::new(crit)),
            },
            n,
        )
        .unwrap();
        let du = Vector6::zeros();
        let mut dq = vec![0.0; n];
        r.resolve(&j, &du, &q, &mut dq).unwrap();
        let task = &j * DVector::from_row_slice(&dq);
        assert!(
            task.amax() < 1e-9,
            "null-space motion leaks into the task: {task}"
        );
        let h = |q: &[f64]| -> f64 {
            (0..n)
                .map(|i| {
                    let (l, u) = limits[i];
                    let (m, hf) = (0.5 * (l + u), 0.5 * (u - l));
                    ((q[i] - m) / hf).powi(2)
                })
                .sum()
        };
        let q2: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + b).collect();
        assert!(h(&q2) < h(&q));
    }

    /// Runs `steps` cycles of pure null-space motion (`Δu = 0`) on the redundant arm from
    /// `q0` and returns the configurations visited, checking that none moves the tool.
    fn null_space_walk(criterion: Box<dyn ArmCriterion>, gain: f64, steps: usize) -> Vec<Vec<f64>> {
        let c = load("../../fixtures/robots/redundant7.urdf");
        let n = c.dof();
        let mut d = ChainData::new(&c);
        let mut r = Resolver::new(
            Resolution::WeightedPinv {
                w_inv: vec![1.0; n],
                lambda: 0.0,
                gain,
                criterion: Some(criterion),
            },
            n,
        )
        .unwrap();
        let mut q = vec![0.1, 0.2, 0.3, -1.2, 0.4, 0.5, 0.6];
        let mut path = vec![q.clone()];
        let mut dq = vec![0.0; n];
        for _ in 0..steps {
            let j = compute_jacobian(&c, &mut d, &q).clone();
            r.resolve(&j, &Vector6::zeros(), &q, &mut dq).unwrap();
            let task = &j * DVector::from_row_slice(&dq);
            assert!(
                task.amax() < 1e-9,
                "null-space motion leaks into the task: {task}"
            );
            for (qi, dqi) in q.iter_mut().zip(&dq) {
                *qi += dqi;
            }
            path.push(q.clone());
        }
        path
    }

    #[test]
    fn null_space_motion_ascends_the_manipulability_of_table_5_5() {
        let c = Arc::new(load("../../fixtures/robots/redundant7.urdf"));
        let mut d = ChainData::new(&c);
        let path = null_space_walk(Box::new(Manipulability::new(c.clone())), 0.5, 20);
        let w: Vec<f64> = path
            .iter()
            .map(|q| manipulability(compute_jacobian(&c, &mut d, q)))
            .collect();
        for k in 1..w.len() {
            assert!(
                w[k] > w[k - 1],
                "step {k}: manipulability {} -> {}",
                w[k - 1],
                w[k]
            );
        }
        assert!(w[w.len() - 1] > 1.01 * w[0], "{w:?}");
    }

    #[test]
    fn null_space_motion_descends_the_motion_range_of_table_5_5() {
        let c = load("../../fixtures/robots/redundant7.urdf");
        let limits: Vec<(f64, f64)> = (0..c.dof()).map(|i| c.limits_of(i)).collect();
        let range = JointCriterion::<_, 7>::joint_range(&limits).unwrap();
        let mut h = range.clone();
        let path = null_space_walk(Box::new(range), 0.05, 10);
        let j = Matrix6xX::zeros(7);
        let v: Vec<f64> = path.iter().map(|q| h.value(q, &j).unwrap()).collect();
        for k in 1..v.len() {
            assert!(
                v[k] < v[k - 1],
                "step {k}: motion range {} -> {}",
                v[k - 1],
                v[k]
            );
        }
    }

    #[test]
    fn a_criterion_for_another_arm_is_refused() {
        let range = JointCriterion::<_, 6>::joint_range(&[(-1.0, 1.0); 6]).unwrap();
        let e = Resolver::new(
            Resolution::WeightedPinv {
                w_inv: vec![1.0; 7],
                lambda: 0.0,
                gain: 0.01,
                criterion: Some(Box::new(range)),
            },
            7,
        );
        assert!(matches!(e, Err(ControlError::Dimension { .. })));
    }
}
