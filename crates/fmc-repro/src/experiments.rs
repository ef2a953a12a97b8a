//! The chapter-4 experiments on the simulated testbed with the thesis's parameters, for
//! `fmc reproduce force-control` (sections 4.2..4.5, table 6-3). Nothing here is tuned
//! toward the thesis's results: the parameters are the thesis's, the readings of ambiguous
//! ones are documented where they are made, and the metrics are whatever the model gives.

use std::path::Path;

use fmc_cell::{Rig, RigConfig, RunRecord, TaskRun, run_task_in};
use fmc_control::{
    Accommodation, CartesianLaw, PositionForceController, Resolver, SafetyLimits, Supervisor,
    VirtualFixture, VirtualSpring,
};
use fmc_criteria::response::slope_through_origin;
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::units::{M_PER_MM, N_PER_LBF, mm_per_lbf_to_m_per_n};
use fmc_sim::{EnvironmentFile, Faults, Fidelity, Rng, ServoParams, nominal_q};
use fmc_task::{LawSpec, PhasePlan, Profile, Task};

use crate::error::ReproError;

/// One experiment's outcome: named metrics (SI, unit suffix in the key) and its series.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Stable name (`accommodation`, `force-regulation-compliant`, ...).
    pub name: &'static str,
    /// `(key, value)`; `None` = not applicable / not reached.
    pub metrics: Vec<(&'static str, Option<f64>)>,
    /// Why the run ended.
    pub stopped: String,
    /// Column names of [`Experiment::series`].
    pub columns: &'static [&'static str],
    /// Time series for plots.
    pub series: Vec<Vec<f64>>,
}

fn lbf(x: f64) -> f64 {
    x * N_PER_LBF
}

fn rig(robot: &Path, env: Option<EnvironmentFile>, seed: u64) -> Result<Rig, ReproError> {
    Ok(Rig::new(
        robot,
        RigConfig {
            q0: nominal_q().to_vec(),
            environment: env,
            fidelity: Fidelity::PositionServo(ServoParams::default()),
            seed: Some(seed),
            faults: Faults::default(),
            moving_average: 16,
            sensor_rate_hz: 240.0,
        },
    )?)
}

fn controller<L: CartesianLaw>(
    rig: &Rig,
    law: L,
    rate: f64,
) -> Result<PositionForceController<L>, ReproError> {
    let sup = Supervisor::new(SafetyLimits::thesis_defaults(rig.joint_limits()))?;
    Ok(PositionForceController::new(
        (*rig.chain).clone(),
        law,
        Resolver::dls_default(rig.chain.dof()),
        sup,
        1.0 / rate,
    )?)
}

fn stopped(rec: &RunRecord) -> String {
    rec.stop
        .map_or_else(|| "completed".to_string(), |s| s.code().to_string())
}

fn push_series(rec: &RunRecord) -> Vec<Vec<f64>> {
    rec.records
        .iter()
        .map(|r| {
            vec![
                r.t,
                r.hand[0],
                r.hand[2],
                r.measured[0],
                r.measured[2],
                r.position.x,
                r.position.z,
                r.velocity.x,
                r.velocity.z,
            ]
        })
        .collect()
}

const PUSH_COLUMNS: &[&str] = &[
    "t_s",
    "hand_fx_N",
    "hand_fz_N",
    "meas_fx_N",
    "meas_fz_N",
    "x_m",
    "z_m",
    "vx_m_s",
    "vz_m_s",
];

/// Section 4.2, figures 4-1..4-4: accommodation with `K = diag(3.5, 3.5, 5.25)` mm/lbf,
/// 0.25 lbf dead band, 15 Hz, while a hand pushes the tool around a figure of eight in the
/// X-Z plane in 13 s. The push is `F = (0.8 cos ωt, 0, 0.5 cos 2ωt)` lbf, `ω = 2π/13 s`,
/// chosen so the tool stays under the supervisor's 50 mm/s (the thesis's ±450 mm figure
/// would need ~220 mm/s); the figure is therefore smaller than figure 4-1.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn accommodation(robot: &Path) -> Result<Experiment, ReproError> {
    let rate = 15.0;
    let mut rig = rig(robot, None, 41)?;
    let w = core::f64::consts::TAU / 13.0;
    rig.bed
        .world
        .borrow_mut()
        .set_hand(Some(Box::new(move |t: f64, _: &fmc_math::Pose| {
            Vector6::new(
                lbf(0.8) * (w * t).cos(),
                0.0,
                lbf(0.5) * (2.0 * w * t).cos(),
                0.0,
                0.0,
                0.0,
            )
        })));
    let mut ctl = controller(&rig, Accommodation::thesis(), rate)?;
    let rec = rig.run(&mut ctl, (13.0 * rate) as u64, |_, _, _| {})?;
    // Velocity over cycle k follows the command of cycle k-1 (the servo's one-cycle lag).
    let pairs = |axis: usize| -> (Vec<f64>, Vec<f64>) {
        rec.records
            .windows(2)
            .filter(|p| p[0].measured[axis].abs() > lbf(0.25))
            .map(|p| (p[0].measured[axis], p[1].velocity[axis]))
            .unzip()
    };
    let (fx, vx) = pairs(0);
    let (fz, vz) = pairs(2);
    let sx = slope_through_origin(&fx, &vx);
    let sz = slope_through_origin(&fz, &vz);
    let range = |i: usize| {
        let v: Vec<f64> = rec.records.iter().map(|r| r.position[i]).collect();
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    Ok(Experiment {
        name: "accommodation",
        metrics: vec![
            ("slope_x_m_per_Ns", Some(sx)),
            ("slope_z_m_per_Ns", Some(sz)),
            (
                "expected_slope_x_m_per_Ns",
                Some(mm_per_lbf_to_m_per_n(3.5) * rate),
            ),
            (
                "expected_slope_z_m_per_Ns",
                Some(mm_per_lbf_to_m_per_n(5.25) * rate),
            ),
            ("slope_ratio_z_over_x", Some(sz / sx)),
            ("x_range_m", Some(range(0))),
            ("z_range_m", Some(range(2))),
        ],
        stopped: stopped(&rec),
        columns: PUSH_COLUMNS,
        series: push_series(&rec),
    })
}

/// Section 4.2, figures 4-5, 4-6: the virtual spring `K = diag(10, 3, 7)` mm/lbf about the
/// start pose (the thesis's `u* = (0, −944, −7) mm` is in its own base frame, outside this
/// fixture's workspace), 0.25 lbf dead band, 15 Hz; the hand pushes in random X-Z
/// directions (1-3 lbf) for 3 s, then lets go for 3 s, five times.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn virtual_spring(robot: &Path) -> Result<Experiment, ReproError> {
    let rate = 15.0;
    let mut rig = rig(robot, None, 42)?;
    let eq = rig.tool_pose();
    let mut ctl = controller(&rig, VirtualSpring::thesis(eq), rate)?;
    let mut rng = Rng::new(4242);
    let world = rig.bed.world.clone();
    let mut push = Vector6::zeros();
    let rec = rig.run(&mut ctl, (30.0 * rate) as u64, |_, k, _| {
        let c = k % 90;
        if c == 0 {
            let a = rng.uniform() * core::f64::consts::TAU;
            let m = lbf(1.0 + 2.0 * rng.uniform());
            push = Vector6::new(m * a.cos(), 0.0, m * a.sin(), 0.0, 0.0, 0.0);
        }
        let f = if c < 45 { push } else { Vector6::zeros() };
        world
            .borrow_mut()
            .set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| f)));
    })?;
    // Static stiffness: displacement against force at the end of each push (last 0.5 s).
    let (mut fx, mut dx, mut fz, mut dz, mut back) = (vec![], vec![], vec![], vec![], 0.0f64);
    for (k, r) in rec.records.iter().enumerate() {
        let c = k % 90;
        let d = r.position - eq.translation;
        if (38..45).contains(&c) {
            fx.push(r.hand[0]);
            dx.push(d.x);
            fz.push(r.hand[2]);
            dz.push(d.z);
        }
        if c == 89 {
            back = back.max(d.norm());
        }
    }
    Ok(Experiment {
        name: "virtual-spring",
        metrics: vec![
            ("compliance_x_m_per_N", Some(slope_through_origin(&fx, &dx))),
            ("compliance_z_m_per_N", Some(slope_through_origin(&fz, &dz))),
            (
                "expected_compliance_x_m_per_N",
                Some(mm_per_lbf_to_m_per_n(10.0)),
            ),
            (
                "expected_compliance_z_m_per_N",
                Some(mm_per_lbf_to_m_per_n(7.0)),
            ),
            ("return_error_m", Some(back)),
        ],
        stopped: stopped(&rec),
        columns: PUSH_COLUMNS,
        series: push_series(&rec),
    })
}

/// Section 4.2.1.2, figures 4-7, 4-8: the virtual plane fixture (three points, eq. 4-6..4-8)
/// on the accommodation law, a plane through the start point tilted 30° about y; random
/// 0.5-2 lbf pushes in any direction, a new one every second, for 20 s at 15 Hz.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn virtual_fixture(robot: &Path) -> Result<Experiment, ReproError> {
    let rate = 15.0;
    let mut rig = rig(robot, None, 43)?;
    let p0 = rig.tool_pose().translation;
    let (s, c) = 30f64.to_radians().sin_cos();
    let pts = [
        p0,
        p0 + Vector3::new(0.1 * c, 0.0, 0.1 * s),
        p0 + Vector3::new(0.0, 0.1, 0.0),
    ];
    let k = mm_per_lbf_to_m_per_n(3.5);
    let fixture = VirtualFixture::plane(pts, Vector3::new(k, k, 1.5 * k), lbf(0.25))?;
    let check = fixture.clone();
    let mut ctl = controller(&rig, fixture, rate)?;
    let mut rng = Rng::new(4343);
    let world = rig.bed.world.clone();
    let rec = rig.run(&mut ctl, (20.0 * rate) as u64, |_, k, _| {
        if k % 15 == 0 {
            let d = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
            let f = d * lbf(0.5 + 1.5 * rng.uniform());
            world
                .borrow_mut()
                .set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| {
                    Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
                })));
        }
    })?;
    let dist: Vec<f64> = rec
        .records
        .iter()
        .map(|r| check.distance(&r.position))
        .collect();
    let max = dist.iter().copied().fold(0.0, f64::max);
    let rms = (dist.iter().map(|d| d * d).sum::<f64>() / dist.len().max(1) as f64).sqrt();
    let travelled = rec
        .records
        .windows(2)
        .map(|w| (w[1].position - w[0].position).norm())
        .sum::<f64>();
    Ok(Experiment {
        name: "virtual-fixture",
        metrics: vec![
            ("max_plane_error_m", Some(max)),
            ("rms_plane_error_m", Some(rms)),
            ("path_length_m", Some(travelled)),
        ],
        stopped: stopped(&rec),
        columns: PUSH_COLUMNS,
        series: push_series(&rec),
    })
}

#[allow(clippy::too_many_arguments)]
fn contact_task(
    name: &str,
    rate: f64,
    duration: f64,
    speed_mm_s: f64,
    law: LawSpec,
    floor_lbf: f64,
    reference: Profile,
    seed: u64,
) -> Task {
    let threshold = lbf(0.25);
    Task {
        name: name.to_string(),
        description: String::new(),
        robot: Default::default(),
        environment: None,
        rate_hz: rate,
        duration,
        seed,
        approach_direction: -Vector3::z(),
        approach_speed: speed_mm_s * M_PER_MM,
        plan: PhasePlan {
            contact_threshold: threshold,
            transition_time: 0.0,
            contact_time: f64::INFINITY,
            retract_distance: 0.0,
            loss_threshold: 0.2 * threshold,
        },
        transition_gain_scale: 1.0,
        law,
        dead_band: lbf(floor_lbf),
        reference,
        retract_speed: 0.0,
    }
}

fn pid() -> LawSpec {
    let g = mm_per_lbf_to_m_per_n;
    LawSpec::Pid {
        kp: g(0.1),
        kv: g(0.1),
        ki: g(0.01),
    }
}

fn contact_experiment(
    name: &'static str,
    robot: &Path,
    env: EnvironmentFile,
    task: &Task,
) -> Result<Experiment, ReproError> {
    let run: TaskRun = run_task_in(task, robot, Some(env))?;
    let m = &run.metrics;
    Ok(Experiment {
        name,
        metrics: m
            .pairs()
            .into_iter()
            .chain([
                ("approach_velocity_m_s", Some(task.approach_speed)),
                ("control_rate_Hz", Some(task.rate_hz)),
            ])
            .collect(),
        stopped: m.stopped.clone(),
        columns: &["t_s", "force_N", "reference_N", "z_m"],
        series: run
            .series
            .iter()
            .zip(&run.record.records)
            .map(|((t, f, r), rec)| vec![*t, *f, *r, rec.position.z])
            .collect(),
    })
}

/// All ten experiments, in the order of `fmc reproduce force-control`. `env_dir` holds
/// `compliant-scale.toml` and `cork-pad.toml`.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn force_control(robot: &Path, env_dir: &Path) -> Result<Vec<Experiment>, ReproError> {
    let compliant = EnvironmentFile::load(&env_dir.join("compliant-scale.toml"))?;
    let stiff = EnvironmentFile::load(&env_dir.join("cork-pad.toml"))?;
    let five = Profile::Constant { value: lbf(5.0) };
    let sine = Profile::RectifiedSine {
        amplitude: lbf(3.0),
        period: 50.0,
    };
    let g = mm_per_lbf_to_m_per_n;
    let mut out = vec![
        accommodation(robot)?,
        virtual_spring(robot)?,
        virtual_fixture(robot)?,
    ];
    // Section 4.3: 15 Hz, 2.25 mm/s on the scale; 10 Hz, 2.0 mm/s on the cork pad.
    let t = contact_task(
        "force-regulation-compliant",
        15.0,
        25.0,
        2.25,
        pid(),
        0.0,
        five.clone(),
        1,
    );
    out.push(contact_experiment(
        "force-regulation-compliant",
        robot,
        compliant.clone(),
        &t,
    )?);
    let t = contact_task(
        "force-regulation-stiff",
        10.0,
        25.0,
        2.0,
        pid(),
        0.0,
        five.clone(),
        1,
    );
    out.push(contact_experiment(
        "force-regulation-stiff",
        robot,
        stiff,
        &t,
    )?);
    // Section 4.4: 15 Hz, 2.5 mm/s.
    for (name, kp) in [
        ("compliant-kp-0.003", 0.003),
        ("compliant-kp-0.01", 0.01),
        ("compliant-kp-0.03", 0.03),
    ] {
        let law = LawSpec::Compliant { kp: g(kp) };
        let t = contact_task(name, 15.0, 60.0, 2.5, law, 0.0, five.clone(), 2);
        out.push(contact_experiment(name, robot, compliant.clone(), &t)?);
    }
    // Section 4.5: 25 Hz, 1.25 mm/s, 0.45 lbf floor, 50 s after contact.
    let t = contact_task(
        "force-tracking-pure",
        25.0,
        60.0,
        1.25,
        pid(),
        0.45,
        sine.clone(),
        3,
    );
    out.push(contact_experiment(
        "force-tracking-pure",
        robot,
        compliant.clone(),
        &t,
    )?);
    let law = LawSpec::Compliant { kp: g(0.003) };
    let t = contact_task(
        "force-tracking-compliant",
        25.0,
        60.0,
        1.25,
        law,
        0.45,
        sine,
        3,
    );
    out.push(contact_experiment(
        "force-tracking-compliant",
        robot,
        compliant,
        &t,
    )?);
    Ok(out)
}
