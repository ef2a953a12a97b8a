//! Task files (`docs/task-format.md`): TOML, SI keys with the unit in the key name
//! (`speed_m_per_s`), the thesis's units as explicitly named alternatives (`speed_mm_per_s`,
//! `value_lbf`, `kp_mm_per_lbf_per_cycle`), every error naming the file, the line and the
//! key. Two forms:
//!
//! * the **contact form** of the chapter-4 fixtures (`[approach]`, `[law]`, `[reference]`,
//!   optional `[transition]` and `[retract]`): one force law along the approach normal,
//!   the four phases of figure 4-17;
//! * the **phase form** (`[[phase]]`): any number of phases, each a law of fmc-control over
//!   the six axes of a task frame, with exit conditions.
//!
//! Both are read into one [`Task`].

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use fmc_math::Pose;
use fmc_math::nalgebra::{Rotation3, Vector3, Vector6};
use fmc_math::units::N_PER_LBF;

use crate::doc::{
    ANGLE, ANGULAR_SPEED, Doc, FORCE, LENGTH, MOMENT, NONE, Node, Quantity, RATE, Read, SPEED,
    TIME, Tbl,
};
use crate::error::{KeyPlaces, Reason, TaskError, TaskWarning};
use crate::profile::Profile;
use crate::spec::{
    AXIS_NAMES, AxisSpec, Condition, ContactTask, Exit, FixtureGeometry, LawSpec,
    NullSpaceCriterion, PhaseLaw, PhaseSpec, PlantFidelity, Redundancy, StartPose, TaskLimits,
    frame_with_z,
};

/// A task (SI): the robot, where it starts, its limits, and its phases.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// Name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// The robot file (resolved against the task file's folder).
    pub robot: PathBuf,
    /// The tip link of a branching robot description (`None`: the model's own).
    pub tip: Option<String>,
    /// Joints off the tip chain locked at these values (rad, m).
    pub lock: Vec<(String, f64)>,
    /// The environment file, if any.
    pub environment: Option<PathBuf>,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Length of the run, s.
    pub duration: f64,
    /// Noise seed.
    pub seed: u64,
    /// The start pose (`None`: the cell's).
    pub start: Option<StartPose>,
    /// The plant of a simulated cell (`None`: the cell's).
    pub plant: Option<PlantFidelity>,
    /// The task's safety limits.
    pub limits: TaskLimits,
    /// Redundancy resolution (`None`: the default for the arm — damped least squares for
    /// six joints, the joint-range criterion in the null space for more).
    pub redundancy: Option<Redundancy>,
    /// Unit direction of the contact force on the tool (base frame): contact detection
    /// and the contact metrics read the force along it.
    pub contact_normal: Vector3<f64>,
    /// `−contact_normal`: the direction the tool approaches the surface in.
    pub approach_direction: Vector3<f64>,
    /// The phases, run in order from the first (exits may jump).
    pub phases: Vec<PhaseSpec>,
    /// The force reference along the contact normal of the main contact phase, N, over the
    /// time since contact (for the metrics; `Constant { 0 }` when no phase controls force
    /// along the normal).
    pub reference: Profile,
    /// The floor of that reference, N.
    pub dead_band: f64,
    /// Where each key of the task file is (file, line, column, span), for messages about
    /// a value that only a cell can judge; empty for a task made in code.
    pub places: KeyPlaces,
}

impl Task {
    /// The largest task file [`Task::load`] reads: 1 MiB (a task file is a few
    /// kilobytes).
    pub const MAX_FILE_BYTES: u64 = 1024 * 1024;

    /// Reads a task file (at most [`Task::MAX_FILE_BYTES`]). The warnings of
    /// [`Task::load_with_warnings`] are dropped.
    ///
    /// # Errors
    /// [`TaskError::Io`] (with the path and the I/O error); [`TaskError::Syntax`] for
    /// malformed TOML, [`TaskError::UnknownKey`] and [`TaskError::Invalid`] for a bad
    /// value (with its [`Reason`](crate::Reason)), each with its
    /// [`Place`](crate::Place) and displayed as `file:line: key: message`.
    pub fn load(path: &Path) -> Result<Self, TaskError> {
        Self::load_with_warnings(path).map(|(t, _)| t)
    }

    /// Reads a task file as [`Task::load`] does, with the warnings about what it says:
    /// a per-cycle gain whose key does not say `_per_cycle` (`kp_mm_per_lbf`), a bare key
    /// read in a unit it does not name (the contact form's `value = 5.0`, lbf). Each names
    /// `file:line: key` and what to write instead; the task is the same as without them.
    ///
    /// # Errors
    /// As [`Task::load`].
    pub fn load_with_warnings(path: &Path) -> Result<(Self, Vec<TaskWarning>), TaskError> {
        // The one bounded reader: at most MAX_FILE_BYTES; the error names file and limit.
        let text =
            fmc_math::files::read_to_string_bounded(path, Self::MAX_FILE_BYTES).map_err(|e| {
                TaskError::Io {
                    path: path.to_path_buf(),
                    source: std::sync::Arc::new(e),
                }
            })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::parse_with_warnings(&text, base, &path.display().to_string())
    }

    /// Parses a task; relative paths are resolved against `base`.
    ///
    /// # Errors
    /// As [`Task::load`], the file named `<task>`.
    pub fn parse(text: &str, base: &Path) -> Result<Self, TaskError> {
        Self::parse_named(text, base, "<task>")
    }

    /// Parses a task whose errors name it `file`.
    ///
    /// # Errors
    /// As [`Task::load`].
    pub fn parse_named(text: &str, base: &Path, file: &str) -> Result<Self, TaskError> {
        Self::parse_with_warnings(text, base, file).map(|(t, _)| t)
    }

    /// As [`Task::parse_named`], with the warnings of [`Task::load_with_warnings`].
    ///
    /// # Errors
    /// As [`Task::load`].
    pub fn parse_with_warnings(
        text: &str,
        base: &Path,
        file: &str,
    ) -> Result<(Self, Vec<TaskWarning>), TaskError> {
        let warnings = RefCell::new(Vec::new());
        let places = RefCell::new(KeyPlaces::new(file));
        let doc = Doc {
            text,
            file,
            warnings: &warnings,
            places: &places,
        };
        let mut root = doc.parse()?;
        let mut task = read_task(&mut root, base)?;
        root.finish()?;
        task.places = places.into_inner();
        Ok((task, warnings.into_inner()))
    }

    /// The chapter-4 contact task as a [`Task`]: phases `approach` (along the approach
    /// direction until the force exceeds the threshold), `transition` (the law at
    /// `transition_gain_scale`; back to `approach` if the force falls below a fifth of the
    /// threshold), `contact` (the law; its state carried over from the transition),
    /// `retract` (against the approach direction for the retract distance).
    pub fn from_contact(c: ContactTask) -> Task {
        let n = -c.approach_direction.normalize();
        let frame = frame_with_z(&n);
        let mut axes: [AxisSpec; 6] = Default::default();
        let force_axes = {
            let mut a = axes.clone();
            a[2] = AxisSpec::Force(c.reference.clone());
            a
        };
        let threshold = c.contact_threshold;
        let law = PhaseLaw::TaskFrame {
            force: Some(c.law),
            moment: None,
            axes: force_axes,
            dead_band: (0.0, 0.0),
            reference_floor: c.dead_band,
        };
        let mut phases = Vec::new();
        axes[2] = AxisSpec::Velocity(Profile::Constant {
            value: -c.approach_speed,
        });
        let has_transition = c.transition_time > 0.0;
        let has_retract = c.contact_time.is_finite();
        let (i_transition, i_contact) = if has_transition { (1, 2) } else { (1, 1) };
        let law_kind = c.law.name().to_string();
        phases.push(PhaseSpec {
            name: "approach".into(),
            kind: "move".into(),
            law: PhaseLaw::TaskFrame {
                force: None,
                moment: None,
                axes: axes.clone(),
                dead_band: (0.0, 0.0),
                reference_floor: 0.0,
            },
            frame,
            gain_scale: 1.0,
            carry_state: false,
            exits: vec![Exit {
                when: Condition::Contact(threshold),
                goto: i_transition,
            }],
        });
        if has_transition {
            phases.push(PhaseSpec {
                name: "transition".into(),
                kind: law_kind.clone(),
                law: law.clone(),
                frame,
                gain_scale: c.transition_gain_scale,
                carry_state: false,
                exits: vec![
                    Exit {
                        when: Condition::ForceBelow(0.2 * threshold),
                        goto: 0,
                    },
                    Exit {
                        when: Condition::After(c.transition_time),
                        goto: i_contact,
                    },
                ],
            });
        }
        let after_contact = i_contact + 1;
        phases.push(PhaseSpec {
            name: "contact".into(),
            kind: law_kind,
            law,
            frame,
            gain_scale: 1.0,
            carry_state: has_transition,
            exits: if has_retract {
                vec![Exit {
                    when: Condition::After(c.contact_time),
                    goto: after_contact,
                }]
            } else {
                Vec::new()
            },
        });
        if has_retract {
            axes[2] = AxisSpec::Velocity(Profile::Constant {
                value: c.retract_speed,
            });
            phases.push(PhaseSpec {
                name: "retract".into(),
                kind: "move".into(),
                law: PhaseLaw::TaskFrame {
                    force: None,
                    moment: None,
                    axes,
                    dead_band: (0.0, 0.0),
                    reference_floor: 0.0,
                },
                frame,
                gain_scale: 1.0,
                carry_state: false,
                exits: vec![Exit {
                    when: Condition::Moved(c.retract_distance),
                    goto: after_contact + 1,
                }],
            });
        }
        Task {
            name: c.name,
            description: c.description,
            robot: c.robot,
            tip: None,
            lock: Vec::new(),
            environment: c.environment,
            rate_hz: c.rate_hz,
            duration: c.duration,
            seed: c.seed,
            start: None,
            plant: None,
            limits: TaskLimits::default(),
            redundancy: None,
            contact_normal: n,
            approach_direction: -n,
            phases,
            reference: c.reference,
            dead_band: c.dead_band,
            places: KeyPlaces::default(),
        }
    }

    /// The task with every force-law gain multiplied by `k` (the chapter-4 reproduction
    /// runs the thesis's gains under a second reading of their unit: mm/N per cycle instead
    /// of mm/lbf per cycle is `k = N_PER_LBF`).
    pub fn with_gains_scaled(&self, k: f64) -> Task {
        let mut t = self.clone();
        for p in &mut t.phases {
            if let PhaseLaw::TaskFrame { force, moment, .. } = &mut p.law {
                *force = force.map(|l| l.scaled(k));
                *moment = moment.map(|l| l.scaled(k));
            }
        }
        t
    }

    /// The control period, s.
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The first force law of the task (the main contact phase's), if any.
    pub fn law(&self) -> Option<LawSpec> {
        self.phases.iter().find_map(|p| match &p.law {
            PhaseLaw::TaskFrame { force, .. } => *force,
            _ => None,
        })
    }

    /// The speed of the first phase when it is a move (the approach), m/s.
    pub fn approach_speed(&self) -> Option<f64> {
        let p = self.phases.first()?;
        match &p.law {
            PhaseLaw::TaskFrame {
                force: None,
                moment: None,
                axes,
                ..
            } => {
                let v = Vector3::from_fn(|i, _| match &axes[i] {
                    AxisSpec::Velocity(prof) => prof.value(0.0),
                    _ => 0.0,
                });
                Some((p.frame * v).norm())
            }
            _ => None,
        }
    }

    /// The index of the phase named `name`.
    pub fn phase_index(&self, name: &str) -> Option<usize> {
        self.phases.iter().position(|p| p.name == name)
    }
}

fn ensure(ok: bool, t: &Tbl<'_>, r: &Read<f64>, msg: &str) -> Result<f64, TaskError> {
    if ok {
        Ok(r.value)
    } else {
        Err(t.err(&r.span, &r.key, Reason::OutOfRange, msg))
    }
}

fn positive(r: Read<f64>, t: &Tbl<'_>) -> Result<f64, TaskError> {
    ensure(r.value > 0.0, t, &r, "must be > 0")
}

fn non_negative(r: Read<f64>, t: &Tbl<'_>) -> Result<f64, TaskError> {
    ensure(r.value >= 0.0, t, &r, "must be >= 0")
}

fn vec3(v: &[f64]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

fn unit3(t: &Tbl<'_>, r: &Read<Vec<f64>>) -> Result<Vector3<f64>, TaskError> {
    let v = vec3(&r.value);
    if v.norm() < 1e-9 {
        return Err(t.err(
            &r.span,
            &r.key,
            Reason::OutOfRange,
            "must be a non-zero vector",
        ));
    }
    Ok(v.normalize())
}

fn read_task(root: &mut Tbl<'_>, base: &Path) -> Result<Task, TaskError> {
    let name = root.req_string("name")?.value;
    let description = root
        .string("description")?
        .map_or(String::new(), |r| r.value);
    let (robot, tip, lock) = read_robot(root, base)?;
    let environment = root.string("environment")?.map(|r| base.join(r.value));
    let rate = root.req_num("rate", RATE)?;
    let rate_hz = ensure(
        (10.0..=1000.0).contains(&rate.value),
        root,
        &rate,
        "must be within 10..=1000",
    )?;
    let d = root.req_num("duration", TIME)?;
    let duration = ensure(
        d.value > 0.0 && d.value <= 3600.0,
        root,
        &d,
        "must be in (0, 3600]",
    )?;
    let seed = root.uint("seed")?.unwrap_or(1);
    let dt = 1.0 / rate_hz;
    let start = read_start(root)?;
    let plant = match root.string("plant")? {
        None => None,
        Some(r) => Some(match r.value.as_str() {
            "position-servo" => PlantFidelity::PositionServo,
            "rigid-body" => PlantFidelity::RigidBody,
            other => {
                return Err(root.err(
                    &r.span,
                    "plant",
                    Reason::UnknownName,
                    format!("`{other}`: expected `position-servo` or `rigid-body`"),
                ));
            }
        }),
    };
    let limits = read_limits(root)?;
    let redundancy = read_redundancy(root)?;
    let mut task = if root.has("phase") {
        for legacy in ["approach", "law", "reference", "transition", "retract"] {
            if let Some(t) = root.table(legacy)? {
                return Err(t.err_here(Reason::Structure, format!(
                    "`[{legacy}]` belongs to the contact form; a task with `[[phase]]` gives every phase its own law"
                )));
            }
        }
        read_phases(root, dt)?
    } else {
        read_contact_form(root, dt)?
    };
    task.name = name;
    task.description = description;
    task.robot = robot;
    task.tip = tip;
    task.lock = lock;
    task.environment = environment;
    task.rate_hz = rate_hz;
    task.duration = duration;
    task.seed = seed;
    task.start = start;
    task.plant = plant;
    task.limits = limits;
    task.redundancy = redundancy;
    Ok(task)
}

type RobotRef = (PathBuf, Option<String>, Vec<(String, f64)>);

/// `robot = "FILE"`, optionally `tip = "LINK"` and `[lock] JOINT = VALUE` (rad, m).
fn read_robot(root: &mut Tbl<'_>, base: &Path) -> Result<RobotRef, TaskError> {
    let robot = root.req_string("robot")?;
    let tip = root.string("tip")?.map(|r| r.value);
    let mut lock = Vec::new();
    if let Some(mut l) = root.table("lock")? {
        for n in l.keys() {
            let r = l.req_num(&n, NONE)?;
            lock.push((n, r.value));
        }
        l.finish()?;
    }
    Ok((base.join(robot.value), tip, lock))
}

fn read_start(root: &mut Tbl<'_>) -> Result<Option<StartPose>, TaskError> {
    let Some(mut s) = root.table("start")? else {
        return Ok(None);
    };
    let q = s.nums("q", ANGLE, 0, false)?;
    let p = s.nums("tool_position", LENGTH, 3, false)?;
    let o = s.nums("tool_rpy", ANGLE, 3, false)?;
    let out = match (q, p) {
        (Some(q), None) => {
            if let Some(o) = o {
                return Err(s.err(
                    &o.span,
                    &o.key,
                    Reason::Conflict,
                    "give the start as joints or as a tool pose, not both",
                ));
            }
            StartPose::Joints(q.value)
        }
        (None, Some(p)) => StartPose::Tool {
            position: vec3(&p.value),
            orientation: o.map(|o| {
                Pose::from_fixed_angles(0.0, 0.0, 0.0, o.value[0], o.value[1], o.value[2]).rotation
            }),
        },
        (Some(q), Some(_)) => {
            return Err(s.err(
                &q.span,
                &q.key,
                Reason::Conflict,
                "give the start as joints or as a tool pose, not both",
            ));
        }
        (None, None) => {
            return Err(s.err_here(
                Reason::Missing,
                format!(
                    "give {} or {}",
                    Tbl::spellings("q", ANGLE),
                    Tbl::spellings("tool_position", LENGTH)
                ),
            ));
        }
    };
    s.finish()?;
    Ok(Some(out))
}

fn read_limits(root: &mut Tbl<'_>) -> Result<TaskLimits, TaskError> {
    let Some(mut l) = root.table("limits")? else {
        return Ok(TaskLimits::default());
    };
    let pos3 = |l: &Tbl<'_>, r: Option<Read<Vec<f64>>>| -> Result<Option<[f64; 3]>, TaskError> {
        match r {
            None => Ok(None),
            Some(r) if r.value.iter().all(|x| *x > 0.0) => {
                Ok(Some([r.value[0], r.value[1], r.value[2]]))
            }
            Some(r) => Err(l.err(
                &r.span,
                &r.key,
                Reason::OutOfRange,
                "every limit must be > 0",
            )),
        }
    };
    let f = l.nums("max_force", FORCE, 3, true)?;
    let max_force_n = pos3(&l, f)?;
    let m = l.nums("max_moment", MOMENT, 3, true)?;
    let max_moment_nm = pos3(&l, m)?;
    let max_speed_m_per_s = match l.num("max_speed", SPEED)? {
        Some(r) => Some(positive(r, &l)?),
        None => None,
    };
    let lo = l.nums("workspace_min", LENGTH, 3, false)?;
    let hi = l.nums("workspace_max", LENGTH, 3, false)?;
    let workspace_m = match (lo, hi) {
        (None, None) => None,
        (Some(lo), Some(hi)) => {
            if lo.value.iter().zip(&hi.value).any(|(a, b)| a >= b) {
                return Err(l.err(
                    &hi.span,
                    &hi.key,
                    Reason::OutOfRange,
                    "every maximum must exceed its minimum",
                ));
            }
            Some((
                [lo.value[0], lo.value[1], lo.value[2]],
                [hi.value[0], hi.value[1], hi.value[2]],
            ))
        }
        (Some(r), None) | (None, Some(r)) => {
            return Err(l.err(
                &r.span,
                &r.key,
                Reason::Conflict,
                "give both `workspace_min_m` and `workspace_max_m`",
            ));
        }
    };
    let following_error_rad = match l.num("following_error", ANGLE)? {
        Some(r) => Some(positive(r, &l)?),
        None => None,
    };
    let contact_timeout_s = match l.num("contact_timeout", TIME)? {
        Some(r) => Some(positive(r, &l)?),
        None => None,
    };
    l.finish()?;
    Ok(TaskLimits {
        max_force_n,
        max_moment_nm,
        max_speed_m_per_s,
        workspace_m,
        following_error_rad,
        contact_timeout_s,
    })
}

fn read_redundancy(root: &mut Tbl<'_>) -> Result<Option<Redundancy>, TaskError> {
    let Some(mut r) = root.table("redundancy")? else {
        return Ok(None);
    };
    let criterion = match r.string("criterion")? {
        None => NullSpaceCriterion::JointRange,
        Some(c) => match c.value.as_str() {
            "none" => NullSpaceCriterion::None,
            "joint-range" => NullSpaceCriterion::JointRange,
            "manipulability" => NullSpaceCriterion::Manipulability,
            other => {
                return Err(r.err(
                    &c.span,
                    "criterion",
                    Reason::UnknownName,
                    format!("`{other}`: expected `joint-range`, `manipulability` or `none`"),
                ));
            }
        },
    };
    let gain = match r.num("gain", NONE)? {
        Some(g) => non_negative(g, &r)?,
        None => 0.05,
    };
    let weights = match r.nums("weights", NONE, 0, false)? {
        Some(w) if w.value.iter().all(|x| *x > 0.0) => Some(w.value),
        Some(w) => {
            return Err(r.err(
                &w.span,
                &w.key,
                Reason::OutOfRange,
                "every weight must be > 0",
            ));
        }
        None => None,
    };
    r.finish()?;
    Ok(Some(Redundancy {
        criterion,
        gain,
        weights,
    }))
}

// ---------------------------------------------------------------------------------------
// Gains.

/// A gain key family: rate-independent SI spellings (with the power of `T` that makes
/// them per cycle) and per-cycle spellings.
struct GainKeys {
    base: &'static str,
    /// `(suffix, factor, power of T)`.
    units: &'static [(&'static str, f64, i32)],
}

const MM: f64 = 1e-3;
const MM_PER_LBF: f64 = 1e-3 / N_PER_LBF;

const KP: GainKeys = GainKeys {
    base: "kp",
    units: &[
        ("m_per_s_per_n", 1.0, 1),
        ("mm_per_s_per_n", MM, 1),
        ("m_per_n_per_cycle", 1.0, 0),
        ("mm_per_n_per_cycle", MM, 0),
        ("mm_per_lbf_per_cycle", MM_PER_LBF, 0),
        // The thesis's own unit, per cycle as the thesis runs it (section 4.8).
        ("mm_per_lbf", MM_PER_LBF, 0),
    ],
};
/// The units of a derivative gain (`kd`, or the thesis's `kv`).
const DERIVATIVE_UNITS: &[(&str, f64, i32)] = &[
    ("m_per_n", 1.0, 0),
    ("mm_per_n", MM, 0),
    ("mm_per_lbf", MM_PER_LBF, 0),
];
const KD: GainKeys = GainKeys {
    base: "kd",
    units: DERIVATIVE_UNITS,
};
/// The thesis's name for the derivative gain (`K_V`, eq. 4-10).
const KV: GainKeys = GainKeys {
    base: "kv",
    units: DERIVATIVE_UNITS,
};
const KI: GainKeys = GainKeys {
    base: "ki",
    units: &[
        ("m_per_s2_per_n", 1.0, 2),
        ("mm_per_s2_per_n", MM, 2),
        ("m_per_n_per_cycle", 1.0, 0),
        ("mm_per_n_per_cycle", MM, 0),
        ("mm_per_lbf_per_cycle", MM_PER_LBF, 0),
        ("mm_per_lbf", MM_PER_LBF, 0),
    ],
};
const KP_MOMENT: GainKeys = GainKeys {
    base: "kp",
    units: &[
        ("rad_per_s_per_nm", 1.0, 1),
        ("rad_per_nm_per_cycle", 1.0, 0),
    ],
};
const KD_MOMENT: GainKeys = GainKeys {
    base: "kd",
    units: &[("rad_per_nm", 1.0, 0)],
};
const KI_MOMENT: GainKeys = GainKeys {
    base: "ki",
    units: &[
        ("rad_per_s2_per_nm", 1.0, 2),
        ("rad_per_nm_per_cycle", 1.0, 0),
    ],
};
/// Accommodation and fixture gains (velocity per force).
const GAIN: GainKeys = GainKeys {
    base: "gain",
    units: &[
        ("m_per_s_per_n", 1.0, 1),
        ("mm_per_s_per_n", MM, 1),
        ("m_per_n_per_cycle", 1.0, 0),
        ("mm_per_n_per_cycle", MM, 0),
        ("mm_per_lbf_per_cycle", MM_PER_LBF, 0),
        ("mm_per_lbf", MM_PER_LBF, 0),
    ],
};
const GAIN_MOMENT: GainKeys = GainKeys {
    base: "gain",
    units: &[
        ("rad_per_s_per_nm", 1.0, 1),
        ("rad_per_nm_per_cycle", 1.0, 0),
    ],
};

/// The largest per-cycle gain a task may give, per unit of force (m/N per cycle) and of
/// moment (rad/(N·m) per cycle). A per-cycle gain `K` on a contact of stiffness `k` has the
/// loop gain `K k`; beyond 2 the force loop diverges even on a perfect servo. The softest
/// surface a force task plausibly presses on is taken at 1 kN/m (translation) and 10
/// N·m/rad (rotation): a gain above `2 / k` diverges on it and on every stiffer one.
pub const MAX_FORCE_GAIN_PER_CYCLE: f64 = 2.0 / 1.0e3;
/// See [`MAX_FORCE_GAIN_PER_CYCLE`].
pub const MAX_MOMENT_GAIN_PER_CYCLE: f64 = 2.0 / 10.0;

/// Reads a gain family as per-cycle values (`n` = 1: a scalar; 3: a scalar or three).
fn gain(t: &mut Tbl<'_>, g: &GainKeys, dt: f64, n: usize) -> Result<Option<Vec<f64>>, TaskError> {
    let units: Vec<(&'static str, f64)> = g
        .units
        .iter()
        .map(|(s, f, p)| (*s, f * dt.powi(*p)))
        .collect();
    let q = Quantity { units: &units };
    let r = if n == 1 {
        t.num(g.base, q)?.map(|r| Read {
            value: vec![r.value],
            key: r.key,
            span: r.span,
        })
    } else {
        t.nums(g.base, q, n, true)?
    };
    let moment = g.units.iter().any(|(s, _, _)| s.contains("rad"));
    let bound = if moment {
        MAX_MOMENT_GAIN_PER_CYCLE
    } else {
        MAX_FORCE_GAIN_PER_CYCLE
    };
    match r {
        None => Ok(None),
        Some(r) if !r.value.iter().all(|x| *x >= 0.0) => {
            Err(t.err(&r.span, &r.key, Reason::OutOfRange, "a gain must be >= 0"))
        }
        Some(r) if !r.value.iter().all(|x| x.is_finite() && *x <= bound) => Err(t.err(
            &r.span,
            &r.key, Reason::OutOfRange,
            if moment {
                "a gain must be finite and at most 0.2 rad/(N·m) per control cycle (loop gain 2 on a 10 N·m/rad contact: beyond it the loop diverges)"
            } else {
                "a gain must be finite and at most 2 mm/N per control cycle (loop gain 2 on a 1 kN/m contact: beyond it the loop diverges)"
            },
        )),
        Some(r) => {
            note_unsaid_per_cycle(t, g, &r);
            Ok(Some(r.value))
        }
    }
}

/// Warns when `r` was read in a per-cycle unit whose key does not say `_per_cycle` (the
/// thesis's `kp_mm_per_lbf`) in a family whose SI unit is rate-independent: the gain is
/// per control cycle, so changing `rate_hz` retunes the loop.
fn note_unsaid_per_cycle<T>(t: &Tbl<'_>, g: &GainKeys, r: &Read<T>) {
    let Some(suffix) = r.key.strip_prefix(g.base).and_then(|k| k.strip_prefix('_')) else {
        return;
    };
    let rate_independent = g.units[0];
    let unsaid = g
        .units
        .iter()
        .any(|(s, _, p)| *s == suffix && *p == 0 && !s.ends_with("per_cycle"));
    if !unsaid || rate_independent.2 == 0 {
        return;
    }
    let base = g.base;
    t.warn(
        &r.span,
        &r.key,
        format!(
            "`{}` is per control cycle: changing rate_hz retunes the loop; spell it `{base}_{suffix}_per_cycle`, or use `{base}_{}`",
            r.key, rate_independent.0
        ),
    );
}

/// The force law of a table: `kp` (and for `pid` `kd`/`kv`, `ki`), on forces (`moment`
/// false) or moments.
fn force_law(
    t: &mut Tbl<'_>,
    kind: &str,
    dt: f64,
    moment: bool,
) -> Result<Option<LawSpec>, TaskError> {
    let (kp_k, kd_k, ki_k) = if moment {
        (&KP_MOMENT, &KD_MOMENT, &KI_MOMENT)
    } else {
        (&KP, &KD, &KI)
    };
    let kp = gain(t, kp_k, dt, 1)?.map(|v| v[0]);
    let Some(kp) = kp else {
        return Ok(None);
    };
    match kind {
        "compliant" => Ok(Some(LawSpec::Compliant { kp })),
        _ => {
            let kd = gain(t, kd_k, dt, 1)?.map(|v| v[0]);
            let kv = if moment {
                None
            } else {
                gain(t, &KV, dt, 1)?.map(|v| v[0])
            };
            if kd.is_some() && kv.is_some() {
                return Err(t.err_here(
                    Reason::Conflict,
                    "give the derivative gain as `kd_...` or `kv_...`, not both",
                ));
            }
            let ki = gain(t, ki_k, dt, 1)?.map(|v| v[0]).unwrap_or(0.0);
            Ok(Some(LawSpec::Pid {
                kp,
                kv: kd.or(kv).unwrap_or(0.0),
                ki,
            }))
        }
    }
}

// ---------------------------------------------------------------------------------------
// Profiles.

/// A profile table (`{ kind = "constant", value_n = 5 }`), its values in `q`'s units.
fn profile(
    t: &mut Tbl<'_>,
    q: Quantity<'_>,
    time: Quantity<'_>,
    force: bool,
) -> Result<Profile, TaskError> {
    let kind = t.req_string("kind")?;
    let p = match kind.value.as_str() {
        "constant" => Profile::Constant {
            value: t.req_num("value", q)?.value,
        },
        "step" => Profile::Step {
            at: non_negative(t.req_num("at", time)?, t)?,
            before: t.req_num("before", q)?.value,
            after: t.req_num("after", q)?.value,
        },
        "trapezoid" => Profile::Trapezoid {
            peak: t.req_num("peak", q)?.value,
            total: positive(t.req_num("total", time)?, t)?,
        },
        "rectified-sine" => Profile::RectifiedSine {
            amplitude: t.req_num("amplitude", q)?.value,
            period: positive(t.req_num("period", time)?, t)?,
        },
        "pcb-insertion" if force => Profile::PcbInsertion,
        other => {
            return Err(t.err(
                &kind.span,
                "kind",
                Reason::UnknownName,
                format!(
                    "`{other}`: expected constant, step, trapezoid, rectified-sine{}",
                    if force { " or pcb-insertion" } else { "" }
                ),
            ));
        }
    };
    Ok(p)
}

/// `{ force_n = 5 }` or `{ force = { kind = ... } }` (and so on for the other controls).
fn axis(t: &mut Tbl<'_>, name: &str, rotational: bool) -> Result<AxisSpec, TaskError> {
    let Some((span, node)) = t.node(name) else {
        return Ok(AxisSpec::Hold);
    };
    let mut a = match node {
        Node::Str(s) if s == "hold" => return Ok(AxisSpec::Hold),
        Node::Str(s) => {
            return Err(t.err(
                &span,
                name,
                Reason::UnknownName,
                format!("`{s}`: an axis is \"hold\" or a table"),
            ));
        }
        Node::Table(_) => t.child(name, span, node)?,
        _ => {
            return Err(t.err(
                &span,
                name,
                Reason::WrongType,
                "an axis is \"hold\" or a table",
            ));
        }
    };
    let (force_q, speed_q, pos_q, force_word) = if rotational {
        (MOMENT, ANGULAR_SPEED, ANGLE, "moment")
    } else {
        (FORCE, SPEED, LENGTH, "force")
    };
    let mut found: Vec<AxisSpec> = Vec::new();
    if let Some(r) = a.num(force_word, force_q)? {
        found.push(AxisSpec::Force(Profile::Constant { value: r.value }));
    }
    if let Some(mut p) = a.table(force_word)? {
        found.push(AxisSpec::Force(profile(
            &mut p,
            force_q,
            TIME,
            !rotational,
        )?));
        p.finish()?;
    }
    if let Some(r) = a.num("velocity", speed_q)? {
        found.push(AxisSpec::Velocity(Profile::Constant { value: r.value }));
    }
    if let Some(mut p) = a.table("velocity")? {
        found.push(AxisSpec::Velocity(profile(&mut p, speed_q, TIME, false)?));
        p.finish()?;
    }
    if let Some(r) = a.num("position", pos_q)? {
        found.push(AxisSpec::Position(Profile::Constant { value: r.value }));
    }
    if let Some(mut p) = a.table("position")? {
        found.push(AxisSpec::Position(profile(&mut p, pos_q, TIME, false)?));
        p.finish()?;
    }
    let one = format!(
        "an axis has exactly one of `{force_word}`, `velocity`, `position` (found {})",
        found.len()
    );
    let spec = match (found.pop(), found.is_empty()) {
        (Some(s), true) => s,
        (None, _) => {
            // A misspelt key (`forse_n`) is the likelier mistake: name it first.
            let e = a.err_here(Reason::Missing, one);
            a.finish()?;
            return Err(e);
        }
        _ => return Err(a.err_here(Reason::Conflict, one)),
    };
    a.finish()?;
    Ok(spec)
}

// ---------------------------------------------------------------------------------------
// The contact form.

fn read_contact_form(root: &mut Tbl<'_>, dt: f64) -> Result<Task, TaskError> {
    let mut ap = root
        .table("approach")?
        .ok_or_else(|| root.err_here(Reason::Structure, "a task has `[[phase]]` tables, or `[approach]`, `[law]` and `[reference]` (the contact form)"))?;
    let direction = match ap.nums("direction", NONE, 3, false)? {
        Some(r) => unit3(&ap, &r)?,
        None => Vector3::new(0.0, 0.0, -1.0),
    };
    let speed = positive(ap.req_num("speed", SPEED)?, &ap)?;
    let threshold = match ap.num("contact_threshold", FORCE)? {
        Some(r) => positive(r, &ap)?,
        None => 0.25 * N_PER_LBF,
    };
    ap.finish()?;
    let (transition_time, scale) = match root.table("transition")? {
        None => (0.0, 1.0),
        Some(mut tr) => {
            let d = match tr.num("duration", TIME)? {
                Some(r) => non_negative(r, &tr)?,
                None => 0.0,
            };
            let s = match tr.num("gain_scale", NONE)? {
                Some(r) => ensure(
                    r.value > 0.0 && r.value <= 1.0,
                    &tr,
                    &r,
                    "must be in (0, 1]",
                )?,
                None => 1.0,
            };
            tr.finish()?;
            (d, s)
        }
    };
    let mut law_t = root
        .table("law")?
        .ok_or_else(|| root.err_here(Reason::Missing, "the contact form needs `[law]`"))?;
    let kind = law_t.req_string("kind")?;
    if kind.value != "pid" && kind.value != "compliant" {
        return Err(law_t.err(
            &kind.span,
            "kind", Reason::UnknownName,
            format!(
                "`{}`: the contact form's law is `pid` or `compliant`; the other laws are written as `[[phase]]` tasks",
                kind.value
            ),
        ));
    }
    let law = force_law(&mut law_t, &kind.value, dt, false)?.ok_or_else(|| {
        law_t.err_here(Reason::Missing, "the gain `kp_m_per_s_per_n` (or a per-cycle spelling such as the thesis's `kp_mm_per_lbf`) is required")
    })?;
    let floor = match law_t.num("dead_band", FORCE_LEGACY)? {
        Some(r) => non_negative(r, &law_t)?,
        None => 0.0,
    };
    law_t.finish()?;
    let mut rt = root
        .table("reference")?
        .ok_or_else(|| root.err_here(Reason::Missing, "the contact form needs `[reference]`"))?;
    // The contact form's profile values are in lbf when they carry no unit (as the
    // chapter-4 fixtures were written), or in the unit their key names.
    let reference = profile(&mut rt, FORCE_LEGACY, TIME_LEGACY, true)?;
    rt.finish()?;
    reference
        .validate()
        .map_err(|m| root.err_here(Reason::OutOfRange, m))?;
    let (contact_time, retract_distance, retract_speed) = match root.table("retract")? {
        Some(mut r) => {
            let a = positive(r.req_num("after_contact", TIME)?, &r)?;
            let d = positive(r.req_num("distance", LENGTH)?, &r)?;
            let s = positive(r.req_num("speed", SPEED)?, &r)?;
            r.finish()?;
            (a, d, s)
        }
        None => (f64::INFINITY, 0.0, 0.0),
    };
    Ok(Task::from_contact(ContactTask {
        name: String::new(),
        description: String::new(),
        robot: PathBuf::new(),
        environment: None,
        rate_hz: 1.0 / dt,
        duration: 1.0,
        seed: 1,
        approach_direction: direction,
        approach_speed: speed,
        contact_threshold: threshold,
        transition_time,
        transition_gain_scale: scale,
        contact_time,
        law,
        dead_band: floor,
        reference,
        retract_distance,
        retract_speed,
    }))
}

/// Times in the contact form: `_s` or a bare key (the chapter-4 fixtures' `period = 50.0`).
const TIME_LEGACY: Quantity<'static> = Quantity {
    units: &[("s", 1.0), ("", 1.0)],
};

/// Forces in the contact form: `_n`, `_lbf`, or a bare key in lbf (the chapter-4
/// fixtures' `value = 5.0`, `dead_band_lbf`).
const FORCE_LEGACY: Quantity<'static> = Quantity {
    units: &[("n", 1.0), ("lbf", N_PER_LBF), ("", N_PER_LBF)],
};

// ---------------------------------------------------------------------------------------
// The phase form.

fn read_phases(root: &mut Tbl<'_>, dt: f64) -> Result<Task, TaskError> {
    let normal = match root.nums("contact_normal", NONE, 3, false)? {
        Some(r) => unit3(root, &r)?,
        None => Vector3::z(),
    };
    let default_frame = match root.nums("frame_rpy", ANGLE, 3, false)? {
        Some(r) => {
            Pose::from_fixed_angles(0.0, 0.0, 0.0, r.value[0], r.value[1], r.value[2]).rotation
        }
        None => Rotation3::identity(),
    };
    let mut tables = root.tables("phase")?;
    if tables.is_empty() {
        return Err(root.err_here(
            Reason::Structure,
            "`[[phase]]`: a task has at least one phase",
        ));
    }
    let names: Vec<Read<String>> = tables
        .iter_mut()
        .map(|t| t.req_string("name"))
        .collect::<Result<_, _>>()?;
    for (i, n) in names.iter().enumerate() {
        if n.value == "done" {
            return Err(tables[i].err(
                &n.span,
                "name",
                Reason::Conflict,
                "`done` is the end of the task, not a phase name",
            ));
        }
        if names[..i].iter().any(|m| m.value == n.value) {
            return Err(tables[i].err(
                &n.span,
                "name",
                Reason::Conflict,
                format!("a second phase named `{}`", n.value),
            ));
        }
    }
    let index = |t: &Tbl<'_>, r: &Read<String>| -> Result<usize, TaskError> {
        if r.value == "done" {
            return Ok(names.len());
        }
        names
            .iter()
            .position(|n| n.value == r.value)
            .ok_or_else(|| {
                t.err(
                    &r.span,
                    &r.key,
                    Reason::UnknownName,
                    format!(
                        "no phase named `{}` (phases: {}, or `done`)",
                        r.value,
                        names
                            .iter()
                            .map(|n| n.value.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })
    };
    let mut phases: Vec<PhaseSpec> = Vec::new();
    for (i, mut t) in tables.into_iter().enumerate() {
        let frame = match t.nums("frame_rpy", ANGLE, 3, false)? {
            Some(r) => {
                Pose::from_fixed_angles(0.0, 0.0, 0.0, r.value[0], r.value[1], r.value[2]).rotation
            }
            None => default_frame,
        };
        let gain_scale = match t.num("gain_scale", NONE)? {
            Some(r) => ensure(r.value > 0.0 && r.value <= 1.0, &t, &r, "must be in (0, 1]")?,
            None => 1.0,
        };
        let carry_state = t.bool("carry_state")?.unwrap_or(false);
        let (law, guard, kind) = read_law(&mut t, dt, &frame, &normal)?;
        let mut exits = Vec::new();
        if let Some(c) = guard {
            exits.push(Exit {
                when: c,
                goto: i + 1,
            });
        }
        if let Some(mut u) = t.table("until")? {
            let next = match u.string("next")? {
                Some(r) => index(&u, &r)?,
                None => i + 1,
            };
            if let Some(r) = u.num("contact", FORCE)? {
                exits.push(Exit {
                    when: Condition::Contact(positive(r, &u)?),
                    goto: next,
                });
            }
            if let Some(r) = u.num("force_below", FORCE)? {
                exits.push(Exit {
                    when: Condition::ForceBelow(non_negative(r, &u)?),
                    goto: next,
                });
            }
            if let Some(r) = u.num("moved", LENGTH)? {
                exits.push(Exit {
                    when: Condition::Moved(positive(r, &u)?),
                    goto: next,
                });
            }
            if let Some(r) = u.num("after", TIME)? {
                exits.push(Exit {
                    when: Condition::After(positive(r, &u)?),
                    goto: next,
                });
            }
            if exits.is_empty() || (guard.is_some() && exits.len() == 1) {
                return Err(u.err_here(Reason::Missing, "`until` needs a condition: `contact_n`, `force_below_n`, `moved_m` or `after_s`"));
            }
            u.finish()?;
        }
        if let Some(mut l) = t.table("on_loss")? {
            let below = non_negative(l.req_num("below", FORCE)?, &l)?;
            let g = l.req_string("goto")?;
            let goto = index(&l, &g)?;
            l.finish()?;
            exits.insert(
                0,
                Exit {
                    when: Condition::ForceBelow(below),
                    goto,
                },
            );
        }
        if let Some(first) = phases.first()
            && first.law.is_torque_level() != law.is_torque_level()
        {
            return Err(t.err_here(Reason::Structure,
                "a task's phases are all torque-level (impedance, active-stiffness) or all position-based: one controller runs the task",
            ));
        }
        phases.push(PhaseSpec {
            name: names[i].value.clone(),
            kind,
            law,
            frame,
            gain_scale,
            carry_state,
            exits,
        });
        t.finish()?;
    }
    // The metrics' reference: the first phase that controls force along the normal.
    let (reference, floor) = phases
        .iter()
        .find_map(|p| match &p.law {
            PhaseLaw::TaskFrame {
                axes,
                reference_floor,
                ..
            } => (0..3).find_map(|k| match &axes[k] {
                AxisSpec::Force(prof) if (p.frame.matrix().column(k) - normal).norm() < 1e-6 => {
                    Some((prof.clone(), *reference_floor))
                }
                _ => None,
            }),
            _ => None,
        })
        .unwrap_or((Profile::Constant { value: 0.0 }, 0.0));
    Ok(Task {
        name: String::new(),
        description: String::new(),
        robot: PathBuf::new(),
        tip: None,
        lock: Vec::new(),
        environment: None,
        rate_hz: 1.0 / dt,
        duration: 1.0,
        seed: 1,
        start: None,
        plant: None,
        limits: TaskLimits::default(),
        redundancy: None,
        contact_normal: normal,
        approach_direction: -normal,
        phases,
        reference,
        dead_band: floor,
        places: KeyPlaces::default(),
    })
}

fn dead_band6(t: &mut Tbl<'_>) -> Result<Vector6<f64>, TaskError> {
    let f = match t.num("dead_band", FORCE)? {
        Some(r) => non_negative(r, t)?,
        None => 0.0,
    };
    let m = match t.num("dead_band", MOMENT)? {
        Some(r) => non_negative(r, t)?,
        None => 0.0,
    };
    Ok(Vector6::new(f, f, f, m, m, m))
}

fn six(lin: Option<Vec<f64>>, rot: Option<Vec<f64>>) -> Vector6<f64> {
    let l = lin.unwrap_or_else(|| vec![0.0; 3]);
    let r = rot.unwrap_or_else(|| vec![0.0; 3]);
    Vector6::new(l[0], l[1], l[2], r[0], r[1], r[2])
}

fn read_law(
    t: &mut Tbl<'_>,
    dt: f64,
    frame: &Rotation3<f64>,
    normal: &Vector3<f64>,
) -> Result<(PhaseLaw, Option<Condition>, String), TaskError> {
    let mut guard = None;
    let kind = t.req_string("kind")?;
    let k = kind.value.as_str();
    let law = match k {
        "move" | "pid" | "compliant" | "hybrid" => {
            let mut axes: [AxisSpec; 6] = Default::default();
            let mut a = t.table("axes")?;
            if let Some(a) = a.as_mut() {
                for (i, n) in AXIS_NAMES.iter().enumerate() {
                    if a.has(n) {
                        axes[i] = axis(a, n, i >= 3)?;
                    }
                }
            }
            if let Some(a) = a {
                a.finish()?;
            }
            let law_kind = if k == "compliant" { "compliant" } else { "pid" };
            let force = force_law(t, law_kind, dt, false)?;
            let moment = force_law(t, law_kind, dt, true)?;
            let any_force = axes[..3].iter().any(AxisSpec::is_force);
            let any_moment = axes[3..].iter().any(AxisSpec::is_force);
            if k == "move" && (any_force || any_moment) {
                return Err(t.err(
                    &kind.span,
                    "kind",
                    Reason::Structure,
                    "a `move` phase has no force axis (use `pid`, `compliant` or `hybrid`)",
                ));
            }
            if k != "move" && !(any_force || any_moment) {
                return Err(t.err_here(
                    Reason::Structure,
                    format!("a `{k}` phase needs at least one force axis in `[phase.axes]`"),
                ));
            }
            if any_force && force.is_none() {
                return Err(t.err_here(
                    Reason::Missing,
                    "force axes need the gain `kp_m_per_s_per_n` (or a per-cycle spelling)",
                ));
            }
            if any_moment && moment.is_none() {
                return Err(t.err_here(
                    Reason::Missing,
                    "moment axes need the gain `kp_rad_per_s_per_nm`",
                ));
            }
            let db = dead_band6(t)?;
            let floor = match t.num("reference_floor", FORCE)? {
                Some(r) => non_negative(r, t)?,
                None => 0.0,
            };
            PhaseLaw::TaskFrame {
                force: if any_force { force } else { None },
                moment: if any_moment { moment } else { None },
                axes,
                dead_band: (db[0], db[3]),
                reference_floor: floor,
            }
        }
        "guarded-approach" => {
            // Sugar: move along `direction` (default: against the contact normal) until
            // contact; the exit is added by the caller's `until`.
            let d = match t.nums("direction", NONE, 3, false)? {
                Some(r) => unit3(t, &r)?,
                None => -normal,
            };
            let speed = positive(t.req_num("speed", SPEED)?, t)?;
            // The frame's z is the approach direction.
            let rel = frame.inverse() * d;
            let mut axes: [AxisSpec; 6] = Default::default();
            for (i, c) in rel.iter().enumerate() {
                if c.abs() > 1e-12 {
                    axes[i] = AxisSpec::Velocity(Profile::Constant { value: speed * c });
                }
            }
            let threshold = positive(t.req_num("contact", FORCE)?, t)?;
            // A move with a contact exit to the next phase.
            guard = Some(Condition::Contact(threshold));
            PhaseLaw::TaskFrame {
                force: None,
                moment: None,
                axes,
                dead_band: (0.0, 0.0),
                reference_floor: 0.0,
            }
        }
        "accommodation" => {
            let g = gain(t, &GAIN, dt, 3)?.ok_or_else(|| {
                t.err_here(
                    Reason::Missing,
                    "accommodation needs `gain_m_per_s_per_n` (a number or three)",
                )
            })?;
            let gr = gain(t, &GAIN_MOMENT, dt, 3)?;
            PhaseLaw::Accommodation {
                gain: six(Some(g), gr),
                dead_band: dead_band6(t)?,
            }
        }
        "spring" => {
            let c = t.nums("compliance", COMPLIANCE, 3, true)?.ok_or_else(|| {
                t.err_here(
                    Reason::Missing,
                    "a spring needs `compliance_m_per_n` (a number or three)",
                )
            })?;
            if c.value.iter().any(|x| *x < 0.0) {
                return Err(t.err(
                    &c.span,
                    &c.key,
                    Reason::OutOfRange,
                    "a compliance must be >= 0",
                ));
            }
            let cr = t
                .nums("compliance", ROT_COMPLIANCE, 3, true)?
                .map(|r| r.value);
            let p = t.nums("equilibrium_position", LENGTH, 3, false)?;
            let o = t.nums("equilibrium_rpy", ANGLE, 3, false)?;
            let equilibrium = match (p, o) {
                (None, None) => None,
                (Some(p), Some(o)) => Some(Pose::from_fixed_angles(
                    p.value[0], p.value[1], p.value[2], o.value[0], o.value[1], o.value[2],
                )),
                (Some(r), None) | (None, Some(r)) => {
                    return Err(t.err(&r.span, &r.key, Reason::Conflict, "give both `equilibrium_position_m` and `equilibrium_rpy_deg`, or neither (the pose the phase begins with)"));
                }
            };
            PhaseLaw::Spring {
                compliance: six(Some(c.value), cr),
                dead_band: dead_band6(t)?,
                equilibrium,
            }
        }
        "plane-fixture" | "line-fixture" => {
            let g = gain(t, &GAIN, dt, 3)?.ok_or_else(|| {
                t.err_here(
                    Reason::Missing,
                    "a fixture needs `gain_m_per_s_per_n` (a number or three)",
                )
            })?;
            let plane = k == "plane-fixture";
            let n_points = if plane { 3 } else { 2 };
            let pts = t.nums("points", LENGTH, 3 * n_points, false);
            let pts =
                match pts {
                    Ok(p) => p,
                    Err(_) => {
                        return Err(t.err_here(Reason::OutOfRange, format!(
                        "`points_m` is {n_points} points, written flat: [x1, y1, z1, x2, ...]"
                    )));
                    }
                };
            let dir_key = if plane { "normal" } else { "direction" };
            let dir = t.nums(dir_key, NONE, 3, false)?;
            let geometry = match (pts, dir) {
                (Some(p), None) => {
                    let v = |i: usize| vec3(&p.value[3 * i..3 * i + 3]);
                    if plane {
                        FixtureGeometry::PlanePoints([v(0), v(1), v(2)])
                    } else {
                        FixtureGeometry::LinePoints([v(0), v(1)])
                    }
                }
                (None, Some(d)) => {
                    let d = unit3(t, &d)?;
                    if plane {
                        FixtureGeometry::PlaneNormal(d)
                    } else {
                        FixtureGeometry::LineDirection(d)
                    }
                }
                (p, _) => {
                    let reason = if p.is_some() {
                        Reason::Conflict
                    } else {
                        Reason::Missing
                    };
                    return Err(t.err_here(reason, format!(
                        "a {k} needs `points_m` or `{dir_key}` (through the tool point where the phase begins), one of them"
                    )));
                }
            };
            let db = dead_band6(t)?;
            PhaseLaw::Fixture {
                geometry,
                gain: vec3(&g),
                dead_band: db[0],
            }
        }
        "admittance" => {
            let m = t.nums("mass", MASS, 3, true)?.map(|r| r.value);
            let d = t.nums("damping", DAMPING, 3, true)?.ok_or_else(|| {
                t.err_here(
                    Reason::Missing,
                    "admittance needs `damping_n_s_per_m` (a number or three, > 0)",
                )
            })?;
            if d.value.iter().any(|x| *x <= 0.0) {
                return Err(t.err(&d.span, &d.key, Reason::OutOfRange, "damping must be > 0"));
            }
            let k_lin = t.nums("stiffness", STIFFNESS, 3, true)?.map(|r| r.value);
            let mi = t.nums("inertia", INERTIA, 3, true)?.map(|r| r.value);
            let dr = t.nums("damping", ROT_DAMPING, 3, true)?.map(|r| r.value);
            let kr = t
                .nums("stiffness", ROT_STIFFNESS, 3, true)?
                .map(|r| r.value);
            let r = t.nums("reference", FORCE, 3, false)?.map(|r| r.value);
            let mass = six(m, mi);
            let damping = six(Some(d.value), dr);
            let stiffness = six(k_lin, kr);
            if mass
                .iter()
                .chain(stiffness.iter())
                .chain(damping.iter())
                .any(|x| *x < 0.0)
            {
                return Err(t.err_here(Reason::OutOfRange, "admittance parameters must be >= 0"));
            }
            PhaseLaw::Admittance {
                mass,
                damping,
                stiffness,
                reference: six(r, None),
            }
        }
        "impedance" | "active-stiffness" => {
            let k_lin = t.nums("stiffness", STIFFNESS, 3, true)?.ok_or_else(|| {
                t.err_here(
                    Reason::Missing,
                    format!("`{k}` needs `stiffness_n_per_m` (a number or three)"),
                )
            })?;
            let k_rot = t
                .nums("stiffness", ROT_STIFFNESS, 3, true)?
                .map(|r| r.value);
            let stiffness = six(Some(k_lin.value), k_rot);
            if stiffness.iter().any(|x| *x < 0.0) {
                return Err(t.err(
                    &k_lin.span,
                    &k_lin.key,
                    Reason::OutOfRange,
                    "stiffness must be >= 0",
                ));
            }
            if k == "impedance" {
                let d_lin = t.nums("damping", DAMPING, 3, true)?.map(|r| r.value);
                let d_rot = t.nums("damping", ROT_DAMPING, 3, true)?.map(|r| r.value);
                let damping = six(d_lin, d_rot);
                if damping.iter().any(|x| *x < 0.0) {
                    return Err(t.err_here(Reason::OutOfRange, "damping must be >= 0"));
                }
                PhaseLaw::Impedance { stiffness, damping }
            } else {
                // A number (every joint) or one per joint.
                let joint_damping = match t.node("joint_damping_nm_s_per_rad") {
                    None => vec![0.0],
                    Some((span, node)) => {
                        let v = match node {
                            Node::Float(x) => Some(vec![x]),
                            Node::Int(i) => Some(vec![i as f64]),
                            Node::Array(a) => a
                                .iter()
                                .map(|x| match x.get_ref() {
                                    Node::Float(f) => Some(*f),
                                    Node::Int(i) => Some(*i as f64),
                                    _ => None,
                                })
                                .collect(),
                            _ => None,
                        };
                        match v {
                            Some(v)
                                if !v.is_empty()
                                    && v.iter().all(|x| x.is_finite() && *x >= 0.0) =>
                            {
                                v
                            }
                            _ => {
                                return Err(t.err(
                                    &span,
                                    "joint_damping_nm_s_per_rad",
                                    Reason::OutOfRange,
                                    "must be a number >= 0 or one per joint",
                                ));
                            }
                        }
                    }
                };
                PhaseLaw::ActiveStiffness {
                    stiffness,
                    joint_damping,
                }
            }
        }
        other => {
            return Err(t.err(&kind.span, "kind", Reason::UnknownName, format!(
                "`{other}`: expected move, guarded-approach, pid, compliant, hybrid, accommodation, spring, plane-fixture, line-fixture, admittance, impedance or active-stiffness"
            )));
        }
    };
    Ok((law, guard, kind.value))
}

const COMPLIANCE: Quantity<'static> = Quantity {
    units: &[("m_per_n", 1.0), ("mm_per_lbf", MM_PER_LBF)],
};
const ROT_COMPLIANCE: Quantity<'static> = Quantity {
    units: &[("rad_per_nm", 1.0)],
};
const MASS: Quantity<'static> = Quantity {
    units: &[("kg", 1.0)],
};
const INERTIA: Quantity<'static> = Quantity {
    units: &[("kg_m2", 1.0)],
};
const DAMPING: Quantity<'static> = Quantity {
    units: &[("n_s_per_m", 1.0)],
};
const ROT_DAMPING: Quantity<'static> = Quantity {
    units: &[("nm_s_per_rad", 1.0)],
};
const STIFFNESS: Quantity<'static> = Quantity {
    units: &[("n_per_m", 1.0)],
};
const ROT_STIFFNESS: Quantity<'static> = Quantity {
    units: &[("nm_per_rad", 1.0)],
};

#[cfg(test)]
mod gain_bound_tests {
    use super::*;

    fn regulation(kp: &str) -> Result<Task, TaskError> {
        let text = std::fs::read_to_string("../../fixtures/tasks/force-regulation.toml")
            .unwrap_or_default()
            .replace("kp_mm_per_lbf_per_cycle = 0.1", kp);
        Task::parse(&text, Path::new("../../fixtures/tasks"))
    }

    #[test]
    fn absurd_and_non_finite_gains_are_refused_at_load() {
        assert!(regulation("kp_mm_per_lbf_per_cycle = 0.1").is_ok());
        // The replacement takes: the fixture spells the gain this way.
        assert!(regulation("kp_mm_per_n_per_cycle = 2.5").is_err());
        // 2 mm/N per cycle: loop gain 2 on a 1 kN/m surface, the edge of divergence.
        assert!(regulation("kp_mm_per_n_per_cycle = 2.0").is_ok());
        for bad in [
            "kp_mm_per_n_per_cycle = 2.5",
            "kp_m_per_n_per_cycle = 1e300",
            "kp_m_per_n_per_cycle = inf",
        ] {
            let e = regulation(bad).expect_err(bad).to_string();
            assert!(
                e.contains("at most 2 mm/N per control cycle") || e.contains("must be finite"),
                "{bad}: {e}"
            );
        }
    }
}
