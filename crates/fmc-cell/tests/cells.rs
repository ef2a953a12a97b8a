//! A task on every kind of cell: the `sim` and `hil` presets on simulated time, and the
//! hardware path (the real PowerCube and Net F/T drivers over socketcand and UDP) against
//! a served simulated cell.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::PathBuf;
use std::time::Duration;

use fmc_cell::{Cell, CellSpec, ServeConfig, SimWorld, SimulatedCell};
use fmc_math::units::lbf_to_n;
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

#[test]
fn the_regulation_task_on_the_sim_and_hil_presets_agrees() {
    let task = task();
    let target = lbf_to_n(5.0);
    let mut finals = Vec::new();
    for preset in ["sim", "hil"] {
        let spec = CellSpec::preset(preset).unwrap();
        let mut cell = Cell::build(&spec, &task.robot, &world(&task)).unwrap();
        let run = cell.run(&task).unwrap();
        let m = &run.metrics;
        // The mean over the last 10 s: the hil run's modules hold the force in a small
        // friction limit cycle about the target, whose phase at the end the sim preset's
        // plant does not share (docs/performance.md), so the one-second final force is
        // looser.
        let tail: Vec<f64> = run
            .records
            .iter()
            .filter(|r| r.t >= task.duration - 10.0)
            .map(|r| r.normal_force)
            .collect();
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        eprintln!(
            "{preset}: final {:.3} N, last-10-s mean {mean:.3} N, contact {:?} s, peak {:.2} N, \
             {} cycles, wall {:.2} s, sensor delivered {}",
            m.final_force_n,
            m.contact_time_s,
            m.peak_force_n,
            run.loop_stats.cycles,
            run.wall_s,
            run.sensor_stats.delivered
        );
        assert_eq!(m.stopped, "completed", "{preset}");
        assert!((mean - target).abs() < 0.02 * target, "{preset}: {mean}");
        assert!(
            (m.final_force_n - target).abs() < 0.06 * target,
            "{preset}: {}",
            m.final_force_n
        );
        // Every streamed sample went through the pipeline: 16 per 15 Hz cycle at 240 Hz.
        assert!(
            run.sensor_stats.delivered >= 15 * run.loop_stats.cycles,
            "{preset}"
        );
        finals.push((mean, m.contact_time_s.unwrap()));
    }
    let ((fs, ts), (fh, th)) = (finals[0], finals[1]);
    assert!(
        (fs - fh).abs() <= 0.02 * fs,
        "sim {fs} vs hil {fh} (10 s means)"
    );
    assert!((ts - th).abs() <= 0.1, "contact at {ts} vs {th}");
}

#[test]
fn the_hil_preset_repeats_its_contact_and_force() {
    let mut task = task();
    task.duration = 6.0;
    let spec = CellSpec::preset("hil").unwrap();
    let run = |_: u32| {
        let mut cell = Cell::build(&spec, &task.robot, &world(&task)).unwrap();
        let r = cell.run(&task).unwrap();
        (
            r.metrics.contact_time_s,
            r.records.iter().map(|c| c.normal_force).collect::<Vec<_>>(),
        )
    };
    let (ca, a) = run(0);
    let (cb, b) = run(1);
    // The same contact cycle and the same force within 2 % of the 5 lbf target at every
    // cycle (the runs agree bit for bit, idle or loaded: tests/determinism.rs).
    assert_eq!(ca, cb);
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.02 * lbf_to_n(5.0), "runs differ by {worst} N");
}

#[test]
fn the_hardware_path_runs_against_a_served_cell() {
    let mut task = task();
    task.duration = 6.0;
    let served = SimulatedCell::serve(&ServeConfig {
        robot: fmc_testkit::fixture("robots/powercube.toml"),
        world: world(&task),
        can: "127.0.0.1:0".parse().unwrap(),
        bus_name: "can0".into(),
        netft: "127.0.0.1:0".parse().unwrap(),
        http: Some("127.0.0.1:0".parse().unwrap()),
        rdt_rate_hz: 1000,
    })
    .unwrap();
    let spec = served
        .hardware_spec(
            fmc_testkit::fixture("robots/powercube.toml"),
            // The whole read of six modules over TCP loopback: generous, below the
            // task's 66.7 ms period, so a loaded test machine does not miss it.
            Duration::from_millis(60),
            Duration::from_millis(100),
        )
        .unwrap();
    let mut cell = Cell::build(&spec, &PathBuf::new(), &SimWorld::default()).unwrap();
    assert_eq!(cell.backend().name(), "hardware");
    let run = cell.run(&task).unwrap();
    let m = &run.metrics;
    eprintln!(
        "hardware path: contact {:?} s, final {:.3} N, {} cycles, overruns {}",
        m.contact_time_s, m.final_force_n, run.loop_stats.cycles, run.loop_stats.overruns
    );
    assert_eq!(m.stopped, "completed");
    // Six seconds: approach and first contact (about 3.5 s at 2.25 mm/s).
    assert!(m.contact_time_s.is_some(), "no contact in 6 s");
    assert!(served.is_running());
    drop(cell);
    // The cell's current–torque maps reach the chain: a map measured on another module
    // (another serial number) is refused when the cell is built.
    let map = |serial: Option<u32>| {
        let path = fmc_testkit::fixture("modules/maps/2.toml");
        let mut m =
            fmc_powercube::ModuleTorqueMap::load(fmc_powercube::ModuleId::new(2).unwrap(), &path)
                .unwrap();
        m.file.serial = serial;
        m
    };
    let mut mapped = spec.clone();
    mapped.torque_maps = vec![map(Some(4_242_424))];
    let e = match Cell::build(&mapped, &PathBuf::new(), &SimWorld::default()) {
        Ok(_) => panic!("a map of another module was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("serial 4242424"), "{e}");
    mapped.torque_maps = vec![map(None)];
    Cell::build(&mapped, &PathBuf::new(), &SimWorld::default()).unwrap();
}
