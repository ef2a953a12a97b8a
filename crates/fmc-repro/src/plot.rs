//! Every figure of the reproductions, as SVG through plotters: the two chart kinds —
//! [`line_chart`] (curves against a common axis) and [`envelope_chart`] (torque–speed
//! envelopes with their C ⊂ E ⊂ R regions, figure 5-12, and operating points, figure
//! 5-13) — and the figure sets built on them: [`experiment_figures`] for the chapter-4
//! experiments, [`task_figures`] for multi-input actuator runs (the counterparts of
//! figures 5-7..5-11) and [`reproduction_figures`] for the chapter-5 report.

use std::path::Path;

use fmc_criteria::envelope::{EnvelopeGrid, OperatingPoint, Region};
use fmc_fma::sim::{MAX_MOTORS, Run, Sample};
use plotters::prelude::*;

use crate::error::ReproError;
use crate::experiments::Experiment;
use crate::fma::Reproduction;

/// A plotting error on `path`, with the backend's message.
fn out<E: std::fmt::Debug>(path: &Path, e: E) -> ReproError {
    ReproError::Plot {
        path: path.to_path_buf(),
        message: format!("{e:?}"),
    }
}

/// One named curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A curve from a run's samples, decimated to at most `max_points`.
    pub fn from_run(
        label: impl Into<String>,
        run: &Run,
        max_points: usize,
        f: impl Fn(&Sample) -> f64,
    ) -> Series {
        let step = (run.samples.len() / max_points.max(1)).max(1);
        Series {
            label: label.into(),
            points: run
                .samples
                .iter()
                .step_by(step)
                .map(|s| (s.t, f(s)))
                .collect(),
        }
    }
}

fn bounds(path: &Path, series: &[Series]) -> Result<(f64, f64, f64, f64), ReproError> {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
            }
        }
    }
    if !(b.0.is_finite() && b.2.is_finite()) {
        return Err(ReproError::Plot {
            path: path.to_path_buf(),
            message: "no finite points".into(),
        });
    }
    let pad = |lo: f64, hi: f64| {
        let d = (hi - lo).abs().max(1e-9 * (1.0 + hi.abs()));
        (lo - 0.05 * d, hi + 0.05 * d)
    };
    let (x0, x1) = if b.1 > b.0 { (b.0, b.1) } else { pad(b.0, b.1) };
    let (y0, y1) = pad(b.2, b.3);
    Ok((x0, x1, y0, y1))
}

/// A line chart of several curves, written as SVG.
///
/// # Errors
/// [`ReproError::Plot`] when no curve has a finite point or the file cannot be written.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), ReproError> {
    let (x0, x1, y0, y1) = bounds(path, series)?;
    let root = SVGBackend::new(path, (960, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| out(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| out(path, e))?;
    for (k, s) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(|e| out(path, e))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| out(path, e))?;
    root.present().map_err(|e| out(path, e))?;
    Ok(())
}

/// A torque–speed envelope: the upper and lower torque boundaries of the C, E and R regions
/// (figure 5-12, eq. 5-32) and, if given, demanded operating points (figure 5-13).
///
/// # Errors
/// [`ReproError::Plot`] when the file cannot be written.
pub fn envelope_chart(
    path: &Path,
    title: &str,
    grid: &EnvelopeGrid,
    points: &[OperatingPoint],
) -> Result<(), ReproError> {
    let (s0, s1) = grid.speed_bounds();
    let (t0, t1) = grid.torque_bounds();
    let root = SVGBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d(s0..s1, t0..t1)
        .map_err(|e| out(path, e))?;
    chart
        .configure_mesh()
        .x_desc("output speed (rad/s)")
        .y_desc("output torque (N·m)")
        .draw()
        .map_err(|e| out(path, e))?;
    let names = [
        ("R (reserve)", 2usize, Region::Reserve),
        ("E (enhanced)", 1, Region::Enhanced),
        ("C (conservative)", 0, Region::Conservative),
    ];
    for (name, k, region) in names {
        let color = Palette99::pick(k).to_rgba();
        // The region as one polygon: the upper boundary left to right, the lower one back.
        let mut outline: Vec<(f64, f64)> = grid
            .upper_boundary(region)
            .into_iter()
            .filter_map(|(s, t)| t.map(|t| (s, t)))
            .collect();
        let lower: Vec<(f64, f64)> = grid
            .lower_boundary(region)
            .into_iter()
            .filter_map(|(s, t)| t.map(|t| (s, t)))
            .collect();
        outline.extend(lower.into_iter().rev());
        if outline.len() < 3 {
            continue;
        }
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline.clone(),
                color.mix(0.25).filled(),
            )))
            .map_err(|e| out(path, e))?
            .label(name)
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.5).filled())
            });
        outline.push(outline[0]);
        chart
            .draw_series(LineSeries::new(outline, color.stroke_width(2)))
            .map_err(|e| out(path, e))?;
    }
    if !points.is_empty() {
        let step = (points.len() / 2000).max(1);
        chart
            .draw_series(
                points
                    .iter()
                    .step_by(step)
                    .map(|p| Circle::new((p.speed, p.torque), 2, BLACK.mix(0.6).filled())),
            )
            .map_err(|e| out(path, e))?
            .label("task operating points")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| out(path, e))?;
    root.present().map_err(|e| out(path, e))?;
    Ok(())
}

/// The figures of section 5.4.4 for one or more runs (labels name the runs), written into
/// `dir` as `fig5-7-position.svg`, `fig5-7-position-error.svg`, `fig5-8-velocity.svg`,
/// `fig5-9-voltage.svg`, `fig5-10-speed.svg`, `fig5-10-kinetic-energy.svg`,
/// `fig5-11-torque.svg`. Returns the file names.
///
/// # Errors
/// [`ReproError::Io`] when `dir` cannot be made, [`ReproError::Plot`] for no runs or a
/// figure that cannot be written.
pub fn task_figures(dir: &Path, runs: &[(&str, &Run)]) -> Result<Vec<String>, ReproError> {
    crate::create_dir(dir)?;
    let first = runs
        .first()
        .ok_or_else(|| ReproError::Plot {
            path: dir.to_path_buf(),
            message: "no runs to plot".into(),
        })?
        .1;
    let max = 1200;
    let mut names = Vec::new();
    let mut emit =
        |name: &str, title: &str, y: &str, series: Vec<Series>| -> Result<(), ReproError> {
            line_chart(&dir.join(name), title, "time (s)", y, &series)?;
            names.push(name.to_string());
            Ok(())
        };
    let per_motor = |f: fn(&Sample) -> &[f64; MAX_MOTORS], what: &str| -> Vec<Series> {
        let mut v = Vec::new();
        for (label, run) in runs {
            for k in 0..run.n_motors {
                let lab = run.labels.get(k).copied().unwrap_or("?");
                v.push(Series::from_run(
                    format!("{what} {lab} ({label})"),
                    run,
                    max,
                    move |s| f(s)[k],
                ));
            }
        }
        v
    };
    let mut pos = vec![Series::from_run("planned", first, max, |s| s.q_des)];
    let mut vel = vec![Series::from_run("planned", first, max, |s| s.qd_des)];
    let mut err = Vec::new();
    for (label, run) in runs {
        pos.push(Series::from_run(*label, run, max, |s| s.q));
        vel.push(Series::from_run(*label, run, max, |s| s.qd));
        err.push(Series::from_run(*label, run, max, |s| s.q_des - s.q));
    }
    emit(
        "fig5-7-position.svg",
        "Position tracking (figure 5-7)",
        "q (rad)",
        pos,
    )?;
    emit(
        "fig5-7-position-error.svg",
        "Position error q_des − q (figure 5-7)",
        "error (rad)",
        err,
    )?;
    emit(
        "fig5-8-velocity.svg",
        "Velocity tracking (figure 5-8)",
        "q̇ (rad/s)",
        vel,
    )?;
    emit(
        "fig5-9-voltage.svg",
        "Prime-mover voltages (figure 5-9)",
        "v (V)",
        per_motor(|s| &s.v, "v"),
    )?;
    emit(
        "fig5-10-speed.svg",
        "Prime-mover speeds (figure 5-10)",
        "q̇_M (rad/s)",
        per_motor(|s| &s.qd_m, "speed"),
    )?;
    emit(
        "fig5-10-kinetic-energy.svg",
        "Rotor kinetic energies (figure 5-10)",
        "T (J)",
        per_motor(|s| &s.ke_m, "T"),
    )?;
    let mut tq = per_motor(|s| &s.tau_m, "K_m i");
    tq.push(Series::from_run("τ_ext (measured)", first, max, |s| {
        s.tau_ext
    }));
    emit(
        "fig5-11-torque.svg",
        "Prime-mover torques and external torque (figure 5-11)",
        "torque (N·m)",
        tq,
    )?;
    Ok(names)
}

/// The figures of the chapter-5 report: [`task_figures`] of the reduced run and of the
/// coupled run with the internal motion held, and `fig5-13-envelope.svg`, the FMA's
/// envelope with the task's operating points (figures 5-12, 5-13). Returns the file names.
///
/// # Errors
/// As [`task_figures`] and [`envelope_chart`].
pub fn reproduction_figures(dir: &Path, r: &Reproduction) -> Result<Vec<String>, ReproError> {
    let mut names = task_figures(
        dir,
        &[("reduced", &r.reduced), ("coupled", &r.coupled_held)],
    )?;
    envelope_chart(
        &dir.join("fig5-13-envelope.svg"),
        "FMA torque–speed envelope and the task's operating points (figures 5-12, 5-13)",
        &r.envelope,
        &r.operating_points(),
    )?;
    names.push("fig5-13-envelope.svg".to_string());
    Ok(names)
}

/// The unit suffix of a series column: `force_N` → `N`, `vx_m_s` → `m_s`,
/// `v_x_m_per_s` → `m_per_s`.
pub fn unit_of(column: &str) -> &str {
    if let Some(head) = column.strip_suffix("_m_s") {
        return &column[head.len() + 1..];
    }
    let head = column.find("_per_").unwrap_or(column.len());
    match column[..head].rfind('_') {
        Some(i) => &column[i + 1..],
        None => column,
    }
}

/// The figures of the chapter-4 experiments: one SVG per experiment and unit, every series
/// column with that unit (`force_N`, `reference_N` → `<name>-N.svg`) against time
/// (`t_s`). Experiments without a time column or without points are skipped. Returns the
/// file names, in `dir`.
///
/// # Errors
/// As [`line_chart`].
pub fn experiment_figures(dir: &Path, exps: &[Experiment]) -> Result<Vec<String>, ReproError> {
    let mut names = Vec::new();
    for e in exps {
        let Some(t_col) = e.columns.iter().position(|c| *c == "t_s") else {
            continue;
        };
        let mut units: Vec<&str> = Vec::new();
        for c in e.columns.iter().filter(|c| **c != "t_s") {
            let unit = unit_of(c);
            if !units.contains(&unit) {
                units.push(unit);
            }
        }
        for unit in units {
            let series: Vec<Series> = e
                .columns
                .iter()
                .enumerate()
                .filter(|(k, c)| *k != t_col && unit_of(c) == unit)
                .map(|(k, c)| Series {
                    label: (*c).to_string(),
                    points: e
                        .series
                        .iter()
                        .filter_map(|row| Some((*row.get(t_col)?, *row.get(k)?)))
                        .collect(),
                })
                .collect();
            if series.iter().all(|s| s.points.is_empty()) {
                continue;
            }
            let file = format!("{}-{unit}.svg", e.name);
            line_chart(
                &dir.join(&file),
                &format!("{} ({unit})", e.name),
                "t / s",
                unit,
                &series,
            )?;
            names.push(file);
        }
    }
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_is_written() {
        let dir = std::env::temp_dir().join(format!("fmc-repro-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.svg");
        let s = Series {
            label: "sin".into(),
            points: (0..100)
                .map(|k| (k as f64 * 0.1, (k as f64 * 0.1).sin()))
                .collect(),
        };
        line_chart(&p, "test", "x", "y", &[s]).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("<svg") && text.contains("sin"));
        assert!(line_chart(&p, "empty", "x", "y", &[]).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn units_of_columns() {
        assert_eq!(unit_of("force_N"), "N");
        assert_eq!(unit_of("vx_m_s"), "m_s");
        assert_eq!(unit_of("v_x_m_per_s"), "m_per_s");
        assert_eq!(unit_of("z_m"), "m");
        assert_eq!(unit_of("t"), "t");
    }

    #[test]
    fn one_figure_per_experiment_and_unit() {
        let dir = std::env::temp_dir().join(format!("fmc-repro-figs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = Experiment {
            name: "demo",
            metrics: vec![],
            stopped: "completed".into(),
            columns: &["t_s", "force_N", "reference_N", "z_m"],
            series: (0..10)
                .map(|k| vec![k as f64 * 0.1, k as f64, 5.0, 0.01 * k as f64])
                .collect(),
        };
        let names = experiment_figures(&dir, &[e]).unwrap();
        assert_eq!(names, ["demo-N.svg", "demo-m.svg"]);
        let text = std::fs::read_to_string(dir.join("demo-N.svg")).unwrap();
        assert!(text.contains("force_N") && text.contains("reference_N"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
