//! `fmc task check FILE`: validate a task file (errors name file, line and key) and print
//! the task as fmc reads it, in SI, gains both rate-independent and per control cycle.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use fmc_task::{
    AXIS_NAMES, AxisSpec, Condition, FixtureGeometry, LawSpec, PhaseLaw, Profile, StartPose, Task,
};

/// Task files.
#[derive(Debug, Subcommand)]
pub enum TaskCommand {
    /// Check a task file and print it in SI (docs/task-format.md).
    Check(CheckArgs),
}

/// Arguments of `fmc task check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The task file.
    pub file: PathBuf,
}

/// Runs the command.
pub fn run(cmd: TaskCommand, out: &mut impl Write) -> Result<()> {
    match cmd {
        TaskCommand::Check(a) => {
            let task = Task::load(&a.file)?;
            print_task(&task, out)
        }
    }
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
    writeln!(out, "  robot        {}", t.robot.display())?;
    if let Some(tip) = &t.tip {
        writeln!(out, "  tip          {tip}")?;
    }
    for (n, v) in &t.lock {
        writeln!(out, "  lock         {n} = {}", g(*v))?;
    }
    if let Some(e) = &t.environment {
        writeln!(out, "  environment  {}", e.display())?;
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
        writeln!(out, "  plant        {p:?}")?;
    }
    let l = &t.limits;
    if let Some(f) = l.max_force_n {
        writeln!(
            out,
            "  limit        |F| <= ({}, {}, {}) N",
            g(f[0]),
            g(f[1]),
            g(f[2])
        )?;
    }
    if let Some(m) = l.max_moment_nm {
        writeln!(
            out,
            "  limit        |M| <= ({}, {}, {}) N·m",
            g(m[0]),
            g(m[1]),
            g(m[2])
        )?;
    }
    if let Some(v) = l.max_speed_m_per_s {
        writeln!(out, "  limit        speed <= {} m/s", g(v))?;
    }
    if let Some((lo, hi)) = l.workspace_m {
        writeln!(out, "  limit        workspace {lo:?} .. {hi:?} m")?;
    }
    if let Some(e) = l.following_error_rad {
        writeln!(out, "  limit        following error <= {} rad", g(e))?;
    }
    if let Some(s) = l.contact_timeout_s {
        writeln!(out, "  limit        out of contact <= {} s", g(s))?;
    }
    if let Some(r) = &t.redundancy {
        writeln!(
            out,
            "  redundancy   {:?} criterion, gain {}, weights {:?}",
            r.criterion,
            g(r.gain),
            r.weights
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
        writeln!(out, "  phase {} `{}`: {}", i + 1, p.name, p.law.name())?;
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
                            format!("force {}", profile(pr, if rot { "N·m" } else { "N" }))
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
                    FixtureGeometry::PlanePoints(p) => format!("plane through {p:?} m"),
                    FixtureGeometry::PlaneNormal(n) => format!(
                        "plane of normal ({}, {}, {}) through the start point",
                        g(n.x),
                        g(n.y),
                        g(n.z)
                    ),
                    FixtureGeometry::LinePoints(p) => format!("line through {p:?} m"),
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
