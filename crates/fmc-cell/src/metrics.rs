//! The metrics of a contact run (thesis chapter 4's measures: settling, overshoot, the
//! contact transient, tracking lag), from the normal-force series of a run.

use fmc_control::StopReason;
use fmc_criteria::response as metrics;
use fmc_math::nalgebra::Vector3;
use fmc_task::{Profile, Task};

use crate::rig::RunRecord;

/// The metrics of a contact run (SI; `None` where a metric does not apply).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactMetrics {
    /// Contact detected at, s from the start.
    pub contact_time_s: Option<f64>,
    /// Mean true normal force over the last second, N.
    pub final_force_n: f64,
    /// Time from contact until the true force stays within 2 % of a constant reference, s.
    pub settling_time_s: Option<f64>,
    /// Overshoot over a constant reference, % of it.
    pub overshoot_pct: Option<f64>,
    /// `∫ max(0, F − F_ref) dt` over the 5 s after contact, N·s (fmc's reading of the
    /// thesis's `|F·Δt|`: the force excess of the contact transient times its duration).
    pub contact_impulse_ns: f64,
    /// Tracking lag from the cross-correlation of reference and force, % of the profile's
    /// period (periodic references only).
    pub lag_pct_period: Option<f64>,
    /// RMS of true force − reference after contact, N.
    pub rms_error_n: f64,
    /// Largest true normal force, N.
    pub peak_force_n: f64,
    /// Why the run ended: `completed` or a stop code.
    pub stopped: String,
}

/// Normal-force series of a run: (t, true force along −d, reference).
pub fn normal_series(
    rec: &RunRecord,
    d: &Vector3<f64>,
    reference: impl Fn(f64) -> f64,
) -> Vec<(f64, f64, f64)> {
    rec.records
        .iter()
        .map(|r| (r.t, -r.contact.dot(d), reference(r.t)))
        .collect()
}

impl ContactMetrics {
    /// The metrics as `(key, value)`, SI units in the key suffix (the keys of `fmc run
    /// --json` and of the reproduction reports); `None` where a metric does not apply.
    pub fn pairs(&self) -> [(&'static str, Option<f64>); 8] {
        [
            ("contact_time_s", self.contact_time_s),
            ("final_force_N", Some(self.final_force_n)),
            ("settling_time_s", self.settling_time_s),
            ("overshoot_pct", self.overshoot_pct),
            ("contact_impulse_Ns", Some(self.contact_impulse_ns)),
            ("lag_pct_period", self.lag_pct_period),
            ("rms_error_N", Some(self.rms_error_n)),
            ("peak_force_N", Some(self.peak_force_n)),
        ]
    }
}

/// The [`ContactMetrics`] of a run of `task`: [`contact_metrics`] with the task's constant
/// reference (floored at its dead band) or the period of its rectified sine.
pub fn task_metrics(
    task: &Task,
    series: &[(f64, f64, f64)],
    contact: Option<f64>,
    stop: Option<StopReason>,
) -> ContactMetrics {
    let constant = match task.reference {
        Profile::Constant { value } => Some(value.max(task.dead_band)),
        _ => None,
    };
    let period = match task.reference {
        Profile::RectifiedSine { period, .. } => Some(period),
        _ => None,
    };
    contact_metrics(series, contact, constant, period, 1.0 / task.rate_hz, stop)
}

/// Computes [`ContactMetrics`] from a normal-force series.
pub fn contact_metrics(
    series: &[(f64, f64, f64)],
    contact: Option<f64>,
    constant_reference: Option<f64>,
    period: Option<f64>,
    dt: f64,
    stop: Option<StopReason>,
) -> ContactMetrics {
    let stopped = stop.map_or_else(|| "completed".to_string(), |s| s.code().to_string());
    let mut m = ContactMetrics {
        contact_time_s: contact,
        stopped,
        ..ContactMetrics::default()
    };
    m.peak_force_n = series.iter().map(|s| s.1).fold(0.0, f64::max);
    let n_last = ((1.0 / dt).round() as usize)
        .max(1)
        .min(series.len().max(1));
    if !series.is_empty() {
        let tail = &series[series.len() - n_last..];
        m.final_force_n = tail.iter().map(|s| s.1).sum::<f64>() / tail.len() as f64;
    }
    let Some(tc) = contact else {
        return m;
    };
    let after: Vec<_> = series.iter().filter(|s| s.0 >= tc).copied().collect();
    if after.is_empty() {
        return m;
    }
    let t: Vec<f64> = after.iter().map(|s| s.0).collect();
    let f: Vec<f64> = after.iter().map(|s| s.1).collect();
    let r: Vec<f64> = after.iter().map(|s| s.2).collect();
    m.rms_error_n = metrics::rms_error(&f, &r);
    let excess: Vec<(f64, f64)> = after
        .iter()
        .filter(|s| s.0 <= tc + 5.0)
        .map(|s| (s.0, (s.1 - s.2).max(0.0)))
        .collect();
    let (et, ey): (Vec<f64>, Vec<f64>) = excess.into_iter().unzip();
    m.contact_impulse_ns = metrics::impulse(&et, &ey);
    if let Some(target) = constant_reference {
        m.settling_time_s = metrics::settling_time(&t, &f, target, 0.02);
        m.overshoot_pct = Some(metrics::overshoot_pct(&f, target));
    }
    if let Some(p) = period {
        let max_lag = (0.25 * p / dt) as usize;
        let lag = metrics::lag_samples(&r, &f, max_lag);
        m.lag_pct_period = Some(lag as f64 * dt / p * 100.0);
    }
    m
}
