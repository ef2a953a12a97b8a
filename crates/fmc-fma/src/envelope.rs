//! Torque–speed performance envelopes of a multi-input actuator (section 5.5, eq. 5-32,
//! figures 5-12 and 5-13).
//!
//! An output operating point `(ω, τ)` (steady state: constant speed, the output torque
//! held) is attainable when some distribution of the redundant inputs keeps every prime
//! mover within its voltage and current limits:
//!
//! * velocity summing: the prime-mover speeds are `q̇_M = G⁺ω + n s` for any internal
//!   speed `s` along the null direction `n`, the shaft torques are fixed by statics plus
//!   damping, `K_mᵢ iᵢ = gᵢ τ + Bᵢ ωᵢ`, and `vᵢ = Rᵢ iᵢ + K_bᵢ ωᵢ`;
//! * force summing: the speeds are fixed, `ωᵢ = ω/gᵢ`, and the torque split is free,
//!   `K_m i = H⁺ τ_gen + m s` with `H = [1/gᵢ]`, `τ_gen = τ + Σ Bᵢ ωᵢ / gᵢ`.
//!
//! Every current and voltage is affine in the one free parameter `s`, so membership is an
//! exact interval intersection — no sampling of the split. The three regions of figure
//! 5-12 are, by construction nested (`C ⊂ E ⊂ R`, checked at every point):
//!
//! * **C** (conservative, nominal operation): continuous current, supply voltage, the
//!   nominal split `s = 0` of the weighting the controller uses without disturbance;
//! * **E** (enhanced, redundant resources and decision making): continuous current, supply
//!   voltage, any split;
//! * **R** (reserve, a worst-case surge): peak current, supply voltage, any split.
//!
//! Motor friction (zero for the thesis's motors) is left out of the envelope. Actuators
//! with more than one redundant degree of freedom (three or more prime movers) need a
//! linear program per point and are refused.

use std::sync::atomic::{AtomicUsize, Ordering};

use fmc_criteria::Summing;
use fmc_criteria::envelope::{EnvelopeGrid, Membership, OperatingPoint, Region};
use fmc_math::linalg::weighted_right_pinv;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;
use serde::Serialize;

use crate::actuator::MultiInput;
use crate::control::Weighting;
use crate::error::FmaError;

/// The grid of an envelope sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnvelopeSpec {
    /// Output speed range, rad/s.
    pub speed: (f64, f64),
    /// Output torque range, N·m.
    pub torque: (f64, f64),
    /// Speed nodes (≥ 2).
    pub n_speed: usize,
    /// Torque nodes (≥ 2).
    pub n_torque: usize,
}

impl EnvelopeSpec {
    /// A grid covering the actuator's reserve region with a 10 % margin: speeds from 0 to
    /// the largest output speed any prime mover's voltage allows while braking at its peak
    /// current (`(V + R I_peak)/K_b` at each shaft), torques within ± the largest stall
    /// torque at the peak currents.
    pub fn covering<const N: usize, const K: usize>(
        act: &MultiInput<N, K>,
        n_speed: usize,
        n_torque: usize,
    ) -> Result<EnvelopeSpec, FmaError> {
        if n_speed < 2 || n_torque < 2 {
            return Err(FmaError::InvalidParameter {
                name: "nodes",
                reason: "at least two nodes per axis",
            });
        }
        let movers = act.movers();
        let g = act.scales();
        let top = |i: usize| {
            let m = &movers[i];
            (m.ratings.voltage + m.motor.resistance * m.ratings.peak_current)
                / m.motor.back_emf_constant
        };
        let (speed, torque) = match act.summing() {
            Summing::Velocity => (
                (0..N).map(|i| g[i].abs() * top(i)).sum::<f64>(),
                (0..N)
                    .map(|i| {
                        movers[i].ratings.peak_current * movers[i].motor.torque_constant
                            / g[i].abs()
                    })
                    .fold(f64::INFINITY, f64::min),
            ),
            Summing::Force => (
                (0..N).map(|i| g[i].abs() * top(i)).fold(0.0, f64::max),
                (0..N)
                    .map(|i| {
                        movers[i].ratings.peak_current * movers[i].motor.torque_constant
                            / g[i].abs()
                    })
                    .sum::<f64>(),
            ),
        };
        Ok(EnvelopeSpec {
            speed: (0.0, 1.1 * speed),
            torque: (-1.1 * torque, 1.1 * torque),
            n_speed,
            n_torque,
        })
    }

    fn validate(&self) -> Result<(), FmaError> {
        let ok = [self.speed.0, self.speed.1, self.torque.0, self.torque.1]
            .iter()
            .all(|x| x.is_finite())
            && self.speed.0 < self.speed.1
            && self.torque.0 < self.torque.1
            && self.n_speed >= 2
            && self.n_torque >= 2;
        if ok {
            Ok(())
        } else {
            Err(FmaError::InvalidParameter {
                name: "envelope grid",
                reason: "needs finite increasing bounds and at least two nodes per axis",
            })
        }
    }
}

/// Precomputed affine maps from an operating point and the free split `s` to currents and
/// voltages.
#[derive(Debug, Clone, Copy)]
pub struct Classifier<const N: usize> {
    summing: Summing,
    g: SVector<f64, N>,
    p: SVector<f64, N>,
    n: SVector<f64, N>,
    kt: SVector<f64, N>,
    kb: SVector<f64, N>,
    r: SVector<f64, N>,
    b: SVector<f64, N>,
    volt: SVector<f64, N>,
    i_cont: SVector<f64, N>,
    i_peak: SVector<f64, N>,
}

fn interval_feasible<const N: usize>(
    a: &SVector<f64, N>,
    b: &SVector<f64, N>,
    c: &SVector<f64, N>,
    d: &SVector<f64, N>,
    ilim: &SVector<f64, N>,
    vlim: &SVector<f64, N>,
) -> bool {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut clip = |alpha: f64, beta: f64, lim: f64| -> bool {
        if beta.abs() < 1e-300 {
            return alpha.abs() <= lim;
        }
        let s1 = (-lim - alpha) / beta;
        let s2 = (lim - alpha) / beta;
        lo = lo.max(s1.min(s2));
        hi = hi.min(s1.max(s2));
        true
    };
    for i in 0..N {
        if !clip(a[i], b[i], ilim[i]) || !clip(c[i], d[i], vlim[i]) {
            return false;
        }
    }
    lo <= hi
}

impl<const N: usize> Classifier<N> {
    /// A classifier for the actuator with the nominal weighting (evaluated without
    /// disturbance).
    pub fn new<const K: usize>(
        act: &MultiInput<N, K>,
        nominal: &Weighting,
    ) -> Result<Self, FmaError> {
        if N > 2 {
            return Err(FmaError::Unsupported(
                "envelopes of actuators with more than one redundant degree of freedom",
            ));
        }
        let movers = act.movers();
        let g = SVector::<f64, N>::from_row_slice(act.scales());
        let w = SMatrix::<f64, N, N>::from_diagonal(&nominal.diagonal(movers, 0.0));
        let (p, n) = match act.summing() {
            Summing::Velocity => {
                let p = weighted_right_pinv(&g.transpose(), &w)?
                    .column(0)
                    .into_owned();
                let mut n = SVector::<f64, N>::zeros();
                if N == 2 {
                    n[0] = g[1];
                    n[1] = -g[0];
                    n /= n.norm();
                }
                (p, n)
            }
            Summing::Force => {
                let h = g.map(|x| 1.0 / x);
                let p = weighted_right_pinv(&h.transpose(), &w)?
                    .column(0)
                    .into_owned();
                let mut n = SVector::<f64, N>::zeros();
                if N == 2 {
                    n[0] = h[1];
                    n[1] = -h[0];
                    n /= n.norm();
                }
                (p, n)
            }
        };
        let f = |sel: &dyn Fn(&crate::params::PrimeMover) -> f64| {
            SVector::<f64, N>::from_fn(|i, _| sel(&movers[i]))
        };
        Ok(Classifier {
            summing: act.summing(),
            g,
            p,
            n,
            kt: f(&|m| m.motor.torque_constant),
            kb: f(&|m| m.motor.back_emf_constant),
            r: f(&|m| m.motor.resistance),
            b: f(&|m| m.motor.damping),
            volt: f(&|m| m.ratings.voltage),
            i_cont: f(&|m| m.ratings.continuous_current),
            i_peak: f(&|m| m.ratings.peak_current),
        })
    }

    /// Current and voltage as affine functions of the split: `(a, b, c, d)` with
    /// `i = a + b s`, `v = c + d s`.
    #[allow(clippy::type_complexity)]
    fn affine(
        &self,
        p: OperatingPoint,
    ) -> (
        SVector<f64, N>,
        SVector<f64, N>,
        SVector<f64, N>,
        SVector<f64, N>,
    ) {
        let (w, tau) = (p.speed, p.torque);
        match self.summing {
            Summing::Velocity => {
                let a = SVector::<f64, N>::from_fn(|i, _| {
                    (self.g[i] * tau + self.b[i] * self.p[i] * w) / self.kt[i]
                });
                let b = SVector::<f64, N>::from_fn(|i, _| self.b[i] * self.n[i] / self.kt[i]);
                let c = SVector::<f64, N>::from_fn(|i, _| {
                    self.r[i] * a[i] + self.kb[i] * self.p[i] * w
                });
                let d =
                    SVector::<f64, N>::from_fn(|i, _| self.r[i] * b[i] + self.kb[i] * self.n[i]);
                (a, b, c, d)
            }
            Summing::Force => {
                let wm = SVector::<f64, N>::from_fn(|i, _| w / self.g[i]);
                let tau_gen = tau + (0..N).map(|i| self.b[i] * wm[i] / self.g[i]).sum::<f64>();
                let a = SVector::<f64, N>::from_fn(|i, _| self.p[i] * tau_gen / self.kt[i]);
                let b = SVector::<f64, N>::from_fn(|i, _| self.n[i] / self.kt[i]);
                let c = SVector::<f64, N>::from_fn(|i, _| self.r[i] * a[i] + self.kb[i] * wm[i]);
                let d = SVector::<f64, N>::from_fn(|i, _| self.r[i] * b[i]);
                (a, b, c, d)
            }
        }
    }

    /// Membership of an operating point in C, E and R.
    pub fn membership(&self, p: OperatingPoint) -> Membership {
        let (a, b, c, d) = self.affine(p);
        let zero = SVector::<f64, N>::zeros();
        Membership {
            conservative: interval_feasible(&a, &zero, &c, &zero, &self.i_cont, &self.volt),
            enhanced: interval_feasible(&a, &b, &c, &d, &self.i_cont, &self.volt),
            reserve: interval_feasible(&a, &b, &c, &d, &self.i_peak, &self.volt),
        }
    }
}

/// Sweeps the grid in parallel (rayon), classifying every node; `progress` is called with
/// the number of nodes finished since its last call (from worker threads).
///
/// ```
/// use fmc_criteria::envelope::Region;
/// use fmc_fma::{actuator::MultiInput, control::Weighting, envelope::{EnvelopeSpec, sweep}};
/// use fmc_fma::{gear::StarCompound, params::PrimeMover};
/// let g = StarCompound::thesis().closed_form();
/// let fma = MultiInput::velocity_summing([PrimeMover::motion(), PrimeMover::force()], [g.g1, g.g2])?;
/// let grid = sweep(&fma, &EnvelopeSpec::covering(&fma, 100, 100)?, &Weighting::thesis(), None)?;
/// // Redundancy and decision making enlarge the envelope; the reserve enlarges it more.
/// assert!(grid.area(Region::Conservative) < grid.area(Region::Enhanced));
/// assert!(grid.area(Region::Enhanced) < grid.area(Region::Reserve));
/// # Ok::<(), fmc_fma::FmaError>(())
/// ```
pub fn sweep<const N: usize, const K: usize>(
    act: &MultiInput<N, K>,
    spec: &EnvelopeSpec,
    nominal: &Weighting,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<EnvelopeGrid, FmaError> {
    spec.validate()?;
    let cls = Classifier::new(act, nominal)?;
    let (ns, nt) = (spec.n_speed, spec.n_torque);
    let mut regions = vec![Region::Unattainable; ns * nt];
    let bad = AtomicUsize::new(0);
    regions.par_chunks_mut(nt).enumerate().for_each(|(i, row)| {
        for (j, slot) in row.iter_mut().enumerate() {
            let p = EnvelopeGrid::node(spec.speed, spec.torque, ns, nt, i * nt + j);
            match cls.membership(p).region() {
                Ok(r) => *slot = r,
                Err(_) => {
                    bad.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        if let Some(f) = progress {
            f(nt);
        }
    });
    if bad.load(Ordering::Relaxed) > 0 {
        return Err(FmaError::InvalidParameter {
            name: "regions",
            reason: "the region definitions are not nested (C ⊄ E or E ⊄ R) somewhere",
        });
    }
    Ok(EnvelopeGrid::new(spec.speed, spec.torque, ns, nt, regions)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear::StarCompound;
    use crate::params::PrimeMover;

    fn fma() -> MultiInput<2, 2> {
        let g = StarCompound::thesis().closed_form();
        MultiInput::velocity_summing([PrimeMover::motion(), PrimeMover::force()], [g.g1, g.g2])
            .unwrap()
    }

    #[test]
    fn the_redundancy_enlarges_the_fma_envelope_in_speed() {
        let a = fma();
        let spec = EnvelopeSpec::covering(&a, 120, 80).unwrap();
        let grid = sweep(&a, &spec, &Weighting::thesis(), None).unwrap();
        let (c, e, r) = (
            grid.area(Region::Conservative),
            grid.area(Region::Enhanced),
            grid.area(Region::Reserve),
        );
        assert!(c > 0.0 && c < e && e < r, "C {c} E {e} R {r}");
        // At zero torque the nominal split runs out of motion-motor voltage long before the
        // free split does.
        let cls = Classifier::new(&a, &Weighting::thesis()).unwrap();
        let fast = OperatingPoint {
            speed: 20.5,
            torque: 0.0,
        };
        let m = cls.membership(fast);
        assert!(!m.conservative && m.enhanced, "{m:?}");
    }

    #[test]
    fn membership_matches_a_brute_force_search_of_the_split() {
        let a = fma();
        let cls = Classifier::new(&a, &Weighting::thesis()).unwrap();
        let movers = a.movers();
        let g = a.scales();
        for &(w, tau) in &[
            (1.0, 10.0),
            (5.0, 30.0),
            (15.0, 5.0),
            (2.0, 60.0),
            (20.0, -3.0),
        ] {
            let p = OperatingPoint {
                speed: w,
                torque: tau,
            };
            let (pv, n) = (cls.p, cls.n);
            let feasible = |ilim: f64| {
                (-200_000..=200_000).any(|k| {
                    let s = k as f64 * 0.01;
                    (0..2).all(|i| {
                        let m = &movers[i].motor;
                        let wi = pv[i] * w + n[i] * s;
                        let cur = (g[i] * tau + m.damping * wi) / m.torque_constant;
                        let v = m.resistance * cur + m.back_emf_constant * wi;
                        cur.abs() <= ilim && v.abs() <= 48.0
                    })
                })
            };
            let m = cls.membership(p);
            assert_eq!(m.enhanced, feasible(7.0), "E at {p:?}");
            assert_eq!(m.reserve, feasible(21.0), "R at {p:?}");
        }
    }

    #[test]
    fn force_summing_and_refusals() {
        let f = PrimeMover::force();
        let a = MultiInput::force_summing([f, f], [0.1, 0.1]).unwrap();
        let spec = EnvelopeSpec::covering(&a, 50, 50).unwrap();
        let grid = sweep(&a, &spec, &Weighting::CopperLoss, None).unwrap();
        assert!(grid.area(Region::Conservative) > 0.0);
        // Two equal motors sharing equally: the free split adds nothing.
        assert!((grid.area(Region::Enhanced) - grid.area(Region::Conservative)).abs() < 1e-9);
        let three = MultiInput::force_summing([f, f, f], [0.1, 0.1, 0.1]).unwrap();
        assert!(Classifier::new(&three, &Weighting::Identity).is_err());
        let mut bad = spec;
        bad.n_speed = 1;
        assert!(sweep(&a, &bad, &Weighting::Identity, None).is_err());
    }
}
