//! Both reproductions written into a folder: the files, figures and summaries they promise.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use fmc_repro::fma::{self, DocsCopy, ReproduceOptions};
use fmc_repro::force_control;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fmc-repro-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

#[test]
fn the_force_control_report_has_its_tables_series_and_figures() {
    let exps = force_control::run(
        &fmc_testkit::fixture("robots/powercube.toml"),
        &fmc_testkit::fixture("environments"),
    )
    .unwrap();
    let dir = scratch("force-control");
    force_control::write_into(&dir, &exps).unwrap();
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // Every row of table 6-3 and of chapter 4's other numbers, each with its note.
    for row in force_control::TABLE_6_3
        .iter()
        .chain(force_control::CHAPTER_4)
    {
        assert!(report.contains(row.quantity), "{}", row.quantity);
        assert!(!row.note.is_empty(), "{}", row.quantity);
        assert!(report.contains(row.note), "{}", row.quantity);
    }
    // Both readings side by side, and the verdict.
    assert!(report.contains(
        "| quantity | where | thesis | fmc, mm/lbf per cycle | fmc, mm/N per cycle | closer | note |"
    ));
    assert!(report.contains("**The numbers favour mm/lbf per cycle.**"));
    assert!(report.contains("the per-cycle integral term is what makes the regulation overshoot"));
    // Numbers keep their significant figures: no value printed as a run of zeros.
    for bad in ["0.000 ", "0.0000", "| 0.000 |"] {
        assert!(!report.contains(bad), "`{bad}` in the report");
    }
    for e in &exps {
        let csv = std::fs::read_to_string(dir.join(format!("{}.csv", e.name))).unwrap();
        assert_eq!(csv.lines().count(), e.series.len() + 1, "{}", e.name);
    }
    // The figures: the thesis's figure numbers, each in the report with its caption.
    let figures = [
        "fig4-1-accommodation-path.svg",
        "fig4-2-accommodation-damping.svg",
        "fig4-5-spring-displacement.svg",
        "fig4-6-spring-phase-portrait.svg",
        "fig4-7-fixture-path.svg",
        "fig4-7-plane-error.svg",
        "fig4-8-fixture-forces.svg",
        "fig4-9-force-regulation.svg",
        "fig4-9-integral-term.svg",
        "fig4-10-force-derivative.svg",
        "fig4-11-differential-motion.svg",
        "fig4-12-stiff-surface.svg",
        "fig4-13-compliant.svg",
        "fig4-13-compliant-mm-per-n.svg",
        "fig4-14-tracking-pure.svg",
        "fig4-15-tracking-compliant.svg",
    ];
    for f in figures {
        let svg = std::fs::read_to_string(dir.join(f)).unwrap_or_else(|_| panic!("{f}"));
        assert!(report.contains(&format!("![{f}]({f})")), "{f}");
        // Axis labels in words with a unit in parentheses.
        assert!(
            svg.contains("(s)") || svg.contains("(mm)") || svg.contains("(N)"),
            "{f}"
        );
    }
    let path = std::fs::read_to_string(dir.join("fig4-7-fixture-path.svg")).unwrap();
    assert!(path.contains("x position (mm)") && path.contains("z position (mm)"));
    let err = std::fs::read_to_string(dir.join("fig4-7-plane-error.svg")).unwrap();
    assert!(err.contains("signed distance from the plane (µm)"));
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let expected = serde_json::to_string_pretty(&force_control::summary_json(&exps)).unwrap();
    assert_eq!(summary, expected + "\n");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_fma_report_writes_its_runs_figures_and_docs_copy() {
    let options = ReproduceOptions {
        seed: 1,
        envelope_nodes: (24, 24),
    };
    let dir = scratch("fma");
    let docs = dir.join("docs");
    std::fs::create_dir_all(&docs).unwrap();
    let said = std::sync::Mutex::new(Vec::new());
    let say = |s: &str| said.lock().unwrap().push(s.to_string());
    let out = fma::write_into(
        &dir.join("fma"),
        &options,
        Some(&docs.join("fma.md")),
        Some(&say),
    )
    .unwrap();
    assert_eq!(out.docs, DocsCopy::Written(docs.join("fma.md")));
    assert!(out.summary.starts_with("fma: g1 0.007341 g2 -0.101112"));
    assert!(said.lock().unwrap().iter().any(|s| s == "envelope"));
    let report = std::fs::read_to_string(dir.join("fma/report.md")).unwrap();
    assert!(report.starts_with("# FMA reproduction (thesis chapter 5, table 6-2)"));
    assert!(report.contains("![fig5-13-envelope.svg](./fig5-13-envelope.svg)"));
    let copy = std::fs::read_to_string(docs.join("fma.md")).unwrap();
    assert!(copy.contains("![fig5-13-envelope.svg](fma/fig5-13-envelope.svg)"));
    for f in [
        "fma/reduced.csv",
        "fma/coupled.csv",
        "fma/fig5-7-position.svg",
        "fma/fig5-11-torque.svg",
        "docs/fma/fig5-13-envelope.svg",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // No folder for the copy: the report is still written, the copy is not.
    let missing = dir.join("nowhere/fma.md");
    let out = fma::write_into(&dir.join("fma2"), &options, Some(&missing), None).unwrap();
    assert_eq!(
        out.docs,
        DocsCopy::MissingFolder {
            folder: dir.join("nowhere"),
            file: missing.clone()
        }
    );
    assert!(dir.join("fma2/report.md").exists() && !missing.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_registry_names_both_chapters() {
    let names: Vec<&str> = fmc_repro::ALL.iter().map(|e| e.name).collect();
    assert_eq!(names, ["force-control", "fma"]);
}
