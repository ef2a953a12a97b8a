//! The fault matrix: every injected fault on every simulated backend, each with its typed
//! stop within a stated number of cycles, the arm still after the stop; the same faults
//! over the wire (a hardware cell against a served [`SimulatedCell`], within a stated wall
//! time, the modules read back after the stop); and the two
//! findings of the reliability issue (an unstable task, an overloaded sensor) stopping the
//! same way on `sim` and `hil`. The table of `docs/reliability.md` is generated here: the
//! test fails when the committed page differs (`UPDATE_DOCS=1` rewrites it).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use fmc_can::{AnyBus, BusSpec};
use fmc_cell::{Cell, CellRun, CellSpec, InjectedFault, ServeConfig, SimWorld, SimulatedCell};
use fmc_powercube::{CubeState, ModuleConfig, ModuleId, PowerCube};
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

/// The regulation task (5 lbf on the compliant scale, contact at about 4.2 s), 12 s long.
fn task() -> Task {
    let mut t = Task::load(&fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap();
    t.duration = 12.0;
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
    /// Over the wire: the stop and the most wall time, ms, from the injection to the run's
    /// return.
    wire: Option<(&'static str, u64)>,
}

const ROWS: [Row; 11] = [
    Row {
        fault: InjectedFault::SensorStale,
        sim: Some(("stale-sensor", 3)),
        hil: Some(("stale-sensor", 3)),
        wire: Some(("arm-fault", 1000)),
    },
    Row {
        fault: InjectedFault::SensorGarbled,
        sim: Some(("sensor-fault", 1)),
        hil: Some(("sensor-fault", 1)),
        wire: Some(("sensor-fault", 500)),
    },
    Row {
        fault: InjectedFault::SensorSaturated,
        sim: Some(("sensor-saturated", 1)),
        hil: Some(("sensor-saturated", 1)),
        wire: Some(("sensor-saturated", 500)),
    },
    Row {
        fault: InjectedFault::SensorNan,
        sim: Some(("non-finite", 1)),
        hil: None,
        wire: None,
    },
    Row {
        fault: InjectedFault::SensorFault,
        sim: None,
        hil: Some(("sensor-fault", 1)),
        wire: Some(("sensor-fault", 500)),
    },
    Row {
        fault: InjectedFault::ModuleFault,
        sim: Some(("arm-fault", 1)),
        hil: Some(("arm-fault", 1)),
        wire: Some(("arm-fault", 500)),
    },
    Row {
        fault: InjectedFault::Brake,
        sim: None,
        hil: Some(("following-error", 60)),
        wire: Some(("following-error", 6000)),
    },
    Row {
        fault: InjectedFault::Watchdog,
        sim: Some(("arm-fault", 1)),
        hil: Some(("arm-fault", 1)),
        wire: Some(("arm-fault", 500)),
    },
    Row {
        fault: InjectedFault::DroppedFrames,
        sim: None,
        hil: Some(("arm-fault", 1)),
        wire: Some(("arm-fault", 1000)),
    },
    Row {
        fault: InjectedFault::ContactLost,
        sim: Some(("contact-lost", 9)),
        hil: Some(("contact-lost", 9)),
        wire: Some(("contact-lost", 1500)),
    },
    Row {
        fault: InjectedFault::BusFlood,
        sim: None,
        hil: Some(("arm-fault", 1)),
        wire: Some(("arm-fault", 1000)),
    },
];

/// The over-the-wire column: a served simulated cell ([`SimulatedCell`]) with a hardware
/// cell (the PowerCube driver over socketcand TCP, the Net F/T driver over UDP) running the
/// task against it on the wall clock, one pair per fault, each on its own ephemeral ports
/// and thread. The fault is injected from another thread once the served world has been
/// in contact for [`WIRE_SETTLE`]; the bound is on the wall time from the injection to the
/// run's return (the stop, the hold and the guard's finish).
mod wire {
    use super::*;

    /// In contact this long before the injection (steady contact).
    pub const WIRE_SETTLE: Duration = Duration::from_millis(800);

    pub fn serve(task: &Task) -> SimulatedCell {
        SimulatedCell::serve(&ServeConfig {
            robot: fmc_testkit::fixture("robots/powercube.toml"),
            world: world(task, None),
            can: "127.0.0.1:0".parse().unwrap(),
            bus_name: "can0".into(),
            netft: "127.0.0.1:0".parse().unwrap(),
            http: Some("127.0.0.1:0".parse().unwrap()),
            rdt_rate_hz: 1000,
        })
        .unwrap()
    }

    /// A hardware cell built from `spec` (a served cell's [`SimulatedCell::hardware_spec`]).
    pub fn hardware_cell(spec: &CellSpec) -> Cell {
        let cell = Cell::build(spec, &PathBuf::new(), &SimWorld::default()).unwrap();
        assert_eq!(cell.backend().name(), "hardware");
        cell
    }

    /// Each module's id, motion (rad) and state, or why they could not be read.
    pub type Modules = Result<Vec<(u8, f64, CubeState)>, String>;

    /// The six modules' state and motion over 0.5 s, through a second socketcand client:
    /// `(id, moved rad, state)` each.
    pub fn probe(served: &SimulatedCell) -> Modules {
        let spec: BusSpec = format!("socketcand:{}/can0", served.can_addr())
            .parse()
            .unwrap();
        let mut modules: Vec<PowerCube<AnyBus>> = Vec::new();
        for id in 1..=6 {
            let bus = spec.open().map_err(|e| e.to_string())?;
            modules.push(
                PowerCube::open(bus, ModuleId::new(id).unwrap(), ModuleConfig::default())
                    .map_err(|e| format!("module {id}: {e}"))?,
            );
        }
        let mut before = Vec::new();
        for m in &mut modules {
            before.push(m.status().map_err(|e| e.to_string())?.position);
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut out = Vec::new();
        for (i, (m, q0)) in modules.iter_mut().zip(before).enumerate() {
            let s = m.status().map_err(|e| e.to_string())?;
            out.push((i as u8 + 1, (s.position - q0).abs(), s.state));
        }
        Ok(out)
    }

    /// After the stop the arm holds: every module still (less than 0.05° over 0.5 s) and,
    /// where the hold went through, none faulted or halted; where the stop is the modules'
    /// own (`module-fault`, the comm watchdog of `watchdog` and `sensor-stale`), the hold
    /// cannot go through and the guard halts every module (brake on).
    pub fn check_modules(fault: InjectedFault, probe: Modules) -> Result<(), String> {
        let halted = matches!(
            fault,
            InjectedFault::ModuleFault | InjectedFault::Watchdog | InjectedFault::SensorStale
        );
        for (id, moved, state) in probe? {
            if moved.to_degrees() >= 0.05 {
                return Err(format!("module {id} moved {:.3}°", moved.to_degrees()));
            }
            if halted != state.contains(CubeState::HALTED) {
                return Err(format!("module {id}: {state:?}"));
            }
            if !halted && state.fault().is_some() {
                return Err(format!("module {id} faulted: {state:?}"));
            }
        }
        Ok(())
    }

    pub struct Outcome {
        pub run: CellRun,
        /// From the injection to the run's return.
        pub latency: Duration,
        /// From the start of the run to the injection.
        pub injected_after: Duration,
        pub force_at_injection: f64,
        /// The modules after the stop ([`probe`]; `None` for `bus-flood`).
        pub modules: Option<Modules>,
    }

    /// Serves a cell, runs the task on a hardware cell against it and injects `fault` in
    /// steady contact.
    pub fn run(fault: InjectedFault) -> Result<Outcome, String> {
        let task = task();
        let served = serve(&task);
        let spec = served
            .hardware_spec(
                fmc_testkit::fixture("robots/powercube.toml"),
                // As the other served-cell tests: the read of six modules over TCP
                // loopback, below the task's 66.7 ms period.
                Duration::from_millis(60),
                Duration::from_millis(100),
            )
            .unwrap();
        let started = Instant::now();
        // The cell (scan, homing) and its run on a thread of their own.
        let runner = std::thread::spawn(move || {
            let mut cell = hardware_cell(&spec);
            let run = cell.run(&task).map_err(|e| e.to_string());
            (run, Instant::now())
        });
        // Steady contact: the served world in contact (above 1 N) for WIRE_SETTLE.
        let mut touched: Option<Instant> = None;
        loop {
            if runner.is_finished() {
                let (run, _) = runner.join().unwrap();
                return Err(format!(
                    "the run ended before the injection: {:?}",
                    run.map(|r| r.stop)
                ));
            }
            let f = served.contact_force().norm();
            match touched {
                None if f > 1.0 => touched = Some(Instant::now()),
                Some(t) if t.elapsed() >= WIRE_SETTLE => break,
                _ => {}
            }
            if started.elapsed() > Duration::from_secs(30) {
                return Err("no contact within 30 s".into());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let force_at_injection = served.contact_force().norm();
        let injected = Instant::now();
        if !served.inject(fault) {
            return Err("not injectable".into());
        }
        let (run, returned) = runner.join().unwrap();
        let run = run?;
        // Nothing gets through a flooded bus.
        let modules = (!matches!(fault, InjectedFault::BusFlood)).then(|| probe(&served));
        Ok(Outcome {
            run,
            latency: returned.duration_since(injected),
            injected_after: injected.duration_since(started),
            force_at_injection,
            modules,
        })
    }
}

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
    let original =
        std::fs::read_to_string(fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap();
    let text = original.replace(
        "ki_mm_per_lbf_per_cycle = 0.01",
        "ki_mm_per_lbf_per_cycle = 1.0",
    );
    assert_ne!(text, original, "the fixture's integral gain was not found");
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
        // Stopped `contact-lost` (a bounce off the surface not regained within 0.5 s, or
        // the third loss of contact), before the impacts grow to the 198 N of the finding,
        // and before the run's end.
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
contact at about 4.2 s) cut to 12 s; each fault is injected at cycle 75 (5 s, in steady
contact) and stays on. Every stop names its axis, value, limit (`StopReason::detail`) and
cycle, and nothing but the hold is commanded after it. After every stop the arm holds: the
test checks that the true tool moves by less than 1 mm over the next second (except for
`brake`, whose blocked joint does not move anyway), and that every cycle before the stop
was recorded. The `over the wire` column is described below the table; its bounds are
wall time. `cargo nextest run -p fmc-cell --test faults` runs the matrix in under 20 seconds
(CI runs it with the workspace's tests).
";

const OUTRO: &str = "
The `over the wire` column: the same faults injected into a served simulated cell
(`SimulatedCell::inject`, the injector of the `hil` backend) while a hardware cell runs the
same task against it on the wall clock: the PowerCube driver over socketcand TCP
(60 ms cycle deadline) and the Net F/T driver over UDP (RDT at 1000 Hz, 100 ms time-out),
both on loopback, the motion guard arming the modules' comm watchdog. One served cell per
fault, each on its own ephemeral ports and thread, all at once (about 8 s each: scan,
homing, bias, the approach). The fault is injected from the thread that serves the cell
(not the run's) once the served world has been in contact (above 1 N of true contact
force) for 0.8 s: in steady contact, at about 4.7 s of the task (cycle 70). A hardware
cell schedules no fault, so a stop is judged in time, not cycles: the bound is on the
wall time from the injection to the run's return (the stop, the hold and the guard's
finish), several times what an idle machine takes so that a loaded one does not miss it.
After the stop a second socketcand client reads the six modules: each moves by less than
0.05° over 0.5 s, and none is faulted or halted, except where the stop is the modules' own
(`module-fault`, `watchdog`, `sensor-stale`): the hold cannot go through and the guard
halts every module (brake on). `bus-flood` is not read back (nothing gets through the
flooded bus). Where it differs from `hil`:

* `sensor-stale`: the box stops sending and the cycle waits for a record (the driver's
  100 ms time-out); meanwhile the modules' comm watchdog (100 ms, refreshed by the
  cycle's exchange) expires, so the next exchange finds the arm `ERROR | COMM_ERROR`:
  `arm-fault` (kind `disconnected`), not `stale-sensor`. The arm is halted either way.
* `dropped-frames`, `bus-flood`: the cycle's exchange misses the 60 ms deadline:
  `arm-fault` (kind `timeout`), the hold fails the same way (`hold_failed`).
* `brake`: `following-error` on joint 3 after about 2.3 s (about 34 cycles).

What each fault is, and why it stops where it does:

* `sensor-garbled`: from the injection on no record decodes. `sim`: every read fails as
  undecodable (fmc-sim's sensor reports each one, `ErrorKind::Protocol`). `hil`: every
  Net F/T datagram has a wrong length; the driver drops an undecodable datagram and counts
  it (one or two in a row are a lost record each, the next one is fresh), and the third in
  a row is `AtiError::Garbled` (`NetFtConfig::max_garbled`, default 3), a protocol error:
  at 240 Hz that is within the first cycle. Both stop `sensor-fault` (kind `protocol`).
* `brake` (`hil`: joint 3 mechanically blocked): the supervisor's default following-error
  limit, 2° (`fmc_control::DEFAULT_FOLLOWING_ERROR_RAD`; a cell file's
  `[safety] following_error_deg` replaces it), stops `following-error` naming the joint
  once the command has moved 2° past it. In steady contact the force law moves the joint
  slowly (about 0.04° a cycle here), so the stop comes after about 55 cycles; in a fast
  move it comes at once. The tasks of `fixtures/tasks/` stay below 0.6°.
* `contact-lost` (every contact surface removed, the work piece taken away): in the
  contact phase, contact lost and not regained within 0.5 s
  (`StabilityLimits::regain_contact_s`) stops `contact-lost`
  (`StopReason::ContactNotRegained`, detail: the time out of contact and the limit): the
  force falls below 1 N within a cycle, and the time-out passes on the 8th cycle after
  (0.53 s at 15 Hz); meanwhile the tool moves at most 25 mm at the 50 mm/s speed limit. Cycles outside the contact phase (approach,
  retract) and at a force reference below 5 N (the trough of a tracked profile) do not
  count.
* `bus-flood` (`hil`): a node floods the CAN bus with frames of identifier 0 and 8 data
  bytes back to back (`VirtualBus::flood`, on simulated time); they win every arbitration,
  so the chain's commands and the modules' replies never get through, and the cycle's
  exchange misses its deadline: `arm-fault` (kind `timeout`) in the cycle of the injection.
  The hold cannot get through either (the run reports `hold_failed`); the modules keep the
  last command they received, a cycle old, so the arm is still.

Cells marked “not injectable” and why:

* `sensor-nan` on `hil`: an RDT record carries integer counts; no NaN crosses the wire.
* `sensor-fault` on `sim`: fmc-sim's sensor has no status word to set other than
  saturation (its `sensor_fault_from` fault makes the read fail, as `sensor-garbled` does).
* `brake`, `dropped-frames`, `bus-flood` on `sim`: the position-servo plant has no module
  firmware, no brake and no bus.
* `sensor-nan` over the wire: as on `hil` (`SimulatedCell::inject` returns `false`).

The two findings of the reliability issue, in the same test file:

* an unstable task (the regulation task with a 100 times larger integral gain) stops
  `contact-lost` on `sim` and `hil` alike (a bounce off the surface not regained within
  0.5 s), before its impacts grow to 198 N;
* a sensor loaded at bias (the scale 30 mm into the tool at the start) stops
  `loaded-at-bias` before any motion on `sim` and `hil`, with `peak_force_N` the true
  contact force, not 0.
";

fn page(cells: &[(InjectedFault, [String; 3])]) -> String {
    let mut s = String::from(
        "<!-- Generated by crates/fmc-cell/tests/faults.rs (the fault matrix); the test fails \
         when this page differs from what it generates (UPDATE_DOCS=1 rewrites it). -->\n\n",
    );
    s.push_str(INTRO);
    s.push_str("\n| fault | sim | hil | over the wire |\n| --- | --- | --- | --- |\n");
    for (f, [a, b, c]) in cells {
        let _ = writeln!(s, "| `{}` | {a} | {b} | {c} |", f.name());
    }
    s.push_str(OUTRO);
    s
}

#[test]
fn every_fault_on_every_simulated_backend_stops_typed_and_in_time() {
    // The over-the-wire column runs on the wall clock: every fault at once, each on its
    // own served cell and thread, while the simulated columns run here.
    let wires: Vec<_> = ROWS
        .iter()
        .map(|row| {
            let fault = row.fault;
            row.wire
                .map(|_| std::thread::spawn(move || wire::run(fault)))
        })
        .collect();
    let mut table = Vec::new();
    let mut failures = Vec::new();
    for row in &ROWS {
        let mut cells: [String; 3] = [String::new(), String::new(), String::new()];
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
                    eprintln!(
                        "{what}: {stop} at cycle {k} (detail {:?}, hold failed {:?})",
                        stop.detail(),
                        run.hold_failed
                    );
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
    for ((row, handle), (_, cells)) in ROWS.iter().zip(wires).zip(&mut table) {
        let what = format!("{} over the wire", row.fault.name());
        cells[2] = match (row.wire, handle) {
            (Some((code, within_ms)), Some(handle)) => {
                match handle.join().unwrap() {
                    Err(e) => failures.push(format!("{what}: {e}")),
                    Ok(o) => {
                        let run = &o.run;
                        eprintln!(
                            "{what}: {:?} at cycle {:?}, run returned {:.0} ms after the \
                             injection ({:.2} s into the run, contact {:.1} N), detail {:?}, \
                             hold failed {:?}, overruns {}",
                            run.stop.map(|s| s.to_string()),
                            run.stop_cycle,
                            o.latency.as_secs_f64() * 1e3,
                            o.injected_after.as_secs_f64(),
                            o.force_at_injection,
                            run.stop.map(|s| s.detail()),
                            run.hold_failed,
                            run.loop_stats.overruns
                        );
                        match run.stop {
                            None => failures.push(format!("{what}: no stop")),
                            Some(stop) => {
                                if stop.code() != code {
                                    failures.push(format!("{what}: {stop}, expected {code}"));
                                }
                            }
                        }
                        if o.latency > Duration::from_millis(within_ms) {
                            failures.push(format!("{what}: {:?} after the fault", o.latency));
                        }
                        if let Some(modules) = o.modules {
                            eprintln!("{what}: modules {modules:?}");
                            if let Err(e) = wire::check_modules(row.fault, modules) {
                                failures.push(format!("{what}: {e}"));
                            }
                        }
                    }
                }
                format!("`{code}` within {:.1} s", within_ms as f64 / 1e3)
            }
            _ => {
                // Not injectable: the served simulators refuse it.
                if wire::serve(&task()).inject(row.fault) {
                    failures.push(format!("{what}: injected"));
                }
                "— (not injectable)".into()
            }
        };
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
