//! Numerical inverse kinematics by damped least squares.

use fmc_math::Pose;
use fmc_math::linalg::damped_least_squares;
use fmc_signal::SplitMix64;
use nalgebra::{DVector, Vector6};

use crate::chain::Chain;
use crate::data::ChainData;
use crate::error::IkError;
use crate::jacobian::compute_jacobian;

/// Settings of [`solve_ik`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Position tolerance of the tool origin, m.
    pub position_tolerance: f64,
    /// Orientation tolerance (angle of the residual rotation), rad.
    pub orientation_tolerance: f64,
    /// Upper bound of the damping factor λ. The damping used in a step is
    /// `min(max_damping, ‖e‖)`, so it vanishes as the error does (quadratic convergence
    /// near the solution) and bounds the step near singularities.
    pub max_damping: f64,
    /// Largest joint step per iteration (2-norm, rad or m); longer steps are scaled down.
    pub max_step: f64,
    /// Diagonal of the inverse joint weighting `W⁻¹` (eq. 5-18): a joint with a larger
    /// entry takes more of the motion. `None` weighs all joints equally.
    pub joint_weights: Option<DVector<f64>>,
    /// Further attempts from pseudo-random seeds within the joint limits when an attempt
    /// stalls (local minimum, limit lock).
    pub restarts: usize,
    /// Seed of the pseudo-random restarts ([`fmc_signal::SplitMix64`]; the solver is
    /// deterministic for a given seed).
    pub random_seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 100,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            max_damping: 0.1,
            max_step: 0.5,
            joint_weights: None,
            restarts: 30,
            random_seed: 0x5eed_f00d,
        }
    }
}

/// A converged inverse-kinematics solution.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values, within the joint limits.
    pub q: DVector<f64>,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Attempts made (1 when the given seed converged).
    pub attempts: usize,
    /// Remaining distance of the tool origin from the target, m.
    pub position_error: f64,
    /// Remaining rotation angle between tool and target orientation, rad.
    pub orientation_error: f64,
}

/// The residual after one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkResidual {
    /// Distance of the tool origin from the target before the step, m.
    pub position_error: f64,
    /// Rotation angle between tool and target before the step, rad.
    pub orientation_error: f64,
}

fn residual(e: &Vector6<f64>) -> IkResidual {
    IkResidual {
        position_error: e.fixed_rows::<3>(0).norm(),
        orientation_error: e.fixed_rows::<3>(3).norm(),
    }
}

/// One damped-least-squares step toward `target` (the pose of the tool frame in the base
/// frame), updating `q` in place and returning the residual *before* the step.
///
/// `Δq = W⁻¹Jᵀ(J W⁻¹Jᵀ + λ²I)⁻¹ e` with `e` the pose error ([`Pose::error_to`]) and `J`
/// the tool Jacobian; the step is limited to [`IkOptions::max_step`], joints that sit on a
/// limit and would be pushed past it are frozen for the step, and the result is clamped
/// to the limits. Allocates nothing.
///
/// # Panics
/// If `q` or `data` does not match the chain.
pub fn ik_step(
    chain: &Chain,
    data: &mut ChainData,
    q: &mut [f64],
    target: &Pose,
    options: &IkOptions,
) -> Result<IkResidual, IkError> {
    let n = chain.dof();
    compute_jacobian(chain, data, q);
    let e = data.tool.error_to(target);
    let res = residual(&e);
    let lambda = options.max_damping.min(e.norm());
    // Joint weights, with joints blocked at a limit frozen (tiny weight).
    for i in 0..n {
        data.w_eff[i] = options.joint_weights.as_ref().map_or(1.0, |w| w[i]);
    }
    for _pass in 0..2 {
        damped_least_squares(&data.jacobian, Some(&data.w_eff), &e, lambda, &mut data.dq)
            .map_err(|_| IkError::NumericalFailure)?;
        let mut frozen_any = false;
        for i in 0..n {
            let (lo, hi) = chain.limits_of(i);
            let blocked = (q[i] <= lo && data.dq[i] < 0.0) || (q[i] >= hi && data.dq[i] > 0.0);
            if blocked && data.w_eff[i] > 1e-12 {
                data.w_eff[i] = 1e-12;
                frozen_any = true;
            }
        }
        if !frozen_any {
            break;
        }
    }
    let norm = data.dq.norm();
    let scale = if norm > options.max_step {
        options.max_step / norm
    } else {
        1.0
    };
    for i in 0..n {
        let (lo, hi) = chain.limits_of(i);
        q[i] = (q[i] + scale * data.dq[i]).clamp(lo, hi);
    }
    Ok(res)
}

/// Inverse kinematics: joint values within the limits that put the tool frame at
/// `target` (pose in the base frame), starting from `seed`.
///
/// Damped least squares ([`ik_step`]) from the seed. When that attempt stalls and the
/// chain has the PowerCube's structure ([`crate::PowerCubeIk`]), the next attempt starts
/// from the closed-form solution nearest the seed (found in microseconds, it reaches poses
/// near several joint limits at once, where damped least squares can stall); further
/// attempts restart from pseudo-random joint values within the limits, up to
/// [`IkOptions::restarts`] attempts after the first.
/// Returns [`IkError::Unreachable`] with the best residual found when no attempt meets the
/// tolerances (the pose is out of reach, or only reachable outside the limits).
///
/// ```
/// use fmc_kinematics::{Chain, ChainData, IkOptions, forward_kinematics, solve_ik};
/// let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
/// let chain = Chain::from_model(&model);
/// let mut data = ChainData::new(&chain);
/// let q_true = [0.3, -0.4, 0.9, 0.2, 0.7, -0.5];
/// let target = *forward_kinematics(&chain, &mut data, &q_true);
/// let sol = solve_ik(&chain, &mut data, &target, &[0.0, -0.3, 0.6, 0.0, 0.5, 0.0], &IkOptions::default())?;
/// let reached = *forward_kinematics(&chain, &mut data, sol.q.as_slice());
/// assert!(reached.approx_eq(&target, 1e-9));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn solve_ik(
    chain: &Chain,
    data: &mut ChainData,
    target: &Pose,
    seed: &[f64],
    options: &IkOptions,
) -> Result<IkSolution, IkError> {
    let n = chain.dof();
    if seed.len() != n {
        return Err(IkError::WrongLength {
            what: "seed",
            expected: n,
            got: seed.len(),
        });
    }
    if !target.is_finite() {
        return Err(IkError::NotFinite {
            what: "target pose",
        });
    }
    if seed.iter().any(|x| !x.is_finite()) {
        return Err(IkError::NotFinite { what: "seed" });
    }
    if let Some(w) = &options.joint_weights {
        if w.len() != n {
            return Err(IkError::WrongLength {
                what: "joint weights",
                expected: n,
                got: w.len(),
            });
        }
        if w.iter().any(|x| !x.is_finite() || *x <= 0.0) {
            return Err(IkError::InvalidOption {
                what: "joint weights must be positive and finite",
            });
        }
    }
    let mut q = DVector::from_fn(n, |i, _| {
        let (lo, hi) = chain.limits_of(i);
        seed[i].clamp(lo, hi)
    });
    let mut rng = SplitMix64::new(options.random_seed);
    let mut iterations = 0;
    let mut best = f64::INFINITY;
    let mut best_res = IkResidual {
        position_error: f64::INFINITY,
        orientation_error: f64::INFINITY,
    };
    for attempt in 0..=options.restarts {
        // The first restart starts from the closed form's solution nearest the seed, when
        // the chain admits a closed form.
        let closed_form = (attempt == 1)
            .then(|| crate::analytic::PowerCubeIk::new(chain).ok())
            .flatten()
            .and_then(|ik| {
                let seed6: [f64; 6] = core::array::from_fn(|i| seed[i]);
                ik.solve_nearest(target, &seed6).ok()
            });
        if let Some(qc) = &closed_form {
            q.as_mut_slice().copy_from_slice(qc);
        } else if attempt > 0 {
            for i in 0..n {
                let (lo, hi) = chain.limits_of(i);
                let (lo, hi) = (
                    lo.max(-core::f64::consts::PI),
                    hi.min(core::f64::consts::PI),
                );
                q[i] = lo + (hi - lo) * rng.uniform();
            }
        }
        let mut last = f64::INFINITY;
        let mut stall = 0;
        for _ in 0..options.max_iterations {
            let res = ik_step(chain, data, q.as_mut_slice(), target, options)?;
            iterations += 1;
            if res.position_error <= options.position_tolerance
                && res.orientation_error <= options.orientation_tolerance
            {
                // The residual was measured before the (tiny) last step; report the
                // residual of the configuration actually returned.
                let e = {
                    crate::fk::forward_kinematics(chain, data, q.as_slice());
                    data.tool.error_to(target)
                };
                let r = residual(&e);
                return Ok(IkSolution {
                    q,
                    iterations,
                    attempts: attempt + 1,
                    position_error: r.position_error,
                    orientation_error: r.orientation_error,
                });
            }
            let total = res.position_error + res.orientation_error;
            if total < best {
                best = total;
                best_res = res;
            }
            // Stalled: no real progress over several iterations.
            if total > 0.999 * last {
                stall += 1;
                if stall >= 8 {
                    break;
                }
            } else {
                stall = 0;
            }
            last = total;
        }
    }
    Err(IkError::Unreachable {
        position_error: best_res.position_error,
        orientation_error: best_res.orientation_error,
        iterations,
    })
}
