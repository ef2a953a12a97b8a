//! The tasks a user would run (fixtures/tasks), on both robots: the PowerCube (the sim and
//! hil presets) and the 7-DOF arm (the sim preset, its redundancy resolved in the null
//! space). Each run is judged physically: the force held within a band, the path, the
//! motion stopping when the hand lets go.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

use std::path::PathBuf;

use fmc_cell::{Cell, CellRun, CellSpec, SimWorld};
use fmc_sim::EnvironmentFile;
use fmc_task::Task;

fn task(name: &str) -> Task {
    Task::load(&fmc_testkit::fixture(&format!("tasks/{name}.toml"))).unwrap()
}

fn robots() -> [(&'static str, PathBuf); 2] {
    [
        ("powercube", fmc_testkit::fixture("robots/powercube.toml")),
        ("redundant7", fmc_testkit::fixture("robots/redundant7.urdf")),
    ]
}

fn run_on(task: &Task, preset: &str, robot: &std::path::Path) -> CellRun {
    let spec = CellSpec::preset(preset).unwrap();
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
        "{} on {preset}/{}: {} cycles, stopped {}, peak {:.2} N, wall {:.2} s",
        task.name,
        robot.file_stem().unwrap().to_string_lossy(),
        run.records.len(),
        run.metrics.stopped,
        run.metrics.peak_force_n,
        run.wall_s
    );
    run
}

/// The records of the phase named `phase`.
fn in_phase<'a>(run: &'a CellRun, phase: &str) -> Vec<&'a fmc_cell::CycleRecord> {
    let k = run.phases.iter().position(|p| p == phase).unwrap();
    run.records.iter().filter(|r| r.phase == k).collect()
}

#[test]
fn surface_following_holds_10_n_while_it_slides_80_mm_on_both_robots() {
    let t = task("surface-following");
    for (name, robot) in robots() {
        let run = run_on(&t, "sim", &robot);
        assert_eq!(run.metrics.stopped, "completed", "{name}");
        let follow = in_phase(&run, "follow");
        assert!(follow.len() > 300, "{name}: {} follow cycles", follow.len());
        // Friction (0.3) drags the tool while it slides; the force law holds the normal
        // force after its settling (the first 2 s of the phase).
        let t0 = follow[0].t + 2.0;
        let settled: Vec<f64> = follow
            .iter()
            .filter(|r| r.t >= t0)
            .map(|r| r.normal_force)
            .collect();
        let worst = settled.iter().map(|f| (f - 10.0).abs()).fold(0.0, f64::max);
        let mean = settled.iter().sum::<f64>() / settled.len() as f64;
        eprintln!("  {name}: follow mean {mean:.3} N, worst error {worst:.3} N");
        assert!(worst < 1.0, "{name}: force left 10 ± 1 N by {worst} N");
        assert!((mean - 10.0).abs() < 0.25, "{name}: mean {mean}");
        // Sliding at 10 mm/s (Coulomb friction, fully developed above 1 mm/s), the
        // sensor reads the drag: a tangential force on the tool of μ F_n = 0.3 × 10 N
        // against the motion (−x), none across it.
        let slide: Vec<_> = follow.iter().filter(|r| r.t >= t0).collect();
        let n = slide.len() as f64;
        let fx = slide.iter().map(|r| r.measured[0]).sum::<f64>() / n;
        let fy = slide.iter().map(|r| r.measured[1]).sum::<f64>() / n;
        let fz = slide.iter().map(|r| r.measured[2]).sum::<f64>() / n;
        eprintln!("  {name}: sliding, measured force ({fx:.3}, {fy:.3}, {fz:.3}) N");
        assert!(
            (fx / fz + 0.3).abs() < 0.02,
            "{name}: tangential {fx} N against normal {fz} N is not μ = 0.3"
        );
        assert!(fy.abs() < 0.1, "{name}: {fy} N across the motion");
        // The run's metrics are taken over the force phases: the final force is the
        // held 10 N, not the 0 N after the retract, and the path error is the tool's
        // drift off its commanded line (y held, z free under the force law).
        assert_eq!(run.force_phases, ["transition", "follow"], "{name}");
        assert!(
            (run.metrics.final_force_n - 10.0).abs() < 0.25,
            "{name}: {:?}",
            run.metrics
        );
        assert!(run.metrics.rms_error_n < 2.0, "{name}: {:?}", run.metrics);
        assert!(run.metrics.time_to_band_2pct_s.is_some(), "{name}");
        assert_eq!(run.contact_made, Some(true));
        assert!(
            (run.motion.tool_displacement_max_m - 0.08).abs() < 0.003,
            "{name}"
        );
        assert!(
            run.motion.path_error_max_m.unwrap() < 2e-3,
            "{name}: {:?}",
            run.motion
        );
        assert!(
            (run.motion.tool_speed_max_m_per_s - 0.01).abs() < 0.002,
            "{name}: {:?}",
            run.motion
        );
        let dx = follow.last().unwrap().position.x - follow[0].position.x;
        assert!((dx - 0.08).abs() < 0.003, "{name}: slid {dx} m");
        // Then it lifts off and the task ends.
        let last = run.records.last().unwrap();
        assert_eq!(run.phases[last.phase], "done", "{name}");
        assert!(
            last.normal_force.abs() < 0.05,
            "{name}: {} N at the end",
            last.normal_force
        );
    }
}

#[test]
fn surface_following_on_the_hil_cell_agrees_with_sim() {
    let t = task("surface-following");
    let robot = fmc_testkit::fixture("robots/powercube.toml");
    let mut means = Vec::new();
    for preset in ["sim", "hil"] {
        let run = run_on(&t, preset, &robot);
        assert_eq!(run.metrics.stopped, "completed", "{preset}");
        let follow = in_phase(&run, "follow");
        let t0 = follow[0].t + 2.0;
        let f: Vec<f64> = follow
            .iter()
            .filter(|r| r.t >= t0)
            .map(|r| r.normal_force)
            .collect();
        means.push(f.iter().sum::<f64>() / f.len() as f64);
    }
    eprintln!("follow means sim {:.3} N, hil {:.3} N", means[0], means[1]);
    assert!((means[0] - means[1]).abs() < 0.3, "{means:?}");
}

#[test]
fn the_deburring_pass_climbs_the_ramp_below_its_force_limit() {
    let t = task("deburring-pass");
    for (name, robot) in robots() {
        let run = run_on(&t, "sim", &robot);
        assert_eq!(run.metrics.stopped, "completed", "{name}");
        assert!(
            run.limits.wrench[2] <= 25.0,
            "{name}: the task's limit applies"
        );
        let pass = in_phase(&run, "pass");
        let t0 = pass[0].t + 2.0;
        let f: Vec<f64> = pass
            .iter()
            .filter(|r| r.t >= t0)
            .map(|r| r.normal_force)
            .collect();
        let peak = f.iter().copied().fold(0.0, f64::max);
        let worst = f.iter().map(|x| (x - 8.0).abs()).fold(0.0, f64::max);
        eprintln!("  {name}: pass peak {peak:.2} N, worst error {worst:.2} N");
        assert!(peak < 12.0, "{name}: peak {peak} N (limit 25 N)");
        assert!(worst < 3.0, "{name}: {worst} N from 8 N");
        // The tool rose with the 1:5 ramp: at the end of the pass it is above where it
        // slid on the flat (at x = 0.32 m, settled at 8 N) by a fifth of the distance it
        // travelled past x = 0.33 m, less the P loop's lag: climbing at v/5 = 1.6 mm/s
        // with k K_P = 2.6 1/s it runs 0.6 mm deeper (the 2.7 N force error above).
        let end = pass.last().unwrap().position;
        let expected_rise = (end.x - 0.33) / 5.0;
        let start_z = pass
            .iter()
            .find(|r| r.position.x >= 0.32)
            .unwrap()
            .position
            .z;
        let rise = end.z - start_z;
        eprintln!("  {name}: rose {rise:.5} m, ramp {expected_rise:.5} m");
        assert!(expected_rise > 0.008, "{name}: the pass reaches the ramp");
        assert!(
            (rise - expected_rise).abs() < 0.001,
            "{name}: rose {rise} m, the ramp {expected_rise} m"
        );
    }
}

#[test]
fn the_deburring_pass_stops_when_the_force_exceeds_its_limit() {
    // The same pass with a limit it must cross: 8 N is asked, the limit is 6 N.
    let mut t = task("deburring-pass");
    t.limits.max_force_n = Some([6.0; 3]);
    let spec = CellSpec::preset("sim").unwrap();
    let world = SimWorld {
        environment: t
            .environment
            .as_ref()
            .map(|p| EnvironmentFile::load(p).unwrap()),
        seed: t.seed,
    };
    let mut cell = Cell::build(
        &spec,
        &fmc_testkit::fixture("robots/powercube.toml"),
        &world,
    )
    .unwrap();
    // A run refuses it before the arm moves: the reference is above the limit.
    let e = cell.run(&t).unwrap_err();
    assert!(
        matches!(&e, fmc_cell::CellError::Refused(r)
            if matches!(r.error, fmc_cell::Refused::ReferenceAboveLimit { value: 8.0, limit: 6.0, .. })),
        "{e:?}"
    );
    // The run's controller in the one loop: the supervisor stops it at the limit.
    if let Some(start) = &t.start {
        cell.set_start(start).unwrap();
    }
    let fmc_cell::TaskControl::Position(mut ctl) = cell.controller_for(&t).unwrap() else {
        panic!("a position-level task");
    };
    let plan = fmc_cell::LoopPlan::for_task(&t);
    let run = cell
        .run_controller(&mut *ctl, &plan, &fmc_cell::RunOptions::default(), &mut [])
        .unwrap();
    assert_eq!(run.stop.map(|r| r.code()), Some("force-limit"));
    // No cycle ran on a force above the limit (the stopping cycle is not recorded), and
    // it stopped as the force reached it, in the pass.
    assert!(run.records.iter().all(|r| r.measured[2].abs() <= 6.0));
    let last = run.records.last().unwrap();
    assert!(
        last.measured[2].abs() > 5.0,
        "stopped at {} N",
        last.measured[2]
    );
    assert_eq!(plan.phases[last.phase], "pass");
}

#[test]
fn pcb_insertion_tracks_eq_4_15_on_both_robots() {
    let t = task("pcb-insertion");
    for (name, robot) in robots() {
        let run = run_on(&t, "sim", &robot);
        assert_eq!(run.metrics.stopped, "completed", "{name}");
        let tc = run.metrics.contact_time_s.unwrap();
        let after: Vec<_> = run.records.iter().filter(|r| r.t >= tc + 0.3).collect();
        let rms = (after
            .iter()
            .map(|r| (r.normal_force - r.reference).powi(2))
            .sum::<f64>()
            / after.len() as f64)
            .sqrt();
        let last = run.records.last().unwrap();
        eprintln!(
            "  {name}: rms {rms:.2} N, final {:.2} N, peak {:.2} N",
            last.normal_force, run.metrics.peak_force_n
        );
        // The first-order lag 1/(k K_P) = 0.11 s behind a profile rising at 117 N/s is
        // most of the RMS; once the profile holds, the force does.
        let settled = run
            .records
            .iter()
            .filter(|r| r.t >= tc + 3.0)
            .map(|r| (r.normal_force - r.reference).abs())
            .fold(0.0, f64::max);
        eprintln!("  {name}: settled error {settled:.3} N");
        assert!(rms < 10.0, "{name}: rms {rms} N against a 65 N peak");
        assert!(settled < 0.5, "{name}: {settled} N from the 28 N hold");
        assert!(
            (last.normal_force - 28.0).abs() < 0.5,
            "{name}: ends at {}",
            last.normal_force
        );
        let peak = run.metrics.peak_force_n;
        assert!(
            (58.0..72.0).contains(&peak),
            "{name}: peak {peak} N for the profile's 65 N"
        );
    }
}

#[test]
fn hand_guiding_follows_the_hand_and_stops_when_released() {
    let t = task("hand-guiding");
    for (name, robot) in robots() {
        let run = run_on(&t, "sim", &robot);
        assert_eq!(run.metrics.stopped, "completed", "{name}");
        let at = |time: f64| run.records.iter().find(|r| r.t >= time).unwrap().position;
        let p0 = at(1.9);
        let p1 = at(6.0);
        let p2 = at(10.9);
        // v = K F: 2 mm/s per N over the push's impulse (10 N for 2.75 s with its
        // ramps), less what the 1.1 N dead band takes on the ramps.
        let dx = p1.x - p0.x;
        let dz = p1.z - p0.z;
        eprintln!("  {name}: push 1 moved dx {dx:.4} m, dz {dz:.4} m");
        assert!((dx - 0.055).abs() < 0.006, "{name}: dx {dx}");
        assert!((dz + 0.022).abs() < 0.004, "{name}: dz {dz}");
        assert!((p1.y - p0.y).abs() < 5e-4, "{name}: no push along y yet");
        let dy = p2.y - p1.y;
        assert!((dy + 0.021).abs() < 0.004, "{name}: push 2 moved dy {dy}");
        // Released, it stops: no motion over the last second (the energy does not grow).
        let still = (at(10.9) - at(9.9)).norm();
        assert!(still < 2e-4, "{name}: moved {still} m after the release");
    }
}

#[test]
fn the_plane_fixture_keeps_the_tool_in_its_plane_under_a_downward_push() {
    let t = task("fixture-hand-push");
    for (name, robot) in robots() {
        let run = run_on(&t, "sim", &robot);
        assert_eq!(run.metrics.stopped, "completed", "{name}");
        let z0 = run.records[0].position.z;
        let worst_z = run
            .records
            .iter()
            .map(|r| (r.position.z - z0).abs())
            .fold(0.0, f64::max);
        let p_end = run.records.last().unwrap().position;
        let p_start = run.records[0].position;
        eprintln!(
            "  {name}: moved ({:.4}, {:.4}) m in the plane, worst z {worst_z:.2e} m",
            p_end.x - p_start.x,
            p_end.y - p_start.y
        );
        assert!(
            p_end.x - p_start.x > 0.045,
            "{name}: the push moved it forward"
        );
        assert!(p_end.y - p_start.y < -0.015, "{name}: and sideways");
        assert!(worst_z < 2e-4, "{name}: left the plane by {worst_z} m");
    }
}

#[test]
fn a_task_chooses_the_rigid_body_plant_and_still_holds_its_force() {
    let mut t = task("surface-following");
    t.plant = Some(fmc_task::PlantFidelity::RigidBody);
    let mut spec = CellSpec::preset("sim").unwrap();
    spec.apply_task_plant(&t);
    assert!(matches!(spec.arm, fmc_cell::ArmSpec::RigidPlant { .. }));
    let world = SimWorld {
        environment: Some(EnvironmentFile::load(t.environment.as_ref().unwrap()).unwrap()),
        seed: t.seed,
    };
    let mut cell = Cell::build(&spec, &t.robot, &world).unwrap();
    let run = cell.run(&t).unwrap();
    assert_eq!(run.metrics.stopped, "completed");
    let follow = in_phase(&run, "follow");
    let t0 = follow[0].t + 2.0;
    let worst = follow
        .iter()
        .filter(|r| r.t >= t0)
        .map(|r| (r.normal_force - 10.0).abs())
        .fold(0.0, f64::max);
    eprintln!("rigid-body plant: worst follow error {worst:.3} N");
    assert!(worst < 1.0, "{worst}");
    // The hil cell's arm is its own plant: the task's key leaves it alone.
    let mut hil = CellSpec::preset("hil").unwrap();
    let before = hil.arm.clone();
    hil.apply_task_plant(&t);
    assert_eq!(hil.arm, before);
}

#[test]
fn the_force_limit_is_the_tightest_of_cell_sensor_and_task() {
    let mut t = task("surface-following");
    let spec = CellSpec::preset("sim").unwrap();
    let robot = fmc_testkit::fixture("robots/powercube.toml");
    let cell = Cell::build(&spec, &robot, &SimWorld::default()).unwrap();
    // The robot file's Gamma 30/100: 150 lbf transverse, 300 lbf axial, 600 in-lb.
    let cap = cell.model().ft_sensor.as_ref().unwrap().capacity.unwrap();
    t.limits.max_force_n = None;
    let l = cell.limits_for(&t);
    assert_eq!(l.wrench[0], cap.transverse_force.min(l.wrench[0]));
    assert!(l.wrench[2] <= cap.axial_force && l.wrench[5] <= cap.torque);
    t.limits.max_force_n = Some([40.0, 50.0, 30.0]);
    let l = cell.limits_for(&t);
    assert_eq!([l.wrench[0], l.wrench[1], l.wrench[2]], [40.0, 50.0, 30.0]);
    t.limits.max_force_n = Some([1e6; 3]);
    let l = cell.limits_for(&t);
    assert!(
        l.wrench[2] <= cap.axial_force,
        "a task cannot raise the sensor's rating"
    );
}

#[test]
fn a_task_tightens_the_following_error_and_the_contact_timeout_but_never_loosens_them() {
    let mut t = task("surface-following");
    let mut spec = CellSpec::preset("sim").unwrap();
    let robot = fmc_testkit::fixture("robots/powercube.toml");
    let cell = Cell::build(&spec, &robot, &SimWorld::default()).unwrap();
    let l = cell.limits_for(&t);
    assert_eq!(
        l.following_error,
        Some(fmc_control::DEFAULT_FOLLOWING_ERROR_RAD)
    );
    assert_eq!(l.stability.unwrap().regain_contact_s, 0.5);
    t.limits.following_error_rad = Some(0.01);
    t.limits.contact_timeout_s = Some(0.2);
    let l = cell.limits_for(&t);
    assert_eq!(l.following_error, Some(0.01));
    assert_eq!(l.stability.unwrap().regain_contact_s, 0.2);
    t.limits.following_error_rad = Some(1.0);
    t.limits.contact_timeout_s = Some(5.0);
    let l = cell.limits_for(&t);
    assert_eq!(
        l.following_error,
        Some(fmc_control::DEFAULT_FOLLOWING_ERROR_RAD)
    );
    assert_eq!(l.stability.unwrap().regain_contact_s, 0.5);
    // The cell may loosen them.
    spec.safety.following_error_rad = Some(0.1);
    spec.safety.contact_timeout_s = Some(2.0);
    let cell = Cell::build(&spec, &robot, &SimWorld::default()).unwrap();
    let l = cell.limits_for(&t);
    assert_eq!(l.following_error, Some(0.1));
    assert_eq!(l.stability.unwrap().regain_contact_s, 2.0);
}

#[test]
fn torque_level_impedance_gives_way_by_f_over_k_and_springs_back() {
    let t = task("impedance-hand-push");
    for (name, robot) in robots() {
        let mut spec = CellSpec::preset("sim").unwrap();
        spec.apply_task_plant(&t);
        let world = SimWorld {
            environment: Some(EnvironmentFile::load(t.environment.as_ref().unwrap()).unwrap()),
            seed: t.seed,
        };
        let mut cell = Cell::build(&spec, &robot, &world).unwrap();
        let run = cell.run(&t).unwrap();
        assert_eq!(run.metrics.stopped, "completed", "{name}");
        let at = |time: f64| run.records.iter().find(|r| r.t >= time).unwrap().position;
        let p0 = at(1.9);
        let d1 = at(4.5) - p0; // 10 N forward, 4 N down, held since 2.25 s
        let d2 = at(8.5) - p0; // 6 N sideways, since 7.25 s
        let back = at(10.9) - p0;
        eprintln!("  {name}: push 1 {d1:?}, push 2 {d2:?}, released {back:?}");
        assert!((d1.x - 0.010).abs() < 2e-4, "{name}: {d1:?}");
        assert!((d1.z + 0.004).abs() < 2e-4, "{name}: {d1:?}");
        assert!((d2.y + 0.006).abs() < 2e-4, "{name}: {d2:?}");
        assert!(back.norm() < 2e-4, "{name}: {back:?} after the release");
    }
    // Active stiffness (the small-motion form, K_θ = Jᵀ K J) on the six-joint arm, whose
    // square Jacobian makes the tool's static compliance exactly K⁻¹.
    let mut t2 = t.clone();
    t2.phases[0].law = fmc_task::PhaseLaw::ActiveStiffness {
        stiffness: fmc_math::nalgebra::Vector6::new(1000.0, 1000.0, 1000.0, 10.0, 10.0, 10.0),
        // Damping per joint: the shoulder and elbow carry the arm, the wrist's small
        // inertia would make their damping unstable at 500 Hz.
        joint_damping: vec![10.0, 10.0, 5.0, 0.5, 0.5, 0.1],
    };
    let mut spec = CellSpec::preset("sim").unwrap();
    spec.apply_task_plant(&t2);
    let world = SimWorld {
        environment: Some(EnvironmentFile::load(t2.environment.as_ref().unwrap()).unwrap()),
        seed: t2.seed,
    };
    let mut cell = Cell::build(&spec, &t2.robot, &world).unwrap();
    let run = cell.run(&t2).unwrap();
    assert_eq!(run.metrics.stopped, "completed");
    let at = |time: f64| run.records.iter().find(|r| r.t >= time).unwrap().position;
    let d1 = at(4.5) - at(1.9);
    eprintln!("  active stiffness: push 1 {d1:?}");
    // Small motion: 10 mm is 3 % of the reach, so K_θ's linearisation shows at the 1e-4 m level.
    assert!(
        (d1.x - 0.010).abs() < 5e-4 && (d1.z + 0.004).abs() < 5e-4,
        "{d1:?}"
    );
    assert!((at(10.9) - at(1.9)).norm() < 2e-4);
    // A position-servoed cell cannot run it.
    let spec = CellSpec::preset("hil").unwrap();
    let mut cell = Cell::build(&spec, &t.robot, &SimWorld::default()).unwrap();
    let e = cell.run(&t).unwrap_err().to_string();
    assert!(e.contains("needs an arm that takes joint torques"), "{e}");
}

#[test]
fn a_contact_task_that_never_touches_says_so() {
    // Surface following ended before the approach reaches the surface (contact comes at
    // about 2 s): the task has force phases, the run never entered them.
    let mut t = task("surface-following");
    t.duration = 1.0;
    let run = run_on(&t, "sim", &fmc_testkit::fixture("robots/powercube.toml"));
    assert_eq!(run.metrics.stopped, "completed");
    assert_eq!(run.contact_made, Some(false));
    assert_eq!(run.metrics.peak_force_n, 0.0);
    assert_eq!(run.metrics.contact_time_s, None);
    // Hand guiding has no force phase: contact does not apply.
    let run = run_on(
        &task("hand-guiding"),
        "sim",
        &fmc_testkit::fixture("robots/powercube.toml"),
    );
    assert_eq!(run.contact_made, None);
    assert!(run.force_phases.is_empty());
}

/// The chapter-4 fixtures start at a tool pose so that they run on any arm; on the
/// PowerCube that pose is the one its nominal joints give, so their runs are the runs
/// without a `[start]` (the cell's nominal start), record for record.
#[test]
fn the_chapter_4_fixtures_tool_pose_start_is_the_powercubes_nominal_pose() {
    let robot = fmc_testkit::fixture("robots/powercube.toml");
    for name in ["force-regulation", "force-tracking", "compliant-retract"] {
        let with_start = task(name);
        assert!(
            matches!(with_start.start, Some(fmc_task::StartPose::Tool { .. })),
            "{name}"
        );
        let mut nominal = with_start.clone();
        nominal.start = None;
        let (a, b) = (
            run_on(&with_start, "sim", &robot),
            run_on(&nominal, "sim", &robot),
        );
        assert_eq!(a.records.len(), b.records.len(), "{name}");
        let worst = a
            .records
            .iter()
            .zip(&b.records)
            .map(|(x, y)| {
                (x.normal_force - y.normal_force)
                    .abs()
                    .max((x.position - y.position).norm() * 1e3)
            })
            .fold(0.0, f64::max);
        // IK to 1e-9 m from the nominal joints: the same run to rounding.
        assert!(worst < 1e-6, "{name}: differs by {worst}");
        assert_eq!(a.metrics.stopped, b.metrics.stopped, "{name}");
    }
}
