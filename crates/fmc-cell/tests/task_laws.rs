//! The laws a task file can name beyond the fixtures' (spring, line fixture, admittance,
//! active stiffness on both arms) and the 7-DOF arm's null-space criterion, each run in
//! closed loop on the simulated cell and judged physically: the static displacement under
//! a hand push against the law's compliance, the distance from the fixture's line, the
//! joints' distance from mid-range.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::PathBuf;

use fmc_cell::{Cell, CellRun, CellSpec, SimWorld};
use fmc_math::nalgebra::Vector3;
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

/// The head of every task here (`extra`: its rate and any other top-level key or table):
/// free space with the two hand pushes of
/// fixtures/environments/hand-push.toml (2–5 s: 10 N along +x with 4 N down; 7–9 s: 6 N
/// along −y), from the PowerCube's nominal tool pose, pointing down.
fn hand_push_task(name: &str, extra: &str, phase: &str) -> Task {
    let text = format!(
        r#"
name = "{name}"
robot = "../robots/powercube.toml"
environment = "../environments/hand-push.toml"
duration_s = 11.0
seed = 11
{extra}
[start]
tool_position_m = [0.28, 0.0, -0.2295]
tool_rpy_deg = [180.0, 0.0, 0.0]

[[phase]]
name = "hand"
{phase}
"#
    );
    Task::parse(&text, &fmc_testkit::fixture("tasks")).unwrap()
}

fn robots() -> [(&'static str, PathBuf); 2] {
    [
        ("powercube", fmc_testkit::fixture("robots/powercube.toml")),
        ("redundant7", fmc_testkit::fixture("robots/redundant7.urdf")),
    ]
}

fn run_on(task: &Task, robot: &std::path::Path) -> (Cell, CellRun) {
    let mut spec = CellSpec::preset("sim").unwrap();
    spec.apply_task(task);
    let world = SimWorld {
        environment: task
            .environment
            .as_ref()
            .map(|p| EnvironmentFile::load(p).unwrap()),
        seed: task.seed,
    };
    let mut cell = Cell::build(&spec, robot, &world).unwrap();
    let run = cell.run(task).unwrap();
    eprintln!(
        "{} on {}: {} cycles, stopped {}, {:?}",
        task.name,
        robot.file_stem().unwrap().to_string_lossy(),
        run.records.len(),
        run.metrics.stopped,
        run.motion
    );
    assert_eq!(run.metrics.stopped, "completed", "{}", task.name);
    (cell, run)
}

fn at(run: &CellRun, time: f64) -> Vector3<f64> {
    run.records.iter().find(|r| r.t >= time).unwrap().position
}

#[test]
fn the_virtual_spring_gives_way_by_its_compliance_and_springs_back_on_both_robots() {
    // u = u* + C W with C = 1 mm/N and no dead band: the 10 N / −4 N push holds the tool
    // 10 mm forward and 4 mm down, the 6 N push 6 mm sideways; released, it returns.
    let t = hand_push_task(
        "spring",
        "rate_hz = 50.0",
        "kind = \"spring\"\ncompliance_m_per_n = 0.001\ndead_band_n = 0.0",
    );
    for (name, robot) in robots() {
        let (_, run) = run_on(&t, &robot);
        let p0 = at(&run, 1.9);
        let d1 = at(&run, 4.5) - p0;
        let d2 = at(&run, 8.5) - p0;
        let back = at(&run, 10.9) - p0;
        eprintln!("  {name}: push 1 {d1:?}, push 2 {d2:?}, released {back:?}");
        assert!((d1.x - 0.010).abs() < 3e-4, "{name}: {d1:?}");
        assert!((d1.z + 0.004).abs() < 3e-4, "{name}: {d1:?}");
        assert!(d1.y.abs() < 3e-4, "{name}: {d1:?}");
        assert!((d2.y + 0.006).abs() < 3e-4, "{name}: {d2:?}");
        assert!(back.norm() < 3e-4, "{name}: {back:?} after the release");
        // The run's motion metrics say the same: the push displaced it by |(10, 0, −4)| C.
        let push = run.motion.push_displacement_max_m.unwrap();
        assert!((push - 0.010_77).abs() < 5e-4, "{name}: {push}");
        assert_eq!(
            run.motion.path_error_rms_m, None,
            "a spring commands no path"
        );
    }
}

#[test]
fn the_line_fixture_keeps_the_tool_on_its_line_on_both_robots() {
    // Accommodation 2 mm/s per N projected on the line through the start along x: the
    // forward push moves the tool along the line by K ∫F_x dt (about 55 mm, as hand
    // guiding), the downward part and the sideways push move it nowhere.
    let t = hand_push_task(
        "line-fixture",
        "rate_hz = 50.0",
        "kind = \"line-fixture\"\ndirection = [1.0, 0.0, 0.0]\ngain_m_per_s_per_n = 0.002\ndead_band_n = 1.1",
    );
    for (name, robot) in robots() {
        let (_, run) = run_on(&t, &robot);
        let p0 = run.records[0].position;
        let end = run.records.last().unwrap().position;
        let off_line = run
            .records
            .iter()
            .map(|r| ((r.position.y - p0.y).powi(2) + (r.position.z - p0.z).powi(2)).sqrt())
            .fold(0.0, f64::max);
        eprintln!(
            "  {name}: along {:.4} m, off the line {off_line:.2e} m",
            end.x - p0.x
        );
        assert!((end.x - p0.x - 0.055).abs() < 0.006, "{name}: {end:?}");
        assert!(off_line < 2e-4, "{name}: left the line by {off_line} m");
        // The metric measures the same distance from the line.
        let e = run.motion.path_error_max_m.unwrap();
        assert!(
            (e - off_line).abs() < 1e-4,
            "{name}: {e} against {off_line}"
        );
        // The sideways push (7–9 s) moved it nowhere.
        assert!((at(&run, 9.5) - at(&run, 6.5)).norm() < 3e-4, "{name}");
    }
}

#[test]
fn admittance_settles_at_f_over_k_with_its_time_constant_on_both_robots() {
    // M ẍ + D ẋ + K x = F with M = 2 kg, D = 200 N s/m, K = 500 N/m: overdamped, slow pole
    // K/D = 2.5 1/s; 2.5 s into the push the offset is F/K to 1 %: 20 mm forward, 8 mm
    // down; back to the start after the release.
    let t = hand_push_task(
        "admittance",
        "rate_hz = 50.0",
        "kind = \"admittance\"\nmass_kg = 2.0\ndamping_n_s_per_m = 200.0\nstiffness_n_per_m = 500.0",
    );
    for (name, robot) in robots() {
        let (_, run) = run_on(&t, &robot);
        let p0 = at(&run, 1.9);
        let d1 = at(&run, 4.9) - p0;
        // Half a second into the push: 1 − e^(−2.5·0.4) of the way, the first-order lag of
        // the slow pole (the fast one, 97.5 1/s, is gone).
        let early = at(&run, 2.525) - p0;
        let back = at(&run, 6.9) - p0;
        let d2 = at(&run, 8.9) - at(&run, 6.9);
        eprintln!("  {name}: push 1 {d1:?}, early {early:?}, push 2 {d2:?}, back {back:?}");
        assert!((d1.x - 0.020).abs() < 6e-4, "{name}: {d1:?}");
        assert!((d1.z + 0.008).abs() < 4e-4, "{name}: {d1:?}");
        assert!(
            early.x > 0.3 * 0.020 && early.x < 0.75 * 0.020,
            "{name}: {early:?} is not a first-order lag"
        );
        assert!(back.norm() < 1e-3, "{name}: {back:?} after the release");
        assert!((d2.y + 0.012).abs() < 6e-4, "{name}: {d2:?}");
    }
}

#[test]
fn active_stiffness_gives_way_by_k_inverse_on_the_seven_joint_arm_too() {
    // τ = Jᵀ K J (q₀ − q) − D_q q̇ + g(q). On the 7-DOF arm Jᵀ K J is singular along the
    // null space, but the static Cartesian compliance is still exactly K⁻¹ (Jᵀ is
    // injective: Jᵀ K J δq = Jᵀ F gives J δq = K⁻¹ F); the null space is only damped.
    let t = hand_push_task(
        "active-stiffness",
        "plant = \"rigid-body\"\nrate_hz = 500.0",
        "kind = \"active-stiffness\"\nstiffness_n_per_m = 1000.0\nstiffness_nm_per_rad = 10.0\njoint_damping_nm_s_per_rad = [10.0, 10.0, 5.0, 5.0, 0.5, 0.5, 0.1]",
    );
    let (_, run) = run_on(&t, &fmc_testkit::fixture("robots/redundant7.urdf"));
    let d1 = at(&run, 4.5) - at(&run, 1.9);
    let d2 = at(&run, 8.5) - at(&run, 1.9);
    eprintln!("  active stiffness on redundant7: push 1 {d1:?}, push 2 {d2:?}");
    assert!(
        (d1.x - 0.010).abs() < 5e-4 && (d1.z + 0.004).abs() < 5e-4,
        "{d1:?}"
    );
    assert!((d2.y + 0.006).abs() < 5e-4, "{d2:?}");
    assert!((at(&run, 10.9) - at(&run, 1.9)).norm() < 5e-4);
}

/// The joint-range criterion of table 5-5 at `q`: `Σ ((q_i − mid_i) / (max_i − min_i))²`
/// over the joints with limits.
fn joint_range(cell: &Cell, q: &[f64]) -> f64 {
    q.iter()
        .enumerate()
        .map(|(i, &qi)| {
            let (lo, hi) = cell.chain().limits_of(i);
            if lo.is_finite() && hi.is_finite() {
                ((qi - 0.5 * (lo + hi)) / (hi - lo)).powi(2)
            } else {
                0.0
            }
        })
        .sum()
}

#[test]
fn the_joint_range_criterion_brings_the_seven_joint_arm_nearer_mid_range() {
    // Hand guiding on the 7-DOF arm from a start with its third joint turned 0.8 rad off
    // the cell's solution, its null space resolved by the joint-range criterion or left
    // to the minimum-norm solution: the tool goes the same way in both, the joints end
    // nearer mid-range with the criterion (which the minimum-norm solution never seeks),
    // by the measure of table 5-5 (`joint_range`).
    let robot = fmc_testkit::fixture("robots/redundant7.urdf");
    let guide = "kind = \"accommodation\"\ngain_m_per_s_per_n = 0.002\ndead_band_n = 1.1";
    let mut ends = Vec::new();
    for criterion in ["none", "joint-range"] {
        let mut t = hand_push_task(
            &format!("guide-{criterion}"),
            &format!("rate_hz = 50.0\n[redundancy]\ncriterion = \"{criterion}\"\ngain = 0.05\n"),
            guide,
        );
        let mut spec = CellSpec::preset("sim").unwrap();
        spec.apply_task(&t);
        let mut probe = Cell::build(&spec, &robot, &SimWorld::default()).unwrap();
        probe.set_start(t.start.as_ref().unwrap()).unwrap();
        let mut q = probe.start_q().to_vec();
        q[2] += 0.8;
        t.start = Some(fmc_task::StartPose::Joints(q));
        let (cell, run) = run_on(&t, &robot);
        let start = joint_range(&cell, cell.start_q());
        let end = joint_range(&cell, &run.final_joints);
        eprintln!(
            "  {criterion}: joint-range criterion {start:.4} at the start, {end:.4} at the end"
        );
        let p0 = run.records[0].position;
        ends.push((start, end, run.records.last().unwrap().position - p0));
    }
    let (none, with) = (ends[0].1, ends[1].1);
    assert!((ends[0].0 - ends[1].0).abs() < 1e-12, "one start");
    // Measured: 0.366 against 0.375 (the same with a gain of 0.25: the null space's one
    // dimension reaches the criterion's minimum; most of the sum is the joints the task
    // itself sets).
    assert!(
        none - with > 0.005,
        "joint-range {with} against none {none}"
    );
    // The null space leaves the task alone: the tool moves as it does without it.
    let gap = (ends[0].2 - ends[1].2).norm();
    assert!(gap < 1e-3, "the tool's paths end {gap} m apart");
}
