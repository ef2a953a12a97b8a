//! Every figure of the reproductions, as SVG through plotters: the two chart kinds —
//! [`chart`] (curves and point clouds against a common axis, with shaded spans;
//! [`line_chart`] is its curves-only form) and [`envelope_chart`] (torque–speed envelopes
//! with their C ⊂ E ⊂ R regions, figure 5-12, and operating points, figure 5-13) — and the
//! figure sets built on them: [`experiment_figures`] for the chapter-4 experiments (the
//! counterparts of figures 4-1..4-15), [`task_figures`] for multi-input actuator runs (the
//! counterparts of figures 5-7..5-11) and [`reproduction_figures`] for the chapter-5
//! report. Axis labels name the quantity in words with its unit, legends say in words what
//! each curve is.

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

/// How a [`Layer`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A polyline through the points in order.
    Line,
    /// A dot at every point.
    Dots,
    /// A dashed black polyline: a reference, a geometric trace.
    Reference,
    /// A dashed polyline in the colour of the data layer with this index (0 = the first
    /// layer that is not a reference): what that layer should follow.
    Prediction(usize),
}

/// The colours of the data layers, in order (Okabe–Ito, distinguishable in colour-blind
/// vision); references are black.
const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
];

/// One legend entry of a [`ChartSpec`]: a series and how it is drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// The points and the legend label.
    pub series: Series,
    /// Line or dots.
    pub mark: Mark,
}

impl Layer {
    /// A curve.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Layer {
        Layer {
            series: Series {
                label: label.into(),
                points,
            },
            mark: Mark::Line,
        }
    }

    /// A dashed black reference curve.
    pub fn reference(label: impl Into<String>, points: Vec<(f64, f64)>) -> Layer {
        Layer {
            series: Series {
                label: label.into(),
                points,
            },
            mark: Mark::Reference,
        }
    }

    /// A dashed curve in the colour of data layer `of` (see [`Mark::Prediction`]).
    pub fn prediction(label: impl Into<String>, of: usize, points: Vec<(f64, f64)>) -> Layer {
        Layer {
            series: Series {
                label: label.into(),
                points,
            },
            mark: Mark::Prediction(of),
        }
    }

    /// A point cloud.
    pub fn dots(label: impl Into<String>, points: Vec<(f64, f64)>) -> Layer {
        Layer {
            series: Series {
                label: label.into(),
                points,
            },
            mark: Mark::Dots,
        }
    }
}

/// A shaded interval of the x axis with its legend label (e.g. the contact-transition
/// zone of figure 4-10).
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    /// Legend label.
    pub label: String,
    /// From, in x units.
    pub from: f64,
    /// To, in x units.
    pub to: f64,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corner {
    /// Upper right.
    UpperRight,
    /// Upper left.
    UpperLeft,
    /// Top centre.
    UpperMiddle,
    /// Lower right.
    LowerRight,
    /// Lower left.
    LowerLeft,
}

/// A chart: title, axis labels (quantity in words, unit in parentheses), layers, shaded
/// spans, an optional x range (default: the data's) and the legend's corner.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartSpec {
    /// Caption above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The series, in legend order.
    pub layers: Vec<Layer>,
    /// Shaded x intervals.
    pub spans: Vec<Span>,
    /// Only points with x in this range are drawn and scaled for.
    pub x_range: Option<(f64, f64)>,
    /// Legend position.
    pub legend: Corner,
}

impl ChartSpec {
    /// A chart with the given title and axis labels and nothing in it yet.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        ChartSpec {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            layers: Vec::new(),
            spans: Vec::new(),
            x_range: None,
            legend: Corner::UpperRight,
        }
    }
}

/// Writes `spec` as SVG.
///
/// # Errors
/// [`ReproError::Plot`] when no layer has a finite point (in the x range) or the file
/// cannot be written.
pub fn chart(path: &Path, spec: &ChartSpec) -> Result<(), ReproError> {
    let keep = |x: f64| spec.x_range.is_none_or(|(a, b)| x >= a && x <= b);
    let layers: Vec<(Series, Mark)> = spec
        .layers
        .iter()
        .map(|l| {
            (
                Series {
                    label: l.series.label.clone(),
                    points: l
                        .series
                        .points
                        .iter()
                        .copied()
                        .filter(|p| keep(p.0))
                        .collect(),
                },
                l.mark,
            )
        })
        .collect();
    let series: Vec<Series> = layers.iter().map(|l| l.0.clone()).collect();
    let (mut x0, mut x1, y0, y1) = bounds(path, &series)?;
    if let Some((a, b)) = spec.x_range {
        (x0, x1) = (a, b);
    }
    // Drawn in memory and written atomically (temporary file, rename): a killed or
    // failed run never leaves a truncated figure.
    let mut svg = String::new();
    let root = SVGBackend::with_string(&mut svg, (960, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| out(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&spec.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| out(path, e))?;
    chart
        .configure_mesh()
        .x_desc(spec.x_label.as_str())
        .y_desc(spec.y_label.as_str())
        .draw()
        .map_err(|e| out(path, e))?;
    for (k, s) in spec.spans.iter().enumerate() {
        let color = Palette99::pick(k + 10).to_rgba();
        let (a, b) = (s.from.max(x0), s.to.min(x1));
        if b <= a {
            continue;
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                color.mix(0.18).filled(),
            )))
            .map_err(|e| out(path, e))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.4).filled())
            });
    }
    let mut data = 0;
    for (s, mark) in &layers {
        let color = match mark {
            Mark::Reference => BLACK.to_rgba(),
            Mark::Prediction(i) => COLOURS[i % COLOURS.len()].to_rgba(),
            _ => {
                data += 1;
                COLOURS[(data - 1) % COLOURS.len()].to_rgba()
            }
        };
        let label = s.label.clone();
        match mark {
            Mark::Line => {
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().copied(),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| out(path, e))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
            Mark::Reference | Mark::Prediction(_) => {
                let width = if *mark == Mark::Reference { 1 } else { 2 };
                chart
                    .draw_series(DashedLineSeries::new(
                        s.points.iter().copied(),
                        6,
                        4,
                        color.stroke_width(width),
                    ))
                    .map_err(|e| out(path, e))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(width))
                    });
            }
            Mark::Dots => {
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .map(|&p| Circle::new(p, 2, color.mix(0.6).filled())),
                    )
                    .map_err(|e| out(path, e))?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
            }
        }
    }
    let position = match spec.legend {
        Corner::UpperRight => SeriesLabelPosition::UpperRight,
        Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        Corner::UpperMiddle => SeriesLabelPosition::UpperMiddle,
        Corner::LowerRight => SeriesLabelPosition::LowerRight,
        Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
    };
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(|e| out(path, e))?;
    root.present().map_err(|e| out(path, e))?;
    drop(chart);
    drop(root);
    crate::write_file(path, &svg)
}

/// A line chart of several curves, written as SVG ([`chart`] with every series a line).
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
    let mut spec = ChartSpec::new(title, x_label, y_label);
    spec.layers = series
        .iter()
        .map(|s| Layer {
            series: s.clone(),
            mark: Mark::Line,
        })
        .collect();
    chart(path, &spec)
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
    // Drawn in memory and written atomically (temporary file, rename): a killed or
    // failed run never leaves a truncated figure.
    let mut svg = String::new();
    let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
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
    drop(chart);
    drop(root);
    crate::write_file(path, &svg)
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

/// A written figure: its file name (beside the report) and its caption.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FigureFile {
    /// File name in the report folder.
    pub file: String,
    /// Caption, naming the thesis's figure it corresponds to.
    pub caption: String,
}

/// The column `name` of experiment `e`, if it has it.
fn column(e: &Experiment, name: &str) -> Option<Vec<f64>> {
    let k = e.columns.iter().position(|c| *c == name)?;
    Some(e.series.iter().filter_map(|r| r.get(k).copied()).collect())
}

/// `(x, y)` pairs of two columns, each scaled.
fn pairs(e: &Experiment, x: (&str, f64), y: (&str, f64)) -> Vec<(f64, f64)> {
    match (column(e, x.0), column(e, y.0)) {
        (Some(a), Some(b)) => a.iter().zip(&b).map(|(a, b)| (a * x.1, b * y.1)).collect(),
        _ => Vec::new(),
    }
}

fn metric(e: &Experiment, key: &str) -> Option<f64> {
    e.metrics.iter().find(|(k, _)| *k == key)?.1
}

/// The contact-transition zone of a contact experiment (the window of its
/// `contact_impulse_Ns`), recomputed from its series as the metric is.
pub fn contact_zone(e: &Experiment) -> Option<(f64, f64)> {
    let t = column(e, "t_s")?;
    let f = column(e, "force_N")?;
    let tc = metric(e, "contact_time_s")?;
    let detected = t.iter().position(|&x| x >= tc)?;
    let w = fmc_criteria::response::contact_window(&t, &f, detected)?;
    Some((w.start, w.end))
}

/// The force rate `ΔF/Δt` of a contact experiment at the interval midpoints, N/s.
fn force_rate(e: &Experiment) -> Vec<(f64, f64)> {
    let (Some(t), Some(f)) = (column(e, "t_s"), column(e, "force_N")) else {
        return Vec::new();
    };
    t.windows(2)
        .zip(f.windows(2))
        .map(|(t, f)| (0.5 * (t[0] + t[1]), (f[1] - f[0]) / (t[1] - t[0])))
        .collect()
}

const MM: f64 = 1e3;

/// The figures of the chapter-4 experiments, each the counterpart of a figure of the
/// thesis (4-1, 4-2, 4-5..4-15; 4-3 and 4-4, the inertial responses, are not drawn), with
/// both readings of the gain unit where the experiment has them. A figure whose
/// experiments are missing from `exps` is skipped. Returns the files written into `dir`,
/// in the order of the thesis's figures.
///
/// # Errors
/// As [`chart`].
pub fn experiment_figures(dir: &Path, exps: &[Experiment]) -> Result<Vec<FigureFile>, ReproError> {
    let find = |name: &str| exps.iter().find(|e| e.name == name);
    let mut files = Vec::new();
    let mut emit = |file: &str, caption: &str, spec: ChartSpec| -> Result<(), ReproError> {
        if spec.layers.iter().all(|l| l.series.points.is_empty()) {
            return Ok(());
        }
        chart(&dir.join(file), &spec)?;
        files.push(FigureFile {
            file: file.to_string(),
            caption: caption.to_string(),
        });
        Ok(())
    };
    let time = "time from the start of the run (s)";
    let force = "normal contact force on the tool (N)";
    let reading_label = |e: &Experiment| {
        e.reading
            .map_or_else(String::new, |r| format!("gains read as {}", r.label()))
    };

    // Section 4.2: accommodation.
    if let Some(e) = find("accommodation") {
        let mut c = ChartSpec::new(
            "Accommodation: tool path of the hand-guided figure of eight (figure 4-1)",
            "x displacement from the start (mm)",
            "z displacement from the start (mm)",
        );
        c.legend = Corner::UpperMiddle;
        c.layers.push(Layer::line(
            "tool path, 13 s",
            pairs(e, ("dx_m", MM), ("dz_m", MM)),
        ));
        emit(
            "fig4-1-accommodation-path.svg",
            "Figure 4-1: the tool path in the x–z plane while a hand pushes it around a figure of eight (accommodation, eq. 4-2).",
            c,
        )?;
        // Velocity over cycle k+1 against the force the controller saw at cycle k.
        let shifted = |f: &str, v: &str| -> Vec<(f64, f64)> {
            let p = pairs(e, (f, 1.0), (v, MM));
            p.windows(2)
                .filter(|w| w[0].0.abs() > fmc_math::units::N_PER_LBF * 0.25)
                .map(|w| (w[0].0, w[1].1))
                .collect()
        };
        let mut c = ChartSpec::new(
            "Accommodation: damping, tool velocity against force (figure 4-2)",
            "force the controller measured (N)",
            "tool velocity in the next cycle (mm/s)",
        );
        c.legend = Corner::UpperLeft;
        let line = |k: f64, pts: &[(f64, f64)]| -> Vec<(f64, f64)> {
            let lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            let hi = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi.is_finite() {
                vec![(lo, k * lo * MM), (hi, k * hi * MM)]
            } else {
                Vec::new()
            }
        };
        let px = shifted("meas_fx_N", "vx_m_s");
        let pz = shifted("meas_fz_N", "vz_m_s");
        let kx = metric(e, "expected_slope_x_m_per_Ns").unwrap_or(0.0);
        let kz = metric(e, "expected_slope_z_m_per_Ns").unwrap_or(0.0);
        let (lx, lz) = (line(kx, &px), line(kz, &pz));
        c.layers.push(Layer::dots("x axis, simulated", px));
        c.layers.push(Layer::dots("z axis, simulated", pz));
        c.layers.push(Layer::prediction(
            "x axis, predicted K/T (K = 3.5 mm/lbf per cycle, 15 Hz)",
            0,
            lx,
        ));
        c.layers.push(Layer::prediction(
            "z axis, predicted K/T (K = 5.25 mm/lbf per cycle, 15 Hz)",
            1,
            lz,
        ));
        emit(
            "fig4-2-accommodation-damping.svg",
            "Figure 4-2: damping behaviour — the tool's velocity is proportional to the force (slope K/T), 1.5 times steeper along z than along x.",
            c,
        )?;
    }

    // Section 4.2: virtual spring.
    if let Some(e) = find("virtual-spring") {
        let mut c = ChartSpec::new(
            "Virtual spring: displacement against hand force (figure 4-5)",
            "hand force on the tool (N)",
            "displacement from the equilibrium (mm)",
        );
        c.legend = Corner::UpperLeft;
        let px = pairs(e, ("hand_fx_N", 1.0), ("dx_m", MM));
        let pz = pairs(e, ("hand_fz_N", 1.0), ("dz_m", MM));
        let kx = metric(e, "expected_compliance_x_m_per_N").unwrap_or(0.0);
        let kz = metric(e, "expected_compliance_z_m_per_N").unwrap_or(0.0);
        let span = |p: &[(f64, f64)], k: f64| {
            let lo = p.iter().map(|p| p.0).fold(0.0, f64::min);
            let hi = p.iter().map(|p| p.0).fold(0.0, f64::max);
            vec![(lo, k * lo * MM), (hi, k * hi * MM)]
        };
        let (lx, lz) = (span(&px, kx), span(&pz, kz));
        c.layers.push(Layer::dots("x axis, every cycle", px));
        c.layers.push(Layer::dots("z axis, every cycle", pz));
        c.layers
            .push(Layer::prediction("x axis, K = 10 mm/lbf", 0, lx));
        c.layers
            .push(Layer::prediction("z axis, K = 7 mm/lbf", 1, lz));
        emit(
            "fig4-5-spring-displacement.svg",
            "Figure 4-5: linear spring behaviour — displacement against the hand's force, every cycle (the points off the lines are the transients after each push starts and ends).",
            c,
        )?;
        let mut c = ChartSpec::new(
            "Virtual spring: phase portrait (figure 4-6)",
            "displacement from the equilibrium (mm)",
            "tool velocity (mm/s)",
        );
        c.layers.push(Layer::line(
            "x axis",
            pairs(e, ("dx_m", MM), ("vx_m_s", MM)),
        ));
        c.layers.push(Layer::line(
            "z axis",
            pairs(e, ("dz_m", MM), ("vz_m_s", MM)),
        ));
        emit(
            "fig4-6-spring-phase-portrait.svg",
            "Figure 4-6: phase portrait of the tool under the virtual spring; every release returns it to the equilibrium (the origin).",
            c,
        )?;
    }

    // Section 4.2.1.2: the virtual plane fixture.
    if let Some(e) = find("virtual-fixture") {
        let mut c = ChartSpec::new(
            "Virtual plane fixture: tool path in the x–z plane (figure 4-7)",
            "x position (mm)",
            "z position (mm)",
        );
        c.legend = Corner::UpperLeft;
        c.layers.push(Layer::line(
            "tool path, 20 s of random pushes",
            pairs(e, ("x_m", MM), ("z_m", MM)),
        ));
        // The plane's trace: from the leftmost to the rightmost of the tool's closest
        // points on it.
        let mut on = pairs(e, ("on_plane_x_m", MM), ("on_plane_z_m", MM));
        on.sort_by(|a, b| a.0.total_cmp(&b.0));
        let trace = match (on.first(), on.last()) {
            (Some(a), Some(b)) => vec![*a, *b],
            _ => Vec::new(),
        };
        c.layers.push(Layer::reference(
            "the plane's trace in the x–z plane",
            trace,
        ));
        emit(
            "fig4-7-fixture-path.svg",
            "Figure 4-7: the tool path seen along y, and the fixture plane's trace (the plane is tilted 30° about y and contains the y axis, so it projects to a line).",
            c,
        )?;
        let mut c = ChartSpec::new(
            "Virtual plane fixture: distance of the tool from the plane",
            time,
            "signed distance from the plane (µm)",
        );
        c.layers.push(Layer::line(
            "tool point",
            pairs(e, ("t_s", 1.0), ("plane_error_m", 1e6)),
        ));
        emit(
            "fig4-7-plane-error.svg",
            "Beside figure 4-7: the plane error under the fixture, the signed distance of the tool point from the plane, every cycle.",
            c,
        )?;
        let mut c = ChartSpec::new(
            "Virtual plane fixture: applied and projected forces (figure 4-8)",
            time,
            "force magnitude (N)",
        );
        c.layers.push(Layer::line(
            "applied hand force |F|",
            pairs(e, ("t_s", 1.0), ("applied_force_N", 1.0)),
        ));
        c.layers.push(Layer::line(
            "its projection on the plane |ΩF| (eq. 4-8)",
            pairs(e, ("t_s", 1.0), ("projected_force_N", 1.0)),
        ));
        emit(
            "fig4-8-fixture-forces.svg",
            "Figure 4-8: the hand's force and the part of it the fixture lets through (eq. 4-8).",
            c,
        )?;
    }

    // Section 4.3: pure force regulation.
    let lbf5 = "reference, 5 lbf (22.2 N)";
    let both = |base: &str| -> Vec<&Experiment> {
        [base.to_string(), format!("{base}-mm-per-n")]
            .iter()
            .filter_map(|n| find(n))
            .collect()
    };
    let force_curves = |c: &mut ChartSpec, es: &[&Experiment], reference: &str| {
        for e in es {
            c.layers.push(Layer::line(
                format!("contact force, {}", reading_label(e)),
                pairs(e, ("t_s", 1.0), ("force_N", 1.0)),
            ));
        }
        if let Some(e) = es.first() {
            c.layers.push(Layer::reference(
                reference,
                pairs(e, ("t_s", 1.0), ("reference_N", 1.0)),
            ));
        }
    };
    let reg = both("force-regulation-compliant");
    if !reg.is_empty() {
        let mut c = ChartSpec::new(
            "Pure PID force control, 5 lbf on the scale, 15 Hz (figure 4-9)",
            time,
            force,
        );
        c.legend = Corner::LowerRight;
        force_curves(&mut c, &reg, lbf5);
        emit(
            "fig4-9-force-regulation.svg",
            "Figure 4-9: force response of the PID (0.1, 0.1, 0.01) under both readings of the gain unit; contact 4.0 s after the start.",
            c,
        )?;
    }
    if let (Some(a), Some(b)) = (
        find("force-regulation-compliant"),
        find("force-regulation-compliant-ki-0"),
    ) {
        let mut c = ChartSpec::new(
            "The integral term of eq. 4-10 and the overshoot (gains in mm/lbf per cycle)",
            time,
            force,
        );
        c.legend = Corner::LowerRight;
        c.layers.push(Layer::line(
            "PID (0.1, 0.1, 0.01)",
            pairs(a, ("t_s", 1.0), ("force_N", 1.0)),
        ));
        c.layers.push(Layer::line(
            "PID (0.1, 0.1, 0): no integral term",
            pairs(b, ("t_s", 1.0), ("force_N", 1.0)),
        ));
        c.layers.push(Layer::reference(
            lbf5,
            pairs(a, ("t_s", 1.0), ("reference_N", 1.0)),
        ));
        emit(
            "fig4-9-integral-term.svg",
            "Beside figure 4-9: the overshoot comes from the integral term; the same regulation without it (K_I = 0).",
            c,
        )?;
    }
    if !reg.is_empty() {
        let mut c = ChartSpec::new(
            "Derivative of the contact force and the contact-transition zone (figure 4-10)",
            time,
            "rate of change of the contact force (N/s)",
        );
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for e in &reg {
            c.layers.push(Layer::line(
                format!("dF/dt, {}", reading_label(e)),
                force_rate(e),
            ));
            if let Some((a, b)) = contact_zone(e) {
                c.spans.push(Span {
                    label: format!("contact-transition zone, {}", reading_label(e)),
                    from: a,
                    to: b,
                });
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if lo.is_finite() {
            c.x_range = Some((lo - 1.0, hi + 3.0));
        }
        emit(
            "fig4-10-force-derivative.svg",
            "Figure 4-10: the force rate around contact; the shaded zones are the contact-transition zones over which `contact_impulse_Ns` integrates the force (first touch until the rate falls below a tenth of its largest value).",
            c,
        )?;
        let mut c = ChartSpec::new(
            "Differential motion along z per control cycle (figure 4-11)",
            time,
            "commanded displacement along z per cycle (mm)",
        );
        c.legend = Corner::LowerRight;
        for e in &reg {
            c.layers.push(Layer::line(
                format!("Δz, {}", reading_label(e)),
                pairs(e, ("t_s", 1.0), ("dz_m", MM)),
            ));
        }
        c.x_range = metric(reg[0], "contact_time_s").map(|tc| (0.0, tc + 8.0));
        emit(
            "fig4-11-differential-motion.svg",
            "Figure 4-11: the displacement commanded each cycle: −0.15 mm (2.25 mm/s at 15 Hz) during the approach, then the PID's.",
            c,
        )?;
    }
    let stiff = both("force-regulation-stiff");
    if !stiff.is_empty() {
        let mut c = ChartSpec::new(
            "Pure PID force control on the cork pad, 10 Hz, 2.0 mm/s (figure 4-12)",
            time,
            force,
        );
        force_curves(&mut c, &stiff, lbf5);
        emit(
            "fig4-12-stiff-surface.svg",
            "Figure 4-12: contact force on the stiff surface (cork pad, 1.0e5 N/m); the loop is unstable under both readings.",
            c,
        )?;
    }

    // Section 4.4: compliant control at three gains.
    for reading in crate::experiments::GainReading::ALL {
        let mut c = ChartSpec::new(
            format!(
                "Compliant control at three gains, {} (figure 4-13)",
                reading.label()
            ),
            time,
            force,
        );
        c.legend = Corner::LowerRight;
        let mut first = None;
        for k in ["0.003", "0.01", "0.03"] {
            if let Some(e) = find(&format!("compliant-kp-{k}{}", reading.suffix())) {
                c.layers.push(Layer::line(
                    format!("K = {k} {}", reading.label()),
                    pairs(e, ("t_s", 1.0), ("force_N", 1.0)),
                ));
                first = first.or(Some(e));
            }
        }
        if let Some(e) = first {
            c.layers.push(Layer::reference(
                lbf5,
                pairs(e, ("t_s", 1.0), ("reference_N", 1.0)),
            ));
        }
        emit(
            &format!("fig4-13-compliant{}.svg", reading.suffix()),
            &format!(
                "Figure 4-13: compliant control (eq. 4-11) at K = 0.003, 0.01, 0.03 read as {}.",
                reading.label()
            ),
            c,
        )?;
    }

    // Section 4.5: tracking.
    let sine = "reference, 3 lbf |sin(2π t_c / 50 s)|, floor 0.45 lbf (eq. 4-12)";
    let pure = both("force-tracking-pure");
    if !pure.is_empty() {
        let mut c = ChartSpec::new(
            "Force tracking with pure PID force control, 25 Hz (figure 4-14)",
            time,
            force,
        );
        c.legend = Corner::UpperMiddle;
        force_curves(&mut c, &pure, sine);
        emit(
            "fig4-14-tracking-pure.svg",
            "Figure 4-14: the PID tracking the rectified sine of eq. 4-12 under both readings.",
            c,
        )?;
    }
    let mut tracking = both("force-tracking-compliant");
    tracking.extend(both("force-tracking-compliant-kp-0.03"));
    if !tracking.is_empty() {
        let mut c = ChartSpec::new(
            "Force tracking with compliant control, 25 Hz (figure 4-15)",
            time,
            force,
        );
        c.legend = Corner::UpperMiddle;
        for e in &tracking {
            let k = if e.name.contains("kp-0.03") {
                "0.03"
            } else {
                "0.003"
            };
            let r = e.reading.map_or("", |r| r.label());
            c.layers.push(Layer::line(
                format!("contact force, K = {k} {r}"),
                pairs(e, ("t_s", 1.0), ("force_N", 1.0)),
            ));
        }
        c.layers.push(Layer::reference(
            sine,
            pairs(tracking[0], ("t_s", 1.0), ("reference_N", 1.0)),
        ));
        emit(
            "fig4-15-tracking-compliant.svg",
            "Figure 4-15: compliant control tracking eq. 4-12 with table 6-3's K = 0.003 and with section 4.5's 'all parameters the same' K = 0.03, each under both readings.",
            c,
        )?;
    }
    Ok(files)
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
    fn a_chart_with_dots_and_a_span_is_written() {
        let dir = std::env::temp_dir().join(format!("fmc-repro-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("c.svg");
        let mut c = ChartSpec::new("title", "time (s)", "force (N)");
        c.layers.push(Layer::dots(
            "samples",
            vec![(0.0, 1.0), (1.0, 2.0), (5.0, 9.0)],
        ));
        c.spans.push(Span {
            label: "zone".into(),
            from: 0.5,
            to: 1.5,
        });
        c.x_range = Some((0.0, 2.0));
        chart(&p, &c).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("samples") && text.contains("zone") && text.contains("force (N)"));
        // Nothing inside the x range: an error, not an empty figure.
        c.x_range = Some((10.0, 11.0));
        assert!(chart(&p, &c).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    fn contact(name: &'static str) -> Experiment {
        // Touch at 1.0 s, a 10 N/s ramp to 2.0 s, then 10 N.
        Experiment {
            name,
            reading: Some(crate::experiments::GainReading::MmPerLbf),
            metrics: vec![("contact_time_s", Some(1.2))],
            stopped: "completed".into(),
            columns: crate::experiments::CONTACT_COLUMNS,
            series: (0..40)
                .map(|k| {
                    let t = k as f64 * 0.1;
                    let f = 10.0 * (t.min(2.0) - 1.0).max(0.0);
                    vec![t, f, f, 10.0, 0.0, 0.0]
                })
                .collect(),
            robot: "powercube-6dof".into(),
        }
    }

    #[test]
    fn figures_of_the_contact_experiments() {
        let dir = std::env::temp_dir().join(format!("fmc-repro-figs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = contact("force-regulation-compliant");
        let zone = contact_zone(&e).unwrap();
        assert!(
            (zone.0 - 1.0).abs() < 1e-9 && (zone.1 - 2.0).abs() < 1e-9,
            "{zone:?}"
        );
        let files = experiment_figures(&dir, &[e]).unwrap();
        let names: Vec<&str> = files.iter().map(|f| f.file.as_str()).collect();
        assert_eq!(
            names,
            [
                "fig4-9-force-regulation.svg",
                "fig4-10-force-derivative.svg",
                "fig4-11-differential-motion.svg"
            ]
        );
        assert!(files.iter().all(|f| f.caption.starts_with("Figure 4-")));
        let text = std::fs::read_to_string(dir.join("fig4-10-force-derivative.svg")).unwrap();
        assert!(text.contains("contact-transition zone, gains read as mm/lbf per cycle"));
        assert!(text.contains("rate of change of the contact force (N/s)"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
