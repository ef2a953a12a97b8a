//! Comparisons of recorded runs: how closely two runs of the same task agree sample by
//! sample (the reduced against the coupled model, section 5.4.5), and the output
//! torque–speed operating points a run demands (figure 5-13) for the envelopes of
//! [`crate::envelope`].

use fmc_criteria::envelope::OperatingPoint;
use serde::Serialize;

use crate::error::FmaError;
use crate::sim::Run;

/// How closely two runs of the same task agree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Agreement {
    /// Largest |Δq|, rad.
    pub max_dq: f64,
    /// Largest |Δq̇|, rad/s.
    pub max_dqd: f64,
    /// RMS of the prime-mover speed difference relative to the RMS speed, per prime mover.
    pub rel_rms_dqd_m: [f64; 2],
    /// The same, leaving out the 50 ms after every weight switch of either run.
    pub rel_rms_dqd_m_settled: [f64; 2],
    /// RMS of `|Δq̇_M|` over RMS of `|q̇_M|` (the prime-mover speed vector), leaving out
    /// the 50 ms after every weight switch.
    pub rel_rms_speed_settled: f64,
    /// Largest |Δv| relative to the largest |v|, per prime mover.
    pub rel_max_dv: [f64; 2],
}

/// Compares two recorded runs of a two-prime-mover actuator sample by sample (section
/// 5.4.5 expects the reduced model of eq. 5-23 and the coupled model to agree when the
/// internal motion is held).
///
/// # Errors
/// [`FmaError::InvalidParameter`] unless both runs are recorded, of one length, with two
/// prime movers.
pub fn agreement(a: &Run, b: &Run) -> Result<Agreement, FmaError> {
    if a.samples.len() != b.samples.len()
        || a.samples.is_empty()
        || a.n_motors != 2
        || b.n_motors != 2
    {
        return Err(FmaError::InvalidParameter {
            name: "runs",
            reason: "two recorded runs of the same length with two prime movers are needed",
        });
    }
    let mut r = Agreement {
        max_dq: 0.0,
        max_dqd: 0.0,
        rel_rms_dqd_m: [0.0; 2],
        rel_rms_dqd_m_settled: [0.0; 2],
        rel_rms_speed_settled: 0.0,
        rel_max_dv: [0.0; 2],
    };
    let (mut vec_num, mut vec_den) = (0.0, 0.0);
    let mut num = [0.0; 2];
    let mut den = [0.0; 2];
    let mut num_s = [0.0; 2];
    let mut den_s = [0.0; 2];
    let mut vmax = [0.0f64; 2];
    let mut dvmax = [0.0f64; 2];
    let mut last_switch = f64::NEG_INFINITY;
    for k in 0..a.samples.len() {
        let (x, y) = (&a.samples[k], &b.samples[k]);
        if k > 0 && (x.w != a.samples[k - 1].w || y.w != b.samples[k - 1].w) {
            last_switch = x.t;
        }
        r.max_dq = r.max_dq.max((x.q - y.q).abs());
        r.max_dqd = r.max_dqd.max((x.qd - y.qd).abs());
        for i in 0..2 {
            let d = x.qd_m[i] - y.qd_m[i];
            num[i] += d * d;
            den[i] += x.qd_m[i] * x.qd_m[i];
            if x.t - last_switch > 0.05 {
                num_s[i] += d * d;
                den_s[i] += x.qd_m[i] * x.qd_m[i];
                vec_num += d * d;
                vec_den += x.qd_m[i] * x.qd_m[i];
            }
            vmax[i] = vmax[i].max(x.v[i].abs());
            dvmax[i] = dvmax[i].max((x.v[i] - y.v[i]).abs());
        }
    }
    r.rel_rms_speed_settled = (vec_num / vec_den.max(f64::MIN_POSITIVE)).sqrt();
    for i in 0..2 {
        r.rel_rms_dqd_m[i] = (num[i] / den[i].max(f64::MIN_POSITIVE)).sqrt();
        r.rel_rms_dqd_m_settled[i] = (num_s[i] / den_s[i].max(f64::MIN_POSITIVE)).sqrt();
        r.rel_max_dv[i] = dvmax[i] / vmax[i].max(f64::MIN_POSITIVE);
    }
    Ok(r)
}

/// The output torque–speed points `(q̇, I q̈ + F + G + τ_ext)` of a recorded run: the
/// demanded operating points of figure 5-13, to classify against an envelope (eq. 5-32).
pub fn operating_points(run: &Run) -> Vec<OperatingPoint> {
    run.samples
        .iter()
        .map(|s| OperatingPoint {
            speed: s.qd,
            torque: s.tau_out,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classes::ActuatorClass;
    use crate::control::{ControlConfig, DesignModel};
    use crate::sim::{AsBuilt, ModelKind, SimConfig};
    use crate::task::DeburringTask;

    fn run(duration: f64, record: bool) -> Run {
        let cfg = SimConfig {
            duration,
            record,
            ..SimConfig::default()
        };
        ActuatorClass::Fva
            .build()
            .and_then(|a| {
                a.simulate(
                    ModelKind::Reduced,
                    &AsBuilt::thesis(),
                    &DesignModel::thesis(),
                    &ControlConfig::thesis(),
                    &DeburringTask::thesis(),
                    &cfg,
                )
            })
            .unwrap_or_else(|e| panic!("simulate: {e}"))
    }

    #[test]
    fn a_run_agrees_with_itself_and_mismatches_are_refused() {
        let a = run(0.2, true);
        let same = agreement(&a, &a).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(same.max_dq, 0.0);
        assert_eq!(same.rel_rms_dqd_m, [0.0; 2]);
        assert!(agreement(&a, &run(0.3, true)).is_err());
        assert!(agreement(&run(0.2, false), &run(0.2, false)).is_err());
        let points = operating_points(&a);
        assert_eq!(points.len(), a.samples.len());
        assert_eq!(points[5].speed, a.samples[5].qd);
        assert_eq!(points[5].torque, a.samples[5].tau_out);
    }
}
