//! A run served live (`RunOptions::live`): a simulated cell keeps to the wall clock, one
//! cycle per period, and runs as it does without the live view, recorded at the same time;
//! the live view counts every cycle.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fmc_cell::{Cell, CellRun, CellSpec, RunOptions, SimWorld};
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

fn run(preset: &str, task: &Task, options: &RunOptions) -> CellRun {
    let spec = CellSpec::preset(preset).unwrap();
    let world = SimWorld {
        environment: task
            .environment
            .as_ref()
            .map(|p| EnvironmentFile::load(p).unwrap()),
        seed: task.seed,
    };
    let mut cell = Cell::build(&spec, &task.robot, &world).unwrap();
    cell.run_with(task, options).unwrap()
}

#[test]
fn a_simulated_run_served_live_keeps_to_the_wall_clock_and_runs_as_without_it() {
    for preset in ["sim", "hil"] {
        served_live(preset);
    }
}

fn served_live(preset: &str) {
    let mut task = Task::load(&fmc_testkit::fixture("tasks/pcb-insertion.toml")).unwrap();
    task.duration = 1.0;
    let plain = run(preset, &task, &RunOptions::default());
    let dir = std::env::temp_dir().join(format!("fmc-cell-live-{preset}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let options = RunOptions {
        record: Some(dir.join("run.mcap")),
        live: Some(fmc_live::LiveConfig::new("127.0.0.1:0".parse().unwrap())),
        ..RunOptions::default()
    };
    let t0 = std::time::Instant::now();
    let live = run(preset, &task, &options);
    let took = t0.elapsed().as_secs_f64();
    let cycles = (task.duration * task.rate_hz).round() as usize;
    assert_eq!(live.records.len(), cycles);
    // The last cycle starts (cycles - 1) periods after the first.
    let paced = (cycles - 1) as f64 / task.rate_hz;
    assert!(
        took >= paced,
        "{preset}: a live run took {took:.3} s, less than {paced:.3} s"
    );
    // The same run: the pacing only waits between cycles (a hil run is not reproducible to
    // the bit from one run to the next, so the paths are compared, not the bits).
    assert_eq!(live.stop, plain.stop, "{preset}");
    let apart = live
        .records
        .iter()
        .zip(&plain.records)
        .map(|(a, b)| (a.position - b.position).norm())
        .fold(0.0, f64::max);
    assert!(
        apart < 1e-3,
        "{preset}: the live run's path is {apart} m from the plain one's"
    );
    let summary = live.live.expect("a live summary");
    assert_eq!(summary.cycles + summary.queue_dropped, cycles as u64);
    assert_eq!(summary.clients, 0);
    assert_eq!(live.recording.unwrap().cycles, cycles as u64);
    assert!(plain.live.is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}
