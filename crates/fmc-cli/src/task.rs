//! `fmc task check FILE [--cell FILE|sim|hil] [--robot FILE]`: validate a task file as a
//! run would — the file (errors name file, line and key), then the robot loaded with the
//! task's `tip` and `[lock]`, its chain, the start pose solved on the cell, the plant a
//! torque-level task needs, the controller built, every force reference within the force
//! limit that applies — and print the task as fmc reads it, in SI, gains both
//! rate-independent and per control cycle, with the limits the run is supervised with.

use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

use anyhow::{Result, anyhow};
use clap::{Args, Subcommand};
use fmc_cell::{ArmSpec, Cell, CellError, CellSpec, SensorSpec, SimWorld};
use fmc_control::{PositionForceController, Resolver, SafetyLimits, Supervisor, TaskLaw};
use fmc_math::nalgebra::Vector3;
#[cfg(feature = "sim")]
use fmc_sim::EnvironmentFile;
use fmc_task::{
    AXIS_NAMES, AxisSpec, Condition, FixtureGeometry, KeyPlaces, LawSpec, PhaseLaw, Profile,
    StartPose, Task,
};

/// Task files.
#[derive(Debug, Subcommand)]
pub enum TaskCommand {
    /// Check a task file against a cell and print it in SI (docs/task-format.md).
    Check(CheckArgs),
}

/// Arguments of `fmc task check`.
#[derive(Debug, Args)]
#[command(
    after_help = "Exit status: 0 the task fits the cell (warnings, if any, on standard error); 1 it does not: the file, the robot, the start pose, the plant or a force reference, named as file:line: key; 2 bad arguments."
)]
pub struct CheckArgs {
    /// The task file.
    pub file: PathBuf,
    /// The cell to check against: a cell file (docs/cell-format.md) or a built-in preset
    /// (`sim`, `hil`), as `fmc run` takes it. A hardware cell is checked on a simulated
    /// twin (its robot, start pose and safety limits; no device is opened).
    #[arg(long, value_name = "FILE|sim|hil", default_value = "sim")]
    pub cell: String,
    /// Check the task on this robot instead of the task's, as `fmc run --robot` runs it
    /// (a cell file's robot still comes first).
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// `--tip LINK`, `--lock NAME=VALUE`: how to read the robot file, as `fmc run` takes
    /// them (for `--robot`, or replacing the task's own `tip` and `lock`).
    #[command(flatten)]
    pub load: crate::args::LoadArgs,
}

/// Runs the command.
pub fn run(cmd: TaskCommand, out: &mut impl Write) -> Result<()> {
    match cmd {
        TaskCommand::Check(a) => check(&a, out),
    }
}

/// Where a key of the task file is (`file:line: key`, from the places the loader noted),
/// else the file's name.
struct Source<'t> {
    places: &'t KeyPlaces,
}

impl<'t> Source<'t> {
    fn of(task: &'t Task) -> Self {
        Source {
            places: &task.places,
        }
    }

    fn file(&self) -> &str {
        self.places.file()
    }

    fn at(&self, table: &str, bases: &[&str]) -> String {
        bases
            .iter()
            .find_map(|b| self.places.find(table, b))
            .map_or_else(
                || {
                    if table.is_empty() {
                        self.file().to_string()
                    } else {
                        format!("{}: {table}", self.file())
                    }
                },
                ToString::to_string,
            )
    }
}

/// What a check found that a run needs: the cell built for the task, its start pose and
/// the limits that apply.
struct Checked {
    cell: Cell,
    cell_name: String,
    arm: ArmSpec,
    limits: SafetyLimits,
}

fn check(a: &CheckArgs, out: &mut impl Write) -> Result<()> {
    let (mut task, warnings) = Task::load_with_warnings(&a.file)?;
    for w in &warnings {
        crate::note!("warning: {w}");
    }
    if let Some(r) = &a.robot {
        task.robot = r.clone();
        task.tip = None;
        task.lock.clear();
    }
    if a.robot.is_some() || !a.load.is_empty() {
        // The flags read the robot file (a tip or a lock that does not fit it is a usage
        // error, exit status 2, and a branching file without a tip says to give one).
        let options = a.load.options()?;
        crate::args::load_robot(&task.robot, &options)?;
        task.tip = options.tip;
        task.lock = options.lock.into_iter().collect();
    }
    let checked = check_on_cell(&task, a, &Source::of(&task))?;
    print_task(&task, out)?;
    print_cell(&task, &checked, out)?;
    if !warnings.is_empty() {
        writeln!(
            out,
            "  {} warning{} (on standard error)",
            warnings.len(),
            if warnings.len() == 1 { "" } else { "s" }
        )?;
    }
    Ok(())
}

/// Builds the cell for `task` as `fmc run` does and checks what the run would refuse.
fn check_on_cell(task: &Task, a: &CheckArgs, src: &Source) -> Result<Checked> {
    let mut spec = if fmc_cell::PRESETS.contains(&a.cell.as_str()) {
        CellSpec::preset(&a.cell)?
    } else {
        CellSpec::load(Path::new(&a.cell))?
    };
    spec.apply_task(task);
    let arm = spec.arm.clone();
    // A hardware cell is checked on its simulated twin: the same robot (and options),
    // start pose and limits, no device opened.
    let mut build = spec.clone();
    if !build.is_simulated() {
        build.arm = ArmSpec::ServoPlant;
        build.sensor = SensorSpec::Simulated { rate_hz: 240.0 };
        build.realtime = None;
    }
    // As a run: a simulated cell's world has the environment; a hardware cell's is physical.
    #[cfg(feature = "sim")]
    let environment = match spec.environment.as_ref().or(task.environment.as_ref()) {
        Some(p) if spec.is_simulated() => Some(EnvironmentFile::load(p).map_err(|e| {
            let at = if spec.environment.is_some() {
                a.cell.clone()
            } else {
                src.at("", &["environment"])
            };
            anyhow!("{at}: {e}")
        })?),
        _ => None,
    };
    let world = SimWorld {
        #[cfg(feature = "sim")]
        environment,
        seed: task.seed,
    };
    let robot_at = || {
        if spec.robot.is_some() {
            format!("{}: robot", a.cell)
        } else if a.robot.is_some() {
            "--robot".to_string()
        } else if task.tip.is_some() {
            src.at("", &["tip"])
        } else if !task.lock.is_empty() {
            src.at("", &["lock"])
        } else {
            src.at("", &["robot"])
        }
    };
    let mut cell = Cell::build(&build, &task.robot, &world).map_err(|e| match e {
        CellError::Model(_) => anyhow!("{}: {}", robot_at(), bare(&e)),
        _ => anyhow!("{}: cell `{}`: {}", robot_at(), spec.name, bare(&e)),
    })?;
    if task.rate_hz > spec.max_rate_hz {
        return Err(anyhow!(
            "{}: the task runs at {} Hz; cell `{}` runs at most {} Hz",
            src.at("", &["rate"]),
            task.rate_hz,
            spec.name,
            spec.max_rate_hz
        ));
    }
    // The start pose, solved as a run solves it (joint values within the limits, or the
    // tool pose by inverse kinematics from the cell's start pose).
    if let Some(start) = &task.start {
        cell.set_start(start).map_err(|e| {
            let at = match start {
                StartPose::Joints(_) => src.at("start", &["q"]),
                StartPose::Tool { .. } => src.at("start", &["tool_position"]),
            };
            anyhow!(
                "{at}: {} (on {})",
                bare(&e),
                normalised(cell.robot()).display()
            )
        })?;
    }
    let limits = cell.limits_for(task);
    let supervisor = Supervisor::new(limits.clone())?;
    // The controller a run builds: torque-level tasks need an arm that takes torques.
    if let Some(i) = task.phases.iter().position(|p| p.law.is_torque_level()) {
        if !matches!(arm, ArmSpec::RigidPlant { .. }) {
            let at = match task.plant {
                Some(_) => src.at("", &["plant"]),
                None => src.at(&format!("phase[{}]", i + 1), &["kind"]),
            };
            let remedy = match (task.plant, &arm) {
                (
                    Some(fmc_task::PlantFidelity::RigidBody),
                    ArmSpec::SimulatedPowerCube | ArmSpec::PowerCube { .. },
                ) => {
                    "the task's `plant = \"rigid-body\"` applies to simulated plants, and this cell's arm is its own: run it on a cell whose arm is a simulated plant (`sim`)"
                }
                _ => {
                    "give the task `plant = \"rigid-body\"` (on a cell whose arm is a simulated plant), or run it on a cell whose `[arm] kind = \"rigid-plant\"`"
                }
            };
            return Err(anyhow!(
                "{at}: `{}` is torque-level: it needs an arm that takes joint torques, and cell `{}`'s arm takes positions; {remedy}",
                task.phases[i].kind,
                spec.name
            ));
        }
        fmc_control::TorqueTaskController::new(cell.chain().clone(), task, supervisor)
            .map_err(|e| anyhow!("{}: {e}", src.file()))?;
    } else {
        let law = TaskLaw::new(task).map_err(|e| anyhow!("{}: {e}", src.file()))?;
        let resolver =
            Resolver::for_task(&Arc::new(cell.chain().clone()), task.redundancy.as_ref())
                .map_err(|e| anyhow!("{}: {e}", src.at("redundancy", &["weights", "criterion"])))?;
        PositionForceController::new(
            cell.chain().clone(),
            law,
            resolver,
            supervisor,
            task.period(),
        )
        .map_err(|e| anyhow!("{}: {e}", src.file()))?;
    }
    check_references(task, &limits, src)?;
    // The start tool point inside the workspace box that applies (else the run stops at
    // its first cycle).
    if let Some((lo, hi)) = limits.workspace {
        let mut data = fmc_kinematics::ChainData::new(cell.chain());
        let p =
            fmc_kinematics::forward_kinematics(cell.chain(), &mut data, cell.start_q()).translation;
        if let Some(j) = (0..3).find(|&j| p[j] < lo[j] || p[j] > hi[j]) {
            let at = if task.limits.workspace_m.is_some() {
                src.at("limits", &["workspace_min", "workspace_max"])
            } else {
                format!("{}: safety.workspace_min_m", a.cell)
            };
            return Err(anyhow!(
                "{at}: the start tool point ({}, {}, {}) m is outside the workspace box on {} ([{}, {}] m): the run would stop at its first cycle",
                g(p.x),
                g(p.y),
                g(p.z),
                ["x", "y", "z"][j],
                g(lo[j]),
                g(hi[j])
            ));
        }
    }
    // A task limit the cell's is tighter than does not apply: say so.
    if let (Some(e), Some(c)) = (task.limits.following_error_rad, limits.following_error)
        && c < e
    {
        crate::note!(
            "warning: {}: the cell's following-error limit ({} rad) is tighter and applies",
            src.at("limits", &["following_error"]),
            g(c)
        );
    }
    if let (Some(t), Some(st)) = (task.limits.contact_timeout_s, limits.stability)
        && st.regain_contact_s < t
    {
        crate::note!(
            "warning: {}: the cell's contact time-out ({} s) is shorter and applies",
            src.at("limits", &["contact_timeout"]),
            g(st.regain_contact_s)
        );
    }
    Ok(Checked {
        cell,
        cell_name: spec.name.clone(),
        arm,
        limits,
    })
}

/// A cell error's message without the "invalid cell" of the start pose, unsupported,
/// bias, pipeline and bus errors (what is invalid here is the task on this cell).
fn bare(e: &CellError) -> String {
    match e {
        CellError::Start(e) => e.to_string(),
        CellError::Unsupported(e) => e.to_string(),
        CellError::Bias(e) => e.to_string(),
        CellError::Pipeline(e) => e.to_string(),
        CellError::Bus(e) => e.to_string(),
        other => other.to_string(),
    }
}

/// Refuses, before a run, a force (moment) reference of a loaded task file above the
/// limit that applies on the cell (`limits`, from [`Cell::limits_for`]); the error names
/// the file, line and key.
pub(crate) fn refuse_references_above_limits(task: &Task, limits: &SafetyLimits) -> Result<()> {
    check_references(task, limits, &Source::of(task))
}

/// Refuses a force (moment) reference whose largest value exceeds the force (moment)
/// limit that applies on a base axis: the run would stop at it.
fn check_references(task: &Task, limits: &SafetyLimits, src: &Source) -> Result<()> {
    let contact_form = src.places.find("", "phase").is_none();
    for (i, p) in task.phases.iter().enumerate() {
        let mut refs: Vec<(usize, f64, Vector3<f64>)> = Vec::new();
        match &p.law {
            PhaseLaw::TaskFrame {
                axes,
                reference_floor,
                ..
            } => {
                for (k, a) in axes.iter().enumerate() {
                    if let AxisSpec::Force(pr) = a {
                        let d = p.frame * Vector3::ith(k % 3, 1.0);
                        let peak = if k < 3 {
                            pr.peak_abs().max(*reference_floor)
                        } else {
                            pr.peak_abs()
                        };
                        refs.push((k, peak, d));
                    }
                }
            }
            PhaseLaw::Admittance { reference, .. } => {
                for k in 0..3 {
                    refs.push((k, reference[k].abs(), Vector3::ith(k, 1.0)));
                }
            }
            _ => {}
        }
        for (k, peak, d) in refs {
            let moment = k >= 3;
            for j in 0..3 {
                let along = peak * d[j].abs();
                let limit = limits.wrench[if moment { 3 + j } else { j }];
                if along > limit * (1.0 + 1e-12) {
                    let (word, unit) = if moment {
                        ("moment", "N·m")
                    } else {
                        ("force", "N")
                    };
                    let at = if contact_form {
                        src.at(
                            "reference",
                            &["value", "after", "before", "peak", "amplitude"],
                        )
                    } else {
                        match &p.law {
                            PhaseLaw::Admittance { .. } => {
                                src.at(&format!("phase[{}]", i + 1), &["reference"])
                            }
                            _ => {
                                src.at(&format!("phase[{}].axes.{}", i + 1, AXIS_NAMES[k]), &[word])
                            }
                        }
                    };
                    return Err(anyhow!(
                        "{at}: phase `{}` asks up to {} {unit} along base {}, above the {word} limit of {} {unit} that applies (the smallest of the task's [limits], the cell's [safety] and the sensor's rated capacity): the run would stop at it",
                        p.name,
                        g(along),
                        ["x", "y", "z"][j],
                        g(limit)
                    ));
                }
            }
        }
    }
    Ok(())
}

/// A point as `(x, y, z)`.
fn point(p: &Vector3<f64>) -> String {
    format!("({}, {}, {})", g(p.x), g(p.y), g(p.z))
}

/// `p` with `.` and `dir/..` removed (lexically: `fixtures/tasks/../robots` is
/// `fixtures/robots`).
fn normalised(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if matches!(out.components().next_back(), Some(Component::Normal(_))) {
                    out.pop();
                } else if !matches!(
                    out.components().next_back(),
                    Some(Component::RootDir | Component::Prefix(_))
                ) {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

/// `x`, with rounding noise below 1e-9 (of a degree, of a metre) shown as 0.
fn clean(x: f64) -> f64 {
    if x.abs() < 1e-9 { 0.0 } else { x }
}

fn print_cell(task: &Task, c: &Checked, out: &mut impl Write) -> Result<()> {
    let chain = c.cell.chain();
    let plant = match c.arm {
        ArmSpec::ServoPlant => "position-servo plant".to_string(),
        ArmSpec::RigidPlant { omega_rad_per_s } => {
            format!("rigid-body plant, inner loop {} rad/s", g(omega_rad_per_s))
        }
        ArmSpec::SimulatedPowerCube => "simulated PowerCube modules".to_string(),
        ArmSpec::PowerCube { .. } => "PowerCube modules, checked on a simulated twin".to_string(),
    };
    writeln!(
        out,
        "  cell         {} ({plant}); robot {}, {} joints",
        c.cell_name,
        normalised(c.cell.robot()).display(),
        chain.dof()
    )?;
    let q = c.cell.start_q();
    let mut data = fmc_kinematics::ChainData::new(chain);
    let tool = *fmc_kinematics::forward_kinematics(chain, &mut data, q);
    let p = tool.translation;
    writeln!(
        out,
        "  start q      [{}] deg{}; tool at ({}, {}, {}) m",
        q.iter()
            .map(|x| g(clean(x.to_degrees())))
            .collect::<Vec<_>>()
            .join(", "),
        if task.start.is_some() {
            " (solved)"
        } else {
            " (the cell's)"
        },
        g(clean(p.x)),
        g(clean(p.y)),
        g(clean(p.z))
    )?;
    let l = &c.limits;
    let w = &l.wrench;
    writeln!(
        out,
        "  run limits   |F| <= ({}, {}, {}) N, |M| <= ({}, {}, {}) N·m (the smallest of the task's, the cell's and the sensor's rated capacity)",
        g(w[0]),
        g(w[1]),
        g(w[2]),
        g(w[3]),
        g(w[4]),
        g(w[5])
    )?;
    writeln!(
        out,
        "               tool speed <= {} m/s, {} rad/s; joint speed <= {} rad/s",
        g(l.max_linear_speed),
        g(l.max_angular_speed),
        g(l.max_joint_speed)
    )?;
    if let Some(e) = l.following_error {
        writeln!(
            out,
            "               following error <= {} rad ({} deg)",
            g(e),
            g(e.to_degrees())
        )?;
    }
    if let Some(s) = &l.stability {
        writeln!(
            out,
            "               out of contact in a contact phase <= {} s",
            g(s.regain_contact_s)
        )?;
    }
    if let Some((lo, hi)) = &l.workspace {
        writeln!(
            out,
            "               workspace ({}, {}, {}) .. ({}, {}, {}) m",
            g(lo.x),
            g(lo.y),
            g(lo.z),
            g(hi.x),
            g(hi.y),
            g(hi.z)
        )?;
    }
    Ok(())
}

fn g(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&x.abs()) {
        format!("{}", (x * 1e6).round() / 1e6)
    } else {
        format!("{x:.4e}")
    }
}

fn profile(p: &Profile, unit: &str) -> String {
    match *p {
        Profile::Constant { value } => format!("{} {unit}", g(value)),
        Profile::Step { at, before, after } => {
            format!(
                "step {} {unit} -> {} {unit} at {} s",
                g(before),
                g(after),
                g(at)
            )
        }
        Profile::Trapezoid { peak, total } => {
            format!(
                "trapezoid (eq. 5-24) peak {} {unit} over {} s",
                g(peak),
                g(total)
            )
        }
        Profile::RectifiedSine { amplitude, period } => format!(
            "rectified sine (eq. 4-12) {} {unit}, period {} s",
            g(amplitude),
            g(period)
        ),
        Profile::PcbInsertion => "PCB insertion (eq. 4-15), N".into(),
    }
}

fn law(l: &LawSpec, rate: f64, moment: bool) -> String {
    let (f, r, ri) = if moment {
        ("rad/(N·m)", "rad/s per N·m", "rad/s² per N·m")
    } else {
        ("m/N", "m/s per N", "m/s² per N")
    };
    let (kp, kv, ki) = l.gains();
    format!(
        "{}: K_P {} {r} ({} {f} per cycle), K_D {} {f}, K_I {} {ri} ({} {f} per cycle)",
        l.name(),
        g(kp * rate),
        g(kp),
        g(kv),
        g(ki * rate * rate),
        g(ki)
    )
}

fn v6(v: &fmc_math::nalgebra::Vector6<f64>) -> String {
    v.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
}

fn print_task(t: &Task, out: &mut impl Write) -> Result<()> {
    let rate = t.rate_hz;
    writeln!(out, "task {}: {}", t.name, t.description)?;
    writeln!(out, "  robot        {}", normalised(&t.robot).display())?;
    if let Some(tip) = &t.tip {
        writeln!(out, "  tip          {tip}")?;
    }
    for (n, v) in &t.lock {
        writeln!(out, "  lock         {n} = {}", g(*v))?;
    }
    if let Some(e) = &t.environment {
        writeln!(out, "  environment  {}", normalised(e).display())?;
    }
    writeln!(
        out,
        "  rate         {} Hz (period {} s), duration {} s, seed {}",
        g(rate),
        g(1.0 / rate),
        g(t.duration),
        t.seed
    )?;
    match &t.start {
        None => writeln!(out, "  start        the cell's")?,
        Some(StartPose::Joints(q)) => writeln!(
            out,
            "  start        q = [{}] rad",
            q.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
        )?,
        Some(StartPose::Tool {
            position,
            orientation,
        }) => writeln!(
            out,
            "  start        tool at ({}, {}, {}) m{}, by inverse kinematics",
            g(position.x),
            g(position.y),
            g(position.z),
            match orientation {
                Some(r) => {
                    let (rx, ry, rz) = r.euler_angles();
                    format!(", roll-pitch-yaw ({}, {}, {}) rad", g(rx), g(ry), g(rz))
                }
                None => ", orientation of the cell's start".into(),
            }
        )?,
    }
    if let Some(p) = t.plant {
        let name = match p {
            fmc_task::PlantFidelity::PositionServo => "position-servo",
            fmc_task::PlantFidelity::RigidBody => "rigid-body",
        };
        writeln!(out, "  plant        {name}")?;
    }
    let l = &t.limits;
    if let Some(f) = l.max_force_n {
        writeln!(
            out,
            "  task limit   |F| <= ({}, {}, {}) N",
            g(f[0]),
            g(f[1]),
            g(f[2])
        )?;
    }
    if let Some(m) = l.max_moment_nm {
        writeln!(
            out,
            "  task limit   |M| <= ({}, {}, {}) N·m",
            g(m[0]),
            g(m[1]),
            g(m[2])
        )?;
    }
    if let Some(v) = l.max_speed_m_per_s {
        writeln!(out, "  task limit   speed <= {} m/s", g(v))?;
    }
    if let Some((lo, hi)) = l.workspace_m {
        writeln!(out, "  task limit   workspace {lo:?} .. {hi:?} m")?;
    }
    if let Some(e) = l.following_error_rad {
        writeln!(out, "  task limit   following error <= {} rad", g(e))?;
    }
    if let Some(s) = l.contact_timeout_s {
        writeln!(out, "  task limit   out of contact <= {} s", g(s))?;
    }
    if let Some(r) = &t.redundancy {
        writeln!(
            out,
            "  redundancy   {:?} criterion, gain {}, weights {}",
            r.criterion,
            g(r.gain),
            match &r.weights {
                Some(w) => format!(
                    "[{}]",
                    w.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
                ),
                None => "all 1".into(),
            }
        )?;
    }
    writeln!(
        out,
        "  contact      normal ({}, {}, {}); metrics reference {}",
        g(t.contact_normal.x),
        g(t.contact_normal.y),
        g(t.contact_normal.z),
        profile(&t.reference, "N")
    )?;
    for (i, p) in t.phases.iter().enumerate() {
        if p.kind == p.law.name() {
            writeln!(out, "  phase {} `{}`: {}", i + 1, p.name, p.kind)?;
        } else {
            writeln!(
                out,
                "  phase {} `{}`: {} (fmc runs it as `{}`)",
                i + 1,
                p.name,
                p.kind,
                p.law.name()
            )?;
        }
        if p.frame != fmc_math::nalgebra::Rotation3::identity() {
            let (rx, ry, rz) = p.frame.euler_angles();
            writeln!(
                out,
                "      frame    roll-pitch-yaw ({}, {}, {}) rad",
                g(rx),
                g(ry),
                g(rz)
            )?;
        }
        if p.gain_scale != 1.0 {
            writeln!(
                out,
                "      scale    {} on the law's output",
                g(p.gain_scale)
            )?;
        }
        if p.carry_state {
            writeln!(out, "      carries  the previous phase's law state")?;
        }
        match &p.law {
            PhaseLaw::TaskFrame {
                force,
                moment,
                axes,
                dead_band,
                reference_floor,
            } => {
                if let Some(f) = force {
                    writeln!(out, "      force    {}", law(f, rate, false))?;
                }
                if let Some(m) = moment {
                    writeln!(out, "      moment   {}", law(m, rate, true))?;
                }
                if dead_band.0 > 0.0 || dead_band.1 > 0.0 {
                    writeln!(
                        out,
                        "      band     {} N, {} N·m on the force error",
                        g(dead_band.0),
                        g(dead_band.1)
                    )?;
                }
                if *reference_floor > 0.0 {
                    writeln!(
                        out,
                        "      floor    force references >= {} N",
                        g(*reference_floor)
                    )?;
                }
                for (k, a) in axes.iter().enumerate() {
                    let rot = k >= 3;
                    let s = match a {
                        AxisSpec::Hold => continue,
                        AxisSpec::Force(pr) => {
                            if rot {
                                format!("moment {}", profile(pr, "N·m"))
                            } else {
                                format!("force {}", profile(pr, "N"))
                            }
                        }
                        AxisSpec::Velocity(pr) => {
                            format!(
                                "velocity {}",
                                profile(pr, if rot { "rad/s" } else { "m/s" })
                            )
                        }
                        AxisSpec::Position(pr) => {
                            format!(
                                "position offset {}",
                                profile(pr, if rot { "rad" } else { "m" })
                            )
                        }
                    };
                    writeln!(out, "      {:<8} {s}", AXIS_NAMES[k])?;
                }
                writeln!(out, "      (other axes held)")?;
            }
            PhaseLaw::Accommodation { gain, dead_band } => {
                writeln!(
                    out,
                    "      gain     [{}] m/s per N, rad/s per N·m",
                    v6(&(gain * rate))
                )?;
                writeln!(out, "      band     [{}] N, N·m", v6(dead_band))?;
            }
            PhaseLaw::Spring {
                compliance,
                dead_band,
                equilibrium,
            } => {
                writeln!(out, "      compliance [{}] m/N, rad/(N·m)", v6(compliance))?;
                writeln!(out, "      band     [{}] N, N·m", v6(dead_band))?;
                match equilibrium {
                    Some(e) => writeln!(out, "      about    {:?} m", e.translation.as_slice())?,
                    None => writeln!(out, "      about    the pose the phase begins with")?,
                }
            }
            PhaseLaw::Fixture {
                geometry,
                gain,
                dead_band,
            } => {
                let geo = match geometry {
                    FixtureGeometry::PlanePoints(p) => format!(
                        "plane through {} m",
                        p.iter().map(point).collect::<Vec<_>>().join(", ")
                    ),
                    FixtureGeometry::PlaneNormal(n) => format!(
                        "plane of normal ({}, {}, {}) through the start point",
                        g(n.x),
                        g(n.y),
                        g(n.z)
                    ),
                    FixtureGeometry::LinePoints(p) => format!(
                        "line through {} m",
                        p.iter().map(point).collect::<Vec<_>>().join(", ")
                    ),
                    FixtureGeometry::LineDirection(d) => format!(
                        "line along ({}, {}, {}) through the start point",
                        g(d.x),
                        g(d.y),
                        g(d.z)
                    ),
                };
                writeln!(out, "      on       {geo}")?;
                writeln!(
                    out,
                    "      gain     ({}, {}, {}) m/s per N; band {} N",
                    g(gain.x * rate),
                    g(gain.y * rate),
                    g(gain.z * rate),
                    g(*dead_band)
                )?;
            }
            PhaseLaw::Admittance {
                mass,
                damping,
                stiffness,
                reference,
            } => {
                writeln!(out, "      mass     [{}] kg, kg·m²", v6(mass))?;
                writeln!(
                    out,
                    "      damping  [{}] N·s/m, N·m·s/rad (0: held)",
                    v6(damping)
                )?;
                writeln!(out, "      stiffness [{}] N/m, N·m/rad", v6(stiffness))?;
                writeln!(out, "      reference [{}] N, N·m", v6(reference))?;
            }
            PhaseLaw::Impedance { stiffness, damping } => {
                writeln!(
                    out,
                    "      stiffness [{}] N/m, N·m/rad (torque level)",
                    v6(stiffness)
                )?;
                writeln!(out, "      damping  [{}] N·s/m, N·m·s/rad", v6(damping))?;
            }
            PhaseLaw::ActiveStiffness {
                stiffness,
                joint_damping,
            } => {
                writeln!(
                    out,
                    "      stiffness [{}] N/m, N·m/rad (torque level)",
                    v6(stiffness)
                )?;
                writeln!(
                    out,
                    "      joint damping [{}] N·m·s/rad",
                    joint_damping
                        .iter()
                        .map(|x| g(*x))
                        .collect::<Vec<_>>()
                        .join(", ")
                )?;
            }
        }
        for e in &p.exits {
            let target = t.phases.get(e.goto).map_or("done", |p| p.name.as_str());
            let when = match e.when {
                Condition::Contact(f) => format!("normal force > {} N (contact)", g(f)),
                Condition::ForceBelow(f) => format!("normal force < {} N", g(f)),
                Condition::After(s) => format!("after {} s", g(s)),
                Condition::Moved(m) => format!("moved {} m", g(m)),
            };
            writeln!(out, "      until    {when} -> {target}")?;
        }
    }
    Ok(())
}
