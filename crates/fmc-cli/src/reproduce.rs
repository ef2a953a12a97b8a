//! `fmc reproduce ...`: reproductions of the thesis's experiments, each written into its
//! own folder of the report directory.
//!
//! * `fmc reproduce force-control` — the ten chapter-4 experiments of `fmc_sim::experiments`
//!   (sections 4.2..4.5, table 6-3);
//! * `fmc reproduce fma` — the force/motion actuator of chapter 5 (`fmc_fma::report`).
//!
//! Experiments are registered in [`EXPERIMENTS`]; `fmc reproduce all` runs every one of
//! them into `--out`. Adding one is a new entry there and a new [`ReproduceCommand`] variant.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

/// Default report directory.
pub const DEFAULT_OUT: &str = "target/fmc-report";

/// `fmc reproduce [SUBCOMMAND]`: without a subcommand, every registered experiment is
/// written into `--out` (the same as `fmc reproduce all`).
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ReproduceArgs {
    /// Which reproduction; all of them when omitted.
    #[command(subcommand)]
    command: Option<ReproduceCommand>,
    /// Report directory when no subcommand is given.
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
}

/// Subcommands of `fmc reproduce`.
#[derive(Debug, Subcommand)]
pub enum ReproduceCommand {
    /// The chapter-4 force-control experiments on the simulated testbed (table 6-3).
    ForceControl(ForceControlArgs),
    /// The force/motion actuator (chapter 5, table 6-2): report, figures 5-7..5-11 and 5-13.
    Fma(FmaArgs),
    /// Every registered experiment into `--out`.
    All(AllArgs),
}

/// Arguments of `fmc reproduce force-control`.
#[derive(Debug, Args)]
pub struct ForceControlArgs {
    /// The robot model.
    #[arg(long, default_value = "fixtures/robots/powercube.toml")]
    robot: PathBuf,
    /// The folder with `compliant-scale.toml` and `cork-pad.toml`.
    #[arg(long, default_value = "fixtures/environments")]
    environments: PathBuf,
    /// Also write every experiment's series as CSV (and `summary.json`) into
    /// `<out>/force-control/`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the experiments and their metrics as JSON.
    #[arg(long)]
    json: bool,
}

/// Arguments of `fmc reproduce fma`.
#[derive(Debug, Args)]
pub struct FmaArgs {
    /// Report directory (the experiment writes into `<out>/fma/`).
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
    /// Also write the report here (figures beside it in `fma/`); `-` to skip.
    #[arg(long, default_value = "docs/fma.md")]
    docs: String,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Arguments of `fmc reproduce all`.
#[derive(Debug, Args)]
pub struct AllArgs {
    /// Report directory.
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
}

/// A registered experiment: its name (the folder under the report directory) and the
/// function that writes it there, returning a one-line summary.
pub struct Experiment {
    /// Folder name and command name.
    pub name: &'static str,
    /// What it reproduces.
    pub about: &'static str,
    /// Runs it into `dir` (the experiment's own folder).
    pub run: fn(&Path) -> Result<String>,
}

/// Every experiment `fmc reproduce all` runs.
pub const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "force-control",
        about: "chapter-4 force-control experiments, table 6-3",
        run: |dir| {
            let exps = force_control_runs(
                Path::new("fixtures/robots/powercube.toml"),
                Path::new("fixtures/environments"),
            )?;
            force_control_into(dir, &exps)?;
            Ok(format!(
                "force-control: {} experiments, series in {}",
                exps.len(),
                dir.display()
            ))
        },
    },
    Experiment {
        name: "fma",
        about: "force/motion actuator, chapter 5 and table 6-2",
        run: |dir| fma_into(dir, 1, None),
    },
];

/// Runs `fmc reproduce`.
pub fn run(args: ReproduceArgs, out: &mut dyn Write) -> Result<()> {
    let cmd = args
        .command
        .unwrap_or(ReproduceCommand::All(AllArgs { out: args.out }));
    match cmd {
        ReproduceCommand::ForceControl(a) => force_control(a, out)?,
        ReproduceCommand::Fma(a) => {
            let docs = (a.docs != "-").then(|| PathBuf::from(&a.docs));
            let summary = fma_into(&a.out.join("fma"), a.seed, docs.as_deref())?;
            writeln!(out, "{summary}")?;
        }
        ReproduceCommand::All(a) => {
            for e in EXPERIMENTS {
                eprintln!("reproduce {}: {}", e.name, e.about);
                let summary = (e.run)(&a.out.join(e.name))
                    .with_context(|| format!("experiment `{}`", e.name))?;
                writeln!(out, "{summary}")?;
            }
            writeln!(out, "report written to {}", a.out.display())?;
        }
    }
    Ok(())
}

fn force_control_runs(robot: &Path, envs: &Path) -> Result<Vec<fmc_sim::experiments::Experiment>> {
    fmc_sim::experiments::force_control(robot, envs)
        .with_context(|| format!("running the chapter-4 experiments on {}", robot.display()))
}

fn metrics_json(e: &fmc_sim::experiments::Experiment) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (k, v) in &e.metrics {
        map.insert(
            k.to_string(),
            v.map_or(serde_json::Value::Null, serde_json::Value::from),
        );
    }
    serde_json::json!({"name": e.name, "metrics": map, "stopped": e.stopped})
}

fn force_control_into(dir: &Path, exps: &[fmc_sim::experiments::Experiment]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for e in exps {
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
        write(&dir.join(format!("{}.csv", e.name)), &s)?;
    }
    let v = serde_json::json!({"experiments": exps.iter().map(metrics_json).collect::<Vec<_>>()});
    write(
        &dir.join("summary.json"),
        &(serde_json::to_string_pretty(&v)? + "\n"),
    )?;
    let figures = force_control_figures(dir, exps)?;
    write(
        &dir.join("report.md"),
        &force_control_report(exps, &figures),
    )
}

/// The metric of an experiment by key.
fn metric(exps: &[fmc_sim::experiments::Experiment], name: &str, key: &str) -> Option<f64> {
    exps.iter()
        .find(|e| e.name == name)?
        .metrics
        .iter()
        .find(|(k, _)| *k == key)?
        .1
}

fn force_control(a: ForceControlArgs, out: &mut dyn Write) -> Result<()> {
    let exps = force_control_runs(&a.robot, &a.environments)?;
    if let Some(o) = &a.out {
        force_control_into(&o.join("force-control"), &exps)?;
    }
    if a.json {
        let v =
            serde_json::json!({"experiments": exps.iter().map(metrics_json).collect::<Vec<_>>()});
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "chapter-4 experiments on the simulated testbed ({} runs)",
        exps.len()
    )?;
    for e in &exps {
        let m = e
            .metrics
            .iter()
            .map(|(k, v)| match v {
                Some(v) => format!("{k} {v:.4}"),
                None => format!("{k} -"),
            })
            .collect::<Vec<_>>()
            .join(", ");
        writeln!(out, "  {:<28} {m} ({})", e.name, e.stopped)?;
    }
    let show = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    writeln!(out, "table 6-3 (thesis vs simulation):")?;
    for &(what, thesis, name, key) in TABLE_6_3 {
        writeln!(
            out,
            "  {what:<48} thesis {thesis:<6} sim {}",
            show(metric(&exps, name, key))
        )?;
    }
    Ok(())
}

/// The rows of the thesis's table 6-3: what, the thesis's value, and the experiment and
/// metric of fmc's reproduction that correspond to it.
const TABLE_6_3: &[(&str, f64, &str, &str)] = &[
    (
        "regulation settling time, pure force (s)",
        1.3,
        "force-regulation-compliant",
        "settling_time_s",
    ),
    (
        "regulation impulse, pure force (N·s)",
        0.375,
        "force-regulation-compliant",
        "contact_impulse_Ns",
    ),
    (
        "regulation settling time, compliant K=0.03 (s)",
        6.0,
        "compliant-kp-0.03",
        "settling_time_s",
    ),
    (
        "regulation impulse, compliant K=0.03 (N·s)",
        10.0,
        "compliant-kp-0.03",
        "contact_impulse_Ns",
    ),
    (
        "tracking lag, pure force (% period)",
        4.0,
        "force-tracking-pure",
        "lag_pct_period",
    ),
    (
        "tracking impulse, pure force (N·s)",
        2.0,
        "force-tracking-pure",
        "contact_impulse_Ns",
    ),
    (
        "tracking lag, compliant (% period)",
        4.0,
        "force-tracking-compliant",
        "lag_pct_period",
    ),
    (
        "tracking impulse, compliant (N·s)",
        2.975,
        "force-tracking-compliant",
        "contact_impulse_Ns",
    ),
];

/// The unit suffix of a series column: `force_N` → `N`, `vx_m_s` → `m_s`,
/// `v_x_m_per_s` → `m_per_s`.
fn unit_of(column: &str) -> &str {
    if let Some(head) = column.strip_suffix("_m_s") {
        return &column[head.len() + 1..];
    }
    let head = column.find("_per_").unwrap_or(column.len());
    match column[..head].rfind('_') {
        Some(i) => &column[i + 1..],
        None => column,
    }
}

/// Writes one SVG per experiment and unit: every series column with that unit
/// (`force_N`, `reference_N` → `<name>-N.svg`) against time.
fn force_control_figures(
    dir: &Path,
    exps: &[fmc_sim::experiments::Experiment],
) -> Result<Vec<String>> {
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
            let series: Vec<fmc_fma::plot::Series> = e
                .columns
                .iter()
                .enumerate()
                .filter(|(k, c)| *k != t_col && unit_of(c) == unit)
                .map(|(k, c)| fmc_fma::plot::Series {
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
            fmc_fma::plot::line_chart(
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

/// `report.md` of the force-control reproduction: table 6-3 side by side, every
/// experiment's metrics and stop reason, and the figures.
fn force_control_report(exps: &[fmc_sim::experiments::Experiment], figures: &[String]) -> String {
    let show = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.3}"));
    let mut md = String::from(
        "# Chapter 4 force-control experiments on the simulated testbed\n\n\
         Generated by `fmc reproduce force-control` (or `fmc reproduce`). Readings of the \
         thesis and the parameters are in `docs/control.md`.\n\n\
         ## Table 6-3, thesis vs fmc\n\n| quantity | thesis | fmc |\n| --- | ---: | ---: |\n",
    );
    for &(what, thesis, name, key) in TABLE_6_3 {
        md += &format!(
            "| {what} | {thesis} | {} |\n",
            show(metric(exps, name, key))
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

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

fn fma_figures(dir: &Path, r: &fmc_fma::report::Reproduction) -> Result<Vec<String>> {
    let mut names = fmc_fma::plot::task_figures(
        dir,
        &[("reduced", &r.reduced), ("coupled", &r.coupled_held)],
    )?;
    fmc_fma::plot::envelope_chart(
        &dir.join("fig5-13-envelope.svg"),
        "FMA torque–speed envelope and the task's operating points (figures 5-12, 5-13)",
        &r.envelope,
        &r.operating_points(),
    )?;
    names.push("fig5-13-envelope.svg".to_string());
    Ok(names)
}

/// Runs the FMA reproduction into `dir` (report.md and figures), and, if asked, writes the
/// report to `docs` too with its figures in a folder `fma/` beside it.
fn fma_into(dir: &Path, seed: u64, docs: Option<&Path>) -> Result<String> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let opts = fmc_fma::report::ReproduceOptions {
        seed,
        ..Default::default()
    };
    let say = |s: &str| eprintln!("  fma: {s}");
    let r = fmc_fma::report::reproduce(&opts, Some(&say))?;
    let names = fma_figures(dir, &r)?;
    write(&dir.join("report.md"), &r.markdown(&names, "."))?;
    let mut csv = Vec::new();
    r.reduced.write_csv(&mut csv)?;
    std::fs::write(dir.join("reduced.csv"), csv).context("writing reduced.csv")?;
    let mut csv = Vec::new();
    r.coupled_held.write_csv(&mut csv)?;
    std::fs::write(dir.join("coupled.csv"), csv).context("writing coupled.csv")?;
    if let Some(doc) = docs {
        let parent = doc
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if parent.is_dir() {
            let fig_dir = parent.join("fma");
            fma_figures(&fig_dir, &r)?;
            write(doc, &r.markdown(&names, "fma"))?;
        } else {
            eprintln!(
                "  fma: {} does not exist; not writing {}",
                parent.display(),
                doc.display()
            );
        }
    }
    let s = &r.reduced.summary;
    Ok(format!(
        "fma: g1 {:.6} g2 {:.6} rho {:.3}; reduced model: max |e| {:.4} rad, speed ratio {:.2}, torque ratio {:.2}, PVKE {:.0}:{:.0}; coupled energy residual {:.1e}; report in {}",
        r.gear.g1,
        r.gear.g2,
        r.gear.rho,
        s.all.pos_max,
        s.velocity_ratio,
        s.torque_ratio,
        100.0 * s.pvke,
        100.0 * (1.0 - s.pvke),
        r.coupled_held.ledger.relative_residual(),
        dir.join("report.md").display()
    ))
}
