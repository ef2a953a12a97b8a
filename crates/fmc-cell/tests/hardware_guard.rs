//! The motion guard around a hardware cell's control loop, against a served simulated
//! cell: the modules' comm watchdog is armed for the loop (seen by a second socketcand
//! client that reads each module's config word during the run), released at the end of a
//! normal run (watchdog off, joints holding), and a stop request ends the run with
//! `StopReason::Requested` and the modules stopped — in the loop, or during the move to
//! the start pose (the arm then holds short of it).
//!
//! The stop request is raised through [`fmc_cell::Cell::stop_signal`], the path SIGINT /
//! SIGTERM take too (they raise the process's [`fmc_rt::StopSignal`], polled
//! by the same check): a real signal would stay raised for the whole test process.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::print_stderr,
    clippy::panic
)]

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use fmc_can::{AnyBus, BusSpec};
use fmc_cell::{Cell, ServeConfig, SimWorld, SimulatedCell};
use fmc_control::StopReason;
use fmc_powercube::codec::{ParamId, ParamValue};
use fmc_powercube::{ConfigWord, CubeState, ModuleConfig, ModuleId, PowerCube};
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

fn task() -> Task {
    let mut task = Task::load(&fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap();
    task.duration = 6.0;
    task
}

fn serve(task: &Task) -> SimulatedCell {
    SimulatedCell::serve(&ServeConfig {
        robot: fmc_testkit::fixture("robots/powercube.toml"),
        world: SimWorld {
            environment: Some(EnvironmentFile::load(task.environment.as_ref().unwrap()).unwrap()),
            seed: task.seed,
        },
        can: "127.0.0.1:0".parse().unwrap(),
        bus_name: "can0".into(),
        netft: "127.0.0.1:0".parse().unwrap(),
        http: Some("127.0.0.1:0".parse().unwrap()),
        rdt_rate_hz: 1000,
    })
    .unwrap()
}

fn hardware_cell(served: &SimulatedCell) -> Cell {
    let spec = served
        .hardware_spec(
            fmc_testkit::fixture("robots/powercube.toml"),
            // The whole read of six modules over TCP loopback: generous, below the
            // task's 66.7 ms period, so a loaded test machine does not miss it.
            Duration::from_millis(60),
            Duration::from_millis(100),
        )
        .unwrap();
    let cell = Cell::build(&spec, &PathBuf::new(), &SimWorld::default()).unwrap();
    assert_eq!(cell.backend().name(), "hardware");
    cell
}

/// A second client of the served bus: the six modules, read only (their replies to the
/// cell's client are strays to this one, and this one's to the cell's).
struct Probe(Vec<PowerCube<AnyBus>>);

impl Probe {
    fn connect(served: &SimulatedCell) -> Probe {
        let spec: BusSpec = format!("socketcand:{}/can0", served.can_addr())
            .parse()
            .unwrap();
        Probe(
            (1..=6)
                .map(|id| {
                    PowerCube::open(
                        spec.open().unwrap(),
                        ModuleId::new(id).unwrap(),
                        ModuleConfig::default(),
                    )
                    .unwrap()
                })
                .collect(),
        )
    }

    /// Whether module `k` (0-based) has the comm watchdog enabled in its config word now.
    fn armed_one(&mut self, k: usize) -> bool {
        let m = &mut self.0[k];
        let id = m.id();
        match m.link_mut().get(id, ParamId::Config).unwrap() {
            ParamValue::U32(bits) => bits & ConfigWord::WATCHDOG_ENABLE.bits() != 0,
            other => panic!("config word: {other:?}"),
        }
    }

    /// How many modules have the comm watchdog enabled now.
    fn armed(&mut self) -> usize {
        (0..self.0.len()).filter(|k| self.armed_one(*k)).count()
    }

    /// Every module: no fault, not halted, and still: over 0.5 s, less than 0.2° of
    /// motion (a servo holding against the contact, not a ramp going on).
    fn assert_holding(&mut self) {
        let before: Vec<f64> = self
            .0
            .iter_mut()
            .map(|m| m.status().unwrap().position)
            .collect();
        std::thread::sleep(Duration::from_millis(500));
        for (m, q0) in self.0.iter_mut().zip(before) {
            let s = m.status().unwrap();
            eprintln!(
                "{:?}: moved {:.4}°, velocity {:.4} rad/s, {:?}",
                m.id(),
                (s.position - q0).to_degrees(),
                s.velocity,
                s.state
            );
            assert!(s.state.fault().is_none(), "{:?}: {:?}", m.id(), s.state);
            assert!(!s.state.contains(CubeState::HALTED), "{:?} halted", m.id());
            assert!(
                (s.position - q0).abs().to_degrees() < 0.05,
                "{:?} moves",
                m.id()
            );
        }
    }
}

/// Polls the modules' watchdog from another thread while the cell runs, one module per
/// 50 ms (little traffic beside the cell's: the cell's reads have a 20 ms deadline);
/// `on_armed` runs once, when each of the six has been seen armed. Gives back how many
/// were seen armed and the number of polls.
fn watch(
    served: &SimulatedCell,
    done: &Arc<AtomicBool>,
    on_armed: impl FnOnce() + Send + 'static,
) -> std::thread::JoinHandle<(usize, usize)> {
    let mut probe = Probe::connect(served);
    let done = Arc::clone(done);
    std::thread::spawn(move || {
        let mut on_armed = Some(on_armed);
        let mut seen = [false; 6];
        let mut polls = 0;
        while !done.load(Ordering::SeqCst) {
            let k = polls % 6;
            seen[k] |= probe.armed_one(k);
            polls += 1;
            if seen.iter().all(|s| *s)
                && let Some(f) = on_armed.take()
            {
                f();
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        (seen.iter().filter(|s| **s).count(), polls)
    })
}

#[test]
fn a_hardware_run_arms_the_watchdog_and_releases_it_holding() {
    let task = task();
    let served = serve(&task);
    let mut cell = hardware_cell(&served);
    let mut probe = Probe::connect(&served);
    assert_eq!(probe.armed(), 0, "the watchdog is off before the run");

    let done = Arc::new(AtomicBool::new(false));
    let armed_at = Arc::new(AtomicUsize::new(0));
    let t0 = Instant::now();
    let watcher = {
        let armed_at = Arc::clone(&armed_at);
        watch(&served, &done, move || {
            armed_at.store(t0.elapsed().as_millis() as usize, Ordering::SeqCst);
        })
    };
    let run = cell.run(&task).unwrap();
    done.store(true, Ordering::SeqCst);
    let (most, polls) = watcher.join().unwrap();
    let m = &run.metrics;
    eprintln!(
        "guarded run: {polls} polls, all six armed {} ms into a {:.2} s run, contact {:?} s, \
         {} cycles, overruns {}",
        armed_at.load(Ordering::SeqCst),
        run.wall_s,
        m.contact_time_s,
        run.loop_stats.cycles,
        run.loop_stats.overruns
    );
    assert_eq!(most, 6, "the six modules' watchdog armed during the run");
    assert_eq!(m.stopped, "completed");
    assert!(run.stop.is_none());
    assert!(m.contact_time_s.is_some(), "no contact in 6 s");
    // Released: the watchdog off, the joints held (no fault, not halted, still).
    assert_eq!(probe.armed(), 0, "the watchdog is off after the run");
    probe.assert_holding();
    assert!(served.is_running());
}

#[test]
fn a_stop_request_ends_a_hardware_run_with_the_modules_stopped() {
    let task = task();
    let served = serve(&task);
    let mut cell = hardware_cell(&served);
    let stop = cell.stop_signal();
    let done = Arc::new(AtomicBool::new(false));
    let raised_at: Arc<std::sync::Mutex<Option<Instant>>> = Arc::default();
    let watcher = {
        let raised_at = Arc::clone(&raised_at);
        watch(&served, &done, move || {
            // The loop runs (the guard armed the watchdog): stop it a second later.
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_secs(1));
                *raised_at.lock().unwrap() = Some(Instant::now());
                stop.raise();
            });
        })
    };
    let run = cell.run(&task).unwrap();
    let returned = Instant::now();
    done.store(true, Ordering::SeqCst);
    let (most, _) = watcher.join().unwrap();
    let raised = raised_at
        .lock()
        .unwrap()
        .expect("the stop was raised in the run");
    let cycles = (task.duration * task.rate_hz).round() as usize;
    eprintln!(
        "stop request: run returned {:.1} ms after it, stop at cycle {:?} of {cycles}, {} records",
        returned.duration_since(raised).as_secs_f64() * 1e3,
        run.stop_cycle,
        run.records.len()
    );
    assert_eq!(most, 6);
    assert_eq!(run.stop, Some(StopReason::Requested));
    assert_eq!(run.metrics.stopped, StopReason::Requested.code());
    assert!(run.records.len() < cycles, "the run ended early");
    assert!(!run.records.is_empty());
    // At most a cycle to see it, then the hold and the guard's finish (a few frames).
    let period = Duration::from_secs_f64(1.0 / task.rate_hz);
    assert!(returned.duration_since(raised) < period + Duration::from_millis(100));
    let mut probe = Probe::connect(&served);
    assert_eq!(probe.armed(), 0, "the watchdog is off after the stop");
    probe.assert_holding();
    // The request stays raised: the next run stops at its first cycle.
    let again = cell.run(&task).unwrap();
    assert_eq!(again.stop, Some(StopReason::Requested));
    assert_eq!(again.stop_cycle, Some(0));
    assert!(served.is_running());
}

#[test]
fn a_stop_request_during_the_move_to_the_start_pose_leaves_the_arm_holding_short_of_it() {
    let mut task = task();
    let served = serve(&task);
    let mut cell = hardware_cell(&served);
    // A start pose 30° round the base from the cell's: a move of seconds, not a cycle.
    let mut start = cell.start_q().to_vec();
    start[0] += 30f64.to_radians();
    task.start = Some(fmc_task::StartPose::Joints(start.clone()));
    let stop = cell.stop_signal();
    let raiser = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        stop.raise();
    });
    let run = cell.run(&task).unwrap();
    raiser.join().unwrap();
    assert_eq!(run.stop, Some(StopReason::Requested));
    assert_eq!(run.stop_cycle, Some(0));
    assert!(run.records.is_empty(), "the loop did not start");
    // The joints that were moving brake on their deceleration ramp, then hold.
    std::thread::sleep(Duration::from_millis(500));
    let mut probe = Probe::connect(&served);
    let q1 = probe.0[0].status().unwrap().position;
    eprintln!(
        "stopped {:.2}° short of the start pose",
        (start[0] - q1).to_degrees()
    );
    assert!(
        (start[0] - q1).to_degrees() > 1.0,
        "the move went on to the start pose"
    );
    probe.assert_holding();
    assert!(served.is_running());
}

/// Every device answers before anything moves: with the Net F/T silent, building the
/// hardware cell fails on the sensor, and no module has moved (no homing).
#[test]
fn a_silent_sensor_stops_the_cell_before_homing() {
    let task = task();
    let served = serve(&task);
    let mut probe = Probe::connect(&served);
    let before: Vec<f64> = probe
        .0
        .iter_mut()
        .map(|m| m.status().unwrap().position)
        .collect();
    let mut spec = served
        .hardware_spec(
            fmc_testkit::fixture("robots/powercube.toml"),
            Duration::from_millis(60),
            Duration::from_millis(100),
        )
        .unwrap();
    // A UDP port that is bound and never answers.
    let silent = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    if let fmc_cell::SensorSpec::NetFt { address, .. } = &mut spec.sensor {
        *address = silent.local_addr().unwrap();
    }
    let e = Cell::build(&spec, &PathBuf::new(), &SimWorld::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("F/T sensor before homing"), "{e}");
    std::thread::sleep(Duration::from_millis(300));
    for (m, q0) in probe.0.iter_mut().zip(before) {
        let q = m.status().unwrap().position;
        assert!((q - q0).abs() < 1e-6, "{:?} moved from {q0} to {q}", m.id());
    }
}
