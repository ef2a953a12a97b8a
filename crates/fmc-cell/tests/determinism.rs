//! The `hil` preset is deterministic: the force-regulation fixture run several times on
//! simulated time, once while other threads keep every core busy, gives the same record
//! at every cycle, bit for bit, and the same final force.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use fmc_cell::{Cell, CellSpec, CycleRecord, SimWorld};
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

fn task() -> Task {
    Task::load(&fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap()
}

fn world(task: &Task) -> SimWorld {
    SimWorld {
        environment: Some(EnvironmentFile::load(task.environment.as_ref().unwrap()).unwrap()),
        seed: task.seed,
    }
}

/// Every field of a record as raw bits (an added field fails to compile here, so it
/// cannot escape the comparison).
fn bits(r: &CycleRecord) -> Vec<u64> {
    let CycleRecord {
        t,
        measured,
        normal_force,
        reference,
        position,
        commanded,
        du,
        phase,
    } = r;
    let mut v = vec![t.to_bits(), normal_force.to_bits(), reference.to_bits()];
    v.extend(measured.iter().map(|x| x.to_bits()));
    v.extend(position.iter().map(|x| x.to_bits()));
    v.extend(commanded.iter().map(|x| x.to_bits()));
    v.extend(du.iter().map(|x| x.to_bits()));
    v.push(*phase as u64);
    v
}

/// One run of the fixture on a freshly built `hil` cell: its records and final force, N.
fn run(task: &Task) -> (Vec<CycleRecord>, f64) {
    let spec = CellSpec::preset("hil").unwrap();
    let mut cell = Cell::build(&spec, &task.robot, &world(task)).unwrap();
    let r = cell.run(task).unwrap();
    assert_eq!(r.metrics.stopped, "completed");
    (r.records, r.metrics.final_force_n)
}

/// Threads that keep every core busy (and yield often, so the run's threads are
/// preempted at arbitrary points) until dropped.
struct Load {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<u64>>,
}

impl Load {
    fn start() -> Load {
        let n = std::thread::available_parallelism().map_or(2, |n| n.get()) * 2;
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..n)
            .map(|k| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    let mut x = k as u64 + 1;
                    while !stop.load(Ordering::Relaxed) {
                        for _ in 0..10_000 {
                            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                        }
                        if x.is_multiple_of(7) {
                            std::thread::yield_now();
                        }
                    }
                    x
                })
            })
            .collect();
        Load { stop, threads }
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

#[test]
fn the_hil_preset_gives_the_same_record_bit_for_bit_idle_or_loaded() {
    let task = task();
    let (first, final_force) = run(&task);
    let expected: Vec<Vec<u64>> = first.iter().map(bits).collect();
    assert_eq!(
        first.len() as u64,
        (task.duration * task.rate_hz).round() as u64
    );
    for (k, loaded) in [false, true, false].into_iter().enumerate() {
        let load = loaded.then(Load::start);
        let (records, f) = run(&task);
        drop(load);
        eprintln!("run {}: loaded {loaded}, final force {f:?} N", k + 2);
        assert_eq!(records.len(), first.len(), "run {}: cycles", k + 2);
        for (c, (r, e)) in records.iter().zip(&expected).enumerate() {
            assert_eq!(
                &bits(r),
                e,
                "run {} (loaded {loaded}) differs at cycle {c} (t = {} s): {r:?} vs {:?}",
                k + 2,
                r.t,
                first[c]
            );
        }
        assert_eq!(
            f.to_bits(),
            final_force.to_bits(),
            "final force {f} vs {final_force} N"
        );
    }
}
