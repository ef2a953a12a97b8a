//! The metrics of a contact run (thesis chapter 4's measures: time to target, settling,
//! overshoot, the contact impulse over the contact-transition zone, tracking lag), from
//! the normal-force series of a run. The pure measures are in `fmc_criteria::response`.

use fmc_control::StopReason;
use fmc_criteria::response as metrics;
use fmc_math::nalgebra::Vector3;
use fmc_task::{Profile, Task};

use crate::rig::RunRecord;

/// How long after contact the force excess over the reference is summed for
/// [`ContactMetrics::overshoot_area_ns`], s.
pub const OVERSHOOT_AREA_WINDOW_S: f64 = 5.0;

/// The metrics of a contact run (SI; `None` where a metric does not apply or was not
/// reached). Times are from the detected contact unless said otherwise.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactMetrics {
    /// Contact detected at, s from the start (the phase machine's threshold crossing of
    /// the measured force, figure 4-17).
    pub contact_time_s: Option<f64>,
    /// Mean true normal force over the last second, N.
    pub final_force_n: f64,
    /// Time from contact until the true force first reaches a constant reference, s (the
    /// thesis's "target achieved in approximately 1.3 s", section 4.3.1).
    pub time_to_target_s: Option<f64>,
    /// Time from contact until the true force stays within 2 % of a constant reference, s.
    pub settling_time_s: Option<f64>,
    /// The same within 5 %, s.
    pub settling_time_5pct_s: Option<f64>,
    /// Overshoot over a constant reference after contact, % of it (section 4.4: 14 % at
    /// K = 0.03).
    pub overshoot_pct: Option<f64>,
    /// The thesis's contact impulse `|F·Δt|`: `∫ |F| dt` over the contact-transition zone,
    /// from the first touch until the force stops rising at the transition's rate
    /// (`fmc_criteria::response::contact_window`), N·s.
    pub contact_impulse_ns: Option<f64>,
    /// The largest true force in the contact-transition zone, N (the thesis's `F`, if its
    /// `F` is a peak; [`ContactMetrics::contact_impulse_ns`] / window is the mean).
    pub contact_peak_force_n: Option<f64>,
    /// The length of the contact-transition zone, s (the thesis's `Δt`).
    pub contact_window_s: Option<f64>,
    /// `∫ max(0, F − F_ref) dt` over the 5 s (`OVERSHOOT_AREA_WINDOW_S`) after contact, N·s:
    /// the force excess of the contact transient over its reference.
    pub overshoot_area_ns: Option<f64>,
    /// Signed tracking lag of the force behind the reference after contact, s, from the
    /// cross-correlation over ±¼ period with sub-sample interpolation (periodic references
    /// only; negative: the force leads).
    pub lag_s: Option<f64>,
    /// The same as % of the profile's period (section 4.5, table 6-3).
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
    /// The metrics as `(key, value)`, the unit at the end of the key (`_s`, `_N`, `_Ns`,
    /// `_pct`, `_pct_period`: the keys of `fmc run --json` and of the reproduction
    /// reports); `None` where a metric does not apply or was not reached.
    pub fn pairs(&self) -> [(&'static str, Option<f64>); 14] {
        [
            ("contact_time_s", self.contact_time_s),
            ("final_force_N", Some(self.final_force_n)),
            ("time_to_target_s", self.time_to_target_s),
            ("settling_time_s", self.settling_time_s),
            ("settling_time_5pct_s", self.settling_time_5pct_s),
            ("overshoot_pct", self.overshoot_pct),
            ("contact_impulse_Ns", self.contact_impulse_ns),
            ("contact_peak_force_N", self.contact_peak_force_n),
            ("contact_window_s", self.contact_window_s),
            ("overshoot_area_Ns", self.overshoot_area_ns),
            ("lag_s", self.lag_s),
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

/// Computes [`ContactMetrics`] from a normal-force series `(t, force, reference)` sampled
/// every `dt`, contact detected at `contact` (s).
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
    let Some(detected) = series.iter().position(|s| s.0 >= tc) else {
        return m;
    };
    // The contact-transition zone, on the whole record (the touch precedes detection).
    let all_t: Vec<f64> = series.iter().map(|s| s.0).collect();
    let all_f: Vec<f64> = series.iter().map(|s| s.1).collect();
    if let Some(w) = metrics::contact_window(&all_t, &all_f, detected) {
        m.contact_impulse_ns = Some(w.impulse);
        m.contact_peak_force_n = Some(w.peak);
        m.contact_window_s = Some(w.duration());
    }
    let after = &series[detected..];
    let t: Vec<f64> = after.iter().map(|s| s.0).collect();
    let f: Vec<f64> = after.iter().map(|s| s.1).collect();
    let r: Vec<f64> = after.iter().map(|s| s.2).collect();
    m.rms_error_n = metrics::rms_error(&f, &r);
    let n_area = t.partition_point(|&x| x <= tc + OVERSHOOT_AREA_WINDOW_S);
    m.overshoot_area_ns = Some(metrics::excess_area(
        &t[..n_area],
        &f[..n_area],
        &r[..n_area],
    ));
    if let Some(target) = constant_reference {
        m.time_to_target_s = metrics::time_to_target(&t, &f, target);
        m.settling_time_s = metrics::settling_time(&t, &f, target, 0.02);
        m.settling_time_5pct_s = metrics::settling_time(&t, &f, target, 0.05);
        m.overshoot_pct = Some(metrics::overshoot_pct(&f, target));
    }
    if let Some(p) = period {
        let max_lag = (0.25 * p / dt) as usize;
        if let Some(lag) = metrics::lag(&r, &f, max_lag) {
            m.lag_s = Some(lag * dt);
            m.lag_pct_period = Some(lag * dt / p * 100.0);
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-built regulation record at 10 Hz: approach, touch at 1.0 s, a ramp of
    /// 10 N/s through the 10 N reference at 2.0 s to a 20 % overshoot peak at 2.2 s, back
    /// to 10 N at 2.7 s; contact detected at 1.2 s.
    fn regulation() -> Vec<(f64, f64, f64)> {
        (0..100)
            .map(|k| {
                let t = k as f64 * 0.1;
                let f = match t {
                    t if t < 1.0 => 0.0,
                    t if t < 2.2 => 10.0 * (t - 1.0),
                    t if t < 2.7 => 12.0 - 4.0 * (t - 2.2),
                    _ => 10.0,
                };
                let r = if t >= 1.2 { 10.0 } else { 0.0 };
                (t, f, r)
            })
            .collect()
    }

    #[test]
    fn regulation_metrics_of_a_hand_built_record() {
        let s = regulation();
        let m = contact_metrics(&s, Some(1.2), Some(10.0), None, 0.1, None);
        assert_eq!(m.stopped, "completed");
        // 10 N is reached at 2.0 s, 0.8 s after the detection at 1.2 s.
        assert!((m.time_to_target_s.unwrap() - 0.8).abs() < 1e-9, "{m:?}");
        assert!((m.overshoot_pct.unwrap() - 20.0).abs() < 1e-9);
        // Inside 2 % (9.8..10.2 N) from the sample at 2.7 s, 5 % (9.5..10.5 N) from 2.6 s.
        assert!((m.settling_time_s.unwrap() - 1.5).abs() < 1e-9, "{m:?}");
        assert!(
            (m.settling_time_5pct_s.unwrap() - 1.4).abs() < 1e-9,
            "{m:?}"
        );
        // The transition zone: touch at 1.0 s to the peak at 2.2 s; ∫F = ½·12 N·1.2 s.
        assert!((m.contact_window_s.unwrap() - 1.2).abs() < 1e-9, "{m:?}");
        assert!((m.contact_peak_force_n.unwrap() - 12.0).abs() < 1e-9);
        assert!((m.contact_impulse_ns.unwrap() - 7.2).abs() < 1e-9);
        // Excess over 10 N: the triangle 2.0..2.2..2.7 s of height 2 N.
        assert!((m.overshoot_area_ns.unwrap() - 0.5 * 2.0 * 0.7).abs() < 1e-9);
        assert!((m.peak_force_n - 12.0).abs() < 1e-12);
        assert!((m.final_force_n - 10.0).abs() < 1e-12);
        assert_eq!(m.lag_s, None);
    }

    #[test]
    fn tracking_lag_is_signed() {
        // A rectified sine of period 20 s from contact at 1 s, the force 0.5 s behind it
        // (or 0.5 s ahead of it), sampled at 25 Hz.
        let reference = |t: f64| (std::f64::consts::PI * (t - 1.0) / 20.0).sin().abs();
        for delay in [0.5, -0.5] {
            let s: Vec<(f64, f64, f64)> = (0..1500)
                .map(|k| {
                    let t = k as f64 * 0.04;
                    let f = if t < 1.0 { 0.0 } else { reference(t - delay) };
                    (t, f, if t < 1.0 { 0.0 } else { reference(t) })
                })
                .collect();
            let m = contact_metrics(&s, Some(1.0), None, Some(20.0), 0.04, None);
            let lag = m.lag_s.unwrap();
            assert!((lag - delay).abs() < 0.01, "delay {delay}: {lag}");
            assert!((m.lag_pct_period.unwrap() - delay / 20.0 * 100.0).abs() < 0.05);
            assert_eq!(m.settling_time_s, None);
        }
    }

    #[test]
    fn no_contact_leaves_the_contact_metrics_unset() {
        let s: Vec<(f64, f64, f64)> = (0..50).map(|k| (k as f64 * 0.1, 0.0, 0.0)).collect();
        let m = contact_metrics(&s, None, Some(10.0), None, 0.1, None);
        assert_eq!(m.contact_impulse_ns, None);
        assert_eq!(m.time_to_target_s, None);
        assert_eq!(m.overshoot_area_ns, None);
        assert!(m.pairs().iter().all(|(k, _)| {
            ["_s", "_N", "_Ns", "_pct", "_pct_period"]
                .iter()
                .any(|u| k.ends_with(u))
        }));
    }
}
