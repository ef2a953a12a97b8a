//! The metrics of a contact run (thesis chapter 4's measures: time to target, settling,
//! overshoot, the contact impulse over the contact-transition zone, tracking lag), from
//! the normal-force series of a run. The pure measures are in `fmc_criteria::response`.

use fmc_control::StopReason;
use fmc_criteria::response as metrics;
use fmc_math::nalgebra::Vector3;
use fmc_task::{AxisSpec, FixtureGeometry, PhaseLaw, PhaseSpec, Profile, Task};

use crate::run::CycleRecord;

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
    /// Time from contact until the true force first enters the 2 % band about a constant
    /// reference, s (interpolated between cycles): "target achieved" to within 2 %, which
    /// a force that converges from below without crossing its reference reaches where
    /// [`ContactMetrics::time_to_target_s`] never does.
    pub time_to_band_2pct_s: Option<f64>,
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
    /// Why the run ended: completed, or the safe stop ([`Ending::code`]: `completed` or
    /// the stop's code).
    pub stopped: Ending,
}

/// How a run ended: it completed, or a safe stop ended it. Shown (and serialized) as its
/// [`Ending::code`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Ending {
    /// The run ran its whole duration.
    #[default]
    Completed,
    /// A safe stop ended it.
    Stopped(StopReason),
}

impl Ending {
    /// The ending of a run that stopped at `stop` (`None`: it completed).
    pub fn of(stop: Option<StopReason>) -> Ending {
        stop.map_or(Ending::Completed, Ending::Stopped)
    }

    /// `completed`, or the stop's code ([`StopReason::code`]: `force-limit`, ...).
    pub fn code(&self) -> &'static str {
        match self {
            Ending::Completed => "completed",
            Ending::Stopped(r) => r.code(),
        }
    }

    /// The safe stop, if one ended the run.
    pub fn stop(&self) -> Option<StopReason> {
        match self {
            Ending::Completed => None,
            Ending::Stopped(r) => Some(*r),
        }
    }
}

impl core::fmt::Display for Ending {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.code())
    }
}

impl PartialEq<&str> for Ending {
    fn eq(&self, other: &&str) -> bool {
        self.code() == *other
    }
}

impl serde::Serialize for Ending {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.code())
    }
}

/// The metrics as a map of [`ContactMetrics::pairs`] (`null` where `None`) and `stopped`.
impl serde::Serialize for ContactMetrics {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(16))?;
        for (k, v) in self.pairs() {
            m.serialize_entry(k, &v)?;
        }
        m.serialize_entry("stopped", &self.stopped)?;
        m.end()
    }
}

/// The metrics as a map of [`MotionMetrics::pairs`] (`null` where `None`).
impl serde::Serialize for MotionMetrics {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(6))?;
        for (k, v) in self.pairs() {
            m.serialize_entry(k, &v)?;
        }
        m.end()
    }
}

impl ContactMetrics {
    /// The metrics as `(key, value)`, the unit at the end of the key (`_s`, `_N`, `_Ns`,
    /// `_pct`, `_pct_period`: the keys of `fmc run --json` and of the reproduction
    /// reports); `None` where a metric does not apply or was not reached.
    pub fn pairs(&self) -> [(&'static str, Option<f64>); 15] {
        [
            ("contact_time_s", self.contact_time_s),
            ("final_force_N", Some(self.final_force_n)),
            ("time_to_target_s", self.time_to_target_s),
            ("time_to_band_2pct_s", self.time_to_band_2pct_s),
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
    let mut m = ContactMetrics {
        contact_time_s: contact,
        stopped: Ending::of(stop),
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
        m.time_to_band_2pct_s = metrics::time_to_band(&t, &f, target, 0.02);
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

/// The phases of `task` that control force: task-frame phases with a force-controlled
/// translation (indices into [`Task::phases`]). A run's force metrics are taken over these
/// ([`run_metrics`]).
pub fn force_phases(task: &Task) -> Vec<usize> {
    task.phases
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            matches!(&p.law, PhaseLaw::TaskFrame { force: Some(_), axes, .. }
                if axes[..3].iter().any(AxisSpec::is_force))
        })
        .map(|(i, _)| i)
        .collect()
}

/// Whether a phase's law makes the tool give way to an external force (a hand push):
/// accommodation, spring, fixtures, admittance, impedance, active stiffness.
fn yields_to_push(law: &PhaseLaw) -> bool {
    matches!(
        law,
        PhaseLaw::Accommodation { .. }
            | PhaseLaw::Spring { .. }
            | PhaseLaw::Fixture { .. }
            | PhaseLaw::Admittance { .. }
            | PhaseLaw::Impedance { .. }
            | PhaseLaw::ActiveStiffness { .. }
    )
}

/// The [`ContactMetrics`] of a cell run of `task`: the contact transition (impulse, its
/// peak and window) and the peak force over the whole record (the touch comes in the
/// approach, before any force phase), every other force measure over the cycles of the
/// force-controlled phases only ([`force_phases`]; the whole record for a task with none):
/// the final force is the mean of the last second of force control, not of a retract.
pub fn run_metrics(
    task: &Task,
    records: &[CycleRecord],
    contact: Option<f64>,
    stop: Option<StopReason>,
) -> ContactMetrics {
    let all: Vec<(f64, f64, f64)> = records
        .iter()
        .map(|r| (r.t, r.normal_force, r.reference))
        .collect();
    let whole = task_metrics(task, &all, contact, stop);
    let phases = force_phases(task);
    if phases.is_empty() {
        return whole;
    }
    let forced: Vec<(f64, f64, f64)> = records
        .iter()
        .filter(|r| phases.contains(&r.phase))
        .map(|r| (r.t, r.normal_force, r.reference))
        .collect();
    let mut m = task_metrics(task, &forced, contact, stop);
    m.contact_impulse_ns = whole.contact_impulse_ns;
    m.contact_peak_force_n = whole.contact_peak_force_n;
    m.contact_window_s = whole.contact_window_s;
    m.peak_force_n = whole.peak_force_n;
    if forced.is_empty() {
        m.final_force_n = whole.final_force_n;
    }
    m
}

/// The motion metrics of a run, for every task (SI; `None` where a metric does not
/// apply). Positions are the tool point's: the true one in a simulated world, the
/// commanded one on hardware ([`CycleRecord::position`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MotionMetrics {
    /// The largest distance of the tool from where its phase began (the commanded
    /// position at the phase's first cycle), m (over every phase; a phase entered again
    /// starts again).
    pub tool_displacement_max_m: f64,
    /// The largest tool speed between two cycles, m/s.
    pub tool_speed_max_m_per_s: f64,
    /// RMS distance of the tool from the path its phases command, m: from a fixture's
    /// plane or line, and in a task-frame phase the deviation along the held and
    /// position-controlled translations (the velocity- and force-controlled ones are
    /// free). Each phase's path starts at the commanded position of its first cycle, so
    /// the servo's lag behind the command (at a phase switch: the tool still moving on)
    /// counts. `None` when no phase commands a path (accommodation, spring, admittance,
    /// impedance, active stiffness).
    pub path_error_rms_m: Option<f64>,
    /// The largest of those distances, m.
    pub path_error_max_m: Option<f64>,
    /// The largest distance of the tool from where its phase began in the phases that
    /// give way to an external force (accommodation, spring, fixtures, admittance,
    /// impedance, active stiffness), m: the displacement under a hand push. `None`
    /// without such a phase.
    pub push_displacement_max_m: Option<f64>,
    /// The largest measured force (magnitude of the three force components) in those
    /// phases, N: the push that displaced it.
    pub push_force_max_n: Option<f64>,
}

impl MotionMetrics {
    /// The metrics as `(key, value)`, the unit at the end of the key (the keys of `fmc run
    /// --json`).
    pub fn pairs(&self) -> [(&'static str, Option<f64>); 6] {
        [
            (
                "tool_displacement_max_m",
                Some(self.tool_displacement_max_m),
            ),
            ("tool_speed_max_m_per_s", Some(self.tool_speed_max_m_per_s)),
            ("path_error_rms_m", self.path_error_rms_m),
            ("path_error_max_m", self.path_error_max_m),
            ("push_displacement_max_m", self.push_displacement_max_m),
            ("push_force_max_N", self.push_force_max_n),
        ]
    }
}

/// The distance of `p` from the path `phase` commands, m, `t` s into the phase, which
/// began with the tool at `start`; `None` when the phase commands no path.
fn path_error(phase: &PhaseSpec, start: &Vector3<f64>, p: &Vector3<f64>, t: f64) -> Option<f64> {
    let off_line = |a: &Vector3<f64>, u: &Vector3<f64>| {
        let u = u.normalize();
        let d = p - a;
        (d - u * u.dot(&d)).norm()
    };
    match &phase.law {
        PhaseLaw::Fixture { geometry, .. } => Some(match geometry {
            FixtureGeometry::PlaneNormal(n) => (p - start).dot(&n.normalize()).abs(),
            FixtureGeometry::PlanePoints([a, b, c]) => {
                (p - a).dot(&(b - a).cross(&(c - a)).normalize()).abs()
            }
            FixtureGeometry::LineDirection(u) => off_line(start, u),
            FixtureGeometry::LinePoints([a, b]) => off_line(a, &(b - a)),
        }),
        PhaseLaw::TaskFrame { axes, .. } => {
            // The offset from the start in the task frame, against the commanded one on
            // the constrained translations.
            let local = phase.frame.inverse() * (p - start);
            let mut sum = 0.0;
            let mut any = false;
            for (i, axis) in axes[..3].iter().enumerate() {
                let want = match axis {
                    AxisSpec::Hold => 0.0,
                    AxisSpec::Position(profile) => profile.value(t),
                    AxisSpec::Force(_) | AxisSpec::Velocity(_) => continue,
                };
                any = true;
                sum += (local[i] - want).powi(2);
            }
            any.then(|| sum.sqrt())
        }
        _ => None,
    }
}

/// The [`MotionMetrics`] of a run of `task` from its records.
pub fn motion_metrics(task: &Task, records: &[CycleRecord]) -> MotionMetrics {
    let mut m = MotionMetrics::default();
    let (mut sq, mut n_path, mut max_path) = (0.0, 0usize, 0.0f64);
    let (mut push_d, mut push_f): (Option<f64>, Option<f64>) = (None, None);
    let mut start = records.first().map_or_else(Vector3::zeros, |r| r.commanded);
    let mut t_start = records.first().map_or(0.0, |r| r.t);
    for (k, r) in records.iter().enumerate() {
        if k > 0 {
            let prev = &records[k - 1];
            if r.phase != prev.phase {
                // The phase's path starts where the command stood when it began (the
                // tool itself may still be catching up with the previous phase's motion:
                // that lag counts as path error).
                start = r.commanded;
                t_start = prev.t;
            }
            let dt = r.t - prev.t;
            if dt > 0.0 {
                m.tool_speed_max_m_per_s = m
                    .tool_speed_max_m_per_s
                    .max((r.position - prev.position).norm() / dt);
            }
        }
        let d = (r.position - start).norm();
        m.tool_displacement_max_m = m.tool_displacement_max_m.max(d);
        let Some(phase) = task.phases.get(r.phase) else {
            continue;
        };
        if let Some(e) = path_error(phase, &start, &r.position, r.t - t_start) {
            sq += e * e;
            n_path += 1;
            max_path = max_path.max(e);
        }
        if yields_to_push(&phase.law) {
            let f = Vector3::new(r.measured[0], r.measured[1], r.measured[2]).norm();
            push_d = Some(push_d.unwrap_or(0.0).max(d));
            push_f = Some(push_f.unwrap_or(0.0).max(f));
        }
    }
    if n_path > 0 {
        m.path_error_rms_m = Some((sq / n_path as f64).sqrt());
        m.path_error_max_m = Some(max_path);
    }
    m.push_displacement_max_m = push_d;
    m.push_force_max_n = push_f;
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
    fn an_ending_is_its_code() {
        assert_eq!(Ending::of(None), Ending::Completed);
        assert_eq!(Ending::Completed.code(), "completed");
        let e = Ending::of(Some(StopReason::Requested));
        assert_eq!(
            (e.code(), e.stop()),
            ("requested", Some(StopReason::Requested))
        );
        assert_eq!(e.to_string(), "requested");
        assert_eq!(e, "requested");
    }

    #[test]
    fn regulation_metrics_of_a_hand_built_record() {
        let s = regulation();
        let m = contact_metrics(&s, Some(1.2), Some(10.0), None, 0.1, None);
        assert_eq!(m.stopped, "completed");
        // 10 N is reached at 2.0 s, 0.8 s after the detection at 1.2 s.
        assert!((m.time_to_target_s.unwrap() - 0.8).abs() < 1e-9, "{m:?}");
        // 9.8 N, the 2 % band's near edge, at 1.98 s.
        assert!(
            (m.time_to_band_2pct_s.unwrap() - 0.78).abs() < 1e-9,
            "{m:?}"
        );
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

    /// A slide along x (y, z held) 0.1 mm off its line in y, then a plane fixture
    /// (z held) 0.2 mm below its plane, pushed 5 mm along y by 3 N.
    #[test]
    fn motion_metrics_of_a_hand_built_record() {
        let text = r#"
name = "slide-then-fixture"
robot = "../robots/powercube.toml"
rate_hz = 10.0
duration_s = 2.0
[[phase]]
name = "slide"
kind = "move"
[phase.axes]
x = { velocity_m_per_s = 0.01 }
[phase.until]
after_s = 1.0
[[phase]]
name = "fixture"
kind = "plane-fixture"
normal = [0.0, 0.0, 1.0]
gain_m_per_s_per_n = 0.002
"#;
        let task = Task::parse(text, &fmc_testkit::fixture("tasks")).unwrap();
        assert!(force_phases(&task).is_empty());
        let record = |k: usize| {
            let t = k as f64 * 0.1;
            let (phase, position, push) = if k <= 10 {
                (0, Vector3::new(0.001 * k as f64, 1e-4, 0.0), 0.0)
            } else {
                let j = (k - 10) as f64;
                (1, Vector3::new(0.01, 1e-4 + 0.0005 * j, -2e-4), 3.0)
            };
            CycleRecord {
                t,
                measured: fmc_math::nalgebra::Vector6::new(0.0, push, 0.0, 0.0, 0.0, 0.0),
                normal_force: 0.0,
                reference: 0.0,
                position,
                commanded: position,
                du: fmc_math::nalgebra::Vector6::zeros(),
                phase,
            }
        };
        // An ideal servo: each cycle's command stands where the last cycle left the tool.
        let mut records: Vec<CycleRecord> = (0..=20).map(record).collect();
        for k in (1..records.len()).rev() {
            records[k].commanded = records[k - 1].position;
        }
        let m = motion_metrics(&task, &records);
        // 10 mm along x in the slide; 5 mm along y (and 0.2 mm down) under the push.
        assert!((m.tool_displacement_max_m - 0.01).abs() < 1e-9, "{m:?}");
        let pushed = (0.005f64.powi(2) + 2e-4f64.powi(2)).sqrt();
        assert!(
            (m.push_displacement_max_m.unwrap() - pushed).abs() < 1e-9,
            "{m:?}"
        );
        assert_eq!(m.push_force_max_n, Some(3.0));
        // Off the slide's line by 0.1 mm; off the fixture's plane (through where the phase
        // began, z = 0) by 0.2 mm.
        assert!((m.path_error_max_m.unwrap() - 2e-4).abs() < 1e-12, "{m:?}");
        let rms = m.path_error_rms_m.unwrap();
        assert!(rms > 1e-4 && rms < 2e-4, "{rms}");
        // 1 mm per 0.1 s in the slide (10 mm/s); the step into the fixture, 0.5 mm along y
        // and 0.2 mm down in 0.1 s, is slower (5.4 mm/s).
        let step = (0.0005f64.powi(2) + 2e-4f64.powi(2)).sqrt() / 0.1;
        assert!(
            (m.tool_speed_max_m_per_s - 0.01f64.max(step)).abs() < 1e-9,
            "{m:?}"
        );
    }

    #[test]
    fn run_metrics_take_the_force_measures_over_the_force_phases() {
        // The chapter-4 regulation task: approach, contact at 10 N, then a retract that
        // lifts off — the final force is that of the contact phase, not 0.
        let text = r#"
name = "regulate-then-retract"
robot = "../robots/powercube.toml"
rate_hz = 10.0
duration_s = 6.0
[approach]
speed_mm_per_s = 2.0
[law]
kind = "compliant"
kp_mm_per_lbf = 0.03
[reference]
kind = "constant"
value = 2.248
[retract]
after_contact_s = 3.0
distance_mm = 10.0
speed_mm_per_s = 10.0
"#;
        let task = Task::parse(text, &fmc_testkit::fixture("tasks")).unwrap();
        let names: Vec<&str> = task.phases.iter().map(|p| p.name.as_str()).collect();
        let contact = names.iter().position(|n| *n == "contact").unwrap();
        assert_eq!(force_phases(&task), vec![contact]);
        let records: Vec<CycleRecord> = (0..60)
            .map(|k| {
                let t = k as f64 * 0.1;
                let (phase, f) = match t {
                    t if t < 1.0 => (0, 0.0),
                    t if t < 4.0 => (contact, 10.0),
                    _ => (contact + 1, 0.0),
                };
                CycleRecord {
                    t,
                    measured: fmc_math::nalgebra::Vector6::zeros(),
                    normal_force: f,
                    reference: if phase == contact { 10.0 } else { 0.0 },
                    position: Vector3::zeros(),
                    commanded: Vector3::zeros(),
                    du: fmc_math::nalgebra::Vector6::zeros(),
                    phase,
                }
            })
            .collect();
        let m = run_metrics(&task, &records, Some(1.0), None);
        assert!((m.final_force_n - 10.0).abs() < 1e-12, "{m:?}");
        assert!(m.rms_error_n.abs() < 1e-12, "{m:?}");
        assert_eq!(m.peak_force_n, 10.0);
        let whole = task_metrics(
            &task,
            &records
                .iter()
                .map(|r| (r.t, r.normal_force, r.reference))
                .collect::<Vec<_>>(),
            Some(1.0),
            None,
        );
        assert_eq!(whole.final_force_n, 0.0, "the whole record ends lifted off");
    }
}
