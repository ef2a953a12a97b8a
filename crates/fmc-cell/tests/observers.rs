//! The hooks of the one loop (`RunObserver`): every run calls them in order, an observer
//! that requests a stop ends the run at that cycle on either controller (the torque-level
//! one included), and an observer's hand push reaches the simulated world.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fmc_cell::{
    AfterCycle, BeforeCycle, Cell, CellSpec, RunEnd, RunObserver, RunOptions, RunStart, SimWorld,
};
use fmc_control::StopReason;
use fmc_math::nalgebra::Vector6;
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

fn cell_for(task: &Task) -> Cell {
    let mut spec = CellSpec::preset("sim").unwrap();
    spec.apply_task(task);
    let world = SimWorld {
        environment: task
            .environment
            .as_ref()
            .map(|p| EnvironmentFile::load(p).unwrap()),
        seed: task.seed,
    };
    Cell::build(&spec, &task.robot, &world).unwrap()
}

/// Counts the hooks, checks their order, and stops the run before cycle `stop_at`.
#[derive(Default)]
struct Probe {
    started: u32,
    before: Vec<u64>,
    after: Vec<u64>,
    ended: Option<(Option<StopReason>, Option<u64>, usize)>,
    stop_at: Option<u64>,
    phases: usize,
}

impl RunObserver for Probe {
    fn on_start(&mut self, start: &mut RunStart<'_>) -> Result<(), fmc_cell::CellError> {
        assert!(self.before.is_empty(), "on_start comes first");
        self.started += 1;
        self.phases = start.info.phases.len();
        assert!(
            start.truth.is_some(),
            "a simulated cell has its ground truth"
        );
        Ok(())
    }
    fn before_cycle(&mut self, c: &mut BeforeCycle<'_>) {
        assert_eq!(self.before.len(), self.after.len(), "before, step, after");
        self.before.push(c.k);
        if Some(c.k) == self.stop_at {
            c.request_stop(StopReason::Requested);
        }
    }
    fn after_cycle(&mut self, c: &AfterCycle<'_>) {
        assert_eq!(self.before.last(), Some(&c.k));
        assert_eq!(c.record.t, c.t);
        assert!(c.controller.period_s() > 0.0);
        self.after.push(c.k);
    }
    fn on_stop(&mut self, end: &RunEnd<'_>) -> Result<(), fmc_cell::CellError> {
        self.ended = Some((end.stop, end.stop_cycle, end.records.len()));
        Ok(())
    }
}

#[test]
fn every_hook_runs_in_order_and_a_stop_request_ends_the_run_at_its_cycle() {
    let task = Task::load(&fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap();
    let mut cell = cell_for(&task);
    let mut probe = Probe {
        stop_at: Some(40),
        ..Probe::default()
    };
    let run = cell
        .run_observed(&task, &RunOptions::default(), &mut [&mut probe])
        .unwrap();
    assert_eq!(probe.started, 1);
    assert_eq!(probe.phases, run.phases.len());
    assert_eq!(probe.before, (0..=40).collect::<Vec<_>>());
    assert_eq!(probe.after, (0..40).collect::<Vec<_>>());
    assert_eq!(run.stop, Some(StopReason::Requested));
    assert_eq!(run.stop_cycle, Some(40));
    assert_eq!(run.records.len(), 40);
    assert_eq!(
        probe.ended,
        Some((Some(StopReason::Requested), Some(40), 40))
    );
    assert_eq!(run.metrics.stopped, "requested");
}

/// The torque-level controller's stop request used to be dropped; it now holds the arm and
/// ends the run as the position-based controller's does.
#[test]
fn a_stop_request_stops_a_torque_level_task() {
    let task = Task::load(&fmc_testkit::fixture("tasks/impedance-hand-push.toml")).unwrap();
    let mut cell = cell_for(&task);
    let mut probe = Probe {
        stop_at: Some(25),
        ..Probe::default()
    };
    let run = cell
        .run_observed(&task, &RunOptions::default(), &mut [&mut probe])
        .unwrap();
    assert_eq!(run.stop, Some(StopReason::Requested));
    assert_eq!(run.stop_cycle, Some(25));
    assert!(run.hold_failed.is_none());
}

/// A closure is an observer; its hand push displaces an accommodating tool.
#[test]
fn an_observers_hand_push_reaches_the_world() {
    let task = Task::load(&fmc_testkit::fixture("tasks/hand-guiding.toml")).unwrap();
    let mut quiet = cell_for(&task);
    let still = quiet.run(&task).unwrap();
    let mut cell = cell_for(&task);
    let mut push = |c: &mut BeforeCycle<'_>| {
        if c.k == 0 {
            let f = Vector6::new(0.0, 3.0, 0.0, 0.0, 0.0, 0.0);
            assert!(
                c.truth
                    .as_mut()
                    .unwrap()
                    .set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| f)))
            );
        }
    };
    let pushed = cell
        .run_observed(&task, &RunOptions::default(), &mut [&mut push])
        .unwrap();
    let dy = |r: &fmc_cell::CellRun| {
        let (a, b) = (r.records.first().unwrap(), r.records.last().unwrap());
        b.position.y - a.position.y
    };
    assert!(
        dy(&pushed) > dy(&still) + 0.01,
        "pushed {} m, still {} m",
        dy(&pushed),
        dy(&still)
    );
}
