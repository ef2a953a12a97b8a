//! The chapter-4 experiments on the simulated testbed with the thesis's parameters, for
//! `fmc reproduce force-control` (sections 4.2..4.5, table 6-3). Nothing here is tuned
//! toward the thesis's results: the parameters are the thesis's, the readings of ambiguous
//! ones are documented where they are made, and the metrics are whatever the model gives.
//!
//! The force laws of sections 4.3..4.5 (the PID `(0.1, 0.1, 0.01)` and the compliant
//! `K = 0.003 / 0.01 / 0.03`) are given without a unit. Every contact experiment therefore
//! runs twice ([`GainReading`]): with the gains read as mm/lbf per control cycle (the unit
//! section 4.2 states for its gains; the experiment keeps its plain name) and as mm/N per
//! cycle (the name ends in `-mm-per-n`; gains ×4.448, `Task::with_gains_scaled`).

use std::path::Path;

use fmc_cell::{
    AfterCycle, BeforeCycle, Cell, CellError, CellSpec, HandPush, LoopPlan, LoopRun, RunObserver,
    RunOptions, RunStart, SimWorld,
};
use fmc_control::{
    Accommodation, CartesianLaw, PositionForceController, Resolver, Supervisor, VirtualFixture,
    VirtualSpring,
};
use fmc_criteria::response::slope_through_origin;
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::units::{M_PER_MM, N_PER_LBF, mm_per_lbf_to_m_per_n};
use fmc_model::LoadOptions;
use fmc_sim::{EnvironmentFile, SplitMix64};
use fmc_task::{ContactTask, LawSpec, Profile, Task};

use crate::error::ReproError;

/// The unit in which the thesis's unlabelled force-law gains of sections 4.3..4.5 are
/// read. Both are per control cycle (the thesis's laws are delta controllers, section 4.8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainReading {
    /// mm/lbf per cycle: the unit section 4.2 states for the gains of eq. 4-2 and 4-4.
    MmPerLbf,
    /// mm/N per cycle: the gains 4.448 times larger in SI.
    MmPerN,
}

impl GainReading {
    /// Both readings, mm/lbf first.
    pub const ALL: [GainReading; 2] = [GainReading::MmPerLbf, GainReading::MmPerN];

    /// In words, for reports: `mm/lbf per cycle`, `mm/N per cycle`.
    pub fn label(self) -> &'static str {
        match self {
            Self::MmPerLbf => "mm/lbf per cycle",
            Self::MmPerN => "mm/N per cycle",
        }
    }

    /// The suffix of an experiment's name under this reading (`""`, `"-mm-per-n"`).
    pub fn suffix(self) -> &'static str {
        match self {
            Self::MmPerLbf => "",
            Self::MmPerN => "-mm-per-n",
        }
    }

    /// The factor on gains read as mm/lbf that gives this reading.
    pub fn scale(self) -> f64 {
        match self {
            Self::MmPerLbf => 1.0,
            Self::MmPerN => N_PER_LBF,
        }
    }
}

/// One experiment's outcome: named metrics (SI, unit suffix in the key) and its series.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Stable name (`accommodation`, `force-regulation-compliant`, ...; `-mm-per-n` at the
    /// end for the mm/N reading of the gains).
    pub name: &'static str,
    /// The reading of the gain unit (`None`: the thesis states the unit).
    pub reading: Option<GainReading>,
    /// `(key, value)`; `None` = not applicable / not reached.
    pub metrics: Vec<(&'static str, Option<f64>)>,
    /// Why the run ended.
    pub stopped: String,
    /// Column names of [`Experiment::series`].
    pub columns: &'static [&'static str],
    /// Time series for plots.
    pub series: Vec<Vec<f64>>,
    /// The robot it ran on: the model's name, with the tip when one was chosen
    /// (`powercube`, `gripper7 (tip tcp)`).
    pub robot: String,
}

fn lbf(x: f64) -> f64 {
    x * N_PER_LBF
}

/// The simulated testbed of the experiments: the `sim` cell (the position-servo plant, the
/// sensor streaming at 240 Hz into the thesis's pipeline — bias over 100 readings at rest,
/// 16-point moving average, eq. 4-1 — and the thesis's safety limits), the robot read
/// with `options`, starting at the testbed's tool pose above `env`'s surface.
fn cell(
    robot: &Path,
    options: &LoadOptions,
    env: Option<EnvironmentFile>,
    seed: u64,
) -> Result<Cell, ReproError> {
    let mut spec = CellSpec::preset("sim")?;
    spec.robot_options = options.clone();
    Ok(Cell::build(
        &spec,
        robot,
        &SimWorld {
            environment: env,
            seed,
        },
    )?)
}

/// The position-based controller of a section-4.2 experiment on `cell`: `law` at `rate`
/// Hz, damped least squares, the cell's safety limits.
fn controller<L: CartesianLaw>(
    cell: &Cell,
    law: L,
    rate: f64,
) -> Result<PositionForceController<L>, ReproError> {
    let sup = Supervisor::new(cell.limits())?;
    Ok(PositionForceController::new(
        cell.chain().clone(),
        law,
        Resolver::dls_default(cell.chain().dof()),
        sup,
        1.0 / rate,
    )?)
}

/// A section-4.2 experiment's hooks: the hand push it starts with, its action before each
/// cycle, and the true hand wrench after each cycle (for its plots and fits).
struct Pushes<F> {
    start: Option<HandPush>,
    before: F,
    hand: Vec<Vector6<f64>>,
}

impl<F: FnMut(&mut BeforeCycle<'_>)> RunObserver for Pushes<F> {
    fn on_start(&mut self, start: &mut RunStart<'_>) -> Result<(), CellError> {
        if let (Some(h), Some(t)) = (self.start.take(), start.truth.as_mut()) {
            t.set_hand(Some(h));
        }
        Ok(())
    }
    fn before_cycle(&mut self, cycle: &mut BeforeCycle<'_>) {
        (self.before)(cycle);
    }
    fn after_cycle(&mut self, cycle: &AfterCycle<'_>) {
        self.hand
            .push(cycle.truth.map_or_else(Vector6::zeros, |t| t.hand_wrench()));
    }
}

/// The records of a section-4.2 experiment's run, with the true hand wrench of each cycle
/// and the tool velocity averaged over the previous control period (the velocity of a
/// position servo fed a staircase varies within a period).
struct PushRun {
    run: LoopRun,
    hand: Vec<Vector6<f64>>,
    velocity: Vec<Vector3<f64>>,
}

/// Runs `ctl` on `cell` for `seconds` at `rate` with a hand push `start` from the first
/// cycle and `before` before each.
fn run_pushed<L: CartesianLaw>(
    cell: &mut Cell,
    ctl: &mut PositionForceController<L>,
    name: &str,
    rate: f64,
    seconds: f64,
    start: Option<HandPush>,
    before: impl FnMut(&mut BeforeCycle<'_>),
) -> Result<PushRun, ReproError> {
    let plan = LoopPlan {
        name: name.to_string(),
        phases: vec![name.to_string(), "done".into()],
        rate_hz: rate,
        cycles: (seconds * rate).round() as u64,
        normal: -Vector3::z(),
    };
    let mut pushes = Pushes {
        start,
        before,
        hand: Vec::new(),
    };
    let from = cell.start_tool_pose().translation;
    let run = cell.run_controller(ctl, &plan, &RunOptions::default(), &mut [&mut pushes])?;
    let mut prev = from;
    let velocity = run
        .records
        .iter()
        .map(|r| {
            let v = (r.position - prev) * rate;
            prev = r.position;
            v
        })
        .collect();
    Ok(PushRun {
        run,
        hand: pushes.hand,
        velocity,
    })
}

fn stopped(run: &LoopRun) -> String {
    run.stop
        .map_or_else(|| "completed".to_string(), |s| s.code().to_string())
}

fn push_series(rec: &PushRun, eq: &Vector3<f64>) -> Vec<Vec<f64>> {
    rec.run
        .records
        .iter()
        .zip(&rec.hand)
        .zip(&rec.velocity)
        .map(|((r, hand), v)| {
            vec![
                r.t,
                hand[0],
                hand[2],
                r.measured[0],
                r.measured[2],
                r.position.x,
                r.position.z,
                v.x,
                v.z,
                r.position.x - eq.x,
                r.position.z - eq.z,
            ]
        })
        .collect()
}

/// The columns of the hand-guided experiments (section 4.2): the hand's force, the force
/// the controller saw (after the 16-point average and eq. 4-1), the tool's position,
/// velocity and displacement from its start (the spring's equilibrium).
pub const PUSH_COLUMNS: &[&str] = &[
    "t_s",
    "hand_fx_N",
    "hand_fz_N",
    "meas_fx_N",
    "meas_fz_N",
    "x_m",
    "z_m",
    "vx_m_s",
    "vz_m_s",
    "dx_m",
    "dz_m",
];

/// Section 4.2, figures 4-1..4-4: accommodation with `K = diag(3.5, 3.5, 5.25)` mm/lbf,
/// 0.25 lbf dead band, 15 Hz, while a hand pushes the tool around a figure of eight in the
/// X-Z plane in 13 s. The push is `F = (0.8 cos ωt, 0, 0.5 cos 2ωt)` lbf, `ω = 2π/13 s`,
/// chosen so the tool stays under the supervisor's 50 mm/s (the thesis's ±450 mm figure
/// would need ~220 mm/s); the figure is therefore smaller than figure 4-1.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn accommodation(robot: &Path, options: &LoadOptions) -> Result<Experiment, ReproError> {
    let rate = 15.0;
    let mut cell = cell(robot, options, None, 41)?;
    let start = cell.start_tool_pose().translation;
    let w = core::f64::consts::TAU / 13.0;
    let hand: HandPush = Box::new(move |t: f64, _: &fmc_math::Pose| {
        Vector6::new(
            lbf(0.8) * (w * t).cos(),
            0.0,
            lbf(0.5) * (2.0 * w * t).cos(),
            0.0,
            0.0,
            0.0,
        )
    });
    let mut ctl = controller(&cell, Accommodation::thesis(), rate)?;
    let rec = run_pushed(
        &mut cell,
        &mut ctl,
        "accommodation",
        rate,
        13.0,
        Some(hand),
        |_| {},
    )?;
    // Velocity over cycle k follows the command of cycle k-1 (the servo's one-cycle lag).
    let records = &rec.run.records;
    let pairs = |axis: usize| -> (Vec<f64>, Vec<f64>) {
        records
            .iter()
            .zip(rec.velocity.iter().skip(1))
            .filter(|(r, _)| r.measured[axis].abs() > lbf(0.25))
            .map(|(r, v)| (r.measured[axis], v[axis]))
            .unzip()
    };
    let (fx, vx) = pairs(0);
    let (fz, vz) = pairs(2);
    let sx = slope_through_origin(&fx, &vx);
    let sz = slope_through_origin(&fz, &vz);
    let range = |i: usize| {
        let v: Vec<f64> = records.iter().map(|r| r.position[i]).collect();
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    Ok(Experiment {
        name: "accommodation",
        reading: None,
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
            ("slope_z_over_x_ratio", Some(sz / sx)),
            ("x_range_m", Some(range(0))),
            ("z_range_m", Some(range(2))),
        ],
        stopped: stopped(&rec.run),
        columns: PUSH_COLUMNS,
        series: push_series(&rec, &start),
        robot: String::new(),
    })
}

/// Section 4.2, figures 4-5, 4-6: the virtual spring `K = diag(10, 3, 7)` mm/lbf about the
/// start pose (the thesis's `u* = (0, −944, −7) mm` is in its own base frame, outside this
/// fixture's workspace), 0.25 lbf dead band, 15 Hz; the hand pushes in random X-Z
/// directions (1-3 lbf) for 3 s, then lets go for 3 s, five times.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn virtual_spring(robot: &Path, options: &LoadOptions) -> Result<Experiment, ReproError> {
    let rate = 15.0;
    let mut cell = cell(robot, options, None, 42)?;
    let eq = cell.start_tool_pose();
    let mut ctl = controller(&cell, VirtualSpring::thesis(eq), rate)?;
    let mut rng = SplitMix64::new(4242);
    let mut push = Vector6::zeros();
    let rec = run_pushed(
        &mut cell,
        &mut ctl,
        "virtual-spring",
        rate,
        30.0,
        None,
        |c: &mut BeforeCycle<'_>| {
            let k = c.k % 90;
            if k == 0 {
                let a = rng.uniform() * core::f64::consts::TAU;
                let m = lbf(1.0 + 2.0 * rng.uniform());
                push = Vector6::new(m * a.cos(), 0.0, m * a.sin(), 0.0, 0.0, 0.0);
            }
            let f = if k < 45 { push } else { Vector6::zeros() };
            if let Some(t) = c.truth.as_mut() {
                t.set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| f)));
            }
        },
    )?;
    // Static stiffness: displacement against force at the end of each push (last 0.5 s).
    let (mut fx, mut dx, mut fz, mut dz, mut back) = (vec![], vec![], vec![], vec![], 0.0f64);
    for (k, (r, hand)) in rec.run.records.iter().zip(&rec.hand).enumerate() {
        let c = k % 90;
        let d = r.position - eq.translation;
        if (38..45).contains(&c) {
            fx.push(hand[0]);
            dx.push(d.x);
            fz.push(hand[2]);
            dz.push(d.z);
        }
        if c == 89 {
            back = back.max(d.norm());
        }
    }
    Ok(Experiment {
        name: "virtual-spring",
        reading: None,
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
        stopped: stopped(&rec.run),
        columns: PUSH_COLUMNS,
        series: push_series(&rec, &eq.translation),
        robot: String::new(),
    })
}

/// The columns of the virtual-fixture experiment: the hand's force, its magnitude and the
/// magnitude of its projection on the plane (eq. 4-8, figure 4-8), the tool position, its
/// closest point on the plane (x, z) and its signed distance from the plane.
pub const FIXTURE_COLUMNS: &[&str] = &[
    "t_s",
    "hand_fx_N",
    "hand_fy_N",
    "hand_fz_N",
    "applied_force_N",
    "projected_force_N",
    "x_m",
    "y_m",
    "z_m",
    "on_plane_x_m",
    "on_plane_z_m",
    "plane_error_m",
];

/// Section 4.2.1.2, figures 4-7, 4-8: the virtual plane fixture (three points, eq. 4-6..4-8)
/// on the accommodation law, a plane through the start point tilted 30° about y; random
/// 0.5-2 lbf pushes in any direction, a new one every second, for 20 s at 15 Hz.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn virtual_fixture(robot: &Path, options: &LoadOptions) -> Result<Experiment, ReproError> {
    let rate = 15.0;
    let mut cell = cell(robot, options, None, 43)?;
    let p0 = cell.start_tool_pose().translation;
    let (s, c) = 30f64.to_radians().sin_cos();
    let pts = [
        p0,
        p0 + Vector3::new(0.1 * c, 0.0, 0.1 * s),
        p0 + Vector3::new(0.0, 0.1, 0.0),
    ];
    let normal = (pts[1] - pts[0]).cross(&(pts[2] - pts[0])).normalize();
    let k = mm_per_lbf_to_m_per_n(3.5);
    let fixture = VirtualFixture::plane(pts, Vector3::new(k, k, 1.5 * k), lbf(0.25))?;
    let check = fixture.clone();
    let mut ctl = controller(&cell, fixture, rate)?;
    let mut rng = SplitMix64::new(4343);
    let rec = run_pushed(
        &mut cell,
        &mut ctl,
        "virtual-fixture",
        rate,
        20.0,
        None,
        |c: &mut BeforeCycle<'_>| {
            if c.k.is_multiple_of(15) {
                let d = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
                let f = d * lbf(0.5 + 1.5 * rng.uniform());
                if let Some(t) = c.truth.as_mut() {
                    t.set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| {
                        Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
                    })));
                }
            }
        },
    )?;
    let records = &rec.run.records;
    let dist: Vec<f64> = records
        .iter()
        .map(|r| check.distance(&r.position))
        .collect();
    let max = dist.iter().copied().fold(0.0, f64::max);
    let rms = (dist.iter().map(|d| d * d).sum::<f64>() / dist.len().max(1) as f64).sqrt();
    let travelled = records
        .windows(2)
        .map(|w| (w[1].position - w[0].position).norm())
        .sum::<f64>();
    let series = records
        .iter()
        .zip(&rec.hand)
        .map(|(r, hand)| {
            let f = Vector3::new(hand[0], hand[1], hand[2]);
            let f_plane = f - normal * f.dot(&normal);
            let e = (r.position - p0).dot(&normal);
            let on = r.position - normal * e;
            vec![
                r.t,
                f.x,
                f.y,
                f.z,
                f.norm(),
                f_plane.norm(),
                r.position.x,
                r.position.y,
                r.position.z,
                on.x,
                on.z,
                e,
            ]
        })
        .collect();
    Ok(Experiment {
        name: "virtual-fixture",
        reading: None,
        metrics: vec![
            ("max_plane_error_m", Some(max)),
            ("rms_plane_error_m", Some(rms)),
            ("path_length_m", Some(travelled)),
        ],
        stopped: stopped(&rec.run),
        columns: FIXTURE_COLUMNS,
        series,
        robot: String::new(),
    })
}

/// The test surface of a contact experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// The weighing scale, `compliant-scale.toml` (4391 N/m, eq. 4-13).
    Scale,
    /// The cork pad, `cork-pad.toml` (1.0e5 N/m, fmc's choice).
    Cork,
}

/// One contact experiment of sections 4.3..4.5 with the thesis's parameters, its gains as
/// printed (read as mm/lbf per cycle; [`GainReading::scale`] gives the other reading).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSpec {
    /// Name under the mm/lbf reading.
    pub name: &'static str,
    /// Name under the mm/N reading.
    pub name_mm_per_n: &'static str,
    /// The surface.
    pub surface: Surface,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Length of the run, s.
    pub duration_s: f64,
    /// Approach speed, mm/s.
    pub approach_mm_s: f64,
    /// `(K_P, K_V, K_I)` as printed; `K_V = K_I = 0` with `compliant` is eq. 4-11's `K`.
    pub gains: (f64, f64, f64),
    /// Compliant control (eq. 4-11) rather than the PID (eq. 4-10).
    pub compliant: bool,
    /// Floor of the reference (the 0.45 lbf "dead band" of section 4.5), lbf.
    pub floor_lbf: f64,
    /// Force tracking of the rectified sine of eq. 4-12 (3 lbf, 50 s) rather than
    /// regulation of 5 lbf.
    pub tracking: bool,
    /// Noise seed.
    pub seed: u64,
}

impl ContactSpec {
    /// The force law (SI, per cycle) under `reading`.
    pub fn law(&self, reading: GainReading) -> LawSpec {
        let g = |k: f64| mm_per_lbf_to_m_per_n(k) * reading.scale();
        let (kp, kv, ki) = self.gains;
        if self.compliant {
            LawSpec::Compliant { kp: g(kp) }
        } else {
            LawSpec::Pid {
                kp: g(kp),
                kv: g(kv),
                ki: g(ki),
            }
        }
    }

    /// The experiment's name under `reading`.
    pub fn name(&self, reading: GainReading) -> &'static str {
        match reading {
            GainReading::MmPerLbf => self.name,
            GainReading::MmPerN => self.name_mm_per_n,
        }
    }
}

#[allow(clippy::too_many_arguments)] // one constructor for a table of constants
const fn spec(
    name: &'static str,
    name_mm_per_n: &'static str,
    surface: Surface,
    rate_hz: f64,
    duration_s: f64,
    approach_mm_s: f64,
    gains: (f64, f64, f64),
    compliant: bool,
) -> ContactSpec {
    ContactSpec {
        name,
        name_mm_per_n,
        surface,
        rate_hz,
        duration_s,
        approach_mm_s,
        gains,
        compliant,
        floor_lbf: 0.0,
        tracking: false,
        seed: 1,
    }
}

const PID: (f64, f64, f64) = (0.1, 0.1, 0.01);

/// The contact experiments, in the order they are run: section 4.3 (regulation of 5 lbf by
/// the PID at 15 Hz and 2.25 mm/s on the scale, at 10 Hz and 2.0 mm/s on the cork pad),
/// section 4.4 (compliant control at three gains, 15 Hz, 2.5 mm/s), section 4.5 (tracking
/// of eq. 4-12 at 25 Hz, 1.25 mm/s, 0.45 lbf floor, table 6-3's `K = 0.003` for compliant
/// control); then two runs that are not experiments of the thesis but test readings of it:
/// the PID regulation without its integral term (`K_I = 0`), which shows what that term
/// does, and compliant tracking with `K = 0.03`, section 4.5's "the values of all
/// parameters were maintained constant" (the regulation gain) instead of table 6-3's 0.003.
pub const CONTACT: &[ContactSpec] = &[
    spec(
        "force-regulation-compliant",
        "force-regulation-compliant-mm-per-n",
        Surface::Scale,
        15.0,
        25.0,
        2.25,
        PID,
        false,
    ),
    spec(
        "force-regulation-stiff",
        "force-regulation-stiff-mm-per-n",
        Surface::Cork,
        10.0,
        25.0,
        2.0,
        PID,
        false,
    ),
    ContactSpec {
        seed: 2,
        ..spec(
            "compliant-kp-0.003",
            "compliant-kp-0.003-mm-per-n",
            Surface::Scale,
            15.0,
            60.0,
            2.5,
            (0.003, 0.0, 0.0),
            true,
        )
    },
    ContactSpec {
        seed: 2,
        ..spec(
            "compliant-kp-0.01",
            "compliant-kp-0.01-mm-per-n",
            Surface::Scale,
            15.0,
            60.0,
            2.5,
            (0.01, 0.0, 0.0),
            true,
        )
    },
    ContactSpec {
        seed: 2,
        ..spec(
            "compliant-kp-0.03",
            "compliant-kp-0.03-mm-per-n",
            Surface::Scale,
            15.0,
            60.0,
            2.5,
            (0.03, 0.0, 0.0),
            true,
        )
    },
    ContactSpec {
        floor_lbf: 0.45,
        tracking: true,
        seed: 3,
        ..spec(
            "force-tracking-pure",
            "force-tracking-pure-mm-per-n",
            Surface::Scale,
            25.0,
            60.0,
            1.25,
            PID,
            false,
        )
    },
    ContactSpec {
        floor_lbf: 0.45,
        tracking: true,
        seed: 3,
        ..spec(
            "force-tracking-compliant",
            "force-tracking-compliant-mm-per-n",
            Surface::Scale,
            25.0,
            60.0,
            1.25,
            (0.003, 0.0, 0.0),
            true,
        )
    },
    spec(
        "force-regulation-compliant-ki-0",
        "force-regulation-compliant-ki-0-mm-per-n",
        Surface::Scale,
        15.0,
        25.0,
        2.25,
        (0.1, 0.1, 0.0),
        false,
    ),
    ContactSpec {
        floor_lbf: 0.45,
        tracking: true,
        seed: 3,
        ..spec(
            "force-tracking-compliant-kp-0.03",
            "force-tracking-compliant-kp-0.03-mm-per-n",
            Surface::Scale,
            25.0,
            60.0,
            1.25,
            (0.03, 0.0, 0.0),
            true,
        )
    },
];

/// The task of a contact experiment under a reading: the approach of figure 4-17 along
/// −z until 0.25 lbf, then the force law for the rest of the run (no transition, no
/// retract), the reference `max(f(t_c), floor)`.
pub fn contact_task(spec: &ContactSpec, reading: GainReading) -> Task {
    let threshold = lbf(0.25);
    let reference = if spec.tracking {
        Profile::RectifiedSine {
            amplitude: lbf(3.0),
            period: 50.0,
        }
    } else {
        Profile::Constant { value: lbf(5.0) }
    };
    Task::from_contact(ContactTask {
        name: spec.name(reading).to_string(),
        description: String::new(),
        robot: Default::default(),
        environment: None,
        rate_hz: spec.rate_hz,
        duration: spec.duration_s,
        seed: spec.seed,
        approach_direction: -Vector3::z(),
        approach_speed: spec.approach_mm_s * M_PER_MM,
        contact_threshold: threshold,
        transition_time: 0.0,
        transition_gain_scale: 1.0,
        contact_time: f64::INFINITY,
        law: spec.law(GainReading::MmPerLbf),
        dead_band: lbf(spec.floor_lbf),
        reference,
        retract_distance: 0.0,
        retract_speed: 0.0,
    })
    .with_gains_scaled(reading.scale())
}

/// The columns of a contact experiment: the true contact force, the force the controller
/// saw (after the 16-point average), the reference, the tool height and the commanded
/// differential motion along z this cycle (figure 4-11).
pub const CONTACT_COLUMNS: &[&str] = &[
    "t_s",
    "force_N",
    "measured_force_N",
    "reference_N",
    "z_m",
    "dz_m",
];

/// Runs one contact experiment under `reading` on the surface of `env`.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn contact_experiment(
    spec: &ContactSpec,
    reading: GainReading,
    robot: &Path,
    options: &LoadOptions,
    env: EnvironmentFile,
) -> Result<Experiment, ReproError> {
    let task = contact_task(spec, reading);
    let run = cell(robot, options, Some(env), spec.seed)?.run(&task)?;
    let m = &run.metrics;
    let (kp, kv, ki) = match spec.law(reading) {
        LawSpec::Pid { kp, kv, ki } => (kp, kv, ki),
        LawSpec::Compliant { kp } => (kp, 0.0, 0.0),
    };
    Ok(Experiment {
        name: spec.name(reading),
        reading: Some(reading),
        metrics: m
            .pairs()
            .into_iter()
            .chain([
                (
                    "approach_velocity_m_per_s",
                    Some(spec.approach_mm_s * M_PER_MM),
                ),
                ("control_rate_Hz", Some(spec.rate_hz)),
                ("kp_m_per_N_per_cycle", Some(kp)),
                ("kv_m_per_N_per_cycle", Some(kv)),
                ("ki_m_per_N_per_cycle", Some(ki)),
            ])
            .collect(),
        stopped: m.stopped.to_string(),
        columns: CONTACT_COLUMNS,
        series: run
            .records
            .iter()
            .map(|r| {
                vec![
                    r.t,
                    r.normal_force,
                    r.measured[2],
                    r.reference,
                    r.position.z,
                    r.du[2],
                ]
            })
            .collect(),
        robot: String::new(),
    })
}

/// Every experiment, in the order of `fmc reproduce force-control`: the three of section
/// 4.2 (accommodation, virtual spring, virtual fixture), the contact experiments of
/// [`CONTACT`] with the gains read as mm/lbf per cycle (the first seven keep the names of
/// the ten experiments of earlier reports), then the same under the mm/N reading. `env_dir`
/// holds `compliant-scale.toml` and `cork-pad.toml`.
///
/// # Errors
/// [`ReproError`] when the rig, a controller or the simulation fails.
pub fn force_control(robot: &Path, env_dir: &Path) -> Result<Vec<Experiment>, ReproError> {
    force_control_with(robot, &LoadOptions::default(), env_dir)
}

/// As [`force_control`], with the robot file read with `options` (a URDF's tip and the
/// joints held off its chain).
///
/// # Errors
/// As [`force_control`].
pub fn force_control_with(
    robot: &Path,
    options: &LoadOptions,
    env_dir: &Path,
) -> Result<Vec<Experiment>, ReproError> {
    let compliant = EnvironmentFile::load(&env_dir.join("compliant-scale.toml"))?;
    let stiff = EnvironmentFile::load(&env_dir.join("cork-pad.toml"))?;
    let mut out = vec![
        accommodation(robot, options)?,
        virtual_spring(robot, options)?,
        virtual_fixture(robot, options)?,
    ];
    for reading in GainReading::ALL {
        for spec in CONTACT {
            let env = match spec.surface {
                Surface::Scale => compliant.clone(),
                Surface::Cork => stiff.clone(),
            };
            out.push(contact_experiment(spec, reading, robot, options, env)?);
        }
    }
    let model = fmc_model::load_with(robot, options).map_err(|e| ReproError::Sim(e.into()))?;
    let label = match &options.tip {
        Some(tip) => format!("{} (tip {tip})", model.name),
        None => model.name.clone(),
    };
    for e in &mut out {
        e.robot.clone_from(&label);
    }
    Ok(out)
}
