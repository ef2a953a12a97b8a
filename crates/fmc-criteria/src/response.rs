//! Response metrics of recorded time series: the quantities by which the thesis reports
//! its force-regulation and force-tracking runs (sections 4.3..4.5, table 6-3) — the time
//! to reach a target ("the desired target force value is achieved in approximately
//! 1.3 seconds", section 4.3.1), settling time within a band, overshoot (section 4.4), the
//! contact impulse `|F·Δt|` over the contact-transition zone (sections 4.3.1, 4.3.2, 4.5,
//! figure 4-10), the tracking lag as a share of the reference's period (section 4.5) — and
//! the tracking-error RMS of table 5-5.
//!
//! All take plain slices (time in s, signal in SI), so they serve any recorder: the
//! simulated testbed, a hardware run, a multi-input actuator's samples. For the error
//! statistics of one series see [`TrackingStats`](crate::TrackingStats).
//!
//! ```
//! use fmc_criteria::response::{impulse, overshoot_pct, settling_time, time_to_target};
//! let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
//! let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
//! // A first-order step response enters the 2 % band at ln 50 ≈ 3.91 s, never overshoots
//! // and never reaches its target.
//! let ts = settling_time(&t, &y, 1.0, 0.02).unwrap_or(f64::NAN);
//! assert!((ts - 50f64.ln()).abs() < 0.02);
//! assert_eq!(overshoot_pct(&y, 1.0), 0.0);
//! assert_eq!(time_to_target(&t, &y, 1.0), None);
//! assert!((time_to_target(&t, &y, 0.5).unwrap_or(f64::NAN) - 2f64.ln()).abs() < 1e-3);
//! assert!((impulse(&[0.0, 1.0, 2.0], &[1.0, -1.0, 1.0]) - 2.0).abs() < 1e-12);
//! ```

/// The settling time: the time (s, from `t[0]`) after which `y` stays within `band`
/// (a fraction, e.g. 0.02 for a 2 % band, 0.05 for 5 %) of `target`, or `None` if the last
/// sample is outside the band. `0` when every sample is inside. The resolution is one
/// sample: the time is that of the first sample of the final stay inside the band.
pub fn settling_time(t: &[f64], y: &[f64], target: f64, band: f64) -> Option<f64> {
    let tol = (target * band).abs();
    let last_out = y.iter().rposition(|v| (v - target).abs() > tol);
    match last_out {
        None => t.first().map(|_| 0.0),
        Some(i) if i + 1 < y.len() && i + 1 < t.len() => Some(t[i + 1] - t[0]),
        Some(_) => None,
    }
}

/// The time (s, from `t[0]`) at which `y` first reaches `target`, linearly interpolated
/// between the two samples that straddle it: the thesis's "the desired target force value
/// is achieved in approximately 1.3 seconds" (section 4.3.1, figure 4-9). The direction of
/// approach is that from `y[0]` to `target`; `0` if `y[0]` is already at it, `None` if `y`
/// never gets there.
pub fn time_to_target(t: &[f64], y: &[f64], target: f64) -> Option<f64> {
    let n = t.len().min(y.len());
    if n == 0 {
        return None;
    }
    let s = if y[0] <= target { 1.0 } else { -1.0 };
    // d ≥ 0 once the target is reached.
    let d = |k: usize| s * (y[k] - target);
    if d(0) >= 0.0 {
        return Some(0.0);
    }
    let k = (1..n).find(|&k| d(k) >= 0.0)?;
    let frac = -d(k - 1) / (d(k) - d(k - 1));
    Some(t[k - 1] + frac * (t[k] - t[k - 1]) - t[0])
}

/// The time (s, from `t[0]`) at which `y` first enters the band of `band` (a fraction,
/// e.g. 0.02 for 2 %) of `|target|` about `target`, linearly interpolated between the two
/// samples that straddle the band's near edge: [`time_to_target`] with a tolerance, for a
/// response that converges on its target without reaching it. `0` if `y[0]` is already
/// inside, `None` if `y` never enters.
pub fn time_to_band(t: &[f64], y: &[f64], target: f64, band: f64) -> Option<f64> {
    let n = t.len().min(y.len());
    if n == 0 {
        return None;
    }
    let half = band.abs() * target.abs();
    if (y[0] - target).abs() <= half {
        return Some(0.0);
    }
    let edge = if y[0] < target {
        target - half
    } else {
        target + half
    };
    time_to_target(&t[..n], &y[..n], edge)
}

/// Overshoot beyond `target`, percent of `target` (0 when it never passes it). The sign of
/// `target` gives the direction of approach.
pub fn overshoot_pct(y: &[f64], target: f64) -> f64 {
    if target == 0.0 {
        return 0.0;
    }
    let s = target.signum();
    let peak = y.iter().map(|v| v * s).fold(f64::NEG_INFINITY, f64::max);
    ((peak - target.abs()) / target.abs() * 100.0).max(0.0)
}

/// Root-mean-square of `a − b` over the samples both have (0 for none): the RMS force or
/// motion tracking error of table 5-5.
pub fn rms_error(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n as f64).sqrt()
}

/// The Pearson coefficient of `reference[i]` and `response[i + lag]` over the samples both
/// have; `None` when fewer than three pairs overlap or either side is constant.
fn correlation_at(reference: &[f64], response: &[f64], lag: isize) -> Option<f64> {
    let n = reference.len().min(response.len());
    let shift = lag.unsigned_abs();
    if shift + 3 > n {
        return None;
    }
    let (a, b) = if lag >= 0 {
        (&reference[..n - shift], &response[shift..n])
    } else {
        (&reference[shift..n], &response[..n - shift])
    };
    let m = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / m, b.iter().sum::<f64>() / m);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// The signed tracking lag of `response` behind `reference`, in samples (fractional): the
/// shift in `−max_lag..=max_lag` that maximises their normalised cross-correlation (the
/// Pearson coefficient over the overlapping samples), refined between samples by the
/// vertex of the parabola through the peak and its two neighbours. Positive: the response
/// lags the reference; negative: it leads. Section 4.5 and table 6-3 give the lag as a
/// share of the reference's period.
///
/// `None` when no shift correlates positively, or when the best shift is at the edge of
/// the search range (the true peak may lie beyond it), or for series too short to shift.
pub fn lag(reference: &[f64], response: &[f64], max_lag: usize) -> Option<f64> {
    let n = reference.len().min(response.len());
    let m = max_lag.min(n.saturating_sub(3)) as isize;
    if m == 0 {
        return None;
    }
    let c: Vec<Option<f64>> = (-m..=m)
        .map(|l| correlation_at(reference, response, l))
        .collect();
    let (k, best) = c
        .iter()
        .enumerate()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if best <= 0.0 || k == 0 || k + 1 == c.len() {
        return None;
    }
    let (Some(cm), Some(cp)) = (c[k - 1], c[k + 1]) else {
        return None;
    };
    let curvature = cm - 2.0 * best + cp;
    let delta = if curvature < 0.0 {
        (0.5 * (cm - cp) / curvature).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Some(k as f64 - m as f64 + delta)
}

/// The impulse `∫ |y| dt` by the trapezoid rule over uniformly or non-uniformly spaced
/// samples.
pub fn impulse(t: &[f64], y: &[f64]) -> f64 {
    t.windows(2)
        .zip(y.windows(2))
        .map(|(tw, yw)| 0.5 * (yw[0].abs() + yw[1].abs()) * (tw[1] - tw[0]))
        .sum()
}

/// The area of `y` above `reference`, `∫ max(0, y − reference) dt` (trapezoid rule): the
/// force excess of a contact transient over its reference (fmc's `overshoot_area_Ns`).
pub fn excess_area(t: &[f64], y: &[f64], reference: &[f64]) -> f64 {
    let e: Vec<f64> = y
        .iter()
        .zip(reference)
        .map(|(y, r)| (y - r).max(0.0))
        .collect();
    impulse(&t[..e.len().min(t.len())], &e)
}

/// The force rate, as a fraction of its largest value since the touch, below which the
/// contact transition is over ([`contact_window`]): the 10 % level of the conventional
/// 10–90 % rise-time definition.
pub const TRANSITION_RATE_FRACTION: f64 = 0.1;

/// The span over which [`contact_window`] takes the force rate, s: the thesis's control
/// period (15 Hz, section 4.8), so at the thesis's rates (15 Hz, and 10 Hz on the stiff
/// surface) the rate is over one sample interval, and at faster rates over as many
/// intervals as fill one thesis period.
pub const TRANSITION_RATE_SPAN_S: f64 = 1.0 / 15.0;

/// The contact-transition zone of a force record and the impulse over it
/// ([`contact_window`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactWindow {
    /// First touch, s (the time axis of the record).
    pub start: f64,
    /// End of the transition, s.
    pub end: f64,
    /// `∫ |F| dt` from `start` to `end` (signal × s; N·s for a force in N).
    pub impulse: f64,
    /// Largest force in the zone.
    pub peak: f64,
}

impl ContactWindow {
    /// The zone's length, s.
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }
}

/// The contact-transition zone of figure 4-17's phase (ii) and the thesis's contact
/// impulse `|F·Δt|` over it (sections 4.3.1, 4.3.2, 4.5: "the contact force over the
/// shaded contact zone of figure 4-10 times its duration"), measured on a contact-force
/// record `f` (positive in contact) whose contact was detected at sample `detected`:
///
/// * **start** (first touch): the force's last non-positive sample at or before
///   `detected` is followed by its first positive one; the touch is where the first ramp
///   of the force (the line through the first two positive samples) extrapolates to zero,
///   kept within that sample interval.
/// * **end**: the first sample after the touch from which the force rate `ΔF/Δt` over the
///   next [`TRANSITION_RATE_SPAN_S`] (at least one interval) is at most
///   [`TRANSITION_RATE_FRACTION`] of its largest value since the touch — the force has
///   stopped rising at the rate the impact drove it (a peak, a plateau, or a fall). The
///   rate is taken over that span, not over one sample interval, so the zone does not
///   depend on the control rate: a step of the force at one fast cycle (a damping force
///   switching on at the touch, sensor noise) is not read as the transition's rate.
/// * **impulse**: `∫ |F| dt` over the zone (trapezoid rule, `F = 0` at the touch); **peak**:
///   the largest force in it.
///
/// `None` when the record does not show a touch (no positive force at `detected`, or in
/// contact from its first sample) or the force is still rising at the rate of the
/// transition when the record ends.
pub fn contact_window(t: &[f64], f: &[f64], detected: usize) -> Option<ContactWindow> {
    let n = t.len().min(f.len());
    if detected >= n || f[detected] <= 0.0 {
        return None;
    }
    let s = (0..=detected).rev().find(|&k| f[k] <= 0.0)?;
    let p = s + 1; // first positive sample
    let step = |j: usize| (f[j + 1] - f[j]) / (t[j + 1] - t[j]);
    // The rate over the span from sample j (None when the record ends within it).
    let ahead =
        |j: usize| (j + 1..n).find(|&k| t[k] - t[j] >= TRANSITION_RATE_SPAN_S * (1.0 - 1e-9));
    let rate = |j: usize| ahead(j).map(|k| (f[k] - f[j]) / (t[k] - t[j]));
    let start = if p + 1 < n && f[p + 1] > f[p] {
        (t[p] - f[p] / step(p)).clamp(t[s], t[p])
    } else {
        t[s] + (t[p] - t[s]) * (-f[s] / (f[p] - f[s]))
    };
    let mut max_rate = rate(s)?;
    let mut end = None;
    for j in p..n - 1 {
        let r = rate(j)?;
        if r <= TRANSITION_RATE_FRACTION * max_rate {
            end = Some(j);
            break;
        }
        max_rate = max_rate.max(r);
    }
    let e = end?;
    let mut tt = vec![start];
    let mut ff = vec![0.0];
    tt.extend_from_slice(&t[p..=e]);
    ff.extend_from_slice(&f[p..=e]);
    Some(ContactWindow {
        start,
        end: t[e],
        impulse: impulse(&tt, &ff),
        peak: ff.iter().copied().fold(0.0, f64::max),
    })
}

/// Least-squares slope of `y` against `x` through the origin (0 when every `x` is 0): the
/// static gain of a response, e.g. the velocity per unit force of accommodation (eq. 4-2)
/// or the displacement per unit force of a virtual spring (eq. 4-4).
pub fn slope_through_origin(x: &[f64], y: &[f64]) -> f64 {
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    if sxx == 0.0 {
        return 0.0;
    }
    x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_known_signals() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
        // First order: the 2 % band at ln 50 s, the 5 % band at ln 20 s.
        let ts = settling_time(&t, &y, 1.0, 0.02).unwrap();
        assert!((ts - 50f64.ln()).abs() < 0.011, "{ts}");
        let ts5 = settling_time(&t, &y, 1.0, 0.05).unwrap();
        assert!((ts5 - 20f64.ln()).abs() < 0.011, "{ts5}");
        assert_eq!(overshoot_pct(&y, 1.0), 0.0);
        assert!((overshoot_pct(&[0.0, 1.2, 1.0], 1.0) - 20.0).abs() < 1e-9);
        assert!((impulse(&[0.0, 1.0, 2.0], &[1.0, 1.0, 1.0]) - 2.0).abs() < 1e-12);
        assert!((slope_through_origin(&[1.0, 2.0], &[2.0, 4.0]) - 2.0).abs() < 1e-12);
        assert!(rms_error(&[1.0, 1.0], &[0.0, 0.0]) == 1.0);
    }

    #[test]
    fn time_to_target_interpolates_the_crossing() {
        // A ramp of 2 per s reaches 3 at 1.5 s, between the samples at 1 s and 2 s.
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [0.0, 2.0, 4.0, 6.0];
        assert!((time_to_target(&t, &y, 3.0).unwrap() - 1.5).abs() < 1e-12);
        // From above, measured from t[0].
        let t2 = [10.0, 11.0, 12.0];
        assert!((time_to_target(&t2, &[5.0, 3.0, 1.0], 2.0).unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(time_to_target(&t, &y, 0.0), Some(0.0));
        assert_eq!(time_to_target(&t, &y, 7.0), None);
        assert_eq!(time_to_target(&[], &[], 1.0), None);
    }

    #[test]
    fn time_to_band_enters_the_band_a_converging_response_never_leaves() {
        // 10 (1 − e^(−t)) never reaches 10; it enters 9.8..10.2 at t = ln 50 = 3.91 s.
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|&x| 10.0 * (1.0 - (-x).exp())).collect();
        assert_eq!(time_to_target(&t, &y, 10.0), None);
        let tb = time_to_band(&t, &y, 10.0, 0.02).unwrap();
        assert!((tb - 50f64.ln()).abs() < 1e-4, "{tb}");
        // From above, and already inside.
        assert!(
            (time_to_band(&[0.0, 1.0], &[12.0, 10.0], 10.0, 0.05).unwrap() - 0.75).abs() < 1e-12
        );
        assert_eq!(
            time_to_band(&[0.0, 1.0], &[9.9, 10.0], 10.0, 0.02),
            Some(0.0)
        );
        assert_eq!(time_to_band(&[], &[], 10.0, 0.02), None);
    }

    /// A sine of period 200 samples and its copy shifted by a non-integer number of
    /// samples, both ways: the lag comes back to a few thousandths of a sample.
    #[test]
    fn signed_lag_finds_a_sub_sample_shift_both_ways() {
        let w = core::f64::consts::TAU / 200.0;
        let r: Vec<f64> = (0..1000).map(|i| (w * i as f64).sin()).collect();
        for shift in [12.3, -7.6, 0.4, 0.0] {
            let d: Vec<f64> = (0..1000).map(|i| (w * (i as f64 - shift)).sin()).collect();
            let l = lag(&r, &d, 50).unwrap();
            assert!((l - shift).abs() < 0.005, "shift {shift}: lag {l}");
        }
        // A rectified sine, as eq. 4-12, delayed by 3.7 samples.
        let rs = |x: f64| (w * 0.5 * x).sin().abs();
        let r: Vec<f64> = (0..1000).map(|i| rs(i as f64)).collect();
        let d: Vec<f64> = (0..1000).map(|i| rs(i as f64 - 3.7)).collect();
        let l = lag(&r, &d, 50).unwrap();
        assert!((l - 3.7).abs() < 0.05, "rectified: {l}");
    }

    #[test]
    fn lag_fails_where_it_cannot_be_measured() {
        let w = core::f64::consts::TAU / 200.0;
        let r: Vec<f64> = (0..1000).map(|i| (w * i as f64).sin()).collect();
        let d: Vec<f64> = (0..1000).map(|i| (w * (i as f64 - 30.0)).sin()).collect();
        // The true lag (30) is outside a ±20 search: the best shift sits on the edge.
        assert_eq!(lag(&r, &d, 20), None);
        // A constant response correlates with nothing.
        assert_eq!(lag(&r, &vec![1.0; 1000], 20), None);
        // An inverted copy within a quarter period correlates negatively everywhere.
        let inv: Vec<f64> = r.iter().map(|v| -v).collect();
        assert_eq!(lag(&r, &inv, 20), None);
        assert_eq!(lag(&[1.0, 2.0], &[1.0, 2.0], 5), None);
    }

    /// Samples every 0.1 s; touch at 1.05 s, a ramp of 10 N/s to 2.0 s (the approach),
    /// then a plateau: the zone is 1.05..2.0 s, its impulse the triangle ½·9.5 N·0.95 s,
    /// its peak 9.5 N.
    #[test]
    fn contact_window_of_a_hand_built_ramp_and_plateau() {
        let t: Vec<f64> = (0..40).map(|k| k as f64 * 0.1).collect();
        let f: Vec<f64> = t
            .iter()
            .map(|&t| (10.0 * (t.min(2.0) - 1.05)).max(0.0))
            .collect();
        // Detected (threshold 2 N) at the sample at 1.3 s.
        let w = contact_window(&t, &f, 13).unwrap();
        assert!((w.start - 1.05).abs() < 1e-9, "{w:?}");
        assert!((w.end - 2.0).abs() < 1e-9, "{w:?}");
        assert!((w.duration() - 0.95).abs() < 1e-9);
        assert!((w.peak - 9.5).abs() < 1e-9);
        assert!((w.impulse - 0.5 * 9.5 * 0.95).abs() < 1e-9, "{}", w.impulse);
    }

    /// A touch, a faster push by the controller, an overshoot and its decay: the zone ends
    /// at the peak (the rate turns negative), and only the force inside it counts.
    #[test]
    fn contact_window_ends_at_the_first_peak() {
        let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.1).collect();
        let f: Vec<f64> = t
            .iter()
            .map(|&t| match t {
                t if t < 1.0 => 0.0,
                t if t < 1.5 => 4.0 * (t - 1.0),
                t if t < 2.5 => 2.0 + 20.0 * (t - 1.5),
                t => 22.0 - 2.0 * (t - 2.5),
            })
            .collect();
        let w = contact_window(&t, &f, 12).unwrap();
        assert!(
            (w.start - 1.0).abs() < 1e-9 && (w.end - 2.5).abs() < 1e-9,
            "{w:?}"
        );
        assert!((w.peak - 22.0).abs() < 1e-9);
        let expected = 0.5 * 2.0 * 0.5 + 0.5 * (2.0 + 22.0) * 1.0;
        assert!((w.impulse - expected).abs() < 1e-9, "{}", w.impulse);
        // A slow creep after the transient (under 10 % of the peak rate) ends it too.
        let g: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    0.0
                } else {
                    10.0 * (t.min(2.0) - 1.0) + 0.5 * (t - 1.0)
                }
            })
            .collect();
        let w = contact_window(&t, &g, 12).unwrap();
        assert!((w.end - 2.0).abs() < 1e-9, "{w:?}");
    }

    /// A 0.5 N damping step at the touch (the contact's damper switching on), then the
    /// ramp of the approach into the spring (22 N/s), then a plateau at 9.3 N reached
    /// 0.4 s after the touch: sampled at 15, 50, 200 and 500 Hz, the zone is the same to
    /// within one thesis period. (Measured over one sample interval, the step reads as
    /// 250 N/s at 500 Hz, the ramp falls under 10 % of it, and the zone ends at once.)
    #[test]
    fn the_contact_window_does_not_depend_on_the_sample_rate() {
        let force = |t: f64| {
            if t <= 1.0 {
                0.0
            } else {
                (0.5 + 22.0 * (t - 1.0)).min(9.3)
            }
        };
        let end = 1.0 + (9.3 - 0.5) / 22.0;
        for rate in [15.0, 50.0, 200.0, 500.0] {
            let t: Vec<f64> = (0..(4.0 * rate) as usize)
                .map(|k| k as f64 / rate)
                .collect();
            let f: Vec<f64> = t.iter().map(|&t| force(t)).collect();
            let detected = t.iter().position(|&t| force(t) > 2.0).unwrap();
            let w = contact_window(&t, &f, detected).unwrap();
            assert!((w.end - end).abs() <= 1.0 / 15.0 + 1e-9, "{rate} Hz: {w:?}");
            assert!(
                (w.start - 1.0).abs() <= 1.0 / rate + 1e-9,
                "{rate} Hz: {w:?}"
            );
            // ∫|F| dt over the zone found, on a fine grid: the trapezoid of the samples
            // agrees to the sampling's resolution.
            let fine = 100_000;
            let exact: f64 = (0..fine)
                .map(|k| force(1.0 + (w.end - 1.0) * (k as f64 + 0.5) / fine as f64))
                .sum::<f64>()
                * (w.end - 1.0)
                / fine as f64;
            assert!(
                (w.impulse - exact).abs() < 0.05 * exact,
                "{rate} Hz: {w:?} vs {exact}"
            );
        }
    }

    #[test]
    fn contact_window_fails_without_a_touch_or_an_end() {
        let t: Vec<f64> = (0..30).map(|k| k as f64 * 0.1).collect();
        // In contact from the first sample: no touch in the record.
        assert_eq!(contact_window(&t, &vec![5.0; 30], 10), None);
        // Never touches.
        assert_eq!(contact_window(&t, &vec![0.0; 30], 10), None);
        // Still ramping when the record ends.
        let ramp: Vec<f64> = t.iter().map(|&t| (t - 1.0).max(0.0)).collect();
        assert_eq!(contact_window(&t, &ramp, 15), None);
        assert_eq!(contact_window(&t, &ramp, 99), None);
    }

    #[test]
    fn excess_area_counts_only_the_force_above_its_reference() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [0.0, 3.0, 1.0, 2.0];
        let r = [1.0, 1.0, 1.0, 1.0];
        // Excess 0, 2, 0, 1: trapezoids 1 + 1 + 0.5.
        assert!((excess_area(&t, &y, &r) - 2.5).abs() < 1e-12);
    }

    #[test]
    fn degenerate_series() {
        assert_eq!(settling_time(&[], &[], 1.0, 0.02), None);
        assert_eq!(
            settling_time(&[0.0, 1.0], &[1.0, 1.0], 1.0, 0.02),
            Some(0.0)
        );
        assert_eq!(settling_time(&[0.0, 1.0], &[1.0, 0.0], 1.0, 0.02), None);
        // A time axis shorter than the signal never indexes past its end.
        assert_eq!(settling_time(&[0.0], &[0.0, 1.0], 1.0, 0.02), None);
        assert_eq!(overshoot_pct(&[3.0], 0.0), 0.0);
        assert!((overshoot_pct(&[0.0, -1.5], -1.0) - 50.0).abs() < 1e-9);
        assert_eq!(rms_error(&[], &[1.0]), 0.0);
        assert_eq!(impulse(&[0.0], &[1.0]), 0.0);
        assert_eq!(slope_through_origin(&[0.0, 0.0], &[1.0, 2.0]), 0.0);
    }
}
