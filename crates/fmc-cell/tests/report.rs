//! A run's report as data: `CellRun` serializes as the `fmc run --json` document (its keys,
//! `stopped` as the ending's code, `rms_error_N` null without a force phase), writes its
//! time series as CSV and names a number that is not finite.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fmc_cell::{CSV_HEADER, Cell, CellRun, CellSpec, Ending, SimWorld};
use fmc_task::Task;

fn run(name: &str) -> CellRun {
    let task = Task::load(&fmc_testkit::fixture(&format!("tasks/{name}.toml"))).unwrap();
    let world = SimWorld::load(task.environment.as_deref(), task.seed).unwrap();
    let mut cell = Cell::build(&CellSpec::preset("sim").unwrap(), &task.robot, &world).unwrap();
    cell.run(&task).unwrap()
}

#[test]
fn a_run_serializes_as_its_report() {
    let r = run("force-regulation");
    assert_eq!(r.metrics.stopped, Ending::Completed);
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["task"], r.task.as_str());
    assert_eq!(
        (v["backend"].as_str(), v["cell"].as_str()),
        (Some("sim"), Some("sim"))
    );
    let m = &v["metrics"];
    assert_eq!(m["stopped"], "completed");
    assert_eq!(m["force_phases"], serde_json::json!(["contact"]));
    assert_eq!(m["contact_made"], true);
    assert_eq!(m["final_force_N"].as_f64(), Some(r.metrics.final_force_n));
    assert_eq!(m["rms_error_N"].as_f64(), Some(r.metrics.rms_error_n));
    assert_eq!(
        m["tool_speed_max_m_per_s"].as_f64(),
        Some(r.motion.tool_speed_max_m_per_s)
    );
    // Every metric key of both kinds, `stopped`, the phases and the contact.
    assert_eq!(m.as_object().unwrap().len(), 15 + 1 + 6 + 2);
    assert_eq!(v["loop"]["cycles"].as_u64(), Some(r.loop_stats.cycles));
    assert!(v["stop"].is_null() && v["recording"].is_null());
    assert!(r.non_finite().is_none());
    // The time series: a header and one line per cycle.
    let csv = r.csv();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    assert_eq!(lines.count(), r.records.len());
}

#[test]
fn a_run_without_a_force_phase_has_no_force_error() {
    let r = run("hand-guiding");
    assert!(r.force_phases.is_empty());
    let v = serde_json::to_value(&r).unwrap();
    assert!(v["metrics"]["rms_error_N"].is_null(), "{}", v["metrics"]);
    assert!(v["metrics"]["contact_made"].is_null());
}
