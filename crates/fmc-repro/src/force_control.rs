//! Chapter 4: the report of the force-control experiments of [`crate::experiments`] —
//! the thesis's table 6-3 beside fmc's numbers ([`TABLE_6_3`]), every experiment's metrics
//! and stop reason, their series as CSV, a JSON summary and the figures of
//! [`crate::plot::experiment_figures`].

use std::path::Path;

use crate::error::ReproError;
use crate::experiments::{self, Experiment};
use crate::{plot, write_file};

/// One row of the thesis's table 6-3 and the metric of fmc's reproduction that
/// corresponds to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisRow {
    /// The quantity, with its unit.
    pub quantity: &'static str,
    /// The thesis's value.
    pub thesis: f64,
    /// The experiment ([`Experiment::name`]).
    pub experiment: &'static str,
    /// The metric key in that experiment.
    pub metric: &'static str,
}

const fn row(
    quantity: &'static str,
    thesis: f64,
    experiment: &'static str,
    metric: &'static str,
) -> ThesisRow {
    ThesisRow {
        quantity,
        thesis,
        experiment,
        metric,
    }
}

/// The rows of the thesis's table 6-3 (force regulation, sections 4.3 and 4.4; force
/// tracking, section 4.5).
pub const TABLE_6_3: &[ThesisRow] = &[
    row(
        "regulation settling time, pure force (s)",
        1.3,
        "force-regulation-compliant",
        "settling_time_s",
    ),
    row(
        "regulation impulse, pure force (N·s)",
        0.375,
        "force-regulation-compliant",
        "contact_impulse_Ns",
    ),
    row(
        "regulation settling time, compliant K=0.03 (s)",
        6.0,
        "compliant-kp-0.03",
        "settling_time_s",
    ),
    row(
        "regulation impulse, compliant K=0.03 (N·s)",
        10.0,
        "compliant-kp-0.03",
        "contact_impulse_Ns",
    ),
    row(
        "tracking lag, pure force (% period)",
        4.0,
        "force-tracking-pure",
        "lag_pct_period",
    ),
    row(
        "tracking impulse, pure force (N·s)",
        2.0,
        "force-tracking-pure",
        "contact_impulse_Ns",
    ),
    row(
        "tracking lag, compliant (% period)",
        4.0,
        "force-tracking-compliant",
        "lag_pct_period",
    ),
    row(
        "tracking impulse, compliant (N·s)",
        2.975,
        "force-tracking-compliant",
        "contact_impulse_Ns",
    ),
];

/// Runs the ten chapter-4 experiments ([`experiments::force_control`]): `robot` is the
/// robot file, `environments` the folder with `compliant-scale.toml` and `cork-pad.toml`.
///
/// # Errors
/// [`ReproError`] when a file cannot be read or a run fails.
pub fn run(robot: &Path, environments: &Path) -> Result<Vec<Experiment>, ReproError> {
    experiments::force_control(robot, environments)
}

/// The value of metric `key` of experiment `name` (`None` if either is missing or the
/// metric was not reached).
pub fn metric(exps: &[Experiment], name: &str, key: &str) -> Option<f64> {
    exps.iter()
        .find(|e| e.name == name)?
        .metrics
        .iter()
        .find(|(k, _)| *k == key)?
        .1
}

impl ThesisRow {
    /// fmc's value of this row among `exps`.
    pub fn value(&self, exps: &[Experiment]) -> Option<f64> {
        metric(exps, self.experiment, self.metric)
    }
}

/// One experiment as JSON: `{"name", "metrics": {key: value or null}, "stopped"}`.
pub fn experiment_json(e: &Experiment) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (k, v) in &e.metrics {
        map.insert(
            k.to_string(),
            v.map_or(serde_json::Value::Null, serde_json::Value::from),
        );
    }
    serde_json::json!({"name": e.name, "metrics": map, "stopped": e.stopped})
}

/// Every experiment as JSON: `{"experiments": [...]}` (what `summary.json` holds and
/// `fmc reproduce force-control --json` prints).
pub fn summary_json(exps: &[Experiment]) -> serde_json::Value {
    serde_json::json!({"experiments": exps.iter().map(experiment_json).collect::<Vec<_>>()})
}

/// An experiment's series as CSV: the column names, then one row per sample with six
/// decimals.
pub fn series_csv(e: &Experiment) -> String {
    let mut s = e.columns.join(",");
    s.push('\n');
    for row in &e.series {
        s.push_str(
            &row.iter()
                .map(|x| format!("{x:.6}"))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    s
}

/// Writes the reproduction into `dir` (made if missing): `<name>.csv` per experiment,
/// `summary.json`, the figures and `report.md`.
///
/// # Errors
/// [`ReproError::Io`], [`ReproError::Plot`] or [`ReproError::Json`] when something
/// cannot be written.
pub fn write_into(dir: &Path, exps: &[Experiment]) -> Result<(), ReproError> {
    crate::create_dir(dir)?;
    for e in exps {
        write_file(&dir.join(format!("{}.csv", e.name)), &series_csv(e))?;
    }
    write_file(
        &dir.join("summary.json"),
        &(serde_json::to_string_pretty(&summary_json(exps))? + "\n"),
    )?;
    let figures = plot::experiment_figures(dir, exps)?;
    write_file(&dir.join("report.md"), &report(exps, &figures))
}

/// `report.md` of the force-control reproduction: table 6-3 side by side, every
/// experiment's metrics and stop reason, and the figures (file names beside the report)
/// whose names start with the experiment's.
pub fn report(exps: &[Experiment], figures: &[String]) -> String {
    let show = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.3}"));
    let mut md = String::from(
        "# Chapter 4 force-control experiments on the simulated testbed\n\n\
         Generated by `fmc reproduce force-control` (or `fmc reproduce`). Readings of the \
         thesis and the parameters are in `docs/control.md`.\n\n\
         ## Table 6-3, thesis vs fmc\n\n| quantity | thesis | fmc |\n| --- | ---: | ---: |\n",
    );
    for r in TABLE_6_3 {
        md += &format!(
            "| {} | {} | {} |\n",
            r.quantity,
            r.thesis,
            show(r.value(exps))
        );
    }
    md += "\n## Every experiment\n\n";
    for e in exps {
        md += &format!("### {}\n\nstopped: {}\n\n", e.name, e.stopped);
        for (k, v) in &e.metrics {
            md += &format!("- `{k}` = {}\n", show(*v));
        }
        for f in figures
            .iter()
            .filter(|f| f.starts_with(&format!("{}-", e.name)))
        {
            md += &format!("\n![{f}]({f})\n");
        }
        md += "\n";
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp(name: &'static str, metrics: Vec<(&'static str, Option<f64>)>) -> Experiment {
        Experiment {
            name,
            metrics,
            stopped: "completed".into(),
            columns: &["t_s", "force_N"],
            series: vec![vec![0.0, 1.0], vec![0.1, 2.5]],
        }
    }

    #[test]
    fn table_rows_find_their_metrics() {
        let exps = [exp(
            "force-tracking-pure",
            vec![("lag_pct_period", Some(3.5)), ("contact_impulse_Ns", None)],
        )];
        assert_eq!(TABLE_6_3[4].value(&exps), Some(3.5));
        assert_eq!(TABLE_6_3[5].value(&exps), None);
        assert_eq!(TABLE_6_3[0].value(&exps), None);
        let md = report(&exps, &["force-tracking-pure-N.svg".into()]);
        assert!(md.contains("| tracking lag, pure force (% period) | 4 | 3.500 |"));
        assert!(md.contains("- `contact_impulse_Ns` = —"));
        assert!(md.contains("![force-tracking-pure-N.svg](force-tracking-pure-N.svg)"));
    }

    #[test]
    fn json_and_csv_of_an_experiment() {
        let e = exp("x", vec![("a_s", Some(1.0)), ("b_N", None)]);
        let v = summary_json(std::slice::from_ref(&e));
        assert_eq!(v["experiments"][0]["name"], "x");
        assert_eq!(v["experiments"][0]["metrics"]["a_s"], 1.0);
        assert!(v["experiments"][0]["metrics"]["b_N"].is_null());
        assert_eq!(
            series_csv(&e),
            "t_s,force_N\n0.000000,1.000000\n0.100000,2.500000\n"
        );
    }
}
