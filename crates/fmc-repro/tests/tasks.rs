//! The fixture task files and the chapter-4 experiments run end to end on the simulated
//! testbed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fmc_cell::{Cell, CellRun, CellSpec, SimWorld};
use fmc_math::units::lbf_to_n;
use fmc_task::Task;

/// Runs `task` on the `sim` cell, in its environment.
fn run_task(task: &Task) -> Result<CellRun, fmc_cell::CellError> {
    let environment = task
        .environment
        .as_ref()
        .map(|p| fmc_sim::EnvironmentFile::load(p).unwrap());
    let world = SimWorld {
        environment,
        seed: task.seed,
    };
    Cell::build(&CellSpec::preset("sim")?, &task.robot, &world)?.run(task)
}

#[test]
fn the_four_phase_task_approaches_holds_and_retracts() {
    let task = Task::load(&fmc_testkit::fixture("tasks/compliant-retract.toml")).unwrap();
    let run = run_task(&task).unwrap();
    let m = &run.metrics;
    assert_eq!(m.stopped, "completed");
    let tc = m.contact_time_s.unwrap();
    assert!((3.0..4.5).contains(&tc), "contact at {tc}");
    // Held ~5 lbf during contact, then retracted off the surface.
    let during: Vec<f64> = run
        .records
        .iter()
        .filter(|r| r.t > tc + 8.0 && r.t < tc + 10.0)
        .map(|r| r.normal_force)
        .collect();
    let mean = during.iter().sum::<f64>() / during.len() as f64;
    assert!((mean - lbf_to_n(5.0)).abs() < 0.1 * lbf_to_n(5.0), "{mean}");
    // The final force is taken over the force phase (the cell's metrics); after the
    // retract the tool is off the surface.
    assert!(
        (m.final_force_n - lbf_to_n(5.0)).abs() < 0.1 * lbf_to_n(5.0),
        "{m:?}"
    );
    let last = run.records.last().unwrap();
    assert!(
        last.normal_force.abs() < 1e-9,
        "still touching after retract"
    );
}

#[test]
fn force_regulation_task_metrics() {
    let task = Task::load(&fmc_testkit::fixture("tasks/force-regulation.toml")).unwrap();
    let run = run_task(&task).unwrap();
    let m = &run.metrics;
    assert_eq!(m.stopped, "completed");
    assert!((m.final_force_n - lbf_to_n(5.0)).abs() < 0.02 * lbf_to_n(5.0));
    assert!(m.settling_time_s.is_some());
    assert!(m.peak_force_n > m.final_force_n);
}

#[test]
fn the_force_control_experiments_run_to_completion_under_both_readings() {
    let exps = fmc_repro::experiments::force_control(
        &fmc_testkit::fixture("robots/powercube.toml"),
        &fmc_testkit::fixture("environments"),
    )
    .unwrap();
    let names: Vec<&str> = exps.iter().map(|e| e.name).collect();
    // The ten experiments of earlier reports keep their names and their order.
    assert_eq!(
        names[..10],
        [
            "accommodation",
            "virtual-spring",
            "virtual-fixture",
            "force-regulation-compliant",
            "force-regulation-stiff",
            "compliant-kp-0.003",
            "compliant-kp-0.01",
            "compliant-kp-0.03",
            "force-tracking-pure",
            "force-tracking-compliant",
        ]
    );
    let contact = fmc_repro::experiments::CONTACT;
    assert_eq!(exps.len(), 3 + 2 * contact.len());
    for spec in contact {
        let a = exps.iter().find(|e| e.name == spec.name).unwrap();
        let b = exps.iter().find(|e| e.name == spec.name_mm_per_n).unwrap();
        assert_eq!(b.name, format!("{}-mm-per-n", a.name));
        // The second reading is the first with every gain 4.448 times larger.
        let k = |e: &fmc_repro::experiments::Experiment| {
            e.metrics
                .iter()
                .find(|(k, _)| *k == "kp_m_per_N_per_cycle")
                .unwrap()
                .1
                .unwrap()
        };
        assert!(
            (k(b) / k(a) - fmc_math::units::N_PER_LBF).abs() < 1e-12,
            "{}",
            a.name
        );
    }
    for e in &exps {
        // On the cork pad the PID's contact is a train of impacts (section 4.3.2: "not
        // further pursued"): the supervisor stops it after its third loss of contact.
        let expected = if e.name.starts_with("force-regulation-stiff") {
            "contact-lost"
        } else {
            "completed"
        };
        assert_eq!(e.stopped, expected, "{}", e.name);
        assert!(
            e.metrics.iter().all(|(_, v)| v.is_none_or(f64::is_finite)),
            "{}",
            e.name
        );
        assert!(
            e.metrics.iter().all(|(k, _)| [
                "_s",
                "_N",
                "_Ns",
                "_m",
                "_pct",
                "_pct_period",
                "_Hz",
                "_m_per_N",
                "_m_per_N_per_cycle",
                "_m_per_Ns",
                "_m_s",
                "_ratio"
            ]
            .iter()
            .any(|u| k.ends_with(u))),
            "{}: a key without its unit",
            e.name
        );
    }
}
