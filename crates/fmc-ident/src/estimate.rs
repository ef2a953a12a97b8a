//! Estimating the base parameters by weighted least squares, turning them into a robot
//! model, checking it physically and validating it on a held-out trajectory.
//!
//! With the base regressor stacked over `S` samples, `W β = y` (`S N` rows),
//!
//! 1. ordinary least squares `β₀ = argmin ‖W β − y‖`, residual `ρ = y − W β₀`;
//! 2. each joint's noise `σ_j² = ‖ρ_j‖² · N / (S N − r)` (Gautier 1997: the rows of joint
//!    `j` share one variance);
//! 3. weighted least squares `β̂ = argmin ‖Σ^{-1/2}(W β − y)‖`;
//! 4. its covariance by the heteroskedasticity- and autocorrelation-consistent (HAC)
//!    estimator of Newey and West (1987),
//!    `Cov(β̂) = A⁻¹ Ŝ A⁻¹ · S N / (S N − r)` with `A = Wᵀ Σ⁻¹ W` and `Ŝ` the
//!    Bartlett-weighted sum of the weighted residual scores' auto-covariances up to a lag
//!    `L` read from the residuals (see [`Estimate::covariance_lags`]), giving the standard
//!    deviations reported. The white-noise form `s² A⁻¹` would be right only for
//!    uncorrelated samples; low-passed torques sampled faster than the filter's bandwidth
//!    are correlated over a few samples, and it then reports standard deviations several
//!    times too small.
//!
//! The robot model: among all full parameter vectors with `Π θ = β̂` the one closest (in
//! the Euclidean norm) to the prior model's `θ₀`,
//! `θ̂ = θ₀ + Πᵀ (Π Πᵀ)⁻¹ (β̂ − Π θ₀)`. Its inverse dynamics equal `Y_B β̂` at every state,
//! since only `Π θ` enters them. Each link is then checked for positive mass and a
//! positive semi-definite pseudo-inertia. When a link fails,
//! [`physically_consistent_parameters`] moves `θ̂` within the same affine set
//! `{θ : Π θ = β̂}` onto the physical links (Dykstra's alternating projections between the
//! affine set and each link's cone of positive semi-definite pseudo-inertias), so the
//! inverse dynamics stay `Y_B β̂`.

use fmc_dynamics::{DynamicsData, Friction, rnea};
use fmc_kinematics::Chain;
use fmc_math::dense;
use fmc_model::RobotModel;
use nalgebra::{DMatrix, DVector, Matrix4, SMatrix, SymmetricEigen};

use crate::base::BaseParameters;
use crate::excitation::FourierTrajectory;
use crate::regressor::{
    FrictionTerms, LINK_PARAMETERS, RegressorData, chain_parameters, joint_torque_regressor,
    link_from_parameters, physical_inconsistency, pseudo_inertia,
};

/// Errors of the arm's dynamic identification.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsIdentError {
    /// A decomposition failed or disagreed with another.
    #[error("numerical failure: {0}")]
    Numeric(String),
    /// No usable excitation trajectory.
    #[error("excitation: {0}")]
    Excitation(String),
    /// The data cannot be used (too few samples, wrong columns).
    #[error("data: {0}")]
    Data(String),
    /// The identified model is not physical or not a valid robot model.
    #[error("identified model: {0}")]
    Model(String),
    /// A setting of the procedure is out of its range; nothing was run.
    #[error("options: {0}")]
    Options(#[from] crate::SettingError),
    /// A recorded run leaves nothing to hold out of the fit.
    #[error("too short to hold out a part")]
    HoldOutTooShort,
    /// A step of [`crate::identify_dynamics`] failed.
    #[error("{step}: {source}")]
    Step {
        /// The step (or the recorded run's name).
        step: String,
        /// Its error.
        #[source]
        source: Box<DynamicsIdentError>,
    },
    /// An output file could not be written (nothing of it was).
    #[error("writing {}: {source}", path.display())]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// Samples of joint positions, velocities, accelerations and torques (sample-major,
/// `N` values per sample each).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    /// Joints per sample.
    pub n: usize,
    /// Joint values, rad.
    pub q: Vec<f64>,
    /// Joint speeds, rad/s.
    pub qd: Vec<f64>,
    /// Joint accelerations, rad/s².
    pub qdd: Vec<f64>,
    /// Joint torques, N·m.
    pub tau: Vec<f64>,
}

impl Dataset {
    /// An empty dataset for `n` joints.
    pub fn new(n: usize) -> Dataset {
        Dataset {
            n,
            ..Dataset::default()
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.q.len() / self.n.max(1)
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Appends a sample.
    ///
    /// # Panics
    /// If a slice does not have `n` values.
    pub fn push(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], tau: &[f64]) {
        let n = self.n;
        assert!(q.len() == n && qd.len() == n && qdd.len() == n && tau.len() == n);
        self.q.extend_from_slice(q);
        self.qd.extend_from_slice(qd);
        self.qdd.extend_from_slice(qdd);
        self.tau.extend_from_slice(tau);
    }

    /// Sample `k`'s `(q, q̇, q̈, τ)`.
    pub fn sample(&self, k: usize) -> (&[f64], &[f64], &[f64], &[f64]) {
        let r = k * self.n..(k + 1) * self.n;
        (
            &self.q[r.clone()],
            &self.qd[r.clone()],
            &self.qdd[r.clone()],
            &self.tau[r],
        )
    }

    /// Samples of `trajectory` at `count` evenly spaced times over `duration` with the
    /// torques of `model` (RNEA plus each joint's friction): exact data.
    pub fn from_model(
        model: &IdentifiedArm,
        trajectory: &FourierTrajectory,
        duration: f64,
        count: usize,
    ) -> Dataset {
        let n = trajectory.dof();
        let mut data = Dataset::new(n);
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut tau = vec![0.0; n];
        let mut dynamics = DynamicsData::new(&model.chain);
        for k in 0..count {
            let t = duration * k as f64 / count as f64;
            trajectory.evaluate(t, &mut q, &mut qd, &mut qdd);
            model.torques(&mut dynamics, &q, &qd, &qdd, &mut tau);
            data.push(&q, &qd, &qdd, &tau);
        }
        data
    }
}

/// A rigid-body chain with a friction model per joint: what the identification
/// produces and what it is compared against.
#[derive(Debug, Clone)]
pub struct IdentifiedArm {
    /// The robot model (links hold the identified inertial parameters).
    pub model: RobotModel,
    /// The chain of `model`.
    pub chain: Chain,
    /// One friction model per joint.
    pub friction: Vec<Friction>,
}

impl IdentifiedArm {
    /// An arm of a model and its friction.
    pub fn new(model: RobotModel, friction: Vec<Friction>) -> IdentifiedArm {
        let chain = Chain::from_model(&model);
        IdentifiedArm {
            model,
            chain,
            friction,
        }
    }

    /// Joint torques (RNEA plus friction) into `tau`.
    pub fn torques(
        &self,
        dynamics: &mut DynamicsData,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &mut [f64],
    ) {
        let r = rnea(&self.chain, dynamics, q, qd, qdd);
        for i in 0..tau.len() {
            tau[i] = r[i] + self.friction[i].torque(qd[i]);
        }
    }
}

/// The estimate of the base parameters.
#[derive(Debug, Clone)]
pub struct Estimate {
    /// `β̂`, one per base parameter.
    pub beta: DVector<f64>,
    /// Standard deviation of each `β̂` entry.
    pub std_dev: DVector<f64>,
    /// The noise standard deviation estimated for each joint's torque, N·m.
    pub joint_sigma: Vec<f64>,
    /// 2-norm condition number of the stacked base regressor.
    pub condition_number: f64,
    /// RMS of each joint's residual after the weighted fit, N·m.
    pub residual_rms: Vec<f64>,
    /// Samples used.
    pub samples: usize,
    /// Lags of the residuals' autocorrelation the covariance accounts for (the
    /// Newey–West bandwidth `L`, see [`estimate`]).
    pub covariance_lags: usize,
}

/// The stacked base regressor and torque vector of a dataset.
pub fn stack(
    chain: &Chain,
    base: &BaseParameters,
    terms: FrictionTerms,
    data: &Dataset,
) -> (DMatrix<f64>, DVector<f64>) {
    let n = chain.dof();
    let s = data.len();
    let mut reg = RegressorData::new(chain, terms);
    let mut w = DMatrix::zeros(s * n, base.len());
    let mut y = DVector::zeros(s * n);
    for k in 0..s {
        let (q, qd, qdd, tau) = data.sample(k);
        let yk = joint_torque_regressor(chain, &mut reg, q, qd, qdd);
        base.select_into(yk, &mut w, k * n);
        for i in 0..n {
            y[k * n + i] = tau[i];
        }
    }
    (w, y)
}

fn numeric(e: fmc_math::LinalgError) -> DynamicsIdentError {
    DynamicsIdentError::Numeric(e.to_string())
}

/// Weighted least-squares estimate of the base parameters (see the module documentation).
///
/// # Errors
/// [`DynamicsIdentError::Data`] with fewer equations than parameters or a dataset of another
/// DOF; [`DynamicsIdentError::Numeric`] if the regressor is rank deficient on the data.
pub fn estimate(
    chain: &Chain,
    base: &BaseParameters,
    terms: FrictionTerms,
    data: &Dataset,
) -> Result<Estimate, DynamicsIdentError> {
    let n = chain.dof();
    if data.n != n {
        return Err(DynamicsIdentError::Data(format!(
            "the data has {} joints, the robot {n}",
            data.n
        )));
    }
    let r = base.len();
    let s = data.len();
    if s * n <= r {
        return Err(DynamicsIdentError::Data(format!(
            "{s} samples give {} equations for {r} base parameters",
            s * n
        )));
    }
    let (w, y) = stack(chain, base, terms, data);
    let condition_number = dense::condition_number(&w).map_err(numeric)?;
    let beta0 = dense::least_squares(&w, &y).map_err(numeric)?;
    let rho = &y - &w * &beta0;
    let dof = (s * n - r) as f64;
    let scale: Vec<f64> = (0..n)
        .map(|i| ((0..s).map(|k| y[k * n + i].powi(2)).sum::<f64>() / s as f64).sqrt())
        .collect();
    let joint_sigma: Vec<f64> = (0..n)
        .map(|i| {
            let ss: f64 = (0..s).map(|k| rho[k * n + i].powi(2)).sum();
            (ss * n as f64 / dof).sqrt()
        })
        .collect();
    // A floor keeps exact data (zero residual) well posed: the weights then only matter
    // to rounding.
    let floor: Vec<f64> = (0..n)
        .map(|i| joint_sigma[i].max(1e-9 * scale[i]).max(1e-300))
        .collect();
    let mut ww = w.clone();
    let mut yw = y.clone();
    for k in 0..s {
        for i in 0..n {
            let row = k * n + i;
            let f = 1.0 / floor[i];
            ww.row_mut(row).scale_mut(f);
            yw[row] *= f;
        }
    }
    let beta = dense::least_squares(&ww, &yw).map_err(numeric)?;
    let rw = &yw - &ww * &beta;
    let info_inv = dense::pseudo_inverse(&(ww.transpose() * &ww), 1e-15).map_err(numeric)?;
    let (scores, covariance_lags) = autocorrelation_consistent_scores(&ww, &rw, n);
    let cov = &info_inv * scores * &info_inv * ((s * n) as f64 / dof);
    let std_dev = DVector::from_iterator(r, (0..r).map(|j| cov[(j, j)].max(0.0).sqrt()));
    let res = &y - &w * &beta;
    let residual_rms = (0..n)
        .map(|i| ((0..s).map(|k| res[k * n + i].powi(2)).sum::<f64>() / s as f64).sqrt())
        .collect();
    Ok(Estimate {
        beta,
        std_dev,
        joint_sigma,
        condition_number,
        residual_rms,
        samples: s,
        covariance_lags,
    })
}

/// The Newey–West (1987) estimate `Ŝ = Γ₀ + Σ_{l=1..L} (1 − l/(L+1)) (Γ_l + Γ_lᵀ)` of the
/// covariance of the weighted least-squares scores, `Γ_l = Σ_k g_k g_{k+l}ᵀ` with
/// `g_k = Σ_i x_{ki} r_{ki}` the score of sample `k` (its `n` weighted rows `x_{ki}` and
/// residuals `r_{ki}`), and the lag `L` it used.
///
/// The lag is the larger of Newey and West's (1994) rule `⌈4 (S/100)^{2/9}⌉` and four
/// times the correlation length of the residuals (the first lag at which their
/// autocorrelation, pooled over the joints, falls below 0.1), at most `S/4`: filtered
/// torques sampled faster than the filter's bandwidth are correlated over a few samples,
/// and the Bartlett weights then still count those lags at 80 % or more.
fn autocorrelation_consistent_scores(
    ww: &DMatrix<f64>,
    rw: &DVector<f64>,
    n: usize,
) -> (DMatrix<f64>, usize) {
    let r = ww.ncols();
    let s = rw.len() / n;
    let mut g = DMatrix::zeros(s, r);
    for k in 0..s {
        for i in 0..n {
            let row = k * n + i;
            let e = rw[row];
            for j in 0..r {
                g[(k, j)] += ww[(row, j)] * e;
            }
        }
    }
    let energy = rw.norm_squared().max(f64::MIN_POSITIVE);
    let autocorrelation =
        |l: usize| -> f64 { (0..(s - l) * n).map(|m| rw[m] * rw[m + l * n]).sum::<f64>() / energy };
    let max_lag = (s / 4).max(1);
    let correlation_length = (1..max_lag)
        .find(|&l| autocorrelation(l) < 0.1)
        .unwrap_or(max_lag);
    let rule = (4.0 * (s as f64 / 100.0).powf(2.0 / 9.0)).ceil() as usize;
    let lags = rule.max(4 * correlation_length).min(max_lag);
    let mut scores = g.transpose() * &g;
    for l in 1..=lags.min(s.saturating_sub(1)) {
        let w = 1.0 - l as f64 / (lags as f64 + 1.0);
        let gamma = g.rows(0, s - l).transpose() * g.rows(l, s - l);
        scores += (&gamma + gamma.transpose()) * w;
    }
    (scores, lags)
}

/// The full parameters closest to the prior's with the base parameters `beta`, in the
/// metric that scales each link's parameters by its prior mass `m₀` (mass by `m₀`,
/// first moments by `0.1 m · m₀`, inertias by `(0.1 m)² · m₀`; friction by 1):
/// `θ̂ = θ₀ + D² Πᵀ (Π D² Πᵀ)⁻¹ (β̂ − Π θ₀)`.
///
/// # Errors
/// [`DynamicsIdentError::Numeric`] if `Π D² Πᵀ` cannot be factored (it is positive
/// definite, since `Π` contains the identity on the base columns).
pub fn closest_full_parameters(
    base: &BaseParameters,
    prior: &[f64],
    links: usize,
    beta: &DVector<f64>,
) -> Result<DVector<f64>, DynamicsIdentError> {
    let pi = base.projection_matrix();
    let p = prior.len();
    let d2 = DVector::from_iterator(
        p,
        (0..p).map(|k| {
            let link = k / LINK_PARAMETERS;
            let scale = if link < links {
                let m0 = prior[link * LINK_PARAMETERS].abs().max(0.1);
                match k % LINK_PARAMETERS {
                    0 => m0,
                    1..=3 => 0.1 * m0,
                    _ => 0.01 * m0,
                }
            } else {
                1.0
            };
            scale * scale
        }),
    );
    let theta0 = DVector::from_column_slice(prior);
    let gap = beta - &pi * &theta0;
    let pd = DMatrix::from_fn(pi.nrows(), p, |r, c| pi[(r, c)] * d2[c]);
    let ppt = &pd * pi.transpose();
    let chol = ppt
        .cholesky()
        .ok_or_else(|| DynamicsIdentError::Numeric("Π D² Πᵀ is not positive definite".into()))?;
    Ok(theta0 + pd.transpose() * chol.solve(&gap))
}

/// Settings of [`physically_consistent_parameters`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompletionOptions {
    /// Largest number of projection rounds before giving up.
    pub max_iterations: usize,
    /// Each link's scaled pseudo-inertia `J̃` (see [`physically_consistent_parameters`]) is
    /// projected onto `J̃ ⪰ margin · 1`, so the result is strictly inside the physical
    /// cone (positive mass, positive definite inertia) and the iteration ends after
    /// finitely many rounds; a round ends the search when every link has
    /// `λ_min(J̃) ≥ margin / 2`.
    pub margin: f64,
    /// Length `r` scaling first moments and inertias in the metric, m.
    pub length_scale_m: f64,
}

impl Default for CompletionOptions {
    fn default() -> CompletionOptions {
        CompletionOptions {
            max_iterations: 20_000,
            margin: 1e-6,
            length_scale_m: 0.1,
        }
    }
}

/// A physically consistent full parameter vector with given base parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Completion {
    /// The full parameters (links, then friction).
    pub theta: DVector<f64>,
    /// Projection rounds taken (0 when the start was already consistent).
    pub iterations: usize,
    /// `max_k |(Π θ − β̂)_k| / max(|β̂_k|, 1)`: how far the base parameters moved.
    pub base_change: f64,
    /// The links (0-based) whose parameters the projection changed.
    pub changed_links: Vec<usize>,
    /// The distance from the start in the metric of the projection (dimensionless).
    pub distance: f64,
}

/// `J̃ = S J S / m₀` with `S = diag(1/r, 1/r, 1/r, 1)`: the pseudo-inertia made
/// dimensionless by the prior mass and the length scale (a congruence, so `J̃ ⪰ 0`
/// exactly when `J ⪰ 0`).
fn scaled_pseudo_inertia(p: &[f64], m0: f64, r: f64) -> Matrix4<f64> {
    let s = [1.0 / r, 1.0 / r, 1.0 / r, 1.0];
    let j = pseudo_inertia(p);
    Matrix4::from_fn(|a, b| j[(a, b)] * s[a] * s[b] / m0)
}

/// The inverse of [`scaled_pseudo_inertia`] (of a symmetric `J̃`).
fn parameters_of_scaled(jt: &Matrix4<f64>, m0: f64, r: f64, out: &mut [f64]) {
    let s = [r, r, r, 1.0];
    let j = Matrix4::from_fn(|a, b| jt[(a, b)] * s[a] * s[b] * m0);
    let sigma = j.fixed_view::<3, 3>(0, 0);
    let tr = sigma.trace();
    out[0] = j[(3, 3)];
    out[1] = j[(0, 3)];
    out[2] = j[(1, 3)];
    out[3] = j[(2, 3)];
    // I = tr(Σ) 1 − Σ.
    out[4] = tr - sigma[(0, 0)];
    out[5] = -sigma[(0, 1)];
    out[6] = tr - sigma[(1, 1)];
    out[7] = -sigma[(0, 2)];
    out[8] = -sigma[(1, 2)];
    out[9] = tr - sigma[(2, 2)];
}

/// The prior mass of link `j` used as its scale, kg.
fn prior_mass_scale(prior: &[f64], j: usize) -> f64 {
    prior[j * LINK_PARAMETERS].abs().max(0.1)
}

/// A physically consistent full parameter vector with the base parameters `beta`: among
/// `{θ : Π θ = β̂}`, a point where every link's pseudo-inertia is positive semi-definite
/// (mass > 0), found from `start` (normally [`closest_full_parameters`]) by Dykstra's
/// alternating projections (Boyle and Dykstra 1986) between
///
/// * the affine set, `x ← y + G⁻¹ Πᵀ (Π G⁻¹ Πᵀ)⁻¹ (β̂ − Π y)` (the least-norm correction, in
///   the null space of nothing but `Π`), and
/// * the product of the links' cones `J̃_j ⪰ margin · 1`, by clipping the eigenvalues of
///   each link's scaled pseudo-inertia `J̃_j = S J_j S / m₀_j` (`S = diag(1/r, 1/r, 1/r, 1)`,
///   `m₀_j` link `j`'s mass in `prior`, at least 0.1 kg) and mapping it back to the ten
///   parameters; friction coefficients are not constrained.
///
/// Both projections are orthogonal in one metric, `‖θ‖²_G = Σ_j ‖J̃_j(θ_j)‖²_F + ‖θ_f‖²`, so
/// the iteration converges (to the consistent point nearest `start` in that metric) when
/// one exists. The search stops at the first round whose affine iterate is consistent
/// with every `λ_min(J̃_j) ≥ margin / 2`: it lies on the affine set to rounding, so its
/// inverse dynamics are `Y_B β̂`. A `start` that is already consistent is returned as it is.
///
/// # Errors
/// [`DynamicsIdentError::Model`] when no round is consistent within
/// `options.max_iterations` (the base parameters are probably not those of any body: e.g.
/// a link's mass and first moments estimated impossibly), naming the worst link;
/// [`DynamicsIdentError::Numeric`] if `Π G⁻¹ Πᵀ` cannot be factored.
///
/// # Panics
/// If `start` or `prior` do not have [`BaseParameters::full`] entries or `links` is more
/// than `start` holds.
pub fn physically_consistent_parameters(
    base: &BaseParameters,
    prior: &[f64],
    links: usize,
    beta: &DVector<f64>,
    start: &DVector<f64>,
    options: &CompletionOptions,
) -> Result<Completion, DynamicsIdentError> {
    let p = base.full();
    assert!(start.len() == p && prior.len() == p && links * LINK_PARAMETERS <= p);
    let pi = base.projection_matrix();
    let base_change = |theta: &DVector<f64>| {
        let d = &pi * theta - beta;
        (0..d.len())
            .map(|k| d[k].abs() / beta[k].abs().max(1.0))
            .fold(0.0, f64::max)
    };
    if inconsistent_links(start.as_slice(), links).is_empty() {
        return Ok(Completion {
            theta: start.clone(),
            iterations: 0,
            base_change: base_change(start),
            changed_links: Vec::new(),
            distance: 0.0,
        });
    }
    let r = options.length_scale_m;
    let margin = options.margin;
    // G⁻¹, block diagonal: each link's Gram matrix of the map θ_j ↦ J̃_j, friction 1.
    let mut g_inv = DMatrix::<f64>::identity(p, p);
    let mut gram = Vec::with_capacity(links);
    for j in 0..links {
        let m0 = prior_mass_scale(prior, j);
        let basis: Vec<Matrix4<f64>> = (0..LINK_PARAMETERS)
            .map(|a| {
                let mut e = [0.0; LINK_PARAMETERS];
                e[a] = 1.0;
                scaled_pseudo_inertia(&e, m0, r)
            })
            .collect();
        let g = SMatrix::<f64, LINK_PARAMETERS, LINK_PARAMETERS>::from_fn(|a, b| {
            basis[a].component_mul(&basis[b]).sum()
        });
        let inv = g.try_inverse().ok_or_else(|| {
            DynamicsIdentError::Numeric("the pseudo-inertia metric is singular".into())
        })?;
        g_inv
            .view_mut((j * LINK_PARAMETERS, j * LINK_PARAMETERS), (10, 10))
            .copy_from(&inv);
        gram.push(g);
    }
    let gpt = &g_inv * pi.transpose();
    let chol = (&pi * &gpt)
        .cholesky()
        .ok_or_else(|| DynamicsIdentError::Numeric("Π G⁻¹ Πᵀ is not positive definite".into()))?;
    let affine = |y: &DVector<f64>| -> DVector<f64> { y + &gpt * chol.solve(&(beta - &pi * y)) };
    let min_eig = |theta: &DVector<f64>, j: usize| -> f64 {
        let blk = &theta.as_slice()[j * LINK_PARAMETERS..(j + 1) * LINK_PARAMETERS];
        scaled_pseudo_inertia(blk, prior_mass_scale(prior, j), r)
            .symmetric_eigenvalues()
            .min()
    };
    let mut x = start.clone();
    let mut increment = DVector::<f64>::zeros(p);
    let mut z = DVector::<f64>::zeros(p);
    for iteration in 1..=options.max_iterations {
        // Cone step (with Dykstra's increment), link by link.
        z.copy_from(&x);
        z += &increment;
        let mut y = z.clone();
        for j in 0..links {
            let m0 = prior_mass_scale(prior, j);
            let range = j * LINK_PARAMETERS..(j + 1) * LINK_PARAMETERS;
            let jt = scaled_pseudo_inertia(&z.as_slice()[range.clone()], m0, r);
            let eig = SymmetricEigen::new(jt);
            if eig.eigenvalues.min() >= margin {
                continue;
            }
            let clipped = eig.eigenvalues.map(|l| l.max(margin));
            let back =
                eig.eigenvectors * Matrix4::from_diagonal(&clipped) * eig.eigenvectors.transpose();
            let back = (back + back.transpose()) * 0.5;
            parameters_of_scaled(&back, m0, r, &mut y.as_mut_slice()[range]);
        }
        increment = &z - &y;
        // Affine step (Dykstra needs no increment for an affine set).
        x = affine(&y);
        let done = (0..links).all(|j| min_eig(&x, j) >= 0.5 * margin)
            && inconsistent_links(x.as_slice(), links).is_empty();
        if done {
            let dx = &x - start;
            let mut distance = 0.0;
            let mut changed_links = Vec::new();
            for (j, g) in gram.iter().enumerate() {
                let d = dx.rows(j * LINK_PARAMETERS, LINK_PARAMETERS).into_owned();
                distance += (d.transpose() * g * &d)[(0, 0)];
                let scale = start
                    .rows(j * LINK_PARAMETERS, LINK_PARAMETERS)
                    .amax()
                    .max(f64::MIN_POSITIVE);
                if d.amax() > 1e-12 * scale {
                    changed_links.push(j);
                }
            }
            distance += dx
                .rows(links * LINK_PARAMETERS, p - links * LINK_PARAMETERS)
                .norm_squared();
            return Ok(Completion {
                base_change: base_change(&x),
                theta: x,
                iterations: iteration,
                changed_links,
                distance: distance.sqrt(),
            });
        }
    }
    let (worst, worst_eig) = (0..links)
        .map(|j| (j, min_eig(&x, j)))
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    Err(DynamicsIdentError::Model(format!(
        "no physically consistent full parameters found with these base parameters in {} \
         projection rounds (link {} still has a scaled pseudo-inertia eigenvalue {worst_eig:.3e}); \
         the base parameters are probably not those of any body: excite more or fit longer",
        options.max_iterations,
        worst + 1
    )))
}

/// The physical-consistency check of every link of a full parameter vector: for each
/// link whose parameters are not those of a body, its index and why.
pub fn inconsistent_links(theta: &[f64], n: usize) -> Vec<(usize, String)> {
    (0..n)
        .filter_map(|j| {
            physical_inconsistency(&theta[j * LINK_PARAMETERS..(j + 1) * LINK_PARAMETERS], 1e-9)
                .map(|why| (j, why))
        })
        .collect()
}

/// The identified arm of a full parameter vector on the prior model's geometry.
///
/// # Errors
/// [`DynamicsIdentError::Model`] when a link is not physical (non-positive mass, pseudo-inertia
/// not positive semi-definite), a friction coefficient is negative, or the model does
/// not validate.
pub fn realise(
    prior: &RobotModel,
    terms: FrictionTerms,
    theta: &[f64],
) -> Result<IdentifiedArm, DynamicsIdentError> {
    let n = prior.dof();
    let bad = inconsistent_links(theta, n);
    if let Some((j, why)) = bad.first() {
        return Err(DynamicsIdentError::Model(format!(
            "link {} ({}) is not physically consistent: {why}",
            j + 1,
            prior.links[*j].name
        )));
    }
    let mut model = prior.clone();
    for (j, link) in model.links.iter_mut().enumerate() {
        *link = link_from_parameters(
            &link.name,
            &theta[j * LINK_PARAMETERS..(j + 1) * LINK_PARAMETERS],
        );
    }
    model.validate().map_err(|e| {
        DynamicsIdentError::Model(format!("the identified model does not validate: {e}"))
    })?;
    let nf = terms.count();
    let off = n * LINK_PARAMETERS;
    let friction = (0..n)
        .map(|i| {
            terms
                .friction(&theta[off + i * nf..off + (i + 1) * nf])
                .map_err(|e| DynamicsIdentError::Model(format!("joint {} friction: {e}", i + 1)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(IdentifiedArm::new(model, friction))
}

/// [`realise`] without the physical-consistency check and model validation: the arm's
/// rigid-body inverse dynamics are still exactly those of `theta`; negative friction
/// coefficients are clamped to zero.
///
/// # Errors
/// [`DynamicsIdentError::Model`] for a negative friction coefficient.
pub fn realise_unchecked(
    prior: &RobotModel,
    terms: FrictionTerms,
    theta: &[f64],
) -> Result<IdentifiedArm, DynamicsIdentError> {
    let n = prior.dof();
    let mut model = prior.clone();
    for (j, link) in model.links.iter_mut().enumerate() {
        *link = link_from_parameters(
            &link.name,
            &theta[j * LINK_PARAMETERS..(j + 1) * LINK_PARAMETERS],
        );
    }
    let nf = terms.count();
    let off = n * LINK_PARAMETERS;
    let friction = (0..n)
        .map(|i| {
            terms
                .friction(
                    &theta[off + i * nf..off + (i + 1) * nf]
                        .iter()
                        .map(|c| c.max(0.0))
                        .collect::<Vec<f64>>(),
                )
                .map_err(|e| DynamicsIdentError::Model(format!("joint {} friction: {e}", i + 1)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(IdentifiedArm::new(model, friction))
}

/// The whole fit: estimate, closest full parameters to `prior` (with `prior_friction`,
/// `terms.count()` per joint), made physically consistent when needed, the identified arm.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The base parameters used.
    pub base: BaseParameters,
    /// The estimate.
    pub estimate: Estimate,
    /// The full parameters closest to the prior ([`closest_full_parameters`]).
    pub closest: DVector<f64>,
    /// Links of [`Identification::closest`] that fail the physical-consistency check.
    pub closest_inconsistent: Vec<(usize, String)>,
    /// The projection onto the physical links, when `closest` was not physical and it
    /// succeeded.
    pub completion: Option<Completion>,
    /// Why the projection failed, when it did.
    pub completion_error: Option<String>,
    /// The full parameters of the identified arm (the completion's, or `closest`).
    pub theta: DVector<f64>,
    /// The identified arm (its links are [`Identification::theta`] as they are, even when
    /// [`Identification::inconsistent`] lists some; a negative friction coefficient is
    /// clamped to zero in it, as [`realise_unchecked`] does).
    pub arm: IdentifiedArm,
    /// Links of `theta` that fail the physical-consistency check, with why (empty when the
    /// model is a physical one and a valid robot file).
    pub inconsistent: Vec<(usize, String)>,
}

/// Runs [`estimate`], [`closest_full_parameters`], [`physically_consistent_parameters`]
/// (default options, only when the closest parameters are not physical) and [`realise`]:
/// [`identify_with`] and [`CompletionOptions::default`]. The whole procedure (excitation,
/// run, hold-out check, files) is [`crate::identify_dynamics`].
///
/// # Errors
/// Those of the steps; a failed projection is not an error (it is reported in
/// [`Identification::completion_error`] and the closest parameters are kept).
pub fn identify(
    prior: &RobotModel,
    prior_friction: &[f64],
    base: BaseParameters,
    terms: FrictionTerms,
    data: &Dataset,
) -> Result<Identification, DynamicsIdentError> {
    identify_with(
        prior,
        prior_friction,
        base,
        terms,
        data,
        &CompletionOptions::default(),
    )
}

/// [`identify`] with the completion's `options`.
///
/// # Errors
/// As [`identify`].
pub fn identify_with(
    prior: &RobotModel,
    prior_friction: &[f64],
    base: BaseParameters,
    terms: FrictionTerms,
    data: &Dataset,
    options: &CompletionOptions,
) -> Result<Identification, DynamicsIdentError> {
    let chain = Chain::from_model(prior);
    let n = chain.dof();
    let estimate = estimate(&chain, &base, terms, data)?;
    let theta0 = chain_parameters(&chain, &terms, prior_friction);
    let closest = closest_full_parameters(&base, &theta0, n, &estimate.beta)?;
    let closest_inconsistent = inconsistent_links(closest.as_slice(), n);
    let (mut completion, mut completion_error) = (None, None);
    let theta = if closest_inconsistent.is_empty() {
        closest.clone()
    } else {
        match physically_consistent_parameters(&base, &theta0, n, &estimate.beta, &closest, options)
        {
            Ok(c) => {
                let t = c.theta.clone();
                completion = Some(c);
                t
            }
            Err(e) => {
                completion_error = Some(e.to_string());
                closest.clone()
            }
        }
    };
    let inconsistent = inconsistent_links(theta.as_slice(), n);
    let off = n * LINK_PARAMETERS;
    let negative_friction = theta.as_slice()[off..].iter().any(|&c| c < 0.0);
    let arm = if inconsistent.is_empty() && !negative_friction {
        realise(prior, terms, theta.as_slice())?
    } else {
        realise_unchecked(prior, terms, theta.as_slice())?
    };
    Ok(Identification {
        base,
        estimate,
        closest,
        closest_inconsistent,
        completion,
        completion_error,
        theta,
        arm,
        inconsistent,
    })
}

/// The torque error of `model` against `reference` on a trajectory (serialized with a
/// unit in each key: `relative_rms`, `relative_rms_per_joint`, `max_abs_error_Nm`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Validation {
    /// `‖τ_model − τ_ref‖_RMS / ‖τ_ref‖_RMS` over all joints and samples.
    pub relative_rms: f64,
    /// The same ratio joint by joint.
    #[serde(rename = "relative_rms_per_joint")]
    pub joint_relative_rms: Vec<f64>,
    /// Largest absolute torque difference, N·m.
    #[serde(rename = "max_abs_error_Nm")]
    pub max_abs: f64,
}

/// Compares two arms' torques over `count` samples of `trajectory` spanning `duration`.
pub fn validate(
    model: &IdentifiedArm,
    reference: &IdentifiedArm,
    trajectory: &FourierTrajectory,
    duration: f64,
    count: usize,
) -> Validation {
    let want = Dataset::from_model(reference, trajectory, duration, count);
    compare_torques(model, &want)
}

/// Compares an arm's torques with a dataset's (measured or reference) torques.
pub fn compare_torques(model: &IdentifiedArm, data: &Dataset) -> Validation {
    let n = data.n;
    let mut dynamics = DynamicsData::new(&model.chain);
    let mut tau = vec![0.0; n];
    let (mut err, mut refs) = (vec![0.0; n], vec![0.0; n]);
    let mut max_abs = 0.0_f64;
    for k in 0..data.len() {
        let (q, qd, qdd, want) = data.sample(k);
        model.torques(&mut dynamics, q, qd, qdd, &mut tau);
        for i in 0..n {
            let e = tau[i] - want[i];
            err[i] += e * e;
            refs[i] += want[i] * want[i];
            max_abs = max_abs.max(e.abs());
        }
    }
    let total = (err.iter().sum::<f64>() / refs.iter().sum::<f64>().max(f64::MIN_POSITIVE)).sqrt();
    Validation {
        relative_rms: total,
        joint_relative_rms: err
            .iter()
            .zip(&refs)
            .map(|(e, r)| (e / r.max(f64::MIN_POSITIVE)).sqrt())
            .collect(),
        max_abs,
    }
}
