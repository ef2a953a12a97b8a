//! Response metrics of recorded time series: the quantities by which the thesis reports
//! its force-regulation and force-tracking runs (sections 4.3..4.5, table 6-3) — settling
//! time, overshoot, the contact impulse `|F·Δt|`, the tracking lag as a share of the
//! reference's period — and the tracking-error RMS of table 5-5.
//!
//! All take plain slices (time in s, signal in SI), so they serve any recorder: the
//! simulated testbed, a hardware run, a multi-input actuator's samples. For the error
//! statistics of one series see [`TrackingStats`](crate::TrackingStats).
//!
//! ```
//! use fmc_criteria::response::{impulse, overshoot_pct, settling_time};
//! let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
//! let y: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
//! // A first-order step response enters the 2 % band at ln 50 ≈ 3.91 s, never overshoots.
//! let ts = settling_time(&t, &y, 1.0, 0.02).unwrap_or(f64::NAN);
//! assert!((ts - 50f64.ln()).abs() < 0.02);
//! assert_eq!(overshoot_pct(&y, 1.0), 0.0);
//! assert!((impulse(&[0.0, 1.0, 2.0], &[1.0, -1.0, 1.0]) - 2.0).abs() < 1e-12);
//! ```

/// The settling time: the time (s, from `t[0]`) after which `y` stays within `band`
/// (a fraction, e.g. 0.02 for the 2 % band of section 4.3) of `target`, or `None` if the
/// last sample is outside the band. `0` when every sample is inside.
pub fn settling_time(t: &[f64], y: &[f64], target: f64, band: f64) -> Option<f64> {
    let tol = (target * band).abs();
    let last_out = y.iter().rposition(|v| (v - target).abs() > tol);
    match last_out {
        None => t.first().map(|_| 0.0),
        Some(i) if i + 1 < y.len() && i + 1 < t.len() => Some(t[i + 1] - t[0]),
        Some(_) => None,
    }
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

/// The tracking lag (in samples, `0..=max_lag`) by cross-correlation: the delay of
/// `response` against `reference` that maximises their normalised cross-correlation
/// (the Pearson coefficient over the overlapping samples). Section 4.5 and table 6-3 give
/// it as a share of the reference's period. `0` for fewer than three samples.
pub fn lag_samples(reference: &[f64], response: &[f64], max_lag: usize) -> usize {
    let n = reference.len().min(response.len());
    if n < 3 {
        return 0;
    }
    let mut best = (0usize, f64::NEG_INFINITY);
    for lag in 0..=max_lag.min(n - 3) {
        let a = &reference[..n - lag];
        let b = &response[lag..n];
        let m = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / m, b.iter().sum::<f64>() / m);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            sab += (x - ma) * (y - mb);
            saa += (x - ma) * (x - ma);
            sbb += (y - mb) * (y - mb);
        }
        let c = if saa > 0.0 && sbb > 0.0 {
            sab / (saa * sbb).sqrt()
        } else {
            0.0
        };
        if c > best.1 {
            best = (lag, c);
        }
    }
    best.0
}

/// The impulse `∫ |y| dt` by the trapezoid rule over uniformly or non-uniformly spaced
/// samples: the thesis's contact impulse `|F·Δt|` (table 6-3) when `y` is a force excess.
pub fn impulse(t: &[f64], y: &[f64]) -> f64 {
    t.windows(2)
        .zip(y.windows(2))
        .map(|(tw, yw)| 0.5 * (yw[0].abs() + yw[1].abs()) * (tw[1] - tw[0]))
        .sum()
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
        let ts = settling_time(&t, &y, 1.0, 0.02).unwrap();
        assert!((ts - 4.0f64.ln().max(50f64.ln())).abs() < 0.02, "{ts}");
        assert_eq!(overshoot_pct(&y, 1.0), 0.0);
        assert!((overshoot_pct(&[0.0, 1.2, 1.0], 1.0) - 20.0).abs() < 1e-9);
        let r: Vec<f64> = t.iter().map(|t| (t * 2.0).sin()).collect();
        let d: Vec<f64> = t.iter().map(|t| ((t - 0.3) * 2.0).sin()).collect();
        assert_eq!(lag_samples(&r, &d, 100), 30);
        assert!((impulse(&[0.0, 1.0, 2.0], &[1.0, 1.0, 1.0]) - 2.0).abs() < 1e-12);
        assert!((slope_through_origin(&[1.0, 2.0], &[2.0, 4.0]) - 2.0).abs() < 1e-12);
        assert!(rms_error(&[1.0, 1.0], &[0.0, 0.0]) == 1.0);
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
        assert_eq!(lag_samples(&[1.0, 2.0], &[1.0, 2.0], 5), 0);
        assert_eq!(impulse(&[0.0], &[1.0]), 0.0);
        assert_eq!(slope_through_origin(&[0.0, 0.0], &[1.0, 2.0]), 0.0);
    }
}
