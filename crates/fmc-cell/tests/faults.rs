//! The fault matrix: every injected fault on every simulated backend, each with its typed
//! stop within a stated number of cycles, the arm still after the stop; and the two
//! findings of the reliability issue (an unstable task, an overloaded sensor) stopping the
//! same way on `sim` and `hil`. The table of `docs/reliability.md` is generated here: the
//! test fails when the committed page differs (`UPDATE_DOCS=1` rewrites it).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::fmt::Write as _;
use std::time::Duration;

use fmc_cell::{Cell, CellRun, CellSpec, InjectedFault, SimWorld};
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

/// The regulation task (5 lbf on the compliant scale, contact at about 4.2 s), 8 s long.
fn task() -> Task {
    let mut t = Task::load(&fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap();
    t.duration = 8.0;
    t
}

fn world(task: &Task, environment: Option<&str>) -> SimWorld {
    let env = environment.map_or_else(
        || task.environment.clone().unwrap(),
        |e| fmc_testkit::fixture(&format!("environments/{e}")),
    );
    SimWorld {
        environment: Some(EnvironmentFile::load(&env).unwrap()),
        seed: task.seed,
    }
}

/// The cycle the faults are injected at: 5 s, in steady contact.
const AT: u64 = 75;

/// A fault's expected stop and the most cycles from the injection to it, per backend;
/// `None`: this backend cannot inject the fault (the reason is in the page).
struct Row {
    fault: InjectedFault,
    sim: Option<(&'static str, u64)>,
    hil: Option<(&'static str, u64)>,
}

const ROWS: [Row; 10] = [
    Row {
        fault: InjectedFault::SensorStale,
        sim: Some(("stale-sensor", 3)),
        hil: Some(("stale-sensor", 3)),
    },
    Row {
        fault: InjectedFault::SensorGarbled,
        sim: Some(("sensor-fault", 1)),
        hil: Some(("completed", 0)),
    },
    Row {
        fault: InjectedFault::SensorSaturated,
        sim: Some(("sensor-saturated", 1)),
        hil: Some(("sensor-saturated", 1)),
    },
    Row {
        fault: InjectedFault::SensorNan,
        sim: Some(("non-finite", 1)),
        hil: None,
    },
    Row {
        fault: InjectedFault::SensorFault,
        sim: None,
        hil: Some(("sensor-fault", 1)),
    },
    Row {
        fault: InjectedFault::ModuleFault,
        sim: Some(("arm-fault", 1)),
        hil: Some(("arm-fault", 1)),
    },
    Row {
        fault: InjectedFault::Brake,
        sim: None,
        hil: Some(("completed", 0)),
    },
    Row {
        fault: InjectedFault::Watchdog,
        sim: Some(("arm-fault", 1)),
        hil: Some(("arm-fault", 1)),
    },
    Row {
        fault: InjectedFault::DroppedFrames,
        sim: None,
        hil: Some(("arm-fault", 1)),
    },
    Row {
        fault: InjectedFault::ContactLost,
        sim: Some(("completed", 0)),
        hil: Some(("completed", 0)),
    },
];

fn cell(preset: &str, task: &Task, environment: Option<&str>) -> Cell {
    let spec = CellSpec::preset(preset).unwrap();
    Cell::build(&spec, &task.robot, &world(task, environment)).unwrap()
}

/// After a stop the arm holds: over the next second of the cell's time the tool moves by
/// less than 1 mm (the servo's deceleration from at most the 50 mm/s speed limit).
fn assert_still(cell: &mut Cell, what: &str) {
    let before = cell.truth().unwrap().tool_position();
    cell.wait(Duration::from_secs(1)).unwrap();
    let after = cell.truth().unwrap().tool_position();
    let moved = (after - before).norm();
    assert!(
        moved < 1e-3,
        "{what}: the tool moved {moved} m after the stop"
    );
}

fn run_fault(preset: &str, fault: InjectedFault) -> (CellRun, Cell) {
    let task = task();
    let mut cell = cell(preset, &task, None);
    cell.schedule_fault(AT, fault).unwrap();
    let run = cell.run(&task).unwrap();
    (run, cell)
}

/// The unstable task of the finding: the regulation task with a 100 times larger
/// integral gain (1 mm/lbf per cycle): impacts, loss of contact, growing swings.
fn unstable() -> Task {
    let text = std::fs::read_to_string(fmc_testkit::fixture("tasks/force-regulation.toml"))
        .unwrap()
        .replace("ki_mm_per_lbf = 0.01", "ki_mm_per_lbf = 1.0");
    let dir = std::env::temp_dir().join(format!("fmc-faults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("unstable.toml");
    let fixtures = fmc_testkit::fixture("");
    std::fs::write(
        &p,
        text.replace("\"../", &format!("\"{}/", fixtures.display())),
    )
    .unwrap();
    let mut t = Task::load(&p).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    t.duration = 25.0;
    t
}

#[test]
fn an_unstable_task_stops_the_same_way_on_sim_and_hil() {
    let task = unstable();
    let mut codes = Vec::new();
    for preset in ["sim", "hil"] {
        let mut cell = cell(preset, &task, None);
        let run = cell.run(&task).unwrap();
        let stop = run.stop.expect("an unstable task must not complete");
        let k = run.stop_cycle.unwrap();
        eprintln!(
            "{preset}: {stop} at cycle {k} (t {:.2} s), peak {:.1} N",
            k as f64 / task.rate_hz,
            run.metrics.peak_force_n
        );
        // Stopped on the third loss of contact, before the impacts grow to the 198 N of
        // the finding, and before the run's end.
        assert!(k < (task.duration * task.rate_hz) as u64 - 1, "{preset}");
        assert!(
            run.metrics.peak_force_n < 198.0,
            "{preset}: {}",
            run.metrics.peak_force_n
        );
        assert_ne!(run.metrics.stopped, "completed");
        assert_still(&mut cell, preset);
        codes.push(stop.code());
    }
    assert_eq!(codes[0], codes[1]);
    assert_eq!(codes[0], "contact-lost");
}

#[test]
fn a_sensor_loaded_at_bias_stops_the_same_way_on_sim_and_hil_with_the_true_peak() {
    // The scale 39 mm higher: the tool starts pressed 30 mm into it (a surface above the
    // tool), 4391 N/m × 0.03 m in series with the sensor: about 130 N.
    let task = task();
    let text = std::fs::read_to_string(task.environment.as_ref().unwrap()).unwrap();
    let raised = text.replace(
        "point = [0.28, 0.0, -0.2385]",
        "point = [0.28, 0.0, -0.2085]",
    );
    assert_ne!(raised, text);
    let mut results = Vec::new();
    for (name, text) in [("raised", raised)] {
        let dir = std::env::temp_dir().join(format!("fmc-bias-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("env.toml");
        std::fs::write(&p, &text).unwrap();
        let env = EnvironmentFile::load(&p).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        for preset in ["sim", "hil"] {
            let spec = CellSpec::preset(preset).unwrap();
            let world = SimWorld {
                environment: Some(env.clone()),
                seed: task.seed,
            };
            let mut cell = Cell::build(&spec, &task.robot, &world).unwrap();
            let run = cell.run(&task).unwrap();
            // The world at the bias (nothing moved since).
            let true_force = cell.truth().unwrap().contact_force().norm();
            let stop = run.stop.expect("a loaded sensor must not be biased");
            eprintln!(
                "{preset}: {stop}; true contact {true_force:.1} N, peak {:.1} N",
                run.metrics.peak_force_n
            );
            assert_eq!(run.stop_cycle, Some(0));
            assert!(run.records.is_empty(), "nothing moves");
            assert!(true_force > 20.0, "{true_force}");
            // The true peak, not 0.
            assert!(
                (run.metrics.peak_force_n - true_force).abs() < 0.05 * true_force,
                "{preset}: {} vs {true_force}",
                run.metrics.peak_force_n
            );
            results.push(stop.code());
        }
    }
    assert!(
        results.iter().all(|c| *c == "loaded-at-bias"),
        "{results:?}"
    );
}

const INTRO: &str = "# Reliability: the fault matrix

Every fault a simulated cell can inject, on every simulated backend, with the typed stop
the supervisor must give (`StopReason::code`, docs/control.md) and the most control cycles
from the injection to the stop. The task is `fixtures/tasks/force-regulation.toml` (15 Hz,
contact at about 4.2 s) cut to 8 s; each fault is injected at cycle 75 (5 s, in steady
contact). After every stop the arm holds: the test checks that the true tool moves by
less than 1 mm over the next second, and that every cycle before the stop was recorded.
`cargo nextest run -p fmc-cell --test faults` runs the matrix in a few seconds (CI runs it
with the workspace's tests).
";

const OUTRO: &str = "
Cells marked “not injectable” and why:

* `sensor-nan` on `hil`: an RDT record carries integer counts; no NaN crosses the wire.
* `sensor-fault` on `sim`: fmc-sim's sensor has no status word to set other than
  saturation (its `sensor_fault_from` fault makes the read fail, as `sensor-garbled` does).
* `brake`, `dropped-frames` on `sim`: the position-servo plant has no module firmware, no
  brake and no bus.
* “no stop”, a finding each: `sensor-garbled` on `hil` — the Net F/T driver drops the
  undecodable datagram and counts it, the next record is fresh (one lost record is not a
  hazard); `brake` on `hil` — the blocked joint builds a following error, but no cell sets
  `following_error` by default, so nothing stops it; `contact-lost` (the work piece taken
  away) — one loss of contact is below the limit of three, and the supervisor has no
  time-out on regaining contact yet: the force law drives the tool on at its speed limit.
* Bus flood: not in the matrix. The virtual bus has no flooding node; a node sending
  frames of ID 0 in a loop on simulated time would be the injector (left out).
* Over-the-wire cell (`SimulatedCell` + the hardware path, crates/fmc-cell/tests/cells.rs):
  not in the matrix. It runs on the wall clock (seconds per run, timing-dependent cycle
  counts), and the served simulators' fault handles are not reachable through
  `SimulatedCell`.

The two findings of the reliability issue, in the same test file:

* an unstable task (the regulation task with a 100 times larger integral gain) stops
  `contact-lost` on `sim` and `hil` alike, before its impacts grow to 198 N;
* a sensor loaded at bias (the scale 30 mm into the tool at the start) stops
  `loaded-at-bias` before any motion on `sim` and `hil`, with `peak_force_N` the true
  contact force, not 0.
";

fn page(cells: &[(InjectedFault, [String; 2])]) -> String {
    let mut s = String::from(
        "<!-- Generated by crates/fmc-cell/tests/faults.rs (the fault matrix); the test fails \
         when this page differs from what it generates (UPDATE_DOCS=1 rewrites it). -->\n\n",
    );
    s.push_str(INTRO);
    s.push_str("\n| fault | sim | hil |\n| --- | --- | --- |\n");
    for (f, [a, b]) in cells {
        let _ = writeln!(s, "| `{}` | {a} | {b} |", f.name());
    }
    s.push_str(OUTRO);
    s
}

#[test]
fn every_fault_on_every_simulated_backend_stops_typed_and_in_time() {
    let mut table = Vec::new();
    let mut failures = Vec::new();
    for row in &ROWS {
        let mut cells: [String; 2] = [String::new(), String::new()];
        for (i, (preset, expected)) in [("sim", row.sim), ("hil", row.hil)].into_iter().enumerate()
        {
            let (run, mut cell) = run_fault(preset, row.fault);
            let what = format!("{} on {preset}", row.fault.name());
            let mut check = |ok: bool, msg: String| {
                if !ok {
                    failures.push(format!("{what}: {msg}"));
                }
            };
            cells[i] = match expected {
                None => {
                    // Not injectable here: the run is not disturbed.
                    check(run.stop.is_none(), format!("{:?}", run.stop));
                    "— (not injectable)".into()
                }
                Some(("completed", _)) => {
                    check(run.stop.is_none(), format!("{:?}", run.stop));
                    "no stop (completes)".into()
                }
                Some((code, within)) => {
                    let Some(stop) = run.stop else {
                        failures.push(format!("{what}: no stop"));
                        continue;
                    };
                    let k = run.stop_cycle.unwrap();
                    eprintln!("{what}: {stop} at cycle {k}");
                    check(stop.code() == code, format!("{stop}, expected {code}"));
                    check(k >= AT, format!("stopped at {k}, before the fault"));
                    let after = k.saturating_sub(AT);
                    check(after <= within, format!("{after} cycles after the fault"));
                    check(run.records.len() as u64 == k, "a record per cycle".into());
                    if !matches!(row.fault, InjectedFault::Brake) {
                        assert_still(&mut cell, &what);
                    }
                    format!(
                        "`{code}` within {within} cycle{}",
                        if within == 1 { "" } else { "s" }
                    )
                }
            };
        }
        table.push((row.fault, cells));
    }
    assert!(failures.is_empty(), "{failures:#?}");
    let text = page(&table);
    let path = fmc_testkit::fixture("../docs/reliability.md");
    // The page is generated up to its hand-written sections (from "## Fuzzing" on).
    let split = |s: &str| match s.find("\n## Fuzzing") {
        Some(i) => (s[..=i].to_string(), s[i + 1..].to_string()),
        None => (s.to_string(), String::new()),
    };
    if std::env::var_os("UPDATE_DOCS").is_some() {
        let (_, rest) = split(&std::fs::read_to_string(&path).unwrap_or_default());
        let sep = if rest.is_empty() { "\n" } else { "\n\n" };
        std::fs::write(&path, format!("{}{sep}{rest}", text.trim_end())).unwrap();
    }
    let (committed, _) = split(&std::fs::read_to_string(&path).unwrap_or_default());
    assert!(
        committed.trim_end() == text.trim_end(),
        "docs/reliability.md differs from the fault matrix; run `UPDATE_DOCS=1 cargo test -p fmc-cell --test faults` to rewrite it"
    );
}
