//! Excitation trajectories: finite Fourier series (Swevers, Ganseman, Tükel, De Schutter
//! and Van Brussel 1997) optimised for the condition number of the base regressor.
//!
//! Joint `i` follows
//!
//! `q_i(t) = q_{i,0} + Σ_{l=1..L} a_{il}/(ω_f l) sin(ω_f l t) − b_{il}/(ω_f l) cos(ω_f l t)`
//!
//! with the fundamental `ω_f = 2π f_f`: periodic with period `1/f_f` (so a run can
//! average periods and starts and ends at rest only if the coefficients say so), and
//! `q̇, q̈` analytic. The centre `q_{i,0}` is the middle of the joint's range. The
//! optimiser ([`optimise_excitation`]) minimises `cond(W_B)`, the 2-norm condition number
//! of the base regressor stacked over a period (friction columns included), over the
//! coefficients; every candidate is first scaled joint by joint onto the limits
//! ([`ExcitationLimits`]: range with a margin, speed, acceleration), so the search is
//! over shapes and every result is feasible. The search is a (1+1) evolution strategy
//! with the 1/5 success rule from the best of a few random starts, seeded: the same
//! options give the same trajectory.

use fmc_kinematics::Chain;
use fmc_math::dense;
use nalgebra::DMatrix;

use crate::base::BaseParameters;
use crate::estimate::DynamicsIdentError;
use crate::regressor::{FrictionTerms, RegressorData, joint_torque_regressor};
use fmc_signal::SplitMix64;

/// A finite Fourier series trajectory for every joint.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierTrajectory {
    /// Fundamental frequency `f_f`, Hz.
    pub base_frequency: f64,
    /// Centre `q_{i,0}` of each joint, rad (or m).
    pub offsets: Vec<f64>,
    /// Sine coefficients `a_{il}`, joint-major (`a[i][l]`), rad/s.
    pub a: Vec<Vec<f64>>,
    /// Cosine coefficients `b_{il}`, rad/s.
    pub b: Vec<Vec<f64>>,
}

impl FourierTrajectory {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.offsets.len()
    }

    /// The period `1 / f_f`, s.
    pub fn period(&self) -> f64 {
        1.0 / self.base_frequency
    }

    /// Position, velocity and acceleration at time `t` into the slices. Allocates
    /// nothing.
    ///
    /// # Panics
    /// If a slice's length differs from the DOF.
    pub fn evaluate(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let n = self.dof();
        assert!(
            q.len() == n && qd.len() == n && qdd.len() == n,
            "one value per joint"
        );
        let wf = std::f64::consts::TAU * self.base_frequency;
        for i in 0..n {
            let (mut p, mut v, mut acc) = (self.offsets[i], 0.0, 0.0);
            for (l, (&a, &b)) in self.a[i].iter().zip(&self.b[i]).enumerate() {
                let w = wf * (l + 1) as f64;
                let (s, c) = (w * t).sin_cos();
                p += (a * s - b * c) / w;
                v += a * c + b * s;
                acc += w * (-a * s + b * c);
            }
            q[i] = p;
            qd[i] = v;
            qdd[i] = acc;
        }
    }

    /// Largest deviation from the centre, speed and acceleration of each joint over a
    /// period, sampled at `per_period` points.
    pub fn peaks(&self, per_period: usize) -> Vec<[f64; 3]> {
        let n = self.dof();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut out = vec![[0.0_f64; 3]; n];
        for k in 0..per_period {
            let t = self.period() * k as f64 / per_period as f64;
            self.evaluate(t, &mut q, &mut qd, &mut qdd);
            for i in 0..n {
                out[i][0] = out[i][0].max((q[i] - self.offsets[i]).abs());
                out[i][1] = out[i][1].max(qd[i].abs());
                out[i][2] = out[i][2].max(qdd[i].abs());
            }
        }
        out
    }

    /// Scales each joint's coefficients so that it stays within `limits` (with the
    /// peaks sampled at 400 points a period and 2 % to spare for the samples between).
    pub fn scale_to(&mut self, limits: &ExcitationLimits) {
        let peaks = self.peaks(400);
        for (i, pk) in peaks.iter().enumerate() {
            let half = limits.half_range(i);
            let mut s = f64::INFINITY;
            for (peak, lim) in [
                (pk[0], half),
                (pk[1], limits.max_velocity[i]),
                (pk[2], limits.max_acceleration[i]),
            ] {
                if peak > 0.0 {
                    s = s.min(0.98 * lim / peak);
                }
            }
            if s.is_finite() {
                for x in self.a[i].iter_mut().chain(self.b[i].iter_mut()) {
                    *x *= s;
                }
            }
        }
    }

    /// Whether every joint stays within `limits` on a fine grid (2000 points a period).
    pub fn within(&self, limits: &ExcitationLimits) -> bool {
        self.peaks(2000).iter().enumerate().all(|(i, pk)| {
            (self.offsets[i] - pk[0] >= limits.q_min[i] - 1e-12)
                && (self.offsets[i] + pk[0] <= limits.q_max[i] + 1e-12)
                && pk[1] <= limits.max_velocity[i] * (1.0 + 1e-9)
                && pk[2] <= limits.max_acceleration[i] * (1.0 + 1e-9)
        })
    }

    /// A random trajectory of `harmonics` harmonics centred in `limits`, scaled onto them.
    pub fn random(
        limits: &ExcitationLimits,
        base_frequency: f64,
        harmonics: usize,
        seed: u64,
    ) -> FourierTrajectory {
        let n = limits.q_min.len();
        let mut rng = SplitMix64::new(seed);
        let mut coeffs = || {
            (0..harmonics)
                .map(|_| rng.uniform_in(-1.0, 1.0))
                .collect::<Vec<f64>>()
        };
        let a: Vec<Vec<f64>> = (0..n).map(|_| coeffs()).collect();
        let b: Vec<Vec<f64>> = (0..n).map(|_| coeffs()).collect();
        let mut t = FourierTrajectory {
            base_frequency,
            offsets: (0..n).map(|i| limits.centre(i)).collect(),
            a,
            b,
        };
        t.scale_to(limits);
        t
    }
}

/// The limits an excitation trajectory keeps to.
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationLimits {
    /// Lowest joint value, rad (the joint limit plus the margin).
    pub q_min: Vec<f64>,
    /// Highest joint value, rad.
    pub q_max: Vec<f64>,
    /// Largest speed, rad/s.
    pub max_velocity: Vec<f64>,
    /// Largest acceleration, rad/s².
    pub max_acceleration: Vec<f64>,
}

impl ExcitationLimits {
    /// The chain's joint limits shrunk by `margin` (rad) at each end (`±range` for a
    /// joint without limits), its `max_velocity` where the model gives one and
    /// `max_velocity` otherwise, and `max_acceleration` on every joint.
    pub fn from_chain(
        chain: &Chain,
        margin: f64,
        range: f64,
        max_velocity: f64,
        max_acceleration: f64,
    ) -> ExcitationLimits {
        let n = chain.dof();
        let mut l = ExcitationLimits {
            q_min: vec![0.0; n],
            q_max: vec![0.0; n],
            max_velocity: vec![max_velocity; n],
            max_acceleration: vec![max_acceleration; n],
        };
        for (i, joint) in chain.joints().iter().enumerate() {
            let (lo, hi) = chain.limits_of(i);
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (-range, range)
            };
            let centre = 0.5 * (lo + hi);
            l.q_min[i] = (lo + margin).min(centre);
            l.q_max[i] = (hi - margin).max(centre);
            if let Some(v) = joint.limits.and_then(|j| j.max_velocity) {
                l.max_velocity[i] = v.min(max_velocity);
            }
        }
        l
    }

    fn centre(&self, i: usize) -> f64 {
        0.5 * (self.q_min[i] + self.q_max[i])
    }

    fn half_range(&self, i: usize) -> f64 {
        0.5 * (self.q_max[i] - self.q_min[i])
    }
}

/// Options of [`optimise_excitation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExcitationOptions {
    /// Fundamental frequency `f_f`, Hz (the period is `1/f_f`).
    pub base_frequency: f64,
    /// Harmonics per joint `L`.
    pub harmonics: usize,
    /// Regressor samples over a period for the condition number.
    pub samples: usize,
    /// Random starts.
    pub starts: usize,
    /// Evolution-strategy iterations after the starts.
    pub iterations: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for ExcitationOptions {
    fn default() -> Self {
        ExcitationOptions {
            base_frequency: 0.1,
            harmonics: 5,
            samples: 60,
            starts: 8,
            iterations: 150,
            seed: 1,
        }
    }
}

/// An optimised excitation and its condition number.
#[derive(Debug, Clone)]
pub struct Excitation {
    /// The trajectory (within the limits).
    pub trajectory: FourierTrajectory,
    /// `cond(W_B)` over the optimiser's samples.
    pub condition_number: f64,
    /// The condition number of the best random start, for comparison.
    pub initial_condition_number: f64,
}

/// The condition number of the base regressor stacked over `samples` points of a period.
///
/// # Errors
/// [`DynamicsIdentError::Numeric`] if the SVD fails.
pub fn excitation_condition(
    chain: &Chain,
    base: &BaseParameters,
    terms: FrictionTerms,
    trajectory: &FourierTrajectory,
    samples: usize,
) -> Result<f64, DynamicsIdentError> {
    let n = chain.dof();
    let mut data = RegressorData::new(chain, terms);
    let mut w = DMatrix::zeros(samples * n, base.len());
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for s in 0..samples {
        let t = trajectory.period() * s as f64 / samples as f64;
        trajectory.evaluate(t, &mut q, &mut qd, &mut qdd);
        let y = joint_torque_regressor(chain, &mut data, &q, &qd, &qdd);
        base.select_into(y, &mut w, s * n);
    }
    dense::condition_number(&w).map_err(|e| DynamicsIdentError::Numeric(e.to_string()))
}

/// An excitation trajectory within `limits` that minimises the base regressor's
/// condition number (see the module documentation).
///
/// # Errors
/// [`DynamicsIdentError::Numeric`] if an SVD fails; [`DynamicsIdentError::Excitation`] if no candidate
/// has a finite condition number (a chain whose base parameters no motion separates).
pub fn optimise_excitation(
    chain: &Chain,
    base: &BaseParameters,
    terms: FrictionTerms,
    limits: &ExcitationLimits,
    options: &ExcitationOptions,
) -> Result<Excitation, DynamicsIdentError> {
    let mut rng = SplitMix64::new(options.seed);
    let cost = |t: &FourierTrajectory| excitation_condition(chain, base, terms, t, options.samples);
    let mut best: Option<(FourierTrajectory, f64)> = None;
    for _ in 0..options.starts.max(1) {
        let t = FourierTrajectory::random(
            limits,
            options.base_frequency,
            options.harmonics,
            rng.next_u64(),
        );
        let c = cost(&t)?;
        if best.as_ref().is_none_or(|b| c < b.1) {
            best = Some((t, c));
        }
    }
    let (mut current, mut value) = best.ok_or(DynamicsIdentError::Excitation("no start".into()))?;
    let initial = value;
    let mut sigma = 0.3;
    for _ in 0..options.iterations {
        let mut cand = current.clone();
        // Perturb relative to each joint's coefficient size.
        for i in 0..cand.dof() {
            let size = cand.a[i]
                .iter()
                .chain(&cand.b[i])
                .map(|x| x.abs())
                .fold(0.0, f64::max)
                .max(1e-6);
            for x in cand.a[i].iter_mut().chain(cand.b[i].iter_mut()) {
                *x += sigma * size * rng.gaussian();
            }
        }
        cand.scale_to(limits);
        let c = cost(&cand)?;
        if c < value {
            current = cand;
            value = c;
            sigma *= 1.5;
        } else {
            sigma *= 1.5_f64.powf(-0.25);
        }
        sigma = sigma.clamp(1e-3, 1.0);
    }
    if !value.is_finite() {
        return Err(DynamicsIdentError::Excitation(
            "every candidate trajectory leaves the base regressor rank deficient".into(),
        ));
    }
    Ok(Excitation {
        trajectory: current,
        condition_number: value,
        initial_condition_number: initial,
    })
}
