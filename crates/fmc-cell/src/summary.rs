//! [`RunSummary`]: a run's metrics as text, one per line (what `fmc run` prints).

use std::fmt;

use fmc_task::Task;

use crate::run::CellRun;

/// A run's metrics as text ([`CellRun::summary`]): a heading naming the task, its rate and
/// duration, the backend and the cell; then one `key value` line a force and motion
/// metric (four significant digits; `-` where a metric does not apply), the force phases,
/// whether contact was made, why the run ended, and the stop's detail and a failed hold
/// when there is one.
#[derive(Debug, Clone, Copy)]
pub struct RunSummary<'a> {
    task: &'a Task,
    run: &'a CellRun,
}

impl CellRun {
    /// The run's [`RunSummary`] for `task`, the task it ran.
    pub fn summary<'a>(&'a self, task: &'a Task) -> RunSummary<'a> {
        RunSummary { task, run: self }
    }
}

/// A metric for a reader: four significant digits, exponent form below 1e-5
/// (`0.0002507`, `9.988`, `7.6e-6`).
fn significant(x: f64) -> String {
    fmc_math::text::num(format!("{x:.3e}").parse().unwrap_or(x))
}

/// A stop's value or limit as text: `-` when it is not a number.
fn stop_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4}")
    } else {
        "-".into()
    }
}

impl fmt::Display for RunSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (task, run) = (self.task, self.run);
        let m = &run.metrics;
        writeln!(
            f,
            "task {} ({} Hz, {} s, {} on cell {})",
            task.name, task.rate_hz, task.duration, run.backend, run.cell
        )?;
        let no_force = run.force_phases.is_empty();
        for (k, v) in m.pairs().into_iter().chain(run.motion.pairs()) {
            match v {
                Some(v) if !(no_force && k == "rms_error_N") => {
                    writeln!(f, "  {k:<24} {}", significant(v))?;
                }
                _ => writeln!(f, "  {k:<24} -")?,
            }
        }
        let phases = if no_force {
            "- (none: the metrics span the run)".to_string()
        } else {
            run.force_phases.join(", ")
        };
        writeln!(f, "  {:<24} {phases}", "force_phases")?;
        if let Some(c) = run.contact_made {
            writeln!(f, "  {:<24} {c}", "contact_made")?;
        }
        writeln!(f, "  {:<24} {}", "stopped", m.stopped)?;
        if let Some(r) = run.stop {
            let d = r.detail();
            writeln!(f, "  {:<24} {r}", "stop_reason")?;
            writeln!(
                f,
                "  {:<24} axis {} value {} limit {} cycle {}",
                "stop_detail",
                d.axis,
                stop_number(d.value),
                stop_number(d.limit),
                run.stop_cycle.map_or("-".into(), |k| k.to_string())
            )?;
        }
        if let Some(k) = run.hold_failed {
            writeln!(
                f,
                "  {:<24} {k} (the arm may not be holding)",
                "hold_failed"
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_read_with_four_significant_digits_and_stops_with_a_dash() {
        assert_eq!(significant(0.000_250_712), "0.0002507");
        assert_eq!(significant(9.987_654), "9.988");
        assert_eq!(significant(7.6e-6), "7.6e-6");
        assert_eq!(stop_number(f64::NAN), "-");
        assert_eq!(stop_number(1.5), "1.5000");
    }
}
