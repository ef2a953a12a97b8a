//! Base parameters: the identifiable combinations of the dynamic parameters.
//!
//! Some columns of the regressor are zero for every motion (e.g. the first link's mass on
//! a vertical first axis) and others are fixed linear combinations of earlier ones (the
//! mass of a link moves with its parent's first moments). The base parameters
//! `β = θ_B + K θ_D` keep a maximal independent set `B` of columns and regroup the
//! dependent ones `D` onto them, so that `Y θ = Y_B β` for **every** `θ`
//! (Gautier 1991; Khalil and Dombre 2002, section 12.3).
//!
//! `B` and `K` are found numerically from the regressor stacked over random states: the
//! columns, scaled to unit norm, are scanned in order and one is kept when its component
//! orthogonal to the kept ones is above a tolerance (Gram-Schmidt with re-orthogonalisation,
//! i.e. QR with the column order fixed, which keeps the link order readable); then
//! `K = W_B⁺ W_D` by an SVD pseudo-inverse. The rank found is checked against the SVD's.

use fmc_kinematics::Chain;
use fmc_math::dense;
use nalgebra::{DMatrix, DVector};

use crate::estimate::DynamicsIdentError;
use crate::regressor::{FrictionTerms, RegressorData, joint_torque_regressor, parameter_names};
use fmc_signal::SplitMix64;

/// Relative size, after column scaling, below which a column's new direction counts as
/// dependent.
const RANK_TOLERANCE: f64 = 1e-7;

/// The base parameters of a chain with a friction model.
#[derive(Debug, Clone)]
pub struct BaseParameters {
    /// Number of full parameters `P`.
    full: usize,
    /// Indices (into `θ`) of the base columns, increasing.
    base: Vec<usize>,
    /// Indices of the dependent columns, increasing.
    dependent: Vec<usize>,
    /// `K`, `|B| × |D|`: `β = θ_B + K θ_D`.
    k: DMatrix<f64>,
    /// Names of the base parameters (the kept parameter, with `+ ...` when others are
    /// regrouped onto it).
    names: Vec<String>,
}

impl BaseParameters {
    /// Finds the base parameters of `chain` with the friction columns of `terms` from the
    /// regressor at `states` random states (joint values uniform within the limits, or
    /// `±π`; speeds in `±2` rad/s; accelerations in `±5` rad/s²), seeded by `seed`.
    ///
    /// # Errors
    /// [`DynamicsIdentError::Numeric`] if the SVD fails or the two rank estimates disagree.
    pub fn find(
        chain: &Chain,
        terms: FrictionTerms,
        states: usize,
        seed: u64,
    ) -> Result<BaseParameters, DynamicsIdentError> {
        let n = chain.dof();
        let mut data = RegressorData::new(chain, terms);
        let p = data.parameters();
        let states = states.max(2 * p / n + 10);
        let mut w = DMatrix::zeros(states * n, p);
        let mut rng = SplitMix64::new(seed);
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for s in 0..states {
            for i in 0..n {
                let (lo, hi) = chain.limits_of(i);
                q[i] = rng.uniform_in(lo.max(-std::f64::consts::PI), hi.min(std::f64::consts::PI));
                qd[i] = rng.uniform_in(-2.0, 2.0);
                qdd[i] = rng.uniform_in(-5.0, 5.0);
            }
            let y = joint_torque_regressor(chain, &mut data, &q, &qd, &qdd);
            w.view_mut((s * n, 0), (n, p)).copy_from(y);
        }
        let names = parameter_names(chain, &terms);
        Self::from_stacked(&w, &names)
    }

    /// The base parameters of a stacked regressor `w` whose columns are named `names`.
    ///
    /// # Errors
    /// [`DynamicsIdentError::Numeric`] if the SVD fails or the two rank estimates disagree.
    pub fn from_stacked(
        w: &DMatrix<f64>,
        names: &[String],
    ) -> Result<BaseParameters, DynamicsIdentError> {
        let p = w.ncols();
        let largest = w.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
        let mut kept: Vec<DVector<f64>> = Vec::new();
        let (mut base, mut dependent) = (Vec::new(), Vec::new());
        for j in 0..p {
            let norm = w.column(j).norm();
            if norm <= 1e-12 * largest {
                dependent.push(j);
                continue;
            }
            let mut r: DVector<f64> = w.column(j) / norm;
            for _ in 0..2 {
                for qv in &kept {
                    let d = qv.dot(&r);
                    r.axpy(-d, qv, 1.0);
                }
            }
            let rn = r.norm();
            if rn > RANK_TOLERANCE {
                kept.push(r / rn);
                base.push(j);
            } else {
                dependent.push(j);
            }
        }
        // Cross-check against the SVD of the column-scaled matrix.
        let mut scaled = w.clone();
        for (j, mut c) in scaled.column_iter_mut().enumerate() {
            let norm = w.column(j).norm();
            if norm > 1e-12 * largest {
                c /= norm;
            }
        }
        let s = dense::singular_values(&scaled)
            .map_err(|e| DynamicsIdentError::Numeric(e.to_string()))?;
        let svd_rank = s.iter().filter(|&&x| x > 1e-9 * s[0]).count();
        if svd_rank != base.len() {
            return Err(DynamicsIdentError::Numeric(format!(
                "base parameters: Gram-Schmidt kept {} columns but the SVD rank is {svd_rank}",
                base.len()
            )));
        }
        let wb = w.select_columns(&base);
        let wd = w.select_columns(&dependent);
        let pinv = dense::pseudo_inverse(&wb, 1e-13)
            .map_err(|e| DynamicsIdentError::Numeric(e.to_string()))?;
        let mut k = pinv * wd;
        for x in k.iter_mut() {
            if x.abs() < 1e-10 {
                *x = 0.0;
            }
        }
        let names = base
            .iter()
            .enumerate()
            .map(|(r, &b)| {
                let mut s = names[b].clone();
                for (c, &d) in dependent.iter().enumerate() {
                    let kv = k[(r, c)];
                    if kv != 0.0 {
                        s.push_str(&format!(
                            " {} {:.6}·{}",
                            if kv < 0.0 { '-' } else { '+' },
                            kv.abs(),
                            names[d]
                        ));
                    }
                }
                s
            })
            .collect();
        Ok(BaseParameters {
            full: p,
            base,
            dependent,
            k,
            names,
        })
    }

    /// Number of base parameters.
    pub fn len(&self) -> usize {
        self.base.len()
    }

    /// Whether there are no base parameters (a chain that nothing moves).
    pub fn is_empty(&self) -> bool {
        self.base.is_empty()
    }

    /// Number of full parameters.
    pub fn full(&self) -> usize {
        self.full
    }

    /// Indices of the base columns in the full parameter vector.
    pub fn base_columns(&self) -> &[usize] {
        &self.base
    }

    /// Indices of the regrouped (dependent) columns.
    pub fn dependent_columns(&self) -> &[usize] {
        &self.dependent
    }

    /// The regrouping matrix `K` of `β = θ_B + K θ_D`.
    pub fn regrouping(&self) -> &DMatrix<f64> {
        &self.k
    }

    /// The base parameters' names, each with what is regrouped onto it.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// `β = θ_B + K θ_D` of a full parameter vector.
    ///
    /// # Panics
    /// If `theta` does not have [`BaseParameters::full`] entries.
    pub fn project(&self, theta: &[f64]) -> DVector<f64> {
        assert_eq!(theta.len(), self.full, "one value per full parameter");
        let tb = DVector::from_iterator(self.base.len(), self.base.iter().map(|&i| theta[i]));
        let td = DVector::from_iterator(
            self.dependent.len(),
            self.dependent.iter().map(|&i| theta[i]),
        );
        tb + &self.k * td
    }

    /// The `|B| × P` matrix `Π` with `β = Π θ`.
    pub fn projection_matrix(&self) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.base.len(), self.full);
        for (r, &b) in self.base.iter().enumerate() {
            m[(r, b)] = 1.0;
            for (c, &d) in self.dependent.iter().enumerate() {
                m[(r, d)] = self.k[(r, c)];
            }
        }
        m
    }

    /// Copies the base columns of a full regressor `y` (`rows × P`) into `out`
    /// (`rows × |B|`, at row offset `row`). Allocates nothing.
    ///
    /// # Panics
    /// On a size mismatch.
    pub fn select_into(&self, y: &DMatrix<f64>, out: &mut DMatrix<f64>, row: usize) {
        assert_eq!(y.ncols(), self.full, "a full regressor");
        assert_eq!(
            out.ncols(),
            self.base.len(),
            "one output column per base parameter"
        );
        for (c, &b) in self.base.iter().enumerate() {
            for r in 0..y.nrows() {
                out[(row + r, c)] = y[(r, b)];
            }
        }
    }
}
